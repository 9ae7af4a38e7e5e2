// Part of step 1 of quad extraction: fold-overs untangled inside their image.
//
// Why: a fold of the parametrization is a fold of the global solution, so every image that sees the spot
// has it; setting the folded triangles aside and leaving them to other images (charts.cpp) leaves a hole
// wherever no image is free of it, which is most of the holes of the extracted mesh. Instead, each region
// set aside (a connected set of triangles of one image around flipped ones) is re-embedded: its boundary
// vertices keep their coordinates and its inner vertices go to the average of their neighbours (Tutte's
// embedding in the region's own chart, the uniform-weight harmonic map). Tutte's theorem makes that
// injective when the boundary is convex; the regions are small and nearly so, and the result is checked
// exactly: every triangle positive and every closed fan touching the region with the valence its rotation
// asks for. A region failing the check is grown by a ring of triangles (a rounder boundary) and tried
// again, twice; if it still fails it stays set aside, as before.
//
// Each vertex's coordinates are computed once in the region's chart and carried into each triangle's chart
// through the exact transitions, so all copies still agree bit for bit. A region whose internal transitions
// do not compose consistently (a cone or a cut with a translation inside) has no single chart and stays
// set aside.
#include <algorithm>
#include <cmath>
#include <unordered_map>

#include <Eigen/SparseCholesky>
#include <Eigen/SparseCore>

#include "quad_internal.h"

