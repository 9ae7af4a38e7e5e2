#pragma once
// The seamless global parametrization of a range-image atlas (paper Sec. 4-6, Appendix B): per atlas
// triangle, parametric coordinates q = (u, v) at its three corners, in quad units (the integer grid lines of
// q are the output quads' edges), and per edge of the overlap graph the admissible transition between the
// two triangles' coordinates.
#include <functional>
#include <array>
#include <cstdint>
#include <string>
#include <vector>

#include <Eigen/Core>

#include "rangequad/atlas/atlas.h"
#include "rangequad/core/geometry.h"
#include "rangequad/core/range_image.h"
#include "rangequad/field/atlas_field.h"

namespace rangequad {

using Vec2 = Eigen::Vector2d;

// Rotation by r quarter turns counter-clockwise: (u, v) -> (-v, u) for r = 1.
inline Vec2 rotate_quarters(const Vec2& q, int r) {
    switch (r & 3) {
        case 0: return q;
        case 1: return Vec2(-q.y(), q.x());
        case 2: return Vec2(-q.x(), -q.y());
        default: return Vec2(q.y(), -q.x());
    }
}

// An edge of the overlap graph between two parametrized triangles, a < b, with its admissible transition:
// at every surface point the two triangles share, q_b = rotate_quarters(q_a, rotation) + translation.
// Same-image edges share two corners exactly (Eq. 8: equal to round-off); cross-image edges agree in the
// least-squares sense of the penalty term (Eq. 7).
struct ParamEdge {
    uint32_t a = 0, b = 0;
    bool same_image = false;
    uint8_t rotation = 0;
    std::array<int32_t, 2> translation{0, 0};
    // Transition applied to a point of a's chart / its inverse applied to a point of b's chart.
    Vec2 a_to_b(const Vec2& q) const { return rotate_quarters(q, rotation) + Vec2(translation[0], translation[1]); }
    Vec2 b_to_a(const Vec2& q) const { return rotate_quarters(q - Vec2(translation[0], translation[1]), 4 - rotation); }
};

// A singular vertex of a range image: a grid pixel whose fan of triangles turns the field by a non-zero
// multiple of a quarter turn. Its coordinates are integers in every triangle of its fan (after rounding).
struct ParamSingularity {
    uint32_t image = 0;
    int u = 0, r = 0;           // pixel
    int index_quarters = 0;
    Vec3 position = Vec3::Zero();
};

struct ParamOptions {
    // Target edge length of the output quads in scene units; 0 derives it from target_quads.
    double quad_size = 0.0;
    // Approximate number of quads wanted: quad_size = sqrt(surface area / target_quads). Used when quad_size
    // is 0 (0 here too means 3000).
    double target_quads = 3000.0;
    // Penalty weight omega of the cross-image consistency term, relative to the energy of a unit gradient
    // error over the same area (dimensionless; the result is insensitive to it over a decade).
    double omega = 300.0;
    // Smallest quad size accepted, in pixel footprints of the images.
    double min_pixels_per_quad = 3.0;
    bool round_integers = true;   // false: the relaxed (continuous) solution, for diagnosis
    // MIQ's local stiffening: while triangles are flipped, at most this many re-solves, each adding to
    // every triangle's gradient weight stiffening_rate times its relative gradient error (at most
    // stiffening_cap). 0 turns it off. Each pass costs a solve. Off by default: with 3 passes the flipped
    // count went up as often as down (sphere 3000 quads 70 -> 73, box minus sphere 1000 quads 68 -> 57,
    // elephant 1000 quads 407 -> 747, default scene 3000 quads 797 -> 897), the quads came out no more
    // often valid and with fewer good corners (box minus sphere 95.9 % against 97.5 %), and the passes
    // took three quarters of the parametrization's time wherever anything flipped.
    int stiffening_passes = 0;
    double stiffening_rate = 1.0;
    double stiffening_cap = 4.0;
    // View selection (view_selection.h) before the graph is built: each part of the surface is parametrized
    // only in the images that see it within this angle (degrees), plus margins and whatever those leave
    // uncovered. 0, or at least the atlas's max_view_angle_deg, parametrizes every atlas triangle.
    double view_selection_angle_deg = 35.0;
    int view_selection_margin = 2;   // vertex rings (about pixels) of overlap kept around each image's region
    // Called from the calling thread as each step starts: "setup", "translation reduction", "assembly",
    // "solve".
    std::function<void(const std::string&)> progress;
    // Called from the calling thread after each round of the mixed-integer rounding (integers rounded so
    // far, their total).
    std::function<void(size_t rounded, size_t total)> rounding_progress;
};

struct ParamStats {
    size_t triangles = 0;                 // active (parametrized) triangles
    size_t corner_unknowns = 0;           // 3 per triangle, before elimination
    size_t vertex_unknowns = 0;           // complex unknowns after merging corners within images
    size_t solver_variables = 0;          // real variables given to the mixed-integer solver
    size_t reduced_variables = 0;         // ... after eliminating the constraints
    size_t translation_variables_initial = 0, translation_variables_step1 = 0,
           translation_variables_step2 = 0, translation_variables_step3 = 0;
    size_t constraints = 0;               // constraint rows given to the solver
    size_t integer_variables = 0;         // given to the solver, and of those free after elimination
    size_t integer_variables_free = 0;
    int rounding_rounds = 0;
    double energy = 0.0;                  // of the last solve, with the stiffening's raised weights
    size_t flipped_triangles = 0;         // negative parametric area (orientation against the surface's)
    size_t flipped_before_stiffening = 0; // ... after the first solve
    int stiffening_passes = 0;            // re-solves run by the local stiffening
    double overlap_residual_median = 0.0, overlap_residual_p95 = 0.0, overlap_residual_max = 0.0;  // quad units
    double seam_residual_max = 0.0;       // distance of a transition translation from an integer
    double angle_distortion_median_deg = 0.0, angle_distortion_p95_deg = 0.0;
    double area_distortion_median = 0.0, area_distortion_p95 = 0.0;  // |log(param area / target area)|
    int singularity_index_sum_quarters = 0;
    size_t selection_uncovered = 0;       // triangles kept by the view selection because no better view covers them
    double seconds_selection = 0.0;       // included in seconds_setup
    double seconds_setup = 0.0, seconds_reduction = 0.0, seconds_assembly = 0.0, seconds_solve = 0.0;
};

struct Parametrization {
    double quad_size = 0.0;                       // scene units per parametric unit
    std::vector<uint8_t> active;                  // per atlas triangle: 1 if parametrized
    // Per atlas triangle: the Eq. (9) weight over the active triangles (the atlas's energy_weight when every
    // triangle is parametrized, recomputed over those the view selection keeps otherwise); 0 if inactive.
    // Summed, the area of the surface parametrized.
    std::vector<float> energy_weight;
    std::vector<std::array<Vec2, 3>> corner_uv;   // per atlas triangle, atlas corner order; NaN if inactive
    std::vector<ParamEdge> edges;                 // between active triangles, sorted by (a, b)
    std::vector<ParamSingularity> singularities;
    ParamStats stats;
};

// Throws InputError naming the option for an invalid quad size (too small for the images' resolution:
// the message says which resolution would do).
Parametrization compute_parametrization(const Atlas& atlas, const AtlasField& field, const ParamOptions& options = {});

// Per-sample parametric coordinates for the images' files (RangeView::uv): each sample of a parametrized
// image gets the coordinates of its vertex in one of its active triangles (on a cut, the first in the fan);
// other samples get NaN. For texturing and previews: the coordinates of one image are continuous except
// across its cuts, and images differ from each other by their transitions.
void assign_sample_uv(const Atlas& atlas, const Parametrization& param, RangeImageSet& set);

}  // namespace rangequad
