// PLY: ascii, binary_little_endian and binary_big_endian. The element "vertex" gives x y z (any scalar
// type) and, when it has both, uv from u v (or s t, texture_u texture_v); the element "face" gives the list
// "vertex_indices" (or "vertex_index") of any count and index types. Every other property and element is
// skipped by its declared type.
#include <algorithm>
#include <cmath>
#include <cstring>
#include <iomanip>
#include <sstream>
#include <string>

#include "mesh_parse.h"

namespace rangequad::mesh_io_detail {

namespace {

enum class Type { I8, U8, I16, U16, I32, U32, F32, F64 };

bool parse_type(std::string_view name, Type& type) {
    if (name == "char" || name == "int8") type = Type::I8;
    else if (name == "uchar" || name == "uint8") type = Type::U8;
    else if (name == "short" || name == "int16") type = Type::I16;
    else if (name == "ushort" || name == "uint16") type = Type::U16;
    else if (name == "int" || name == "int32") type = Type::I32;
    else if (name == "uint" || name == "uint32") type = Type::U32;
    else if (name == "float" || name == "float32") type = Type::F32;
    else if (name == "double" || name == "float64") type = Type::F64;
    else return false;
    return true;
}

size_t type_size(Type t) {
    switch (t) {
        case Type::I8: case Type::U8: return 1;
        case Type::I16: case Type::U16: return 2;
        case Type::I32: case Type::U32: case Type::F32: return 4;
        case Type::F64: return 8;
    }
    return 0;
}

struct Property {
    std::string name;
    bool is_list = false;
    Type count_type = Type::U8;
    Type type = Type::F32;
};

struct Element {
    std::string name;
    size_t count = 0;
    std::vector<Property> properties;
};

enum class Format { Ascii, BinaryLittle, BinaryBig };

// Values of the body, one at a time, in file order.
class BinaryValues {
public:
    BinaryValues(const std::string& path, const std::string& bytes, size_t offset, bool big_endian)
        : path_(path), data_(reinterpret_cast<const unsigned char*>(bytes.data())), size_(bytes.size()),
          pos_(offset), big_endian_(big_endian) {}

    double next(Type type, const std::string& element, size_t index, size_t count) {
        const size_t n = type_size(type);
        if (pos_ + n > size_)
            throw IoError(path_ + ": truncated (the file ends in " + element + " " + std::to_string(index) +
                          " of the " + std::to_string(count) + " the header declares)");
        unsigned char b[8];
        for (size_t i = 0; i < n; ++i) b[i] = data_[pos_ + (big_endian_ ? n - 1 - i : i)];
        pos_ += n;
        switch (type) {
            case Type::I8: return static_cast<int8_t>(b[0]);
            case Type::U8: return b[0];
            case Type::I16: { int16_t v; std::memcpy(&v, b, 2); return v; }
            case Type::U16: { uint16_t v; std::memcpy(&v, b, 2); return v; }
            case Type::I32: { int32_t v; std::memcpy(&v, b, 4); return v; }
            case Type::U32: { uint32_t v; std::memcpy(&v, b, 4); return v; }
            case Type::F32: { float v; std::memcpy(&v, b, 4); return v; }
            case Type::F64: { double v; std::memcpy(&v, b, 8); return v; }
        }
        return 0.0;
    }
    [[noreturn]] void fail(const std::string& element, size_t index, const std::string& what) const {
        throw_at_element(path_, element.c_str(), index, what);
    }

private:
    const std::string& path_;
    const unsigned char* data_;
    size_t size_;
    size_t pos_;
    bool big_endian_;
};

class AsciiValues {
public:
    AsciiValues(const std::string& path, const std::string& bytes, size_t offset, size_t first_line)
        : path_(path), tokens_(std::string_view(bytes).substr(offset), first_line) {}

