// The Embree mesh source against analytic answers: spheres and cubes built in code.
#include <gtest/gtest.h>

#include <tbb/parallel_for.h>

#include <chrono>
#include <cmath>
#include <iostream>

#include "rangequad/core/error.h"
#include "rangequad/io/mesh_io.h"
#include "rangequad/scene/mesh_source.h"

using namespace rangequad;

namespace {

const std::string kData = RQ_SHARED_DATA_DIR;

// UV sphere, outward by the right-hand rule: `rings` latitude bands, `segments` longitudes.
// 2 * segments * (rings - 1) triangles.
TriangleMesh uv_sphere(double radius, const Vec3& centre, int rings, int segments) {
    TriangleMesh m;
    m.vertices.push_back(centre + Vec3(0, 0, radius));  // north pole
    for (int i = 1; i < rings; ++i) {
        const double theta = M_PI * i / rings;
        for (int j = 0; j < segments; ++j) {
            const double phi = 2 * M_PI * j / segments;
            m.vertices.push_back(centre + radius * Vec3(std::sin(theta) * std::cos(phi),
                                                        std::sin(theta) * std::sin(phi), std::cos(theta)));
        }
    }
    m.vertices.push_back(centre + Vec3(0, 0, -radius));  // south pole
    const uint32_t south = static_cast<uint32_t>(m.vertices.size() - 1);
    auto ring = [&](int i, int j) { return static_cast<uint32_t>(1 + (i - 1) * segments + (j % segments)); };
    for (int j = 0; j < segments; ++j) m.triangles.push_back({0, ring(1, j), ring(1, j + 1)});
    for (int i = 1; i + 1 < rings; ++i)
        for (int j = 0; j < segments; ++j) {
            m.triangles.push_back({ring(i, j), ring(i + 1, j), ring(i + 1, j + 1)});
            m.triangles.push_back({ring(i, j), ring(i + 1, j + 1), ring(i, j + 1)});
        }
    for (int j = 0; j < segments; ++j) m.triangles.push_back({south, ring(rings - 1, j + 1), ring(rings - 1, j)});
    return m;
}

double signed_volume(const TriangleMesh& m) {
    double v = 0;
    for (const auto& t : m.triangles)
        v += m.vertices[t[0]].dot(m.vertices[t[1]].cross(m.vertices[t[2]])) / 6.0;
    return v;
}

void flip(std::array<uint32_t, 3>& t) { std::swap(t[1], t[2]); }

// The unit cube [0, 1]^3 as 12 triangles, outward.
TriangleMesh unit_cube() {
    TriangleMesh m;
    for (int i = 0; i < 8; ++i) m.vertices.emplace_back(i & 1, (i >> 1) & 1, (i >> 2) & 1);
    const uint32_t quads[6][4] = {{0, 2, 3, 1}, {4, 5, 7, 6}, {0, 1, 5, 4}, {2, 6, 7, 3}, {0, 4, 6, 2}, {1, 3, 7, 5}};
    for (const auto& q : quads) {
        m.triangles.push_back({q[0], q[1], q[2]});
        m.triangles.push_back({q[0], q[2], q[3]});
    }
    return m;
}

// Largest gap between the unit sphere and its tessellation: a triangle's plane is at sqrt(1 - R^2) from the
// centre, R its circumradius, at most half the (arc) diagonal of a latitude-longitude cell.
constexpr int kRings = 100, kSegments = 100;  // 19800 triangles
const double kChord = 1.0 - std::sqrt(1.0 - 0.25 * (std::pow(2 * M_PI / kSegments, 2) + std::pow(M_PI / kRings, 2)));

Ray ray_through(const Vec3& from, const Vec3& to) { return Ray{from, (to - from).normalized()}; }

void expect_alternating(const std::vector<RayHit>& hits, const Vec3& direction) {
    for (size_t k = 0; k < hits.size(); ++k) {
        if (k % 2 == 0) EXPECT_LT(hits[k].normal.dot(direction), 0) << "hit " << k << " must enter";
        else EXPECT_GT(hits[k].normal.dot(direction), 0) << "hit " << k << " must leave";
        EXPECT_NEAR(hits[k].normal.norm(), 1.0, 1e-12);
        if (k > 0) EXPECT_LE(hits[k - 1].t, hits[k].t);
    }
}

constexpr double kInf = std::numeric_limits<double>::infinity();

}  // namespace

