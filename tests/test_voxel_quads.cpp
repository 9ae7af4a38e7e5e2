// Voxel quads against analytic solids: closed, manifold, outward pure-quad meshes of the right genus, on the
// surface; the edge-touching case split into two solids; the inside test from range images alone.
#include <gtest/gtest.h>

#include <tbb/global_control.h>

#include "test_helpers.h"

#include "rangequad/acquire/acquire.h"
#include "rangequad/core/error.h"
#include "rangequad/quad/mesh_check.h"
#include "rangequad/quad/voxel_quads.h"
#include "rangequad/scene/csg_source.h"

using namespace rangequad;
using rangequad::test::translation;

namespace {

MeshReport check(const PolyMesh& m) { return check_mesh(m); }

std::vector<int> genera(const MeshReport& r) {
    std::vector<int> g;
    for (const auto& c : r.components) g.push_back(c.genus);
    std::sort(g.begin(), g.end());
    return g;
}

}  // namespace

TEST(VoxelQuads, SphereTorusAndHollowSphereAreValidWithTheirGenus) {
    struct Case {
        SdfNodePtr solid;
        double voxel;
        std::vector<int> genus;
    };
    const Case cases[] = {{make_sphere(1.0), 0.15, {0}},
                          {make_torus(1.0, 0.35), 0.1, {1}},
                          {make_difference({make_sphere(1.0), make_sphere(0.6)}), 0.12, {0, 0}}};
    for (const Case& c : cases) {
        CsgSource src(c.solid, "solid");
        VoxelQuadOptions o;
        o.voxel_size = c.voxel;
        VoxelQuadStats st;
        const PolyMesh m = voxel_quad_mesh(RangeImageSet{}, &src, o, &st);
        const MeshReport r = check(m);
        EXPECT_TRUE(r.validity.valid) << validity_summary(r);
        EXPECT_EQ(genera(r), c.genus);
        EXPECT_TRUE(st.inside_from_distance);
        double worst = 0.0;
        for (const Vec3& p : m.positions) worst = std::max(worst, std::abs(src.signed_distance(p)));
        EXPECT_LT(worst, 1e-6 + 1e-3 * c.voxel);  // exact distances: the closest point is on the surface
        EXPECT_GT(r.good_corner_fraction, 0.5);
        EXPECT_GT(r.quad_corner_angles_deg.min, 15.0);
    }
}

// Two cubes meeting along one edge only: four faces would meet on each grid edge of the contact. A voxel
// beside the contact joins the inside, so the touching parts become one solid (their union), manifold.
TEST(VoxelQuads, CubesTouchingAlongAnEdgeBecomeOneManifoldSolid) {
    CsgSource src(make_union({make_transform(make_box(Vec3(1, 1, 1)), translation(Vec3(0.5, 0.5, 0.5))),
                              make_transform(make_box(Vec3(1, 1, 1)), translation(Vec3(1.5, 1.5, 0.5)))}),
                  "two cubes");
    VoxelQuadOptions o;
    o.voxel_size = 0.25;  // the grid starts two voxels below the bounds: voxel faces fall on the cube faces
    o.smoothing_rounds = 0;
    VoxelQuadStats st;
    const PolyMesh m = voxel_quad_mesh(RangeImageSet{}, &src, o, &st);
    const MeshReport r = check(m);
    EXPECT_EQ(st.filled_voxels, 4u);  // the shared edge is 1 long: 4 grid edges, one voxel each
    EXPECT_EQ(st.inside_voxels, 2u * 64u + 4u);
    EXPECT_EQ(r.non_manifold_edges, 0u);
    EXPECT_EQ(r.non_manifold_vertices, 0u);
    EXPECT_EQ(r.boundary_edges, 0u);
    EXPECT_EQ(genera(r), (std::vector<int>{0}));
}

