#pragma once
// Repair of an extracted quad mesh: what quad extraction leaves near fold-overs and singularities (a few small
// holes, the odd triangle or pentagon, a non-manifold spot) made into a closed, manifold, consistently
// oriented pure-quad mesh, without touching the rest.
//
// Steps, and why this way:
// 1. Clean-up to a manifold quad mesh with boundary loops: faces that are not quads, repeat a vertex or have
//    no area go; of identical faces (same vertex set) the first stays; every face on a non-manifold edge
//    goes (which copy of a fin is right cannot be told locally; the hole left is filled below); faces are
//    flipped to the majority orientation of their patch, and faces on edges no flip can make consistent go;
//    all faces around a non-manifold vertex go (repeated until none is left). Open components of fewer than
//    min_component_faces faces are fragments and go; closed components stay whatever their size (a small
//    separate part of the object is closed).
// 2. Parity. A quad mesh has an even number of boundary edges in each component (4 F = 2 E_inner +
//    E_boundary), but one loop may be odd, and an odd loop cannot be filled with quads. Odd loops are
//    paired, each with its nearest odd partner in the component, by the shortest path of faces in the dual
//    graph (length through face centroids and edge midpoints). Every edge the path crosses gets its
//    midpoint, the two boundary edges at its ends included, so both loops gain one edge. A face the path
//    crosses straight (opposite edges) becomes two quads through the hexagon diagonal that gives the
//    better-shaped quads (the midpoint-to-midpoint one on a regular grid); a face where the path turns
//    (adjacent edges) becomes three quads around its centre: each split of that hexagon into two quads has
//    a corner of 180 degrees at a midpoint, the three-quad pattern has none.
// 3. Filling. Each even loop of at most max_hole_edges edges is filled by recursive loop subdivision (Tam and
//    Armstrong's): the loop, laid out in its best-fit plane (on a circle by arc length when that projection
//    is not a simple polygon), is cut by the chord between two of its vertices that best turns their corners
//    into right angles, subdivided into segments of about the boundary's edge length, their number chosen so
//    both sub-loops stay even; 4-loops become a quad, 6-loops the best of two quads or three around a
//    centre. Where the boundary runs straight through several vertices (a side of three edges facing one of
//    one, as a parity path can leave) every such split has a flat corner, so a second way first lays a ring
//    of quads along the loop and subdivides the rounder loop inside. The new vertices are relaxed
//    (Laplacian: the membrane the loop spans), put onto the surface, and relaxed on it where that helps.
//    A way is rejected if a new face folds (turns against the surface, or its centroid fan overlaps itself)
//    or if projecting onto the surface moved a vertex by more than max_projection_fraction of the loop's
//    radius (a loop around a handle spans a disk across the solid, not one on the surface: filling it
//    would change the genus); of the others, the first whose corners are all good is taken, else the best.
//    When the best is still poor and the hole has spikes (a loop vertex with a single face: the hole turns
//    270 degrees around it, as extraction leaves along fold-overs), those faces are cut off (the loop then
//    runs along their other edges, which keeps its parity) and the fill is tried again; kept if clearly
//    better.
//    New faces run opposite to the loop's half-edges, so the orientation stays consistent.
// Loops left open (too large, odd without a partner, or a rejected fill) are reported with where they are.
//
// Vertices no face uses are dropped at the end (the others keep their order). New vertices are put onto
// the surface by SceneSource::closest_point when `surface` has a distance; uv, when present, is carried
// to new vertices as the average of the vertices they were made from (for inspection only).
//
// Deterministic and serial (the work is proportional to the defects, not to the mesh, beyond a few passes
// over it).
#include <cstddef>
#include <string>
#include <vector>

#include "rangequad/core/geometry.h"
#include "rangequad/core/poly_mesh.h"
#include "rangequad/scene/scene_source.h"

