// The JSON sidecar of range images that carry no camera (PFM depth maps, EXR depth images from elsewhere).
//
// Fields (docs/range-image-input.md is the user-facing description):
//   "camera_model" or "projection"  required; a string starting with "pinhole" or "orthographic" (any case)
//   "width", "height"               optional; if given, must equal the image size
//   "fx", "fy"                      required for pinhole: focal lengths in pixels
//   "cx", "cy"                      required: principal point in pixels (OpenCV: pixel centres at integers)
//   "pixel_spacing"                 required for orthographic: scene units between pixel centres
//   "world_from_camera"             optional (default identity): 4x4 row-major nested arrays,
//                                   world = M * [camera point, 1]
//   "depth" or "depth_kind"         optional (default z-depth): a string starting with "z-depth", "z_depth",
//                                   "zdepth" (distance along camera +z) or "ray" / "distance" (along the ray)
//   "invalid_value"                 optional (default 0): the depth of pixels without a hit; +-inf and NaN
//                                   never are hits
//   "views"                         optional: an array of objects with the fields above, one per part of a
//                                   multi-part EXR (fields outside "views" are defaults for every entry)
// Other fields are ignored.
#include <algorithm>
#include <cctype>
#include <cmath>
#include <cstdint>
#include <limits>
#include <filesystem>
#include <fstream>
#include <sstream>

#include <nlohmann/json.hpp>

#include "range_image_io_internal.h"
#include "rangequad/core/error.h"

namespace rangequad::io_detail {

using nlohmann::json;

void line_and_column(const std::string& text, size_t byte_offset, size_t& line, size_t& column) {
    line = 1;
    column = 1;
    const size_t end = std::min(byte_offset, text.size());
    for (size_t i = 0; i < end; ++i) {
        if (text[i] == '\n') {
            ++line;
            column = 1;
        } else {
            ++column;
        }
    }
}

void require_regular_file(const std::string& path) {
    namespace fs = std::filesystem;
    std::error_code ec;
    const fs::file_status st = fs::status(path, ec);
    if (!fs::exists(st)) throw IoError(path + ": no such file");
    if (fs::is_directory(st)) throw IoError(path + ": is a folder, not a file");
}

namespace {

std::string lower(std::string s) {
    std::transform(s.begin(), s.end(), s.begin(), [](unsigned char c) { return char(std::tolower(c)); });
    return s;
}
bool starts_with(const std::string& s, const std::string& prefix) { return s.compare(0, prefix.size(), prefix) == 0; }

// Field lookup with the sidecar's name and the field in every message. `where` is "FILE" or "FILE: views[2]".
class Fields {
public:
    Fields(const json& object, const json* defaults, std::string where)
        : object_(object), defaults_(defaults), where_(std::move(where)) {}

