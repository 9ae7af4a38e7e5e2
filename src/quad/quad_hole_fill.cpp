// Step 3 of repair_quad_mesh: an even boundary loop filled with quads by recursive loop subdivision (Tam and
// Armstrong 1991): the loop, laid out in 2D, is cut along the chord that best squares its ends, the chord
// subdivided so both sides stay even, until 4-loops (a quad) and 6-loops (two quads or three about a centre)
// are left. Then the new vertices are relaxed in 3D and put onto the surface, and the fill is checked.
#include <algorithm>
#include <cmath>
#include <limits>
#include <unordered_set>

#include <Eigen/Eigenvalues>

#include "quad_repair_internal.h"

namespace rangequad {
namespace quad_repair_detail {

namespace {

using Vec2 = Eigen::Vector2d;

constexpr double kDeg = M_PI / 180.0;

double cross2(const Vec2& a, const Vec2& b) { return a.x() * b.y() - a.y() * b.x(); }

// Counter-clockwise angle from direction a to direction b, in [0, 2 pi).
double turn(const Vec2& a, const Vec2& b) {
    double t = std::atan2(cross2(a, b), a.dot(b));
    if (t < 0) t += 2 * M_PI;
    return t;
}

// Whether the closed segments pq and rs meet.
bool segments_meet(const Vec2& p, const Vec2& q, const Vec2& r, const Vec2& s) {
    auto orient = [](const Vec2& a, const Vec2& b, const Vec2& c) { return cross2(b - a, c - a); };
    auto on = [](const Vec2& a, const Vec2& b, const Vec2& c) {  // c on segment ab, given collinear
        return std::min(a.x(), b.x()) <= c.x() && c.x() <= std::max(a.x(), b.x()) && std::min(a.y(), b.y()) <= c.y() &&
               c.y() <= std::max(a.y(), b.y());
    };
    const double d1 = orient(r, s, p), d2 = orient(r, s, q), d3 = orient(p, q, r), d4 = orient(p, q, s);
    if (((d1 > 0 && d2 < 0) || (d1 < 0 && d2 > 0)) && ((d3 > 0 && d4 < 0) || (d3 < 0 && d4 > 0))) return true;
    return (d1 == 0 && on(r, s, p)) || (d2 == 0 && on(r, s, q)) || (d3 == 0 && on(p, q, r)) || (d4 == 0 && on(p, q, s));
}

bool is_simple_ccw(const std::vector<Vec2>& xy) {
    const size_t n = xy.size();
    double area = 0;
    for (size_t i = 0; i < n; ++i) area += cross2(xy[i], xy[(i + 1) % n]);
    if (!(area > 0)) return false;
    for (size_t i = 0; i < n; ++i)
        for (size_t j = i + 2; j < n; ++j) {
            if (i == 0 && j == n - 1) continue;  // neighbours across the start
            if (segments_meet(xy[i], xy[(i + 1) % n], xy[j], xy[(j + 1) % n])) return false;
        }
    return true;
}

// The ring laid out in its best-fit plane (seen along `normal`), or on a circle by arc length when that is
// not a simple counter-clockwise polygon.
std::vector<Vec2> layout(const std::vector<Vec3>& ring, const Vec3& normal, bool on_circle, bool& planar) {
    planar = false;
    const size_t n = ring.size();
    std::vector<Vec2> xy(n);
    if (!on_circle) {
        Vec3 centre = Vec3::Zero();
        for (const Vec3& p : ring) centre += p;
        centre /= double(n);
        Eigen::Matrix3d cov = Eigen::Matrix3d::Zero();
        for (const Vec3& p : ring) cov += (p - centre) * (p - centre).transpose();
        const Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d> eig(cov);
        Vec3 axis = eig.eigenvectors().col(0);
        if (axis.dot(normal) < 0) axis = -axis;
        const Vec3 e1 = eig.eigenvectors().col(2), e2 = axis.cross(e1);
        for (size_t i = 0; i < n; ++i) xy[i] = Vec2((ring[i] - centre).dot(e1), (ring[i] - centre).dot(e2));
        if (is_simple_ccw(xy)) return planar = true, xy;
    }
    double total = 0;
    std::vector<double> at(n, 0.0);
    for (size_t i = 0; i < n; ++i) {
        at[i] = total;
        total += std::max((ring[(i + 1) % n] - ring[i]).norm(), 1e-12);
    }
    const double radius = total / (2 * M_PI);
    for (size_t i = 0; i < n; ++i) {
        const double t = 2 * M_PI * at[i] / total;
        xy[i] = radius * Vec2(std::cos(t), std::sin(t));
    }
    return xy;
}

// A fill being built: vertices by local id (the ring's first, then the new ones), quads of local ids.
struct Patch {
    size_t ring_size = 0;
    std::vector<uint32_t> global;  // ring vertices' mesh ids
    std::vector<Vec2> xy;
    std::vector<Vec3> position;
    std::vector<std::vector<uint32_t>> from;  // new vertices: the vertices averaged (for uv)
    std::vector<Quad> quads;
    std::unordered_set<uint64_t> edges;  // local ids

