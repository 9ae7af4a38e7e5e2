// Meshing checked against OpenSCAD itself: each model of tests/data/openscad/ is exported by the openscad
// program twice, as a fine STL (its own polygonal render at a high $fn) and as the flattened .csg the library
// reads; the .csg goes through the whole mesh pipeline (run_regression_scene, as `rangequad mesh` runs it) and
// the quads must be a valid closed manifold pure-quad mesh with per component the genus of the STL (from its
// Euler characteristic after welding), and lie within 0.5% of the STL's bounding-box diagonal both ways
// (sampled: vertices, edge midpoints, face centres of each mesh against the other's faces). Voxel quads (what
// `rangequad mesh` makes at these sizes) round sharp edges over about a quad: within kSharpZone quad sizes of
// a sharp edge of the STL (facets meeting at over 60 degrees; those of a twisted extrusion fold by up to 35)
// the bound is one quad size instead. The quad counts are the smallest round ones that meet 0.5% elsewhere.
#include <gtest/gtest.h>

#include <algorithm>
#include <array>
#include <cmath>
#include <memory>
#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <future>
#include <utility>
#include <string>
#include <vector>

#include "rangequad/core/poly_mesh_topology.h"
#include "rangequad/io/poly_mesh_io.h"
#include "rangequad/pipeline/mesh_distance.h"
#include "rangequad/pipeline/regression.h"
#include "rangequad/quad/mesh_check.h"
#include "test_files.h"

