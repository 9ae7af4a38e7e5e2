#pragma once
// Fewer irregular vertices in a closed, manifold, pure-quad mesh by local changes of its connectivity
// (the operations of quad-mesh simplification, Tarini et al. 2010 / Bozzo et al. 2010), applied greedily
// while they lower sum over the touched vertices of (valence - 4)^2:
// - diagonal collapse: quad (a, b, c, d) goes, a and c become one vertex (valence v_a + v_c - 2), b and d
//   lose one edge each. It removes the pairs of valence-3 corners (and 3-5 pairs) the staircase of voxel
//   faces leaves on curved surfaces.
// - edge rotation: the edge two quads share turns to the next diagonal of their hexagon; its ends lose an
//   edge, the two corners it now joins gain one (two valence-5 ends next to two valence-3 corners: four
//   regular vertices).
// An operation is done only where the result stays a closed 2-manifold with every valence at least 3 (no new
// edge that already exists, no two vertices merged that share a neighbour beyond the quad's other corners or
// another face), and where the quads it makes are convex and facing the old ones at the current positions,
// so the relaxation that follows starts unfolded. Genus and orientation are kept (each operation keeps the
// Euler characteristic). When no single operation gains, short chains of operations are tried whose gains
// add up to more than zero (a look-ahead: the first ones move a valence 3-5 pair, the last cancels it with
// another, as in Peng et al. 2011's moves of singularity pairs); every operation of a chain passes the checks
// above at the mesh it is applied to, and a chain that does not pay is undone. Serial and deterministic
// (fixed order: gain, then index; chains in face order).
#include <cstddef>
#include <cstdint>
#include <vector>

#include "rangequad/core/poly_mesh.h"

namespace rangequad {

struct QuadValenceOptions {
    bool diagonal_collapses = true;
    bool edge_rotations = true;
    // Sweeps over all candidates (each applies every improving operation still possible, best first; one
    // that finds none looks for chains, below).
    int max_passes = 20;
    // When no single operation gains, chains of up to this many operations, each on the faces the one before
    // touched, whose gains add up to more than zero: the first ones move a valence 3-5 pair (gain 0) until
    // it meets another it cancels with. Every operation of a chain passes the checks below. 1 = greedy only;
    // the cost grows about tenfold per step (depth 4 adds about 5 % to the voxel step; elephant at 3000 quads:
    // 770 irregular vertices greedy, 650 at depth 2, 602 at 3, 568 at 4, 564 at 5). At least 1.
    int lookahead_depth = 4;
    // The lowest total gain a chain may pass through before its end (gains are even; -2 found no more).
    int lookahead_min_gain = 0;
    // A quad made by an operation must have every corner turning the same way as the quad's normal, and that
    // normal within this angle of the normal of the faces it replaces (degrees).
    double max_normal_turn_deg = 45.0;
    // ... and no corner's plane more than this angle from that normal, unless a quad it replaces was folded
    // more (then no more than that): quads folded over a crease of the surface cut it.
    double max_fold_deg = 45.0;
    // Vertices whose faces' normals (at the input positions) part by more than this are left alone: on a
    // crease of the surface, collapses and rotations pull quads across it. 180 = no limit.
    double max_crease_deg = 60.0;
};

struct QuadValenceStats {
    size_t diagonal_collapses = 0, edge_rotations = 0;
    size_t chains = 0;  // chains of operations applied together (their operations also counted above)
    size_t irregular_before = 0, irregular_after = 0;  // vertices of valence != 4
    int passes = 0;
};

// Returns the improved mesh; merged vertices sit at the mean of the vertices merged. `vertex_of` (if not
// null) receives, for every vertex of `mesh`, its vertex in the result. Throws InputError when `mesh` is not
// pure quad or not closed and 2-manifold (an edge without exactly two opposite uses).
PolyMesh improve_quad_valences(const PolyMesh& mesh, const QuadValenceOptions& options = {},
                               std::vector<uint32_t>* vertex_of = nullptr, QuadValenceStats* stats = nullptr);

}  // namespace rangequad
