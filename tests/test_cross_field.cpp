// Cross-fields on meshes built in code (faces = nodes, face adjacency = edges) against topology and analytic
// answers: Poincare-Hopf on a sphere and a torus, the 8 corner singularities of an edge-aligned cube, a
// torus aligned to its principal directions without singularities; transport and matching identities.
#include <gtest/gtest.h>

#include <chrono>
#include <cmath>
#include <cstdio>
#include <map>
#include <random>

#include "rangequad/core/error.h"
#include "rangequad/field/cross_field.h"
#include "cross_field_meshes.h"

using namespace rangequad;


TEST(CrossFieldTransport, MovesNormalsAndTangentsByTheMinimalRotation) {
    std::mt19937 rng(7);
    std::normal_distribution<double> g;
    for (int i = 0; i < 200; ++i) {
        const Vec3 a = Vec3(g(rng), g(rng), g(rng)).normalized(), b = Vec3(g(rng), g(rng), g(rng)).normalized();
        EXPECT_LT((transport(a, a, b) - b).norm(), 1e-12);
        const Vec3 axis = a.cross(b);
        EXPECT_LT((transport(axis, a, b) - axis).norm(), 1e-12);  // the hinge stays put
        Vec3 v = Vec3(g(rng), g(rng), g(rng));
        v -= a * a.dot(v);
        const Vec3 t = transport(v, a, b);
        EXPECT_NEAR(t.norm(), v.norm(), 1e-12);
        EXPECT_NEAR(t.dot(b), 0.0, 1e-12);
        // The same rotation as Eigen's minimal quaternion.
        EXPECT_LT((t - Eigen::Quaterniond::FromTwoVectors(a, b) * v).norm(), 1e-9);
    }
    // Opposite normals: still a rotation onto the other plane.
    const Vec3 n(0, 0, 1), v(0.6, 0.8, 0);
    const Vec3 t = transport(v, n, -n);
    EXPECT_NEAR(t.norm(), 1.0, 1e-12);
    EXPECT_NEAR(t.dot(n), 0.0, 1e-12);
    EXPECT_LT((transport(n, n, -n) + n).norm(), 1e-12);
}

TEST(CrossFieldMatching, RecoversQuarterTurnsAndResiduals) {
    std::mt19937 rng(11);
    std::normal_distribution<double> g;
    std::uniform_real_distribution<double> residual(-0.78, 0.78);  // inside (-pi/4, pi/4)
    for (int i = 0; i < 200; ++i) {
        const Vec3 na = Vec3(g(rng), g(rng), g(rng)).normalized();
        Vec3 nb = (na + 0.8 * Vec3(g(rng), g(rng), g(rng))).normalized();
        Vec3 ua = Vec3(g(rng), g(rng), g(rng));
        ua = (ua - na * na.dot(ua)).normalized();
        const Vec3 t = transport(ua, na, nb);
        for (int k = 0; k < 4; ++k) {
            const Vec3 exact = rotate_about(t, nb, k * kPi / 2);
            EXPECT_EQ(cross_matching(na, ua, nb, exact), k);
            EXPECT_NEAR(cross_rotation_angle(na, ua, nb, exact), 0.0, 1e-12);
            const double eps = residual(rng);
            const Vec3 ub = rotate_about(t, nb, k * kPi / 2 + eps);
            EXPECT_EQ(cross_matching(na, ua, nb, ub), k);
            EXPECT_NEAR(cross_rotation_angle(na, ua, nb, ub), eps, 1e-12);
        }
    }
    // Residuals lie in (-pi/4, pi/4]: just past the midpoint, the next quarter turn is the match.
    const Vec3 n(0, 0, 1), x(1, 0, 0);
    EXPECT_EQ(cross_matching(n, x, n, rotate_about(x, n, kPi / 4 + 1e-6)), 1);
    EXPECT_NEAR(cross_rotation_angle(n, x, n, rotate_about(x, n, kPi / 4 + 1e-6)), -kPi / 4 + 1e-6, 1e-12);
    EXPECT_EQ(cross_matching(n, x, n, rotate_about(x, n, -kPi / 2 - 0.1)), 3);
}

