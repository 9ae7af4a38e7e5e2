// A closed triangle mesh as an exact SDF node: nearest-triangle distance, sign by generalized winding number.
#include <algorithm>
#include <cmath>
#include <limits>
#include <string>

#include "rangequad/core/error.h"
#include "rangequad/scene/sdf_solids.h"

namespace rangequad {
namespace {

constexpr double kPi = 3.14159265358979323846;

// Squared distance from p to triangle abc (closest point by region classification).
double squared_distance_to_triangle(const Vec3& p, const Vec3& a, const Vec3& b, const Vec3& c) {
    const Vec3 ab = b - a, ac = c - a, ap = p - a;
    const double d1 = ab.dot(ap), d2 = ac.dot(ap);
    if (d1 <= 0 && d2 <= 0) return ap.squaredNorm();
    const Vec3 bp = p - b;
    const double d3 = ab.dot(bp), d4 = ac.dot(bp);
    if (d3 >= 0 && d4 <= d3) return bp.squaredNorm();
    const double vc = d1 * d4 - d3 * d2;
    if (vc <= 0 && d1 >= 0 && d3 <= 0) return (ap - d1 / (d1 - d3) * ab).squaredNorm();
    const Vec3 cp = p - c;
    const double d5 = ab.dot(cp), d6 = ac.dot(cp);
    if (d6 >= 0 && d5 <= d6) return cp.squaredNorm();
    const double vb = d5 * d2 - d1 * d6;
    if (vb <= 0 && d2 >= 0 && d6 <= 0) return (ap - d2 / (d2 - d6) * ac).squaredNorm();
    const double va = d3 * d6 - d5 * d4;
    if (va <= 0 && (d4 - d3) >= 0 && (d5 - d6) >= 0)
        return (bp - (d4 - d3) / ((d4 - d3) + (d5 - d6)) * (c - b)).squaredNorm();
    const double denom = 1.0 / (va + vb + vc);
    const double v = vb * denom, w = vc * denom;
    return (ap - ab * v - ac * w).squaredNorm();
}

// Signed solid angle of triangle abc seen from p (Van Oosterom and Strackee 1983).
double solid_angle(const Vec3& p, const Vec3& a, const Vec3& b, const Vec3& c) {
    const Vec3 x = a - p, y = b - p, z = c - p;
    const double lx = x.norm(), ly = y.norm(), lz = z.norm();
    const double num = x.dot(y.cross(z));
    const double den = lx * ly * lz + x.dot(y) * lz + y.dot(z) * lx + z.dot(x) * ly;
    return 2.0 * std::atan2(num, den);
}

class Polyhedron final : public SdfNode {
public:
    explicit Polyhedron(const TriangleMesh& m) : mesh_(m), box_(m.bounds()) {
        cull_ = box_;
        const double grow = 0.05 * box_.diagonal().norm();
        cull_.min().array() -= grow;
        cull_.max().array() += grow;
        h_ = 1e-7 * box_.diagonal().norm();
    }
    double evaluate(const Vec3& p, Vec3* g) const override {
        if (g) {
            Vec3 d;
            for (int i = 0; i < 3; ++i) {
                Vec3 a = p, b = p;
                a[i] += h_, b[i] -= h_;
                d[i] = evaluate(a, nullptr) - evaluate(b, nullptr);
            }
            *g = d.norm() > 0 ? Vec3(d.normalized()) : Vec3::UnitZ();
        }
        if (!cull_.contains(p)) {  // the box distance is a cheaper lower bound out here
            const Vec3 q = (p - box_.center()).cwiseAbs() - 0.5 * box_.sizes();
            return q.cwiseMax(0.0).norm();
        }
        double d2 = std::numeric_limits<double>::infinity(), winding = 0.0;
        for (const auto& t : mesh_.triangles) {
            const Vec3 &a = mesh_.vertices[t[0]], &b = mesh_.vertices[t[1]], &c = mesh_.vertices[t[2]];
            d2 = std::min(d2, squared_distance_to_triangle(p, a, b, c));
            winding += solid_angle(p, a, b, c);
        }
        const double d = std::sqrt(d2);
        return std::abs(winding) > 2.0 * kPi ? -d : d;  // |winding number| > 1/2
    }
    Box3 bounds() const override { return box_; }
    bool exact() const override { return true; }
    int primitive_count() const override { return 1; }

private:
    TriangleMesh mesh_;
    Box3 box_, cull_;
    double h_;
};

}  // namespace

SdfNodePtr make_polyhedron(const TriangleMesh& mesh) {
    if (mesh.triangles.empty()) throw InputError("polyhedron has no faces");
    for (const auto& v : mesh.vertices)
        if (!v.allFinite()) throw InputError("polyhedron has a non-finite point");
    for (size_t i = 0; i < mesh.triangles.size(); ++i)
        for (uint32_t k : mesh.triangles[i])
            if (k >= mesh.vertices.size())
                throw InputError("polyhedron face " + std::to_string(i) + " uses point " + std::to_string(k) +
                                 " of " + std::to_string(mesh.vertices.size()));
    return std::make_shared<Polyhedron>(mesh);
}

}  // namespace rangequad
