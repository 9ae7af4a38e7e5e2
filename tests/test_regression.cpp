// The regression runner's parts apart from the pipeline: the spec format and its errors, sidecars, scene
// collection, the comparison, --update's rewriting, the distance, and the simulated scan defects.
#include <gtest/gtest.h>

#include <cmath>
#include <filesystem>
#include <fstream>
#include <sstream>

#include <unistd.h>

#include <nlohmann/json.hpp>

#include "rangequad/acquire/acquire.h"
#include "rangequad/acquire/scan_defects.h"
#include "rangequad/core/error.h"
#include "rangequad/pipeline/mesh_distance.h"
#include "rangequad/pipeline/regression.h"
#include "rangequad/scene/csg_source.h"
#include "rangequad/scene/scene_file.h"

using namespace rangequad;
namespace fs = std::filesystem;

namespace {

std::string error_of(const std::function<void()>& f) {
    try {
        f();
    } catch (const Error& e) {
        return e.what();
    }
    return "(no error)";
}

std::string spec_error(const std::string& regress_json) {
    return error_of([&] { parse_scene_json(R"({"root": {"type": "sphere", "radius": 1}, "regress": )" + regress_json + "}", "s.json"); });
}

class RegressionFiles : public ::testing::Test {
protected:
    void SetUp() override {
        dir_ = fs::temp_directory_path() /
               ("rangequad_regression_" + std::to_string(::getpid()) + "_" +
                ::testing::UnitTest::GetInstance()->current_test_info()->name());
        fs::remove_all(dir_);
        fs::create_directories(dir_);
    }
    void TearDown() override { fs::remove_all(dir_); }
    std::string path(const std::string& name) const { return (dir_ / name).string(); }
    void write(const std::string& name, const std::string& text) const {
        fs::create_directories(fs::path(path(name)).parent_path());
        std::ofstream(path(name), std::ios::binary) << text;
    }
    static std::string read(const std::string& p) {
        std::ifstream in(p, std::ios::binary);
        std::stringstream s;
        s << in.rdbuf();
        return s.str();
    }
    fs::path dir_;
};

// Figures of a good torus run, built by hand.
RegressionFigures torus_figures() {
    RegressionFigures f;
    f.ran = true;
    f.method = "param";
    f.resolution = 40;
    f.views = 26;
    f.quad_size = 0.25;
    f.quads_target = 200;
    f.valid = true;
    f.validity = "valid";
    f.faces = f.quads = 180;
    f.vertices = 180;
    f.components = 1;
    f.genus = {1};
    f.singular_vertices = 0;
    f.min_corner_deg = 80.5;
    f.max_corner_deg = 99.2;
    f.good_corner_fraction = 1.0;
    f.max_distance = 0.03;  // 0.12 quad sizes
    f.mean_distance = 0.01;
    return f;
}

const char* kTorusScene = R"({
  "name": "torus",
  "description": "a torus",
  "root": {"type": "torus", "major_radius": 1.0, "minor_radius": 0.35},
  "regress": {
    "fast": true,
    "resolution": 40,
    "quads": 200,
    "expect": {
      "method": "param",
      "valid": true,
      "_note": "kept as written",
      "components": 1,
      "genus": [1],
      "quads": {"relative_tolerance": 0.25},
      "singular_vertices": {"target": 0, "tolerance": 4},
      "corner_angles": {"min_deg": 45, "max_deg": 135, "good_fraction": 0.8},
      "max_distance_quads": 0.25
    }
  }
}
)";

const RegressionCheck* find_check(const std::vector<RegressionCheck>& checks, const std::string& name) {
    for (const auto& c : checks)
        if (c.name == name) return &c;
    return nullptr;
}

}  // namespace

