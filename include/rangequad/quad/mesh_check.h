#pragma once
// Validation of a polygon mesh as a boundary element solver needs it (`rangequad check`; quad extraction runs
// it before writing): counts, topology (manifoldness, boundary loops, orientation, components, Euler
// characteristic and genus), geometry (degenerate faces, self-intersections, signed volumes, nesting) and
// quality figures (valence, corner angles, edge lengths), with the place of every problem found.
//
// Definitions. An edge is an unordered pair of distinct vertices joined by consecutive corners of a face;
// its uses are the faces' directed edges. A boundary edge has one use, a non-manifold edge more than two. A
// non-manifold vertex has only manifold edges around it but its faces do not form one disk or half-disk (two
// cones meeting at a point). The orientation is consistent when each two-use edge is used once in each
// direction. Components are faces joined across edges. A closed component is outward when its signed volume
// is positive where no other closed component encloses it, negative where one does (a cavity's wall faces
// into the cavity, away from the solid), and so on alternately.
//
// Determinism: the report does not depend on the number of threads.
#include <cstddef>
#include <cstdint>
#include <map>
#include <string>
#include <vector>

#include "rangequad/core/geometry.h"
#include "rangequad/core/poly_mesh.h"

namespace rangequad {

struct MeshCheckOptions {
    // What `valid` requires beyond manifold, oriented, outward, free of self-intersections and degenerate faces.
    bool require_pure_quad = true;  // every face a quad
    bool require_closed = true;     // no boundary edge
    // Problems listed per kind (all are counted).
    size_t max_problems_per_kind = 20;
    // The self-intersection test (O(n log n), the costliest part).
    bool find_self_intersections = true;
    // Quad corners counted as good: within [good_angle_min_deg, good_angle_max_deg].
    double good_angle_min_deg = 70.0;
    double good_angle_max_deg = 110.0;
    bool threaded = true;
};

// Summary of a set of values (all 0 when empty).
struct Distribution {
    size_t count = 0;
    double min = 0, median = 0, mean = 0, p95 = 0, max = 0;
};
// Sorts `values` in place. NaNs are not allowed.
Distribution summarize(std::vector<double>& values);

struct ComponentReport {
    size_t faces = 0, vertices = 0, edges = 0;
    size_t boundary_edges = 0, boundary_loops = 0;
    size_t non_manifold_edges = 0, non_manifold_vertices = 0, inconsistent_edges = 0;
    long long euler_characteristic = 0;  // vertices - edges + faces
    // (2 - euler_characteristic - boundary_loops) / 2 for a manifold, consistently oriented component; -1 else.
    int genus = -1;
    bool closed = false;
    double signed_volume = 0;  // closed components only: by the right-hand rule, > 0 for outward faces
    int nesting_depth = 0;     // closed components enclosing this one (closed, oriented components only)
    bool outward = true;       // closed, oriented components: the sign of the volume matches the nesting
    Box3 bounds;
};

// Something wrong, where it is. `kind` is one of: boundary_loop, non_manifold_edge, non_manifold_vertex,
// flipped_face, non_orientable_patch, inward_component, degenerate_face, self_intersection, non_quad_face;
// and, added by the pipeline only, uncovered_region (see PipelineOptions::min_open_coverage).
struct MeshProblem {
    std::string kind;
    Vec3 position = Vec3::Zero();
    std::string detail;
};

struct MeshValidity {
    bool not_empty = false;
    bool pure_quad = false;
    bool manifold = false;               // no non-manifold edge or vertex
    bool watertight = false;             // no boundary edge
    bool oriented = false;               // every two-use edge used once each way
    bool outward = false;                // every closed component as its nesting wants it
    bool no_self_intersections = false;  // (true when the test was not run)
    bool no_degenerate_faces = false;
    bool pure_quad_required = true, closed_required = true;  // the options' requirements
    // Set by the pipeline, never by check_mesh (which has no range images to compare with): the fraction
    // of the surface the range images see that the mesh covers (surface_coverage.h), and the fraction it
    // must reach (0: not required; the pipeline requires it of open meshes).
    double coverage_fraction = 1.0, coverage_required = 0.0;
    bool covers_seen_surface = true;  // coverage_fraction >= coverage_required
    bool valid = false;  // all of the above that the options (and the pipeline) require
};

struct MeshReport {
    size_t vertices = 0, unreferenced_vertices = 0, faces = 0;
    std::map<uint32_t, size_t> faces_by_size;  // corners -> faces
    size_t edges = 0, boundary_edges = 0, boundary_loops = 0;
    size_t non_manifold_edges = 0, non_manifold_vertices = 0;
    size_t inconsistent_edges = 0;  // two-use edges used twice the same way
    // Faces to flip to make each orientable patch (faces joined across two-use edges) consistent: the smaller
    // side of each patch; patches where no flip can help (Moebius-like) are counted apart.
    size_t flipped_faces = 0, non_orientable_patches = 0;
    std::vector<ComponentReport> components;
    long long euler_characteristic = 0;  // of the whole mesh (referenced vertices only)
    size_t degenerate_faces = 0;         // fewer than 3 corners, a repeated vertex, or zero area
    bool self_intersections_tested = false;
    size_t self_intersecting_pairs = 0;  // face pairs meeting beyond their shared vertices (self_intersections.h)
    size_t self_intersecting_faces = 0;
    // Edges per vertex, for interior and for boundary vertices; irregular: interior vertices of valence != 4.
    std::map<uint32_t, size_t> valence_histogram, boundary_valence_histogram;
    size_t irregular_vertices = 0;
    Distribution quad_corner_angles_deg;
    double good_corner_fraction = 0;  // of quad corners within the options' range
    Distribution edge_lengths;
    double edge_length_ratio = 0;  // max / min (0 without edges; infinity with a zero-length edge)
    MeshValidity validity;
    std::vector<MeshProblem> problems;               // at most max_problems_per_kind of each kind
    std::map<std::string, size_t> problem_counts;    // all of them, by kind
    double seconds = 0;
};

// Throws InputError when the mesh is malformed (validate_poly_mesh) or the options are out of range.
MeshReport check_mesh(const PolyMesh& mesh, const MeshCheckOptions& options = {});

// Generalized winding number at p of the listed faces (each as its centroid fan): 1 inside a closed outward
// surface, 0 outside, -1 inside an inward one.
double faces_winding_number(const PolyMesh& mesh, const std::vector<uint32_t>& faces, const Vec3& p);

// "valid" or what makes it invalid, in one line ("not watertight (2 boundary loops, 8 boundary edges),
// 3 self-intersecting face pairs"); requirements the options waived are not listed.
std::string validity_summary(const MeshReport& report);

}  // namespace rangequad
