#pragma once
// Mixed-integer test problems built in code, shaped like the parametrization's: a "tiled atlas" of square
// grid charts, each with its own quarter-turn chart rotation; seams between neighbouring charts
// (q_b = R q_a + t for the vertices they share, t an integer translation per chart pair, zero on a spanning
// tree of the charts as after the paper's reduction step I); overlap penalties across the seams that involve
// t; integer-only cycle rows (the transitions compose to the identity around a chart corner) at half of the
// corners; integer (u, v) at some interior vertices; the gauge fixed at one vertex.
#include <cmath>
#include <cstdint>
#include <random>
#include <utility>
#include <vector>

#include <Eigen/Core>
#include <Eigen/SparseCore>

#include "rangequad/param/mixed_integer_solver.h"

namespace rangequad::test {

struct TiledAtlasSpec {
    int tiles = 10;               // charts per side
    int tile_vertices = 22;       // grid vertices per chart side
    int singular_vertices = 70;   // interior vertices with integer (u, v)
    double edge_length = 0.23;    // target parametric length of a grid edge
    uint32_t seed = 1;
};

struct TiledAtlas {
    MixedIntegerProblem problem;
    size_t translation_integers = 0;
    std::vector<uint8_t> free_real;  // per variable: real and in no constraint (its gradient must vanish)
};

namespace tiled_detail {

using Term = std::pair<uint32_t, double>;

// Adds 1/2 (L x - g)^T W (L x - g) to the energy 1/2 x^T A x - b^T x (constant dropped): L has two rows.
inline void add_quadratic(const std::vector<Term> (&L)[2], const double (&g)[2], const double (&W)[2][2],
                          std::vector<Eigen::Triplet<double>>& triplets, Eigen::VectorXd& b) {
    for (int r = 0; r < 2; ++r)
        for (int s = 0; s < 2; ++s)
            for (const Term& a : L[r])
                for (const Term& c : L[s]) triplets.emplace_back(a.first, c.first, a.second * W[r][s] * c.second);
    for (int r = 0; r < 2; ++r) {
        const double wg = W[r][0] * g[0] + W[r][1] * g[1];
        for (const Term& a : L[r]) b[a.first] += a.second * wg;
    }
}

// (R^r q)_component as terms over (u, v) = (var_u, var_u + 1): r quarter turns counter-clockwise.
inline Term rotated(uint32_t var_u, int r, int component) {
    // r = 1: (u, v) -> (-v, u)
    static const int source[4][2] = {{0, 1}, {1, 0}, {0, 1}, {1, 0}};
    static const double sign[4][2] = {{1, 1}, {-1, 1}, {-1, -1}, {1, -1}};
    return {var_u + uint32_t(source[r & 3][component]), sign[r & 3][component]};
}

inline void rotate(double (&v)[2], int r) {
    for (int k = 0; k < (r & 3); ++k) {
        const double u = v[0];
        v[0] = -v[1];
        v[1] = u;
    }
}

}  // namespace tiled_detail

inline TiledAtlas make_tiled_atlas(const TiledAtlasSpec& spec) {
    using namespace tiled_detail;
    const int T = spec.tiles, g = spec.tile_vertices;
    const uint32_t vertices = uint32_t(T * T * g * g);
    const uint32_t adjacencies = uint32_t(2 * T * (T - 1));
    const uint32_t n = 2 * vertices + 2 * adjacencies;
    std::mt19937 rng(spec.seed);
    std::vector<int> chart_rotation(size_t(T * T));
    for (int& r : chart_rotation) r = int(rng() % 4);

    TiledAtlas out;
    MixedIntegerProblem& p = out.problem;
    p.b = Eigen::VectorXd::Zero(n);
    std::vector<Eigen::Triplet<double>> triplets;
    auto var = [&](int tile, int i, int j) { return uint32_t(2 * ((tile * g + i) * g + j)); };
    auto translation = [&](uint32_t adjacency) { return 2 * vertices + 2 * adjacency; };

    // The target: a smoothly turning and stretching frame, expressed in each chart's rotation.
    auto target = [&](int tile, double X, double Y, double dx, double dy, double (&out_g)[2]) {
        const double phi = 0.35 * std::sin(X / 9.0) * std::cos(Y / 13.0) + 0.1 * X / (T * (g - 1));
        const double s = spec.edge_length * (1.0 + 0.2 * std::sin(Y / 11.0));
        out_g[0] = s * (std::cos(phi) * dx - std::sin(phi) * dy);
        out_g[1] = s * (std::sin(phi) * dx + std::cos(phi) * dy);
        rotate(out_g, chart_rotation[size_t(tile)]);
    };
    // Isotropic (cotangent-like) weights that vary over the surface: the energy does not couple u with v
    // except through the rotations of the transitions.
    auto weights = [](double w, double X, double Y, double (&W)[2][2]) {
        W[0][0] = W[1][1] = w * (1.0 + 0.4 * std::cos(X / 7.0 + Y / 5.0));
        W[0][1] = W[1][0] = 0.0;
    };

    // Edges inside each chart: horizontal, vertical and one diagonal per cell.
    for (int tile = 0; tile < T * T; ++tile) {
        const int tx = tile % T, ty = tile / T;
        for (int i = 0; i < g; ++i)
            for (int j = 0; j < g; ++j) {
                const int steps[3][2] = {{0, 1}, {1, 0}, {1, 1}};
                for (const auto& st : steps) {
                    const int i2 = i + st[0], j2 = j + st[1];
                    if (i2 >= g || j2 >= g) continue;
                    const double X = tx * (g - 1) + j + 0.5 * st[1], Y = ty * (g - 1) + i + 0.5 * st[0];
                    double tg[2], W[2][2];
                    target(tile, X, Y, st[1], st[0], tg);
                    weights(st[0] && st[1] ? 0.5 : 1.0, X, Y, W);
                    const uint32_t a = var(tile, i, j), c = var(tile, i2, j2);
                    const std::vector<Term> L[2] = {{{c, 1.0}, {a, -1.0}}, {{c + 1, 1.0}, {a + 1, -1.0}}};
                    add_quadratic(L, tg, W, triplets, p.b);
                }
            }
    }
    // Seams between neighbouring charts A -> B (right: dir 0, up: dir 1): the shared vertices (corners
    // excepted) constrained, overlap penalties from A's second-to-last line to B's second line through the
    // transition. Translations vanish on the spanning tree of every horizontal seam and the first column's
    // vertical ones.
    std::vector<uint32_t> adjacency_of(size_t(2 * T * T), 0);
    auto seam_rotation = [&](int A, int B) { return (chart_rotation[size_t(B)] - chart_rotation[size_t(A)] + 4) % 4; };
    uint32_t adjacency = 0;
    for (int ty = 0; ty < T; ++ty)
        for (int tx = 0; tx < T; ++tx)
            for (int dir = 0; dir < 2; ++dir) {
                if ((dir == 0 && tx + 1 >= T) || (dir == 1 && ty + 1 >= T)) continue;
                const int A = ty * T + tx, B = dir == 0 ? A + 1 : A + T;
                const int r = seam_rotation(A, B);
                adjacency_of[size_t(2 * A + dir)] = adjacency;
                const uint32_t t = translation(adjacency++);
                if (dir == 0 || tx == 0)
                    for (uint32_t c = 0; c < 2; ++c) p.constraints.push_back({{{t + c, 1.0}}, 0.0});
                for (int k = 0; k < g; ++k) {
                    // shared vertex: (k, g-1) of A = (k, 0) of B (right), (g-1, k) of A = (0, k) of B (up)
                    const uint32_t a = dir == 0 ? var(A, k, g - 1) : var(A, g - 1, k);
                    const uint32_t b = dir == 0 ? var(B, k, 0) : var(B, 0, k);
                    for (int c = 0; c < 2 && k > 0 && k + 1 < g; ++c) {
                        LinearConstraint row;
                        const Term ra = rotated(a, r, c);
                        row.terms = {{b + uint32_t(c), 1.0}, {ra.first, -ra.second}, {t + uint32_t(c), -1.0}};
                        p.constraints.push_back(row);
                    }
                    const uint32_t a2 = dir == 0 ? var(A, k, g - 2) : var(A, g - 2, k);
                    const uint32_t b2 = dir == 0 ? var(B, k, 1) : var(B, 1, k);
                    std::vector<Term> L[2];
                    for (int c = 0; c < 2; ++c) {
                        const Term ra = rotated(a2, r, c);
                        L[c] = {{b2 + uint32_t(c), 1.0}, {ra.first, -ra.second}, {t + uint32_t(c), -1.0}};
                    }
                    const double X = tx * (g - 1) + (dir == 0 ? g - 1 : k), Y = ty * (g - 1) + (dir == 0 ? k : g - 1);
                    double tg[2], W[2][2];
                    target(B, X, Y, dir == 0 ? 2 : 0, dir == 0 ? 0 : 2, tg);
                    weights(0.5, X, Y, W);
                    add_quadratic(L, tg, W, triplets, p.b);
                }
            }
    // Cycle rows around the corner of charts a (lower left), b (right of a), c (above a), d: going a -> b -> d
    // and a -> c -> d gives the same transition, so R_bd t_ab + t_bd - R_cd t_ac - t_cd = 0.
    for (int ty = 0; ty + 1 < T; ++ty)
        for (int tx = 0; tx + 1 < T; ++tx) {
            if ((tx + ty) % 2) continue;
            const int a = ty * T + tx, b = a + 1, c = a + T, d = c + 1;
            const uint32_t t_ab = translation(adjacency_of[size_t(2 * a)]), t_cd = translation(adjacency_of[size_t(2 * c)]);
            const uint32_t t_ac = translation(adjacency_of[size_t(2 * a + 1)]), t_bd = translation(adjacency_of[size_t(2 * b + 1)]);
            for (int comp = 0; comp < 2; ++comp) {
                LinearConstraint row;
                const Term x1 = rotated(t_ab, seam_rotation(b, d), comp), x2 = rotated(t_ac, seam_rotation(c, d), comp);
                row.terms = {x1, {t_bd + uint32_t(comp), 1.0}, {x2.first, -x2.second}, {t_cd + uint32_t(comp), -1.0}};
                p.constraints.push_back(row);
            }
        }
    out.translation_integers = 2 * adjacencies;
    for (uint32_t k = 0; k < 2 * adjacencies; ++k) p.integer_variables.push_back(2 * vertices + k);
    // Integer vertices: distinct interior vertices of random charts.
    std::vector<uint8_t> chosen(vertices, 0);
    for (int s = 0; s < spec.singular_vertices;) {
        const int tile = int(rng() % uint32_t(T * T));
        const int i = 1 + int(rng() % uint32_t(g - 2)), j = 1 + int(rng() % uint32_t(g - 2));
        const uint32_t v = var(tile, i, j);
        if (chosen[v / 2]) continue;
        chosen[v / 2] = 1;
        p.integer_variables.push_back(v);
        p.integer_variables.push_back(v + 1);
        ++s;
    }
    // Gauge: chart 0's first vertex at (0, 0).
    for (uint32_t c = 0; c < 2; ++c) {
        LinearConstraint row;
        row.terms = {{c, 1.0}};
        p.constraints.push_back(row);
    }
    p.A.resize(n, n);
    p.A.setFromTriplets(triplets.begin(), triplets.end());

    out.free_real.assign(n, 1);
    for (const LinearConstraint& row : p.constraints)
        for (const auto& [v, c] : row.terms) out.free_real[v] = 0;
    for (uint32_t v : p.integer_variables) out.free_real[v] = 0;
    return out;
}

}  // namespace rangequad::test
