// check_mesh on meshes built in code whose answers are known: a cube grid (6 n^2 quads, genus 0, 8 valence-3
// vertices), a torus (genus 1), a cube-sphere, and broken variants of each; the self-intersection search
// against brute force; the JSON report's keys.
#include <gtest/gtest.h>

#include <chrono>

#include <nlohmann/json.hpp>

#include "poly_mesh_fixtures.h"
#include "rangequad/core/error.h"
#include "rangequad/io/poly_mesh_io.h"
#include "rangequad/quad/check_report.h"
#include "rangequad/quad/mesh_check.h"
#include "rangequad/quad/self_intersections.h"

using namespace rangequad;
using namespace rangequad::test;

namespace {

size_t count_of(const MeshReport& r, const std::string& kind) {
    const auto it = r.problem_counts.find(kind);
    return it == r.problem_counts.end() ? 0 : it->second;
}

// The first listed problem of `kind` (fails the test when there is none).
MeshProblem first_problem(const MeshReport& r, const std::string& kind) {
    for (const MeshProblem& p : r.problems)
        if (p.kind == kind) return p;
    ADD_FAILURE() << "no problem of kind " << kind;
    return {};
}

}  // namespace

TEST(MeshCheck, CubeGridIsAValidGenusZeroQuadMesh) {
    for (int n : {1, 3, 8}) {
        const PolyMesh cube = cube_grid(n, 2.0);
        const MeshReport r = check_mesh(cube);
        EXPECT_EQ(r.faces, size_t(6 * n * n));
        EXPECT_EQ(r.vertices, size_t(6 * n * n + 2));
        EXPECT_EQ(r.edges, size_t(12 * n * n));
        EXPECT_EQ(r.faces_by_size.at(4), size_t(6 * n * n));
        EXPECT_EQ(r.euler_characteristic, 2);
        ASSERT_EQ(r.components.size(), 1u);
        EXPECT_EQ(r.components[0].genus, 0);
        EXPECT_TRUE(r.components[0].closed);
        EXPECT_NEAR(r.components[0].signed_volume, 8.0, 1e-12);
        EXPECT_EQ(r.boundary_loops, 0u);
        EXPECT_EQ(r.valence_histogram.at(3), 8u);
        if (n > 1) EXPECT_EQ(r.valence_histogram.at(4), size_t(6 * n * n + 2 - 8));
        EXPECT_EQ(r.irregular_vertices, 8u);
        EXPECT_DOUBLE_EQ(r.good_corner_fraction, 1.0);
        EXPECT_NEAR(r.quad_corner_angles_deg.min, 90.0, 1e-9);
        EXPECT_NEAR(r.quad_corner_angles_deg.max, 90.0, 1e-9);
        EXPECT_NEAR(r.edge_lengths.min, 2.0 / n, 1e-12);
        EXPECT_NEAR(r.edge_length_ratio, 1.0, 1e-12);
        EXPECT_TRUE(r.self_intersections_tested);
        EXPECT_EQ(r.self_intersecting_pairs, 0u);
        EXPECT_TRUE(r.validity.valid) << validity_summary(r);
        EXPECT_EQ(validity_summary(r), "valid");
        EXPECT_TRUE(r.problems.empty());
    }
}

