#include "rangequad/scene/scene_file.h"

#include <cmath>
#include <filesystem>
#include <fstream>
#include <map>
#include <set>
#include <sstream>

#include <nlohmann/json.hpp>

#include "json_fields.h"
#include "rangequad/core/error.h"

namespace rangequad {
namespace {

using json = nlohmann::json;

constexpr double kPi = 3.14159265358979323846;

// Parsing context: the file name and the JSON pointer of the current value, for error messages.
class Parser {
public:
    explicit Parser(std::string source) : source_(std::move(source)) {}

    [[noreturn]] void fail(const std::string& pointer, const std::string& what) const {
        throw InputError(source_ + ": " + (pointer.empty() ? std::string("/") : pointer) + ": " + what);
    }

    SdfNodePtr node(const json& j, const std::string& at) const;

    double number(const json& j, const std::string& at) const {
        if (!j.is_number()) fail(at, "must be a number, got " + type_name(j));
        const double v = j.get<double>();
        if (!std::isfinite(v)) fail(at, "must be finite");
        return v;
    }
    double positive(const json& j, const std::string& at) const {
        const double v = number(j, at);
        if (!(v > 0.0)) fail(at, "must be positive, got " + format(v));
        return v;
    }
    double non_negative(const json& j, const std::string& at) const {
        const double v = number(j, at);
        if (!(v >= 0.0)) fail(at, "must be zero or positive, got " + format(v));
        return v;
    }
    int positive_int(const json& j, const std::string& at) const {
        if (!j.is_number_integer() && !(j.is_number() && std::floor(j.get<double>()) == j.get<double>()))
            fail(at, "must be an integer, got " + type_name(j));
        const double v = j.get<double>();
        if (!(v >= 1.0) || v > 1e6) fail(at, "must be a positive integer, got " + format(v));
        return int(v);
    }
    Vec3 vec3(const json& j, const std::string& at) const {
        if (!j.is_array() || j.size() != 3) fail(at, "must be an array of 3 numbers");
        return Vec3(number(j[0], at + "/0"), number(j[1], at + "/1"), number(j[2], at + "/2"));
    }
    // A size: one number (a cube) or three.
    Vec3 size3(const json& j, const std::string& at) const {
        if (j.is_number()) {
            const double s = positive(j, at);
            return Vec3::Constant(s);
        }
        const Vec3 v = vec3(j, at);
        for (int i = 0; i < 3; ++i)
            if (!(v[i] > 0.0)) fail(at + "/" + std::to_string(i), "must be positive, got " + format(v[i]));
        return v;
    }
    Mat4 matrix4(const json& j, const std::string& at) const {
        if (!j.is_array() || j.size() != 4) fail(at, "must be 4 rows of 4 numbers (row-major)");
        Mat4 m;
        for (int r = 0; r < 4; ++r) {
            const std::string row_at = at + "/" + std::to_string(r);
            if (!j[r].is_array() || j[r].size() != 4) fail(row_at, "must be a row of 4 numbers");
            for (int c = 0; c < 4; ++c) m(r, c) = number(j[r][c], row_at + "/" + std::to_string(c));
        }
        return m;
    }
    const json& required(const json& obj, const char* key, const std::string& at) const {
        auto it = obj.find(key);
        if (it == obj.end()) fail(at, std::string("field '") + key + "' is missing");
        return *it;
    }
    void check_keys(const json& obj, const std::set<std::string>& allowed, const std::string& at) const;

