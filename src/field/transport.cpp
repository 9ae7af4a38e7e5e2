// Moving tangent vectors between the tangent planes of two graph nodes, and reading the cross-field's
// rotation across an edge: the discrete Levi-Civita connection of Bommes et al. 2009 (Sec. 3, the
// "parallel transport" across a dihedral hinge), generalised from a shared mesh edge to any pair of normals.
#include <cmath>

#include "field_internal.h"
#include "rangequad/field/cross_field.h"

namespace rangequad {

namespace field_detail {

TangentFrame tangent_frame(const Vec3& n) {
    // The coordinate axis least aligned with n, made tangent: deterministic, and never degenerate since that
    // axis is at least 54.7 degrees from n. The frame may jump between nodes; the connection absorbs that.
    int k = 0;
    if (std::abs(n.y()) < std::abs(n[k])) k = 1;
    if (std::abs(n.z()) < std::abs(n[k])) k = 2;
    Vec3 axis = Vec3::Zero();
    axis[k] = 1.0;
    TangentFrame f;
    f.e1 = (axis - n * n.dot(axis)).normalized();
    f.e2 = n.cross(f.e1);
    return f;
}

}  // namespace field_detail

Vec3 transport(const Vec3& v, const Vec3& from, const Vec3& to) {
    const double c = from.dot(to);
    const Vec3 axis = from.cross(to);  // sin(angle) * unit axis
    if (c > -1.0 + 1e-10) {
        // Rodrigues' formula with the unnormalised axis: (1 - cos) / sin^2 = 1 / (1 + cos).
        return c * v + axis.cross(v) + axis * (axis.dot(v) / (1.0 + c));
    }
    // Opposite normals: every axis in the plane is a smallest rotation; pick one deterministically and turn
    // by pi about it.
    const Vec3 a = field_detail::tangent_frame(from).e1;
    return 2.0 * a.dot(v) * a - v;
}

namespace {

// Signed angle (about normal_b, counter-clockwise) from the transported u_a to u_b, in (-pi, pi].
double transported_angle(const Vec3& normal_a, const Vec3& u_a, const Vec3& normal_b, const Vec3& u_b) {
    const Vec3 t = transport(u_a, normal_a, normal_b);
    return std::atan2(normal_b.dot(t.cross(u_b)), t.dot(u_b));
}

// The multiple of pi/2 nearest to alpha, rounding the midpoints so the residual lies in (-pi/4, pi/4].
int nearest_quarter(double alpha) { return int(std::ceil(alpha / (0.5 * M_PI) - 0.5)); }

}  // namespace

int cross_matching(const Vec3& normal_a, const Vec3& u_a, const Vec3& normal_b, const Vec3& u_b) {
    const int k = nearest_quarter(transported_angle(normal_a, u_a, normal_b, u_b));
    return ((k % 4) + 4) % 4;
}

double cross_rotation_angle(const Vec3& normal_a, const Vec3& u_a, const Vec3& normal_b, const Vec3& u_b) {
    const double alpha = transported_angle(normal_a, u_a, normal_b, u_b);
    return alpha - nearest_quarter(alpha) * (0.5 * M_PI);
}

}  // namespace rangequad