    uint32_t add(const Vec2& p2, const Vec3& p3, std::vector<uint32_t> sources) {
        xy.push_back(p2);
        position.push_back(p3);
        from.push_back(std::move(sources));
        return uint32_t(xy.size() - 1);
    }
    void emit(const Quad& q) {
        quads.push_back(q);
        for (int k = 0; k < 4; ++k) edges.insert(undirected_key(q[k], q[(k + 1) % 4]));
    }
};

class Subdivider {
public:
    Subdivider(Patch& patch, const HalfEdges& he, double edge_length) : patch_(patch), he_(he), h_(edge_length) {}

    void fill(const std::vector<uint32_t>& loop) {
        const size_t m = loop.size();
        if (m == 4) return patch_.emit({loop[0], loop[1], loop[2], loop[3]});
        if (m == 6) return fill_six(loop);
        Chord best;
        for (size_t i = 0; i < m; ++i)
            for (size_t j = i + 2; j < m; ++j) {
                if (i == 0 && j == m - 1) continue;
                consider(loop, i, j, best);
            }
        if (best.k == 0) return fan(loop);
        // The chord's inner points, from i towards j.
        const uint32_t a = loop[best.i], b = loop[best.j];
        std::vector<uint32_t> inner;
        for (int t = 1; t < best.k; ++t) {
            const double s = double(t) / best.k;
            inner.push_back(patch_.add((1 - s) * patch_.xy[a] + s * patch_.xy[b],
                                       (1 - s) * patch_.position[a] + s * patch_.position[b], {a, b}));
        }
        std::vector<uint32_t> first(loop.begin() + best.i, loop.begin() + best.j + 1);
        first.insert(first.end(), inner.rbegin(), inner.rend());
        std::vector<uint32_t> second(loop.begin() + best.j, loop.end());
        second.insert(second.end(), loop.begin(), loop.begin() + best.i + 1);
        second.insert(second.end(), inner.begin(), inner.end());
        fill(first);
        fill(second);
    }

    // A ring of quads along the loop, (q_i, q_i+1, r_i+1, r_i), then the inner loop r filled; r starts an edge
    // length inside (at most 40% of the way to the centroid) and is smoothed along itself, so it is rounder
    // than the loop. False when the inner loop or a ring quad comes out inverted.
    bool inset(const std::vector<uint32_t>& loop) {
        const size_t m = loop.size();
        Vec2 c2 = Vec2::Zero();
        Vec3 c3 = Vec3::Zero();
        for (uint32_t v : loop) c2 += xy(v) / double(m), c3 += patch_.position[v] / double(m);
        std::vector<Vec2> inner(m);
        std::vector<double> fraction(m);
        for (size_t i = 0; i < m; ++i) {
            const double to_centre = (c2 - xy(loop[i])).norm();
            fraction[i] = to_centre > 0 ? std::min(0.4, h_ / to_centre) : 0.0;
            inner[i] = xy(loop[i]) + fraction[i] * (c2 - xy(loop[i]));
        }
        // Smoothing shrinks a polygon (a hexagon by 0.75 a sweep): scale back to the mean distance from the
        // centroid that the inset gave.
        auto spread = [&] {
            double sum = 0;
            for (const Vec2& p : inner) sum += (p - c2).norm();
            return sum / double(m);
        };
        const double before = spread();
        for (int sweep = 0; sweep < 5; ++sweep) {
            std::vector<Vec2> next(m);
            for (size_t i = 0; i < m; ++i) next[i] = 0.5 * inner[i] + 0.25 * (inner[(i + m - 1) % m] + inner[(i + 1) % m]);
            inner = next;
        }
        const double after = spread();
        if (after > 0)
            for (Vec2& p : inner) p = c2 + (before / after) * (p - c2);
        if (!is_simple_ccw(inner)) return false;
        std::vector<uint32_t> ring(m);
        for (size_t i = 0; i < m; ++i)
            ring[i] = patch_.add(inner[i], patch_.position[loop[i]] + fraction[i] * (c3 - patch_.position[loop[i]]), {loop[i]});
        for (size_t i = 0; i < m; ++i) {
            const size_t j = (i + 1) % m;
            const Quad q = {loop[i], loop[j], ring[j], ring[i]};
            std::array<Vec3, 4> c;
            for (int k = 0; k < 4; ++k) c[k] = Vec3(xy(q[k]).x(), xy(q[k]).y(), 0.0);
            if (!(quad_shape(c, Vec3::UnitZ()) > 0)) return false;
            patch_.emit(q);
        }
        fill(ring);
        return true;
    }

private:
    struct Chord {
        size_t i = 0, j = 0;
        int k = 0;  // segments; 0: none found
        double cost = std::numeric_limits<double>::infinity();
    };