    const json* find(const char* name) const {
        auto it = object_.find(name);
        if (it != object_.end()) return &*it;
        if (defaults_) {
            auto d = defaults_->find(name);
            if (d != defaults_->end()) return &*d;
        }
        return nullptr;
    }
    [[noreturn]] void fail(const std::string& field, const std::string& what) const {
        throw InputError(where_ + ": field '" + field + "' " + what);
    }
    double number(const char* name) const {
        const json* j = find(name);
        if (!j) fail(name, "is missing");
        return as_number(*j, name);
    }
    double number_or(const char* name, double fallback) const {
        const json* j = find(name);
        return j ? as_number(*j, name) : fallback;
    }
    double as_number(const json& j, const std::string& name) const {
        if (!j.is_number()) fail(name, "must be a number, got " + j.dump());
        return j.get<double>();
    }
    int integer(const char* name) const {
        const json* j = find(name);
        if (!j) fail(name, "is missing");
        if (!j->is_number_integer()) fail(name, "must be an integer, got " + j->dump());
        // Read wide: get<int> would wrap a value beyond int (4294967297 would pass as 1).
        const bool in_range = j->is_number_unsigned() ? j->get<uint64_t>() <= uint64_t(std::numeric_limits<int>::max())
                                                      : j->get<int64_t>() >= std::numeric_limits<int>::min() &&
                                                            j->get<int64_t>() <= std::numeric_limits<int>::max();
        if (!in_range) fail(name, "is out of range, got " + j->dump());
        return j->get<int>();
    }
    // The first of `names` present, as a string; nullptr if none.
    const json* string_field(std::initializer_list<const char*> names, std::string& which) const {
        for (const char* n : names) {
            if (const json* j = find(n)) {
                which = n;
                if (!j->is_string()) fail(n, "must be a string, got " + j->dump());
                return j;
            }
        }
        return nullptr;
    }
    const std::string& where() const { return where_; }

private:
    const json& object_;
    const json* defaults_;
    std::string where_;
};

SidecarCamera parse_camera(const Fields& f) {
    SidecarCamera out;
    Camera& cam = out.camera;

    std::string which;
    const json* model = f.string_field({"camera_model", "projection"}, which);
    if (!model) f.fail("camera_model", "is missing (or give 'projection'): \"pinhole\" or \"orthographic\"");
    const std::string m = lower(model->get<std::string>());
    if (starts_with(m, "pinhole") || starts_with(m, "perspective"))
        cam.projection = Projection::Pinhole;
    else if (starts_with(m, "orthographic"))
        cam.projection = Projection::Orthographic;
    else
        f.fail(which, "must start with \"pinhole\" or \"orthographic\", got " + model->dump());

    const bool has_w = f.find("width") != nullptr, has_h = f.find("height") != nullptr;
    if (has_w || has_h) {
        cam.width = f.integer("width");
        cam.height = f.integer("height");
        out.has_size = true;
    }
    if (cam.projection == Projection::Pinhole) {
        cam.fx = f.number("fx");
        cam.fy = f.number("fy");
    } else {
        cam.pixel_spacing = f.number("pixel_spacing");
    }
    cam.cx = f.number("cx");
    cam.cy = f.number("cy");

    if (const json* depth = f.string_field({"depth", "depth_kind"}, which)) {
        const std::string d = lower(depth->get<std::string>());
        if (starts_with(d, "z-depth") || starts_with(d, "z_depth") || starts_with(d, "zdepth") || d == "z")
            cam.depth_kind = DepthKind::ZDepth;
        else if (starts_with(d, "ray") || starts_with(d, "distance"))
            cam.depth_kind = DepthKind::RayDistance;
        else
            f.fail(which, "must start with \"z-depth\" or \"ray\"/\"distance\", got " + depth->dump());
    }

    if (const json* m4 = f.find("world_from_camera")) {
        const char* name = "world_from_camera";
        if (!m4->is_array() || m4->size() != 4) f.fail(name, "must be 4 rows of 4 numbers (row-major)");
        for (int r = 0; r < 4; ++r) {
            const json& row = (*m4)[size_t(r)];
            if (!row.is_array() || row.size() != 4) f.fail(name, "must be 4 rows of 4 numbers (row-major)");
            for (int c = 0; c < 4; ++c)
                cam.world_from_camera(r, c) =
                    f.as_number(row[size_t(c)], std::string(name) + "[" + std::to_string(r) + "][" + std::to_string(c) + "]");
        }
    }

    if (f.find("invalid_value")) {
        const double invalid = f.number("invalid_value");
        // Depths are float: a value beyond float's range could never match one (and would not convert).
        if (std::abs(invalid) > double(std::numeric_limits<float>::max()))
            f.fail("invalid_value", "must be within float range, got " + std::to_string(invalid));
        out.invalid_value = float(invalid);
        out.has_invalid_value = true;
    }

    // Everything but the size (known once the image is read): check now, naming the sidecar.
    Camera check = cam;
    check.width = check.height = 1;
    check.validate(f.where());
    if (out.has_size && (cam.width <= 0 || cam.height <= 0))
        f.fail("width", "and 'height' must be positive, got " + std::to_string(cam.width) + " x " +
                            std::to_string(cam.height));
    return out;
}

}  // namespace

Sidecar read_sidecar(const std::string& path) {
    require_regular_file(path);
    std::ifstream in(path, std::ios::binary);
    if (!in) throw IoError(path + ": cannot open the file");
    std::ostringstream buf;
    buf << in.rdbuf();
    if (in.bad()) throw IoError(path + ": cannot read the file");
    const std::string text = buf.str();

    json root;
    try {
        root = json::parse(text);
    } catch (const json::parse_error& e) {
        // e.byte is the 1-based index of the offending byte.
        size_t line = 0, column = 0;
        line_and_column(text, e.byte > 0 ? e.byte - 1 : 0, line, column);
        std::string what = e.what();
        const size_t colon = what.find("]: ");  // drop nlohmann's "[json.exception.parse_error.101] parse error at ...: "
        if (colon != std::string::npos) what = what.substr(colon + 3);
        throw InputError(path + ": line " + std::to_string(line) + ", column " + std::to_string(column) +
                         ": malformed JSON (" + what + ")");
    } catch (const json::exception& e) {
        // A number beyond double ("1e999") is an out_of_range without a position: name its token.
        std::string what = e.what();
        if (const size_t bracket = what.find("] "); bracket != std::string::npos) what = what.substr(bracket + 2);
        throw InputError(path + ": malformed JSON (" + what + ")");
    }
    if (!root.is_object()) throw InputError(path + ": the sidecar must be a JSON object");

    Sidecar out;
    out.path = path;
    auto views = root.find("views");
    if (views != root.end()) {
        if (!views->is_array() || views->empty())
            throw InputError(path + ": field 'views' must be a non-empty array of camera objects");
        for (size_t i = 0; i < views->size(); ++i) {
            const json& v = (*views)[i];
            const std::string where = path + ": views[" + std::to_string(i) + "]";
            if (!v.is_object()) throw InputError(where + ": must be an object");
            out.cameras.push_back(parse_camera(Fields(v, &root, where)));
        }
    } else {
        out.cameras.push_back(parse_camera(Fields(root, nullptr, path)));
    }
    return out;
}

SidecarCamera Sidecar::camera_for(size_t index, size_t part_count, int width, int height,
                                  const std::string& image) const {
    if (cameras.size() > 1 && cameras.size() != part_count)
        throw InputError(path + ": field 'views' has " + std::to_string(cameras.size()) + " entries but " + image +
                         " has " + std::to_string(part_count) + " parts");
    SidecarCamera c = cameras.size() == 1 ? cameras[0] : cameras[index];
    const std::string where = cameras.size() == 1 ? path : path + ": views[" + std::to_string(index) + "]";
    if (c.has_size) {
        if (c.camera.width != width)
            throw InputError(where + ": field 'width' is " + std::to_string(c.camera.width) + " but " + image +
                             " is " + std::to_string(width) + " pixels wide");
        if (c.camera.height != height)
            throw InputError(where + ": field 'height' is " + std::to_string(c.camera.height) + " but " + image +
                             " is " + std::to_string(height) + " pixels high");
    }
    c.camera.width = width;
    c.camera.height = height;
    return c;
}

std::optional<Sidecar> find_sidecar(const std::string& image_path, const std::string& explicit_path) {
    if (!explicit_path.empty()) return read_sidecar(explicit_path);
    const std::filesystem::path beside = std::filesystem::path(image_path).replace_extension(".json");
    std::error_code ec;
    if (!std::filesystem::exists(beside, ec)) return std::nullopt;
    return read_sidecar(beside.string());
}

}  // namespace rangequad::io_detail
