#pragma once
// JSON scene files: an SDF / CSG tree plus optional acquisition settings. The format is documented in
// scenes/README.md; every error names the file and the field (as a JSON pointer, "/root/children/1/radius")
// or, for malformed JSON, the line and column.
#include <optional>
#include <string>

#include "rangequad/scene/regression_spec.h"
#include "rangequad/scene/sdf.h"

namespace rangequad {

struct SceneAcquisitionSettings {
    std::optional<int> views;
    std::optional<int> resolution;
    std::optional<double> margin;
};

struct SceneFile {
    std::string path;         // as given (or "<default scene>")
    std::string name;         // "name" field, else the file's stem
    std::string description;  // "description" field
    SdfNodePtr root;
    SceneAcquisitionSettings acquisition;
    std::string stage_settings_json;  // the "mesh" object, kept verbatim for later stages
    // The "regress" object: parameters and expectations for `rangequad regress` (regression_spec.h); its
    // relative paths are resolved against the scene file's folder.
    std::optional<RegressionSpec> regress;
};

// Parses scene JSON text; `source_name` is used in error messages. Throws InputError.
SceneFile parse_scene_json(const std::string& text, const std::string& source_name);

// Reads and parses a scene file. Throws IoError (missing / unreadable) or InputError.
SceneFile read_scene_file(const std::string& path);

// The scene built into the binary (used when no input is given): a rounded block with a through-bore, a
// torus handle and a blended boss: curved and flat faces, sharp and smooth edges, genus 2.
const std::string& default_scene_json();

}  // namespace rangequad