TEST(CrossFieldSolve, SphereSmoothestFieldObeysPoincareHopf) {
    const Mesh m = icosphere(3);
    const FieldGraph g = mesh_graph(m);
    const CrossFieldResult r = solve_cross_field(g);
    ASSERT_EQ(r.direction.size(), m.face.size());
    EXPECT_EQ(r.components, 1);
    EXPECT_EQ(r.unaligned_components, 1);
    EXPECT_EQ(r.hard_constraints, 0);
    EXPECT_GT(r.eigen_iterations, 0);
    for (size_t f = 0; f < m.face.size(); ++f) {
        EXPECT_NEAR(r.direction[f].norm(), 1.0, 1e-12);
        EXPECT_NEAR(r.direction[f].dot(g.normal[f]), 0.0, 1e-12);
    }
    const std::vector<int> q = singularity_quarters(m, g, r.direction);
    EXPECT_EQ(sum(q), 8);  // index 2 = chi(sphere), in quarters
    // The smoothest field has only +1/4 cones, the cube-like arrangement, and no +-pairs.
    for (int x : q) EXPECT_TRUE(x == 0 || x == 1) << x;
    EXPECT_EQ(count_nonzero(q), 8);
}

TEST(CrossFieldSolve, SmoothestFieldIsSmootherThanAlignedOnes) {
    // The eigenvector minimises the Rayleigh quotient: any other unit field has more energy.
    const Mesh m = icosphere(2);
    FieldGraph g = mesh_graph(m);
    const double smoothest = solve_cross_field(g).smoothness_energy;
    g.align_direction.resize(m.face.size());
    g.align_weight.assign(m.face.size(), 1.0);
    for (size_t f = 0; f < m.face.size(); ++f) g.align_direction[f] = Vec3(0, 0, 1).cross(g.normal[f]) + Vec3(1e-3, 0, 0);
    CrossFieldOptions o;
    o.alignment_strength = 100.0;
    const double aligned = solve_cross_field(g, o).smoothness_energy;
    EXPECT_LT(smoothest, aligned);
    EXPECT_GT(smoothest, 0.0);
}

TEST(CrossFieldSolve, TorusSmoothestFieldHasIndexSumZero) {
    const Mesh m = torus(1.0, 0.4, 48, 20);
    const FieldGraph g = mesh_graph(m);
    const CrossFieldResult r = solve_cross_field(g);
    const std::vector<int> q = singularity_quarters(m, g, r.direction);
    EXPECT_EQ(sum(q), 0);
}

TEST(CrossFieldSolve, TorusAlignedToPrincipalDirectionsHasNoSingularities) {
    const double R = 1.0, rr = 0.4;
    const Mesh m = torus(R, rr, 64, 24);
    FieldGraph g = mesh_graph(m);
    // Principal directions of a torus: the parallels (d/dtheta) and the meridians.
    std::vector<Vec3> truth(m.face.size());
    g.align_direction.resize(m.face.size());
    g.align_weight.assign(m.face.size(), 1.0);
    double mean_area = 0;
    for (size_t f = 0; f < m.face.size(); ++f) {
        const Vec3 c = face_centroid(m, int(f));
        const double theta = std::atan2(c.y(), c.x());
        Vec3 d(-std::sin(theta), std::cos(theta), 0.0);
        truth[f] = (d - g.normal[f] * g.normal[f].dot(d)).normalized();
        // A slightly noisy target, so the test measures the solve rather than copying the input.
        g.align_direction[f] = rotate_about(truth[f], g.normal[f], 0.05 * std::sin(7.0 * f));
        mean_area += g.area[f] / m.face.size();
    }
    CrossFieldOptions o;
    o.alignment_strength = 1.0 / mean_area;  // per face: alignment as strong as one edge
    const CrossFieldResult r = solve_cross_field(g, o);
    EXPECT_EQ(r.unaligned_components, 0);
    EXPECT_EQ(r.eigen_iterations, 0);
    const std::vector<int> q = singularity_quarters(m, g, r.direction);
    EXPECT_EQ(count_nonzero(q), 0);
    double worst = 0;
    for (size_t f = 0; f < m.face.size(); ++f) worst = std::max(worst, cross_difference_deg(g.normal[f], r.direction[f], truth[f]));
    EXPECT_LT(worst, 2.0);
}

