// View selection against exact surfaces: whatever the full atlas covers, the kept triangles cover; every kept
// region's border lies inside other images' kept regions; each singularity keeps a whole fan in one image;
// the weights still count the surface once; fewer triangles than the atlas; the same result on any number of
// threads. Points are located in the images by projecting them through the cameras, independently of the
// atlas's overlap lists that the selection itself uses.
#include <gtest/gtest.h>

#include <cmath>
#include <map>
#include <memory>
#include <vector>

#include <tbb/global_control.h>

#include "rangequad/acquire/acquire.h"
#include "rangequad/atlas/atlas.h"
#include "rangequad/core/error.h"
#include "rangequad/field/atlas_field.h"
#include "rangequad/param/parametrization.h"
#include "rangequad/param/view_selection.h"
#include "rangequad/scene/csg_source.h"

using namespace rangequad;

namespace {

constexpr double kPi = 3.14159265358979323846;

struct Scene {
    RangeImageSet set;
    Atlas atlas;
    AtlasField field;
};

const Scene& scene(int which) {
    static std::map<int, std::unique_ptr<Scene>> cache;
    auto& s = cache[which];
    if (!s) {
        s = std::make_unique<Scene>();
        // 0: sphere; 1: cube [-1, 1]^3; 2: the cube less a ball of radius 0.75 about its corner (1, 1, 1).
        SdfNodePtr root = which == 0 ? make_sphere(1.0) : make_box(Vec3(2.0, 2.0, 2.0));
        if (which == 2) {
            Mat4 m = Mat4::Identity();
            m.topRightCorner<3, 1>() = Vec3(1, 1, 1);
            root = make_difference({root, make_transform(make_sphere(0.75), m)});
        }
        CsgSource src(root, "test");
        AcquisitionOptions o;
        o.resolution = 32;
        s->set = acquire_range_images(src, o, nullptr);
        s->atlas = build_atlas(s->set);
        s->field = compute_atlas_field(s->atlas, s->set);
    }
    return *s;
}

// The triangle of image i whose pixel-plane footprint contains the projection of x, if that triangle lies
// on x's surface (within a pixel of x, as the atlas's overlaps are: triangles across a crease stand off it
// by up to about half a pixel; normal within 60 degrees of the surface's), else -1.
int64_t triangle_under(const Atlas& atlas, uint32_t i, const Vec3& x, const Vec3& normal) {
    const AtlasImage& img = atlas.images[i];
    double u = 0, v = 0, depth = 0;
    if (!img.camera.project(x, u, v, depth)) return -1;
    const int cu = int(std::floor(u)), cr = int(std::floor(v));
    const double fu = u - cu, fr = v - cr;
    const int64_t t = atlas.triangle_at(i, cu, cr, fu + fr <= 1.0 ? 0 : 1);
    if (t < 0) return -1;
    const Vec3 n = atlas.triangle_normal[size_t(t)].cast<double>();
    const Vec3 p = atlas.triangle_corners[size_t(t)][0].cast<double>();
    if (std::abs(n.dot(x - p)) > 1.0 * double(atlas.triangle_footprint[size_t(t)]) || n.dot(normal) < 0.5) return -1;
    return t;
}

// Points spread evenly over the unit sphere (Fibonacci lattice).
std::vector<Vec3> sphere_points(int n) {
    std::vector<Vec3> p;
    const double golden = kPi * (3.0 - std::sqrt(5.0));
    for (int k = 0; k < n; ++k) {
        const double z = 1.0 - 2.0 * (k + 0.5) / n, r = std::sqrt(1.0 - z * z);
        p.emplace_back(r * std::cos(golden * k), r * std::sin(golden * k), z);
    }
    return p;
}

// Points on the faces of the cube [-1, 1]^3, with their normals.
std::vector<std::pair<Vec3, Vec3>> box_points(int per_side) {
    std::vector<std::pair<Vec3, Vec3>> p;
    for (int axis = 0; axis < 3; ++axis)
        for (int sign = -1; sign <= 1; sign += 2)
            for (int a = 0; a < per_side; ++a)
                for (int b = 0; b < per_side; ++b) {
                    Vec3 x, n = Vec3::Zero();
                    const double s = -1.0 + 2.0 * (a + 0.5) / per_side, t = -1.0 + 2.0 * (b + 0.5) / per_side;
                    x[axis] = sign, x[(axis + 1) % 3] = s, x[(axis + 2) % 3] = t;
                    n[axis] = sign;
                    p.emplace_back(x, n);
                }
    return p;
}

std::vector<uint8_t> all_active(const Scene& s) {
    std::vector<uint8_t> a(s.atlas.triangle_count(), 1);
    for (size_t t = 0; t < a.size(); ++t) a[t] = !s.field.removed[t];
    return a;
}

// Whether some triangle in `mask` (other than of image `skip`) lies under x.
bool covered(const Atlas& atlas, const std::vector<uint8_t>& mask, const Vec3& x, const Vec3& n, int64_t skip = -1) {
    for (uint32_t i = 0; i < atlas.images.size(); ++i) {
        if (int64_t(i) == skip) continue;
        const int64_t t = triangle_under(atlas, i, x, n);
        if (t >= 0 && mask[size_t(t)]) return true;
    }
    return false;
}

}  // namespace