// Two cubes meeting at one corner only: the grid point there gets two vertices (two cones), so the mesh is
// two closed manifold cubes.
TEST(VoxelQuads, CubesTouchingAtACornerStayTwoManifoldSolids) {
    CsgSource src(make_union({make_transform(make_box(Vec3(1, 1, 1)), translation(Vec3(0.5, 0.5, 0.5))),
                              make_transform(make_box(Vec3(1, 1, 1)), translation(Vec3(1.5, 1.5, 1.5)))}),
                  "two cubes");
    VoxelQuadOptions o;
    o.voxel_size = 0.25;
    o.smoothing_rounds = 0;
    o.snap_to_surface = false;
    VoxelQuadStats st;
    const PolyMesh m = voxel_quad_mesh(RangeImageSet{}, &src, o, &st);
    const MeshReport r = check(m);
    EXPECT_EQ(st.filled_voxels, 0u);
    EXPECT_EQ(st.split_vertices, 1u);
    EXPECT_EQ(r.non_manifold_edges, 0u);
    EXPECT_EQ(r.non_manifold_vertices, 0u);
    EXPECT_EQ(genera(r), (std::vector<int>{0, 0}));
    EXPECT_EQ(m.face_count(), 2u * 6u * 16u);
}

// Without a distance, the inside test is the parity of the range images' hits; positions stay where the
// surface-nets crossings put them (within a voxel of the surface).
TEST(VoxelQuads, InsideFromRangeImagesAlone) {
    for (const auto& [solid, genus] : {std::pair<SdfNodePtr, int>{make_sphere(1.0), 0}, {make_torus(1.0, 0.4), 1}}) {
        CsgSource src(solid, "solid");
        AcquisitionOptions ao;
        ao.resolution = 64;
        const RangeImageSet set = acquire_range_images(src, ao);
        VoxelQuadOptions o;
        o.voxel_size = 0.12;
        VoxelQuadStats st;
        const PolyMesh m = voxel_quad_mesh(set, nullptr, o, &st);
        EXPECT_FALSE(st.inside_from_distance);
        const MeshReport r = check(m);
        EXPECT_TRUE(r.validity.valid) << validity_summary(r);
        EXPECT_EQ(genera(r), (std::vector<int>{genus}));
        double worst = 0.0;
        for (const Vec3& p : m.positions) worst = std::max(worst, std::abs(src.signed_distance(p)));
        EXPECT_LT(worst, o.voxel_size);
    }
}

TEST(VoxelQuads, SameMeshWithOneAndTwoThreads) {
    CsgSource src(make_difference({make_box(Vec3(2, 2, 2)), make_sphere(1.2)}), "box minus sphere");
    VoxelQuadOptions o;
    o.voxel_size = 0.1;
    PolyMesh one, two;
    {
        tbb::global_control c(tbb::global_control::max_allowed_parallelism, 1);
        one = voxel_quad_mesh(RangeImageSet{}, &src, o);
    }
    {
        tbb::global_control c(tbb::global_control::max_allowed_parallelism, 2);
        two = voxel_quad_mesh(RangeImageSet{}, &src, o);
    }
    EXPECT_EQ(one.face_vertices, two.face_vertices);
    ASSERT_EQ(one.positions.size(), two.positions.size());
    for (size_t v = 0; v < one.positions.size(); ++v) EXPECT_EQ(one.positions[v], two.positions[v]);
}

TEST(VoxelQuads, RefusesBadOptions) {
    CsgSource src(make_sphere(1.0), "s");
    VoxelQuadOptions o;
    EXPECT_THROW(voxel_quad_mesh(RangeImageSet{}, &src, o), InputError);
    o.voxel_size = 1e-4;
    EXPECT_THROW(voxel_quad_mesh(RangeImageSet{}, &src, o), InputError);  // 20000 voxels across
    o.voxel_size = 0.1;
    EXPECT_THROW(voxel_quad_mesh(RangeImageSet{}, nullptr, o), InputError);  // no inside test
}

