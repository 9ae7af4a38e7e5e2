#pragma once
// Planar signed distances (circles, polygons with holes, their booleans and affine maps) and the solids made
// from them by linear and rotational extrusion (OpenSCAD's linear_extrude and rotate_extrude).
//
// Like SdfNode, every Sdf2Node is 1-Lipschitz, negative inside, and immutable (safe from many threads).
#include <memory>
#include <vector>

#include "rangequad/scene/sdf.h"

namespace rangequad {

using Vec2 = Eigen::Vector2d;
using Box2 = Eigen::AlignedBox2d;

class Sdf2Node {
public:
    virtual ~Sdf2Node() = default;
    virtual double evaluate(const Vec2& p) const = 0;
    virtual Box2 bounds() const = 0;
    // An upper bound on |c| over every point c of every leaf boundary below this node (subtracted ones too).
    // The scaled extrusion bound uses it (make_linear_extrude).
    virtual double reach() const = 0;
};
using Sdf2Ptr = std::shared_ptr<const Sdf2Node>;

Sdf2Ptr make_circle_2d(double radius);
// Polygon from closed rings (each at least 3 points); inside by the even-odd rule, so inner rings are holes.
// Exact signed distance. Throws InputError for a ring with fewer than 3 points or non-finite coordinates.
Sdf2Ptr make_polygon_2d(std::vector<std::vector<Vec2>> rings);
Sdf2Ptr make_union_2d(std::vector<Sdf2Ptr> children);
Sdf2Ptr make_intersection_2d(std::vector<Sdf2Ptr> children);
Sdf2Ptr make_difference_2d(std::vector<Sdf2Ptr> children);  // first minus the others
// The child placed by the planar affine map parent_from_child (3x3, last row 0 0 1; divides by the smallest
// singular value, like make_transform). Throws InputError for a singular map.
Sdf2Ptr make_transform_2d(Sdf2Ptr child, const Eigen::Matrix3d& parent_from_child);
// Rounded offset by r (negative: inset): f - r, exact where f is an exact distance.
Sdf2Ptr make_offset_2d(Sdf2Ptr child, double r);

// OpenSCAD's projection() of a solid onto the plane z = 0. cut: the slice at z = 0, g(x, y) = f(x, y, 0), 1-
// Lipschitz with the right sign. Otherwise the shadow: min over z of f(x, y, z) (outside the shadow of an exact
// distance, the exact 2D distance; inside, a lower bound), found by branch and bound over z (f is
// 1-Lipschitz, so an interval of length L holds no value below f(middle) - L/2) at the nodes of a grid of 384
// cells along the longer side of the solid's box, computed once (TBB), and read by bilinear interpolation
// divided by sqrt(2) (1-Lipschitz again): the shadow's edge is as sharp as the grid, 1/384 of the box.
// Throws InputError for an unbounded solid.
Sdf2Ptr make_projection_2d(SdfNodePtr solid, bool cut);

struct LinearExtrudeOptions {
    double height = 1.0;
    bool center = false;   // z in [-h/2, h/2] instead of [0, h]
    double twist = 0.0;    // degrees; the top is rotated clockwise (seen from +z) by this much (OpenSCAD's rule)
    Vec2 scale{1.0, 1.0};  // the top's scale, linear in z from 1 at the bottom
};

// The prism {(x, y, z) : (x, y) in shape at height z}, where the shape at fraction t of the height is the 2D
// shape scaled by 1 + (scale - 1) t and rotated by -twist t. Without twist and scale the value is the exact
// 2D/slab combination. Otherwise h(p) = s(t) d2(S(t)^-1 R(twist t) p_xy) (s = the smaller scale factor) has
// |grad_xy h| <= 1 and |dh/dz| <= Lz with
//   Lz = |s'| r0 + |theta'| rho                          (uniform scale; r0 = shape reach, rho = radius bound)
//   Lz = max|s'| (2 rho / s_lo + r0) + |theta'| rho      (non-uniform; s_lo = smallest scale factor)
// (s' = d scale / dz, theta' = d twist / dz in radians), so h / sqrt(1 + Lz^2) is 1-Lipschitz inside the
// bounding box grown by 10%, where rho is taken; elsewhere it is evaluated at the projection onto that box and
// never below the box distance, which keeps it 1-Lipschitz everywhere. Throws InputError for height <= 0 or a negative scale.
SdfNodePtr make_linear_extrude(Sdf2Ptr shape, const LinearExtrudeOptions& options);

// The solid of revolution of a 2D shape in the half-plane x >= 0 (x = radius, y = z) about the z axis,
// swept counterclockwise from +x by angle_degrees (|angle| <= 360; negative sweeps clockwise).
// sweep_fragments > 0 reproduces a polygonal sweep (OpenSCAD facets): the shape is revolved through that many
// straight steps of angle / fragments starting at +x; the value is cos(step / 2) d2(rho_polygon, z), where
// rho_polygon is the polygonal radius in the step (gradient 1 / cos(step / 2)), so it stays 1-Lipschitz.
// Throws InputError when the shape lies on both sides of the axis.
SdfNodePtr make_rotate_extrude(Sdf2Ptr shape, double angle_degrees, int sweep_fragments = 0);

}  // namespace rangequad
