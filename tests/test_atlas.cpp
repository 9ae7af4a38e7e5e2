// The atlas against analytic truth: triangles on the sphere, coverage counted once by the Eq. (9) weights,
// the overlap relation's symmetry and completeness, thin walls kept apart, faces pruned by view angle, the
// closure, determinism, option checks, and the grid queries.
#include <gtest/gtest.h>

#include <sys/resource.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <set>

#include <tbb/global_control.h>

#include "rangequad/acquire/acquire.h"
#include "rangequad/atlas/atlas.h"
#include "rangequad/core/error.h"
#include "rangequad/scene/csg_source.h"
#include "rangequad/scene/scene_file.h"

using namespace rangequad;

namespace {

constexpr double kPi = 3.14159265358979323846;
using V2 = Eigen::Vector2d;
// atlas.h: an overlap area is positive above 1e-6 of a grid triangle's pixel area (1/2).
constexpr double kPositiveAreaPx = 0.5e-6;

Mat4 translation(const Vec3& t) {
    Mat4 m = Mat4::Identity();
    m.topRightCorner<3, 1>() = t;
    return m;
}

RangeImageSet render(SdfNodePtr root, int resolution) {
    CsgSource src(std::move(root), "test");
    AcquisitionOptions o;
    o.resolution = resolution;
    return acquire_range_images(src, o);
}

Vec3 d(const Vec3f& v) { return v.cast<double>(); }
Vec3 centroid(const Atlas& a, uint32_t t) {
    return (d(a.triangle_corners[t][0]) + d(a.triangle_corners[t][1]) + d(a.triangle_corners[t][2])) / 3.0;
}
bool lists(const Atlas& a, uint32_t t, uint32_t o) {
    for (uint32_t k = a.overlap_offset[t]; k < a.overlap_offset[t + 1]; ++k)
        if (a.overlaps[k].other == o) return true;
    return false;
}
V2 project(const Atlas& a, uint32_t image, const Vec3& x) {
    double u, v, depth;
    a.images[image].camera.project(x, u, v, depth);
    return V2(u, v);
}
double orient(const V2& a, const V2& b, const V2& c) { return (b - a).x() * (c - a).y() - (b - a).y() * (c - a).x(); }
bool inside(const std::array<V2, 3>& t, const V2& p) {
    const double s = orient(t[0], t[1], t[2]) > 0 ? 1.0 : -1.0;
    return s * orient(t[0], t[1], p) >= 0 && s * orient(t[1], t[2], p) >= 0 && s * orient(t[2], t[0], p) >= 0;
}
std::array<V2, 3> pixel_triangle(const Atlas& a, uint32_t t) {
    std::array<V2, 3> p;
    for (int c = 0; c < 3; ++c) {
        const auto q = a.corner_pixel(t, c);
        p[size_t(c)] = V2(q[0], q[1]);
    }
    return p;
}
std::array<V2, 3> projected_triangle(const Atlas& a, uint32_t image, uint32_t t) {
    std::array<V2, 3> p;
    for (int c = 0; c < 3; ++c) p[size_t(c)] = project(a, image, d(a.triangle_corners[t][size_t(c)]));
    return p;
}

// Area of the intersection of convex polygons, by clipping against half-planes (the test's own code,
// kept apart from the library's clipper).
double intersection_area(std::vector<V2> poly, const std::vector<std::array<V2, 3>>& triangles) {
    for (auto t : triangles) {
        if (orient(t[0], t[1], t[2]) < 0) std::swap(t[1], t[2]);
        for (int e = 0; e < 3; ++e) {
            const V2 a = t[size_t(e)], b = t[size_t((e + 1) % 3)];
            std::vector<V2> next;
            for (size_t i = 0; i < poly.size(); ++i) {
                const V2 p = poly[i], q = poly[(i + 1) % poly.size()];
                const double sp = orient(a, b, p), sq = orient(a, b, q);
                if (sp >= 0) next.push_back(p);
                if ((sp >= 0) != (sq >= 0)) next.push_back(p + sp / (sp - sq) * (q - p));
            }
            poly = next;
        }
    }
    double area = 0;
    for (size_t i = 0; i < poly.size(); ++i) {
        const V2 p = poly[i], q = poly[(i + 1) % poly.size()];
        area += 0.5 * (p.x() * q.y() - q.x() * p.y());
    }
    return std::abs(area);
}

// Distance of the centroids to each other's planes, the larger (the documented epsilon_d measure).
double plane_distance(const Atlas& a, uint32_t t, uint32_t o) {
    const Vec3 ct = centroid(a, t), co = centroid(a, o);
    return std::max(std::abs(d(a.triangle_normal[t]).dot(co - ct)), std::abs(d(a.triangle_normal[o]).dot(ct - co)));
}

// One sphere atlas shared by several tests (acquisition and build take a fraction of a second).
class AtlasSphere : public ::testing::Test {
protected:
    static void SetUpTestSuite() {
        set_ = new RangeImageSet(render(make_sphere(1.0), 48));
        atlas_ = new Atlas(build_atlas(*set_, options_));
    }
    static void TearDownTestSuite() {
        delete atlas_;
        delete set_;
    }
    static double spacing() { return set_->views[0].camera.pixel_spacing; }
    static inline AtlasOptions options_{};
    static inline RangeImageSet* set_ = nullptr;
    static inline Atlas* atlas_ = nullptr;
};

}  // namespace

