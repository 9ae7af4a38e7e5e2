#include "rangequad/quad/self_intersections.h"

#include <algorithm>
#include <cmath>

#include <tbb/blocked_range.h>
#include <tbb/enumerable_thread_specific.h>
#include <tbb/parallel_for.h>

#include "rangequad/core/poly_mesh_triangulation.h"

namespace rangequad {

namespace {

// Shewchuk's orient3d with its static error bound ("Adaptive precision floating-point arithmetic and fast
// robust geometric predicates", 1997, o3derrboundA): +1 / -1 when the sign of det[a-d, b-d, c-d] is certain,
// 0 otherwise.
int orient3d(const Vec3& a, const Vec3& b, const Vec3& c, const Vec3& d) {
    const double adx = a.x() - d.x(), ady = a.y() - d.y(), adz = a.z() - d.z();
    const double bdx = b.x() - d.x(), bdy = b.y() - d.y(), bdz = b.z() - d.z();
    const double cdx = c.x() - d.x(), cdy = c.y() - d.y(), cdz = c.z() - d.z();
    const double bc = bdx * cdy, cb = cdx * bdy;
    const double ca = cdx * ady, ac = adx * cdy;
    const double ab = adx * bdy, ba = bdx * ady;
    const double det = adz * (bc - cb) + bdz * (ca - ac) + cdz * (ab - ba);
    const double permanent = (std::abs(bc) + std::abs(cb)) * std::abs(adz) +
                             (std::abs(ca) + std::abs(ac)) * std::abs(bdz) +
                             (std::abs(ab) + std::abs(ba)) * std::abs(cdz);
    const double bound = 7.7715611723761027e-16 * permanent;  // (7 + 56 eps) eps
    return det > bound ? 1 : det < -bound ? -1 : 0;
}

using Vec2 = Eigen::Vector2d;

// orient2d with its static error bound (ccwerrboundA).
int orient2d(const Vec2& a, const Vec2& b, const Vec2& c) {
    const double left = (a.x() - c.x()) * (b.y() - c.y());
    const double right = (a.y() - c.y()) * (b.x() - c.x());
    const double det = left - right;
    const double bound = 3.3306690738754716e-16 * (std::abs(left) + std::abs(right));  // (3 + 16 eps) eps
    return det > bound ? 1 : det < -bound ? -1 : 0;
}

// Whether c, known collinear with segment ab, lies within its box.
bool within(const Vec2& a, const Vec2& b, const Vec2& c) {
    return std::min(a.x(), b.x()) <= c.x() && c.x() <= std::max(a.x(), b.x()) && std::min(a.y(), b.y()) <= c.y() &&
           c.y() <= std::max(a.y(), b.y());
}

bool segments_intersect_2d(const Vec2& p, const Vec2& q, const Vec2& a, const Vec2& b) {
    const int d1 = orient2d(p, q, a), d2 = orient2d(p, q, b), d3 = orient2d(a, b, p), d4 = orient2d(a, b, q);
    if (d1 * d2 < 0 && d3 * d4 < 0) return true;
    return (d1 == 0 && within(p, q, a)) || (d2 == 0 && within(p, q, b)) || (d3 == 0 && within(a, b, p)) ||
           (d4 == 0 && within(a, b, q));
}

bool point_in_triangle_2d(const Vec2& p, const Vec2 t[3]) {
    const int s0 = orient2d(t[0], t[1], p), s1 = orient2d(t[1], t[2], p), s2 = orient2d(t[2], t[0], p);
    return (s0 >= 0 && s1 >= 0 && s2 >= 0) || (s0 <= 0 && s1 <= 0 && s2 <= 0);
}

// Projection onto the coordinate plane most nearly parallel to triangle t.
struct Projection {
    int u, v;
    explicit Projection(const std::array<Vec3, 3>& t) {
        const Vec3 n = (t[1] - t[0]).cross(t[2] - t[0]);
        int drop = 0;
        for (int i = 1; i < 3; ++i)
            if (std::abs(n[i]) > std::abs(n[drop])) drop = i;
        u = (drop + 1) % 3;
        v = (drop + 2) % 3;
    }
    Vec2 operator()(const Vec3& p) const { return Vec2(p[u], p[v]); }
};

// Closed segment pq and closed triangle t in one plane.
bool coplanar_segment_meets_triangle(const Vec3& p, const Vec3& q, const std::array<Vec3, 3>& t) {
    const Projection proj(t);
    const Vec2 pt[3] = {proj(t[0]), proj(t[1]), proj(t[2])};
    const Vec2 pp = proj(p), pq = proj(q);
    if (point_in_triangle_2d(pp, pt) || point_in_triangle_2d(pq, pt)) return true;
    for (int j = 0; j < 3; ++j)
        if (segments_intersect_2d(pp, pq, pt[j], pt[(j + 1) % 3])) return true;
    return false;
}

// Coplanar closed triangles: an edge of one meets the other, or one lies inside the other.
bool coplanar_triangles_intersect(const std::array<Vec3, 3>& a, const std::array<Vec3, 3>& b) {
    for (int i = 0; i < 3; ++i)
        if (coplanar_segment_meets_triangle(a[i], a[(i + 1) % 3], b)) return true;
    return coplanar_segment_meets_triangle(b[0], b[1], a);
}

// Whether closed segment pq meets closed triangle t, the segment not lying in t's plane.
bool segment_meets_triangle(const Vec3& p, const Vec3& q, const std::array<Vec3, 3>& t, int sp, int sq) {
    if (sp == sq && sp != 0) return false;
    // The segment reaches the plane; the line pq passes through t when the three edge volumes agree in sign.
    const int s0 = orient3d(p, q, t[0], t[1]), s1 = orient3d(p, q, t[1], t[2]), s2 = orient3d(p, q, t[2], t[0]);
    return (s0 >= 0 && s1 >= 0 && s2 >= 0) || (s0 <= 0 && s1 <= 0 && s2 <= 0);
}

bool degenerate(const std::array<Vec3, 3>& t) {
    const double longest =
        std::max({(t[1] - t[0]).squaredNorm(), (t[2] - t[1]).squaredNorm(), (t[0] - t[2]).squaredNorm()});
    return (t[1] - t[0]).cross(t[2] - t[0]).squaredNorm() <= 1e-28 * longest * longest;
}

struct Triangles {
    std::vector<std::array<Vec3, 3>> corners;
    std::vector<std::array<uint32_t, 3>> vertices;
    std::vector<uint32_t> face;
    std::vector<Box3> boxes;
};

Triangles mesh_triangles(const PolyMesh& mesh) {
    Triangles out;
    std::vector<std::array<uint32_t, 3>> tris;
    for (size_t f = 0; f < mesh.face_count(); ++f) {
        tris.clear();
        append_face_triangles(mesh, f, tris);
        for (const auto& t : tris) {
            const std::array<Vec3, 3> c{mesh.positions[t[0]], mesh.positions[t[1]], mesh.positions[t[2]]};
            if (degenerate(c)) continue;  // counted as a degenerate face by check_mesh; no plane to test against
            Box3 box;
            for (const Vec3& p : c) box.extend(p);
            out.corners.push_back(c);
            out.vertices.push_back(t);
            out.face.push_back(static_cast<uint32_t>(f));
            out.boxes.push_back(box);
        }
    }
    return out;
}

// Whether direction d (from the apex) lies in the closed convex sector spanned by u and v (less than a half
// turn), all three in the plane of projection `proj`.
bool in_sector(const Vec2& u, const Vec2& v, const Vec2& d) {
    const Vec2 o(0, 0);
    const int side = orient2d(o, u, v);
    if (side == 0) return false;  // no sector (a degenerate triangle)
    const int su = orient2d(o, u, d), sv = orient2d(o, d, v);
    if (su == 0 && u.dot(d) > 0) return true;  // along a boundary ray
    if (sv == 0 && v.dot(d) > 0) return true;
    return su == side && sv == side;
}

// Every corner of each triangle within 1e-9 of the longest edge from the other's plane.
bool nearly_coplanar(const std::array<Vec3, 3>& a, const std::array<Vec3, 3>& b) {
    double longest = 0.0;
    for (const auto* t : {&a, &b})
        for (int k = 0; k < 3; ++k) longest = std::max(longest, ((*t)[size_t(k)] - (*t)[size_t((k + 1) % 3)]).norm());
    const double tolerance = 1e-9 * longest;
    auto near = [&](const std::array<Vec3, 3>& t, const std::array<Vec3, 3>& other) {
        const Vec3 n = (t[1] - t[0]).cross(t[2] - t[0]);
        const double len = n.norm();
        if (!(len > 0.0)) return false;
        for (const Vec3& x : other)
            if (std::abs(n.dot(x - t[0])) > tolerance * len) return false;
        return true;
    };
    return near(a, b) && near(b, a);
}

// Triangles a = (s, a1, a2) and b = (s, b1, b2) with the one vertex s in common: do they meet elsewhere?
bool meet_beyond_shared_vertex(const std::array<Vec3, 3>& a, const std::array<Vec3, 3>& b, int sa, int sb) {
    const Vec3& s = a[sa];
    const Vec3 &a1 = a[(sa + 1) % 3], &a2 = a[(sa + 2) % 3];
    const Vec3 &b1 = b[(sb + 1) % 3], &b2 = b[(sb + 2) % 3];
    // An edge of one, away from s, through the other.
    const int a1_b = orient3d(b[0], b[1], b[2], a1), a2_b = orient3d(b[0], b[1], b[2], a2);
    const int b1_a = orient3d(a[0], a[1], a[2], b1), b2_a = orient3d(a[0], a[1], a[2], b2);
    // a1 and a2 strictly on one side of b's plane: a touches that plane only at s (and likewise for b).
    if ((a1_b == a2_b && a1_b != 0) || (b1_a == b2_a && b1_a != 0)) return false;
    // Coplanar: exactly, or so nearly (1e-9 of the size, far below any mesh's meaning) that the signs above
    // are rounding noise. Neighbours in a flat region (computed positions, not exactly coplanar) are then
    // judged by their sectors, not by segments grazing the other plane, which would report them touching.
    const bool coplanar = (a1_b == 0 && a2_b == 0) || nearly_coplanar(a, b);
    if (coplanar) {
        // Near s each triangle is its sector: they meet beyond s iff the sectors share a direction.
        const Projection proj(a);
        const Vec2 u1 = proj(a1) - proj(s), u2 = proj(a2) - proj(s), w1 = proj(b1) - proj(s), w2 = proj(b2) - proj(s);
        return in_sector(u1, u2, w1) || in_sector(u1, u2, w2) || in_sector(w1, w2, u1) || in_sector(w1, w2, u2);
    }
    if (!(a1_b == 0 && a2_b == 0) && segment_meets_triangle(a1, a2, b, a1_b, a2_b)) return true;
    if (!(b1_a == 0 && b2_a == 0) && segment_meets_triangle(b1, b2, a, b1_a, b2_a)) return true;
    if (b1_a == 0 && b2_a == 0 && coplanar_segment_meets_triangle(b1, b2, a)) return true;
    // An edge from s lying in the other's plane and pointing into it.
    const Projection pb(b), pa(a);
    for (const Vec3* x : {&a1, &a2})
        if ((x == &a1 ? a1_b : a2_b) == 0 && in_sector(pb(b1) - pb(s), pb(b2) - pb(s), pb(*x) - pb(s))) return true;
    for (const Vec3* x : {&b1, &b2})
        if ((x == &b1 ? b1_a : b2_a) == 0 && in_sector(pa(a1) - pa(s), pa(a2) - pa(s), pa(*x) - pa(s))) return true;
    return false;
}

// Triangles sharing the edge (u, v), with third corners p (of a) and q (of b): they meet beyond the edge only
// folded onto each other (coplanar, p and q on the same side of the edge).
bool meet_beyond_shared_edge(const Vec3& u, const Vec3& v, const Vec3& p, const Vec3& q) {
    if (orient3d(u, v, p, q) != 0) return false;
    const Projection proj({u, v, p});
    return orient2d(proj(u), proj(v), proj(p)) * orient2d(proj(u), proj(v), proj(q)) > 0;
}

// Triangles i and j of different faces: do they meet other than in their shared vertices and edge?
bool triangles_collide(const Triangles& t, size_t i, size_t j) {
    const auto &vi = t.vertices[i], &vj = t.vertices[j];
    int shared = 0, si[3], sj[3];
    for (int a = 0; a < 3; ++a)
        for (int b = 0; b < 3; ++b)
            if (vi[a] == vj[b]) si[shared] = a, sj[shared] = b, ++shared;
    const auto &ci = t.corners[i], &cj = t.corners[j];
    switch (shared) {
        case 0: return triangles_intersect(ci, cj);
        case 1: return meet_beyond_shared_vertex(ci, cj, si[0], sj[0]);
        case 2: return meet_beyond_shared_edge(ci[si[0]], ci[si[1]], ci[3 - si[0] - si[1]], cj[3 - sj[0] - sj[1]]);
        default: return false;  // the same triangle twice: a duplicated face, which check_mesh reports as such
    }
}

// A binary tree over triangle boxes, split at the median centroid along the longest axis.
class BoxTree {
public:
    explicit BoxTree(const std::vector<Box3>& boxes) : boxes_(boxes), order_(boxes.size()) {
        for (size_t i = 0; i < order_.size(); ++i) order_[i] = static_cast<uint32_t>(i);
        if (order_.empty()) return;
        nodes_.resize(1);
        build(0, 0, static_cast<uint32_t>(order_.size()));
    }

