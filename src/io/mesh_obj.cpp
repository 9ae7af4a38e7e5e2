// Wavefront OBJ: "v x y z [w | r g b]", "vt u v [w]" and "f a b c ..." with a, a/t, a//n or a/t/n corners;
// 1-based or negative (relative) indices; polygons kept as they are; every other statement ignored.
// Texture coordinates become per-vertex uv only when every face corner names one and each vertex keeps the
// same one throughout (a seam, where a vertex has two, cannot be stored per vertex: uv is dropped).
#include <string>

#include "mesh_parse.h"

namespace rangequad::mesh_io_detail {

namespace {

// What an index names, for messages.
struct IndexKind {
    const char* what;    // "face index"
    const char* plural;  // "vertices"
};
const IndexKind kVertexIndex{"face index", "vertices"};
const IndexKind kTextureIndex{"texture index", "texture coordinates"};

// Positive indices may name elements defined later in the file; those are checked at the end.
struct ForwardReference {
    size_t line;
    long long index;
    const IndexKind* kind;
};

// Resolves a 1-based or negative OBJ index against the `count` elements read so far (0-based result).
long long resolve_index(const std::string& path, size_t line, long long index, long long count,
                        const IndexKind& kind, std::vector<ForwardReference>& forward) {
    const std::string what = kind.what;
    if (index > 0) {
        if (index - 1 >= count) forward.push_back({line, index, &kind});
        if (index - 1 > 0xFFFFFFFEll)
            throw_at_line(path, line, what + " " + std::to_string(index) + " is out of range");
        return index - 1;
    }
    if (index < 0) {
        if (count + index < 0)
            throw_at_line(path, line, what + " " + std::to_string(index) + " is out of range (only " +
                                          std::to_string(count) + " " + kind.plural + " precede it)");
        return count + index;
    }
    throw_at_line(path, line, what + " 0 is invalid (OBJ indices start at 1)");
}

}  // namespace

PolyMesh read_obj(const std::string& path, const std::string& bytes) {
    PolyMesh mesh;
    std::vector<Eigen::Vector2d> texcoords;
    // Per face corner: its texture index, or -1 when the corner names none.
    std::vector<long long> corner_texcoord;
    LineReader lines(bytes);
    std::string_view line;
    std::vector<std::string_view> tokens;
    std::vector<uint32_t> corners;
    std::vector<ForwardReference> forward;
    while (lines.next(line)) {
        split_tokens(line, tokens, '#');
        if (tokens.empty()) continue;
        const size_t ln = lines.line_number();
        if (tokens[0] == "v") {
            if (tokens.size() < 4) throw_at_line(path, ln, "a vertex needs 3 coordinates");
            mesh.positions.emplace_back(parse_coordinate(path, ln, tokens[1]), parse_coordinate(path, ln, tokens[2]),
                                        parse_coordinate(path, ln, tokens[3]));
        } else if (tokens[0] == "vt") {
            if (tokens.size() < 2) throw_at_line(path, ln, "a texture coordinate needs at least 1 value");
            texcoords.emplace_back(parse_coordinate(path, ln, tokens[1]),
                                   tokens.size() > 2 ? parse_coordinate(path, ln, tokens[2]) : 0.0);
        } else if (tokens[0] == "f") {
            if (tokens.size() < 4)
                throw_at_line(path, ln, "a face needs at least 3 vertices, this one has " +
                                            std::to_string(tokens.size() - 1));
            corners.clear();
            for (size_t i = 1; i < tokens.size(); ++i) {
                const std::string_view token = tokens[i];
                const size_t slash = token.find('/');
                long long index = 0;
                if (!parse_int(token.substr(0, slash), index))
                    throw_at_line(path, ln, "'" + std::string(token) + "' is not a vertex index");
                corners.push_back(static_cast<uint32_t>(resolve_index(
                    path, ln, index, static_cast<long long>(mesh.positions.size()), kVertexIndex, forward)));
                long long texcoord = -1;
                if (slash != std::string_view::npos) {
                    const std::string_view rest = token.substr(slash + 1);
                    const std::string_view t = rest.substr(0, rest.find('/'));
                    if (!t.empty()) {
                        long long ti = 0;
                        if (!parse_int(t, ti))
                            throw_at_line(path, ln, "'" + std::string(token) + "' has a bad texture index");
                        texcoord = resolve_index(path, ln, ti, static_cast<long long>(texcoords.size()),
                                                 kTextureIndex, forward);
                    }
                }
                corner_texcoord.push_back(texcoord);
            }
            mesh.add_face(corners.begin(), corners.end());
        }
        // vn, g, o, s, usemtl, mtllib, l, p, ...: not geometry this reader keeps.
    }
    for (const ForwardReference& ref : forward) {
        const size_t count = ref.kind == &kVertexIndex ? mesh.positions.size() : texcoords.size();
        if (ref.index > static_cast<long long>(count))
            throw_at_line(path, ref.line, std::string(ref.kind->what) + " " + std::to_string(ref.index) +
                                              " is out of range (the file has " + std::to_string(count) + " " +
                                              ref.kind->plural + ")");
    }
    if (!texcoords.empty() && !mesh.face_vertices.empty()) {
        std::vector<long long> of_vertex(mesh.positions.size(), -1);
        bool per_vertex = true;
        for (size_t c = 0; c < mesh.face_vertices.size() && per_vertex; ++c) {
            long long& t = of_vertex[mesh.face_vertices[c]];
            per_vertex = corner_texcoord[c] >= 0 && (t < 0 || t == corner_texcoord[c]);
            t = corner_texcoord[c];
        }
        if (per_vertex) {
            mesh.uv.assign(mesh.positions.size(), Eigen::Vector2d::Zero());
            for (size_t v = 0; v < of_vertex.size(); ++v)
                if (of_vertex[v] >= 0) mesh.uv[v] = texcoords[static_cast<size_t>(of_vertex[v])];
        }
    }
    return mesh;
}

}  // namespace rangequad::mesh_io_detail
