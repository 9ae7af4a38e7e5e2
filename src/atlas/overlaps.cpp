// Step 2 of the atlas: the overlap relation of Sec. 5. Two triangles of different images overlap when
// (i) the projection of one into the other's image overlaps it with positive area, (ii) their planes are
// closer than epsilon_d and (iii) their normals differ by less than epsilon_n. For every overlapping pair
// both triangles get an entry with the figures the FEM constraints of Appendix B need, each measured in its
// own image.
//
// Search: no global spatial structure. Image pairs are culled by 3D boxes and normal cones; inside a pair,
// each triangle of one image is projected into the other, and the few cells under its pixel bounding box are
// the candidates (the other image's grid is its own spatial index).
#include <algorithm>
#include <cmath>

#include <tbb/enumerable_thread_specific.h>
#include <tbb/parallel_for.h>

#include "atlas_internal.h"

namespace rangequad {
namespace atlas_detail {

ImageProjector::ImageProjector(const Camera& camera) {
    orthographic_ = camera.projection == Projection::Orthographic;
    r_ = camera.world_from_camera.topLeftCorner<3, 3>();
    rt_ = r_.transpose();
    origin_ = camera.camera_origin();
    forward_ = camera.forward().normalized();
    spacing_ = camera.pixel_spacing;
    inv_spacing_ = 1.0 / camera.pixel_spacing;
    fx_ = camera.fx;
    fy_ = camera.fy;
    f_min_ = std::min(camera.fx, camera.fy);
    cx_ = camera.cx;
    cy_ = camera.cy;
}

Vec3 ImageProjector::lift(const Vec2& p, const Vec3& point, const Vec3& normal) const {
    Vec3 o, d;
    if (orthographic_) {
        o = origin_ + r_ * Vec3((p.x() - cx_) * spacing_, (p.y() - cy_) * spacing_, 0.0);
        d = forward_;
    } else {
        o = origin_;
        d = r_ * Vec3((p.x() - cx_) / fx_, (p.y() - cy_) / fy_, 1.0);
    }
    const double den = normal.dot(d);
    // A plane seen edge-on has no lift; the triangles of the atlas face their camera, so this is a guard.
    if (std::abs(den) < 1e-300) return point;
    return o + (normal.dot(point - o) / den) * d;
}

std::array<Vec2, 3> triangle_pixels(const TriangleRef& ref) {
    const double u = ref.u, r = ref.r;
    if (ref.half == 0) return {Vec2(u, r), Vec2(u, r + 1), Vec2(u + 1, r)};
    return {Vec2(u + 1, r), Vec2(u, r + 1), Vec2(u + 1, r + 1)};
}

double polygon_area(const Polygon& poly) {
    double a = 0.0;
    for (int i = 0; i < poly.n; ++i) {
        const Vec2& p = poly.p[size_t(i)];
        const Vec2& q = poly.p[size_t((i + 1) % poly.n)];
        a += p.x() * q.y() - q.x() * p.y();
    }
    return 0.5 * a;
}

Vec2 polygon_centroid(const Polygon& poly) {
    // Area centroid, with coordinates taken relative to the first vertex to keep the cancellation small.
    const Vec2 o = poly.p[0];
    double a = 0.0;
    Vec2 c = Vec2::Zero();
    for (int i = 1; i + 1 < poly.n; ++i) {
        const Vec2 p = poly.p[size_t(i)] - o, q = poly.p[size_t(i + 1)] - o;
        const double w = p.x() * q.y() - q.x() * p.y();
        a += w;
        c += w * (p + q);
    }
    if (std::abs(a) < 1e-300) return o;
    return o + c / (3.0 * a);
}

bool ccw_triangle(const std::array<Vec2, 3>& t, double min_area, Polygon& out) {
    const double a2 = cross2(t[0], t[1], t[2]);
    if (!(std::abs(a2) > 2.0 * min_area)) return false;  // also rejects NaN
    out.n = 3;
    out.p[0] = t[0];
    if (a2 > 0) { out.p[1] = t[1]; out.p[2] = t[2]; }
    else { out.p[1] = t[2]; out.p[2] = t[1]; }
    return true;
}

void clip_convex(const Polygon& subject, const Polygon& clip, Polygon& out) {
    // Ping-pong between two buffers and copy only the live vertices: copying whole fixed-capacity polygons
    // per edge (256 bytes each) used to cost more than the arithmetic. Same operations in the same order, so
    // the same result bit for bit. `out` may not alias the inputs' storage here, hence the local buffers.
    Polygon buf[2];
    buf[0].n = subject.n;
    for (int i = 0; i < subject.n; ++i) buf[0].p[size_t(i)] = subject.p[size_t(i)];
    int cur = 0;
    for (int e = 0; e < clip.n && buf[cur].n > 0; ++e) {
        const Vec2& c0 = clip.p[size_t(e)];
        const Vec2& c1 = clip.p[size_t((e + 1) % clip.n)];
        const Polygon& a = buf[cur];
        Polygon& b = buf[cur ^ 1];
        b.n = 0;
        for (int i = 0; i < a.n; ++i) {
            const Vec2& p = a.p[size_t(i)];
            const Vec2& q = a.p[size_t(i + 1 == a.n ? 0 : i + 1)];
            const double sp = cross2(c0, c1, p), sq = cross2(c0, c1, q);
            const bool pin = sp >= 0.0, qin = sq >= 0.0;
            if (pin && b.n < Polygon::capacity) b.p[size_t(b.n++)] = p;
            if (pin != qin && b.n < Polygon::capacity) {
                const double t = sp / (sp - sq);  // sp and sq have strictly different signs here
                b.p[size_t(b.n++)] = p + t * (q - p);
            }
        }
        cur ^= 1;
    }
    out.n = buf[cur].n;
    for (int i = 0; i < out.n; ++i) out.p[size_t(i)] = buf[cur].p[size_t(i)];
}

std::array<float, 3> barycentric_clamped(const std::array<Vec2, 3>& t, const Vec2& p) {
    const double a = cross2(t[0], t[1], t[2]);
    double l0 = cross2(p, t[1], t[2]) / a, l1 = cross2(t[0], p, t[2]) / a, l2 = cross2(t[0], t[1], p) / a;
    l0 = std::max(l0, 0.0);
    l1 = std::max(l1, 0.0);
    l2 = std::max(l2, 0.0);
    const double s = l0 + l1 + l2;
    if (!(s > 0.0)) return {1.0f / 3, 1.0f / 3, 1.0f / 3};
    return {float(l0 / s), float(l1 / s), float(l2 / s)};
}

bool measure_overlap(const Atlas& atlas, const BuildContext& ctx, uint32_t self, uint32_t other,
                     const std::array<Vec2, 3>& other_in_self, Overlap& out) {
    const std::array<Vec2, 3> self_px = triangle_pixels(atlas.triangle_ref(self));
    Polygon subject, clip, overlap;
    ccw_triangle(self_px, 0.0, subject);
    if (!ccw_triangle(other_in_self, kMinOverlapAreaPx, clip)) return false;
    clip_convex(subject, clip, overlap);
    if (overlap.n < 3) return false;
    const double area = polygon_area(overlap);
    if (!(area > kMinOverlapAreaPx)) return false;
    // A_ij / A_i, both in T_i's image plane (Appendix B); a grid triangle has pixel area 1/2.
    out.other = other;
    out.area_ratio = float(area / 0.5);
    out.from_closure = false;
    // c_ij, the overlap's barycenter, and phi_m(c_ij): barycentric coordinates in the 2D triangle D^i.
    const Vec2 c = polygon_centroid(overlap);
    out.barycenter_self = barycentric_clamped(self_px, c);
    // tau_ij(c_ij) = P^j((P^i)^-1 (c_ij)): lift onto T_i's 3D plane along image i's ray, project into image j.
    const uint32_t img_self = atlas.triangle_image[self], img_other = atlas.triangle_image[other];
    const Vec3 x = ctx.projector[img_self].lift(c, atlas.triangle_corners[self][0].cast<double>(),
                                                atlas.triangle_normal[self].cast<double>());
    Vec2 c_other;
    if (!ctx.projector[img_other].to_pixel(x, c_other)) return false;
    out.barycenter_other = barycentric_clamped(triangle_pixels(atlas.triangle_ref(other)), c_other);
    return true;
}

bool measure_overlap(const Atlas& atlas, const BuildContext& ctx, uint32_t self, uint32_t other, Overlap& out) {
    const ImageProjector& proj = ctx.projector[atlas.triangle_image[self]];
    std::array<Vec2, 3> px;
    for (int c = 0; c < 3; ++c)
        if (!proj.to_pixel(atlas.triangle_corners[other][size_t(c)], px[size_t(c)])) return false;
    return measure_overlap(atlas, ctx, self, other, px, out);
}

void merge_overlaps(std::vector<std::vector<OwnedOverlap>>& batches, Atlas& atlas) {
    const size_t nt = atlas.triangle_count();
    std::vector<uint32_t> count(nt, 0);
    const bool had = atlas.overlap_offset.size() == nt + 1;
    for (size_t t = 0; had && t < nt; ++t) count[t] = atlas.overlap_offset[t + 1] - atlas.overlap_offset[t];
    for (const auto& batch : batches)
        for (const auto& e : batch) ++count[e.self];
    std::vector<uint32_t> offset(nt + 1, 0);
    for (size_t t = 0; t < nt; ++t) offset[t + 1] = offset[t] + count[t];
    // Room for the closure's additions (a fraction of a percent of the pairs on the scenes measured), so
    // insert_overlaps can grow the array in place; reserved pages that are never touched cost nothing.
    std::vector<Overlap> merged;
    merged.reserve(size_t(offset[nt]) + size_t(offset[nt]) / 64 + 1024);
    merged.resize(offset[nt]);
    std::vector<uint32_t> cursor(offset.begin(), offset.end() - 1);
    for (size_t t = 0; had && t < nt; ++t)
        for (uint32_t k = atlas.overlap_offset[t]; k < atlas.overlap_offset[t + 1]; ++k) merged[cursor[t]++] = atlas.overlaps[k];
    atlas.overlaps = std::vector<Overlap>();  // release before the batches are copied in
    for (auto& batch : batches) {
        for (const auto& e : batch) merged[cursor[e.self]++] = e.overlap;
        batch = std::vector<OwnedOverlap>();
    }
    // Each list holds each partner once, so sorting by `other` fixes the order whatever the thread count.
    tbb::parallel_for(tbb::blocked_range<size_t>(0, nt, 4096), [&](const tbb::blocked_range<size_t>& range) {
        for (size_t t = range.begin(); t != range.end(); ++t)
            std::sort(merged.begin() + offset[t], merged.begin() + offset[t + 1],
                      [](const Overlap& a, const Overlap& b) { return a.other < b.other; });
    });
    atlas.overlap_offset = std::move(offset);
    atlas.overlaps = std::move(merged);
}

void insert_overlaps(std::vector<std::vector<OwnedOverlap>>& batches, Atlas& atlas) {
    const size_t nt = atlas.triangle_count();
    std::vector<uint32_t> added(nt, 0);
    for (const auto& batch : batches)
        for (const auto& e : batch) ++added[e.self];
    std::vector<uint32_t> offset(nt + 1, 0);
    for (size_t t = 0; t < nt; ++t) offset[t + 1] = offset[t] + (atlas.overlap_offset[t + 1] - atlas.overlap_offset[t]) + added[t];
    // find_overlaps reserved some room, so this normally does not reallocate.
    atlas.overlaps.resize(offset[nt]);
    // New offsets are never below the old ones: moving from the last list down, each list's destination
    // holds only lists already moved (or its own entries, which move_backward handles).
    std::vector<uint32_t> cursor(nt);
    for (size_t t = nt; t-- > 0;) {
        const uint32_t b = atlas.overlap_offset[t], e = atlas.overlap_offset[t + 1];
        if (offset[t] != b)
            std::move_backward(atlas.overlaps.begin() + b, atlas.overlaps.begin() + e, atlas.overlaps.begin() + offset[t] + (e - b));
        cursor[t] = offset[t] + (e - b);
    }
    for (auto& batch : batches) {
        for (const auto& e : batch) atlas.overlaps[cursor[e.self]++] = e.overlap;
        batch = std::vector<OwnedOverlap>();
    }
    // Only the grown lists are out of order; each holds each partner once, so the sort is deterministic.
    tbb::parallel_for(tbb::blocked_range<size_t>(0, nt, 4096), [&](const tbb::blocked_range<size_t>& range) {
        for (size_t t = range.begin(); t != range.end(); ++t)
            if (added[t])
                std::sort(atlas.overlaps.begin() + offset[t], atlas.overlaps.begin() + offset[t + 1],
                          [](const Overlap& a, const Overlap& b) { return a.other < b.other; });
    });
    atlas.overlap_offset = std::move(offset);
}

namespace {

// What the image-pair culling needs of an image.
struct ImageBounds {
    Box3 box;             // of its triangles' corners
    Vec3 mean_normal;     // unit
    double spread = 0.0;  // largest angle between a triangle normal and mean_normal (the normal cone)
    double max_footprint = 0.0;
};

ImageBounds image_bounds(const Atlas& atlas, uint32_t image) {
    const AtlasImage& img = atlas.images[image];
    ImageBounds b;
    Vec3 sum = Vec3::Zero();
    for (uint32_t t = img.first_triangle; t < img.first_triangle + img.triangle_count; ++t) {
        for (const auto& x : atlas.triangle_corners[t]) b.box.extend(x.cast<double>());
        sum += atlas.triangle_normal[t].cast<double>();
        b.max_footprint = std::max(b.max_footprint, double(atlas.triangle_footprint[t]));
    }
    b.mean_normal = sum.norm() > 0 ? Vec3(sum.normalized()) : Vec3::UnitZ();
    double min_cos = 1.0;
    for (uint32_t t = img.first_triangle; t < img.first_triangle + img.triangle_count; ++t)
        min_cos = std::min(min_cos, b.mean_normal.dot(atlas.triangle_normal[t].cast<double>()));
    b.spread = std::acos(std::clamp(min_cos, -1.0, 1.0));
    return b;
}

Box3 padded(const Box3& box, double pad) {
    Box3 out = box;
    out.min().array() -= pad;
    out.max().array() += pad;
    return out;
}

struct PairResult {
    std::vector<OwnedOverlap> entries;
    // Pairs (smaller id first) that fail the thresholds yet overlap with positive area in both images: the
    // only pairs the closure can add (see close_overlaps).
    std::vector<std::array<uint32_t, 2>> closure_candidates;
    size_t candidates = 0;
};

// What the search of one image pair looks for. The thresholds' pairs need the images' boxes padded by
// epsilon_d footprints; the closure's candidates lie within `reach` of each other (two steps through a
// common partner) and have normals within 2 epsilon_n.
struct PairSearch {
    bool thresholds = true;  // the image pair can hold pairs that pass the thresholds
    bool closure = false;    // look for closure candidates too
    Box3 box_a, wide_box_a;  // a's box padded by epsilon_d footprints, and by the reach
    double max_footprint_b = 0.0;
    double reach = 0.0;      // scene units
};

// Per-thread buffers of overlaps_of_image_pair, reused across image pairs: sized to an image's vertex grid,
// they used to be allocated and zeroed per pair, which cost more than the search itself on small pairs.
// Only the state bytes need resetting; a projected position is read only where its state says it was set.
struct PairScratch {
    std::vector<Vec2> vproj, aproj;
    std::vector<uint8_t> vok, astate;
};

// All overlapping triangle pairs between images a and b (a != b): triangles of b are projected into a.
void overlaps_of_image_pair(const Atlas& atlas, const BuildContext& ctx, const AtlasOptions& options, uint32_t a,
                            uint32_t b, const PairSearch& search, PairScratch& scratch, PairResult& result) {
    const AtlasImage& ia = atlas.images[a];
    const AtlasImage& ib = atlas.images[b];
    const ImageProjector& pa = ctx.projector[a];
    const double cos_n = std::cos(options.epsilon_n_deg * M_PI / 180.0);
    const double cos_2n = std::cos(std::min(2.0 * options.epsilon_n_deg, 180.0) * M_PI / 180.0) - 1e-9;

    const double grow = 2.0 * options.max_edge_stretch * std::sqrt(2.0) * search.max_footprint_b;
    const Box3 vertex_box = padded(search.box_a, grow);
    const Box3 wide_vertex_box = padded(search.wide_box_a, grow);
    // b's vertices projected into a once (each is shared by up to six triangles). vok: 0 outside the boxes
    // (or behind a), 1 inside the wide box only, 2 inside the box of the thresholds' search.
    std::vector<Vec2>& vproj = scratch.vproj;
    std::vector<uint8_t>& vok = scratch.vok;
    if (vproj.size() < ib.vertex_position.size()) vproj.resize(ib.vertex_position.size());
    vok.assign(ib.vertex_position.size(), 0);
    for (size_t k = 0; k < ib.vertex_position.size(); ++k) {
        const Vec3f& x = ib.vertex_position[k];
        if (std::isnan(x.x())) continue;
        const Vec3 xd = x.cast<double>();
        const uint8_t where = search.thresholds && vertex_box.contains(xd) ? 2 : search.closure && wide_vertex_box.contains(xd) ? 1 : 0;
        if (where) vok[k] = pa.to_pixel(x, vproj[k]) ? where : 0;
    }
    // a's vertices projected into b, on first use (the second half of each overlap test, T_a's corners in
    // b's image, used to project them per candidate pair: ~37 times per vertex). 0 not yet, 1 ok, 2 behind b.
    const ImageProjector& pb_proj = ctx.projector[b];
    std::vector<Vec2>& aproj = scratch.aproj;
    std::vector<uint8_t>& astate = scratch.astate;
    if (aproj.size() < ia.vertex_position.size()) aproj.resize(ia.vertex_position.size());
    astate.assign(ia.vertex_position.size(), 0);
    auto a_in_b = [&](uint32_t ta, std::array<Vec2, 3>& out) {
        const auto pa_px = triangle_pixels(atlas.triangle_ref(ta));
        for (int c = 0; c < 3; ++c) {
            const size_t k = ia.vertex_index(int(pa_px[size_t(c)].x()), int(pa_px[size_t(c)].y()));
            if (astate[k] == 0) astate[k] = pb_proj.to_pixel(ia.vertex_position[k], aproj[k]) ? 1 : 2;
            if (astate[k] == 2) return false;
            out[size_t(c)] = aproj[k];
        }
        return true;
    };
    const int u_lo = ia.cell_u0, u_hi = ia.cell_u0 + ia.cells_w - 1;
    const int r_lo = ia.cell_v0, r_hi = ia.cell_v0 + ia.cells_h - 1;

    for (uint32_t tb = ib.first_triangle; tb < ib.first_triangle + ib.triangle_count; ++tb) {
        const TriangleRef rb = atlas.triangle_ref(tb);
        const auto pb = triangle_pixels(rb);
        std::array<Vec2, 3> in_a;
        uint8_t where = 2;
        for (int c = 0; c < 3 && where; ++c) {
            const size_t k = ib.vertex_index(int(pb[size_t(c)].x()), int(pb[size_t(c)].y()));
            where = std::min(where, vok[k]);
            in_a[size_t(c)] = vproj[k];
        }
        // vertex_box is a's padded box grown by the longest edge a kept triangle of b can have, so a triangle
        // with a corner outside it lies wholly outside a's padded box.
        if (!where) continue;
        const bool thresholds = where == 2;
        const double umin = std::min({in_a[0].x(), in_a[1].x(), in_a[2].x()});
        const double umax = std::max({in_a[0].x(), in_a[1].x(), in_a[2].x()});
        const double vmin = std::min({in_a[0].y(), in_a[1].y(), in_a[2].y()});
        const double vmax = std::max({in_a[0].y(), in_a[1].y(), in_a[2].y()});
        const int cu0 = std::max(u_lo, int(std::floor(umin))), cu1 = std::min(u_hi, int(std::ceil(umax)) - 1);
        const int cr0 = std::max(r_lo, int(std::floor(vmin))), cr1 = std::min(r_hi, int(std::ceil(vmax)) - 1);
        if (cu0 > cu1 || cr0 > cr1) continue;
        const Vec3 nb = atlas.triangle_normal[tb].cast<double>();
        const Vec3& cb = ctx.centroid[tb];
        const double fb = atlas.triangle_footprint[tb];
        for (int r = cr0; r <= cr1; ++r)
            for (int u = cu0; u <= cu1; ++u)
                for (int h = 0; h < 2; ++h) {
                    const int32_t la = ia.local_triangle(u, r, h);
                    if (la < 0) continue;
                    const uint32_t ta = ia.first_triangle + uint32_t(la);
                    const Vec3 na = atlas.triangle_normal[ta].cast<double>();
                    const Vec3& ca = ctx.centroid[ta];
                    if (thresholds) {
                        ++result.candidates;
                        // (iii) normals.
                        const bool normals = na.dot(nb) >= cos_n;
                        // (ii) plane distance: each centroid against the other's plane, the larger, in the
                        // larger footprint (symmetric in a and b).
                        const double dist = std::max(std::abs(na.dot(cb - ca)), std::abs(nb.dot(ca - cb)));
                        if (normals && dist < options.epsilon_d * std::max(double(atlas.triangle_footprint[ta]), fb)) {
                            // (i) positive overlap area, in both images so the relation is symmetric.
                            OwnedOverlap ea{ta, {}}, eb{tb, {}};
                            std::array<Vec2, 3> in_b;
                            if (measure_overlap(atlas, ctx, ta, tb, in_a, ea.overlap) && a_in_b(ta, in_b) &&
                                measure_overlap(atlas, ctx, tb, ta, in_b, eb.overlap)) {
                                result.entries.push_back(ea);
                                result.entries.push_back(eb);
                            }
                            continue;
                        }
                    }
                    // Failed the thresholds: a closure candidate if near enough and overlapping both ways.
                    if (!search.closure || na.dot(nb) < cos_2n || (ca - cb).squaredNorm() > search.reach * search.reach)
                        continue;
                    Overlap scratch_overlap;
                    std::array<Vec2, 3> in_b;
                    if (measure_overlap(atlas, ctx, ta, tb, in_a, scratch_overlap) && a_in_b(ta, in_b) &&
                        measure_overlap(atlas, ctx, tb, ta, in_b, scratch_overlap))
                        result.closure_candidates.push_back({std::min(ta, tb), std::max(ta, tb)});
                }
    }
}

}  // namespace

std::vector<std::array<uint32_t, 2>> find_overlaps(const AtlasOptions& options, const BuildContext& ctx, Atlas& atlas) {
    const uint32_t ni = uint32_t(atlas.images.size());
    std::vector<ImageBounds> bounds(ni);
    tbb::parallel_for(uint32_t(0), ni, [&](uint32_t i) { bounds[i] = image_bounds(atlas, i); });

    // The closure's candidates: two triangles with a common partner T0 are each within epsilon_d footprints
    // of T0's plane and overlap it, so their centroids are within two steps of (epsilon_d + a triangle's
    // diameter) of T0's, in the largest footprint; the reach doubles that for slack.
    const bool closure = options.closure_passes > 0;
    double max_footprint = 0.0;
    for (const ImageBounds& b : bounds) max_footprint = std::max(max_footprint, b.max_footprint);
    const double reach = 4.0 * (options.epsilon_d + std::sqrt(2.0) * options.max_edge_stretch) * max_footprint;

    // Image pairs that can hold an overlap: padded boxes meet, and some normal of one is within epsilon_n of
    // some normal of the other (normal cones; for orthographic views this is the view-direction test). For
    // closure candidates: boxes padded by the reach, normals within 2 epsilon_n.
    const double eps_n = options.epsilon_n_deg * M_PI / 180.0;
    const double eps_2n = std::min(2.0 * options.epsilon_n_deg, 180.0) * M_PI / 180.0;
    struct ImagePair {
        uint32_t a, b;
        bool thresholds;
    };
    std::vector<ImagePair> pairs;
    for (uint32_t a = 0; a < ni; ++a)
        for (uint32_t b = a + 1; b < ni; ++b) {
            const double angle = std::acos(std::clamp(bounds[a].mean_normal.dot(bounds[b].mean_normal), -1.0, 1.0));
            const double cones = bounds[a].spread + bounds[b].spread;
            const bool thresholds = padded(bounds[a].box, options.epsilon_d * bounds[a].max_footprint)
                                        .intersects(padded(bounds[b].box, options.epsilon_d * bounds[b].max_footprint)) &&
                                    angle <= cones + eps_n;
            const bool wide = closure && padded(bounds[a].box, reach).intersects(padded(bounds[b].box, reach)) &&
                              angle <= cones + eps_2n + 1e-9;
            if (thresholds || wide) pairs.push_back({a, b, thresholds});
        }

    std::vector<PairResult> results(pairs.size());
    tbb::enumerable_thread_specific<PairScratch> scratches;
    tbb::parallel_for(tbb::blocked_range<size_t>(0, pairs.size(), 1), [&](const tbb::blocked_range<size_t>& range) {
        PairScratch& scratch = scratches.local();
        for (size_t k = range.begin(); k != range.end(); ++k) {
            uint32_t a = pairs[k].a, b = pairs[k].b;
            // Project the image with fewer triangles into the other: fewer projections, same pairs.
            if (atlas.images[b].triangle_count > atlas.images[a].triangle_count) std::swap(a, b);
            PairSearch search;
            search.thresholds = pairs[k].thresholds;
            search.closure = closure;
            search.box_a = padded(bounds[a].box, options.epsilon_d * bounds[a].max_footprint);
            search.wide_box_a = padded(bounds[a].box, reach);
            search.max_footprint_b = bounds[b].max_footprint;
            search.reach = reach;
            overlaps_of_image_pair(atlas, ctx, options, a, b, search, scratch, results[k]);
        }
    });
    std::vector<std::vector<OwnedOverlap>> batches(results.size());
    std::vector<std::array<uint32_t, 2>> closure_candidates;
    for (size_t k = 0; k < results.size(); ++k) {
        atlas.stats.candidate_pairs += results[k].candidates;
        batches[k] = std::move(results[k].entries);
        closure_candidates.insert(closure_candidates.end(), results[k].closure_candidates.begin(),
                                  results[k].closure_candidates.end());
    }
    results.clear();
    merge_overlaps(batches, atlas);
    atlas.stats.overlap_pairs = atlas.overlaps.size() / 2;
    std::sort(closure_candidates.begin(), closure_candidates.end());
    closure_candidates.erase(std::unique(closure_candidates.begin(), closure_candidates.end()), closure_candidates.end());
    return closure_candidates;
}

}  // namespace atlas_detail
}  // namespace rangequad
