// Voxel quads against analytic solids: closed, manifold, outward pure-quad meshes of the right genus, on the
// surface; the edge-touching case split into two solids; the inside test from range images alone.
#include <gtest/gtest.h>

#include <tbb/global_control.h>

#include "test_helpers.h"

#include "rangequad/acquire/acquire.h"
#include "rangequad/core/error.h"
#include "rangequad/pipeline/mesh_distance.h"
#include "rangequad/quad/mesh_check.h"
#include "rangequad/quad/voxel_quads.h"
#include "rangequad/scene/csg_source.h"
#include "rangequad/scene/load_scene.h"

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
    // The solids' Euler characteristics: a ball 1, a solid torus 0, a spherical shell 2.
    struct Case {
        SdfNodePtr solid;
        double voxel;
        std::vector<int> genus;
        long euler;
    };
    const Case cases[] = {{make_sphere(1.0), 0.15, {0}, 1},
                          {make_torus(1.0, 0.35), 0.1, {1}, 0},
                          {make_difference({make_sphere(1.0), make_sphere(0.6)}), 0.12, {0, 0}, 2}};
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
        EXPECT_TRUE(st.topology_checked && st.topology_matched);
        EXPECT_EQ(st.topology_refinements, 0u);
        EXPECT_EQ(st.solid_euler_characteristic, c.euler);
        EXPECT_EQ(st.fine_solid_euler_characteristic, c.euler);
        EXPECT_EQ(st.solid_parts, 1u);
        EXPECT_EQ(st.fine_solid_parts, 1u);
        EXPECT_EQ(st.voxel_size, c.voxel);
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
    // The topology check counts the solid as the mesh makes it: two parts (two balls, Euler characteristic
    // 1 + 1), not the one piece the closed cubes make through their shared corner; its finer sampling meets
    // at a corner the same way, so they agree at the size asked for.
    EXPECT_TRUE(st.topology_checked && st.topology_matched);
    EXPECT_EQ(st.topology_refinements, 0u);
    EXPECT_EQ(st.solid_parts, 2u);
    EXPECT_EQ(st.solid_euler_characteristic, 2);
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
    for (const bool features : {false, true}) {
        VoxelQuadOptions o;
        o.voxel_size = 0.1;
        o.keep_features = features;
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
    cut.max_topology_refinement = 0.0;  // which would find the two parts at a finer grid
    cut.join_thin_parts = false;
    cut.keep_thin_handles = false;  // which would join them too (a chain between two parts lowers the Euler characteristic)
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
    keep.max_topology_refinement = 0.0;
    keep.min_part_voxels = 0;
    EXPECT_EQ(mesh_of(bubble, keep, st).components.size(), 2u);
    const MeshReport filled = mesh_of(bubble, VoxelQuadOptions{}, st);
    EXPECT_EQ(filled.components.size(), 1u);
    EXPECT_EQ(st.filled_bubbles, 1u);
    EXPECT_TRUE(filled.validity.valid) << validity_summary(filled);
}