TEST(RegressionSpec, ParsesParametersAndExpectations) {
    const SceneFile s = parse_scene_json(kTorusScene, "dir/torus.json");
    ASSERT_TRUE(s.regress);
    const RegressionSpec& r = *s.regress;
    EXPECT_TRUE(r.fast);
    EXPECT_EQ(r.parameters.resolution, 40);
    EXPECT_EQ(r.parameters.quads, 200.0);
    EXPECT_TRUE(r.has_expect);
    EXPECT_TRUE(r.expect.valid);
    EXPECT_TRUE(r.expect.closed);
    EXPECT_EQ(r.expect.method, "param");
    EXPECT_EQ(r.parameters.method, "auto");
    EXPECT_FALSE(r.parameters.max_param_samples);
    EXPECT_EQ(r.expect.components, 1);
    EXPECT_EQ(*r.expect.genus, std::vector<int>{1});
    EXPECT_FALSE(r.expect.quads_target);
    EXPECT_EQ(r.expect.quads_relative_tolerance, 0.25);
    EXPECT_EQ(r.expect.singular_vertices->tolerance, 4);
    EXPECT_EQ(r.expect.min_corner_deg, 45.0);
    EXPECT_EQ(r.expect.good_corner_fraction, 0.8);
    EXPECT_EQ(r.expect.max_distance_quads, 0.25);

    const SceneFile scan = parse_scene_json(R"({"root": {"type": "sphere", "radius": 1}, "regress": {
        "scan": {"depth_noise": 0.2, "seed": 5, "views_from": [0, 0, 2], "within_deg": 60}, "reference": "truth/s.json",
        "expect": {"closed": false, "boundary_loops": {"target": 1}}}})", "dir/scan.json");
    const RegressionParameters& p = scan.regress->parameters;
    EXPECT_EQ(p.depth_noise, 0.2);
    EXPECT_EQ(p.noise_seed, 5u);
    EXPECT_TRUE(p.views_from->isApprox(Vec3::UnitZ()));
    EXPECT_EQ(p.views_within_deg, 60.0);
    EXPECT_EQ(scan.regress->reference, "dir/truth/s.json");  // relative to the scene's folder
    EXPECT_FALSE(scan.regress->expect.closed);
    EXPECT_EQ(scan.regress->expect.boundary_loops->tolerance, 0);
    // No block: no spec.
    EXPECT_FALSE(parse_scene_json(R"({"root": {"type": "sphere", "radius": 1}})", "s.json").regress);
}

TEST(RegressionSpec, ErrorsNameTheFileAndTheField) {
    EXPECT_EQ(spec_error(R"({"resolution": 40, "expct": {}})"),
              "s.json: /regress/expct: unknown field 'expct' (did you mean 'expect'?); allowed here: expect, fast, grid, iso, "
              "margin, max_param_samples, method, quad_size, quads, reference, repair, resolution, scan, views");
    EXPECT_EQ(spec_error(R"({"expect": {"quads": {"relative_tolerance": -1}}, "quads": 10})"),
              "s.json: /regress/expect/quads/relative_tolerance: must be in [0, 1e+06], got -1");
    EXPECT_EQ(spec_error(R"({"expect": {"genus": [1, 0.5]}})"), "s.json: /regress/expect/genus/1: must be an integer, got 0.5");
    EXPECT_EQ(spec_error(R"({"expect": {"components": 2, "genus": [1]}})"),
              "s.json: /regress/expect/genus: lists 1 components but 'components' says 2");
    EXPECT_EQ(spec_error(R"({"quads": 100, "quad_size": 0.1})"), "s.json: /regress/quad_size: give 'quads' or 'quad_size', not both");
    EXPECT_EQ(spec_error(R"({"expect": {"quads": {"relative_tolerance": 0.2}}})"),
              "s.json: /regress/expect/quads: needs a 'target' when the scene gives no 'quads' parameter");
    EXPECT_EQ(spec_error(R"({"scan": {"within_deg": 60}})"),
              "s.json: /regress/scan/within_deg: needs 'views_from' (the direction the views are counted from)");
    EXPECT_EQ(spec_error(R"({"expect": {"corner_angles": {"min_deg": 100, "max_deg": 80}}})"),
              "s.json: /regress/expect/corner_angles: min_deg (100) is above max_deg (80)");
    EXPECT_EQ(spec_error(R"({"expect": {"method": "voxels"}})"),
              "s.json: /regress/expect/method: must be one of param, voxel, got 'voxels' (did you mean 'voxel'?)");
    EXPECT_EQ(spec_error(R"({"fast": "yes"})"), "s.json: /regress/fast: must be true or false, got string");
    EXPECT_EQ(spec_error(R"({"repair": "windng"})"),
              "s.json: /regress/repair: must be one of auto, none, winding, got 'windng' (did you mean 'winding'?)");
    EXPECT_EQ(spec_error(R"([1])"), "s.json: /regress: must be an object, got array");
    EXPECT_EQ(error_of([] { parse_scene_json(R"({"root": {"type": "sphere", "radius": 1}, "expect": {}})", "s.json"); }),
              "s.json: /expect: expectations live in the \"regress\" object now: move this to /regress/expect (scenes/README.md)");
}

