// The CSG source against analytic surfaces: hits on the exact surface, normals, every crossing found.
#include <gtest/gtest.h>

#include "test_helpers.h"

#include <cmath>
#include <array>
#include <random>

#include "rangequad/core/error.h"
#include "rangequad/scene/csg_source.h"

using namespace rangequad;
using rangequad::test::translation;

namespace {

constexpr double kPi = 3.14159265358979323846;

// Random rays aimed at points of the box, from outside it.
std::vector<Ray> random_rays(const Box3& box, int n, unsigned seed) {
    std::mt19937 rng(seed);
    std::uniform_real_distribution<double> u(0.0, 1.0);
    std::vector<Ray> rays;
    const Vec3 c = box.center();
    const double r = box.diagonal().norm();
    for (int i = 0; i < n; ++i) {
        const double z = 2 * u(rng) - 1, phi = 2 * kPi * u(rng);
        const Vec3 d(std::sqrt(1 - z * z) * std::cos(phi), std::sqrt(1 - z * z) * std::sin(phi), z);
        const Vec3 target = box.min() + box.sizes().cwiseProduct(Vec3(u(rng), u(rng), u(rng)));
        rays.push_back({target - d * 2 * r, d});
        (void)c;
    }
    return rays;
}

double angle_deg(const Vec3& a, const Vec3& b) { return std::acos(std::clamp(a.normalized().dot(b.normalized()), -1.0, 1.0)) * 180 / kPi; }

}  // namespace

TEST(CsgSource, SphereHitsLieOnTheSurfaceWithRadialNormals) {
    const Vec3 c(0.3, -0.2, 0.1);
    CsgSource src(make_transform(make_sphere(0.8), translation(c)), "sphere");
    const double tol = 1e-4 * src.bounds().diagonal().norm();
    std::vector<RayHit> hits;
    int total = 0;
    for (const Ray& r : random_rays(src.bounds(), 2000, 1)) {
        src.intersect_all(r, 0.0, 1e3, hits);
        // A line meets a sphere in 0 or 2 points (tangent rays have probability zero).
        ASSERT_TRUE(hits.size() == 0 || hits.size() == 2) << hits.size();
        // Against the closed-form ray-sphere intersection.
        const Vec3 oc = r.origin - c;
        const double b = oc.dot(r.direction), disc = b * b - (oc.squaredNorm() - 0.64);
        if (hits.size() == 2) {
            ASSERT_GT(disc, 0.0);
            EXPECT_NEAR(hits[0].t, -b - std::sqrt(disc), tol);
            EXPECT_NEAR(hits[1].t, -b + std::sqrt(disc), tol);
        }
        for (const auto& h : hits) {
            const Vec3 p = r.at(h.t);
            EXPECT_NEAR((p - c).norm(), 0.8, tol);
            EXPECT_LT(angle_deg(h.normal, p - c), 1.0);
        }
        total += int(hits.size());
    }
    EXPECT_GT(total, 1000);
}

TEST(CsgSource, TorusHitsLieOnTheSurface) {
    CsgSource src(make_torus(1.0, 0.3), "torus");
    const double tol = 1e-4 * src.bounds().diagonal().norm();
    std::vector<RayHit> hits;
    int four = 0;
    for (const Ray& r : random_rays(src.bounds(), 3000, 2)) {
        src.intersect_all(r, 0.0, 1e3, hits);
        ASSERT_EQ(hits.size() % 2, 0u);
        four += hits.size() == 4;
        for (const auto& h : hits) {
            const Vec3 p = r.at(h.t);
            const double rho = std::hypot(p.x(), p.y());
            const Vec3 ring(p.x() / rho, p.y() / rho, 0.0);
            const Vec3 q = p - ring;  // from the tube's centre circle
            EXPECT_NEAR(q.norm(), 0.3, tol);
            EXPECT_LT(angle_deg(h.normal, q), 1.0);
        }
    }
    EXPECT_GT(four, 50);  // lines through the hole cross the tube twice
}

