// VDB scene source: analytic level sets written with write_level_set_vdb, and the shared fandisk / skull files.
#include <gtest/gtest.h>

#include <atomic>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <iterator>
#include <random>
#include <string>
#include <vector>

#include <tbb/parallel_for.h>

#include "rangequad/core/error.h"
#include "rangequad/scene/vdb_source.h"

namespace fs = std::filesystem;
using namespace rangequad;

namespace {

const std::string kData = RQ_SHARED_DATA_DIR;
const std::string kFandisk = kData + "/vdb/fandisk.vdb";
const std::string kSkull = kData + "/vdb/skull_ct.vdb";
constexpr double kVoxel = 0.02;
constexpr double kPi = 3.14159265358979323846;

fs::path temp_dir() {
    static const fs::path dir = [] {
        fs::path d = fs::temp_directory_path() /
                     ("rangequad_test_vdb_" + std::to_string(std::random_device{}()) + "_" +
                      std::to_string(std::chrono::steady_clock::now().time_since_epoch().count()));
        fs::create_directories(d);
        return d;
    }();
    return dir;
}

double sphere_sdf(const Vec3& p) { return p.norm() - 1.0; }
double hollow_sdf(const Vec3& p) { return std::max(p.norm() - 1.0, 0.6 - p.norm()); }

const std::string& sphere_file() {
    static const std::string path = [] {
        const std::string p = (temp_dir() / "sphere.vdb").string();
        write_level_set_vdb(sphere_sdf, Box3(Vec3::Constant(-1.1), Vec3::Constant(1.1)), kVoxel, p, "sphere");
        return p;
    }();
    return path;
}

const std::string& hollow_file() {
    static const std::string path = [] {
        const std::string p = (temp_dir() / "hollow.vdb").string();
        write_level_set_vdb(hollow_sdf, Box3(Vec3::Constant(-1.1), Vec3::Constant(1.1)), kVoxel, p, "hollow");
        return p;
    }();
    return path;
}

double angle_degrees(const Vec3& a, const Vec3& b) {
    return std::acos(std::clamp(a.normalized().dot(b.normalized()), -1.0, 1.0)) * 180.0 / kPi;
}

std::string read_bytes(const std::string& path) {
    std::ifstream in(path, std::ios::binary);
    return std::string(std::istreambuf_iterator<char>(in), {});
}

void write_bytes(const std::string& path, const std::string& bytes) {
    std::ofstream out(path, std::ios::binary);
    out << bytes;
}

// Replaces every occurrence of `from` by `to` (same length: the file's layout stays valid). OpenVDB stores
// metadata names, type names and string values uncompressed, so this edits them without OpenVDB.
std::string replace_all_same_length(std::string bytes, const std::string& from, const std::string& to) {
    EXPECT_EQ(from.size(), to.size());
    size_t count = 0;
    for (size_t pos = bytes.find(from); pos != std::string::npos; pos = bytes.find(from, pos + to.size())) {
        bytes.replace(pos, from.size(), to);
        ++count;
    }
    EXPECT_GT(count, 0u) << "'" << from << "' not found";
    return bytes;
}

std::string error_message(const std::function<void()>& f) {
    try {
        f();
    } catch (const std::exception& e) {
        return e.what();
    }
    return "(no exception)";
}

// Rays from a sphere of radius 3 towards random points inside radius 1.2.
std::vector<Ray> random_rays(int n, unsigned seed) {
    std::mt19937 rng(seed);
    std::normal_distribution<double> normal;
    std::uniform_real_distribution<double> unit(0, 1);
    std::vector<Ray> rays;
    for (int i = 0; i < n; ++i) {
        const Vec3 from = 3.0 * Vec3(normal(rng), normal(rng), normal(rng)).normalized();
        const Vec3 to = 1.2 * std::cbrt(unit(rng)) * Vec3(normal(rng), normal(rng), normal(rng)).normalized();
        rays.push_back({from, (to - from).normalized()});
    }
    return rays;
}

// Checks the hits alternate entering / leaving, starting with `first_entering`.
void expect_alternating(const Ray& ray, const std::vector<RayHit>& hits, bool first_entering) {
    for (size_t i = 0; i < hits.size(); ++i) {
        const bool entering = (i % 2 == 0) == first_entering;
        if (entering)
            EXPECT_LT(hits[i].normal.dot(ray.direction), 0) << "hit " << i;
        else
            EXPECT_GT(hits[i].normal.dot(ray.direction), 0) << "hit " << i;
        if (i > 0) EXPECT_GT(hits[i].t, hits[i - 1].t);
        EXPECT_NEAR(hits[i].normal.norm(), 1.0, 1e-9);
    }
}

}  // namespace

