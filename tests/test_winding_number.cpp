// Generalized winding numbers and the winding-number solid: accuracy of the fast evaluation against direct
// summation, w = 1 inside / 0 outside, and broken meshes (holes, fins, duplicated reversed faces, flipped
// faces, jittered soups, touching and interpenetrating parts, two real broken files) rendered as closed
// solids whose hits pair up and lie on the clean surface.
#include <gtest/gtest.h>

#include "test_helpers.h"
#include "broken_meshes.h"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <map>
#include <random>
#include <set>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <unistd.h>

#include "rangequad/acquire/acquire.h"
#include "rangequad/core/error.h"
#include "rangequad/io/mesh_io.h"
#include "rangequad/scene/csg_source.h"
#include "rangequad/scene/mesh_analysis.h"
#include "rangequad/scene/mesh_source.h"
#include "rangequad/scene/vdb_source.h"
#include "rangequad/scene/winding_number.h"
#include "rangequad/scene/winding_source.h"

using namespace rangequad;
using namespace rangequad::test;

namespace {

constexpr double kPi = 3.14159265358979323846;

std::vector<Vec3> random_points(size_t n, const Box3& box, unsigned seed) {
    std::mt19937 rng(seed);
    std::uniform_real_distribution<double> u(0, 1);
    std::vector<Vec3> p(n);
    for (auto& x : p) x = box.min() + Vec3(u(rng), u(rng), u(rng)).cwiseProduct(box.sizes());
    return p;
}

// Every hit of `set`: pixels whose hits do not alternate enter/leave (odd count or same-facing neighbours),
// and the largest distance from a hit to `reference` among hits farther than `exclusion` from every point
// of `holes`.
struct HitCheck {
    size_t hits = 0, unpaired_pixels = 0, far_hits = 0;
    double worst_far = 0;   // farther than exclusion from the holes
    double worst_near = 0;  // within it
};

HitCheck check_hits(const RangeImageSet& set, const WindingNumber& reference, const std::vector<Vec3>& holes,
                    double exclusion) {
    HitCheck c;
    for (const RangeView& view : set.views) {
        const Vec3 forward = view.camera.forward();
        for (int v = 0; v < view.height(); ++v)
            for (int u = 0; u < view.width(); ++u) {
                const int n = view.hit_count(u, v);
                bool paired = n % 2 == 0;
                for (int k = 0; k < n; ++k) {
                    const size_t s = size_t(view.sample_index(u, v, k));
                    const bool entering = view.normal[s].cast<double>().dot(forward) < 0;
                    paired = paired && entering == (k % 2 == 0);
                    const Vec3 p = view.sample_point(u, v, s);
                    const double d = reference.unsigned_distance(p);
                    bool near = false;
                    for (const Vec3& h : holes) near = near || (p - h).norm() < exclusion;
                    (near ? c.worst_near : c.worst_far) = std::max(near ? c.worst_near : c.worst_far, d);
                    c.far_hits += !near;
                    ++c.hits;
                }
                c.unpaired_pixels += !paired;
            }
    }
    return c;
}

using test::compare_renderings;
using Agreement = test::RenderAgreement;

int max_hits(const RangeImageSet& set) {
    int m = 0;
    for (const auto& v : set.views) m = std::max(m, v.layer_count());
    return m;
}

// Pixels with more than n hits.
size_t pixels_over(const RangeImageSet& set, int n) {
    size_t c = 0;
    for (const auto& v : set.views)
        for (int y = 0; y < v.height(); ++y)
            for (int x = 0; x < v.width(); ++x) c += v.hit_count(x, y) > n;
    return c;
}

}  // namespace