TEST(MeshCheck, TorusHasGenusOneAndCubeSphereGenusZero) {
    const MeshReport torus = check_mesh(quad_torus(32, 12, 1.0, 0.35));
    ASSERT_EQ(torus.components.size(), 1u);
    EXPECT_EQ(torus.euler_characteristic, 0);
    EXPECT_EQ(torus.components[0].genus, 1);
    EXPECT_EQ(torus.irregular_vertices, 0u);
    EXPECT_EQ(torus.valence_histogram.at(4), size_t(32 * 12));
    // The inscribed polyhedron encloses a little less than the torus's 2 pi^2 R r^2.
    const double exact = 2 * kFixturePi * kFixturePi * 1.0 * 0.35 * 0.35;
    EXPECT_GT(torus.components[0].signed_volume, 0.9 * exact);
    EXPECT_LT(torus.components[0].signed_volume, exact);
    EXPECT_TRUE(torus.validity.valid) << validity_summary(torus);

    const MeshReport sphere = check_mesh(cube_sphere(18, 1.5));
    EXPECT_EQ(sphere.faces, size_t(6 * 18 * 18));
    EXPECT_EQ(sphere.components[0].genus, 0);
    EXPECT_EQ(sphere.valence_histogram.at(3), 8u);
    EXPECT_LT(sphere.components[0].signed_volume, 4.0 / 3.0 * kFixturePi * 1.5 * 1.5 * 1.5);
    EXPECT_GT(sphere.components[0].signed_volume, 0.98 * 4.0 / 3.0 * kFixturePi * 1.5 * 1.5 * 1.5);
    // The equi-angular cube-sphere's corners stay within [60, 120] degrees.
    EXPECT_GT(sphere.quad_corner_angles_deg.min, 59.0);
    EXPECT_LT(sphere.quad_corner_angles_deg.max, 121.0);
    EXPECT_TRUE(sphere.validity.valid) << validity_summary(sphere);
}

TEST(MeshCheck, RemovedFaceLeavesOneBoundaryLoopWhereTheFaceWas) {
    const PolyMesh cube = cube_grid(3);
    const int removed = 7;
    const MeshReport r = check_mesh(edited(cube, removed));
    EXPECT_EQ(r.boundary_edges, 4u);
    EXPECT_EQ(r.boundary_loops, 1u);
    EXPECT_EQ(r.euler_characteristic, 1);
    EXPECT_EQ(r.components[0].genus, 0);  // a disk: 2 - 1 - 1 loop
    EXPECT_FALSE(r.components[0].closed);
    EXPECT_FALSE(r.validity.watertight);
    EXPECT_FALSE(r.validity.valid);
    EXPECT_TRUE(r.validity.manifold);
    EXPECT_TRUE(r.validity.oriented);
    // The loop is reported at one of the removed face's corners.
    const Vec3 at = first_problem(r, "boundary_loop").position;
    double nearest = 1e9;
    for (uint32_t k = 0; k < 4; ++k) nearest = std::min(nearest, (cube.positions[cube.face(removed)[k]] - at).norm());
    EXPECT_EQ(nearest, 0.0);
    EXPECT_NE(validity_summary(r).find("not watertight (1 boundary loops"), std::string::npos) << validity_summary(r);

    MeshCheckOptions open;
    open.require_closed = false;
    EXPECT_TRUE(check_mesh(edited(cube, removed), open).validity.valid);
}

TEST(MeshCheck, FlippedFaceIsNotOrientedAndIsNamed) {
    const PolyMesh cube = cube_grid(3);
    const int flipped = 20;
    const MeshReport r = check_mesh(edited(cube, -1, flipped));
    EXPECT_FALSE(r.validity.oriented);
    EXPECT_FALSE(r.validity.valid);
    EXPECT_TRUE(r.validity.manifold);
    EXPECT_EQ(r.inconsistent_edges, 4u);
    EXPECT_EQ(r.flipped_faces, 1u);
    EXPECT_EQ(r.components[0].genus, -1);
    Vec3 centroid = Vec3::Zero();
    for (uint32_t k = 0; k < 4; ++k) centroid += cube.positions[cube.face(flipped)[k]] / 4.0;
    EXPECT_LT((first_problem(r, "flipped_face").position - centroid).norm(), 1e-12);
}

TEST(MeshCheck, DuplicatedFaceGivesNonManifoldEdges) {
    const MeshReport r = check_mesh(edited(cube_grid(2), -1, -1, 5));
    EXPECT_EQ(r.non_manifold_edges, 4u);
    EXPECT_EQ(r.non_manifold_vertices, 0u);  // the vertices' problem is their edges
    EXPECT_FALSE(r.validity.manifold);
    EXPECT_FALSE(r.validity.valid);
    EXPECT_EQ(count_of(r, "non_manifold_edge"), 4u);
    // The two copies share vertices: not a self-intersection.
    EXPECT_EQ(r.self_intersecting_pairs, 0u);
}

