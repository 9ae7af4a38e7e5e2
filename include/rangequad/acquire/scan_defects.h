#pragma once
// Scanner defects simulated on rendered range images, so that analytic scenes can stand for real scans (the
// paper's Fig. 13): depth noise, and coverage from one side only.
#include <cstdint>
#include <optional>

#include "rangequad/core/geometry.h"
#include "rangequad/core/range_image.h"

namespace rangequad {

struct ScanDefectOptions {
    // Standard deviation of Gaussian noise added to every depth, in pixel spacings (0: none). Normals are
    // left as they were (a scanner estimates them from its own noisy depths; ours stay exact).
    double depth_noise = 0.0;
    // The noise is a function of (seed, view, pixel, hit), so it does not depend on the thread count.
    uint64_t seed = 1;
    // Incomplete coverage: when set, only the views whose camera stands within `views_within_deg` of this
    // direction (seen from the scene: the angle between the direction and the camera's backward axis) are
    // kept, renumbered in their order.
    std::optional<Vec3> views_from;
    double views_within_deg = 180.0;
};

// Returns `set` with the defects applied. Depths stay sorted along each ray (a pixel whose noisy hits would
// swap keeps them in order of the noisy values). Throws InputError for a negative or non-finite noise, a zero
// direction, an angle outside [0, 180], noise on a view that is not orthographic, or when no view is left.
RangeImageSet simulate_scan_defects(RangeImageSet set, const ScanDefectOptions& options);

}  // namespace rangequad
