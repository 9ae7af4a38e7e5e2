// The voxel solid's topology where features are thinner than a voxel: octant samples, thin parts joined,
// sub-voxel handles and tunnels kept (see voxel_grid.h).
#include <algorithm>
#include <array>
#include <cmath>

#include <tbb/blocked_range.h>
#include <tbb/parallel_for.h>

#include "rangequad/core/union_find.h"
#include "voxel_grid.h"

namespace rangequad::voxel {
namespace {

// Calls visit(w, axis, side) for the face neighbours of v that are not in the outer two layers.
template <class Visit>
void for_each_face_neighbour(const Grid& g, size_t v, Visit&& visit) {
    int c[3];
    g.coords(v, c);
    for (int a = 0; a < 3; ++a)
        for (int s = -1; s <= 1; s += 2) {
            int d[3] = {c[0], c[1], c[2]};
            d[a] += s;
            if (d[a] < 2 || d[a] >= g.n[a] - 2) continue;
            visit(g.voxel(d[0], d[1], d[2]), a, s);
        }
}

// Whether the set octants of a mask are face-connected within the voxel's 2 x 2 x 2 octants.
bool octants_connected(uint8_t mask) {
    if (mask == 0) return false;
    uint8_t reached = uint8_t(mask & -mask), grown = reached;
    do {
        reached = grown;
        for (int o = 0; o < 8; ++o)
            if (reached & (1u << o))
                for (int a = 0; a < 3; ++a) grown |= uint8_t(mask & (1u << (o ^ (1 << a))));
    } while (grown != reached);
    return reached == mask;
}

// Whether the octants set in `a` (of a voxel) and `b` (of its neighbour on side `side` along `axis`) touch
// across their shared face: the same position on the face set on both sides.
bool octants_touch(uint8_t a, uint8_t b, int axis, int side) {
    const int bit = 1 << axis;
    for (int o = 0; o < 8; ++o) {
        const bool on_face = ((o & bit) != 0) == (side > 0);
        if (on_face && (a & (1u << o)) && (b & (1u << (o ^ bit)))) return true;
    }
    return false;
}

// The Euler characteristic of the union of a voxel's closed cube with the closed cubes of its inside
// neighbours, minus that of the neighbours alone: 1 - chi(cube ∩ neighbours), from the corners, edges and
// faces of the cube that some inside neighbour shares (adding the voxel changes the solid's chi by this,
// removing it by minus this).
int euler_step(const Grid& g, const std::vector<uint8_t>& inside, size_t v) {
    int c[3];
    g.coords(v, c);
    bool in[3][3][3];
    for (int dz = -1; dz <= 1; ++dz)
        for (int dy = -1; dy <= 1; ++dy)
            for (int dx = -1; dx <= 1; ++dx)
                in[dx + 1][dy + 1][dz + 1] = (dx || dy || dz) && inside[g.voxel(c[0] + dx, c[1] + dy, c[2] + dz)];
    int chi = 0;
    // Corners: shared when any of the 7 other voxels at the corner is inside.
    for (int sz = -1; sz <= 1; sz += 2)
        for (int sy = -1; sy <= 1; sy += 2)
            for (int sx = -1; sx <= 1; sx += 2) {
                bool shared = false;
                for (int o = 1; o < 8 && !shared; ++o) shared = in[1 + ((o & 1) ? sx : 0)][1 + ((o & 2) ? sy : 0)][1 + ((o & 4) ? sz : 0)];
                chi += shared;
            }
    // Edges along each axis: shared when any of the 3 other voxels at the edge is inside.
    for (int a = 0; a < 3; ++a) {
        const int a1 = (a + 1) % 3, a2 = (a + 2) % 3;
        for (int s2 = -1; s2 <= 1; s2 += 2)
            for (int s1 = -1; s1 <= 1; s1 += 2) {
                bool shared = false;
                for (int o = 1; o < 4 && !shared; ++o) {
                    int d[3] = {1, 1, 1};
                    d[a1] += (o & 1) ? s1 : 0;
                    d[a2] += (o & 2) ? s2 : 0;
                    shared = in[d[0]][d[1]][d[2]];
                }
                chi -= shared;
            }
    }
    // Faces.
    for (int a = 0; a < 3; ++a)
        for (int s = -1; s <= 1; s += 2) {
            int d[3] = {1, 1, 1};
            d[a] += s;
            chi += in[d[0]][d[1]][d[2]];
        }
    return 1 - chi;
}

// Whether `b` can be reached from `a` in at most `limit` face steps through voxels that `passable(v)` allows,
// a step allowed where `touch(v, w, axis, side)` says so.
template <class Passable, class Touch>
bool reachable_within(const Grid& g, size_t a, size_t b, int limit, Passable&& passable, Touch&& touch,
                      std::vector<int>& seen_at, int stamp) {
    std::vector<size_t> front{a}, next;
    seen_at[a] = stamp;
    for (int step = 0; step < limit && !front.empty(); ++step) {
        next.clear();
        for (size_t v : front)
            for_each_face_neighbour(g, v, [&](size_t w, int axis, int s) {
                if (seen_at[w] == stamp || !passable(w) || !touch(v, w, axis, s)) return;
                seen_at[w] = stamp;
                next.push_back(w);
            });
        for (size_t w : next)
            if (w == b) return true;
        front.swap(next);
    }
    return false;
}

}  // namespace

std::vector<uint8_t> octant_masks(const Grid& g, const SceneSource& surface, const std::vector<uint8_t>& inside,
                                  const std::vector<float>& distance) {
    std::vector<uint8_t> masks(g.voxel_count(), 0);
    const double reach = 0.5 * std::sqrt(3.0) * g.h;
    tbb::parallel_for(tbb::blocked_range<size_t>(0, masks.size(), 4096), [&](const tbb::blocked_range<size_t>& r) {
        for (size_t v = r.begin(); v != r.end(); ++v) {
            int c[3];
            g.coords(v, c);
            if (!g.interior(c) || !(std::abs(distance[v]) < reach)) {
                masks[v] = inside[v] ? 0xFF : 0;
                continue;
            }
            const Vec3 centre = g.centre(c[0], c[1], c[2]);
            uint8_t m = 0;
            for (int o = 0; o < 8; ++o) {
                const Vec3 q = centre + 0.25 * g.h * Vec3((o & 1) ? 1 : -1, (o & 2) ? 1 : -1, (o & 4) ? 1 : -1);
                if (surface.signed_distance(q) < 0.0) m |= uint8_t(1u << o);
            }
            masks[v] = m;
        }
    });
    return masks;
}

// Parts of the solid thinner than a voxel (a tail, a horn tip, a spoke) can miss every voxel centre along a
// stretch, which cuts the voxel solid into pieces the true solid does not have. Outside voxels that hold some
// of the solid (an inside octant sample: "thin" voxels) mark where such a part runs; chains of them that join
// two pieces become inside, shortest chains first, until every piece reachable that way is joined (a Kruskal
// forest over the pieces, bridges measured in voxels). Pieces no chain reaches stay apart: they are apart in
// the solid too, or closer than the grid can tell. Their distances are set just inside, so the crossings of
// their faces lie near the chain's axis.
size_t join_thin_parts(const Grid& g, const std::vector<uint8_t>& octants, std::vector<uint8_t>& inside, std::vector<float>& distance) {
    const size_t count = g.voxel_count();
    // Pieces: face-connected inside parts.
    std::vector<uint32_t> label(count, UINT32_MAX);
    uint32_t pieces = 0;
    {
        std::vector<size_t> stack;
        for (size_t v0 = 0; v0 < count; ++v0) {
            if (!inside[v0] || label[v0] != UINT32_MAX) continue;
            label[v0] = pieces;
            stack.assign(1, v0);
            while (!stack.empty()) {
                const size_t v = stack.back();
                stack.pop_back();
                for_each_face_neighbour(g, v, [&](size_t w, int, int) {
                    if (inside[w] && label[w] == UINT32_MAX) label[w] = pieces, stack.push_back(w);
                });
            }
            ++pieces;
        }
    }
    if (pieces < 2) return 0;
    auto thin = [&](size_t v) { return !inside[v] && octants[v] != 0; };
    // Grow every piece through thin voxels at once (breadth first, in voxel order: deterministic); where two
    // fronts meet, a bridge between their pieces of length (steps from one + steps from the other + 1).
    std::vector<uint32_t> from(count, UINT32_MAX);  // the thin voxel's predecessor (a piece voxel or a thin one)
    std::vector<uint32_t> steps(count, 0);
    std::vector<size_t> front, next;
    for (size_t v = 0; v < count; ++v)
        if (inside[v]) front.push_back(v);
    struct Bridge {
        uint32_t length;
        size_t a, b;  // adjacent voxels reached from two different pieces
    };
    std::vector<Bridge> bridges;
    while (!front.empty()) {
        next.clear();
        for (size_t v : front)
            for_each_face_neighbour(g, v, [&](size_t w, int, int) {
                if (label[w] == UINT32_MAX && thin(w)) {
                    label[w] = label[v];
                    from[w] = uint32_t(v);
                    steps[w] = steps[v] + 1;
                    next.push_back(w);
                } else if (label[w] != UINT32_MAX && label[w] != label[v]) {
                    bridges.push_back({steps[v] + steps[w], v, w});
                }
            });
        front.swap(next);
    }
    std::stable_sort(bridges.begin(), bridges.end(), [](const Bridge& x, const Bridge& y) { return x.length < y.length; });
    UnionFind joined(pieces);
    size_t made = 0;
    for (const Bridge& b : bridges) {
        if (joined.find(label[b.a]) == joined.find(label[b.b])) continue;
        joined.unite(label[b.a], label[b.b]);
        for (size_t end : {b.a, b.b})
            for (size_t v = end; !inside[v]; v = from[v]) {
                inside[v] = 1;
                distance[v] = float(-0.1 * g.h);
                ++made;
            }
    }
    return made;
}

// A bar thinner than a voxel that misses the voxel centres along a stretch (a window's mullion) leaves the
// voxel solid whole but without the loop the bar closes: one handle fewer. A hole narrower than a voxel
// through a wall (a window pane, a drilled hole) that misses the centres leaves the wall closed: one tunnel
// fewer. Both show at the octant samples. For each side in turn (bars: outside voxels with inside octants;
// holes: inside voxels with outside octants), chains of such "thin" voxels are grown breadth first from the
// voxels of that side, a step allowed only where the octant samples of that side touch across the shared
// face and each thin voxel's octants of that side are connected among themselves, so a chain follows a part
// the finer sampling sees as continuous. Where two fronts from different voxels meet, the chain between them
// is a candidate, shortest first. It is kept when switching its voxels lowers the solid's Euler
// characteristic (it makes a loop: a handle or a tunnel, or joins two parts) and its two ends are far apart
// around it (see the detours below); otherwise it is switched back. The detours are what keeps false loops
// out: on the 14 real models of ../shared/scenes-data none was added at 3000 or 8000 quads, while the tardis
// door's mullions and panes came back (genus 8 -> 12 at 3000 quads, 6 -> 12 at 8000). Features thinner than
// half a voxel, or sheets thinner than that (whose holes the samples cannot tell from the sheet), stay as
// the centres have them.
SubvoxelTopologyStats keep_subvoxel_handles(const Grid& g, const std::vector<uint8_t>& octants, std::vector<uint8_t>& inside,
                                            std::vector<float>& distance) {
    constexpr uint32_t kMaxSteps = 6;  // thin voxels per half-chain: features up to ~12 voxels long
    constexpr int kSideSlack = 4, kSampleSlack = 6;
    SubvoxelTopologyStats st;
    const size_t count = g.voxel_count();
    std::vector<int> seen_at(count, -1);
    std::vector<uint8_t> excluded(count, 0);
    int stamp = 0;
    for (uint8_t side : {uint8_t(1), uint8_t(0)}) {
        // The octants on this side, and the thin voxels (of the other side, holding octants of this one).
        auto side_octants = [&](size_t v) { return side ? octants[v] : uint8_t(~octants[v]); };
        auto thin = [&](size_t v) {
            int c[3];
            g.coords(v, c);
            return inside[v] != side && g.interior(c) && octants_connected(side_octants(v));
        };
        std::vector<uint32_t> origin(count, UINT32_MAX), from(count, UINT32_MAX), steps(count, 0);
        std::vector<size_t> front, next;
        for (size_t v = 0; v < count; ++v) {
            if (inside[v] != side) continue;
            bool seeds = false;
            for_each_face_neighbour(g, v, [&](size_t w, int, int) { seeds = seeds || (inside[w] != side && side_octants(w)); });
            if (seeds) origin[v] = uint32_t(v), front.push_back(v);
        }
        struct Chain {
            uint32_t length;
            size_t a, b;
        };
        std::vector<Chain> chains;
        while (!front.empty()) {
            next.clear();
            for (size_t v : front)
                for_each_face_neighbour(g, v, [&](size_t w, int axis, int s) {
                    if (!octants_touch(side_octants(v), side_octants(w), axis, s)) return;
                    if (origin[w] == UINT32_MAX) {
                        if (steps[v] >= kMaxSteps || !thin(w)) return;
                        origin[w] = origin[v];
                        from[w] = uint32_t(v);
                        steps[w] = steps[v] + 1;
                        next.push_back(w);
                    } else if (origin[w] != origin[v] && v < w && steps[v] + steps[w] > 0) {
                        chains.push_back({steps[v] + steps[w], v, w});
                    }
                });
            front.swap(next);
        }
        std::stable_sort(chains.begin(), chains.end(), [](const Chain& x, const Chain& y) { return x.length < y.length; });
        std::vector<size_t> switched;
        for (const Chain& chain : chains) {
            switched.clear();
            int chi_change = 0;
            for (size_t end : {chain.a, chain.b})
                for (size_t v = end; steps[v] > 0; v = from[v]) {
                    if (inside[v] == side) continue;  // already switched by an earlier chain
                    const int step = euler_step(g, inside, v);
                    inside[v] = side;
                    chi_change += side ? step : -step;
                    switched.push_back(v);
                }
            if (switched.empty()) continue;
            for (size_t v : switched) inside[v] = side ? 0 : 1;  // back: the detours step around the chain
            if (chi_change >= 0) continue;
            // The ends' detours around the chain. Through this side's voxels: more than length + kSideSlack
            // steps, or the chain only spans a dent of the staircase. Through what the octant samples show of
            // this side (its voxels and the thin ones, those beside the chain excluded: a part split over
            // parallel rows of voxels gives parallel chains): more than length + kSampleSlack steps, or the
            // loop spans a sheet of thin voxels (a groove's lip) that the samples see as whole.
            const auto mark_beside = [&](uint8_t value) {  // the chain's voxels and their 26 neighbours
                for (size_t v : switched) {
                    int c[3];
                    g.coords(v, c);
                    for (int dz = -1; dz <= 1; ++dz)
                        for (int dy = -1; dy <= 1; ++dy)
                            for (int dx = -1; dx <= 1; ++dx) excluded[g.voxel(c[0] + dx, c[1] + dy, c[2] + dz)] = value;
                }
            };
            mark_beside(1);
            const auto touch = [&](size_t v, size_t w, int axis, int s) { return octants_touch(side_octants(v), side_octants(w), axis, s); };
            const auto any_step = [](size_t, size_t, int, int) { return true; };
            const size_t from_end = origin[chain.a], to_end = origin[chain.b];
            const bool keep = !reachable_within(g, from_end, to_end, int(chain.length) + kSideSlack,
                                                [&](size_t w) { return inside[w] == side; }, any_step, seen_at, stamp++) &&
                              !reachable_within(g, from_end, to_end, int(chain.length) + kSampleSlack,
                                                [&](size_t w) { return inside[w] == side || (!excluded[w] && thin(w)); }, touch,
                                                seen_at, stamp++);
            mark_beside(0);
            if (!keep) continue;
            for (size_t v : switched) inside[v] = side;
            for (size_t v : switched) distance[v] = float((side ? -0.1 : 0.1) * g.h);
            (side ? st.handles : st.tunnels) += 1;
            (side ? st.handle_voxels : st.tunnel_voxels) += switched.size();
        }
    }
    return st;
}

}  // namespace rangequad::voxel

