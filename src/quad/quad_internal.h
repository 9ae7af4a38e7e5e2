#pragma once
// Internal pieces of quad extraction shared by its steps (charts, grid points, merging, tracing, faces).
// Not part of the public API; the design is described in include/rangequad/quad/quad_extraction.h.
//
// Exact arithmetic. Parametric coordinates are held in fixed point, integers in units of 2^-kFixedBits quad
// units. Transitions (quarter-turn rotations plus integer translations) are then exact, so every copy of a
// vertex agrees bit for bit once propagated, integer points map to integer points, and the orientation
// predicates below are exact in 128-bit integers (coordinate differences stay far below 2^60).
#include <algorithm>
#include <array>
#include <cstring>
#include <cstdint>
#include <limits>
#include <string>
#include <vector>

#include "rangequad/atlas/atlas.h"
#include "rangequad/param/parametrization.h"
#include "rangequad/quad/quad_extraction.h"

namespace rangequad {
namespace quad_detail {

constexpr int kFixedBits = 20;
constexpr int64_t kFixedOne = int64_t(1) << kFixedBits;
constexpr uint32_t kNone = std::numeric_limits<uint32_t>::max();
using i128 = __int128;

struct FPoint {
    int64_t u = 0, v = 0;
    bool operator==(const FPoint& o) const { return u == o.u && v == o.v; }
    bool operator!=(const FPoint& o) const { return !(*this == o); }
};

inline FPoint operator-(const FPoint& a, const FPoint& b) { return {a.u - b.u, a.v - b.v}; }
inline FPoint operator+(const FPoint& a, const FPoint& b) { return {a.u + b.u, a.v + b.v}; }
inline FPoint integer_point(int64_t u, int64_t v) { return {u * kFixedOne, v * kFixedOne}; }
inline bool is_integer(int64_t x) { return (x & (kFixedOne - 1)) == 0; }
inline bool is_integer(const FPoint& p) { return is_integer(p.u) && is_integer(p.v); }
inline Vec2 to_double(const FPoint& p) { return Vec2(double(p.u), double(p.v)) / double(kFixedOne); }

inline FPoint rotate(const FPoint& q, int r) {
    switch (r & 3) {
        case 0: return q;
        case 1: return {-q.v, q.u};
        case 2: return {-q.u, -q.v};
        default: return {q.v, -q.u};
    }
}

// Unit axis direction d (0: +u, 1: +v, 2: -u, 3: -v), counter-clockwise order.
inline FPoint axis(int d) { return rotate(FPoint{1, 0}, d); }
// One quad unit along direction d, in fixed point.
inline FPoint unit_step(int d) { return rotate(FPoint{kFixedOne, 0}, d); }

// q' = rotate(q, r) + t, with t an integer translation (stored in quad units).
struct Xform {
    int32_t tu = 0, tv = 0;
    uint8_t r = 0;
    FPoint apply(const FPoint& q) const { return rotate(q, r) + integer_point(tu, tv); }
    // Apply `this`, then `next`.
    Xform then(const Xform& next) const {
        const FPoint t = rotate(FPoint{tu, tv}, next.r);
        return {int32_t(t.u + next.tu), int32_t(t.v + next.tv), uint8_t((r + next.r) & 3)};
    }
    Xform inverse() const {
        const FPoint t = rotate(FPoint{-int64_t(tu), -int64_t(tv)}, 4 - r);
        return {int32_t(t.u), int32_t(t.v), uint8_t((4 - r) & 3)};
    }
    bool identity() const { return r == 0 && tu == 0 && tv == 0; }
};

inline int sign(i128 x) { return (x > 0) - (x < 0); }
inline i128 cross(const FPoint& a, const FPoint& b) { return i128(a.u) * b.v - i128(a.v) * b.u; }
inline i128 orient(const FPoint& a, const FPoint& b, const FPoint& c) { return cross(b - a, c - a); }

// Sign of orient(a, b, x + eps * axis(d + 1) + sigma * eps^2 * axis(d)) for an infinitesimal eps: the point x
// moved a little to the left of direction d, then a little along (sigma = +1) or against (sigma = -1) it.
// This symbolic perturbation puts the iso-line through x in direction d on no vertex, so every crossing is
// decided exactly and consistently (Simulation of Simplicity). 0 only if a == b.
inline int orient_perturbed(const FPoint& a, const FPoint& b, const FPoint& x, int d, int sigma) {
    const int s0 = sign(orient(a, b, x));
    if (s0 != 0) return s0;
    const FPoint ab = b - a;
    const int s1 = sign(cross(ab, axis(d + 1)));
    if (s1 != 0) return s1;
    return sigma * sign(cross(ab, axis(d)));
}

// Coordinate of q along direction d, and across it (the coordinate along d + 1).
inline int64_t along(const FPoint& q, int d) {
    const FPoint e = axis(d);
    return q.u * e.u + q.v * e.v;
}
inline int64_t across(const FPoint& q, int d) { return along(q, d + 1); }

// How many axis directions leave corner k into the triangle (0 for a flipped one), by the exact perturbed
// test the tracing uses.
inline int directions_in_corner(const std::array<FPoint, 3>& c, int k) {
    const FPoint p = c[size_t(k)];
    int n = 0;
    for (int d = 0; d < 4; ++d) {
        bool inside = true;
        for (int e = 0; e < 3 && inside; ++e) inside = orient_perturbed(c[size_t(e)], c[size_t((e + 1) % 3)], p, d, +1) > 0;
        n += inside;
    }
    return n;
}
// Whether a closed fan's valence (directions summed over its corners) fits the rotation its transitions
// compose to: 4 for none, 3 / 5 for a quarter turn either way.
inline bool valence_fits_rotation(int valence, int r) {
    return r == 0 ? valence == 4 : r == 1 ? valence == 3 : r == 3 ? valence == 5 : (valence == 2 || valence == 6);
}

// One same-image neighbour of a triangle through a parametrization edge.
struct SameEdge {
    uint32_t triangle = kNone;  // kNone: no neighbour with a transition (image boundary, cut without edge)
    uint8_t edge = 0;           // the shared edge's index in the neighbour
    Xform to_neighbor;          // this triangle's chart -> the neighbour's
};

// A triangle of another image linked by a cross-image parametrization edge.
struct CrossLink {
    uint32_t triangle = 0;
    Xform to_other;
};

// Fold regions re-embedded by untangle_folds, and why the others were not.
struct UntangleCounts {
    size_t regions = 0, untangled = 0, triangles = 0;
    size_t inconsistent = 0, failed_orientation = 0, failed_valence = 0;  // why not (per attempt for the last two)
};

// The sanitized charts of every triangle (step 1).
struct Charts {
    std::vector<std::array<FPoint, 3>> corner;      // per atlas triangle; meaningful where active
    std::vector<uint8_t> active;                    // parametrized with finite coordinates
    std::vector<uint8_t> usable;                    // active, positively oriented, not near a fold
    std::vector<std::array<SameEdge, 3>> neighbor;  // across edge e (corner e -> corner e + 1)
    // The parametrization's edges sorted by (a, b) with a < b (the input's own array when it is so, as the
    // contract says, else a normalized copy), and where each triangle's edges as `a` begin. Cross-image
    // links are looked up here from the atlas's overlap lists rather than copied into a second graph.
    const ParamEdge* edges = nullptr;
    std::vector<ParamEdge> own_edges;
    std::vector<uint32_t> edge_begin;
    const ParamEdge* find_edge(uint32_t a, uint32_t b) const {  // a < b
        const ParamEdge* lo = edges + edge_begin[a];
        const ParamEdge* hi = edges + edge_begin[a + 1];
        const ParamEdge* it = std::lower_bound(lo, hi, b, [](const ParamEdge& e, uint32_t x) { return e.b < x; });
        return it != hi && it->b == b ? it : nullptr;
    }
    // Per (triangle, corner): bit 3c set when the corner is a singular vertex (closed fan with a non-zero
    // rotation), so grid points there get a slot per traced direction rather than four.
    std::vector<uint8_t> singular_corner;
    size_t flipped = 0, degenerate = 0, stretched = 0, excluded = 0, singular_fans = 0;
    size_t untangled_regions = 0, untangled_triangles = 0, tangled_regions = 0;
    UntangleCounts untangle;
    size_t corner_mismatches = 0;    // copies of a vertex further apart than 1e-3 before sanitation
};

// A triangle around a grid point and the rotation from the point's reference chart to that triangle's.
struct Incidence {
    uint32_t triangle = 0;
    uint8_t rot = 0;
    uint8_t corner = 0;  // the point's corner in that triangle (vertex points only)
};

enum class PointKind : uint8_t { Interior, Edge, Vertex };

// An integer point of the parametrization in one range image (step 2).
struct GridPoint {
    uint32_t image = 0;
    uint32_t triangle = 0;   // owner: the reference chart
    int32_t qu = 0, qv = 0;  // integer coordinates in the owner's chart
    PointKind kind = PointKind::Interior;
    bool singular = false;
    bool closed = true;      // its whole neighbourhood is in the image (interior, inner edge, closed fan)
    Vec3 position = Vec3::Zero();
    uint32_t incidence_begin = 0, incidence_end = 0;  // into GridPoints::incidences; CCW around a vertex
};

// A grid point as seen from one triangle touching it (the per-triangle lookup).
struct TrianglePoint {
    uint32_t point = 0;
    int32_t qu = 0, qv = 0;  // coordinates in this triangle's chart
    uint8_t rot = 0;         // point's reference chart -> this triangle's chart
};

struct GridPoints {
    std::vector<GridPoint> points;
    std::vector<Incidence> incidences;
    std::vector<uint32_t> triangle_offset;  // CSR over atlas triangles
    std::vector<TrianglePoint> triangle_points;