// A speck a voxel across beside a body is dropped; a small part of a few voxels across is kept; a speck
// alone (the only part) is kept too.
TEST(VoxelQuads, SpecksBelowTheResolutionAreDroppedSmallPartsKept) {
    auto mesh_of = [](SdfNodePtr solid, VoxelQuadStats& st) {
        CsgSource src(solid, "solid");
        VoxelQuadOptions o;
        o.voxel_size = 0.1;
        return check_mesh(voxel_quad_mesh(RangeImageSet{}, &src, o, &st));
    };
    VoxelQuadStats st;
    // The grid starts two voxels below the bounds' minimum (-1): voxel centres at -1.15 + 0.1 k, so this
    // box holds exactly one.
    const MeshReport speck = mesh_of(make_union({make_sphere(1.0), make_transform(make_box(Vec3(0.12, 0.12, 0.12)), translation(Vec3(1.55, 0.05, 0.05)))}), st);
    EXPECT_EQ(speck.components.size(), 1u);
    EXPECT_EQ(st.dropped_parts, 1u);
    const MeshReport small = mesh_of(make_union({make_sphere(1.0), make_transform(make_sphere(0.25), translation(Vec3(1.6, 0, 0)))}), st);
    EXPECT_EQ(small.components.size(), 2u);
    EXPECT_EQ(st.dropped_parts, 0u);
    const MeshReport alone = mesh_of(make_box(Vec3(0.12, 0.12, 0.12)), st);
    EXPECT_EQ(alone.components.size(), 1u);
}

TEST(VoxelQuads, ThinPartsStayJoinedAndTinyBubblesAreFilled) {
    auto mesh_of = [](SdfNodePtr solid, VoxelQuadOptions o, VoxelQuadStats& st) {
        CsgSource src(solid, "solid");
        o.voxel_size = 0.1;
        return check_mesh(voxel_quad_mesh(RangeImageSet{}, &src, o, &st));
    };
    VoxelQuadStats st;
    // Two balls joined by a rod 0.09 across, on a line between voxel centres (the grid starts two voxels below
    // the bounds' minimum, so centres sit at +-0.05 from the axis): no voxel centre lies in the rod.
    const SdfNodePtr dumbbell = make_union({make_transform(make_sphere(0.5), translation(Vec3(-1, 0, 0))),
                                            make_transform(make_sphere(0.5), translation(Vec3(1, 0, 0))),
                                            make_capsule(Vec3(-1, 0, 0), Vec3(1, 0, 0), 0.045)});
    VoxelQuadOptions cut;
    cut.join_thin_parts = false;
    EXPECT_EQ(mesh_of(dumbbell, cut, st).components.size(), 2u);  // the rod is lost between the centres
    const MeshReport joined = mesh_of(dumbbell, VoxelQuadOptions{}, st);
    EXPECT_TRUE(joined.validity.valid) << validity_summary(joined);
    EXPECT_EQ(genera(joined), std::vector<int>{0});
    EXPECT_GT(st.thin_voxels, 0u);
    // Balls apart by more than a voxel stay apart.
    const MeshReport apart = mesh_of(make_union({make_transform(make_sphere(0.5), translation(Vec3(-1, 0, 0))),
                                                 make_transform(make_sphere(0.5), translation(Vec3(0.2, 0, 0)))}),
                                     VoxelQuadOptions{}, st);
    EXPECT_EQ(apart.components.size(), 2u);
    EXPECT_EQ(st.thin_voxels, 0u);

    // A ball with a cavity holding one voxel centre (at 0.05, 0.05, 0.05): a bubble, filled.
    const SdfNodePtr bubble = make_difference({make_sphere(1.0), make_transform(make_sphere(0.07), translation(Vec3(0.05, 0.05, 0.05)))});
    VoxelQuadOptions keep;
    keep.min_part_voxels = 0;
    EXPECT_EQ(mesh_of(bubble, keep, st).components.size(), 2u);
    const MeshReport filled = mesh_of(bubble, VoxelQuadOptions{}, st);
    EXPECT_EQ(filled.components.size(), 1u);
    EXPECT_EQ(st.filled_bubbles, 1u);
    EXPECT_TRUE(filled.validity.valid) << validity_summary(filled);
}
