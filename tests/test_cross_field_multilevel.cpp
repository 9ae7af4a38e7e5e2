// The multilevel cross-field solve against the direct one on graphs large enough to take it: the energy of
// the returned unit field within a few percent of the direct solve's, the same singularities (Poincare-Hopf
// on a sphere and a torus, the cube's 8 corners), and bitwise the same result for 1 and 2 threads.
#include <gtest/gtest.h>

#include <chrono>
#include <cstdio>
#include <random>
#include <cstdlib>

#include <tbb/global_control.h>

#include "cross_field_meshes.h"

namespace {

// Edges from every face of a torus(nu, nv) grid to the same-parity faces of the cells two rings away along
// both grid directions and one diagonal: +4 edges per face, like the overlaps between range images (more
// neighbours, each farther away than face adjacency).
void add_ring_edges(FieldGraph& g, int nu, int nv) {
    auto face = [&](int i, int j, int parity) {
        return uint32_t(2 * (((i + nu) % nu) * nv + ((j + nv) % nv)) + parity);
    };
    for (int i = 0; i < nu; ++i)
        for (int j = 0; j < nv; ++j)
            for (int parity = 0; parity < 2; ++parity) {
                const uint32_t f = face(i, j, parity);
                g.edges.push_back({f, face(i + 2, j, parity)});
                g.edges.push_back({f, face(i, j + 2, parity)});
                g.edges.push_back({f, face(i + 2, j + 1, 1 - parity)});
                g.edges.push_back({f, face(i + 1, j - 2, 1 - parity)});
            }
    g.edge_weight.assign(g.edges.size(), 1.0);
}

// Hard alignment of the faces touching a cube edge to that edge (as in test_cross_field.cpp).
void align_cube_edges(const Mesh& m, FieldGraph& g) {
    g.align_direction.assign(m.face.size(), Vec3::Zero());
    g.align_weight.assign(m.face.size(), 0.0);
    for (size_t f = 0; f < m.face.size(); ++f)
        for (int c = 0; c < 3; ++c) {
            const Vec3& p = m.vertex[m.face[f][c]];
            int on_side = 0, free_axis = -1;
            for (int k = 0; k < 3; ++k) {
                if (std::abs(std::abs(p[k]) - 1.0) < 1e-9) ++on_side;
                else free_axis = k;
            }
            if (on_side < 2 || free_axis < 0) continue;
            Vec3 d = Vec3::Zero();
            d[free_axis] = 1.0;
            g.align_direction[f] = d;
            g.align_weight[f] = FieldGraph::hard;
        }
}

CrossFieldResult solve(const FieldGraph& g, CrossFieldMethod method, CrossFieldOptions o = {}) {
    o.method = method;
    const auto t0 = std::chrono::steady_clock::now();
    CrossFieldResult r = solve_cross_field(g, o);
    const double s = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
    std::printf("  %s: %zu nodes, energy %.6g, %.3f s, %zu levels, %d eigen iterations\n",
                method == CrossFieldMethod::Direct ? "direct    " : "multilevel", g.normal.size(),
                r.smoothness_energy, s, r.levels.size(), r.eigen_iterations);
    return r;
}

}  // namespace

TEST(CrossFieldMultilevel, TorusWithRingEdgesMatchesDirectSmoothestFieldEnergy) {
    // Stretched along x: a torus of revolution has (nearly) repeated smallest eigenvalues, so "the" smoothest
    // field is not unique and the direct inverse iteration does not converge in 200 steps; stretched, it
    // does in ~45. The singularity count is not compared here: the smallest eigenvalues stay close, and the
    // multilevel lands on a field with one more +-pair of singularities (12 against 8) at 1% less energy.
    // The sphere and cube tests below compare singularities where they are unambiguous.
    const int nu = 160, nv = 64;  // 20k faces, ~11 edges per face
    Mesh m = torus(1.0, 0.4, nu, nv);
    for (Vec3& v : m.vertex) v.x() *= 1.5;
    FieldGraph g = mesh_graph(m);
    add_ring_edges(g, nu, nv);
    CrossFieldOptions o;
    o.max_eigen_iterations = 200;
    const CrossFieldResult direct = solve(g, CrossFieldMethod::Direct, o);
    const CrossFieldResult ml = solve(g, CrossFieldMethod::Multilevel, o);
    ASSERT_GE(ml.levels.size(), 2u);
    EXPECT_TRUE(direct.levels.empty());
    EXPECT_EQ(ml.unaligned_components, 1);
    EXPECT_NEAR(ml.smoothness_energy / direct.smoothness_energy, 1.0, 0.03);
    const std::vector<int> qd = singularity_quarters(m, g, direct.direction), qm = singularity_quarters(m, g, ml.direction);
    EXPECT_EQ(sum(qd), 0);
    EXPECT_EQ(sum(qm), 0);  // Poincare-Hopf
}

