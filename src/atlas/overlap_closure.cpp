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

// Candidate pairs (T, T'), T < T', found through one common partner T0.
struct PolygonBox {
    double u0, u1, v0, v1;
};

// Per-thread buffers of closure_candidates_of, reused across T0 (no allocation per T0).
struct ClosureScratch {
    std::vector<Polygon> polys;
    std::vector<PolygonBox> boxes;
    std::vector<uint8_t> state;  // per partner of T0: 0 not yet computed, 1 polygon usable, 2 empty / degenerate
};

// Candidates through T0: partners T, T' of T0, of different images, not yet overlapping, whose overlap
// polygons inside T0 intersect with positive area.
//
// The pairs are tested in order of cost. Most partners of T0 already overlap each other (a pair is
// rediscovered from each of its ~30 common partners), so membership comes first, and it is a merge of two
// sorted lists -- T0's partners after T against T's own list -- rather than a binary search per pair. The
// overlap polygons inside T0 are then only computed for partners that take part in a non-overlapping pair.
// The set of candidates is the one of the plain all-pairs loop (see the reference in the tests).
// `partner` is atlas.overlaps' `other` fields alone (4 bytes an entry instead of 36): the merges stream
// through the lists of ~37 partners per T0, and this keeps them to a few cache lines each.
void closure_candidates_of(const Atlas& atlas, const BuildContext& ctx, const std::vector<uint32_t>& partner,
                           uint32_t t0, ClosureScratch& s, std::vector<std::array<uint32_t, 2>>& out) {
    const uint32_t begin = atlas.overlap_offset[t0], end = atlas.overlap_offset[t0 + 1];
    if (end - begin < 2) return;
    const uint32_t n = end - begin;
    const uint32_t* list = partner.data() + begin;
    const ImageProjector& proj = ctx.projector[atlas.triangle_image[t0]];
    Polygon subject;
    bool have_subject = false;
    s.polys.resize(n);
    s.boxes.resize(n);
    s.state.assign(n, 0);
    // The overlap polygon of partner k inside T0, in T0's image, and its box; false if it has no area.
    auto usable = [&](uint32_t k) {
        if (s.state[k] == 0) {
            if (!have_subject) {
                ccw_triangle(triangle_pixels(atlas.triangle_ref(t0)), 0.0, subject);
                have_subject = true;
            }
            Polygon& poly = s.polys[k];
            poly.n = 0;
            std::array<Vec2, 3> px;
            const uint32_t t = list[k];
            bool ok = true;
            for (int c = 0; c < 3 && ok; ++c) ok = proj.to_pixel(atlas.triangle_corners[t][size_t(c)], px[size_t(c)]);
            Polygon clip;
            if (ok && ccw_triangle(px, kMinOverlapAreaPx, clip)) clip_convex(subject, clip, poly);
            PolygonBox& b = s.boxes[k];
            b = {1e300, -1e300, 1e300, -1e300};
            for (int i = 0; i < poly.n; ++i) {
                b.u0 = std::min(b.u0, poly.p[size_t(i)].x());
                b.u1 = std::max(b.u1, poly.p[size_t(i)].x());
                b.v0 = std::min(b.v0, poly.p[size_t(i)].y());
                b.v1 = std::max(b.v1, poly.p[size_t(i)].y());
            }
            s.state[k] = poly.n >= 3 ? 1 : 2;
        }
        return s.state[k] == 1;
    };
    Polygon common;
    for (uint32_t i = 0; i + 1 < n; ++i) {
        const uint32_t t = list[i];
        const uint32_t image_t = atlas.triangle_image[t];
        const uint32_t* m = partner.data() + atlas.overlap_offset[t];
        const uint32_t* const m_end = partner.data() + atlas.overlap_offset[t + 1];
        for (uint32_t j = i + 1; j < n; ++j) {
            const uint32_t t2 = list[j];
            while (m != m_end && *m < t2) ++m;
            if (m != m_end && *m == t2) continue;  // already overlapping
            if (atlas.triangle_image[t2] == image_t) continue;
            if (!usable(i)) break;  // no polygon of T inside T0: no candidate with T through T0
            if (!usable(j)) continue;
            const PolygonBox &bi = s.boxes[i], &bj = s.boxes[j];
            if (bi.u1 <= bj.u0 || bj.u1 <= bi.u0 || bi.v1 <= bj.v0 || bj.v1 <= bi.v0) continue;
            clip_convex(s.polys[i], s.polys[j], common);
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
        std::vector<uint32_t> partner(atlas.overlaps.size());
        tbb::parallel_for(tbb::blocked_range<size_t>(0, partner.size(), 1 << 16), [&](const tbb::blocked_range<size_t>& r) {
            for (size_t k = r.begin(); k != r.end(); ++k) partner[k] = atlas.overlaps[k].other;
        });
        tbb::parallel_for(uint32_t(0), blocks, [&](uint32_t bi) {
            ClosureScratch scratch;
            for (size_t k = size_t(bi) * block; k < std::min(visit.size(), size_t(bi + 1) * block); ++k)
                closure_candidates_of(atlas, ctx, partner, visit[k], scratch, found[bi]);
            // A pair is found through each of its common partners: deduplicate per block already, so the
            // concatenation below stays small.
            std::sort(found[bi].begin(), found[bi].end());
            found[bi].erase(std::unique(found[bi].begin(), found[bi].end()), found[bi].end());
        });
        partner = std::vector<uint32_t>();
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
        insert_overlaps(batches, atlas);
    }
    atlas.stats.overlap_pairs = atlas.overlaps.size() / 2;
}

}  // namespace atlas_detail
}  // namespace rangequad
