// collect_regression_scenes: files and folders to the scenes they stand for, each with its spec.
#include <algorithm>
#include <filesystem>
#include <set>

#include <fstream>
#include <sstream>

#include <nlohmann/json.hpp>

#include "rangequad/core/error.h"
#include "rangequad/core/path_extension.h"
#include "rangequad/pipeline/regression.h"
#include "rangequad/scene/scene_file.h"

namespace rangequad {
namespace {

namespace fs = std::filesystem;

RegressionScene from_sidecar(const std::string& path) {
    RegressionScene s;
    s.spec_file = path;
    s.name = fs::path(path).filename().string();
    try {
        RegressionSidecar sc = read_regression_sidecar(path);
        s.name = sc.name;
        s.description = sc.description;
        s.input = sc.input;
        s.spec = sc.spec;
        s.has_spec = true;
    } catch (const Error& e) {
        s.error = e.what();
    }
    return s;
}

// A .json scene; `required`: named directly, so it runs even without a "regress" block.
std::optional<RegressionScene> from_scene_file(const std::string& path, bool required) {
    RegressionScene s;
    s.spec_file = path;
    s.input = path;
    s.name = fs::path(path).stem().string();
    try {
        const SceneFile f = read_scene_file(path);
        s.name = f.name;
        s.description = f.description;
        if (f.regress) {
            s.spec = *f.regress;
            s.has_spec = true;
        } else if (!required) {
            return std::nullopt;
        }
    } catch (const Error& e) {
        s.error = e.what();
    }
    return s;
}

// In a folder, JSON files that are not scenes (a scan's camera sidecar, say) are not scene rows; a file that
// is not even JSON is kept (as an error row): it is most likely a scene with a typo.
bool looks_like_scene(const std::string& path) {
    std::ifstream in(path, std::ios::binary);
    std::ostringstream text;
    text << in.rdbuf();
    const nlohmann::json doc = nlohmann::json::parse(text.str(), nullptr, false);
    return doc.is_discarded() || (doc.is_object() && doc.contains("root"));
}

RegressionScene from_input(const std::string& path) {
    const std::string sidecar = regression_sidecar_path_for(path);
    std::error_code ec;
    if (fs::exists(sidecar, ec)) return from_sidecar(sidecar);
    RegressionScene s;
    s.spec_file = sidecar;  // where --update would write one
    s.input = path;
    s.name = fs::path(path).stem().string();
    return s;
}

}  // namespace

std::vector<RegressionScene> collect_regression_scenes(const std::vector<std::string>& paths, bool fast_only) {
    std::vector<RegressionScene> out;
    auto add = [&](std::optional<RegressionScene> s) {
        if (s) out.push_back(std::move(*s));
    };
    for (const std::string& path : paths) {
        std::error_code ec;
        if (!fs::exists(path, ec)) throw IoError(path + ": no such file or folder");
        if (fs::is_directory(path, ec)) {
            std::vector<fs::path> files;
            for (const auto& e : fs::directory_iterator(path, ec))
                if (e.is_regular_file(ec)) files.push_back(e.path());
            std::sort(files.begin(), files.end(), [](const fs::path& a, const fs::path& b) { return a.filename() < b.filename(); });
            for (const auto& f : files) {
                const std::string p = (fs::path(path) / f.filename()).string();
                if (is_regression_sidecar_path(p)) add(from_sidecar(p));
                else if (lower_extension(f) == ".json" && looks_like_scene(p)) add(from_scene_file(p, false));
            }
        } else if (is_regression_sidecar_path(path)) {
            add(from_sidecar(path));
        } else if (lower_extension(path) == ".json") {
            add(from_scene_file(path, true));
        } else {
            add(from_input(path));
        }
    }
    // The same scene reached twice (a folder and one of its files) runs once.
    std::vector<RegressionScene> unique;
    std::set<std::pair<std::string, std::string>> seen;
    for (auto& s : out) {
        const auto key = std::make_pair(fs::path(s.spec_file).lexically_normal().string(), s.input);
        if (!seen.insert(key).second) continue;
        if (fast_only && s.error.empty() && !s.spec.fast) continue;
        unique.push_back(std::move(s));
    }
    return unique;
}

}  // namespace rangequad