// A ladder: two rails joined by three rungs 0.08 across whose axes run between the voxel centres (the grid
// starts two voxels below the bounds' minimum, so with h = 0.1 centres sit at +-0.05 from every axis): the
// centres miss every rung, the octant samples (+-0.025 from the centres) hit them. Joining the rails takes one
// rung; the other two close loops, which keep_thin_handles restores: genus 2, as the ladder has. A plate 3
// voxels thick with three drilled holes 0.08 across, their axes between the centres likewise: the centres
// close the holes, the octant samples see them: genus 3 with keep_thin_handles.
TEST(VoxelQuads, BarsAndHolesThinnerThanAVoxelKeepTheirLoops) {
    auto mesh_of = [](SdfNodePtr solid, bool keep, VoxelQuadStats& st) {
        CsgSource src(solid, "solid");
        VoxelQuadOptions o;
        o.voxel_size = 0.1;
        o.keep_thin_handles = keep;
        o.max_topology_refinement = 0.0;  // this step alone
        return check_mesh(voxel_quad_mesh(RangeImageSet{}, &src, o, &st));
    };
    std::vector<SdfNodePtr> ladder_parts = {make_transform(make_box(Vec3(2.0, 0.3, 0.3)), translation(Vec3(0, 0.6, 0))),
                                            make_transform(make_box(Vec3(2.0, 0.3, 0.3)), translation(Vec3(0, -0.6, 0)))};
    for (double x : {-0.6, 0.0, 0.6}) ladder_parts.push_back(make_capsule(Vec3(x, -0.6, 0), Vec3(x, 0.6, 0), 0.04));
    const SdfNodePtr ladder = make_union(ladder_parts);
    VoxelQuadStats st;
    EXPECT_EQ(genera(mesh_of(ladder, false, st)), std::vector<int>{0});  // the rails joined by one rung only
    const MeshReport kept = mesh_of(ladder, true, st);
    EXPECT_TRUE(kept.validity.valid) << validity_summary(kept);
    EXPECT_EQ(genera(kept), std::vector<int>{2});
    EXPECT_EQ(st.thin_handles, 2u);

    std::vector<SdfNodePtr> plate_parts = {make_box(Vec3(2.0, 2.0, 0.3))};
    for (double x : {-0.5, 0.0, 0.5}) plate_parts.push_back(make_transform(make_cylinder(0.04, 1.0), translation(Vec3(x, 0.0, 0))));
    const SdfNodePtr plate = make_difference(plate_parts);
    EXPECT_EQ(genera(mesh_of(plate, false, st)), std::vector<int>{0});  // the holes closed
    const MeshReport drilled = mesh_of(plate, true, st);
    EXPECT_TRUE(drilled.validity.valid) << validity_summary(drilled);
    EXPECT_EQ(genera(drilled), std::vector<int>{3});
    EXPECT_EQ(st.thin_tunnels, 3u);

    // Grooves narrower than a voxel (a comb of slots 0.08 wide cut half-way into a block) are not holes: no
    // loop is made across or along them.
    std::vector<SdfNodePtr> comb_parts = {make_box(Vec3(2.0, 1.0, 1.0))};
    for (double x : {-0.5, 0.0, 0.5}) comb_parts.push_back(make_transform(make_box(Vec3(0.08, 2.0, 1.0)), translation(Vec3(x, 0.0, 0.5))));
    const MeshReport comb = mesh_of(make_difference(comb_parts), true, st);
    EXPECT_TRUE(comb.validity.valid) << validity_summary(comb);
    EXPECT_EQ(genera(comb), std::vector<int>{0});
}

namespace {

size_t irregular(const MeshReport& r) {
    size_t n = 0;
    for (const auto& [valence, count] : r.valence_histogram) n += valence != 4 ? count : 0;
    return n;
}

Mat4 rotation(const Vec3& axis, double degrees) {
    Mat4 m = Mat4::Identity();
    m.topLeftCorner<3, 3>() = Eigen::AngleAxisd(degrees * 3.14159265358979323846 / 180.0, axis.normalized()).toRotationMatrix();
    return m;
}

}  // namespace

// The staircase of voxel faces on a sphere leaves about half of the vertices irregular (valence-3 corners of
// the steps, valence-5 and -6 in their hollows) and only about 60 % of the corners in [70, 110] degrees;
// the connectivity fixes and the square-fit relaxation leave few irregular vertices and square quads, with
// every vertex still on the sphere. The centre is off the grid's symmetry so the steps are not special.
TEST(VoxelQuads, SphereQuadsAreNearlySquareAndOnTheSphere) {
    const Vec3 centre(0.031, 0.017, -0.043);
    CsgSource src(make_transform(make_sphere(1.0), translation(centre)), "sphere");
    VoxelQuadOptions o;
    o.voxel_size = 0.12;
    VoxelQuadStats st;
    const PolyMesh m = voxel_quad_mesh(RangeImageSet{}, &src, o, &st);
    const MeshReport r = check(m);
    EXPECT_TRUE(r.validity.valid) << validity_summary(r);
    EXPECT_EQ(genera(r), (std::vector<int>{0}));
    EXPECT_FALSE(st.connectivity_fix_undone);
    EXPECT_GT(st.diagonal_collapses, 0u);
    EXPECT_GT(r.good_corner_fraction, 0.9);
    EXPECT_GT(r.quad_corner_angles_deg.min, 40.0);
    EXPECT_LT(r.quad_corner_angles_deg.max, 140.0);
    EXPECT_LT(double(irregular(r)), 0.15 * double(m.vertex_count()));
    for (const Vec3& p : m.positions) EXPECT_NEAR((p - centre).norm(), 1.0, 1e-3 * o.voxel_size);
}

