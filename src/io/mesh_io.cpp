// Extension dispatch for the mesh readers, and the PLY writer.
#include "rangequad/io/mesh_io.h"

#include <algorithm>
#include <cctype>
#include <cstring>
#include <filesystem>
#include <fstream>

#include "mesh_parse.h"
#include "rangequad/core/atomic_file.h"
#include "rangequad/core/error.h"

namespace rangequad {

namespace {

std::string lower_extension(const std::string& path) {
    std::string ext = std::filesystem::path(path).extension().string();
    std::transform(ext.begin(), ext.end(), ext.begin(), [](unsigned char c) { return std::tolower(c); });
    return ext;
}

void put_le32(std::string& out, uint32_t v) {
    for (int i = 0; i < 4; ++i) out.push_back(static_cast<char>((v >> (8 * i)) & 0xFFu));
}

void put_float_le(std::string& out, float f) {
    uint32_t u;
    std::memcpy(&u, &f, sizeof u);
    put_le32(out, u);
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
    if (ext == ".obj") return read_obj(path, bytes);
    if (ext == ".ply") return read_ply(path, bytes);
    if (ext == ".stl") return read_stl(path, bytes);
    return read_off(path, bytes);
}

void write_triangle_mesh_ply(const TriangleMesh& mesh, const std::string& path) {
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
    write_file_atomically(path, [&](const std::string& temp) {
        std::ofstream file(temp, std::ios::binary | std::ios::trunc);
        if (!file) throw IoError(path + ": cannot write the file (cannot create " + temp + ")");
        file.write(out.data(), static_cast<std::streamsize>(out.size()));
        file.close();
        if (!file) throw IoError(path + ": cannot write the file (write failed)");
    });
}

}  // namespace rangequad
