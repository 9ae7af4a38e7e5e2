// Acquisition against analytic truth: all hits recorded, coverage of the true surface, determinism.
#include <gtest/gtest.h>

#include "test_helpers.h"

#include <cmath>
#include <random>
#include <unordered_map>

#include <tbb/global_control.h>

#include "rangequad/acquire/acquire.h"
#include "rangequad/core/error.h"
#include "rangequad/scene/csg_source.h"

using namespace rangequad;
using rangequad::test::translation;

namespace {

// Points of a view set, hashed in cells of `cell` for nearest-neighbour queries.
class PointGrid {
public:
    PointGrid(const RangeImageSet& set, double cell) : cell_(cell) {
        for (const auto& view : set.views)
            for (int v = 0; v < view.height(); ++v)
                for (int u = 0; u < view.width(); ++u) {
                    const size_t p = size_t(v) * view.width() + u;
                    for (uint32_t s = view.sample_offset[p]; s < view.sample_offset[p + 1]; ++s) {
                        const Vec3 x = view.sample_point(u, v, s);
                        cells_[key(x)].push_back(x);
                    }
                }
    }
    double nearest(const Vec3& x) const {
        double best = 1e300;
        const Eigen::Vector3i c = (x / cell_).array().floor().cast<int>();
        for (int i = -1; i <= 1; ++i)
            for (int j = -1; j <= 1; ++j)
                for (int k = -1; k <= 1; ++k) {
                    auto it = cells_.find(hash(c + Eigen::Vector3i(i, j, k)));
                    if (it == cells_.end()) continue;
                    for (const auto& y : it->second) best = std::min(best, (x - y).norm());
                }
        return best;
    }

private:
    static int64_t hash(const Eigen::Vector3i& c) { return (int64_t(c.x()) * 73856093) ^ (int64_t(c.y()) * 19349663) ^ (int64_t(c.z()) * 83492791); }
    int64_t key(const Vec3& x) const { return hash((x / cell_).array().floor().cast<int>()); }
    double cell_;
    std::unordered_map<int64_t, std::vector<Vec3>> cells_;
};

}  // namespace

TEST(Acquire, TwentySixDirectionsCoverTheSphereWithin28Degrees) {
    const auto dirs = view_directions(26);
    ASSERT_EQ(dirs.size(), 26u);
    std::mt19937 rng(1);
    std::normal_distribution<double> g;
    double worst = 0;
    for (int i = 0; i < 20000; ++i) {
        const Vec3 n = Vec3(g(rng), g(rng), g(rng)).normalized();
        double best = 0;
        for (const auto& d : dirs) best = std::max(best, std::abs(n.dot(d)));
        worst = std::max(worst, std::acos(best) * 180 / 3.14159265358979);
    }
    EXPECT_LT(worst, 28.0);  // the paper's "never exceeds 28 degrees" (with views used both ways)
    EXPECT_GT(worst, 25.0);
    EXPECT_EQ(view_directions(7).size(), 7u);
}

TEST(Acquire, CameraRaysStartInFrontOfTheBoundsAndCoverThem) {
    const Box3 b(Vec3(-1, -2, -0.5), Vec3(3, 1, 0.5));
    AcquisitionOptions o;
    o.resolution = 50;
    for (const auto& d : view_directions(26)) {
        const Camera cam = orthographic_view_camera(b, d, o);
        EXPECT_NO_THROW(cam.validate("test"));
        for (int c = 0; c < 8; ++c) {
            double u, v, depth;
            cam.project(b.corner(Box3::CornerType(c)), u, v, depth);
            EXPECT_GT(u, 0);
            EXPECT_LT(u, cam.width - 1);
            EXPECT_GT(v, 0);
            EXPECT_LT(v, cam.height - 1);
            EXPECT_GT(depth, 0);
        }
        EXPECT_NEAR(cam.pixel_spacing, 4.0 * 1.1 / 49, 1e-12);
    }
}

TEST(Acquire, HitsLieOnTheSurfaceAndHollowSphereHasFourLayers) {
    CsgSource shell(make_difference({make_sphere(1.0), make_sphere(0.6)}), "shell");
    AcquisitionOptions o;
    o.resolution = 41;
    AcquisitionReport rep;
    const RangeImageSet set = acquire_range_images(shell, o, &rep);
    ASSERT_EQ(set.views.size(), 26u);
    EXPECT_EQ(rep.unpaired_rays, 0u);
    const double tol = 1e-4 * shell.bounds().diagonal().norm();
    for (const auto& view : set.views) {
        EXPECT_EQ(view.layer_count(), 4);
        EXPECT_NO_THROW(view.validate("view"));
        // The pixel through the centre sees both spheres twice.
        const int uc = view.width() / 2, vc = view.height() / 2;
        ASSERT_EQ(view.hit_count(uc, vc), 4);
        for (int v = 0; v < view.height(); ++v)
            for (int u = 0; u < view.width(); ++u) {
                const size_t p = size_t(v) * view.width() + u;
                for (uint32_t s = view.sample_offset[p]; s < view.sample_offset[p + 1]; ++s) {
                    const Vec3 x = view.sample_point(u, v, s);
                    const double r = x.norm();
                    const double err = std::min(std::abs(r - 1.0), std::abs(r - 0.6));
                    ASSERT_LT(err, tol);
                    const Vec3 n = view.normal[s].cast<double>();
                    const Vec3 expected = std::abs(r - 1.0) < std::abs(r - 0.6) ? Vec3(x / r) : Vec3(-x / r);
                    ASSERT_GT(n.dot(expected), std::cos(1.0 * 3.14159265 / 180));
                }
            }
    }
}