// The same on a torus (genus 1: the fixes keep the Euler characteristic) and a hollow sphere (two walls, the
// inner one inward).
TEST(VoxelQuads, ConnectivityFixesKeepTheGenusOfTorusAndHollowSphere) {
    struct Case {
        SdfNodePtr solid;
        std::vector<int> genus;
    };
    const Case cases[] = {{make_transform(make_torus(1.0, 0.35), rotation(Vec3(1, 2, 0), 25.0)), {1}},
                          {make_difference({make_sphere(1.0), make_sphere(0.6)}), {0, 0}}};
    for (const Case& c : cases) {
        CsgSource src(c.solid, "solid");
        VoxelQuadOptions o;
        o.voxel_size = 0.1;
        VoxelQuadStats st;
        const MeshReport r = check(voxel_quad_mesh(RangeImageSet{}, &src, o, &st));
        EXPECT_TRUE(r.validity.valid) << validity_summary(r);
        EXPECT_EQ(genera(r), c.genus);
        EXPECT_FALSE(st.connectivity_fix_undone);
        EXPECT_GT(r.good_corner_fraction, 0.85);
        o.fix_connectivity = false;
        const MeshReport staircase = check(voxel_quad_mesh(RangeImageSet{}, &src, o));
        EXPECT_LT(2 * irregular(r), irregular(staircase));
    }
}

// An axis-aligned box whose faces fall between grid planes: no connectivity change has a gain (the faces
// are regular grids, the corners need valence 3) and every vertex is on the box. One whose faces fall on grid
// planes (the grid starts two voxels below the bounds; the sizes are whole voxels): the corner vertices'
// surface-nets places are off the corners (beside a corner the distance at a voxel centre is to the corner,
// not to the face plane, so the crossings are not on the faces) and closest points would put them on a face;
// the feature snapping puts one vertex on each corner.
TEST(VoxelQuads, AxisAlignedBoxesKeepTheirGridAndCorners) {
    {
        CsgSource src(make_box(Vec3(1.33, 0.91, 0.67)), "box");
        VoxelQuadOptions o;
        o.voxel_size = 0.1;
        VoxelQuadStats st;
        const PolyMesh m = voxel_quad_mesh(RangeImageSet{}, &src, o, &st);
        const MeshReport r = check(m);
        EXPECT_TRUE(r.validity.valid) << validity_summary(r);
        EXPECT_EQ(st.diagonal_collapses + st.edge_rotations, 0u);
        EXPECT_EQ(irregular(r), 8u);
        EXPECT_GT(r.good_corner_fraction, 0.99);
        for (const Vec3& p : m.positions) EXPECT_LT(std::abs(src.signed_distance(p)), 1e-9);
    }
    const Vec3 size(1.25, 0.75, 0.5);
    CsgSource src(make_box(size), "box on the grid");
    VoxelQuadOptions o;
    o.voxel_size = 0.125;
    o.keep_features = true;
    const PolyMesh m = voxel_quad_mesh(RangeImageSet{}, &src, o);
    EXPECT_TRUE(check(m).validity.valid);
    for (int k = 0; k < 8; ++k) {
        const Vec3 corner = 0.5 * Vec3(k & 1 ? size.x() : -size.x(), k & 2 ? size.y() : -size.y(), k & 4 ? size.z() : -size.z());
        double nearest = 1e9;
        for (const Vec3& p : m.positions) nearest = std::min(nearest, (p - corner).norm());
        EXPECT_LT(nearest, 1e-3 * o.voxel_size) << "corner " << k;
    }
}