TEST_F(RegressionFiles, SidecarsFindTheirInput) {
    write("part.csg", "sphere(r = 1);\n");
    write("part.regress.json", R"({"description": "d", "regress": {"resolution": 32, "expect": {"genus": [0]}}})");
    const RegressionSidecar s = read_regression_sidecar(path("part.regress.json"));
    EXPECT_EQ(s.name, "part");
    EXPECT_EQ(s.description, "d");
    EXPECT_EQ(s.input, path("part.csg"));
    EXPECT_EQ(s.spec.parameters.resolution, 32);
    EXPECT_TRUE(is_regression_sidecar_path(path("part.regress.json")));
    EXPECT_EQ(regression_sidecar_path_for(path("part.csg")), path("part.regress.json"));

    write("sub/far.regress.json", R"({"input": "../part.csg", "regress": {"reference": "../part.csg"}})");
    const RegressionSidecar far = read_regression_sidecar(path("sub/far.regress.json"));
    EXPECT_EQ(far.input, path("part.csg"));
    EXPECT_EQ(far.spec.reference, path("part.csg"));

    write("lonely.regress.json", R"({"regress": {}})");
    EXPECT_EQ(error_of([&] { read_regression_sidecar(path("lonely.regress.json")); }),
              path("lonely.regress.json") +
                  ": no input beside it (lonely.csg, .scad, .vdb, .obj, .ply, .stl or .off); name one with \"input\"");
    write("bad.regress.json", R"({"inptu": "x.obj", "regress": {}})");
    EXPECT_EQ(error_of([&] { read_regression_sidecar(path("bad.regress.json")); }),
              path("bad.regress.json") + ": /inptu: unknown field 'inptu' (did you mean 'input'?); allowed here: description, input, name, regress");
    write("nothing.regress.json", R"({"input": "part.csg"})");
    EXPECT_EQ(error_of([&] { read_regression_sidecar(path("nothing.regress.json")); }),
              path("nothing.regress.json") + ": /: field 'regress' is missing");
}

TEST_F(RegressionFiles, CollectsAFoldersScenesInOrder) {
    write("b_torus.json", kTorusScene);
    write("a_plain.json", R"({"root": {"type": "sphere", "radius": 1}})");         // no block: not run from a folder
    write("camera.json", R"({"fx": 500, "fy": 500})");                              // not a scene at all
    write("c_broken.json", R"({"root": {"type": "sphere", "radius": -1}, "regress": {}})");
    write("d_part.csg", "sphere(r = 1);\n");
    write("d_part.regress.json", R"({"regress": {"fast": true}})");
    write("e_mesh.obj", "v 0 0 0\n");  // no sidecar: not run from a folder
    const auto all = collect_regression_scenes({dir_.string()});
    ASSERT_EQ(all.size(), 3u);
    EXPECT_EQ(all[0].name, "torus");
    EXPECT_EQ(all[0].spec_file, path("b_torus.json"));
    EXPECT_EQ(all[1].spec_file, path("c_broken.json"));
    EXPECT_EQ(all[1].error, path("c_broken.json") + ": /root/radius: must be positive, got -1");
    EXPECT_EQ(all[2].name, "d_part");
    EXPECT_EQ(all[2].input, path("d_part.csg"));
    // The fast subset keeps the fast scenes (and the unreadable one, whose row must show).
    const auto fast = collect_regression_scenes({dir_.string()}, true);
    ASSERT_EQ(fast.size(), 3u);
    // Named directly, a scene without expectations runs with the defaults; a folder and one of its files, once.
    const auto named = collect_regression_scenes({path("a_plain.json"), path("e_mesh.obj"), dir_.string(), path("b_torus.json")});
    ASSERT_EQ(named.size(), 5u);
    EXPECT_FALSE(named[0].has_spec);
    EXPECT_TRUE(named[0].spec.expect.valid);
    EXPECT_EQ(named[1].input, path("e_mesh.obj"));
    EXPECT_EQ(named[1].spec_file, path("e_mesh.regress.json"));
    EXPECT_EQ(error_of([&] { collect_regression_scenes({path("missing.json")}); }), path("missing.json") + ": no such file or folder");
}