TEST(VdbSource, SphereHitsOnTheAnalyticSurfaceWithAnalyticNormals) {
    const auto source = load_vdb_source(sphere_file());
    EXPECT_TRUE(source->has_distance());
    EXPECT_NE(source->description().find("grid 'sphere' (level set, voxel 0.02)"), std::string::npos)
        << source->description();
    std::vector<RayHit> hits;
    size_t total = 0, tangent = 0;
    for (const Ray& ray : random_rays(2000, 17)) {
        source->intersect_all(ray, 0, 10, hits);
        // Analytic: the line's distance from the centre decides 0 or 2 crossings.
        const double closest = (ray.origin - ray.origin.dot(ray.direction) * ray.direction).norm();
        if (std::abs(closest - 1.0) < 0.05 * kVoxel) {
            ++tangent;  // grazing within the interpolant's error of the sphere: either answer is right
        } else {
            ASSERT_EQ(hits.size(), closest < 1.0 ? 2u : 0u) << "closest approach " << closest;
        }
        if (hits.size() == 2) expect_alternating(ray, hits, true);
        for (const RayHit& h : hits) {
            const Vec3 p = ray.at(h.t);
            EXPECT_LT(std::abs(p.norm() - 1.0), 0.25 * kVoxel) << "hit at radius " << p.norm();
            EXPECT_LT(angle_degrees(h.normal, p), 2.0);
            ++total;
        }
    }
    EXPECT_GT(total, 2000u);
    EXPECT_LT(tangent, 20u);
}

TEST(VdbSource, CentralRayGivesTwoHitsEvenWhenTheSurfaceIsOnASample) {
    const auto source = load_vdb_source(sphere_file());
    std::vector<RayHit> hits;
    // Along the x axis the surface (|x| = 1 = 50 voxels) lies exactly on voxel centres and cell faces.
    const Ray axis{Vec3(-3, 0, 0), Vec3::UnitX()};
    source->intersect_all(axis, 0, 10, hits);
    ASSERT_EQ(hits.size(), 2u);
    EXPECT_NEAR(hits[0].t, 2.0, 1e-6);
    EXPECT_NEAR(hits[1].t, 4.0, 1e-6);
    expect_alternating(axis, hits, true);
    // A diagonal through the centre, not aligned with the grid.
    const Ray diagonal{Vec3(-2, -1.7, -1.3), Vec3(2, 1.7, 1.3).normalized()};
    source->intersect_all(diagonal, 0, 10, hits);
    ASSERT_EQ(hits.size(), 2u);
    const double to_centre = Vec3(2, 1.7, 1.3).norm();
    EXPECT_NEAR(hits[0].t, to_centre - 1, 0.25 * kVoxel);
    EXPECT_NEAR(hits[1].t, to_centre + 1, 0.25 * kVoxel);
    expect_alternating(diagonal, hits, true);
}

TEST(VdbSource, HollowSphereGivesFourAlternatingHitsAlongADiameter) {
    const auto source = load_vdb_source(hollow_file());
    std::vector<RayHit> hits;
    const Ray ray{Vec3(-3, 0.013, -0.007), Vec3::UnitX()};
    source->intersect_all(ray, 0, 10, hits);
    ASSERT_EQ(hits.size(), 4u);
    const double expected[4] = {2.0, 2.4, 3.6, 4.0};
    for (int i = 0; i < 4; ++i) {
        EXPECT_LT(std::abs(ray.at(hits[i].t).norm() - (i == 0 || i == 3 ? 1.0 : 0.6)), 0.25 * kVoxel);
        EXPECT_NEAR(hits[i].t, expected[i], 0.01);
    }
    expect_alternating(ray, hits, true);
    // The cavity's normals point into the cavity (out of the solid shell).
    EXPECT_LT(angle_degrees(hits[1].normal, -ray.at(hits[1].t)), 2.0);
    EXPECT_LT(angle_degrees(hits[2].normal, -ray.at(hits[2].t)), 2.0);
    // Random rays through the shell: every hit on one of the two spheres, normals analytic.
    for (const Ray& r : random_rays(500, 5)) {
        source->intersect_all(r, 0, 10, hits);
        EXPECT_EQ(hits.size() % 2, 0u);
        for (const RayHit& h : hits) {
            const Vec3 p = r.at(h.t);
            const bool outer = p.norm() > 0.8;
            EXPECT_LT(std::abs(p.norm() - (outer ? 1.0 : 0.6)), 0.25 * kVoxel);
            EXPECT_LT(angle_degrees(h.normal, outer ? p : Vec3(-p)), 2.0);
        }
    }
}

