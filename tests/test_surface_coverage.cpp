// Coverage of the seen surface by quads (surface_coverage.h) against analytic areas: a flat unit square seen by
// range images, covered by a grid of quads that is whole, cut in half, or has a hole in its middle; and the
// pipeline's requirement on open meshes. Also the scale invariance of the cross-field's alignment: the same
// faceted open sheet in units a thousand times apart gets the same field (it once got dozens of
// singularities in the large units and a singular parametrization).
#include <gtest/gtest.h>

#include <cmath>

#include "rangequad/acquire/acquire.h"
#include "rangequad/atlas/atlas.h"
#include "rangequad/core/error.h"
#include "rangequad/field/atlas_field.h"
#include "rangequad/pipeline/pipeline.h"
#include "broken_meshes.h"
#include "rangequad/quad/surface_coverage.h"
#include "rangequad/scene/winding_source.h"

using namespace rangequad;
using rangequad::test::sheet;

namespace {


RangeImageSet images_of(const TriangleMesh& mesh, int resolution, std::unique_ptr<SceneSource>* keep = nullptr) {
    MeshRepairOptions repair;
    repair.open = true;
    RepairedMesh source = make_repaired_mesh_source(mesh, repair, {}, "sheet");
    AcquisitionOptions ao;
    ao.resolution = resolution;
    RangeImageSet set = acquire_range_images(*source.source, ao);
    if (keep) *keep = std::move(source.source);
    return set;
}

// Quads of size h over [0, 1]^2 at z = 0, the cells (i, j) for which keep(i, j) holds.
template <class Keep>
PolyMesh quad_grid(int n, Keep keep) {
    PolyMesh m;
    for (int j = 0; j <= n; ++j)
        for (int i = 0; i <= n; ++i) m.positions.push_back(Vec3(double(i) / n, double(j) / n, 0.0));
    auto id = [&](int i, int j) { return uint32_t(j * (n + 1) + i); };
    for (int j = 0; j < n; ++j)
        for (int i = 0; i < n; ++i)
            if (keep(i, j)) m.add_face({id(i, j), id(i + 1, j), id(i + 1, j + 1), id(i, j + 1)});
    return m;
}

}  // namespace

TEST(SurfaceCoverage, FlatSquareWholeHalfAndHoledAgainstTheirAreas) {
    const RangeImageSet set = images_of(sheet(1.0, 4), 64);
    const Atlas atlas = build_atlas(set);
    const int n = 20;
    const double h = 1.0 / n;
    SurfaceCoverageOptions o;
    o.boundary_reach = 0.0;  // faces only: the covered area is then the faces' grown by the tolerance

    std::vector<float> fp(atlas.triangle_footprint.begin(), atlas.triangle_footprint.end());
    std::nth_element(fp.begin(), fp.begin() + long(fp.size() / 2), fp.end());
    const double footprint = double(fp[fp.size() / 2]);

    const SurfaceCoverage whole = measure_surface_coverage(atlas, quad_grid(n, [](int, int) { return true; }), h, o);
    // The atlas sees the square (its energy weights count the overlaps of the views once) but for a rim of
    // up to a pixel, where the grid's triangles stop at the last pixel centre inside.
    EXPECT_NEAR(whole.seen_area, 1.0 - 2.0 * footprint, 2.0 * footprint);
    EXPECT_NEAR(whole.mesh_area, 1.0, 1e-12);
    EXPECT_GT(whole.fraction, 0.99);

    // x < 1/2 kept: covered is [0, 1/2 + tol] x [0, 1].
    const SurfaceCoverage half = measure_surface_coverage(atlas, quad_grid(n, [&](int i, int) { return i < n / 2; }), h, o);
    EXPECT_NEAR(half.tolerance, o.quad_tolerance * h + footprint, 1e-9);
    EXPECT_NEAR(half.fraction, 0.5 + half.tolerance, 2.0 * footprint);
    ASSERT_FALSE(half.largest_uncovered.empty());
    EXPECT_GT(half.largest_uncovered[0].position.x(), 0.5);
    EXPECT_NEAR(half.largest_uncovered[0].area, (0.5 - half.tolerance) * half.seen_area, 0.03);

    // A hole of 8 x 8 quads in the middle: uncovered (0.4 - 2 tol)^2, one region, at the middle.
    auto outside_hole = [&](int i, int j) { return !(i >= 6 && i < 14 && j >= 6 && j < 14); };
    const SurfaceCoverage holed = measure_surface_coverage(atlas, quad_grid(n, outside_hole), h, o);
    const double hole = std::pow(0.4 - 2.0 * holed.tolerance, 2.0);
    EXPECT_NEAR(1.0 - holed.fraction, hole, 0.02);
    ASSERT_EQ(holed.uncovered_regions, 1u);
    EXPECT_NEAR(holed.largest_uncovered[0].position.x(), 0.5, 0.05);
    EXPECT_NEAR(holed.largest_uncovered[0].position.y(), 0.5, 0.05);

    // The boundary band: a hole's rim within one quad counts as covered, the half square gains one quad.
    SurfaceCoverageOptions band;
    band.boundary_reach = 1.0;
    const SurfaceCoverage half_band = measure_surface_coverage(atlas, quad_grid(n, [&](int i, int) { return i < n / 2; }), h, band);
    EXPECT_NEAR(half_band.fraction, 0.5 + h, 2.0 * footprint);
    EXPECT_NEAR(half_band.boundary_band_area, h - half_band.tolerance, 2.0 * footprint);

    // A face tilted past max_normal_angle_deg covers nothing (a face across a crease).
    PolyMesh wall;
    wall.positions = {Vec3(0, 0.5, -0.5), Vec3(1, 0.5, -0.5), Vec3(1, 0.5, 0.5), Vec3(0, 0.5, 0.5)};
    wall.add_face({0, 1, 2, 3});
    EXPECT_LT(measure_surface_coverage(atlas, wall, h, o).fraction, 0.01);

    EXPECT_THROW(measure_surface_coverage(atlas, wall, 0.0, o), InputError);
    SurfaceCoverageOptions bad;
    bad.max_normal_angle_deg = 120.0;
    EXPECT_THROW(measure_surface_coverage(atlas, wall, h, bad), InputError);
}

