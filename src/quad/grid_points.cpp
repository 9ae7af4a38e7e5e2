// Step 2 of quad extraction: every integer point of every usable triangle's parametric triangle, found with
// exact orientation predicates. A point on an edge or a corner is created once per image: by the smaller of
// the two triangles of an edge, by the smallest triangle of a vertex fan (QEx's own cases for points on
// edges and vertices). Points whose neighbourhood touches a set-aside triangle are left to other images.
#include <algorithm>

#include <tbb/parallel_for.h>

#include "quad_internal.h"

namespace rangequad {
namespace quad_detail {

namespace {

// A triangle spanning more grid points than this is a broken parametrization, not a surface piece.
constexpr int64_t kMaxPointsPerTriangle = 4096;

int64_t floor_div(int64_t x) { return x >= 0 ? x / kFixedOne : -((-x + kFixedOne - 1) / kFixedOne); }
int64_t ceil_div(int64_t x) { return -floor_div(-x); }

struct ImagePoints {
    std::vector<GridPoint> points;
    std::vector<Incidence> incidences;
    size_t oversized = 0;
};

void image_points(const Context& ctx, uint32_t image, ImagePoints& out) {
    const Atlas& atlas = ctx.atlas;
    const Charts& ch = ctx.charts;
    const AtlasImage& img = atlas.images[image];
    for (uint32_t t = img.first_triangle; t < img.first_triangle + img.triangle_count; ++t) {
        if (!ch.usable[t]) continue;
        const auto& c = ch.corner[t];
        const int64_t u0 = ceil_div(std::min({c[0].u, c[1].u, c[2].u})), u1 = floor_div(std::max({c[0].u, c[1].u, c[2].u}));
        const int64_t v0 = ceil_div(std::min({c[0].v, c[1].v, c[2].v})), v1 = floor_div(std::max({c[0].v, c[1].v, c[2].v}));
        if (u1 < u0 || v1 < v0) continue;
        if ((u1 - u0 + 1) * (v1 - v0 + 1) > kMaxPointsPerTriangle) {
            ++out.oversized;
            continue;
        }
        for (int64_t iv = v0; iv <= v1; ++iv)
            for (int64_t iu = u0; iu <= u1; ++iu) {
                const FPoint p = integer_point(iu, iv);
                int o[3];
                bool outside = false;
                int zeros = 0;
                for (int e = 0; e < 3; ++e) {
                    o[e] = sign(orient(c[size_t(e)], c[size_t((e + 1) % 3)], p));
                    outside = outside || o[e] < 0;
                    zeros += o[e] == 0;
                }
                if (outside) continue;
                GridPoint g;
                g.image = image;
                g.triangle = t;
                g.qu = int32_t(iu);
                g.qv = int32_t(iv);
                g.incidence_begin = uint32_t(out.incidences.size());
                if (zeros == 0) {
                    g.kind = PointKind::Interior;
                    g.position = point_in_triangle(atlas, ch, t, p);
                    out.incidences.push_back({t, 0, 0});
                } else if (zeros == 1) {
                    const int e = o[0] == 0 ? 0 : (o[1] == 0 ? 1 : 2);
                    const SameEdge& ne = ch.neighbor[t][size_t(e)];
                    if (ne.triangle != kNone && (!ch.usable[ne.triangle] || ne.triangle < t)) continue;
                    g.kind = PointKind::Edge;
                    g.closed = ne.triangle != kNone;
                    g.position = point_in_triangle(atlas, ch, t, p);
                    out.incidences.push_back({t, 0, 0});
                    if (ne.triangle != kNone) out.incidences.push_back({ne.triangle, ne.to_neighbor.r, 0});
                } else {
                    // Two zero edges meet at a corner: edges k and k - 1 share corner k.
                    int k = 0;
                    while (!(o[k] == 0 && o[(k + 2) % 3] == 0)) ++k;
                    const Fan fan = fan_around(ch, t, k);
                    bool all_usable = true;
                    uint32_t owner = kNone;
                    size_t owner_index = 0;
                    for (size_t j = 0; j < fan.members.size(); ++j) {
                        all_usable = all_usable && ch.usable[fan.members[j].first];
                        if (fan.members[j].first < owner) {
                            owner = fan.members[j].first;
                            owner_index = j;
                        }
                    }
                    if (!all_usable || owner != t) continue;
                    g.kind = PointKind::Vertex;
                    g.closed = fan.closed;
                    g.singular = (ch.singular_corner[t] >> k) & 1u;
                    g.position = corner_position(atlas, t, k);
                    // Rotations relative to the owner's chart, along the fan from its start.
                    std::array<uint8_t, Fan::kMax> prefix{};
                    for (size_t j = 1; j < fan.members.size(); ++j) prefix[j] = uint8_t((prefix[j - 1] + fan.step[j - 1].r) & 3);
                    for (size_t j = 0; j < fan.members.size(); ++j)
                        out.incidences.push_back({fan.members[j].first, uint8_t((prefix[j] - prefix[owner_index] + 4) & 3),
                                                  fan.members[j].second});
                }
                g.incidence_end = uint32_t(out.incidences.size());
                out.points.push_back(g);
            }
    }
}

}  // namespace

void find_grid_points(Context& ctx) {
    const Atlas& atlas = ctx.atlas;
    const Charts& ch = ctx.charts;
    GridPoints& grid = ctx.grid;
    const size_t images = atlas.images.size();
    std::vector<ImagePoints> per_image(images);
    tbb::parallel_for(size_t(0), images, [&](size_t i) { image_points(ctx, uint32_t(i), per_image[i]); });
    size_t oversized = 0;
    for (ImagePoints& ip : per_image) {
        const uint32_t base = uint32_t(grid.incidences.size());
        for (GridPoint g : ip.points) {
            g.incidence_begin += base;
            g.incidence_end += base;
            grid.points.push_back(g);
        }
        grid.incidences.insert(grid.incidences.end(), ip.incidences.begin(), ip.incidences.end());
        oversized += ip.oversized;
        ip = {};
    }
    if (oversized > 0)
        add_problem(ctx.problems, "oversized_triangle", Vec3::Zero(),
                    std::to_string(oversized) + " triangles span more than " + std::to_string(kMaxPointsPerTriangle) +
                        " grid points; left out");

    // Per-triangle lookup: each point under every triangle touching it, in that triangle's chart.
    const size_t n = atlas.triangle_count();
    grid.triangle_offset.assign(n + 1, 0);
    for (const Incidence& inc : grid.incidences) ++grid.triangle_offset[inc.triangle + 1];
    for (size_t t = 0; t < n; ++t) grid.triangle_offset[t + 1] += grid.triangle_offset[t];
    grid.triangle_points.resize(grid.incidences.size());
    std::vector<uint32_t> fill(grid.triangle_offset.begin(), grid.triangle_offset.end() - 1);
    for (uint32_t g = 0; g < grid.points.size(); ++g) {
        const GridPoint& gp = grid.points[g];
        const FPoint q = integer_point(gp.qu, gp.qv);
        for (uint32_t k = gp.incidence_begin; k < gp.incidence_end; ++k) {
            const Incidence& inc = grid.incidences[k];
            FPoint qt = q;
            if (gp.kind == PointKind::Vertex)
                qt = ch.corner[inc.triangle][inc.corner];
            else if (k > gp.incidence_begin)  // the edge neighbour
                for (int e = 0; e < 3; ++e)
                    if (ch.neighbor[gp.triangle][size_t(e)].triangle == inc.triangle) qt = ch.neighbor[gp.triangle][size_t(e)].to_neighbor.apply(q);
            grid.triangle_points[fill[inc.triangle]++] = {g, int32_t(qt.u >> kFixedBits), int32_t(qt.v >> kFixedBits), inc.rot};
        }
    }
}

}  // namespace quad_detail
}  // namespace rangequad