    // Calls visit(j) for every box j that overlaps `query` (touching counts).
    template <class Visit>
    void overlapping(const Box3& query, Visit&& visit) const {
        if (nodes_.empty()) return;
        uint32_t stack[64];
        int top = 0;
        stack[top++] = 0;
        while (top > 0) {
            const Node& node = nodes_[stack[--top]];
            if (!node.box.intersects(query)) continue;
            if (node.count > 0) {
                for (uint32_t k = node.first; k < node.first + node.count; ++k)
                    if (boxes_[order_[k]].intersects(query)) visit(order_[k]);
            } else {
                stack[top++] = node.first;
                stack[top++] = node.first + 1;
            }
        }
    }

private:
    struct Node {
        Box3 box;
        uint32_t first = 0;  // leaf: first index into order_; inner: the left child (right = first + 1)
        uint32_t count = 0;  // leaf: number of boxes; inner: 0
    };

    // Fills node `index` (already allocated) for boxes order_[begin .. end).
    void build(uint32_t index, uint32_t begin, uint32_t end) {
        Box3 box, centroids;
        for (uint32_t k = begin; k < end; ++k) box.extend(boxes_[order_[k]]), centroids.extend(boxes_[order_[k]].center());
        nodes_[index].box = box;
        if (end - begin <= kLeafSize) {
            nodes_[index].first = begin;
            nodes_[index].count = end - begin;
            return;
        }
        int axis = 0;
        centroids.sizes().maxCoeff(&axis);
        const uint32_t mid = begin + (end - begin) / 2;
        std::nth_element(order_.begin() + begin, order_.begin() + mid, order_.begin() + end, [&](uint32_t a, uint32_t b) {
            const double ca = boxes_[a].center()[axis], cb = boxes_[b].center()[axis];
            return ca < cb || (ca == cb && a < b);
        });
        // Children next to each other, so an inner node needs one index.
        const uint32_t left = static_cast<uint32_t>(nodes_.size());
        nodes_.resize(left + 2);
        nodes_[index].first = left;
        nodes_[index].count = 0;
        build(left, begin, mid);
        build(left + 1, mid, end);
    }