TEST(MeshSource, SphereDiameterGivesTwoHitsWithOutwardNormals) {
    const TriangleMesh sphere = uv_sphere(1.0, Vec3(0.2, -0.1, 0.3), kRings, kSegments);
    ASSERT_GT(signed_volume(sphere), 0);
    const auto source = make_mesh_source(sphere, {}, "sphere");
    EXPECT_EQ(source->description(), "mesh sphere: 19800 triangles");
    EXPECT_TRUE(source->bounds().contains(Vec3(1.2, -0.1, 0.3)));
    const Vec3 c(0.2, -0.1, 0.3);
    std::vector<RayHit> hits;
    // The axis ray meets the equator ring exactly at vertices; the slanted one crosses faces.
    for (const Vec3& dir : {Vec3(1, 0, 0), Vec3(0.3, -0.7, 0.5).normalized(), Vec3(0, 0, -1)}) {
        SCOPED_TRACE(dir.transpose());
        const Ray ray{c - 3 * dir, dir};
        source->intersect_all(ray, 0, kInf, hits);
        ASSERT_EQ(hits.size(), 2u);
        EXPECT_NEAR(hits[0].t, 2.0, kChord);
        EXPECT_NEAR(hits[1].t, 4.0, kChord);
        EXPECT_GE(hits[0].t, 2.0 - 1e-12);  // the tessellation lies inside the sphere
        EXPECT_LE(hits[1].t, 4.0 + 1e-12);
        expect_alternating(hits, dir);
        for (const RayHit& h : hits) EXPECT_GT(h.normal.dot((ray.at(h.t) - c).normalized()), 0.998);
    }
    // [t_min, t_max] starting inside the sphere: only the leaving hit, still oriented outward.
    const Ray ray{c - 3 * Vec3::UnitY(), Vec3::UnitY()};
    source->intersect_all(ray, 3.0, kInf, hits);
    ASSERT_EQ(hits.size(), 1u);
    EXPECT_GT(hits[0].normal.dot(Vec3::UnitY()), 0);
    source->intersect_all(ray, 0, 1.0, hits);
    EXPECT_TRUE(hits.empty());
    source->intersect_all(Ray{c + Vec3(5, 5, 0), Vec3::UnitZ()}, -kInf, kInf, hits);  // misses
    EXPECT_TRUE(hits.empty());
    EXPECT_EQ(source->query_stats().rays, 6u);
    EXPECT_EQ(source->query_stats().unpaired_rays, 0u);
}

TEST(MeshSource, ParityFixesFlippedWindingAndTrustWindingKeepsIt) {
    TriangleMesh sphere = uv_sphere(1.0, Vec3::Zero(), kRings, kSegments);
    TriangleMesh half_flipped = sphere, inward = sphere;
    for (size_t f = 0; f < sphere.triangles.size(); ++f) {
        if (f % 2) flip(half_flipped.triangles[f]);
        flip(inward.triangles[f]);
    }
    const auto parity = make_mesh_source(half_flipped);
    const auto inward_parity = make_mesh_source(inward);
    MeshSourceOptions trust;
    trust.trust_winding = true;
    const auto inward_trusted = make_mesh_source(inward, trust);
    std::vector<RayHit> hits;
    for (int k = 0; k < 50; ++k) {
        const Vec3 dir = Vec3(std::cos(0.37 * k), std::sin(0.37 * k), 0.05 * k - 1.2).normalized();
        const Ray ray{-3 * dir + Vec3(0.1, 0.05 * std::sin(k), 0), dir};
        for (const SceneSource* s : {parity.get(), inward_parity.get()}) {
            s->intersect_all(ray, 0, kInf, hits);
            ASSERT_EQ(hits.size(), 2u);
            expect_alternating(hits, dir);
        }
        inward_trusted->intersect_all(ray, 0, kInf, hits);
        ASSERT_EQ(hits.size(), 2u);
        EXPECT_GT(hits[0].normal.dot(dir), 0);  // the file's (inward) winding, as asked
        EXPECT_LT(hits[1].normal.dot(dir), 0);
    }
}

TEST(MeshSource, DuplicatedFlippedFacesMergeIntoOneHit) {
    TriangleMesh sphere = uv_sphere(1.0, Vec3::Zero(), kRings, kSegments);
    const size_t n = sphere.triangles.size();
    for (size_t f = 0; f < n; ++f) {
        auto t = sphere.triangles[f];
        flip(t);
        sphere.triangles.push_back(t);
    }
    const auto source = make_mesh_source(sphere);
    std::vector<RayHit> hits;
    const Vec3 dir = Vec3(0.2, 0.9, -0.3).normalized();
    source->intersect_all(Ray{Vec3(0.05, 0.1, 0) - 4 * dir, dir}, 0, kInf, hits);
    ASSERT_EQ(hits.size(), 2u);
    expect_alternating(hits, dir);
    const SourceQueryStats stats = source->query_stats();
    EXPECT_EQ(stats.unpaired_rays, 0u);
    EXPECT_GE(stats.merged_hits, 2u);
}

