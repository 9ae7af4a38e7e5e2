// `rangequad check` as a user meets it: exit 0 for a valid mesh, 1 for an invalid one with where it is wrong,
// 2 for input it cannot read; the JSON report; --bem.
#include <gtest/gtest.h>

#include <nlohmann/json.hpp>

#include <cmath>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <sys/wait.h>

#include "poly_mesh_fixtures.h"
#include "test_files.h"
#include "rangequad/io/poly_mesh_io.h"

using namespace rangequad;
using namespace rangequad::test;

namespace {

struct CheckRun {
    int code = -1;
    std::string out, err;
};

class CliCheck : public ::testing::Test {
protected:
    std::string path(const std::string& name) const { return folder_.path(name); }
    static std::string slurp(const std::string& p) { return TestFolder::slurp(p); }

    CheckRun run(const std::string& args) const {
        const std::string out = path("stdout.txt"), err = path("stderr.txt");
        const int status = std::system((std::string(RQ_CLI_PATH) + " " + args + " >" + out + " 2>" + err).c_str());
        CheckRun r;
        r.code = WIFEXITED(status) ? WEXITSTATUS(status) : -1;
        r.out = slurp(out);
        r.err = slurp(err);
        std::filesystem::remove(out);
        std::filesystem::remove(err);
        return r;
    }

    TestFolder folder_{"rangequad_cli_check"};
};

}  // namespace

TEST_F(CliCheck, ValidMeshExitsZeroAndWritesJson) {
    write_poly_mesh(cube_grid(4), path("cube.obj"));
    const CheckRun r = run("check " + path("cube.obj") + " --json " + path("report.json"));
    EXPECT_EQ(r.code, 0) << r.out << r.err;
    EXPECT_NE(r.out.find("96 faces (96 quads), 98 vertices, 192 edges, 1 component"), std::string::npos) << r.out;
    EXPECT_NE(r.out.find("component 1: 96 faces, closed, genus 0"), std::string::npos) << r.out;
    EXPECT_NE(r.out.find("\nvalid\n"), std::string::npos) << r.out;
    const nlohmann::json j = nlohmann::json::parse(slurp(path("report.json")));
    EXPECT_TRUE(j["valid"].get<bool>());
    EXPECT_EQ(j["counts"]["faces"], 96);
    EXPECT_EQ(j["components"][0]["genus"], 0);
    EXPECT_TRUE(j["bem"].is_null());
}

TEST_F(CliCheck, BemReportsSolidAngleAndCapacitance) {
    write_poly_mesh(cube_grid(6), path("cube.msh"));
    const CheckRun r = run("check --bem " + path("cube.msh") + " --json " + path("r.json"));
    EXPECT_EQ(r.code, 0) << r.out << r.err;
    EXPECT_NE(r.out.find("component 1: 1.000000 (expected 1, ok)"), std::string::npos) << r.out;
    EXPECT_NE(r.out.find("as a cube: 0.660678"), std::string::npos) << r.out;
    const nlohmann::json j = nlohmann::json::parse(slurp(path("r.json")));
    EXPECT_NEAR(j["bem"]["capacitance"]["value"].get<double>(), 0.6607, 0.02);
    EXPECT_TRUE(j["bem"]["solid_angle_ok"].get<bool>());
}

TEST_F(CliCheck, InvalidMeshExitsOneAndSaysWhere) {
    write_poly_mesh(edited(cube_grid(2), 0), path("open.ply"));
    const CheckRun r = run("check " + path("open.ply"));
    EXPECT_EQ(r.code, 1) << r.out << r.err;
    EXPECT_NE(r.out.find("INVALID: not watertight (1 boundary loops, 4 boundary edges)"), std::string::npos) << r.out;
    EXPECT_NE(r.out.find("boundary_loop at (0, 0, 0): 4 edges"), std::string::npos) << r.out;
    EXPECT_EQ(run("check --open " + path("open.ply")).code, 0);

    PolyMesh tetra;
    tetra.positions = {Vec3(0, 0, 0), Vec3(1, 0, 0), Vec3(0, 1, 0), Vec3(0, 0, 1)};
    for (auto f : {std::array<uint32_t, 3>{0, 2, 1}, {0, 1, 3}, {0, 3, 2}, {1, 2, 3}}) tetra.add_face(f.begin(), f.end());
    write_poly_mesh(tetra, path("tetra.obj"));
    const CheckRun t = run("check " + path("tetra.obj"));
    EXPECT_EQ(t.code, 1);
    EXPECT_NE(t.out.find("not pure quad (4 other faces)"), std::string::npos) << t.out;
    EXPECT_EQ(run("check --any-polygons " + path("tetra.obj")).code, 0);

    // With --bem an inward cavity wall also fails the solid-angle test.
    write_poly_mesh(concatenate(cube_grid(3, 3.0), cube_grid(2, 1.0, Vec3(1, 1, 1))), path("cavity.obj"));
    const CheckRun c = run("check --bem " + path("cavity.obj"));
    EXPECT_EQ(c.code, 1);
    EXPECT_NE(c.out.find("solid-angle test failed"), std::string::npos) << c.out;
    EXPECT_NE(c.out.find("inward_component"), std::string::npos) << c.out;
}