    double next(Type, const std::string& element, size_t index, size_t count) {
        std::string_view token;
        if (!tokens_.next(token))
            throw IoError(path_ + ": truncated (the file ends in " + element + " " + std::to_string(index) +
                          " of the " + std::to_string(count) + " the header declares)");
        double value = 0.0;
        if (!parse_double(token, value))
            throw_at_line(path_, tokens_.line_number(), "'" + std::string(token) + "' is not a number");
        return value;
    }
    [[noreturn]] void fail(const std::string&, size_t, const std::string& what) const {
        throw_at_line(path_, tokens_.line_number(), what);
    }

private:
    const std::string& path_;
    TokenReader tokens_;
};

// Index of the scalar property named one of `names` (first found), or -1.
int find_scalar(const Element& e, std::initializer_list<const char*> names) {
    for (const char* name : names)
        for (size_t p = 0; p < e.properties.size(); ++p)
            if (!e.properties[p].is_list && e.properties[p].name == name) return static_cast<int>(p);
    return -1;
}

// A value read as double, for messages: integers as integers, whatever their size (a cast to an integer type
// of a value beyond it would be undefined; ASCII bodies can hold any number where an index belongs).
std::string number_text(double v) {
    if (v == std::floor(v) && std::abs(v) < 1e15) return std::to_string(static_cast<long long>(v));
    std::ostringstream s;
    s << std::setprecision(9) << v;
    return s.str();
}

template <class Values>
PolyMesh read_body(const std::vector<Element>& elements, Values& values, size_t file_size) {
    PolyMesh mesh;
    size_t vertex_count = 0;
    for (const Element& e : elements)
        if (e.name == "vertex") vertex_count = e.count;
    std::vector<uint32_t> corners;
    for (const Element& e : elements) {
        const bool is_vertex = e.name == "vertex";
        const bool is_face = e.name == "face";
        // x y z, then u v when both are there.
        int wanted[5] = {-1, -1, -1, -1, -1};
        int indices = -1;
        if (is_vertex) {
            wanted[0] = find_scalar(e, {"x"});
            wanted[1] = find_scalar(e, {"y"});
            wanted[2] = find_scalar(e, {"z"});
            wanted[3] = find_scalar(e, {"u", "s", "texture_u"});
            wanted[4] = find_scalar(e, {"v", "t", "texture_v"});
            if (wanted[3] < 0 || wanted[4] < 0) wanted[3] = wanted[4] = -1;
        }
        for (size_t p = 0; p < e.properties.size(); ++p) {
            const Property& prop = e.properties[p];
            if (is_face && prop.is_list && (prop.name == "vertex_indices" || prop.name == "vertex_index"))
                indices = static_cast<int>(p);
        }
        // An element without properties has nothing in the body, however many the header counts (looping
        // over a count of 4 billion would only take time).
        if (e.properties.empty()) continue;
        // Reserve no more than the file could hold, whatever the header claims.
        if (is_vertex) mesh.positions.reserve(std::min(e.count, file_size / 3));
        if (is_vertex && wanted[3] >= 0) mesh.uv.reserve(std::min(e.count, file_size / 5));
        if (is_face) mesh.face_offsets.reserve(std::min(e.count, file_size / 4) + 1);
        for (size_t i = 0; i < e.count; ++i) {
            double coords[5] = {0.0, 0.0, 0.0, 0.0, 0.0};
            for (size_t p = 0; p < e.properties.size(); ++p) {
                const Property& prop = e.properties[p];
                const bool keep_list = static_cast<int>(p) == indices;
                if (prop.is_list) {
                    const double n = values.next(prop.count_type, e.name, i, e.count);
                    // (A float count type is legal; beyond 2^32 it is no count, and would not convert.)
                    if (!(n >= 0 && n <= 4294967295.0) || n != std::floor(n))
                        values.fail(e.name, i, "list length " + number_text(n) + " is not a count");
                    const size_t len = static_cast<size_t>(n);
                    if (keep_list) {
                        if (len < 3)
                            values.fail(e.name, i, "a face needs at least 3 vertices, this one has " +
                                                       std::to_string(len));
                        corners.clear();
                    }
                    for (size_t k = 0; k < len; ++k) {
                        const double v = values.next(prop.type, e.name, i, e.count);
                        if (!keep_list) continue;
                        if (v != std::floor(v))
                            values.fail(e.name, i, "face index " + number_text(v) + " is not an integer");
                        if (v < 0 || v >= static_cast<double>(vertex_count))
                            values.fail(e.name, i, "face index " + number_text(v) +
                                                       " is out of range (the file has " +
                                                       std::to_string(vertex_count) + " vertices)");
                        corners.push_back(static_cast<uint32_t>(v));
                    }
                    if (keep_list) mesh.add_face(corners.begin(), corners.end());
                } else {
                    const double v = values.next(prop.type, e.name, i, e.count);
                    for (int a = 0; a < 5; ++a)
                        if (static_cast<int>(p) == wanted[a]) {
                            if (!std::isfinite(v)) values.fail(e.name, i, "a vertex coordinate is not finite");
                            coords[a] = v;
                        }
                }
            }
            if (is_vertex) {
                mesh.positions.emplace_back(coords[0], coords[1], coords[2]);
                if (wanted[3] >= 0) mesh.uv.emplace_back(coords[3], coords[4]);
            }
        }
    }
    return mesh;
}

}  // namespace

PolyMesh read_ply(const std::string& path, const std::string& bytes) {
    LineReader lines(bytes);
    std::string_view line;
    std::vector<std::string_view> tokens;
    if (!lines.next(line) || line != "ply") throw_at_line(path, 1, "not a PLY file (the first line is not 'ply')");
    Format format = Format::Ascii;
    bool have_format = false, have_end = false;
    std::vector<Element> elements;
    while (lines.next(line)) {
        split_tokens(line, tokens);
        const size_t ln = lines.line_number();
        if (tokens.empty()) continue;
        const std::string_view key = tokens[0];
        if (key == "format") {
            if (tokens.size() < 2) throw_at_line(path, ln, "'format' needs a format name");
            if (tokens[1] == "ascii") format = Format::Ascii;
            else if (tokens[1] == "binary_little_endian") format = Format::BinaryLittle;
            else if (tokens[1] == "binary_big_endian") format = Format::BinaryBig;
            else throw_at_line(path, ln, "unknown format '" + std::string(tokens[1]) + "'");
            have_format = true;
        } else if (key == "comment" || key == "obj_info") {
        } else if (key == "element") {
            long long count = 0;
            if (tokens.size() < 3 || !parse_int(tokens[2], count) || count < 0)
                throw_at_line(path, ln, "expected 'element NAME COUNT'");
            if (count > 0xFFFFFFFFll) throw_at_line(path, ln, "element count " + std::to_string(count) + " is too large");
            // A second vertex or face element would be read as more of the first, with other properties (uv
            // for some vertices only, indices checked against the wrong count): fuzz finding.
            for (const Element& e : elements)
                if (e.name == tokens[1] && (e.name == "vertex" || e.name == "face"))
                    throw_at_line(path, ln, "a second element '" + e.name + "' (a PLY file has one)");
            elements.push_back({std::string(tokens[1]), static_cast<size_t>(count), {}});
        } else if (key == "property") {
            if (elements.empty()) throw_at_line(path, ln, "'property' before any 'element'");
            Property prop;
            if (tokens.size() >= 2 && tokens[1] == "list") {
                if (tokens.size() < 5) throw_at_line(path, ln, "expected 'property list COUNT_TYPE TYPE NAME'");
                if (!parse_type(tokens[2], prop.count_type))
                    throw_at_line(path, ln, "unknown type '" + std::string(tokens[2]) + "'");
                if (!parse_type(tokens[3], prop.type))
                    throw_at_line(path, ln, "unknown type '" + std::string(tokens[3]) + "'");
                prop.is_list = true;
                prop.name = tokens[4];
            } else {
                if (tokens.size() < 3) throw_at_line(path, ln, "expected 'property TYPE NAME'");
                if (!parse_type(tokens[1], prop.type))
                    throw_at_line(path, ln, "unknown type '" + std::string(tokens[1]) + "'");
                prop.name = tokens[2];
            }
            elements.back().properties.push_back(prop);
        } else if (key == "end_header") {
            have_end = true;
            break;
        } else {
            throw_at_line(path, ln, "unexpected '" + std::string(key) + "' in the header");
        }
    }
    if (!have_end) throw IoError(path + ": truncated (the header has no 'end_header')");
    if (!have_format) throw InputError(path + ": the header has no 'format' line");
    for (const Element& e : elements) {
        if (e.name == "vertex") {
            for (const char* axis : {"x", "y", "z"}) {
                bool found = false;
                for (const Property& p : e.properties) found = found || (!p.is_list && p.name == axis);
                if (!found) throw InputError(path + ": the vertex element has no property '" + axis + "'");
            }
            if (e.count > 0xFFFFFFFFull) throw InputError(path + ": too many vertices");
        }
        if (e.name == "face" && e.count > 0) {
            bool found = false;
            for (const Property& p : e.properties)
                found = found || (p.is_list && (p.name == "vertex_indices" || p.name == "vertex_index"));
            if (!found) throw InputError(path + ": the face element has no list 'vertex_indices' or 'vertex_index'");
        }
    }
    if (format == Format::Ascii) {
        AsciiValues values(path, bytes, lines.offset(), lines.line_number() + 1);
        return read_body(elements, values, bytes.size());
    }
    BinaryValues values(path, bytes, lines.offset(), format == Format::BinaryBig);
    return read_body(elements, values, bytes.size());
}

}  // namespace rangequad::mesh_io_detail
