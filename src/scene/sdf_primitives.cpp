// Exact signed distances of the analytic primitives (each derived from the closest-point geometry of the
// shape; solids of revolution reduce to a 2D distance in their meridian half-plane).
#include <algorithm>
#include <cmath>
#include <limits>

#include "rangequad/core/error.h"
#include "rangequad/scene/sdf.h"

namespace rangequad {
namespace {

constexpr double kInf = std::numeric_limits<double>::infinity();

class Sphere final : public SdfNode {
public:
    explicit Sphere(double r) : r_(r) {}
    double evaluate(const Vec3& p, Vec3* g) const override {
        const double n = p.norm();
        if (g) *g = n > 0.0 ? Vec3(p / n) : Vec3::UnitZ();
        return n - r_;
    }
    Box3 bounds() const override { return Box3(Vec3::Constant(-r_), Vec3::Constant(r_)); }
    bool exact() const override { return true; }
    int primitive_count() const override { return 1; }

private:
    double r_;
};

// Distance to the box of half extents h, with gradient. The value-only path is the hot one (every march
// step), so it is plain scalar code.
double box_distance(const Vec3& p, const Vec3& h, Vec3* g) {
    const double qx = std::abs(p.x()) - h.x(), qy = std::abs(p.y()) - h.y(), qz = std::abs(p.z()) - h.z();
    const double ox = std::max(qx, 0.0), oy = std::max(qy, 0.0), oz = std::max(qz, 0.0);
    const double out2 = ox * ox + oy * oy + oz * oz;
    const double inside = std::min(std::max({qx, qy, qz}), 0.0);
    if (!g) return std::sqrt(out2) + inside;
    const double out_len = std::sqrt(out2);
    const Vec3 s(p.x() < 0 ? -1.0 : 1.0, p.y() < 0 ? -1.0 : 1.0, p.z() < 0 ? -1.0 : 1.0);
    if (out_len > 0.0) {
        *g = Vec3(ox / out_len * s.x(), oy / out_len * s.y(), oz / out_len * s.z());
    } else {
        const int axis = qx >= qy && qx >= qz ? 0 : (qy >= qz ? 1 : 2);
        *g = Vec3::Zero();
        (*g)[axis] = s[axis];
    }
    return out_len + inside;
}

class Box final : public SdfNode {
public:
    Box(const Vec3& half, double rounding) : half_(half), rounding_(rounding) {}
    double evaluate(const Vec3& p, Vec3* g) const override {
        return box_distance(p, half_ - Vec3::Constant(rounding_), g) - rounding_;
    }
    Box3 bounds() const override { return Box3(-half_, half_); }
    bool exact() const override { return true; }
    int primitive_count() const override { return 1; }

private:
    Vec3 half_;
    double rounding_;
};

class Torus final : public SdfNode {
public:
    Torus(double major, double minor) : major_(major), minor_(minor) {}
    double evaluate(const Vec3& p, Vec3* g) const override {
        const double rho = std::sqrt(p.x() * p.x() + p.y() * p.y());
        const double qx = rho - major_, qz = p.z();
        const double len = std::sqrt(qx * qx + qz * qz);
        if (g) {
            if (len > 0.0 && rho > 0.0)
                *g = Vec3(qx / len * p.x() / rho, qx / len * p.y() / rho, qz / len);
            else
                *g = Vec3::UnitZ();
        }
        return len - minor_;
    }
    Box3 bounds() const override {
        const double e = major_ + minor_;
        return Box3(Vec3(-e, -e, -minor_), Vec3(e, e, minor_));
    }
    bool exact() const override { return true; }
    int primitive_count() const override { return 1; }

private:
    double major_, minor_;
};

// Lifts a gradient in the meridian plane (d/drho, d/dz) to 3D.
Vec3 lift_meridian_gradient(const Vec3& p, double rho, double g_rho, double g_z) {
    if (rho > 0.0) return Vec3(g_rho * p.x() / rho, g_rho * p.y() / rho, g_z);
    return Vec3(0.0, 0.0, g_z);
}

class Cylinder final : public SdfNode {
public:
    Cylinder(double r, double half_height) : r_(r), h_(half_height) {}
    double evaluate(const Vec3& p, Vec3* g) const override {
        const double rho = std::sqrt(p.x() * p.x() + p.y() * p.y());
        const double dx = rho - r_, dz = std::abs(p.z()) - h_;
        const double ox = std::max(dx, 0.0), oz = std::max(dz, 0.0);
        const double out_len = std::sqrt(ox * ox + oz * oz);
        const double sz = p.z() < 0 ? -1.0 : 1.0;
        if (g) {
            if (out_len > 0.0)
                *g = lift_meridian_gradient(p, rho, ox / out_len, sz * oz / out_len);
            else if (dx > dz)
                *g = lift_meridian_gradient(p, rho, 1.0, 0.0);
            else
                *g = Vec3(0.0, 0.0, sz);
        }
        return out_len + std::min(std::max(dx, dz), 0.0);
    }
    Box3 bounds() const override { return Box3(Vec3(-r_, -r_, -h_), Vec3(r_, r_, h_)); }
    bool exact() const override { return true; }
    int primitive_count() const override { return 1; }

private:
    double r_, h_;
};

class Capsule final : public SdfNode {
public:
    Capsule(const Vec3& a, const Vec3& b, double r) : a_(a), b_(b), r_(r) {}
    double evaluate(const Vec3& p, Vec3* g) const override {
        const Vec3 pa = p - a_, ba = b_ - a_;
        const double len2 = ba.squaredNorm();
        const double h = len2 > 0.0 ? std::clamp(pa.dot(ba) / len2, 0.0, 1.0) : 0.0;
        const Vec3 d = pa - h * ba;
        const double n = d.norm();
        if (g) *g = n > 0.0 ? Vec3(d / n) : Vec3::UnitZ();
        return n - r_;
    }
    Box3 bounds() const override {
        Box3 b(a_.cwiseMin(b_), a_.cwiseMax(b_));
        b.min().array() -= r_;
        b.max().array() += r_;
        return b;
    }
    bool exact() const override { return true; }
    int primitive_count() const override { return 1; }

private:
    Vec3 a_, b_;
    double r_;
};

// Capped cone: in the meridian half-plane (rho >= 0, z) the solid is the trapezoid with corners
// (0,-h) (r1,-h) (r2,h) (0,h). Its distance is the distance to the three edges off the axis.
class Cone final : public SdfNode {
public:
    Cone(double r1, double r2, double h) : r1_(r1), r2_(r2), h_(h) {}
    double evaluate(const Vec3& p, Vec3* g) const override {
        const double rho = std::sqrt(p.x() * p.x() + p.y() * p.y());
        const double z = p.z();
        const double c[4][2] = {{0.0, -h_}, {r1_, -h_}, {r2_, h_}, {0.0, h_}};
        double best = kInf, bx = 0.0, bz = 0.0;  // closest boundary point
        for (int e = 0; e < 3; ++e) {
            const double ax = c[e][0], az = c[e][1], ex = c[e + 1][0] - ax, ez = c[e + 1][1] - az;
            const double len2 = ex * ex + ez * ez;
            if (len2 == 0.0) continue;
            const double t = std::clamp(((rho - ax) * ex + (z - az) * ez) / len2, 0.0, 1.0);
            const double qx = ax + t * ex, qz = az + t * ez;
            const double d2 = (rho - qx) * (rho - qx) + (z - qz) * (z - qz);
            if (d2 < best) best = d2, bx = qx, bz = qz;
        }
        // Inside the trapezoid: between the caps and left of the slanted side (counter-clockwise corners).
        const double sx = r2_ - r1_, sz = 2.0 * h_;
        const bool inside = std::abs(z) <= h_ && (sx * (z + h_) - sz * (rho - r1_)) >= 0.0;
        const double d = std::sqrt(best);
        if (g) {
            double gr = 0.0, gz = 1.0;
            if (d > 0.0) {
                gr = (rho - bx) / d;
                gz = (z - bz) / d;
                if (inside) gr = -gr, gz = -gz;
            } else {
                gz = z < 0 ? -1.0 : 1.0;
            }
            *g = lift_meridian_gradient(p, rho, gr, gz);
        }
        return inside ? -d : d;
    }
    Box3 bounds() const override {
        const double r = std::max(r1_, r2_);
        return Box3(Vec3(-r, -r, -h_), Vec3(r, r, h_));
    }
    bool exact() const override { return true; }
    int primitive_count() const override { return 1; }

private:
    double r1_, r2_, h_;
};

class HalfSpace final : public SdfNode {
public:
    HalfSpace(const Vec3& n, double offset) : n_(n), offset_(offset) {}
    double evaluate(const Vec3& p, Vec3* g) const override {
        if (g) *g = n_;
        return n_.dot(p) - offset_;
    }
    Box3 bounds() const override { return Box3(Vec3::Constant(-kInf), Vec3::Constant(kInf)); }
    bool exact() const override { return true; }
    int primitive_count() const override { return 1; }

private:
    Vec3 n_;
    double offset_;
};

void require_positive(double v, const char* what) {
    if (!(v > 0.0) || !std::isfinite(v)) throw InputError(std::string(what) + " must be positive, got " + std::to_string(v));
}
void require_non_negative(double v, const char* what) {
    if (!(v >= 0.0) || !std::isfinite(v))
        throw InputError(std::string(what) + " must be zero or positive, got " + std::to_string(v));
}

}  // namespace

SdfNodePtr make_sphere(double radius) {
    require_positive(radius, "radius");
    return std::make_shared<Sphere>(radius);
}

SdfNodePtr make_box(const Vec3& size) {
    for (int i = 0; i < 3; ++i) require_positive(size[i], "size");
    return std::make_shared<Box>(size / 2.0, 0.0);
}

SdfNodePtr make_rounded_box(const Vec3& size, double corner_radius) {
    for (int i = 0; i < 3; ++i) require_positive(size[i], "size");
    require_non_negative(corner_radius, "radius");
    if (corner_radius > size.minCoeff() / 2.0)
        throw InputError("radius must be at most half the smallest size (" + std::to_string(size.minCoeff() / 2.0) +
                         "), got " + std::to_string(corner_radius));
    return std::make_shared<Box>(size / 2.0, corner_radius);
}

SdfNodePtr make_torus(double major_radius, double minor_radius) {
    require_positive(major_radius, "major_radius");
    require_positive(minor_radius, "minor_radius");
    return std::make_shared<Torus>(major_radius, minor_radius);
}

SdfNodePtr make_cylinder(double radius, double height) {
    require_positive(radius, "radius");
    require_positive(height, "height");
    return std::make_shared<Cylinder>(radius, height / 2.0);
}

SdfNodePtr make_capsule(const Vec3& a, const Vec3& b, double radius) {
    require_positive(radius, "radius");
    if (!a.allFinite() || !b.allFinite()) throw InputError("capsule end points must be finite");
    return std::make_shared<Capsule>(a, b, radius);
}

SdfNodePtr make_cone(double bottom_radius, double top_radius, double height) {
    require_non_negative(bottom_radius, "bottom_radius");
    require_non_negative(top_radius, "top_radius");
    require_positive(height, "height");
    if (bottom_radius == 0.0 && top_radius == 0.0) throw InputError("a cone needs a positive bottom_radius or top_radius");
    return std::make_shared<Cone>(bottom_radius, top_radius, height / 2.0);
}

SdfNodePtr make_half_space(const Vec3& normal, double offset) {
    const double n = normal.norm();
    if (!(n > 0.0) || !std::isfinite(n)) throw InputError("half_space normal must be a non-zero vector");
    if (!std::isfinite(offset)) throw InputError("half_space offset must be finite");
    return std::make_shared<HalfSpace>(normal / n, offset / n);
}

}  // namespace rangequad