TEST(WindingNumber, SolidAngleOfAnOctantTriangle) {
    // The triangle spanning the three unit axes covers an eighth of the sphere seen from the origin (4 pi / 8),
    // positive from behind its right-hand normal (1, 1, 1), negative from in front.
    const Vec3 a(1, 0, 0), b(0, 1, 0), c(0, 0, 1);
    EXPECT_NEAR(triangle_solid_angle(a, b, c, Vec3::Zero()), kPi / 2, 1e-12);
    EXPECT_NEAR(triangle_solid_angle(a, c, b, Vec3::Zero()), -kPi / 2, 1e-12);
    EXPECT_EQ(triangle_solid_angle(a, b, c, Vec3(1.0 / 3, 1.0 / 3, 1.0 / 3)), 0.0);  // in its plane
    // Just behind the centroid: almost a half sphere.
    EXPECT_NEAR(triangle_solid_angle(a, b, c, Vec3::Constant(1.0 / 3 - 1e-9)), 2 * kPi, 1e-6);
}

TEST(WindingNumber, FastEvaluationMatchesDirectSummation) {
    // A closed sphere and an open, lumpy hemisphere (no symmetry to hide errors), points in and around both.
    TriangleMesh sphere = icosphere(4);  // 5120 triangles
    TriangleMesh bowl;
    bowl.vertices = sphere.vertices;
    for (auto& v : bowl.vertices) v *= 1.0 + 0.2 * std::sin(5 * v.x()) * std::cos(3 * v.y());
    for (const auto& f : sphere.triangles)
        if (sphere.vertices[f[0]].z() + sphere.vertices[f[1]].z() + sphere.vertices[f[2]].z() < 0.6) bowl.triangles.push_back(f);
    const std::vector<Vec3> points = random_points(2000, Box3(Vec3::Constant(-2.0), Vec3::Constant(2.0)), 7);
    for (const TriangleMesh* mesh : {&sphere, &bowl}) {
        for (const auto& [beta, tolerance] : {std::pair{2.0, 5e-2}, std::pair{4.0, 1e-2}}) {
            WindingNumberOptions o;
            o.beta = beta;
            const WindingNumber w(*mesh, o);
            std::vector<double> fast, serial;
            w.evaluate(points, fast);
            w.evaluate(points, serial, /*threaded=*/false);
            double worst = 0;
            for (size_t i = 0; i < points.size(); ++i) {
                EXPECT_EQ(fast[i], serial[i]);  // deterministic whatever the threads
                worst = std::max(worst, std::abs(fast[i] - winding_number_direct(*mesh, points[i])));
            }
            std::printf("%zu triangles, beta %g: worst |fast - direct| over %zu points %.3g\n", mesh->triangles.size(),
                        beta, points.size(), worst);
            EXPECT_LT(worst, tolerance) << "beta " << beta;
            EXPECT_GT(worst, 0.0);  // the far field is really used
        }
    }
}

TEST(WindingNumber, OneInsideZeroOutsideAClosedMesh) {
    const TriangleMesh sphere = icosphere(3);
    const WindingNumber w(sphere);
    for (const Vec3& p : random_points(3000, Box3(Vec3::Constant(-3.0), Vec3::Constant(3.0)), 11)) {
        const double r = p.norm();
        if (r < 0.9) EXPECT_NEAR(w(p), 1.0, 5e-2) << p.transpose();
        if (r > 1.05) EXPECT_NEAR(w(p), 0.0, 5e-2) << p.transpose();
        if (r < 0.9) EXPECT_NEAR(winding_number_direct(sphere, p), 1.0, 1e-9);
        if (r > 1.05) EXPECT_NEAR(winding_number_direct(sphere, p), 0.0, 1e-9);
        if (r > 1.05) EXPECT_NEAR(w.unsigned_distance(p), r - 1.0, 0.02);
    }
    // Inside-out: -1.
    TriangleMesh flipped = sphere;
    for (auto& f : flipped.triangles) std::swap(f[1], f[2]);
    EXPECT_NEAR(WindingNumber(flipped)(Vec3(0.1, 0.2, 0.3)), -1.0, 5e-2);
    EXPECT_THROW((void)WindingNumber(sphere, WindingNumberOptions{1.0, 8}), InputError);
}