    static std::string type_name(const json& j) { return j.type_name(); }
    static std::string format(double v) {
        std::ostringstream s;
        s << v;
        return s.str();
    }

private:
    std::string source_;
    // Nodes being parsed, outermost first: node() recurses per level and so do the SDF tree's evaluations, so
    // the depth is bounded (20000 nested transforms overflowed the stack; a fuzz-found kind of input).
    static constexpr int kMaxNodeNesting = 256;
    mutable int node_depth_ = 0;
    SdfNodePtr primitive_or_operation(const json& j, const std::string& type, const std::string& at) const;
    Mat4 node_transform(const json& j, const std::string& at) const;
};

using json_fields::join;
using json_fields::suggestion;

void Parser::check_keys(const json& obj, const std::set<std::string>& allowed, const std::string& at) const {
    for (auto it = obj.begin(); it != obj.end(); ++it) {
        const std::string& k = it.key();
        if (allowed.count(k) || k.rfind("_", 0) == 0 || k == "comment") continue;  // "_x", "comment": notes
        fail(at + "/" + k, "unknown field '" + k + "'" + suggestion(k, allowed) + "; allowed here: " + join(allowed));
    }
}

const std::set<std::string> kTransformKeys = {"translate", "rotate", "scale", "matrix"};

const std::map<std::string, std::set<std::string>> kNodeKeys = {
    {"sphere", {"radius", "center"}},
    {"box", {"size", "center"}},
    {"rounded_box", {"size", "radius", "center"}},
    {"torus", {"major_radius", "minor_radius", "center"}},
    {"cylinder", {"radius", "height", "center"}},
    {"capsule", {"a", "b", "radius"}},
    {"cone", {"bottom_radius", "top_radius", "height", "center"}},
    {"half_space", {"normal", "offset"}},
    {"union", {"children"}},
    {"intersection", {"children"}},
    {"difference", {"children"}},
    {"smooth_union", {"children", "radius"}},
    {"transform", {"child"}},
};

Mat4 Parser::node_transform(const json& j, const std::string& at) const {
    // parent_from_node = matrix * translate * rotate * scale (scale first, matrix last).
    Mat4 m = Mat4::Identity();
    if (auto it = j.find("scale"); it != j.end()) {
        const Vec3 s = size3(*it, at + "/scale");
        m = Mat4(Eigen::Vector4d(s.x(), s.y(), s.z(), 1.0).asDiagonal()) * m;
    }
    if (auto it = j.find("rotate"); it != j.end()) {
        Mat3 r;
        if (it->is_object()) {
            check_keys(*it, {"axis", "angle"}, at + "/rotate");
            const Vec3 axis = vec3(required(*it, "axis", at + "/rotate"), at + "/rotate/axis");
            if (!(axis.norm() > 0.0)) fail(at + "/rotate/axis", "must be a non-zero vector");
            const double angle = number(required(*it, "angle", at + "/rotate"), at + "/rotate/angle");
            r = Eigen::AngleAxisd(angle * kPi / 180.0, axis.normalized()).toRotationMatrix();
        } else {
            // Degrees about x, then y, then z (OpenSCAD's rotate([x, y, z])).
            const Vec3 a = vec3(*it, at + "/rotate") * (kPi / 180.0);
            r = (Eigen::AngleAxisd(a.z(), Vec3::UnitZ()) * Eigen::AngleAxisd(a.y(), Vec3::UnitY()) *
                 Eigen::AngleAxisd(a.x(), Vec3::UnitX()))
                    .toRotationMatrix();
        }
        Mat4 rm = Mat4::Identity();
        rm.topLeftCorner<3, 3>() = r;
        m = rm * m;
    }
    if (auto it = j.find("translate"); it != j.end()) {
        Mat4 t = Mat4::Identity();
        t.topRightCorner<3, 1>() = vec3(*it, at + "/translate");
        m = t * m;
    }
    if (auto it = j.find("matrix"); it != j.end()) m = matrix4(*it, at + "/matrix") * m;
    return m;
}

SdfNodePtr Parser::node(const json& j, const std::string& at) const {
    struct Level {
        int& depth;
        ~Level() { --depth; }
    } level{++node_depth_};
    if (node_depth_ > kMaxNodeNesting)
        fail(at, "nodes nested deeper than " + std::to_string(kMaxNodeNesting) + " levels");
    if (!j.is_object()) fail(at, "a scene node must be an object with a \"type\", got " + type_name(j));
    const json& type_j = required(j, "type", at);
    if (!type_j.is_string()) fail(at + "/type", "must be a string");
    const std::string type = type_j.get<std::string>();
    auto keys = kNodeKeys.find(type);
    if (keys == kNodeKeys.end()) {
        std::set<std::string> names;
        for (const auto& k : kNodeKeys) names.insert(k.first);
        fail(at + "/type", "unknown node type '" + type + "'" + suggestion(type, names) + "; known types: " + join(names));
    }
    std::set<std::string> allowed = keys->second;
    allowed.insert("type");
    allowed.insert(kTransformKeys.begin(), kTransformKeys.end());
    check_keys(j, allowed, at);

    SdfNodePtr n = primitive_or_operation(j, type, at);
    Mat4 m = node_transform(j, at);
    if (auto it = j.find("center"); it != j.end()) {
        // "center" places a primitive before the node's own transform applies.
        Mat4 c = Mat4::Identity();
        c.topRightCorner<3, 1>() = vec3(*it, at + "/center");
        m = m * c;
    }
    try {
        return make_transform(n, m);
    } catch (const InputError& e) {
        fail(at, e.what());
    }
}

SdfNodePtr Parser::primitive_or_operation(const json& j, const std::string& type, const std::string& at) const {
    auto children = [&](const char* key) {
        const std::string cat = at + "/" + key;
        const json& c = required(j, key, at);
        if (!c.is_array() || c.empty()) fail(cat, "must be a non-empty array of nodes");
        std::vector<SdfNodePtr> out;
        for (size_t i = 0; i < c.size(); ++i) out.push_back(node(c[i], cat + "/" + std::to_string(i)));
        return out;
    };
    auto num = [&](const char* key) { return number(required(j, key, at), at + "/" + key); };
    auto pos = [&](const char* key) { return positive(required(j, key, at), at + "/" + key); };
    try {
        if (type == "sphere") return make_sphere(pos("radius"));
        if (type == "box") return make_box(size3(required(j, "size", at), at + "/size"));
        if (type == "rounded_box") {
            const Vec3 size = size3(required(j, "size", at), at + "/size");
            const double r = non_negative(required(j, "radius", at), at + "/radius");
            if (r > size.minCoeff() / 2.0)
                fail(at + "/radius", "must be at most half the smallest size (" + format(size.minCoeff() / 2.0) +
                                         "), got " + format(r));
            return make_rounded_box(size, r);
        }
        if (type == "torus") {
            const double big = pos("major_radius"), small = pos("minor_radius");
            return make_torus(big, small);
        }
        if (type == "cylinder") return make_cylinder(pos("radius"), pos("height"));
        if (type == "capsule") {
            const Vec3 a = vec3(required(j, "a", at), at + "/a"), b = vec3(required(j, "b", at), at + "/b");
            return make_capsule(a, b, pos("radius"));
        }
        if (type == "cone") {
            const double r1 = non_negative(required(j, "bottom_radius", at), at + "/bottom_radius");
            const double r2 = non_negative(required(j, "top_radius", at), at + "/top_radius");
            if (r1 == 0.0 && r2 == 0.0) fail(at, "a cone needs a positive bottom_radius or top_radius");
            return make_cone(r1, r2, pos("height"));
        }
        if (type == "half_space") {
            const Vec3 n = vec3(required(j, "normal", at), at + "/normal");
            if (!(n.norm() > 0.0)) fail(at + "/normal", "must be a non-zero vector");
            return make_half_space(n, num("offset"));
        }
        if (type == "union") return make_union(children("children"));
        if (type == "intersection") return make_intersection(children("children"));
        if (type == "difference") return make_difference(children("children"));
        if (type == "smooth_union") {
            auto c = children("children");
            return make_smooth_union(std::move(c), pos("radius"));
        }
        if (type == "transform") return node(required(j, "child", at), at + "/child");
    } catch (const InputError& e) {
        const std::string what = e.what();
        if (what.rfind(source_ + ":", 0) == 0) throw;  // already located
        fail(at, what);
    }
    fail(at + "/type", "unhandled node type '" + type + "'");
}


}  // namespace

SceneFile parse_scene_json(const std::string& text, const std::string& source_name) {
    const json doc = json_fields::parse_document(text, source_name);
    const Parser p(source_name);
    if (!doc.is_object()) p.fail("", "a scene file must be a JSON object with a \"root\" node");
    if (doc.contains("expect"))
        p.fail("/expect", "expectations live in the \"regress\" object now: move this to /regress/expect (scenes/README.md)");
    p.check_keys(doc, {"name", "description", "root", "acquisition", "mesh", "regress"}, "");

    SceneFile scene;
    scene.path = source_name;
    scene.name = std::filesystem::path(source_name).stem().string();
    if (auto it = doc.find("name"); it != doc.end()) {
        if (!it->is_string()) p.fail("/name", "must be a string");
        scene.name = it->get<std::string>();
    }
    if (auto it = doc.find("description"); it != doc.end()) {
        if (!it->is_string()) p.fail("/description", "must be a string");
        scene.description = it->get<std::string>();
    }
    scene.root = p.node(p.required(doc, "root", ""), "/root");
    if (auto it = doc.find("acquisition"); it != doc.end()) {
        if (!it->is_object()) p.fail("/acquisition", "must be an object");
        p.check_keys(*it, {"views", "resolution", "margin"}, "/acquisition");
        if (auto v = it->find("views"); v != it->end()) scene.acquisition.views = p.positive_int(*v, "/acquisition/views");
        if (auto v = it->find("resolution"); v != it->end())
            scene.acquisition.resolution = p.positive_int(*v, "/acquisition/resolution");
        if (auto v = it->find("margin"); v != it->end())
            scene.acquisition.margin = p.non_negative(*v, "/acquisition/margin");
    }
    json stages = json::object();
    if (auto it = doc.find("mesh"); it != doc.end()) {
        if (!it->is_object()) p.fail("/mesh", "must be an object");
        stages["mesh"] = *it;
    }
    scene.stage_settings_json = stages.dump();
    if (auto it = doc.find("regress"); it != doc.end())
        scene.regress = parse_regression_spec(it->dump(), source_name, "/regress",
                                              std::filesystem::path(source_name).parent_path().string());
    return scene;
}

SceneFile read_scene_file(const std::string& path) {
    std::error_code ec;
    if (!std::filesystem::exists(path, ec)) throw IoError(path + ": no such file");
    if (std::filesystem::is_directory(path, ec)) throw IoError(path + ": is a folder, not a scene file");
    std::ifstream in(path, std::ios::binary);
    if (!in) throw IoError(path + ": cannot open the file for reading");
    std::ostringstream s;
    s << in.rdbuf();
    if (in.bad()) throw IoError(path + ": read error");
    return parse_scene_json(s.str(), path);
}

const std::string& default_scene_json() {
    static const std::string text = R"json({
  "name": "default",
  "description": "A rounded block with a through-bore, a torus handle and a smoothly blended boss.",
  "root": {
    "type": "difference",
    "children": [
      {
        "type": "union",
        "children": [
          {"type": "smooth_union", "radius": 0.15, "children": [
            {"type": "rounded_box", "size": [2.0, 1.4, 0.8], "radius": 0.12},
            {"type": "cylinder", "radius": 0.35, "height": 0.6, "center": [0.55, 0.0, 0.55]}
          ]},
          {"type": "torus", "major_radius": 0.45, "minor_radius": 0.12,
           "rotate": [90, 0, 0], "translate": [-1.0, 0.0, 0.0]}
        ]
      },
      {"type": "cylinder", "radius": 0.28, "height": 2.0, "center": [-0.35, 0.0, 0.0]}
    ]
  }
})json";
    return text;
}

}  // namespace rangequad
