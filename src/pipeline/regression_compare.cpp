// compare_with_expectations: the stored expectations against the measured figures.
#include <algorithm>
#include <cmath>
#include <cstdio>

#include "rangequad/pipeline/regression.h"

namespace rangequad {
namespace {

std::string fmt(const char* format, double v) {
    char b[64];
    std::snprintf(b, sizeof b, format, v);
    return b;
}

std::string list(const std::vector<int>& v) {
    std::string s = "[";
    for (size_t i = 0; i < v.size(); ++i) s += (i ? ", " : "") + std::to_string(v[i]);
    return s + "]";
}

RegressionCheck count_check(const char* name, size_t measured, const CountExpectation& e) {
    RegressionCheck c;
    c.name = name;
    c.measured = std::to_string(measured);
    c.expected = std::to_string(e.target) + (e.tolerance ? " +- " + std::to_string(e.tolerance) : std::string());
    c.passed = std::llabs((long long)measured - e.target) <= e.tolerance;
    return c;
}

}  // namespace

std::vector<RegressionCheck> compare_with_expectations(const RegressionFigures& f, const RegressionSpec& spec) {
    const RegressionExpectations& e = spec.expect;
    std::vector<RegressionCheck> out;
    if (!f.ran) {
        out.push_back({"run", false, "a mesh", f.error.empty() ? std::string("no mesh") : f.error});
        return out;
    }
    if (!e.method.empty())
        out.push_back({"method", f.method == e.method, e.method,
                       f.method + (f.fallback_reason.empty() ? std::string() : " (" + f.fallback_reason + ")")});
    out.push_back({"valid", f.valid == e.valid, e.valid ? (e.closed ? "valid" : "valid (open allowed)") : "not valid",
                   f.valid ? "valid" : f.validity});
    if (e.components)
        out.push_back({"components", f.components == size_t(*e.components), std::to_string(*e.components),
                       std::to_string(f.components)});
    if (e.genus) {
        std::vector<int> want = *e.genus;
        std::sort(want.begin(), want.end());
        out.push_back({"genus", want == f.genus, list(want), list(f.genus)});
    }
    if (e.quads_relative_tolerance) {
        const double target = e.quads_target ? *e.quads_target : spec.parameters.quads.value_or(0.0);
        const double tol = *e.quads_relative_tolerance;
        RegressionCheck c;
        c.name = "quads";
        c.measured = std::to_string(f.quads);
        c.expected = fmt("%.0f", target) + " +- " + fmt("%.0f", 100.0 * tol) + "%";
        c.passed = std::abs(double(f.quads) - target) <= tol * target + 1e-9;
        out.push_back(c);
    }
    if (e.singular_vertices) out.push_back(count_check("singular_vertices", f.singular_vertices, *e.singular_vertices));
    if (e.boundary_loops) out.push_back(count_check("boundary_loops", f.boundary_loops, *e.boundary_loops));
    // Corner angles only mean something when there are quads.
    const bool have_corners = f.quads > 0;
    if (e.min_corner_deg)
        out.push_back({"min_corner", have_corners && f.min_corner_deg >= *e.min_corner_deg,
                       ">= " + fmt("%g", *e.min_corner_deg) + " deg", have_corners ? fmt("%.1f", f.min_corner_deg) + " deg" : "no quads"});
    if (e.max_corner_deg)
        out.push_back({"max_corner", have_corners && f.max_corner_deg <= *e.max_corner_deg,
                       "<= " + fmt("%g", *e.max_corner_deg) + " deg", have_corners ? fmt("%.1f", f.max_corner_deg) + " deg" : "no quads"});
    if (e.good_corner_fraction)
        out.push_back({"good_corners", have_corners && f.good_corner_fraction >= *e.good_corner_fraction,
                       ">= " + fmt("%.0f", 100.0 * *e.good_corner_fraction) + "% in [70, 110] deg",
                       fmt("%.1f", 100.0 * f.good_corner_fraction) + "%"});
    if (e.max_distance_quads) {
        const auto d = f.max_distance_quads();
        out.push_back({"distance", d && *d <= *e.max_distance_quads, "<= " + fmt("%g", *e.max_distance_quads) + " quad sizes",
                       d ? fmt("%.3f", *d) + " quad sizes" : f.distance_note});
    }
    return out;
}

std::string RegressionResult::why() const {
    std::string s;
    for (const auto& c : checks) {
        if (c.passed) continue;
        if (!s.empty()) s += "; ";
        s += c.name + ": " + c.measured + " (expected " + c.expected + ")";
    }
    return s;
}

}  // namespace rangequad
