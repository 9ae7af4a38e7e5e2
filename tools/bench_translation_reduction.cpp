// Benchmark (not a test): the integer translation reduction on an atlas-like graph of about 1M edges.
// Several triangle grids ("range images") cover overlapping, rotated squares of the plane; nodes are their
// triangles, edges the same-grid adjacencies and the cross-grid overlaps (positive area), caller cycles the
// fans of the grids' interior vertices. Rotations come from a plane cross-field with two singularities
// (per-triangle random labelling, nearest-direction matching), zero translations from a spanning tree that
// takes same-grid edges first, as Sec. 6.1 builds it.
// Usage: rangequad_bench_translations [cells per grid side, default 96] [grids, default 4]
#include <sys/resource.h>

#include <array>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <map>
#include <numeric>
#include <random>

#include <tbb/global_control.h>

#include "rangequad/param/translation_reduction.h"

using namespace rangequad;

namespace {

constexpr double kPi = 3.14159265358979323846;

double cpu_seconds() {
    rusage u{};
    getrusage(RUSAGE_SELF, &u);
    return double(u.ru_utime.tv_sec) + 1e-6 * double(u.ru_utime.tv_usec) + double(u.ru_stime.tv_sec) + 1e-6 * double(u.ru_stime.tv_usec);
}
double max_rss_mb() {
    rusage u{};
    getrusage(RUSAGE_SELF, &u);
    return double(u.ru_maxrss) / 1024.0;
}

struct P2 {
    double x, y;
};

struct Grid {
    P2 origin;
    double angle, cell;
    int m;
    P2 world(double i, double j) const {
        const double c = std::cos(angle), s = std::sin(angle);
        return {origin.x + cell * (c * i - s * j), origin.y + cell * (s * i + c * j)};
    }
    P2 local(const P2& p) const {  // in cell units
        const double c = std::cos(angle), s = std::sin(angle), dx = p.x - origin.x, dy = p.y - origin.y;
        return {(c * dx + s * dy) / cell, (-s * dx + c * dy) / cell};
    }
    // Triangle 2k + h of cell k = j * m + i, counter-clockwise, in local cell units.
    std::array<P2, 3> corners(size_t t) const {
        const int k = int(t / 2), i = k % m, j = k / m;
        if (t % 2 == 0) return {P2{double(i), double(j)}, P2{double(i + 1), double(j)}, P2{double(i + 1), double(j + 1)}};
        return {P2{double(i), double(j)}, P2{double(i + 1), double(j + 1)}, P2{double(i), double(j + 1)}};
    }
};

// Positive-area overlap of two triangles by separating axes.
bool overlap(const std::array<P2, 3>& a, const std::array<P2, 3>& b) {
    for (const auto* tri : {&a, &b})
        for (int k = 0; k < 3; ++k) {
            const P2 p = (*tri)[size_t(k)], q = (*tri)[size_t((k + 1) % 3)];
            const double nx = q.y - p.y, ny = p.x - q.x;
            double amin = 1e300, amax = -1e300, bmin = 1e300, bmax = -1e300;
            for (const P2& v : a) amin = std::min(amin, nx * v.x + ny * v.y), amax = std::max(amax, nx * v.x + ny * v.y);
            for (const P2& v : b) bmin = std::min(bmin, nx * v.x + ny * v.y), bmax = std::max(bmax, nx * v.x + ny * v.y);
            const double eps = 1e-9 * (std::abs(nx) + std::abs(ny));
            if (amax <= bmin + eps || bmax <= amin + eps) return false;
        }
    return true;
}

class UnionFind {
public:
    explicit UnionFind(size_t n) : p_(n) { std::iota(p_.begin(), p_.end(), uint32_t(0)); }
    uint32_t find(uint32_t x) {
        while (p_[x] != x) x = p_[x] = p_[p_[x]];
        return x;
    }
    bool unite(uint32_t a, uint32_t b) {
        a = find(a), b = find(b);
        if (a == b) return false;
        p_[std::max(a, b)] = std::min(a, b);
        return true;
    }

private:
    std::vector<uint32_t> p_;
};

}  // namespace