TEST(CsgSource, BoxMinusSphereHitsLieOnTheRightPieces) {
    CsgSource src(make_difference({make_box(Vec3(2, 2, 2)), make_sphere(1.2)}), "box-sphere");
    const double tol = 1e-4 * src.bounds().diagonal().norm();
    std::vector<RayHit> hits;
    int on_sphere = 0, on_box = 0;
    for (const Ray& r : random_rays(src.bounds(), 3000, 3)) {
        src.intersect_all(r, 0.0, 1e3, hits);
        ASSERT_EQ(hits.size() % 2, 0u);
        for (const auto& h : hits) {
            const Vec3 p = r.at(h.t);
            const double box_d = (p.cwiseAbs() - Vec3::Ones()).maxCoeff();  // exact on the faces
            const double sph_d = p.norm() - 1.2;
            // On the boundary of box \ sphere: on a face outside the sphere, or on the sphere inside the box.
            const bool face = std::abs(box_d) < tol && sph_d > -tol;
            const bool cavity = std::abs(sph_d) < tol && box_d < tol;
            ASSERT_TRUE(face || cavity) << p.transpose();
            if (face && cavity) continue;  // on the intersection curve: the normal is not unique
            if (face) {
                int axis;
                p.cwiseAbs().maxCoeff(&axis);
                if ((p.cwiseAbs() - Vec3::Ones()).cwiseAbs().minCoeff() < tol &&
                    std::abs(std::abs(p[(axis + 1) % 3]) - 1) < 1e-3)
                    continue;  // near a box edge
                Vec3 n = Vec3::Zero();
                n[axis] = p[axis] > 0 ? 1 : -1;
                EXPECT_LT(angle_deg(h.normal, n), 1.0);
                ++on_box;
            } else {
                EXPECT_LT(angle_deg(h.normal, -p), 1.0);  // out of the solid = into the cavity
                ++on_sphere;
            }
        }
    }
    EXPECT_GT(on_sphere, 100);
    EXPECT_GT(on_box, 100);
}

TEST(CsgSource, HollowSphereDiameterGivesFourAlternatingHits) {
    CsgSource src(make_difference({make_sphere(1.0), make_sphere(0.6)}), "shell");
    std::vector<RayHit> hits;
    const Ray r{Vec3(-3, 0, 0), Vec3(1, 0, 0)};
    src.intersect_all(r, 0.0, 10.0, hits);
    ASSERT_EQ(hits.size(), 4u);
    const double expected[4] = {2.0, 2.4, 3.6, 4.0};
    for (int k = 0; k < 4; ++k) {
        EXPECT_NEAR(hits[k].t, expected[k], 1e-8);
        EXPECT_EQ(hits[k].normal.dot(r.direction) < 0, k % 2 == 0) << k;
    }
}

TEST(CsgSource, ThinWallAndNonUniformScaleAndSmoothUnion) {
    // A wall 1e-4 thick inside a scene 2 units across: both faces are found.
    CsgSource wall(make_union({make_box(Vec3(2, 2, 1e-4)), make_transform(make_sphere(0.1), translation(Vec3(0, 0, 0.8)))}),
                   "wall");
    std::vector<RayHit> hits;
    wall.intersect_all({Vec3(0.3, 0.2, -2), Vec3(0, 0, 1)}, 0.0, 10.0, hits);
    ASSERT_EQ(hits.size(), 2u);
    EXPECT_NEAR(hits[1].t - hits[0].t, 1e-4, 1e-8);
    // Oblique, too.
    wall.intersect_all({Vec3(-1.5, 0.2, -1.5), Vec3(1, 0, 1).normalized()}, 0.0, 10.0, hits);
    ASSERT_EQ(hits.size(), 2u);

    // A sphere squashed by a non-uniform scale is an ellipsoid: hits satisfy its implicit equation.
    Mat4 s = Mat4::Identity();
    s.diagonal() << 3.0, 1.0, 0.2, 1.0;
    CsgSource ellipsoid(make_transform(make_sphere(1.0), s), "ellipsoid");
    const double tol = 1e-4 * ellipsoid.bounds().diagonal().norm();
    int n = 0;
    for (const Ray& r : random_rays(ellipsoid.bounds(), 1000, 4)) {
        ellipsoid.intersect_all(r, 0.0, 100.0, hits);
        ASSERT_TRUE(hits.size() == 0 || hits.size() == 2);
        for (const auto& h : hits) {
            const Vec3 p = r.at(h.t);
            const Vec3 q(p.x() / 3.0, p.y(), p.z() / 0.2);
            // Distance to the surface is about |implicit| / |gradient of implicit|.
            const Vec3 grad(2 * p.x() / 9.0, 2 * p.y(), 2 * p.z() / 0.04);
            EXPECT_LT(std::abs(q.squaredNorm() - 1.0) / grad.norm(), tol);
            EXPECT_LT(angle_deg(h.normal, grad), 1.0);
            ++n;
        }
    }
    EXPECT_GT(n, 200);

    // Smooth union of two spheres: the blend is a single closed surface, hits come in pairs, and the
    // blended neck is fuller than the plain union's.
    auto a = make_transform(make_sphere(0.5), translation(Vec3(-0.45, 0, 0)));
    auto b = make_transform(make_sphere(0.5), translation(Vec3(0.45, 0, 0)));
    CsgSource blob(make_smooth_union({a, b}, 0.3), "blob");
    CsgSource plain(make_union({a, b}), "plain");
    blob.intersect_all({Vec3(0, 0, -3), Vec3(0, 0, 1)}, 0.0, 10.0, hits);
    ASSERT_EQ(hits.size(), 2u);
    const double blob_neck = hits[1].t - hits[0].t;
    plain.intersect_all({Vec3(0, 0, -3), Vec3(0, 0, 1)}, 0.0, 10.0, hits);
    ASSERT_EQ(hits.size(), 2u);
    EXPECT_GT(blob_neck, hits[1].t - hits[0].t + 0.01);
}

