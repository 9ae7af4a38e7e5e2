// Valence fixes on meshes built here: a cube and a subdivided cube have nothing to fix; an edge turned by
// hand in the subdivided cube is turned back, also when one of the valence 3-5 pairs it makes has been moved
// away (the look-ahead: no single operation gains there); the staircase of voxel faces loses most irregular vertices and
// stays closed, manifold and of the same genus; merged vertices sit at the mean of their inputs.
#include <gtest/gtest.h>

#include <map>

#include "rangequad/core/error.h"
#include "rangequad/quad/mesh_check.h"
#include "rangequad/quad/quad_valence_fix.h"
#include "rangequad/quad/voxel_quads.h"
#include "rangequad/scene/csg_source.h"

using namespace rangequad;

namespace {

// The cube [0, n]^3 with n x n quads per side, counter-clockwise seen from outside.
PolyMesh subdivided_cube(int n) {
    PolyMesh m;
    std::map<std::array<int, 3>, uint32_t> index;
    auto vertex = [&](std::array<int, 3> p) {
        const auto [it, added] = index.emplace(p, uint32_t(m.positions.size()));
        if (added) m.positions.push_back(Vec3(p[0], p[1], p[2]));
        return it->second;
    };
    for (int axis = 0; axis < 3; ++axis)
        for (int side = 0; side < 2; ++side) {
            const int a1 = (axis + 1) % 3, a2 = (axis + 2) % 3;
            for (int i = 0; i < n; ++i)
                for (int j = 0; j < n; ++j) {
                    std::array<std::array<int, 3>, 4> c;
                    const int square[4][2] = {{0, 0}, {1, 0}, {1, 1}, {0, 1}};
                    for (int k = 0; k < 4; ++k) {
                        c[size_t(k)][size_t(axis)] = side * n;
                        c[size_t(k)][size_t(a1)] = i + square[k][0];
                        c[size_t(k)][size_t(a2)] = j + square[k][1];
                    }
                    // (a1, a2) counter-clockwise faces +axis: right on the far side.
                    if (side == 0) std::swap(c[1], c[3]);
                    m.add_face({vertex(c[0]), vertex(c[1]), vertex(c[2]), vertex(c[3])});
                }
        }
    return m;
}

size_t irregular(const PolyMesh& m) {
    std::vector<int> valence(m.vertex_count(), 0);
    for (size_t f = 0; f < m.face_count(); ++f)
        for (uint32_t c = 0; c < m.face_size(f); ++c) ++valence[m.face(f)[c]];
    size_t n = 0;
    for (int v : valence) n += v != 4;
    return n;
}

void expect_closed_manifold(const PolyMesh& m, long long euler) {
    MeshCheckOptions o;
    o.find_self_intersections = false;  // connectivity only: positions are not relaxed here
    const MeshReport r = check_mesh(m, o);
    EXPECT_TRUE(r.validity.pure_quad);
    EXPECT_TRUE(r.validity.manifold);
    EXPECT_TRUE(r.validity.watertight);
    EXPECT_TRUE(r.validity.oriented);
    EXPECT_EQ(r.unreferenced_vertices, 0u);
    EXPECT_EQ(r.degenerate_faces, 0u);
    EXPECT_EQ(r.euler_characteristic, euler);
    for (const auto& [valence, count] : r.valence_histogram) EXPECT_GE(valence, 3u);
}

// Turns the edge shared by two quads side by side on a side of subdivided_cube(4), a = (p00 p10 p11 p01) and
// b = (p10 p20 p21 p11), to p00-p21: p10 and p11 (inside the side) become valence 3, p00 and p21 valence 5.
// p00 is on an edge of the cube when `p00_on_cube_edge`, else inside the side like the others.
PolyMesh cube_with_a_turned_edge(bool p00_on_cube_edge) {
    PolyMesh cube = subdivided_cube(4);
    auto on_border = [&](uint32_t v) {
        int extreme = 0;
        for (int a = 0; a < 3; ++a) extreme += cube.positions[v][a] == 0.0 || cube.positions[v][a] == 4.0;
        return extreme;  // 1 inside a side, 2 on an edge, 3 at a corner
    };
    size_t fa = SIZE_MAX, fb = SIZE_MAX;
    for (size_t f = 0; f < cube.face_count() && fb == SIZE_MAX; ++f)
        for (size_t g = 0; g < cube.face_count() && fb == SIZE_MAX; ++g) {
            const uint32_t *a = cube.face(f), *b = cube.face(g);
            if (f != g && b[0] == a[1] && b[3] == a[2] && on_border(a[0]) == (p00_on_cube_edge ? 2 : 1) && on_border(a[1]) == 1 &&
                on_border(a[2]) == 1 && on_border(b[2]) == 1)
                fa = f, fb = g;
        }
    EXPECT_NE(fb, SIZE_MAX);
    if (fb == SIZE_MAX) return cube;
    const uint32_t p00 = cube.face(fa)[0], p10 = cube.face(fa)[1], p11 = cube.face(fa)[2], p01 = cube.face(fa)[3];
    const uint32_t p20 = cube.face(fb)[1], p21 = cube.face(fb)[2];
    const uint32_t turned_a[4] = {p00, p10, p20, p21}, turned_b[4] = {p21, p11, p01, p00};
    std::copy(turned_a, turned_a + 4, cube.face_vertices.begin() + cube.face_offsets[fa]);
    std::copy(turned_b, turned_b + 4, cube.face_vertices.begin() + cube.face_offsets[fb]);
    EXPECT_EQ(irregular(cube), 12u);
    return cube;
}

// On the side x = 0 of subdivided_cube(n), p(i, j) is the vertex at (0, i, j) and cell (i, j) the quad
// (p(i, j), p(i, j + 1), p(i + 1, j + 1), p(i + 1, j)). Turns the edge p(i, j + 1)-p(i + 1, j + 1) that cells
// (i, j) and (i, j + 1) share to their hexagon's diagonal p(i, j)-p(i + 1, j + 2): p(i, j + 1) and
// p(i + 1, j + 1) lose an edge, p(i, j) and p(i + 1, j + 2) gain one.
void turn_edge_on_side_x0(PolyMesh& cube, int i, int j) {
    auto p = [&](int y, int z) {
        for (uint32_t v = 0; v < cube.vertex_count(); ++v)
            if (cube.positions[v] == Vec3(0, y, z)) return v;
        ADD_FAILURE() << "no vertex at (0, " << y << ", " << z << ")";
        return uint32_t(0);
    };
    auto cell = [&](int y, int z) {
        for (size_t f = 0; f < cube.face_count(); ++f)
            if (cube.face(f)[0] == p(y, z) && cube.face(f)[2] == p(y + 1, z + 1)) return f;
        ADD_FAILURE() << "no cell (" << y << ", " << z << ")";
        return size_t(0);
    };
    const size_t a = cell(i, j), b = cell(i, j + 1);
    const uint32_t turned_a[4] = {p(i, j), p(i, j + 1), p(i, j + 2), p(i + 1, j + 2)};
    const uint32_t turned_b[4] = {p(i + 1, j + 2), p(i + 1, j + 1), p(i + 1, j), p(i, j)};
    std::copy(turned_a, turned_a + 4, cube.face_vertices.begin() + cube.face_offsets[a]);
    std::copy(turned_b, turned_b + 4, cube.face_vertices.begin() + cube.face_offsets[b]);
}

std::map<size_t, size_t> valence_histogram(const PolyMesh& m) {
    std::vector<size_t> valence(m.vertex_count(), 0);
    for (size_t f = 0; f < m.face_count(); ++f)
        for (uint32_t c = 0; c < m.face_size(f); ++c) ++valence[m.face(f)[c]];
    std::map<size_t, size_t> histogram;
    for (size_t v : valence) ++histogram[v];
    return histogram;
}

}  // namespace