    const Vec2& xy(uint32_t v) const { return patch_.xy[v]; }

    // Whether joining local vertices a and b directly would duplicate an edge (of the mesh or of the patch).
    bool edge_exists(uint32_t a, uint32_t b) const {
        if (patch_.edges.count(undirected_key(a, b))) return true;
        return a < patch_.ring_size && b < patch_.ring_size && he_.has_edge(patch_.global[a], patch_.global[b]);
    }

    double interior_angle(const std::vector<uint32_t>& loop, size_t i) const {
        const size_t m = loop.size();
        return turn(xy(loop[(i + 1) % m]) - xy(loop[i]), xy(loop[(i + m - 1) % m]) - xy(loop[i]));
    }

    // Whether the segment between loop vertices i and j stays inside the loop: it leaves both ends into the
    // interior and crosses no edge.
    bool inside(const std::vector<uint32_t>& loop, size_t i, size_t j, double angles[4]) const {
        const size_t m = loop.size();
        const Vec2 d = xy(loop[j]) - xy(loop[i]);
        if (!(d.norm() > 0)) return false;
        const double ti = interior_angle(loop, i), tj = interior_angle(loop, j);
        // At i: first the side towards i + 1 (the loop from i to j), then the other.
        angles[0] = turn(xy(loop[(i + 1) % m]) - xy(loop[i]), d);
        angles[1] = ti - angles[0];
        angles[3] = turn(xy(loop[(j + 1) % m]) - xy(loop[j]), -d);
        angles[2] = tj - angles[3];
        for (int a = 0; a < 4; ++a)
            if (!(angles[a] > 1e-9)) return false;
        for (size_t e = 0; e < m; ++e) {
            const size_t f = (e + 1) % m;
            if (e == i || f == i || e == j || f == j) continue;
            if (segments_meet(xy(loop[i]), xy(loop[j]), xy(loop[e]), xy(loop[f]))) return false;
        }
        return true;
    }

    // Cost of a chord, in degrees: how far its four new corners are from right angles (or straight ones,
    // which a later chord splits), how poor a side is that is a quad already, how far its segments are from
    // the boundary's edge length, how unequal the two sides are and how long it is against the loop's size.
    void consider(const std::vector<uint32_t>& loop, size_t i, size_t j, Chord& best) const {
        const size_t m = loop.size();
        double angles[4];
        if (!inside(loop, i, j, angles)) return;
        double angle_cost = 0;
        for (double a : angles) {
            if (a < 20 * kDeg) return;  // a sliver corner
            angle_cost += std::min(std::abs(a - M_PI / 2), std::abs(a - M_PI)) / kDeg;
        }
        double perimeter = 0;
        for (size_t e = 0; e < m; ++e) perimeter += (xy(loop[(e + 1) % m]) - xy(loop[e])).norm();
        const double length = (xy(loop[j]) - xy(loop[i])).norm();
        const int d = int(j - i);
        const int k0 = std::max(1, int(std::lround(length / h_)));
        for (int k : {k0 - 1, k0, k0 + 1}) {
            if (k < 1 || (k - d) % 2 != 0) continue;
            const size_t a = size_t(d + k), b = size_t(int(m) - d + k);
            if (a < 4 || b < 4 || a >= m || b >= m) continue;
            if (k == 1 && edge_exists(loop[i], loop[j])) continue;
            // A side that is a quad already: its shape is known now (the chord's points are evenly spaced).
            double quad_cost = 0;
            for (const bool first : {true, false}) {
                if ((first ? a : b) != 4) continue;
                std::vector<Vec2> corners;
                const Vec2 from = xy(loop[i]), to = xy(loop[j]);
                if (first) {
                    for (size_t v = i; v <= j; ++v) corners.push_back(xy(loop[v]));
                    for (int t = k - 1; t >= 1; --t) corners.push_back(from + (to - from) * (double(t) / k));
                } else {
                    for (size_t v = j; v < j + (m - size_t(d)) + 1; ++v) corners.push_back(xy(loop[v % m]));
                    for (int t = 1; t < k; ++t) corners.push_back(from + (to - from) * (double(t) / k));
                }
                std::array<Vec3, 4> c;
                for (int q = 0; q < 4; ++q) c[q] = Vec3(corners[q].x(), corners[q].y(), 0.0);
                const double shape = quad_shape(c, Vec3::UnitZ()) / kDeg;
                if (shape < 5) return;  // a flat or reflex quad
                quad_cost += 2 * std::max(0.0, 45 - shape);
            }
            const double cost = angle_cost + quad_cost + 60 * std::abs(std::log(length / k / h_)) +
                                20 * std::abs(double(a) - double(b)) / double(a + b) + 20 * length / (perimeter / M_PI);
            if (cost < best.cost) best = {i, j, k, cost};
        }
    }

