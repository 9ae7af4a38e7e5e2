// The command line as a user meets it: exit codes, messages that name the file and field, no partial output.
#include <gtest/gtest.h>

#include <algorithm>

#include <nlohmann/json.hpp>

#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <sys/wait.h>
#include <unistd.h>

namespace fs = std::filesystem;

namespace {

struct CliRun {
    int code = -1;
    std::string out, err;
};

class Cli : public ::testing::Test {
protected:
    void SetUp() override {
        dir_ = fs::temp_directory_path() / ("rangequad_cli_" + std::to_string(::getpid()) + "_" +
                                            ::testing::UnitTest::GetInstance()->current_test_info()->name());
        fs::remove_all(dir_);
        fs::create_directories(dir_);
    }
    void TearDown() override { fs::remove_all(dir_); }

    std::string path(const std::string& name) const { return (dir_ / name).string(); }
    void write(const std::string& name, const std::string& text) const { std::ofstream(path(name), std::ios::binary) << text; }

    CliRun run(const std::string& args) const {
        const std::string out = path("stdout.txt"), err = path("stderr.txt");
        const std::string cmd = std::string(RQ_CLI_PATH) + " " + args + " >" + out + " 2>" + err;
        const int status = std::system(cmd.c_str());
        CliRun r;
        r.code = WIFEXITED(status) ? WEXITSTATUS(status) : -1;
        auto slurp = [](const std::string& p) {
            std::ifstream in(p);
            std::stringstream s;
            s << in.rdbuf();
            return s.str();
        };
        r.out = slurp(out);
        r.err = slurp(err);
        fs::remove(out);
        fs::remove(err);
        return r;
    }
    // Files in the folder other than the test's own inputs.
    size_t files_besides(std::initializer_list<std::string> inputs) const {
        size_t n = 0;
        for (const auto& e : fs::directory_iterator(dir_)) {
            bool input = false;
            for (const auto& i : inputs) input |= e.path().filename() == i;
            n += !input;
        }
        return n;
    }

    fs::path dir_;
};

}  // namespace

TEST_F(Cli, RendersTheDefaultSceneAndReportsIt) {
    const CliRun r = run("render -o " + path("s.exr") + " --resolution 24 --views 6 --points " + path("s.ply") +
                      " --preview " + path("s.png"));
    ASSERT_EQ(r.code, 0) << r.err;
    EXPECT_TRUE(fs::exists(path("s.exr")));
    EXPECT_TRUE(fs::exists(path("s.ply")));
    EXPECT_TRUE(fs::exists(path("s.png")));
    const CliRun info = run("info " + path("s.exr"));
    ASSERT_EQ(info.code, 0) << info.err;
    EXPECT_NE(info.out.find("6 views"), std::string::npos) << info.out;
    const CliRun preview = run("preview " + path("s.exr") + " -o " + path("p.png") + " --shading depth");
    EXPECT_EQ(preview.code, 0) << preview.err;
    EXPECT_TRUE(fs::exists(path("p.png")));
}

TEST_F(Cli, BadSceneFilesExitTwoNamingTheFieldAndWriteNothing) {
    write("bad.json", "{\n  \"root\": {\"type\": \"sphere\",\n   \"radius\": 1,,\n}}");
    CliRun r = run("render " + path("bad.json") + " -o " + path("out.exr"));
    EXPECT_EQ(r.code, 2);
    EXPECT_NE(r.err.find(path("bad.json") + ": line 3, column 16: malformed JSON"), std::string::npos) << r.err;

    write("neg.json", R"({"root": {"type": "sphere", "radius": -1}})");
    r = run("render " + path("neg.json") + " -o " + path("out.exr"));
    EXPECT_EQ(r.code, 2);
    EXPECT_NE(r.err.find(path("neg.json") + ": /root/radius: must be positive, got -1"), std::string::npos) << r.err;

    write("unknown.json", R"({"root": {"type": "icosahedron"}})");
    r = run("render " + path("unknown.json") + " -o " + path("out.exr"));
    EXPECT_EQ(r.code, 2);
    EXPECT_NE(r.err.find("unknown node type 'icosahedron'"), std::string::npos) << r.err;
    EXPECT_EQ(files_besides({"bad.json", "neg.json", "unknown.json"}), 0u);
}

