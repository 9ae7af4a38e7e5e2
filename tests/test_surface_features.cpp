// Surface features of rendered analytic scenes: a box's creases along its 12 edges, a cylinder's principal
// direction around its circumference, a sphere's isotropic curvature.
#include <gtest/gtest.h>

#include <cmath>

#include "rangequad/acquire/acquire.h"
#include "rangequad/core/error.h"
#include "rangequad/field/surface_features.h"
#include "rangequad/scene/csg_source.h"

using namespace rangequad;

namespace {

constexpr double kDegree = 3.14159265358979323846 / 180.0;

RangeImageSet render(const SdfNodePtr& root, int resolution = 48) {
    CsgSource source(root, "features");
    AcquisitionOptions o;
    o.resolution = resolution;
    return acquire_range_images(source, o);
}

template <class F>
void for_each_sample(const RangeImageSet& set, F&& f) {
    for (size_t vi = 0; vi < set.views.size(); ++vi) {
        const RangeView& view = set.views[vi];
        for (int v = 0; v < view.height(); ++v)
            for (int u = 0; u < view.width(); ++u) {
                const size_t p = size_t(v) * view.width() + u;
                for (uint32_t s = view.sample_offset[p]; s < view.sample_offset[p + 1]; ++s)
                    f(vi, s, view.sample_point(u, v, s), view.has_normals() ? view.normal[s].cast<double>() : Vec3(0, 0, 0));
            }
    }
}

struct Segment {
    Vec3 a, b;
    Vec3 direction() const { return (b - a).normalized(); }
    double distance(const Vec3& p) const {
        const double t = std::clamp((p - a).dot(b - a) / (b - a).squaredNorm(), 0.0, 1.0);
        return (a + t * (b - a) - p).norm();
    }
};

std::vector<Segment> box_edges(const Vec3& half) {
    std::vector<Segment> edges;
    for (int axis = 0; axis < 3; ++axis)
        for (int s1 : {-1, 1})
            for (int s2 : {-1, 1}) {
                Vec3 a, b;
                a[axis] = -half[axis];
                b[axis] = half[axis];
                a[(axis + 1) % 3] = b[(axis + 1) % 3] = s1 * half[(axis + 1) % 3];
                a[(axis + 2) % 3] = b[(axis + 2) % 3] = s2 * half[(axis + 2) % 3];
                edges.push_back({a, b});
            }
    return edges;
}

}  // namespace

TEST(SurfaceFeatures, BoxCreasesFollowEveryEdgeAndOnlyThem) {
    const Vec3 size(2.0, 1.4, 1.0);
    const RangeImageSet set = render(make_box(size));
    const SurfaceFeatureOptions options;
    const SurfaceFeatures features = estimate_surface_features(set, options);
    ASSERT_EQ(features.crease_direction.size(), set.views.size());
    const double spacing = set.views[0].camera.pixel_spacing;
    // A crease sample has a neighbour across the edge: at most radius * sqrt(2) pixels, stretched, away.
    const double band = options.radius * std::sqrt(2.0) * options.max_edge_stretch * spacing * 1.01;
    const std::vector<Segment> edges = box_edges(size / 2);
    std::vector<int> near_count(edges.size() * 3, 0);
    size_t creases = 0, samples = 0;
    for_each_sample(set, [&](size_t vi, size_t s, const Vec3& x, const Vec3& n) {
        ++samples;
        const Vec3 d = features.crease_direction[vi][s].cast<double>();
        if (d.squaredNorm() == 0.0) return;
        ++creases;
        EXPECT_NEAR(d.norm(), 1.0, 1e-5);
        EXPECT_NEAR(d.dot(n), 0.0, 1e-5);
        bool explained = false;
        for (size_t e = 0; e < edges.size(); ++e) {
            if (edges[e].distance(x) > band || std::abs(d.dot(edges[e].direction())) < std::cos(3 * kDegree)) continue;
            explained = true;
            for (int k = 0; k < 3; ++k) {
                const Vec3 probe = edges[e].a + (0.25 + 0.25 * k) * (edges[e].b - edges[e].a);
                if ((probe - x).norm() < 2 * band) ++near_count[e * 3 + k];
            }
        }
        EXPECT_TRUE(explained) << "crease sample at " << x.transpose() << " direction " << d.transpose()
                               << " is not near an edge of that direction";
    });
    EXPECT_GT(creases, 0u);
    EXPECT_LT(creases, samples / 4);
    for (size_t e = 0; e < edges.size(); ++e)
        for (int k = 0; k < 3; ++k)
            EXPECT_GT(near_count[e * 3 + k], 0) << "edge " << e << " has no crease sample near " << 0.25 + 0.25 * k;
    // The faces are flat: no principal direction anywhere, no anisotropy.
    for (size_t vi = 0; vi < set.views.size(); ++vi)
        for (size_t s = 0; s < features.anisotropy[vi].size(); ++s) {
            EXPECT_EQ(features.anisotropy[vi][s], 0.0f);
            EXPECT_EQ(features.principal_direction[vi][s].squaredNorm(), 0.0f);
        }
}

