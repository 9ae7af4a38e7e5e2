// Step 2 of repair_quad_mesh: odd boundary loops made even in pairs, by splitting the faces along the
// shortest dual path between two odd loops of one component.
#include <algorithm>
#include <cmath>
#include <limits>
#include <queue>
#include <set>

#include "quad_repair_internal.h"

namespace rangequad {
namespace quad_repair_detail {

namespace {

// A face on the path: entered through its edge `entry` (corner entry -> entry + 1) and left through `exit`.
struct PathFace {
    uint32_t face, entry, exit;
};

Vec3 centroid(const QuadSoup& soup, uint32_t f) {
    const Quad& q = soup.quads[f];
    return 0.25 * (soup.positions[q[0]] + soup.positions[q[1]] + soup.positions[q[2]] + soup.positions[q[3]]);
}

Vec3 edge_midpoint(const QuadSoup& soup, uint32_t f, uint32_t k) {
    const Quad& q = soup.quads[f];
    return 0.5 * (soup.positions[q[k]] + soup.positions[q[(k + 1) % 4]]);
}

// Shortest path of faces from a boundary edge of `source` to one of a loop in `targets`, its length measured
// from edge midpoint to face centroid to edge midpoint (Dijkstra; ties broken by face index). Empty if none.
std::vector<PathFace> shortest_dual_path(const QuadSoup& soup, const HalfEdges& he, const std::vector<BoundaryLoop>& loops,
                                         size_t source, const std::vector<uint8_t>& is_target) {
    const size_t nf = soup.quads.size();
    // Boundary half-edge -> its loop.
    std::unordered_map<uint64_t, uint32_t> loop_of;
    for (size_t l = 0; l < loops.size(); ++l) {
        const auto& v = loops[l].vertices;
        for (size_t i = 0; i < v.size(); ++i) loop_of.emplace(directed_key(v[i], v[(i + 1) % v.size()]), uint32_t(l));
    }
    auto boundary_loop_of = [&](uint32_t f, uint32_t k) {
        const auto it = loop_of.find(directed_key(soup.quads[f][k], soup.quads[f][(k + 1) % 4]));
        return it == loop_of.end() ? kNone : it->second;
    };
    constexpr double kInf = std::numeric_limits<double>::infinity();
    std::vector<double> dist(nf, kInf);
    std::vector<uint32_t> previous(nf, kNone), entry(nf, kNone), previous_exit(nf, kNone);
    std::vector<uint8_t> done(nf, 0);
    std::vector<Vec3> centre(nf);
    std::vector<uint8_t> has_centre(nf, 0);
    auto centre_of = [&](uint32_t f) -> const Vec3& {
        if (!has_centre[f]) centre[f] = centroid(soup, f), has_centre[f] = 1;
        return centre[f];
    };
    // Heap entries: (cost, face, exit edge or kNone). An entry with an exit edge is the path's end.
    using Entry = std::tuple<double, uint32_t, uint32_t>;
    std::priority_queue<Entry, std::vector<Entry>, std::greater<Entry>> heap;
    const auto& sv = loops[source].vertices;
    for (size_t i = 0; i < sv.size(); ++i) {
        const uint32_t corner = he.find(sv[i], sv[(i + 1) % sv.size()]);
        const uint32_t f = corner / 4, k = corner % 4;
        const double d = (edge_midpoint(soup, f, k) - centre_of(f)).norm();
        if (d < dist[f]) {
            dist[f] = d;
            entry[f] = k;
            heap.emplace(d, f, kNone);
        }
    }
    while (!heap.empty()) {
        const auto [d, f, end_exit] = heap.top();
        heap.pop();
        if (end_exit != kNone) {
            std::vector<PathFace> path;
            uint32_t face = f, exit = end_exit;
            while (face != kNone) {
                path.push_back({face, entry[face], exit});
                exit = previous_exit[face];
                face = previous[face];
            }
            std::reverse(path.begin(), path.end());
            return path;
        }
        if (done[f] || d > dist[f]) continue;
        done[f] = 1;
        const Quad& q = soup.quads[f];
        for (uint32_t k = 0; k < 4; ++k) {
            if (k == entry[f]) continue;
            const Vec3 mid = edge_midpoint(soup, f, k);
            const uint32_t twin = he.find(q[(k + 1) % 4], q[k]);
            if (twin == kNone) {
                const uint32_t l = boundary_loop_of(f, k);
                if (l != kNone && is_target[l]) heap.emplace(d + (mid - centre_of(f)).norm(), f, k);
                continue;
            }
            const uint32_t g = twin / 4;
            if (done[g]) continue;
            const double dg = d + (mid - centre_of(f)).norm() + (mid - centre_of(g)).norm();
            if (dg < dist[g]) {
                dist[g] = dg;
                previous[g] = f;
                previous_exit[g] = k;
                entry[g] = twin % 4;
                heap.emplace(dg, g, kNone);
            }
        }
    }
    return {};
}

// Splits every face of the path (see the header): midpoints on the crossed edges, two quads for a straight
// crossing, three around the centre for a turn.
void split_path(QuadSoup& soup, const std::vector<PathFace>& path, const SceneSource* surface) {
    std::unordered_map<uint64_t, uint32_t> midpoint;
    auto midpoint_of = [&](const Quad& q, uint32_t k) {
        const uint32_t a = q[k], b = q[(k + 1) % 4];
        const auto it = midpoint.find(undirected_key(a, b));
        if (it != midpoint.end()) return it->second;
        const uint32_t m = soup.add_vertex(0.5 * (soup.positions[a] + soup.positions[b]), {a, b}, surface);
        midpoint.emplace(undirected_key(a, b), m);
        return m;
    };
    for (const PathFace& pf : path) {
        const Quad q = soup.quads[pf.face];
        const std::vector<Vec3> corners = {soup.positions[q[0]], soup.positions[q[1]], soup.positions[q[2]],
                                           soup.positions[q[3]]};
        const Vec3 normal = polygon_vector_area(corners);
        std::vector<Quad> out;
        if ((pf.exit + 4 - pf.entry) % 4 == 2) {
            // Straight: the hexagon r0 m0 r1 r2 m2 r3 and the best of its three splits between opposite corners.
            const uint32_t s = std::min(pf.entry, pf.exit);
            const Quad r = {q[s], q[(s + 1) % 4], q[(s + 2) % 4], q[(s + 3) % 4]};
            const uint32_t m0 = midpoint_of(q, s), m2 = midpoint_of(q, (s + 2) % 4);
            const std::array<uint32_t, 6> h = {r[0], m0, r[1], r[2], m2, r[3]};
            double best = -std::numeric_limits<double>::infinity();
            for (int i : {1, 0, 2}) {  // the midpoint-to-midpoint split first: it wins ties
                const Quad a = {h[i], h[i + 1], h[i + 2], h[(i + 3) % 6]};
                const Quad b = {h[(i + 3) % 6], h[(i + 4) % 6], h[(i + 5) % 6], h[i]};
                auto shape = [&](const Quad& t) {
                    return quad_shape({soup.positions[t[0]], soup.positions[t[1]], soup.positions[t[2]], soup.positions[t[3]]},
                                      normal);
                };
                const double worst = std::min(shape(a), shape(b));
                if (worst > best) best = worst, out = {a, b};
            }
        } else {
            // A turn through edges a and a + 1: three quads around the face's centre.
            const uint32_t a = (pf.entry + 1) % 4 == pf.exit ? pf.entry : pf.exit;
            const Quad r = {q[a], q[(a + 1) % 4], q[(a + 2) % 4], q[(a + 3) % 4]};
            const uint32_t m0 = midpoint_of(q, a), m1 = midpoint_of(q, (a + 1) % 4);
            const uint32_t c = soup.add_vertex(0.25 * (corners[0] + corners[1] + corners[2] + corners[3]),
                                               {q[0], q[1], q[2], q[3]}, surface);
            out = {{m0, r[1], m1, c}, {m1, r[2], r[3], c}, {r[3], r[0], m0, c}};
        }
        soup.quads[pf.face] = out[0];
        soup.quads.insert(soup.quads.end(), out.begin() + 1, out.end());
    }
}

}  // namespace

void fix_loop_parity(QuadSoup& soup, const SceneSource* surface, QuadRepairReport& report) {
    std::set<uint32_t> given_up;  // odd loops without a partner, by their lowest vertex (loops start there)
    for (;;) {
        const HalfEdges he(soup);
        const std::vector<uint32_t> component = quad_components(soup, he);
        const std::vector<BoundaryLoop> loops = boundary_loops(soup, he, component);
        size_t source = kNone;
        std::vector<uint8_t> is_target(loops.size(), 0);
        for (size_t l = 0; l < loops.size(); ++l) {
            if (loops[l].edges() % 2 == 0 || given_up.count(loops[l].vertices[0])) continue;
            if (source == kNone) source = l;
            else if (loops[l].component == loops[source].component) is_target[l] = 1;
        }
        if (source == kNone) return;
        const std::vector<PathFace> path = std::find(is_target.begin(), is_target.end(), 1) == is_target.end()
                                               ? std::vector<PathFace>{}
                                               : shortest_dual_path(soup, he, loops, source, is_target);
        if (path.empty()) {
            given_up.insert(loops[source].vertices[0]);
            QuadRepairLoop left;
            left.edges = loops[source].edges();
            left.length = loops[source].length;
            left.position = loops[source].centroid;
            left.reason = "odd_unpaired";
            report.loops_left.push_back(left);
            continue;
        }
        split_path(soup, path, surface);
        ++report.parity_paths;
        report.parity_path_faces += path.size();
    }
}

}  // namespace quad_repair_detail
}  // namespace rangequad
