// repair_quad_mesh on closed quad meshes built in code (a cube-sphere, genus 0; a torus grid, genus 1), broken
// in known ways: holes of 1, 2, 3 and 16 quads, odd loops left by removing two pentagons, a fin on an edge,
// a duplicated or flipped face, holes touching at a vertex, two parts pinched at a vertex, fragments. After
// repair check_mesh must find a closed, manifold, oriented pure-quad mesh of the same genus whose vertices lie
// on the exact surface, and holes beyond the size limit must stay, reported where they are.
#include <gtest/gtest.h>

#include <cmath>
#include <map>
#include <random>
#include <set>

#include "poly_mesh_fixtures.h"
#include "rangequad/core/error.h"
#include "rangequad/quad/mesh_check.h"
#include "rangequad/quad/quad_mesh_repair.h"
#include "rangequad/scene/csg_source.h"

using namespace rangequad;
using namespace rangequad::test;

namespace {

// Face (i, j) of the cube-sphere's cube side `side` (axis * 2 + high), as cube_grid numbers them.
size_t cube_face(int n, int side, int i, int j) { return size_t((side * n + i) * n + j); }

PolyMesh without_faces(const PolyMesh& mesh, const std::set<size_t>& drop) {
    PolyMesh out;
    out.positions = mesh.positions;
    for (size_t f = 0; f < mesh.face_count(); ++f)
        if (!drop.count(f)) out.add_face(mesh.face(f), mesh.face(f) + mesh.face_size(f));
    return out;
}

// The faces as sets of vertex positions (vertex ids change when unused vertices are dropped).
std::multiset<std::vector<std::tuple<double, double, double>>> face_positions(const PolyMesh& mesh) {
    std::multiset<std::vector<std::tuple<double, double, double>>> out;
    for (size_t f = 0; f < mesh.face_count(); ++f) {
        std::vector<std::tuple<double, double, double>> face;
        for (uint32_t k = 0; k < mesh.face_size(f); ++k) {
            const Vec3& p = mesh.positions[mesh.face(f)[k]];
            face.emplace_back(p.x(), p.y(), p.z());
        }
        std::sort(face.begin(), face.end());
        out.insert(face);
    }
    return out;
}

// A closed, manifold, consistently oriented, outward pure-quad mesh with these genera (one per component).
void expect_valid_closed(const PolyMesh& mesh, const std::vector<int>& genus) {
    const MeshReport r = check_mesh(mesh);
    EXPECT_TRUE(r.validity.valid) << validity_summary(r);
    EXPECT_TRUE(r.validity.pure_quad);
    EXPECT_TRUE(r.validity.manifold);
    EXPECT_TRUE(r.validity.watertight);
    EXPECT_TRUE(r.validity.oriented);
    EXPECT_TRUE(r.validity.outward);
    EXPECT_EQ(r.unreferenced_vertices, 0u);
    ASSERT_EQ(r.components.size(), genus.size());
    for (size_t c = 0; c < genus.size(); ++c) {
        EXPECT_EQ(r.components[c].genus, genus[c]) << "component " << c;
        EXPECT_EQ(r.components[c].euler_characteristic, 2 - 2 * genus[c]) << "component " << c;
    }
}

double smallest_corner_deg(const PolyMesh& mesh) { return check_mesh(mesh).quad_corner_angles_deg.min; }

double farthest_from(const SceneSource& surface, const PolyMesh& mesh) {
    double d = 0;
    for (const Vec3& p : mesh.positions) d = std::max(d, std::abs(surface.signed_distance(p)));
    return d;
}

// The torus grid (quad_torus(nu, nv), R = 1, r = 0.4) with rows of quads split lengthwise: in row j, quads
// i0..i1 become two each through the midpoints of their cross edges, which turns the quads at both ends of
// the row into pentagons (the inverse of a parity path: each pentagon leaves an odd hole when removed).
struct SplitRow {
    int j, i0, i1;
};
PolyMesh torus_with_split_rows(int nu, int nv, const std::vector<SplitRow>& rows) {
    PolyMesh mesh = quad_torus(nu, nv);
    const double R = 1.0, r = 0.4;
    auto id = [&](int i, int j) { return uint32_t(((i + nu) % nu) * nv + (j + nv) % nv); };
    std::map<std::pair<int, int>, std::vector<std::vector<uint32_t>>> replaced;  // cell -> faces
    for (const SplitRow& row : rows) {
        std::map<int, uint32_t> mid;  // midpoint of the edge (i, j) - (i, j + 1), on the torus
        for (int i = row.i0; i <= row.i1 + 1; ++i) {
            const double t = 2 * kFixturePi * i / nu, f = 2 * kFixturePi * (row.j + 0.5) / nv;
            mid[i] = uint32_t(mesh.positions.size());
            mesh.positions.emplace_back((R + r * std::cos(f)) * std::cos(t), (R + r * std::cos(f)) * std::sin(t), r * std::sin(f));
        }
        const int j = row.j;
        for (int i = row.i0; i <= row.i1; ++i)
            replaced[{i, j}] = {{id(i, j), id(i + 1, j), mid[i + 1], mid[i]}, {mid[i], mid[i + 1], id(i + 1, j + 1), id(i, j + 1)}};
        const int a = row.i0 - 1, b = row.i1 + 1;
        replaced[{a, j}] = {{id(a, j), id(a + 1, j), mid[row.i0], id(a + 1, j + 1), id(a, j + 1)}};
        replaced[{b, j}] = {{id(b, j), id(b + 1, j), id(b + 1, j + 1), id(b, j + 1), mid[b]}};
    }
    PolyMesh out;
    out.positions = mesh.positions;
    for (int i = 0; i < nu; ++i)
        for (int j = 0; j < nv; ++j) {
            const auto it = replaced.find({i, j});
            if (it == replaced.end()) out.add_face({id(i, j), id(i + 1, j), id(i + 1, j + 1), id(i, j + 1)});
            else
                for (const auto& f : it->second) out.add_face(f.begin(), f.end());
        }
    return out;
}

}  // namespace