TEST_F(Cli, BadMeshVdbAndExrInputsExitTwo) {
    write("tri.obj", "v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 4\n");
    CliRun r = run("render " + path("tri.obj") + " -o " + path("out.exr"));
    EXPECT_EQ(r.code, 2);
    EXPECT_NE(r.err.find(path("tri.obj") + ": line 4:"), std::string::npos) << r.err;

    write("grid.vdb", "this is not a vdb file");
    r = run("render " + path("grid.vdb") + " -o " + path("out.exr"));
    EXPECT_EQ(r.code, 2);
    EXPECT_NE(r.err.find(path("grid.vdb")), std::string::npos) << r.err;

    // A real file cut in half.
    ASSERT_EQ(run("render -o " + path("whole.exr") + " --resolution 16 --views 3 -q").code, 0);
    const auto size = fs::file_size(path("whole.exr"));
    fs::resize_file(path("whole.exr"), size / 2);
    r = run("info " + path("whole.exr"));
    EXPECT_EQ(r.code, 2);
    EXPECT_NE(r.err.find(path("whole.exr")), std::string::npos) << r.err;
    r = run("render " + path("whole.exr") + " -o " + path("again.exr"));
    EXPECT_EQ(r.code, 2);
    EXPECT_EQ(files_besides({"tri.obj", "grid.vdb", "whole.exr"}), 0u);
}

TEST_F(Cli, MissingFilesAndUsageErrorsExitTwo) {
    CliRun r = run("render " + path("nothing.json") + " -o " + path("out.exr"));
    EXPECT_EQ(r.code, 2);
    EXPECT_NE(r.err.find(path("nothing.json") + ": no such file"), std::string::npos) << r.err;
    r = run("render " + path("nothing.stl") + " -o " + path("out.exr"));
    EXPECT_EQ(r.code, 2);
    EXPECT_NE(r.err.find("no such file"), std::string::npos) << r.err;
    r = run("info " + path("nothing.exr"));
    EXPECT_EQ(r.code, 2);
    r = run("render");  // no -o
    EXPECT_EQ(r.code, 2);
    r = run("render -o " + path("x.exr") + " --resolution 1");
    EXPECT_EQ(r.code, 2);
    r = run("render --views 6 -o " + path("no/such/folder/x.exr"));
    EXPECT_EQ(r.code, 2);
    EXPECT_NE(r.err.find("does not exist"), std::string::npos) << r.err;
    r = run("frobnicate");
    EXPECT_EQ(r.code, 2);
    EXPECT_EQ(run("--help").code, 0);
    EXPECT_EQ(run("render --help").code, 0);
    EXPECT_EQ(files_besides({}), 0u);
}

TEST_F(Cli, FieldWritesStatsPlyAndPreview) {
    write("box.json", R"({"root": {"type": "box", "size": [2, 2, 2]}})");
    const CliRun r = run("field " + path("box.json") + " --resolution 24 -v -o " + path("f.ply") + " --stats " +
                         path("f.json") + " --preview " + path("f.png"));
    ASSERT_EQ(r.code, 0) << r.err;
    EXPECT_NE(r.out.find("singularities: 8 (8 of +1/4"), std::string::npos) << r.out;
    EXPECT_NE(r.out.find("seconds: acquisition"), std::string::npos) << r.out;
    std::ifstream in(path("f.json"));
    const nlohmann::json j = nlohmann::json::parse(in);
    EXPECT_EQ(j["singularity_index_sum"].get<double>(), 2.0);  // a box: genus 0
    EXPECT_EQ(j["singularities"].size(), 8u);
    EXPECT_GT(j["triangles"].get<size_t>(), 1000u);
    EXPECT_GT(j["overlap_pairs"].get<size_t>(), 1000u);
    EXPECT_TRUE(j["seconds"].contains("solve"));
    size_t per_image = 0;
    for (const auto& img : j["images"]) per_image += img["triangles"].get<size_t>();
    EXPECT_EQ(per_image, j["triangles"].get<size_t>());
    // The PLY declares segments and points; the PNG starts with its signature.
    std::ifstream ply(path("f.ply"), std::ios::binary);
    std::string header((std::istreambuf_iterator<char>(ply)), std::istreambuf_iterator<char>());
    EXPECT_EQ(header.rfind("ply\nformat binary_little_endian 1.0", 0), 0u);
    EXPECT_NE(header.find("element edge"), std::string::npos);
    std::ifstream png(path("f.png"), std::ios::binary);
    char sig[8] = {};
    png.read(sig, 8);
    EXPECT_EQ(std::string(sig + 1, 3), "PNG");
}

