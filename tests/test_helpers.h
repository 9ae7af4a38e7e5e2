#pragma once
// Helpers shared by the tests.
#include <algorithm>
#include <cmath>
#include <cstdint>

#include "rangequad/core/geometry.h"
#include "rangequad/core/range_image.h"

namespace rangequad::test {

inline Mat4 translation(const Vec3& t) {
    Mat4 m = Mat4::Identity();
    m.topRightCorner<3, 1>() = t;
    return m;
}

// Per-pixel comparison of two renderings through identical cameras (AcquisitionOptions::frame).
struct RenderAgreement {
    size_t covered = 0;         // pixels with a hit in either
    size_t count_mismatch = 0;  // ... whose hit counts differ
    size_t compared = 0;        // hits compared where the counts agree
    size_t within = 0;          // ... whose depths differ by at most the tolerance
    double worst = 0.0;         // the largest depth difference compared
    size_t beyond() const { return compared - within; }
};

inline RenderAgreement compare_renderings(const RangeImageSet& a, const RangeImageSet& b, double tolerance) {
    RenderAgreement out;
    for (size_t v = 0; v < std::min(a.views.size(), b.views.size()); ++v) {
        const RangeView &va = a.views[v], &vb = b.views[v];
        for (size_t p = 0; p < std::min(va.pixel_count(), vb.pixel_count()); ++p) {
            const uint32_t na = va.sample_offset[p + 1] - va.sample_offset[p];
            const uint32_t nb = vb.sample_offset[p + 1] - vb.sample_offset[p];
            if (na == 0 && nb == 0) continue;
            ++out.covered;
            if (na != nb) {
                ++out.count_mismatch;
                continue;
            }
            for (uint32_t k = 0; k < na; ++k) {
                const double d = std::abs(double(va.depth[va.sample_offset[p] + k]) - double(vb.depth[vb.sample_offset[p] + k]));
                out.worst = std::max(out.worst, d);
                out.within += d <= tolerance;
                ++out.compared;
            }
        }
    }
    return out;
}

}  // namespace rangequad::test