TEST_F(CliCheck, UnreadableInputExitsTwoAndWritesNothing) {
    const CheckRun missing = run("check " + path("missing.obj") + " --json " + path("r.json"));
    EXPECT_EQ(missing.code, 2);
    EXPECT_NE(missing.err.find("missing.obj: no such file"), std::string::npos) << missing.err;
    std::ofstream(path("bad.msh")) << "$MeshFormat\n4.1 0 8\n$EndMeshFormat\n$Nodes\n1 1 1 1\n2 1 0 1\n1\n0 x 0\n$EndNodes\n";
    const CheckRun bad = run("check " + path("bad.msh") + " --json " + path("r.json"));
    EXPECT_EQ(bad.code, 2);
    EXPECT_NE(bad.err.find("bad.msh: line 8: 'x' is not a number"), std::string::npos) << bad.err;
    EXPECT_EQ(run("check " + path("mesh.xyz")).code, 2);
    write_poly_mesh(cube_grid(1), path("cube.obj"));
    EXPECT_EQ(run("check " + path("cube.obj") + " --json " + path("no/such/folder.json")).code, 2);
    EXPECT_FALSE(std::filesystem::exists(path("r.json")));
    EXPECT_EQ(run("check").code, 2);  // the mesh argument is required
}

// A cube against a cube 10 % larger about the same centre: the larger one's corners are sqrt(3) x 5 % of the
// side from the smaller one, and every point of the smaller one is at least 5 % of the side inside the
// larger; the reference's diagonal is sqrt(3) sides.
TEST_F(CliCheck, ReferenceDistanceIsTwoSidedAndJudgedByTheReferencesDiagonal) {
    write_poly_mesh(cube_grid(4, 1.1, Vec3::Constant(-0.05)), path("large.obj"));
    write_poly_mesh(cube_grid(4), path("unit.ply"));
    const CheckRun r = run("check " + path("large.obj") + " --reference " + path("unit.ply") + " --json " + path("d.json"));
    EXPECT_EQ(r.code, 0) << r.out << r.err;
    EXPECT_NE(r.out.find("mesh to reference: max 5.000 %"), std::string::npos) << r.out;
    EXPECT_NE(r.out.find("reference to mesh: max 2.887 %"), std::string::npos) << r.out;
    const nlohmann::json j = nlohmann::json::parse(slurp(path("d.json")));
    const nlohmann::json& d = j["reference_distance"];
    EXPECT_NEAR(d["diagonal"].get<double>(), std::sqrt(3.0), 1e-12);
    EXPECT_NEAR(d["mesh_to_reference"]["max"].get<double>(), 0.05 * std::sqrt(3.0), 1e-9);
    EXPECT_NEAR(d["reference_to_mesh"]["max"].get<double>(), 0.05, 1e-9);
    EXPECT_NEAR(d["two_sided_max_percent"].get<double>(), 5.0, 1e-6);
    EXPECT_FALSE(d.contains("passed"));  // no bound asked

    const CheckRun strict = run("check " + path("large.obj") + " --reference " + path("unit.ply") + " --max-distance 4");
    EXPECT_EQ(strict.code, 1) << strict.out;
    EXPECT_NE(strict.out.find("two-sided max 5.000 % EXCEEDS the allowed 4.000 %"), std::string::npos) << strict.out;
    EXPECT_EQ(run("check " + path("large.obj") + " --reference " + path("unit.ply") + " --max-distance 6").code, 0);
    EXPECT_EQ(run("check " + path("unit.ply") + " --reference " + path("unit.ply") + " --max-distance 1e-9").code, 0);

    const CheckRun missing = run("check " + path("large.obj") + " --reference " + path("none.ply"));
    EXPECT_EQ(missing.code, 2);
    EXPECT_NE(missing.err.find("none.ply: no such file"), std::string::npos) << missing.err;
    EXPECT_EQ(run("check " + path("large.obj") + " --max-distance 1").code, 2);  // needs --reference
}
