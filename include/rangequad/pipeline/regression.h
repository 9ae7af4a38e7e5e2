#pragma once
// The scene regression runner behind `rangequad regress` (and scripts/regress.sh): every scene through the
// whole pipeline (as `rangequad mesh` runs it), its figures compared with the expectations stored with the
// scene (scene/regression_spec.h), one table row per scene, the table as text, JSON and Markdown, and
// `--update` rewriting the stored expectations from the current results.
//
// Steps, each its own function so they can be tested apart: collect_regression_scenes (files and folders
// to scenes with their specs), run_regression_scene (pipeline + figures), compare_with_expectations (pure),
// the table writers, and updated_expectations (the new text of the file holding the spec, and its diff).
#include <functional>
#include <optional>
#include <string>
#include <vector>

#include "rangequad/pipeline/mesh_resolution.h"
#include "rangequad/scene/regression_spec.h"

namespace rangequad {

struct RegressionScene {
    std::string name;
    std::string description;
    std::string spec_file;  // the file holding the spec: the scene .json or the sidecar (may not exist yet)
    std::string input;      // what the pipeline reads
    RegressionSpec spec;    // defaults (expect a valid mesh, nothing else) when the scene has none
    bool has_spec = false;  // a "regress" block or a sidecar was found
    std::string error;      // non-empty: the scene or its spec could not be read (its row fails with this)
};

// Scenes named by `paths`, in the order given; a folder stands for its scenes sorted by file name: every
// .json scene with a "regress" block and every *.regress.json sidecar (other files in it are not scenes
// to run). A file named directly is run even without expectations (then only "valid" is checked); a
// non-JSON input (.csg .vdb .obj ...) uses its sidecar NAME.regress.json when there is one. A sidecar
// named directly runs its input. With `fast_only`, scenes outside the fast subset are left out. A scene
// that cannot be read is returned with `error` set rather than thrown, so one bad file fails one row.
// Throws IoError for a path that does not exist.
std::vector<RegressionScene> collect_regression_scenes(const std::vector<std::string>& paths, bool fast_only = false);

// What one run measured.
struct RegressionFigures {
    bool ran = false;       // the pipeline produced a mesh
    std::string error;      // why not (the exception's message)
    std::string method;     // which made the mesh: "param" or "voxel"
    std::string fallback_reason;  // why auto fell back to voxel quads ("" when it did not)
    int views = 0, resolution = 0;
    double quad_size = 0.0;
    std::optional<double> quads_target;  // the quads parameter, when the scene gives one
    bool valid = false;
    std::string validity;   // validity_summary of the mesh check
    size_t faces = 0, quads = 0, vertices = 0;
    size_t components = 0;
    std::vector<int> genus;  // per component, sorted ascending (-1: not a manifold, oriented component)
    size_t singular_vertices = 0, boundary_loops = 0;
    double min_corner_deg = 0.0, max_corner_deg = 0.0, good_corner_fraction = 0.0;
    std::optional<double> max_distance, mean_distance;  // scene units (mesh_distance.h), when measurable
    std::string distance_note;  // why there is none, or what surface it was measured against
    double seconds = 0.0;       // the whole run: acquisition to check
    std::string mesh_path;      // the mesh written into the output folder ("" if none)
    std::string preview_path;   // its picture (RegressionRunOptions::previews; "" if none)

    std::optional<double> max_distance_quads() const {
        if (!max_distance || !(quad_size > 0.0)) return std::nullopt;
        return *max_distance / quad_size;
    }
};

// One comparison: its name ("valid", "genus", "quads", ...), whether it passed, and both sides in words.
struct RegressionCheck {
    std::string name;
    bool passed = false;
    std::string expected, measured;
};

struct RegressionResult {
    RegressionScene scene;
    RegressionFigures figures;
    std::vector<RegressionCheck> checks;
    bool passed = false;
    // "" when passed; else the failed checks, "name: measured (expected ...)", joined by "; ".
    std::string why() const;
};

// The checks of `spec.expect` against `figures` (a run that produced no mesh fails one "run" check).
std::vector<RegressionCheck> compare_with_expectations(const RegressionFigures& figures, const RegressionSpec& spec);


struct RegressionRunOptions {
    std::string output_folder;  // meshes go here as NAME.obj (also invalid ones); "" writes none
    bool previews = false;      // and a picture of each beside it, NAME.png (mesh_preview.h: two views)
    // Called from the calling thread before each stage: (scene name, stage: "render", "atlas", "field", ...).
    std::function<void(const std::string&, const std::string&)> progress;
};

// Runs one scene: load (spec parameters over the scene's own settings over `rangequad mesh`'s defaults: 26
// views, 3000 quads, the resolution chosen for the quads by resolution_for_mesh, method auto with at most
// kDefaultMaxParamSamples samples for the parametrization), render, simulate scan defects, atlas, field, parametrization, quads, check,
// distance to the true surface (the spec's reference mesh, else the source when it has a distance), and
// compares. Never throws for a failing scene: errors become the result's "run" check.
RegressionResult run_regression_scene(const RegressionScene& scene, const RegressionRunOptions& options = {});

// The table: a header line, then one line per scene, fixed width, for the terminal.
std::string regression_table_header();
std::string regression_table_row(const RegressionResult& result);
std::string regression_table_markdown(const std::vector<RegressionResult>& results);
// {"scenes": [{"name", "file", "input", "fast", "passed", "why", "figures": {...}, "checks": [...]}],
//  "passed": N, "failed": N, "seconds": S}
std::string regression_table_json(const std::vector<RegressionResult>& results);

// `--update`: the text of `result.scene.spec_file` with its "regress"/"expect" object rewritten from the
// measured figures (only the expectations it already has; all of them when it has none; tolerances kept),
// the rest of the file byte for byte as it was. A JSON scene without a "regress" block gets one; an input
// without a sidecar gets a new sidecar. `diff` lists the changed fields as "-"/"+" lines.
struct ExpectationUpdate {
    std::string file;
    std::string old_text, new_text;  // old_text is "" for a new sidecar
    std::vector<std::string> diff;
    bool changed() const { return old_text != new_text; }
};
// Throws InputError when the result has no figures to take (the run failed) or the file cannot be parsed.
ExpectationUpdate updated_expectations(const RegressionResult& result);

}  // namespace rangequad
