// The regression table as terminal text, Markdown and JSON.
#include <filesystem>
#include <cstdio>

#include <nlohmann/json.hpp>

#include "rangequad/pipeline/regression.h"

namespace rangequad {
namespace {

std::string genus_text(const RegressionFigures& f) {
    std::string s;
    for (size_t i = 0; i < f.genus.size(); ++i) {
        if (i == 6) return s + ",..";
        s += (i ? "," : "") + (f.genus[i] < 0 ? std::string("?") : std::to_string(f.genus[i]));
    }
    return s.empty() ? "-" : s;
}

// The figures of a row, as text cells (the same in the terminal and in Markdown).
struct Cells {
    std::string px, method, quads, valid, comp, genus, sing, angles, good, dist, seconds, result, why;
};

Cells cells(const RegressionResult& r) {
    const RegressionFigures& f = r.figures;
    char b[96];
    Cells c;
    c.result = r.passed ? "PASS" : "FAIL";
    c.why = r.why();
    std::snprintf(b, sizeof b, "%.1f", f.seconds);
    c.seconds = b;
    c.px = f.resolution ? std::to_string(f.resolution) : "-";
    if (!f.ran) {
        c.method = c.quads = c.valid = c.comp = c.genus = c.sing = c.angles = c.good = c.dist = "-";
        return c;
    }
    if (f.quads_target) std::snprintf(b, sizeof b, "%zu/%.0f", f.quads, *f.quads_target);
    else std::snprintf(b, sizeof b, "%zu", f.quads);
    c.quads = b;
    c.method = f.method;
    c.valid = f.valid ? "yes" : "no";
    c.comp = std::to_string(f.components);
    c.genus = genus_text(f);
    c.sing = std::to_string(f.singular_vertices);
    if (f.quads) {
        std::snprintf(b, sizeof b, "%.0f-%.0f", f.min_corner_deg, f.max_corner_deg);
        c.angles = b;
        std::snprintf(b, sizeof b, "%.0f%%", 100.0 * f.good_corner_fraction);
        c.good = b;
    } else {
        c.angles = c.good = "-";
    }
    if (const auto d = f.max_distance_quads()) {
        std::snprintf(b, sizeof b, "%.3f", *d);
        c.dist = b;
    } else {
        c.dist = "-";
    }
    return c;
}

}  // namespace

std::string regression_table_header() {
    char b[256];
    std::snprintf(b, sizeof b, "%-22s %5s %-6s %10s %5s %4s %-9s %4s %7s %5s %6s %7s  %-6s  %s\n", "scene", "px", "method",
                  "quads", "valid", "comp", "genus", "sing", "angles", "good", "dist/H", "seconds", "result", "why");
    return b;
}

std::string regression_table_row(const RegressionResult& r) {
    const Cells c = cells(r);
    char b[256];
    std::snprintf(b, sizeof b, "%-22s %5s %-6s %10s %5s %4s %-9s %4s %7s %5s %6s %7s  %-6s  ", r.scene.name.c_str(), c.px.c_str(),
                  c.method.c_str(), c.quads.c_str(), c.valid.c_str(), c.comp.c_str(), c.genus.c_str(), c.sing.c_str(), c.angles.c_str(),
                  c.good.c_str(), c.dist.c_str(), c.seconds.c_str(), c.result.c_str());
    return std::string(b) + c.why + "\n";
}

std::string regression_table_markdown(const std::vector<RegressionResult>& results) {
    size_t passed = 0;
    double seconds = 0.0;
    for (const auto& r : results) passed += r.passed, seconds += r.figures.seconds;
    auto escape = [](std::string s) {
        std::string out;
        for (char ch : s) out += ch == '|' ? std::string("\\|") : ch == '\n' ? std::string(" ") : std::string(1, ch);
        return out;
    };
    std::string s = "# rangequad regression\n\n";
    char b[160];
    std::snprintf(b, sizeof b, "%zu of %zu scenes pass (%.0f s).\n\n", passed, results.size(), seconds);
    s += b;
    s += "| scene | px | method | quads / target | valid | components | genus | singular vertices | corner angles (deg) | "
         "corners in [70, 110] | max distance / quad size | seconds | result | why |\n";
    s += "|---|---|---|---|---|---|---|---|---|---|---|---|---|---|\n";
    for (const auto& r : results) {
        const Cells c = cells(r);
        s += "| " + escape(r.scene.name) + " | " + c.px + " | " + c.method + " | " + c.quads + " | " + c.valid + " | " + c.comp + " | " +
             c.genus + " | " + c.sing + " | " + c.angles + " | " + c.good + " | " + c.dist + " | " + c.seconds + " | **" +
             c.result + "** | " + escape(c.why) + " |\n";
    }
    // The pictures, when the run made them (beside this file: linked by file name).
    bool pictures = false;
    for (const auto& r : results) {
        if (r.figures.preview_path.empty()) continue;
        if (!pictures) s += "\n## Meshes\n";
        pictures = true;
        const std::string file = std::filesystem::path(r.figures.preview_path).filename().string();
        s += "\n### " + escape(r.scene.name) + " (" + cells(r).result + ")\n\n![" + escape(r.scene.name) + "](" + file + ")\n";
    }
    return s;
}

std::string regression_table_json(const std::vector<RegressionResult>& results) {
    using json = nlohmann::ordered_json;
    json scenes = json::array();
    size_t passed = 0;
    double seconds = 0.0;
    for (const auto& r : results) {
        const RegressionFigures& f = r.figures;
        passed += r.passed;
        seconds += f.seconds;
        json fig = json::object();
        fig["ran"] = f.ran;
        if (!f.error.empty()) fig["error"] = f.error;
        fig["views"] = f.views;
        fig["resolution"] = f.resolution;
        if (f.ran) {
            fig["method"] = f.method;
            if (!f.fallback_reason.empty()) fig["fallback_reason"] = f.fallback_reason;
            fig["quad_size"] = f.quad_size;
            if (f.quads_target) fig["quads_target"] = *f.quads_target;
            fig["quads"] = f.quads;
            fig["faces"] = f.faces;
            fig["vertices"] = f.vertices;
            fig["valid"] = f.valid;
            fig["validity"] = f.validity;
            fig["components"] = f.components;
            fig["genus"] = f.genus;
            fig["singular_vertices"] = f.singular_vertices;
            fig["boundary_loops"] = f.boundary_loops;
            fig["corner_angles_deg"] = {{"min", f.min_corner_deg}, {"max", f.max_corner_deg}};
            fig["good_corner_fraction"] = f.good_corner_fraction;
            if (f.max_distance) {
                fig["max_distance"] = *f.max_distance;
                fig["mean_distance"] = *f.mean_distance;
                fig["max_distance_quads"] = *f.max_distance_quads();
            }
            if (!f.distance_note.empty()) fig["distance_note"] = f.distance_note;
            if (!f.mesh_path.empty()) fig["mesh"] = f.mesh_path;
            if (!f.preview_path.empty()) fig["preview"] = f.preview_path;
        }
        fig["seconds"] = f.seconds;
        json checks = json::array();
        for (const auto& c : r.checks)
            checks.push_back({{"name", c.name}, {"passed", c.passed}, {"expected", c.expected}, {"measured", c.measured}});
        scenes.push_back({{"name", r.scene.name},
                          {"description", r.scene.description},
                          {"file", r.scene.spec_file},
                          {"input", r.scene.input},
                          {"fast", r.scene.spec.fast},
                          {"has_expectations", r.scene.has_spec},
                          {"passed", r.passed},
                          {"why", r.why()},
                          {"figures", fig},
                          {"checks", checks}});
    }
    json doc = json::object();
    doc["scenes"] = scenes;
    doc["passed"] = passed;
    doc["failed"] = results.size() - passed;
    doc["seconds"] = seconds;
    return doc.dump(2) + "\n";
}

}  // namespace rangequad
