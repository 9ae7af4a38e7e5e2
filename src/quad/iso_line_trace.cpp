// Steps 3 and 5 of quad extraction: tracing an iso-line from a grid point to the next one along it, within a
// range image (across its same-image edges and their transitions, so cuts inside an image are crossed) and,
// where the image ends or a fold was set aside, on in an overlapping image (through the cross-image
// transition: the line u = U of one image continues as the line u' = U' of the other, both integers).
//
// The line through grid point P in direction d is shifted infinitesimally to the left of d (see
// orient_perturbed), so it passes through no vertex: in a positively oriented triangle it enters through the
// one edge whose corners go from left to right of it and leaves through the one going from right to left,
// decided exactly. The trace stops in the triangle holding the point just before the target E = P + axis(d).
#include <algorithm>

#include "quad_internal.h"

namespace rangequad {
namespace quad_detail {

namespace {

constexpr int kMaxSteps = 4096;
constexpr int kMaxHandoffs = 8;
constexpr int kMaxWalk = 48;
// A hand-off this close to the target (in quad units) looks for the target itself in the other image.
constexpr int64_t kNearTarget = kFixedOne >> 12;

bool contains_perturbed(const std::array<FPoint, 3>& c, const FPoint& x, int d, int sigma) {
    for (int e = 0; e < 3; ++e)
        if (orient_perturbed(c[size_t(e)], c[size_t((e + 1) % 3)], x, d, sigma) <= 0) return false;
    return true;
}

// Straight walk from `start` to the triangle containing q (perturbed along direction d by sigma when
// perturbed, closed otherwise), through usable same-image triangles.
struct Located {
    uint32_t triangle = kNone;
    Xform from_start;
};

Located locate(const Charts& ch, uint32_t start, FPoint q, int d, int sigma, bool perturbed) {
    uint32_t t = start;
    Xform x;
    int entry = -1;
    for (int step = 0; step < kMaxWalk; ++step) {
        const auto& c = ch.corner[t];
        int out_edge = -1;
        for (int k = 0; k < 3; ++k) {
            const int e = (entry + 1 + k + 3) % 3;  // start after the edge we came in through
            const int s = perturbed ? orient_perturbed(c[size_t(e)], c[size_t((e + 1) % 3)], q, d, sigma)
                                    : sign(orient(c[size_t(e)], c[size_t((e + 1) % 3)], q));
            if (perturbed ? s <= 0 : s < 0) {
                out_edge = e;
                break;
            }
        }
        if (out_edge < 0) return {t, x};
        const SameEdge& ne = ch.neighbor[t][size_t(out_edge)];
        if (ne.triangle == kNone || !ch.usable[ne.triangle]) return {};
        q = ne.to_neighbor.apply(q);
        d = (d + ne.to_neighbor.r) & 3;
        x = x.then(ne.to_neighbor);
        t = ne.triangle;
        entry = ne.edge;
    }
    return {};
}

struct Tracer {
    const Context& ctx;
    const Charts& ch;
    TraceEnd end;
    int steps = 0;
    // Why the last hand-off found nothing (for the failure's detail).
    size_t partners_set_aside = 0, partners_tried = 0, walks_left = 0, points_missing = 0;
    const char* ended = "";

    explicit Tracer(const Context& c) : ctx(c), ch(c.charts) {}

