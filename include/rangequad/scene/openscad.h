#pragma once
// OpenSCAD input: the flattened CSG tree OpenSCAD exports (`openscad -o model.csg model.scad`) as an SdfNode tree.
//
// Supported (everything else is refused with InputError "FILE: line L: NAME() is not supported (...)"):
//   group, union, intersection, difference, render (pass-through), color (ignored), multmatrix (any invertible
//   4x4 affine), cube, sphere, cylinder (cones and frusta), polyhedron (exact mesh solid), hull (of convex
//   primitives), minkowski (with spheres, or of convex primitives), linear_extrude (height, center, twist, scale),
//   rotate_extrude (angle) of circle, square, polygon (paths, holes by even-odd), their 2D booleans, 2D
//   multmatrix and offset(r); import() of meshes (.stl .off .obj .ply, as make_mesh_solid: broken ones bound
//   what their winding number says) and, in 2D, of DXF layers (dxf_import.h), surface() of .dat height maps
//   (openscad_surface.h), with file names relative to the model's folder; projection() (make_projection_2d); text() through FreeType in the font fontconfig finds (openscad_text.h).
//   Modifiers: `*` and `%` drop a statement, `#` and `!` are ignored.
//
// Facets: by default every curved primitive is its smooth intended surface (a sphere is a sphere whatever $fn
// says). With OpenScadOptions::facets, circles, cylinders, spheres and rotate_extrude sweeps are OpenSCAD's
// polygons, with the fragment count of openscad_fragments() (see there for how exact that reading is).
//
// Accuracy of the distance bounds (all 1-Lipschitz with the right sign, so CsgSource finds every crossing):
//   - primitives, 2D shapes, plain extrusions, polyhedra: exact signed distance (up to CSG/transform bounds);
//   - hull() of spheres of one radius (through groups and similarity transforms; the rounded box idiom): the
//     exact signed distance, the centres' convex hull offset by the radius (make_rounded_hull);
//   - other hull() and minkowski() of convex primitives: the polytope cut by supporting planes in 2000 directions
//     (Fibonacci lattice) plus the boxes' face normals, arcs between them and normals of planes through triples of
//     sphere / disk centres: exact for hulls of boxes (measured: hull of 8 spheres vs the rounded box 6e-5 of the
//     diagonal), and for curved
//     parts the surface lies at most r (1 / cos(a) - 1) ~ 1e-3 r outside the true one (a ~ 2.6 degrees,
//     the largest angle between a normal and the nearest lattice direction, r the local radius of curvature);
//   - minkowski(solid, sphere(r)) of a non-convex solid: f - r, exact where f is an exact distance (primitives,
//     unions of them; outside intersections and differences the offset is a little too large near creases);
//   - twisted / scaled linear_extrude: the 2D distance at the untwisted, unscaled point, rescaled and divided
//     by a Lipschitz bound (sdf_2d.h).
//
// Thread safety: the parser and converter are pure functions; the resulting tree is immutable.
#include <string>
#include <vector>

#include "rangequad/scene/sdf.h"

namespace rangequad {

struct OpenScadOptions {
    // Reproduce OpenSCAD's polygonal reading of curved primitives from $fn/$fa/$fs instead of the smooth surface.
    bool facets = false;
    // Unions of more than 8 children use a bounding-volume hierarchy over their boxes (make_bvh_union) instead of
    // a flat list; off only to measure what it gains.
    bool bvh_unions = true;
    // Program run for .scad input (looked up on PATH).
    std::string openscad_program = "openscad";
    // Folder that relative import() and surface() file names start from; empty: the .csg file's folder (a
    // .scad's own folder when it is exported first).
    std::string base_directory;
};

// One value of an argument.
struct ScadValue {
    enum class Kind { Undef, Bool, Number, String, Vector };
    Kind kind = Kind::Undef;
    bool boolean = false;
    double number = 0.0;
    std::string text;
    std::vector<ScadValue> items;
};

struct ScadArgument {
    std::string name;  // empty for a positional argument
    ScadValue value;
    int line = 0;
};

// `name(args) { children }` or `name(args);`.
struct ScadStatement {
    std::string name;
    std::vector<ScadArgument> arguments;
    std::vector<ScadStatement> children;
    char modifier = 0;  // one of * % # ! or 0
    int line = 0, column = 0;
};

// Parses the text of a .csg file into statements. `file` names the input in messages. Throws InputError
// "FILE: line L, column C: ..." for malformed text (unterminated comment or string, unexpected token, a number
// that does not parse).
std::vector<ScadStatement> parse_openscad_statements(const std::string& text, const std::string& file);

// Converts parsed statements (an implicit union at top level) to an SDF tree. Throws InputError
// "FILE: line L: NAME() is not supported (...)" for constructs outside the subset, "FILE: line L: NAME(): ..."
// for invalid arguments (a negative size, a singular matrix, a missing polygon), and "FILE: the model is empty".
SdfNodePtr openscad_to_sdf(const std::vector<ScadStatement>& statements, const std::string& file,
                           const OpenScadOptions& options = {});

// parse_openscad_statements + openscad_to_sdf.
SdfNodePtr parse_openscad_csg(const std::string& text, const std::string& file, const OpenScadOptions& options = {});

// Reads a .csg file (IoError when it cannot be read).
SdfNodePtr read_openscad_csg(const std::string& path, const OpenScadOptions& options = {});

// Runs `openscad -o TMP.csg path` in a fresh temporary folder and reads the result. Throws InputError when the
// program is not on PATH (saying to install it or export .csg), or when it fails (with its exit code and
// stderr).
SdfNodePtr read_openscad_scad(const std::string& path, const OpenScadOptions& options = {});

// OpenSCAD's documented fragment count of a circle of radius r: fn > 0 ? max(fn, 3)
// : ceil(max(min(360 / fa, 2 pi r / fs), 5)); 3 for r below 1e-10.
int openscad_fragments(double r, double fn, double fs, double fa);

}  // namespace rangequad
