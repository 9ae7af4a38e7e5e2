// STL, ASCII and binary. Binary is decided by the size: 84 + 50 * (the header's triangle count) bytes, even
// when the 80-byte header begins with "solid" (CAD exporters write such files). STL repeats every corner per
// triangle; exactly equal positions are welded so a closed STL becomes an indexed closed mesh.
#include <cctype>
#include <cmath>
#include <cstring>
#include <array>
#include <string>

#include "mesh_parse.h"

namespace rangequad::mesh_io_detail {

namespace {

uint32_t get_le32(const unsigned char* p) {
    return uint32_t(p[0]) | (uint32_t(p[1]) << 8) | (uint32_t(p[2]) << 16) | (uint32_t(p[3]) << 24);
}

float get_float_le(const unsigned char* p) {
    const uint32_t u = get_le32(p);
    float f;
    std::memcpy(&f, &u, sizeof f);
    return f;
}

bool begins_with_solid(const std::string& bytes) {
    size_t i = 0;
    while (i < bytes.size() && std::isspace(static_cast<unsigned char>(bytes[i]))) ++i;
    return bytes.compare(i, 5, "solid") == 0;
}

PolyMesh read_binary_stl(const std::string& path, const std::string& bytes, uint32_t count) {
    const size_t expected = size_t(50) * count;
    const size_t found = bytes.size() - 84;
    if (found < expected)
        throw IoError(path + ": truncated (expected " + std::to_string(expected) + " bytes of triangles, found " +
                      std::to_string(found) + ")");
    if (found > expected)
        throw InputError(path + ": the header declares " + std::to_string(count) + " triangles (" +
                         std::to_string(expected) + " bytes) but " + std::to_string(found) +
                         " bytes of triangle data follow it");
    PolyMesh mesh;
    mesh.face_offsets.reserve(size_t(count) + 1);
    mesh.face_vertices.reserve(size_t(3) * count);
    VertexWelder welder(mesh.positions, count / 2 + 3);
    const auto* data = reinterpret_cast<const unsigned char*>(bytes.data()) + 84;
    for (uint32_t f = 0; f < count; ++f) {
        const unsigned char* record = data + size_t(50) * f;  // normal (12), 3 corners (36), attribute (2)
        std::array<uint32_t, 3> tri;
        for (int c = 0; c < 3; ++c) {
            const unsigned char* q = record + 12 + 12 * c;
            const Vec3 p(get_float_le(q), get_float_le(q + 4), get_float_le(q + 8));
            if (!p.allFinite()) throw_at_element(path, "face", f, "a vertex coordinate is not finite");
            tri[c] = welder.add(p);
        }
        mesh.add_face(tri.begin(), tri.end());
    }
    return mesh;
}

PolyMesh read_ascii_stl(const std::string& path, const std::string& bytes) {
    PolyMesh mesh;
    VertexWelder welder(mesh.positions, bytes.size() / 250);
    LineReader lines(bytes);
    std::string_view line;
    std::vector<std::string_view> tokens;
    std::vector<uint32_t> corners;
    bool in_facet = false;
    size_t facet_line = 0;
    while (lines.next(line)) {
        split_tokens(line, tokens);
        if (tokens.empty()) continue;
        const size_t ln = lines.line_number();
        const std::string_view key = tokens[0];
        if (key == "facet") {
            if (in_facet) throw_at_line(path, ln, "'facet' inside the facet begun on line " + std::to_string(facet_line));
            in_facet = true;
            facet_line = ln;
            corners.clear();
        } else if (key == "vertex") {
            if (!in_facet) throw_at_line(path, ln, "'vertex' outside a facet");
            if (tokens.size() < 4) throw_at_line(path, ln, "a vertex needs 3 coordinates");
            corners.push_back(welder.add(Vec3(parse_coordinate(path, ln, tokens[1]),
                                              parse_coordinate(path, ln, tokens[2]),
                                              parse_coordinate(path, ln, tokens[3]))));
        } else if (key == "endfacet") {
            if (!in_facet) throw_at_line(path, ln, "'endfacet' without 'facet'");
            if (corners.size() < 3)
                throw_at_line(path, ln, "the facet begun on line " + std::to_string(facet_line) + " has " +
                                            std::to_string(corners.size()) + " vertices (3 needed)");
            mesh.add_face(corners.begin(), corners.end());
            in_facet = false;
        } else if (key == "solid" || key == "endsolid" || key == "outer" || key == "endloop") {
            // Structure only; several solids in one file are read as one mesh.
        } else {
            throw_at_line(path, ln, "unexpected '" + std::string(key) + "' in an ASCII STL");
        }
    }
    if (in_facet) throw_at_line(path, lines.line_number(), "the file ends inside the facet begun on line " +
                                                               std::to_string(facet_line));
    return mesh;
}

}  // namespace

PolyMesh read_stl(const std::string& path, const std::string& bytes) {
    if (bytes.size() >= 84) {
        const uint32_t count = get_le32(reinterpret_cast<const unsigned char*>(bytes.data()) + 80);
        if (bytes.size() - 84 == size_t(50) * count) return read_binary_stl(path, bytes, count);
        // A text file never holds a NUL byte: a "solid" header over binary data is a damaged binary STL.
        if (!begins_with_solid(bytes) || bytes.find('\0') != std::string::npos)
            return read_binary_stl(path, bytes, count);
    } else if (!begins_with_solid(bytes)) {
        throw IoError(path + ": truncated (a binary STL needs an 84-byte header, the file has " +
                      std::to_string(bytes.size()) + " bytes)");
    }
    return read_ascii_stl(path, bytes);
}

}  // namespace rangequad::mesh_io_detail
