#pragma once
// Internal to src/io: helpers shared by the mesh format readers (file bytes, line-numbered text and tokens,
// number parsing, exact vertex welding) and the per-format entry points that mesh_io.cpp (triangles, for scene
// input) and poly_mesh_io.cpp (polygons as they are, for `check`) dispatch to.
#include <cstdint>
#include <string>
#include <string_view>
#include <unordered_map>
#include <vector>

#include "rangequad/core/error.h"
#include "rangequad/core/poly_mesh.h"

namespace rangequad::mesh_io_detail {

// Per-format readers: polygons kept as the file lists them (at least 3 corners each, indices checked).
// `bytes` is the whole file; `path` only names it in messages. OBJ (vt, when every vertex has one texture
// coordinate throughout) and PLY (vertex properties u, v or s, t) fill PolyMesh::uv; the others leave it empty.
PolyMesh read_obj(const std::string& path, const std::string& bytes);
PolyMesh read_ply(const std::string& path, const std::string& bytes);
PolyMesh read_stl(const std::string& path, const std::string& bytes);
PolyMesh read_off(const std::string& path, const std::string& bytes);
// Gmsh MSH 2.2 and 4.1 ASCII: triangles and quads (corner nodes of higher-order ones); points and lines ignored.
PolyMesh read_msh(const std::string& path, const std::string& bytes);

// The whole file. Throws IoError "PATH: no such file" / "PATH: cannot read ...".
std::string read_file_bytes(const std::string& path);
// Writes `bytes` to `path` atomically (core/atomic_file.h). Throws IoError naming `path`.
void write_file_bytes(const std::string& path, const std::string& bytes);

// Little-endian binary output.
void put_le32(std::string& out, uint32_t v);
void put_float_le(std::string& out, float f);
void put_double_le(std::string& out, double d);
// The shortest decimal text that reads back as the same double.
void put_shortest(std::string& out, double v);

// InputError "PATH: line N: WHAT".
[[noreturn]] void throw_at_line(const std::string& path, size_t line, const std::string& what);
// InputError "PATH: ELEMENT N: WHAT" (binary formats: "face 7", 0-based like the file's own order).
[[noreturn]] void throw_at_element(const std::string& path, const char* element, size_t index,
                                   const std::string& what);

// Splits text into lines ('\n', '\r\n' or '\r'), numbering them from 1.
class LineReader {
public:
    explicit LineReader(std::string_view text, size_t first_line = 1) : text_(text), next_line_(first_line) {}
    // The next line without its terminator; false at the end of the text.
    bool next(std::string_view& line);
    // Number of the line last returned by next().
    size_t line_number() const { return next_line_ - 1; }
    // Offset in the text just after the line last returned (and its terminator).
    size_t offset() const { return pos_; }

private:
    std::string_view text_;
    size_t pos_ = 0;
    size_t next_line_;
};

// Whitespace-separated tokens of `line` up to (not including) `comment` if it is not '\0'. Clears `out`.
void split_tokens(std::string_view line, std::vector<std::string_view>& out, char comment = '\0');

// Whole-token parses (a leading '+' is accepted). False on anything else, including overflow.
bool parse_double(std::string_view token, double& value);
bool parse_int(std::string_view token, long long& value);

// A finite coordinate or InputError at `line` naming the token.
double parse_coordinate(const std::string& path, size_t line, std::string_view token);

// Whitespace-separated tokens over many lines, each knowing its line (for bodies where line breaks do not
// matter: ASCII PLY, MSH sections).
class TokenReader {
public:
    TokenReader(std::string_view text, size_t first_line = 1) : lines_(text, first_line) {}
    // The next token; false at the end of the text.
    bool next(std::string_view& token);
    // Line of the token last returned (or of the last line read).
    size_t line_number() const { return lines_.line_number(); }

private:
    LineReader lines_;
    std::vector<std::string_view> tokens_;
    size_t next_token_ = 0;
};

// Shares exactly equal positions (-0 and +0 are equal): STL stores every triangle's corners separately.
class VertexWelder {
public:
    explicit VertexWelder(std::vector<Vec3>& positions, size_t expected_vertices = 0);
    uint32_t add(const Vec3& p);

private:
    struct Key {
        double x, y, z;
        bool operator==(const Key& o) const { return x == o.x && y == o.y && z == o.z; }
    };
    struct KeyHash {
        size_t operator()(const Key& k) const;
    };
    std::vector<Vec3>& positions_;
    std::unordered_map<Key, uint32_t, KeyHash> index_;
};

}  // namespace rangequad::mesh_io_detail
