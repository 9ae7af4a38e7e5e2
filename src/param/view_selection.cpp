// View selection: seeds facing their camera, margins grown on each image's grid, uncovered triangles
// rescued, Eq. (9) weights over what is kept (see view_selection.h).
#include "rangequad/param/view_selection.h"

#include <algorithm>
#include <array>
#include <chrono>
#include <cmath>
#include <sstream>

#include <tbb/parallel_for.h>

#include "rangequad/core/error.h"

namespace rangequad {

namespace {

using Vec2 = Eigen::Vector2d;

constexpr double kPi = 3.14159265358979323846;

// Barycentric coordinates (of corners 1 and 2) of the centroids of the k x k congruent sub-triangles: the
// atlas's energy-weight pattern, so weights over everything kept equal the atlas's.
std::vector<std::array<double, 2>> sample_pattern(int samples) {
    const int k = int(std::ceil(std::sqrt(double(samples)) - 1e-9));
    std::vector<std::array<double, 2>> pattern;
    for (int i = 0; i < k; ++i)
        for (int j = 0; i + j < k; ++j) {
            pattern.push_back({(i + 1.0 / 3) / k, (j + 1.0 / 3) / k});
            if (i + j < k - 1) pattern.push_back({(i + 2.0 / 3) / k, (j + 2.0 / 3) / k});
        }
    return pattern;
}

double cross2(const Vec2& a, const Vec2& b, const Vec2& c) {
    return (b.x() - a.x()) * (c.y() - a.y()) - (b.y() - a.y()) * (c.x() - a.x());
}

// Pixel position of a world point in a camera (false behind a pinhole camera).
bool to_pixel(const Camera& camera, const Vec3f& x, Vec2& out) {
    double u = 0, v = 0, depth = 0;
    if (!camera.project(x.cast<double>(), u, v, depth)) return false;
    out = Vec2(u, v);
    return true;
}

// Cosine of the angle between t's normal and the direction to its camera (the atlas's view-angle test).
double facing_cos(const Atlas& atlas, uint32_t t) {
    const Camera& camera = atlas.images[atlas.triangle_image[t]].camera;
    const auto& c = atlas.triangle_corners[t];
    const Vec3 centroid = ((c[0] + c[1] + c[2]) / 3.0f).cast<double>();
    const Vec3 to_camera = camera.projection == Projection::Orthographic ? Vec3(-camera.forward().normalized())
                                                                         : Vec3((camera.camera_origin() - centroid).normalized());
    return atlas.triangle_normal[t].cast<double>().dot(to_camera);
}

// For every sample of triangle t (in its own pixel plane): how many of its overlap partners with
// in_set[partner] contain it once projected into t's image. The atlas's energy-weight test, restricted to a
// set of partners.
void count_covering(const Atlas& atlas, const std::vector<uint8_t>& in_set, const std::vector<std::array<double, 2>>& pattern,
                    uint32_t t, std::vector<Vec2>& samples, std::vector<int>& covering) {
    const TriangleRef ref = atlas.triangle_ref(t);
    const double u = ref.u, r = ref.r;
    const std::array<Vec2, 3> px = ref.half == 0 ? std::array<Vec2, 3>{Vec2(u, r), Vec2(u, r + 1), Vec2(u + 1, r)}
                                                 : std::array<Vec2, 3>{Vec2(u + 1, r), Vec2(u, r + 1), Vec2(u + 1, r + 1)};
    samples.resize(pattern.size());
    covering.assign(pattern.size(), 0);
    for (size_t s = 0; s < pattern.size(); ++s) samples[s] = px[0] + pattern[s][0] * (px[1] - px[0]) + pattern[s][1] * (px[2] - px[0]);
    const Camera& camera = atlas.images[ref.image].camera;
    for (uint32_t e = atlas.overlap_offset[t]; e < atlas.overlap_offset[t + 1]; ++e) {
        const uint32_t o = atlas.overlaps[e].other;
        if (!in_set[o]) continue;
        std::array<Vec2, 3> q;
        bool ok = true;
        for (int c = 0; c < 3 && ok; ++c) ok = to_pixel(camera, atlas.triangle_corners[o][size_t(c)], q[size_t(c)]);
        if (!ok) continue;
        if (cross2(q[0], q[1], q[2]) < 0) std::swap(q[1], q[2]);
        const double u0 = std::min({q[0].x(), q[1].x(), q[2].x()}) - 1e-6, u1 = std::max({q[0].x(), q[1].x(), q[2].x()}) + 1e-6;
        const double v0 = std::min({q[0].y(), q[1].y(), q[2].y()}) - 1e-6, v1 = std::max({q[0].y(), q[1].y(), q[2].y()}) + 1e-6;
        for (size_t k = 0; k < samples.size(); ++k) {
            const Vec2& s = samples[k];
            if (s.x() < u0 || s.x() > u1 || s.y() < v0 || s.y() > v1) continue;
            covering[k] += cross2(q[0], q[1], s) >= 0 && cross2(q[1], q[2], s) >= 0 && cross2(q[2], q[0], s) >= 0;
        }
    }
}

// `set` grown by `rings` vertex rings inside each image, over eligible triangles: a triangle joins when one
// of its corners is a corner of a triangle in the set. Images are independent (parallel, deterministic).
std::vector<uint8_t> grow_rings(const Atlas& atlas, const std::vector<uint8_t>& eligible, std::vector<uint8_t> set, int rings) {
    if (rings <= 0) return set;
    tbb::parallel_for(size_t(0), atlas.images.size(), [&](size_t i) {
        const AtlasImage& img = atlas.images[i];
        std::vector<uint8_t> marked(size_t(img.cells_w + 1) * size_t(img.cells_h + 1));
        std::vector<uint32_t> joining;
        for (int ring = 0; ring < rings; ++ring) {
            std::fill(marked.begin(), marked.end(), 0);
            bool any = false;
            for (uint32_t t = img.first_triangle; t < img.first_triangle + img.triangle_count; ++t) {
                if (!set[t]) continue;
                any = true;
                for (int c = 0; c < 3; ++c) {
                    const auto p = atlas.corner_pixel(t, c);
                    marked[img.vertex_index(p[0], p[1])] = 1;
                }
            }
            if (!any) return;
            joining.clear();
            for (uint32_t t = img.first_triangle; t < img.first_triangle + img.triangle_count; ++t) {
                if (set[t] || !eligible[t]) continue;
                for (int c = 0; c < 3; ++c) {
                    const auto p = atlas.corner_pixel(t, c);
                    if (marked[img.vertex_index(p[0], p[1])]) {
                        joining.push_back(t);
                        break;
                    }
                }
            }
            if (joining.empty()) return;
            for (uint32_t t : joining) set[t] = 1;
        }
    });
    return set;
}

void check(const Atlas& atlas, const AtlasField& field, const std::vector<uint8_t>& eligible, const ViewSelectionOptions& o) {
    auto fail = [](const std::string& what) { throw InputError("select_views: " + what); };
    const size_t nt = atlas.triangle_count();
    if (!(o.angle_deg >= 0.0 && o.angle_deg <= 180.0)) {
        std::ostringstream s;
        s << "ViewSelectionOptions::angle_deg must be in [0, 180], got " << o.angle_deg;
        fail(s.str());
    }
    if (o.margin < 0 || o.margin > 64) fail("ViewSelectionOptions::margin must be in [0, 64], got " + std::to_string(o.margin));
    if (o.samples < 1 || o.samples > 4096) fail("ViewSelectionOptions::samples must be in [1, 4096], got " + std::to_string(o.samples));
    if (!eligible.empty() && eligible.size() != nt)
        fail("eligible has " + std::to_string(eligible.size()) + " entries for " + std::to_string(nt) + " triangles");
    if (!field.removed.empty() && field.removed.size() != nt)
        fail("the field's removed mask has " + std::to_string(field.removed.size()) + " entries for " + std::to_string(nt) + " triangles");
}

}  // namespace

ViewSelection select_views(const Atlas& atlas, const AtlasField& field, const std::vector<uint8_t>& eligible_in,
                           const ViewSelectionOptions& options) {
    check(atlas, field, eligible_in, options);
    const auto start = std::chrono::steady_clock::now();
    const size_t nt = atlas.triangle_count();
    ViewSelection out;
    ViewSelectionStats& st = out.stats;
    std::vector<uint8_t> eligible = eligible_in;
    if (eligible.empty()) {
        eligible.assign(nt, 1);
        if (!field.removed.empty())
            for (size_t t = 0; t < nt; ++t) eligible[t] = !field.removed[t];
    }
    for (uint8_t e : eligible) st.eligible += e != 0;
    auto keep_all = [&] {
        out.all_kept = true;
        out.kept = eligible;
        out.singularity_pinned.assign(field.image_singularities.size(), 1);
        out.energy_weight.assign(nt, 0.0f);
        for (size_t t = 0; t < nt; ++t)
            if (eligible[t]) out.energy_weight[t] = atlas.energy_weight[t];
        st.kept = st.eligible;
        st.seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
        return out;
    };
    if (options.angle_deg <= 0.0 || options.angle_deg >= 90.0) return keep_all();

    // (a) Seeds: facing within the angle.
    const double cos_angle = std::cos(options.angle_deg * kPi / 180.0);
    std::vector<uint8_t> seed(nt, 0);
    tbb::parallel_for(tbb::blocked_range<size_t>(0, nt, 4096), [&](const tbb::blocked_range<size_t>& range) {
        for (size_t t = range.begin(); t != range.end(); ++t) seed[t] = eligible[t] && facing_cos(atlas, uint32_t(t)) >= cos_angle;
    });
    for (size_t t = 0; t < nt; ++t) st.seeds_facing += seed[t];
    if (st.seeds_facing == st.eligible) return keep_all();
    std::vector<uint8_t> first = grow_rings(atlas, eligible, seed, options.margin);

    // Singularities. The extraction needs each singular vertex's whole fan in one image. With the head-on
    // views, the copy of a singularity in its most head-on image is nearly always deep inside that image's
    // region already; a surface singularity with no such copy gets its most head-on copy made so (the
    // triangles within `singular_clearance` pixels of it become seeds). Copies elsewhere are left to the
    // rule above: whole where the region holds them, in part at its border (not pinned, see
    // ViewSelection::singularity_pinned), or dropped. Measured on spheres at 40-56 px: carving the other copies
    // out instead, so that each singularity lives in one image, flipped 9-63 triangles after rounding (the
    // coverage step takes back pieces of the carved fans next to the triangles the field removes at cones),
    // this 1-6, no selection 0-357.
    const int clearance = std::max(options.singular_clearance, 1);
    const auto& sings = field.image_singularities;
    // The triangles of the (2 clearance)^2 cells around a singular vertex, -1 where the image has none.
    auto around = [&](const ImageSingularity& s) {
        std::vector<int64_t> tri;
        for (int r = s.r - clearance; r < s.r + clearance; ++r)
            for (int u = s.u - clearance; u < s.u + clearance; ++u)
                for (int h = 0; h < 2; ++h) tri.push_back(atlas.triangle_at(s.image, u, r, h));
        return tri;
    };
    std::vector<uint8_t> deep(sings.size(), 1);
    std::vector<double> fan_cos(sings.size(), 0.0), fan_footprint(sings.size(), 0.0);
    for (size_t k = 0; k < sings.size(); ++k) {
        // Triangles the field removed (breaking rotation cycles, next to cones) are holes in every image alike.
        for (int64_t t : around(sings[k])) deep[k] = deep[k] && t >= 0 && (first[size_t(t)] || !eligible[size_t(t)]);
        int n = 0;
        for (int64_t t : atlas.vertex_fan(sings[k].image, sings[k].u, sings[k].r))
            if (t >= 0)
                fan_cos[k] += facing_cos(atlas, uint32_t(t)), ++n,
                    fan_footprint[k] = std::max(fan_footprint[k], double(atlas.triangle_footprint[size_t(t)]));
        if (n > 0) fan_cos[k] /= n;
    }
    for (const SurfaceSingularity& surface : field.singularities) {
        // Its copies: image singularities of its index within 3 pixels (the field merges within 2).
        int64_t best = -1;
        bool reached = false;
        for (size_t k = 0; k < sings.size(); ++k) {
            if (sings[k].index_quarters != surface.index_quarters || fan_footprint[k] == 0.0 ||
                (sings[k].position - surface.position).norm() > 3.0 * fan_footprint[k])
                continue;
            reached = reached || deep[k];
            if (best < 0 || fan_cos[k] > fan_cos[size_t(best)]) best = int64_t(k);
        }
        if (reached || best < 0) continue;
        for (int64_t t : around(sings[size_t(best)]))
            if (t >= 0 && eligible[size_t(t)] && !seed[size_t(t)]) seed[size_t(t)] = 1, ++st.seeds_singular;
    }
    if (st.seeds_singular > 0) first = grow_rings(atlas, eligible, seed, options.margin);

    // (b) Margins.
    for (size_t t = 0; t < nt; ++t) st.margin += first[t] && !seed[t];

    // (c) Every triangle (kept or not) that the others' first selection leaves uncovered somewhere: kept, with
    // rings around it. Rings around the kept ones are what guarantees the overlap bands at their borders.
    const auto pattern = sample_pattern(options.samples);
    std::vector<uint8_t> uncovered(nt, 0);
    tbb::parallel_for(tbb::blocked_range<size_t>(0, nt, 1024), [&](const tbb::blocked_range<size_t>& range) {
        std::vector<Vec2> samples;
        std::vector<int> covering;
        for (size_t t = range.begin(); t != range.end(); ++t) {
            if (!eligible[t]) continue;
            count_covering(atlas, first, pattern, uint32_t(t), samples, covering);
            uncovered[t] = *std::min_element(covering.begin(), covering.end()) == 0;
        }
    });
    for (size_t t = 0; t < nt; ++t) st.uncovered += uncovered[t] && !first[t];
    out.kept = grow_rings(atlas, eligible, uncovered, options.margin);
    for (size_t t = 0; t < nt; ++t) {
        st.uncovered_margin += out.kept[t] && !uncovered[t] && !first[t];
        out.kept[t] |= first[t];
        st.kept += out.kept[t];
    }
    out.all_kept = st.kept == st.eligible;
    out.singularity_pinned.assign(sings.size(), 1);
    for (size_t k = 0; k < sings.size(); ++k)
        for (int64_t t : atlas.vertex_fan(sings[k].image, sings[k].u, sings[k].r))
            if (t >= 0 && eligible[size_t(t)] && !out.kept[size_t(t)]) out.singularity_pinned[k] = 0;

    // Eq. (9) over the kept triangles: N(s) = 1 + the kept partners covering sample s.
    out.energy_weight.assign(nt, 0.0f);
    tbb::parallel_for(tbb::blocked_range<size_t>(0, nt, 1024), [&](const tbb::blocked_range<size_t>& range) {
        std::vector<Vec2> samples;
        std::vector<int> covering;
        for (size_t t = range.begin(); t != range.end(); ++t) {
            if (!out.kept[t]) continue;
            count_covering(atlas, out.kept, pattern, uint32_t(t), samples, covering);
            double sum = 0.0;
            for (int n : covering) sum += 1.0 / (1 + n);
            out.energy_weight[t] = float(atlas.triangle_area[t] * sum / double(samples.size()));
        }
    });
    st.seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
    return out;
}

}  // namespace rangequad
