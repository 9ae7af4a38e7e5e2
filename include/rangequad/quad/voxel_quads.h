#pragma once
// Quads from a voxelization of the solid: the fallback mesher when the parametrization's quads cannot be
// made valid (and `rangequad mesh --method voxel` on its own). Always a closed, 2-manifold, consistently
// oriented pure-quad mesh, by construction rather than by luck:
// 1. Inside / outside at the centre of every voxel of a grid of spacing voxel_size: the source's sign
//    (signed_distance < 0) where it has a distance, else the parity of the hits in front of the point in
//    each orthographic range image, by majority over the views (every hit along every ray is recorded).
// 2. Faces: one quad per face between an inside and an outside voxel (the boundary of the union of inside
//    cubes), counter-clockwise seen from the outside voxel.
// 3. Manifold by construction: where two inside voxels meet along an edge only (which would put four faces
//    on one grid edge), the outside voxel nearer the surface beside them joins the inside, so parts that
//    touch become one solid (their union); then every grid edge has two faces. Around a grid point, faces
//    linked through their shared edges form cycles (two cones meeting at a point make two), and each cycle
//    gets its own vertex: every vertex has one disk of faces.
// 4. Connectivity: the staircase leaves about half of the vertices irregular on curved surfaces (valence 3
//    on the steps' corners, 5 and 6 in their hollows); greedy diagonal collapses and edge rotations
//    (quad_valence_fix.h) make most of them regular, keeping the mesh closed, manifold and of its genus.
// 5. Positions: each vertex at the mean of the points where the segments between the centres of its faces'
//    two voxels cross the surface (linear in the signed distance; midpoints without one: the dual-contouring
//    placement of surface nets; merged vertices at the mean of theirs), then rounds of relaxation along the
//    surface toward the squares fitted to the quads (VoxelRelaxation::SquareFit), each followed by a move
//    onto the surface (SceneSource::closest_point) where the source has a distance. Where faces cross after
//    that (neighbours collapsing onto a sharp edge, thin walls), their vertices go back to the surface-nets
//    places; if faces still cross with the changed connectivity (whose surface-nets places, unlike the
//    staircase's, are not each inside their own cell), the whole step is redone on the staircase.
// The genus is that of the face-connected voxel solid, after the octant samples (the solid at twice the
// resolution) have joined thin parts and kept the loops of thin bars and narrow holes: features thinner than
// half a voxel can still be lost or cut, and
// sharp edges are only as sharp as the closest-point moves (or keep_features) make them. Deterministic
// (independent of the thread count).
#include <cstddef>

#include "rangequad/core/poly_mesh.h"
#include "rangequad/core/range_image.h"
#include "rangequad/quad/quad_valence_fix.h"
#include "rangequad/scene/scene_source.h"

