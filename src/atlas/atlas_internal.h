#pragma once
// Internal pieces of the atlas builder shared by its steps (triangulation, overlaps, closure, energy
// weights). Not part of the public API.
#include <array>
#include <cstdint>
#include <vector>

#include <Eigen/Core>

#include "rangequad/atlas/atlas.h"

namespace rangequad {
namespace atlas_detail {

using Vec2 = Eigen::Vector2d;

// A small convex polygon with fixed capacity: a triangle clipped by a triangle has at most 6 vertices, two
// such hexagons intersect in at most 12. No heap allocation in the inner loops.
struct Polygon {
    static constexpr int capacity = 16;
    int n = 0;
    std::array<Vec2, capacity> p;
};

// Projection of world points into one image's pixel plane, with the camera's matrices unpacked once (the
// overlap search projects millions of corners). Equivalent to Camera::project, without the depth.
class ImageProjector {
public:
    ImageProjector() = default;
    explicit ImageProjector(const Camera& camera);
    // Pixel position of x; false behind a pinhole camera.
    bool to_pixel(const Vec3& x, Vec2& out) const {
        const Vec3 q = rt_ * (x - origin_);
        if (orthographic_) {
            out = Vec2(q.x() * inv_spacing_ + cx_, q.y() * inv_spacing_ + cy_);
            return true;
        }
        if (q.z() <= 1e-12) return false;
        out = Vec2(fx_ * q.x() / q.z() + cx_, fy_ * q.y() / q.z() + cy_);
        return true;
    }
    bool to_pixel(const Vec3f& x, Vec2& out) const { return to_pixel(Vec3(x.cast<double>()), out); }
    // The point where the ray of pixel position p meets the plane through `point` with normal `normal`:
    // the lift of a 2D point of the image onto a triangle's 3D plane (the inverse of the chart c^i, Sec. 4).
    Vec3 lift(const Vec2& p, const Vec3& point, const Vec3& normal) const;
    // Unit direction from x towards the camera (the negated viewing direction for an orthographic camera).
    Vec3 direction_to_camera(const Vec3& x) const {
        if (orthographic_) return -forward_;
        return (origin_ - x).normalized();
    }
    // Scene units per pixel at x (the pixel footprint): the spacing of an orthographic camera, depth / f of a
    // pinhole one (the larger of the two focal lengths' footprints).
    double footprint(const Vec3& x) const {
        if (orthographic_) return spacing_;
        return (rt_ * (x - origin_)).z() / f_min_;
    }
    bool orthographic() const { return orthographic_; }

private:
    bool orthographic_ = true;
    Mat3 rt_ = Mat3::Identity();  // camera_from_world rotation
    Mat3 r_ = Mat3::Identity();   // world_from_camera rotation
    Vec3 origin_ = Vec3::Zero();
    Vec3 forward_ = Vec3::UnitZ();
    double spacing_ = 1.0, inv_spacing_ = 1.0;
    double fx_ = 1.0, fy_ = 1.0, f_min_ = 1.0, cx_ = 0.0, cy_ = 0.0;
};

// The three pixel positions of a triangle's corners on its own grid, in corner order.
std::array<Vec2, 3> triangle_pixels(const TriangleRef& ref);

// Twice the signed area of (a, b, c) in the pixel plane.
inline double cross2(const Vec2& a, const Vec2& b, const Vec2& c) {
    return (b.x() - a.x()) * (c.y() - a.y()) - (b.y() - a.y()) * (c.x() - a.x());
}

// Signed area of a polygon (shoelace), positive for counter-clockwise order.
double polygon_area(const Polygon& poly);
// Area centroid of a polygon of non-zero area.
Vec2 polygon_centroid(const Polygon& poly);
// Makes a triangle's polygon counter-clockwise; returns false if it is degenerate (|area| <= min_area).
bool ccw_triangle(const std::array<Vec2, 3>& t, double min_area, Polygon& out);
// Sutherland-Hodgman: `subject` clipped by the convex counter-clockwise `clip`. Robust to degenerate
// input: a vertex is inside when its side value is >= 0, and an intersection is only computed between a
// strictly outside and an inside vertex, so the denominator never vanishes. The result may be empty or of
// zero area (shared edges, touching corners); callers compare its area against a threshold.
void clip_convex(const Polygon& subject, const Polygon& clip, Polygon& out);

// Barycentric coordinates of p in the 2D triangle t, clamped to [0, 1] and renormalised. The clamp only
// acts on points carried between images (tau^ij of Sec. 5 is approximated by projections, so the image of
// an overlap's barycenter can land a hair outside the other triangle).
std::array<float, 3> barycentric_clamped(const std::array<Vec2, 3>& t, const Vec2& p);

// Areas below this fraction of a triangle's pixel area (1/2) count as zero: round-off slivers along
// shared edges and touching corners are not overlaps.
constexpr double kMinOverlapAreaPx = 0.5e-6;

// Per-build data the steps share beyond the public Atlas arrays.
struct BuildContext {
    std::vector<ImageProjector> projector;  // per atlas image
    std::vector<Vec3> centroid;             // per triangle: mean of its corners (in double, from the float corners)
};

// The figures of T_i's overlap with T_j, measured in T_i's image (Sec. 5, Appendix B). `other_in_self`
// holds T_j's corners projected into T_i's image. Returns false when the overlap area is not positive.
bool measure_overlap(const Atlas& atlas, const BuildContext& ctx, uint32_t self, uint32_t other,
                     const std::array<Vec2, 3>& other_in_self, Overlap& out);
// As above, projecting T_j's corners itself. Returns false also when a corner cannot be projected.
bool measure_overlap(const Atlas& atlas, const BuildContext& ctx, uint32_t self, uint32_t other, Overlap& out);

// The steps, in pipeline order. Each fills its part of `atlas` (and its stats).
void triangulate_images(const RangeImageSet& set, const AtlasOptions& options, Atlas& atlas, BuildContext& ctx);
// Returns the closure's candidates (see close_overlaps), sorted, smaller id first.
std::vector<std::array<uint32_t, 2>> find_overlaps(const AtlasOptions& options, const BuildContext& ctx, Atlas& atlas);
// Adds the candidates that have a common partner inside which their overlap polygons intersect, pass by pass.
void close_overlaps(const AtlasOptions& options, const BuildContext& ctx, std::vector<std::array<uint32_t, 2>> candidates,
                    Atlas& atlas);
void compute_energy_weights(const AtlasOptions& options, const BuildContext& ctx, Atlas& atlas);

// Entries (owner triangle, overlap) merged into the CSR arrays of `atlas`, each list sorted by `other`.
struct OwnedOverlap {
    uint32_t self;
    Overlap overlap;
};
void merge_overlaps(std::vector<std::vector<OwnedOverlap>>& batches, Atlas& atlas);
// The same for a few entries added to existing lists (the closure's): in place, moving the lists back to
// their new offsets instead of rebuilding the arrays (which took a second copy of all overlaps).
void insert_overlaps(std::vector<std::vector<OwnedOverlap>>& batches, Atlas& atlas);

}  // namespace atlas_detail
}  // namespace rangequad