TEST(MeshSource, OpenMeshCountsUnpairedRays) {
    TriangleMesh sphere = uv_sphere(1.0, Vec3::Zero(), kRings, kSegments);
    TriangleMesh holed = sphere;
    holed.triangles.clear();
    for (const auto& t : sphere.triangles) {
        const Vec3 centroid = (sphere.vertices[t[0]] + sphere.vertices[t[1]] + sphere.vertices[t[2]]) / 3;
        if (centroid.x() < 0.8) holed.triangles.push_back(t);  // a cap around +x is cut away
    }
    const auto source = make_mesh_source(holed);
    std::vector<RayHit> hits;
    size_t odd = 0, rays = 0;
    for (int i = 0; i < 21; ++i)
        for (int j = 0; j < 21; ++j) {
            const Vec3 origin(-2, -1.0 + 0.1 * i + 0.0123, -1.0 + 0.1 * j + 0.0071);
            source->intersect_all(Ray{origin, Vec3::UnitX()}, -kInf, kInf, hits);
            odd += hits.size() % 2;
            ++rays;
            // Through the hole (radius 0.6 around the x axis) only the far side is hit.
            const double r = std::hypot(origin.y(), origin.z());
            if (r < 0.55) EXPECT_EQ(hits.size(), 1u) << r;
            if (r > 0.65 && r < 0.95) EXPECT_EQ(hits.size(), 2u) << r;
        }
    const SourceQueryStats stats = source->query_stats();
    EXPECT_EQ(stats.rays, rays);
    EXPECT_GT(odd, 50u);
    EXPECT_EQ(stats.unpaired_rays, odd);
    // A ray that stays clear of the hole pairs up.
    source->intersect_all(Ray{Vec3(-0.3, -3, 0.1), Vec3::UnitY()}, -kInf, kInf, hits);
    EXPECT_EQ(hits.size(), 2u);
    EXPECT_EQ(source->query_stats().unpaired_rays, odd);
}

TEST(MeshSource, RaysThroughSharedEdgesAndVerticesGiveExactlyTwoHits) {
    const auto source = make_mesh_source(unit_cube(), {}, "cube");
    std::vector<RayHit> hits;
    struct Case {
        Vec3 origin, direction;
        double t_in, t_out;
    };
    const double s2 = std::sqrt(2.0), s3 = std::sqrt(3.0);
    const Case cases[] = {
        // Axis rays through the face centres: the diagonal shared by the face's two triangles.
        {Vec3(0.5, 0.5, -1), Vec3::UnitZ(), 1, 2},
        {Vec3(-1, 0.5, 0.5), Vec3::UnitX(), 1, 2},
        {Vec3(0.5, 2, 0.5), -Vec3::UnitY(), 1, 2},
        // Along a face diagonal, through the midpoints of two opposite vertical edges.
        {Vec3(-0.5, -0.5, 0.5), Vec3(1, 1, 0) / s2, 0.5 * s2, 1.5 * s2},
        // Through two opposite corners (up to 6 triangles meet there).
        {Vec3(-1, -1, -1), Vec3(1, 1, 1) / s3, s3, 2 * s3},
        // Axis rays through points on the diagonals off the centre.
        {Vec3(0.25, 0.25, 3), -Vec3::UnitZ(), 2, 3},
        {Vec3(0.75, 0.75, 3), -Vec3::UnitZ(), 2, 3},
    };
    for (const Case& c : cases) {
        SCOPED_TRACE(c.origin.transpose());
        source->intersect_all(Ray{c.origin, c.direction}, 0, kInf, hits);
        ASSERT_EQ(hits.size(), 2u);
        EXPECT_NEAR(hits[0].t, c.t_in, 1e-12);
        EXPECT_NEAR(hits[1].t, c.t_out, 1e-12);
        expect_alternating(hits, c.direction);
    }
    EXPECT_EQ(source->query_stats().unpaired_rays, 0u);
    EXPECT_GT(source->query_stats().merged_hits, 0u);
}

