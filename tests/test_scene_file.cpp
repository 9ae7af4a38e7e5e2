// JSON scene files: what parses, and the exact messages for what does not.
#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>

#include "rangequad/core/error.h"
#include "rangequad/scene/csg_source.h"
#include "rangequad/scene/scene_file.h"

using namespace rangequad;

namespace {

std::string message_of(const std::string& text) {
    try {
        parse_scene_json(text, "scene.json");
    } catch (const InputError& e) {
        return e.what();
    }
    return "(no error)";
}

}  // namespace

TEST(SceneFile, ParsesTreesTransformsAndSettings) {
    const SceneFile s = parse_scene_json(R"({
      "name": "bracket",
      "acquisition": {"views": 14, "resolution": 120, "margin": 0.1},
      "root": {"type": "difference", "children": [
        {"type": "box", "size": [2, 1, 0.5]},
        {"type": "cylinder", "radius": 0.2, "height": 2, "translate": [0.5, 0, 0]},
        {"type": "sphere", "radius": 0.3, "scale": [1, 1, 2], "rotate": {"axis": [0, 0, 1], "angle": 90},
         "matrix": [[1,0,0,-0.5],[0,1,0,0],[0,0,1,0],[0,0,0,1]]}
      ]}
    })", "bracket.json");
    EXPECT_EQ(s.name, "bracket");
    EXPECT_EQ(*s.acquisition.views, 14);
    EXPECT_EQ(*s.acquisition.resolution, 120);
    EXPECT_DOUBLE_EQ(*s.acquisition.margin, 0.1);
    EXPECT_EQ(s.root->primitive_count(), 3);
    // Inside the box, away from the holes; inside the bore at x = 0.5; inside the ellipsoid at x = -0.5.
    EXPECT_LT(s.root->evaluate(Vec3(0.8, 0.3, 0.0)), 0.0);
    EXPECT_GT(s.root->evaluate(Vec3(0.5, 0.0, 0.0)), 0.0);
    EXPECT_GT(s.root->evaluate(Vec3(-0.5, 0.0, 0.5)), 0.0);  // the ellipsoid reaches z = 0.6
    EXPECT_LT(s.root->evaluate(Vec3(-0.5, 0.4, 0.0)), 0.0);  // ellipsoid is 0.3 wide in y
}

TEST(SceneFile, DefaultSceneParsesAndIsBounded) {
    const SceneFile s = parse_scene_json(default_scene_json(), "<default scene>");
    CsgSource src(s.root, s.name);
    EXPECT_GT(src.bounds().diagonal().norm(), 1.0);
    EXPECT_LT(src.signed_distance(Vec3(0.5, 0.4, 0.0)), 0.0);   // in the block
    EXPECT_GT(src.signed_distance(Vec3(-0.35, 0.0, 0.0)), 0.0);  // in the bore
}

TEST(SceneFile, MalformedJsonNamesLineAndColumn) {
    EXPECT_EQ(message_of("{\n  \"root\": {\"type\": \"sphere\",\n   \"radius\": 1,,\n}}"),
              "scene.json: line 3, column 16: malformed JSON: syntax error while parsing object key - unexpected ','; "
              "expected string literal");
}

TEST(SceneFile, UnknownPrimitiveSuggestsTheNearestName) {
    EXPECT_EQ(message_of(R"({"root": {"type": "spere", "radius": 1}})"),
              "scene.json: /root/type: unknown node type 'spere' (did you mean 'sphere'?); known types: box, capsule, "
              "cone, cylinder, difference, half_space, intersection, rounded_box, smooth_union, sphere, torus, "
              "transform, union");
}

TEST(SceneFile, NegativeRadiusNamesTheField) {
    EXPECT_EQ(message_of(R"({"root": {"type": "union", "children": [{"type": "sphere", "radius": 1},
                                                                      {"type": "sphere", "radius": -2}]}})"),
              "scene.json: /root/children/1/radius: must be positive, got -2");
}

TEST(SceneFile, OtherMistakesAreLocated) {
    EXPECT_EQ(message_of(R"({"root": {"type": "sphere", "radus": 1}})"),
              "scene.json: /root/radus: unknown field 'radus' (did you mean 'radius'?); allowed here: center, matrix, "
              "radius, rotate, scale, translate, type");
    EXPECT_EQ(message_of(R"({"root": {"type": "box"}})"), "scene.json: /root: field 'size' is missing");
    EXPECT_EQ(message_of(R"({"root": {"type": "sphere", "radius": 1, "translate": [1, 2]}})"),
              "scene.json: /root/translate: must be an array of 3 numbers");
    EXPECT_EQ(message_of(R"({"root": {"type": "sphere", "radius": 1}, "acquisition": {"views": 0}})"),
              "scene.json: /acquisition/views: must be a positive integer, got 0");
    EXPECT_EQ(message_of(R"({"root": {"type": "sphere", "radius": 1, "scale": [1, 0, 1]}})"),
              "scene.json: /root/scale/1: must be positive, got 0");
    EXPECT_EQ(message_of(R"([1, 2])"), "scene.json: /: a scene file must be a JSON object with a \"root\" node");
}

TEST(SceneFile, MissingFileIsAnIoError) {
    const std::string path = (std::filesystem::temp_directory_path() / "rangequad_no_such_scene.json").string();
    try {
        read_scene_file(path);
        FAIL() << "no error";
    } catch (const IoError& e) {
        EXPECT_EQ(std::string(e.what()), path + ": no such file");
    }
}
