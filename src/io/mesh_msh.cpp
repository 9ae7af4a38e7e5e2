// Gmsh MSH, ASCII versions 2.x and 4.1: the nodes, and the surface elements as polygons (triangles and
// quads; the corner nodes of second-order ones). Points and lines are skipped; volume elements too, but a
// file with volume elements and no surface element is refused (check reads surfaces). Node tags may be
// sparse and in any order; vertices are numbered in the order of their tags (so a file whose tags are
// 1..N gives vertex i the node tag i + 1, as write_poly_mesh writes them). Other sections
// ($PhysicalNames, $Entities, $NodeData, ...) are skipped.
#include <algorithm>
#include <string>
#include <unordered_map>

#include "mesh_parse.h"

namespace rangequad::mesh_io_detail {

namespace {

enum class ElementKind { Skipped, Triangle, Quad, Volume };

// Nodes per element type and what it is (Gmsh's numbering); false for a type this reader does not know.
bool element_type(long long type, int& nodes, ElementKind& kind) {
    struct Entry {
        int type, nodes;
        ElementKind kind;
    };
    static const Entry table[] = {
        {1, 2, ElementKind::Skipped},   {8, 3, ElementKind::Skipped},   {15, 1, ElementKind::Skipped},
        {26, 4, ElementKind::Skipped},  {27, 5, ElementKind::Skipped},  {28, 6, ElementKind::Skipped},
        {2, 3, ElementKind::Triangle},  {9, 6, ElementKind::Triangle},  {20, 9, ElementKind::Triangle},
        {21, 10, ElementKind::Triangle}, {3, 4, ElementKind::Quad},     {10, 9, ElementKind::Quad},
        {16, 8, ElementKind::Quad},     {4, 4, ElementKind::Volume},    {5, 8, ElementKind::Volume},
        {6, 6, ElementKind::Volume},    {7, 5, ElementKind::Volume},    {11, 10, ElementKind::Volume},
        {12, 27, ElementKind::Volume},  {13, 18, ElementKind::Volume},  {14, 14, ElementKind::Volume},
        {17, 20, ElementKind::Volume},  {18, 15, ElementKind::Volume},  {19, 13, ElementKind::Volume},
        {29, 20, ElementKind::Volume},
    };
    for (const Entry& e : table)
        if (e.type == type) {
            nodes = e.nodes;
            kind = e.kind;
            return true;
        }
    return false;
}

class MshReader {
public:
    MshReader(const std::string& path, const std::string& bytes) : path_(path), bytes_(bytes), tokens_(bytes) {}

    PolyMesh read() {
        std::string_view token;
        if (!tokens_.next(token) || token != "$MeshFormat")
            throw_at_line(path_, 1, "not a Gmsh MSH file (it does not begin with $MeshFormat)");
        const std::string_view version = word("$MeshFormat");
        const long long file_type = integer("$MeshFormat", "file type");
        integer("$MeshFormat", "data size");
        if (file_type != 0) throw_at_line(path_, line(), "binary MSH is not supported (write it as ASCII)");
        if (version.substr(0, 2) == "2.") {
            version_ = 2;
        } else if (version == "4.1") {
            version_ = 4;
        } else {
            throw_at_line(path_, line(), "MSH version " + std::string(version) + " is not supported (2.2 and 4.1 are)");
        }
        expect_end("$MeshFormat");
        bool have_nodes = false;
        while (tokens_.next(token)) {
            if (token.empty() || token[0] != '$') throw_at_line(path_, line(), "expected a section, found '" + std::string(token) + "'");
            if (token == "$Nodes") {
                if (have_nodes) throw_at_line(path_, line(), "a second $Nodes section");
                version_ == 2 ? read_nodes_2() : read_nodes_4();
                order_nodes_by_tag();
                have_nodes = true;
                expect_end("$Nodes");
            } else if (token == "$Elements") {
                if (!have_nodes) throw_at_line(path_, line(), "$Elements before $Nodes");
                version_ == 2 ? read_elements_2() : read_elements_4();
                expect_end("$Elements");
            } else {
                skip_section(token);
            }
        }
        if (mesh_.face_count() == 0 && volume_elements_ > 0)
            throw InputError(path_ + ": the file has " + std::to_string(volume_elements_) +
                             " volume elements and no surface element (check reads surface meshes)");
        return std::move(mesh_);
    }

private:
    size_t line() const { return tokens_.line_number(); }