// A box turned against the grid: the closest-point moves put vertices on its faces, so its edges are cut
// by the quads beside them. The feature snapping puts vertices on the edges and corners it finds, which
// brings the mean distance of the mesh (vertices, edge midpoints, face centres) to the box well down.
TEST(VoxelQuads, FeatureSnappingBringsTurnedBoxEdgesCloser) {
    const Vec3 size(1.3, 0.9, 0.7);
    CsgSource src(make_transform(make_box(size), rotation(Vec3(1, 2, 3), 20.0)), "turned box");
    VoxelQuadOptions o;
    o.voxel_size = 0.1;
    const PolyMesh plain = voxel_quad_mesh(RangeImageSet{}, &src, o);
    o.keep_features = true;
    VoxelQuadStats st;
    const PolyMesh m = voxel_quad_mesh(RangeImageSet{}, &src, o, &st);
    const MeshReport r = check(m);
    EXPECT_TRUE(r.validity.valid) << validity_summary(r);
    EXPECT_EQ(genera(r), (std::vector<int>{0}));
    EXPECT_GT(st.feature_vertices, 8u);
    EXPECT_LT(mesh_to_surface_distance(m, src).mean, 0.5 * mesh_to_surface_distance(plain, src).mean);
    // Snapped vertices are where the tangent planes meet, which the finite-difference normals at the samples
    // find to within the snap's acceptance (1/50 voxel from the surface); the others are on the surface.
    for (const Vec3& p : m.positions) EXPECT_LT(std::abs(src.signed_distance(p)), 0.02 * o.voxel_size);
}

// Two balls of radius 1.185 whose gap, x in (1.185, 1.245), holds no voxel centre at h = 0.1 (the grid starts
// at -1.385, two voxels below the bounds, so centres sit at x = 1.165 and 1.265, inside one ball each): the
// voxel solid fuses them. Its octant samples at x = 1.19 and 1.24 fall in the gap, so the solid at twice the
// resolution has two parts, Euler characteristic 2 against 1: smaller voxels are tried until two sizes in a
// row agree with their finer sampling, and the largest that has the two parts is used.
TEST(VoxelQuads, FusedPartsAreSeparatedByRefiningTheVoxelsUntilTheTopologyAgrees) {
    const double r = 1.185;
    CsgSource src(make_union({make_sphere(r), make_transform(make_sphere(r), translation(Vec3(2 * r + 0.06, 0, 0)))}), "two balls");
    ASSERT_NEAR(src.bounds().min().x(), -r, 1e-4);  // the alignment above has 5e-3 to spare
    VoxelQuadOptions o;
    o.voxel_size = 0.1;
    o.max_topology_refinement = 0.0;
    VoxelQuadStats st;
    const MeshReport fused = check_mesh(voxel_quad_mesh(RangeImageSet{}, &src, o, &st));
    EXPECT_EQ(genera(fused), std::vector<int>{0});  // one part
    EXPECT_FALSE(st.topology_checked);

    o.max_topology_refinement = VoxelQuadOptions{}.max_topology_refinement;
    const PolyMesh mesh = voxel_quad_mesh(RangeImageSet{}, &src, o, &st);
    const MeshReport apart = check_mesh(mesh);
    EXPECT_TRUE(apart.validity.valid) << validity_summary(apart);
    EXPECT_EQ(genera(apart), (std::vector<int>{0, 0}));
    EXPECT_TRUE(st.topology_checked && st.topology_matched);
    EXPECT_GE(st.topology_refinements, 2u);  // a size that agrees, and one more to confirm it
    EXPECT_EQ(st.solid_euler_characteristic, 2);
    EXPECT_EQ(st.solid_parts, 2u);
    EXPECT_LT(st.voxel_size, 0.1);
    EXPECT_EQ(st.requested_voxel_size, 0.1);
    double worst = 0.0;
    for (const Vec3& p : mesh.positions) worst = std::max(worst, std::abs(src.signed_distance(p)));
    EXPECT_LT(worst, 1e-3 * o.voxel_size);

    // With no room to refine, the requested size stays and the stats say the topology was not matched.
    o.max_topology_refinement = 1.0;  // the check alone
    const MeshReport kept = check_mesh(voxel_quad_mesh(RangeImageSet{}, &src, o, &st));
    EXPECT_EQ(genera(kept), std::vector<int>{0});
    EXPECT_TRUE(st.topology_checked);
    EXPECT_FALSE(st.topology_matched);
    EXPECT_EQ(st.voxel_size, 0.1);
    EXPECT_EQ(st.solid_euler_characteristic, 1);
    EXPECT_EQ(st.fine_solid_euler_characteristic, 2);
    EXPECT_EQ(st.solid_parts, 1u);
    EXPECT_EQ(st.fine_solid_parts, 2u);
}

