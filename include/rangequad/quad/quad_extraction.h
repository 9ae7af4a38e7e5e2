#pragma once
// Quad extraction from a parametrized range-image atlas (paper Sec. 7 "Quadrangulation", made robust the way
// QEx, Ebke et al. 2013, is): the integer grid of the parametrization, found in every range image, traced
// along iso-lines within and across images, merged into one polygon mesh. No triangle mesh of the surface is
// reconstructed: quads come from the range images' own parametrization.
//
// How, and why this way:
// 1. Exact charts. Coordinates go to fixed point (2^-20 quad units), values within snap_tolerance of an
//    integer snap to it, and every vertex of a range image takes one copy's value propagated around its fan
//    through the same-image transitions, so all copies agree bit for bit; a closed fan whose transitions
//    compose to a rotation is a singular vertex and is put on the rotation's fixed point (an integer point).
//    Transitions (quarter turns plus integer translations) are then exact, and every topological decision
//    below is an exact integer orientation test. Flipped and degenerate triangles, triangles stretched far
//    beyond any parametrization's distortion (garbage), and fans whose valence disagrees with their rotation
//    are set aside with the triangles around them that cover the same parametric area. A fold of the global
//    parametrization is in every image that sees the spot, so each such region is then untangled inside its
//    image where that can be done exactly (its inner vertices re-embedded with its boundary fixed, Tutte's
//    way; every triangle positive and every fan's valence right afterwards; fold_untangle.cpp); the regions
//    that cannot be (a cone inside, a fold reaching the image's boundary) stay set aside and the surface
//    there is taken from the other images that see it (QEx traces through fold-overs instead).
// 2. Grid points: the integer points of each remaining triangle, one per image for a point on a shared edge
//    (the smaller triangle makes it) or a vertex (the fan's smallest triangle).
// 3. Vertices: grid points of different images are one vertex when a cross-image edge maps one's integer
//    coordinates exactly onto the other's and they are within merge_distance in 3D. Only overlap edges are
//    followed (the atlas never overlaps opposite sheets), so two sheets of a thin wall are never joined.
//    Links apply in order of 3D distance, never putting two points of one image in one vertex. Each
//    point searches the images above its own until two links (a chain of links is enough).
// 4. Edges: from each vertex, in each of its directions (4, or the 3 / 5 of a singular vertex's fan), the
//    iso-line is traced to the next grid point: across the triangles of one image through their
//    transitions (so cuts inside an image are crossed), and where that image ends, or a fold was set aside,
//    on in an overlapping image through the cross-image transition (the line u = U continues as u' = U',
//    both integers, so it ends at that image's copy of the same grid point). The line is shifted
//    infinitesimally off every vertex (symbolic perturbation), so each crossing is decided exactly. Tracing
//    across images is what closes quads that straddle image boundaries: no quad needs to lie in one image.
//    Two repairs follow (QEx step 7): vertices the merge missed are joined when v's line reaches w and w's
//    line back reaches v' != v within merge_distance (both one unit back from w along one iso-line); and an
//    edge traced one way only (the other way found no image to continue in) is taken both ways.
// 5. Faces: the half-edge v -> w pairs with w's edge back (by the arrival direction through the charts'
//    rotations, or by target at singular vertices); the face left of it continues with w's next edge
//    clockwise from the way back. Each half-edge is in at most one face, so no face is emitted twice; faces
//    repeating a corner or a directed edge are rejected. Because faces are built from the merged vertices'
//    edges rather than collected per image, a quad seen by several images is one face by construction.
// 6. Positions: the average of a vertex's grid points, moved onto the surface by SceneSource::closest_point
//    when a source with a distance is given. Faces are counter-clockwise seen from outside: atlas triangles
//    face their camera (outward) and the parametrization preserves orientation.
// Problems (traces that end nowhere, unpaired edges, rejected faces, boundary loops, non-manifold vertices,
// singular vertices off the grid) are reported with 3D positions; extraction itself never throws for them.
//
// Limits: a singular vertex must have its whole fan in one image (one image must see the disk around it);
// its position is its pixel's, which is within a pixel of the cone, not on it. A vertex on a sharp crease
// comes from triangles cutting across the crease, so it sits up to a fraction of a pixel inside, and
// closest_point moves it onto the nearer face rather than onto the crease.
//
// Deterministic: the result does not depend on the number of threads.
#include <cstddef>
#include <string>
#include <vector>