TEST(SurfaceCoverage, FieldOfAFacetedSheetDoesNotDependOnTheUnit) {
    // A bumpy sheet of 8 x 8 cells (faceted: its curvature directions are noise of the facets), in units 1
    // and 1000 (a terrain in metres). The field's alignment terms integrate over area while its smoothness
    // terms are dimensionless; measured in scene units, the large sheet aligned 1e6 times harder.
    std::vector<size_t> singular, removed;
    for (double s : {1.0, 1000.0}) {
        const RangeImageSet set = images_of(sheet(s, 8, 0.04), 48);
        const Atlas atlas = build_atlas(set);
        const AtlasField field = compute_atlas_field(atlas, set);
        singular.push_back(field.singularities.size());
        size_t r = 0;
        for (uint8_t x : field.removed) r += x;
        removed.push_back(r);
    }
    // A disk-like sheet's smoothest field has no singularity; both units must agree.
    EXPECT_EQ(singular[0], singular[1]);
    EXPECT_EQ(removed[0], removed[1]);
    EXPECT_EQ(singular[1], 0u);
}

TEST(SurfaceCoverage, PipelineRequiresCoverageOfOpenMeshesOnly) {
    std::unique_ptr<SceneSource> source;
    const RangeImageSet set = images_of(sheet(1000.0, 8, 0.04), 40, &source);
    PipelineOptions po;
    po.param.target_quads = 60;
    po.check.require_closed = false;
    const MeshedAtlas ok = mesh_range_images(set, source.get(), po);
    EXPECT_TRUE(ok.report.validity.valid) << validity_summary(ok.report);
    EXPECT_TRUE(ok.coverage.measured);
    EXPECT_GT(ok.coverage.fraction, 0.95);
    EXPECT_DOUBLE_EQ(ok.report.validity.coverage_required, 0.9);

    // Asking for more than whole quads can give (faces only, everything): invalid, with the regions first.
    PipelineOptions strict = po;
    strict.min_open_coverage = 1.0;
    strict.coverage.boundary_reach = 0.0;
    const MeshedAtlas partial = mesh_range_images(set, source.get(), strict);
    EXPECT_FALSE(partial.report.validity.valid);
    EXPECT_FALSE(partial.report.validity.covers_seen_surface);
    EXPECT_NE(validity_summary(partial.report).find("covers only"), std::string::npos) << validity_summary(partial.report);
    ASSERT_FALSE(partial.report.problems.empty());
    EXPECT_EQ(partial.report.problems[0].kind, "uncovered_region");
    EXPECT_EQ(partial.report.problem_counts.at("uncovered_region"), partial.coverage.uncovered_regions);

    // Closed meshes: measured, not required.
    PipelineOptions closed = strict;
    closed.check.require_closed = true;
    const MeshedAtlas c = mesh_range_images(set, source.get(), closed);
    EXPECT_TRUE(c.coverage.measured);
    EXPECT_TRUE(c.report.validity.covers_seen_surface);
    EXPECT_DOUBLE_EQ(c.report.validity.coverage_required, 0.0);

    PipelineOptions bad = po;
    bad.min_open_coverage = 1.5;
    EXPECT_THROW(mesh_range_images(set, source.get(), bad), InputError);
}
