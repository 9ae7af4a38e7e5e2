// Step 4 of quad extraction: the grid points of different images that are one surface vertex. Two points
// are linked when a cross-image edge of a triangle holding one maps its integer coordinates exactly onto the
// other's (found in the partner triangle or a short walk from it, since cross-image transitions hold only
// approximately) and they are within merge_distance quad sizes in 3D. Overlaps never join opposite sheets
// (the atlas compares normals), and the distance bound keeps any bad transition from joining far points.
// Links are applied in order of distance; a link that would put two points of one image into one vertex is
// refused. Union-find carries the quarter-turn rotation between the points' charts.
#include <algorithm>
#include <cstring>
#include <numeric>

#include <tbb/parallel_for.h>

#include "quad_internal.h"

namespace rangequad {
namespace quad_detail {

namespace {

constexpr int kMaxWalk = 8;
// Links searched from each grid point, to the next images up: a vertex seen by k images needs k - 1 links
// (a chain is enough for union-find); two give some redundancy at a fraction of the k (k - 1) / 2 of all.
constexpr size_t kLinksPerPoint = 2;

// Closed point location (no perturbation) by a straight walk through usable same-image triangles.
bool walk_to(const Charts& ch, uint32_t& t, FPoint& q, Xform& x) {
    int entry = -1;
    for (int step = 0; step < kMaxWalk; ++step) {
        const auto& c = ch.corner[t];
        int out_edge = -1;
        for (int k = 0; k < 3; ++k) {
            const int e = (entry + 1 + k + 3) % 3;
            if (sign(orient(c[size_t(e)], c[size_t((e + 1) % 3)], q)) < 0) {
                out_edge = e;
                break;
            }
        }
        if (out_edge < 0) return true;
        const SameEdge& ne = ch.neighbor[t][size_t(out_edge)];
        if (ne.triangle == kNone || !ch.usable[ne.triangle]) return false;
        q = ne.to_neighbor.apply(q);
        x = x.then(ne.to_neighbor);
        t = ne.triangle;
        entry = ne.edge;
    }
    return false;
}

void point_links(const Context& ctx, uint32_t g, double max_distance, std::vector<Link>& out, size_t& far) {
    const GridPoints& grid = ctx.grid;
    const Charts& ch = ctx.charts;
    const Atlas& atlas = ctx.atlas;
    const GridPoint& gp = grid.points[g];
    std::vector<uint32_t> linked_images;
    for (uint32_t k = gp.incidence_begin; k < gp.incidence_end; ++k) {
        const uint32_t t = grid.incidences[k].triangle;
        FPoint q;
        uint8_t rot_g = 0;
        for (uint32_t j = grid.triangle_offset[t]; j < grid.triangle_offset[t + 1]; ++j)
            if (grid.triangle_points[j].point == g) {
                q = integer_point(grid.triangle_points[j].qu, grid.triangle_points[j].qv);
                rot_g = grid.triangle_points[j].rot;
            }
        // Per other image, the partners nearest the point first (by the overlap's barycenter in t), so the
        // walk to the point is short; the next one only if a walk leaves the image. Partners are sorted by
        // id, so grouped by image: an image is looked up only where a new image's range begins. Each pair of
        // images is searched from the lower one only (the other side would find the same links).
        const auto& c = ch.corner[t];
        const double area = double(orient(c[0], c[1], c[2]));
        const double b0 = double(orient(c[1], c[2], q)) / area, b1 = double(orient(c[2], c[0], q)) / area;
        struct Candidate {
            uint32_t image, triangle;
            float distance;
        };
        SmallVector<Candidate, 128> candidates;
        uint32_t range_lo = 1, range_hi = 0, range_image = 0;
        for (uint32_t j = atlas.overlap_offset[t]; j < atlas.overlap_offset[t + 1] && !candidates.full(); ++j) {
            const Overlap& ov = atlas.overlaps[j];
            if (ov.other < range_lo || ov.other >= range_hi) {
                range_image = atlas.triangle_image[ov.other];
                range_lo = atlas.images[range_image].first_triangle;
                range_hi = range_lo + atlas.images[range_image].triangle_count;
            }
            if (range_image <= gp.image) continue;
            const float d0 = ov.barycenter_self[0] - float(b0), d1 = ov.barycenter_self[1] - float(b1);
            candidates.push_back({range_image, ov.other, d0 * d0 + d1 * d1});
        }
        std::sort(candidates.items.begin(), candidates.items.begin() + long(candidates.size()), [](const Candidate& x, const Candidate& y) {
            return x.image != y.image ? x.image < y.image : (x.distance != y.distance ? x.distance < y.distance : x.triangle < y.triangle);
        });
        uint32_t done_image = kNone;
        for (const Candidate& cand : candidates) {
            if (linked_images.size() >= kLinksPerPoint) break;
            if (cand.image == done_image) continue;
            if (std::find(linked_images.begin(), linked_images.end(), cand.image) != linked_images.end()) continue;
            uint32_t s = cand.triangle;
            if (!ch.usable[s]) continue;
            const ParamEdge* e = ch.find_edge(std::min(t, s), std::max(t, s));
            if (!e) continue;
            const Xform to_other = t < s ? edge_transform(*e) : edge_transform(*e).inverse();
            FPoint qs = to_other.apply(q);
            Xform walk;
            const TrianglePoint* tp = grid.find(s, qs);
            bool reached = tp != nullptr;
            if (!tp && walk_to(ch, s, qs, walk)) {
                reached = true;
                tp = grid.find(s, qs);
            }
            if (!reached) continue;  // the walk left the image: try the image's next partner
            done_image = cand.image;
            if (!tp) continue;       // the image has no grid point there
            linked_images.push_back(cand.image);
            const uint32_t h = tp->point;
            const double dist = (grid.points[h].position - gp.position).norm();
            if (!(dist <= max_distance)) {
                ++far;
                continue;
            }
            const uint8_t r = uint8_t((rot_g + to_other.r + walk.r - tp->rot + 8) & 3);
            out.push_back({distance_key(dist), g, h, r});  // g < h: h's image is the higher one
        }
    }
}

}  // namespace

void merge_grid_points(Context& ctx) {
    const GridPoints& grid = ctx.grid;
    VertexSets& sets = ctx.sets;
    const size_t n = grid.points.size();
    const double max_distance = ctx.options.merge_distance * ctx.param.quad_size;

    // Candidate links, in blocks of points (deterministic: concatenated in block order, then sorted).
    constexpr size_t kBlock = 4096;
    const size_t blocks = (n + kBlock - 1) / kBlock;
    std::vector<std::vector<Link>> block_links(blocks);
    std::vector<size_t> block_far(blocks, 0);
    tbb::parallel_for(size_t(0), blocks, [&](size_t b) {
        for (size_t g = b * kBlock; g < std::min(n, (b + 1) * kBlock); ++g)
            point_links(ctx, uint32_t(g), max_distance, block_links[b], block_far[b]);
    });
    std::vector<Link> links;
    for (size_t b = 0; b < blocks; ++b) {
        links.insert(links.end(), block_links[b].begin(), block_links[b].end());
        sets.rejected_distance += block_far[b];
    }
    block_links.clear();
    std::sort(links.begin(), links.end(), [](const Link& x, const Link& y) {
        if (x.distance != y.distance) return x.distance < y.distance;
        if (x.g != y.g) return x.g < y.g;
        if (x.h != y.h) return x.h < y.h;
        return x.rot < y.rot;
    });

    sets.parent.resize(n);
    std::iota(sets.parent.begin(), sets.parent.end(), 0u);
    sets.rel.assign(n, 0);
    sets.images.assign(n, {});
    apply_links(ctx, links);
}



std::pair<uint32_t, uint8_t> VertexSets::find(uint32_t x) {
    uint32_t root = x;
    uint32_t r = 0;
    while (parent[root] != root) {
        r += rel[root];
        root = parent[root];
    }
    // Compress: every node on the path points at the root with its total rotation.
    uint32_t node = x, acc = r;
    while (parent[node] != root && node != root) {
        const uint32_t next = parent[node];
        const uint32_t nrel = rel[node];
        parent[node] = root;
        rel[node] = uint8_t(acc & 3);
        acc -= nrel;
        node = next;
    }
    return {root, uint8_t(r & 3)};
}

namespace {

bool disjoint(const std::vector<uint32_t>& a, const std::vector<uint32_t>& b) {
    size_t i = 0, j = 0;
    while (i < a.size() && j < b.size()) {
        if (a[i] == b[j]) return false;
        if (a[i] < b[j])
            ++i;
        else
            ++j;
    }
    return true;
}

}  // namespace

size_t apply_links(Context& ctx, const std::vector<Link>& links) {
    const GridPoints& grid = ctx.grid;
    VertexSets& sets = ctx.sets;
    const size_t n = grid.points.size();
    auto images_of = [&](uint32_t root) -> std::vector<uint32_t>& {
        if (sets.images[root].empty()) sets.images[root].push_back(grid.points[root].image);
        return sets.images[root];
    };
    size_t applied = 0;
    for (const Link& l : links) {
        const auto [rg, Rg] = sets.find(l.g);
        const auto [rh, Rh] = sets.find(l.h);
        if (rg == rh) {
            // Same vertex already: the rotations must agree (d_root = d_g + Rg = d_g + rot + Rh).
            if (((Rg - l.rot - Rh) & 3) != 0 && !grid.points[l.g].singular && !grid.points[l.h].singular)
                ++sets.rotation_conflicts;
            continue;
        }
        if (!disjoint(images_of(rg), images_of(rh))) {
            ++sets.rejected_same_image;
            continue;
        }
        // Attach the smaller set under the larger; rel makes d_root consistent for both sides.
        uint32_t child = rh, root = rg;
        uint8_t child_rel = uint8_t((Rg - l.rot - Rh + 8) & 3);  // d_rg = d_rh + child_rel
        if (sets.images[rh].size() > sets.images[rg].size()) {
            child = rg;
            root = rh;
            child_rel = uint8_t((4 - child_rel) & 3);
        }
        sets.parent[child] = root;
        sets.rel[child] = child_rel;
        std::vector<uint32_t> merged;
        merged.reserve(sets.images[root].size() + sets.images[child].size());
        std::merge(sets.images[root].begin(), sets.images[root].end(), sets.images[child].begin(),
                   sets.images[child].end(), std::back_inserter(merged));
        sets.images[root] = std::move(merged);
        std::vector<uint32_t>().swap(sets.images[child]);
        ++sets.links;
        ++applied;
    }

    // Vertices numbered by their smallest grid point.
    sets.vertex_of_point.assign(n, kNone);
    sets.rot_to_vertex.assign(n, 0);
    std::vector<uint32_t> vertex_of_root(n, kNone);
    uint32_t vertices = 0;
    for (uint32_t g = 0; g < n; ++g) {
        const auto [root, rot] = sets.find(g);
        if (vertex_of_root[root] == kNone) vertex_of_root[root] = vertices++;
        sets.vertex_of_point[g] = vertex_of_root[root];
        sets.rot_to_vertex[g] = rot;
    }
    sets.member_offset.assign(vertices + 1, 0);
    for (uint32_t g = 0; g < n; ++g) ++sets.member_offset[sets.vertex_of_point[g] + 1];
    for (uint32_t v = 0; v < vertices; ++v) sets.member_offset[v + 1] += sets.member_offset[v];
    sets.members.resize(n);
    std::vector<uint32_t> fill(sets.member_offset.begin(), sets.member_offset.end() - 1);
    for (uint32_t g = 0; g < n; ++g) sets.members[fill[sets.vertex_of_point[g]]++] = g;
    return applied;
}

}  // namespace quad_detail
}  // namespace rangequad
