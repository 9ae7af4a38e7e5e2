#pragma once
// The single-layer (1/r) potential of a uniformly charged flat triangle, in closed form: what boundary element
// collocation needs where a quadrature rule fails (the element's own collocation point and its neighbours).
#include "rangequad/core/geometry.h"

namespace rangequad {

// Integral over triangle (a, b, c) of 1 / |p - y| dA(y), for any p (on the triangle too, where the integrand is
// weakly singular but the integral finite). The edge-wise formula of Wilton, Rao, Glisson, Schaubert, Al-Bundak
// and Butler (IEEE Trans. Antennas Propag. 32(3), 1984, Eq. (A7) for the scalar potential): per edge, a
// logarithm weighted by the in-plane distance of p's projection to the edge line, and an arctangent term
// weighted by the height of p above the plane. 0 for a triangle of zero area (twice the area at most 1e-12 of the
// longest edge squared).
double triangle_inverse_distance_integral(const Vec3& a, const Vec3& b, const Vec3& c, const Vec3& p);

}  // namespace rangequad