TEST(WindingNumber, AnalysisFindsEachKindOfDamage) {
    const TriangleMesh clean = icosphere(3);
    const MeshAnalysis ok = analyze_mesh(clean);
    EXPECT_TRUE(ok.is_clean_closed_manifold()) << ok.summary();
    EXPECT_EQ(ok.summary(), "closed manifold");
    EXPECT_EQ(ok.components, 1u);
    EXPECT_NEAR(ok.signed_volume, 4.0 / 3 * kPi, 0.1);

    std::vector<Vec3> holes;
    const MeshAnalysis holed = analyze_mesh(damaged(clean, Damage::Holes, holes));
    EXPECT_GT(holed.boundary_edges, 0u);
    EXPECT_EQ(holed.non_manifold_edges, 0u);
    const MeshAnalysis fins = analyze_mesh(damaged(clean, Damage::Fins, holes));
    EXPECT_EQ(fins.non_manifold_edges, 4u);
    EXPECT_EQ(fins.boundary_edges, 8u);  // two free edges per fin
    const MeshAnalysis dup = analyze_mesh(damaged(clean, Damage::DuplicatedReversed, holes));
    EXPECT_EQ(dup.duplicate_faces, (clean.triangles.size() + 36) / 37);
    const MeshAnalysis flipped = analyze_mesh(damaged(clean, Damage::Flipped, holes));
    EXPECT_EQ(flipped.flipped_faces, (clean.triangles.size() + 49) / 50);
    EXPECT_FALSE(flipped.is_clean_closed_manifold());
    const MeshAnalysis soup = analyze_mesh(damaged(clean, Damage::Soup, holes));
    EXPECT_EQ(soup.shared_edges, 0u);
    EXPECT_EQ(soup.summary().rfind("triangle soup", 0), 0u) << soup.summary();

    // Interpenetrating cubes are each a clean closed manifold, yet faces of one lie inside the other.
    TriangleMesh cubes;
    append_box(cubes, Vec3::Zero(), Vec3::Ones());
    append_box(cubes, Vec3::Constant(0.5), Vec3::Constant(1.5));
    const MeshAnalysis overlap = analyze_mesh(cubes);
    EXPECT_EQ(overlap.components, 2u);
    EXPECT_GT(overlap.overlapping_faces, 0u);
    EXPECT_FALSE(overlap.is_clean_closed_manifold());
    // Nested shells with the inner one inside out (a hollow ball) are fine.
    TriangleMesh hollow = clean;
    TriangleMesh inner = icosphere(2);
    for (auto& f : inner.triangles) hollow.triangles.push_back({f[0] + uint32_t(hollow.vertices.size()), f[2] + uint32_t(hollow.vertices.size()), f[1] + uint32_t(hollow.vertices.size())});
    for (const auto& v : inner.vertices) hollow.vertices.push_back(0.5 * v);
    EXPECT_TRUE(analyze_mesh(hollow).is_clean_closed_manifold()) << analyze_mesh(hollow).summary();
}

