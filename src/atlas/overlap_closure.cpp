// Step 3 of the atlas: the closure of the overlap relation (Sec. 5). Thresholds alone can leave T and T'
// both overlapping T0, with intersecting overlap areas inside T0, yet not overlapping each other; the charts
// then do not form a Hausdorff space and quadrangulations may be non-manifold. Such pairs are made to
// overlap, whatever the thresholds say, as long as the overlap of the two measured in their own images has
// positive area (otherwise there are no figures for the constraints of Appendix B; those are counted).
#include <algorithm>

#include <tbb/parallel_for.h>

#include "atlas_internal.h"

namespace rangequad {
namespace atlas_detail {

namespace {

bool lists_contain(const Atlas& atlas, uint32_t t, uint32_t other) {
    const auto first = atlas.overlaps.begin() + atlas.overlap_offset[t];
    const auto last = atlas.overlaps.begin() + atlas.overlap_offset[t + 1];
    const auto it = std::lower_bound(first, last, other, [](const Overlap& o, uint32_t v) { return o.other < v; });
    return it != last && it->other == other;
}

// Candidate pairs (T, T'), T < T', found through one common partner T0.
struct PolygonBox {
    double u0, u1, v0, v1;
};

void closure_candidates_of(const Atlas& atlas, const BuildContext& ctx, uint32_t t0, std::vector<Polygon>& polys,
                           std::vector<PolygonBox>& boxes, std::vector<std::array<uint32_t, 2>>& out) {
    const uint32_t begin = atlas.overlap_offset[t0], end = atlas.overlap_offset[t0 + 1];
    if (end - begin < 2) return;
    // The overlap polygon of each partner inside T0, in T0's image.
    const ImageProjector& proj = ctx.projector[atlas.triangle_image[t0]];
    Polygon subject;
    ccw_triangle(triangle_pixels(atlas.triangle_ref(t0)), 0.0, subject);
    polys.resize(end - begin);
    boxes.resize(end - begin);
    for (uint32_t k = begin; k < end; ++k) {
        Polygon& poly = polys[k - begin];
        poly.n = 0;
        std::array<Vec2, 3> px;
        const uint32_t t = atlas.overlaps[k].other;
        bool ok = true;
        for (int c = 0; c < 3 && ok; ++c) ok = proj.to_pixel(atlas.triangle_corners[t][size_t(c)], px[size_t(c)]);
        Polygon clip;
        if (ok && ccw_triangle(px, kMinOverlapAreaPx, clip)) clip_convex(subject, clip, poly);
        PolygonBox& b = boxes[k - begin];
        b = {1e300, -1e300, 1e300, -1e300};
        for (int i = 0; i < poly.n; ++i) {
            b.u0 = std::min(b.u0, poly.p[size_t(i)].x());
            b.u1 = std::max(b.u1, poly.p[size_t(i)].x());
            b.v0 = std::min(b.v0, poly.p[size_t(i)].y());
            b.v1 = std::max(b.v1, poly.p[size_t(i)].y());
        }
    }
    Polygon common;
    for (uint32_t i = begin; i < end; ++i) {
        const uint32_t t = atlas.overlaps[i].other;
        const Polygon& pi = polys[i - begin];
        if (pi.n < 3) continue;
        for (uint32_t j = i + 1; j < end; ++j) {
            const uint32_t t2 = atlas.overlaps[j].other;
            if (atlas.triangle_image[t] == atlas.triangle_image[t2]) continue;
            const Polygon& pj = polys[j - begin];
            if (pj.n < 3) continue;
            const PolygonBox &bi = boxes[i - begin], &bj = boxes[j - begin];
            if (bi.u1 <= bj.u0 || bj.u1 <= bi.u0 || bi.v1 <= bj.v0 || bj.v1 <= bi.v0) continue;
            if (lists_contain(atlas, t, t2)) continue;
            clip_convex(pi, pj, common);
            if (common.n >= 3 && polygon_area(common) > kMinOverlapAreaPx) out.push_back({t, t2});  // t < t2: lists are sorted
        }
    }
}

}  // namespace

void close_overlaps(const AtlasOptions& options, const BuildContext& ctx, Atlas& atlas) {
    const uint32_t nt = uint32_t(atlas.triangle_count());
    // Pairs already rejected for zero area: found again by later passes, counted once.
    std::vector<std::array<uint32_t, 2>> rejected_pairs;
    // The T0 to visit: all in the first pass; afterwards only those whose lists grew, since a T0 with an
    // unchanged list can only yield the candidates it yielded before.
    std::vector<uint32_t> visit(nt);
    for (uint32_t t = 0; t < nt; ++t) visit[t] = t;
    const uint32_t block = 4096;
    for (int pass = 0; pass < options.closure_passes && !visit.empty(); ++pass) {
        ++atlas.stats.closure_passes_run;
        // Candidates per block of T0, gathered in block order, then sorted: deterministic.
        const uint32_t blocks = uint32_t((visit.size() + block - 1) / block);
        std::vector<std::vector<std::array<uint32_t, 2>>> found(blocks);
        tbb::parallel_for(uint32_t(0), blocks, [&](uint32_t bi) {
            std::vector<Polygon> polys;
            std::vector<PolygonBox> boxes;
            for (size_t k = size_t(bi) * block; k < std::min(visit.size(), size_t(bi + 1) * block); ++k)
                closure_candidates_of(atlas, ctx, visit[k], polys, boxes, found[bi]);
        });
        std::vector<std::array<uint32_t, 2>> candidates;
        for (auto& f : found) candidates.insert(candidates.end(), f.begin(), f.end());
        found.clear();
        std::sort(candidates.begin(), candidates.end());
        candidates.erase(std::unique(candidates.begin(), candidates.end()), candidates.end());
        candidates.erase(std::remove_if(candidates.begin(), candidates.end(),
                                        [&](const std::array<uint32_t, 2>& c) {
                                            return std::binary_search(rejected_pairs.begin(), rejected_pairs.end(), c);
                                        }),
                         candidates.end());

        // Figures of each new pair, each side measured in its own image as in find_overlaps.
        std::vector<std::vector<OwnedOverlap>> batches((candidates.size() + block - 1) / block);
        std::vector<uint8_t> rejected(candidates.size(), 0);
        tbb::parallel_for(size_t(0), batches.size(), [&](size_t bi) {
            for (size_t k = bi * block; k < std::min(candidates.size(), (bi + 1) * size_t(block)); ++k) {
                const uint32_t t = candidates[k][0], t2 = candidates[k][1];
                OwnedOverlap e{t, {}}, e2{t2, {}};
                if (!measure_overlap(atlas, ctx, t, t2, e.overlap) || !measure_overlap(atlas, ctx, t2, t, e2.overlap)) {
                    rejected[k] = 1;
                    continue;
                }
                e.overlap.from_closure = e2.overlap.from_closure = true;
                batches[bi].push_back(e);
                batches[bi].push_back(e2);
            }
        });
        size_t added = 0;
        for (const auto& batch : batches) added += batch.size() / 2;
        for (size_t k = 0; k < candidates.size(); ++k)
            if (rejected[k]) rejected_pairs.push_back(candidates[k]);
        std::sort(rejected_pairs.begin(), rejected_pairs.end());
        atlas.stats.closure_rejected_zero_area = rejected_pairs.size();
        if (added == 0) break;
        atlas.stats.closure_pairs += added;
        visit.clear();
        for (const auto& batch : batches)
            for (const auto& e : batch) visit.push_back(e.self);
        std::sort(visit.begin(), visit.end());
        visit.erase(std::unique(visit.begin(), visit.end()), visit.end());
        merge_overlaps(batches, atlas);
    }
    atlas.stats.overlap_pairs = atlas.overlaps.size() / 2;
}

}  // namespace atlas_detail
}  // namespace rangequad