TEST(RegressionCompare, PassesWhatIsExpectedAndNamesWhatIsNot) {
    const RegressionSpec spec = *parse_scene_json(kTorusScene, "torus.json").regress;
    RegressionResult r;
    r.figures = torus_figures();
    r.checks = compare_with_expectations(r.figures, spec);
    for (const auto& c : r.checks) EXPECT_TRUE(c.passed) << c.name << ": " << c.measured << " vs " << c.expected;
    EXPECT_EQ(r.checks.size(), 10u);  // method, valid, components, genus, quads, singular, min, max, good, distance

    auto failing = [&](const std::function<void(RegressionFigures&)>& change) {
        RegressionFigures f = torus_figures();
        change(f);
        std::vector<std::string> names;
        for (const auto& c : compare_with_expectations(f, spec))
            if (!c.passed) names.push_back(c.name);
        return names;
    };
    using V = std::vector<std::string>;
    EXPECT_EQ(failing([](RegressionFigures& f) { f.valid = false, f.validity = "not watertight"; }), V{"valid"});
    EXPECT_EQ(failing([](RegressionFigures& f) { f.genus = {0}; }), V{"genus"});
    EXPECT_EQ(failing([](RegressionFigures& f) { f.method = "voxel", f.fallback_reason = "invalid"; }), V{"method"});
    EXPECT_EQ(failing([](RegressionFigures& f) { f.components = 2, f.genus = {1, 0}; }), (V{"components", "genus"}));
    EXPECT_EQ(failing([](RegressionFigures& f) { f.quads = 150; }), V{});  // exactly 25% off: within
    EXPECT_EQ(failing([](RegressionFigures& f) { f.quads = 149; }), V{"quads"});
    EXPECT_EQ(failing([](RegressionFigures& f) { f.quads = 251; }), V{"quads"});
    EXPECT_EQ(failing([](RegressionFigures& f) { f.singular_vertices = 5; }), V{"singular_vertices"});
    EXPECT_EQ(failing([](RegressionFigures& f) { f.min_corner_deg = 44.9; }), V{"min_corner"});
    EXPECT_EQ(failing([](RegressionFigures& f) { f.max_corner_deg = 135.1; }), V{"max_corner"});
    EXPECT_EQ(failing([](RegressionFigures& f) { f.good_corner_fraction = 0.79; }), V{"good_corners"});
    EXPECT_EQ(failing([](RegressionFigures& f) { f.max_distance = 0.07; }), V{"distance"});  // 0.28 quad sizes
    EXPECT_EQ(failing([](RegressionFigures& f) { f.max_distance.reset(), f.distance_note = "not measurable"; }), V{"distance"});
    // A run that made no mesh fails once, with its reason.
    RegressionFigures none;
    none.error = "solver: singular system";
    const auto c = compare_with_expectations(none, spec);
    ASSERT_EQ(c.size(), 1u);
    EXPECT_EQ(c[0].name, "run");
    EXPECT_FALSE(c[0].passed);
    RegressionResult failed;
    failed.checks = c;
    EXPECT_EQ(failed.why(), "run: solver: singular system (expected a mesh)");
    // Without an expect block only validity is checked.
    const auto defaults = compare_with_expectations(torus_figures(), RegressionSpec{});
    ASSERT_EQ(defaults.size(), 1u);
    EXPECT_EQ(defaults[0].name, "valid");
}