TEST(WindingNumber, BrokenSpheresRenderAsTheClosedSolid) {
    const TriangleMesh clean = icosphere(3);  // 1280 triangles, edges about 2.5 voxels at 48 px
    const WindingNumber reference(clean);
    AcquisitionOptions ao;
    ao.resolution = 48;
    ao.views = 14;
    ao.frame = clean.bounds();
    const double voxel = clean.bounds().sizes().maxCoeff() / ao.resolution;
    const auto direct = make_mesh_source(clean);
    const RangeImageSet expected = acquire_range_images(*direct, ao);
    const char* names[] = {"holes", "fins", "duplicated reversed faces", "flipped faces", "jittered soup"};
    for (Damage damage : {Damage::Holes, Damage::Fins, Damage::DuplicatedReversed, Damage::Flipped, Damage::Soup}) {
        std::vector<Vec3> holes;
        const TriangleMesh broken = damaged(clean, damage, holes);
        WindingSourceOptions wo;
        wo.resolution = ao.resolution;
        const auto source = make_winding_source(broken, wo, names[int(damage)]);
        AcquisitionReport rep;
        const RangeImageSet got = acquire_range_images(*source, ao, &rep);
        // Away from the holes (3-ring holes reach about 0.35 from their centre).
        const HitCheck c = check_hits(got, reference, holes, 0.45);
        const Agreement a = compare_renderings(got, expected, voxel);
        std::printf("%s: %zu hits, %zu unpaired pixels, worst distance %.3g voxel (%.3g near holes), %zu of %zu "
                    "pixels differ in count, %.4f of hits within a voxel in depth\n",
                    names[int(damage)], c.hits, c.unpaired_pixels, c.worst_far / voxel, c.worst_near / voxel,
                    a.count_mismatch, a.covered, double(a.within) / double(a.compared));
        EXPECT_EQ(rep.unpaired_rays, 0u) << names[int(damage)];
        EXPECT_EQ(c.unpaired_pixels, 0u) << names[int(damage)];
        EXPECT_GT(c.far_hits, 20000u);
        EXPECT_LT(c.worst_far, 1.0 * voxel) << names[int(damage)];
        EXPECT_LT(c.worst_near, 0.15) << names[int(damage)];  // the membrane across a hole stays near the sphere
        // A ball: interior layers only as rare sub-voxel slivers where w grazes 1/2 (hole rims, fin roots).
        EXPECT_LT(double(pixels_over(got, 2)), 0.006 * double(a.covered)) << names[int(damage)];
        EXPECT_LT(double(a.count_mismatch), 0.01 * double(a.covered)) << names[int(damage)];
    }
}

TEST(WindingNumber, RawWindingFieldIsWithinAVoxel) {
    const TriangleMesh clean = icosphere(3);
    std::vector<Vec3> holes;
    WindingSourceOptions wo;
    wo.resolution = 40;
    wo.field = WindingField::WindingNumber;
    const auto source = make_winding_source(damaged(clean, Damage::Flipped, holes), wo, "flipped");
    AcquisitionOptions ao;
    ao.resolution = 40;
    ao.views = 6;
    const HitCheck c = check_hits(acquire_range_images(*source, ao), WindingNumber(clean), {}, 0);
    EXPECT_EQ(c.unpaired_pixels, 0u);
    EXPECT_GT(c.far_hits, 5000u);
    EXPECT_LT(c.worst_far, 1.0 * 2.0 / 40);
}

TEST(WindingNumber, TouchingCubesMergeAndInterpenetratingCubesUnite) {
    AcquisitionOptions ao;
    ao.resolution = 40;
    ao.views = 26;
    WindingSourceOptions wo;
    wo.resolution = ao.resolution;
    struct Case {
        const char* name;
        Vec3 second_lo, second_hi;
    };
    for (const Case& k : {Case{"sharing a face", Vec3(1, 0, 0), Vec3(2, 1, 1)},
                          Case{"interpenetrating", Vec3::Constant(0.5), Vec3::Constant(1.5)}}) {
        TriangleMesh cubes;  // two separate boxes, no shared vertices
        append_box(cubes, Vec3::Zero(), Vec3::Ones());
        append_box(cubes, k.second_lo, k.second_hi);
        auto box_node = [](const Vec3& lo, const Vec3& hi) {
            Mat4 m = Mat4::Identity();
            m.topRightCorner<3, 1>() = 0.5 * (lo + hi);
            return make_transform(make_box(hi - lo), m);
        };
        // Touching: the one box they make (a CSG union of touching boxes has a zero-distance internal wall).
        const bool touching = k.second_lo.x() == 1.0;
        const CsgSource expected_solid(touching ? box_node(Vec3::Zero(), Vec3(2, 1, 1))
                                                : make_union({box_node(Vec3::Zero(), Vec3::Ones()), box_node(k.second_lo, k.second_hi)}),
                                       "union");
        ao.frame = cubes.bounds();
        const double voxel = cubes.bounds().sizes().maxCoeff() / ao.resolution;
        const RangeImageSet expected = acquire_range_images(expected_solid, ao);
        const auto source = make_winding_source(cubes, wo, k.name);
        const RangeImageSet got = acquire_range_images(*source, ao);
        const Agreement a = compare_renderings(got, expected, voxel);
        std::printf("cubes %s: %zu of %zu pixels differ in count, worst depth %.3g voxel, %.4f within a voxel\n", k.name,
                    a.count_mismatch, a.covered, a.worst / voxel, double(a.within) / double(a.compared));
        // No internal walls (but rare sub-voxel slivers along the shared face).
        const int layers = max_hits(expected);
        EXPECT_LT(double(pixels_over(got, layers)), 0.01 * double(a.covered)) << k.name;
        EXPECT_LT(double(a.count_mismatch), 0.03 * double(a.covered)) << k.name;
        EXPECT_GT(double(a.within), 0.99 * double(a.compared)) << k.name;
        // Ray cast directly, the internal faces show up as extra layers.
        EXPECT_GT(pixels_over(acquire_range_images(*make_mesh_source(cubes), ao), 2), pixels_over(expected, 2) + 500) << k.name;
    }
}