TEST(MeshSource, NestedSpheresGiveFourAlternatingHits) {
    TriangleMesh shell = uv_sphere(1.0, Vec3::Zero(), kRings, kSegments);
    const TriangleMesh inner = uv_sphere(0.5, Vec3::Zero(), kRings, kSegments);
    const uint32_t offset = static_cast<uint32_t>(shell.vertices.size());
    shell.vertices.insert(shell.vertices.end(), inner.vertices.begin(), inner.vertices.end());
    for (const auto& t : inner.triangles) shell.triangles.push_back({t[0] + offset, t[1] + offset, t[2] + offset});
    const auto source = make_mesh_source(shell);  // the inner sphere is wound outward too: parity decides
    std::vector<RayHit> hits;
    const Vec3 dir = Vec3(-0.4, 0.1, 0.8).normalized();
    const Ray ray{-3 * dir, dir};
    source->intersect_all(ray, 0, kInf, hits);
    ASSERT_EQ(hits.size(), 4u);
    const double expected[4] = {2.0, 2.5, 3.5, 4.0};
    for (int k = 0; k < 4; ++k) EXPECT_NEAR(hits[k].t, expected[k], kChord);
    expect_alternating(hits, dir);
    // The cavity's wall faces the centre.
    EXPECT_LT(hits[1].normal.dot(ray.at(hits[1].t).normalized()), -0.99);
    EXPECT_LT(hits[2].normal.dot(ray.at(hits[2].t).normalized()), -0.99);
    // Starting inside the material: parity still comes from the whole line.
    source->intersect_all(ray, 2.2, kInf, hits);
    ASSERT_EQ(hits.size(), 3u);
    EXPECT_GT(hits[0].normal.dot(dir), 0);
}

TEST(MeshSource, ConcurrentQueriesMatchSerial) {
    const auto source = make_mesh_source(uv_sphere(1.0, Vec3::Zero(), 60, 80));
    const int n = 64;
    std::vector<Ray> rays;
    for (int i = 0; i < n; ++i)
        for (int j = 0; j < n; ++j) {
            const Vec3 dir = Vec3(1, 0.3 * std::sin(i), 0.2 * std::cos(j)).normalized();
            rays.push_back(Ray{Vec3(-2, -1.1 + 2.2 * i / n, -1.1 + 2.2 * j / n), dir});
        }
    std::vector<std::vector<RayHit>> serial(rays.size()), parallel(rays.size());
    for (size_t r = 0; r < rays.size(); ++r) source->intersect_all(rays[r], 0, kInf, serial[r]);
    for (int repeat = 0; repeat < 4; ++repeat) {
        tbb::parallel_for(size_t(0), rays.size(), [&](size_t r) {
            source->intersect_all(rays[r], 0, kInf, parallel[r]);
        });
        for (size_t r = 0; r < rays.size(); ++r) {
            ASSERT_EQ(parallel[r].size(), serial[r].size()) << r;
            for (size_t k = 0; k < serial[r].size(); ++k) {
                EXPECT_EQ(parallel[r][k].t, serial[r][k].t);
                EXPECT_EQ(parallel[r][k].normal, serial[r][k].normal);
            }
        }
    }
    EXPECT_EQ(source->query_stats().rays, 5 * rays.size());
}

TEST(MeshSource, ClosestPointAndSignedDistanceOnASphere) {
    const auto source = make_mesh_source(uv_sphere(1.0, Vec3::Zero(), kRings, kSegments));
    ASSERT_TRUE(source->has_distance());
    for (int k = 0; k < 40; ++k) {
        const Vec3 u = Vec3(std::sin(1.3 * k + 0.2), std::cos(0.7 * k), std::sin(0.31 * k) - 0.2).normalized();
        for (double r : {0.0, 0.3, 0.9, 1.2, 2.5}) {
            SCOPED_TRACE(r);
            const Vec3 p = r * u;
            const Vec3 q = source->closest_point(p);
            EXPECT_LE(q.norm(), 1.0 + 1e-12);          // on the tessellation, inside the sphere
            EXPECT_GE(q.norm(), 1.0 - kChord - 1e-12);
            if (r > 0) EXPECT_GT(q.normalized().dot(u), 0.999);
            EXPECT_NEAR(source->signed_distance(p), r - 1.0, kChord + 1e-9);
        }
    }
}

TEST(MeshSource, RejectsEmptyAndBrokenMeshes) {
    EXPECT_THROW(make_mesh_source(TriangleMesh{}), InputError);
    TriangleMesh bad = unit_cube();
    bad.triangles[3][1] = 8;
    try {
        make_mesh_source(bad, {}, "bad");
        FAIL() << "no exception";
    } catch (const InputError& e) {
        EXPECT_STREQ(e.what(), "bad: make_mesh_source: triangle 3 has vertex index 8, out of range (the mesh has 8 "
                               "vertices)");
    }
    EXPECT_THROW(load_mesh_source(kData + "/mesh/does-not-exist.obj"), IoError);
}

