#pragma once
// The range-image atlas (paper Sec. 4, 5 and 7): every range image (view v, hit layer k) triangulated on its
// own pixel grid, and the overlap relation between triangles of different images, with everything the
// parametrization needs (overlap areas, barycenters, the FEM weights of Appendix B, the energy weights of
// Eq. (9)).
//
// Triangles. Image (v, k) has a vertex at every pixel (u, r) whose ray has at least k + 1 hits; its position
// is the k-th hit. Cell (u, r) -- the square between pixels (u, r) and (u + 1, r + 1) -- is split along the
// diagonal from (u + 1, r) to (u, r + 1) into
//   half 0: corners (u, r), (u, r + 1), (u + 1, r)
//   half 1: corners (u + 1, r), (u, r + 1), (u + 1, r + 1)
// in that order, which winds each 3D triangle so that its normal faces the camera. A triangle is kept only
// if its three corners exist, its 3D edges are consistent with the pixel spacing (no depth discontinuity,
// no silhouette), and it faces the camera within max_view_angle_deg (grazing and back-facing triangles are
// badly sampled; back faces are seen head-on by another view). Connectivity is never stored: it is the grid.
//
// Triangle ids. Kept triangles of all images are numbered 0 .. triangle_count() - 1, image by image, cell
// by cell in row-major order, half 0 before half 1. Overlaps are stored per triangle in CSR form.
#include <array>
#include <functional>
#include <cstdint>
#include <string>
#include <vector>

#include "rangequad/core/camera.h"
#include "rangequad/core/geometry.h"
#include "rangequad/core/range_image.h"

namespace rangequad {

struct AtlasOptions {
    // Triangulation. A kept triangle faces the camera within this angle (its normal against the direction
    // to the camera). 90 keeps every front-facing triangle; the default keeps each surface point in a
    // handful of images (26 views leave every normal within 28 degrees of some view).
    double max_view_angle_deg = 60.0;
    // A kept triangle's 3D edges are at most this many times the pixel footprint times the edge's length in
    // pixels (1 for the axis edges, sqrt 2 for the diagonal). The footprint is the pixel spacing of an
    // orthographic view, depth / f of a pinhole one. At least 1 (a head-on flat triangle's edges are 1).
    double max_edge_stretch = 2.0;

    // Overlaps (Sec. 5). Two triangles of different images overlap when the projection of one into the
    // other's image overlaps it with positive area, their planes are closer than epsilon_d, and their
    // normals differ by less than epsilon_n. An area counts as positive above 1e-6 of a grid triangle's
    // pixel area, so round-off slivers along shared edges and touching corners are not overlaps.
    // The plane distance of a pair is the larger of the distances of each triangle's centroid to the other's
    // plane; the pair passes when it is below epsilon_d times the larger of the two triangles' footprints (so
    // the test is symmetric). Overlap areas must be positive in both images, for the same reason.
    double epsilon_d = 1.0;         // in pixel footprints of the triangle's own image
    double epsilon_n_deg = 30.0;    // degrees
    // Closure of the overlap relation: if T and T' both overlap T0 and their overlap areas inside T0
    // intersect, T and T' are made to overlap. Repeated until nothing changes or this many passes.
    int closure_passes = 3;
    // Sample points per triangle for the energy weights of Eq. (9) (the areas of the sub-domains Q_m are
    // estimated by counting, at each sample, the triangles of other images covering it).
    // The samples are the centroids of the k x k congruent sub-triangles of T, k = ceil(sqrt(samples)).
    int energy_weight_samples = 16;
    // Called from the calling thread as each step starts: "triangulation", "overlaps", "closure", "weights".
    std::function<void(const std::string&)> progress;
};

// One range image of the atlas: its camera, and the triangles kept on its grid.
struct AtlasImage {
    int view = 0;   // index into RangeImageSet::views
    int layer = 0;  // hit layer k
    Camera camera;
    // The cells that hold kept triangles lie in [cell_u0, cell_u0 + cells_w) x [cell_v0, cell_v0 + cells_h).
    int cell_u0 = 0, cell_v0 = 0, cells_w = 0, cells_h = 0;
    uint32_t first_triangle = 0;   // global id of this image's first triangle
    uint32_t triangle_count = 0;
    // Local triangle id (global - first_triangle) of cell (u, r), half h, or -1: index
    // ((r - cell_v0) * cells_w + (u - cell_u0)) * 2 + h.
    std::vector<int32_t> triangle_of_cell;
    // Vertex positions (world frame) over the pixel rectangle [cell_u0, cell_u0 + cells_w] x
    // [cell_v0, cell_v0 + cells_h] (one more pixel than cells each way), row-major; NaN where the pixel has
    // no hit of this layer.
    std::vector<Vec3f> vertex_position;

