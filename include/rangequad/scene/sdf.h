#pragma once
// Signed distance trees: analytic primitives, CSG operations and transforms.
//
// Every node evaluates a 1-Lipschitz function f (|f(p) - f(q)| <= |p - q|), negative inside the solid, whose
// zero set is the surface. For primitives f is the exact signed distance; operations and transforms keep the
// Lipschitz bound (so |f| is a safe step for ray marching and a lower bound on the distance outside) but f is
// exact only where noted: a rigid or uniformly scaled primitive stays exact, CSG combinations and non-uniform
// scales give bounds. Nodes are immutable after construction and safe to evaluate from many threads.
#include <memory>
#include <string>
#include <vector>

#include "rangequad/core/geometry.h"

namespace rangequad {

class SdfNode {
public:
    virtual ~SdfNode() = default;
    // f(p); if gradient is not null, also the gradient of f at p (unit length where f is an exact distance).
    virtual double evaluate(const Vec3& p, Vec3* gradient = nullptr) const = 0;
    // A box containing the solid {f <= 0}; unbounded solids (half-spaces) return an infinite box.
    virtual Box3 bounds() const = 0;
    // Whether f is the exact signed distance everywhere.
    virtual bool exact() const = 0;
    // Number of primitives below this node (for reports and benchmarks).
    virtual int primitive_count() const = 0;
};

using SdfNodePtr = std::shared_ptr<const SdfNode>;

// Primitives, in their own frame (use make_transform to place them). Sizes are full extents, not half.
SdfNodePtr make_sphere(double radius);
SdfNodePtr make_box(const Vec3& size);
SdfNodePtr make_rounded_box(const Vec3& size, double corner_radius);  // outer size; corners rounded
SdfNodePtr make_torus(double major_radius, double minor_radius);     // ring in the xy plane, axis z
SdfNodePtr make_cylinder(double radius, double height);              // axis z, centred on the origin
SdfNodePtr make_capsule(const Vec3& a, const Vec3& b, double radius);
// Capped cone (a frustum; a cone when one radius is 0), axis z, from z = -height/2 (bottom_radius) to
// z = +height/2 (top_radius).
SdfNodePtr make_cone(double bottom_radius, double top_radius, double height);
// The half-space {x : normal . x <= offset}; normal need not be unit (it is normalised).
SdfNodePtr make_half_space(const Vec3& normal, double offset);

// Operations. Union and intersection take two or more children; difference is the first child minus all the
// others; smooth union blends its children within `radius` (polynomial smooth minimum).
SdfNodePtr make_union(std::vector<SdfNodePtr> children);
SdfNodePtr make_intersection(std::vector<SdfNodePtr> children);
SdfNodePtr make_difference(std::vector<SdfNodePtr> children);
SdfNodePtr make_smooth_union(std::vector<SdfNodePtr> children, double radius);

// The child placed by the affine map parent_from_child (invertible 4x4, last row 0 0 0 1).
SdfNodePtr make_transform(SdfNodePtr child, const Mat4& parent_from_child);

}  // namespace rangequad