TEST_F(AtlasSphere, TrianglesLieOnTheSphereAndFaceOutward) {
    const Atlas& a = *atlas_;
    ASSERT_GT(a.triangle_count(), 10000u);
    // Each view sees the sphere as one entry and one exit layer; the exit layer faces away (its samples are
    // the opposite view's entry samples), so only the 26 entry layers remain.
    ASSERT_EQ(a.images.size(), 26u);
    for (const auto& img : a.images) EXPECT_EQ(img.layer, 0);
    EXPECT_GT(a.stats.dropped_back_facing, 10000u);
    EXPECT_GT(a.stats.dropped_grazing, 1000u);
    const double tol = 1e-4 * 2.0 * std::sqrt(3.0);
    double mean_angle = 0;
    // An inscribed triangle's normal points at its circumcentre, off the centroid for the stretched, obtuse
    // triangles near the rim of the view angle: a few degrees at worst, much less on average.
    const double cos5 = std::cos(5.0 * kPi / 180), cos_view = std::cos(options_.max_view_angle_deg * kPi / 180);
    for (uint32_t t = 0; t < a.triangle_count(); ++t) {
        const Vec3 radial = centroid(a, t).normalized();
        for (const auto& x : a.triangle_corners[t]) ASSERT_NEAR(d(x).norm(), 1.0, tol);
        ASSERT_GT(d(a.triangle_normal[t]).dot(radial), cos5) << t;
        mean_angle += std::acos(std::min(1.0, d(a.triangle_normal[t]).dot(radial))) * 180 / kPi;
        // The view-angle pruning, against the analytic normal (with a degree for the chord).
        const Vec3 to_camera = -a.images[a.triangle_image[t]].camera.forward();
        ASSERT_GT(radial.dot(to_camera), std::cos((options_.max_view_angle_deg + 1.0) * kPi / 180));
        ASSERT_GT(d(a.triangle_normal[t]).dot(to_camera), cos_view - 1e-6);
        // Edges: on a sphere seen within the view angle an axis edge spans at most spacing / cos(angle + 1 deg); the
        // diagonal sqrt 2 times that.
        for (int c = 0; c < 3; ++c) {
            const auto p = a.corner_pixel(t, c), q = a.corner_pixel(t, (c + 1) % 3);
            const double px = std::hypot(p[0] - q[0], p[1] - q[1]);
            const double len = (d(a.triangle_corners[t][size_t(c)]) - d(a.triangle_corners[t][size_t((c + 1) % 3)])).norm();
            ASSERT_LT(len, px * spacing() / std::cos((options_.max_view_angle_deg + 1.0) * kPi / 180)) << t;
        }
        EXPECT_NEAR(a.triangle_area[t],
                    0.5 * (d(a.triangle_corners[t][1]) - d(a.triangle_corners[t][0]))
                              .cross(d(a.triangle_corners[t][2]) - d(a.triangle_corners[t][0]))
                              .norm(),
                    1e-9);
        EXPECT_FLOAT_EQ(a.triangle_footprint[t], float(spacing()));
    }
    EXPECT_LT(mean_angle / double(a.triangle_count()), 1.0);
}

TEST_F(AtlasSphere, EnergyWeightsCountEveryPointOnce) {
    const Atlas& a = *atlas_;
    ASSERT_EQ(a.energy_weight.size(), a.triangle_count());
    double weighted = 0, plain = 0;
    for (uint32_t t = 0; t < a.triangle_count(); ++t) {
        weighted += a.energy_weight[t];
        plain += a.triangle_area[t];
        ASSERT_GT(a.energy_weight[t], 0.0f);
        ASSERT_LE(a.energy_weight[t], a.triangle_area[t] * (1 + 1e-6));
    }
    // Eq. (9): coverage counted once is the sphere's area.
    EXPECT_NEAR(weighted, 4 * kPi, 0.03 * 4 * kPi);
    // Unweighted, every view contributes its cap of normals within the view angle: 2 pi (1 - cos angle) each.
    const double cap = 2 * kPi * (1 - std::cos(options_.max_view_angle_deg * kPi / 180));
    EXPECT_NEAR(plain, 26 * cap, 0.04 * 26 * cap);
}