TEST(WindingNumber, RealSoupAndBrokenFilesMatchTheirCleanReferences) {
    struct Case {
        const char* file;
        const char* reference;
    };
    for (const Case& k : {Case{"soup/homer_soup.stl", "soup/homer.ref.ply"},
                          Case{"broken/bull_nonmanifold_holes.off", "broken/bull.ref.ply"}}) {
        const std::string path = std::string(RQ_SHARED_DATA_DIR) + "/" + k.file;
        const TriangleMesh broken = read_triangle_mesh(path);
        const TriangleMesh ref = read_triangle_mesh(std::string(RQ_SHARED_DATA_DIR) + "/" + k.reference);
        MeshRepairOptions repair;
        repair.winding.resolution = 64;
        const RepairedMesh repaired = make_repaired_mesh_source(broken, repair, {}, path);
        EXPECT_TRUE(repaired.winding) << repaired.summary;
        std::printf("%s\n", repaired.summary.c_str());
        AcquisitionOptions ao;
        ao.resolution = 64;
        ao.views = 14;
        ao.frame = ref.bounds();
        const double voxel = ref.bounds().sizes().maxCoeff() / ao.resolution;
        AcquisitionReport rep, rep_direct;
        const RangeImageSet got = acquire_range_images(*repaired.source, ao, &rep);
        const RangeImageSet expected = acquire_range_images(*make_mesh_source(ref), ao);
        const RangeImageSet as_is = acquire_range_images(*make_mesh_source(broken), ao, &rep_direct);
        const Agreement a = compare_renderings(got, expected, voxel);
        const HitCheck c = check_hits(got, WindingNumber(ref), {}, 0);
        std::printf("%s: %zu unpaired rays (%zu ray cast as is), %zu of %zu pixels differ in count, %.4f of hits within "
                    "a voxel in depth, worst distance to the reference %.3g voxel\n",
                    k.file, rep.unpaired_rays, rep_direct.unpaired_rays, a.count_mismatch, a.covered,
                    double(a.within) / double(a.compared), c.worst_far / voxel);
        EXPECT_EQ(rep.unpaired_rays, 0u);
        EXPECT_EQ(c.unpaired_pixels, 0u);
        // Pixels that differ in hit count: silhouettes, the holes and fins of the bull (measured 3.2% and 6.8%).
        EXPECT_LT(double(a.count_mismatch), 0.08 * double(a.covered)) << k.file;
        EXPECT_GT(double(a.within), 0.99 * double(a.compared)) << k.file;
    }
    const MeshAnalysis bull = analyze_mesh(read_triangle_mesh(std::string(RQ_SHARED_DATA_DIR) + "/broken/bull_nonmanifold_holes.off"));
    // The manifest's numbers for this file.
    EXPECT_EQ(bull.boundary_edges, 69u);
    EXPECT_EQ(bull.non_manifold_edges, 13u);
    EXPECT_EQ(bull.duplicate_faces, 3u);
    EXPECT_EQ(bull.components, 1u);
}

