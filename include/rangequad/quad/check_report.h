#pragma once
// The report of `rangequad check`: as text for a person (a few lines, then the first problems with where they
// are), and as JSON for scripts and the regression runner. JSON top-level keys, always present and stable: "file", "valid", "summary", "validity", "counts", "topology", "components", "geometry",
// "quality", "problem_counts", "problems", "bem" (null without --bem), "seconds".
#include <string>

#include "rangequad/quad/bem_check.h"
#include "rangequad/quad/mesh_check.h"

namespace rangequad {

// Pretty-printed JSON text (2-space indent, trailing newline). Infinite values are written as null.
std::string check_report_json(const std::string& file, const MeshReport& report, const BemReport* bem = nullptr);

// Whether the mesh passes: report.validity.valid and, with a BEM report, every solid-angle test.
bool check_passed(const MeshReport& report, const BemReport* bem = nullptr);

// Concise text ending in "valid" or "INVALID: why", then at most `max_problems` problems with positions.
std::string check_report_text(const std::string& file, const MeshReport& report, const BemReport* bem = nullptr,
                              size_t max_problems = 10);

}  // namespace rangequad