TEST_F(Cli, FieldRejectsBadInputWithoutWriting) {
    write("bad.json", R"({"root": {"type": "torus", "major_radius": 1}})");
    CliRun r = run("field " + path("bad.json") + " --stats " + path("f.json"));
    EXPECT_EQ(r.code, 2);
    EXPECT_NE(r.err.find("/root: field 'minor_radius' is missing"), std::string::npos) << r.err;
    write("dirs.txt", "1 0 0\n");
    r = run("field --resolution 16 --field-file " + path("dirs.txt") + " --stats " + path("f.json"));
    EXPECT_EQ(r.code, 2);
    EXPECT_NE(r.err.find(path("dirs.txt") + ": 1 directions, but the atlas has"), std::string::npos) << r.err;
    r = run("field --max-view-angle 120");
    EXPECT_EQ(r.code, 2);
    EXPECT_EQ(files_besides({"bad.json", "dirs.txt"}), 0u);
}

TEST_F(Cli, MeshOfATorusIsAValidGenusOneQuadMeshThatCheckAccepts) {
    write("torus.json", R"({"root": {"type": "torus", "major_radius": 1.0, "minor_radius": 0.4}})");
    const CliRun r = run("mesh " + path("torus.json") + " --resolution 40 --quad-size 0.25 -o " + path("t.obj") +
                         " --stats " + path("t.json"));
    ASSERT_EQ(r.code, 0) << r.out << r.err;
    std::ifstream in(path("t.json"));
    const nlohmann::json j = nlohmann::json::parse(in);
    EXPECT_TRUE(j["valid"].get<bool>());
    EXPECT_EQ(j["faces"].get<size_t>(), j["quads"].get<size_t>());
    ASSERT_EQ(j["genus"].size(), 1u);
    EXPECT_EQ(j["genus"][0].get<int>(), 1);
    // A torus has no singular vertices; its area over the quad size squared bounds the count loosely (the
    // seamless grid must stretch around the hole).
    EXPECT_EQ(j["singular_vertices"].get<size_t>(), 0u);
    const double area = 4 * 3.14159265358979 * 3.14159265358979 * 1.0 * 0.4;
    EXPECT_GT(j["quads"].get<double>(), 0.6 * area / (0.25 * 0.25));
    EXPECT_LT(j["quads"].get<double>(), 1.2 * area / (0.25 * 0.25));
    EXPECT_EQ(j["seam_residual_max"].get<double>(), j["seam_residual_max"].get<double>());  // present, a number
    EXPECT_TRUE(j["repair"]["loops_left"].empty());  // the repair ran and left nothing open
    const CliRun c = run("check " + path("t.obj"));
    EXPECT_EQ(c.code, 0) << c.out << c.err;
    // Msh for Gmsh, triangulated.
    const CliRun m = run("mesh " + path("torus.json") + " --resolution 40 --quad-size 0.25 --triangulate -q -o " + path("t.msh"));
    EXPECT_EQ(m.code, 0) << m.err;
    EXPECT_TRUE(fs::exists(path("t.msh")));
}