namespace {

// Shoots a res x res orthographic grid through the bounds along each axis; returns the unpaired fraction.
double unpaired_fraction(const SceneSource& source, int res) {
    const Box3 b = source.bounds();
    const size_t before_rays = source.query_stats().rays, before = source.query_stats().unpaired_rays;
    std::vector<RayHit> hits;
    for (int axis = 0; axis < 3; ++axis) {
        const int u = (axis + 1) % 3, v = (axis + 2) % 3;
        for (int i = 0; i < res; ++i)
            for (int j = 0; j < res; ++j) {
                Vec3 o = b.min() - Vec3::Constant(0.01 * b.diagonal().norm());
                o[u] = b.min()[u] + (i + 0.5) / res * b.sizes()[u];
                o[v] = b.min()[v] + (j + 0.5) / res * b.sizes()[v];
                source.intersect_all(Ray{o, Vec3::Unit(axis)}, 0, kInf, hits);
            }
    }
    const SourceQueryStats s = source.query_stats();
    return double(s.unpaired_rays - before) / double(s.rays - before_rays);
}

}  // namespace

TEST(MeshSource, HomerSoupHasFewUnpairedRays) {
    const TriangleMesh soup = read_triangle_mesh(kData + "/soup/homer_soup.stl");
    const auto plain = make_mesh_source(soup);
    // The soup's corners are jittered by up to 1e-4 x diagonal and 5% of its faces are separately jittered
    // duplicates: a tolerance above twice the jitter merges the double layers.
    MeshSourceOptions soup_options;
    soup_options.merge_tolerance = 5e-4;
    const auto tolerant = make_mesh_source(soup, soup_options);
    const double default_fraction = unpaired_fraction(*plain, 128);
    const double soup_fraction = unpaired_fraction(*tolerant, 128);
    std::cout << "[ homer_soup ] unpaired rays: " << 100 * default_fraction << "% (merge_tolerance 1e-7), "
              << 100 * soup_fraction << "% (merge_tolerance 5e-4)\n";
    RecordProperty("unpaired_percent_default", std::to_string(100 * default_fraction));
    RecordProperty("unpaired_percent_soup", std::to_string(100 * soup_fraction));
    EXPECT_LT(soup_fraction, 0.02);
}

TEST(MeshSource, BunnyGridPairsUpAndReportsThroughput) {
    const auto source = load_mesh_source(kData + "/mesh/bunny.obj");
    EXPECT_EQ(source->description(), "mesh " + kData + "/mesh/bunny.obj: 3674 triangles");
    const Box3 b = source->bounds();
    const int res = 256;
    const Vec3 dir = Vec3(0.3, -0.2, 1).normalized();
    const Vec3 u = dir.unitOrthogonal(), v = dir.cross(u);
    const double half = 0.55 * b.diagonal().norm();
    std::vector<Ray> rays;
    for (int i = 0; i < res; ++i)
        for (int j = 0; j < res; ++j)
            rays.push_back(Ray{b.center() - 2 * half * dir + half * ((2.0 * i / res - 1) * u + (2.0 * j / res - 1) * v),
                               dir});
    std::atomic<size_t> total_hits{0};
    const auto start = std::chrono::steady_clock::now();
    tbb::parallel_for(tbb::blocked_range<size_t>(0, rays.size()), [&](const tbb::blocked_range<size_t>& r) {
        std::vector<RayHit> hits;
        hits.reserve(16);
        size_t local = 0;
        for (size_t k = r.begin(); k < r.end(); ++k) {
            source->intersect_all(rays[k], 0, kInf, hits);
            local += hits.size();
        }
        total_hits += local;
    });
    const double seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
    std::cout << "[ bunny ] " << rays.size() << " rays, " << total_hits << " hits in " << seconds << " s: "
              << total_hits / seconds / 1e6 << " M hits/s\n";
    const SourceQueryStats stats = source->query_stats();
    EXPECT_EQ(stats.rays, rays.size());
    EXPECT_GT(total_hits.load(), rays.size() / 4);
    // A closed 2-manifold: only rays grazing a silhouette edge exactly can fail to pair.
    EXPECT_LE(stats.unpaired_rays, rays.size() / 10000);
}