TEST(RegressionTable, RowsJsonAndMarkdownCarryTheFigures) {
    RegressionResult r;
    r.scene.name = "torus";
    r.scene.spec = *parse_scene_json(kTorusScene, "torus.json").regress;
    r.figures = torus_figures();
    r.figures.genus = {0};
    r.checks = compare_with_expectations(r.figures, r.scene.spec);
    r.passed = false;
    const std::string row = regression_table_row(r);
    EXPECT_NE(row.find("180/200"), std::string::npos) << row;
    EXPECT_NE(row.find("FAIL"), std::string::npos) << row;
    EXPECT_NE(row.find("genus: [0] (expected [1])"), std::string::npos) << row;
    const std::string md = regression_table_markdown({r});
    EXPECT_NE(md.find("0 of 1 scenes pass"), std::string::npos) << md;
    EXPECT_NE(md.find("| torus | 40 | param | 180/200 | yes | 1 | 0 | 0 | 80-99 | 100% | 0.120 |"), std::string::npos) << md;
    const auto j = nlohmann::json::parse(regression_table_json({r}));
    EXPECT_EQ(j["failed"], 1);
    EXPECT_EQ(j["scenes"][0]["figures"]["quads"], 180);
    EXPECT_EQ(j["scenes"][0]["figures"]["max_distance_quads"], 0.03 / 0.25);
    EXPECT_EQ(j["scenes"][0]["figures"]["method"], "param");
    EXPECT_EQ(j["scenes"][0]["checks"][3]["name"], "genus");
    EXPECT_EQ(j["scenes"][0]["checks"][3]["passed"], false);
}

TEST_F(RegressionFiles, UpdateRewritesOnlyTheExpectations) {
    write("torus.json", kTorusScene);
    RegressionResult r;
    r.scene = collect_regression_scenes({path("torus.json")})[0];
    r.figures = torus_figures();
    r.figures.quads = 176;
    r.figures.singular_vertices = 2;
    r.figures.min_corner_deg = 81.14;
    r.figures.max_corner_deg = 99.03;
    r.figures.good_corner_fraction = 0.9876;
    r.figures.max_distance = 0.037;  // 0.148 quad sizes
    const ExpectationUpdate u = updated_expectations(r);
    EXPECT_EQ(u.file, path("torus.json"));
    EXPECT_EQ(u.old_text, kTorusScene);
    const std::string expect_block = R"("expect": {
      "method": "param",
      "valid": true,
      "_note": "kept as written",
      "components": 1,
      "genus": [1],
      "quads": {"target": 176, "relative_tolerance": 0.25},
      "singular_vertices": {"target": 2, "tolerance": 4},
      "corner_angles": {"min_deg": 81.0, "max_deg": 100.0, "good_fraction": 0.98},
      "max_distance_quads": 0.15
    })";
    // Everything before and after the expect object is as it was.
    const std::string old_text = kTorusScene;
    const size_t begin = old_text.find("\"expect\": {");
    const size_t end = old_text.find("}\n  }\n}") + 1;
    EXPECT_EQ(u.new_text, old_text.substr(0, begin) + expect_block + old_text.substr(end));
    EXPECT_EQ(u.diff, (std::vector<std::string>{
                          "-    \"quads\": {\"relative_tolerance\": 0.25}",
                          "+    \"quads\": {\"target\": 176, \"relative_tolerance\": 0.25}",
                          "-    \"singular_vertices\": {\"target\": 0, \"tolerance\": 4}",
                          "+    \"singular_vertices\": {\"target\": 2, \"tolerance\": 4}",
                          "-    \"corner_angles\": {\"min_deg\": 45, \"max_deg\": 135, \"good_fraction\": 0.8}",
                          "+    \"corner_angles\": {\"min_deg\": 81.0, \"max_deg\": 100.0, \"good_fraction\": 0.98}",
                          "-    \"max_distance_quads\": 0.25",
                          "+    \"max_distance_quads\": 0.15",
                      }));
    // The result passes its new expectations.
    write("torus.json", u.new_text);
    const RegressionScene again = collect_regression_scenes({path("torus.json")})[0];
    for (const auto& c : compare_with_expectations(r.figures, again.spec)) EXPECT_TRUE(c.passed) << c.name;
    EXPECT_FALSE(updated_expectations(RegressionResult{again, r.figures, {}, true}).changed());
}

