// `rangequad regress` as a user (and CI) runs it: the fast subset of scenes/ passes, a wrong expectation
// fails with its reason, --update rewrites it. These run the whole pipeline on a torus at 40 px (seconds).
#include <gtest/gtest.h>

#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <sys/wait.h>
#include <unistd.h>

#include <nlohmann/json.hpp>

namespace fs = std::filesystem;

namespace {

struct CliResult {
    int code = -1;
    std::string out, err;
};

class RegressCli : public ::testing::Test {
protected:
    void SetUp() override {
        dir_ = fs::temp_directory_path() / ("rangequad_regress_" + std::to_string(::getpid()) + "_" +
                                            ::testing::UnitTest::GetInstance()->current_test_info()->name());
        fs::remove_all(dir_);
        fs::create_directories(dir_);
    }
    void TearDown() override { fs::remove_all(dir_); }
    std::string path(const std::string& name) const { return (dir_ / name).string(); }
    static std::string read(const std::string& p) {
        std::ifstream in(p, std::ios::binary);
        std::stringstream s;
        s << in.rdbuf();
        return s.str();
    }
    CliResult run(const std::string& args) const {
        const std::string out = path("stdout.txt"), err = path("stderr.txt");
        const int status = std::system((std::string(RQ_CLI_PATH) + " " + args + " >" + out + " 2>" + err).c_str());
        CliResult r;
        r.code = WIFEXITED(status) ? WEXITSTATUS(status) : -1;
        r.out = read(out);
        r.err = read(err);
        return r;
    }
    fs::path dir_;
};

// The torus scene of scenes/ with one expectation made wrong: genus 2 instead of 1.
std::string wrong_torus() {
    std::ifstream in(std::string(RQ_SCENES_DIR) + "/torus.json");
    std::stringstream s;
    s << in.rdbuf();
    std::string text = s.str();
    const size_t at = text.find("\"genus\": [1]");
    if (at == std::string::npos) return "";
    text.replace(at, 12, "\"genus\": [2]");
    const size_t name = text.find("\"name\": \"torus\"");
    if (name != std::string::npos) text.replace(name, 15, "\"name\": \"torus_wrong\"");
    return text;
}

}  // namespace

TEST_F(RegressCli, FastSubsetOfTheSceneLibraryPasses) {
    const CliResult r = run("--threads 2 regress --fast --previews " + std::string(RQ_SCENES_DIR) + " --out " + path("out"));
    EXPECT_EQ(r.code, 0) << r.out << r.err;
    const auto j = nlohmann::json::parse(read(path("out/regress.json")));
    ASSERT_GE(j["scenes"].size(), 2u) << r.out;
    EXPECT_EQ(j["failed"], 0) << r.out;
    for (const auto& s : j["scenes"]) {
        EXPECT_TRUE(s["fast"].get<bool>());
        EXPECT_TRUE(s["passed"].get<bool>()) << s["name"] << ": " << s["why"];
        EXPECT_NE(r.out.find(s["name"].get<std::string>()), std::string::npos);
        // The mesh it wrote is valid for `rangequad check` too.
        const std::string mesh = s["figures"]["mesh"];
        EXPECT_EQ(run("check -q " + mesh).code, 0) << mesh;
        // Its picture is a PNG beside it, shown in the Markdown table by file name.
        const std::string picture = s["figures"]["preview"];
        EXPECT_EQ(read(picture).substr(0, 8), std::string("\x89PNG\r\n\x1a\n", 8)) << picture;
        EXPECT_NE(read(path("out/regress.md")).find("](" + std::filesystem::path(picture).filename().string() + ")"), std::string::npos);
    }
    EXPECT_NE(read(path("out/regress.md")).find("| **PASS** |"), std::string::npos);
}

TEST_F(RegressCli, FailsOnAWrongExpectationAndUpdateRewritesIt) {
    const std::string text = wrong_torus();
    ASSERT_FALSE(text.empty());
    std::ofstream(path("torus_wrong.json"), std::ios::binary) << text;
    const CliResult r = run("--threads 2 regress " + path("torus_wrong.json") + " --out " + path("out"));
    EXPECT_EQ(r.code, 1) << r.out << r.err;
    EXPECT_NE(r.out.find("FAIL    genus: [1] (expected [2])"), std::string::npos) << r.out;
    const auto j = nlohmann::json::parse(read(path("out/regress.json")));
    ASSERT_EQ(j["scenes"].size(), 1u);
    EXPECT_FALSE(j["scenes"][0]["passed"].get<bool>());
    size_t failed = 0;
    for (const auto& c : j["scenes"][0]["checks"]) failed += !c["passed"].get<bool>();
    EXPECT_EQ(failed, 1u) << j.dump(2);  // only the wrong one
    EXPECT_EQ(read(path("torus_wrong.json")), text);  // a plain run never writes the scene

    const CliResult u = run("--threads 2 regress --update " + path("torus_wrong.json") + " --out " + path("out"));
    EXPECT_EQ(u.code, 0) << u.out << u.err;
    EXPECT_NE(u.out.find("-    \"genus\": [2]\n+    \"genus\": [1]\n"), std::string::npos) << u.out;
    const auto updated = nlohmann::json::parse(read(path("torus_wrong.json")));
    EXPECT_EQ(updated["regress"]["expect"]["genus"], nlohmann::json::array({1}));
    EXPECT_EQ(updated["root"]["major_radius"], 1.0);
}

TEST_F(RegressCli, UnreadableScenesFailTheirRowAndMissingOnesStopTheRun) {
    std::ofstream(path("broken.json")) << R"({"root": {"type": "sphere", "radius": 1}, "regress": {"expect": {"genus": "one"}}})";
    const CliResult r = run("regress " + path("broken.json") + " --out " + path("out"));
    EXPECT_EQ(r.code, 1) << r.out << r.err;
    EXPECT_NE(r.out.find("run: " + path("broken.json") + ": /regress/expect/genus: must be an array with one genus per component"),
              std::string::npos)
        << r.out;
    const CliResult missing = run("regress " + path("nothing.json") + " --out " + path("out"));
    EXPECT_EQ(missing.code, 2);
    EXPECT_EQ(missing.err, "rangequad: error: " + path("nothing.json") + ": no such file or folder\n");
    fs::create_directories(path("empty"));
    const CliResult empty = run("regress " + path("empty") + " --out " + path("out"));
    EXPECT_EQ(empty.code, 2);
    EXPECT_NE(empty.err.find("no scenes to run"), std::string::npos) << empty.err;
}