TEST(WindingNumber, ModesPickTheSource) {
    const TriangleMesh clean = icosphere(2);
    std::vector<Vec3> holes;
    const TriangleMesh holed = damaged(icosphere(3), Damage::Holes, holes);
    MeshRepairOptions r;
    r.winding.resolution = 24;
    EXPECT_FALSE(make_repaired_mesh_source(clean, r).winding);
    EXPECT_EQ(make_repaired_mesh_source(clean, r).summary, "repair: none needed (closed manifold)");
    const RepairedMesh auto_holed = make_repaired_mesh_source(holed, r, {}, "holed.obj");
    EXPECT_TRUE(auto_holed.winding);
    EXPECT_EQ(auto_holed.summary.rfind("repair: winding number (", 0), 0u) << auto_holed.summary;
    r.mode = RepairMode::Winding;
    EXPECT_TRUE(make_repaired_mesh_source(clean, r).winding);
    r.mode = RepairMode::None;
    EXPECT_FALSE(make_repaired_mesh_source(holed, r).winding);
    r.mode = RepairMode::Winding;
    r.open = true;
    const RepairedMesh open = make_repaired_mesh_source(holed, r);
    EXPECT_FALSE(open.winding);
    EXPECT_EQ(open.summary.rfind("open surface", 0), 0u);
    // A lone sheet bounds nothing: a clear error naming the input, not an empty solid.
    TriangleMesh sheet;
    sheet.vertices = {Vec3(0, 0, 0), Vec3(1, 0, 0), Vec3(0, 1, 0), Vec3(1, 1, 0)};  // flat (a folded sheet bounds a sliver)
    sheet.triangles = {{0, 1, 2}, {1, 3, 2}};
    try {
        make_winding_source(sheet, {}, "sheet.obj");
        ADD_FAILURE() << "no error for an open sheet";
    } catch (const InputError& e) {
        EXPECT_NE(std::string(e.what()).find("sheet.obj"), std::string::npos) << e.what();
    }
}

TEST(WindingNumber, ScalarGridSourceRefusesBadBlocks) {
    ScalarGridBlocks g;
    g.blocks.push_back({{3, 0, 0}, std::vector<float>(512, 1.0f)});
    EXPECT_THROW(make_scalar_grid_source(g, "grid"), InputError);
    g.blocks[0].origin = {8, 0, 0};
    g.blocks[0].values.resize(10);
    EXPECT_THROW(make_scalar_grid_source(g, "grid"), InputError);
    g.blocks[0].values.assign(512, 0.0f);  // never crosses 0.5
    EXPECT_THROW(make_scalar_grid_source(g, "grid"), InputError);
    // One block of 1 inside a background of 0: a cube of side about 8 voxels.
    g.blocks[0].values.assign(512, 1.0f);
    g.voxel_size = 0.5;
    const auto s = make_scalar_grid_source(g, "grid");
    std::vector<RayHit> hits;
    s->intersect_all(Ray{Vec3(-10, 2, 2), Vec3::UnitX()}, 0, 100, hits);
    ASSERT_EQ(hits.size(), 2u);
    EXPECT_NEAR(hits[0].t, 10 + 3.75, 1e-4);  // between voxel 7 (0) and 8 (1), world x = 3.75
    EXPECT_NEAR(hits[1].t, 10 + 7.75, 1e-4);
}

TEST(WindingNumber, RenderReportsTheRepair) {
    const auto dir = std::filesystem::temp_directory_path() / ("rangequad_winding_cli_" + std::to_string(::getpid()));
    std::filesystem::create_directories(dir);
    const std::string out = (dir / "out.txt").string(), exr = (dir / "bull.exr").string();
    const std::string bull = std::string(RQ_SHARED_DATA_DIR) + "/broken/bull_nonmanifold_holes.off";
    auto run = [&](const std::string& args) {
        const int status = std::system((std::string(RQ_CLI_PATH) + " render " + bull + " -o " + exr +
                                        " --resolution 24 --views 6 " + args + " >" + out + " 2>&1").c_str());
        std::ifstream in(out);
        std::stringstream text;
        text << in.rdbuf();
        EXPECT_EQ(status, 0) << text.str();
        return text.str();
    };
    std::string text = run("");
    EXPECT_NE(text.find("repair: winding number (69 boundary edges, 13 non-manifold edges, 3 duplicated faces"),
              std::string::npos) << text;
    EXPECT_EQ(text.find("warning:"), std::string::npos) << text;  // no unpaired rays
    text = run("--repair none");
    EXPECT_NE(text.find("repair: none (--repair none; 69 boundary edges"), std::string::npos) << text;
    EXPECT_NE(text.find("do not pair up"), std::string::npos) << text;
    text = run("--open");
    EXPECT_NE(text.find("open surface: direct ray casting, no solid"), std::string::npos) << text;
    std::filesystem::remove_all(dir);
}

