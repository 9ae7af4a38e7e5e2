#pragma once
// Evaluates a parsed SDF tree the way the acquisition first touches it (bounds, then values and gradients at
// a few points inside and around them), so the fuzzers reach the constructors' results, not only the parsers.
#include <cmath>

#include "rangequad/scene/sdf.h"

namespace rangequad::fuzz {

inline void probe_sdf(const SdfNode& root) {
    const Box3 box = root.bounds();
    Vec3 lo(-1.0, -1.0, -1.0), hi(1.0, 1.0, 1.0);
    if (!box.isEmpty() && box.min().allFinite() && box.max().allFinite()) lo = box.min(), hi = box.max();
    Vec3 gradient;
    for (int i = 0; i <= 4; ++i) {
        const double t = i / 4.0;
        const Vec3 p = lo + t * (hi - lo) + Vec3(0.1, -0.2, 0.3) * (i - 2);
        root.evaluate(p, &gradient);
        root.evaluate(p);
    }
    (void)root.exact();
    (void)root.primitive_count();
}

}  // namespace rangequad::fuzz