TEST(CrossFieldMultilevel, SphereSmoothestFieldHasTheDirectSolvesEightCones) {
    const Mesh m = icosphere(5);  // 20480 faces
    const FieldGraph g = mesh_graph(m);
    const CrossFieldResult direct = solve(g, CrossFieldMethod::Direct);
    const CrossFieldResult ml = solve(g, CrossFieldMethod::Multilevel);
    ASSERT_GE(ml.levels.size(), 2u);
    // The sphere's smallest eigenvalue is repeated (symmetry): the direct inverse iteration stops at 40 steps
    // unconverged, and the multilevel's field is 7% smoother. So bound the energy from above only.
    EXPECT_LT(ml.smoothness_energy, 1.03 * direct.smoothness_energy);
    const std::vector<int> qd = singularity_quarters(m, g, direct.direction), qm = singularity_quarters(m, g, ml.direction);
    EXPECT_EQ(sum(qm), 8);
    EXPECT_EQ(count_nonzero(qd), 8);
    EXPECT_EQ(count_nonzero(qm), 8);
    for (int x : qm) EXPECT_TRUE(x == 0 || x == 1) << x;
}

TEST(CrossFieldMultilevel, HardAlignedCubeHasEightCornerCones) {
    const Mesh m = cube(40);  // 19200 faces
    FieldGraph g = mesh_graph(m);
    align_cube_edges(m, g);
    const CrossFieldResult direct = solve(g, CrossFieldMethod::Direct);
    const CrossFieldResult ml = solve(g, CrossFieldMethod::Multilevel);
    ASSERT_GE(ml.levels.size(), 2u);
    EXPECT_EQ(ml.hard_constraints, direct.hard_constraints);
    EXPECT_EQ(ml.unaligned_components, 0);
    // The exact field is constant per face (energy only at the creases); allow a few % of it.
    EXPECT_LT(ml.smoothness_energy, 1.03 * direct.smoothness_energy + 1e-9);
    const std::vector<int> q = singularity_quarters(m, g, ml.direction);
    EXPECT_EQ(count_nonzero(q), 8);
    for (size_t v = 0; v < m.vertex.size(); ++v) {
        const bool corner = (m.vertex[v].cwiseAbs() - Vec3::Ones()).norm() < 1e-9;
        EXPECT_EQ(q[v], corner ? 1 : 0) << "vertex " << v;
    }
}

TEST(CrossFieldMultilevel, SoftAlignedTorusMatchesDirectAndHasNoSingularities) {
    const int nu = 160, nv = 64;
    const Mesh m = torus(1.0, 0.4, nu, nv);
    FieldGraph g = mesh_graph(m);
    add_ring_edges(g, nu, nv);
    // Sparse soft alignment to the parallels (every 97th face), like the product's feature constraints.
    g.align_direction.assign(m.face.size(), Vec3::Zero());
    g.align_weight.assign(m.face.size(), 0.0);
    for (size_t f = 0; f < m.face.size(); f += 97) {
        const Vec3 c = face_centroid(m, int(f));
        g.align_direction[f] = Vec3(-c.y(), c.x(), 0.0);
        g.align_weight[f] = 1.0;
    }
    const CrossFieldResult direct = solve(g, CrossFieldMethod::Direct);
    const CrossFieldResult ml = solve(g, CrossFieldMethod::Multilevel);
    ASSERT_GE(ml.levels.size(), 2u);
    EXPECT_EQ(ml.unaligned_components, 0);
    EXPECT_NEAR(ml.smoothness_energy / direct.smoothness_energy, 1.0, 0.03);
    const std::vector<int> qd = singularity_quarters(m, g, direct.direction), qm = singularity_quarters(m, g, ml.direction);
    EXPECT_EQ(count_nonzero(qd), 0);
    EXPECT_EQ(count_nonzero(qm), 0);
    double worst = 0;
    for (size_t f = 0; f < m.face.size(); ++f)
        worst = std::max(worst, std::abs(cross_rotation_angle(g.normal[f], direct.direction[f], g.normal[f], ml.direction[f])));
    EXPECT_LT(worst * 180 / 3.14159265358979, 5.0);
}

