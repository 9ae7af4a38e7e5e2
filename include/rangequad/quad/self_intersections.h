#pragma once
// Faces of a polygon mesh that intersect each other other than in the vertices and edges they share (quads
// taken as their two triangles along the shorter diagonal, larger polygons as fans; see
// core/poly_mesh_triangulation.h), as CGAL's Polygon Mesh Processing counts them. Faces without a common vertex
// intersect when they have any point in common (touching counts); faces sharing a vertex when they meet
// anywhere else too (a fold-over around it); faces sharing an edge when they are folded onto each other
// (coplanar, on the same side). The same triangle listed twice is a duplicated face, not counted here.
//
// Predicates: orientation signs are computed in double precision with Shewchuk's forward error bound; a
// determinant within the bound counts as zero (coplanar, collinear), so a reported sign is always right and
// near-degenerate configurations resolve towards "touching". Candidates come from a bounding volume hierarchy
// over the triangles' boxes: O(n log n) for meshes whose faces are of similar size.
//
// Determinism: the result is sorted and does not depend on the number of threads.
#include <array>
#include <cstdint>
#include <utility>
#include <vector>

#include "rangequad/core/geometry.h"
#include "rangequad/core/poly_mesh.h"

namespace rangequad {

// Whether closed triangles (a0, a1, a2) and (b0, b1, b2) have a point in common.
bool triangles_intersect(const std::array<Vec3, 3>& a, const std::array<Vec3, 3>& b);

// Pairs (f, g), f < g, sorted. Triangles of zero area are left out (check_mesh reports their faces as
// degenerate). Precondition: validate_poly_mesh passes.
std::vector<std::pair<uint32_t, uint32_t>> find_self_intersections(const PolyMesh& mesh, bool threaded = true);

// The same by testing every pair (O(n^2)): the reference for tests.
std::vector<std::pair<uint32_t, uint32_t>> find_self_intersections_brute_force(const PolyMesh& mesh);

}  // namespace rangequad
