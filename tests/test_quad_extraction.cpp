// Quad extraction against analytic truth. Range images of analytic scenes go through the real acquisition and
// atlas; the parametrization is built here from analytic seamless maps (so extraction is tested apart from
// the solver): a torus with u ~ theta, v ~ phi; a box and a thin plate with one chart per face, unfolded
// across the creases; an open square seen by two views whose overlap is narrower than a quad. The output
// is checked with the test's own manifold / orientation / Euler count.
#include <gtest/gtest.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <complex>
#include <functional>
#include <map>
#include <numeric>
#include <random>
#include <set>

#include <sys/resource.h>

#include <tbb/global_control.h>

#include "rangequad/acquire/acquire.h"
#include "rangequad/atlas/atlas.h"
#include "rangequad/core/error.h"
#include "rangequad/quad/quad_extraction.h"
#include "rangequad/scene/csg_source.h"
#include "quad_test_scenes.h"

using namespace rangequad;
using namespace rangequad::quad_test;

namespace {
class QuadTorus : public ::testing::Test {
protected:
    static void SetUpTestSuite() {
        source_ = new CsgSource(make_torus(torus_.R, torus_.r), "torus");
        atlas_ = new Atlas(build_atlas(render(*source_, 64)));
    }
    static void TearDownTestSuite() {
        delete atlas_;
        delete source_;
    }
    static double quad_size() { return 2 * kPi * torus_.R / torus_.n1; }
    static inline TorusCase torus_{};
    static inline CsgSource* source_ = nullptr;
    static inline Atlas* atlas_ = nullptr;
};

void expect_torus_grid(const QuadExtraction& q, const TorusCase& torus, const CsgSource& src, bool snapped,
                       double grid_tolerance = 0.05) {
    const MeshCheck c = check_mesh(q.mesh);
    const size_t n = size_t(torus.n1) * size_t(torus.n2);
    EXPECT_EQ(c.faces, n) << summary(q);
    EXPECT_EQ(c.non_quads, 0u);
    EXPECT_EQ(c.vertices, n);
    EXPECT_TRUE(c.closed_manifold()) << "boundary " << c.boundary_edges << " nonmanifold " << c.nonmanifold_edges
                                     << " same-direction " << c.same_direction_edges << " nonmanifold vertices "
                                     << c.nonmanifold_vertices;
    EXPECT_EQ(c.euler, 0);  // genus 1
    EXPECT_EQ(c.components, 1u);
    EXPECT_EQ(c.valence_count(4), int(n));
    EXPECT_GT(c.signed_volume, 0.0);  // outward
    // Every vertex on the torus; every vertex at an integer point of the analytic map.
    double worst = 0.0, worst_grid = 0.0;
    for (const Vec3& p : q.mesh.positions) {
        worst = std::max(worst, std::abs(src.signed_distance(p)));
        const V2 m = torus.map(p);
        worst_grid = std::max(worst_grid, (m - V2(m.array().round())).norm());
    }
    EXPECT_LT(worst, snapped ? 1e-6 : 0.01);
    EXPECT_LT(worst_grid, grid_tolerance);
}

TEST_F(QuadTorus, SeamlessMapGivesExactlyTheGrid) {
    const Atlas& a = *atlas_;
    const Parametrization p = make_param(a, torus_.corners(a), std::vector<int>(a.triangle_count(), 0), translation_only, quad_size());
    const auto t0 = std::chrono::steady_clock::now();
    const QuadExtraction q = extract_quads(a, p, source_);
    const double seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
    expect_torus_grid(q, torus_, *source_, true);
    EXPECT_TRUE(q.problems.empty()) << summary(q);
    EXPECT_EQ(q.stats.singular_vertices, 0u);
    std::printf("torus %zu triangles, %zu images, %zu edges: %zu grid points -> %zu vertices, %zu quads in %.3f s "
                "(charts %.3f, grid points %.3f, merge %.3f, faces %.3f)\n",
                a.triangle_count(), a.images.size(), p.edges.size(), q.stats.grid_points, q.stats.vertices, q.stats.quads,
                seconds, q.stats.seconds_charts, q.stats.seconds_grid_points, q.stats.seconds_merge, q.stats.seconds_faces);
}

TEST_F(QuadTorus, WithoutASourceVerticesAreAveragesNearTheSurface) {
    const Atlas& a = *atlas_;
    const Parametrization p = make_param(a, torus_.corners(a), std::vector<int>(a.triangle_count(), 0), translation_only, quad_size());
    QuadExtractionOptions o;
    o.write_uv = true;
    const QuadExtraction q = extract_quads(a, p, nullptr, o);
    expect_torus_grid(q, torus_, *source_, false);
    ASSERT_EQ(q.mesh.uv.size(), q.mesh.vertex_count());
    for (const V2& uv : q.mesh.uv) EXPECT_EQ(uv, V2(uv.array().round()));
}

TEST_F(QuadTorus, SameMeshWithOneAndTwoThreads) {
    const Atlas& a = *atlas_;
    const Parametrization p = make_param(a, torus_.corners(a), std::vector<int>(a.triangle_count(), 0), translation_only, quad_size());
    QuadExtraction one, two;
    {
        tbb::global_control c(tbb::global_control::max_allowed_parallelism, 1);
        one = extract_quads(a, p, source_);
    }
    {
        tbb::global_control c(tbb::global_control::max_allowed_parallelism, 2);
        two = extract_quads(a, p, source_);
    }
    EXPECT_EQ(one.mesh.face_vertices, two.mesh.face_vertices);
    EXPECT_EQ(one.mesh.positions, two.mesh.positions);
}

// Cross-image noise (a smooth offset per image, up to 0.05), round-off on every corner copy, one flipped
// and one degenerate triangle: the same mesh.
TEST_F(QuadTorus, PerturbedParametrizationGivesTheSameMesh) {
    const Atlas& a = *atlas_;
    std::vector<std::array<V2, 3>> uv = torus_.corners(a);
    std::mt19937 rng(7);
    std::uniform_real_distribution<double> jitter(-1e-9, 1e-9);
    for (uint32_t t = 0; t < a.triangle_count(); ++t) {
        const uint32_t i = a.triangle_image[t];
        for (int c = 0; c < 3; ++c) {
            const Vec3 x = corner(a, t, c);
            const V2 offset = 0.05 * V2(std::sin(3.0 * x.x() + 1.3 * i), std::cos(2.0 * x.y() + 0.7 * x.z() + 2.1 * i));
            uv[t][size_t(c)] += offset + V2(jitter(rng), jitter(rng));
        }
    }
    // Move one interior pixel vertex of two images: across the opposite edge of one of its triangles
    // (flipping it), onto the opposite edge's midpoint (degenerating it).
    size_t flipped = 0, degenerate = 0;
    for (uint32_t image : {0u, 5u}) {
        const AtlasImage& img = a.images[image];
        // A triangle from the middle of the image's list whose corner 0 has all six triangles around it.
        auto interior = [&](uint32_t t) {
            const auto px = a.corner_pixel(t, 0);
            const int u = px[0], r = px[1];
            return a.triangle_at(image, u, r, 0) >= 0 && a.triangle_at(image, u - 1, r, 0) >= 0 &&
                   a.triangle_at(image, u - 1, r, 1) >= 0 && a.triangle_at(image, u, r - 1, 0) >= 0 &&
                   a.triangle_at(image, u, r - 1, 1) >= 0 && a.triangle_at(image, u - 1, r - 1, 1) >= 0;
        };
        uint32_t t = img.first_triangle + img.triangle_count / 2;
        while (t < img.first_triangle + img.triangle_count && !interior(t)) ++t;
        ASSERT_LT(t, img.first_triangle + img.triangle_count);
        const auto px = a.corner_pixel(t, 0);
        const V2 p1 = uv[t][1], p2 = uv[t][2], p0 = uv[t][0];
        const V2 mid = 0.5 * (p1 + p2);
        const V2 target = image == 0 ? mid + (mid - p0) * 0.3 : mid;
        const V2 shift = target - p0;
        // Every copy of that pixel vertex in this image moves alike (the image stays seamless).
        for (uint32_t s = img.first_triangle; s < img.first_triangle + img.triangle_count; ++s)
            for (int c = 0; c < 3; ++c)
                if (a.corner_pixel(s, c) == px) uv[s][size_t(c)] += shift;
        (image == 0 ? flipped : degenerate) += 1;
    }
    const Parametrization p = make_param(a, uv, std::vector<int>(a.triangle_count(), 0), translation_only, quad_size());
    const QuadExtraction q = extract_quads(a, p, source_);
    expect_torus_grid(q, torus_, *source_, true, 0.15);
    // Set aside, then untangled in place (a single moved vertex inside its image is easily re-embedded).
    EXPECT_GE(q.stats.set_aside_triangles + q.stats.untangled_triangles, 2u);
    EXPECT_EQ(flipped + degenerate, 2u);
}

// The contract asks for edges sorted by (a, b) with a < b; given in any order and either way round (with
// the transition inverted), the mesh is the same.
TEST_F(QuadTorus, EdgesInAnyOrderGiveTheSameMesh) {
    const Atlas& a = *atlas_;
    const Parametrization p = make_param(a, torus_.corners(a), std::vector<int>(a.triangle_count(), 0), translation_only, quad_size());
    Parametrization shuffled = p;
    std::mt19937 rng(5);
    std::shuffle(shuffled.edges.begin(), shuffled.edges.end(), rng);
    for (size_t k = 0; k < shuffled.edges.size(); k += 2) {
        ParamEdge& e = shuffled.edges[k];
        std::swap(e.a, e.b);
        e.translation = {-e.translation[0], -e.translation[1]};  // rotation 0: the inverse is the negation
    }
    const QuadExtraction q1 = extract_quads(a, p, source_), q2 = extract_quads(a, shuffled, source_);
    EXPECT_EQ(q1.mesh.face_vertices, q2.mesh.face_vertices);
    EXPECT_EQ(q1.mesh.positions, q2.mesh.positions);
    EXPECT_EQ(q2.stats.quads, size_t(torus_.n1 * torus_.n2));
}

// One image's coordinates replaced by noise (tens of quads across a triangle): the image is set aside and
// the others give the same mesh.
TEST_F(QuadTorus, GarbageInOneImageIsSetAside) {
    const Atlas& a = *atlas_;
    std::vector<std::array<V2, 3>> uv = torus_.corners(a);
    std::mt19937 rng(11);
    std::uniform_real_distribution<double> noise(-30.0, 30.0);
    const AtlasImage& img = a.images[3];
    for (uint32_t t = img.first_triangle; t < img.first_triangle + img.triangle_count; ++t)
        for (int c = 0; c < 3; ++c) uv[t][size_t(c)] = V2(noise(rng), noise(rng));
    const Parametrization p = make_param(a, uv, std::vector<int>(a.triangle_count(), 0), translation_only, quad_size());
    const QuadExtraction q = extract_quads(a, p, source_);
    expect_torus_grid(q, torus_, *source_, true);
    EXPECT_GE(q.stats.set_aside_triangles, img.triangle_count / 2);
}

// A fold of the map itself, so in every image that sees the spot (as the solver's folds are): u is pushed
// back towards u0 near (u0, v0), u' = u - k w (u - u0) with w a Gaussian bump, so du'/du = 1 - k < 0 at
// the centre and a few triangles of each image there are flipped. No image is free of the fold, so leaving
// it to other images would leave a hole; untangled in place, the mesh is the whole closed torus.
TEST_F(QuadTorus, FoldInEveryImageIsUntangled) {
    const Atlas& a = *atlas_;
    std::vector<std::array<V2, 3>> uv = torus_.corners(a);
    const V2 centre(5.43, 2.61);
    const double k = 2.0, sigma = 0.5;
    size_t flipped = 0;
    for (auto& tri : uv) {
        for (V2& q : tri) {
            V2 d = q - centre;  // to the nearest copy of the centre
            d.x() -= torus_.n1 * std::round(d.x() / torus_.n1);
            d.y() -= torus_.n2 * std::round(d.y() / torus_.n2);
            q.x() -= k * std::exp(-d.squaredNorm() / (sigma * sigma)) * d.x();
        }
        const V2 e1 = tri[1] - tri[0], e2 = tri[2] - tri[0];
        flipped += e1.x() * e2.y() - e1.y() * e2.x() < 0.0;
    }
    ASSERT_GT(flipped, 4u);  // the fold is there, in more than one image
    const Parametrization p = make_param(a, uv, std::vector<int>(a.triangle_count(), 0), translation_only, quad_size());
    const QuadExtraction q = extract_quads(a, p, source_);
    const MeshCheck c = check_mesh(q.mesh);
    EXPECT_TRUE(c.closed_manifold()) << summary(q) << " boundary " << c.boundary_edges;
    EXPECT_EQ(c.euler, 0);  // genus 1
    EXPECT_EQ(c.components, 1u);
    EXPECT_EQ(c.non_quads, 0u);
    // The untangled map covers the same parametric area, so it holds the same integer points: the grid.
    EXPECT_EQ(c.faces, size_t(torus_.n1) * size_t(torus_.n2));
    EXPECT_GT(q.stats.untangled_regions, 1u);
    EXPECT_GT(c.signed_volume, 0.0);
}

// The parametrization without any cross-image edge over a quarter of the torus: the copies of a vertex
// there are not linked by the merge; tracing finds them (a line and the line back end at different copies)
// and joins them, so the mesh is the same.
TEST_F(QuadTorus, MissingCrossImageEdgesAreRepairedByTracing) {
    const Atlas& a = *atlas_;
    Parametrization p = make_param(a, torus_.corners(a), std::vector<int>(a.triangle_count(), 0), translation_only, quad_size());
    auto in_region = [&](uint32_t t) { return corner(a, t, 0).x() > 0.6 && corner(a, t, 0).y() > 0.0; };
    const size_t before = p.edges.size();
    p.edges.erase(std::remove_if(p.edges.begin(), p.edges.end(),
                                 [&](const ParamEdge& e) { return !e.same_image && (in_region(e.a) || in_region(e.b)); }),
                  p.edges.end());
    ASSERT_LT(p.edges.size(), before);
    const QuadExtraction q = extract_quads(a, p, source_);
    expect_torus_grid(q, torus_, *source_, true);
    EXPECT_GT(q.stats.repair_merges, 0u);
}

// ---------------------------------------------------------------------------------------------------------
void expect_box_grid(const QuadExtraction& q, const BoxCase& box, const CsgSource& src, double pixel) {
    const MeshCheck c = check_mesh(q.mesh);
    const auto& n = box.n;
    const size_t expected = 2 * size_t(n[0] * n[1] + n[1] * n[2] + n[2] * n[0]);
    EXPECT_EQ(c.faces, expected) << summary(q);
    EXPECT_EQ(c.non_quads, 0u);
    EXPECT_TRUE(c.closed_manifold()) << "boundary " << c.boundary_edges << " nonmanifold " << c.nonmanifold_edges
                                     << " same-direction " << c.same_direction_edges << " nonmanifold vertices "
                                     << c.nonmanifold_vertices;
    EXPECT_EQ(c.euler, 2);  // genus 0
    EXPECT_EQ(c.components, 1u);
    EXPECT_EQ(c.valence_count(3), 8);
    EXPECT_EQ(c.valence_count(4), int(c.vertices) - 8);
    // Vertices on a crease come from triangles cutting across it, so they sit a fraction of a pixel inside.
    EXPECT_NEAR(c.signed_volume, box.size().prod(), 0.03 * box.size().prod());
    // Every vertex on the box, at an integer point of its face's chart: within half a pixel (a vertex on a
    // crease comes from a triangle cutting across it), within a pixel and a half next to a box corner (where
    // the parametrization's singular vertex is the pixel nearest the corner, not the corner).
    const Vec3 shift = 0.5 * box.size();
    double worst = 0.0, worst_grid = 0.0, worst_near_corner = 0.0;
    for (const Vec3& p : q.mesh.positions) {
        worst = std::max(worst, std::abs(src.signed_distance(p)));
        const Vec3 b = p + shift;
        const V2 m = box.chart(box.face_of_point(b), b);
        const double off = (m - V2(m.array().round())).norm() * box.s.minCoeff();  // scene units
        const Vec3 to_corner = (b.array() - 0.5 * box.size().array()).abs().matrix() - 0.5 * box.size();
        (to_corner.norm() < 1.01 * box.s.maxCoeff() ? worst_near_corner : worst_grid) =
            std::max(to_corner.norm() < 1.01 * box.s.maxCoeff() ? worst_near_corner : worst_grid, off);
    }
    EXPECT_LT(worst, 1e-6);
    EXPECT_LT(worst_grid, 0.5 * pixel);
    EXPECT_LT(worst_near_corner, 1.5 * pixel);
}

TEST(QuadBox, PerFaceChartsGiveTheRegularGrid) {
    BoxCase box;
    const BoxSetup b = make_box_setup(box, 24);
    const QuadExtraction q = extract_quads(b.atlas, b.param, b.source.get());
    expect_box_grid(q, box, *b.source, b.pixel);
    EXPECT_GE(q.stats.singular_vertices, 8u);
    std::printf("box %zu triangles: %zu grid points -> %zu vertices, %zu quads, %zu singular fans, %.3f s\n",
                b.atlas.triangle_count(), q.stats.grid_points, q.stats.vertices, q.stats.quads, q.stats.singular_vertices,
                q.stats.seconds);
}

// A sphere with the cube map: a smooth surface with eight valence-3 vertices where the cube's corners
// project, each on a pixel of the corner views (the parametrization puts singular vertices on pixels).
void expect_sphere_grid(const QuadExtraction& q, const BoxSetup& b, int n) {
    const MeshCheck c = check_mesh(q.mesh);
    EXPECT_EQ(c.faces, size_t(6 * n * n)) << summary(q);
    EXPECT_EQ(c.non_quads, 0u);
    EXPECT_TRUE(c.closed_manifold()) << "boundary " << c.boundary_edges << " nonmanifold " << c.nonmanifold_edges
                                     << " same-direction " << c.same_direction_edges << " nonmanifold vertices "
                                     << c.nonmanifold_vertices;
    EXPECT_EQ(c.euler, 2);
    EXPECT_EQ(c.components, 1u);
    EXPECT_EQ(c.valence_count(3), 8);
    EXPECT_EQ(c.valence_count(4), int(c.vertices) - 8);
    EXPECT_GT(c.signed_volume, 0.0);
    double worst = 0.0;
    for (const Vec3& p : q.mesh.positions) worst = std::max(worst, std::abs(p.norm() - 1.0));
    EXPECT_LT(worst, 1e-6);
}

// A sphere with the cube map: a smooth surface with eight valence-3 vertices where the cube's corners
// project, each on a pixel of the corner views (the parametrization puts singular vertices on pixels).
TEST(QuadSphere, CubeMapGivesSixGridsAndEightValence3Vertices) {
    const int n = 5;
    const BoxSetup b = make_sphere_setup(1.0, n, 48);
    const QuadExtraction q = extract_quads(b.atlas, b.param, b.source.get());
    expect_sphere_grid(q, b, n);
    EXPECT_TRUE(q.problems.empty()) << summary(q);
    // Away from the cube corners, every vertex is at an integer point of the cube map (within a pixel).
    double worst_grid = 0.0;
    for (const Vec3& p : q.mesh.positions) {
        const Vec3 cube = p / p.cwiseAbs().maxCoeff() + Vec3::Ones();
        const Vec3 from_corner = (cube - Vec3::Ones()).cwiseAbs() - Vec3::Ones();
        if (from_corner.norm() < 2.5 / n) continue;
        const V2 m = b.box.chart(b.box.face_of_point(cube), cube);
        worst_grid = std::max(worst_grid, (m - V2(m.array().round())).norm());
    }
    EXPECT_LT(worst_grid * (0.5 * kPi / n), b.pixel);

    // A smooth offset of up to 0.1 quad per image (cross-image residuals up to 0.2) displaces every image
    // against its singular vertices, which sit on integer points: the triangles around those fold and are
    // set aside, and the other images give the same mesh.
    Parametrization noisy = b.param;
    for (uint32_t t = 0; t < b.atlas.triangle_count(); ++t)
        for (int c = 0; c < 3; ++c) {
            const Vec3 x = corner(b.atlas, t, c);
            const double i = b.atlas.triangle_image[t];
            noisy.corner_uv[t][size_t(c)] += 0.1 * V2(std::sin(3.0 * x.x() + 1.3 * i), std::cos(2.0 * x.y() + 0.7 * x.z() + 2.1 * i));
        }
    const QuadExtraction qn = extract_quads(b.atlas, noisy, b.source.get());
    expect_sphere_grid(qn, b, n);
    EXPECT_GT(qn.stats.set_aside_triangles, 0u);
}

// Two sheets 0.4 apart (closer than merge_distance = 0.5 quad sizes), joined only along the rim.
TEST(QuadBox, ThinPlateSheetsAreNotJoined) {
    BoxCase plate;
    plate.n = {3, 3, 1};
    plate.s = Vec3(1.0, 1.0, 0.4);
    const BoxSetup b = make_box_setup(plate, 44);
    const QuadExtraction q = extract_quads(b.atlas, b.param, b.source.get());
    expect_box_grid(q, plate, *b.source, b.pixel);
}

// ---------------------------------------------------------------------------------------------------------
// An open square [-0.6, 10.6]^2 in z = 0, seen by two views: one aligned with the grid (many pixel vertices
// and rows fall exactly on integer lines), one turned and tilted. Their overlap (x in about [5.2, 5.75]) is
// narrower than a quad, so the column of quads x in [5, 6] lies in neither image alone.
TEST(QuadOpenSquare, TwoOverlappingViewsGiveOneGridWithOneBoundaryLoop) {
    const RangeImageSet set = open_square_views();
    const Atlas a = build_atlas(set);
    ASSERT_EQ(a.images.size(), 2u);
    std::vector<std::array<V2, 3>> uv(a.triangle_count());
    for (uint32_t t = 0; t < a.triangle_count(); ++t)
        for (int c = 0; c < 3; ++c) uv[t][size_t(c)] = corner(a, t, c).head<2>();
    // Both images must cover the square together: every grid x has triangles in one of them.
    const Parametrization p = make_param(a, uv, std::vector<int>(a.triangle_count(), 0), translation_only, 1.0);
    const QuadExtraction q = extract_quads(a, p, nullptr);
    const MeshCheck c = check_mesh(q.mesh);
    EXPECT_EQ(c.faces, 100u) << summary(q);
    EXPECT_EQ(c.non_quads, 0u);
    EXPECT_EQ(c.vertices, 121u);
    EXPECT_EQ(c.boundary_edges, 40u);
    EXPECT_EQ(c.nonmanifold_edges + c.same_direction_edges + c.nonmanifold_vertices + c.degenerate_faces, 0u);
    EXPECT_EQ(c.euler, 1);
    EXPECT_EQ(c.valence_count(4), 81);
    EXPECT_EQ(c.valence_count(3), 36);
    EXPECT_EQ(c.valence_count(2), 4);
    EXPECT_EQ(q.stats.boundary_loops, 1u);
    // Vertices at the integer points, faces facing +z.
    for (const Vec3& x : q.mesh.positions) {
        EXPECT_NEAR(x.x(), std::round(x.x()), 1e-5);
        EXPECT_NEAR(x.y(), std::round(x.y()), 1e-5);
    }
    for (size_t f = 0; f < q.mesh.face_count(); ++f) {
        const uint32_t* v = q.mesh.face(f);
        const Vec3 nrm = (q.mesh.positions[v[1]] - q.mesh.positions[v[0]]).cross(q.mesh.positions[v[2]] - q.mesh.positions[v[0]]);
        EXPECT_GT(nrm.z(), 0.0);
    }
}

// The same views with a cone of five quads at the square's centre c (a pixel vertex of view 0): w =
// s (z - c)^(5/4), z = x + i y, conformal away from c, its branch cut along the ray to -x a same-image
// transition of a quarter turn. Every grid point of that map inside the covered square is one vertex, the
// centre with valence 5, every other interior vertex with valence 4.
TEST(QuadOpenSquare, ConeOfFiveQuadsAtAPixel) {
    const RangeImageSet set = open_square_views();
    const Atlas a = build_atlas(set);
    const std::complex<double> centre(5.0, 5.0);
    const double s = 0.5;
    auto w_of = [&](const Vec3& x, double reference_arg, bool use_reference) {
        const std::complex<double> z = std::complex<double>(x.x(), x.y()) - centre;
        double arg = std::arg(z);
        if (use_reference) arg += 2 * kPi * std::round((reference_arg - arg) / (2 * kPi));
        const std::complex<double> w = s * std::pow(std::abs(z), 1.25) * std::exp(std::complex<double>(0.0, 1.25 * arg));
        return std::make_pair(V2(w.real(), w.imag()), arg);
    };
    std::vector<std::array<V2, 3>> uv(a.triangle_count());
    for (uint32_t t = 0; t < a.triangle_count(); ++t) {
        // Corners unwrapped next to the corner furthest from the centre (the centre's own argument is arbitrary).
        int far = 0;
        for (int c = 1; c < 3; ++c)
            if ((corner(a, t, c).head<2>() - V2(5, 5)).norm() > (corner(a, t, far).head<2>() - V2(5, 5)).norm()) far = c;
        const double arg0 = w_of(corner(a, t, far), 0.0, false).second;
        for (int c = 0; c < 3; ++c) uv[t][size_t(c)] = w_of(corner(a, t, c), arg0, true).first;
    }
    const Parametrization p = make_param(a, uv, std::vector<int>(a.triangle_count(), 0), best_rotation, 1.0);
    const QuadExtraction q = extract_quads(a, p, nullptr);
    const MeshCheck c = check_mesh(q.mesh);
    EXPECT_EQ(c.non_quads, 0u) << summary(q);
    EXPECT_EQ(c.nonmanifold_edges + c.same_direction_edges + c.nonmanifold_vertices + c.degenerate_faces, 0u);
    EXPECT_EQ(c.components, 1u);
    EXPECT_EQ(c.euler, 1);  // a disk
    EXPECT_EQ(q.stats.boundary_loops, 1u);
    EXPECT_EQ(q.stats.singular_vertices, 1u);
    // The grid points of the map, brute force: integer w with its argument in (-5 pi / 4, 5 pi / 4], the
    // ones in the overlapping ranges counted on both sheets; z = c + (w / s)^(4/5).
    auto inner = [](const V2& x, double margin) {
        return x.x() > -0.6 + margin && x.x() < 10.6 - margin && x.y() > -0.6 + margin && x.y() < 10.6 - margin;
    };
    std::vector<V2> expected;
    for (int i = -12; i <= 12; ++i)
        for (int j = -12; j <= 12; ++j) {
            const double theta = std::atan2(double(j), double(i));
            for (double arg : {theta - 2 * kPi, theta, theta + 2 * kPi}) {
                if (!(arg > -1.25 * kPi && arg <= 1.25 * kPi) || (i == 0 && j == 0 && arg != theta)) continue;
                const double rho = std::pow(std::hypot(i, j) / s, 0.8);
                expected.push_back(V2(5.0 + rho * std::cos(0.8 * arg), 5.0 + rho * std::sin(0.8 * arg)));
            }
        }
    // Well inside (1.5 quads from the square's edge) every expected point is a vertex, and nothing else is.
    const double margin = 1.5;
    size_t expected_inside = 0, found_inside = 0;
    for (const V2& e : expected) expected_inside += inner(e, margin);
    for (const Vec3& x : q.mesh.positions) {
        if (!inner(x.head<2>(), margin)) continue;
        ++found_inside;
        double nearest = 1e9;
        for (const V2& e : expected) nearest = std::min(nearest, (e - x.head<2>()).norm());
        // The map is linear per triangle: off by the interpolation error of a curved map, far below a quad.
        EXPECT_LT(nearest, 0.01) << "a vertex at (" << x.x() << ", " << x.y() << ") off the grid";
    }
    EXPECT_EQ(found_inside, expected_inside);
    EXPECT_GT(expected_inside, 40u);
    // The centre has valence 5; every vertex inside has valence 4.
    std::vector<std::set<uint32_t>> neighbours(q.mesh.vertex_count());
    for (size_t f = 0; f < q.mesh.face_count(); ++f)
        for (uint32_t k = 0; k < q.mesh.face_size(f); ++k) {
            const uint32_t u = q.mesh.face(f)[k], v = q.mesh.face(f)[(k + 1) % q.mesh.face_size(f)];
            neighbours[u].insert(v);
            neighbours[v].insert(u);
        }
    size_t centre_found = 0;
    for (size_t v = 0; v < q.mesh.vertex_count(); ++v) {
        const V2 x = q.mesh.positions[v].head<2>();
        if (!inner(x, margin)) continue;
        if ((x - V2(5, 5)).norm() < 1e-6) {
            ++centre_found;
            EXPECT_EQ(neighbours[v].size(), 5u);
        } else {
            EXPECT_EQ(neighbours[v].size(), 4u) << "at (" << x.x() << ", " << x.y() << ")";
        }
    }
    EXPECT_EQ(centre_found, 1u);
}

// ---------------------------------------------------------------------------------------------------------
TEST(QuadExtractionInput, MismatchedParametrizationThrowsInputError) {
    CsgSource src(make_sphere(1.0), "sphere");
    const Atlas a = build_atlas(render(src, 16));
    Parametrization p;
    p.quad_size = 0.3;
    EXPECT_THROW(extract_quads(a, p, nullptr), InputError);
    p.active.assign(a.triangle_count(), 0);
    p.corner_uv.assign(a.triangle_count(), {});
    p.quad_size = 0.0;
    EXPECT_THROW(extract_quads(a, p, nullptr), InputError);
    p.quad_size = 0.3;
    QuadExtractionOptions o;
    o.merge_distance = -1.0;
    EXPECT_THROW(extract_quads(a, p, nullptr, o), InputError);
    // Nothing active: an empty mesh, no crash.
    const QuadExtraction q = extract_quads(a, p, nullptr);
    EXPECT_EQ(q.mesh.face_count(), 0u);
}

}  // namespace

