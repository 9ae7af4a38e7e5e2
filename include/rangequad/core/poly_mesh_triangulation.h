#pragma once
// Triangles of polygon faces, for solvers that take triangles only, the self-intersection test and the
// BEM quadrature: a quad is split along its shorter diagonal (the split that keeps both triangles closer to
// equilateral and, for a non-planar quad, the smaller fold); a larger polygon is a fan from its first corner.
#include <array>
#include <cstdint>
#include <vector>

#include "rangequad/core/poly_mesh.h"

namespace rangequad {

// Appends the triangles of face f (none for a face of fewer than 3 corners), wound like the face.
// Precondition: the face's indices are in range.
void append_face_triangles(const PolyMesh& mesh, size_t f, std::vector<std::array<uint32_t, 3>>& out);

// The mesh with every face so triangulated (positions and uv shared). `face_of_triangle`, if given, receives
// the face each triangle comes from. Precondition: validate_poly_mesh passes.
PolyMesh triangulate_faces(const PolyMesh& mesh, std::vector<uint32_t>* face_of_triangle = nullptr);

}  // namespace rangequad