TEST(CrossFieldMultilevel, SameResultForOneAndTwoThreadsAndAutomaticSwitch) {
    const int nu = 160, nv = 64;
    Mesh m = torus(1.0, 0.4, nu, nv);
    FieldGraph g = mesh_graph(m);
    add_ring_edges(g, nu, nv);
    // Both smoothers: the unaligned torus (eigenvector), then the same with one hard face (linear solve).
    FieldGraph aligned = g;
    aligned.align_direction.assign(m.face.size(), Vec3::Zero());
    aligned.align_weight.assign(m.face.size(), 0.0);
    aligned.align_direction[5] = Vec3(0, 0, 1).cross(g.normal[5]);
    aligned.align_weight[5] = FieldGraph::hard;
    for (const FieldGraph* graph : {&g, &aligned}) {
        CrossFieldResult one, two;
        {
            tbb::global_control c(tbb::global_control::max_allowed_parallelism, 1);
            one = solve(*graph, CrossFieldMethod::Automatic);
        }
        {
            tbb::global_control c(tbb::global_control::max_allowed_parallelism, 2);
            two = solve(*graph, CrossFieldMethod::Automatic);
        }
        ASSERT_GE(one.levels.size(), 2u);  // 20480 nodes: above the default threshold
        ASSERT_EQ(one.direction.size(), two.direction.size());
        for (size_t i = 0; i < one.direction.size(); ++i) ASSERT_EQ(one.direction[i], two.direction[i]) << i;
        EXPECT_EQ(one.smoothness_energy, two.smoothness_energy);
    }
    // Below the threshold Automatic stays direct.
    CrossFieldOptions o;
    o.multilevel_threshold = 30000;
    EXPECT_TRUE(solve_cross_field(g, o).levels.empty());
}

// Measurement, not a check: run with --gtest_also_run_disabled_tests --gtest_filter='*MultilevelTiming*'.
TEST(CrossFieldMultilevelTiming, DISABLED_Torus300kNodes) {
    const int nu = 480, nv = 320;  // 307k faces
    const Mesh m = torus(1.0, 0.35, nu, nv);
    FieldGraph sparse = mesh_graph(m);
    FieldGraph dense = sparse;
    // ~15 edges per node: the face adjacency plus random edges to faces up to two cells away (as in
    // test_cross_field.cpp's timing).
    std::mt19937 rng(3);
    std::uniform_int_distribution<int> step(-2, 2);
    for (size_t k = 0; k < 6 * m.face.size(); ++k) {
        const int f = int(k % m.face.size());
        const int cell = f / 2, i = cell / nv, j = cell % nv;
        const uint32_t other = uint32_t(2 * (((i + step(rng) + nu) % nu) * nv + (j + step(rng) + nv) % nv) + (rng() & 1));
        if (other != uint32_t(f)) dense.edges.push_back({uint32_t(f), other});
    }
    dense.edge_weight.assign(dense.edges.size(), 1.0);
    auto align = [&](FieldGraph g) {
        g.align_direction.assign(m.face.size(), Vec3::Zero());
        g.align_weight.assign(m.face.size(), 0.0);
        for (size_t f = 0; f < m.face.size(); f += 97) {
            const Vec3 c = face_centroid(m, int(f));
            g.align_direction[f] = Vec3(-c.y(), c.x(), 0.0);
            g.align_weight[f] = 1.0;
        }
        return g;
    };
    const bool with_direct = std::getenv("RANGEQUAD_TIMING_DIRECT") != nullptr;
    for (const FieldGraph* base : {&sparse, &dense})
        for (bool aligned : {true, false}) {
            const FieldGraph g = aligned ? align(*base) : *base;
            std::printf("%.1f edges per node, %s\n", 2.0 * g.edges.size() / g.normal.size(), aligned ? "aligned" : "eigenvector");
            const CrossFieldResult r = solve(g, CrossFieldMethod::Multilevel);
            std::printf("  assemble %.3f, coarsest factor %.3f, solve %.3f\n", r.assemble_seconds, r.factor_seconds, r.solve_seconds);
            for (const auto& l : r.levels)
                std::printf("    level %zu nodes %zu entries: build %.3f s, smooth %.3f s (%d iterations)\n", l.nodes,
                            l.entries, l.build_seconds, l.smooth_seconds, l.smoothing_iterations);
            if (with_direct) {
                const CrossFieldResult d = solve(g, CrossFieldMethod::Direct);
                std::printf("  energy ratio multilevel / direct %.4f\n", r.smoothness_energy / d.smoothness_energy);
            }
            std::fflush(stdout);
        }
}
