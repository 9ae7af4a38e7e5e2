#pragma once
// Per-face geometry of a PolyMesh. A face of any size is taken as its centroid fan: the triangles
// (centroid, v_i, v_i+1), which is exact for a planar polygon and, for a non-planar quad, a surface
// symmetric in its corners (unlike either diagonal split).
#include <algorithm>

#include "rangequad/core/poly_mesh.h"

namespace rangequad {

// Average of the face's corners (the apex of its centroid fan).
inline Vec3 face_centroid(const PolyMesh& mesh, size_t f) {
    Vec3 c = Vec3::Zero();
    const uint32_t n = mesh.face_size(f);
    for (uint32_t k = 0; k < n; ++k) c += mesh.positions[mesh.face(f)[k]];
    return n ? Vec3(c / double(n)) : c;
}

// Calls visit(centroid, a, b) for each triangle of the face's centroid fan, in corner order.
template <class Visit>
void for_each_fan_triangle(const PolyMesh& mesh, size_t f, Visit&& visit) {
    const uint32_t n = mesh.face_size(f);
    const Vec3 c = face_centroid(mesh, f);
    for (uint32_t k = 0; k < n; ++k) visit(c, mesh.positions[mesh.face(f)[k]], mesh.positions[mesh.face(f)[(k + 1) % n]]);
}

// Sum of the fan triangles' areas.
inline double face_area(const PolyMesh& mesh, size_t f) {
    double area = 0;
    for_each_fan_triangle(mesh, f, [&](const Vec3& c, const Vec3& a, const Vec3& b) { area += 0.5 * (a - c).cross(b - c).norm(); });
    return area;
}

// Sum of the fan triangles' area vectors (right-hand rule): its direction is the face's normal.
inline Vec3 face_vector_area(const PolyMesh& mesh, size_t f) {
    Vec3 sum = Vec3::Zero();
    for_each_fan_triangle(mesh, f, [&](const Vec3& c, const Vec3& a, const Vec3& b) { sum += 0.5 * (a - c).cross(b - c); });
    return sum;
}

// Twice the largest distance from the centroid to a corner.
inline double face_diameter(const PolyMesh& mesh, size_t f) {
    const Vec3 c = face_centroid(mesh, f);
    double r = 0;
    for (uint32_t k = 0; k < mesh.face_size(f); ++k) r = std::max(r, (mesh.positions[mesh.face(f)[k]] - c).norm());
    return 2 * r;
}

}  // namespace rangequad