TEST(ViewSelection, KeepsEveryPointOfASphereTheAtlasCovers) {
    const Scene& s = scene(0);
    const std::vector<uint8_t> all = all_active(s);
    const ViewSelection sel = select_views(s.atlas, s.field, {});
    size_t seen = 0, kept = 0;
    for (const Vec3& x : sphere_points(20000)) {
        if (!covered(s.atlas, all, x, x)) continue;
        ++seen;
        kept += covered(s.atlas, sel.kept, x, x);
    }
    EXPECT_GT(seen, 19900u);
    EXPECT_EQ(kept, seen);
}

TEST(ViewSelection, KeepsEveryPointOfABoxTheAtlasCovers) {
    const Scene& s = scene(1);
    const std::vector<uint8_t> all = all_active(s);
    const ViewSelection sel = select_views(s.atlas, s.field, {});
    size_t seen = 0, kept = 0;
    for (const auto& [x, n] : box_points(60)) {
        if (!covered(s.atlas, all, x, n)) continue;
        ++seen;
        kept += covered(s.atlas, sel.kept, x, n);
    }
    EXPECT_GT(seen, size_t(0.95 * 6 * 60 * 60));
    EXPECT_EQ(kept, seen);
    EXPECT_LT(sel.stats.kept, sel.stats.eligible);
}

// A spherical cavity at a corner of the cube: its walls are seen head-on only by views the rim occludes,
// so much of it is kept from views that see it obliquely.
TEST(ViewSelection, KeepsEveryPointOfACavityTheAtlasCovers) {
    const Scene& s = scene(2);
    const std::vector<uint8_t> all = all_active(s);
    const ViewSelection sel = select_views(s.atlas, s.field, {});
    size_t seen = 0, kept = 0;
    std::vector<std::pair<Vec3, Vec3>> points = box_points(60);
    for (const Vec3& d : sphere_points(6000)) points.emplace_back(Vec3(1, 1, 1) + 0.75 * d, -d);
    const double pixel = double(s.atlas.triangle_footprint[0]);
    for (const auto& [x, n] : points) {
        const Vec3 c = x - Vec3(1, 1, 1);
        if (c.norm() < 0.75 - 1e-9 || x.maxCoeff() > 1.0 + 1e-9) continue;  // removed, or outside the cube
        // Not on the rim, where the face meets the cavity: the triangles there cut across the crease, and
        // which side's normal a point gets is a matter of a fraction of a pixel.
        double rim = std::abs(c.norm() - 0.75) < 1e-9 ? -c.maxCoeff() : 1e9;
        for (int k = 0; k < 3; ++k)
            if (std::abs(c[k]) < 1e-9) rim = std::min(rim, std::abs(std::hypot(c[(k + 1) % 3], c[(k + 2) % 3]) - 0.75));
        if (rim < 1.5 * pixel) continue;
        if (!covered(s.atlas, all, x, n)) continue;
        ++seen;
        kept += covered(s.atlas, sel.kept, x, n);
    }
    EXPECT_GT(seen, 15000u);
    EXPECT_EQ(kept, seen);
    EXPECT_GT(sel.stats.uncovered, 0u);
}

// The border of an image's kept region (a kept triangle next to an eligible one that is not kept) lies
// inside other images' kept triangles: neighbouring regions overlap, so the penalty and the extraction can
// stitch them.
TEST(ViewSelection, KeptRegionsOverlapTheirNeighboursAtTheirBorders) {
    for (int which : {0, 1}) {
        const Scene& s = scene(which);
        const Atlas& atlas = s.atlas;
        const ViewSelection sel = select_views(atlas, s.field, {});
        size_t border = 0, inside_others = 0;
        for (uint32_t t = 0; t < atlas.triangle_count(); ++t) {
            if (!sel.kept[t]) continue;
            const uint32_t i = atlas.triangle_image[t];
            bool at_border = false;
            for (int c = 0; c < 3 && !at_border; ++c) {
                const auto px = atlas.corner_pixel(t, c);
                for (int64_t f : atlas.vertex_fan(i, px[0], px[1]))
                    at_border = at_border || (f >= 0 && !s.field.removed[size_t(f)] && !sel.kept[size_t(f)]);
            }
            if (!at_border) continue;
            ++border;
            const auto& c = atlas.triangle_corners[t];
            const Vec3 x = ((c[0] + c[1] + c[2]) / 3.0f).cast<double>();
            inside_others += covered(atlas, sel.kept, x, atlas.triangle_normal[t].cast<double>(), i);
        }
        EXPECT_GT(border, 1000u) << "scene " << which;
        EXPECT_EQ(inside_others, border) << "scene " << which;
    }
}