    // Continue the trace in image `image`, triangle t (which holds the line), target e_pt, direction d.
    TraceEnd run(uint32_t t, FPoint e_pt, int d) {
        for (; steps < kMaxSteps; ++steps) {
            const auto& c = ch.corner[t];
            if (contains_perturbed(c, e_pt, d, -1)) {
                if (const TrianglePoint* tp = ctx.grid.find(t, e_pt)) return finish(tp->point, t, d);
                ended = "the target, which has no grid point there";
                return handoff(t, e_pt, e_pt, d, true);
            }
            const int64_t w0 = across(e_pt, d);
            int exit = -1;
            for (int e = 0; e < 3; ++e) {
                const bool left_a = across(c[size_t(e)], d) > w0, left_b = across(c[size_t((e + 1) % 3)], d) > w0;
                if (!left_a && left_b) {
                    exit = e;
                    break;
                }
            }
            if (exit < 0) return fail("the line misses its triangle");
            const SameEdge& ne = ch.neighbor[t][size_t(exit)];
            if (ne.triangle != kNone && ch.usable[ne.triangle]) {
                e_pt = ne.to_neighbor.apply(e_pt);
                d = (d + ne.to_neighbor.r) & 3;
                t = ne.triangle;
                continue;
            }
            // The image ends here: where does the line cross the edge?
            ended = ne.triangle != kNone ? "set-aside triangles" : "its boundary";
            const FPoint a = c[size_t(exit)], b = c[size_t((exit + 1) % 3)];
            const i128 wa = across(a, d), wb = across(b, d), sa = along(a, d), sb = along(b, d);
            const i128 num = (i128(w0) - wa) * (sb - sa), den = wb - wa;  // den > 0
            i128 q = num / den, r = num % den;
            if (2 * (r < 0 ? -r : r) >= den) q += (num < 0 ? -1 : 1);
            const int64_t s_cross = int64_t(sa + q);
            const int64_t s_target = along(e_pt, d);
            if (s_target - s_cross < kNearTarget) return handoff(t, e_pt, e_pt, d, true);
            const FPoint ad = axis(d), ac = axis(d + 1);
            const FPoint x{s_cross * ad.u + w0 * ac.u, s_cross * ad.v + w0 * ac.v};
            return handoff(t, x, e_pt, d, false);
        }
        return fail("too many steps");
    }

    // Leave triangle t's image at point x (the target itself when at_target), and go on in another image.
    // The partners of t come first; where none of them holds the point (t's image ends where theirs does
    // too, or the other image's parametrization is displaced there), the partners of t's vertex 1-ring.
    TraceEnd handoff(uint32_t t, const FPoint& x, const FPoint& e_pt, int d, bool at_target) {
        if (++end.handoffs > kMaxHandoffs) return fail("too many hand-offs between images");
        partners_set_aside = partners_tried = walks_left = points_missing = 0;
        const uint32_t image = ctx.atlas.triangle_image[t];
        std::vector<std::pair<uint32_t, Xform>> sources{{t, Xform{}}};
        std::vector<uint32_t> tried;
        TraceEnd result;
        bool done = false;
        for (size_t k = 0; k < sources.size() && !done; ++k) {
            const auto [c, to_c] = sources[k];
            const FPoint xc = to_c.apply(x), ec = to_c.apply(e_pt);
            const int dc = (d + to_c.r) & 3;
            for_each_cross(ctx.atlas, ch, c, [&](const CrossLink& link) {
                if (ctx.atlas.triangle_image[link.triangle] == image) return true;
                if (std::find(tried.begin(), tried.end(), link.triangle) != tried.end()) return true;
                tried.push_back(link.triangle);
                if (!ch.usable[link.triangle]) {
                    ++partners_set_aside;
                    return true;
                }
                ++partners_tried;
                const FPoint xb = link.to_other.apply(xc), eb = link.to_other.apply(ec);
                const int db = (dc + link.to_other.r) & 3;
                const Located loc = locate(ch, link.triangle, xb, db, at_target ? -1 : +1, true);
                if (loc.triangle == kNone) {
                    ++walks_left;
                    return true;
                }
                const FPoint e2 = loc.from_start.apply(eb);
                const int d2 = (db + loc.from_start.r) & 3;
                if (at_target) {
                    const TrianglePoint* tp = ctx.grid.find(loc.triangle, e2);
                    if (!tp) {
                        ++points_missing;
                        return true;
                    }
                    result = finish(tp->point, loc.triangle, d2);
                } else {
                    result = run(loc.triangle, e2, d2);
                }
                done = true;
                return false;
            });
            if (k == 0 && !done) {
                const auto ring = ring_around(ch, t);
                sources.insert(sources.end(), ring.begin(), ring.end());
            }
        }
        if (done) return result;
        end.point = kNone;
        end.failure = std::string(at_target ? "no image has the grid point the line reaches" : "no image continues the line") +
                      " (its image ends at " + ended + "; partners: " +
                      std::to_string(partners_tried) + " usable, " + std::to_string(partners_set_aside) + " set aside, " +
                      std::to_string(walks_left) + " walks left their image, " + std::to_string(points_missing) +
                      " without the grid point)";
        return end;
    }

