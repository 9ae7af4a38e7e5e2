// The cross-field on the atlas against topology and geometry: Poincare-Hopf on closed solids of several
// genera, a box's field along its edges with a singularity at each corner, a torus without singularities,
// and the rotation cycle condition after removal.
#include <gtest/gtest.h>

#include "test_helpers.h"

#include <cmath>
#include <filesystem>
#include <fstream>
#include <map>
#include <set>

#include "rangequad/acquire/acquire.h"
#include "rangequad/atlas/atlas.h"
#include "rangequad/core/error.h"
#include "rangequad/field/atlas_field.h"
#include "rangequad/scene/csg_source.h"

using namespace rangequad;
using rangequad::test::translation;

namespace {

constexpr double kPi = 3.14159265358979323846;

struct FieldRun {
    RangeImageSet set;
    Atlas atlas;
    AtlasField field;
    double spacing = 0;
};

FieldRun run(const SdfNodePtr& root, int resolution) {
    CsgSource src(root, "test");
    AcquisitionOptions o;
    o.resolution = resolution;
    AcquisitionReport rep;
    FieldRun r;
    r.set = acquire_range_images(src, o, &rep);
    r.spacing = rep.pixel_spacing;
    r.atlas = build_atlas(r.set);
    r.field = compute_atlas_field(r.atlas, r.set);
    return r;
}

// n tori of major radius 1 in a row along x, each overlapping the next: a solid of genus n.
SdfNodePtr tori_in_a_row(int n) {
    std::vector<SdfNodePtr> parts;
    for (int i = 0; i < n; ++i) parts.push_back(make_transform(make_torus(1.0, 0.4), translation(Vec3(1.7 * i, 0, 0))));
    return make_union(parts);
}

}  // namespace

TEST(AtlasField, PoincareHopfOnTheSphere) {
    const FieldRun r = run(make_sphere(1.0), 32);
    EXPECT_EQ(r.field.singularity_index_sum_quarters, 8);  // 4 * chi = 4 * 2
    for (const auto& s : r.field.singularities) EXPECT_NEAR(s.position.norm(), 1.0, 2 * r.spacing);
}

// Each cone is seen by several images a fraction of a pixel apart, and every triangle of another image
// overlapping it violates a rotation cycle. One image per cone (its carrier) must keep its whole fan, with
// the field's rotations around it composing to the cone's index, and no triangle of another image may
// overlap that fan: otherwise no image has a closed fan there and the parametrization must fold.
TEST(AtlasField, EachConeKeepsOneWholeFanInItsCarrier) {
    const FieldRun r = run(make_sphere(1.0), 32);
    const AtlasField& f = r.field;
    ASSERT_EQ(f.singularity_index_sum_quarters, 8);
    std::map<std::pair<uint32_t, uint32_t>, int> rotation;
    for (const auto& e : f.edges) rotation[{e.a, e.b}] = e.rotation;
    auto rot = [&](uint32_t x, uint32_t y) { return x < y ? rotation.at({x, y}) : (4 - rotation.at({y, x})) % 4; };
    std::vector<int> carriers_near(f.singularities.size(), 0);
    for (const ImageSingularity& s : f.image_singularities) {
        if (!s.carrier) continue;
        size_t nearest = 0;
        for (size_t k = 1; k < f.singularities.size(); ++k)
            if ((f.singularities[k].position - s.position).norm() < (f.singularities[nearest].position - s.position).norm()) nearest = k;
        ++carriers_near[nearest];
        EXPECT_LT((f.singularities[nearest].position - s.position).norm(), 2 * r.spacing);
        const auto fan = r.atlas.vertex_fan(s.image, s.u, s.r);
        std::set<uint32_t> in_fan;
        int turn = 0;
        for (int k = 0; k < 6; ++k) {
            ASSERT_GE(fan[size_t(k)], 0);
            const uint32_t a = uint32_t(fan[size_t(k)]), b = uint32_t(fan[size_t((k + 1) % 6)]);
            EXPECT_FALSE(f.removed[a]);
            in_fan.insert(a);
            turn += rot(a, b);
        }
        // The field's matchings turn u by -index quarters around a cone of positive index (u_b ~ turn(u_a, r)).
        EXPECT_EQ(((turn + s.index_quarters) % 4 + 4) % 4, 0) << "turn " << turn << ", index " << s.index_quarters;
        for (uint32_t t : in_fan)
            for (uint32_t k = r.atlas.overlap_offset[t]; k < r.atlas.overlap_offset[t + 1]; ++k)
                EXPECT_TRUE(f.removed[r.atlas.overlaps[k].other]) << "a triangle of another image overlaps a carrier's fan";
    }
    for (int n : carriers_near) EXPECT_EQ(n, 1);
}