TEST_F(Cli, MeshRefusesBadOutputsAndTinyQuadsWritingNothing) {
    write("torus.json", R"({"root": {"type": "torus", "major_radius": 1.0, "minor_radius": 0.4}})");
    CliRun r = run("mesh " + path("torus.json") + " --resolution 24 -o " + path("t.stl"));
    EXPECT_EQ(r.code, 2);
    EXPECT_NE(r.err.find(".obj, .ply or .msh"), std::string::npos) << r.err;
    r = run("mesh " + path("torus.json") + " --resolution 24 --quad-size 0.01 -o " + path("t.obj"));
    EXPECT_EQ(r.code, 2);
    EXPECT_NE(r.err.find("raise the resolution"), std::string::npos) << r.err;
    r = run("mesh " + path("torus.json") + " --resolution 24 --view-selection-angle -5 -o " + path("t.obj"));
    EXPECT_EQ(r.code, 2);
    EXPECT_NE(r.err.find("view-selection-angle"), std::string::npos) << r.err;
    EXPECT_EQ(files_besides({"torus.json"}), 0u);
}

// Voxel quads from the command line: the safety net's output is a valid mesh of the right genus whose count
// follows the requested one, and the stats say which method made it.
TEST_F(Cli, MeshOfTouchingAndSeparateCubesSaysWhichPartsMerged) {
    // Three unit cubes as separate pieces of triangles: two sharing the face x = 1, one 1.5 away.
    auto cubes = [](const std::vector<double>& xs) {
        std::string obj;
        int base = 1;
        for (double x0 : xs) {
            for (int c = 0; c < 8; ++c)
                obj += "v " + std::to_string(x0 + (c & 1)) + " " + std::to_string((c >> 1) & 1) + " " + std::to_string((c >> 2) & 1) + "\n";
            const int q[6][4] = {{0, 2, 3, 1}, {4, 5, 7, 6}, {0, 1, 5, 4}, {2, 6, 7, 3}, {0, 4, 6, 2}, {1, 3, 7, 5}};
            for (const auto& f : q)
                obj += "f " + std::to_string(base + f[0]) + " " + std::to_string(base + f[1]) + " " + std::to_string(base + f[2]) + " " +
                       std::to_string(base + f[3]) + "\n";
            base += 8;
        }
        return obj;
    };
    write("cubes.obj", cubes({0.0, 1.0, 3.5}));
    const CliRun r = run("mesh " + path("cubes.obj") + " --method voxel --quads 800 -o " + path("c.obj") + " --stats " + path("c.json"));
    ASSERT_EQ(r.code, 0) << r.out << r.err;
    EXPECT_NE(r.out.find("3 pieces of triangles"), std::string::npos) << r.out;
    std::ifstream in(path("c.json"));
    const nlohmann::json j = nlohmann::json::parse(in);
    EXPECT_EQ(j["input_mesh_pieces"].get<int>(), 3);
    ASSERT_EQ(j["components"].size(), 2u);
    // One part is the 2 x 1 x 1 box the touching cubes make, the other the lone cube.
    std::vector<double> widths;
    for (const auto& c : j["components"]) widths.push_back(c["bounds"][1][0].get<double>() - c["bounds"][0][0].get<double>());
    std::sort(widths.begin(), widths.end());
    EXPECT_NEAR(widths[0], 1.0, 0.05);
    EXPECT_NEAR(widths[1], 2.0, 0.05);
}

