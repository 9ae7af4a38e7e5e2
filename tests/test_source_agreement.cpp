// One scene as analytic CSG, as an OpenVDB level set built from it, and as a triangle mesh: rendered through
// identical cameras, the three agree to within half a voxel (level set) and half a pixel (mesh).
#include <gtest/gtest.h>

#include "test_helpers.h"

#include <cmath>
#include <cstdio>
#include <filesystem>

#include "rangequad/acquire/acquire.h"
#include "rangequad/core/triangle_mesh.h"
#include "rangequad/scene/csg_source.h"
#include "rangequad/scene/mesh_source.h"
#include "rangequad/scene/vdb_source.h"

using namespace rangequad;

namespace {

constexpr double kPi = 3.14159265358979323846;

// A torus (ring in the xy plane) tessellated finely enough that its chord error is far below a pixel.
TriangleMesh torus_mesh(double R, double r, int nu, int nv) {
    TriangleMesh m;
    for (int i = 0; i < nu; ++i)
        for (int j = 0; j < nv; ++j) {
            const double u = 2 * kPi * i / nu, v = 2 * kPi * j / nv;
            m.vertices.push_back(Vec3((R + r * std::cos(v)) * std::cos(u), (R + r * std::cos(v)) * std::sin(u), r * std::sin(v)));
        }
    auto id = [&](int i, int j) { return uint32_t((i % nu) * nv + (j % nv)); };
    for (int i = 0; i < nu; ++i)
        for (int j = 0; j < nv; ++j) {
            m.triangles.push_back({id(i, j), id(i + 1, j), id(i + 1, j + 1)});
            m.triangles.push_back({id(i, j), id(i + 1, j + 1), id(i, j + 1)});
        }
    return m;
}


}  // namespace

TEST(SourceAgreement, CsgLevelSetAndMeshOfATorusAgree) {
    const double R = 1.0, r = 0.35;
    Mat4 tilt = Mat4::Identity();
    tilt.topLeftCorner<3, 3>() = Eigen::AngleAxisd(0.3, Vec3(1, 1, 0).normalized()).toRotationMatrix();
    CsgSource csg(make_transform(make_torus(R, r), tilt), "torus");

    const double voxel = 0.02;
    const auto dir = std::filesystem::temp_directory_path() / "rangequad_agreement";
    std::filesystem::create_directories(dir);
    const std::string vdb_path = (dir / "torus.vdb").string();
    write_level_set_vdb([&](const Vec3& p) { return csg.signed_distance(p); }, csg.bounds(), voxel, vdb_path);
    const auto vdb = load_vdb_source(vdb_path);

    TriangleMesh mesh = torus_mesh(R, r, 720, 256);
    for (auto& x : mesh.vertices) x = tilt.topLeftCorner<3, 3>() * x;
    const auto mesh_source = make_mesh_source(std::move(mesh));

    AcquisitionOptions o;
    o.resolution = 64;
    o.frame = csg.bounds();
    AcquisitionReport rep;
    const RangeImageSet from_csg = acquire_range_images(csg, o, &rep);
    const RangeImageSet from_vdb = acquire_range_images(*vdb, o);
    const RangeImageSet from_mesh = acquire_range_images(*mesh_source, o);
    const double pixel = rep.pixel_spacing;

    const test::RenderAgreement level_set = test::compare_renderings(from_csg, from_vdb, 0.5 * voxel);
    EXPECT_GT(level_set.compared, 50000u);
    EXPECT_LT(level_set.worst, 0.5 * voxel);
    EXPECT_LT(double(level_set.count_mismatch), 0.02 * double(level_set.covered));

    const test::RenderAgreement meshed = test::compare_renderings(from_csg, from_mesh, 0.5 * pixel);
    EXPECT_GT(meshed.compared, 50000u);
    EXPECT_LT(meshed.worst, 0.5 * pixel);
    EXPECT_LT(double(meshed.count_mismatch), 0.02 * double(meshed.covered));
    std::printf("level set: %zu hits compared, worst %.3g (voxel %.3g), %zu of %zu pixels differ in count\n",
                level_set.compared, level_set.worst, voxel, level_set.count_mismatch, level_set.covered);
    std::printf("mesh: %zu hits compared, worst %.3g (pixel %.3g), %zu of %zu pixels differ in count\n", meshed.compared,
                meshed.worst, pixel, meshed.count_mismatch, meshed.covered);
    std::filesystem::remove_all(dir);
}