TEST(VdbSource, MissesAndRaysStartingInside) {
    const auto source = load_vdb_source(hollow_file());
    std::vector<RayHit> hits;
    source->intersect_all({Vec3(-3, 1.2, 0), Vec3::UnitX()}, 0, 10, hits);
    EXPECT_TRUE(hits.empty());
    source->intersect_all({Vec3(-3, 0, 0), -Vec3::UnitX()}, 0, 10, hits);  // pointing away
    EXPECT_TRUE(hits.empty());
    source->intersect_all({Vec3(-3, 0, 0), Vec3::UnitX()}, 0, 1.9, hits);  // stops short
    EXPECT_TRUE(hits.empty());
    // t range: only the hits inside [t_min, t_max].
    source->intersect_all({Vec3(-3, 0, 0), Vec3::UnitX()}, 2.2, 3.8, hits);
    ASSERT_EQ(hits.size(), 2u);
    EXPECT_NEAR(hits[0].t, 2.4, 0.01);
    EXPECT_NEAR(hits[1].t, 3.6, 0.01);

    // Starting inside the shell at x = 0.8: towards +x it leaves at x = 1.
    const Ray out{Vec3(0.8, 0, 0), Vec3::UnitX()};
    source->intersect_all(out, 0, 10, hits);
    ASSERT_EQ(hits.size(), 1u);
    EXPECT_NEAR(hits[0].t, 0.2, 0.25 * kVoxel);
    expect_alternating(out, hits, false);
    // Towards -x: leaves into the cavity, enters the shell, leaves it.
    const Ray back{Vec3(0.8, 0, 0), -Vec3::UnitX()};
    source->intersect_all(back, 0, 10, hits);
    ASSERT_EQ(hits.size(), 3u);
    EXPECT_NEAR(hits[0].t, 0.2, 0.25 * kVoxel);
    EXPECT_NEAR(hits[1].t, 1.4, 0.25 * kVoxel);
    EXPECT_NEAR(hits[2].t, 1.8, 0.25 * kVoxel);
    expect_alternating(back, hits, false);
}

TEST(VdbSource, ThinWallAndGrazingRays) {
    // A plate 0.6 voxel thick, centred on a voxel plane: only the samples at x = 0 are inside.
    const double h = 0.05;
    const auto plate = [h](const Vec3& p) {
        return std::max({std::abs(p.x()) - 0.3 * h, std::abs(p.y()) - 1.0, std::abs(p.z()) - 1.0});
    };
    const std::string path = (temp_dir() / "plate.vdb").string();
    write_level_set_vdb(plate, Box3(Vec3(-0.2, -1.2, -1.2), Vec3(0.2, 1.2, 1.2)), h, path, "plate");
    const auto source = load_vdb_source(path);
    std::vector<RayHit> hits;
    // Across the wall: the trilinear interpolant is linear along x, so the crossings are at +-0.3 voxel.
    const Ray across{Vec3(-1, 0.0123, 0.031), Vec3::UnitX()};
    source->intersect_all(across, 0, 3, hits);
    ASSERT_EQ(hits.size(), 2u);
    EXPECT_NEAR(across.at(hits[0].t).x(), -0.3 * h, 1e-6);
    EXPECT_NEAR(across.at(hits[1].t).x(), 0.3 * h, 1e-6);
    expect_alternating(across, hits, true);
    // Grazing: 3 degrees off the wall's plane, the ray is inside the wall for about 11 voxels.
    const double a = 3.0 * kPi / 180.0;
    const Ray grazing{Vec3(-0.5 * std::sin(a), -0.5, 0.2), Vec3(std::sin(a), std::cos(a), 0)};
    source->intersect_all(grazing, 0, 3, hits);
    ASSERT_EQ(hits.size(), 2u);
    expect_alternating(grazing, hits, true);
    EXPECT_NEAR(grazing.at(hits[0].t).x(), -0.3 * h, 0.05 * h);
    EXPECT_NEAR(grazing.at(hits[1].t).x(), 0.3 * h, 0.05 * h);
}

