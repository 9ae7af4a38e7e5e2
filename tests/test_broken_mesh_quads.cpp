// Broken meshes all the way to quads: a torus broken in each way (holes, fins, duplicated reversed faces,
// flipped faces, a jittered soup) meshes as a closed manifold pure-quad solid of genus 1 on the clean torus;
// touching and interpenetrating cubes as one box-shaped solid; an open hemisphere with --open as a quad disk
// with one boundary loop, and without it as a closed solid.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdio>

#include "broken_meshes.h"
#include "test_helpers.h"

#include "rangequad/acquire/acquire.h"
#include "rangequad/core/error.h"
#include "rangequad/pipeline/quad_mesher.h"
#include "rangequad/quad/mesh_check.h"
#include "rangequad/scene/winding_number.h"
#include "rangequad/scene/winding_source.h"

using namespace rangequad;
using namespace rangequad::test;

namespace {

// Every vertex, edge midpoint and face centroid of a mesh.
std::vector<Vec3> mesh_points(const PolyMesh& m) {
    std::vector<Vec3> points = m.positions;
    for (size_t f = 0; f < m.face_count(); ++f) {
        const uint32_t* q = m.face(f);
        const size_t n = m.face_size(f);
        Vec3 c = Vec3::Zero();
        for (size_t k = 0; k < n; ++k) {
            c += m.positions[q[k]] / double(n);
            points.push_back(0.5 * (m.positions[q[k]] + m.positions[q[(k + 1) % n]]));
        }
        points.push_back(c);
    }
    return points;
}

std::vector<int> genera(const MeshReport& r) {
    std::vector<int> g;
    for (const auto& c : r.components) g.push_back(c.genus);
    return g;
}

// The input mesh as the CLI makes it a source (repair auto), meshed by `method` at quad size h.
QuadMeshResult mesh_broken(const TriangleMesh& mesh, const std::string& name, double h, MeshMethod method,
                           bool open = false, int resolution = 64) {
    MeshRepairOptions repair;
    repair.open = open;
    repair.winding.resolution = resolution;
    const RepairedMesh source = make_repaired_mesh_source(mesh, repair, {}, name);
    AcquisitionOptions ao;
    ao.resolution = resolution;
    const RangeImageSet set = acquire_range_images(*source.source, ao);
    PipelineOptions po;
    po.param.quad_size = h;
    po.check.require_closed = !open;
    return mesh_quads(set, source.source.get(), po, method);
}

}  // namespace

TEST(BrokenMeshQuads, BrokenToriAreClosedSolidsOfGenusOneOnTheCleanSurface) {
    const TriangleMesh clean = torus_mesh(1.0, 0.4, 48, 24);
    const WindingNumber reference(clean);
    const double diagonal = clean.bounds().diagonal().norm();
    const char* names[] = {"holes", "fins", "duplicated reversed faces", "flipped faces", "jittered soup"};
    for (Damage damage : {Damage::Holes, Damage::Fins, Damage::DuplicatedReversed, Damage::Flipped, Damage::Soup}) {
        std::vector<Vec3> holes;
        const TriangleMesh broken = damaged(clean, damage, holes);
        const QuadMeshResult r = mesh_broken(broken, names[int(damage)], 0.08, MeshMethod::Voxel);
        const MeshReport& rep = r.report;
        EXPECT_TRUE(rep.validity.valid) << names[int(damage)] << ": " << validity_summary(rep);
        EXPECT_EQ(rep.faces_by_size.size(), 1u) << names[int(damage)];
        EXPECT_EQ(rep.boundary_loops, 0u) << names[int(damage)];
        EXPECT_EQ(genera(rep), std::vector<int>{1}) << names[int(damage)];
        // On the clean surface away from the holes (a 3-ring hole reaches about 0.4 from its centre).
        double worst = 0, worst_near = 0;
        for (const Vec3& p : mesh_points(r.mesh)) {
            double from_hole = 1e9;
            for (const Vec3& c : holes) from_hole = std::min(from_hole, (p - c).norm());
            const double d = reference.unsigned_distance(p);
            (from_hole < 0.5 ? worst_near : worst) = std::max(from_hole < 0.5 ? worst_near : worst, d);
        }
        std::printf("%s: %zu quads, worst distance %.4f of the diagonal (%.4f near holes)\n", names[int(damage)],
                    rep.faces, worst / diagonal, worst_near / diagonal);
        EXPECT_LT(worst, 0.003 * diagonal) << names[int(damage)];
        EXPECT_LT(worst_near, 0.03 * diagonal) << names[int(damage)];  // the membrane spans the hole
    }
}

