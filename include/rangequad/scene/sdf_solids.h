#pragma once
// Solids beyond the analytic primitives of sdf.h: convex hulls and Minkowski sums of convex primitives (by
// support functions), polyhedral mesh solids, and a bounding-volume hierarchy over the children of a union.
#include <functional>
#include <memory>
#include <string>
#include <vector>

#include "rangequad/core/triangle_mesh.h"
#include "rangequad/scene/sdf.h"

namespace rangequad {

// A convex solid K described by its support function h(n) = max_{x in K} n . x (n need not be unit), a box
// around it, and the unit face normals known to be exact facet normals of K (for polytope parts).
struct ConvexSupport {
    std::function<double(const Vec3&)> support;
    Box3 box;
    std::vector<Vec3> face_normals;
    std::vector<Vec3> reference_points;  // centres / corners whose triples suggest flat hull faces
};

ConvexSupport convex_sphere(double radius);
ConvexSupport convex_box(const Vec3& size);                         // centred
ConvexSupport convex_frustum(double r_bottom, double r_top, double height);  // axis z, centred
ConvexSupport convex_points(std::vector<Vec3> points);              // hull of points (faces not known)
// Hull of points with all facet normals found by brute force over point triples (use for few points).
ConvexSupport convex_polytope(std::vector<Vec3> points);
ConvexSupport convex_transform(const ConvexSupport& child, const Mat4& parent_from_child);
ConvexSupport convex_hull_of(std::vector<ConvexSupport> parts);     // support = max of the parts'
ConvexSupport convex_minkowski_sum(std::vector<ConvexSupport> parts);  // support = sum of the parts'

struct ConvexSolidOptions {
    // Directions (Fibonacci lattice) whose supporting planes cut out the solid, besides the face normals,
    // the axes, and the normals of planes through triples of reference points. 0: face normals and axes only
    // (exact for a polytope whose facet normals are all known).
    int lattice_directions = 2000;
};

// The polytope {x : n_i . x <= h(n_i)} over the directions: it contains K and touches it in every direction.
// f = max_i (n_i . x - h(n_i)): 1-Lipschitz, the exact signed distance of the polytope inside and on faces.
// Beyond the box grown by 5% the box distance is returned instead (cheaper; a lower bound on the distance, so a
// safe march step, though not continuous with the inner value).
SdfNodePtr make_convex_solid(const ConvexSupport& solid, const ConvexSolidOptions& options = {});

// The hull of equal spheres (radius r >= 0 about `centres`): the points within r of the convex hull K of the
// centres, with the exact signed distance dist(p, K) - r (inside K: the deepest facet plane's value - r)
// within its box grown by 5%, the box distance (a lower bound) beyond, as make_convex_solid.
// Flat and collinear sets of centres (rounded slabs, capsules) included. K is found by brute force over
// triples of centres: meant for the few corner spheres of a rounded box (throws InputError above 64 centres,
// for none, or for a negative or non-finite radius).
SdfNodePtr make_rounded_hull(std::vector<Vec3> centres, double radius);

// OpenSCAD's polyhedron(): make_mesh_solid (below) of its triangles, after the checks that name its faces and
// points. Throws InputError for no triangles, bad indices or points that are not finite.
SdfNodePtr make_polyhedron(const TriangleMesh& mesh);

// A triangle mesh of any size as a solid (OpenSCAD's import() of STL, OFF, OBJ): the distance to the nearest
// triangle, negative where the generalized winding number has magnitude > 1/2, both through the hierarchy of
// winding_number.h (O(log n) per evaluation). The mesh is cleaned first (clean_for_winding: duplicates
// cancelled, patches made consistent, inside-out turned), so holes and soups bound what they were meant to;
// exact for a closed mesh, and 1-Lipschitz but for the membranes across holes. Throws InputError naming
// `name` for a mesh without triangles (after the cleaning), bad indices or coordinates that are not finite.
SdfNodePtr make_mesh_solid(const TriangleMesh& mesh, const std::string& name);

// min over the children like make_union, but through a bounding-volume hierarchy over their boxes (median
// splits along the longest axis), so an evaluation visits only children whose boxes are closer than the best
// value so far. The value equals make_union's wherever that is an exact minimum.
SdfNodePtr make_bvh_union(std::vector<SdfNodePtr> children);

}  // namespace rangequad