TEST_F(AtlasSphere, OverlapsAreSymmetricAndWellFormed) {
    const Atlas& a = *atlas_;
    ASSERT_EQ(a.overlap_offset.size(), a.triangle_count() + 1);
    ASSERT_EQ(a.overlap_offset.back(), a.overlaps.size());
    EXPECT_EQ(a.stats.overlap_pairs * 2, a.overlaps.size());
    for (uint32_t t = 0; t < a.triangle_count(); ++t)
        for (uint32_t k = a.overlap_offset[t]; k < a.overlap_offset[t + 1]; ++k) {
            const Overlap& o = a.overlaps[k];
            if (k > a.overlap_offset[t]) ASSERT_LT(a.overlaps[k - 1].other, o.other);
            ASSERT_NE(a.triangle_image[o.other], a.triangle_image[t]);
            ASSERT_TRUE(lists(a, o.other, t)) << t << " " << o.other;
            ASSERT_GT(o.area_ratio, 0.0f);
            ASSERT_LE(o.area_ratio, 1.0f + 1e-5f);
            float s1 = 0, s2 = 0;
            for (int m = 0; m < 3; ++m) {
                ASSERT_GE(o.barycenter_self[size_t(m)], 0.0f);
                ASSERT_LE(o.barycenter_self[size_t(m)], 1.0f);
                ASSERT_GE(o.barycenter_other[size_t(m)], 0.0f);
                ASSERT_LE(o.barycenter_other[size_t(m)], 1.0f);
                s1 += o.barycenter_self[size_t(m)];
                s2 += o.barycenter_other[size_t(m)];
            }
            ASSERT_NEAR(s1, 1.0f, 1e-5f);
            ASSERT_NEAR(s2, 1.0f, 1e-5f);
            Vec3 x = Vec3::Zero(), y = Vec3::Zero();
            for (int m = 0; m < 3; ++m) {
                x += o.barycenter_self[size_t(m)] * d(a.triangle_corners[t][size_t(m)]);
                y += o.barycenter_other[size_t(m)] * d(a.triangle_corners[o.other][size_t(m)]);
            }
            ASSERT_LT((x - y).norm(), spacing()) << t << " " << o.other;
            ASSERT_NEAR(x.norm(), 1.0, 0.05 * spacing());  // chords sag below the sphere
            // The overlap's barycenter lies in T_i and in the projection of T_j (in T_i's image).
            V2 c = V2::Zero();
            const auto pt = pixel_triangle(a, t);
            for (int m = 0; m < 3; ++m) c += double(o.barycenter_self[size_t(m)]) * pt[size_t(m)];
            const auto pj = projected_triangle(a, a.triangle_image[t], o.other);
            V2 cj = (pj[0] + pj[1] + pj[2]) / 3.0;
            ASSERT_TRUE(inside(pj, c + 1e-4 * (cj - c))) << t << " " << o.other;
        }
}

TEST_F(AtlasSphere, InteriorTrianglesOverlapEveryImageCoveringThem) {
    const Atlas& a = *atlas_;
    size_t checked = 0;
    for (uint32_t t = 0; t < a.triangle_count(); ++t) {
        const TriangleRef ref = a.triangle_ref(t);
        // Away from its own image's boundary: every triangle within two cells exists.
        bool interior = true;
        for (int dr = -2; dr <= 2 && interior; ++dr)
            for (int du = -2; du <= 2 && interior; ++du)
                for (int h = 0; h < 2; ++h) interior = interior && a.triangle_at(ref.image, ref.u + du, ref.r + dr, h) >= 0;
        if (!interior) continue;
        const Vec3 c = centroid(a, t);
        for (uint32_t j = 0; j < a.images.size(); ++j) {
            if (j == ref.image) continue;
            // The triangle of image j at the centroid's pixel, if it is on this side of the sphere.
            const V2 p = project(a, j, c);
            const int u = int(std::floor(p.x())), r = int(std::floor(p.y()));
            const int h = (p.x() - u) + (p.y() - r) < 1.0 ? 0 : 1;
            const int64_t tj = a.triangle_at(j, u, r, h);
            if (tj < 0 || (centroid(a, uint32_t(tj)) - c).norm() > 2 * spacing()) continue;
            // T must list the triangle of image j under its centroid (or one beside it, should the centroid
            // project onto an edge of j's grid).
            bool found = false;
            for (uint32_t k = a.overlap_offset[t]; k < a.overlap_offset[t + 1] && !found; ++k) {
                const uint32_t o = a.overlaps[k].other;
                found = a.triangle_image[o] == j && inside(pixel_triangle(a, o), p);
            }
            ASSERT_TRUE(found) << "triangle " << t << " image " << j;
            ++checked;
        }
    }
    EXPECT_GT(checked, 50000u);
}