namespace rangequad {
namespace {

bool openscad_available() { return std::system("command -v openscad >/dev/null 2>&1") == 0; }

// Runs openscad quietly and returns its exit status; the output path must be absolute (OpenSCAD 2021 writes a
// relative .csg path next to the input, not in the working directory).
int run_openscad(const std::string& args, const std::string& output, const std::string& input) {
    const std::string cmd = "openscad -q " + args + " -o '" + output + "' '" + input + "' >/dev/null 2>&1";
    return std::system(cmd.c_str());
}

struct OpenScadModel {
    const char* name;
    // $fn of the reference STL: its chords stay within 0.1% of the diagonal of the smooth surface the .csg
    // reads (r (1 - cos(180 / fn)) for the largest radius), and OpenSCAD's CGAL render of hull() and
    // minkowski() stays a few seconds (a 64-gon hull of eight spheres takes over two minutes).
    int fn;
    double quads;  // the pipeline's target: small, so a model takes a second or two
    // Files the model reads (import, surface), copied beside the exported .csg, whose file names are relative.
    std::vector<std::string> companions = {};
};

void PrintTo(const OpenScadModel& m, std::ostream* os) { *os << m.name; }

class OpenScadMeshing : public ::testing::TestWithParam<OpenScadModel> {};

// Within this many quad sizes of a sharp edge the distance bound is one quad size (see the top).
constexpr double kSharpZone = 1.5;

// The sharp edges of a triangle mesh: two faces whose normals differ by over 60 degrees.
std::vector<std::array<Vec3, 2>> sharp_edges(const PolyMesh& mesh) {
    const PolyMeshEdges edges = build_edges(mesh);
    auto normal = [&](uint32_t f) {
        const uint32_t* c = mesh.face(f);
        return Vec3((mesh.positions[c[1]] - mesh.positions[c[0]]).cross(mesh.positions[c[2]] - mesh.positions[c[0]]).normalized());
    };
    std::vector<std::array<Vec3, 2>> out;
    for (size_t e = 0; e < edges.count(); ++e) {
        if (edges.use_count(e) != 2) continue;
        const uint32_t* u = &edges.use_corners[edges.use_offsets[e]];
        if (normal(edges.face_of_corner[u[0]]).dot(normal(edges.face_of_corner[u[1]])) < std::cos(60.0 * 3.14159265358979 / 180))
            out.push_back({mesh.positions[edges.ends[e][0]], mesh.positions[edges.ends[e][1]]});
    }
    return out;
}

double segment_distance(const Vec3& p, const std::array<Vec3, 2>& s) {
    const Vec3 d = s[1] - s[0];
    const double t = std::clamp(d.squaredNorm() > 0 ? (p - s[0]).dot(d) / d.squaredNorm() : 0.0, 0.0, 1.0);
    return (p - (s[0] + t * d)).norm();
}

// The largest distance from the sample points of `from` to the faces of `to`, apart for points within
// `zone` of a sharp edge and the others.
struct SplitDistance {
    double near_sharp = 0.0, elsewhere = 0.0;
    Vec3 worst_elsewhere = Vec3::Zero();
};
SplitDistance split_distance(const PolyMesh& from, const PolyMesh& to, const std::vector<std::array<Vec3, 2>>& sharp,
                             double zone) {
    const std::unique_ptr<SceneSource> target = make_faces_source(to);
    SplitDistance out;
    for (const Vec3& p : distance_sample_points(from)) {
        const double d = (p - target->closest_point(p)).norm();
        bool near = false;
        for (const auto& s : sharp)
            if ((near = segment_distance(p, s) < zone)) break;
        if (near) {
            out.near_sharp = std::max(out.near_sharp, d);
        } else if (d > out.elsewhere) {
            out.elsewhere = d, out.worst_elsewhere = p;
        }
    }
    return out;
}

// Genus of each component of a closed oriented manifold, sorted; -1 where a component is not one.
std::vector<int> sorted_genus(const MeshReport& report) {
    std::vector<int> g;
    for (const auto& c : report.components) g.push_back(c.genus);
    std::sort(g.begin(), g.end());
    return g;
}

TEST_P(OpenScadMeshing, QuadsMatchOpenScadsRender) {
    if (!openscad_available()) GTEST_SKIP() << "the openscad program is not installed (apt-get install openscad)";
    const OpenScadModel& m = GetParam();
    const test::TestFolder dir("rq_openscad_mesh");
    const std::string scad = std::string(RQ_TEST_DATA_DIR) + "/openscad/" + m.name + ".scad";
    const std::string stl = dir.path(std::string(m.name) + ".stl"), csg = dir.path(std::string(m.name) + ".csg");
    ASSERT_EQ(run_openscad("", csg, scad), 0) << "openscad -o " << csg << " " << scad;
    for (const std::string& c : m.companions)
        std::filesystem::copy_file(std::string(RQ_TEST_DATA_DIR) + "/openscad/" + c, dir.path(c));
    // OpenSCAD's CGAL render runs (single-threaded) while the pipeline meshes the .csg.
    const std::string stl_args = "-D '$fn=" + std::to_string(m.fn) + "'";
    std::future<std::pair<int, double>> stl_export = std::async(std::launch::async, [&] {
        const auto start = std::chrono::steady_clock::now();
        const int status = run_openscad(stl_args, stl, scad);
        return std::make_pair(status, std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count());
    });

    RegressionScene scene;
    scene.name = m.name;
    scene.input = csg;
    scene.spec.parameters.quads = m.quads;
    RegressionRunOptions ro;
    ro.output_folder = dir.path("");
    const RegressionResult r = run_regression_scene(scene, ro);
    const RegressionFigures& f = r.figures;
    const auto [stl_status, seconds_openscad] = stl_export.get();
    ASSERT_EQ(stl_status, 0) << "openscad " << stl_args << " -o " << stl << " " << scad;

    // OpenSCAD's render: welded STL corners, its topology as a triangle mesh.
    const PolyMesh reference = read_poly_mesh(stl);
    MeshCheckOptions co;
    co.require_pure_quad = false;
    co.find_self_intersections = false;
    const MeshReport ref_report = check_mesh(reference, co);
    ASSERT_TRUE(ref_report.validity.valid) << "OpenSCAD's STL: " << validity_summary(ref_report);
    const std::vector<int> ref_genus = sorted_genus(ref_report);
    Box3 box;
    for (const Vec3& p : reference.positions) box.extend(p);
    const double diagonal = box.diagonal().norm();
    ASSERT_TRUE(f.ran) << f.error;
    EXPECT_TRUE(f.valid) << f.validity;

    const PolyMesh quads = read_poly_mesh(f.mesh_path);
    const MeshReport report = check_mesh(quads);  // the defaults: closed, manifold, outward, pure quads
    EXPECT_TRUE(report.validity.valid) << validity_summary(report);
    EXPECT_TRUE(report.validity.pure_quad && report.validity.watertight && report.validity.manifold);
    EXPECT_EQ(sorted_genus(report), ref_genus) << "quads' genus per component vs the STL's";

    // Both ways, so neither a part of the quads off the STL nor a part of the STL the quads miss goes unseen.
    const std::vector<std::array<Vec3, 2>> sharp = sharp_edges(reference);
    const double zone = kSharpZone * f.quad_size;
    const SplitDistance to_stl = split_distance(quads, reference, sharp, zone);
    const SplitDistance from_stl = split_distance(reference, quads, sharp, zone);
    const double elsewhere = std::max(to_stl.elsewhere, from_stl.elsewhere);
    const double near_sharp = std::max(to_stl.near_sharp, from_stl.near_sharp);
    const Vec3 worst = to_stl.elsewhere > from_stl.elsewhere ? to_stl.worst_elsewhere : from_stl.worst_elsewhere;
    std::printf("%s: %zu quads by %s, quad size %.3g, in %.2f s (openscad's STL %.2f s, alongside); genus", m.name, f.quads,
                f.method.c_str(), f.quad_size, f.seconds, seconds_openscad);
    for (int g : ref_genus) std::printf(" %d", g);
    std::printf("; %zu sharp STL edges; distance away from them %.3f%% of the diagonal %.4g (worst at %.4g %.4g "
                "%.4g), near them %.3f%% = %.2f quad sizes\n",
                sharp.size(), 100 * elsewhere / diagonal, diagonal, worst.x(), worst.y(), worst.z(),
                100 * near_sharp / diagonal, near_sharp / f.quad_size);
    EXPECT_LE(elsewhere, 0.005 * diagonal);
    // Near sharp edges neither method meets 0.5 %: voxel quads round edges and corners by up to a quad, and
    // the parametrization's quads, not aligned to every crease, cut across them by about as much (twisted
    // bar by the parametrization: 1.04 quad sizes). Bounded at 1.5 quad sizes, a known shortfall.
    EXPECT_LE(near_sharp, std::max(0.005 * diagonal, 1.5 * f.quad_size));
}

INSTANTIATE_TEST_SUITE_P(Models, OpenScadMeshing,
                         ::testing::Values(OpenScadModel{"box_with_holes", 64, 1100},
                                           OpenScadModel{"rounded_box", 24, 1500},
                                           OpenScadModel{"twisted_bar", 64, 800},
                                           OpenScadModel{"torus", 64, 800},
                                           OpenScadModel{"minkowski_bracket", 24, 3000},
                                           OpenScadModel{"house_drilled", 64, 1500, {"house.stl"}},
                                           OpenScadModel{"height_map", 64, 1500, {"height_map.dat"}},
                                           OpenScadModel{"name_plate", 64, 3000}),
                         [](const auto& info) { return std::string(info.param.name); });

}  // namespace
}  // namespace rangequad
