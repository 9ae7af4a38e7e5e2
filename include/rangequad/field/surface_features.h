#pragma once
// Surface features estimated on range images, using each image's grid neighbourhoods (paper Sec. 7:
// "salient features can be identified by estimating principal curvature directions on the point cloud"):
// principal curvature directions where the curvature is clearly anisotropic, and sharp creases (CSG edges,
// box corners), which the cross-field must follow as hard constraints.
#include <vector>

#include "rangequad/core/geometry.h"
#include "rangequad/core/range_image.h"

namespace rangequad {

struct SurfaceFeatureOptions {
    // Neighbourhood radius in pixels (same view, same layer, depth-continuous neighbours only).
    int radius = 2;
    // Two neighbours whose normals differ by more than this straddle a crease.
    double crease_angle_deg = 35.0;
    // Neighbours farther apart in 3D than this many pixel footprints times their pixel distance are on
    // different sheets (depth discontinuity), not neighbours.
    double max_edge_stretch = 3.0;
};

// Per view, per sample (parallel to RangeView::depth).
struct SurfaceFeatures {
    // Unit tangent direction of the largest absolute principal curvature; zero where unknown.
    std::vector<std::vector<Vec3f>> principal_direction;
    // In [0, 1]: how clearly the curvature is anisotropic, (|k1| - |k2|) / (|k1| + |k2|), damped where the
    // curvature is too small to tell from noise (flat regions give 0).
    std::vector<std::vector<float>> anisotropy;
    // Unit direction of the crease the sample lies on (or next to); zero where there is none.
    std::vector<std::vector<Vec3f>> crease_direction;
};

// Needs normals in the set (rendered views have them; scans without normals get them estimated from the
// grid first). Deterministic; TBB-parallel over views and rows.
SurfaceFeatures estimate_surface_features(const RangeImageSet& set, const SurfaceFeatureOptions& options = {});

}  // namespace rangequad