TEST(QuadMeshRepair, LeavesAValidMeshAsItIs) {
    const PolyMesh sphere = cube_sphere(6);
    PolyMesh mesh = sphere;
    const QuadRepairReport r = repair_quad_mesh(mesh, nullptr);
    EXPECT_FALSE(r.changed());
    EXPECT_EQ(r.loops_found, 0u);
    EXPECT_EQ(r.faces_after, sphere.face_count());
    EXPECT_EQ(mesh.face_vertices, sphere.face_vertices);
    EXPECT_EQ(mesh.positions, sphere.positions);
}

TEST(QuadMeshRepair, FillsHolesOfOneTwoThreeAndSixteenQuadsOnTheSphere) {
    const int n = 8;
    const PolyMesh sphere = cube_sphere(n);
    const CsgSource source(make_sphere(1.0), "unit sphere");
    struct Hole {
        const char* name;
        std::set<size_t> faces;
        size_t loop_edges;
        bool in_regular_grid;  // inside one side of the cube: comes back as that many quads
    };
    std::vector<Hole> holes = {{"one quad", {cube_face(n, 1, 3, 3)}, 4, true},
                               {"two quads", {cube_face(n, 1, 3, 3), cube_face(n, 1, 4, 3)}, 6, true},
                               {"an L of three", {cube_face(n, 4, 2, 2), cube_face(n, 4, 3, 2), cube_face(n, 4, 2, 3)}, 8, true},
                               {"a 4 x 4 block", {}, 16, true},
                               {"four quads about a cube corner", {}, 8, false}};
    for (int i = 2; i < 6; ++i)
        for (int j = 2; j < 6; ++j) holes[3].faces.insert(cube_face(n, 5, i, j));
    // The three quads at the corner (0, 0, 0) of the cube (a valence-3 vertex) and one more.
    holes[4].faces = {cube_face(n, 0, 0, 0), cube_face(n, 2, 0, 0), cube_face(n, 4, 0, 0), cube_face(n, 0, 1, 0)};
    for (const Hole& hole : holes) {
        SCOPED_TRACE(hole.name);
        PolyMesh mesh = without_faces(sphere, hole.faces);
        ASSERT_EQ(check_mesh(mesh).boundary_loops, 1u);
        const QuadRepairReport r = repair_quad_mesh(mesh, &source);
        // Nothing to clean up; only the corner's hole, filled poorly as it is, may have a spike cut off.
        EXPECT_EQ(r.faces_removed(), hole.in_regular_grid ? 0u : r.removed_spikes);
        EXPECT_EQ(r.loops_found, 1u);
        EXPECT_EQ(r.odd_loops, 0u);
        EXPECT_EQ(r.loops_filled, 1u);
        EXPECT_TRUE(r.loops_left.empty());
        EXPECT_GE(r.faces_added, (hole.loop_edges - 2) / 2);  // a quadrangulation of an n-gon has >= n/2 - 1 quads
        expect_valid_closed(mesh, {0});
        EXPECT_LT(farthest_from(source, mesh), 1e-9);
        EXPECT_GT(smallest_corner_deg(mesh), 20.0);
        EXPECT_GT(r.new_corner_min_deg, 20.0);
        if (hole.in_regular_grid) EXPECT_EQ(mesh.face_count(), sphere.face_count()) << r.faces_added;
    }
}