TEST(CrossFieldSolve, CubeWithHardEdgeAlignmentHasEightCornerCones) {
    const Mesh m = cube(4);  // 32 triangles per face
    FieldGraph g = mesh_graph(m);
    g.align_direction.assign(m.face.size(), Vec3::Zero());
    g.align_weight.assign(m.face.size(), 0.0);
    int touching = 0;
    for (size_t f = 0; f < m.face.size(); ++f)
        for (int c = 0; c < 3; ++c) {
            const Vec3& p = m.vertex[m.face[f][c]];
            int on_side = 0, free_axis = -1;
            for (int k = 0; k < 3; ++k) {
                if (std::abs(std::abs(p[k]) - 1.0) < 1e-9) ++on_side;
                else free_axis = k;
            }
            if (on_side < 2 || free_axis < 0) continue;  // not on an edge (corners: the other corner decides)
            Vec3 d = Vec3::Zero();
            d[free_axis] = 1.0;
            g.align_direction[f] = d;
            g.align_weight[f] = FieldGraph::hard;
        }
    for (double w : g.align_weight) touching += w == FieldGraph::hard;
    const CrossFieldResult r = solve_cross_field(g);
    EXPECT_EQ(r.hard_constraints, touching);
    EXPECT_GT(touching, 0);
    EXPECT_LT(touching, int(m.face.size()));
    double worst = 0;
    for (size_t f = 0; f < m.face.size(); ++f) {
        const Vec3& n = g.normal[f];
        const int normal_axis = std::abs(n.x()) > 0.5 ? 0 : std::abs(n.y()) > 0.5 ? 1 : 2;
        Vec3 axis = Vec3::Zero();
        axis[(normal_axis + 1) % 3] = 1.0;
        worst = std::max(worst, cross_difference_deg(n, r.direction[f], axis));
    }
    EXPECT_LT(worst, 2.0);
    const std::vector<int> q = singularity_quarters(m, g, r.direction);
    EXPECT_EQ(count_nonzero(q), 8);
    for (size_t v = 0; v < m.vertex.size(); ++v) {
        const bool corner = (m.vertex[v].cwiseAbs() - Vec3::Ones()).norm() < 1e-9;
        EXPECT_EQ(q[v], corner ? 1 : 0) << "vertex " << v;
    }
}

namespace {
// A flat n x n grid of squares (two nodes each), normal +z, 4-neighbour adjacency.
FieldGraph flat_grid(int n, const Vec3& normal = Vec3(0, 0, 1)) {
    FieldGraph g;
    for (int i = 0; i < n * n * 2; ++i) {
        g.normal.push_back(normal);
        g.area.push_back(0.5);
    }
    for (int i = 0; i < n; ++i)
        for (int j = 0; j < n; ++j) {
            const uint32_t a = uint32_t(2 * (i * n + j));
            g.edges.push_back({a, a + 1});
            if (i + 1 < n) g.edges.push_back({a + 1, uint32_t(2 * ((i + 1) * n + j))});
            if (j + 1 < n) g.edges.push_back({a + 1, uint32_t(2 * (i * n + j + 1))});
        }
    g.edge_weight.assign(g.edges.size(), 1.0);
    return g;
}
}  // namespace

