#pragma once
// The cross-field on the range-image atlas, and what the parametrization needs from it (paper Sec. 6.1 and
// 7): a smooth feature-aligned 4-direction field per triangle, solved over the overlap graph G_ov (same-image
// edge adjacencies plus cross-image overlaps); a maximal spanning tree of G_ov whose restriction to each
// connected part of each image is also a maximal spanning tree; the field relabelled so that rotations are
// zero across tree edges; the rotation r_ij (a multiple of pi/2) on every other edge; triangles removed to
// break 3-cycles that violate the rotation cycle condition; and the singularities.
#include <cstdint>
#include <functional>
#include <string>
#include <vector>

#include "rangequad/atlas/atlas.h"
#include "rangequad/core/range_image.h"
#include "rangequad/field/cross_field.h"
#include "rangequad/field/surface_features.h"

namespace rangequad {

struct AtlasFieldOptions {
    SurfaceFeatureOptions features;
    CrossFieldOptions solver;
    // Creases become hard alignment constraints (a box then gets a field parallel to its edges).
    bool crease_constraints = true;
    // Soft alignment to principal curvature directions, scaled by the local anisotropy; 0 turns it off.
    double curvature_alignment = 1.0;
    // Weight of a cross-image overlap edge in the smoothness energy, per unit of overlap area ratio
    // (same-image edges weigh 1).
    double overlap_edge_weight = 1.0;
    // Remove the triangles of other images that overlap the fan of a singularity's carrier (see
    // ImageSingularity::carrier), so that near each cone the parametrization follows one image's field.
    bool clear_around_carriers = true;
    // Optional: a field given by the user (see read_field_file); when set, nothing is solved.
    std::vector<Vec3f> given_directions;
    // Called from the calling thread as each step starts: "features", "graph", "solve", "topology".
    std::function<void(const std::string&)> progress;
};

// One edge of the overlap graph G_ov, a < b.
struct FieldEdge {
    uint32_t a = 0, b = 0;
    bool same_image = false;
    bool tree = false;      // in the maximal spanning tree
    uint8_t rotation = 0;   // r_ab in quarter turns: u_b is nearest to the transport of u_a turned by r_ab
};

// A vertex of a range image around which the field turns: index in quarter turns (+1 = +1/4).
struct ImageSingularity {
    uint32_t image = 0;
    int u = 0, r = 0;       // pixel
    int index_quarters = 0;
    Vec3 position = Vec3::Zero();
    // This image carries its surface singularity: of the images that see it and whose own singularities
    // there sum to the surface singularity's index, the one whose copy lies nearest the images' consensus. The removal of
    // cycle-violating triangles keeps the fans of carriers whole (it removes the other images' triangles
    // that overlap them), so each surface singularity is a closed singular fan in exactly one image.
    bool carrier = false;
};

// A singularity of the surface: the image singularities at the same place, merged.
struct SurfaceSingularity {
    Vec3 position = Vec3::Zero();
    int index_quarters = 0;
    int images = 0;         // how many images see it
};

struct AtlasField {
    std::vector<Vec3f> direction;         // per triangle: unit u^T, relabelled along the spanning tree
    std::vector<FieldEdge> edges;         // G_ov, sorted by (a, b)
    std::vector<uint8_t> removed;         // per triangle: 1 if removed to break a rotation cycle violation
                                          // (or cleared around a singularity's carrier)
    size_t removed_count = 0;             // all removed triangles ...
    size_t cleared_count = 0;             // ... of which cleared around carriers
    size_t violated_cycles = 0;           // 3-cycles violating the cycle condition after the clearing
    size_t components = 0;                // connected components of G_ov after removal
    std::vector<ImageSingularity> image_singularities;
    std::vector<SurfaceSingularity> singularities;
    int singularity_index_sum_quarters = 0;  // Poincare-Hopf: 4 * (2 - 2 g) on a closed surface of genus g
    int hard_constraints = 0;
    double seconds_features = 0.0, seconds_solve = 0.0, seconds_topology = 0.0;
    // Finer split of the above, for the benchmark: solve = graph + solver; topology = tree (spanning trees
    // and relabelling, both passes) + cycles + singularities.
    double seconds_graph = 0.0, seconds_solver = 0.0, seconds_tree = 0.0, seconds_cycles = 0.0,
           seconds_singularities = 0.0;
};

// Throws InputError for malformed given_directions (wrong count, zero vectors).
AtlasField compute_atlas_field(const Atlas& atlas, const RangeImageSet& set, const AtlasFieldOptions& options = {});

// Reads a per-triangle field: a text file with one line "dx dy dz" per atlas triangle, in triangle order
// ('#' starts a comment). Directions are projected into each triangle's plane. Throws InputError/IoError.
std::vector<Vec3f> read_field_file(const std::string& path, size_t triangle_count);

}  // namespace rangequad