namespace {

// The faces of `m` whose centroids pass `keep`, the vertices left as they are.
template <class Keep>
TriangleMesh faces_where(const TriangleMesh& m, Keep keep) {
    TriangleMesh out;
    out.vertices = m.vertices;
    for (const auto& t : m.triangles)
        if (keep((m.vertices[t[0]] + m.vertices[t[1]] + m.vertices[t[2]]) / 3.0)) out.triangles.push_back(t);
    return out;
}


}  // namespace

TEST(WindingNumber, UndecidedFractionTellsOpenSheetsFromSolidsWithHoles) {
    const TriangleMesh sphere = icosphere(3);
    EXPECT_LT(undecided_winding_fraction(sphere), 0.01);
    // A sphere without its cap above z = 0.8 (a tenth of its area): w stays near 1 inside but near the hole.
    const TriangleMesh capless = faces_where(sphere, [](const Vec3& c) { return c.z() < 0.8; });
    const double capless_fraction = undecided_winding_fraction(capless);
    EXPECT_LT(capless_fraction, 0.2);
    // A hemisphere (a bowl): beside its wall the near side gives 1/2 of the jump and the rest of the bowl
    // most of the other half, so w ~ 0.8 inside: decided but near the rim (the solid is the bowl with a lid).
    const TriangleMesh bowl = faces_where(sphere, [](const Vec3& c) { return c.z() < 0.0; });
    const double bowl_fraction = undecided_winding_fraction(bowl);
    EXPECT_GT(bowl_fraction, capless_fraction);
    EXPECT_LT(bowl_fraction, 0.5);
    // A sheet: w = -1/2 and +1/2 beside it (a jump of 1 around 0), nowhere 0 and 1 (+-0.1 at the border).
    const TriangleMesh sheet = test::sheet(1.0, 20, 0.08);  // a wavy height field, like a terrain
    EXPECT_GT(undecided_winding_fraction(sheet), 0.9);
    EXPECT_EQ(undecided_winding_fraction(TriangleMesh{}), 0.0);

    // The automatic repair takes the sheet as an open surface, the capless sphere and the bowl as solids.
    MeshRepairOptions r;
    r.winding.resolution = 24;
    const RepairedMesh capless_source = make_repaired_mesh_source(capless, r, {}, "capless.obj");
    EXPECT_TRUE(capless_source.winding);
    EXPECT_FALSE(capless_source.open);
    EXPECT_NEAR(capless_source.undecided_winding, capless_fraction, 1e-12);
    const RepairedMesh sheet_source = make_repaired_mesh_source(sheet, r, {}, "sheet.obj");
    EXPECT_FALSE(sheet_source.winding);
    EXPECT_TRUE(sheet_source.open);
    EXPECT_EQ(sheet_source.summary.rfind("open surface found", 0), 0u) << sheet_source.summary;
    EXPECT_FALSE(make_repaired_mesh_source(bowl, r).open);
    // Asked for, the solid is built whatever the winding says; the clean sphere is not measured at all.
    r.mode = RepairMode::Winding;
    EXPECT_FALSE(make_repaired_mesh_source(sheet, r).open);
    r.mode = RepairMode::Auto;
    EXPECT_EQ(make_repaired_mesh_source(sphere, r).undecided_winding, -1.0);
    r.open_when_undecided = 1.0;
    EXPECT_FALSE(make_repaired_mesh_source(sheet, r).open);
}