    std::string_view word(const char* section) {
        std::string_view token;
        if (!tokens_.next(token)) throw IoError(path_ + ": truncated (the file ends inside " + section + ")");
        return token;
    }
    long long integer(const char* section, const char* what) {
        const std::string_view token = word(section);
        long long value = 0;
        if (!parse_int(token, value))
            throw_at_line(path_, line(), std::string(what) + " '" + std::string(token) + "' is not an integer");
        return value;
    }
    // A count, and never more than the rest of the file could hold (a header that lies).
    size_t count(const char* section, const char* what) {
        const long long value = integer(section, what);
        if (value < 0 || static_cast<unsigned long long>(value) > bytes_.size())
            throw_at_line(path_, line(), std::string(what) + " " + std::to_string(value) + " is impossible for a file of " +
                                             std::to_string(bytes_.size()) + " bytes");
        return static_cast<size_t>(value);
    }
    void expect_end(const std::string& section) {
        const std::string end = "$End" + section.substr(1);
        const std::string_view token = word(section.c_str());
        if (token != end)
            throw_at_line(path_, line(), "expected " + end + ", found '" + std::string(token) + "'");
    }
    void skip_section(std::string_view start) {
        const std::string end = "$End" + std::string(start.substr(1));
        std::string_view token;
        while (tokens_.next(token))
            if (token == end) return;
        throw IoError(path_ + ": truncated (the file ends inside " + std::string(start) + ")");
    }

    void add_node(long long tag, size_t line_of_tag) {
        if (tag <= 0) throw_at_line(path_, line_of_tag, "node tag " + std::to_string(tag) + " is not positive");
        const auto [it, inserted] = node_index_.emplace(tag, static_cast<uint32_t>(mesh_.positions.size()));
        if (!inserted) throw_at_line(path_, line_of_tag, "node " + std::to_string(tag) + " is defined twice");
        mesh_.positions.emplace_back();
    }
    Vec3 coordinates() {
        Vec3 p;
        for (int a = 0; a < 3; ++a) {
            const std::string_view token = word("$Nodes");  // before line(): it may start a new line
            p[a] = parse_coordinate(path_, line(), token);
        }
        return p;
    }

    void read_nodes_2() {
        const size_t n = count("$Nodes", "node count");
        reserve_nodes(n);
        for (size_t i = 0; i < n; ++i) {
            const long long tag = integer("$Nodes", "node tag");
            add_node(tag, line());
            mesh_.positions.back() = coordinates();
        }
    }
    void read_nodes_4() {
        const size_t blocks = count("$Nodes", "entity block count");
        reserve_nodes(count("$Nodes", "node count"));
        integer("$Nodes", "minimum node tag");
        integer("$Nodes", "maximum node tag");
        for (size_t b = 0; b < blocks; ++b) {
            const long long dim = integer("$Nodes", "entity dimension");
            integer("$Nodes", "entity tag");
            const long long parametric = integer("$Nodes", "parametric flag");
            const size_t n = count("$Nodes", "node count of a block");
            if (dim < 0 || dim > 3) throw_at_line(path_, line(), "entity dimension " + std::to_string(dim) + " is not 0-3");
            const size_t first = mesh_.positions.size();
            for (size_t i = 0; i < n; ++i) {
                const long long tag = integer("$Nodes", "node tag");
                add_node(tag, line());
            }
            for (size_t i = 0; i < n; ++i) {
                mesh_.positions[first + i] = coordinates();
                for (long long k = 0; parametric != 0 && k < dim && k < 3; ++k) word("$Nodes");  // u [v [w]]
            }
        }
    }
    void order_nodes_by_tag() {
        std::vector<std::pair<long long, uint32_t>> tags(node_index_.begin(), node_index_.end());
        std::sort(tags.begin(), tags.end());
        bool in_order = true;
        for (size_t k = 0; k < tags.size() && in_order; ++k) in_order = tags[k].second == k;
        if (in_order) return;
        std::vector<Vec3> positions(tags.size());
        for (size_t k = 0; k < tags.size(); ++k) {
            positions[k] = mesh_.positions[tags[k].second];
            node_index_[tags[k].first] = static_cast<uint32_t>(k);
        }
        mesh_.positions = std::move(positions);
    }
    void reserve_nodes(size_t n) {
        mesh_.positions.reserve(std::min(n, bytes_.size() / 8));
        node_index_.reserve(std::min(n, bytes_.size() / 8));
    }