TEST(QuadMeshRepair, FillsWithoutASurfaceNearTheSurface) {
    const int n = 8;
    PolyMesh mesh = without_faces(cube_sphere(n), {cube_face(n, 2, 3, 3), cube_face(n, 2, 4, 3), cube_face(n, 2, 3, 4)});
    const QuadRepairReport r = repair_quad_mesh(mesh, nullptr);
    EXPECT_EQ(r.loops_filled, 1u);
    expect_valid_closed(mesh, {0});
    // The hole is two quads (0.2 radians each) across: a membrane over it sags by at most 1 - cos(0.3).
    for (const Vec3& p : mesh.positions) EXPECT_NEAR(p.norm(), 1.0, 0.045);
    EXPECT_GT(smallest_corner_deg(mesh), 20.0);
}

TEST(QuadMeshRepair, KeepsTheGenusOfATorusAndPutsNewVerticesOnIt) {
    const int nu = 24, nv = 12;
    const CsgSource source(make_torus(1.0, 0.4), "torus");
    std::set<size_t> block;
    for (int i = 5; i < 8; ++i)
        for (int j = 2; j < 5; ++j) block.insert(size_t(i * nv + j));
    PolyMesh mesh = without_faces(quad_torus(nu, nv), block);
    const QuadRepairReport r = repair_quad_mesh(mesh, &source);
    EXPECT_EQ(r.loops_filled, 1u);
    expect_valid_closed(mesh, {1});
    EXPECT_LT(farthest_from(source, mesh), 1e-6);
    EXPECT_GT(smallest_corner_deg(mesh), 20.0);
}

TEST(QuadMeshRepair, LeavesLoopsAroundAHandleOpen) {
    // A ring of quads cut out around the tube leaves two loops that bound no disk on the torus: filling them
    // would make it a sphere. Their membranes span the tube's cross-section, a tube radius from the surface.
    const int nu = 24, nv = 12;
    const CsgSource source(make_torus(1.0, 0.4), "torus");
    std::set<size_t> ring;
    for (int j = 0; j < nv; ++j) ring.insert(size_t(5 * nv + j));
    PolyMesh mesh = without_faces(quad_torus(nu, nv), ring);
    const QuadRepairReport r = repair_quad_mesh(mesh, &source);
    EXPECT_EQ(r.loops_found, 2u);
    EXPECT_EQ(r.loops_filled, 0u);
    ASSERT_EQ(r.loops_left.size(), 2u);
    for (const QuadRepairLoop& left : r.loops_left) {
        EXPECT_EQ(left.edges, size_t(nv));
        EXPECT_EQ(left.reason, "fill_off_surface");
    }
    EXPECT_EQ(mesh.face_count(), size_t(nu * nv - nv));
}

TEST(QuadMeshRepair, CarriesUvToNewVertices) {
    const int n = 6;
    PolyMesh mesh = without_faces(cube_sphere(n), {cube_face(n, 2, 1, 1), cube_face(n, 2, 2, 1), cube_face(n, 2, 1, 2),
                                                   cube_face(n, 2, 2, 2)});
    for (const Vec3& p : mesh.positions) mesh.uv.emplace_back(p.x(), p.y());
    const QuadRepairReport r = repair_quad_mesh(mesh, nullptr);
    EXPECT_EQ(r.loops_filled, 1u);
    ASSERT_EQ(mesh.uv.size(), mesh.positions.size());
    // New vertices get the average uv of the vertices they came from; with uv = (x, y) that is close to their
    // own (x, y) (a small hole: no vertex moves far from the average of its sources).
    EXPECT_EQ(r.vertices_removed, 1u);  // the hole's centre
    for (const auto& uv : mesh.uv) EXPECT_TRUE(uv.allFinite());
    const size_t first_new = mesh.positions.size() - r.vertices_added;
    for (size_t v = first_new; v < mesh.uv.size(); ++v) {
        EXPECT_NEAR(mesh.uv[v].y(), mesh.positions[v].y(), 0.05) << v;
        EXPECT_NEAR(mesh.uv[v].x(), mesh.positions[v].x(), 0.05) << v;
    }
    expect_valid_closed(mesh, {0});
}

