#pragma once
// Surface features estimated on range images, using each image's grid neighbourhoods (paper Sec. 7:
// "salient features can be identified by estimating principal curvature directions on the point cloud"):
// principal curvature directions where the curvature is clearly anisotropic, and sharp creases (CSG edges,
// box corners), which the cross-field must follow as hard constraints.
#include <cstdint>
#include <vector>

#include "rangequad/core/geometry.h"
#include "rangequad/core/range_image.h"

namespace rangequad {

struct SurfaceFeatureOptions {
    // Neighbourhood radius in pixels (same view, same layer, depth-continuous neighbours only).
    int radius = 2;
    // Two neighbours whose normals differ by more than this straddle a crease.
    double crease_angle_deg = 50.0;
    // Neighbours farther apart in 3D than this many pixel footprints times their pixel distance are on
    // different sheets (depth discontinuity), not neighbours.
    double max_edge_stretch = 2.0;
    // Noise level of the curvature, as the smallest turn of the normal across the neighbourhood radius that
    // counts as real: |k1| - |k2| below kappa_noise = curvature_noise_deg (in radians) / (radius x footprint)
    // gives anisotropy 0, a ramp up to 2 kappa_noise restores it fully; |k1| below kappa_noise gives no
    // principal direction.
    double curvature_noise_deg = 0.5;
};

// Per view, per sample (parallel to RangeView::depth).
struct SurfaceFeatures {
    // Unit tangent direction of the largest absolute principal curvature; zero where unknown.
    std::vector<std::vector<Vec3f>> principal_direction;
    // In [0, 1]: how clearly the curvature is anisotropic, (|k1| - |k2|) / (|k1| + |k2|), damped where the
    // curvature is too small to tell from noise (flat regions give 0).
    std::vector<std::vector<float>> anisotropy;
    // Unit direction of the crease the sample lies on (or next to); zero where there is none. Samples whose
    // neighbourhood has normals in three or more groups (corners) get zero: the cross-field has a
    // singularity there and must stay free.
    std::vector<std::vector<Vec3f>> crease_direction;
};

// Needs normals in the set (rendered views have them; scans without normals get them estimated from the
// grid first: cross product of central differences, facing the camera on even layers and away from it on odd
// ones, which is "out of the solid" where hits alternate entering and leaving). Deterministic; TBB-parallel
// over views and rows. Throws InputError for invalid options (naming the option).
// `only` (optional, per view per sample, as RangeView::depth): estimate at the samples marked non-zero only;
// the others get zeros. A sample's features depend on its neighbours' positions and normals alone, so the
// marked samples get exactly what the full estimate gives them.
SurfaceFeatures estimate_surface_features(const RangeImageSet& set, const SurfaceFeatureOptions& options = {},
                                          const std::vector<std::vector<uint8_t>>* only = nullptr);

}  // namespace rangequad