TEST(VdbSource, SignedDistanceAndClosestPoint) {
    const auto source = load_vdb_source(sphere_file());
    for (const Vec3& p : {Vec3(0.95, 0.1, 0.05), Vec3(0.3, -0.7, 0.66), Vec3(-0.6, 0.6, 0.5)}) {
        EXPECT_NEAR(source->signed_distance(p), sphere_sdf(p), 0.01 * kVoxel) << p.transpose();
        const Vec3 q = source->closest_point(p);
        EXPECT_NEAR(q.norm(), 1.0, 0.01 * kVoxel);
        EXPECT_LT(angle_degrees(q, p), 0.5);
    }
    // Beyond the narrow band: +-background, and closest_point still finds the surface.
    EXPECT_NEAR(source->signed_distance(Vec3(3, 0, 0)), 3 * kVoxel, 1e-7);
    EXPECT_NEAR(source->signed_distance(Vec3(0.1, 0, 0)), -3 * kVoxel, 1e-7);
    for (const Vec3& p : {Vec3(3, 0.5, 0), Vec3(0.1, 0.2, -0.1)}) {
        const Vec3 q = source->closest_point(p);
        EXPECT_NEAR(q.norm(), 1.0, 0.01 * kVoxel);
        EXPECT_LT(angle_degrees(q, p), 1.0) << p.transpose() << " -> " << q.transpose();
    }
    const Box3 b = source->bounds();
    for (int a = 0; a < 3; ++a) {
        EXPECT_NEAR(b.min()[a], -1 - 2 * kVoxel, kVoxel);
        EXPECT_NEAR(b.max()[a], 1 + 2 * kVoxel, kVoxel);
    }
}

TEST(VdbSource, WriteLevelSetRejectsBadArguments) {
    const std::string path = (temp_dir() / "bad.vdb").string();
    const Box3 box(Vec3::Constant(-1), Vec3::Constant(1));
    EXPECT_THROW(write_level_set_vdb(sphere_sdf, box, 0.0, path), InputError);
    EXPECT_THROW(write_level_set_vdb(sphere_sdf, box, 0.1, path, "s", -1.0), InputError);
    EXPECT_THROW(write_level_set_vdb(sphere_sdf, Box3(), 0.1, path), InputError);
    EXPECT_FALSE(fs::exists(path));
    EXPECT_THROW(write_level_set_vdb(sphere_sdf, box, 0.1, (temp_dir() / "no" / "dir.vdb").string()), IoError);
}

TEST(VdbSource, ConcurrentQueriesMatchSerial) {
    const auto source = load_vdb_source(hollow_file());
    const std::vector<Ray> rays = random_rays(4000, 99);
    std::vector<std::vector<RayHit>> serial(rays.size()), parallel(rays.size());
    for (size_t i = 0; i < rays.size(); ++i) source->intersect_all(rays[i], 0, 10, serial[i]);
    tbb::parallel_for(size_t(0), rays.size(), [&](size_t i) { source->intersect_all(rays[i], 0, 10, parallel[i]); });
    size_t total = 0;
    for (size_t i = 0; i < rays.size(); ++i) {
        ASSERT_EQ(serial[i].size(), parallel[i].size()) << "ray " << i;
        for (size_t k = 0; k < serial[i].size(); ++k) {
            EXPECT_EQ(serial[i][k].t, parallel[i][k].t);
            EXPECT_EQ(serial[i][k].normal, parallel[i][k].normal);
        }
        total += serial[i].size();
    }
    EXPECT_GT(total, 4000u);
    EXPECT_EQ(source->query_stats().rays, 2 * rays.size());
}