TEST(QuadMeshRepair, PairsOddLoopsByAParityPathAndFillsThem) {
    const int nu = 24, nv = 12;
    const CsgSource source(make_torus(1.0, 0.4), "torus");
    // One row split: two pentagons seven quads apart, joined by a straight path. Two long rows, one shifted: the
    // nearest pentagons are then in different rows, one quad apart along the ring and two across, joined by
    // paths that turn.
    for (const auto& rows : {std::vector<SplitRow>{{3, 4, 9}}, std::vector<SplitRow>{{3, 4, 11}, {5, 3, 10}}}) {
        SCOPED_TRACE(rows.size());
        PolyMesh mesh = torus_with_split_rows(nu, nv, rows);
        {
            const MeshReport before = check_mesh(mesh);
            ASSERT_TRUE(before.validity.manifold && before.validity.watertight);
            ASSERT_EQ(before.faces_by_size.at(5), 2 * rows.size());
        }
        const QuadRepairReport r = repair_quad_mesh(mesh, &source);
        EXPECT_EQ(r.removed_non_quad, 2 * rows.size());
        EXPECT_EQ(r.loops_found, 2 * rows.size());
        EXPECT_EQ(r.odd_loops, 2 * rows.size());
        EXPECT_EQ(r.parity_paths, rows.size());
        EXPECT_GE(r.parity_path_faces, rows.size());
        EXPECT_EQ(r.loops_filled, 2 * rows.size());
        EXPECT_TRUE(r.loops_left.empty());
        expect_valid_closed(mesh, {1});
        EXPECT_LT(farthest_from(source, mesh), 1e-6);
        EXPECT_GT(smallest_corner_deg(mesh), 20.0);
    }
}

TEST(QuadMeshRepair, RemovesAFinOnAnEdgeAndFillsTheHole) {
    const CsgSource source(make_sphere(1.0), "unit sphere");
    PolyMesh mesh = cube_sphere(6);
    const size_t faces = mesh.face_count();
    // A quad standing out of the edge between two faces: the edge then has three faces.
    const uint32_t a = mesh.face(40)[0], b = mesh.face(40)[1];
    const Vec3 out = 0.3 * (mesh.positions[a] + mesh.positions[b]).normalized();
    mesh.positions.push_back(mesh.positions[b] + out);
    mesh.positions.push_back(mesh.positions[a] + out);
    const uint32_t c = uint32_t(mesh.positions.size() - 2), d = c + 1;
    mesh.add_face({a, b, c, d});
    ASSERT_EQ(check_mesh(mesh).non_manifold_edges, 1u);
    const QuadRepairReport r = repair_quad_mesh(mesh, &source);
    EXPECT_EQ(r.removed_non_manifold_edge, 3u);
    EXPECT_EQ(r.loops_filled, 1u);
    EXPECT_EQ(r.vertices_removed, 2u);  // the fin's own corners
    expect_valid_closed(mesh, {0});
    EXPECT_EQ(mesh.face_count(), faces);  // the two quads on the edge come back as two
    EXPECT_LT(farthest_from(source, mesh), 1e-9);
}

TEST(QuadMeshRepair, DropsADuplicateAndTurnsAFlippedFace) {
    const PolyMesh sphere = cube_sphere(5);
    for (const auto& [flip, duplicate] : {std::pair<int, int>{-1, 17}, std::pair<int, int>{33, -1}, std::pair<int, int>{33, 60}}) {
        PolyMesh mesh = edited(sphere, -1, flip, duplicate);
        const QuadRepairReport r = repair_quad_mesh(mesh, nullptr);
        EXPECT_EQ(r.removed_duplicate, duplicate >= 0 ? 1u : 0u);
        EXPECT_EQ(r.flipped_faces, flip >= 0 ? 1u : 0u);
        EXPECT_EQ(r.loops_found, 0u);
        expect_valid_closed(mesh, {0});
        EXPECT_EQ(face_positions(mesh), face_positions(sphere));
    }
}