TEST_F(Cli, MeshByVoxelQuadsIsValidAndSaysSo) {
    write("torus.json", R"({"root": {"type": "torus", "major_radius": 1.0, "minor_radius": 0.4}})");
    const CliRun r = run("mesh " + path("torus.json") + " --method voxel --quads 600 -o " + path("t.obj") + " --stats " + path("t.json"));
    ASSERT_EQ(r.code, 0) << r.out << r.err;
    std::ifstream in(path("t.json"));
    const nlohmann::json j = nlohmann::json::parse(in);
    EXPECT_EQ(j["method"].get<std::string>(), "voxel");
    EXPECT_TRUE(j["valid"].get<bool>());
    EXPECT_EQ(j["genus"][0].get<int>(), 1);
    EXPECT_GT(j["quads"].get<double>(), 0.5 * 600);
    EXPECT_LT(j["quads"].get<double>(), 1.6 * 600);
    EXPECT_EQ(run("check " + path("t.obj")).code, 0);
    // The topology check ran and agreed (a torus is well above the voxels' size); --topology-refinement 1
    // keeps the check without refining, below 1 is refused.
    EXPECT_TRUE(j["voxel"]["topology_checked"].get<bool>());
    EXPECT_TRUE(j["voxel"]["topology_matched"].get<bool>());
    EXPECT_EQ(j["voxel"]["solid_euler_characteristic"].get<long>(), 0);  // a solid torus
    EXPECT_EQ(j["voxel"]["solid_parts"].get<long>(), 1);
    const CliRun kept = run("mesh " + path("torus.json") + " --method voxel --quads 600 --topology-refinement 1 -o " +
                            path("t1.obj") + " --stats " + path("t1.json"));
    ASSERT_EQ(kept.code, 0) << kept.out << kept.err;
    const nlohmann::json k = nlohmann::json::parse(std::ifstream(path("t1.json")));
    EXPECT_TRUE(k["voxel"]["topology_checked"].get<bool>());
    EXPECT_EQ(k["voxel"]["topology_refinements"].get<long>(), 0);
    EXPECT_EQ(k["voxel"]["voxel_size"].get<double>(), k["voxel"]["requested_voxel_size"].get<double>());
    EXPECT_EQ(run("mesh " + path("torus.json") + " --method voxel --topology-refinement 0.5 -o " + path("t2.obj")).code, 2);
    EXPECT_FALSE(fs::exists(path("t2.obj")));
    // A picture of it: a PNG of three 120 px views side by side.
    ASSERT_EQ(run("preview " + path("t.obj") + " --tile 120 -o " + path("t.png")).code, 0);
    std::ifstream png(path("t.png"), std::ios::binary);
    unsigned char header[24] = {};
    png.read(reinterpret_cast<char*>(header), 24);
    EXPECT_EQ(header[1], 'P');
    EXPECT_EQ((header[16] << 24) | (header[17] << 16) | (header[18] << 8) | header[19], 360);  // width
    EXPECT_EQ((header[20] << 24) | (header[21] << 16) | (header[22] << 8) | header[23], 120);  // height
    EXPECT_EQ(run("mesh " + path("torus.json") + " --method nonsense -o " + path("u.obj")).code, 2);
    EXPECT_FALSE(fs::exists(path("u.obj")));
    // Voxel quads bound solids: with --open they are refused before anything is rendered, naming both flags.
    const CliRun open = run("mesh " + path("torus.json") + " --open --method voxel -o " + path("u.obj"));
    EXPECT_EQ(open.code, 2);
    EXPECT_NE(open.err.find("--open"), std::string::npos) << open.err;
    EXPECT_NE(open.err.find("--method voxel"), std::string::npos) << open.err;
    EXPECT_FALSE(fs::exists(path("u.obj")));
}

