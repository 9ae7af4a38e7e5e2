#pragma once
// View selection before the parametrization: for each part of the surface, only the few range images that
// see it most head-on are parametrized.
//
// Why. The atlas keeps a triangle when it faces its camera within max_view_angle (60 degrees by default),
// so with 26 views every surface point lies in about 6.5 images and every triangle overlaps about 19
// triangles of other images. The parametrization's unknowns grow with the first number and its penalty
// couplings with the product of both. Every normal is within 27.5 degrees of one of the 26 cube
// directions, so a tighter angle still sees everything head-on (35 degrees: 2.35 images per point).
//
// What is kept, per image, on its own grid (the grid is the connectivity: no spatial search):
//  (a) seeds: triangles facing their camera within angle_deg; and, for a singularity of the surface whose
//      copies (the field's image singularities) none lies deep inside the seeds' regions, the triangles
//      within singular_clearance pixels of its most head-on copy (the quad extraction needs each singular
//      vertex's whole fan in one image, and a cone next to a region's border flips triangles);
//  (b) a margin of `margin` vertex rings around the seeds;
//  (c) every triangle that the triangles of (a)+(b) in other images do not cover (occluded in the better
//      views, cavities, next to triangles the field removed), with `margin` rings around it.
// Covered means: at every one of the k x k sample points the atlas uses for the energy weights (Eq. 9), the
// projection into the triangle's image of some kept overlap partner contains the point. Hence:
//  - the kept triangles cover every sample of every eligible triangle (the union of the images is kept);
//  - within `margin` rings of the border of an image's kept region, every triangle is covered by kept
//    triangles of other images (a triangle that is not is in (c), and so are the rings around it), so
//    neighbouring kept regions overlap in bands at least `margin` rings wide: what the penalty term and the
//    quad extraction stitch images with. Borders of the image's own data (silhouettes, depth jumps) are as
//    in the atlas.
// The Eq. (9) weights are recomputed over the kept triangles (a point kept in N images weighs 1/N in each),
// so the gradient energy still counts every surface point once.
//
// Deterministic: the result does not depend on the number of threads.
#include <cstddef>
#include <cstdint>
#include <vector>

#include "rangequad/atlas/atlas.h"
#include "rangequad/field/atlas_field.h"

namespace rangequad {

struct ViewSelectionOptions {
    // Seeds face their camera within this angle (degrees). 0 or at least 90 turns the selection off (every
    // eligible triangle kept); at or above the atlas's max_view_angle_deg every triangle is a seed, which
    // is off as well.
    double angle_deg = 35.0;
    // Vertex rings (about pixels) added around the seeds and around uncovered triangles.
    int margin = 2;
    // A copy of a singularity is deep inside its image's region when every triangle within this many pixels
    // of it is kept there.
    int singular_clearance = 3;
    // Sample points per triangle for the coverage test and the weights: k x k with k = ceil(sqrt(samples)),
    // the atlas's pattern.
    int samples = 16;
};

struct ViewSelectionStats {
    size_t eligible = 0;          // triangles that could be kept
    size_t seeds_facing = 0;      // (a): facing within the angle
    size_t seeds_singular = 0;    // (a): around a singular vertex made deep, not facing
    size_t margin = 0;            // (b)
    size_t uncovered = 0;         // (c): not covered, not in (a) + (b)
    size_t uncovered_margin = 0;  // (c): the rings around them not kept before
    size_t kept = 0;
    double seconds = 0.0;
};

struct ViewSelection {
    bool all_kept = true;                 // off, or nothing to drop: kept = eligible, weights = the atlas's
    std::vector<uint8_t> kept;            // per atlas triangle
    std::vector<float> energy_weight;     // per atlas triangle: Eq. (9) over the kept triangles, 0 elsewhere
    // Per field image singularity: 1 for the copy chosen for its surface singularity and for any other copy
    // whose fan is kept whole (but for triangles the field removed); the parametrization pins these to
    // integer points. A copy kept only in part lies on its image's border, where nothing turns around it.
    std::vector<uint8_t> singularity_pinned;
    ViewSelectionStats stats;
};

// `eligible`: per atlas triangle, 1 if it may be kept (empty: every triangle the field did not remove).
// Throws InputError for invalid options or an `eligible` or field of the wrong size.
ViewSelection select_views(const Atlas& atlas, const AtlasField& field, const std::vector<uint8_t>& eligible,
                           const ViewSelectionOptions& options = {});

}  // namespace rangequad
