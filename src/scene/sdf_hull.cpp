// Convex hulls and Minkowski sums of convex primitives through their support functions: the solid is cut out
// by the supporting planes in a fixed set of directions (see sdf_solids.h and openscad.h for the accuracy).
#include <algorithm>
#include <array>
#include <cmath>
#include <limits>

#include <Eigen/LU>

#include "rangequad/core/error.h"
#include "rangequad/core/triangle_geometry.h"
#include "rangequad/scene/sdf_solids.h"

namespace rangequad {
namespace {

constexpr double kPi = 3.14159265358979323846;

double box_distance(const Box3& b, const Vec3& p) {
    const Vec3 q = (p - b.center()).cwiseAbs() - 0.5 * b.sizes();
    return q.cwiseMax(0.0).norm() + std::min(q.maxCoeff(), 0.0);
}

Box3 box_from_support(const std::function<double(const Vec3&)>& h) {
    Box3 b;
    for (int i = 0; i < 3; ++i) {
        b.min()[i] = -h(-Vec3::Unit(i));
        b.max()[i] = h(Vec3::Unit(i));
    }
    return b;
}

// f(p) = max_i (n_i . p - h_i) over a few thousand planes, found by branch and bound: the planes are grouped
// by the cube-map cell of their normal, and a group is scanned only when its bound
// |n|max |q| cos(max(0, phi - theta)) - min h'  (q = p - centre, phi the angle between q and the group's mean
// normal a, theta the largest angle between a and the group's normals) can beat the best value so far; the
// cell facing q goes first. Same maximum (and argmax, ties to the lowest
// index) as the plain scan over all planes, at a small fraction of the cost near the surface: the hull of
// eight spheres went from 31 s to render at 82 px across to about a tenth of that.
class ConvexSolid final : public SdfNode {
public:
    ConvexSolid(std::vector<Vec3> normals, const std::vector<double>& offsets, const Box3& box)
        : normals_(std::move(normals)), box_(box), centre_(box.center()) {
        cull_ = box_;
        const double grow = 0.05 * box_.diagonal().norm();
        cull_.min().array() -= grow;
        cull_.max().array() += grow;
        // Offsets about the centre: n . p - h = n . q - (h - n . c).
        centred_offsets_.resize(normals_.size());
        for (size_t i = 0; i < normals_.size(); ++i) centred_offsets_[i] = offsets[i] - normals_[i].dot(centre_);
        std::vector<std::vector<uint32_t>> members(6 * kCells * kCells);
        for (size_t i = 0; i < normals_.size(); ++i) members[cell_of(normals_[i])].push_back(uint32_t(i));
        cell_group_.assign(members.size(), -1);
        for (size_t c = 0; c < members.size(); ++c) {
            if (members[c].empty()) continue;
            Group g;
            Vec3 sum = Vec3::Zero();
            for (uint32_t i : members[c]) sum += normals_[i];
            g.axis = sum.norm() > 0 ? Vec3(sum.normalized()) : normals_[members[c].front()];
            g.lowest_offset = std::numeric_limits<double>::infinity();
            double lowest_cos = 1.0, longest = 0.0;
            for (uint32_t i : members[c]) {
                const double len = normals_[i].norm();
                longest = std::max(longest, len);
                lowest_cos = std::min(lowest_cos, normals_[i].dot(g.axis) / len);
                g.lowest_offset = std::min(g.lowest_offset, centred_offsets_[i]);
            }
            // A little wider than measured, so rounding never prunes a group that holds the maximum.
            const double theta = std::min(kPi, std::acos(std::clamp(lowest_cos, -1.0, 1.0)) + 1e-9);
            g.cos_spread = std::cos(theta), g.sin_spread = std::sin(theta);
            g.longest = longest * (1 + 1e-12);
            g.begin = uint32_t(order_.size());
            order_.insert(order_.end(), members[c].begin(), members[c].end());
            g.end = uint32_t(order_.size());
            cell_group_[c] = int(groups_.size());
            groups_.push_back(g);
        }
    }
    double evaluate(const Vec3& p, Vec3* g) const override {
        // Far from the box its distance is a cheaper lower bound than the planes.
        if (!g && !cull_.contains(p)) return box_distance(box_, p);
        const Vec3 q = p - centre_;
        const double qn = q.norm();
        double best = -std::numeric_limits<double>::infinity();
        uint32_t arg = 0;
        auto scan = [&](const Group& gr) {
            for (uint32_t k = gr.begin; k < gr.end; ++k) {
                const uint32_t i = order_[k];
                const double v = normals_[i].dot(q) - centred_offsets_[i];
                if (v > best || (v == best && i < arg)) best = v, arg = i;
            }
        };
        const int first = qn > 0 ? cell_group_[cell_of(q)] : -1;
        if (first >= 0) scan(groups_[size_t(first)]);
        for (size_t k = 0; k < groups_.size(); ++k) {
            if (int(k) == first) continue;
            const Group& gr = groups_[k];
            // cos(max(0, phi - theta)) from cos phi = a . q / |q|.
            const double c = qn > 0 ? gr.axis.dot(q) / qn : 1.0;
            const double reach = c >= gr.cos_spread ? 1.0 : c * gr.cos_spread + std::sqrt(std::max(0.0, 1 - c * c)) * gr.sin_spread;
            if (gr.longest * qn * reach - gr.lowest_offset >= best - 1e-12 * (1 + std::abs(best))) scan(gr);
        }
        if (g) *g = normals_[arg];
        return best;
    }
    Box3 bounds() const override { return box_; }
    bool exact() const override { return false; }
    int primitive_count() const override { return 1; }

private:
    static constexpr int kCells = 6;  // per cube face and axis: 216 cells, ~14 planes each for 3000 planes
    struct Group {
        Vec3 axis = Vec3::Zero();
        double cos_spread = 1.0, sin_spread = 0.0, longest = 1.0, lowest_offset = 0.0;
        uint32_t begin = 0, end = 0;  // range in order_
    };
    static size_t cell_of(const Vec3& d) {
        const Vec3 a = d.cwiseAbs();
        const int axis = a.x() >= a.y() && a.x() >= a.z() ? 0 : a.y() >= a.z() ? 1 : 2;
        const int face = 2 * axis + (d[axis] < 0 ? 1 : 0);
        const double u = d[(axis + 1) % 3] / a[axis], v = d[(axis + 2) % 3] / a[axis];  // in [-1, 1]
        auto bin = [](double t) { return std::clamp(int((t + 1.0) * 0.5 * kCells), 0, kCells - 1); };
        return size_t(face * kCells * kCells + bin(u) * kCells + bin(v));
    }
    std::vector<Vec3> normals_;
    std::vector<double> centred_offsets_;
    std::vector<uint32_t> order_;      // plane indices grouped by cell
    std::vector<Group> groups_;
    std::vector<int> cell_group_;      // cell -> group (-1: no plane)
    Box3 box_, cull_;
    Vec3 centre_;
};

// dist(p, K) - r for the convex hull K of a few points: inside K the deepest facet plane (exact inside a convex
// set), outside the nearest of K's boundary triangles (or segment, or point, when K is flat or thinner).
class RoundedHull final : public SdfNode {
public:
    RoundedHull(std::vector<Vec3> points, std::vector<std::array<Vec3, 3>> triangles, std::vector<int> plane_of_triangle,
                std::vector<Vec3> normals, std::vector<double> offsets, double radius)
        : points_(std::move(points)), triangles_(std::move(triangles)), plane_of_triangle_(std::move(plane_of_triangle)),
          normals_(std::move(normals)), offsets_(std::move(offsets)), r_(radius) {
        for (const auto& q : points_) box_.extend(q);
        box_.min().array() -= r_;
        box_.max().array() += r_;
        cull_ = box_;
        const double grow = 0.05 * box_.diagonal().norm();
        cull_.min().array() -= grow;
        cull_.max().array() += grow;
    }
    double evaluate(const Vec3& p, Vec3* g) const override {
        if (!g && !cull_.contains(p)) return box_distance(box_, p);
        // Plane values, on the stack for the few facets of corner spheres.
        constexpr size_t kStack = 64;
        double stack_values[kStack];
        std::vector<double> heap_values;
        double* values = stack_values;
        if (normals_.size() > kStack) heap_values.resize(normals_.size()), values = heap_values.data();
        if (!normals_.empty()) {  // a solid K: inside it the deepest plane is the distance
            double best = -std::numeric_limits<double>::infinity();
            size_t arg = 0;
            for (size_t i = 0; i < normals_.size(); ++i) {
                const double v = values[i] = normals_[i].dot(p) - offsets_[i];
                if (v > best) best = v, arg = i;
            }
            if (best <= 0) {
                if (g) *g = normals_[arg];
                return best - r_;
            }
        }
        Vec3 nearest = points_.front();
        double d2 = (p - nearest).squaredNorm();
        auto consider = [&](const Vec3& q) {
            const double e = (p - q).squaredNorm();
            if (e < d2) d2 = e, nearest = q;
        };
        if (!triangles_.empty()) {
            // Outside a solid K the nearest point lies on a facet that faces p.
            for (size_t i = 0; i < triangles_.size(); ++i) {
                const int plane = plane_of_triangle_[i];
                if (plane >= 0 && values[plane] < 0) continue;
                const auto& t = triangles_[i];
                consider(closest_point_on_triangle(p, t[0], t[1], t[2]));
            }
        } else if (points_.size() == 2) {  // collinear centres: the segment between the extremes
            const Vec3 a = points_[0], d = points_[1] - points_[0];
            consider(a + std::clamp((p - a).dot(d) / d.squaredNorm(), 0.0, 1.0) * d);
        }
        const double d = std::sqrt(d2);
        if (g) *g = d > 0 ? Vec3((p - nearest) / d) : (normals_.empty() ? Vec3::UnitZ() : normals_.front());
        return d - r_;
    }
    Box3 bounds() const override { return box_; }
    bool exact() const override { return true; }
    int primitive_count() const override { return 1; }

private:
    std::vector<Vec3> points_;
    std::vector<std::array<Vec3, 3>> triangles_;
    std::vector<int> plane_of_triangle_;  // its facet plane (-1 when K is flat)
    std::vector<Vec3> normals_;  // outward facet planes of a solid K (none when K is flat)
    std::vector<double> offsets_;
    double r_;
    Box3 box_, cull_;
};

}  // namespace

SdfNodePtr make_rounded_hull(std::vector<Vec3> centres, double radius) {
    if (centres.empty()) throw InputError("make_rounded_hull: no centres");
    if (centres.size() > 64) throw InputError("make_rounded_hull: " + std::to_string(centres.size()) + " centres (at most 64)");
    if (!(radius >= 0) || !std::isfinite(radius)) throw InputError("make_rounded_hull: radius " + std::to_string(radius));
    Box3 span;
    for (const auto& c : centres) span.extend(c);
    const double eps = 1e-9 * std::max(1.0, span.diagonal().norm());
    std::vector<Vec3> pts;  // without repeats
    for (const auto& c : centres)
        if (std::none_of(pts.begin(), pts.end(), [&](const Vec3& q) { return (q - c).norm() <= eps; })) pts.push_back(c);
    std::vector<std::array<Vec3, 3>> triangles;
    std::vector<int> plane_of_triangle;
    std::vector<Vec3> normals;
    std::vector<double> offsets;
    const size_t n = pts.size();
    for (size_t i = 0; i < n; ++i)
        for (size_t j = i + 1; j < n; ++j)
            for (size_t k = j + 1; k < n; ++k) {
                Vec3 nrm = (pts[j] - pts[i]).cross(pts[k] - pts[i]);
                if (nrm.norm() <= 1e-12 * std::max(1.0, span.diagonal().squaredNorm())) continue;  // collinear triple
                nrm.normalize();
                const double d = nrm.dot(pts[i]);
                bool below = true, above = true;
                for (const auto& v : pts) {
                    const double e = nrm.dot(v) - d;
                    below = below && e <= eps;
                    above = above && e >= -eps;
                }
                if (!below && !above) continue;  // not on the hull's boundary
                // Triangles of a hull face (coplanar centres give overlapping ones: the minimum is unchanged).
                triangles.push_back({pts[i], pts[j], pts[k]});
                if (below && above) {  // every centre on this plane: K is flat, no facet plane
                    plane_of_triangle.push_back(-1);
                    continue;
                }
                plane_of_triangle.push_back(int(normals.size()));
                normals.push_back(below ? nrm : Vec3(-nrm));
                offsets.push_back(below ? d : -d);
            }
    if (triangles.empty() && n > 2) {  // collinear: keep the two extreme centres
        size_t a = 0, b = 0;
        for (size_t i = 0; i < n; ++i)
            for (size_t j = 0; j < n; ++j)
                if ((pts[i] - pts[j]).squaredNorm() > (pts[a] - pts[b]).squaredNorm()) a = i, b = j;
        pts = {pts[a], pts[b]};
    }
    return std::make_shared<RoundedHull>(std::move(pts), std::move(triangles), std::move(plane_of_triangle), std::move(normals), std::move(offsets), radius);
}


ConvexSupport convex_sphere(double r) {
    ConvexSupport s;
    s.support = [r](const Vec3& n) { return r * n.norm(); };
    s.box = Box3(Vec3::Constant(-r), Vec3::Constant(r));
    s.reference_points = {Vec3::Zero()};
    return s;
}

ConvexSupport convex_box(const Vec3& size) {
    const Vec3 h = 0.5 * size;
    ConvexSupport s;
    s.support = [h](const Vec3& n) { return n.cwiseAbs().dot(h); };
    s.box = Box3(-h, h);
    for (int i = 0; i < 3; ++i) s.face_normals.push_back(Vec3::Unit(i)), s.face_normals.push_back(-Vec3::Unit(i));
    for (int i = 0; i < 8; ++i) s.reference_points.push_back(s.box.corner(Box3::CornerType(i)));
    return s;
}

ConvexSupport convex_frustum(double r0, double r1, double height) {
    const double z = 0.5 * height;
    ConvexSupport s;
    s.support = [=](const Vec3& n) {
        const double lateral = std::sqrt(n.x() * n.x() + n.y() * n.y());
        return std::max(-n.z() * z + r0 * lateral, n.z() * z + r1 * lateral);
    };
    const double r = std::max(r0, r1);
    s.box = Box3(Vec3(-r, -r, -z), Vec3(r, r, z));
    s.face_normals = {Vec3::UnitZ(), -Vec3::UnitZ()};
    s.reference_points = {Vec3(0, 0, -z), Vec3(0, 0, z)};
    return s;
}

ConvexSupport convex_points(std::vector<Vec3> points) {
    if (points.empty()) throw InputError("convex hull of no points");
    ConvexSupport s;
    for (const auto& v : points) s.box.extend(v);
    s.support = [pts = std::move(points)](const Vec3& n) {
        double m = -std::numeric_limits<double>::infinity();
        for (const auto& v : pts) m = std::max(m, n.dot(v));
        return m;
    };
    return s;
}

ConvexSupport convex_polytope(std::vector<Vec3> points) {
    ConvexSupport s = convex_points(points);
    const double eps = 1e-9 * std::max(1.0, s.box.diagonal().norm());
    const size_t n = points.size();
    for (size_t i = 0; i < n; ++i)
        for (size_t j = i + 1; j < n; ++j)
            for (size_t k = j + 1; k < n; ++k) {
                Vec3 nrm = (points[j] - points[i]).cross(points[k] - points[i]);
                const double len = nrm.norm();
                if (len < eps) continue;
                nrm /= len;
                const double d = nrm.dot(points[i]);
                bool below = true, above = true;
                for (const auto& v : points) {
                    const double e = nrm.dot(v) - d;
                    below = below && e <= eps;
                    above = above && e >= -eps;
                }
                if (below) s.face_normals.push_back(nrm);
                if (above) s.face_normals.push_back(-nrm);
            }
    s.reference_points = std::move(points);
    return s;
}

ConvexSupport convex_transform(const ConvexSupport& child, const Mat4& m) {
    const Mat3 a = m.topLeftCorner<3, 3>();
    const Vec3 t = m.topRightCorner<3, 1>();
    const Mat3 at = a.transpose();
    const Mat3 normal_map = a.inverse().transpose();
    ConvexSupport s;
    s.support = [h = child.support, at, t](const Vec3& n) { return h(at * n) + n.dot(t); };
    for (int i = 0; i < 8; ++i) s.box.extend(a * child.box.corner(Box3::CornerType(i)) + t);
    for (const auto& n : child.face_normals) s.face_normals.push_back((normal_map * n).normalized());
    for (const auto& r : child.reference_points) s.reference_points.push_back(a * r + t);
    return s;
}

ConvexSupport convex_hull_of(std::vector<ConvexSupport> parts) {
    if (parts.empty()) throw InputError("hull of nothing");
    if (parts.size() == 1) return parts.front();
    ConvexSupport s;
    std::vector<std::function<double(const Vec3&)>> hs;
    for (auto& p : parts) {
        hs.push_back(p.support);
        s.box.extend(p.box);
        s.face_normals.insert(s.face_normals.end(), p.face_normals.begin(), p.face_normals.end());
        s.reference_points.insert(s.reference_points.end(), p.reference_points.begin(), p.reference_points.end());
    }
    s.support = [hs](const Vec3& n) {
        double m = -std::numeric_limits<double>::infinity();
        for (const auto& h : hs) m = std::max(m, h(n));
        return m;
    };
    return s;
}

ConvexSupport convex_minkowski_sum(std::vector<ConvexSupport> parts) {
    if (parts.empty()) throw InputError("minkowski sum of nothing");
    if (parts.size() == 1) return parts.front();
    ConvexSupport s;
    std::vector<std::function<double(const Vec3&)>> hs;
    Vec3 lo = Vec3::Zero(), hi = Vec3::Zero();
    for (auto& p : parts) {
        hs.push_back(p.support);
        lo += p.box.min(), hi += p.box.max();
        s.face_normals.insert(s.face_normals.end(), p.face_normals.begin(), p.face_normals.end());
    }
    s.box = Box3(lo, hi);
    s.support = [hs](const Vec3& n) {
        double m = 0.0;
        for (const auto& h : hs) m += h(n);
        return m;
    };
    return s;
}

SdfNodePtr make_convex_solid(const ConvexSupport& solid, const ConvexSolidOptions& options) {
    if (!solid.support) throw InputError("convex solid without a support function");
    std::vector<Vec3> dirs;
    for (int i = 0; i < 3; ++i) dirs.push_back(Vec3::Unit(i)), dirs.push_back(-Vec3::Unit(i));
    dirs.insert(dirs.end(), solid.face_normals.begin(), solid.face_normals.end());
    const int n = options.lattice_directions;
    // Arcs between known face normals: the rounded edges of boxes offset by spheres (and of hulls of spheres at box
    // corners) are cylinders whose normals sweep these arcs; lattice directions off the arc would tilt the plane
    // along the edge's length.
    if (n > 0) {
        std::vector<Vec3> known;
        for (const auto& d : dirs) {
            bool dup = false;
            for (const auto& k : known) dup = dup || k.dot(d) > 1 - 1e-12;
            if (!dup) known.push_back(d.normalized());
        }
        if (known.size() <= 32)
            for (size_t i = 0; i < known.size(); ++i)
                for (size_t j = i + 1; j < known.size(); ++j) {
                    const double c = known[i].dot(known[j]);
                    if (c < -1 + 1e-9) continue;  // opposite: no unique arc
                    for (int k = 1; k < 64; ++k) dirs.push_back((known[i] + (known[j] - known[i]) * (k / 64.0)).normalized());
                }
    }
    const double golden = kPi * (3.0 - std::sqrt(5.0));
    for (int i = 0; i < n; ++i) {
        const double z = 1.0 - (2.0 * i + 1.0) / n, r = std::sqrt(std::max(0.0, 1.0 - z * z));
        dirs.emplace_back(r * std::cos(golden * i), r * std::sin(golden * i), z);
    }
    // Planes through three reference points (sphere and disk centres, box corners): the flat faces of hulls
    // of equal spheres and of parallel equal cylinders have these normals.
    const auto& refs = solid.reference_points;
    if (n > 0 && refs.size() >= 3 && refs.size() <= 16) {
        const double eps = 1e-9 * std::max(1.0, solid.box.diagonal().norm());
        for (size_t i = 0; i < refs.size(); ++i)
            for (size_t j = i + 1; j < refs.size(); ++j)
                for (size_t k = j + 1; k < refs.size(); ++k) {
                    const Vec3 c = (refs[j] - refs[i]).cross(refs[k] - refs[i]);
                    if (c.norm() < eps) continue;
                    dirs.push_back(c.normalized());
                    dirs.push_back(-c.normalized());
                }
    }
    std::vector<Vec3> normals;
    std::vector<double> offsets;
    for (const auto& d : dirs) {
        if (!d.allFinite() || d.norm() < 0.5) continue;
        const double h = solid.support(d);
        if (!std::isfinite(h)) throw InputError("convex solid: a support value is not finite");
        normals.push_back(d);
        offsets.push_back(h);
    }
    const Box3 box = box_from_support(solid.support);
    if (box.isEmpty() || !box.min().allFinite() || !box.max().allFinite())
        throw InputError("convex solid: empty or unbounded");
    return std::make_shared<ConvexSolid>(std::move(normals), offsets, box);
}

}  // namespace rangequad