namespace rangequad {

enum class VoxelRelaxation {
    Laplacian,  // the mean of the edge neighbours: even edge lengths, but corners stay as the staircase made them
    // The mean over the vertex's quads of where the square fitted to each quad (least squares over rotation,
    // scale and position in the quad's plane) puts it: squares the quads, blended with the neighbours' mean
    // (VoxelQuadOptions::laplacian_weight), which keeps the sizes even.
    SquareFit,
};

struct VoxelQuadOptions {
    // Grid spacing in scene units (> 0). The boundary of inside cubes has about 1.5 x area / voxel_size^2
    // faces (the staircase of a surface at a random angle), and the diagonal collapses of fix_connectivity
    // take up to a tenth of them away on curved surfaces, so voxel_size = 1.16 x the quad size gives about
    // the count of a parametrized mesh of that quad size there.
    double voxel_size = 0.0;
    // Rounds of tangential smoothing (each followed by the move onto the surface); 0 = surface-nets positions.
    int smoothing_rounds = 20;
    // What each round moves a vertex toward (along the surface; see VoxelRelaxation).
    VoxelRelaxation relaxation = VoxelRelaxation::SquareFit;
    // Fraction of the way to that target each round moves (damping: 1 overshoots where targets disagree).
    double relaxation_step = 0.5;
    // SquareFit: the weight of the neighbours' mean in the target (0 = squares only).
    double laplacian_weight = 1.0 / 3.0;
    // Move vertices onto the surface when the source has a distance.
    bool snap_to_surface = true;
    // Vertices beside a sharp edge or corner of the surface (normals more than feature_angle_deg apart
    // around them) onto it in the last rounds, where the source has a distance. Off by default: on CAD parts
    // it brings the mean distance to the surface down 1.2-4x, but the edges run diagonally across the
    // grid's quads, so the quads along them get worse corners (up to 5 % fewer corners in [70, 110]
    // degrees), and it costs six distances per sample (about 2 s on a mesh source of 3000 quads).
    bool keep_features = false;
    double feature_angle_deg = 45.0;
    // Fewer irregular vertices before the smoothing: diagonal collapses and edge rotations (quad_valence_fix.h)
    // on the staircase connectivity. Undone (the staircase kept) if faces still cross after untangling.
    bool fix_connectivity = true;
    QuadValenceOptions valence;
    // Then the fixes again on the relaxed places, up to this many times while they change something: quads
    // the staircase had folded are flat and convex there, so more operations pass the checks (elephant: 4 %
    // fewer irregular vertices). Each costs one more relaxation. 0: once only.
    int connectivity_refixes = 1;
    // Put the vertices of faces that cross each other after the moves back to their surface-nets places.
    bool untangle = true;
    // Last, each vertex of a corner within this many degrees of flat or shut (a handful per mesh, where a
    // vertex was pulled onto a crease or between a thin part's sides) moves to the nearby place on the surface
    // that gives its quads the best worst corner, unless that makes faces cross. 0: off.
    double worst_corner_deg = 25.0;
    // Join the pieces that a part thinner than a voxel (a tail, a spoke) falls into where it misses the voxel
    // centres: outside voxels holding some of the solid (at one of 8 octant samples) become inside along the
    // shortest chains between pieces. Needs a source with a distance.
    bool join_thin_parts = true;
    // Keep the loops that parts and holes thinner than a voxel make (a window's mullion, a hole drilled
    // through a plate) where they miss the voxel centres: chains of voxels that the octant samples show as
    // solid (or as empty) switch sides when that gives the solid a handle (or a tunnel) whose ends are far
    // apart around it. Needs a source with a distance.
    bool keep_thin_handles = true;
    // Grow back parts thinner than a voxel that end (a horn's tip, a fin, a cup's thin wall), which miss the
    // voxel centres and vanish without changing the topology: outside voxels at most half of whose octant
    // samples are inside, touching the body's samples across a face, join the inside outward from the body
    // while each keeps the topology (a simple point) and does not close a groove narrower than a voxel.
    // Needs a source with a distance.
    bool grow_thin_tips = true;
    // Inside parts (face-connected) of fewer voxels than this are dropped as specks below the resolution,
    // unless they are the largest part, and enclosed outside parts (bubbles) that small are filled; 0 or 1
    // keeps everything.
    int min_part_voxels = 8;
    // Up to this many times the faces of voxel_size, the grid is refined (voxels 0.87 x smaller each time)
    // while the voxel solid's Euler characteristic or number of parts differs from that of the solid its
    // octant samples show at twice the resolution (specks and bubbles of the same volume dropped from both):
    // features thinner than the quads (a skull's bones, an arm close to a body) lose or gain loops that more
    // quads keep. If no size within the bound agrees, voxel_size is kept and
    // VoxelQuadStats::topology_matched says so. 1: the check alone (no refinement); below 1: no check. Needs
    // a source with a distance; skipped when the finer solid would exceed 2^26 voxels.
    double max_topology_refinement = 8.0;
    // Refuse grids with more voxels along an axis than this (InputError), rather than exhaust memory.
    int max_voxels_per_axis = 1024;
};

struct VoxelQuadStats {
    int grid[3] = {0, 0, 0};
    double voxel_size = 0.0;            // the one used
    double requested_voxel_size = 0.0;  // VoxelQuadOptions::voxel_size (smaller than used after refinements)
    size_t inside_voxels = 0;
    size_t faces = 0;
    size_t dropped_parts = 0, dropped_voxels = 0;  // specks below min_part_voxels
    size_t filled_bubbles = 0, bubble_voxels = 0;  // enclosed outside parts below min_part_voxels, filled
    size_t thin_voxels = 0;     // outside voxels taken inside to join the pieces of thin parts
    size_t thin_handles = 0, handle_voxels = 0;  // loops of thin parts kept (keep_thin_handles), and their voxels
    size_t thin_tunnels = 0, tunnel_voxels = 0;  // narrow holes kept open, and the voxels taken out for them
    size_t tip_voxels = 0;  // outside voxels grown inside to restore thin tips, fins and walls (grow_thin_tips)
    size_t filled_voxels = 0;   // outside voxels taken inside to join parts meeting along an edge only
    size_t split_vertices = 0;  // grid points that got more than one vertex
    size_t diagonal_collapses = 0, edge_rotations = 0;  // connectivity fixes kept
    bool connectivity_fix_undone = false;  // the fixes left faces crossing: the staircase connectivity kept
    size_t unsnapped_vertices = 0;  // put back off the surface because faces crossed there
    size_t feature_vertices = 0;    // on a sharp edge or corner after the last round
    size_t corner_fix_vertices = 0;  // moved by the worst-corner fix (VoxelQuadOptions::worst_corner_deg)
    bool inside_from_distance = false;  // else from the range images' hit parity
    // The topology check (VoxelQuadOptions::max_topology_refinement): whether it ran, the refinements
    // tried, whether the solid used agrees with its finer sampling, and the two Euler characteristics and
    // part counts (of the solid used and the agreed value when they agree, else of the first try).
    bool topology_checked = false, topology_matched = false;
    size_t topology_refinements = 0;  // smaller sizes probed (the one used may be any of them, or the first)
    long solid_euler_characteristic = 0, fine_solid_euler_characteristic = 0;
    size_t solid_parts = 0, fine_solid_parts = 0;
    double seconds = 0.0;
};

// `surface` may be null; then `images` must hold orthographic views (the inside test needs their hits).
// Throws InputError for a non-positive voxel size, a grid over max_voxels_per_axis, or when neither a
// distance nor orthographic views are available.
PolyMesh voxel_quad_mesh(const RangeImageSet& images, const SceneSource* surface, const VoxelQuadOptions& options,
                         VoxelQuadStats* stats = nullptr);

}  // namespace rangequad