int main(int argc, char** argv) {
    const int m = argc > 1 ? std::atoi(argv[1]) : 96;
    const int ng = argc > 2 ? std::atoi(argv[2]) : 4;
    std::vector<Grid> grids;
    for (int g = 0; g < ng; ++g) {  // unit squares turned about their centres, the centres a little apart
        const double angle = 0.37 * g, c = std::cos(angle), s = std::sin(angle);
        const P2 centre{0.5 + 0.03 * g, 0.5 + 0.02 * g};
        grids.push_back({{centre.x - 0.5 * (c - s), centre.y - 0.5 * (s + c)}, angle, 1.0 / m, m});
    }
    const size_t per_grid = size_t(2) * size_t(m) * size_t(m);
    const size_t nodes = per_grid * size_t(ng);
    auto node = [&](int g, size_t t) { return uint32_t(size_t(g) * per_grid + t); };
    auto centroid = [&](uint32_t n) {
        const Grid& g = grids[n / per_grid];
        const auto c = g.corners(n % per_grid);
        return g.world((c[0].x + c[1].x + c[2].x) / 3, (c[0].y + c[1].y + c[2].y) / 3);
    };

    // A plane cross-field with singularities of index +1/4 and -1/4, labelled at random per triangle.
    std::mt19937 rng(1);
    std::vector<double> field(nodes);
    for (uint32_t n = 0; n < nodes; ++n) {
        const P2 p = centroid(n);
        field[n] = (std::atan2(p.y - 0.43, p.x - 0.52) - std::atan2(p.y - 0.71, p.x - 0.33)) / 4 + kPi / 2 * double(rng() % 4);
    }
    auto rotation = [&](uint32_t a, uint32_t b) {
        return uint8_t(((long)std::lround((field[b] - field[a]) / (kPi / 2)) % 4 + 4) % 4);
    };

    auto t0 = std::chrono::steady_clock::now();
    std::vector<TransitionEdge> edges;
    std::vector<std::vector<CycleStep>> fans;
    for (int gi = 0; gi < ng; ++gi) {
        // Same-grid adjacency: triangle t and the one across each of its edges.
        std::map<std::pair<uint32_t, uint32_t>, uint32_t> tri_of_directed, dual;
        auto vid = [&](int i, int j) { return uint32_t(j * (m + 1) + i); };
        std::vector<std::array<uint32_t, 3>> tri(per_grid);
        for (size_t t = 0; t < per_grid; ++t) {
            const auto c = grids[size_t(gi)].corners(t);
            for (int k = 0; k < 3; ++k) tri[t][size_t(k)] = vid(int(c[size_t(k)].x), int(c[size_t(k)].y));
            for (int k = 0; k < 3; ++k) tri_of_directed[{tri[t][size_t(k)], tri[t][size_t((k + 1) % 3)]}] = uint32_t(t);
        }
        for (const auto& [de, t] : tri_of_directed) {
            const auto it = tri_of_directed.find({de.second, de.first});
            if (it == tri_of_directed.end() || it->second < t) continue;
            dual[{t, it->second}] = uint32_t(edges.size());
            const uint32_t a = node(gi, t), b = node(gi, it->second);
            edges.push_back({a, b, rotation(a, b), false});
        }
        for (int j = 1; j < m; ++j)
            for (int i = 1; i < m; ++i) {
                const uint32_t v = vid(i, j);
                uint32_t t = tri_of_directed.at({v, vid(i + 1, j)});
                const uint32_t first = t;
                std::vector<CycleStep> fan;
                do {
                    const auto& c = tri[t];
                    const int k = c[0] == v ? 0 : c[1] == v ? 1 : 2;
                    const uint32_t n = tri_of_directed.at({v, c[size_t((k + 2) % 3)]});
                    fan.push_back({dual.at({std::min(t, n), std::max(t, n)}), t < n});
                    t = n;
                } while (t != first);
                fans.push_back(std::move(fan));
            }
    }
    const size_t same_grid_edges = edges.size();
    // Cross-grid overlaps: each triangle of grid a against the cells of grid b under its bounding box.
    for (int ga = 0; ga < ng; ++ga)
        for (int gb = ga + 1; gb < ng; ++gb)
            for (size_t t = 0; t < per_grid; ++t) {
                std::array<P2, 3> in_b;
                const auto c = grids[size_t(ga)].corners(t);
                for (int k = 0; k < 3; ++k) in_b[size_t(k)] = grids[size_t(gb)].local(grids[size_t(ga)].world(c[size_t(k)].x, c[size_t(k)].y));
                double x0 = 1e300, x1 = -1e300, y0 = 1e300, y1 = -1e300;
                for (const P2& p : in_b) x0 = std::min(x0, p.x), x1 = std::max(x1, p.x), y0 = std::min(y0, p.y), y1 = std::max(y1, p.y);
                for (int j = std::max(0, int(std::floor(y0))); j <= std::min(m - 1, int(std::floor(y1))); ++j)
                    for (int i = std::max(0, int(std::floor(x0))); i <= std::min(m - 1, int(std::floor(x1))); ++i)
                        for (size_t h = 0; h < 2; ++h) {
                            const size_t u = 2 * (size_t(j) * size_t(m) + size_t(i)) + h;
                            if (!overlap(in_b, grids[size_t(gb)].corners(u))) continue;
                            const uint32_t a = node(ga, t), b = node(gb, u);
                            edges.push_back({a, b, rotation(a, b), false});
                        }
            }
    // Zero translations on a spanning forest, same-grid edges first.
    UnionFind uf(nodes);
    for (auto& e : edges) e.zero_translation = uf.unite(e.a, e.b);
    const double build = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
    std::printf("graph: %zu nodes, %zu edges (%zu same-grid, %zu overlaps, %.1f neighbours per node), %zu fans; built in %.1f s\n",
                nodes, edges.size(), same_grid_edges, edges.size() - same_grid_edges, 2.0 * double(edges.size()) / double(nodes),
                fans.size(), build);

    for (int threads : {1, 2}) {
        tbb::global_control c(tbb::global_control::max_allowed_parallelism, size_t(threads));
        const double cpu0 = cpu_seconds();
        const TranslationReduction red = reduce_translations(nodes, edges, fans);
        const double cpu = cpu_seconds() - cpu0;
        const auto& s = red.stats;
        std::printf("%d thread%s: %.2f s (cpu %.2f s); 3-cycles %zu, rotation-inconsistent cycles %zu; variables %zu -> %zu (step II) -> %zu "
                    "(step III); ties %zu, tie loops zeroed %zu, zeroed by rows %zu; rows %zu; peak RSS %.0f MB\n",
                    threads, threads > 1 ? "s" : "", s.seconds, cpu, s.three_cycles, s.cycles_rotation_inconsistent, s.variables_initial,
                    s.variables_after_step2, s.variables_after_step3, s.ties, s.tie_components_zeroed,
                    s.variables_zeroed_by_constraints, s.constraints_remaining, max_rss_mb());
    }
    return 0;
}