TEST(AtlasField, TorusWithCurvatureAlignedFieldHasNoSingularities) {
    const FieldRun r = run(make_torus(1.0, 0.4), 48);
    EXPECT_EQ(r.field.singularity_index_sum_quarters, 0);
    EXPECT_TRUE(r.field.singularities.empty()) << r.field.singularities.size();
    // Curvature aligned: on the outer equator the field runs along or across the tube.
    int checked = 0, aligned = 0;
    for (uint32_t t = 0; t < r.atlas.triangle_count(); ++t) {
        const Vec3 c = ((r.atlas.triangle_corners[t][0] + r.atlas.triangle_corners[t][1] + r.atlas.triangle_corners[t][2]) / 3.0f)
                           .cast<double>();
        const double rho = std::hypot(c.x(), c.y());
        if (rho < 1.3 || std::abs(c.z()) > 0.1) continue;
        const Vec3 around = Vec3(-c.y(), c.x(), 0.0) / rho;
        const Vec3 u = r.field.direction[t].cast<double>();
        ++checked;
        aligned += std::max(std::abs(u.dot(around)), std::abs(u.dot(Vec3::UnitZ()))) > std::cos(5.0 * kPi / 180);
    }
    EXPECT_GT(checked, 100);
    EXPECT_GT(aligned, checked * 9 / 10);
}

TEST(AtlasField, PoincareHopfOnGenusTwoAndThree) {
    const FieldRun two = run(tori_in_a_row(2), 80);
    EXPECT_EQ(two.field.singularity_index_sum_quarters, -8);  // 4 * (2 - 2 * 2)
    const FieldRun three = run(tori_in_a_row(3), 100);
    EXPECT_EQ(three.field.singularity_index_sum_quarters, -16);  // 4 * (2 - 2 * 3)
}

TEST(AtlasField, BoxFieldFollowsTheEdgesWithACornerSingularityEach) {
    const FieldRun r = run(make_box(Vec3(2, 2, 2)), 32);
    ASSERT_GT(r.field.hard_constraints, 0);
    ASSERT_EQ(r.field.singularities.size(), 8u);
    for (const auto& s : r.field.singularities) {
        EXPECT_EQ(s.index_quarters, 1);
        // Nearest corner.
        const Vec3 corner(s.position.x() > 0 ? 1 : -1, s.position.y() > 0 ? 1 : -1, s.position.z() > 0 ? 1 : -1);
        EXPECT_LT((s.position - corner).norm(), 2 * r.spacing) << s.position.transpose();
    }
    // On every face the cross is within 2 degrees of the edge directions.
    size_t checked = 0;
    for (uint32_t t = 0; t < r.atlas.triangle_count(); ++t) {
        const Vec3 n = r.atlas.triangle_normal[t].cast<double>();
        int axis;
        if (n.cwiseAbs().maxCoeff(&axis) < 0.999) continue;  // straddles an edge
        // At a corner the field turns around its singularity: the fan there is not aligned by definition.
        const Vec3 c = ((r.atlas.triangle_corners[t][0] + r.atlas.triangle_corners[t][1] + r.atlas.triangle_corners[t][2]) / 3.0f)
                           .cast<double>();
        if ((c.cwiseAbs() - Vec3::Ones()).norm() < 2.5 * r.spacing) continue;
        // Within a pixel of an edge the crease itself is being estimated; the face starts beyond.
        Vec3 to_edges = (Vec3::Ones() - c.cwiseAbs());
        to_edges[axis] = 1e9;
        if (to_edges.minCoeff() < r.spacing) continue;
        const Vec3 u = r.field.direction[t].cast<double>();
        const double best = std::max({std::abs(u.x()), std::abs(u.y()), std::abs(u.z())});
        EXPECT_GT(best, std::cos(2.0 * kPi / 180)) << t << " at " << c.transpose() << " image " << r.atlas.triangle_image[t];
        ++checked;
    }
    EXPECT_GT(checked, 1000u);
}