TEST(CrossFieldSolve, FlatGridFollowsOneSoftConstraintEverywhere) {
    FieldGraph g = flat_grid(10, Vec3(1, 2, 3).normalized());
    const Vec3 n = g.normal[0];
    g.align_direction.assign(g.normal.size(), Vec3::Zero());
    g.align_weight.assign(g.normal.size(), 0.0);
    const Vec3 target = n.cross(Vec3(0.3, -1, 0.2)).normalized();
    g.align_direction[17] = target;
    g.align_weight[17] = 1.0;
    const CrossFieldResult r = solve_cross_field(g);
    for (const Vec3& u : r.direction) EXPECT_LT(cross_difference_deg(n, u, target), 1e-6);
    EXPECT_LT(r.smoothness_energy, 1e-20);
}

TEST(CrossFieldSolve, UnalignedFlatGridIsConstant) {
    const FieldGraph g = flat_grid(12, Vec3(0, 0, -1));
    const CrossFieldResult r = solve_cross_field(g);
    EXPECT_EQ(r.unaligned_components, 1);
    for (const Vec3& u : r.direction) EXPECT_LT(cross_difference_deg(g.normal[0], u, r.direction[0]), 1e-6);
}

TEST(CrossFieldSolve, ComponentsAreSolvedIndependently) {
    const Mesh m = icosphere(2);
    const FieldGraph sphere = mesh_graph(m);
    const CrossFieldResult alone = solve_cross_field(sphere);
    // Sphere (unaligned), then a grid with a soft constraint, then an isolated node with a hard one.
    FieldGraph g = sphere;
    const FieldGraph grid = flat_grid(5);
    const uint32_t offset = uint32_t(g.normal.size());
    for (size_t i = 0; i < grid.normal.size(); ++i) {
        g.normal.push_back(grid.normal[i]);
        g.area.push_back(grid.area[i]);
    }
    for (const auto& e : grid.edges) g.edges.push_back({e[0] + offset, e[1] + offset});
    g.edge_weight.resize(g.edges.size(), 1.0);
    g.normal.push_back(Vec3(1, 0, 0));
    g.area.push_back(1.0);
    g.align_direction.assign(g.normal.size(), Vec3::Zero());
    g.align_weight.assign(g.normal.size(), 0.0);
    g.align_direction[offset + 3] = Vec3(1, 1, 0);
    g.align_weight[offset + 3] = 2.0;
    g.align_direction.back() = Vec3(0, 1, 1);
    g.align_weight.back() = FieldGraph::hard;
    const CrossFieldResult r = solve_cross_field(g);
    EXPECT_EQ(r.components, 3);
    EXPECT_EQ(r.unaligned_components, 1);
    EXPECT_EQ(r.hard_constraints, 1);
    for (size_t f = 0; f < m.face.size(); ++f) EXPECT_LT((r.direction[f] - alone.direction[f]).norm(), 1e-6) << f;
    for (size_t i = offset; i < offset + grid.normal.size(); ++i)
        EXPECT_LT(cross_difference_deg(g.normal[i], r.direction[i], Vec3(1, 1, 0).normalized()), 1e-6);
    EXPECT_LT(cross_difference_deg(Vec3(1, 0, 0), r.direction.back(), Vec3(0, 1, 1).normalized()), 1e-9);
}

TEST(CrossFieldSolve, IsDeterministic) {
    const Mesh m = torus(1.0, 0.3, 40, 16);
    const FieldGraph g = mesh_graph(m);
    const CrossFieldResult a = solve_cross_field(g), b = solve_cross_field(g);
    ASSERT_EQ(a.direction.size(), b.direction.size());
    for (size_t i = 0; i < a.direction.size(); ++i) EXPECT_EQ(a.direction[i], b.direction[i]);
    EXPECT_EQ(a.smoothness_energy, b.smoothness_energy);
}