TEST(Acquire, ThinWallOfATenthPixelIsHitOnBothFaces) {
    AcquisitionOptions o;
    o.resolution = 64;
    const double spacing = 2.0 * (1.0 + 2 * o.margin) / (o.resolution - 1);
    const double w = 0.1 * spacing;
    CsgSource wall(make_box(Vec3(2.0, 1.5, w)), "wall");
    const RangeImageSet set = acquire_range_images(wall, o);
    for (const auto& view : set.views) {
        const Vec3 d = view.camera.forward();
        if (std::abs(d.z()) < 0.5) continue;  // nearly edge-on views see the rim only
        size_t covered = 0, doubled = 0;
        for (size_t p = 0; p < view.pixel_count(); ++p) {
            const uint32_t n = view.sample_offset[p + 1] - view.sample_offset[p];
            covered += n > 0;
            doubled += n == 2;
        }
        EXPECT_GT(covered, 100u);
        EXPECT_EQ(doubled, covered) << view.name;
    }
}

TEST(Acquire, EveryPointOfTheTrueSurfaceIsNearAHit) {
    // Torus unioned with a box minus a sphere: curved, flat, concave and convex pieces.
    CsgSource src(make_union({make_torus(1.0, 0.3),
                              make_transform(make_difference({make_box(Vec3(1, 1, 1)), make_sphere(0.6)}),
                                             translation(Vec3(0, 0, 1.2)))}),
                  "coverage");
    AcquisitionOptions o;
    o.resolution = 60;
    AcquisitionReport rep;
    const RangeImageSet set = acquire_range_images(src, o, &rep);
    const double spacing = rep.pixel_spacing;
    PointGrid grid(set, 2 * spacing);
    std::mt19937 rng(7);
    const Box3 b = src.bounds();
    std::uniform_real_distribution<double> ux(b.min().x(), b.max().x()), uy(b.min().y(), b.max().y()),
        uz(b.min().z(), b.max().z());
    int tested = 0;
    double worst = 0;
    for (int i = 0; i < 6000; ++i) {
        const Vec3 q = src.closest_point(Vec3(ux(rng), uy(rng), uz(rng)));
        if (std::abs(src.signed_distance(q)) > 1e-9) continue;
        worst = std::max(worst, grid.nearest(q));
        ++tested;
    }
    EXPECT_GT(tested, 5000);
    EXPECT_LT(worst, 1.5 * spacing);
}

TEST(Acquire, OutputDoesNotDependOnTheThreadCount) {
    CsgSource src(make_difference({make_rounded_box(Vec3(2, 1, 1), 0.1), make_cylinder(0.3, 3.0)}), "part");
    AcquisitionOptions o;
    o.resolution = 48;
    RangeImageSet one, two;
    {
        tbb::global_control c(tbb::global_control::max_allowed_parallelism, 1);
        one = acquire_range_images(src, o);
    }
    {
        tbb::global_control c(tbb::global_control::max_allowed_parallelism, 2);
        two = acquire_range_images(src, o);
    }
    ASSERT_EQ(one.views.size(), two.views.size());
    for (size_t i = 0; i < one.views.size(); ++i) {
        EXPECT_EQ(one.views[i].sample_offset, two.views[i].sample_offset);
        EXPECT_EQ(one.views[i].depth, two.views[i].depth);
        EXPECT_TRUE(one.views[i].normal == two.views[i].normal);
    }
}

TEST(Acquire, RejectsBadOptions) {
    CsgSource src(make_sphere(1.0), "s");
    AcquisitionOptions o;
    o.resolution = 1;
    EXPECT_THROW(acquire_range_images(src, o), InputError);
    o = {};
    o.views = 0;
    EXPECT_THROW(acquire_range_images(src, o), InputError);
}

// Cauchy-Crofton against the exact areas: a sphere and a torus (isotropic enough for any view set), a cube
// (the worst case for 26 views: its faces are seen square-on by only 6 of them), and a hollow sphere, whose
// inner face counts too (every hit is recorded).
TEST(Acquire, SurfaceAreaEstimateMatchesExactAreas) {
    struct Case {
        SdfNodePtr solid;
        double area, tolerance;
    };
    const double pi = 3.14159265358979323846;
    const Case cases[] = {{make_sphere(1.0), 4.0 * pi, 0.02},
                          {make_torus(1.0, 0.3), 4.0 * pi * pi * 0.3, 0.03},
                          {make_box(Vec3(1, 1, 1)), 6.0, 0.08},
                          {make_difference({make_sphere(1.0), make_sphere(0.5)}), 4.0 * pi * 1.25, 0.02}};
    for (const Case& c : cases) {
        CsgSource src(c.solid, "solid");
        AcquisitionOptions o;
        o.resolution = 64;
        const double area = estimate_surface_area(acquire_range_images(src, o));
        EXPECT_NEAR(area / c.area, 1.0, c.tolerance) << "exact " << c.area << ", estimated " << area;
    }
}

TEST(Acquire, ResolutionForPixelSpacingGivesThatSpacing) {
    CsgSource src(make_sphere(1.0), "s");
    for (double spacing : {0.5, 0.05, 0.0123}) {
        AcquisitionOptions o;
        o.resolution = resolution_for_pixel_spacing(src.bounds(), spacing, o.margin);
        const double got = orthographic_view_camera(src.bounds(), Vec3::UnitX(), o).pixel_spacing;
        EXPECT_LE(got, spacing * (1 + 1e-12));
        o.resolution -= 1;
        EXPECT_GT(orthographic_view_camera(src.bounds(), Vec3::UnitX(), o).pixel_spacing, spacing);
    }
}
