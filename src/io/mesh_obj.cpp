// Wavefront OBJ: "v x y z [w | r g b]" and "f a b c ..." with a, a/t, a//n or a/t/n corners; 1-based or
// negative (relative) indices; polygons fan-triangulated; every other statement ignored.
#include <string>

#include "mesh_parse.h"

namespace rangequad::mesh_io_detail {

TriangleMesh read_obj(const std::string& path, const std::string& bytes) {
    TriangleMesh mesh;
    LineReader lines(bytes);
    std::string_view line;
    std::vector<std::string_view> tokens;
    std::vector<uint32_t> corners;
    // Positive indices may name vertices defined later in the file; those are checked at the end.
    struct ForwardReference {
        size_t line;
        long long index;
    };
    std::vector<ForwardReference> forward;
    while (lines.next(line)) {
        split_tokens(line, tokens, '#');
        if (tokens.empty()) continue;
        const size_t ln = lines.line_number();
        if (tokens[0] == "v") {
            if (tokens.size() < 4) throw_at_line(path, ln, "a vertex needs 3 coordinates");
            mesh.vertices.emplace_back(parse_coordinate(path, ln, tokens[1]), parse_coordinate(path, ln, tokens[2]),
                                       parse_coordinate(path, ln, tokens[3]));
        } else if (tokens[0] == "f") {
            if (tokens.size() < 4)
                throw_at_line(path, ln, "a face needs at least 3 vertices, this one has " +
                                            std::to_string(tokens.size() - 1));
            corners.clear();
            const long long count = static_cast<long long>(mesh.vertices.size());
            for (size_t i = 1; i < tokens.size(); ++i) {
                const std::string_view corner = tokens[i].substr(0, tokens[i].find('/'));
                long long index = 0;
                if (!parse_int(corner, index))
                    throw_at_line(path, ln, "'" + std::string(tokens[i]) + "' is not a vertex index");
                long long resolved;
                if (index > 0) {
                    resolved = index - 1;
                    if (resolved >= count) forward.push_back({ln, index});
                    if (resolved > 0xFFFFFFFEll)
                        throw_at_line(path, ln, "face index " + std::to_string(index) + " is out of range");
                } else if (index < 0) {
                    resolved = count + index;
                    if (resolved < 0)
                        throw_at_line(path, ln, "face index " + std::to_string(index) +
                                                    " is out of range (only " + std::to_string(count) +
                                                    " vertices precede it)");
                } else {
                    throw_at_line(path, ln, "face index 0 is invalid (OBJ indices start at 1)");
                }
                corners.push_back(static_cast<uint32_t>(resolved));
            }
            add_fan(mesh, corners);
        }
        // vt, vn, g, o, s, usemtl, mtllib, l, p, ...: not geometry this reader keeps.
    }
    for (const ForwardReference& ref : forward)
        if (ref.index > static_cast<long long>(mesh.vertices.size()))
            throw_at_line(path, ref.line, "face index " + std::to_string(ref.index) +
                                              " is out of range (the file has " +
                                              std::to_string(mesh.vertices.size()) + " vertices)");
    return mesh;
}

}  // namespace rangequad::mesh_io_detail
