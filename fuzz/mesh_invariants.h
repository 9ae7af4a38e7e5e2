#pragma once
// What a mesh reader's result must satisfy whatever the bytes were; a violation aborts (a fuzz finding).
#include <cstdio>
#include <cstdlib>

#include "rangequad/core/poly_mesh.h"

namespace rangequad::fuzz {

inline void check_mesh_invariants(const PolyMesh& mesh) {
    auto fail = [](const char* what) {
        std::fprintf(stderr, "mesh invariant violated: %s\n", what);
        std::abort();
    };
    if (mesh.face_offsets.empty() || mesh.face_offsets.front() != 0) fail("face_offsets must start at 0");
    if (mesh.face_offsets.back() != mesh.face_vertices.size()) fail("face_offsets must end at the corner count");
    for (size_t f = 0; f < mesh.face_count(); ++f)
        if (mesh.face_offsets[f + 1] < mesh.face_offsets[f] + 3) fail("a face has fewer than 3 corners");
    for (uint32_t v : mesh.face_vertices)
        if (v >= mesh.positions.size()) fail("a face index is out of range");
    for (const Vec3& p : mesh.positions)
        if (!p.allFinite()) fail("a position is not finite");
    if (!mesh.uv.empty() && mesh.uv.size() != mesh.positions.size()) fail("uv is neither empty nor per vertex");
}

}  // namespace rangequad::fuzz