    static constexpr uint32_t kLeafSize = 4;
    const std::vector<Box3>& boxes_;
    std::vector<uint32_t> order_;
    std::vector<Node> nodes_;
};

std::vector<std::pair<uint32_t, uint32_t>> sorted_unique(std::vector<std::pair<uint32_t, uint32_t>> pairs) {
    std::sort(pairs.begin(), pairs.end());
    pairs.erase(std::unique(pairs.begin(), pairs.end()), pairs.end());
    return pairs;
}

}  // namespace

bool triangles_intersect(const std::array<Vec3, 3>& a, const std::array<Vec3, 3>& b) {
    int sb[3], sa[3];
    for (int i = 0; i < 3; ++i) sb[i] = orient3d(a[0], a[1], a[2], b[i]);
    if (sb[0] == sb[1] && sb[1] == sb[2] && sb[0] != 0) return false;
    for (int i = 0; i < 3; ++i) sa[i] = orient3d(b[0], b[1], b[2], a[i]);
    if (sa[0] == sa[1] && sa[1] == sa[2] && sa[0] != 0) return false;
    // Coplanar, or so nearly that every orientation below would be rounding noise read as "touching".
    if ((sb[0] == 0 && sb[1] == 0 && sb[2] == 0) || nearly_coplanar(a, b)) return coplanar_triangles_intersect(a, b);
    // Not coplanar: the intersection, if any, is a segment whose ends lie on edges of a or b.
    for (int i = 0; i < 3; ++i) {
        const int j = (i + 1) % 3;
        if (!(sa[i] == 0 && sa[j] == 0) && segment_meets_triangle(a[i], a[j], b, sa[i], sa[j])) return true;
        if (!(sb[i] == 0 && sb[j] == 0) && segment_meets_triangle(b[i], b[j], a, sb[i], sb[j])) return true;
    }
    // An edge lying in the other's plane: that plane's triangles meet only if the edge meets the triangle.
    for (int i = 0; i < 3; ++i) {
        const int j = (i + 1) % 3;
        if (sa[i] == 0 && sa[j] == 0 && coplanar_segment_meets_triangle(a[i], a[j], b)) return true;
        if (sb[i] == 0 && sb[j] == 0 && coplanar_segment_meets_triangle(b[i], b[j], a)) return true;
    }
    return false;
}

std::vector<std::pair<uint32_t, uint32_t>> find_self_intersections(const PolyMesh& mesh, bool threaded) {
    const Triangles tris = mesh_triangles(mesh);
    const BoxTree tree(tris.boxes);
    tbb::enumerable_thread_specific<std::vector<std::pair<uint32_t, uint32_t>>> found;
    auto run = [&](const tbb::blocked_range<size_t>& range) {
        auto& local = found.local();
        for (size_t i = range.begin(); i != range.end(); ++i) {
            const uint32_t f = tris.face[i];
            tree.overlapping(tris.boxes[i], [&](uint32_t j) {
                const uint32_t g = tris.face[j];
                if (j <= i || g == f) return;
                if (triangles_collide(tris, i, j)) local.emplace_back(std::min(f, g), std::max(f, g));
            });
        }
    };
    const tbb::blocked_range<size_t> all(0, tris.corners.size(), 256);
    if (threaded) tbb::parallel_for(all, run);
    else run(all);
    std::vector<std::pair<uint32_t, uint32_t>> pairs;
    for (const auto& local : found) pairs.insert(pairs.end(), local.begin(), local.end());
    return sorted_unique(std::move(pairs));
}

std::vector<std::pair<uint32_t, uint32_t>> find_self_intersections_brute_force(const PolyMesh& mesh) {
    const Triangles tris = mesh_triangles(mesh);
    std::vector<std::pair<uint32_t, uint32_t>> pairs;
    for (size_t i = 0; i < tris.corners.size(); ++i)
        for (size_t j = i + 1; j < tris.corners.size(); ++j) {
            const uint32_t f = tris.face[i], g = tris.face[j];
            if (f == g) continue;
            if (triangles_collide(tris, i, j)) pairs.emplace_back(std::min(f, g), std::max(f, g));
        }
    return sorted_unique(std::move(pairs));
}

}  // namespace rangequad