TEST_F(AtlasSphere, EdgeNeighboursShareExactlyTheEdgesCornerPixels) {
    const Atlas& a = *atlas_;
    size_t shared = 0, open = 0;
    for (uint32_t t = 0; t < a.triangle_count(); ++t) {
        const TriangleRef ref = a.triangle_ref(t);
        ASSERT_EQ(a.triangle_at(ref.image, ref.u, ref.r, ref.half), int64_t(t));
        const AtlasImage& img = a.images[ref.image];
        for (int c = 0; c < 3; ++c) {
            const auto p = a.corner_pixel(t, c);
            ASSERT_EQ(img.vertex_position[img.vertex_index(p[0], p[1])], a.triangle_corners[t][size_t(c)]);
        }
        const auto nb = a.edge_neighbors(t);
        for (int e = 0; e < 3; ++e) {
            const auto p = a.corner_pixel(t, e), q = a.corner_pixel(t, (e + 1) % 3);
            // Every same-image triangle nearby, by brute force: those holding both pixels of edge e.
            std::vector<int64_t> holders;
            for (int dr = -1; dr <= 1; ++dr)
                for (int du = -1; du <= 1; ++du)
                    for (int h = 0; h < 2; ++h) {
                        const int64_t o = a.triangle_at(ref.image, ref.u + du, ref.r + dr, h);
                        if (o < 0 || o == int64_t(t)) continue;
                        int hits = 0;
                        for (int k = 0; k < 3; ++k) {
                            const auto x = a.corner_pixel(uint32_t(o), k);
                            hits += (x == p) + (x == q);
                        }
                        if (hits == 2) holders.push_back(o);
                    }
            ASSERT_LE(holders.size(), 1u);
            if (holders.empty()) {
                ASSERT_EQ(nb[size_t(e)], -1);
                ++open;
                continue;
            }
            ASSERT_EQ(nb[size_t(e)], holders[0]) << t << " edge " << e;
            // The two triangles lie on opposite sides of the edge: their third corners differ.
            ASSERT_NE(a.corner_pixel(uint32_t(holders[0]), 0), a.corner_pixel(t, (e + 2) % 3));
            ++shared;
        }
    }
    EXPECT_GT(shared, open);
    EXPECT_GT(open, 0u);
}

TEST(AtlasSilhouette, NoTriangleBridgesASphereAndThePlateBehindIt) {
    const Vec3 centre(0, 0, 0.8);
    const Vec3 plate(2.0, 2.0, 0.2);
    const RangeImageSet set =
        render(make_union({make_transform(make_sphere(0.4), translation(centre)), make_box(plate)}), 28);
    AtlasOptions o;
    o.max_view_angle_deg = 89.0;  // keep grazing triangles too: the ones next to silhouettes
    const Atlas a = build_atlas(set, o);
    EXPECT_GT(a.stats.dropped_stretched, 100u);
    const double tol = 1e-4 * 3.0;
    auto on_sphere = [&](const Vec3& x) { return std::abs((x - centre).norm() - 0.4) < tol; };
    auto on_plate = [&](const Vec3& x) {
        const Vec3 q = x.cwiseAbs() - plate / 2;
        return std::abs(std::max({q.x(), q.y(), q.z()})) < tol && (q.array() <= tol).all();
    };
    size_t sphere = 0;
    for (uint32_t t = 0; t < a.triangle_count(); ++t) {
        int s = 0, p = 0;
        for (const auto& x : a.triangle_corners[t]) {
            s += on_sphere(d(x));
            p += on_plate(d(x));
        }
        ASSERT_TRUE(s == 3 || p == 3) << t;
        sphere += s == 3;
    }
    EXPECT_GT(sphere, 500u);
}

