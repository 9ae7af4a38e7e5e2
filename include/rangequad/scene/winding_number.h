#pragma once
// Generalized winding number of a triangle set (Jacobson, Kavan, Sorkine-Hornung 2013, "Robust inside-outside
// segmentation using generalized winding numbers"): w(p) = sum over triangles of their signed solid angle
// seen from p, divided by 4 pi (Eq. (4)). For a closed, consistently (outward) oriented mesh w is 1 inside
// and 0 outside; at holes, fins, duplicates and overlaps it degrades gracefully, so {w > 1/2} is the solid a
// broken mesh was meant to bound.
//
// Fast evaluation (Barill, Dickson, Schmidt, Levin, Jacobson 2018, "Fast winding numbers for soups and
// clouds", Sec. 3): a bounding volume hierarchy over the triangles; a node whose triangles all lie within a
// ball of radius r about their area-weighted centroid c is replaced by its dipole (Eq. (7): the area-weighted
// normal sum N, w ~ (c - p).N / (4 pi |c - p|^3)) when |p - c| > beta * r (Barill's order 0). Near nodes are
// summed exactly per triangle with the Van Oosterom-Strackee formula.
//
// Accuracy (measured in tests/test_winding_number.cpp, 2000 random points in and around a 5120-triangle
// icosphere and a bumpy open bowl): max |w_fast - w_direct| < 0.05 for beta = 2 (the default), < 0.01 for
// beta = 4; typical errors are far smaller. The neglected terms of a node decay as (r / |p - c|)^2 relative to
// its dipole, so the error is largest at points about beta * r from strongly curved mid-sized nodes. The
// solid source only compares w with 1/2 (and block corners with a 0.3 margin), which this tolerates.
//
// Determinism: every point's sum is taken in a fixed traversal order, so results do not depend on the number
// of threads. Thread safety: a built WindingNumber is immutable; every const member may be called
// concurrently.
#include <array>
#include <cstdint>
#include <memory>
#include <vector>

#include "rangequad/core/geometry.h"
#include "rangequad/core/triangle_mesh.h"

namespace rangequad {

// Signed solid angle of triangle (a, b, c) seen from p, in steradians, in (-2 pi, 2 pi) (Van Oosterom and
// Strackee 1983): positive when p sees the triangle's back (p on the side opposite the right-hand normal).
// 0 when p lies in the triangle's plane (to 1e-12 relative) or on a corner.
double triangle_solid_angle(const Vec3& a, const Vec3& b, const Vec3& c, const Vec3& p);

// The exact O(n) sum (reference for tests and benchmarks).
double winding_number_direct(const TriangleMesh& mesh, const Vec3& p);

struct WindingNumberOptions {
    // Far-field criterion: a node's expansion is used when |p - c| > beta * r (Barill et al. Sec. 3.3). Must
    // be > 1. Larger is more accurate and slower; 2 is Barill's default (see the header comment for errors).
    double beta = 2.0;
    // Triangles per BVH leaf (at most). Must be >= 1.
    int leaf_size = 8;
};

class WindingNumber {
public:
    // Builds the hierarchy (serial, O(n log n)). Throws InputError if the mesh has an index out of range or a
    // coordinate that is not finite, or the options are out of range; an empty mesh is allowed (w = 0).
    explicit WindingNumber(const TriangleMesh& mesh, const WindingNumberOptions& options = {});
    ~WindingNumber();
    WindingNumber(WindingNumber&&) noexcept;
    WindingNumber& operator=(WindingNumber&&) noexcept;

    // w(p).
    double operator()(const Vec3& p) const;
    // w at every point, TBB-parallel when `threaded`; out is resized. Same values as operator().
    void evaluate(const std::vector<Vec3>& points, std::vector<double>& out, bool threaded = true) const;
    // Distance from p to the nearest triangle (exact, by the same hierarchy); +infinity for an empty mesh.
    double unsigned_distance(const Vec3& p) const;
    // The nearest point on the triangles (p itself for an empty mesh); `normal`, when given, receives the unit
    // right-hand normal of its triangle (zero for a degenerate triangle or an empty mesh).
    Vec3 closest_point(const Vec3& p, Vec3* normal = nullptr) const;
    // The index (into the mesh given) of the triangle holding the nearest point, which goes to `point`;
    // UINT32_MAX for an empty mesh.
    uint32_t nearest_triangle(const Vec3& p, Vec3* point) const;

    size_t triangle_count() const;
    size_t node_count() const;

private:
    struct Impl;
    std::unique_ptr<Impl> impl_;
};

}  // namespace rangequad