    // Two quads through a diagonal between opposite corners, or three about a centre: the best-shaped.
    void fill_six(const std::vector<uint32_t>& h) {
        auto shape = [&](const Quad& q) {
            std::array<Vec3, 4> c;
            for (int k = 0; k < 4; ++k) c[k] = Vec3(xy(q[k]).x(), xy(q[k]).y(), 0.0);
            return quad_shape(c, Vec3::UnitZ());
        };
        double best_diagonal = -std::numeric_limits<double>::infinity(), best_centre = best_diagonal;
        int diagonal = -1, centre = 0;
        for (int i = 0; i < 3; ++i) {
            if (edge_exists(h[i], h[i + 3])) continue;
            const double worst = std::min(shape({h[i], h[i + 1], h[i + 2], h[i + 3]}),
                                          shape({h[i + 3], h[(i + 4) % 6], h[(i + 5) % 6], h[i]}));
            if (worst > best_diagonal) best_diagonal = worst, diagonal = i;
        }
        Vec2 c2 = Vec2::Zero();
        Vec3 c3 = Vec3::Zero();
        for (uint32_t v : h) c2 += xy(v) / 6.0, c3 += patch_.position[v] / 6.0;
        const uint32_t probe = patch_.add(c2, c3, h);  // the centre, removed again if not used
        for (int s = 0; s < 2; ++s) {
            const double worst = std::min({shape({h[s], h[s + 1], h[s + 2], probe}), shape({h[s + 2], h[s + 3], h[s + 4], probe}),
                                           shape({h[s + 4], h[(s + 5) % 6], h[s], probe})});
            if (worst > best_centre) best_centre = worst, centre = s;
        }
        // A new vertex must earn its place: the centre wins only by a clear margin.
        const int choice = diagonal >= 0 && best_diagonal + 10 * kDeg >= best_centre ? diagonal : 3 + centre;
        if (choice < 3) {
            patch_.xy.pop_back(), patch_.position.pop_back(), patch_.from.pop_back();
            patch_.emit({h[choice], h[choice + 1], h[choice + 2], h[choice + 3]});
            patch_.emit({h[choice + 3], h[(choice + 4) % 6], h[(choice + 5) % 6], h[choice]});
        } else {
            const int s = choice - 3;
            patch_.emit({h[s], h[s + 1], h[s + 2], probe});
            patch_.emit({h[s + 2], h[s + 3], h[s + 4], probe});
            patch_.emit({h[s + 4], h[(s + 5) % 6], h[s], probe});
        }
    }

    // The last resort (no chord fits): quads around a centre over pairs of edges.
    void fan(const std::vector<uint32_t>& loop) {
        Vec2 c2 = Vec2::Zero();
        Vec3 c3 = Vec3::Zero();
        for (uint32_t v : loop) c2 += xy(v), c3 += patch_.position[v];
        const uint32_t c = patch_.add(c2 / double(loop.size()), c3 / double(loop.size()), loop);
        for (size_t i = 0; i < loop.size(); i += 2)
            patch_.emit({loop[i], loop[i + 1], loop[(i + 2) % loop.size()], c});
    }

