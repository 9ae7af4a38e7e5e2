// Step 3 of the atlas: the closure of the overlap relation (Sec. 5). Thresholds alone can leave T and T'
// both overlapping T0, with intersecting overlap areas inside T0, yet not overlapping each other; the charts
// then do not form a Hausdorff space and quadrangulations may be non-manifold. Such pairs are made to
// overlap, whatever the thresholds say, as long as the overlap of the two measured in their own images has
// positive area (otherwise there are no figures for the constraints of Appendix B; those are counted).
//
// The first pass does not examine every pair of partners of every T0 (~700 per triangle at 26 views, nearly
// all of which overlap already or lie apart). A pair it adds overlaps with positive area in both its images
// and is not in the relation, so it failed the thresholds, and through a common partner that passed them its
// normals are within 2 epsilon_n and its triangles near each other: find_overlaps collects exactly such pairs
// where it tests the thresholds (a few per thousand of its candidates), and the first pass only looks for a
// witness T0 for each. Later passes examine the partners of the T0 whose lists grew, as the all-pairs
// formulation does (a T0 whose list did not grow yields nothing new); there a closure partner can join
// triangles of any normals. The pairs added, pass by pass, are those of the all-pairs formulation (see the
// reference in the tests).
#include <algorithm>

#include <tbb/parallel_for.h>

#include "atlas_internal.h"

namespace rangequad {
namespace atlas_detail {

namespace {

struct PolygonBox {
    double u0, u1, v0, v1;
};

// The overlap polygon of T inside T0, in T0's image (`subject`: T0's pixel triangle, counter-clockwise), and
// its box; false if T cannot be projected, is degenerate there, or nothing is left of it.
bool polygon_inside(const Atlas& atlas, const ImageProjector& proj, const Polygon& subject, uint32_t t, Polygon& poly,
                    PolygonBox& box) {
    poly.n = 0;
    std::array<Vec2, 3> px;
    bool ok = true;
    for (int c = 0; c < 3 && ok; ++c) ok = proj.to_pixel(atlas.triangle_corners[t][size_t(c)], px[size_t(c)]);
    Polygon clip;
    if (ok && ccw_triangle(px, kMinOverlapAreaPx, clip)) clip_convex(subject, clip, poly);
    box = {1e300, -1e300, 1e300, -1e300};
    for (int i = 0; i < poly.n; ++i) {
        box.u0 = std::min(box.u0, poly.p[size_t(i)].x());
        box.u1 = std::max(box.u1, poly.p[size_t(i)].x());
        box.v0 = std::min(box.v0, poly.p[size_t(i)].y());
        box.v1 = std::max(box.v1, poly.p[size_t(i)].y());
    }
    return poly.n >= 3;
}

// Whether the overlap polygons of T and T' (T < T', in that order) inside T0 intersect with positive area.
bool polygons_meet(const Polygon& poly, const PolygonBox& box, const Polygon& poly2, const PolygonBox& box2) {
    if (box.u1 <= box2.u0 || box2.u1 <= box.u0 || box.v1 <= box2.v0 || box2.v1 <= box.v0) return false;
    Polygon common;
    clip_convex(poly, poly2, common);
    return common.n >= 3 && polygon_area(common) > kMinOverlapAreaPx;
}

// Whether T and T' (t < t2) have a common partner T0 inside which their overlap polygons intersect.
bool has_witness(const Atlas& atlas, const BuildContext& ctx, uint32_t t, uint32_t t2) {
    const Overlap* p = atlas.overlaps.data() + atlas.overlap_offset[t];
    const Overlap* const p_end = atlas.overlaps.data() + atlas.overlap_offset[t + 1];
    const Overlap* q = atlas.overlaps.data() + atlas.overlap_offset[t2];
    const Overlap* const q_end = atlas.overlaps.data() + atlas.overlap_offset[t2 + 1];
    Polygon subject, poly, poly2;
    PolygonBox box, box2;
    while (p != p_end && q != q_end) {
        if (p->other < q->other) { ++p; continue; }
        if (q->other < p->other) { ++q; continue; }
        const uint32_t t0 = p->other;
        ++p, ++q;
        const ImageProjector& proj = ctx.projector[atlas.triangle_image[t0]];
        ccw_triangle(triangle_pixels(atlas.triangle_ref(t0)), 0.0, subject);
        if (polygon_inside(atlas, proj, subject, t, poly, box) && polygon_inside(atlas, proj, subject, t2, poly2, box2) &&
            polygons_meet(poly, box, poly2, box2))
            return true;
    }
    return false;
}

// Per-thread buffers of closure_candidates_of, reused across T0 (no allocation per T0).
struct ClosureScratch {
    std::vector<Polygon> polys;
    std::vector<PolygonBox> boxes;
    std::vector<uint8_t> state;  // per partner of T0: 0 not yet computed, 1 polygon usable, 2 empty / degenerate
};

// Candidates through T0 (the later passes): partners T, T' of T0, of different images, not yet overlapping,
// whose overlap polygons inside T0 intersect with positive area. Membership first (most partners of T0
// overlap each other), by merging T0's partners after T with T's own list; the polygons inside T0 only for
// partners that take part in a non-overlapping pair. `partner` is atlas.overlaps' `other` fields alone
// (4 bytes an entry instead of 36), which keeps the merges to a few cache lines.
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
    auto usable = [&](uint32_t k) {
        if (s.state[k] == 0) {
            if (!have_subject) {
                ccw_triangle(triangle_pixels(atlas.triangle_ref(t0)), 0.0, subject);
                have_subject = true;
            }
            s.state[k] = polygon_inside(atlas, proj, subject, list[k], s.polys[k], s.boxes[k]) ? 1 : 2;
        }
        return s.state[k] == 1;
    };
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
            if (polygons_meet(s.polys[i], s.boxes[i], s.polys[j], s.boxes[j])) out.push_back({t, t2});  // sorted lists
        }
    }
}

