#pragma once
// Scenes, synthetic parametrizations and an independent mesh check for the quad extraction tests: range
// images of analytic scenes through the real acquisition and atlas, and seamless parametrizations built
// from analytic maps (a torus with u ~ theta, v ~ phi; a box with one chart per face, unfolded across the
// creases; a plane seen from above), so extraction is tested apart from the solver.
#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <functional>
#include <map>
#include <memory>
#include <numeric>
#include <set>
#include <string>

#include "rangequad/acquire/acquire.h"
#include "rangequad/atlas/atlas.h"
#include "rangequad/quad/quad_extraction.h"
#include "rangequad/scene/csg_source.h"

namespace rangequad::quad_test {
namespace {

constexpr double kPi = 3.14159265358979323846;
using V2 = Eigen::Vector2d;

// ---------------------------------------------------------------------------------------------------------
// The test's own mesh check.
struct MeshCheck {
    size_t faces = 0, vertices = 0, non_quads = 0;
    size_t edges = 0, boundary_edges = 0, nonmanifold_edges = 0, same_direction_edges = 0;
    size_t nonmanifold_vertices = 0, unused_vertices = 0, degenerate_faces = 0;
    size_t components = 0;
    long euler = 0;
    std::map<int, int> valence;  // valence -> vertex count
    double signed_volume = 0.0;
    int valence_count(int k) const {
        const auto it = valence.find(k);
        return it == valence.end() ? 0 : it->second;
    }
    bool closed_manifold() const {
        return boundary_edges == 0 && nonmanifold_edges == 0 && same_direction_edges == 0 && nonmanifold_vertices == 0 &&
               degenerate_faces == 0;
    }
};

MeshCheck check_mesh(const PolyMesh& m) {
    MeshCheck c;
    c.faces = m.face_count();
    c.vertices = m.vertex_count();
    std::map<std::pair<uint32_t, uint32_t>, int> directed;
    std::vector<int> used(m.vertex_count(), 0);
    for (size_t f = 0; f < m.face_count(); ++f) {
        const uint32_t n = m.face_size(f);
        const uint32_t* v = m.face(f);
        c.non_quads += n != 4;
        std::set<uint32_t> distinct(v, v + n);
        c.degenerate_faces += distinct.size() != n;
        for (uint32_t i = 0; i < n; ++i) {
            ++directed[{v[i], v[(i + 1) % n]}];
            used[v[i]] = 1;
        }
        const Vec3 p0 = m.positions[v[0]];
        for (uint32_t i = 1; i + 1 < n; ++i) c.signed_volume += p0.dot(m.positions[v[i]].cross(m.positions[v[i + 1]])) / 6.0;
    }
    std::map<std::pair<uint32_t, uint32_t>, int> undirected;
    for (const auto& [e, k] : directed) {
        if (k > 1) ++c.same_direction_edges;
        undirected[{std::min(e.first, e.second), std::max(e.first, e.second)}] += k;
    }
    c.edges = undirected.size();
    std::vector<std::set<uint32_t>> neighbours(m.vertex_count());
    for (const auto& [e, k] : undirected) {
        if (k == 1) ++c.boundary_edges;
        if (k > 2) ++c.nonmanifold_edges;
        neighbours[e.first].insert(e.second);
        neighbours[e.second].insert(e.first);
    }
    for (size_t v = 0; v < m.vertex_count(); ++v) {
        c.unused_vertices += !used[v];
        if (used[v]) ++c.valence[int(neighbours[v].size())];
    }
    // Fans around each vertex: corners joined when one's outgoing edge is the other's incoming edge.
    std::vector<std::vector<std::pair<uint32_t, uint32_t>>> corners(m.vertex_count());
    for (size_t f = 0; f < m.face_count(); ++f) {
        const uint32_t n = m.face_size(f);
        const uint32_t* v = m.face(f);
        for (uint32_t i = 0; i < n; ++i) corners[v[i]].push_back({v[(i + n - 1) % n], v[(i + 1) % n]});
    }
    for (const auto& cs : corners) {
        std::vector<size_t> parent(cs.size());
        std::iota(parent.begin(), parent.end(), 0);
        std::function<size_t(size_t)> root = [&](size_t x) { return parent[x] == x ? x : parent[x] = root(parent[x]); };
        for (size_t i = 0; i < cs.size(); ++i)
            for (size_t j = 0; j < cs.size(); ++j)
                if (cs[i].second == cs[j].first) parent[root(i)] = root(j);
        size_t fans = 0;
        for (size_t i = 0; i < cs.size(); ++i) fans += root(i) == i;
        c.nonmanifold_vertices += fans > 1;
    }
    // Components over faces sharing a vertex.
    std::vector<size_t> parent(m.vertex_count());
    std::iota(parent.begin(), parent.end(), 0);
    std::function<size_t(size_t)> root = [&](size_t x) { return parent[x] == x ? x : parent[x] = root(parent[x]); };
    for (size_t f = 0; f < m.face_count(); ++f)
        for (uint32_t i = 1; i < m.face_size(f); ++i) parent[root(m.face(f)[i])] = root(m.face(f)[0]);
    for (size_t v = 0; v < m.vertex_count(); ++v) c.components += used[v] && root(v) == v;
    c.euler = long(c.vertices - c.unused_vertices) - long(c.edges) + long(c.faces);
    return c;
}

std::string summary(const QuadExtraction& q) {
    std::string s = "quads " + std::to_string(q.stats.quads) + ", vertices " + std::to_string(q.stats.vertices) +
                    ", failed traces " + std::to_string(q.stats.failed_traces) + ", unpaired " +
                    std::to_string(q.stats.unpaired_edges) + ", rejected " + std::to_string(q.stats.rejected_faces) +
                    ", problems " + std::to_string(q.problems.size());
    for (size_t i = 0; i < std::min<size_t>(q.problems.size(), 8); ++i) {
        const auto& p = q.problems[i];
        s += "\n  " + p.kind + " at (" + std::to_string(p.position.x()) + ", " + std::to_string(p.position.y()) + ", " +
             std::to_string(p.position.z()) + "): " + p.detail;
    }
    return s;
}

// ---------------------------------------------------------------------------------------------------------
// Synthetic parametrizations.

struct Transition {
    int r = 0;
    V2 t = V2::Zero();
};
V2 rot(const V2& q, int r) { return rotate_quarters(q, r); }

// Per triangle: the corners' coordinates and a chart id; per pair of charts (and the two coordinates of one
// surface point in them) the transition. Edges: every same-image neighbour pair and every overlap.
Parametrization make_param(const Atlas& atlas, const std::vector<std::array<V2, 3>>& uv, const std::vector<int>& chart,
                           const std::function<Transition(int, int, const V2&, const V2&)>& transition, double quad_size,
                           double* worst_cross_residual = nullptr) {
    Parametrization p;
    const size_t n = atlas.triangle_count();
    p.quad_size = quad_size;
    p.active.assign(n, 1);
    p.corner_uv = uv;
    double worst = 0.0;
    auto edge = [&](uint32_t a, uint32_t b, bool same, const V2& qa, const V2& qb) {
        const Transition x = transition(chart[a], chart[b], qa, qb);
        ParamEdge e;
        e.a = a;
        e.b = b;
        e.same_image = same;
        e.rotation = uint8_t(x.r & 3);
        e.translation = {int32_t(std::lround(x.t.x())), int32_t(std::lround(x.t.y()))};
        worst = std::max(worst, (e.a_to_b(qa) - qb).norm());
        p.edges.push_back(e);
    };
    for (uint32_t t = 0; t < n; ++t) {
        const auto nb = atlas.edge_neighbors(t);
        for (int e = 0; e < 3; ++e) {
            if (nb[size_t(e)] <= int64_t(t)) continue;
            const uint32_t o = uint32_t(nb[size_t(e)]);
            // The shared corner further from the parametric origin (a rotation about the origin, as at the
            // cut of a cone there, is told apart only away from it).
            const int ce = uv[t][size_t(e)].norm() >= uv[t][size_t((e + 1) % 3)].norm() ? e : (e + 1) % 3;
            const auto px = atlas.corner_pixel(t, ce);
            int co = 0;
            while (atlas.corner_pixel(o, co) != px) ++co;
            edge(t, o, true, uv[t][size_t(ce)], uv[o][size_t(co)]);
        }
        for (uint32_t k = atlas.overlap_offset[t]; k < atlas.overlap_offset[t + 1]; ++k) {
            const Overlap& ov = atlas.overlaps[k];
            if (ov.other <= t) continue;
            V2 qa = V2::Zero(), qb = V2::Zero();
            for (int c = 0; c < 3; ++c) {
                qa += double(ov.barycenter_self[size_t(c)]) * uv[t][size_t(c)];
                qb += double(ov.barycenter_other[size_t(c)]) * uv[ov.other][size_t(c)];
            }
            const double before = worst;
            edge(t, ov.other, false, qa, qb);
            if (worst_cross_residual) *worst_cross_residual = std::max(*worst_cross_residual, worst);
            (void)before;
        }
    }
    std::sort(p.edges.begin(), p.edges.end(), [](const ParamEdge& x, const ParamEdge& y) {
        return x.a != y.a ? x.a < y.a : x.b < y.b;
    });
    return p;
}

Transition translation_only(int, int, const V2& qa, const V2& qb) { return {0, V2((qb - qa).array().round())}; }

// The quarter turn taking qa nearest to qb, and the integer translation left.
Transition best_rotation(int, int, const V2& qa, const V2& qb) {
    int best = 0;
    for (int r = 1; r < 4; ++r)
        if ((rot(qa, r) - qb).norm() < (rot(qa, best) - qb).norm()) best = r;
    return {best, V2((qb - rot(qa, best)).array().round())};
}

// Extraction needs the triangles and the overlap pairs, not the energy weights; one closure pass keeps the
// flat faces' many overlaps cheap to build.
AtlasOptions fast_atlas() {
    AtlasOptions o;
    o.closure_passes = 1;
    o.energy_weight_samples = 1;
    return o;
}

RangeImageSet render(const SceneSource& src, int resolution) {
    AcquisitionOptions o;
    o.resolution = resolution;
    return acquire_range_images(src, o);
}

Vec3 corner(const Atlas& a, uint32_t t, int c) { return a.triangle_corners[t][size_t(c)].cast<double>(); }

// ---------------------------------------------------------------------------------------------------------
// Torus R, r about z; u = n1 theta / 2 pi, v = n2 phi / 2 pi is orientation-preserving for the outward normal.
struct TorusCase {
    double R = 1.0, r = 0.35;
    int n1 = 16, n2 = 8;
    V2 map(const Vec3& p) const {
        const double theta = std::atan2(p.y(), p.x());
        const double phi = std::atan2(p.z(), std::hypot(p.x(), p.y()) - R);
        return V2(n1 * theta / (2 * kPi), n2 * phi / (2 * kPi));
    }
    // Corners unwrapped next to corner 0.
    std::vector<std::array<V2, 3>> corners(const Atlas& a) const {
        std::vector<std::array<V2, 3>> uv(a.triangle_count());
        for (uint32_t t = 0; t < a.triangle_count(); ++t)
            for (int c = 0; c < 3; ++c) {
                V2 q = map(corner(a, t, c));
                if (c > 0) {
                    const V2 q0 = uv[t][0];
                    q.x() += n1 * std::round((q0.x() - q.x()) / n1);
                    q.y() += n2 * std::round((q0.y() - q.y()) / n2);
                }
                uv[t][size_t(c)] = q;
            }
        return uv;
    }
};

// A box of n[i] quads of size s[i] along each axis, one chart per face: chart axes (a, b) with a x b the
// outward normal, extended across each crease by unfolding the neighbouring face (distances across a
// crease in the neighbour's scale, so the transitions between face charts are rigid).
struct BoxCase {
    std::array<int, 3> n{4, 4, 4};
    Vec3 s = Vec3::Ones();
    Vec3 size() const { return Vec3(n[0] * s[0], n[1] * s[1], n[2] * s[2]); }
    // Face f = 2 * axis + (side == max); chart axes.
    static std::array<int, 2> axes(int f) {
        static const int table[6][2] = {{2, 1}, {1, 2}, {0, 2}, {2, 0}, {1, 0}, {0, 1}};  // -x +x -y +y -z +z
        return {table[f][0], table[f][1]};
    }
    double plane(int f) const { return (f & 1) ? size()[f / 2] : 0.0; }
    int face_of_point(const Vec3& p) const {  // p in box coordinates [0, size]
        int best = 0;
        double d = 1e30;
        for (int f = 0; f < 6; ++f) {
            const double e = std::abs(p[f / 2] - plane(f));
            if (e < d) {
                d = e;
                best = f;
            }
        }
        return best;
    }
    V2 chart(int f, const Vec3& p) const {
        const int k = f / 2, g = face_of_point(p);
        const auto ax = axes(f);
        V2 q;
        for (int j = 0; j < 2; ++j) {
            const int i = ax[size_t(j)];
            if (g / 2 == i) {
                const double h = std::abs(p[k] - plane(f)) / s[k];
                q[j] = (g & 1) ? n[size_t(i)] + h : -h;
            } else {
                q[j] = p[i] / s[i];
            }
        }
        return q;
    }
    // The rigid transition from face f's chart to face g's (adjacent or equal).
    Transition transition(int f, int g) const {
        if (f == g) return {};
        const int kf = f / 2, kg = g / 2, m = 3 - kf - kg;
        Vec3 p1 = Vec3::Zero(), p2 = Vec3::Zero();
        p1[kf] = p2[kf] = plane(f);
        p1[kg] = p2[kg] = plane(g);
        p2[m] = size()[m];
        const V2 df = chart(f, p2) - chart(f, p1), dg = chart(g, p2) - chart(g, p1);
        int r = 0;
        while ((rot(df, r) - dg).norm() > 1e-9) ++r;
        return {r, chart(g, p1) - rot(chart(f, p1), r)};
    }
};

struct BoxSetup {
    BoxCase box;
    std::unique_ptr<CsgSource> source;
    Atlas atlas;
    Parametrization param;
    double pixel = 0.0;  // pixel spacing of the views
};

// Range images of `source`, and the box's face charts pulled back by `to_box` (surface point -> point on the
// box, in box coordinates [0, size]): the box itself, or a solid projected onto it (a sphere).
BoxSetup make_face_chart_setup(std::unique_ptr<CsgSource> source, const BoxCase& box,
                               const std::function<Vec3(const Vec3&)>& to_box, int resolution, double quad_size) {
    BoxSetup b;
    b.box = box;
    b.source = std::move(source);
    const RangeImageSet set = render(*b.source, resolution);
    b.pixel = set.views[0].camera.pixel_spacing;
    b.atlas = build_atlas(set, fast_atlas());
    const Atlas& a = b.atlas;
    std::vector<int> chart(a.triangle_count());
    std::vector<std::array<V2, 3>> uv(a.triangle_count());
    for (uint32_t t = 0; t < a.triangle_count(); ++t) {
        // The face nearest the centroid (a triangle cutting across a crease can have any normal).
        chart[t] = box.face_of_point(to_box((corner(a, t, 0) + corner(a, t, 1) + corner(a, t, 2)) / 3.0));
        for (int c = 0; c < 3; ++c) uv[t][size_t(c)] = box.chart(chart[t], to_box(corner(a, t, c)));
    }
    std::array<std::array<Transition, 6>, 6> table;
    for (int f = 0; f < 6; ++f)
        for (int g = 0; g < 6; ++g)
            if (f / 2 != g / 2 || f == g) table[size_t(f)][size_t(g)] = box.transition(f, g);
    b.param = make_param(a, uv, chart, [&](int f, int g, const V2&, const V2&) { return table[size_t(f)][size_t(g)]; },
                         quad_size);
    return b;
}

BoxSetup make_box_setup(const BoxCase& box, int resolution) {
    const Vec3 shift = 0.5 * box.size();
    return make_face_chart_setup(std::make_unique<CsgSource>(make_box(box.size()), "box"), box,
                                 [shift](const Vec3& p) { return Vec3(p + shift); }, resolution, box.s.maxCoeff());
}

// A sphere of radius r with the cube map: a surface point goes to the cube [0, 2]^3 along its ray from the
// centre, n quads along each cube edge.
BoxSetup make_sphere_setup(double radius, int n, int resolution) {
    BoxCase cube;
    cube.n = {n, n, n};
    cube.s = Vec3::Constant(2.0 / n);
    return make_face_chart_setup(std::make_unique<CsgSource>(make_sphere(radius), "sphere"), cube,
                                 [](const Vec3& p) { return Vec3(p / p.cwiseAbs().maxCoeff() + Vec3::Ones()); }, resolution,
                                 0.5 * kPi * radius / n);
}

RangeView plane_view(int index, const Mat3& rotation, const Vec3& origin, double spacing, int w, int h,
                     const std::function<bool(const Vec3&)>& inside) {
    Camera cam;
    cam.width = w;
    cam.height = h;
    cam.pixel_spacing = spacing;
    cam.cx = 0.0;
    cam.cy = 0.0;
    cam.world_from_camera.setIdentity();
    cam.world_from_camera.topLeftCorner<3, 3>() = rotation;
    cam.world_from_camera.topRightCorner<3, 1>() = origin;
    RangeViewBuilder builder(cam);
    for (int v = 0; v < h; ++v)
        for (int u = 0; u < w; ++u) {
            builder.begin_pixel(size_t(v) * size_t(w) + size_t(u));
            const Ray ray = cam.ray(u, v);
            const double t = -ray.origin.z() / ray.direction.z();
            const Vec3 x = ray.at(t);
            if (inside(x)) builder.add_sample(float(cam.depth_from_ray_parameter(u, v, t)), Vec3f(0, 0, 1));
        }
    return builder.finish(index, "plane view " + std::to_string(index));
}

// An open square [-0.6, 10.6]^2 in z = 0 seen by two views (see the test).
RangeImageSet open_square_views() {
    auto in_square = [](const Vec3& x) { return x.x() >= -0.6 && x.x() <= 10.6 && x.y() >= -0.6 && x.y() <= 10.6; };
    RangeImageSet set;
    // View 0: looking down -z, camera x = world x, camera y = -world y; pixel (u, v) at (u - 4, 44 - v) / 4.
    Mat3 down;
    down << 1, 0, 0, 0, -1, 0, 0, 0, -1;
    set.views.push_back(plane_view(0, down, Vec3(-1.0, 11.0, 5.0), 0.25, 32, 50,
                                   [&](const Vec3& x) { return in_square(x) && x.x() <= 5.8; }));
    // View 1: turned 30 degrees about z and tilted 10 degrees about x.
    const Mat3 turn = (Eigen::AngleAxisd(30.0 * kPi / 180, Vec3::UnitZ()) * Eigen::AngleAxisd(10.0 * kPi / 180, Vec3::UnitX()))
                          .toRotationMatrix();
    const Mat3 r1 = turn * down;
    // Its centre pixel (35, 35) looks at (7.75, 5, 0) from 10 units away.
    const Vec3 o1 = Vec3(7.75, 5.0, 0.0) - 10.0 * r1.col(2) - r1 * Vec3(35 * 0.23, 35 * 0.23, 0.0);
    set.views.push_back(plane_view(1, r1, o1, 0.23, 70, 70, [&](const Vec3& x) { return in_square(x) && x.x() >= 5.2; }));
    return set;
}

}  // namespace
}  // namespace rangequad::quad_test