TEST(BrokenMeshQuads, TouchingCubesGiveOneBoxInterpenetratingCubesTheirUnion) {
    // Distance to the boundary of a union of boxes, by the boxes' exact distances: exact outside the union and
    // on it; inside, min over the boxes overestimates it, so the bound below is, if anything, stricter.
    auto box_distance = [](const Vec3& p, const Vec3& lo, const Vec3& hi) {
        const Vec3 c = 0.5 * (lo + hi), e = 0.5 * (hi - lo);
        const Vec3 q = (p - c).cwiseAbs() - e;
        return q.cwiseMax(0.0).norm() + std::min(q.maxCoeff(), 0.0);
    };
    struct Case {
        const char* name;
        Vec3 second_lo, second_hi;
    };
    for (const Case& k : {Case{"sharing a face", Vec3(1, 0, 0), Vec3(2, 1, 1)},
                          Case{"interpenetrating", Vec3::Constant(0.5), Vec3::Constant(1.5)}}) {
        TriangleMesh cubes;  // two separate closed boxes, no shared vertices
        append_box(cubes, Vec3::Zero(), Vec3::Ones());
        append_box(cubes, k.second_lo, k.second_hi);
        const QuadMeshResult r = mesh_broken(cubes, k.name, 0.1, MeshMethod::Voxel);
        EXPECT_TRUE(r.report.validity.valid) << k.name << ": " << validity_summary(r.report);
        EXPECT_EQ(genera(r.report), std::vector<int>{0}) << k.name;
        const double voxel = r.voxel.voxel_size;
        double worst = 0;
        for (const Vec3& p : r.mesh.positions)
            worst = std::max(worst, std::abs(std::min(box_distance(p, Vec3::Zero(), Vec3::Ones()),
                                                      box_distance(p, k.second_lo, k.second_hi))));
        std::printf("cubes %s: %zu quads, worst vertex %.3f voxel from the union's boundary\n", k.name,
                    r.report.faces, worst / voxel);
        // Vertices lie on the input's faces (the shared wall and the buried faces bound nothing).
        EXPECT_LT(worst, 0.05 * voxel) << k.name;
    }
}

TEST(BrokenMeshQuads, OpenHemisphereStaysOpenWithOpenAndIsClosedWithout) {
    // Unit hemisphere z >= 0, rim at z = 0.
    TriangleMesh hemi;
    const int rings = 16, segments = 32;
    const double pi = 3.14159265358979323846;
    hemi.vertices.push_back(Vec3(0, 0, 1));
    for (int i = 1; i <= rings; ++i)
        for (int j = 0; j < segments; ++j) {
            const double th = 0.5 * pi * i / rings, ph = 2 * pi * j / segments;
            hemi.vertices.push_back(Vec3(std::sin(th) * std::cos(ph), std::sin(th) * std::sin(ph), std::cos(th)));
        }
    auto id = [&](int i, int j) { return uint32_t(1 + (i - 1) * segments + (j % segments)); };
    for (int j = 0; j < segments; ++j) hemi.triangles.push_back({0, id(1, j), id(1, j + 1)});
    for (int i = 1; i < rings; ++i)
        for (int j = 0; j < segments; ++j) {
            hemi.triangles.push_back({id(i, j), id(i + 1, j), id(i + 1, j + 1)});
            hemi.triangles.push_back({id(i, j), id(i + 1, j + 1), id(i, j + 1)});
        }

    const QuadMeshResult open = mesh_broken(hemi, "hemisphere", 0.15, MeshMethod::Auto, /*open=*/true);
    const MeshReport& o = open.report;
    EXPECT_EQ(open.method_used, MeshMethod::Parametrization);
    EXPECT_TRUE(o.validity.valid) << validity_summary(o);
    EXPECT_EQ(o.faces_by_size.size(), 1u);
    EXPECT_EQ(o.faces_by_size.count(4), 1u);
    EXPECT_EQ(o.boundary_loops, 1u);
    ASSERT_EQ(o.components.size(), 1u);
    EXPECT_EQ(int(o.vertices) - int(o.edges) + int(o.faces), 1);  // a disk
    // On the sphere, and the boundary loop on the rim.
    for (const Vec3& p : open.mesh.positions) EXPECT_NEAR(p.norm(), 1.0, 0.01);
    EXPECT_THROW(mesh_broken(hemi, "hemisphere", 0.15, MeshMethod::Voxel, true), InputError);

    // Without --open: the winding-number solid (the half ball), closed. (By voxel quads: the parametrization of
    // the half ball, which auto tries first, takes half a minute and folds at the rim's crease.)
    const QuadMeshResult closed = mesh_broken(hemi, "hemisphere", 0.15, MeshMethod::Voxel);
    EXPECT_TRUE(closed.report.validity.valid) << validity_summary(closed.report);
    EXPECT_EQ(closed.report.boundary_loops, 0u);
    EXPECT_EQ(genera(closed.report), std::vector<int>{0});
}