TEST(QuadMeshRepair, JoinsHolesTouchingAtAVertexIntoOne) {
    const int n = 8;
    const CsgSource source(make_sphere(1.0), "unit sphere");
    const PolyMesh sphere = cube_sphere(n);
    // Two quads meeting at a corner only: their holes share a vertex, which is then not manifold.
    PolyMesh mesh = without_faces(sphere, {cube_face(n, 3, 3, 3), cube_face(n, 3, 4, 4)});
    ASSERT_EQ(check_mesh(mesh).non_manifold_vertices, 1u);
    const QuadRepairReport r = repair_quad_mesh(mesh, &source);
    EXPECT_EQ(r.removed_non_manifold_vertex, 2u);  // the two other quads at that vertex
    EXPECT_EQ(r.loops_found, 1u);                   // one 2 x 2 hole
    EXPECT_EQ(r.loops_filled, 1u);
    expect_valid_closed(mesh, {0});
    EXPECT_EQ(mesh.face_count(), sphere.face_count());
    EXPECT_GT(smallest_corner_deg(mesh), 20.0);
}

TEST(QuadMeshRepair, SeparatesTwoPartsPinchedAtAVertex) {
    // A small cube whose corner is the cube-sphere's vertex at (1, 1, 1) / sqrt(3), outside the sphere.
    const PolyMesh sphere = cube_sphere(6);
    uint32_t corner = 0;
    for (uint32_t v = 0; v < sphere.positions.size(); ++v)
        if (sphere.positions[v].sum() > sphere.positions[corner].sum()) corner = v;
    const PolyMesh cube = cube_grid(3, 0.3, sphere.positions[corner]);
    PolyMesh mesh = concatenate(sphere, cube);
    // Weld the cube's corner at its origin onto the sphere's vertex.
    for (uint32_t& v : mesh.face_vertices)
        if (v >= sphere.positions.size() && mesh.positions[v] == sphere.positions[corner]) v = corner;
    ASSERT_EQ(check_mesh(mesh).non_manifold_vertices, 1u);
    const QuadRepairReport r = repair_quad_mesh(mesh, nullptr);
    EXPECT_EQ(r.removed_non_manifold_vertex, 6u);  // three faces of each part
    EXPECT_EQ(r.loops_found, 2u);
    EXPECT_EQ(r.loops_filled, 2u);
    expect_valid_closed(mesh, {0, 0});
}

TEST(QuadMeshRepair, KeepsASmallClosedPartAndDropsASmallOpenFragment) {
    const CsgSource source(make_sphere(1.0), "unit sphere");
    const int n = 6;
    PolyMesh mesh = without_faces(cube_sphere(n), {cube_face(n, 0, 2, 2)});
    mesh = concatenate(mesh, cube_grid(1, 0.1, Vec3(3, 0, 0)));  // 6 faces, closed: a part of the object
    PolyMesh fragment;                                          // one lone quad, and half a cube
    fragment.positions = {{0, 3, 0}, {0.1, 3, 0}, {0.1, 3.1, 0}, {0, 3.1, 0}};
    fragment.add_face({0, 1, 2, 3});
    mesh = concatenate(mesh, fragment);
    mesh = concatenate(mesh, without_faces(cube_grid(1, 0.1, Vec3(0, -3, 0)), {0, 1, 2}));
    const QuadRepairReport r = repair_quad_mesh(mesh, &source);
    EXPECT_EQ(r.removed_fragments, 2u);
    EXPECT_EQ(r.removed_fragment_faces, 4u);
    EXPECT_EQ(r.vertices_removed, 4u + 8u);
    EXPECT_EQ(r.loops_filled, 1u);
    expect_valid_closed(mesh, {0, 0});
    const MeshReport check = check_mesh(mesh);
    EXPECT_EQ(check.components[1].faces, 6u);  // the small cube, untouched
}