TEST(VdbSource, Fandisk) {
    const auto source = load_vdb_source(kFandisk);
    // The manifest names the grid mesh2ls_fandisk; the file holds mesh2ls_tmp_fandisk (vdb_tool's temp name).
    EXPECT_NE(source->description().find("(level set, voxel 0.005)"), std::string::npos) << source->description();
    const Box3 manifest(Vec3(-0.4603, -0.25555, -0.5), Vec3(0.4603, 0.25555, 0.5));
    const Box3 b = source->bounds();
    const double h = 0.005;
    for (int a = 0; a < 3; ++a) {
        EXPECT_LE(b.min()[a], manifest.min()[a]);
        EXPECT_GE(b.max()[a], manifest.max()[a]);
        EXPECT_GT(b.min()[a], manifest.min()[a] - 4 * h);
        EXPECT_LT(b.max()[a], manifest.max()[a] + 4 * h);
    }
    // A 64 x 64 grid of rays along -z and along +x: an even number of hits for nearly every ray.
    std::vector<RayHit> hits;
    size_t rays = 0, odd = 0, total = 0;
    for (int axis : {2, 0}) {
        const int u = (axis + 1) % 3, v = (axis + 2) % 3;
        for (int i = 0; i < 64; ++i)
            for (int j = 0; j < 64; ++j) {
                Ray ray;
                ray.origin = Vec3::Zero();
                ray.origin[u] = manifest.min()[u] + (i + 0.5) / 64 * manifest.sizes()[u];
                ray.origin[v] = manifest.min()[v] + (j + 0.5) / 64 * manifest.sizes()[v];
                ray.origin[axis] = 2;
                ray.direction = Vec3::Zero();
                ray.direction[axis] = -1;
                source->intersect_all(ray, 0, 4, hits);
                ++rays;
                odd += hits.size() % 2;
                for (const RayHit& hit : hits) {
                    const Vec3 p = ray.at(hit.t);
                    EXPECT_TRUE(manifest.exteriorDistance(p) < h) << p.transpose();
                    EXPECT_LT(std::abs(source->signed_distance(p)), 1e-4 * h);
                }
                total += hits.size();
            }
    }
    EXPECT_LT(odd, rays / 100);
    EXPECT_GT(total, rays);  // the part fills most of its box
    const std::string message = error_message([] {
        VdbSourceOptions o;
        o.grid_name = "mesh2ls_fandisk";
        load_vdb_source(kFandisk, o);
    });
    EXPECT_EQ(message, kFandisk + ": no grid named 'mesh2ls_fandisk' (grids: float 'mesh2ls_tmp_fandisk')");
}

