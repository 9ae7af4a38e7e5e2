#include "rangequad/core/poly_mesh_topology.h"

#include <algorithm>
#include <numeric>

#include "rangequad/core/error.h"

namespace rangequad {

void validate_poly_mesh(const PolyMesh& mesh, const std::string& function) {
    const auto& off = mesh.face_offsets;
    if (off.empty() || off.front() != 0) throw InputError(function + ": face_offsets must begin with 0");
    if (off.back() != mesh.face_vertices.size())
        throw InputError(function + ": face_offsets ends at " + std::to_string(off.back()) + " but face_vertices has " +
                         std::to_string(mesh.face_vertices.size()) + " entries");
    for (size_t f = 0; f + 1 < off.size(); ++f)
        if (off[f + 1] < off[f]) throw InputError(function + ": face " + std::to_string(f) + " has a negative size");
    const size_t nv = mesh.positions.size();
    for (size_t f = 0; f < mesh.face_count(); ++f)
        for (uint32_t k = 0; k < mesh.face_size(f); ++k)
            if (mesh.face(f)[k] >= nv)
                throw InputError(function + ": face " + std::to_string(f) + " has vertex index " +
                                 std::to_string(mesh.face(f)[k]) + " out of range (the mesh has " + std::to_string(nv) +
                                 " vertices)");
    for (size_t v = 0; v < nv; ++v)
        if (!mesh.positions[v].allFinite())
            throw InputError(function + ": vertex " + std::to_string(v) + " has a coordinate that is not finite");
    if (!mesh.uv.empty() && mesh.uv.size() != nv)
        throw InputError(function + ": uv has " + std::to_string(mesh.uv.size()) + " entries for " + std::to_string(nv) +
                         " vertices");
}

PolyMeshEdges build_edges(const PolyMesh& mesh) {
    PolyMeshEdges edges;
    const size_t corners = mesh.face_vertices.size();
    edges.edge_of_corner.assign(corners, kNoEdge);
    edges.face_of_corner.resize(corners);
    edges.next_corner.resize(corners);
    // (undirected key, corner), sorted: equal keys are one edge, its uses in corner order.
    std::vector<std::pair<uint64_t, uint32_t>> keyed;
    keyed.reserve(corners);
    for (size_t f = 0; f < mesh.face_count(); ++f) {
        const uint32_t begin = mesh.face_offsets[f], n = mesh.face_size(f);
        for (uint32_t k = 0; k < n; ++k) {
            const uint32_t c = begin + k, next = begin + (k + 1) % n;
            edges.face_of_corner[c] = static_cast<uint32_t>(f);
            edges.next_corner[c] = next;
            const uint32_t a = mesh.face_vertices[c], b = mesh.face_vertices[next];
            if (a == b) continue;
            keyed.emplace_back((uint64_t(std::min(a, b)) << 32) | std::max(a, b), c);
        }
    }
    std::sort(keyed.begin(), keyed.end());
    edges.use_corners.reserve(keyed.size());
    for (size_t i = 0; i < keyed.size(); ++i) {
        if (i == 0 || keyed[i].first != keyed[i - 1].first) {
            if (i > 0) edges.use_offsets.push_back(static_cast<uint32_t>(i));
            edges.ends.push_back({static_cast<uint32_t>(keyed[i].first >> 32),
                                  static_cast<uint32_t>(keyed[i].first & 0xFFFFFFFFu)});
        }
        edges.use_corners.push_back(keyed[i].second);
        edges.edge_of_corner[keyed[i].second] = static_cast<uint32_t>(edges.ends.size() - 1);
    }
    if (!keyed.empty()) edges.use_offsets.push_back(static_cast<uint32_t>(keyed.size()));
    return edges;
}

FaceComponents face_components(const PolyMesh& mesh, const PolyMeshEdges& edges) {
    const size_t nf = mesh.face_count();
    std::vector<uint32_t> parent(nf);
    std::iota(parent.begin(), parent.end(), 0u);
    auto find = [&](uint32_t x) {
        while (parent[x] != x) x = parent[x] = parent[parent[x]];
        return x;
    };
    for (size_t e = 0; e < edges.count(); ++e) {
        uint32_t root = find(edges.face_of_corner[edges.use_corners[edges.use_offsets[e]]]);
        for (uint32_t u = edges.use_offsets[e] + 1; u < edges.use_offsets[e + 1]; ++u) {
            const uint32_t other = find(edges.face_of_corner[edges.use_corners[u]]);
            if (other == root) continue;
            parent[std::max(root, other)] = std::min(root, other);
            root = std::min(root, other);
        }
    }
    FaceComponents out;
    out.of_face.resize(nf);
    std::vector<uint32_t> label(nf, kNoEdge);
    for (size_t f = 0; f < nf; ++f) {
        const uint32_t root = find(static_cast<uint32_t>(f));
        if (label[root] == kNoEdge) label[root] = static_cast<uint32_t>(out.count++);
        out.of_face[f] = label[root];
    }
    return out;
}

}  // namespace rangequad
