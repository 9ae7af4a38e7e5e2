// OpenSCAD's polyhedron(): its checks, then the triangle-mesh solid (make_mesh_solid).
#include <string>

#include "rangequad/core/error.h"
#include "rangequad/scene/sdf_solids.h"

namespace rangequad {

SdfNodePtr make_polyhedron(const TriangleMesh& mesh) {
    if (mesh.triangles.empty()) throw InputError("polyhedron has no faces");
    for (const auto& v : mesh.vertices)
        if (!v.allFinite()) throw InputError("polyhedron has a non-finite point");
    for (size_t i = 0; i < mesh.triangles.size(); ++i)
        for (uint32_t k : mesh.triangles[i])
            if (k >= mesh.vertices.size())
                throw InputError("polyhedron face " + std::to_string(i) + " uses point " + std::to_string(k) +
                                 " of " + std::to_string(mesh.vertices.size()));
    return make_mesh_solid(mesh, "polyhedron");
}

}  // namespace rangequad