// A fin 0.03 thick (x in [0.01, 0.04]) standing 0.6 high on a block whose top is z = 0, at h = 0.1: the grid
// starts at -1.2, so voxel centres sit at x = -0.05 and 0.05 on either side of the fin and miss it, while
// the octant samples of the voxels at x = 0.05 (x = 0.025) are in it. Without grow_thin_tips the fin is
// gone; with it, the 10 x 6 voxels of its column (y centres -0.45 .. 0.45, z centres 0.05 .. 0.55) grow back
// from the block and nothing else does, so the mesh reaches the fin's top edge.
TEST(VoxelQuads, ThinFinsThatMissTheVoxelCentresGrowBackFromTheBody) {
    CsgSource src(make_union({make_transform(make_box(Vec3(2.0, 2.0, 1.0)), translation(Vec3(0, 0, -0.5))),
                              make_transform(make_box(Vec3(0.03, 1.0, 0.6)), translation(Vec3(0.025, 0, 0.3)))}),
                  "block with a fin");
    ASSERT_NEAR(src.bounds().min().x(), -1.0, 1e-4);
    ASSERT_NEAR(src.bounds().min().z(), -1.0, 1e-4);
    auto reach = [&](bool grow, VoxelQuadStats& st) {
        VoxelQuadOptions o;
        o.voxel_size = 0.1;
        o.grow_thin_tips = grow;
        const PolyMesh mesh = voxel_quad_mesh(RangeImageSet{}, &src, o, &st);
        const MeshReport r = check_mesh(mesh);
        EXPECT_TRUE(r.validity.valid) << validity_summary(r);
        EXPECT_EQ(genera(r), std::vector<int>{0});
        const auto faces = make_faces_source(mesh);
        double worst = 0.0;
        for (double y = -0.4; y <= 0.4; y += 0.1) {
            const Vec3 top(0.025, y, 0.6);
            worst = std::max(worst, (faces->closest_point(top) - top).norm());
        }
        return worst;
    };
    VoxelQuadStats st;
    EXPECT_GT(reach(false, st), 0.5);  // the fin is lost: its top edge is 0.6 above the block
    EXPECT_EQ(st.tip_voxels, 0u);
    EXPECT_LT(reach(true, st), 0.1);
    EXPECT_EQ(st.tip_voxels, 60u);
    EXPECT_EQ(st.topology_refinements, 0u);
}

// The sphere bores (OpenSCAD's example001: a sphere minus three orthogonal cylinders) at the default 3000
// quads' voxel size: where the bores meet the sphere the relaxation pulls a few vertices onto the concave
// creases, leaving corners of about 10 degrees. The worst-corner fix moves them to nearby places on the
// surface that open those corners past 25 degrees, keeping the mesh valid, of its genus and on the surface.
TEST(VoxelQuads, WorstCornersAreOpenedWithoutLeavingTheSurface) {
    const LoadedScene scene = load_scene(RQ_SHARED_DATA_DIR "/csg/sphere_bores.csg");
    auto mesh_of = [&](double worst_corner_deg, VoxelQuadStats& st) {
        VoxelQuadOptions o;
        o.voxel_size = 2.06133466910896;  // what mesh chooses for 3000 quads
        o.worst_corner_deg = worst_corner_deg;
        return voxel_quad_mesh(RangeImageSet{}, scene.source.get(), o, &st);
    };
    VoxelQuadStats st;
    const PolyMesh unfixed = mesh_of(0.0, st);
    const MeshReport before = check_mesh(unfixed);
    EXPECT_LT(before.quad_corner_angles_deg.min, 25.0);  // what the fix is for
    EXPECT_EQ(st.corner_fix_vertices, 0u);
    const PolyMesh fixed = mesh_of(25.0, st);
    const MeshReport after = check_mesh(fixed);
    EXPECT_TRUE(after.validity.valid) << validity_summary(after);
    EXPECT_EQ(genera(after), std::vector<int>{5});
    EXPECT_GE(after.quad_corner_angles_deg.min, 25.0);
    EXPECT_LE(after.quad_corner_angles_deg.max, before.quad_corner_angles_deg.max);
    EXPECT_GT(st.corner_fix_vertices, 0u);
    // The moved vertices stay on the surface: no vertex is farther from it than before (the untangling's
    // few vertices off the surface are the same in both).
    auto farthest = [&](const PolyMesh& m) {
        double worst = 0.0;
        for (const Vec3& p : m.positions) worst = std::max(worst, std::abs(scene.source->signed_distance(p)));
        return worst;
    };
    EXPECT_LE(farthest(fixed), farthest(unfixed) + 1e-9);
}