TEST(QuadValenceFix, CubesHaveNothingToFix) {
    for (int n : {1, 4}) {
        const PolyMesh cube = subdivided_cube(n);
        QuadValenceStats st;
        const PolyMesh out = improve_quad_valences(cube, {}, nullptr, &st);
        EXPECT_EQ(st.diagonal_collapses + st.edge_rotations, 0u);
        EXPECT_EQ(st.irregular_before, 8u);
        EXPECT_EQ(out.face_vertices, cube.face_vertices);
        EXPECT_EQ(out.positions, cube.positions);
    }
}

// The fix turns the edge back (or does something as good): eight irregular vertices again, the cube's corners.
TEST(QuadValenceFix, AnEdgeTurnedByHandIsTurnedBack) {
    QuadValenceStats st;
    const PolyMesh out = improve_quad_valences(cube_with_a_turned_edge(false), {}, nullptr, &st);
    EXPECT_EQ(irregular(out), 8u);
    EXPECT_EQ(st.irregular_after, 8u);
    expect_closed_manifold(out, 2);
}

// Beside a crease (a vertex on an edge of the cube, whose faces' normals part by 90 degrees) nothing is
// changed, unless the crease limit is lifted.
TEST(QuadValenceFix, CreasesAreLeftAlone) {
    const PolyMesh turned = cube_with_a_turned_edge(true);
    EXPECT_EQ(irregular(improve_quad_valences(turned)), 12u);
    QuadValenceOptions o;
    o.max_crease_deg = 180.0;
    const PolyMesh out = improve_quad_valences(turned, o);
    EXPECT_EQ(irregular(out), 8u);
    expect_closed_manifold(out, 2);
}

