// Gmsh MSH writer, ASCII 4.1 and 2.2: one surface entity and one named physical group per connected component.
#include "mesh_parse.h"
#include "poly_mesh_io_internal.h"
#include "rangequad/core/poly_mesh_topology.h"

namespace rangequad::mesh_io_detail {

namespace {

void put_point(std::string& out, const Vec3& p) {
    for (int a = 0; a < 3; ++a) {
        if (a) out += ' ';
        put_shortest(out, p[a]);
    }
}

struct MshElement {
    uint32_t component;
    int type;  // 2 triangle, 3 quad
    std::array<uint32_t, 4> nodes;
};

// Faces as MSH elements in face order (a polygon of more than 4 corners becomes a fan of triangles).
std::vector<MshElement> elements_of(const PolyMesh& mesh, const FaceComponents& components) {
    std::vector<MshElement> out;
    out.reserve(mesh.face_count());
    for (size_t f = 0; f < mesh.face_count(); ++f) {
        const uint32_t* c = mesh.face(f);
        const uint32_t n = mesh.face_size(f), comp = components.of_face[f];
        if (n == 4) {
            out.push_back({comp, 3, {c[0], c[1], c[2], c[3]}});
        } else {
            for (uint32_t i = 1; i + 1 < n; ++i) out.push_back({comp, 2, {c[0], c[i], c[i + 1], 0}});
        }
    }
    return out;
}

std::string physical_names(size_t count) {
    std::string out = "$PhysicalNames\n" + std::to_string(count) + "\n";
    for (size_t i = 1; i <= count; ++i)
        out += "2 " + std::to_string(i) + " \"component_" + std::to_string(i) + "\"\n";
    return out + "$EndPhysicalNames\n";
}

void put_element_nodes(std::string& out, const MshElement& e) {
    for (int k = 0; k < (e.type == 3 ? 4 : 3); ++k) out += ' ', out += std::to_string(e.nodes[k] + 1);
}

std::string msh22(const PolyMesh& mesh, const std::vector<MshElement>& elements, size_t components) {
    std::string out = "$MeshFormat\n2.2 0 8\n$EndMeshFormat\n";
    if (components > 0) out += physical_names(components);
    out += "$Nodes\n" + std::to_string(mesh.vertex_count()) + "\n";
    for (size_t v = 0; v < mesh.vertex_count(); ++v) {
        out += std::to_string(v + 1) + ' ';
        put_point(out, mesh.positions[v]);
        out += '\n';
    }
    out += "$EndNodes\n$Elements\n" + std::to_string(elements.size()) + "\n";
    for (size_t i = 0; i < elements.size(); ++i) {
        const MshElement& e = elements[i];
        const std::string group = std::to_string(e.component + 1);
        out += std::to_string(i + 1) + ' ' + std::to_string(e.type) + " 2 " + group + ' ' + group;
        put_element_nodes(out, e);
        out += '\n';
    }
    return out + "$EndElements\n";
}

std::string msh41(const PolyMesh& mesh, const std::vector<MshElement>& elements, size_t components) {
    const size_t nv = mesh.vertex_count();
    // Every node lives in one entity: that of the first element using it (unused ones in the first).
    const size_t entities = std::max<size_t>(components, nv > 0 ? 1 : 0);
    std::vector<uint32_t> entity_of_node(nv, kNoEdge);
    std::vector<Box3> bounds(entities);
    for (const MshElement& e : elements)
        for (int k = 0; k < (e.type == 3 ? 4 : 3); ++k) {
            if (entity_of_node[e.nodes[k]] == kNoEdge) entity_of_node[e.nodes[k]] = e.component;
            bounds[e.component].extend(mesh.positions[e.nodes[k]]);
        }
    std::vector<std::vector<uint32_t>> nodes_of(entities);
    for (size_t v = 0; v < nv; ++v) {
        uint32_t& entity = entity_of_node[v];
        if (entity == kNoEdge) entity = 0, bounds[0].extend(mesh.positions[v]);
        nodes_of[entity].push_back(static_cast<uint32_t>(v));
    }

    std::string out = "$MeshFormat\n4.1 0 8\n$EndMeshFormat\n";
    if (components > 0) out += physical_names(components);
    out += "$Entities\n0 0 " + std::to_string(entities) + " 0\n";
    for (size_t s = 0; s < entities; ++s) {
        out += std::to_string(s + 1) + ' ';
        put_point(out, bounds[s].min());
        out += ' ';
        put_point(out, bounds[s].max());
        out += s < components ? " 1 " + std::to_string(s + 1) + " 0\n" : " 0 0\n";
    }
    out += "$EndEntities\n";

    size_t node_blocks = 0;
    for (const auto& n : nodes_of) node_blocks += !n.empty();
    out += "$Nodes\n" + std::to_string(node_blocks) + ' ' + std::to_string(nv) + " 1 " + std::to_string(nv) + "\n";
    for (size_t s = 0; s < entities; ++s) {
        if (nodes_of[s].empty()) continue;
        out += "2 " + std::to_string(s + 1) + " 0 " + std::to_string(nodes_of[s].size()) + "\n";
        for (uint32_t v : nodes_of[s]) out += std::to_string(v + 1) + '\n';
        for (uint32_t v : nodes_of[s]) put_point(out, mesh.positions[v]), out += '\n';
    }
    out += "$EndNodes\n";

    // One block per (component, element type); element tags are positions in face order, ascending per block.
    std::vector<std::array<std::vector<uint32_t>, 2>> blocks(components);
    for (size_t i = 0; i < elements.size(); ++i)
        blocks[elements[i].component][elements[i].type == 3].push_back(static_cast<uint32_t>(i));
    size_t element_blocks = 0;
    for (const auto& b : blocks) element_blocks += !b[0].empty() + !b[1].empty();
    out += "$Elements\n" + std::to_string(element_blocks) + ' ' + std::to_string(elements.size()) + " 1 " +
           std::to_string(elements.size()) + "\n";
    for (size_t s = 0; s < components; ++s)
        for (int quad = 0; quad < 2; ++quad) {
            const auto& list = blocks[s][quad];
            if (list.empty()) continue;
            out += "2 " + std::to_string(s + 1) + (quad ? " 3 " : " 2 ") + std::to_string(list.size()) + "\n";
            for (uint32_t i : list) {
                out += std::to_string(i + 1);
                put_element_nodes(out, elements[i]);
                out += '\n';
            }
        }
    return out + "$EndElements\n";
}

}  // namespace

std::string msh_bytes(const PolyMesh& mesh, MshVersion version) {
    const FaceComponents components = face_components(mesh, build_edges(mesh));
    const std::vector<MshElement> elements = elements_of(mesh, components);
    return version == MshVersion::V22 ? msh22(mesh, elements, components.count)
                                      : msh41(mesh, elements, components.count);
}

}  // namespace rangequad::mesh_io_detail