    // One element of `type` whose tag was just read: its nodes.
    void read_element(long long tag, long long type, size_t line_of_tag) {
        int nodes = 0;
        ElementKind kind = ElementKind::Skipped;
        if (!element_type(type, nodes, kind))
            throw_at_line(path_, line_of_tag, "element " + std::to_string(tag) + ": element type " +
                                                  std::to_string(type) + " is not supported");
        const int corners = kind == ElementKind::Triangle ? 3 : kind == ElementKind::Quad ? 4 : 0;
        corners_.clear();
        for (int k = 0; k < nodes; ++k) {
            const long long node = integer("$Elements", "node tag");
            if (k >= corners) continue;
            const auto it = node_index_.find(node);
            if (it == node_index_.end())
                throw_at_line(path_, line(), "element " + std::to_string(tag) + " names node " + std::to_string(node) +
                                                 ", which $Nodes does not define");
            corners_.push_back(it->second);
        }
        if (corners > 0) mesh_.add_face(corners_.begin(), corners_.end());
        if (kind == ElementKind::Volume) ++volume_elements_;
    }

    void read_elements_2() {
        const size_t n = count("$Elements", "element count");
        mesh_.face_offsets.reserve(std::min(n, bytes_.size() / 8) + 1);
        for (size_t i = 0; i < n; ++i) {
            const long long tag = integer("$Elements", "element tag");
            const size_t ln = line();
            const long long type = integer("$Elements", "element type");
            const size_t tags = count("$Elements", "tag count");
            for (size_t t = 0; t < tags; ++t) integer("$Elements", "element tag");
            read_element(tag, type, ln);
        }
    }
    void read_elements_4() {
        const size_t blocks = count("$Elements", "entity block count");
        const size_t n = count("$Elements", "element count");
        mesh_.face_offsets.reserve(std::min(n, bytes_.size() / 8) + 1);
        integer("$Elements", "minimum element tag");
        integer("$Elements", "maximum element tag");
        for (size_t b = 0; b < blocks; ++b) {
            integer("$Elements", "entity dimension");
            integer("$Elements", "entity tag");
            const long long type = integer("$Elements", "element type");
            const size_t ln = line();
            int nodes = 0;
            ElementKind kind;
            if (!element_type(type, nodes, kind))
                throw_at_line(path_, ln, "element type " + std::to_string(type) + " is not supported");
            const size_t in_block = count("$Elements", "element count of a block");
            for (size_t i = 0; i < in_block; ++i) {
                const long long tag = integer("$Elements", "element tag");
                read_element(tag, type, line());
            }
        }
    }

    const std::string& path_;
    const std::string& bytes_;
    TokenReader tokens_;
    int version_ = 0;
    PolyMesh mesh_;
    std::unordered_map<long long, uint32_t> node_index_;
    std::vector<uint32_t> corners_;
    size_t volume_elements_ = 0;
};

}  // namespace

PolyMesh read_msh(const std::string& path, const std::string& bytes) { return MshReader(path, bytes).read(); }

}  // namespace rangequad::mesh_io_detail