TEST(VdbSource, SkullTakesIsoAndInsideFromMetadata) {
    const auto source = load_vdb_source(kSkull);
    EXPECT_TRUE(source->has_distance());  // a lower bound: see ScalarGridDistanceIsALowerBound
    EXPECT_EQ(source->description(), "vdb " + kSkull +
                                         ": grid 'ct_density' (scalar, iso 2.9 from metadata 'isovalue', inside "
                                         "above, voxel 3.94305 x 3.94305 x 3.65079)");
    const Box3 iso_box(Vec3(44.8625, 35.7289, 10.8567), Vec3(195.663, 235.839, 226.608));
    const Vec3 voxel(3.94305, 3.94305, 3.65079);
    const Box3 b = source->bounds();
    EXPECT_TRUE(b.contains(iso_box));
    EXPECT_TRUE(Box3(iso_box.min() - 2.01 * voxel, iso_box.max() + 2.01 * voxel).contains(b));

    const Box3 slack(iso_box.min() - voxel, iso_box.max() + voxel);
    std::vector<RayHit> hits;
    size_t total = 0;
    std::vector<std::vector<RayHit>> reference;
    std::vector<Ray> rays;
    for (int i = 0; i < 40; ++i)
        for (int j = 0; j < 40; ++j) rays.push_back({Vec3(40 + 4.0 * i, 30 + 5.3 * j, -50), Vec3::UnitZ()});
    for (int i = 0; i < 40; ++i)
        for (int j = 0; j < 40; ++j)
            rays.push_back({Vec3(300, 30 + 5.3 * j, 5 + 5.6 * i), Vec3(-1, 0.1, 0.05).normalized()});
    for (const Ray& ray : rays) {
        source->intersect_all(ray, 0, 1000, hits);
        EXPECT_EQ(hits.size() % 2, 0u);  // the rays start and end outside the grid (background 0 < 2.9)
        expect_alternating(ray, hits, true);
        for (const RayHit& hit : hits) EXPECT_TRUE(slack.contains(ray.at(hit.t))) << ray.at(hit.t).transpose();
        total += hits.size();
        reference.push_back(hits);
    }
    EXPECT_GT(total, 1000u);

    // The same grid with its iso metadata renamed: no iso -> the exact error; an explicit iso -> same hits.
    const std::string bytes = read_bytes(kSkull);
    const std::string no_iso = (temp_dir() / "skull_no_iso.vdb").string();
    write_bytes(no_iso, replace_all_same_length(bytes, "isovalue", "xsovalue"));
    EXPECT_EQ(error_message([&] { load_vdb_source(no_iso); }),
              no_iso + ": grid 'ct_density' is not a level set and has no iso value: pass --iso VALUE (the "
                       "grid's values range from 2.17146e-13 to 5.4288)");
    VdbSourceOptions with_iso;
    with_iso.iso = 2.9f;  // the metadata holds a float
    const auto explicit_iso = load_vdb_source(no_iso, with_iso);
    for (size_t r = 0; r < rays.size(); r += 7) {
        explicit_iso->intersect_all(rays[r], 0, 1000, hits);
        ASSERT_EQ(hits.size(), reference[r].size());
        for (size_t k = 0; k < hits.size(); ++k) EXPECT_NEAR(hits[k].t, reference[r][k].t, 1e-9);
    }
    // The inside metadata flipped: the rays now start inside, so they leave first.
    const std::string below = (temp_dir() / "skull_below.vdb").string();
    write_bytes(below, replace_all_same_length(bytes, "value > isovalue", "value < isovalue"));
    const auto flipped = load_vdb_source(below);
    EXPECT_NE(flipped->description().find("inside below"), std::string::npos);
    for (size_t r = 0; r < rays.size(); r += 7) {
        flipped->intersect_all(rays[r], 0, 1000, hits);
        ASSERT_EQ(hits.size(), reference[r].size());
        expect_alternating(rays[r], hits, false);
    }
    // An iso value outside the data's range.
    VdbSourceOptions too_high;
    too_high.iso = 9.0;
    EXPECT_THROW(load_vdb_source(kSkull, too_high), InputError);
}

// A scalar grid's value (minus the iso value, negated inside) over the steepest gradient its interpolant can
// have is a distance bound: 1-Lipschitz in world units (the CT's voxels are not cubes), zero on the surface
// the rays find, negative between a ray's entering and leaving hits, and never more than the distance to the
// point closest_point finds on the surface; closest_point lands on that surface.
TEST(VdbSource, ScalarGridDistanceIsALowerBound) {
    const auto source = load_vdb_source(kSkull);
    ASSERT_TRUE(source->has_distance());
    const Vec3 voxel(3.94305, 3.94305, 3.65079);
    std::vector<RayHit> hits;
    std::vector<Vec3> near;
    size_t inside_checked = 0;
    for (int i = 0; i < 30; ++i)
        for (int j = 0; j < 30; ++j) {
            const Ray ray{Vec3(40 + 5.1 * i, 30 + 6.9 * j, -50), Vec3(0.05, 0.02, 1).normalized()};
            source->intersect_all(ray, 0, 1000, hits);
            for (size_t k = 0; k < hits.size(); ++k) {
                const Vec3 p = ray.at(hits[k].t);
                EXPECT_LT(std::abs(source->signed_distance(p)), 1e-6 * voxel.norm());
                near.push_back(p + 0.7 * voxel.cwiseProduct(Vec3(std::sin(double(k + i)), std::cos(double(j)), 0.5)));
                if (k % 2 == 0 && k + 1 < hits.size()) {
                    EXPECT_LT(source->signed_distance(ray.at(0.5 * (hits[k].t + hits[k + 1].t))), 0.0);
                    ++inside_checked;
                }
            }
        }
    ASSERT_GT(near.size(), 500u);
    EXPECT_GT(inside_checked, 250u);
    size_t useful = 0;
    for (size_t n = 0; n < near.size(); ++n) {
        const Vec3& a = near[n];
        const Vec3& b = near[(n * 7919 + 13) % near.size()];
        EXPECT_LE(std::abs(source->signed_distance(a) - source->signed_distance(b)), (a - b).norm() * (1 + 1e-9));
        const Vec3 q = source->closest_point(a);
        EXPECT_LT(std::abs(source->signed_distance(q)), 1e-4 * voxel.norm());
        const double d = std::abs(source->signed_distance(a));
        EXPECT_LE(d, (a - q).norm() * (1 + 1e-9) + 1e-9);
        useful += d > 0.05 * (a - q).norm();  // not uselessly small
    }
    EXPECT_GT(useful, near.size() / 2);
}