TEST_F(RegressionFiles, UpdateAddsExpectationsWhereThereAreNone) {
    write("plain.json", "{\n  \"name\": \"plain\",\n  \"root\": {\"type\": \"sphere\", \"radius\": 1}\n}\n");
    write("block.json", "{\"root\": {\"type\": \"sphere\", \"radius\": 1},\n  \"regress\": {\"quads\": 200}}\n");
    write("mesh.obj", "v 0 0 0\n");
    RegressionFigures f = torus_figures();
    f.genus = {-1};  // an invalid mesh has no genus to take
    for (const char* name : {"plain.json", "block.json", "mesh.obj"}) {
        RegressionResult r{collect_regression_scenes({path(name)})[0], f, {}, true};
        const ExpectationUpdate u = updated_expectations(r);
        ASSERT_TRUE(u.changed()) << name;
        const auto j = nlohmann::json::parse(u.new_text);
        const auto& e = j["regress"]["expect"];
        EXPECT_EQ(e["valid"], true) << name;
        EXPECT_EQ(e["components"], 1) << name;
        EXPECT_FALSE(e.contains("genus")) << name;
        EXPECT_EQ(e["quads"]["target"], 180) << name;
        EXPECT_EQ(e["corner_angles"]["min_deg"], 80.0) << name;
        EXPECT_EQ(e["max_distance_quads"], 0.12) << name;
        EXPECT_EQ(e["method"], "param") << name;
        EXPECT_EQ(u.diff.size(), 7u) << name;  // all new: "+" lines only
        if (std::string(name) == "mesh.obj") {
            EXPECT_EQ(u.file, path("mesh.regress.json"));
            EXPECT_EQ(j["input"], "mesh.obj");
            write("mesh.regress.json", u.new_text);
            EXPECT_EQ(read_regression_sidecar(path("mesh.regress.json")).input, path("mesh.obj"));
        } else {
            EXPECT_EQ(j["root"]["radius"], 1) << name;
            EXPECT_EQ(u.new_text.substr(0, 10), read(path(name)).substr(0, 10));
        }
    }
    RegressionResult failed{collect_regression_scenes({path("plain.json")})[0], RegressionFigures{}, {}, false};
    failed.figures.error = "boom";
    EXPECT_EQ(error_of([&] { updated_expectations(failed); }),
              path("plain.json") + ": no expectations to take: the run failed (boom)");
}

// A flat square [-1, 1]^2 at z = 0 against the sphere of radius sqrt 2 through its corners: the corners lie
// on it, the edge midpoints sqrt 2 - 1 away, the centre sqrt 2.
TEST(MeshDistance, MeasuresVerticesMidpointsAndCentres) {
    PolyMesh m;
    m.positions = {Vec3(-1, -1, 0), Vec3(1, -1, 0), Vec3(1, 1, 0), Vec3(-1, 1, 0)};
    m.add_face({0, 1, 2, 3});
    const CsgSource sphere(make_sphere(std::sqrt(2.0)), "sphere");
    const SurfaceDistance d = mesh_to_surface_distance(m, sphere);
    EXPECT_EQ(d.points, 4u + 4u + 1u);
    EXPECT_NEAR(d.max, std::sqrt(2.0), 1e-9);
    EXPECT_TRUE(d.worst.isZero(1e-12));
    EXPECT_NEAR(d.mean, (4 * (std::sqrt(2.0) - 1) + std::sqrt(2.0)) / 9.0, 1e-9);
}

