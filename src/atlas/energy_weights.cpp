// Step 4 of the atlas: the energy weights of Eq. (9). Each point of the surface may lie in several
// triangles; to count it once, triangle T's energy density d_T is weighted by sum_m A(Q_m) / N_m, where the
// Q_m partition T by the set of triangles (T included) covering them and N_m is the size of that set.
//
// The paper rasterises the projected partners with graphics hardware to get the areas A(Q_m). We use the
// same estimate by sampling: at the centroids s of the k x k congruent sub-triangles of T (a midpoint rule,
// exact when every Q_m is a union of sub-triangles), N(s) = 1 + the number of T's overlap partners whose
// projection into T's image contains s, and
//     weight(T) = A_3D(T) * mean_s 1 / N(s)  ~  sum_m A(Q_m) / N_m.
// Summed over all triangles this is the area of the surface covered, each point counted once, as long as
// the triangles covering a point are mutual partners (what the closure of Sec. 5 is for).
#include <algorithm>
#include <cmath>

#include <tbb/parallel_for.h>

#include "atlas_internal.h"

namespace rangequad {
namespace atlas_detail {

void compute_energy_weights(const AtlasOptions& options, const BuildContext& ctx, Atlas& atlas) {
    const int k = int(std::ceil(std::sqrt(double(options.energy_weight_samples)) - 1e-9));
    // The sample pattern in barycentric coordinates (l1, l2) of corners 1 and 2: centroids of the upright
    // sub-triangles (i, j), i + j < k, and of the inverted ones, i + j < k - 1; k^2 in all, equal areas.
    std::vector<std::array<double, 2>> pattern;
    for (int i = 0; i < k; ++i)
        for (int j = 0; i + j < k; ++j) {
            pattern.push_back({(i + 1.0 / 3) / k, (j + 1.0 / 3) / k});
            if (i + j < k - 1) pattern.push_back({(i + 2.0 / 3) / k, (j + 2.0 / 3) / k});
        }

    const size_t nt = atlas.triangle_count();
    atlas.energy_weight.assign(nt, 0.0f);
    tbb::parallel_for(tbb::blocked_range<size_t>(0, nt, 2048), [&](const tbb::blocked_range<size_t>& range) {
        std::vector<Vec2> samples(pattern.size());
        std::vector<int> covering(pattern.size());
        for (size_t t = range.begin(); t != range.end(); ++t) {
            const auto px = triangle_pixels(atlas.triangle_ref(uint32_t(t)));
            for (size_t s = 0; s < pattern.size(); ++s)
                samples[s] = px[0] + pattern[s][0] * (px[1] - px[0]) + pattern[s][1] * (px[2] - px[0]);
            std::fill(covering.begin(), covering.end(), 1);
            const ImageProjector& proj = ctx.projector[atlas.triangle_image[t]];
            for (uint32_t e = atlas.overlap_offset[t]; e < atlas.overlap_offset[t + 1]; ++e) {
                const uint32_t o = atlas.overlaps[e].other;
                std::array<Vec2, 3> q;  // projected into T's image, counter-clockwise
                bool ok = true;
                for (int c = 0; c < 3 && ok; ++c) ok = proj.to_pixel(atlas.triangle_corners[o][size_t(c)], q[size_t(c)]);
                if (!ok) continue;
                if (cross2(q[0], q[1], q[2]) < 0) std::swap(q[1], q[2]);
                // Only the samples in the partner's box (grown by far more than the rounding of the side
                // tests) can pass them: the same counts, a third of the side tests.
                const double u0 = std::min({q[0].x(), q[1].x(), q[2].x()}) - 1e-6;
                const double u1 = std::max({q[0].x(), q[1].x(), q[2].x()}) + 1e-6;
                const double v0 = std::min({q[0].y(), q[1].y(), q[2].y()}) - 1e-6;
                const double v1 = std::max({q[0].y(), q[1].y(), q[2].y()}) + 1e-6;
                for (size_t k = 0; k < samples.size(); ++k) {
                    const Vec2& s = samples[k];
                    if (s.x() < u0 || s.x() > u1 || s.y() < v0 || s.y() > v1) continue;
                    covering[k] += cross2(q[0], q[1], s) >= 0 && cross2(q[1], q[2], s) >= 0 && cross2(q[2], q[0], s) >= 0;
                }
            }
            double sum = 0.0;
            for (int n : covering) sum += 1.0 / n;
            atlas.energy_weight[t] = float(atlas.triangle_area[t] * sum / double(samples.size()));
        }
    });
}

}  // namespace atlas_detail
}  // namespace rangequad