namespace rangequad {

struct QuadRepairOptions {
    // Open components with fewer faces than this are fragments and are removed (closed ones always stay).
    size_t min_component_faces = 12;
    // Fix the parity of odd loops by paths of split faces.
    bool fix_parity = true;
    // Holes of up to this many edges are filled; larger ones are missing coverage and stay, reported.
    size_t max_hole_edges = 64;
    // Laplacian sweeps over the new vertices of a fill: this many for the membrane the loop spans, then half
    // as many on the surface (each followed by a projection onto it), kept where they improve the fill.
    int relax_iterations = 20;
    // Fills are tried several ways (plain subdivision or a ring of quads first; the loop laid out in its
    // plane or on a circle) until one has all its corners within [this, 180 - this] degrees; otherwise the
    // best of them is taken (a later, costlier way must be better by 10 degrees). Any way that folds a face
    // is out; a corner a little past 180 degrees (a sharp crease through the hole) is not.
    double good_fill_angle_deg = 30.0;
    // A fill is rejected when projection onto the surface moves a new vertex by more than this fraction of
    // the loop's radius (perimeter / 2 pi): the loop then bounds no disk near the surface.
    double max_projection_fraction = 1.0 / 3.0;
};

// A boundary loop the repair left open. `reason`: too_large, odd_unpaired (no odd partner in its component),
// fill_off_surface (the membrane spanning it lies far from the surface: not a disk on it), fill_folds (every
// way of filling it folds a face).
struct QuadRepairLoop {
    size_t edges = 0;
    double length = 0.0;
    Vec3 position = Vec3::Zero();  // the centroid of its vertices
    std::string reason;
};

struct QuadRepairReport {
    size_t faces_before = 0, faces_after = 0;
    // Faces removed in step 1, by reason.
    size_t removed_non_quad = 0, removed_repeated_vertex = 0, removed_zero_area = 0, removed_duplicate = 0;
    size_t removed_non_manifold_edge = 0, removed_non_orientable = 0, removed_non_manifold_vertex = 0;
    size_t removed_fragment_faces = 0, removed_fragments = 0;  // faces, and the open components they made
    size_t removed_spikes = 0;  // step 3: faces cut off a hole's spikes for a better fill
    size_t flipped_faces = 0;                                  // turned to their patch's orientation
    // Boundary loops after step 1, and how many of them were odd.
    size_t loops_found = 0, odd_loops = 0;
    size_t parity_paths = 0, parity_path_faces = 0;  // paths, and the faces they split
    size_t loops_filled = 0, faces_added = 0;        // faces added by fills and by splits (not less removals)
    size_t vertices_added = 0;
    size_t vertices_removed = 0;  // no longer used by a face (or never were)
    double new_corner_min_deg = 0.0;  // the smallest corner angle of the faces the repair made (0: none made)
    std::vector<QuadRepairLoop> loops_left;
    double seconds = 0.0;

    size_t faces_removed() const {
        return removed_non_quad + removed_repeated_vertex + removed_zero_area + removed_duplicate +
               removed_non_manifold_edge + removed_non_orientable + removed_non_manifold_vertex + removed_fragment_faces +
               removed_spikes;
    }
    // Whether the mesh was changed at all.
    bool changed() const {
        return faces_removed() || flipped_faces || parity_paths || loops_filled || vertices_removed;
    }
};

// Repairs `mesh` in place (see above). `surface` may be null or without a distance: new vertices then stay
// where relaxation puts them, and a loop around a handle cannot be told from a hole (it is filled, which
// changes the genus). Throws InputError when the mesh is malformed (validate_poly_mesh) or an option
// is out of range (relax_iterations < 0, max_projection_fraction <= 0, good_fill_angle_deg outside [0, 90]).
QuadRepairReport repair_quad_mesh(PolyMesh& mesh, const SceneSource* surface, const QuadRepairOptions& options = {});

// One line for people: "removed 2 faces (1 non-quad, 1 non-manifold vertex); 4 loops (2 odd): 1 parity path
// (7 faces), 4 filled; +13 vertices; 0 left open".
std::string repair_summary(const QuadRepairReport& report);

}  // namespace rangequad
