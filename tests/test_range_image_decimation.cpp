// Decimation of range images much finer than the quads: kept samples lie exactly where they were (through
// the rescaled camera), orthographic and pinhole; images already near the target are left alone; and the
// shared single-view bunny scan (640 x 480, noisy) meshes as an open quad sheet in about a second.
#include <gtest/gtest.h>

#include <cmath>

#include "rangequad/acquire/acquire.h"
#include "rangequad/acquire/range_image_decimation.h"
#include "rangequad/core/error.h"
#include "rangequad/io/range_image_io.h"
#include "rangequad/pipeline/pipeline.h"
#include "rangequad/scene/csg_source.h"

using namespace rangequad;

namespace {

// Every sample of `small` at its pixel equals the sample of `big` at pixel (k u + k / 2, k v + k / 2).
void expect_same_points(const RangeView& big, const RangeView& small, int k) {
    size_t compared = 0;
    for (int v = 0; v < small.height(); ++v)
        for (int u = 0; u < small.width(); ++u) {
            const int bu = k * u + k / 2, bv = k * v + k / 2;
            ASSERT_EQ(small.hit_count(u, v), big.hit_count(bu, bv));
            for (int layer = 0; layer < small.hit_count(u, v); ++layer) {
                const size_t s = size_t(small.sample_index(u, v, layer)), b = size_t(big.sample_index(bu, bv, layer));
                EXPECT_LT((small.sample_point(u, v, s) - big.sample_point(bu, bv, b)).norm(), 1e-9);
                ++compared;
            }
        }
    EXPECT_GT(compared, 0u);
}

}  // namespace

TEST(RangeImageDecimation, KeptSamplesStayWhereTheyWereOrthographicAndPinhole) {
    CsgSource sphere(make_sphere(1.0), "sphere");
    AcquisitionOptions ao;
    ao.resolution = 120;
    ao.views = 6;
    const RangeImageSet exact = acquire_range_images(sphere, ao);
    const double spacing = exact.views[0].camera.pixel_spacing;
    DecimationReport rep;
    // 20 pixels per quad edge: factor 5.
    const RangeImageSet thin = decimate_range_images(exact, 20 * spacing, {}, &rep);
    ASSERT_EQ(rep.factor[0], 5);
    EXPECT_LT(rep.samples_after * 20, rep.samples_before);
    for (size_t v = 0; v < exact.views.size(); ++v) {
        thin.views[v].validate("decimated");
        expect_same_points(exact.views[v], thin.views[v], rep.factor[v]);
    }
    // 7 pixels per quad edge: left alone.
    decimate_range_images(exact, 7 * spacing, {}, &rep);
    EXPECT_EQ(rep.factor[0], 1);
    EXPECT_EQ(rep.samples_after, rep.samples_before);

    // A pinhole view of a tilted plane, 64 x 48, 1 unit in front: 100 px focal length, footprint 0.01.
    RangeView pin;
    pin.camera.projection = Projection::Pinhole;
    pin.camera.width = 64, pin.camera.height = 48;
    pin.camera.fx = pin.camera.fy = 100, pin.camera.cx = 31.5, pin.camera.cy = 23.5;
    RangeViewBuilder builder(pin.camera);
    for (int v = 0; v < 48; ++v)
        for (int u = 0; u < 64; ++u) {
            builder.begin_pixel(size_t(v) * 64 + size_t(u));
            builder.add_sample(float(1.0 + 0.002 * u));
        }
    RangeImageSet scan;
    scan.views.push_back(builder.finish(0, "plane"));
    const RangeImageSet thin_scan = decimate_range_images(scan, 0.18, {}, &rep);  // 17 px per quad at the median depth 1.06: factor 4
    ASSERT_EQ(rep.factor[0], 4);
    expect_same_points(scan.views[0], thin_scan.views[0], 4);
    EXPECT_THROW(decimate_range_images(scan, 0.0), InputError);
    DecimationOptions bad;
    bad.target_pixels_per_quad = 2;
    EXPECT_THROW(decimate_range_images(scan, 0.16, bad), InputError);
}

TEST(RangeImageDecimation, SharedBunnyScanMeshesAsAnOpenQuadSheet) {
    const RangeImageSet scan = read_range_images(std::string(RQ_SHARED_DATA_DIR) + "/range/bunny_scan.pfm");
    PipelineOptions po;
    po.param.target_quads = 300;
    po.check.require_closed = false;
    const MeshedAtlas m = mesh_range_images(scan, nullptr, po);
    EXPECT_GT(m.parametrized.decimation.factor[0], 3);  // about 28 pixels per quad edge before
    EXPECT_GT(m.parametrized.scan_smoothing.radius[0], 1);  // the scan is noisy
    const MeshReport& r = m.report;
    EXPECT_TRUE(r.validity.valid) << validity_summary(r);
    EXPECT_EQ(r.faces_by_size.size(), 1u);
    EXPECT_EQ(r.faces_by_size.count(4), 1u);
    EXPECT_EQ(r.boundary_loops, 1u);
    EXPECT_GT(r.faces, 150u);  // one view sees about two thirds of the bunny's 300 quads' area
    EXPECT_GT(r.good_corner_fraction, 0.8);
}
