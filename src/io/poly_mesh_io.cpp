// Extension dispatch for the polygon mesh writers and readers.
#include "rangequad/io/poly_mesh_io.h"

#include "mesh_parse.h"
#include "poly_mesh_io_internal.h"
#include "rangequad/core/error.h"
#include "rangequad/core/path_extension.h"
#include "rangequad/core/poly_mesh_topology.h"
#include "rangequad/core/poly_mesh_triangulation.h"

namespace rangequad {

bool is_poly_mesh_output_path(const std::string& path) {
    const std::string ext = lower_extension(path);
    return ext == ".obj" || ext == ".ply" || ext == ".msh";
}

bool is_poly_mesh_input_path(const std::string& path) {
    const std::string ext = lower_extension(path);
    return ext == ".obj" || ext == ".ply" || ext == ".off" || ext == ".stl" || ext == ".msh";
}

void write_poly_mesh(const PolyMesh& mesh, const std::string& path, const PolyMeshWriteOptions& options) {
    using namespace mesh_io_detail;
    const std::string ext = lower_extension(path);
    if (!is_poly_mesh_output_path(path))
        throw InputError(path + ": unknown output mesh format '" + ext + "' (expected .obj, .ply or .msh)");
    validate_poly_mesh(mesh, path + ": write_poly_mesh");
    for (size_t f = 0; f < mesh.face_count(); ++f)
        if (mesh.face_size(f) < 3)
            throw InputError(path + ": write_poly_mesh: face " + std::to_string(f) + " has " +
                             std::to_string(mesh.face_size(f)) + " corners (at least 3 needed)");
    PolyMesh triangulated;
    if (options.triangulate) triangulated = triangulate_faces(mesh);
    const PolyMesh& out = options.triangulate ? triangulated : mesh;
    const bool uv = options.write_uv && !out.uv.empty();
    std::string bytes;
    if (ext == ".obj") bytes = obj_bytes(out, uv);
    else if (ext == ".ply") bytes = ply_bytes(out, uv, path);
    else bytes = msh_bytes(out, options.msh_version);
    write_file_bytes(path, bytes);
}

PolyMesh read_poly_mesh(const std::string& path) {
    using namespace mesh_io_detail;
    const std::string ext = lower_extension(path);
    if (!is_poly_mesh_input_path(path))
        throw InputError(path + ": unknown mesh format '" + ext + "' (expected .obj, .ply, .off, .stl or .msh)");
    const std::string bytes = read_file_bytes(path);
    if (ext == ".obj") return read_obj(path, bytes);
    if (ext == ".ply") return read_ply(path, bytes);
    if (ext == ".off") return read_off(path, bytes);
    if (ext == ".stl") return read_stl(path, bytes);
    return read_msh(path, bytes);
}

}  // namespace rangequad
