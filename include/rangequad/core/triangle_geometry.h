#pragma once
// Closest points and distances used by several sources.
#include <algorithm>
#include <cmath>

#include "rangequad/core/geometry.h"

namespace rangequad {

// Closest point to p on triangle (a, b, c): the Voronoi-region walk of Ericson, "Real-Time Collision
// Detection", Sec. 5.1.5. A zero-area triangle whose corners all project inside returns a.
inline Vec3 closest_point_on_triangle(const Vec3& p, const Vec3& a, const Vec3& b, const Vec3& c) {
    const Vec3 ab = b - a, ac = c - a, ap = p - a;
    const double d1 = ab.dot(ap), d2 = ac.dot(ap);
    if (d1 <= 0 && d2 <= 0) return a;
    const Vec3 bp = p - b;
    const double d3 = ab.dot(bp), d4 = ac.dot(bp);
    if (d3 >= 0 && d4 <= d3) return b;
    const double vc = d1 * d4 - d3 * d2;
    if (vc <= 0 && d1 >= 0 && d3 <= 0) return a + (d1 / (d1 - d3)) * ab;
    const Vec3 cp = p - c;
    const double d5 = ab.dot(cp), d6 = ac.dot(cp);
    if (d6 >= 0 && d5 <= d6) return c;
    const double vb = d5 * d2 - d1 * d6;
    if (vb <= 0 && d2 >= 0 && d6 <= 0) return a + (d2 / (d2 - d6)) * ac;
    const double va = d3 * d6 - d5 * d4;
    if (va <= 0 && (d4 - d3) >= 0 && (d5 - d6) >= 0) return b + ((d4 - d3) / ((d4 - d3) + (d5 - d6))) * (c - b);
    const double denom = va + vb + vc;
    if (!(std::abs(denom) > 0)) return a;
    return a + (vb / denom) * ab + (vc / denom) * ac;
}

// Squared Euclidean distance from p to a box (0 inside); infinite boxes are handled (their far sides never
// count). Squared, so culling tests need no square root.
inline double squared_distance_to_box(const Box3& b, const Vec3& p) {
    double d2 = 0.0;
    for (int i = 0; i < 3; ++i) {
        const double d = std::max({b.min()[i] - p[i], p[i] - b.max()[i], 0.0});
        d2 += d * d;
    }
    return d2;
}

}  // namespace rangequad