TEST(CrossFieldSolve, RejectsMalformedGraphsByName) {
    const FieldGraph good = flat_grid(3);
    auto expect_error = [](FieldGraph g, const std::string& needle) {
        try {
            solve_cross_field(g);
            ADD_FAILURE() << "no error for " << needle;
        } catch (const InputError& e) {
            EXPECT_NE(std::string(e.what()).find(needle), std::string::npos) << e.what();
        }
    };
    FieldGraph g = good;
    g.area.pop_back();
    expect_error(g, "area has");
    g = good;
    g.edge_weight.pop_back();
    expect_error(g, "edge_weight has");
    g = good;
    g.edges[2] = {0, 99};
    expect_error(g, "edge 2 (0, 99)");
    g = good;
    g.edges[1] = {4, 4};
    expect_error(g, "edge 1 joins node 4 to itself");
    g = good;
    g.normal[5] *= 2.0;
    expect_error(g, "normal 5 is not unit");
    g = good;
    g.edge_weight[0] = 0.0;
    expect_error(g, "edge_weight 0");
    g = good;
    g.align_weight.assign(g.normal.size(), 0.0);
    expect_error(g, "align_direction (0) and align_weight");
    g.align_direction.assign(g.normal.size(), Vec3(0, 0, 1));
    g.align_weight[3] = 1.0;
    expect_error(g, "align_direction 3 has no tangent part");
    g.align_weight[3] = -1.0;
    expect_error(g, "align_weight 3");
    EXPECT_TRUE(solve_cross_field(FieldGraph{}).direction.empty());
}

// Measurement, not a check: run with --gtest_also_run_disabled_tests --gtest_filter='*Timing*'.
TEST(CrossFieldTiming, DISABLED_Torus300kNodes) {
    const int nu = 480, nv = 320;  // 307k faces
    const Mesh m = torus(1.0, 0.35, nu, nv);
    FieldGraph g = mesh_graph(m);
    g.align_direction.assign(m.face.size(), Vec3::Zero());
    g.align_weight.assign(m.face.size(), 0.0);
    for (size_t f = 0; f < m.face.size(); f += 97) {  // sparse soft alignment
        const Vec3 c = face_centroid(m, int(f));
        g.align_direction[f] = Vec3(-c.y(), c.x(), 0.0);
        g.align_weight[f] = 1.0;
    }
    // SimplicialLDLT is measured on the sparse graph only: on the 15-edge one it took over 600 s (see the
    // branch's report), CHOLMOD is the default where available.
    auto run = [&](const char* what, const FieldGraph& graph, CrossFieldSolver solver = CrossFieldSolver::Automatic) {
        CrossFieldOptions o;
        o.solver = solver;
        const auto t0 = std::chrono::steady_clock::now();
        const CrossFieldResult r = solve_cross_field(graph, o);
        const double s = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
        std::printf("%s: %zu nodes, %zu edges (%.1f per node): total %.3f s (assemble %.3f, factor %.3f, solve %.3f)\n",
                    what, graph.normal.size(), graph.edges.size(), 2.0 * graph.edges.size() / graph.normal.size(), s,
                    r.assemble_seconds, r.factor_seconds, r.solve_seconds);
        std::fflush(stdout);
    };
    run("face adjacency, SimplicialLDLT", g, CrossFieldSolver::SimplicialLdlt);
    run("face adjacency", g);
    FieldGraph unaligned = g;
    unaligned.align_direction.clear();
    unaligned.align_weight.clear();
    run("face adjacency, unaligned (eigenvector)", unaligned);
    // Extra random edges to faces up to two grid cells away: ~15 edges per node.
    std::mt19937 rng(3);
    std::uniform_int_distribution<int> step(-2, 2);
    const size_t extra = 6 * m.face.size();
    for (size_t k = 0; k < extra; ++k) {
        const int f = int(k % m.face.size());
        const int cell = f / 2, i = cell / nv, j = cell % nv;
        const int i2 = (i + step(rng) + nu) % nu, j2 = (j + step(rng) + nv) % nv;
        const uint32_t other = uint32_t(2 * (i2 * nv + j2) + (rng() & 1));
        if (other == uint32_t(f)) continue;
        g.edges.push_back({uint32_t(f), other});
    }
    g.edge_weight.assign(g.edges.size(), 1.0);
    run("with overlap-like edges", g);
}