namespace rangequad::voxel {
namespace {

// Whether switching outside voxel v to inside keeps the solid's topology, as a (26, 6) simple point: the
// inside voxels among its 26 neighbours form one 26-connected set, and the outside voxels among its 18
// face and edge neighbours that are face neighbours of v lie in one 6-connected set within those 18
// (Bertrand and Malandain's local characterisation). Then no part, handle or cavity appears or goes.
bool simple_to_add(const Grid& g, const std::vector<uint8_t>& inside, size_t v) {
    int c[3];
    g.coords(v, c);
    auto at = [&](int dx, int dy, int dz) { return inside[g.voxel(c[0] + dx, c[1] + dy, c[2] + dz)] != 0; };
    auto index = [](int dx, int dy, int dz) { return (dx + 1) + 3 * (dy + 1) + 9 * (dz + 1); };
    bool in[27];
    for (int dz = -1; dz <= 1; ++dz)
        for (int dy = -1; dy <= 1; ++dy)
            for (int dx = -1; dx <= 1; ++dx) in[index(dx, dy, dz)] = (dx || dy || dz) && at(dx, dy, dz);
    auto components = [&](bool value, bool face_steps_only, bool in_n18_only, bool count_face_neighbours_only) {
        int seen[27] = {0};
        int count = 0;
        for (int s = 0; s < 27; ++s) {
            const int sx = s % 3 - 1, sy = (s / 3) % 3 - 1, sz = s / 9 - 1;
            const int order = std::abs(sx) + std::abs(sy) + std::abs(sz);
            if (order == 0 || in[s] != value || seen[s] || (in_n18_only && order == 3)) continue;
            if (count_face_neighbours_only && order != 1) continue;
            ++count;
            int stack[27], top = 0;
            stack[top++] = s;
            seen[s] = count;
            while (top) {
                const int u = stack[--top];
                const int ux = u % 3 - 1, uy = (u / 3) % 3 - 1, uz = u / 9 - 1;
                for (int dz = -1; dz <= 1; ++dz)
                    for (int dy = -1; dy <= 1; ++dy)
                        for (int dx = -1; dx <= 1; ++dx) {
                            if (face_steps_only && std::abs(dx) + std::abs(dy) + std::abs(dz) != 1) continue;
                            const int wx = ux + dx, wy = uy + dy, wz = uz + dz;
                            if (std::abs(wx) > 1 || std::abs(wy) > 1 || std::abs(wz) > 1) continue;
                            const int worder = std::abs(wx) + std::abs(wy) + std::abs(wz);
                            const int w = index(wx, wy, wz);
                            if (worder == 0 || in[w] != value || seen[w] || (in_n18_only && worder == 3)) continue;
                            seen[w] = count;
                            stack[top++] = w;
                        }
            }
        }
        return count;
    };
    return components(true, false, false, false) == 1 && components(false, true, true, true) == 1;
}

}  // namespace

// Parts thinner than a voxel that end (a horn's tip, a fin, a cup's wall) can miss the voxel centres over
// several voxels and vanish from the solid without changing its topology, so nothing above restores them.
// An outside voxel is such a part's when at most half of its octants are inside, face-connected, and, along
// each axis, either they fill both of its layers (the part runs through it that way) or they fill one layer
// whose side holds no inside neighbour (the part is thin that way: air beyond it, where a face, edge or slope
// of the body or a groove's wall would have the body). Such voxels join the inside outward from the body, a
// voxel where the part runs through it and its samples touch those of an inside neighbour across the face,
// wave by wave in voxel order, as long as each is a simple point (the topology stays).
size_t grow_thin_tips(const Grid& g, const std::vector<uint8_t>& octants, std::vector<uint8_t>& inside, std::vector<float>& distance) {
    auto popcount = [](uint8_t m) {
        int n = 0;
        for (; m; m &= uint8_t(m - 1)) ++n;
        return n;
    };
    // The octants of one layer of a voxel: bit o set where octant o is on side `side` of `axis`.
    auto layer = [](int axis, int side) {
        uint8_t m = 0;
        for (int o = 0; o < 8; ++o)
            if (((o >> axis) & 1) == (side > 0)) m |= uint8_t(1u << o);
        return m;
    };
    auto eligible = [&](size_t v) {
        int c[3];
        g.coords(v, c);
        const uint8_t m = octants[v];
        if (inside[v] || !g.interior(c) || m == 0 || popcount(m) > 4 || !octants_connected(m)) return false;
        auto neighbour = [&](int axis, int side) {
            int d[3] = {c[0], c[1], c[2]};
            d[axis] += side;
            return g.voxel(d[0], d[1], d[2]);
        };
        bool grows = false;
        for (int a = 0; a < 3; ++a) {
            const bool low = (m & layer(a, -1)) != 0, high = (m & layer(a, 1)) != 0;
            if (low && high) {
                // The part runs through v along a: it grows from a body neighbour it touches on either side.
                for (int s = -1; s <= 1; s += 2) {
                    const size_t w = neighbour(a, s);
                    grows = grows || (inside[w] && octants_touch(m, octants[w], a, s));
                }
            } else if (inside[neighbour(a, low ? -1 : 1)]) {
                // Thin across a only if nothing inside backs it on the side its samples are: else v is the
                // body's own boundary (a face, an edge or a slope between the voxel centres), or the wall of a
                // groove narrower than a voxel.
                return false;
            }
        }
        return grows;
    };
    std::vector<size_t> wave;
    for (size_t v = 0; v < inside.size(); ++v)
        if (eligible(v)) wave.push_back(v);
    size_t grown = 0;
    std::vector<size_t> next;
    while (!wave.empty()) {
        next.clear();
        for (size_t v : wave) {
            if (!eligible(v) || !simple_to_add(g, inside, v)) continue;
            inside[v] = 1;
            distance[v] = float(-0.1 * g.h);
            ++grown;
            for_each_face_neighbour(g, v, [&](size_t w, int, int) {
                if (!inside[w] && octants[w]) next.push_back(w);
            });
        }
        std::sort(next.begin(), next.end());
        next.erase(std::unique(next.begin(), next.end()), next.end());
        wave.swap(next);
    }
    return grown;
}

}  // namespace rangequad::voxel