    Patch& patch_;
    const HalfEdges& he_;
    double h_;
};

// Outward normal of the surface at p: the distance's gradient, or `fallback` without a distance.
Vec3 surface_normal(const SceneSource* surface, const Vec3& p, double step, const Vec3& fallback) {
    if (!surface || !surface->has_distance()) return fallback;
    Vec3 g;
    for (int a = 0; a < 3; ++a) {
        Vec3 d = Vec3::Zero();
        d[a] = step;
        g[a] = surface->signed_distance(p + d) - surface->signed_distance(p - d);
    }
    return g.norm() > 0 ? Vec3(g.normalized()) : fallback;
}

// Laplacian relaxation of the new vertices (Gauss-Seidel, in order), each sweep followed by a projection
// onto the surface when `project`.
void relax(Patch& patch, const std::vector<std::vector<uint32_t>>& neighbours, int sweeps, const SceneSource* surface,
           bool project) {
    for (int s = 0; s < sweeps; ++s)
        for (size_t v = patch.ring_size; v < patch.position.size(); ++v) {
            Vec3 sum = Vec3::Zero();
            for (uint32_t w : neighbours[v]) sum += patch.position[w];
            patch.position[v] = sum / double(neighbours[v].size());
            if (project) patch.position[v] = onto_surface(surface, patch.position[v]);
        }
}

// The worst corner of the patch's faces (quad_shape, in 3D: below 0 for a reflex corner), lowered for a new
// edge shorter than half the boundary's mean edge (90 degrees times its length over that half); or -infinity
// with `why` set when a face folds: it turns against the surface (or, without a surface, against the hole's
// surroundings), or a triangle of its centroid fan turns against the face (the fan then overlaps itself).
double fill_quality(const Patch& patch, const SceneSource* surface, const Vec3& normal, double loop_length, const char*& why) {
    const double h = loop_length / double(patch.ring_size);
    const double step = 1e-3 * h;
    double worst = M_PI;
    for (const uint64_t e : patch.edges) {
        const uint32_t a = uint32_t(e >> 32), b = uint32_t(e & 0xFFFFFFFFu);
        if (a < patch.ring_size && b < patch.ring_size) continue;  // the boundary's own, or a chord between its vertices
        worst = std::min(worst, M_PI / 2 * (patch.position[a] - patch.position[b]).norm() / (0.5 * h));
    }
    for (const Quad& q : patch.quads) {
        const std::array<Vec3, 4> c = {patch.position[q[0]], patch.position[q[1]], patch.position[q[2]], patch.position[q[3]]};
        const Vec3 area = polygon_vector_area({c[0], c[1], c[2], c[3]});
        const Vec3 centre = 0.25 * (c[0] + c[1] + c[2] + c[3]);
        bool folded = !(area.dot(surface_normal(surface, centre, step, normal)) > 0);
        for (int k = 0; k < 4 && !folded; ++k) folded = !((c[k] - centre).cross(c[(k + 1) % 4] - centre).dot(area) > 0);
        if (folded) return why = "fill_folds", -std::numeric_limits<double>::infinity();
        worst = std::min(worst, quad_shape(c, area));
    }
    return worst;
}

// The point at x inside the polygon `xy` (counter-clockwise) interpolated from `values` at its corners by mean
// value coordinates (Floater 2003; Hormann and Floater 2006 for non-convex polygons): linear functions are
// reproduced, so the in-plane part of a lifted point is x itself.
Vec3 mean_value_lift(const std::vector<Vec2>& xy, const std::vector<Vec3>& values, const Vec2& x) {
    const size_t n = xy.size();
    std::vector<double> r(n), tan_half(n);
    for (size_t i = 0; i < n; ++i) r[i] = (xy[i] - x).norm();
    for (size_t i = 0; i < n; ++i) {
        const size_t j = (i + 1) % n;
        const Vec2 a = xy[i] - x, b = xy[j] - x;
        const double area = cross2(a, b), dot = a.dot(b);
        if (std::abs(area) <= 1e-14 * r[i] * r[j]) {
            if (dot < 0) return values[i] + (values[j] - values[i]) * (r[i] / (r[i] + r[j]));  // on the edge
            tan_half[i] = 0;  // on the edge's line, outside it
        } else {
            tan_half[i] = (r[i] * r[j] - dot) / area;
        }
    }
    Vec3 sum = Vec3::Zero();
    double weights = 0;
    for (size_t i = 0; i < n; ++i) {
        const double w = (tan_half[(i + n - 1) % n] + tan_half[i]) / r[i];
        sum += w * values[i];
        weights += w;
    }
    return sum / weights;
}

// The new vertices moved onto the surface (when it has a distance), then relaxed on it if that helps; the
// resulting fill_quality. -infinity with why = fill_off_surface when a vertex has to move by more than
// max_projection_fraction of the loop's radius: a loop around a handle spans a disk across the solid,
// far from the surface, where a hole's membrane lies close to it.
double onto_surface_quality(Patch& patch, const std::vector<std::vector<uint32_t>>& neighbours, const SceneSource* surface,
                            const Vec3& normal, const QuadRepairOptions& options, double loop_length, const char*& why) {
    if (!surface || !surface->has_distance()) return fill_quality(patch, surface, normal, loop_length, why);
    const double radius = loop_length / (2 * M_PI);
    for (size_t v = patch.ring_size; v < patch.position.size(); ++v) {
        const Vec3 onto = surface->closest_point(patch.position[v]);
        if ((onto - patch.position[v]).norm() > options.max_projection_fraction * radius)
            return why = "fill_off_surface", -std::numeric_limits<double>::infinity();
        patch.position[v] = onto;
    }
    // Relaxing on the surface evens the quads out on smooth surfaces; across a sharp crease it can drag a
    // vertex onto the wrong side and fold a quad, so it is kept only where it helps.
    const char* why_projected = nullptr;
    const double projected = fill_quality(patch, surface, normal, loop_length, why_projected);
    const std::vector<Vec3> kept = patch.position;
    relax(patch, neighbours, std::max(1, options.relax_iterations / 2), surface, true);
    const double relaxed = fill_quality(patch, surface, normal, loop_length, why);
    if (relaxed >= projected) return relaxed;
    patch.position = kept;
    why = why_projected;
    return projected;
}

// How one fill is laid out and split.
struct Strategy {
    bool on_circle;  // the 2D layout: best-fit plane (falling back to the circle) or circle
    bool inset;      // a ring of quads along the loop first
};

// Builds and places one fill. Returns its worst corner (quad_shape over the new faces, in 3D), or -infinity
// with `why` set when it folds or its membrane lies far from the surface.
double try_fill(Patch& patch, const HalfEdges& he, const std::vector<Vec3>& ring, const Vec3& normal, Strategy strategy,
                const SceneSource* surface, const QuadRepairOptions& options, double loop_length, const char*& why) {
    constexpr double kRejected = -std::numeric_limits<double>::infinity();
    const size_t n = ring.size();
    bool planar = false;
    patch.xy = layout(ring, normal, strategy.on_circle, planar);
    patch.position = ring;
    patch.from.assign(n, {});
    patch.quads.clear();
    patch.edges.clear();
    double perimeter = 0;
    for (size_t i = 0; i < n; ++i) perimeter += (patch.xy[(i + 1) % n] - patch.xy[i]).norm();
    std::vector<uint32_t> loop(n);
    for (uint32_t i = 0; i < n; ++i) loop[i] = i;
    Subdivider subdivider(patch, he, perimeter / double(n));
    if (strategy.inset) {
        if (!subdivider.inset(loop)) return why = "fill_folds", kRejected;  // the ring would be inverted
    } else {
        subdivider.fill(loop);
    }

    std::vector<std::vector<uint32_t>> neighbours(patch.position.size());
    for (uint64_t e : patch.edges) {
        const uint32_t a = uint32_t(e >> 32), b = uint32_t(e & 0xFFFFFFFFu);
        neighbours[a].push_back(b), neighbours[b].push_back(a);
    }
    for (auto& list : neighbours) std::sort(list.begin(), list.end());
    // Two placements of the new vertices: the membrane the boundary spans (Laplacian relaxation from the
    // chords' straight lines), and, for the planar layout, the layout itself lifted off the plane by mean
    // value interpolation of the boundary (it projects back onto the layout, which has no fold, where the
    // membrane of a non-convex boundary can fold at its reflex corners). Then the surface.
    const std::vector<Vec3> initial = patch.position;
    std::vector<Vec3> best_position;
    double best = kRejected;
    for (const bool lift : {false, true}) {
        if (lift && !planar) break;
        patch.position = initial;
        if (lift) {
            const std::vector<Vec2> ring_xy(patch.xy.begin(), patch.xy.begin() + long(n));
            for (size_t v = n; v < patch.position.size(); ++v) patch.position[v] = mean_value_lift(ring_xy, ring, patch.xy[v]);
        } else {
            relax(patch, neighbours, options.relax_iterations, surface, false);
        }
        const char* failure = nullptr;
        const double quality = onto_surface_quality(patch, neighbours, surface, normal, options, loop_length, failure);
        if (!lift) why = failure;
        if (quality > best) best = quality, best_position = patch.position;
    }
    if (best > kRejected) patch.position = best_position;
    return best;
}

}  // namespace

namespace {

struct FillPlan {
    Patch patch;
    double worst = -std::numeric_limits<double>::infinity();  // -infinity: no fill
    const char* why = nullptr;                                 // then why not
};

// The best fill of the loop `vertices` (vertices[i] -> vertices[i + 1] a face's half-edge), not yet in soup.
FillPlan plan_fill(const QuadSoup& soup, const HalfEdges& he, const std::vector<uint32_t>& vertices, const SceneSource* surface,
                   const QuadRepairOptions& options) {
    FillPlan plan;
    const size_t n = vertices.size();
    // The filling runs against the loop's half-edges.
    Patch patch;
    patch.ring_size = n;
    patch.global.assign(vertices.rbegin(), vertices.rend());
    std::vector<Vec3> ring(n);
    double length = 0;
    for (size_t i = 0; i < n; ++i) ring[i] = soup.positions[patch.global[i]];
    for (size_t i = 0; i < n; ++i) length += (ring[(i + 1) % n] - ring[i]).norm();
    // The surroundings' normal: the faces along the loop.
    Vec3 normal = Vec3::Zero();
    for (size_t i = 0; i < n; ++i) {
        const uint32_t corner = he.find(vertices[i], vertices[(i + 1) % n]);
        if (corner == kNone) continue;
        const Quad& q = soup.quads[corner / 4];
        normal += polygon_vector_area({soup.positions[q[0]], soup.positions[q[1]], soup.positions[q[2]], soup.positions[q[3]]});
    }
    if (!(normal.norm() > 0)) normal = polygon_vector_area(ring);
    normal.normalize();
    // The first strategy whose worst corner is good, else the best one, by a margin (later strategies cost
    // more vertices). The plain subdivision keeps the boundary's vertices as corners, which fails where the
    // boundary runs straight through several of them (a side of 3 edges facing one of 1); a ring of quads
    // along the loop absorbs such a boundary and leaves a rounder loop inside.
    for (const Strategy strategy : {Strategy{false, false}, Strategy{true, false}, Strategy{false, true}, Strategy{true, true}}) {
        const char* failure = nullptr;
        const double worst = try_fill(patch, he, ring, normal, strategy, surface, options, length, failure);
        if (!plan.why) plan.why = failure;
        const bool acceptable = plan.worst >= 1 * kDeg;
        if (worst > plan.worst + (acceptable ? 10 * kDeg : 0.0)) plan.worst = worst, plan.patch = patch;
        if (plan.worst >= options.good_fill_angle_deg * kDeg) break;
    }
    return plan;
}

// The patch's new vertices and faces into soup (new vertices get mesh ids in order).
void commit(QuadSoup& soup, const Patch& patch) {
    const size_t n = patch.ring_size;
    std::vector<uint32_t> id(patch.position.size());
    for (size_t v = 0; v < n; ++v) id[v] = patch.global[v];
    for (size_t v = n; v < patch.position.size(); ++v) {
        id[v] = uint32_t(soup.positions.size());
        soup.positions.push_back(patch.position[v]);
        if (!soup.uv.empty()) {
            // The average of the sources' uv, sources being earlier patch vertices.
            Eigen::Vector2d sum = Eigen::Vector2d::Zero();
            for (uint32_t w : patch.from[v]) sum += soup.uv[id[w]];
            soup.uv.push_back(sum / double(std::max<size_t>(patch.from[v].size(), 1)));
        }
    }
    for (const Quad& q : patch.quads) soup.quads.push_back({id[q[0]], id[q[1]], id[q[2]], id[q[3]]});
}

// The loop with its spikes cut off: a loop vertex whose only face is f (the hole turns 270 degrees around
// it) is where fills come out worst, so f goes and the loop runs along f's other edges instead. f's loop
// edges must be two or three in a row, and f's other vertices on no boundary (else removing f would pinch
// them). Faces to remove go to `spikes`, none sharing a vertex. Each cut keeps the loop's parity (2 edges
// for 2, or 1 for 3).
std::vector<uint32_t> without_spikes(const QuadSoup& soup, const HalfEdges& he, const std::vector<uint32_t>& loop,
                                     const std::vector<uint8_t>& on_boundary, std::vector<uint32_t>& spikes) {
    const size_t n = loop.size();
    spikes.clear();
    std::unordered_set<uint64_t> loop_edges;
    for (size_t i = 0; i < n; ++i) loop_edges.insert(directed_key(loop[i], loop[(i + 1) % n]));
    std::unordered_set<uint32_t> used;  // vertices of the faces taken
    std::unordered_map<uint32_t, std::vector<uint32_t>> replacement;  // chain start -> its new path to the end
    std::unordered_set<uint32_t> skipped;                             // chain vertices left out
    size_t removed_edges = 0, added_edges = 0;
    for (size_t i = 0; i < n; ++i) {
        const uint32_t before = he.find(loop[(i + n - 1) % n], loop[i]), after = he.find(loop[i], loop[(i + 1) % n]);
        if (before == kNone || after == kNone || before / 4 != after / 4) continue;  // more than one face at loop[i]
        const uint32_t f = after / 4;
        const Quad& q = soup.quads[f];
        bool on_loop[4];
        int count = 0;
        for (int k = 0; k < 4; ++k) count += on_loop[k] = loop_edges.count(directed_key(q[k], q[(k + 1) % 4])) > 0;
        if (count < 2 || count > 3) continue;
        int k0 = 0;  // the chain's first edge: on the loop, its predecessor not
        while (!(on_loop[k0] && !on_loop[(k0 + 3) % 4])) ++k0;
        bool chain = true;
        for (int c = 0; c < count; ++c) chain = chain && on_loop[(k0 + c) % 4];
        if (!chain) continue;
        bool free = true;
        for (int k = 0; k < 4; ++k) free = free && !used.count(q[k]);
        if (count == 2) free = free && !on_boundary[q[(k0 + 3) % 4]];
        if (!free || n - removed_edges - size_t(count) + added_edges + size_t(4 - count) < 4) continue;
        spikes.push_back(f);
        for (int k = 0; k < 4; ++k) used.insert(q[k]);
        std::vector<uint32_t> path;  // from the chain's start back around f to its end, ends excluded
        if (count == 2) path.push_back(q[(k0 + 3) % 4]);
        replacement[q[k0]] = path;
        for (int c = 1; c < count; ++c) skipped.insert(q[(k0 + c) % 4]);
        removed_edges += size_t(count), added_edges += size_t(4 - count);
    }
    if (spikes.empty()) return loop;
    std::vector<uint32_t> out;
    for (uint32_t v : loop) {
        if (skipped.count(v)) continue;
        out.push_back(v);
        const auto it = replacement.find(v);
        if (it != replacement.end()) out.insert(out.end(), it->second.begin(), it->second.end());
    }
    return out;
}

}  // namespace

const char* fill_loop(QuadSoup& soup, const HalfEdges& he, const BoundaryLoop& loop, const std::vector<uint8_t>& on_boundary,
                      const SceneSource* surface, const QuadRepairOptions& options, size_t& spikes_removed) {
    spikes_removed = 0;
    const size_t n = loop.edges();
    if (n < 4 || n % 2) return "odd_unpaired";
    FillPlan plan = plan_fill(soup, he, loop.vertices, surface, options);
    if (plan.worst < options.good_fill_angle_deg * kDeg) {
        // A poor fill: try again with the spikes cut off, and keep that if it is clearly better.
        std::vector<uint32_t> spikes;
        const std::vector<uint32_t> cut = without_spikes(soup, he, loop.vertices, on_boundary, spikes);
        if (!spikes.empty()) {
            FillPlan other = plan_fill(soup, he, cut, surface, options);
            const bool acceptable = plan.worst >= 1 * kDeg;
            if (other.worst > plan.worst + (acceptable ? 10 * kDeg : 0.0)) {
                plan = std::move(other);
                for (uint32_t f : spikes) soup.quads[f] = {kNone, kNone, kNone, kNone};
                spikes_removed = spikes.size();
            }
        }
    }
    if (plan.worst == -std::numeric_limits<double>::infinity()) return plan.why;
    commit(soup, plan.patch);
    return nullptr;
}

}  // namespace quad_repair_detail
}  // namespace rangequad
