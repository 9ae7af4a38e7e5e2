// The integer translation reduction (paper Sec. 6.2) against independent truth:
//  - small graphs whose ties, zeros and rows are derived by hand;
//  - brute force on random small graphs: the cycle equations are rebuilt by composing the affine maps
//    q -> i^r q + t symbolically along each walk, and the reduced system (ties + rows) must have exactly the
//    same complex solution space as the original (zero marks + every rotation-consistent 3-cycle and caller
//    cycle): nothing lost, nothing over-constrained;
//  - integer truth: node transforms X_n (rotation, integer translation) give edge transitions X_b X_a^-1 whose
//    translations satisfy every cycle; they must satisfy every tie, zero and row returned;
//  - a triangle grid (dual graph, vertex fans as caller cycles) whose spanning tree is zero reduces to
//    nothing without singularities, and keeps the right solution space with one;
//  - the same result for 1 and 2 threads.
#include <gtest/gtest.h>

#include <algorithm>
#include <complex>
#include <cstdio>
#include <map>
#include <optional>
#include <random>
#include <set>
#include <stdexcept>

#include <Eigen/Dense>
#include <tbb/global_control.h>

#include "rangequad/param/translation_reduction.h"

using namespace rangequad;

namespace {

using Cx = std::complex<double>;

Cx power_of_i(int k) {
    static const Cx p[4] = {Cx(1, 0), Cx(0, 1), Cx(-1, 0), Cx(0, -1)};
    return p[k & 3];
}

struct Graph {
    size_t nodes = 0;
    std::vector<TransitionEdge> edges;
    std::vector<std::vector<CycleStep>> cycles;
};

// The translation part of the composition of the steps' affine maps, as coefficients over the edge
// translations, and the composed rotation. Forward: q -> i^r q + t; backward: q -> i^-r (q - t).
struct Composed {
    int rotation = 0;
    Eigen::VectorXcd translation;
};
Composed compose(const std::vector<TransitionEdge>& edges, const std::vector<CycleStep>& steps) {
    Composed x;
    x.translation = Eigen::VectorXcd::Zero(Eigen::Index(edges.size()));
    for (const CycleStep& s : steps) {
        const int r = edges[s.edge].rotation;
        const int rho = s.forward ? r : -r;
        x.translation *= power_of_i(rho);
        x.translation[s.edge] += s.forward ? Cx(1, 0) : -power_of_i(-r);
        x.rotation = (x.rotation + rho) & 3;
    }
    return x;
}

struct Triangle {
    uint32_t a, b, c;
};

// Every 3-cycle by brute force over node triples.
std::vector<std::vector<CycleStep>> brute_triangles(const Graph& g, std::vector<Triangle>* out = nullptr) {
    std::map<std::pair<uint32_t, uint32_t>, uint32_t> id;
    for (uint32_t e = 0; e < g.edges.size(); ++e) id[{g.edges[e].a, g.edges[e].b}] = e;
    auto step = [&](uint32_t x, uint32_t y, CycleStep& s) {
        if (auto it = id.find({x, y}); it != id.end()) return s = {it->second, true}, true;
        if (auto it = id.find({y, x}); it != id.end()) return s = {it->second, false}, true;
        return false;
    };
    std::vector<std::vector<CycleStep>> cycles;
    for (uint32_t a = 0; a < g.nodes; ++a)
        for (uint32_t b = a + 1; b < g.nodes; ++b)
            for (uint32_t c = b + 1; c < g.nodes; ++c) {
                CycleStep s0, s1, s2;
                if (step(a, b, s0) && step(b, c, s1) && step(c, a, s2)) {
                    cycles.push_back({s0, s1, s2});
                    if (out) out->push_back({a, b, c});
                }
            }
    return cycles;
}

size_t rank_of(const Eigen::MatrixXcd& m) {
    if (m.rows() == 0 || m.cols() == 0) return 0;
    Eigen::FullPivLU<Eigen::MatrixXcd> lu(m);
    lu.setThreshold(1e-9);
    return size_t(lu.rank());
}

// The reduction's own invariants, and that its system (ties + rows) has the same solution space over C as
// the original one.
void expect_equivalent(const Graph& g, const TranslationReduction& red) {
    const size_t ne = g.edges.size(), nr = red.representatives;
    ASSERT_EQ(red.representative.size(), ne);
    ASSERT_EQ(red.rotation_to_representative.size(), ne);
    // Representatives numbered in order of their smallest edge, which has rotation 0.
    int32_t next = 0;
    for (size_t e = 0; e < ne; ++e) {
        const int32_t r = red.representative[e];
        ASSERT_LT(r, int32_t(nr));
        if (r == next) {
            EXPECT_EQ(red.rotation_to_representative[e], 0) << "edge " << e;
            ++next;
        } else {
            ASSERT_LT(r, next) << "edge " << e << ": representatives not numbered by first edge";
        }
    }
    EXPECT_EQ(size_t(next), nr);
    EXPECT_EQ(red.stats.variables_after_step3, nr);
    EXPECT_EQ(red.stats.constraints_remaining, red.constraints.size());

    // Original system over the edge translations.
    std::vector<Eigen::VectorXcd> rows;
    size_t inconsistent = 0;
    for (size_t e = 0; e < ne; ++e)
        if (g.edges[e].zero_translation) rows.push_back(Eigen::VectorXcd::Unit(Eigen::Index(ne), Eigen::Index(e)));
    auto add_cycles = [&](const std::vector<std::vector<CycleStep>>& cycles) {
        for (const auto& c : cycles) {
            const Composed x = compose(g.edges, c);
            if (x.rotation != 0)
                ++inconsistent;
            else
                rows.push_back(x.translation);
        }
    };
    const auto triangles = brute_triangles(g);
    add_cycles(triangles);
    add_cycles(g.cycles);
    EXPECT_EQ(red.stats.three_cycles, triangles.size());
    EXPECT_EQ(red.stats.cycles_rotation_inconsistent, inconsistent);
    Eigen::MatrixXcd A(Eigen::Index(rows.size()), Eigen::Index(ne));
    for (size_t r = 0; r < rows.size(); ++r) A.row(Eigen::Index(r)) = rows[r].transpose();

    // Reduced: t = M T, B T = 0.
    Eigen::MatrixXcd M = Eigen::MatrixXcd::Zero(Eigen::Index(ne), Eigen::Index(nr));
    for (size_t e = 0; e < ne; ++e)
        if (red.representative[e] >= 0) M(Eigen::Index(e), red.representative[e]) = power_of_i(red.rotation_to_representative[e]);
    Eigen::MatrixXcd B = Eigen::MatrixXcd::Zero(Eigen::Index(red.constraints.size()), Eigen::Index(nr));
    for (size_t r = 0; r < red.constraints.size(); ++r) {
        std::set<uint32_t> vars;
        for (const TranslationTerm& t : red.constraints[r]) {
            ASSERT_LT(t.variable, nr);
            ASSERT_LT(t.rotation, 4);
            B(Eigen::Index(r), t.variable) += power_of_i(t.rotation);
            vars.insert(t.variable);
        }
        EXPECT_TRUE(std::is_sorted(red.constraints[r].begin(), red.constraints[r].end(),
                                   [](const TranslationTerm& x, const TranslationTerm& y) { return x.variable < y.variable; }));
        // Fewer than three representatives only with a coefficient that is not a unit.
        if (vars.size() < 3) {
            EXPECT_EQ(vars.size(), 2u) << "row " << r;
            EXPECT_GT(red.constraints[r].size(), 2u) << "row " << r << " is a plain tie";
        }
    }
    // Kernel of B (columns), then: every reduced solution solves the original system ...
    Eigen::MatrixXcd K;
    if (nr == 0)
        K = Eigen::MatrixXcd::Zero(0, 0);
    else if (B.rows() == 0)
        K = Eigen::MatrixXcd::Identity(Eigen::Index(nr), Eigen::Index(nr));
    else {
        Eigen::FullPivLU<Eigen::MatrixXcd> lu(B);
        lu.setThreshold(1e-9);
        K = lu.kernel();
        if (lu.rank() == Eigen::Index(nr)) K = Eigen::MatrixXcd::Zero(Eigen::Index(nr), 0);
    }
    const size_t reduced_dim = nr - rank_of(B);
    if (K.cols() > 0 && A.rows() > 0) EXPECT_LT((A * M * K).norm(), 1e-9) << "the reduction lost a constraint";
    // ... and the spaces have the same dimension (M is injective), so nothing was over-constrained.
    EXPECT_EQ(reduced_dim, ne - rank_of(A)) << "solution space dimension";
}

// Random closed walks of 3..8 steps: simple cycles found by a depth-first search, some with a retraced spur
// (a -> d -> a) or walked twice, which exercises the combination of repeated terms.
std::vector<std::vector<CycleStep>> random_walks(const Graph& g, size_t count, std::mt19937& rng) {
    std::vector<std::vector<std::pair<uint32_t, CycleStep>>> adj(g.nodes);
    for (uint32_t e = 0; e < g.edges.size(); ++e) {
        adj[g.edges[e].a].push_back({g.edges[e].b, {e, true}});
        adj[g.edges[e].b].push_back({g.edges[e].a, {e, false}});
    }
    std::vector<std::vector<CycleStep>> out;
    for (size_t attempt = 0; attempt < 50 * count && out.size() < count; ++attempt) {
        const uint32_t start = uint32_t(rng() % g.nodes);
        std::vector<CycleStep> walk;
        std::vector<uint32_t> at{start};
        const size_t length = 3 + rng() % 4;
        for (size_t k = 0; k + 1 < length; ++k) {
            const auto& nb = adj[at.back()];
            if (nb.empty()) break;
            const auto& [n, s] = nb[rng() % nb.size()];
            if (std::find(at.begin(), at.end(), n) != at.end()) break;
            walk.push_back(s);
            at.push_back(n);
        }
        if (walk.size() + 1 < length) continue;
        bool closed = false;
        for (const auto& [n, s] : adj[at.back()])
            if (n == start) {
                walk.push_back(s);
                closed = true;
                break;
            }
        if (!closed) continue;
        const int kind = int(rng() % 4);
        if (kind == 1 && !adj[start].empty()) {  // spur at the start
            const auto& [n, s] = adj[start][rng() % adj[start].size()];
            (void)n;
            walk.insert(walk.begin(), {s, {s.edge, !s.forward}});
        } else if (kind == 2) {
            const auto copy = walk;
            walk.insert(walk.end(), copy.begin(), copy.end());
        }
        out.push_back(walk);
    }
    return out;
}

Graph random_graph(std::mt19937& rng, size_t nodes, double density) {
    Graph g;
    g.nodes = nodes;
    std::uniform_real_distribution<double> u(0, 1);
    for (uint32_t a = 0; a < nodes; ++a)
        for (uint32_t b = a + 1; b < nodes; ++b)
            if (u(rng) < density) {
                TransitionEdge e;
                if (rng() % 2) e.a = a, e.b = b; else e.a = b, e.b = a;
                g.edges.push_back(e);
            }
    std::shuffle(g.edges.begin(), g.edges.end(), rng);
    return g;
}

// Edges that form a spanning forest, in breadth-first order from each component's smallest node.
std::vector<uint32_t> spanning_forest(size_t nodes, const std::vector<TransitionEdge>& edges) {
    std::vector<std::vector<std::pair<uint32_t, uint32_t>>> adj(nodes);
    for (uint32_t e = 0; e < edges.size(); ++e) {
        adj[edges[e].a].push_back({edges[e].b, e});
        adj[edges[e].b].push_back({edges[e].a, e});
    }
    std::vector<uint8_t> seen(nodes, 0);
    std::vector<uint32_t> tree;
    for (uint32_t s = 0; s < nodes; ++s) {
        if (seen[s]) continue;
        seen[s] = 1;
        std::vector<uint32_t> queue{s};
        for (size_t q = 0; q < queue.size(); ++q)
            for (const auto& [n, e] : adj[queue[q]])
                if (!seen[n]) seen[n] = 1, queue.push_back(n), tree.push_back(e);
    }
    return tree;
}

// Closed walks through k = 2 or 3 random non-forest edges joined by forest paths (which may overlap, so
// edges repeat and cancel). Two such walks through the same pair, joined the other way round, tie the pair
// with different rotations: tie loops that must make the pair zero, and rows whose representatives repeat.
std::vector<std::vector<CycleStep>> forest_walks(const Graph& g, const std::vector<uint32_t>& forest, size_t count,
                                                 std::mt19937& rng) {
    std::vector<int32_t> parent_edge(g.nodes, -1);
    std::vector<uint32_t> depth(g.nodes, 0), component(g.nodes);
    for (uint32_t n = 0; n < g.nodes; ++n) component[n] = n;
    std::vector<uint8_t> in_forest(g.edges.size(), 0);
    for (uint32_t e : forest) in_forest[e] = 1;
    // The forest as rooted trees.
    std::vector<std::vector<std::pair<uint32_t, uint32_t>>> adj(g.nodes);
    for (uint32_t e : forest) adj[g.edges[e].a].push_back({g.edges[e].b, e}), adj[g.edges[e].b].push_back({g.edges[e].a, e});
    std::vector<uint8_t> seen(g.nodes, 0);
    for (uint32_t r = 0; r < g.nodes; ++r) {
        if (seen[r]) continue;
        seen[r] = 1;
        std::vector<uint32_t> queue{r};
        for (size_t q = 0; q < queue.size(); ++q)
            for (const auto& [n, e] : adj[queue[q]])
                if (!seen[n]) {
                    seen[n] = 1, parent_edge[n] = int32_t(e), depth[n] = depth[queue[q]] + 1, component[n] = r;
                    queue.push_back(n);
                }
    }
    auto up = [&](uint32_t n) { const auto& x = g.edges[uint32_t(parent_edge[n])]; return x.a == n ? x.b : x.a; };
    // Steps from u to v along the forest (same component).
    auto path = [&](uint32_t u, uint32_t v) {
        std::vector<CycleStep> head, tail;
        while (u != v) {
            if (depth[u] >= depth[v]) {
                const uint32_t e = uint32_t(parent_edge[u]);
                head.push_back({e, g.edges[e].a == u});
                u = up(u);
            } else {
                const uint32_t e = uint32_t(parent_edge[v]);
                tail.push_back({e, g.edges[e].b == v});
                v = up(v);
            }
        }
        head.insert(head.end(), tail.rbegin(), tail.rend());
        return head;
    };
    std::vector<uint32_t> free_edges;
    for (uint32_t e = 0; e < g.edges.size(); ++e)
        if (!in_forest[e]) free_edges.push_back(e);
    std::vector<std::vector<CycleStep>> out;
    if (free_edges.size() < 2) return out;
    for (size_t attempt = 0; attempt < 20 * count && out.size() < count; ++attempt) {
        const size_t k = 2 + rng() % 2;
        std::vector<CycleStep> chosen;
        for (size_t j = 0; j < k; ++j) chosen.push_back({free_edges[rng() % free_edges.size()], rng() % 2 == 0});
        auto from = [&](const CycleStep& s) { return s.forward ? g.edges[s.edge].a : g.edges[s.edge].b; };
        auto to = [&](const CycleStep& s) { return s.forward ? g.edges[s.edge].b : g.edges[s.edge].a; };
        bool ok = true;
        for (size_t j = 0; j < k; ++j) ok &= component[to(chosen[j])] == component[from(chosen[(j + 1) % k])];
        if (!ok) continue;
        std::vector<CycleStep> walk;
        for (size_t j = 0; j < k; ++j) {
            walk.push_back(chosen[j]);
            const auto p = path(to(chosen[j]), from(chosen[(j + 1) % k]));
            walk.insert(walk.end(), p.begin(), p.end());
        }
        out.push_back(walk);
    }
    return out;
}

// ---- integer truth ----

struct GaussInt {
    long long re = 0, im = 0;
};
GaussInt times_i(GaussInt x, int k) {
    for (int j = 0; j < (k & 3); ++j) x = {-x.im, x.re};
    return x;
}
bool operator==(const GaussInt& x, const GaussInt& y) { return x.re == y.re && x.im == y.im; }

void expect_satisfied_by(const Graph& g, const TranslationReduction& red, const std::vector<GaussInt>& t) {
    std::vector<std::optional<GaussInt>> T(red.representatives);
    for (size_t e = 0; e < g.edges.size(); ++e) {
        if (red.representative[e] < 0) {
            EXPECT_TRUE(t[e] == GaussInt{}) << "edge " << e << " reduced to zero has t = " << t[e].re << " + " << t[e].im << "i";
            continue;
        }
        const GaussInt value = times_i(t[e], 4 - red.rotation_to_representative[e]);  // T = i^-k t_e
        auto& slot = T[size_t(red.representative[e])];
        if (!slot) slot = value;
        EXPECT_TRUE(*slot == value) << "edge " << e << " breaks the tie of representative " << red.representative[e];
    }
    for (size_t r = 0; r < red.constraints.size(); ++r) {
        GaussInt sum;
        for (const TranslationTerm& term : red.constraints[r]) {
            const GaussInt x = times_i(*T[term.variable], term.rotation);
            sum.re += x.re, sum.im += x.im;
        }
        EXPECT_TRUE(sum == GaussInt{}) << "row " << r << " violated by the true translations";
    }
}

bool has_zero_translation(const TranslationReduction& red) {
    return std::all_of(red.representative.begin(), red.representative.end(), [](int32_t r) { return r < 0; });
}

// ---- a triangle grid: its dual graph and the fans of its interior vertices ----

struct GridDual {
    Graph graph;
    std::map<std::pair<uint32_t, uint32_t>, uint32_t> dual_edge_of_mesh_edge;  // (min, max) vertex pair
    std::vector<std::vector<CycleStep>> fans;
};

GridDual triangle_grid(int w, int h) {
    GridDual d;
    auto vid = [&](int i, int j) { return uint32_t(j * (w + 1) + i); };
    std::vector<std::array<uint32_t, 3>> tris;  // counter-clockwise
    for (int j = 0; j < h; ++j)
        for (int i = 0; i < w; ++i) {
            tris.push_back({vid(i, j), vid(i + 1, j), vid(i + 1, j + 1)});
            tris.push_back({vid(i, j), vid(i + 1, j + 1), vid(i, j + 1)});
        }
    std::map<std::pair<uint32_t, uint32_t>, uint32_t> tri_of_directed;
    for (uint32_t t = 0; t < tris.size(); ++t)
        for (int k = 0; k < 3; ++k) tri_of_directed[{tris[t][k], tris[t][(k + 1) % 3]}] = t;
    d.graph.nodes = tris.size();
    std::map<std::pair<uint32_t, uint32_t>, uint32_t> dual_of_tri_pair;
    for (const auto& [de, t] : tri_of_directed) {
        auto it = tri_of_directed.find({de.second, de.first});
        if (it == tri_of_directed.end() || it->second < t) continue;
        dual_of_tri_pair[{t, it->second}] = uint32_t(d.graph.edges.size());
        d.dual_edge_of_mesh_edge[{std::min(de.first, de.second), std::max(de.first, de.second)}] = uint32_t(d.graph.edges.size());
        TransitionEdge e;
        e.a = t, e.b = it->second;
        d.graph.edges.push_back(e);
    }
    for (int j = 1; j < h; ++j)
        for (int i = 1; i < w; ++i) {
            const uint32_t v = vid(i, j);
            uint32_t t = tri_of_directed.at({v, vid(i + 1, j)});
            const uint32_t first = t;
            std::vector<CycleStep> fan;
            do {
                // t = (v, x, y) counter-clockwise; the next triangle around v lies across v-y.
                const auto& c = tris[t];
                const int k = c[0] == v ? 0 : c[1] == v ? 1 : 2;
                const uint32_t y = c[(k + 2) % 3];
                const uint32_t n = tri_of_directed.at({v, y});
                const auto it = dual_of_tri_pair.find({std::min(t, n), std::max(t, n)});
                fan.push_back({it->second, t < n});
                t = n;
            } while (t != first);
            d.fans.push_back(fan);
        }
    d.graph.cycles = d.fans;
    return d;
}

// ---- hand-derived cases ----

TEST(TranslationReduction, TriangleWithOneZeroEdgeTiesTheOtherTwo) {
    // 0 -> 1 -> 2 -> 0 with rotations 1, 0, 3 (total 4 = identity) and t_12 = 0:
    // q1 = i q0 + t0, q2 = q1, q0 = -i q2 + t2 = q0 - i t0 + t2, so t2 = i t0.
    std::vector<TransitionEdge> edges{{0, 1, 1, false}, {1, 2, 0, true}, {2, 0, 3, false}};
    TranslationReduction red = reduce_translations(3, edges);
    EXPECT_EQ(red.representatives, 1u);
    EXPECT_EQ(red.representative, (std::vector<int32_t>{0, -1, 0}));
    EXPECT_EQ(red.rotation_to_representative[0], 0);
    EXPECT_EQ(red.rotation_to_representative[2], 1);
    EXPECT_TRUE(red.constraints.empty());
    EXPECT_EQ(red.stats.three_cycles, 1u);
    EXPECT_EQ(red.stats.ties, 1u);
    EXPECT_EQ(red.stats.variables_initial, 2u);
    EXPECT_EQ(red.stats.variables_after_step2, 2u);
    // The same edge stored the other way round, (0, 2) with rotation 1: q2 = q1 = i q0 + t0, so t = t0.
    edges[2] = {0, 2, 1, false};
    red = reduce_translations(3, edges);
    EXPECT_EQ(red.representative, (std::vector<int32_t>{0, -1, 0}));
    EXPECT_EQ(red.rotation_to_representative[2], 0);
    // And walked as a caller cycle as well (the same tie, no row).
    red = reduce_translations(3, edges, {{{0, true}, {1, true}, {2, false}}});
    EXPECT_EQ(red.representative, (std::vector<int32_t>{0, -1, 0}));
    EXPECT_TRUE(red.constraints.empty());
}

TEST(TranslationReduction, TwoZeroEdgesZeroTheThirdAndThePropagationContinues) {
    // Triangles 0-1-2 and 1-2-3 share edge 1-2: t01 = t02 = 0 zeroes t12, which with t13 = 0 zeroes t23.
    const std::vector<TransitionEdge> edges{{0, 1, 2, true}, {0, 2, 1, true}, {1, 2, 3, false}, {1, 3, 0, true}, {2, 3, 1, false}};
    const TranslationReduction red = reduce_translations(4, edges);
    EXPECT_TRUE(has_zero_translation(red));
    EXPECT_EQ(red.representatives, 0u);
    EXPECT_EQ(red.stats.variables_initial, 2u);
    EXPECT_EQ(red.stats.variables_after_step2, 0u);
}

TEST(TranslationReduction, RotationInconsistentTriangleIsSkipped) {
    const std::vector<TransitionEdge> edges{{0, 1, 1, true}, {1, 2, 0, true}, {2, 0, 0, false}};
    const TranslationReduction red = reduce_translations(3, edges);
    EXPECT_EQ(red.stats.cycles_rotation_inconsistent, 1u);
    EXPECT_EQ(red.representative, (std::vector<int32_t>{-1, -1, 0}));
    EXPECT_TRUE(red.constraints.empty());
}

TEST(TranslationReduction, CompleteGraphOnFourNodesKeepsItsFourTriangleRows) {
    // Edges 0:01 1:02 2:03 3:12 4:13 5:23, rotations 0, nothing zero: each triangle a<b<c walked
    // a -> b -> c -> a gives t_ab + t_bc - t_ac = 0.
    const std::vector<TransitionEdge> edges{{0, 1}, {0, 2}, {0, 3}, {1, 2}, {1, 3}, {2, 3}};
    const TranslationReduction red = reduce_translations(4, edges);
    EXPECT_EQ(red.representatives, 6u);
    for (uint32_t e = 0; e < 6; ++e) EXPECT_EQ(red.representative[e], int32_t(e));
    auto row = [](std::initializer_list<std::pair<uint32_t, uint8_t>> t) {
        std::vector<std::pair<uint32_t, uint8_t>> r(t);
        return r;
    };
    std::set<std::vector<std::pair<uint32_t, uint8_t>>> got, expected{
        row({{0, 0}, {1, 2}, {3, 0}}), row({{0, 0}, {2, 2}, {4, 0}}), row({{1, 0}, {2, 2}, {5, 0}}), row({{3, 0}, {4, 2}, {5, 0}})};
    for (const auto& c : red.constraints) {
        std::vector<std::pair<uint32_t, uint8_t>> r;
        for (const auto& t : c) r.push_back({t.variable, t.rotation});
        got.insert(r);
    }
    EXPECT_EQ(got, expected);
    EXPECT_EQ(red.stats.three_cycles, 4u);
}

TEST(TranslationReduction, CycleWalkedTwiceIsDividedByItsGcdAndKeptOnce) {
    // A triangle with three unknowns, given again as a caller cycle walked twice (every coefficient 2,
    // and starting at another node, which multiplies the row by a unit): one row.
    const std::vector<TransitionEdge> edges{{0, 1, 1}, {1, 2, 2}, {2, 0, 1}};
    const std::vector<CycleStep> once{{1, true}, {2, true}, {0, true}};
    std::vector<CycleStep> twice = once;
    twice.insert(twice.end(), once.begin(), once.end());
    const Graph g{3, edges, {twice}};
    const TranslationReduction red = reduce_translations(3, edges, g.cycles);
    ASSERT_EQ(red.constraints.size(), 1u);
    EXPECT_EQ(red.constraints[0].size(), 3u);
    expect_equivalent(g, red);
}

TEST(TranslationReduction, TieLoopWithAQuarterTurnMismatchIsZero) {
    // No 3-cycles; two caller 6-cycles through the non-zero edges e = 0-1 and f = 3-4 (all rotations 0):
    // 0-1-2-3-4-5-0 gives t_e + t_f = 0, 0-1-6-4-3-7-0 (f walked backward) gives t_e - t_f = 0.
    // The tie component {e, f} closes with t_e = -t_e: both are zero.
    std::vector<TransitionEdge> edges{{0, 1}, {1, 2}, {2, 3}, {3, 4}, {4, 5}, {5, 0}, {1, 6}, {6, 4}, {3, 7}, {7, 0}};
    for (auto& e : edges) e.zero_translation = !((e.a == 0 && e.b == 1) || (e.a == 3 && e.b == 4));
    const std::vector<std::vector<CycleStep>> cycles{
        {{0, true}, {1, true}, {2, true}, {3, true}, {4, true}, {5, true}},
        {{0, true}, {6, true}, {7, true}, {3, false}, {8, true}, {9, true}}};
    const TranslationReduction red = reduce_translations(8, edges, cycles);
    EXPECT_EQ(red.stats.three_cycles, 0u);
    EXPECT_EQ(red.stats.tie_components_zeroed, 1u);
    EXPECT_TRUE(has_zero_translation(red));
    EXPECT_TRUE(red.constraints.empty());
    // With the second cycle's rotations adding a half turn on 6-4 and 7-0 the ties agree: one variable left.
    edges[7].rotation = 2, edges[9].rotation = 2;
    const TranslationReduction agree = reduce_translations(8, edges, cycles);
    EXPECT_EQ(agree.stats.tie_components_zeroed, 0u);
    EXPECT_EQ(agree.representatives, 1u);
    EXPECT_EQ(agree.representative[0], 0);
    EXPECT_EQ(agree.representative[3], 0);
    EXPECT_EQ(agree.rotation_to_representative[3], 2);  // t_f = -t_e
    expect_equivalent({8, edges, cycles}, agree);
}

TEST(TranslationReduction, RowWithOneRepresentativeLeftZeroesIt) {
    // Triangle 0-1-2 (rotations 0, unknowns t0 = t01, t1 = t12, t2 = t02): t0 + t1 - t2 = 0. Caller cycles
    // through zero paths tie the unknowns: 0-1-2-3-4-0 gives t0 + t1 = 0, 0-1-5-6-2-0 gives t0 - t2 = 0.
    // Rewritten over the tie, the triangle row is (1 - 1 - 1) t0 = 0, so everything is zero.
    const std::vector<TransitionEdge> edges{{0, 1}, {1, 2}, {0, 2},
                                            {2, 3, 0, true}, {3, 4, 0, true}, {4, 0, 0, true},
                                            {1, 5, 0, true}, {5, 6, 0, true}, {6, 2, 0, true}};
    const std::vector<std::vector<CycleStep>> cycles{
        {{0, true}, {1, true}, {3, true}, {4, true}, {5, true}},
        {{0, true}, {6, true}, {7, true}, {8, true}, {2, false}}};
    const TranslationReduction red = reduce_translations(7, edges, cycles);
    EXPECT_EQ(red.stats.three_cycles, 1u);
    EXPECT_EQ(red.stats.ties, 2u);
    EXPECT_EQ(red.stats.variables_zeroed_by_constraints, 1u);
    EXPECT_TRUE(has_zero_translation(red));
    EXPECT_TRUE(red.constraints.empty());
    expect_equivalent({7, edges, cycles}, red);
}

TEST(TranslationReduction, RejectsInvalidInput) {
    const std::vector<TransitionEdge> ok{{0, 1}, {1, 2}, {2, 0}};
    EXPECT_THROW(reduce_translations(3, {{0, 0}}), std::invalid_argument);
    EXPECT_THROW(reduce_translations(2, {{0, 2}}), std::invalid_argument);
    EXPECT_THROW(reduce_translations(3, {{0, 1, 4}}), std::invalid_argument);
    EXPECT_THROW(reduce_translations(3, {{0, 1}, {1, 0}}), std::invalid_argument);
    EXPECT_THROW(reduce_translations(3, ok, {{}}), std::invalid_argument);
    EXPECT_THROW(reduce_translations(3, ok, {{{3, true}}}), std::invalid_argument);
    EXPECT_THROW(reduce_translations(3, ok, {{{0, true}, {1, true}, {2, false}}}), std::invalid_argument);
    EXPECT_NO_THROW(reduce_translations(3, ok, {{{0, true}, {1, true}, {2, true}}}));
    EXPECT_NO_THROW(reduce_translations(0, {}));
}

// ---- brute force ----

TEST(TranslationReduction, RandomGraphsKeepTheirSolutionSpace) {
    std::mt19937 rng(7);
    for (int trial = 0; trial < 600; ++trial) {
        // Every other graph sparse with many caller cycles: few 3-cycles, so ties through longer cycles,
        // their loops and rows with repeated representatives show up too.
        const bool sparse = trial % 2 == 1;
        Graph g = sparse ? random_graph(rng, 7 + rng() % 7, 0.2 + 0.15 * double(rng() % 100) / 100.0)
                         : random_graph(rng, 5 + rng() % 7, 0.35 + 0.4 * double(rng() % 100) / 100.0);
        if (g.edges.empty()) continue;
        // Rotations: from a node potential, a potential with a few edges turned (singular cycles), or random.
        const int mode = trial % 3;
        std::vector<int> rho(g.nodes);
        for (int& r : rho) r = int(rng() % 4);
        for (auto& e : g.edges) {
            e.rotation = uint8_t((rho[e.b] - rho[e.a]) & 3);
            if (mode == 2 || (mode == 1 && rng() % 6 == 0)) e.rotation = uint8_t(rng() % 4);
        }
        // Zero marks: a spanning forest, part of one, or a random subset.
        const std::vector<uint32_t> forest = spanning_forest(g.nodes, g.edges);
        for (uint32_t e : forest)
            if (trial % 4 != 1 || rng() % 2) g.edges[e].zero_translation = true;
        if (trial % 4 == 3)
            for (auto& e : g.edges) e.zero_translation = rng() % 3 == 0;
        g.cycles = random_walks(g, sparse ? 4 + rng() % 10 : rng() % 6, rng);
        const auto more = forest_walks(g, forest, sparse ? rng() % 12 : rng() % 4, rng);
        g.cycles.insert(g.cycles.end(), more.begin(), more.end());
        const TranslationReduction red = reduce_translations(g.nodes, g.edges, g.cycles);
        SCOPED_TRACE("trial " + std::to_string(trial));
        expect_equivalent(g, red);
        if (HasFailure()) break;
    }
}

TEST(TranslationReduction, TrueTranslationsOfNodeTransformsSatisfyTheReduction) {
    // X_n = (i^rho_n, s_n); edge (a, b): q_b = X_b X_a^-1 q_a = i^(rho_b - rho_a) q_a + s_b - i^(rho_b - rho_a) s_a.
    // Part of a spanning forest is marked zero, with s propagated along it so those translations vanish.
    std::mt19937 rng(11);
    for (int trial = 0; trial < 200; ++trial) {
        Graph g = random_graph(rng, 6 + rng() % 10, 0.3 + 0.5 * double(rng() % 100) / 100.0);
        if (g.edges.empty()) continue;
        std::vector<int> rho(g.nodes);
        for (int& r : rho) r = int(rng() % 4);
        std::vector<std::optional<GaussInt>> s(g.nodes);
        std::uniform_int_distribution<int> coord(-5, 5);
        std::vector<uint32_t> forest = spanning_forest(g.nodes, g.edges);
        std::vector<uint8_t> in_forest(g.edges.size(), 0);
        for (uint32_t e : forest) in_forest[e] = rng() % 4 != 0;  // drop a quarter: free translations
        // Assign s in forest order (breadth first), zero-marked edges forcing s_b = i^r s_a.
        for (uint32_t e : forest) {
            auto& x = g.edges[e];
            const int r = (rho[x.b] - rho[x.a]) & 3;
            const uint32_t from = s[x.a] ? x.a : x.b, to = from == x.a ? x.b : x.a;
            if (!s[from]) s[from] = GaussInt{coord(rng), coord(rng)};
            if (s[to]) continue;
            if (in_forest[e])
                s[to] = from == x.a ? times_i(*s[from], r) : times_i(*s[from], 4 - r);
            else
                s[to] = GaussInt{coord(rng), coord(rng)};
        }
        for (auto& v : s)
            if (!v) v = GaussInt{coord(rng), coord(rng)};
        std::vector<GaussInt> t(g.edges.size());
        for (size_t e = 0; e < g.edges.size(); ++e) {
            auto& x = g.edges[e];
            x.rotation = uint8_t((rho[x.b] - rho[x.a]) & 3);
            const GaussInt rs = times_i(*s[x.a], x.rotation);
            t[e] = {s[x.b]->re - rs.re, s[x.b]->im - rs.im};
            x.zero_translation = in_forest[e] != 0;
            if (x.zero_translation) ASSERT_TRUE(t[e] == GaussInt{});
        }
        g.cycles = random_walks(g, rng() % 6, rng);
        const auto more = forest_walks(g, forest, rng() % 8, rng);
        g.cycles.insert(g.cycles.end(), more.begin(), more.end());
        const TranslationReduction red = reduce_translations(g.nodes, g.edges, g.cycles);
        SCOPED_TRACE("trial " + std::to_string(trial));
        EXPECT_EQ(red.stats.cycles_rotation_inconsistent, 0u);
        expect_satisfied_by(g, red, t);
        expect_equivalent(g, red);
        if (HasFailure()) break;
    }
}

// ---- mesh-like ----

TEST(TranslationReduction, TriangleGridWithZeroSpanningTreeReducesToNothing) {
    for (int relabel = 0; relabel < 2; ++relabel) {
        GridDual d = triangle_grid(24, 17);
        std::mt19937 rng(3);
        std::vector<int> rho(d.graph.nodes, 0);
        if (relabel)  // a field relabelled per triangle: rotations everywhere, still no singularity
            for (int& r : rho) r = int(rng() % 4);
        for (auto& e : d.graph.edges) e.rotation = uint8_t((rho[e.b] - rho[e.a]) & 3);
        for (uint32_t e : spanning_forest(d.graph.nodes, d.graph.edges)) d.graph.edges[e].zero_translation = true;
        const TranslationReduction red = reduce_translations(d.graph.nodes, d.graph.edges, d.fans);
        EXPECT_EQ(red.stats.three_cycles, 0u);
        EXPECT_EQ(red.stats.extra_cycles, size_t(23 * 16));
        EXPECT_EQ(red.stats.cycles_rotation_inconsistent, 0u);
        EXPECT_EQ(red.stats.variables_initial, d.graph.edges.size() - (d.graph.nodes - 1));
        EXPECT_GT(red.stats.variables_initial, 0u);
        EXPECT_TRUE(has_zero_translation(red));
        EXPECT_EQ(red.stats.variables_after_step2, 0u);
        EXPECT_TRUE(red.constraints.empty());
    }
}

TEST(TranslationReduction, TriangleGridWithOneSingularFan) {
    // Turning the dual edge across mesh edge (0, 2)-(1, 2) (a boundary vertex to an interior one) by a
    // quarter makes only the fan of (1, 2) singular: it is skipped, and the system keeps its solution space.
    const int w = 5, h = 4;
    GridDual d = triangle_grid(w, h);
    const uint32_t boundary = 2 * (w + 1), interior = boundary + 1;
    d.graph.edges[d.dual_edge_of_mesh_edge.at({boundary, interior})].rotation = 1;
    for (uint32_t e : spanning_forest(d.graph.nodes, d.graph.edges)) d.graph.edges[e].zero_translation = true;
    const TranslationReduction red = reduce_translations(d.graph.nodes, d.graph.edges, d.fans);
    EXPECT_EQ(red.stats.cycles_rotation_inconsistent, 1u);
    expect_equivalent(d.graph, red);
    // The fans left are independent and one short of the cycle space: one free translation in all.
    Eigen::MatrixXcd B = Eigen::MatrixXcd::Zero(Eigen::Index(red.constraints.size()), Eigen::Index(red.representatives));
    for (size_t r = 0; r < red.constraints.size(); ++r)
        for (const auto& t : red.constraints[r]) B(Eigen::Index(r), t.variable) += power_of_i(t.rotation);
    EXPECT_EQ(red.representatives - rank_of(B), 1u);
}

// ---- determinism ----

TEST(TranslationReduction, SameResultForOneAndTwoThreads) {
    // Points in the unit square joined to their near neighbours: many 3-cycles; rotations from a potential
    // with some edges turned; a spanning forest zero, plus a few random fans.
    std::mt19937 rng(5);
    const size_t n = 6000;
    std::uniform_real_distribution<double> u(0, 1);
    std::vector<std::pair<double, double>> p(n);
    for (auto& x : p) x = {u(rng), u(rng)};
    Graph g;
    g.nodes = n;
    const double radius = 0.035;
    std::vector<int> rho(n);
    for (int& r : rho) r = int(rng() % 4);
    for (uint32_t a = 0; a < n; ++a)
        for (uint32_t b = a + 1; b < n; ++b) {
            const double dx = p[a].first - p[b].first, dy = p[a].second - p[b].second;
            if (dx * dx + dy * dy > radius * radius) continue;
            TransitionEdge e{a, b, uint8_t((rho[b] - rho[a]) & 3), false};
            if (rng() % 50 == 0) e.rotation = uint8_t(rng() % 4);
            g.edges.push_back(e);
        }
    std::shuffle(g.edges.begin(), g.edges.end(), rng);
    for (uint32_t e : spanning_forest(n, g.edges)) g.edges[e].zero_translation = rng() % 20 != 0;
    g.cycles = random_walks(g, 200, rng);
    TranslationReduction r1, r2;
    {
        tbb::global_control c(tbb::global_control::max_allowed_parallelism, 1);
        r1 = reduce_translations(n, g.edges, g.cycles);
    }
    {
        tbb::global_control c(tbb::global_control::max_allowed_parallelism, 2);
        r2 = reduce_translations(n, g.edges, g.cycles);
    }
    EXPECT_GT(r1.stats.three_cycles, 10000u);
    EXPECT_EQ(r1.representative, r2.representative);
    EXPECT_EQ(r1.rotation_to_representative, r2.rotation_to_representative);
    ASSERT_EQ(r1.constraints.size(), r2.constraints.size());
    for (size_t r = 0; r < r1.constraints.size(); ++r) {
        ASSERT_EQ(r1.constraints[r].size(), r2.constraints[r].size());
        for (size_t k = 0; k < r1.constraints[r].size(); ++k) {
            EXPECT_EQ(r1.constraints[r][k].variable, r2.constraints[r][k].variable);
            EXPECT_EQ(r1.constraints[r][k].rotation, r2.constraints[r][k].rotation);
        }
    }
    EXPECT_EQ(r1.stats.three_cycles, r2.stats.three_cycles);
    EXPECT_EQ(r1.stats.ties, r2.stats.ties);
    EXPECT_EQ(r1.stats.variables_after_step2, r2.stats.variables_after_step2);
    std::printf("[          ] %zu edges, %zu 3-cycles: %zu -> %zu -> %zu variables, %zu rows (%.3f s)\n", g.edges.size(),
                r1.stats.three_cycles, r1.stats.variables_initial, r1.stats.variables_after_step2, r1.representatives,
                r1.constraints.size(), r2.stats.seconds);
}

}  // namespace
