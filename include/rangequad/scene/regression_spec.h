#pragma once
// What a scene expects of the pipeline's result, and the parameters to run it with: the "regress" block of a
// JSON scene file, or a sidecar NAME.regress.json beside an input that cannot carry one (.csg, .vdb, meshes).
// `rangequad regress` reads these (pipeline/regression.h). The format is documented in scenes/README.md;
// every error names the file and the field as a JSON pointer ("bracket.json: /regress/expect/genus/1: ...").
#include <optional>
#include <string>
#include <vector>

#include "rangequad/core/geometry.h"

namespace rangequad {

// How to run the scene. Unset values fall back to the scene file's own settings, then to the defaults of
// `rangequad mesh`.
struct RegressionParameters {
    std::optional<int> views;
    std::optional<int> resolution;
    std::optional<double> margin;
    std::optional<double> quads;      // approximate quad count (the parametrization's target)
    std::optional<double> quad_size;  // or the quad edge length, in scene units (not both)
    // How `rangequad mesh` makes the quads: "auto" (the parametrization, voxel quads where it fails; the
    // default), "param" or "voxel"; and auto's limit on range-image samples for trying the parametrization
    // (unset: the CLI's default, 0: none).
    std::string method = "auto";
    std::optional<size_t> max_param_samples;
    // Input options (as the CLI's): mesh repair "auto" / "winding" / "none" (empty: auto), VDB grid and iso.
    std::string repair;
    std::string grid;
    std::optional<double> iso;
    // "scan": a scan simulated from the rendered range images (acquire/scan_defects.h): Gaussian depth
    // noise of this standard deviation in pixel spacings, and only the views looking from within
    // `views_within_deg` of the direction `views_from` (incomplete coverage).
    double depth_noise = 0.0;
    unsigned long long noise_seed = 1;
    std::optional<Vec3> views_from;
    double views_within_deg = 180.0;
};

// A count expected within `tolerance` of `target` (absolute).
struct CountExpectation {
    long long target = 0;
    long long tolerance = 0;
};

// Everything optional: a check is made only for what is given, except `valid`, which defaults to true (a
// valid mesh is what rangequad promises for every scene).
struct RegressionExpectations {
    bool valid = true;     // the mesh passes the mesh check
    bool closed = true;    // ... including watertightness (false: an open surface is meant, boundaries allowed)
    std::string method;    // "param" or "voxel": the method that must have made the mesh ("": either)
    std::optional<int> components;
    std::optional<std::vector<int>> genus;  // one per component, in any order (compared as sorted lists)
    // Quad count within relative_tolerance of target; the target defaults to the `quads` parameter.
    std::optional<double> quads_target;
    std::optional<double> quads_relative_tolerance;
    std::optional<CountExpectation> singular_vertices;  // interior vertices of valence != 4
    std::optional<CountExpectation> boundary_loops;
    // Every quad corner angle within [min_corner_deg, max_corner_deg]; at least good_corner_fraction of them
    // within the mesh check's good range ([70, 110] degrees).
    std::optional<double> min_corner_deg, max_corner_deg;
    std::optional<double> good_corner_fraction;
    // The largest distance from the mesh (vertices, edge midpoints, face centres) to the true surface, in
    // quad sizes (the parametrization's quad edge length).
    std::optional<double> max_distance_quads;
};

struct RegressionSpec {
    bool fast = false;  // in the fast subset (`rangequad regress --fast`, the test suite)
    RegressionParameters parameters;
    RegressionExpectations expect;
    bool has_expect = false;  // whether an "expect" object was given (`--update` writes one when not)
    // A mesh file of the true surface for the distance (resolved against the file holding the spec); empty:
    // the scene source itself, when it has a distance.
    std::string reference;
};

// Parses the JSON text of a "regress" object. `source_name` (the file) and `pointer` (where the object sits
// in it, e.g. "/regress") locate errors; relative paths ("reference") are resolved against `base_folder`.
// Throws InputError.
RegressionSpec parse_regression_spec(const std::string& object_json, const std::string& source_name,
                                     const std::string& pointer, const std::string& base_folder);

// A sidecar file: {"name", "description", "input", "regress": {...}}.
struct RegressionSidecar {
    std::string path;         // the sidecar file, as given
    std::string name;         // "name", else the sidecar's stem without ".regress"
    std::string description;
    std::string input;        // resolved: the "input" field against the sidecar's folder, else the one file
                              // NAME.* beside it with a scene extension (.csg .scad .vdb .obj .ply .stl .off)
    RegressionSpec spec;
};

// True for "*.regress.json".
bool is_regression_sidecar_path(const std::string& path);
// The sidecar of an input: "dir/NAME.regress.json" for "dir/NAME.ext".
std::string regression_sidecar_path_for(const std::string& input);

// Reads and parses a sidecar. Throws IoError (missing / unreadable file, input not found) or InputError.
RegressionSidecar read_regression_sidecar(const std::string& path);

}  // namespace rangequad
