// Convex hulls and Minkowski sums of convex primitives through their support functions: the solid is cut out
// by the supporting planes in a fixed set of directions (see sdf_solids.h and openscad.h for the accuracy).
#include <algorithm>
#include <cmath>
#include <limits>

#include <Eigen/LU>

#include "rangequad/core/error.h"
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

class ConvexSolid final : public SdfNode {
public:
    ConvexSolid(std::vector<Vec3> normals, std::vector<double> offsets, const Box3& box)
        : normals_(std::move(normals)), offsets_(std::move(offsets)), box_(box) {
        cull_ = box_;
        const double grow = 0.05 * box_.diagonal().norm();
        cull_.min().array() -= grow;
        cull_.max().array() += grow;
    }
    double evaluate(const Vec3& p, Vec3* g) const override {
        // Far from the box its distance is a cheaper lower bound than the planes.
        if (!g && !cull_.contains(p)) return box_distance(box_, p);
        double best = -std::numeric_limits<double>::infinity();
        size_t arg = 0;
        for (size_t i = 0; i < normals_.size(); ++i) {
            const double v = normals_[i].dot(p) - offsets_[i];
            if (v > best) best = v, arg = i;
        }
        if (g) *g = normals_[arg];
        return best;
    }
    Box3 bounds() const override { return box_; }
    bool exact() const override { return false; }
    int primitive_count() const override { return 1; }

private:
    std::vector<Vec3> normals_;
    std::vector<double> offsets_;
    Box3 box_, cull_;
};

}  // namespace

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
    return std::make_shared<ConvexSolid>(std::move(normals), std::move(offsets), box);
}

}  // namespace rangequad
