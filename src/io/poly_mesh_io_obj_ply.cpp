// OBJ and PLY writers for polygon meshes.
#include "mesh_parse.h"
#include "poly_mesh_io_internal.h"
#include "rangequad/core/error.h"

namespace rangequad::mesh_io_detail {

std::string obj_bytes(const PolyMesh& mesh, bool write_uv) {
    std::string out = "# written by rangequad: " + std::to_string(mesh.vertex_count()) + " vertices, " +
                      std::to_string(mesh.face_count()) + " faces\n";
    out.reserve(out.size() + mesh.vertex_count() * 64 + mesh.face_vertices.size() * 16);
    for (const Vec3& p : mesh.positions) {
        out += "v";
        for (int a = 0; a < 3; ++a) out += ' ', put_shortest(out, p[a]);
        out += '\n';
    }
    if (write_uv)
        for (const Eigen::Vector2d& t : mesh.uv) {
            out += "vt ";
            put_shortest(out, t.x());
            out += ' ';
            put_shortest(out, t.y());
            out += '\n';
        }
    for (size_t f = 0; f < mesh.face_count(); ++f) {
        out += 'f';
        for (uint32_t k = 0; k < mesh.face_size(f); ++k) {
            const std::string index = std::to_string(mesh.face(f)[k] + 1);
            out += ' ';
            out += index;
            if (write_uv) out += '/', out += index;  // vt i belongs to v i
        }
        out += '\n';
    }
    return out;
}

std::string ply_bytes(const PolyMesh& mesh, bool write_uv, const std::string& path) {
    for (size_t f = 0; f < mesh.face_count(); ++f)
        if (mesh.face_size(f) > 255)
            throw InputError(path + ": face " + std::to_string(f) + " has " + std::to_string(mesh.face_size(f)) +
                             " corners; the PLY writer stores at most 255 per face");
    std::string out = "ply\nformat binary_little_endian 1.0\ncomment written by rangequad\n";
    out += "element vertex " + std::to_string(mesh.vertex_count()) +
           "\nproperty double x\nproperty double y\nproperty double z\n";
    if (write_uv) out += "property double u\nproperty double v\n";
    out += "element face " + std::to_string(mesh.face_count()) + "\nproperty list uchar int vertex_indices\n";
    out += "end_header\n";
    out.reserve(out.size() + mesh.vertex_count() * (write_uv ? 40 : 24) + mesh.face_count() +
                mesh.face_vertices.size() * 4);
    for (size_t v = 0; v < mesh.vertex_count(); ++v) {
        for (int a = 0; a < 3; ++a) put_double_le(out, mesh.positions[v][a]);
        if (write_uv) put_double_le(out, mesh.uv[v].x()), put_double_le(out, mesh.uv[v].y());
    }
    for (size_t f = 0; f < mesh.face_count(); ++f) {
        out.push_back(static_cast<char>(mesh.face_size(f)));
        for (uint32_t k = 0; k < mesh.face_size(f); ++k) put_le32(out, mesh.face(f)[k]);
    }
    return out;
}

}  // namespace rangequad::mesh_io_detail
