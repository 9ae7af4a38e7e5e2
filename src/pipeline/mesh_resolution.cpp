#include "rangequad/pipeline/mesh_resolution.h"

namespace rangequad {

MeshResolution resolution_for_mesh(const SceneSource& source, const AcquisitionOptions& options, double quad_size,
                                   double quads, size_t max_param_samples) {
    MeshResolution r;
    r.quads = resolution_for_quads(source, options, quad_size, quads, kPixelsPerQuad);
    const Box3 bounds = source.bounds();
    auto expected = [&](int resolution) {
        return expected_sample_count(bounds, options.margin, options.views, resolution, r.quads.area);
    };
    r.expected_samples = expected(r.quads.resolution);
    if (max_param_samples > 0 && r.expected_samples > double(max_param_samples)) {
        const int tight = resolution_for_quad_edge(bounds, options.margin, r.quads.quad_size, kTightPixelsPerQuad);
        if (expected(tight) <= double(max_param_samples)) {
            r.quads.resolution = tight;
            r.pixels_per_quad = kTightPixelsPerQuad;
            r.expected_samples = expected(tight);
        }
    }
    return r;
}

}  // namespace rangequad