// Every singularity of the field keeps, in one image, a copy whose fan and surroundings are kept whole (but
// for the triangles the field itself removed).
TEST(ViewSelection, EverySingularityKeepsAWholeFanInOneImage) {
    for (int which : {0, 1}) {
        const Scene& s = scene(which);
        const Atlas& atlas = s.atlas;
        ASSERT_EQ(s.field.singularity_index_sum_quarters, 8) << "scene " << which;
        const ViewSelection sel = select_views(atlas, s.field, {});
        for (const SurfaceSingularity& surface : s.field.singularities) {
            bool whole = false;
            for (const ImageSingularity& is : s.field.image_singularities) {
                if ((is.position - surface.position).norm() > 0.1) continue;
                bool all = true;
                int present = 0;
                for (int r = is.r - 2; r < is.r + 2; ++r)
                    for (int u = is.u - 2; u < is.u + 2; ++u)
                        for (int h = 0; h < 2; ++h) {
                            const int64_t t = atlas.triangle_at(is.image, u, r, h);
                            if (t < 0) { all = false; continue; }
                            ++present;
                            all = all && (s.field.removed[size_t(t)] || sel.kept[size_t(t)]);
                        }
                whole = whole || (all && present == 32);
            }
            EXPECT_TRUE(whole) << "scene " << which << " singularity at " << surface.position.transpose();
        }
    }
}

TEST(ViewSelection, KeepsFarFewerTrianglesAndCountsTheSurfaceOnce) {
    const Scene& s = scene(0);
    const ViewSelection sel = select_views(s.atlas, s.field, {});
    EXPECT_FALSE(sel.all_kept);
    // Within 35 degrees a view sees sin^2(35) / sin^2(60) = 0.44 of the triangles it sees within 60; the
    // margins add some.
    EXPECT_LT(double(sel.stats.kept), 0.75 * double(sel.stats.eligible));
    double area = 0.0, full = 0.0;
    for (size_t t = 0; t < s.atlas.triangle_count(); ++t) {
        area += sel.energy_weight[t];
        if (!s.field.removed[t]) full += s.atlas.energy_weight[t];
        if (!sel.kept[t]) EXPECT_EQ(sel.energy_weight[t], 0.0f);
    }
    // The inscribed triangulation of the unit sphere at 32 px falls short of 4 pi by far less than 0.5 %
    // (measured: the selection's weights, recomputed over the kept triangles, sum to 0.1 % under 4 pi). The
    // atlas's own weights count the triangles the field then removes (cycle breaking, and the clearing of
    // other images around each singularity's carrier: about 7 % of the triangles here), so without them
    // they fall short by a few percent (2.4 % measured).
    EXPECT_NEAR(area, 4.0 * kPi, 0.005 * 4.0 * kPi);
    EXPECT_NEAR(full, 4.0 * kPi, 0.05 * 4.0 * kPi);
}

TEST(ViewSelection, OffKeepsEverythingWithTheAtlasWeights) {
    const Scene& s = scene(0);
    for (double angle : {0.0, 60.0, 90.0}) {
        ViewSelectionOptions o;
        o.angle_deg = angle;
        const ViewSelection sel = select_views(s.atlas, s.field, {}, o);
        EXPECT_TRUE(sel.all_kept) << angle;
        for (size_t t = 0; t < s.atlas.triangle_count(); ++t) {
            ASSERT_EQ(sel.kept[t], s.field.removed[t] ? 0 : 1);
            ASSERT_EQ(sel.energy_weight[t], s.field.removed[t] ? 0.0f : s.atlas.energy_weight[t]);
        }
    }
    ViewSelectionOptions bad;
    bad.angle_deg = -1;
    EXPECT_THROW(select_views(s.atlas, s.field, {}, bad), InputError);
    EXPECT_THROW(select_views(s.atlas, s.field, std::vector<uint8_t>(3, 1)), InputError);
}

TEST(ViewSelection, SameResultOnOneAndTwoThreads) {
    const Scene& s = scene(1);
    ViewSelection one, two;
    {
        tbb::global_control c(tbb::global_control::max_allowed_parallelism, 1);
        one = select_views(s.atlas, s.field, {});
    }
    {
        tbb::global_control c(tbb::global_control::max_allowed_parallelism, 2);
        two = select_views(s.atlas, s.field, {});
    }
    EXPECT_EQ(one.kept, two.kept);
    EXPECT_EQ(one.energy_weight, two.energy_weight);
}
