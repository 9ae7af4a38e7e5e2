#pragma once
// Range images far finer than the quads: every k-th pixel kept. A scan made elsewhere has the resolution
// of its scanner (the shared bunny scan: about 28 pixels per quad edge at 300 quads), and the atlas, the
// field and the solve all grow with its samples; the quads need only a few pixels per edge (rendered
// scenes get 4 by the automatic resolution).
#include <vector>

#include "rangequad/core/range_image.h"

namespace rangequad {

struct DecimationOptions {
    // Views with more pixels per quad edge than this (at their median sample footprint) are decimated...
    double above_pixels_per_quad = 8.0;
    // ... by the factor k = floor(pixels per quad / this), so that about this many remain. Must be >= 3 (the
    // parametrization refuses quads under 3 pixel spacings) and <= above_pixels_per_quad.
    double target_pixels_per_quad = 4.0;
};

struct DecimationReport {
    std::vector<int> factor;  // per view: k (1: kept as it was)
    size_t samples_before = 0, samples_after = 0;
};

// The largest area one view sees (the sum over its samples of their footprints squared): a lower bound of
// the surface area, so a quad size derived from it and a count errs small (decimates less).
double largest_view_area(const RangeImageSet& set);

// The factor decimate_range_images applies to each view (1: kept as it is), without copying anything.
// Throws as decimate_range_images does.
std::vector<int> decimation_factors(const RangeImageSet& set, double quad_size, const DecimationOptions& options = {});

// Keeps pixel (k u' + k / 2, k v' + k / 2) of each decimated view as pixel (u', v') with all its samples
// (depths, normals, uv) and the camera rescaled to match exactly (pinhole: fx, fy / k; orthographic: pixel
// spacing x k; the principal point moved), so every kept sample lies where it was. quad_size > 0 in scene
// units. Throws InputError for a quad size that is not positive or options out of range.
RangeImageSet decimate_range_images(RangeImageSet set, double quad_size, const DecimationOptions& options = {},
                                    DecimationReport* report = nullptr);

}  // namespace rangequad
