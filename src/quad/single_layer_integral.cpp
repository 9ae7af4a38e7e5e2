#include "rangequad/quad/single_layer_integral.h"

#include <algorithm>
#include <cmath>

namespace rangequad {

double triangle_inverse_distance_integral(const Vec3& a, const Vec3& b, const Vec3& c, const Vec3& p) {
    const Vec3 normal = (b - a).cross(c - a);
    const double twice_area = normal.norm();
    const double longest = std::max({(b - a).squaredNorm(), (c - b).squaredNorm(), (a - c).squaredNorm()});
    if (!(twice_area > 1e-12 * longest)) return 0.0;  // no plane to speak of; a sliver carries no charge
    const Vec3 n = normal / twice_area;
    const double h = (p - a).dot(n);
    const double abs_h = std::abs(h);
    const Vec3 rho = p - h * n;  // p projected onto the plane
    const Vec3 v[3] = {a, b, c};
    // Lengths below this (relative to the triangle) are zero: p's projection on an edge's line.
    const double tiny = 1e-14 * std::sqrt(twice_area);
    double sum = 0.0;
    for (int i = 0; i < 3; ++i) {
        const Vec3& from = v[i];
        const Vec3& to = v[(i + 1) % 3];
        const double length = (to - from).norm();
        if (!(length > 0)) continue;
        const Vec3 l = (to - from) / length;
        const Vec3 u = l.cross(n);                 // in-plane, pointing out of the triangle
        const double t0 = (from - rho).dot(u);     // > 0 when rho is on the triangle's side of the edge
        if (std::abs(t0) <= tiny) continue;        // both terms carry the factor t0
        const double s_minus = (from - rho).dot(l), s_plus = (to - rho).dot(l);
        const double r0_sq = t0 * t0 + h * h;
        const double r_minus = std::sqrt(s_minus * s_minus + r0_sq), r_plus = std::sqrt(s_plus * s_plus + r0_sq);
        // R + s without cancellation for s < 0: R + s = (R^2 - s^2) / (R - s) = r0^2 / (R - s).
        auto r_plus_s = [&](double r, double s) { return s >= 0 ? r + s : r0_sq / (r - s); };
        sum += t0 * std::log(r_plus_s(r_plus, s_plus) / r_plus_s(r_minus, s_minus));
        if (abs_h > 0)
            sum -= abs_h * (std::atan(t0 * s_plus / (r0_sq + abs_h * r_plus)) -
                            std::atan(t0 * s_minus / (r0_sq + abs_h * r_minus)));
    }
    return sum;
}

}  // namespace rangequad