namespace {
// Cylinder side checks shared by the rendered-normal and estimated-normal runs; returns the fraction of side
// samples whose principal direction is within `tolerance_deg` of the circumference and anisotropy > 0.9.
double cylinder_side_quality(const RangeImageSet& set, const SurfaceFeatures& f, double radius, double height,
                             double tolerance_deg, size_t& side) {
    const double spacing = set.views[0].camera.pixel_spacing;
    size_t good = 0;
    side = 0;
    for_each_sample(set, [&](size_t vi, size_t s, const Vec3& x, const Vec3&) {
        const double rho = std::hypot(x.x(), x.y());
        if (std::abs(rho - radius) > 1e-4 || std::abs(x.z()) > height / 2 - 8 * spacing) return;  // side, off the rims
        // Only samples the atlas can use: seen within 60 degrees (grazing and exit samples have neighbours
        // too stretched to be depth-continuous, and no triangle is built on them).
        const Vec3 radial(x.x() / rho, x.y() / rho, 0.0);
        if (-radial.dot(set.views[vi].camera.forward()) < std::cos(60.0 * kDegree)) return;
        ++side;
        const Vec3 around = Vec3(-x.y(), x.x(), 0.0) / rho;
        const Vec3 d = f.principal_direction[vi][s].cast<double>();
        good += std::abs(d.dot(around)) > std::cos(tolerance_deg * kDegree) && f.anisotropy[vi][s] > 0.9f &&
                f.crease_direction[vi][s].squaredNorm() == 0.0f;
    });
    return side ? double(good) / double(side) : 0.0;
}
}  // namespace

TEST(SurfaceFeatures, CylinderSideCurvesAroundTheAxis) {
    const double radius = 0.6, height = 2.0;
    const RangeImageSet set = render(make_cylinder(radius, height));
    const SurfaceFeatures f = estimate_surface_features(set);
    size_t side = 0;
    EXPECT_EQ(cylinder_side_quality(set, f, radius, height, 3.0, side), 1.0);
    EXPECT_GT(side, 1000u);
}

TEST(SurfaceFeatures, CylinderWithEstimatedNormals) {
    const double radius = 0.6, height = 2.0;
    RangeImageSet set = render(make_cylinder(radius, height));
    for (auto& view : set.views) view.normal.clear();
    const SurfaceFeatures f = estimate_surface_features(set);
    size_t side = 0;
    // Measured 0.92: central differences of float depths are noisier than rendered normals, most of all
    // where one-sided differences are used (silhouettes).
    EXPECT_GT(cylinder_side_quality(set, f, radius, height, 5.0, side), 0.9);
    // The rims are still found as creases.
    size_t rim = 0;
    for (size_t vi = 0; vi < set.views.size(); ++vi)
        for (const Vec3f& d : f.crease_direction[vi]) rim += d.squaredNorm() > 0.0f;
    EXPECT_GT(rim, 100u);
}

TEST(SurfaceFeatures, SphereIsIsotropic) {
    const RangeImageSet set = render(make_sphere(1.0));
    const SurfaceFeatures f = estimate_surface_features(set);
    size_t samples = 0, with_direction = 0;
    for (size_t vi = 0; vi < set.views.size(); ++vi)
        for (size_t s = 0; s < f.anisotropy[vi].size(); ++s) {
            ++samples;
            EXPECT_LT(f.anisotropy[vi][s], 0.02f);
            EXPECT_EQ(f.crease_direction[vi][s].squaredNorm(), 0.0f);
            // Curved everywhere: a direction (any one will do), unit and tangent, except where the
            // neighbourhood is too thin to fit a shape operator (grazing strips at the silhouette).
            const Vec3f d = f.principal_direction[vi][s];
            if (d.squaredNorm() == 0.0f) continue;
            ++with_direction;
            EXPECT_NEAR(d.norm(), 1.0f, 1e-5f);
            EXPECT_NEAR(d.dot(set.views[vi].normal[s]), 0.0f, 1e-5f);
        }
    EXPECT_GT(samples, 10000u);
    EXPECT_GT(double(with_direction), 0.95 * double(samples));
}

TEST(SurfaceFeatures, RejectsBadOptionsByName) {
    const RangeImageSet set = render(make_sphere(1.0), 8);
    SurfaceFeatureOptions o;
    o.radius = 0;
    EXPECT_THROW(estimate_surface_features(set, o), InputError);
    o = {};
    o.crease_angle_deg = 0.0;
    try {
        estimate_surface_features(set, o);
        ADD_FAILURE();
    } catch (const InputError& e) {
        EXPECT_NE(std::string(e.what()).find("crease_angle_deg"), std::string::npos);
    }
    o = {};
    o.max_edge_stretch = 0.5;
    EXPECT_THROW(estimate_surface_features(set, o), InputError);
}