TEST(QuadMeshRepair, LeavesAHoleBeyondTheLimitOpenAndSaysWhere) {
    const int n = 10;
    const CsgSource source(make_sphere(1.0), "unit sphere");
    std::set<size_t> block;  // 6 x 6 quads around the centre of the +z side: a loop of 24 edges
    for (int i = 2; i < 8; ++i)
        for (int j = 2; j < 8; ++j) block.insert(cube_face(n, 5, i, j));
    PolyMesh mesh = without_faces(cube_sphere(n), block);
    QuadRepairOptions options;
    options.max_hole_edges = 16;
    const QuadRepairReport r = repair_quad_mesh(mesh, &source, options);
    EXPECT_EQ(r.loops_filled, 0u);
    ASSERT_EQ(r.loops_left.size(), 1u);
    EXPECT_EQ(r.loops_left[0].edges, 24u);
    EXPECT_EQ(r.loops_left[0].reason, "too_large");
    // The centroid of a loop about the +z axis lies on that axis.
    EXPECT_NEAR(r.loops_left[0].position.x(), 0.0, 1e-9);
    EXPECT_NEAR(r.loops_left[0].position.y(), 0.0, 1e-9);
    EXPECT_GT(r.loops_left[0].position.z(), 0.5);
    const MeshReport check = check_mesh(mesh);
    EXPECT_TRUE(check.validity.manifold && check.validity.oriented && check.validity.pure_quad);
    EXPECT_EQ(check.boundary_loops, 1u);
    EXPECT_EQ(check.boundary_edges, 24u);
    // The default limit fills it.
    const QuadRepairReport filled = repair_quad_mesh(mesh, &source);
    EXPECT_EQ(filled.loops_filled, 1u);
    expect_valid_closed(mesh, {0});
    EXPECT_GT(smallest_corner_deg(mesh), 20.0);
}

TEST(QuadMeshRepair, RepairsRandomHolesOnTheSphere) {
    // Blobs of a few faces grown at random (through shared vertices, so holes touch at vertices and merge),
    // some faces replaced by triangles: every result must be valid, closed and of genus 0, on the sphere.
    const int n = 8;
    const PolyMesh sphere = cube_sphere(n);
    const CsgSource source(make_sphere(1.0), "unit sphere");
    std::vector<std::vector<uint32_t>> faces_at(sphere.positions.size());
    for (uint32_t f = 0; f < sphere.face_count(); ++f)
        for (uint32_t k = 0; k < 4; ++k) faces_at[sphere.face(f)[k]].push_back(f);
    for (uint32_t seed = 0; seed < 40; ++seed) {
        SCOPED_TRACE(seed);
        std::mt19937 rng(seed);
        std::set<size_t> drop;
        for (int hole = 0; hole < 6; ++hole) {
            std::vector<size_t> blob = {rng() % sphere.face_count()};
            for (uint32_t grow = rng() % 6; grow > 0; --grow) {
                const uint32_t v = sphere.face(blob[rng() % blob.size()])[rng() % 4];
                blob.push_back(faces_at[v][rng() % faces_at[v].size()]);
            }
            drop.insert(blob.begin(), blob.end());
        }
        PolyMesh mesh = without_faces(sphere, drop);
        for (size_t f : drop)
            if (rng() % 4 == 0) mesh.add_face({sphere.face(f)[0], sphere.face(f)[1], sphere.face(f)[2]});
        const QuadRepairReport r = repair_quad_mesh(mesh, &source);
        EXPECT_TRUE(r.loops_left.empty()) << repair_summary(r);
        expect_valid_closed(mesh, {0});
        EXPECT_LT(farthest_from(source, mesh), 1e-9);
        EXPECT_GT(r.new_corner_min_deg, 20.0);
    }
}

TEST(QuadMeshRepair, RefusesBadOptionsAndMalformedMeshes) {
    PolyMesh mesh = cube_sphere(2);
    QuadRepairOptions options;
    options.relax_iterations = -1;
    EXPECT_THROW(repair_quad_mesh(mesh, nullptr, options), InputError);
    options = {};
    options.max_projection_fraction = 0;
    EXPECT_THROW(repair_quad_mesh(mesh, nullptr, options), InputError);
    options = {};
    options.good_fill_angle_deg = 91;
    EXPECT_THROW(repair_quad_mesh(mesh, nullptr, options), InputError);
    mesh.face_vertices[3] = 1000;
    EXPECT_THROW(repair_quad_mesh(mesh, nullptr), InputError);
}
