#include "rangequad/core/poly_mesh_triangulation.h"

namespace rangequad {

void append_face_triangles(const PolyMesh& mesh, size_t f, std::vector<std::array<uint32_t, 3>>& out) {
    const uint32_t* c = mesh.face(f);
    const uint32_t n = mesh.face_size(f);
    if (n == 4) {
        const auto& p = mesh.positions;
        // Ties go to the diagonal 0-2, so a square splits the same way every time.
        if ((p[c[1]] - p[c[3]]).squaredNorm() < (p[c[0]] - p[c[2]]).squaredNorm()) {
            out.push_back({c[0], c[1], c[3]});
            out.push_back({c[1], c[2], c[3]});
        } else {
            out.push_back({c[0], c[1], c[2]});
            out.push_back({c[0], c[2], c[3]});
        }
        return;
    }
    for (uint32_t i = 1; i + 1 < n; ++i) out.push_back({c[0], c[i], c[i + 1]});
}

PolyMesh triangulate_faces(const PolyMesh& mesh, std::vector<uint32_t>* face_of_triangle) {
    PolyMesh out;
    out.positions = mesh.positions;
    out.uv = mesh.uv;
    std::vector<std::array<uint32_t, 3>> triangles;
    if (face_of_triangle) face_of_triangle->clear();
    for (size_t f = 0; f < mesh.face_count(); ++f) {
        triangles.clear();
        append_face_triangles(mesh, f, triangles);
        for (const auto& t : triangles) {
            out.add_face(t.begin(), t.end());
            if (face_of_triangle) face_of_triangle->push_back(static_cast<uint32_t>(f));
        }
    }
    return out;
}

}  // namespace rangequad
