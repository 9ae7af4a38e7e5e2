#pragma once
// The resolution `rangequad mesh` and the regression runner render at when nothing sets it: 4 pixel
// spacings per quad edge, or 3.3 when 4 would give the parametrization more samples than its budget and 3.3
// does not, so the parametrization is tried on more inputs rather than skipped for voxel quads.
#include <cstddef>

#include "rangequad/acquire/acquire.h"
#include "rangequad/scene/scene_source.h"

namespace rangequad {

// `rangequad mesh --method auto`'s default --max-param-samples: above this many range-image samples the
// parametrization is not tried (voxel quads instead). About 1000 quads fit (at 3.3 pixels per quad edge).
// 500,000 would let the default 3000 quads in (about 430k samples at 3.3 px, 26 views): measured on the
// shared 2-core machine on one thread (README, "The parametrization's budget"), valid on the analytic scenes
// tried (a sphere 100 s, 1.5 GB) but on none of 8 real models, which then reach voxel quads only after 2-3
// minutes and up to 3.4 GB; the voxel quads are about as good on the default scene, in seconds.
constexpr size_t kDefaultMaxParamSamples = 150000;

// Pixel spacings per quad edge: the usual choice, and the closer one taken to stay within the budget. 3.3,
// not the parametrization's floor of 3 (ParamOptions::min_pixels_per_quad): its quad size comes from the
// atlas's area, which was up to 3.5 % below the probe's on the test models, and it refuses quads under 3.
constexpr double kPixelsPerQuad = 4.0;
constexpr double kTightPixelsPerQuad = 3.3;

struct MeshResolution {
    QuadResolution quads;                  // resolution, quad size and area estimate
    double pixels_per_quad = kPixelsPerQuad;
    double expected_samples = 0.0;         // at quads.resolution (expected_sample_count)
};

// resolution_for_quads at kPixelsPerQuad; when max_param_samples > 0 and the samples expected there exceed
// it while those at kTightPixelsPerQuad do not, the latter. Otherwise (no budget, or neither fits: the
// parametrization will be skipped) the former. Throws what resolution_for_quads throws.
MeshResolution resolution_for_mesh(const SceneSource& source, const AcquisitionOptions& options, double quad_size,
                                   double quads, size_t max_param_samples);

}  // namespace rangequad
