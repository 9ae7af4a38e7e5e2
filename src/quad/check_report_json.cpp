#include "rangequad/quad/check_report_json.h"

#include <cmath>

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

}  // namespace

std::string check_report_json(const std::string& file, const MeshReport& r, const BemReport* bem) {
    const MeshValidity& v = r.validity;
    json j;
    j["file"] = file;
    j["valid"] = v.valid && (!bem || bem->solid_angle_ok);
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