// --log writes one JSON object per line: the start with the arguments, the stages as they start (in order:
// rendering progress up to all views, then the voxel quads, then the check), and the end with the exit code;
// on a failure the end carries the error the terminal shows, and the exit code matches the process's.
TEST_F(Cli, LogIsJsonLinesFromStartToEndWithTheExitCode) {
    auto read_log = [&](const std::string& name) {
        std::ifstream in(path(name));
        std::vector<nlohmann::json> events;
        for (std::string line; std::getline(in, line);) events.push_back(nlohmann::json::parse(line));
        return events;
    };
    write("ball.json", R"({"root": {"type": "sphere", "radius": 1}})");
    const CliRun ok = run("--log " + path("ok.jsonl") + " mesh " + path("ball.json") + " --quads 200 --method voxel -q -o " + path("ball.obj"));
    ASSERT_EQ(ok.code, 0) << ok.err;
    const std::vector<nlohmann::json> events = read_log("ok.jsonl");
    ASSERT_GE(events.size(), 4u);
    EXPECT_EQ(events.front()["event"], "start");
    EXPECT_EQ(events.back()["event"], "end");
    EXPECT_EQ(events.back()["exit"], 0);
    EXPECT_FALSE(events.back().contains("error"));
    std::vector<std::string> stages;
    int rendered = 0, views = 0;
    double t = 0.0;
    for (const auto& e : events) {
        EXPECT_GE(e["t"].get<double>(), t);  // in time order
        t = e["t"].get<double>();
        if (e["event"] == "stage") stages.push_back(e["stage"]);
        if (e["event"] == "progress") rendered = e["done"], views = e["all"];
    }
    EXPECT_EQ(stages, (std::vector<std::string>{"voxel quads", "check"}));
    EXPECT_EQ(views, 0);  // voxel quads of a source with a distance need no views: none are rendered
    EXPECT_EQ(rendered, 0);

    const CliRun bad = run("--log " + path("bad.jsonl") + " mesh " + path("missing.json") + " -q -o " + path("x.obj"));
    EXPECT_EQ(bad.code, 2);
    const std::vector<nlohmann::json> failed = read_log("bad.jsonl");
    ASSERT_EQ(failed.size(), 2u);
    EXPECT_EQ(failed.back()["exit"], 2);
    EXPECT_NE(bad.err.find(failed.back()["error"].get<std::string>()), std::string::npos) << bad.err;
}

// Numbers out of range are refused in words, naming the option (not with the largest double as the bound).
TEST_F(Cli, NonPositiveQuadCountOrSizeIsRefusedInWords) {
    write("ball.json", R"({"root": {"type": "sphere", "radius": 1}})");
    for (const std::string option : {"--quads 0", "--quad-size -1", "--quads abc"}) {
        const CliRun r = run("mesh " + path("ball.json") + " " + option + " -o " + path("ball.obj"));
        EXPECT_EQ(r.code, 2) << option;
        EXPECT_NE(r.err.find("must be a positive number"), std::string::npos) << option << ": " << r.err;
        EXPECT_EQ(r.err.find("179769"), std::string::npos) << r.err;
        EXPECT_FALSE(fs::exists(path("ball.obj")));
    }
}

// The log names the steps within the stages too, in the pipeline's order: the atlas's, the field's and the
// parametrization's steps, then the rounding rounds with their counts (the last with every integer rounded).
TEST_F(Cli, LogNamesTheStepsWithinTheStagesInOrder) {
    write("ball.json", R"({"root": {"type": "sphere", "radius": 1}})");
    const CliRun r = run("--log " + path("p.jsonl") + " param " + path("ball.json") + " --resolution 40 --quads 60 -q");
    ASSERT_EQ(r.code, 0) << r.err;
    std::ifstream in(path("p.jsonl"));
    std::vector<std::string> steps;
    size_t rounded = 0, integers = 0, rendered = 0, views = 0;
    for (std::string line; std::getline(in, line);) {
        const nlohmann::json e = nlohmann::json::parse(line);
        if (e["event"] == "progress" && e["stage"] == "rendering") {
            EXPECT_TRUE(steps.empty()) << "rendering after " << steps.back();
            rendered = e["done"], views = e["all"];
            continue;
        }
        if (e["event"] != "progress") continue;
        if (e["stage"] == "rounding") {
            EXPECT_GE(e["done"].get<size_t>(), rounded);
            rounded = e["done"], integers = e["all"];
            continue;
        }
        EXPECT_EQ(rounded, 0u) << "a step after the rounding: " << e["stage"];
        steps.push_back(e["stage"]);
    }
    EXPECT_EQ(steps, (std::vector<std::string>{"atlas: triangulation", "atlas: overlaps", "atlas: closure", "atlas: weights",
                                               "field: features", "field: graph", "field: solve", "field: topology", "param: setup",
                                               "param: translation reduction", "param: assembly", "param: solve"}));
    EXPECT_GT(integers, 0u);
    EXPECT_EQ(rounded, integers);
    EXPECT_EQ(views, 26u);  // the parametrization needs the views: all rendered first
    EXPECT_EQ(rendered, views);
}