TEST(VdbSource, FileErrors) {
    const std::string missing = (temp_dir() / "missing.vdb").string();
    try {
        load_vdb_source(missing);
        ADD_FAILURE() << "no exception";
    } catch (const IoError& e) {
        EXPECT_EQ(std::string(e.what()), missing + ": no such file");
    }
    const std::string text = (temp_dir() / "text.vdb").string();
    write_bytes(text, "this is not a vdb file\n");
    try {
        load_vdb_source(text);
        ADD_FAILURE() << "no exception";
    } catch (const IoError& e) {
        EXPECT_EQ(std::string(e.what()).rfind(text + ": ", 0), 0u) << e.what();
    }
    const std::string truncated = (temp_dir() / "truncated.vdb").string();
    write_bytes(truncated, read_bytes(kFandisk).substr(0, 4000));
    EXPECT_THROW(load_vdb_source(truncated), IoError);

    // A file whose only grid holds int32 values: the sphere file with its tree type renamed.
    const std::string ints = (temp_dir() / "ints.vdb").string();
    write_bytes(ints, replace_all_same_length(read_bytes(sphere_file()), "Tree_float_5_4_3", "Tree_int32_5_4_3"));
    EXPECT_EQ(error_message([&] { load_vdb_source(ints); }),
              ints + ": no float grid (the file has: int32 'sphere')");
    VdbSourceOptions named;
    named.grid_name = "sphere";
    EXPECT_EQ(error_message([&] { load_vdb_source(ints, named); }),
              ints + ": grid 'sphere' holds int32 values, not float");
    named.grid_name = "x";
    EXPECT_EQ(error_message([&] { load_vdb_source(sphere_file(), named); }),
              sphere_file() + ": no grid named 'x' (grids: float 'sphere')");
}

// Local timing, not an assertion on speed: hits per second on fandisk, 256 x 256 rays along -z.
TEST(VdbSource, FandiskThroughput) {
    const auto source = load_vdb_source(kFandisk);
    std::vector<Ray> rays;
    for (int i = 0; i < 256; ++i)
        for (int j = 0; j < 256; ++j)
            rays.push_back({Vec3(-0.47 + 0.94 * (i + 0.5) / 256, -0.27 + 0.54 * (j + 0.5) / 256, 2), -Vec3::UnitZ()});
    for (int threads : {1, 0}) {
        std::atomic<size_t> hits_total{0};
        const auto start = std::chrono::steady_clock::now();
        auto run = [&](size_t lo, size_t hi) {
            std::vector<RayHit> hits;
            size_t n = 0;
            for (size_t i = lo; i < hi; ++i) {
                source->intersect_all(rays[i], 0, 4, hits);
                n += hits.size();
            }
            hits_total += n;
        };
        if (threads == 1)
            run(0, rays.size());
        else
            tbb::parallel_for(tbb::blocked_range<size_t>(0, rays.size()),
                              [&](const tbb::blocked_range<size_t>& r) { run(r.begin(), r.end()); });
        const double seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
        std::printf("[ fandisk  ] %s: %zu rays, %zu hits in %.3f s: %.2f M hits/s, %.2f M rays/s\n",
                    threads == 1 ? "serial" : "tbb   ", rays.size(), hits_total.load(), seconds,
                    hits_total / seconds * 1e-6, rays.size() / seconds * 1e-6);
        EXPECT_GT(hits_total.load(), rays.size());
    }
}