TEST(AtlasThinWall, TopAndBottomFacesNeverOverlap) {
    const int res = 30;
    const double spacing = 2.0 * 1.1 / (res - 1);
    const double thickness = 3 * spacing;  // more than epsilon_d = 1 footprint
    const RangeImageSet set = render(make_box(Vec3(2.0, 2.0, thickness)), res);
    const AtlasOptions o;
    const Atlas a = build_atlas(set, o);
    std::vector<int> face(a.triangle_count(), 0);  // +1 top, -1 bottom, 0 else
    size_t top = 0, bottom = 0;
    for (uint32_t t = 0; t < a.triangle_count(); ++t) {
        int up = 0, down = 0;
        for (const auto& x : a.triangle_corners[t]) {
            up += std::abs(x.z() - thickness / 2) < 1e-5;
            down += std::abs(x.z() + thickness / 2) < 1e-5;
        }
        face[t] = up == 3 ? 1 : down == 3 ? -1 : 0;
        top += up == 3;
        bottom += down == 3;
    }
    EXPECT_GT(top, 1000u);
    EXPECT_GT(bottom, 1000u);
    const double cos_n = std::cos(o.epsilon_n_deg * kPi / 180);
    size_t pairs = 0;
    for (uint32_t t = 0; t < a.triangle_count(); ++t)
        for (uint32_t k = a.overlap_offset[t]; k < a.overlap_offset[t + 1]; ++k) {
            const Overlap& ov = a.overlaps[k];
            ASSERT_FALSE(face[t] != 0 && face[t] == -face[ov.other]) << t << " " << ov.other;
            ASSERT_LT((centroid(a, t) - centroid(a, ov.other)).norm(), 3 * spacing);
            if (!ov.from_closure) ASSERT_GT(d(a.triangle_normal[t]).dot(d(a.triangle_normal[ov.other])), cos_n);
            pairs += face[t] == 1 && face[ov.other] == 1;
        }
    EXPECT_GT(pairs, 1000u);  // the top face does overlap itself across views
}

TEST(AtlasBox, FacesGetTrianglesOnlyWithinTheViewAngle) {
    const Vec3 size(1.6, 1.2, 1.0);
    const RangeImageSet set = render(make_box(size), 32);
    AtlasOptions o;
    o.max_view_angle_deg = 50.0;  // corner views (54.7 degrees from every face) keep no face
    const Atlas a = build_atlas(set, o);
    // Per image and face (axis k, sign s): triangles with all corners on the face.
    std::vector<std::array<size_t, 6>> count(a.images.size(), std::array<size_t, 6>{});
    for (uint32_t t = 0; t < a.triangle_count(); ++t)
        for (int f = 0; f < 6; ++f) {
            const int k = f / 2;
            const double s = f % 2 ? -1.0 : 1.0;
            bool all = true;
            for (const auto& x : a.triangle_corners[t]) all = all && std::abs(x[k] - s * size[k] / 2) < 1e-5;
            count[a.triangle_image[t]][size_t(f)] += all;
        }
    for (uint32_t i = 0; i < a.images.size(); ++i) {
        const Vec3 to_camera = -a.images[i].camera.forward();
        for (int f = 0; f < 6; ++f) {
            Vec3 n = Vec3::Zero();
            n[f / 2] = f % 2 ? -1.0 : 1.0;
            const double angle = std::acos(std::clamp(n.dot(to_camera), -1.0, 1.0)) * 180 / kPi;
            if (angle < o.max_view_angle_deg - 1) EXPECT_GT(count[i][size_t(f)], 50u) << i << " " << f;
            if (angle > o.max_view_angle_deg + 1) EXPECT_EQ(count[i][size_t(f)], 0u) << i << " " << f;
        }
    }
    // Every pair found by the thresholds respects them.
    const double cos_n = std::cos(o.epsilon_n_deg * kPi / 180);
    size_t checked = 0;
    for (uint32_t t = 0; t < a.triangle_count(); ++t)
        for (uint32_t k = a.overlap_offset[t]; k < a.overlap_offset[t + 1]; ++k) {
            const Overlap& ov = a.overlaps[k];
            if (ov.from_closure) continue;
            ASSERT_GT(d(a.triangle_normal[t]).dot(d(a.triangle_normal[ov.other])), cos_n);
            ASSERT_LT(plane_distance(a, t, ov.other),
                      o.epsilon_d * std::max(a.triangle_footprint[t], a.triangle_footprint[ov.other]));
            ++checked;
        }
    EXPECT_GT(checked, 1000u);
}

