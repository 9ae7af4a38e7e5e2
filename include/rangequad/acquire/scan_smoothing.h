#pragma once
// Noisy scans made usable for the cross-field: range images without normals (scans, depth images made
// elsewhere) whose depth noise is large against their pixel spacing get their depths smoothed by local
// plane fits and normals from those fits. A scan sampled far more finely than its noise otherwise shows the
// later stages a surface whose every pixel turns by tens of degrees: the crease test sees creases, the
// cross-field's angle defects add up to thousands of singularities, and the parametrization folds.
#include <vector>

#include "rangequad/core/range_image.h"

namespace rangequad {

struct ScanSmoothingOptions {
    // The plane radius of a view is the smallest of 1, 2, 3, 4, 6, 8 pixels at which the normals of adjacent
    // pixels differ by less than this in the median (over a fixed subsample of 2000). Smooth surfaces
    // sampled without noise turn far less per pixel, so exact range images keep radius 1 and are left alone.
    double max_median_turn_deg = 3.0;
    // Neighbours farther apart in 3D than this many pixel footprints times their pixel distance are on
    // different sheets and are not fitted together (as SurfaceFeatureOptions::max_edge_stretch).
    double max_edge_stretch = 2.0;
};

struct ScanSmoothingReport {
    std::vector<int> radius;  // per view: the plane radius in pixels (0: the view has normals, left alone)
    size_t smoothed_views = 0;   // views with radius > 1, smoothed
    size_t moved_samples = 0;
};

// For every view without normals whose radius is above 1: each sample moves along its pixel's ray onto the
// least-squares plane of the depth-continuous samples of its layer within the radius (fitted to the
// original depths, so the result does not depend on the order), and gets that plane's normal, oriented
// toward the camera (away from it on odd layers). A pixel whose layers would change order keeps its depths.
// Views with normals, and views at radius 1, are returned as they are. Deterministic.
RangeImageSet smooth_scan_views(RangeImageSet set, const ScanSmoothingOptions& options = {},
                                ScanSmoothingReport* report = nullptr);

}  // namespace rangequad