TEST(MeshCheck, CubesTouchingAtAVertexGiveOneNonManifoldVertex) {
    const PolyMesh two = weld(concatenate(cube_grid(2), cube_grid(2, 1.0, Vec3(1, 1, 1))));
    ASSERT_EQ(two.vertex_count(), size_t(2 * 26 - 1));
    const MeshReport r = check_mesh(two);
    EXPECT_EQ(r.components.size(), 2u);
    EXPECT_EQ(r.non_manifold_edges, 0u);
    EXPECT_EQ(r.non_manifold_vertices, 1u);
    EXPECT_FALSE(r.validity.manifold);
    EXPECT_EQ(first_problem(r, "non_manifold_vertex").position, Vec3(1, 1, 1));
    EXPECT_EQ(r.self_intersecting_pairs, 0u);  // faces meeting at the shared vertex are not intersections
}

TEST(MeshCheck, InterpenetratingCubesSelfIntersectSeparateOnesDoNot) {
    const PolyMesh a = cube_grid(4);
    const MeshReport crossing = check_mesh(concatenate(a, cube_grid(4, 1.0, Vec3(0.3, 0.45, 0.6))));
    EXPECT_GT(crossing.self_intersecting_pairs, 0u);
    EXPECT_FALSE(crossing.validity.no_self_intersections);
    EXPECT_FALSE(crossing.validity.valid);
    EXPECT_TRUE(crossing.validity.outward);  // each cube has samples outside the other
    EXPECT_EQ(first_problem(crossing, "self_intersection").kind, "self_intersection");

    const MeshReport apart = check_mesh(concatenate(a, cube_grid(4, 1.0, Vec3(1.01, 0, 0))));
    EXPECT_EQ(apart.components.size(), 2u);
    EXPECT_EQ(apart.self_intersecting_pairs, 0u);
    EXPECT_TRUE(apart.validity.valid) << validity_summary(apart);
}

TEST(MeshCheck, CavityWallsFaceIntoTheCavity) {
    const PolyMesh outer = cube_grid(3, 3.0);
    const PolyMesh inner = cube_grid(2, 1.0, Vec3(1, 1, 1));
    const MeshReport hollow = check_mesh(concatenate(outer, reversed(inner)));
    ASSERT_EQ(hollow.components.size(), 2u);
    EXPECT_EQ(hollow.components[1].nesting_depth, 1);
    EXPECT_LT(hollow.components[1].signed_volume, 0);
    EXPECT_TRUE(hollow.validity.outward);
    EXPECT_TRUE(hollow.validity.valid) << validity_summary(hollow);

    const MeshReport wrong = check_mesh(concatenate(outer, inner));
    EXPECT_FALSE(wrong.validity.outward);
    EXPECT_FALSE(wrong.validity.valid);
    EXPECT_EQ(count_of(wrong, "inward_component"), 1u);

    // A shell large enough for the fast winding number (2400 faces) around two cavities, one wrong.
    const PolyMesh big = cube_grid(20, 3.0);
    const MeshReport two_cavities = check_mesh(concatenate(concatenate(big, reversed(inner)), cube_grid(1, 0.5, Vec3(2.2, 0.3, 2.2))));
    ASSERT_EQ(two_cavities.components.size(), 3u);
    EXPECT_EQ(two_cavities.components[1].nesting_depth, 1);
    EXPECT_EQ(two_cavities.components[2].nesting_depth, 1);
    EXPECT_TRUE(two_cavities.components[1].outward);
    EXPECT_FALSE(two_cavities.components[2].outward);
    EXPECT_EQ(two_cavities.self_intersecting_pairs, 0u);

    const MeshReport inside_out = check_mesh(reversed(outer));
    EXPECT_FALSE(inside_out.validity.outward);
    EXPECT_TRUE(inside_out.validity.oriented);  // consistent, just the wrong way
}

