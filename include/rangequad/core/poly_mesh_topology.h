#pragma once
// Connectivity of a PolyMesh taken as it is (nothing assumed: non-manifold edges, duplicated and degenerate
// faces are all representable): its undirected edges with the face corners that use them, its connected
// components, and the contract check its consumers run on entry.
#include <array>
#include <cstdint>
#include <string>
#include <vector>

#include "rangequad/core/poly_mesh.h"

namespace rangequad {

// Throws InputError "FUNCTION: ..." naming the offending face, index or vertex when `mesh` is not well formed:
// face_offsets not starting at 0, decreasing, or not ending at face_vertices.size(); a vertex index out of
// range; a coordinate that is not finite; uv neither empty nor one per vertex. Faces of fewer than 3 corners
// are allowed (they are degenerate, and reported as such by check_mesh).
void validate_poly_mesh(const PolyMesh& mesh, const std::string& function);

constexpr uint32_t kNoEdge = 0xFFFFFFFFu;

struct PolyMeshEdges {
    // Edge e joins vertices ends[e][0] < ends[e][1]; edges are sorted by their ends.
    std::vector<std::array<uint32_t, 2>> ends;
    // Corners using edge e: use_corners[use_offsets[e] .. use_offsets[e + 1]), ascending. A corner c (an index
    // into face_vertices) stands for the directed edge from its vertex to the next corner of its face.
    std::vector<uint32_t> use_offsets{0};
    std::vector<uint32_t> use_corners;
    // Per corner: its edge (kNoEdge where the next corner is the same vertex), its face, the next corner.
    std::vector<uint32_t> edge_of_corner;
    std::vector<uint32_t> face_of_corner;
    std::vector<uint32_t> next_corner;

    size_t count() const { return ends.size(); }
    uint32_t use_count(size_t e) const { return use_offsets[e + 1] - use_offsets[e]; }
    // Whether corner c runs from ends[e][0] to ends[e][1] (rather than back).
    bool runs_forward(const PolyMesh& mesh, uint32_t c) const {
        return mesh.face_vertices[c] == ends[edge_of_corner[c]][0];
    }
};

// O(corners log corners). Precondition: validate_poly_mesh passes.
PolyMeshEdges build_edges(const PolyMesh& mesh);

struct FaceComponents {
    std::vector<uint32_t> of_face;  // component of each face
    size_t count = 0;
};

// Faces joined across shared edges (two cubes touching at one vertex are two components), numbered in the
// order of their lowest face.
FaceComponents face_components(const PolyMesh& mesh, const PolyMeshEdges& edges);

}  // namespace rangequad
