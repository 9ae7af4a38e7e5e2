// Step 1 of quad extraction: the charts made exact (QEx's consistent truncation). Coordinates go to fixed
// point, near-integers snap, every copy of a vertex is propagated from one copy through the same-image
// transitions so all agree bit for bit, singular vertices move onto the fixed point of their fan's rotation,
// and triangles near a fold-over are set aside (other images cover them).
#include <algorithm>
#include <cmath>
#include <limits>
#include <sstream>

#include <tbb/blocked_range.h>
#include <tbb/parallel_for.h>

#include "quad_internal.h"
#include "rangequad/core/error.h"

namespace rangequad {
namespace quad_detail {

namespace {

// Coordinates beyond this many quad units would overflow the grid points' 32-bit integer coordinates.
constexpr double kMaxCoordinate = double(int64_t(1) << 30);
// A parametric edge longer than this many times its 3D length (in quad units) is not a parametrization's.
constexpr double kMaxStretch = 8.0;

int64_t to_fixed(double x, double snap_tolerance) {
    const double r = std::round(x);
    if (std::abs(x - r) <= snap_tolerance) return int64_t(r) * kFixedOne;
    return int64_t(std::llround(x * double(kFixedOne)));
}

void check_input(const Atlas& atlas, const Parametrization& param) {
    const size_t n = atlas.triangle_count();
    auto fail = [](const std::string& what) { throw InputError("extract_quads: " + what); };
    if (param.active.size() != n || param.corner_uv.size() != n) {
        std::ostringstream s;
        s << "the parametrization has " << param.active.size() << " active flags and " << param.corner_uv.size()
          << " corner triples for an atlas of " << n << " triangles";
        fail(s.str());
    }
    if (!(param.quad_size > 0.0) || !std::isfinite(param.quad_size))
        fail("Parametrization::quad_size must be positive, got " + std::to_string(param.quad_size));
}

// Sorted edges and the per-triangle index into them; a normalized copy only if the input breaks the order.
void index_edges(const Parametrization& param, size_t n, Charts& ch) {
    bool normal = true;
    for (size_t k = 0; k < param.edges.size(); ++k) {
        const ParamEdge& e = param.edges[k];
        if (e.a >= n || e.b >= n || e.a == e.b)
            throw InputError("extract_quads: parametrization edge " + std::to_string(k) + " joins triangles " +
                             std::to_string(e.a) + " and " + std::to_string(e.b) + " (atlas has " + std::to_string(n) +
                             " triangles)");
        if (e.a > e.b || (k > 0 && (param.edges[k - 1].a > e.a || (param.edges[k - 1].a == e.a && param.edges[k - 1].b >= e.b))))
            normal = false;
    }
    ch.edges = param.edges.data();
    size_t count = param.edges.size();
    if (!normal) {
        ch.own_edges = param.edges;
        for (ParamEdge& e : ch.own_edges)
            if (e.a > e.b) {
                const Xform x = edge_transform(e).inverse();
                std::swap(e.a, e.b);
                e.rotation = x.r;
                e.translation = {x.tu, x.tv};
            }
        std::stable_sort(ch.own_edges.begin(), ch.own_edges.end(), [](const ParamEdge& x, const ParamEdge& y) {
            return x.a != y.a ? x.a < y.a : x.b < y.b;
        });
        ch.own_edges.erase(std::unique(ch.own_edges.begin(), ch.own_edges.end(),
                                       [](const ParamEdge& x, const ParamEdge& y) { return x.a == y.a && x.b == y.b; }),
                           ch.own_edges.end());
        ch.edges = ch.own_edges.data();
        count = ch.own_edges.size();
    }
    ch.edge_begin.assign(n + 1, uint32_t(count));
    size_t next = 0;
    for (size_t k = 0; k < count; ++k)
        while (next <= ch.edges[k].a) ch.edge_begin[next++] = uint32_t(k);
}

// The integer point fixed by q -> rotate(q, r) + t (r != 0); false if it is only a half-integer point
// (the floor is returned then).
bool rotation_fixed_point(const Xform& m, FPoint& out) {
    int64_t nu = 0, nv = 0;
    switch (m.r) {
        case 1: nu = int64_t(m.tu) - m.tv; nv = int64_t(m.tu) + m.tv; break;
        case 2: nu = m.tu; nv = m.tv; break;
        default: nu = int64_t(m.tu) + m.tv; nv = int64_t(m.tv) - m.tu; break;
    }
    auto floor_half = [](int64_t x) { return x >= 0 ? x / 2 : -((-x + 1) / 2); };
    out = integer_point(floor_half(nu), floor_half(nv));
    return (nu % 2 == 0) && (nv % 2 == 0);
}

struct ImageReport {
    std::vector<ExtractionProblem> problems;
    size_t singular_fans = 0, corner_mismatches = 0;
};

// Propagates one copy of every vertex of image `image` to all triangles of its fan.
void sanitize_image(const Atlas& atlas, const Parametrization& param, Charts& charts, uint32_t image,
                    std::vector<uint8_t>& done, std::vector<uint8_t>& bad_fan, ImageReport& report) {
    const AtlasImage& img = atlas.images[image];
    std::vector<std::pair<std::pair<uint32_t, uint8_t>, std::pair<uint8_t, bool>>> closed;  // fan, rotation, inconsistent
    for (uint32_t t = img.first_triangle; t < img.first_triangle + img.triangle_count; ++t) {
        if (!charts.active[t]) continue;
        for (int c = 0; c < 3; ++c) {
            if (done[t] & (1u << c)) continue;
            const Fan fan = fan_around(charts, t, c);
            for (const auto& [m, mc] : fan.members) done[m] |= uint8_t(1u << mc);
            const auto& [t0, c0] = fan.members.front();
            FPoint value = charts.corner[t0][c0];
            Xform around;  // composition of the steps around a closed fan
            if (fan.closed)
                for (const Xform& s : fan.step) around = around.then(s);
            bool singular = false, inconsistent = false;
            if (fan.closed && around.r != 0) {
                singular = true;
                FPoint fixed;
                const bool on_grid = rotation_fixed_point(around, fixed);
                const Vec2 moved = to_double(fixed - value);
                if (!on_grid || moved.norm() > 0.25) {
                    std::ostringstream s;
                    s << "singular vertex (fan rotation " << int(around.r) << ") at parametric (" << to_double(value).x()
                      << ", " << to_double(value).y() << ") moved by " << moved.norm() << " quad units to "
                      << (on_grid ? "its fixed point" : "the nearest integer point below its half-integer fixed point");
                    add_problem(report.problems, on_grid ? "singularity_moved" : "singularity_off_grid",
                                corner_position(atlas, t0, c0), s.str());
                }
                value = fixed;
            } else if (fan.closed && !around.identity()) {
                inconsistent = true;
                std::ostringstream s;
                s << "the transitions around this vertex compose to a translation (" << around.tu << ", " << around.tv
                  << ") instead of the identity";
                add_problem(report.problems, "inconsistent_fan", corner_position(atlas, t0, c0), s.str());
            }
            // Propagate; compare with the copies given.
            const size_t k = fan.members.size();
            for (size_t j = 0; j < k; ++j) {
                const auto& [m, mc] = fan.members[j];
                const Vec2 given = param.corner_uv[m][size_t(mc)];
                if ((to_double(value) - given).norm() > 1e-3 && !(singular && j == 0)) ++report.corner_mismatches;
                charts.corner[m][mc] = value;
                if (j + 1 < k) value = fan.step[j].apply(value);
            }
            if (singular) {
                ++report.singular_fans;
                for (const auto& [m, mc] : fan.members) charts.singular_corner[m] |= uint8_t(1u << mc);
            }
            if (fan.closed) closed.push_back({{t0, uint8_t(c0)}, {uint8_t(around.r), inconsistent}});
        }
    }
    // Valence, once every copy is final: the axis directions inside the fan's corners, counted with the
    // same exact perturbed test the tracing uses (QEx sums the angles; for consistent copies this count is
    // that sum in quarter turns). It must agree with the fan's rotation: 4 for none, 3 / 5 for a quarter
    // turn either way.
    for (const auto& [where, what] : closed) {
        const Fan fan = fan_around(charts, where.first, where.second);
        int valence = 0;
        for (const auto& [m, mc] : fan.members) valence += directions_in_corner(charts.corner[m], mc);
        const int r = what.first;
        if (valence_fits_rotation(valence, r) && !what.second) continue;
        for (const auto& member : fan.members) bad_fan[member.first] = 1;
        std::ostringstream s;
        s << "the fan holds " << valence << " directions, its rotation is " << r
          << " quarter turns; the triangles around are left to other images";
        add_problem(report.problems, "fold_set_aside", corner_position(atlas, where.first, where.second), s.str());
    }
}

struct Box2 {
    int64_t u0, v0, u1, v1;
    bool overlaps(const Box2& o) const { return u0 <= o.u1 && o.u0 <= u1 && v0 <= o.v1 && o.v0 <= v1; }
};
Box2 box_of(const std::array<FPoint, 3>& c) {
    Box2 b{c[0].u, c[0].v, c[0].u, c[0].v};
    for (int k = 1; k < 3; ++k) {
        b.u0 = std::min(b.u0, c[size_t(k)].u);
        b.v0 = std::min(b.v0, c[size_t(k)].v);
        b.u1 = std::max(b.u1, c[size_t(k)].u);
        b.v1 = std::max(b.v1, c[size_t(k)].v);
    }
    return b;
}

// A fold-over (flipped or degenerate triangle, or a fan whose angle disagrees with its rotation) makes the
// surrounding triangles cover the same parametric area more than once. Set aside the seed's vertex 1-ring
// and, a few rings further, every triangle whose parametric box meets the seed's; the grid points there
// come from the other images.
void exclude_around_folds(Charts& charts, const Atlas& atlas, uint32_t image, const std::vector<uint8_t>& seed,
                          std::vector<uint8_t>& excluded) {
    const AtlasImage& img = atlas.images[image];
    constexpr int kDepth = 4;
    std::vector<std::pair<uint32_t, std::pair<Xform, int>>> queue;
    std::vector<uint32_t> visited;
    for (uint32_t s = img.first_triangle; s < img.first_triangle + img.triangle_count; ++s) {
        if (!seed[s]) continue;
        excluded[s] = 1;
        for (int c = 0; c < 3; ++c)
            for (const auto& member : fan_around(charts, s, c).members) excluded[member.first] = 1;
        queue.clear();
        visited.assign(1, s);
        queue.push_back({s, {Xform{}, 0}});
        for (size_t head = 0; head < queue.size(); ++head) {
            const uint32_t t = queue[head].first;
            const Xform x = queue[head].second.first;
            const int depth = queue[head].second.second;
            if (depth == kDepth) continue;
            for (int e = 0; e < 3; ++e) {
                const SameEdge& ne = charts.neighbor[t][size_t(e)];
                if (ne.triangle == kNone || std::find(visited.begin(), visited.end(), ne.triangle) != visited.end()) continue;
                visited.push_back(ne.triangle);
                const Xform xn = x.then(ne.to_neighbor);
                std::array<FPoint, 3> mapped;
                for (int k = 0; k < 3; ++k) mapped[size_t(k)] = xn.apply(charts.corner[s][size_t(k)]);
                if (box_of(mapped).overlaps(box_of(charts.corner[ne.triangle]))) excluded[ne.triangle] = 1;
                queue.push_back({ne.triangle, {xn, depth + 1}});
            }
        }
    }
}

}  // namespace

Fan fan_around(const Charts& charts, uint32_t t, int c) {
    Fan fan;
    constexpr int kMaxFan = int(Fan::kMax);
    // Clockwise to the fan's end (or all the way round).
    uint32_t ct = t;
    int cc = c;
    for (int k = 0; k < kMaxFan; ++k) {
        const SameEdge& cw = charts.neighbor[ct][size_t(cc)];
        if (cw.triangle == kNone) break;
        const uint32_t nt = cw.triangle;
        const int nc = (cw.edge + 1) % 3;
        if (nt == t && nc == c) {
            fan.closed = true;
            break;
        }
        ct = nt;
        cc = nc;
    }
    if (fan.closed) {
        ct = t;
        cc = c;
    }
    // Counter-clockwise from there.
    bool returned = false;
    for (int k = 0; k < kMaxFan; ++k) {
        fan.members.push_back({ct, uint8_t(cc)});
        const SameEdge& ccw = charts.neighbor[ct][size_t((cc + 2) % 3)];
        if (ccw.triangle == kNone) {
            fan.closed = false;
            break;
        }
        fan.step.push_back(ccw.to_neighbor);
        const uint32_t nt = ccw.triangle;
        const int nc = ccw.edge;
        if (fan.closed && nt == fan.members.front().first && nc == fan.members.front().second) {
            returned = true;
            break;
        }
        ct = nt;
        cc = nc;
    }
    if (fan.closed && !returned) fan.closed = false;  // inconsistent links: treat as open
    if (!fan.closed) fan.step.resize(fan.members.size() - 1);
    return fan;
}

std::vector<std::pair<uint32_t, Xform>> ring_around(const Charts& charts, uint32_t t) {
    std::vector<std::pair<uint32_t, Xform>> ring;
    for (int c = 0; c < 3; ++c) {
        const Fan fan = fan_around(charts, t, c);
        std::vector<Xform> prefix(fan.members.size());
        size_t self = 0;
        for (size_t j = 0; j < fan.members.size(); ++j) {
            if (j > 0) prefix[j] = prefix[j - 1].then(fan.step[j - 1]);
            if (fan.members[j].first == t) self = j;
        }
        const Xform back = prefix[self].inverse();
        for (size_t j = 0; j < fan.members.size(); ++j) {
            const uint32_t m = fan.members[j].first;
            if (m == t || std::any_of(ring.begin(), ring.end(), [&](const auto& r) { return r.first == m; })) continue;
            ring.push_back({m, back.then(prefix[j])});
        }
    }
    return ring;
}

void build_charts(Context& ctx) {
    const Atlas& atlas = ctx.atlas;
    const Parametrization& param = ctx.param;
    check_input(atlas, param);
    Charts& ch = ctx.charts;
    const size_t n = atlas.triangle_count();
    ch.corner.assign(n, {});
    ch.active.assign(n, 0);
    ch.usable.assign(n, 0);
    ch.neighbor.assign(n, {});
    ch.singular_corner.assign(n, 0);
    const double snap = ctx.options.snap_tolerance;
    tbb::parallel_for(tbb::blocked_range<size_t>(0, n, 8192), [&](const tbb::blocked_range<size_t>& range) {
        for (size_t t = range.begin(); t < range.end(); ++t) {
            if (!param.active[t]) continue;
            bool finite = true;
            for (int c = 0; c < 3; ++c) {
                const Vec2& q = param.corner_uv[t][size_t(c)];
                finite = finite && std::isfinite(q.x()) && std::isfinite(q.y()) && std::abs(q.x()) < kMaxCoordinate &&
                         std::abs(q.y()) < kMaxCoordinate;
            }
            if (!finite) continue;
            ch.active[t] = 1;
            for (int c = 0; c < 3; ++c) {
                const Vec2& q = param.corner_uv[t][size_t(c)];
                ch.corner[t][size_t(c)] = {to_fixed(q.x(), snap), to_fixed(q.y(), snap)};
            }
        }
    });
    size_t nonfinite = 0;
    for (size_t t = 0; t < n; ++t) nonfinite += param.active[t] && !ch.active[t];
    if (nonfinite > 0)
        add_problem(ctx.problems, "nonfinite_uv", Vec3::Zero(),
                    std::to_string(nonfinite) + " active triangles have non-finite or huge coordinates; left out");

    // Same-image neighbours with their transitions. Grid rule (atlas.h): edge e of half 0 is edge
    // {2, 0, 1}[e] of its neighbour, edge e of half 1 is edge {1, 2, 0}[e].
    if (param.edges.size() >= size_t(std::numeric_limits<uint32_t>::max()))
        throw InputError("extract_quads: more than 2^32 parametrization edges");
    index_edges(param, n, ch);
    static const uint8_t partner_edge[2][3] = {{2, 0, 1}, {1, 2, 0}};
    tbb::parallel_for(tbb::blocked_range<size_t>(0, n, 4096), [&](const tbb::blocked_range<size_t>& range) {
        for (size_t t = range.begin(); t < range.end(); ++t) {
            if (!ch.active[t]) continue;
            const auto nb = atlas.edge_neighbors(uint32_t(t));
            const int half = int(atlas.triangle_cell[t] & 1u);
            for (int e = 0; e < 3; ++e) {
                if (nb[size_t(e)] < 0 || !ch.active[size_t(nb[size_t(e)])]) continue;
                const uint32_t o = uint32_t(nb[size_t(e)]);
                const ParamEdge* pe = ch.find_edge(std::min(uint32_t(t), o), std::max(uint32_t(t), o));
                if (!pe) continue;
                const Xform x = edge_transform(*pe);
                ch.neighbor[t][size_t(e)] = {o, partner_edge[half][e], t < o ? x : x.inverse()};
            }
        }
    });

    // Sanitation, per image.
    const size_t images = atlas.images.size();
    std::vector<uint8_t> done(n, 0), seed(n, 0), excluded(n, 0);
    std::vector<ImageReport> reports(images);
    tbb::parallel_for(size_t(0), images, [&](size_t i) {
        sanitize_image(atlas, param, ch, uint32_t(i), done, seed, reports[i]);
    });
    // Seeds of the set-aside regions: flipped and degenerate triangles, and triangles stretched far beyond
    // any distortion a parametrization keeps (a parametric edge over max(1, 8x) its 3D length in quad
    // units): those are garbage, whose integer points would be false vertices.
    const double inv_quad = 1.0 / param.quad_size;
    for (size_t t = 0; t < n; ++t) {
        if (!ch.active[t]) continue;
        const auto& c = ch.corner[t];
        const int s = sign(orient(c[0], c[1], c[2]));
        if (s < 0) ++ch.flipped;
        if (s == 0) ++ch.degenerate;
        if (s <= 0) seed[t] = 1;
        for (int e = 0; e < 3 && !seed[t]; ++e) {
            const double uv_length = (to_double(c[size_t((e + 1) % 3)]) - to_double(c[size_t(e)])).norm();
            const double length = (corner_position(atlas, uint32_t(t), (e + 1) % 3) - corner_position(atlas, uint32_t(t), e)).norm() * inv_quad;
            if (uv_length > std::max(1.0, kMaxStretch * length)) {
                seed[t] = 1;
                ++ch.stretched;
            }
        }
    }
    tbb::parallel_for(size_t(0), images, [&](size_t i) { exclude_around_folds(ch, atlas, uint32_t(i), seed, excluded); });
    // The regions set aside, untangled in place where that works (a fold is in every image that sees it).
    std::vector<UntangleCounts> untangled(images);
    tbb::parallel_for(size_t(0), images, [&](size_t i) { untangle_folds(ch, atlas, uint32_t(i), excluded, untangled[i]); });
    for (const UntangleCounts& u : untangled) {
        ch.untangled_regions += u.untangled;
        ch.untangled_triangles += u.triangles;
        ch.tangled_regions += u.regions - u.untangled;
        ch.untangle.inconsistent += u.inconsistent;
        ch.untangle.failed_orientation += u.failed_orientation;
        ch.untangle.failed_valence += u.failed_valence;
    }
    for (size_t t = 0; t < n; ++t) {
        ch.usable[t] = ch.active[t] && !excluded[t];
        ch.excluded += ch.active[t] && excluded[t];
    }
    for (ImageReport& r : reports) {
        ch.singular_fans += r.singular_fans;
        ch.corner_mismatches += r.corner_mismatches;
        for (auto& p : r.problems) ctx.problems.push_back(std::move(p));
    }
}

}  // namespace quad_detail
}  // namespace rangequad