TEST(AtlasClosure, AddsPairsWhoseOverlapsIntersectInACommonPartner) {
    const RangeImageSet set = render(make_sphere(1.0), 32);
    AtlasOptions o;
    // A plane-distance threshold of 2% of a pixel: on the sphere the centroid of a neighbour sits off a
    // triangle's plane by up to a few % of a pixel, so the thresholds miss some pairs the closure restores.
    o.epsilon_d = 0.02;
    const Atlas a = build_atlas(set, o);
    ASSERT_GT(a.stats.closure_pairs, 0u);
    EXPECT_GE(a.stats.closure_passes_run, 1);
    size_t closure_entries = 0;
    for (uint32_t t = 0; t < a.triangle_count(); ++t)
        for (uint32_t k = a.overlap_offset[t]; k < a.overlap_offset[t + 1]; ++k) {
            const Overlap& ov = a.overlaps[k];
            if (!ov.from_closure) continue;
            ++closure_entries;
            if (t > ov.other) continue;
            ASSERT_NE(a.triangle_image[t], a.triangle_image[ov.other]);
            // Some common partner T0 in which the two overlap polygons intersect with positive area.
            bool witnessed = false;
            for (uint32_t m = a.overlap_offset[t]; m < a.overlap_offset[t + 1] && !witnessed; ++m) {
                const uint32_t t0 = a.overlaps[m].other;
                if (!lists(a, ov.other, t0)) continue;
                const uint32_t i0 = a.triangle_image[t0];
                const auto p0 = pixel_triangle(a, t0);
                const double area = intersection_area({p0[0], p0[1], p0[2]},
                                                      {projected_triangle(a, i0, t), projected_triangle(a, i0, ov.other)});
                witnessed = area > 0.99 * kPositiveAreaPx;
            }
            ASSERT_TRUE(witnessed) << t << " " << ov.other;
            // And the pair's own figures: positive area of the one projected into the other.
            const auto pt = pixel_triangle(a, t);
            EXPECT_GT(intersection_area({pt[0], pt[1], pt[2]}, {projected_triangle(a, a.triangle_image[t], ov.other)}), 0.0);
        }
    EXPECT_EQ(closure_entries, 2 * a.stats.closure_pairs);
    // Without the closure the same thresholds give fewer pairs.
    o.closure_passes = 0;
    const Atlas open = build_atlas(set, o);
    EXPECT_EQ(open.stats.closure_pairs, 0u);
    EXPECT_EQ(open.stats.overlap_pairs + a.stats.closure_pairs, a.stats.overlap_pairs);
}

// The closure's first pass against a plain reference: every pair of partners of every T0, membership by a
// linear scan, areas by the test's own clipper. The library only looks for witnesses T0 of the pairs the
// overlap search collected (positive overlap both ways, thresholds failed); it must find exactly these pairs.
TEST(AtlasClosure, FirstPassFindsTheSamePairsAsAPlainReference) {
    const RangeImageSet set = render(make_sphere(1.0), 32);
    AtlasOptions o;
    o.epsilon_d = 0.02;  // as above: the thresholds miss pairs the closure restores
    o.closure_passes = 0;
    const Atlas open = build_atlas(set, o);
    o.closure_passes = 1;
    const Atlas closed = build_atlas(set, o);
    std::set<std::pair<uint32_t, uint32_t>> seen;  // candidates, each judged once
    std::vector<std::pair<uint32_t, uint32_t>> expected;
    size_t expected_rejected = 0;
    for (uint32_t t0 = 0; t0 < open.triangle_count(); ++t0) {
        const uint32_t i0 = open.triangle_image[t0];
        const auto p0 = pixel_triangle(open, t0);
        for (uint32_t i = open.overlap_offset[t0]; i < open.overlap_offset[t0 + 1]; ++i)
            for (uint32_t j = i + 1; j < open.overlap_offset[t0 + 1]; ++j) {
                const uint32_t t = open.overlaps[i].other, t2 = open.overlaps[j].other;
                if (open.triangle_image[t] == open.triangle_image[t2] || lists(open, t, t2)) continue;
                const double area0 = intersection_area({p0[0], p0[1], p0[2]},
                                                       {projected_triangle(open, i0, t), projected_triangle(open, i0, t2)});
                if (!(area0 > kPositiveAreaPx) || !seen.insert({t, t2}).second) continue;
                const auto pt = pixel_triangle(open, t), pt2 = pixel_triangle(open, t2);
                const bool own =
                    intersection_area({pt[0], pt[1], pt[2]}, {projected_triangle(open, open.triangle_image[t], t2)}) > kPositiveAreaPx &&
                    intersection_area({pt2[0], pt2[1], pt2[2]}, {projected_triangle(open, open.triangle_image[t2], t)}) > kPositiveAreaPx;
                if (own) expected.push_back({t, t2});
                else ++expected_rejected;
            }
    }
    std::sort(expected.begin(), expected.end());
    std::vector<std::pair<uint32_t, uint32_t>> found;
    for (uint32_t t = 0; t < closed.triangle_count(); ++t)
        for (uint32_t k = closed.overlap_offset[t]; k < closed.overlap_offset[t + 1]; ++k)
            if (closed.overlaps[k].from_closure && t < closed.overlaps[k].other) found.push_back({t, closed.overlaps[k].other});
    ASSERT_GT(expected.size(), 0u);
    EXPECT_EQ(found, expected);
    EXPECT_EQ(closed.stats.closure_pairs, expected.size());
    // The reference also meets candidates whose own overlap has zero area; the library's first pass only
    // considers pairs that overlap with positive area in both images (collected by the overlap search), so
    // it never measures those for nothing.
    EXPECT_GT(expected_rejected, 0u);
    EXPECT_EQ(closed.stats.closure_rejected_zero_area, 0u);
}