    // Local triangle id of cell (u, r) half h, or -1 (also outside the rectangle).
    int32_t local_triangle(int u, int r, int h) const;
    // Index of pixel (u, r) in vertex_position (the pixel must lie in the rectangle).
    size_t vertex_index(int u, int r) const { return size_t(r - cell_v0) * size_t(cells_w + 1) + size_t(u - cell_u0); }
};

// A triangle's place: image, cell, half.
struct TriangleRef {
    uint32_t image = 0;
    int u = 0, r = 0;  // cell
    int half = 0;
};

// Triangle T_j of another image overlapping T_i (stored in T_i's list; the relation is symmetric, so T_i is
// in T_j's list too, with its own figures measured in T_j's image).
struct Overlap {
    uint32_t other = 0;           // global id of T_j
    float area_ratio = 0.0f;      // A_ij / A_i: overlap of T_i and the projection of T_j, over T_i's area,
                                  // both measured in T_i's image plane
    std::array<float, 3> barycenter_self{};   // phi_m(c_ij): the overlap's barycenter in T_i's barycentric coordinates
    std::array<float, 3> barycenter_other{};  // phi_n(tau_ij(c_ij)): the same surface point in T_j's coordinates
    bool from_closure = false;    // added by the closure, not by the thresholds
    // The FEM weight w_mn^ij of Appendix B: area_ratio * phi_n(tau_ij(c_ij)) * phi_m(c_ij).
    float weight(int m, int n) const { return area_ratio * barycenter_self[size_t(m)] * barycenter_other[size_t(n)]; }
};

struct AtlasStats {
    size_t candidate_pairs = 0;     // triangle pairs tested
    size_t overlap_pairs = 0;       // unordered pairs that overlap (thresholds + closure)
    size_t closure_pairs = 0;       // of those, added by the closure
    size_t dropped_grazing = 0;     // triangles with all corners present, dropped by the view angle test
    size_t dropped_stretched = 0;   // ... dropped by the edge test (depth discontinuities, silhouettes)
    // ... dropped because the samples' own normals face away from the camera: exit layers, where the ray
    // leaves the solid. Their geometric normal (wound by the grid) still faces the camera, so only the
    // sample normals can tell; with 26 views these samples repeat the entry layer of the opposite view.
    // Views without normals keep them.
    size_t dropped_back_facing = 0;
    // Closure candidates (overlap polygons intersecting inside a common partner) not added because the
    // overlap of the two, measured by projecting one into the other's image, has zero area. The first pass
    // only considers pairs that overlap with positive area both ways, so these come from later passes.
    size_t closure_rejected_zero_area = 0;
    int closure_passes_run = 0;     // closure passes that were run (the last one added nothing, or the limit)
    double seconds_triangulation = 0.0, seconds_overlaps = 0.0, seconds_closure = 0.0, seconds_weights = 0.0;
};

struct Atlas {
    std::vector<AtlasImage> images;
    // Per global triangle.
    std::vector<uint32_t> triangle_image;
    std::vector<std::array<Vec3f, 3>> triangle_corners;  // world positions, in the corner order above
    std::vector<Vec3f> triangle_normal;                   // unit, facing the camera (outward)
    std::vector<float> triangle_area;                     // 3D area
    // Index of the triangle in its image's triangle_of_cell: ((r - cell_v0) * cells_w + (u - cell_u0)) * 2 + h.
    std::vector<uint32_t> triangle_cell;
    // Scene units per pixel at the triangle's centroid in its own image (the unit of epsilon_d and of the
    // edge test): the spacing of an orthographic view, depth / min(fx, fy) of a pinhole one.
    std::vector<float> triangle_footprint;
    // Overlaps of triangle t: overlaps[overlap_offset[t] .. overlap_offset[t + 1]), sorted by `other`.
    std::vector<uint32_t> overlap_offset;
    std::vector<Overlap> overlaps;
    // Eq. (9): sum over the sub-domains Q_m of T of A(Q_m) / N_m, in 3D area units; equals triangle_area
    // where no other image covers the triangle.
    std::vector<float> energy_weight;
    AtlasStats stats;

    size_t triangle_count() const { return triangle_image.size(); }
    TriangleRef triangle_ref(uint32_t t) const;
    // Global id of image i's triangle at cell (u, r) half h, or -1.
    int64_t triangle_at(uint32_t image, int u, int r, int h) const;
    // The same-image triangles sharing an edge with t: up to 3 global ids, -1 where there is none. Entry e is
    // across t's edge e, the edge from corner e to corner (e + 1) % 3.
    std::array<int64_t, 3> edge_neighbors(uint32_t t) const;
    // The grid pixel (u, r) of corner c of triangle t.
    std::array<int, 2> corner_pixel(uint32_t t, int c) const;
    // The six triangles of image `image` around its vertex (u, r), counter-clockwise about the outward
    // normal (consecutive entries share an edge, the last and the first too); -1 where one is missing.
    std::array<int64_t, 6> vertex_fan(uint32_t image, int u, int r) const;
};

// Builds the atlas of every range image of `set`. Deterministic (independent of the thread count).
// Throws InputError for invalid options (naming the option).
Atlas build_atlas(const RangeImageSet& set, const AtlasOptions& options = {});

}  // namespace rangequad
