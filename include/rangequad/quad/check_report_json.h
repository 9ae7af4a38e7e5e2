#pragma once
// The report of `rangequad check` as JSON, for scripts and the regression runner. Top-level keys, always
// present and stable: "file", "valid", "summary", "validity", "counts", "topology", "components", "geometry",
// "quality", "problem_counts", "problems", "bem" (null without --bem), "seconds".
#include <string>

#include "rangequad/quad/bem_check.h"
#include "rangequad/quad/mesh_check.h"

namespace rangequad {

// Pretty-printed JSON text (2-space indent, trailing newline). Infinite values are written as null.
std::string check_report_json(const std::string& file, const MeshReport& report, const BemReport* bem = nullptr);

}  // namespace rangequad