// All passes against the plain reference iterated: each pass examines every pair of partners of every T0
// in the relation as it stands at the start of the pass, and adds the pairs that overlap in their own
// images. The library's first pass works from the overlap search's candidates, the later ones from the T0
// whose lists grew; the relation after three passes must be the reference's.
TEST(AtlasClosure, EveryPassAddsThePairsOfThePlainReference) {
    const RangeImageSet set = render(make_sphere(1.0), 32);
    AtlasOptions o;
    o.epsilon_d = 0.02;
    o.closure_passes = 0;
    const Atlas open = build_atlas(set, o);
    o.closure_passes = 3;
    const Atlas closed = build_atlas(set, o);
    const uint32_t n = uint32_t(open.triangle_count());
    std::vector<std::set<uint32_t>> rel(n);
    for (uint32_t t = 0; t < n; ++t)
        for (uint32_t k = open.overlap_offset[t]; k < open.overlap_offset[t + 1]; ++k) rel[t].insert(open.overlaps[k].other);
    auto own_overlap = [&](uint32_t t, uint32_t t2) {
        const auto pt = pixel_triangle(open, t), pt2 = pixel_triangle(open, t2);
        return intersection_area({pt[0], pt[1], pt[2]}, {projected_triangle(open, open.triangle_image[t], t2)}) > kPositiveAreaPx &&
               intersection_area({pt2[0], pt2[1], pt2[2]}, {projected_triangle(open, open.triangle_image[t2], t)}) > kPositiveAreaPx;
    };
    std::set<std::pair<uint32_t, uint32_t>> added, rejected;
    std::vector<size_t> added_per_pass;
    for (int pass = 0; pass < 3; ++pass) {
        std::set<std::pair<uint32_t, uint32_t>> now;
        for (uint32_t t0 = 0; t0 < n; ++t0) {
            const uint32_t i0 = open.triangle_image[t0];
            const auto p0 = pixel_triangle(open, t0);
            const std::vector<uint32_t> partners(rel[t0].begin(), rel[t0].end());
            for (size_t i = 0; i < partners.size(); ++i)
                for (size_t j = i + 1; j < partners.size(); ++j) {
                    const uint32_t t = partners[i], t2 = partners[j];
                    if (open.triangle_image[t] == open.triangle_image[t2] || rel[t].count(t2) || now.count({t, t2}) ||
                        rejected.count({t, t2}))
                        continue;
                    if (!(intersection_area({p0[0], p0[1], p0[2]},
                                            {projected_triangle(open, i0, t), projected_triangle(open, i0, t2)}) > kPositiveAreaPx))
                        continue;
                    if (own_overlap(t, t2)) now.insert({t, t2});
                    else rejected.insert({t, t2});
                }
        }
        added_per_pass.push_back(now.size());
        for (const auto& [t, t2] : now) rel[t].insert(t2), rel[t2].insert(t), added.insert({t, t2});
        if (now.empty()) break;
    }
    ASSERT_GE(added_per_pass.size(), 2u);
    EXPECT_GT(added_per_pass[1], 0u);  // the later passes have work to do on this scene
    std::set<std::pair<uint32_t, uint32_t>> found;
    for (uint32_t t = 0; t < n; ++t)
        for (uint32_t k = closed.overlap_offset[t]; k < closed.overlap_offset[t + 1]; ++k)
            if (closed.overlaps[k].from_closure && t < closed.overlaps[k].other) found.insert({t, closed.overlaps[k].other});
    EXPECT_EQ(found, added);
    EXPECT_EQ(closed.stats.closure_pairs, added.size());
}