TEST(MeshCheck, DegenerateTriangleAndMoebiusFaces) {
    PolyMesh cube = cube_grid(2);
    // A quad with a repeated vertex and one with zero area, off to the side.
    const uint32_t base = static_cast<uint32_t>(cube.positions.size());
    cube.positions.push_back(Vec3(5, 0, 0));
    cube.positions.push_back(Vec3(6, 0, 0));
    cube.positions.push_back(Vec3(7, 0, 0));
    cube.positions.push_back(Vec3(5, 1, 0));
    cube.positions.push_back(Vec3(8, 0, 0));
    cube.add_face({base, base + 1, base + 1, base + 3});
    cube.add_face({base, base + 1, base + 2, base + 4});
    const MeshReport r = check_mesh(cube);
    EXPECT_EQ(r.degenerate_faces, 2u);
    EXPECT_FALSE(r.validity.no_degenerate_faces);

    // Triangles: not pure quad, valid once quads are not required.
    PolyMesh tetra;
    tetra.positions = {Vec3(0, 0, 0), Vec3(1, 0, 0), Vec3(0, 1, 0), Vec3(0, 0, 1)};
    tetra.add_face({0, 2, 1});
    tetra.add_face({0, 1, 3});
    tetra.add_face({0, 3, 2});
    tetra.add_face({1, 2, 3});
    const MeshReport t = check_mesh(tetra);
    EXPECT_FALSE(t.validity.pure_quad);
    EXPECT_FALSE(t.validity.valid);
    EXPECT_EQ(t.components[0].genus, 0);
    EXPECT_NEAR(t.components[0].signed_volume, 1.0 / 6.0, 1e-15);
    MeshCheckOptions any;
    any.require_pure_quad = false;
    EXPECT_TRUE(check_mesh(tetra, any).validity.valid);

    // A Moebius strip of 12 quads: no winding makes it consistent.
    PolyMesh strip;
    const int n = 12;
    for (int i = 0; i < n; ++i) {
        const double t = 2 * kFixturePi * i / n;
        for (int s : {-1, 1}) {
            const double w = 0.3 * s;
            strip.positions.emplace_back((1 + w * std::cos(t / 2)) * std::cos(t), (1 + w * std::cos(t / 2)) * std::sin(t),
                                         w * std::sin(t / 2));
        }
    }
    for (int i = 0; i < n; ++i) {
        const uint32_t a = 2 * i, b = 2 * i + 1;
        // Closing the loop swaps the strip's two sides.
        const uint32_t c = i + 1 < n ? 2 * (i + 1) + 1 : 0, d = i + 1 < n ? 2 * (i + 1) : 1;
        strip.add_face({a, d, c, b});
    }
    MeshCheckOptions open;
    open.require_closed = false;
    const MeshReport m = check_mesh(strip, open);
    EXPECT_EQ(m.non_orientable_patches, 1u);
    EXPECT_FALSE(m.validity.oriented);
    EXPECT_EQ(m.boundary_loops, 1u);  // a Moebius strip has one boundary curve
    EXPECT_EQ(m.euler_characteristic, 0);
}

TEST(MeshCheck, TriangleIntersectionPredicate) {
    using T = std::array<Vec3, 3>;
    const T base{Vec3(0, 0, 0), Vec3(1, 0, 0), Vec3(0, 1, 0)};
    EXPECT_TRUE(triangles_intersect(base, T{Vec3(0.2, 0.2, -1), Vec3(0.2, 0.2, 1), Vec3(0.3, 0.25, 1)}));  // crossing
    EXPECT_FALSE(triangles_intersect(base, T{Vec3(0.2, 0.2, 0.1), Vec3(0.2, 0.2, 1), Vec3(0.3, 0.25, 1)}));  // above
    EXPECT_TRUE(triangles_intersect(base, T{Vec3(0.2, 0.2, 0), Vec3(0.2, 0.2, 1), Vec3(0.3, 0.25, 1)}));  // touching
    EXPECT_FALSE(triangles_intersect(base, T{Vec3(0.6, 0.6, -1), Vec3(0.6, 0.6, 1), Vec3(0.7, 0.65, 1)}));  // misses
    EXPECT_TRUE(triangles_intersect(base, T{Vec3(0.1, 0.1, 0), Vec3(0.3, 0.1, 0), Vec3(0.1, 0.3, 0)}));   // inside
    EXPECT_TRUE(triangles_intersect(base, T{Vec3(0.5, 0.5, 0), Vec3(1, 1, 0), Vec3(0.5, 1, 0)}));         // coplanar edge contact
    EXPECT_FALSE(triangles_intersect(base, T{Vec3(0.6, 0.6, 0), Vec3(1, 1, 0), Vec3(0.6, 1, 0)}));        // coplanar apart
    EXPECT_TRUE(triangles_intersect(base, T{Vec3(-1, 0.2, 0), Vec3(2, 0.2, 0), Vec3(0.5, 0.2, 1)}));      // edge in the plane
}