TEST(CsgSource, PrimitivesAreExactDistances) {
    // Sample points and compare each primitive's value with a brute-force distance to its surface.
    std::mt19937 rng(5);
    std::uniform_real_distribution<double> u(-2.0, 2.0);
    const SdfNodePtr cone = make_cone(1.0, 0.3, 1.5);
    // The frustum's distance is a distance in its meridian half-plane to the outline: bottom edge, slanted
    // side, top edge, sampled densely here.
    std::vector<std::array<double, 2>> outline;
    const int n = 20000;
    for (int i = 0; i <= n; ++i) {
        const double s = double(i) / n;
        outline.push_back({s * 1.0, -0.75});
        outline.push_back({1.0 + (0.3 - 1.0) * s, -0.75 + 1.5 * s});
        outline.push_back({s * 0.3, 0.75});
    }
    for (int i = 0; i < 300; ++i) {
        const Vec3 p(u(rng), u(rng), u(rng));
        const double rho = std::hypot(p.x(), p.y());
        double best = 1e9;
        for (const auto& q : outline) best = std::min(best, std::hypot(rho - q[0], p.z() - q[1]));
        const bool inside = std::abs(p.z()) <= 0.75 && rho <= 1.0 + (0.3 - 1.0) * (p.z() + 0.75) / 1.5;
        EXPECT_NEAR(cone->evaluate(p), inside ? -best : best, 1e-3) << p.transpose();
    }
    // Rounded box: the value at a corner direction is the distance to the rounding sphere.
    const SdfNodePtr rb = make_rounded_box(Vec3(2, 2, 2), 0.25);
    const Vec3 p(2, 2, 2);
    EXPECT_NEAR(rb->evaluate(p), (p - Vec3(0.75, 0.75, 0.75)).norm() - 0.25, 1e-12);
    EXPECT_TRUE(rb->exact());
    EXPECT_FALSE(make_difference({make_box(Vec3(1, 1, 1)), make_sphere(0.6)})->exact());
}

TEST(CsgSource, ClosestPointLandsOnTheSurface) {
    CsgSource src(make_difference({make_box(Vec3(2, 2, 2)), make_sphere(1.2)}), "box-sphere");
    std::mt19937 rng(6);
    std::uniform_real_distribution<double> u(-1.5, 1.5);
    for (int i = 0; i < 500; ++i) {
        const Vec3 q = src.closest_point(Vec3(u(rng), u(rng), u(rng)));
        EXPECT_LT(std::abs(src.signed_distance(q)), 1e-7);
    }
}

TEST(CsgSource, RejectsUnboundedAndInvalidSolids) {
    EXPECT_THROW(CsgSource(make_half_space(Vec3(0, 0, 1), 0.0), "h"), InputError);
    EXPECT_THROW(make_sphere(-1.0), InputError);
    EXPECT_THROW(make_rounded_box(Vec3(1, 1, 1), 0.8), InputError);
    Mat4 singular = Mat4::Identity();
    singular(2, 2) = 0.0;
    EXPECT_THROW(make_transform(make_sphere(1), singular), InputError);
}