#include "rangequad/atlas/atlas.h"
#include "rangequad/core/poly_mesh.h"
#include "rangequad/param/parametrization.h"
#include "rangequad/scene/scene_source.h"

namespace rangequad {

struct QuadExtractionOptions {
    // Two grid points with the same integer coordinates under the transitions are one vertex only if they are
    // also this close in 3D, in quad sizes (so two sheets of a thin wall are never joined).
    double merge_distance = 0.5;
    // Parametric coordinates this close to an integer (quad units) are that integer.
    double snap_tolerance = 1e-6;
    // Move each output vertex onto the true surface (SceneSource::closest_point) when a source is given.
    bool snap_to_surface = true;
    // Fill PolyMesh::uv with each vertex's integer coordinates in the chart of the image that traced it
    // (charts of different images differ by their transitions, so these are for inspection, not texturing).
    bool write_uv = false;
};

// Something extraction could not make right, with where it is.
// Kinds: open_trace (an iso-line that no image continues: a hole in the coverage, or the surface's own
// boundary), unpaired_edge, nonmanifold_face_rejected, non_quad_face, boundary_loop, nonmanifold_vertex,
// fold_set_aside, singularity_moved / singularity_off_grid, inconsistent_fan, nonfinite_uv,
// oversized_triangle. Beyond a hundred of one kind, one more entry gives the count.
struct ExtractionProblem {
    std::string kind;
    Vec3 position = Vec3::Zero();   // where (zero for summaries)
    std::string detail;
};

struct QuadExtractionStats {
    size_t grid_points = 0;         // integer points found in triangles (all images, before merging)
    size_t vertices = 0;            // after merging (those used by faces)
    size_t traced_edges = 0;
    size_t failed_traces = 0;
    size_t unpaired_edges = 0;      // traced, but the vertex reached has no unique edge back
    size_t quads = 0, triangles = 0, pentagons = 0, other_faces = 0;
    size_t rejected_faces = 0;      // faces that would have made the mesh non-manifold
    size_t boundary_loops = 0;
    size_t nonmanifold_vertices = 0;
    size_t singular_vertices = 0;   // closed fans with a non-zero rotation, over all images
    size_t set_aside_triangles = 0; // flipped, degenerate, or near a fold (left to other images)
    size_t untangled_triangles = 0; // of the triangles near folds, those untangled in place (not set aside)
    size_t untangled_regions = 0, tangled_regions = 0;  // fold regions untangled, and those that stay set aside
    size_t merge_links = 0;         // cross-image identifications applied
    size_t repair_merges = 0;       // of those, found by tracing (a line and the line back end at different points)
    size_t completed_edges = 0;     // edges traced one way only (the other way ended nowhere)
    double seconds = 0.0;           // in all; then per step
    double seconds_charts = 0.0, seconds_grid_points = 0.0, seconds_merge = 0.0, seconds_faces = 0.0;
};

struct QuadExtraction {
    PolyMesh mesh;
    std::vector<ExtractionProblem> problems;
    QuadExtractionStats stats;
};

// `surface` may be null (positions are then the average of the vertex's images).
// Throws InputError if the parametrization does not fit the atlas (array sizes, edge ids) or its quad_size
// is not positive, or for invalid options.
QuadExtraction extract_quads(const Atlas& atlas, const Parametrization& param, const SceneSource* surface,
                             const QuadExtractionOptions& options = {});

}  // namespace rangequad
