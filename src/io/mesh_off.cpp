// OFF (Object File Format): optional header "OFF" (also COFF, NOFF, CNOFF, STOFF, ... : per-vertex extras are
// ignored), then "nv nf ne", nv vertex lines, nf face lines "n i0 ... in-1 [colour]". '#' starts a comment.
// 0-based indices; polygons kept as they are.
#include <string>

#include "mesh_parse.h"

namespace rangequad::mesh_io_detail {

namespace {

// Whether `token` is an OFF header keyword ([ST][C][N][4][n]OFF); sets the flags that change the layout.
bool is_off_keyword(std::string_view token, bool& four_d, bool& n_dim) {
    if (token.size() < 3 || token.substr(token.size() - 3) != "OFF") return false;
    const std::string_view prefix = token.substr(0, token.size() - 3);
    for (char c : prefix)
        if (c != 'S' && c != 'T' && c != 'C' && c != 'N' && c != '4' && c != 'n') return false;
    four_d = prefix.find('4') != std::string_view::npos;
    n_dim = prefix.find('n') != std::string_view::npos;
    return true;
}

}  // namespace

PolyMesh read_off(const std::string& path, const std::string& bytes) {
    PolyMesh mesh;
    LineReader lines(bytes);
    std::string_view line;
    std::vector<std::string_view> tokens;

    // Next line with any tokens (comments and blank lines skipped); false at the end.
    auto next_tokens = [&]() {
        while (lines.next(line)) {
            split_tokens(line, tokens, '#');
            if (!tokens.empty()) return true;
        }
        return false;
    };

    if (!next_tokens()) throw InputError(path + ": the file is empty");
    size_t first = 0;
    bool four_d = false, n_dim = false;
    if (is_off_keyword(tokens[0], four_d, n_dim)) {
        if (four_d || n_dim)
            throw_at_line(path, lines.line_number(),
                          "'" + std::string(tokens[0]) + "' (4D or n-dimensional OFF) is not supported");
        if (tokens.size() > 1 && tokens[1] == "BINARY")
            throw_at_line(path, lines.line_number(), "binary OFF is not supported");
        if (tokens.size() > 1) {
            first = 1;  // "OFF nv nf ne" on one line
        } else if (!next_tokens()) {
            throw InputError(path + ": the file ends before the counts");
        }
    }
    if (tokens.size() < first + 2)
        throw_at_line(path, lines.line_number(), "expected the counts 'vertices faces [edges]'");
    long long nv = 0, nf = 0;
    if (!parse_int(tokens[first], nv) || nv < 0)
        throw_at_line(path, lines.line_number(), "'" + std::string(tokens[first]) + "' is not a vertex count");
    if (!parse_int(tokens[first + 1], nf) || nf < 0)
        throw_at_line(path, lines.line_number(), "'" + std::string(tokens[first + 1]) + "' is not a face count");
    if (nv > 0xFFFFFFFFll)
        throw_at_line(path, lines.line_number(), "vertex count " + std::to_string(nv) + " is too large");
    const size_t header_line = lines.line_number();

    // Counts are not trusted for reservation beyond what the file could hold (a header lie).
    mesh.positions.reserve(std::min<size_t>(static_cast<size_t>(nv), bytes.size() / 6));
    for (long long v = 0; v < nv; ++v) {
        if (!next_tokens())
            throw_at_line(path, lines.line_number(),
                          "the file ends after " + std::to_string(v) + " of the " + std::to_string(nv) +
                              " vertices declared on line " + std::to_string(header_line));
        const size_t ln = lines.line_number();
        if (tokens.size() < 3) throw_at_line(path, ln, "a vertex needs 3 coordinates");
        mesh.positions.emplace_back(parse_coordinate(path, ln, tokens[0]), parse_coordinate(path, ln, tokens[1]),
                                   parse_coordinate(path, ln, tokens[2]));
    }
    mesh.face_offsets.reserve(std::min<size_t>(static_cast<size_t>(nf), bytes.size() / 8) + 1);
    std::vector<uint32_t> corners;
    for (long long f = 0; f < nf; ++f) {
        if (!next_tokens())
            throw_at_line(path, lines.line_number(),
                          "the file ends after " + std::to_string(f) + " of the " + std::to_string(nf) +
                              " faces declared on line " + std::to_string(header_line));
        const size_t ln = lines.line_number();
        long long n = 0;
        if (!parse_int(tokens[0], n)) throw_at_line(path, ln, "'" + std::string(tokens[0]) + "' is not a corner count");
        if (n < 3) throw_at_line(path, ln, "a face needs at least 3 vertices, this one has " + std::to_string(n));
        if (static_cast<long long>(tokens.size()) - 1 < n)
            throw_at_line(path, ln, "the face declares " + std::to_string(n) + " vertices but lists " +
                                        std::to_string(tokens.size() - 1));
        corners.clear();
        for (long long i = 1; i <= n; ++i) {
            long long index = 0;
            if (!parse_int(tokens[i], index))
                throw_at_line(path, ln, "'" + std::string(tokens[i]) + "' is not a vertex index");
            if (index < 0 || index >= nv)
                throw_at_line(path, ln, "face index " + std::to_string(index) + " is out of range (the file has " +
                                            std::to_string(nv) + " vertices)");
            corners.push_back(static_cast<uint32_t>(index));
        }
        mesh.add_face(corners.begin(), corners.end());
        // Anything after the n indices is a face colour: ignored.
    }
    return mesh;
}

}  // namespace rangequad::mesh_io_detail