namespace rangequad {
namespace quad_detail {

namespace {

constexpr int kGrowths = 2;

bool same(const Xform& a, const Xform& b) { return a.r == b.r && a.tu == b.tu && a.tv == b.tv; }

struct Region {
    std::vector<uint32_t> triangles;
    std::vector<Xform> to_triangle;  // the region's chart (its first triangle's) -> each triangle's chart
};

// Adds the same-image neighbours of the region's triangles accepted by `take` (breadth first from
// `begin`), with their transitions; false if some edge inside the region has a transition that disagrees
// with the charts found (no single chart).
template <class Take>
bool grow(const Charts& ch, Region& region, size_t begin, std::unordered_map<uint32_t, uint32_t>& index, Take&& take) {
    for (size_t head = begin; head < region.triangles.size(); ++head) {
        const uint32_t t = region.triangles[head];
        const Xform x = region.to_triangle[head];
        for (int e = 0; e < 3; ++e) {
            const SameEdge& ne = ch.neighbor[t][size_t(e)];
            if (ne.triangle == kNone) continue;
            const Xform xn = x.then(ne.to_neighbor);
            auto it = index.find(ne.triangle);
            if (it != index.end()) {
                if (!same(region.to_triangle[it->second], xn)) return false;
                continue;
            }
            if (!take(ne.triangle)) continue;
            index.emplace(ne.triangle, uint32_t(region.triangles.size()));
            region.triangles.push_back(ne.triangle);
            region.to_triangle.push_back(xn);
        }
    }
    return true;
}

// Re-embeds the region; true (and the corners written) if the result passes the checks.
bool embed(Charts& ch, const Region& region, const std::unordered_map<uint32_t, uint32_t>& index, UntangleCounts& counts) {
    // Vertices: a fan is one vertex, keyed by its smallest (triangle, corner).
    std::unordered_map<uint64_t, uint32_t> vertex_of_key;
    std::vector<std::array<uint32_t, 3>> corner_vertex(region.triangles.size());
    std::vector<uint8_t> free;
    std::vector<Vec2> position;
    std::vector<std::pair<uint32_t, uint8_t>> any_corner;  // one (triangle, corner) of each vertex
    for (size_t i = 0; i < region.triangles.size(); ++i) {
        const uint32_t t = region.triangles[i];
        for (int c = 0; c < 3; ++c) {
            const Fan fan = fan_around(ch, t, c);
            uint64_t key = ~uint64_t(0);
            bool inside = fan.closed && !((ch.singular_corner[t] >> c) & 1u);
            for (const auto& [m, mc] : fan.members) {
                key = std::min(key, uint64_t(m) * 3 + mc);
                inside = inside && index.count(m);
            }
            auto [it, added] = vertex_of_key.emplace(key, uint32_t(free.size()));
            if (added) {
                free.push_back(inside);
                position.push_back(to_double(region.to_triangle[i].inverse().apply(ch.corner[t][size_t(c)])));
                any_corner.push_back({t, uint8_t(c)});
            }
            corner_vertex[i][size_t(c)] = it->second;
        }
    }
    const size_t nv = free.size();
    std::vector<int> unknown(nv, -1);
    int unknowns = 0;
    for (size_t v = 0; v < nv; ++v)
        if (free[v]) unknown[v] = unknowns++;
    if (unknowns == 0) return false;

    // The uniform graph Laplacian over the region's edges (each edge once), inner rows only.
    std::vector<std::pair<uint32_t, uint32_t>> edges;
    for (const auto& cv : corner_vertex)
        for (int k = 0; k < 3; ++k) {
            const uint32_t a = cv[size_t(k)], b = cv[size_t((k + 1) % 3)];
            edges.push_back({std::min(a, b), std::max(a, b)});
        }
    std::sort(edges.begin(), edges.end());
    edges.erase(std::unique(edges.begin(), edges.end()), edges.end());
    std::vector<Eigen::Triplet<double>> entries;
    Eigen::MatrixXd rhs = Eigen::MatrixXd::Zero(unknowns, 2);
    for (const auto& [a, b] : edges)
        for (const auto& [p, q] : {std::pair{a, b}, std::pair{b, a}}) {
            if (unknown[p] < 0) continue;
            entries.emplace_back(unknown[p], unknown[p], 1.0);
            if (unknown[q] >= 0)
                entries.emplace_back(unknown[p], unknown[q], -1.0);
            else
                rhs.row(unknown[p]) += position[q].transpose();
        }
    Eigen::SparseMatrix<double> laplacian(unknowns, unknowns);
    laplacian.setFromTriplets(entries.begin(), entries.end());
    Eigen::SimplicialLDLT<Eigen::SparseMatrix<double>> solver(laplacian);
    if (solver.info() != Eigen::Success) return false;
    const Eigen::MatrixXd solution = solver.solve(rhs);
    if (solver.info() != Eigen::Success || !solution.allFinite()) return false;

    // Write, check exactly, restore on failure.
    std::vector<std::array<FPoint, 3>> saved(region.triangles.size());
    for (size_t i = 0; i < region.triangles.size(); ++i) {
        const uint32_t t = region.triangles[i];
        saved[i] = ch.corner[t];
        for (int c = 0; c < 3; ++c) {
            const uint32_t v = corner_vertex[i][size_t(c)];
            if (!free[v]) continue;
            const FPoint q{int64_t(std::llround(solution(unknown[v], 0) * double(kFixedOne))),
                           int64_t(std::llround(solution(unknown[v], 1) * double(kFixedOne)))};
            ch.corner[t][size_t(c)] = region.to_triangle[i].apply(q);
        }
    }
    bool ok = true;
    for (size_t i = 0; i < region.triangles.size() && ok; ++i) {
        const auto& c = ch.corner[region.triangles[i]];
        ok = sign(orient(c[0], c[1], c[2])) > 0;
    }
    if (!ok) ++counts.failed_orientation;
    for (size_t v = 0; v < nv && ok; ++v) {
        const Fan fan = fan_around(ch, any_corner[v].first, any_corner[v].second);
        if (!fan.closed) continue;
        Xform around;
        for (const Xform& s : fan.step) around = around.then(s);
        int valence = 0;
        for (const auto& [m, mc] : fan.members) valence += directions_in_corner(ch.corner[m], mc);
        ok = valence_fits_rotation(valence, around.r);
        if (!ok) ++counts.failed_valence;
    }
    if (!ok)
        for (size_t i = 0; i < region.triangles.size(); ++i) ch.corner[region.triangles[i]] = saved[i];
    return ok;
}

}  // namespace

void untangle_folds(Charts& ch, const Atlas& atlas, uint32_t image, std::vector<uint8_t>& excluded, UntangleCounts& counts) {
    const AtlasImage& img = atlas.images[image];
    std::vector<uint8_t> seen(img.triangle_count, 0);
    for (uint32_t s = img.first_triangle; s < img.first_triangle + img.triangle_count; ++s) {
        if (!ch.active[s] || !excluded[s] || seen[s - img.first_triangle]) continue;
        Region region;
        std::unordered_map<uint32_t, uint32_t> index;
        region.triangles.push_back(s);
        region.to_triangle.push_back(Xform{});
        index.emplace(s, 0u);
        bool consistent = grow(ch, region, 0, index, [&](uint32_t t) { return excluded[t] != 0; });
        for (uint32_t t : region.triangles) seen[t - img.first_triangle] = 1;
        ++counts.regions;
        const size_t set_aside = region.triangles.size();
        bool done = false;
        for (int attempt = 0; attempt <= kGrowths && consistent && !done; ++attempt) {
            if (attempt > 0) {
                // One more ring: the neighbours of every triangle so far.
                const size_t before = region.triangles.size();
                std::vector<uint32_t> ring;
                for (size_t i = 0; i < before; ++i)
                    for (int e = 0; e < 3; ++e) {
                        const uint32_t n = ch.neighbor[region.triangles[i]][size_t(e)].triangle;
                        if (n != kNone && !index.count(n)) ring.push_back(n);
                    }
                consistent = grow(ch, region, 0, index, [&](uint32_t t) { return std::find(ring.begin(), ring.end(), t) != ring.end(); });
                if (!consistent || region.triangles.size() == before) break;
            }
            done = embed(ch, region, index, counts);
        }
        if (!consistent) ++counts.inconsistent;
        if (!done) continue;
        ++counts.untangled;
        counts.triangles += set_aside;
        for (uint32_t t : region.triangles) excluded[t] = 0;
    }
}

}  // namespace quad_detail
}  // namespace rangequad