// Timing at production size (not run by default): 26 views at 200 px of the torus, 9600 and 38400 quads.
TEST(QuadMeasure, DISABLED_TorusAt200) {
    CsgSource src(make_torus(1.0, 0.35), "torus");
    const auto t0 = std::chrono::steady_clock::now();
    const Atlas a = build_atlas(render(src, 200));
    const double atlas_s = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
    for (int scale : {1, 2}) {
        TorusCase torus;
        torus.n1 = 160 * scale;
        torus.n2 = 60 * scale;
        const Parametrization p = make_param(a, torus.corners(a), std::vector<int>(a.triangle_count(), 0), translation_only,
                                             2 * kPi / torus.n1);
        auto cpu_seconds = [] {
            rusage u;
            getrusage(RUSAGE_SELF, &u);
            return double(u.ru_utime.tv_sec + u.ru_stime.tv_sec) + 1e-6 * double(u.ru_utime.tv_usec + u.ru_stime.tv_usec);
        };
        const double cpu0 = cpu_seconds();
        QuadExtraction q = extract_quads(a, p, &src);
        for (int repeat = 0; repeat < 2; ++repeat) {  // the best of three (the machine is shared)
            QuadExtraction again = extract_quads(a, p, &src);
            if (again.stats.seconds < q.stats.seconds) q = std::move(again);
        }
        std::printf("cpu time per extraction %.3f s\n", (cpu_seconds() - cpu0) / 3.0);
        const MeshCheck c = check_mesh(q.mesh);
        std::printf("torus 200 px (atlas %.2f s): %zu triangles, %zu edges: %zu quads (expected %d), %zu vertices, closed "
                    "manifold %d, euler %ld, %zu problems; %.3f s (charts %.3f, grid points %.3f, merge %.3f, faces %.3f)\n",
                    atlas_s, a.triangle_count(), p.edges.size(), q.stats.quads, torus.n1 * torus.n2, q.stats.vertices,
                    int(c.closed_manifold()), c.euler, q.problems.size(), q.stats.seconds, q.stats.seconds_charts,
                    q.stats.seconds_grid_points, q.stats.seconds_merge, q.stats.seconds_faces);
        // The same with the cross-image noise of the perturbation test.
        std::vector<std::array<V2, 3>> uv = torus.corners(a);
        for (uint32_t t = 0; t < a.triangle_count(); ++t)
            for (int c = 0; c < 3; ++c) {
                const Vec3 x = corner(a, t, c);
                const uint32_t i = a.triangle_image[t];
                uv[t][size_t(c)] += 0.05 * V2(std::sin(3.0 * x.x() + 1.3 * i), std::cos(2.0 * x.y() + 0.7 * x.z() + 2.1 * i));
            }
        const Parametrization pn = make_param(a, uv, std::vector<int>(a.triangle_count(), 0), translation_only, 2 * kPi / torus.n1);
        const QuadExtraction qn = extract_quads(a, pn, &src);
        const MeshCheck cn = check_mesh(qn.mesh);
        std::printf("  with cross-image noise 0.05: %zu quads, closed manifold %d, euler %ld, %zu problems, %zu repair merges, "
                    "%zu completed edges; %.3f s\n",
                    qn.stats.quads, int(cn.closed_manifold()), cn.euler, qn.problems.size(), qn.stats.repair_merges,
                    qn.stats.completed_edges, qn.stats.seconds);
    }
}
