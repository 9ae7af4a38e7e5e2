// Extension dispatch for the triangle mesh readers (polygons fan-triangulated), and the PLY writer.
#include "rangequad/io/mesh_io.h"

#include "mesh_parse.h"
#include "rangequad/core/error.h"
#include "rangequad/core/path_extension.h"

namespace rangequad {

namespace {

// Polygon (v0, v1, ..., vn-1) becomes the fan (v0, vi, vi+1).
TriangleMesh fan_triangulate(PolyMesh&& poly) {
    TriangleMesh mesh;
    mesh.vertices = std::move(poly.positions);
    mesh.triangles.reserve(poly.face_vertices.size() - 2 * poly.face_count());
    for (size_t f = 0; f < poly.face_count(); ++f) {
        const uint32_t* c = poly.face(f);
        for (uint32_t i = 1; i + 1 < poly.face_size(f); ++i) mesh.triangles.push_back({c[0], c[i], c[i + 1]});
    }
    return mesh;
}

}  // namespace

bool is_mesh_path(const std::string& path) {
    const std::string ext = lower_extension(path);
    return ext == ".obj" || ext == ".ply" || ext == ".stl" || ext == ".off";
}

TriangleMesh read_triangle_mesh(const std::string& path) {
    using namespace mesh_io_detail;
    const std::string ext = lower_extension(path);
    if (!is_mesh_path(path))
        throw InputError(path + ": unknown mesh format '" + ext + "' (expected .obj, .ply, .stl or .off)");
    const std::string bytes = read_file_bytes(path);
    if (ext == ".obj") return fan_triangulate(read_obj(path, bytes));
    if (ext == ".ply") return fan_triangulate(read_ply(path, bytes));
    if (ext == ".stl") return fan_triangulate(read_stl(path, bytes));
    return fan_triangulate(read_off(path, bytes));
}

void write_triangle_mesh_ply(const TriangleMesh& mesh, const std::string& path) {
    using namespace mesh_io_detail;
    const size_t nv = mesh.vertices.size();
    for (size_t f = 0; f < mesh.triangles.size(); ++f)
        for (uint32_t v : mesh.triangles[f])
            if (v >= nv)
                throw InputError(path + ": write_triangle_mesh_ply: triangle " + std::to_string(f) + " has index " +
                                 std::to_string(v) + " out of range (the mesh has " + std::to_string(nv) +
                                 " vertices)");
    std::string out;
    out += "ply\nformat binary_little_endian 1.0\ncomment written by rangequad\n";
    out += "element vertex " + std::to_string(nv) + "\nproperty float x\nproperty float y\nproperty float z\n";
    out += "element face " + std::to_string(mesh.triangles.size()) + "\nproperty list uchar int vertex_indices\n";
    out += "end_header\n";
    out.reserve(out.size() + nv * 12 + mesh.triangles.size() * 13);
    for (const Vec3& p : mesh.vertices) {
        put_float_le(out, static_cast<float>(p.x()));
        put_float_le(out, static_cast<float>(p.y()));
        put_float_le(out, static_cast<float>(p.z()));
    }
    for (const auto& t : mesh.triangles) {
        out.push_back(static_cast<char>(3));
        for (uint32_t v : t) put_le32(out, v);
    }
    write_file_bytes(path, out);
}

}  // namespace rangequad
