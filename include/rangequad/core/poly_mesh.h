#pragma once
// A polygon mesh with faces of any size, stored compactly (CSR): the output of quad extraction and what
// `rangequad check` reads. Faces are listed counter-clockwise seen from outside (normals point out of a
// closed solid).
#include <cstdint>
#include <initializer_list>
#include <vector>

#include <Eigen/Core>

#include "rangequad/core/geometry.h"

namespace rangequad {

struct PolyMesh {
    std::vector<Vec3> positions;
    // Face f is face_vertices[face_offsets[f] .. face_offsets[f + 1]).
    std::vector<uint32_t> face_offsets{0};
    std::vector<uint32_t> face_vertices;
    // Optional per-vertex parametric coordinates (quad units); empty or positions.size().
    std::vector<Eigen::Vector2d> uv;

    size_t vertex_count() const { return positions.size(); }
    size_t face_count() const { return face_offsets.size() - 1; }
    uint32_t face_size(size_t f) const { return face_offsets[f + 1] - face_offsets[f]; }
    const uint32_t* face(size_t f) const { return face_vertices.data() + face_offsets[f]; }
    template <class It>
    void add_face(It begin, It end) {
        face_vertices.insert(face_vertices.end(), begin, end);
        face_offsets.push_back(uint32_t(face_vertices.size()));
    }
    void add_face(std::initializer_list<uint32_t> f) { add_face(f.begin(), f.end()); }
};

}  // namespace rangequad