TEST(MeshCheck, SelfIntersectionSearchAgreesWithBruteForce) {
    // A cube-sphere with some vertices pushed inwards through the far side, and a second sphere through it.
    PolyMesh mesh = concatenate(cube_sphere(5), cube_sphere(4, 0.6, Vec3(0.8, 0.1, 0.2)));
    for (size_t v = 0; v < mesh.positions.size(); v += 13) mesh.positions[v] *= -0.4;
    const auto fast = find_self_intersections(mesh, true);
    const auto serial = find_self_intersections(mesh, false);
    const auto brute = find_self_intersections_brute_force(mesh);
    EXPECT_GT(brute.size(), 10u);
    EXPECT_EQ(fast, brute);
    EXPECT_EQ(serial, brute);
    EXPECT_TRUE(find_self_intersections(cube_sphere(6)).empty());
}

TEST(MeshCheck, FoldsAroundSharedEdgesAndVerticesAreIntersections) {
    // Two triangles on one edge, the second folded back onto the first.
    PolyMesh fold;
    fold.positions = {Vec3(0, 0, 0), Vec3(1, 0, 0), Vec3(0.5, 1, 0), Vec3(0.6, 0.5, 0)};
    fold.add_face({0, 1, 2});
    fold.add_face({1, 0, 3});
    EXPECT_EQ(find_self_intersections(fold).size(), 1u);
    fold.positions[3] = Vec3(0.6, -0.5, 0);  // unfolded: flat
    EXPECT_TRUE(find_self_intersections(fold).empty());
    fold.positions[3] = Vec3(0.6, 0.5, 0.01);  // folded, but not onto it: meets only along the edge
    EXPECT_TRUE(find_self_intersections(fold).empty());

    // Two triangles sharing a vertex, the second piercing the first.
    PolyMesh pierce;
    pierce.positions = {Vec3(0, 0, 0), Vec3(1, 0, 0), Vec3(0, 1, 0), Vec3(0.3, 0.3, -0.5), Vec3(0.3, 0.3, 0.5)};
    pierce.add_face({0, 1, 2});
    pierce.add_face({0, 3, 4});
    EXPECT_EQ(find_self_intersections(pierce).size(), 1u);
    pierce.positions[3] = Vec3(-0.3, -0.3, -0.5), pierce.positions[4] = Vec3(-0.3, -0.3, 0.5);  // beside it
    EXPECT_TRUE(find_self_intersections(pierce).empty());
    // In one plane: overlapping sectors at the shared vertex intersect, separate ones do not.
    pierce.positions[3] = Vec3(0.5, 0.2, 0), pierce.positions[4] = Vec3(0.2, 0.5, 0);
    EXPECT_EQ(find_self_intersections(pierce).size(), 1u);
    pierce.positions[3] = Vec3(-0.5, -0.2, 0), pierce.positions[4] = Vec3(-0.2, -0.5, 0);
    EXPECT_TRUE(find_self_intersections(pierce).empty());
    EXPECT_EQ(find_self_intersections(pierce), find_self_intersections_brute_force(pierce));
}

