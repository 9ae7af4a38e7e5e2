#include "rangequad/acquire/scan_defects.h"

#include <algorithm>
#include <cmath>
#include <numeric>
#include <sstream>

#include <tbb/parallel_for.h>

#include "rangequad/core/error.h"

namespace rangequad {
namespace {

constexpr double kPi = 3.14159265358979323846;

std::string format(double v) {
    std::ostringstream s;
    s << v;
    return s.str();
}

// SplitMix64: a counter-based generator, so each sample's noise is a pure function of its key.
uint64_t mix(uint64_t x) {
    x += 0x9e3779b97f4a7c15ull;
    x = (x ^ (x >> 30)) * 0xbf58476d1ce4e5b9ull;
    x = (x ^ (x >> 27)) * 0x94d049bb133111ebull;
    return x ^ (x >> 31);
}

// A standard normal value for `key` (Box-Muller on two uniforms in (0, 1]).
double gaussian(uint64_t key) {
    const uint64_t a = mix(key), b = mix(a ^ 0x5851f42d4c957f2dull);
    const double u1 = (double(a >> 11) + 1.0) * 0x1.0p-53, u2 = double(b >> 11) * 0x1.0p-53;
    return std::sqrt(-2.0 * std::log(u1)) * std::cos(2.0 * kPi * u2);
}

void add_depth_noise(RangeView& view, uint64_t seed, double sigma_px) {
    if (view.camera.projection != Projection::Orthographic)
        throw InputError("simulate_scan_defects: depth noise needs orthographic views; view " +
                         std::to_string(view.view_index) + " is not");
    const double sigma = sigma_px * view.camera.pixel_spacing;
    const uint64_t view_key = mix(seed ^ mix(uint64_t(view.view_index) + 1));
    const size_t pixels = view.pixel_count();
    if (view.sample_offset.size() != pixels + 1) return;  // an empty view
    tbb::parallel_for(size_t(0), pixels, [&](size_t p) {
        const uint32_t begin = view.sample_offset[p], end = view.sample_offset[p + 1];
        for (uint32_t s = begin; s < end; ++s)
            view.depth[s] = float(double(view.depth[s]) + sigma * gaussian(view_key ^ mix(uint64_t(s))));
        // Keep the hits of a ray in depth order (with their normals).
        bool sorted = true;
        for (uint32_t s = begin + 1; s < end; ++s) sorted &= view.depth[s - 1] <= view.depth[s];
        if (sorted) return;
        std::vector<uint32_t> order(end - begin);
        std::iota(order.begin(), order.end(), begin);
        std::stable_sort(order.begin(), order.end(), [&](uint32_t a, uint32_t b) { return view.depth[a] < view.depth[b]; });
        std::vector<float> d;
        std::vector<Vec3f> n;
        for (uint32_t s : order) {
            d.push_back(view.depth[s]);
            if (view.has_normals()) n.push_back(view.normal[s]);
        }
        for (uint32_t i = 0; i < end - begin; ++i) {
            view.depth[begin + i] = d[i];
            if (view.has_normals()) view.normal[begin + i] = n[i];
        }
    });
}

}  // namespace

RangeImageSet simulate_scan_defects(RangeImageSet set, const ScanDefectOptions& o) {
    if (!(o.depth_noise >= 0.0) || !std::isfinite(o.depth_noise))
        throw InputError("simulate_scan_defects: depth_noise must be zero or positive, got " + format(o.depth_noise));
    if (!(o.views_within_deg >= 0.0 && o.views_within_deg <= 180.0))
        throw InputError("simulate_scan_defects: views_within_deg must be in [0, 180], got " + format(o.views_within_deg));
    if (o.views_from) {
        if (!(o.views_from->norm() > 0.0)) throw InputError("simulate_scan_defects: views_from must be a non-zero vector");
        const Vec3 from = o.views_from->normalized();
        const double cos_limit = std::cos(o.views_within_deg * kPi / 180.0);
        std::vector<RangeView> kept;
        for (auto& v : set.views) {
            // The camera looks along forward(), so it stands on the side of -forward().
            if (-v.camera.forward().normalized().dot(from) >= cos_limit - 1e-12) kept.push_back(std::move(v));
        }
        if (kept.empty())
            throw InputError("simulate_scan_defects: no view stands within " + format(o.views_within_deg) +
                             " degrees of the views_from direction");
        for (size_t i = 0; i < kept.size(); ++i) kept[i].view_index = int(i);
        set.views = std::move(kept);
    }
    if (o.depth_noise > 0.0)
        for (auto& v : set.views) add_depth_noise(v, o.seed, o.depth_noise);
    return set;
}

}  // namespace rangequad
