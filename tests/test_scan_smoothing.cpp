// Plane-fit smoothing of noisy scans: a noisy rendering of a sphere, stripped of its normals as a scanner's
// depth image would be, comes out nearer the sphere with normals near the true ones; exact range images
// without normals, and images with normals, are left alone.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>

#include "rangequad/acquire/acquire.h"
#include "rangequad/acquire/scan_defects.h"
#include "rangequad/acquire/scan_smoothing.h"
#include "rangequad/scene/csg_source.h"

using namespace rangequad;

namespace {

struct SphereFit {
    double rms = 0;            // of |p| - 1 over the samples
    double median_turn_deg = 0;  // angle between the sample normals and the radial direction
};

SphereFit sphere_fit(const RangeImageSet& set) {
    double sum = 0;
    size_t n = 0;
    std::vector<double> turns;
    for (const RangeView& view : set.views)
        for (int v = 0; v < view.height(); ++v)
            for (int u = 0; u < view.width(); ++u) {
                const size_t px = size_t(v) * size_t(view.width()) + size_t(u);
                for (uint32_t s = view.sample_offset[px]; s < view.sample_offset[px + 1]; ++s) {
                    const Vec3 p = view.sample_point(u, v, s);
                    sum += (p.norm() - 1.0) * (p.norm() - 1.0);
                    ++n;
                    if (view.has_normals())
                        turns.push_back(std::acos(std::clamp(double(view.normal[s].cast<double>().dot(p.normalized())), -1.0, 1.0)) * 180 / M_PI);
                }
            }
    SphereFit f;
    f.rms = std::sqrt(sum / double(n));
    if (!turns.empty()) {
        std::nth_element(turns.begin(), turns.begin() + turns.size() / 2, turns.end());
        f.median_turn_deg = turns[turns.size() / 2];
    }
    return f;
}

RangeImageSet without_normals(RangeImageSet set) {
    for (RangeView& v : set.views) v.normal.clear();
    return set;
}

}  // namespace

TEST(ScanSmoothing, NoisySphereScanComesOutNearerTheSphereWithTrueNormals) {
    CsgSource sphere(make_sphere(1.0), "sphere");
    AcquisitionOptions ao;
    ao.resolution = 96;
    ao.views = 6;
    const RangeImageSet exact = acquire_range_images(sphere, ao);
    ScanDefectOptions noise;
    noise.depth_noise = 0.5;  // pixel spacings
    const RangeImageSet noisy = without_normals(simulate_scan_defects(exact, noise));
    ScanSmoothingReport rep;
    const RangeImageSet smoothed = smooth_scan_views(noisy, {}, &rep);
    const SphereFit before = sphere_fit(noisy), after = sphere_fit(smoothed);
    std::printf("radius %d, rms %.4f -> %.4f of the radius, normals %.2f deg from radial (median)\n", rep.radius[0],
                before.rms, after.rms, after.median_turn_deg);
    EXPECT_EQ(rep.smoothed_views, exact.views.size());
    EXPECT_GT(rep.radius[0], 1);
    EXPECT_LT(after.rms, 0.5 * before.rms);
    ASSERT_TRUE(smoothed.views[0].has_normals());
    EXPECT_LT(after.median_turn_deg, 3.0);
    for (const RangeView& v : smoothed.views) v.validate("smoothed");

    // Exact depths without normals: radius 1, nothing moved.
    const RangeImageSet clean = without_normals(exact);
    const RangeImageSet same = smooth_scan_views(clean, {}, &rep);
    EXPECT_EQ(rep.smoothed_views, 0u);
    EXPECT_EQ(rep.radius[0], 1);
    EXPECT_EQ(same.views[0].depth, clean.views[0].depth);
    EXPECT_FALSE(same.views[0].has_normals());
    // With normals: not looked at.
    smooth_scan_views(simulate_scan_defects(exact, noise), {}, &rep);
    EXPECT_EQ(rep.radius[0], 0);
    EXPECT_EQ(rep.smoothed_views, 0u);
}