// `mesh` renders no views when the quads will be voxel quads of a source with a distance: with --method
// voxel, and with auto when the samples expected are well above the parametrization's budget (it says why,
// in the stats' fallback reason). The mesh is the same kind either way: valid, closed, of the solid's genus.
TEST_F(Cli, MeshSkipsTheRenderingWhenVoxelQuadsNeedNoViews) {
    write("ring.json", R"({"root": {"type": "torus", "major_radius": 1, "minor_radius": 0.3}})");
    const CliRun r = run("mesh " + path("ring.json") + " --quads 1500 --max-param-samples 1000 -o " + path("ring.obj") + " --stats " +
                         path("ring.json.stats"));
    ASSERT_EQ(r.code, 0) << r.err;
    EXPECT_NE(r.out.find("views not rendered"), std::string::npos) << r.out;
    EXPECT_EQ(r.out.find(" views at "), std::string::npos) << r.out;  // the rendering's summary line
    std::ifstream in(path("ring.json.stats"));
    const nlohmann::json j = nlohmann::json::parse(in);
    EXPECT_EQ(j["method"], "voxel");
    EXPECT_NE(j["fallback_reason"].get<std::string>().find("not rendered"), std::string::npos) << j["fallback_reason"];
    EXPECT_TRUE(j["valid"].get<bool>());
    EXPECT_EQ(j["genus"], nlohmann::json::array({1}));
    EXPECT_NEAR(j["quads"].get<double>(), 1500.0, 0.25 * 1500.0);
    // Within the budget the views are rendered and the parametrization is tried.
    const CliRun p = run("mesh " + path("ring.json") + " --quads 100 --resolution 40 -o " + path("ring2.obj"));
    EXPECT_EQ(p.out.find("views not rendered"), std::string::npos) << p.out;
    EXPECT_NE(p.out.find(" views at "), std::string::npos) << p.out;
}

TEST_F(Cli, MeshOfAnOpenSheetFindsItOpenAndKeepsItsBoundary) {
    // A wavy height field written as OBJ, given without --open: it bounds no solid, so it is meshed as the
    // open surface it is (one boundary loop), not closed into slabs.
    std::ostringstream obj;
    const int n = 16;
    for (int j = 0; j <= n; ++j)
        for (int i = 0; i <= n; ++i)
            obj << "v " << double(i) / n << " " << double(j) / n << " " << 0.1 * std::sin(4.0 * i / n) << "\n";
    for (int j = 0; j < n; ++j)
        for (int i = 0; i < n; ++i) {
            const int a = j * (n + 1) + i + 1, b = a + 1, c = a + n + 2, d = a + n + 1;
            obj << "f " << a << " " << b << " " << c << "\nf " << a << " " << c << " " << d << "\n";
        }
    write("sheet.obj", obj.str());
    const CliRun r = run("mesh " + path("sheet.obj") + " --quads 150 -o " + path("sheet_quads.obj") + " --stats " +
                         path("s.json"));
    ASSERT_EQ(r.code, 0) << r.out << r.err;
    EXPECT_NE(r.out.find("open surface found"), std::string::npos) << r.out;
    EXPECT_EQ(r.out.find("do not pair up"), std::string::npos) << r.out;  // expected of an open surface: no warning
    const CliRun check = run("check " + path("sheet_quads.obj") + " --open --json " + path("c.json"));
    ASSERT_EQ(check.code, 0) << check.out;
    std::ifstream in(path("c.json"));
    const auto j = nlohmann::json::parse(in);
    EXPECT_EQ(j["topology"]["boundary_loops"], 1);
    EXPECT_EQ(j["topology"]["components"], 1);
    std::ifstream sin(path("s.json"));
    EXPECT_TRUE(nlohmann::json::parse(sin)["open_surface"].get<bool>());
    // Voxel quads cannot bound it: refused in words, nothing written.
    const CliRun voxel = run("mesh " + path("sheet.obj") + " --method voxel -o " + path("v.obj"));
    EXPECT_EQ(voxel.code, 2);
    EXPECT_NE(voxel.err.find("open surface"), std::string::npos) << voxel.err;
    EXPECT_FALSE(fs::exists(path("v.obj")));
}
