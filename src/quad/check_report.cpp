#include "rangequad/quad/check_report.h"

#include <cmath>
#include <cstdarg>
#include <cstdio>

#include <nlohmann/json.hpp>

namespace rangequad {

namespace {

using nlohmann::json;

json number(double v) { return std::isfinite(v) ? json(v) : json(nullptr); }

json point(const Vec3& p) { return json::array({p.x(), p.y(), p.z()}); }

json distribution(const Distribution& d) {
    return {{"count", d.count}, {"min", number(d.min)},   {"median", number(d.median)},
            {"mean", number(d.mean)}, {"p95", number(d.p95)}, {"max", number(d.max)}};
}

// Map keys as strings ("4": 1938), so the JSON is an object.
json histogram(const std::map<uint32_t, size_t>& h) {
    json out = json::object();
    for (const auto& [k, v] : h) out[std::to_string(k)] = v;
    return out;
}

json bem_json(const BemReport& b) {
    json angles = json::array();
    for (const SolidAngleResult& s : b.solid_angles)
        angles.push_back({{"component", s.component + 1},
                          {"found_point", s.found_point},
                          {"point", point(s.point)},
                          {"solid_angle_over_4pi", s.over_4pi},
                          {"expected", s.expected},
                          {"ok", s.ok}});
    json capacitance = {{"computed", b.capacitance_computed},
                        {"value", b.capacitance_computed ? json(b.capacitance) : json(nullptr)},
                        {"units", "4 pi epsilon_0 x mesh length"},
                        {"note", b.capacitance_note},
                        {"reference_shape", b.reference_shape.empty() ? json(nullptr) : json(b.reference_shape)},
                        {"reference", b.reference_shape.empty() ? json(nullptr) : json(b.reference_capacitance)},
                        {"relative_error", b.reference_shape.empty() ? json(nullptr) : json(b.capacitance_relative_error)}};
    return {{"solid_angle_ok", b.solid_angle_ok},
            {"solid_angles", angles},
            {"capacitance", capacitance},
            {"aspect_ratio", distribution(b.aspect_ratio)},
            {"skew", distribution(b.skew)},
            {"size_gradation", distribution(b.size_gradation)},
            {"seconds", {{"solid_angle", b.seconds_solid_angle}, {"capacitance", b.seconds_capacitance}}}};
}

// printf into a std::string.
void append(std::string& out, const char* format, ...) {
    char buf[512];
    va_list args;
    va_start(args, format);
    std::vsnprintf(buf, sizeof buf, format, args);
    va_end(args);
    out += buf;
}

std::string histogram_text(const std::map<uint32_t, size_t>& h) {
    std::string out;
    for (const auto& [k, v] : h) append(out, "%s%u: %zu", out.empty() ? "" : ", ", k, v);
    return out.empty() ? "none" : out;
}

}  // namespace

bool check_passed(const MeshReport& report, const BemReport* bem) {
    return report.validity.valid && (!bem || bem->solid_angle_ok);
}

std::string check_report_text(const std::string& file, const MeshReport& r, const BemReport* bem, size_t max_problems) {
    std::string out;
    std::string sizes;
    for (const auto& [size, count] : r.faces_by_size) {
        const char* name = size == 3 ? " triangles" : size == 4 ? " quads" : nullptr;
        if (name) append(sizes, "%s%zu%s", sizes.empty() ? "" : ", ", count, name);
        else append(sizes, "%s%zu %u-gons", sizes.empty() ? "" : ", ", count, size);
    }
    append(out, "%s: %zu faces (%s), %zu vertices, %zu edges, %zu component%s\n", file.c_str(), r.faces,
           sizes.empty() ? "none" : sizes.c_str(), r.vertices, r.edges, r.components.size(),
           r.components.size() == 1 ? "" : "s");
    append(out, "topology: Euler characteristic %lld; %zu boundary loops, %zu non-manifold edges, %zu non-manifold "
                "vertices, %zu inconsistently oriented edges\n",
           r.euler_characteristic, r.boundary_loops, r.non_manifold_edges, r.non_manifold_vertices, r.inconsistent_edges);
    const size_t shown = std::min<size_t>(r.components.size(), 8);
    for (size_t c = 0; c < shown; ++c) {
        const ComponentReport& cr = r.components[c];
        append(out, "  component %zu: %zu faces, %s", c + 1, cr.faces, cr.closed ? "closed" : "open");
        if (cr.genus >= 0) append(out, ", genus %d", cr.genus);
        else append(out, ", genus unknown (not a manifold consistently oriented surface)");
        if (cr.closed) append(out, ", volume %.6g%s", cr.signed_volume, cr.nesting_depth % 2 ? " (a cavity's wall)" : "");
        out += "\n";
    }
    if (shown < r.components.size()) append(out, "  ... and %zu more components\n", r.components.size() - shown);
    append(out, "geometry: %zu degenerate faces, ", r.degenerate_faces);
    if (r.self_intersections_tested) append(out, "%zu self-intersecting face pairs\n", r.self_intersecting_pairs);
    else out += "self-intersections not tested\n";
    append(out, "valence: %s (%zu irregular interior vertices)\n", histogram_text(r.valence_histogram).c_str(),
           r.irregular_vertices);
    const Distribution& a = r.quad_corner_angles_deg;
    if (a.count)
        append(out, "quad corners: %.1f%% within the good range (min %.1f, median %.1f, max %.1f degrees)\n",
               100 * r.good_corner_fraction, a.min, a.median, a.max);
    const Distribution& e = r.edge_lengths;
    if (e.count)
        append(out, "edge lengths: min %.4g, median %.4g, max %.4g (ratio %.3g)\n", e.min, e.median, e.max,
               r.edge_length_ratio);
    if (bem) {
        out += "bem: solid angle / 4 pi:";
        if (bem->solid_angles.empty()) out += " no closed component";
        for (size_t i = 0; i < bem->solid_angles.size() && i < 8; ++i) {
            const SolidAngleResult& s = bem->solid_angles[i];
            if (s.found_point)
                append(out, " component %zu: %.6f (expected %d, %s);", s.component + 1, s.over_4pi, s.expected,
                       s.ok ? "ok" : "FAILED");
            else
                append(out, " component %zu: no enclosed point found (FAILED);", s.component + 1);
        }
        out += "\n";
        if (bem->capacitance_computed) {
            append(out, "  capacitance %.6g (units of 4 pi epsilon_0)", bem->capacitance);
            if (!bem->reference_shape.empty())
                append(out, "; as a %s: %.6g, error %+.3f%%", bem->reference_shape.c_str(), bem->reference_capacitance,
                       100 * bem->capacitance_relative_error);
            out += "\n";
        }
        if (!bem->capacitance_note.empty()) append(out, "  capacitance: %s\n", bem->capacitance_note.c_str());
        append(out,
               "  aspect ratio median %.3g, max %.3g; skew median %.3g, max %.3g; size gradation median %.3g, max %.3g\n",
               bem->aspect_ratio.median, bem->aspect_ratio.max, bem->skew.median, bem->skew.max,
               bem->size_gradation.median, bem->size_gradation.max);
    }
    if (check_passed(r, bem)) {
        out += "valid\n";
        return out;
    }
    std::string why = r.validity.valid ? "" : validity_summary(r);
    if (bem && !bem->solid_angle_ok) why += std::string(why.empty() ? "" : ", ") + "solid-angle test failed";
    append(out, "INVALID: %s\n", why.c_str());
    // Non-quad faces are problems only when quads are required.
    auto listed_kind = [&](const std::string& kind) { return kind != "non_quad_face" || r.validity.pure_quad_required; };
    size_t listed = 0, total = 0;
    for (const MeshProblem& p : r.problems) {
        if (!listed_kind(p.kind) || listed == max_problems) continue;
        ++listed;
        append(out, "  %s at (%.6g, %.6g, %.6g): %s\n", p.kind.c_str(), p.position.x(), p.position.y(), p.position.z(),
               p.detail.c_str());
    }
    for (const auto& [kind, count] : r.problem_counts) total += listed_kind(kind) ? count : 0;
    if (total > listed) append(out, "  ... %zu problems in all (--json lists more)\n", total);
    return out;
}

std::string check_report_json(const std::string& file, const MeshReport& r, const BemReport* bem) {
    const MeshValidity& v = r.validity;
    json j;
    j["file"] = file;
    j["valid"] = check_passed(r, bem);
    j["summary"] = validity_summary(r);
    j["validity"] = {{"not_empty", v.not_empty},
                     {"pure_quad", v.pure_quad},
                     {"manifold", v.manifold},
                     {"watertight", v.watertight},
                     {"oriented", v.oriented},
                     {"outward", v.outward},
                     {"no_self_intersections", v.no_self_intersections},
                     {"no_degenerate_faces", v.no_degenerate_faces},
                     {"pure_quad_required", v.pure_quad_required},
                     {"closed_required", v.closed_required},
                     {"mesh_valid", v.valid}};
    json by_size = json::object();
    for (const auto& [size, count] : r.faces_by_size) by_size[std::to_string(size)] = count;
    j["counts"] = {{"vertices", r.vertices},
                   {"unreferenced_vertices", r.unreferenced_vertices},
                   {"faces", r.faces},
                   {"faces_by_size", by_size},
                   {"edges", r.edges}};
    j["topology"] = {{"components", r.components.size()},
                     {"euler_characteristic", r.euler_characteristic},
                     {"boundary_edges", r.boundary_edges},
                     {"boundary_loops", r.boundary_loops},
                     {"non_manifold_edges", r.non_manifold_edges},
                     {"non_manifold_vertices", r.non_manifold_vertices},
                     {"inconsistent_edges", r.inconsistent_edges},
                     {"flipped_faces", r.flipped_faces},
                     {"non_orientable_patches", r.non_orientable_patches}};
    json comps = json::array();
    for (size_t c = 0; c < r.components.size(); ++c) {
        const ComponentReport& cr = r.components[c];
        comps.push_back({{"index", c + 1},
                         {"faces", cr.faces},
                         {"vertices", cr.vertices},
                         {"edges", cr.edges},
                         {"boundary_edges", cr.boundary_edges},
                         {"boundary_loops", cr.boundary_loops},
                         {"non_manifold_edges", cr.non_manifold_edges},
                         {"non_manifold_vertices", cr.non_manifold_vertices},
                         {"inconsistent_edges", cr.inconsistent_edges},
                         {"euler_characteristic", cr.euler_characteristic},
                         {"genus", cr.genus >= 0 ? json(cr.genus) : json(nullptr)},
                         {"closed", cr.closed},
                         {"signed_volume", cr.closed ? json(cr.signed_volume) : json(nullptr)},
                         {"nesting_depth", cr.nesting_depth},
                         {"outward", cr.outward},
                         {"bounds", {{"min", point(cr.bounds.min())}, {"max", point(cr.bounds.max())}}}});
    }
    j["components"] = comps;
    j["geometry"] = {{"degenerate_faces", r.degenerate_faces},
                     {"self_intersections_tested", r.self_intersections_tested},
                     {"self_intersecting_pairs", r.self_intersecting_pairs},
                     {"self_intersecting_faces", r.self_intersecting_faces}};
    j["quality"] = {{"valence_histogram", histogram(r.valence_histogram)},
                    {"boundary_valence_histogram", histogram(r.boundary_valence_histogram)},
                    {"irregular_vertices", r.irregular_vertices},
                    {"quad_corner_angles_deg", distribution(r.quad_corner_angles_deg)},
                    {"good_corner_fraction", r.good_corner_fraction},
                    {"edge_lengths", distribution(r.edge_lengths)},
                    {"edge_length_ratio", number(r.edge_length_ratio)}};
    json counts = json::object();
    for (const auto& [kind, count] : r.problem_counts) counts[kind] = count;
    j["problem_counts"] = counts;
    json problems = json::array();
    for (const MeshProblem& p : r.problems)
        problems.push_back({{"kind", p.kind}, {"position", point(p.position)}, {"detail", p.detail}});
    j["problems"] = problems;
    j["bem"] = bem ? bem_json(*bem) : json(nullptr);
    j["seconds"] = r.seconds;
    return j.dump(2) + "\n";
}

}  // namespace rangequad