TEST(ScanDefects, KeepsTheViewsFromOneSideAndAddsSeededNoise) {
    const CsgSource sphere(make_sphere(1.0), "sphere");
    AcquisitionOptions ao;
    ao.resolution = 32;
    const RangeImageSet set = acquire_range_images(sphere, ao);
    ASSERT_EQ(set.views.size(), 26u);
    ScanDefectOptions o;
    o.views_from = Vec3(0, 0, 1);
    o.views_within_deg = 60.0;
    const RangeImageSet top = simulate_scan_defects(set, o);
    // Of the 26 cube directions, the cameras within 60 degrees of +z: the face, 4 edges (45) and 4 corners (54.7).
    ASSERT_EQ(top.views.size(), 9u);
    for (size_t i = 0; i < top.views.size(); ++i) {
        EXPECT_EQ(top.views[i].view_index, int(i));
        EXPECT_GE(-top.views[i].camera.forward().z(), std::cos(60.0 * M_PI / 180.0) - 1e-12);
    }
    EXPECT_EQ(simulate_scan_defects(set, {0.0, 1, Vec3(0, 0, 1), 0.0}).views.size(), 1u);

    o = ScanDefectOptions{};
    o.depth_noise = 0.5;
    o.seed = 7;
    const RangeImageSet noisy = simulate_scan_defects(set, o);
    double sum = 0, sum2 = 0;
    size_t n = 0;
    for (size_t v = 0; v < set.views.size(); ++v) {
        const double h = set.views[v].camera.pixel_spacing;
        for (size_t s = 0; s < set.views[v].depth.size(); ++s) {
            const double e = (double(noisy.views[v].depth[s]) - double(set.views[v].depth[s])) / h;
            sum += e, sum2 += e * e, ++n;
        }
        noisy.views[v].validate("noisy view");  // still sorted along each ray
    }
    ASSERT_GT(n, 10000u);
    EXPECT_NEAR(sum / double(n), 0.0, 0.02);
    EXPECT_NEAR(std::sqrt(sum2 / double(n)), 0.5, 0.02);
    // The same seed gives the same noise; another seed other noise.
    EXPECT_EQ(simulate_scan_defects(set, o).views[3].depth, noisy.views[3].depth);
    o.seed = 8;
    EXPECT_NE(simulate_scan_defects(set, o).views[3].depth, noisy.views[3].depth);
    EXPECT_EQ(error_of([&] { simulate_scan_defects(set, {0.0, 1, Vec3(0.3, 0.2, 1), 10.0}); }),
              "simulate_scan_defects: no view stands within 10 degrees of the views_from direction");
}

// The resolution the runner and `rangequad mesh` choose when no one sets it: for a unit sphere and 3000 quads,
// H = sqrt(4 pi / 3000), 4 pixels per quad edge across the bounds plus margins: 2.2 / (H / 4) + 1 = 137 px.
TEST(QuadResolution, FollowsTheQuadSizeFromTheEstimatedArea) {
    const CsgSource sphere(make_sphere(1.0), "sphere");
    const double h = std::sqrt(4.0 * M_PI / 3000.0);
    const QuadResolution q = resolution_for_quads(sphere, AcquisitionOptions{}, 0.0, 3000.0);
    EXPECT_NEAR(q.area, 4.0 * M_PI, 0.05 * 4.0 * M_PI);
    EXPECT_NEAR(q.quad_size, h, 0.03 * h);
    EXPECT_NEAR(q.resolution, 2.2 / (h / 4.0) + 1.0, 4.0);
    // A quad size wins over the count; the result stays within [32, 512].
    EXPECT_EQ(resolution_for_quads(sphere, AcquisitionOptions{}, 0.13, 3000.0).resolution, 69);  // ceil(2.2 / 0.0325 + 1)
    EXPECT_EQ(resolution_for_quads(sphere, AcquisitionOptions{}, 10.0, 0.0).resolution, 32);
    EXPECT_EQ(resolution_for_quads(sphere, AcquisitionOptions{}, 0.0001, 0.0).resolution, 512);
    EXPECT_EQ(error_of([&] { resolution_for_quads(sphere, AcquisitionOptions{}, 0.0, 0.0); }),
              "resolution_for_quads: give a positive quad_size or quads");
}