// The later passes' candidates: through the T0 in `visit`, sorted, each once.
std::vector<std::array<uint32_t, 2>> candidates_through(const Atlas& atlas, const BuildContext& ctx,
                                                         const std::vector<uint32_t>& visit) {
    const uint32_t block = 4096;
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
        std::sort(found[bi].begin(), found[bi].end());
        found[bi].erase(std::unique(found[bi].begin(), found[bi].end()), found[bi].end());
    });
    std::vector<std::array<uint32_t, 2>> candidates;
    for (auto& f : found) candidates.insert(candidates.end(), f.begin(), f.end());
    std::sort(candidates.begin(), candidates.end());
    candidates.erase(std::unique(candidates.begin(), candidates.end()), candidates.end());
    return candidates;
}

}  // namespace

void close_overlaps(const AtlasOptions& options, const BuildContext& ctx, std::vector<std::array<uint32_t, 2>> first_pass,
                    Atlas& atlas) {
    const size_t block = 1024;
    std::vector<uint32_t> visit;  // the T0 whose lists grew in the last pass
    for (int pass = 0; pass < options.closure_passes && atlas.triangle_count() > 0; ++pass) {
        ++atlas.stats.closure_passes_run;
        // Candidates against the relation as it was at the start of the pass.
        std::vector<std::array<uint32_t, 2>> candidates;
        if (pass == 0) {
            std::vector<uint8_t> witnessed(first_pass.size(), 0);
            tbb::parallel_for(tbb::blocked_range<size_t>(0, first_pass.size(), block), [&](const tbb::blocked_range<size_t>& r) {
                for (size_t k = r.begin(); k != r.end(); ++k)
                    witnessed[k] = has_witness(atlas, ctx, first_pass[k][0], first_pass[k][1]) ? 1 : 0;
            });
            for (size_t k = 0; k < first_pass.size(); ++k)
                if (witnessed[k]) candidates.push_back(first_pass[k]);
            first_pass = {};
        } else {
            candidates = candidates_through(atlas, ctx, visit);
        }

        // Figures of each new pair, each side measured in its own image as in find_overlaps.
        std::vector<std::vector<OwnedOverlap>> batches((candidates.size() + block - 1) / block);
        std::vector<uint8_t> rejected(candidates.size(), 0);
        tbb::parallel_for(size_t(0), batches.size(), [&](size_t bi) {
            for (size_t k = bi * block; k < std::min(candidates.size(), (bi + 1) * block); ++k) {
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
        for (uint8_t r : rejected) atlas.stats.closure_rejected_zero_area += r;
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
