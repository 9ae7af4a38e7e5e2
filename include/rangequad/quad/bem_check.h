#pragma once
// Boundary element readiness (`rangequad check --bem`), beyond the validity of check_mesh:
// (a) solid angle: from a point enclosed by each closed component, its faces subtend 4 pi (the generalized
//     winding number is +1, or -1 for the wall of a cavity, which faces into it): closure and orientation as
//     a solver's integral operators see them;
// (b) capacitance by piecewise-constant collocation of the single-layer potential: one unknown charge
//     density per face, collocation at the face centroids, the face's own and nearby integrals in closed form
//     (single_layer_integral.h) over the face's centroid fan, farther ones by a 3-point rule per fan triangle;
//     dense LU. In units of 4 pi epsilon_0: a sphere of radius R has capacitance R, a unit cube 0.66068
//     (Hwang, Mascagni and Won 2010). Compared with the analytic value when the mesh is recognised as a
//     sphere (all vertices equidistant from their mean) or an axis-aligned cube;
// (c) element quality: aspect ratio (longest over shortest edge), equiangle skew (largest relative deviation
//     of a corner angle from the regular polygon's, 0 ideal, 1 degenerate), size gradation (larger over
//     smaller sqrt(area) across each interior edge).
//
// Determinism: results do not depend on the number of threads.
#include <cstddef>
#include <string>
#include <vector>

#include "rangequad/core/poly_mesh.h"
#include "rangequad/quad/mesh_check.h"

namespace rangequad {

struct BemCheckOptions {
    bool solid_angle = true;
    bool capacitance = true;
    // The dense solve takes faces^2 * 8 bytes and O(faces^3) time (4704 faces: 400 MB peak and 15 s on a
    // loaded 2-core machine; 1944 faces: 1.4 s);
    // above this many faces the capacitance is skipped with a note.
    size_t max_capacitance_faces = 5000;
    // Faces whose centroid is nearer to the collocation point than this many face diameters are integrated
    // in closed form; farther ones by quadrature (relative error of the 3-point rule ~ 1e-4 at 2 diameters).
    double near_field_diameters = 2.0;
    // |winding number - expected| below this passes the solid-angle test.
    double solid_angle_tolerance = 1e-6;
    bool threaded = true;
};

struct SolidAngleResult {
    size_t component = 0;        // index into MeshReport::components
    bool found_point = false;    // an enclosed point was found
    Vec3 point = Vec3::Zero();   // where the solid angle was measured
    double over_4pi = 0;         // solid angle of the component's faces seen from `point`, over 4 pi
    int expected = 1;            // +1, or -1 inside a cavity (odd nesting depth)
    bool ok = false;
};

struct BemReport {
    std::vector<SolidAngleResult> solid_angles;  // closed components only
    bool solid_angle_ok = true;                  // every closed component passed (vacuous without any)

    bool capacitance_computed = false;
    std::string capacitance_note;   // why it was skipped, when it was
    double capacitance = 0;         // units of 4 pi epsilon_0 (length units of the mesh)
    std::string reference_shape;    // "sphere", "cube" or empty
    double reference_capacitance = 0;
    double capacitance_relative_error = 0;  // (capacitance - reference) / reference, when there is a reference

    Distribution aspect_ratio, skew, size_gradation;
    double seconds_solid_angle = 0, seconds_capacitance = 0;
};

// `report` is check_mesh's report of the same mesh (its components and nesting are used). Throws InputError
// when the mesh is malformed or the options are out of range; SolverError if the dense factorization fails.
BemReport check_bem(const PolyMesh& mesh, const MeshReport& report, const BemCheckOptions& options = {});

// The capacitance alone (same method), in units of 4 pi epsilon_0. Precondition: faces of at least 3 corners.
double collocation_capacitance(const PolyMesh& mesh, const BemCheckOptions& options = {});

}  // namespace rangequad