TEST(AtlasField, EveryRemainingThreeCycleSatisfiesTheRotationCycleCondition) {
    const FieldRun r = run(make_difference({make_box(Vec3(2, 2, 2)), make_sphere(1.25)}), 28);
    const AtlasField& f = r.field;
    std::map<std::pair<uint32_t, uint32_t>, int> rotation;
    std::vector<std::set<uint32_t>> adj(r.atlas.triangle_count());
    for (const auto& e : f.edges) {
        if (f.removed[e.a] || f.removed[e.b]) continue;
        rotation[{e.a, e.b}] = e.rotation;
        adj[e.a].insert(e.b);
        adj[e.b].insert(e.a);
    }
    auto rot = [&](uint32_t x, uint32_t y) { return x < y ? rotation.at({x, y}) : (4 - rotation.at({y, x})) % 4; };
    size_t cycles = 0;
    for (uint32_t a = 0; a < adj.size(); ++a)
        for (uint32_t b : adj[a]) {
            if (b <= a) continue;
            for (uint32_t c : adj[b]) {
                if (c <= b || !adj[a].count(c)) continue;
                ++cycles;
                ASSERT_EQ((rot(a, b) + rot(b, c) + rot(c, a)) % 4, 0) << a << " " << b << " " << c;
            }
        }
    EXPECT_GT(cycles, 1000u);
    // Tree edges carry no rotation.
    for (const auto& e : f.edges)
        if (e.tree) EXPECT_EQ(e.rotation, 0);
    // Few triangles break cycles (the paper's "very few"); those cleared around the cones' carriers come on
    // top (every triangle of another image that overlaps a carrier's fan).
    EXPECT_LT(f.removed_count - f.cleared_count, r.atlas.triangle_count() / 50);
}

TEST(AtlasField, AFieldFromAFileIsUsedAsGiven) {
    CsgSource src(make_box(Vec3(2, 1.5, 1)), "box");
    AcquisitionOptions o;
    o.resolution = 24;
    const RangeImageSet set = acquire_range_images(src, o);
    const Atlas atlas = build_atlas(set);
    const std::string path = (std::filesystem::temp_directory_path() / "rangequad_field_file.txt").string();
    {
        std::ofstream out(path);
        out << "# one direction per triangle\n";
        for (size_t t = 0; t < atlas.triangle_count(); ++t) out << "1 0.5 0.25\n";
    }
    AtlasFieldOptions fo;
    fo.given_directions = read_field_file(path, atlas.triangle_count());
    const AtlasField f = compute_atlas_field(atlas, set, fo);
    const Vec3 given(1, 0.5, 0.25);
    for (uint32_t t = 0; t < atlas.triangle_count(); ++t) {
        const Vec3 n = atlas.triangle_normal[t].cast<double>();
        const Vec3 d = (given - given.dot(n) * n).normalized();
        const Vec3 u = f.direction[t].cast<double>();
        // Relabelling may turn u by quarter turns: it is d or n x d up to sign.
        ASSERT_GT(std::max(std::abs(u.dot(d)), std::abs(u.dot(n.cross(d)))), 1 - 1e-5) << t;
    }
    // A count that does not match is refused, naming the file.
    {
        std::ofstream out(path);
        out << "1 0 0\n";
    }
    try {
        read_field_file(path, atlas.triangle_count());
        FAIL() << "no error";
    } catch (const InputError& e) {
        EXPECT_EQ(std::string(e.what()),
                  path + ": 1 directions, but the atlas has " + std::to_string(atlas.triangle_count()) + " triangles");
    }
    {
        std::ofstream out(path);
        out << "1 0 zero\n";
    }
    EXPECT_THROW(read_field_file(path, 1), InputError);
    std::filesystem::remove(path);
}
