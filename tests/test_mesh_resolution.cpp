// The resolution `rangequad mesh --method auto` renders at, with the parametrization's sample budget: checked
// against the analytic area and sample count of a unit sphere, and end to end on a small sphere.
#include <gtest/gtest.h>

#include <cmath>

#include "rangequad/acquire/acquire.h"
#include "rangequad/param/parametrization.h"
#include "rangequad/pipeline/mesh_resolution.h"
#include "rangequad/pipeline/pipeline.h"
#include "rangequad/pipeline/quad_mesher.h"
#include "rangequad/scene/csg_source.h"

using namespace rangequad;

// 26 orthographic views of a closed surface of area A at pixel spacing s see about 26 A / (2 s^2) samples:
// a view's rays cross the surface A / 2 times per unit of image area on average over directions (Cauchy:
// a convex body's mean shadow is A / 4, each ray through it crosses twice).
TEST(MeshResolution, ExpectedSamplesFollowThePixelArea) {
    const Box3 cube(Vec3(-1, -1, -1), Vec3(1, 1, 1));
    const double s = 2.0 * 1.1 / 100.0;  // 101 px across 2 units plus 5 % margins each side
    EXPECT_NEAR(expected_sample_count(cube, 0.05, 26, 101, 4.0 * M_PI), 26.0 * 4.0 * M_PI / (2.0 * s * s), 1e-6);
    EXPECT_EQ(expected_sample_count(Box3(), 0.05, 26, 101, 1.0), 0.0);
}

// The default 3000 quads of a unit sphere with a budget of 500k samples (--max-param-samples 500000): 4 pixels
// per quad edge would give about 624k samples, over it; 3.3 gives about 430k, within it, so auto
// parametrizes instead of falling back to voxel quads. The
// rendering confirms the count and that the parametrization's 3-pixel floor is kept with room to spare.
TEST(MeshResolution, TheDefaultQuadsOfASphereFitTheParametrizationAtCloserPixels) {
    constexpr size_t kBudget = 500000;
    const CsgSource sphere(make_sphere(1.0), "sphere");
    const AcquisitionOptions ao;
    const double h = std::sqrt(4.0 * M_PI / kDefaultTargetQuads);
    const MeshResolution m = resolution_for_mesh(sphere, ao, 0.0, kDefaultTargetQuads, kBudget);
    EXPECT_EQ(m.pixels_per_quad, kTightPixelsPerQuad);
    EXPECT_NEAR(m.quads.resolution, 2.2 / (h / kTightPixelsPerQuad) + 1.0, 2.0);
    const double s = 2.2 / (m.quads.resolution - 1);
    EXPECT_NEAR(m.expected_samples, 26.0 * 4.0 * M_PI / (2.0 * s * s), 0.05 * m.expected_samples);
    EXPECT_LE(m.expected_samples, double(kBudget));

    AcquisitionOptions at = ao;
    at.resolution = m.quads.resolution;
    AcquisitionReport rep;
    const RangeImageSet set = acquire_range_images(sphere, at, &rep);
    EXPECT_LE(set.sample_count(), kBudget);  // the gate of mesh_quads lets it through
    EXPECT_NEAR(double(set.sample_count()), m.expected_samples, 0.03 * m.expected_samples);
    // The parametrization refuses quads under min_pixels_per_quad spacings; its quad size may come out a few
    // percent under h (its own area estimate).
    EXPECT_GT(h, 1.05 * ParamOptions{}.min_pixels_per_quad * rep.pixel_spacing);
}

TEST(MeshResolution, FourPixelsPerQuadEdgeUnlessTheBudgetNeedsFewer) {
    const CsgSource sphere(make_sphere(1.0), "sphere");
    const AcquisitionOptions ao;
    const int four = resolution_for_quads(sphere, ao, 0.0, 3000.0).resolution;
    for (size_t budget : {size_t(0), size_t(10000000), size_t(1000)}) {  // no budget, 4 px fits, nothing fits
        const MeshResolution m = resolution_for_mesh(sphere, ao, 0.0, 3000.0, budget);
        EXPECT_EQ(m.pixels_per_quad, kPixelsPerQuad) << budget;
        EXPECT_EQ(m.quads.resolution, four) << budget;
    }
}

// End to end, small: a sphere at 300 quads through mesh_quads in auto mode with the default budget comes out
// of the parametrization (not voxel quads), valid, of genus 0, near the count asked for.
TEST(MeshResolution, AutoMeshesASphereByTheParametrization) {
    const CsgSource sphere(make_sphere(1.0), "sphere");
    AcquisitionOptions ao;
    ao.resolution = resolution_for_mesh(sphere, ao, 0.0, 300.0, kDefaultMaxParamSamples).quads.resolution;
    const RangeImageSet set = acquire_range_images(sphere, ao);
    PipelineOptions po;
    po.param.target_quads = 300.0;
    po.max_param_samples = kDefaultMaxParamSamples;
    const QuadMeshResult r = mesh_quads(set, &sphere, po, MeshMethod::Auto);
    EXPECT_EQ(r.method_used, MeshMethod::Parametrization) << r.fallback_reason;
    EXPECT_TRUE(r.report.validity.valid);
    ASSERT_EQ(r.report.components.size(), 1u);
    EXPECT_EQ(r.report.components[0].genus, 0);
    EXPECT_NEAR(double(r.report.faces), 300.0, 0.2 * 300.0);
}