    const TrianglePoint* find(uint32_t triangle, const FPoint& q) const {
        if (!is_integer(q)) return nullptr;
        const int64_t qu = q.u >> kFixedBits, qv = q.v >> kFixedBits;
        for (uint32_t k = triangle_offset[triangle]; k < triangle_offset[triangle + 1]; ++k)
            if (triangle_points[k].qu == qu && triangle_points[k].qv == qv) return &triangle_points[k];
        return nullptr;
    }
};

// Grid points of all images identified as one surface vertex (step 4).
struct VertexSets {
    // Union-find over grid points, with the quarter-turn rotation between charts: direction d in x's chart
    // is d + rel[x] in parent[x]'s. images: per root, the images of its points (sorted; empty for a single
    // point), so no vertex gets two points of one image.
    std::vector<uint32_t> parent;
    std::vector<uint8_t> rel;
    std::vector<std::vector<uint32_t>> images;
    std::pair<uint32_t, uint8_t> find(uint32_t x);  // root, rotation from x's chart to the root's

    // The vertices: numbered by their smallest grid point.
    std::vector<uint32_t> vertex_of_point;   // grid point -> vertex
    std::vector<uint8_t> rot_to_vertex;      // direction d in the point's chart is d + rot in the vertex's
    std::vector<uint32_t> member_offset;     // CSR: vertex -> its grid points, ascending
    std::vector<uint32_t> members;
    size_t links = 0, rejected_same_image = 0, rejected_distance = 0, rotation_conflicts = 0;
    size_t vertex_count() const { return member_offset.size() - 1; }
};

// Two grid points found to be one vertex.
struct Link {
    uint32_t distance = 0;  // the bits of the (positive) float distance: they sort as the distance does
    uint32_t g = 0, h = 0;  // g < h
    uint8_t rot = 0;        // direction d in g's chart is d + rot in h's
};
inline uint32_t distance_key(double d) {
    const float f = float(d);
    uint32_t bits;
    std::memcpy(&bits, &f, sizeof bits);
    return bits;
}

// For diagnosis (tools, tests): per boundary edge of the extracted mesh, why the face on its open side is
// missing. Filled by assemble_mesh only when Context::diagnostics is set.
struct AssemblyDiagnostics {
    struct BoundaryEdge {
        uint32_t a = 0, b = 0;  // output vertices; the face a -> b belongs to is there, the one of b -> a is not
        std::string cause;
    };
    std::vector<BoundaryEdge> boundary;
};

struct Context {
    const Atlas& atlas;
    const Parametrization& param;
    const QuadExtractionOptions& options;
    Charts charts;
    GridPoints grid;
    VertexSets sets;
    std::vector<ExtractionProblem> problems;
    AssemblyDiagnostics* diagnostics = nullptr;
};

inline Xform edge_transform(const ParamEdge& e) { return {e.translation[0], e.translation[1], uint8_t(e.rotation & 3)}; }

// Calls f(CrossLink) for every active triangle of another image overlapping t with a parametrization edge,
// in the atlas's order (partners ascending), the transition from t's chart to the partner's.
template <class F>
void for_each_cross(const Atlas& atlas, const Charts& ch, uint32_t t, F&& f) {
    for (uint32_t k = atlas.overlap_offset[t]; k < atlas.overlap_offset[t + 1]; ++k) {
        const uint32_t o = atlas.overlaps[k].other;
        if (!ch.active[o]) continue;
        const ParamEdge* e = ch.find_edge(std::min(t, o), std::max(t, o));
        if (!e) continue;
        const Xform x = edge_transform(*e);
        if (!f(CrossLink{o, t < o ? x : x.inverse()})) return;
    }
}

// A vector of at most N elements without heap storage (fans are walked millions of times).
template <class T, size_t N>
struct SmallVector {
    std::array<T, N> items{};
    size_t count = 0;
    void push_back(const T& x) { items[count++] = x; }
    void resize(size_t n) { count = n; }
    size_t size() const { return count; }
    bool full() const { return count == N; }
    const T& operator[](size_t i) const { return items[i]; }
    const T& front() const { return items[0]; }
    const T* begin() const { return items.data(); }
    const T* end() const { return items.data() + count; }
};

// The fan of triangles around corner c of triangle t, through same-image parametrization edges, in
// counter-clockwise order (seen from outside). A closed fan starts at t; an open one at its clockwise end.
struct Fan {
    static constexpr size_t kMax = 16;  // a grid vertex has at most 6 triangles
    SmallVector<std::pair<uint32_t, uint8_t>, kMax> members;  // (triangle, corner)
    SmallVector<Xform, kMax> step;  // step[j]: chart of members[j] -> chart of members[j + 1] (wrapping if closed)
    bool closed = false;
};
Fan fan_around(const Charts& charts, uint32_t t, int c);
// The other triangles of t's vertex 1-ring (through its corners' fans), each with the transition from t's
// chart to its own (counter-clockwise around the shared corner).
std::vector<std::pair<uint32_t, Xform>> ring_around(const Charts& charts, uint32_t t);

// Step functions, in pipeline order.
void build_charts(Context& ctx);
// Part of step 1: each connected region of set-aside triangles of one image (`excluded`) re-embedded with
// its boundary fixed (see fold_untangle.cpp); a region whose triangles all come out positive, with every
// closed fan's valence fitting its rotation, is cleared from `excluded`. Touches only the image's triangles.
void untangle_folds(Charts& charts, const Atlas& atlas, uint32_t image, std::vector<uint8_t>& excluded, UntangleCounts& counts);
void find_grid_points(Context& ctx);
void merge_grid_points(Context& ctx);
// Applies links in order (refusing those that would put two points of one image in one vertex) and numbers
// the vertices again; returns how many joined two vertices.
size_t apply_links(Context& ctx, const std::vector<Link>& links);

// A traced iso-line's end: the grid point reached, the triangle it was reached in and the arrival direction
// in that triangle's chart.
struct TraceEnd {
    uint32_t point = kNone;
    uint32_t triangle = kNone;
    uint8_t dir = 0;
    int handoffs = 0;
    std::string failure;  // why, when point == kNone
};
// Traces the iso-line from grid point `from` in direction `dir` of its reference chart to the next grid
// point (through same-image transitions and, where the image ends, overlapping images).
TraceEnd trace_from_point(const Context& ctx, uint32_t from, int dir);
// Traces from a singular grid point's slot: start triangle and direction in that triangle's chart.
TraceEnd trace_from_slot(const Context& ctx, uint32_t from, uint32_t start_triangle, int dir);

// The outgoing directions of a singular grid point (3 or 5 for a quarter-turn cone) in counter-clockwise
// order: start triangle of its fan and direction in that triangle's chart. (A regular point's four
// directions are those of its reference chart.)
struct Slot {
    uint32_t triangle = kNone;
    uint8_t dir = 0;
};
std::vector<Slot> singular_slots(const Context& ctx, uint32_t point);

void assemble_mesh(Context& ctx, const SceneSource* surface, QuadExtraction& out);

// Small helpers.
inline Vec3 corner_position(const Atlas& atlas, uint32_t t, int c) {
    return atlas.triangle_corners[t][size_t(c)].cast<double>();
}
inline Vec3 point_in_triangle(const Atlas& atlas, const Charts& charts, uint32_t t, const FPoint& q) {
    const auto& c = charts.corner[t];
    const double area = double(orient(c[0], c[1], c[2]));
    const double w0 = double(orient(c[1], c[2], q)) / area, w1 = double(orient(c[2], c[0], q)) / area;
    const double w2 = 1.0 - w0 - w1;
    return w0 * corner_position(atlas, t, 0) + w1 * corner_position(atlas, t, 1) + w2 * corner_position(atlas, t, 2);
}
inline void add_problem(std::vector<ExtractionProblem>& problems, const std::string& kind, const Vec3& where,
                        const std::string& detail) {
    problems.push_back({kind, where, detail});
}

}  // namespace quad_detail
}  // namespace rangequad