    TraceEnd finish(uint32_t point, uint32_t t, int d) {
        end.point = point;
        end.triangle = t;
        end.dir = uint8_t(d & 3);
        return end;
    }
    TraceEnd fail(const char* why) {
        end.point = kNone;
        end.failure = why;
        return end;
    }
};

// Grid point g's coordinates in the chart of triangle t touching it, and the rotation from g's chart to t's.
FPoint coords_in(const Context& ctx, uint32_t g, uint32_t t, uint8_t* rot) {
    const GridPoints& grid = ctx.grid;
    for (uint32_t k = grid.triangle_offset[t]; k < grid.triangle_offset[t + 1]; ++k)
        if (grid.triangle_points[k].point == g) {
            if (rot) *rot = grid.triangle_points[k].rot;
            return integer_point(grid.triangle_points[k].qu, grid.triangle_points[k].qv);
        }
    return {};
}

}  // namespace

TraceEnd trace_from_slot(const Context& ctx, uint32_t from, uint32_t start_triangle, int dir) {
    const FPoint p = coords_in(ctx, from, start_triangle, nullptr);
    Tracer tracer(ctx);
    return tracer.run(start_triangle, p + unit_step(dir), dir);
}

TraceEnd trace_from_point(const Context& ctx, uint32_t from, int dir) {
    const GridPoint& g = ctx.grid.points[from];
    const Charts& ch = ctx.charts;
    for (uint32_t k = g.incidence_begin; k < g.incidence_end; ++k) {
        const Incidence& inc = ctx.grid.incidences[k];
        uint8_t rot = 0;
        const FPoint p = coords_in(ctx, from, inc.triangle, &rot);
        const int d = (dir + rot) & 3;
        if (contains_perturbed(ch.corner[inc.triangle], p, d, +1)) {
            Tracer tracer(ctx);
            return tracer.run(inc.triangle, p + unit_step(d), d);
        }
    }
    // The direction leaves the image at the point itself: start in an overlapping image.
    for (uint32_t k = g.incidence_begin; k < g.incidence_end; ++k) {
        const Incidence& inc = ctx.grid.incidences[k];
        uint8_t rot = 0;
        const FPoint p = coords_in(ctx, from, inc.triangle, &rot);
        const int d = (dir + rot) & 3;
        Tracer tracer(ctx);
        tracer.ended = "the start point";
        TraceEnd end = tracer.handoff(inc.triangle, p, p + unit_step(d), d, false);
        if (end.point != kNone) return end;
    }
    TraceEnd none;
    none.failure = "the point is on its image's boundary and no image continues the line";
    return none;
}

std::vector<Slot> singular_slots(const Context& ctx, uint32_t point) {
    const GridPoint& g = ctx.grid.points[point];
    const Charts& ch = ctx.charts;
    std::vector<Slot> slots;
    // A singular vertex: its fan counter-clockwise, in each triangle the directions inside its corner.
    for (uint32_t k = g.incidence_begin; k < g.incidence_end; ++k) {
        const Incidence& inc = ctx.grid.incidences[k];
        const FPoint p = coords_in(ctx, point, inc.triangle, nullptr);
        int found[4], count = 0;
        for (int d = 0; d < 4; ++d)
            if (contains_perturbed(ch.corner[inc.triangle], p, d, +1)) found[count++] = d;
        if (count == 2 && cross(axis(found[0]), axis(found[1])) < 0) std::swap(found[0], found[1]);
        // More than two directions in one corner cannot happen in a positive triangle (angle < pi).
        for (int j = 0; j < count; ++j) slots.push_back({inc.triangle, uint8_t(found[j])});
    }
    return slots;
}

}  // namespace quad_detail
}  // namespace rangequad