// The shared test meshes against the figures their MANIFEST.md states (genus, boundary, non-manifold edges,
// and CGAL Polygon Mesh Processing's self-intersection counts).
TEST(MeshCheck, RealMeshesMatchTheManifest) {
    const std::string data = RQ_SHARED_DATA_DIR;
    MeshCheckOptions any;
    any.require_pure_quad = false;
    struct Expect {
        const char* file;
        int genus;  // -1: not checked
        long long euler;
        size_t boundary_edges, non_manifold_edges;
    };
    const Expect cases[] = {{"mesh/bunny.obj", 0, 2, 0, 0},          {"mesh/elephant.off", 3, -4, 0, 0},
                            {"mesh/lever.stl", 6, -10, 0, 0},        {"mesh/bad-stl-tardis.stl", 12, -22, 0, 0},
                            {"mesh/adns2610_dev_circuit_inv.stl", 14, -26, 0, 0},
                            {"broken/bull_nonmanifold_holes.off", -1, 0, 69, 13}};
    for (const Expect& e : cases) {
        const MeshReport r = check_mesh(read_poly_mesh(data + "/" + e.file), any);
        ASSERT_EQ(r.components.size(), 1u) << e.file;
        EXPECT_EQ(r.boundary_edges, e.boundary_edges) << e.file;
        EXPECT_EQ(r.non_manifold_edges, e.non_manifold_edges) << e.file;
        if (e.genus >= 0) {
            EXPECT_EQ(r.components[0].genus, e.genus) << e.file;
            EXPECT_EQ(r.euler_characteristic, e.euler) << e.file;
        }
    }
    const MeshReport tardis = check_mesh(read_poly_mesh(data + "/mesh/bad-stl-tardis.stl"), any);
    EXPECT_EQ(tardis.self_intersecting_pairs, 6u);
    const MeshReport adns = check_mesh(read_poly_mesh(data + "/mesh/adns2610_dev_circuit_inv.stl"), any);
    EXPECT_EQ(adns.degenerate_faces, 2u);
    // CGAL counts 36 pairs; pairs with the 2 zero-area triangles are not tested here (no plane to test against).
    EXPECT_GE(adns.self_intersecting_pairs, 34u);
    EXPECT_LE(adns.self_intersecting_pairs, 36u);
    for (const char* clean : {"mesh/bunny.obj", "mesh/elephant.off", "mesh/lever.stl"})
        EXPECT_TRUE(check_mesh(read_poly_mesh(data + "/" + clean), any).validity.valid) << clean;
    const MeshReport terrain = check_mesh(read_poly_mesh(data + "/mesh/terrain.stl"), any);
    EXPECT_EQ(terrain.boundary_loops, 1u);
    EXPECT_EQ(terrain.boundary_edges, 126u);
}

TEST(MeshCheck, HundredThousandQuadsInAboutASecond) {
    const PolyMesh sphere = cube_sphere(129);  // 99846 quads
    const auto start = std::chrono::steady_clock::now();
    const MeshReport r = check_mesh(sphere);
    const double seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
    std::printf("check_mesh: %zu quads in %.3f s\n", r.faces, seconds);
    EXPECT_TRUE(r.validity.valid) << validity_summary(r);
    EXPECT_EQ(r.components[0].genus, 0);
    EXPECT_LT(seconds, 10.0);  // a loose bound for a loaded machine; about 1 s is expected
}

TEST(MeshCheck, ProblemsAreCappedButCounted) {
    // Faces (i, j) with i, j in {1, 4, 7} of every side of a 10 x 10 cube grid removed: 54 separate holes.
    PolyMesh holes;
    const PolyMesh cube = cube_grid(10);
    holes.positions = cube.positions;
    for (size_t f = 0; f < cube.face_count(); ++f) {
        const size_t i = (f % 100) / 10, j = f % 10;
        if (i % 3 != 1 || j % 3 != 1) holes.add_face(cube.face(f), cube.face(f) + 4);
    }
    MeshCheckOptions o;
    o.max_problems_per_kind = 5;
    const MeshReport r = check_mesh(holes, o);
    EXPECT_EQ(r.boundary_edges, 4u * 54u);
    EXPECT_EQ(r.boundary_loops, 54u);
    EXPECT_EQ(count_of(r, "boundary_loop"), 54u);
    EXPECT_EQ(r.components[0].genus, 0);  // a sphere with 54 holes: chi = 2 - 54
    size_t listed = 0;
    for (const MeshProblem& p : r.problems) listed += p.kind == "boundary_loop";
    EXPECT_EQ(listed, 5u);
}