// The staircase of voxel faces (no smoothing, no fixes) of a turned torus and of a hollow sphere: most
// irregular vertices go, the mesh stays a closed manifold of the same Euler characteristic, and every
// output vertex is the mean of the input vertices mapped to it.
TEST(QuadValenceFix, StaircaseKeepsItsTopology) {
    Mat4 turn = Mat4::Identity();
    turn.topLeftCorner<3, 3>() = Eigen::AngleAxisd(0.4, Vec3(1, 2, 0).normalized()).toRotationMatrix();
    for (const SdfNodePtr& solid : {make_transform(make_torus(1.0, 0.35), turn), make_difference({make_sphere(1.0), make_sphere(0.6)})}) {
        CsgSource src(solid, "solid");
        VoxelQuadOptions vo;
        vo.voxel_size = 0.1;
        vo.fix_connectivity = false;
        vo.smoothing_rounds = 0;
        const PolyMesh staircase = voxel_quad_mesh(RangeImageSet{}, &src, vo);
        const MeshReport before = check_mesh(staircase);
        std::vector<uint32_t> vertex_of;
        QuadValenceStats st;
        const PolyMesh out = improve_quad_valences(staircase, {}, &vertex_of, &st);
        expect_closed_manifold(out, before.euler_characteristic);
        EXPECT_EQ(st.irregular_before, irregular(staircase));
        EXPECT_EQ(st.irregular_after, irregular(out));
        EXPECT_LT(3 * st.irregular_after, st.irregular_before);
        // Each collapse removes one face and one vertex.
        EXPECT_EQ(staircase.face_count() - out.face_count(), st.diagonal_collapses);
        EXPECT_EQ(staircase.vertex_count() - out.vertex_count(), st.diagonal_collapses);
        ASSERT_EQ(vertex_of.size(), staircase.vertex_count());
        std::vector<Vec3> sum(out.vertex_count(), Vec3::Zero());
        std::vector<int> count(out.vertex_count(), 0);
        for (size_t v = 0; v < vertex_of.size(); ++v) {
            ASSERT_LT(vertex_of[v], out.vertex_count());
            sum[vertex_of[v]] += staircase.positions[v];
            ++count[vertex_of[v]];
        }
        for (size_t v = 0; v < out.vertex_count(); ++v) {
            ASSERT_GT(count[v], 0);
            EXPECT_LT((out.positions[v] - sum[v] / count[v]).norm(), 1e-12);
        }
    }
}

// Two dislocations no single operation cancels: an edge turned (valence 3 at p(2, 3) and p(3, 3), 5 at p(2, 2)
// and p(3, 4)), then the pair p(2, 3)-p(2, 2) moved a step away by a second turn (to 3 at p(1, 2), 5 at
// p(1, 1)). Every single operation there gains nothing, so the greedy alone stops; a chain of two (the move
// back, gain 0, then the turn back, gain 4) gives the regular cube again: 8 valence-3 corners, the rest 4.
TEST(QuadValenceFix, MovedDislocationsNeedTheLookAhead) {
    const int n = 6;
    PolyMesh cube = subdivided_cube(n);
    turn_edge_on_side_x0(cube, 2, 2);
    turn_edge_on_side_x0(cube, 1, 1);
    const size_t vertices = size_t(6 * n * n + 2), faces = size_t(6 * n * n);
    EXPECT_EQ(valence_histogram(cube), (std::map<size_t, size_t>{{3, 10}, {4, vertices - 12}, {5, 2}}));
    expect_closed_manifold(cube, 2);

    QuadValenceOptions greedy;
    greedy.lookahead_depth = 1;
    QuadValenceStats st;
    const PolyMesh stuck = improve_quad_valences(cube, greedy, nullptr, &st);
    EXPECT_EQ(st.diagonal_collapses + st.edge_rotations, 0u);
    EXPECT_EQ(irregular(stuck), 12u);

    const std::map<size_t, size_t> regular{{3, 8}, {4, vertices - 8}};
    for (int depth : {2, QuadValenceOptions{}.lookahead_depth}) {
        QuadValenceOptions o;
        o.lookahead_depth = depth;
        const PolyMesh out = improve_quad_valences(cube, o, nullptr, &st);
        EXPECT_EQ(valence_histogram(out), regular) << "depth " << depth;
        EXPECT_EQ(out.face_count(), faces);
        EXPECT_EQ(st.irregular_after, 8u);
        EXPECT_GE(st.chains, 1u);
        expect_closed_manifold(out, 2);
    }
}

TEST(QuadValenceFix, RefusesOpenOrNonQuadMeshes) {
    PolyMesh one;
    one.positions = {Vec3(0, 0, 0), Vec3(1, 0, 0), Vec3(1, 1, 0), Vec3(0, 1, 0)};
    one.add_face({0, 1, 2, 3});
    EXPECT_THROW(improve_quad_valences(one), InputError);
    PolyMesh triangle;
    triangle.positions = {Vec3(0, 0, 0), Vec3(1, 0, 0), Vec3(1, 1, 0)};
    triangle.add_face({0, 1, 2});
    EXPECT_THROW(improve_quad_valences(triangle), InputError);
    QuadValenceOptions bad;
    bad.max_normal_turn_deg = -1.0;
    EXPECT_THROW(improve_quad_valences(subdivided_cube(1), bad), InputError);
    QuadValenceOptions no_depth;
    no_depth.lookahead_depth = 0;
    EXPECT_THROW(improve_quad_valences(subdivided_cube(1), no_depth), InputError);
}
