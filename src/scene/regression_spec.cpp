#include "rangequad/scene/regression_spec.h"

#include <algorithm>
#include <filesystem>
#include <fstream>
#include <sstream>

#include "json_fields.h"
#include "rangequad/core/error.h"
#include "rangequad/core/path_extension.h"

namespace rangequad {
namespace {

namespace fs = std::filesystem;
using json = nlohmann::json;
using json_fields::Reader;
using json_fields::parse_document;

std::string one_of(const Reader& r, const json& j, const std::string& at, const std::set<std::string>& names) {
    const std::string v = r.string(j, at);
    if (!names.count(v))
        r.fail(at, "must be one of " + json_fields::join(names) + ", got '" + v + "'" + json_fields::suggestion(v, names));
    return v;
}

CountExpectation count_expectation(const Reader& r, const json& j, const std::string& at) {
    r.object(j, at);
    r.check_keys(j, {"target", "tolerance"}, at);
    auto t = j.find("target");
    if (t == j.end()) r.fail(at, "field 'target' is missing");
    CountExpectation c;
    c.target = r.integer(*t, at + "/target", 0, 1000000000);
    if (auto it = j.find("tolerance"); it != j.end()) c.tolerance = r.integer(*it, at + "/tolerance", 0, 1000000000);
    return c;
}

RegressionExpectations expectations(const Reader& r, const json& j, const std::string& at) {
    r.object(j, at);
    r.check_keys(j, {"valid", "closed", "method", "components", "genus", "quads", "singular_vertices", "boundary_loops",
                     "corner_angles", "max_distance_quads"},
                 at);
    RegressionExpectations e;
    if (auto it = j.find("valid"); it != j.end()) e.valid = r.boolean(*it, at + "/valid");
    if (auto it = j.find("closed"); it != j.end()) e.closed = r.boolean(*it, at + "/closed");
    if (auto it = j.find("method"); it != j.end()) e.method = one_of(r, *it, at + "/method", {"param", "voxel"});
    if (auto it = j.find("components"); it != j.end()) e.components = int(r.integer(*it, at + "/components", 0, 1000000));
    if (auto it = j.find("genus"); it != j.end()) {
        if (!it->is_array()) r.fail(at + "/genus", "must be an array with one genus per component, e.g. [1] or [0, 0]");
        std::vector<int> g;
        for (size_t i = 0; i < it->size(); ++i) g.push_back(int(r.integer((*it)[i], at + "/genus/" + std::to_string(i), 0, 1000000)));
        if (e.components && size_t(*e.components) != g.size())
            r.fail(at + "/genus", "lists " + std::to_string(g.size()) + " components but 'components' says " +
                                      std::to_string(*e.components));
        e.genus = g;
    }
    if (auto it = j.find("quads"); it != j.end()) {
        const std::string qat = at + "/quads";
        r.object(*it, qat);
        r.check_keys(*it, {"target", "relative_tolerance"}, qat);
        if (auto t = it->find("target"); t != it->end()) e.quads_target = r.positive(*t, qat + "/target");
        auto tol = it->find("relative_tolerance");
        if (tol == it->end()) r.fail(qat, "field 'relative_tolerance' is missing (e.g. 0.25 for within 25%)");
        e.quads_relative_tolerance = r.in_range(*tol, qat + "/relative_tolerance", 0.0, 1e6);
    }
    if (auto it = j.find("singular_vertices"); it != j.end())
        e.singular_vertices = count_expectation(r, *it, at + "/singular_vertices");
    if (auto it = j.find("boundary_loops"); it != j.end())
        e.boundary_loops = count_expectation(r, *it, at + "/boundary_loops");
    if (auto it = j.find("corner_angles"); it != j.end()) {
        const std::string cat = at + "/corner_angles";
        r.object(*it, cat);
        r.check_keys(*it, {"min_deg", "max_deg", "good_fraction"}, cat);
        if (auto v = it->find("min_deg"); v != it->end()) e.min_corner_deg = r.in_range(*v, cat + "/min_deg", 0.0, 360.0);
        if (auto v = it->find("max_deg"); v != it->end()) e.max_corner_deg = r.in_range(*v, cat + "/max_deg", 0.0, 360.0);
        if (e.min_corner_deg && e.max_corner_deg && *e.min_corner_deg > *e.max_corner_deg)
            r.fail(cat, "min_deg (" + json_fields::format_number(*e.min_corner_deg) + ") is above max_deg (" +
                            json_fields::format_number(*e.max_corner_deg) + ")");
        if (auto v = it->find("good_fraction"); v != it->end())
            e.good_corner_fraction = r.in_range(*v, cat + "/good_fraction", 0.0, 1.0);
    }
    if (auto it = j.find("max_distance_quads"); it != j.end())
        e.max_distance_quads = r.non_negative(*it, at + "/max_distance_quads");
    return e;
}

void scan_parameters(const Reader& r, const json& j, const std::string& at, RegressionParameters& p) {
    r.object(j, at);
    r.check_keys(j, {"depth_noise", "seed", "views_from", "within_deg"}, at);
    if (auto it = j.find("depth_noise"); it != j.end()) p.depth_noise = r.in_range(*it, at + "/depth_noise", 0.0, 100.0);
    if (auto it = j.find("seed"); it != j.end())
        p.noise_seed = (unsigned long long)r.integer(*it, at + "/seed", 0, (1LL << 53));
    if (auto it = j.find("views_from"); it != j.end()) {
        const std::string vat = at + "/views_from";
        if (!it->is_array() || it->size() != 3) r.fail(vat, "must be an array of 3 numbers (a direction)");
        const Vec3 d(r.number((*it)[0], vat + "/0"), r.number((*it)[1], vat + "/1"), r.number((*it)[2], vat + "/2"));
        if (!(d.norm() > 0.0)) r.fail(vat, "must be a non-zero vector");
        p.views_from = d.normalized();
    }
    if (auto it = j.find("within_deg"); it != j.end()) {
        if (!p.views_from) r.fail(at + "/within_deg", "needs 'views_from' (the direction the views are counted from)");
        p.views_within_deg = r.in_range(*it, at + "/within_deg", 0.0, 180.0);
    }
}

std::string resolve(const std::string& base_folder, const std::string& relative) {
    const fs::path p(relative);
    if (p.is_absolute() || base_folder.empty()) return p.lexically_normal().string();
    return (fs::path(base_folder) / p).lexically_normal().string();
}

RegressionSpec spec_from(const Reader& r, const json& j, const std::string& at, const std::string& base_folder) {
    r.object(j, at);
    r.check_keys(j, {"fast", "views", "resolution", "margin", "quads", "quad_size", "method", "max_param_samples", "repair",
                     "grid", "iso", "scan", "reference", "expect"},
                 at);
    RegressionSpec s;
    RegressionParameters& p = s.parameters;
    if (auto it = j.find("fast"); it != j.end()) s.fast = r.boolean(*it, at + "/fast");
    if (auto it = j.find("views"); it != j.end()) p.views = int(r.integer(*it, at + "/views", 1, 10000));
    if (auto it = j.find("resolution"); it != j.end()) p.resolution = int(r.integer(*it, at + "/resolution", 2, 16384));
    if (auto it = j.find("margin"); it != j.end()) p.margin = r.in_range(*it, at + "/margin", 0.0, 10.0);
    if (auto it = j.find("quads"); it != j.end()) p.quads = r.positive(*it, at + "/quads");
    if (auto it = j.find("quad_size"); it != j.end()) {
        if (p.quads) r.fail(at + "/quad_size", "give 'quads' or 'quad_size', not both");
        p.quad_size = r.positive(*it, at + "/quad_size");
    }
    if (auto it = j.find("method"); it != j.end()) p.method = one_of(r, *it, at + "/method", {"auto", "param", "voxel"});
    if (auto it = j.find("max_param_samples"); it != j.end())
        p.max_param_samples = size_t(r.integer(*it, at + "/max_param_samples", 0, 1LL << 40));
    if (auto it = j.find("repair"); it != j.end()) p.repair = one_of(r, *it, at + "/repair", {"auto", "winding", "none"});
    if (auto it = j.find("grid"); it != j.end()) p.grid = r.string(*it, at + "/grid");
    if (auto it = j.find("iso"); it != j.end()) p.iso = r.number(*it, at + "/iso");
    if (auto it = j.find("scan"); it != j.end()) scan_parameters(r, *it, at + "/scan", p);
    if (auto it = j.find("reference"); it != j.end()) {
        const std::string ref = r.string(*it, at + "/reference");
        if (ref.empty()) r.fail(at + "/reference", "must name a mesh file of the true surface");
        s.reference = resolve(base_folder, ref);
    }
    if (auto it = j.find("expect"); it != j.end()) {
        s.expect = expectations(r, *it, at + "/expect");
        s.has_expect = true;
    }
    if (s.expect.quads_relative_tolerance && !s.expect.quads_target && !p.quads)
        r.fail(at + "/expect/quads", "needs a 'target' when the scene gives no 'quads' parameter");
    return s;
}

std::string read_text(const std::string& path) {
    std::error_code ec;
    if (!fs::exists(path, ec)) throw IoError(path + ": no such file");
    if (fs::is_directory(path, ec)) throw IoError(path + ": is a folder, not a file");
    std::ifstream in(path, std::ios::binary);
    if (!in) throw IoError(path + ": cannot open the file for reading");
    std::ostringstream s;
    s << in.rdbuf();
    if (in.bad()) throw IoError(path + ": read error");
    return s.str();
}

const char* const kSidecarSuffix = ".regress.json";

bool ends_with(const std::string& s, const std::string& suffix) {
    if (s.size() < suffix.size()) return false;
    std::string tail = s.substr(s.size() - suffix.size());
    std::transform(tail.begin(), tail.end(), tail.begin(), [](unsigned char c) { return char(std::tolower(c)); });
    return tail == suffix;
}

// The input beside a sidecar: the one file NAME.ext with a scene extension other than .json.
std::string input_beside(const std::string& sidecar, const std::string& stem) {
    const fs::path folder = fs::path(sidecar).parent_path();
    const std::set<std::string> kinds = {".csg", ".scad", ".vdb", ".obj", ".ply", ".stl", ".off"};
    std::vector<std::string> found;
    std::error_code ec;
    for (const auto& e : fs::directory_iterator(folder.empty() ? fs::path(".") : folder, ec)) {
        if (!e.is_regular_file(ec) || e.path().stem().string() != stem) continue;
        if (kinds.count(lower_extension(e.path().string()))) found.push_back((folder / e.path().filename()).string());
    }
    std::sort(found.begin(), found.end());
    if (found.empty())
        throw IoError(sidecar + ": no input beside it (" + stem + ".csg, .scad, .vdb, .obj, .ply, .stl or .off); name one with \"input\"");
    if (found.size() > 1)
        throw InputError(sidecar + ": several inputs beside it (" + found[0] + ", " + found[1] + "); name one with \"input\"");
    return found[0];
}

}  // namespace

RegressionSpec parse_regression_spec(const std::string& object_json, const std::string& source_name,
                                     const std::string& pointer, const std::string& base_folder) {
    const Reader r(source_name);
    return spec_from(r, parse_document(object_json, source_name), pointer, base_folder);
}

bool is_regression_sidecar_path(const std::string& path) { return ends_with(path, kSidecarSuffix); }

std::string regression_sidecar_path_for(const std::string& input) {
    const fs::path p(input);
    return (p.parent_path() / (p.stem().string() + kSidecarSuffix)).string();
}

RegressionSidecar read_regression_sidecar(const std::string& path) {
    const std::string text = read_text(path);
    const json doc = parse_document(text, path);
    const Reader r(path);
    if (!doc.is_object()) r.fail("", "a regression sidecar must be a JSON object with a \"regress\" object");
    r.check_keys(doc, {"name", "description", "input", "regress"}, "");
    RegressionSidecar s;
    s.path = path;
    const std::string file = fs::path(path).filename().string();
    const std::string stem = file.substr(0, file.size() - std::string(kSidecarSuffix).size());
    s.name = stem;
    if (auto it = doc.find("name"); it != doc.end()) s.name = r.string(*it, "/name");
    if (auto it = doc.find("description"); it != doc.end()) s.description = r.string(*it, "/description");
    const std::string folder = fs::path(path).parent_path().string();
    if (auto it = doc.find("input"); it != doc.end()) {
        const std::string in = r.string(*it, "/input");
        if (in.empty()) r.fail("/input", "must name the scene input");
        s.input = resolve(folder, in);
    } else {
        s.input = input_beside(path, stem);
    }
    auto reg = doc.find("regress");
    if (reg == doc.end()) r.fail("", "field 'regress' is missing");
    s.spec = spec_from(r, *reg, "/regress", folder);
    return s;
}

}  // namespace rangequad