TEST(MeshCheck, MalformedMeshAndOptionsThrowInputError) {
    PolyMesh bad = cube_grid(1);
    bad.face_vertices[3] = 99;
    EXPECT_THROW(check_mesh(bad), InputError);
    PolyMesh nan = cube_grid(1);
    nan.positions[0].x() = std::nan("");
    EXPECT_THROW(check_mesh(nan), InputError);
    MeshCheckOptions o;
    o.good_angle_min_deg = 120;
    o.good_angle_max_deg = 60;
    EXPECT_THROW(check_mesh(cube_grid(1), o), InputError);
}

TEST(MeshCheck, ReportDoesNotDependOnThreads) {
    const PolyMesh mesh = concatenate(cube_sphere(12), edited(cube_grid(6, 1.0, Vec3(0.5, 0.2, 0.1)), 3, 9));
    MeshCheckOptions serial;
    serial.threaded = false;
    nlohmann::json a = nlohmann::json::parse(check_report_json("m", check_mesh(mesh)));
    nlohmann::json b = nlohmann::json::parse(check_report_json("m", check_mesh(mesh, serial)));
    a.erase("seconds");
    b.erase("seconds");
    EXPECT_GT(a["geometry"]["self_intersecting_pairs"].get<int>(), 0);
    EXPECT_EQ(a, b);
}

TEST(MeshCheck, JsonReportHasStableKeys) {
    const MeshReport r = check_mesh(edited(cube_grid(2), 0));
    const nlohmann::json j = nlohmann::json::parse(check_report_json("cube.obj", r));
    for (const char* key : {"file", "valid", "summary", "validity", "counts", "topology", "components", "geometry",
                            "quality", "problem_counts", "problems", "bem", "seconds"})
        EXPECT_TRUE(j.contains(key)) << key;
    EXPECT_EQ(j["file"], "cube.obj");
    EXPECT_FALSE(j["valid"].get<bool>());
    EXPECT_EQ(j["topology"]["boundary_loops"], 1);
    EXPECT_EQ(j["counts"]["faces_by_size"]["4"], 23);
    EXPECT_EQ(j["quality"]["valence_histogram"]["3"], 7);  // one corner is on the hole's boundary now
    EXPECT_TRUE(j["bem"].is_null());
    EXPECT_EQ(j["problems"][0]["kind"], "boundary_loop");
    EXPECT_EQ(j["problems"][0]["position"].size(), 3u);
}

// A flat grid in a tilted plane: its vertices are rounded off the plane by an ulp or so, which exact-looking
// predicates with error bounds read as zeros; neighbours must still not count as touching. The same grid with
// one vertex pushed through a neighbouring face does intersect.
TEST(SelfIntersections, TiltedFlatGridHasNoneAndAFoldIsFound) {
    const Eigen::Matrix3d rotation =
        (Eigen::AngleAxisd(0.7, Vec3(1, 2, 3).normalized()) * Eigen::AngleAxisd(0.25 * 3.14159265358979, Vec3::UnitZ())).toRotationMatrix();
    const int n = 6;
    PolyMesh grid;
    for (int j = 0; j <= n; ++j)
        for (int i = 0; i <= n; ++i) grid.positions.push_back(rotation * Vec3(0.98909422 * i - 9.45, 1.9782 * j + 1.97, 8.61) );
    for (int j = 0; j < n; ++j)
        for (int i = 0; i < n; ++i) {
            const uint32_t a = uint32_t(j * (n + 1) + i);
            grid.add_face({a, a + 1, a + uint32_t(n) + 2, a + uint32_t(n) + 1});
        }
    EXPECT_TRUE(find_self_intersections(grid).empty());
    EXPECT_TRUE(find_self_intersections_brute_force(grid).empty());
    // Vertex (3, 3) moved across its neighbours' faces, within the plane: the faces around it overlap others.
    PolyMesh folded = grid;
    folded.positions[3 * (n + 1) + 3] = rotation * Vec3(0.98909422 * 4.6 - 9.45, 1.9782 * 3 + 1.97, 8.61);
    EXPECT_FALSE(find_self_intersections(folded).empty());
    EXPECT_EQ(find_self_intersections(folded), find_self_intersections_brute_force(folded));
}