TEST(AtlasDeterminism, SameArraysWithOneAndTwoThreads) {
    const RangeImageSet set = render(
        make_difference({make_box(Vec3(2, 1.4, 1)), make_transform(make_sphere(0.6), translation(Vec3(0.5, 0, 0.5)))}), 24);
    Atlas one, two;
    {
        tbb::global_control c(tbb::global_control::max_allowed_parallelism, 1);
        one = build_atlas(set);
    }
    {
        tbb::global_control c(tbb::global_control::max_allowed_parallelism, 2);
        two = build_atlas(set);
    }
    ASSERT_GT(one.overlaps.size(), 1000u);
    EXPECT_EQ(one.triangle_image, two.triangle_image);
    EXPECT_TRUE(one.triangle_corners == two.triangle_corners);
    EXPECT_TRUE(one.triangle_normal == two.triangle_normal);
    EXPECT_EQ(one.triangle_area, two.triangle_area);
    EXPECT_EQ(one.overlap_offset, two.overlap_offset);
    EXPECT_EQ(one.energy_weight, two.energy_weight);
    ASSERT_EQ(one.overlaps.size(), two.overlaps.size());
    for (size_t k = 0; k < one.overlaps.size(); ++k) {
        const Overlap &x = one.overlaps[k], &y = two.overlaps[k];
        ASSERT_TRUE(x.other == y.other && x.area_ratio == y.area_ratio && x.barycenter_self == y.barycenter_self &&
                    x.barycenter_other == y.barycenter_other && x.from_closure == y.from_closure)
            << k;
    }
    EXPECT_EQ(one.stats.closure_pairs, two.stats.closure_pairs);
    EXPECT_EQ(one.stats.candidate_pairs, two.stats.candidate_pairs);
}

TEST(AtlasOptions, BadOptionsThrowNamingTheOption) {
    const RangeImageSet set = render(make_sphere(1.0), 12);
    auto expect_named = [&](AtlasOptions o, const std::string& name) {
        try {
            build_atlas(set, o);
            ADD_FAILURE() << name << " accepted";
        } catch (const InputError& e) {
            EXPECT_NE(std::string(e.what()).find(name), std::string::npos) << e.what();
        }
    };
    AtlasOptions o;
    o.max_view_angle_deg = -10;
    expect_named(o, "max_view_angle_deg");
    o = {};
    o.max_view_angle_deg = 120;
    expect_named(o, "max_view_angle_deg");
    o = {};
    o.max_edge_stretch = 0;
    expect_named(o, "max_edge_stretch");
    o = {};
    o.epsilon_d = -1;
    expect_named(o, "epsilon_d");
    o = {};
    o.epsilon_n_deg = std::nan("");
    expect_named(o, "epsilon_n_deg");
    o = {};
    o.closure_passes = -1;
    expect_named(o, "closure_passes");
    o = {};
    o.energy_weight_samples = 0;
    expect_named(o, "energy_weight_samples");
    EXPECT_NO_THROW(build_atlas(set, AtlasOptions{}));
    EXPECT_EQ(build_atlas(RangeImageSet{}).triangle_count(), 0u);
}

// Measurement, not a check: the bracket scene at 26 views x 200 (run with --gtest_also_run_disabled_tests).
TEST(AtlasMeasure, DISABLED_Bracket) {
    const SceneFile scene = read_scene_file(std::string(RQ_SCENES_DIR) + "/bracket.json");
    CsgSource src(scene.root, scene.name);
    AcquisitionOptions ao;
    ao.resolution = 200;
    const auto t0 = std::chrono::steady_clock::now();
    const RangeImageSet set = acquire_range_images(src, ao);
    const double acquire_s = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
    // The default view angle only: ru_maxrss is the process's peak so far, so a second configuration run
    // after the first would report the larger of the two, not its own.
    for (const double max_view_angle : {AtlasOptions{}.max_view_angle_deg}) {
    AtlasOptions options;
    options.max_view_angle_deg = max_view_angle;
    const auto t1 = std::chrono::steady_clock::now();
    const Atlas a = build_atlas(set, options);
    const double atlas_s = std::chrono::duration<double>(std::chrono::steady_clock::now() - t1).count();
    rusage ru{};
    getrusage(RUSAGE_SELF, &ru);
    const auto& s = a.stats;
    std::printf("bracket 26 x 200, max_view_angle %.0f: samples %zu, images %zu, triangles %zu (dropped: grazing %zu, stretched %zu, "
                "back-facing %zu)\n",
                max_view_angle, set.sample_count(), a.images.size(), a.triangle_count(), s.dropped_grazing, s.dropped_stretched,
                s.dropped_back_facing);
    std::printf("candidates %zu, overlap pairs %zu, mean partners %.2f, closure pairs %zu (rejected %zu, passes %d)\n",
                s.candidate_pairs, s.overlap_pairs, double(a.overlaps.size()) / double(a.triangle_count()),
                s.closure_pairs, s.closure_rejected_zero_area, s.closure_passes_run);
    std::printf("seconds: acquire %.2f | atlas %.2f = triangulation %.2f + overlaps %.2f + closure %.2f + weights "
                "%.2f; peak RSS %.0f MB\n",
                acquire_s, atlas_s, s.seconds_triangulation, s.seconds_overlaps, s.seconds_closure, s.seconds_weights,
                ru.ru_maxrss / 1024.0);
    }
}
