// Hardening (README "Hardening"): the inputs the fuzzers of fuzz/ found, kept as files (tests/data/fuzz/), and
// inputs at the edge of sanity: a scene far from the origin or a millionth of a unit across, an empty one,
// headers that claim a billion vertices or a 100000 x 100000 image, NaN depths. Each must end in a clear
// InputError / IoError naming the file (exit 2 in the CLI, nothing written) or in a correct result.
#include <gtest/gtest.h>

#include <chrono>
#include <cmath>
#include <cstdint>
#include <cstdlib>
#include <cstring>
#include <filesystem>
#include <functional>
#include <limits>
#include <string>
#include <sys/wait.h>
#include <vector>

#include "rangequad/acquire/acquire.h"
#include "rangequad/core/error.h"
#include "rangequad/io/mesh_io.h"
#include "rangequad/io/range_image_io.h"
#include "rangequad/pipeline/origin_shift.h"
#include "rangequad/pipeline/pipeline.h"
#include "rangequad/scene/csg_source.h"
#include "rangequad/scene/openscad.h"
#include "rangequad/scene/scene_file.h"
#include "rangequad/scene/vdb_source.h"
#include "test_files.h"

using namespace rangequad;
using rangequad::test::TestFolder;

namespace {

const std::string kFuzzData = std::string(RQ_TEST_DATA_DIR) + "/fuzz/";

// The message of the InputError or IoError that `f` throws (any other outcome fails the test).
std::string refusal(const std::function<void()>& f) {
    try {
        f();
    } catch (const InputError& e) {
        return e.what();
    } catch (const IoError& e) {
        return e.what();
    } catch (const std::exception& e) {
        ADD_FAILURE() << "not an InputError or IoError: " << e.what();
        return {};
    }
    ADD_FAILURE() << "no error";
    return {};
}

template <class T>
void put(std::string& out, T x) {
    out.append(reinterpret_cast<const char*>(&x), sizeof(T));  // little-endian host (x86)
}

// A flat single-part EXR header (no pixels: readers must refuse it before they look for any) with one float
// channel "Z" and both windows (0, 0) - (width - 1, height - 1).
std::string exr_header_only(int32_t width, int32_t height) {
    std::string f("\x76\x2f\x31\x01", 4);
    put<int32_t>(f, 2);
    auto attribute = [&](const std::string& name, const std::string& type, const std::string& value) {
        f += name + '\0' + type + '\0';
        put<int32_t>(f, int32_t(value.size()));
        f += value;
    };
    std::string channels = std::string("Z") + '\0';
    put<int32_t>(channels, 2);                // FLOAT
    channels += std::string(4, '\0');         // pLinear, reserved
    put<int32_t>(channels, 1), put<int32_t>(channels, 1);
    channels += '\0';
    std::string box;
    for (int32_t v : {0, 0, width - 1, height - 1}) put<int32_t>(box, v);
    std::string one, zero2;
    put<float>(one, 1.0f);
    put<float>(zero2, 0.0f), put<float>(zero2, 0.0f);
    attribute("channels", "chlist", channels);
    attribute("compression", "compression", std::string(1, '\0'));
    attribute("dataWindow", "box2i", box);
    attribute("displayWindow", "box2i", box);
    attribute("lineOrder", "lineOrder", std::string(1, '\0'));
    attribute("pixelAspectRatio", "float", one);
    attribute("screenWindowCenter", "v2f", zero2);
    attribute("screenWindowWidth", "float", one);
    f += '\0';
    return f;
}

// The same header followed by its pixels (uncompressed scanlines: an offset table, then per line its y, its
// byte count and the floats).
std::string flat_exr(int32_t width, int32_t height, const std::vector<float>& depths) {
    std::string f = exr_header_only(width, height);
    const size_t line_bytes = 8 + 4 * size_t(width);
    const size_t first = f.size() + 8 * size_t(height);
    for (int32_t y = 0; y < height; ++y) put<uint64_t>(f, first + size_t(y) * line_bytes);
    for (int32_t y = 0; y < height; ++y) {
        put<int32_t>(f, y);
        put<int32_t>(f, 4 * width);
        for (int32_t x = 0; x < width; ++x) put<float>(f, depths[size_t(y) * size_t(width) + size_t(x)]);
    }
    return f;
}

std::string pfm(int w, int h, const std::vector<float>& values) {
    std::string s = "Pf\n" + std::to_string(w) + " " + std::to_string(h) + "\n-1.0\n";
    for (float v : values) put<float>(s, v);
    return s;
}

const char* kOrthographicSidecar = R"({"camera_model": "orthographic", "pixel_spacing": 0.1, "cx": 1.5, "cy": 1.5})";

struct CliRun {
    int code = -1;
    std::string err;
};

// `rangequad ARGS` with stderr captured.
CliRun run_cli(const TestFolder& folder, const std::string& args) {
    const std::string err = folder.path("stderr.txt");
    const int status = std::system((std::string(RQ_CLI_PATH) + " " + args + " >/dev/null 2>" + err).c_str());
    CliRun r;
    r.code = WIFEXITED(status) ? WEXITSTATUS(status) : -1;
    r.err = TestFolder::slurp(err);
    std::filesystem::remove(err);
    return r;
}

double seconds_of(const std::function<void()>& f) {
    const auto t = std::chrono::steady_clock::now();
    f();
    return std::chrono::duration<double>(std::chrono::steady_clock::now() - t).count();
}

// A sphere rendered at 40 px and meshed to about 200 quads.
MeshedAtlas mesh_sphere(const Vec3& centre, double radius, RangeImageSet* images = nullptr) {
    Mat4 placement = Mat4::Identity();
    placement.topRightCorner<3, 1>() = centre;
    const CsgSource source(make_transform(make_sphere(radius), placement), "sphere");
    AcquisitionOptions ao;
    ao.resolution = 40;
    const RangeImageSet set = acquire_range_images(source, ao);
    if (images) *images = set;
    PipelineOptions po;
    po.param.target_quads = 200;
    return mesh_range_images(set, &source, po);
}

// Largest |distance to the sphere| over the mesh's vertices, relative to the radius.
double relative_distance_error(const PolyMesh& mesh, const Vec3& centre, double radius) {
    double worst = 0.0;
    for (const Vec3& p : mesh.positions) worst = std::max(worst, std::abs((p - centre).norm() - radius) / radius);
    return worst;
}

}  // namespace

// Every input the fuzzers found a crash, hang, leak or runaway allocation with, after the fix: a clear error
// naming the file (and the line or field where there is one).
TEST(FuzzFindings, KeptInputsAreRefusedNamingTheFileAndWhy) {
    struct Case {
        std::string file;
        std::function<void(const std::string&)> read;
        std::string why;
    };
    const std::vector<Case> cases = {
        // nlohmann throws out_of_range (not parse_error) for a number beyond double: it escaped the parser.
        {"scene_json/number_overflow.json", [](const std::string& p) { read_scene_file(p); },
         "line 1, column 39: malformed JSON: number overflow parsing '1e999'"},
        // The same in a PFM's sidecar.
        {"pfm/sidecar_number_overflow.pfm", [](const std::string& p) { read_range_images(p); },
         "sidecar_number_overflow.json: malformed JSON (number overflow parsing '1e999')"},
        // 15 bytes whose attribute size made OpenEXR allocate 1.9 GB before it checked anything.
        {"exr/attribute_size_lie.exr", [](const std::string& p) { read_range_images(p); },
         "attribute 'b' declares 1953720588 bytes, more than the 0 left in the file"},
        // The channel list is read up to its empty name whatever its declared size; where the two disagree
        // OpenEXR read the next attribute from the wrong place and allocated 1.7 GB for a garbage size.
        {"exr/channel_list_size_lie.exr", [](const std::string& p) { read_range_images(p); },
         "part 0: attribute 'channels' of type chlist: the channel list does not fill its size"},
        // An ASCII face index of 5.6e25: its message converted it to long long (undefined behaviour).
        {"ply/index_beyond_integers.ply", [](const std::string& p) { read_triangle_mesh(p); },
         "line 13: face index 5.55556e+25 is out of range (the file has 3 vertices)"},
        // Two vertex elements, one with u v: read as one list with uv for some vertices only (an invalid mesh).
        {"ply/two_vertex_elements.ply", [](const std::string& p) { read_triangle_mesh(p); },
         "line 9: a second element 'vertex' (a PLY file has one)"},
        // A metadata value's length of 4 GB: OpenVDB allocated and zeroed it before reading (15 s, 4.2 GB).
        {"vdb/metadata_length_beyond_the_end.vdb", [](const std::string& p) { load_vdb_source(p); },
         "grid 0's metadata value declares 4294901770 bytes, more than the 10395 left in the file"},
        // The same for the name of a grid's transform type (1.7 GB).
        {"vdb/transform_name_beyond_the_end.vdb", [](const std::string& p) { load_vdb_source(p); },
         "grid 0's transform type declares 1694564352 bytes, more than the 18 left in the file"},
        // A nearly singular transform: OpenVDB's ArithmeticError escaped from inside the source.
        {"vdb/singular_transform.vdb", [](const std::string& p) { load_vdb_source(p); },
         "grid 'density' has a singular transform"},
        // A corrupt tree: OpenVDB read past the end of the file making nodes until memory ran out (and loaded
        // a bool from a byte that is neither 0 nor 1).
        {"vdb/counts_past_the_end.vdb", [](const std::string& p) { load_vdb_source(p); },
         "not a readable OpenVDB file"},
    };
    for (const Case& c : cases) {
        SCOPED_TRACE(c.file);
        const std::string path = kFuzzData + c.file;
        ASSERT_TRUE(std::filesystem::exists(path));
        const std::string message = refusal([&] { c.read(path); });
        EXPECT_NE(message.find(c.why), std::string::npos) << message;
        EXPECT_NE(message.find(std::filesystem::path(path).stem().string()), std::string::npos) << message;
    }
}

// Every file kept under tests/data/fuzz/ is in the list above or at least refused cleanly (a finding added
// without its case still runs).
TEST(FuzzFindings, EveryKeptFileIsRefused) {
    size_t files = 0;
    for (const auto& entry : std::filesystem::recursive_directory_iterator(kFuzzData)) {
        if (!entry.is_regular_file()) continue;
        const std::string path = entry.path().string(), kind = entry.path().parent_path().filename().string();
        SCOPED_TRACE(path);
        if (kind == "scene_json") refusal([&] { read_scene_file(path); });
        else if (kind == "openscad_csg") refusal([&] { read_openscad_csg(path); });
        else if ((kind == "exr" || kind == "pfm") && entry.path().extension() != ".json") refusal([&] { read_range_images(path); });
        else if (kind == "vdb") refusal([&] { load_vdb_source(path); });
        else if (kind == "obj" || kind == "ply" || kind == "stl" || kind == "off") refusal([&] { read_triangle_mesh(path); });
        else continue;
        ++files;
    }
    EXPECT_GE(files, 4u);
}

// Found by reading the readers while writing the fuzzers.
TEST(FuzzFindings, ReviewedReaderEdges) {
    TestFolder folder("rq_hardening");
    // A PLY list whose count type is float: 1e30 does not convert to a count (undefined behaviour before).
    std::string ply = "ply\nformat binary_little_endian 1.0\nelement vertex 3\nproperty float x\nproperty float y\n"
                      "property float z\nelement face 1\nproperty list float int vertex_indices\nend_header\n";
    for (float v : {0.f, 0.f, 0.f, 1.f, 0.f, 0.f, 0.f, 1.f, 0.f}) put<float>(ply, v);
    put<float>(ply, 1e30f);
    const std::string float_count = folder.write("float_count.ply", ply);
    EXPECT_NE(refusal([&] { read_triangle_mesh(float_count); }).find(float_count + ": face 0: list length"),
              std::string::npos);
    // An element without properties but 4 billion items: nothing to read, so no 4 billion empty iterations.
    const std::string empty_element = folder.write(
        "empty_element.ply", "ply\nformat ascii 1.0\nelement junk 4294967295\nelement vertex 3\nproperty float x\n"
                             "property float y\nproperty float z\nelement face 1\nproperty list uchar int "
                             "vertex_indices\nend_header\n0 0 0\n1 0 0\n0 1 0\n3 0 1 2\n");
    TriangleMesh mesh;
    EXPECT_LT(seconds_of([&] { mesh = read_triangle_mesh(empty_element); }), 1.0);
    EXPECT_EQ(mesh.triangles.size(), 1u);
    // Sidecar integers beyond int would wrap (4294967297 read as 1); a float beyond float cannot be a depth.
    const std::string image = folder.write("wide.pfm", pfm(1, 1, {1.0f}));
    folder.write("wide.json", R"({"camera_model": "orthographic", "pixel_spacing": 1, "cx": 0, "cy": 0,
                                  "width": 4294967297, "height": 1})");
    EXPECT_NE(refusal([&] { read_range_images(image); }).find("wide.json: field 'width' is out of range"),
              std::string::npos);
    folder.write("wide.json", R"({"camera_model": "orthographic", "pixel_spacing": 1, "cx": 0, "cy": 0,
                                  "invalid_value": 1e300})");
    EXPECT_NE(refusal([&] { read_range_images(image); }).find("wide.json: field 'invalid_value' must be within float range"),
              std::string::npos);
}

// 1e6 units from the origin the atlas' float positions keep 0.06 units, coarser than the 0.05 pixels of a
// unit sphere at 40 px: the pipeline meshes next to the origin and moves the quads back.
TEST(EdgeOfSanity, SceneFarFromTheOriginMeshesNextToItAndMovesBack) {
    const Vec3 far(1e6, -1e6, 1e6);
    RangeImageSet images;
    const MeshedAtlas at_far = mesh_sphere(far, 1.0, &images);
    EXPECT_EQ(far_origin_shift(images), at_far.origin_shift);
    EXPECT_LT((at_far.origin_shift - far).norm(), 0.1);
    EXPECT_TRUE(at_far.report.validity.valid) << validity_summary(at_far.report);
    EXPECT_NEAR(double(at_far.report.faces), 200.0, 50.0);  // the quads asked for (without the shift: none)
    EXPECT_LT(relative_distance_error(at_far.quads.mesh, far, 1.0), 0.02);
    // A scene near the origin is not moved.
    AcquisitionOptions ao;
    ao.resolution = 8;
    EXPECT_EQ(far_origin_shift(acquire_range_images(CsgSource(make_sphere(1.0), "sphere"), ao)), Vec3::Zero());
}

TEST(EdgeOfSanity, MillionthOfAUnitSceneMeshes) {
    const MeshedAtlas tiny = mesh_sphere(Vec3::Zero(), 1e-6);
    EXPECT_TRUE(tiny.report.validity.valid) << validity_summary(tiny.report);
    EXPECT_GT(tiny.report.faces, 100u);
    EXPECT_LT(relative_distance_error(tiny.quads.mesh, Vec3::Zero(), 1e-6), 0.02);
}

TEST(EdgeOfSanity, EmptyScenesAreRefusedByName) {
    TestFolder folder("rq_hardening");
    const std::string disjoint = folder.write("disjoint.json", R"({"root": {"type": "intersection", "children": [
        {"type": "sphere", "radius": 1, "center": [-5, 0, 0]}, {"type": "sphere", "radius": 1, "center": [5, 0, 0]}]}})");
    CliRun r = run_cli(folder, "mesh " + disjoint + " -o " + folder.path("out.obj") + " -q");
    EXPECT_EQ(r.code, 2);
    EXPECT_NE(r.err.find(disjoint + ": the solid is empty"), std::string::npos) << r.err;
    const std::string no_children = folder.write("none.json", R"({"root": {"type": "union", "children": []}})");
    r = run_cli(folder, "mesh " + no_children + " -o " + folder.path("out.obj") + " -q");
    EXPECT_EQ(r.code, 2);
    EXPECT_NE(r.err.find(no_children + ": /root/children: must be a non-empty array"), std::string::npos) << r.err;
    const std::string no_faces = folder.write("points.obj", "v 0 0 0\nv 1 0 0\nv 0 1 0\n");
    r = run_cli(folder, "mesh " + no_faces + " -o " + folder.path("out.obj") + " -q");
    EXPECT_EQ(r.code, 2);
    EXPECT_NE(r.err.find(no_faces), std::string::npos) << r.err;
    EXPECT_FALSE(std::filesystem::exists(folder.path("out.obj")));
}

// Headers that claim a billion elements in a file of a few bytes: refused at once, without reserving for them.
TEST(EdgeOfSanity, BillionElementHeadersAreRefusedQuickly) {
    TestFolder folder("rq_hardening");
    const std::string ply = folder.write(
        "billion.ply", "ply\nformat binary_little_endian 1.0\nelement vertex 1000000000\nproperty float x\n"
                       "property float y\nproperty float z\nelement face 1000000000\nproperty list uchar int "
                       "vertex_indices\nend_header\n");
    const std::string off = folder.write("billion.off", "OFF\n3 1000000000 0\n0 0 0\n1 0 0\n0 1 0\n3 0 1 2\n");
    const std::string off_vertices = folder.write("billion_vertices.off", "OFF\n1000000000 1 0\n0 0 0\n");
    std::string message;
    EXPECT_LT(seconds_of([&] { message = refusal([&] { read_triangle_mesh(ply); }); }), 1.0);
    EXPECT_NE(message.find(ply + ": truncated (the file ends in vertex 0 of the 1000000000"), std::string::npos)
        << message;
    EXPECT_LT(seconds_of([&] { message = refusal([&] { read_triangle_mesh(off); }); }), 1.0);
    EXPECT_NE(message.find(off + ": line 6: the file ends after 1 of the 1000000000 faces declared on line 2"),
              std::string::npos) << message;
    EXPECT_LT(seconds_of([&] { message = refusal([&] { read_triangle_mesh(off_vertices); }); }), 1.0);
    EXPECT_NE(message.find("of the 1000000000 vertices declared on line 2"), std::string::npos) << message;
    // As a user meets it.
    const CliRun r = run_cli(folder, "mesh " + ply + " -o " + folder.path("out.obj") + " -q");
    EXPECT_EQ(r.code, 2);
    EXPECT_NE(r.err.find(ply + ": truncated"), std::string::npos) << r.err;
    EXPECT_FALSE(std::filesystem::exists(folder.path("out.obj")));
}

// A 100000 x 100000 image would take 40 GB for its sample counts alone: refused from its header.
TEST(EdgeOfSanity, HugeDeclaredExrIsRefusedFromItsHeader) {
    TestFolder folder("rq_hardening");
    const std::string huge = folder.write("huge.exr", exr_header_only(100000, 100000));
    folder.write("huge.json", kOrthographicSidecar);
    std::string message = refusal([&] { read_range_images(huge); });
    EXPECT_NE(message.find(huge + ": part 0: the data window is 100000 x 100000 pixels; a range image may have at most"),
              std::string::npos) << message;
    // Too wide, though not too many pixels.
    const std::string wide = folder.write("wide.exr", exr_header_only(65536, 1024));
    folder.write("wide.json", kOrthographicSidecar);
    message = refusal([&] { read_range_images(wide); });
    EXPECT_NE(message.find("the data window is 65536 x 1024 pixels"), std::string::npos) << message;
    const CliRun r = run_cli(folder, "mesh " + huge + " -o " + folder.path("out.obj") + " -q");
    EXPECT_EQ(r.code, 2);
    EXPECT_NE(r.err.find("100000 x 100000"), std::string::npos) << r.err;
    EXPECT_FALSE(std::filesystem::exists(folder.path("out.obj")));
}

// NaN depths are pixels without a hit (docs/range-image-input.md); an image of nothing but NaN has no surface.
TEST(EdgeOfSanity, NanDepthsAreNoHitsAndAllNanIsRefused) {
    TestFolder folder("rq_hardening");
    const float nan = std::numeric_limits<float>::quiet_NaN();
    std::vector<float> depths(16, 2.0f);
    depths[0] = depths[5] = depths[15] = nan;
    const std::string some = folder.write("some.pfm", pfm(4, 4, depths));
    folder.write("some.json", kOrthographicSidecar);
    const RangeImageSet set = read_range_images(some);
    ASSERT_EQ(set.views.size(), 1u);
    EXPECT_EQ(set.views[0].depth.size(), 13u);
    for (float d : set.views[0].depth) EXPECT_EQ(d, 2.0f);
    EXPECT_NO_THROW(set.views[0].validate("some.pfm"));

    // The same in a flat EXR from elsewhere (a NaN is never a hit, whatever the sidecar's invalid_value).
    const std::string exr = folder.write("some.exr", flat_exr(4, 4, depths));
    folder.write("some.json", kOrthographicSidecar);
    const RangeImageSet from_exr = read_range_images(exr);
    ASSERT_EQ(from_exr.views.size(), 1u);
    EXPECT_EQ(from_exr.views[0].depth.size(), 13u);
    EXPECT_NO_THROW(from_exr.views[0].validate("some.exr"));

    const std::string none = folder.write("none.pfm", pfm(4, 4, std::vector<float>(16, nan)));
    folder.write("none.json", kOrthographicSidecar);
    const RangeImageSet empty = read_range_images(none);
    EXPECT_EQ(empty.sample_count(), 0u);
    EXPECT_NE(refusal([&] { mesh_range_images(empty, nullptr); }).find(none + ": no pixel holds a hit"),
              std::string::npos);
    const CliRun r = run_cli(folder, "mesh " + none + " -o " + folder.path("out.obj") + " -q");
    EXPECT_EQ(r.code, 2);
    EXPECT_NE(r.err.find(none + ": no pixel holds a hit"), std::string::npos) << r.err;
    EXPECT_FALSE(std::filesystem::exists(folder.path("out.obj")));
}

// Each parser recurses per level of nesting (and so do the SDF tree's evaluations): 100000 levels overflowed
// the stack. Past a bound that real files stay well within, the nesting is refused where it happens.
TEST(EdgeOfSanity, DeepNestingIsRefusedNotAStackOverflow) {
    auto repeat = [](const std::string& s, int n) {
        std::string out;
        for (int i = 0; i < n; ++i) out += s;
        return out;
    };
    EXPECT_NE(refusal([&] { parse_openscad_csg("cube(size=" + repeat("[", 100000) + repeat("]", 100000) + ");", "v.csg"); })
                  .find("v.csg: line 1, column 43: values nested deeper than 32 levels"),
              std::string::npos);
    EXPECT_NE(refusal([&] { parse_openscad_csg("cube(size=" + repeat("-", 100000) + "1);", "s.csg"); })
                  .find("s.csg: line 1, column 43: values nested deeper than 32 levels"),
              std::string::npos);
    EXPECT_NE(refusal([&] { parse_openscad_csg(repeat("group(){", 100000) + repeat("}", 100000), "g.csg"); })
                  .find("g.csg: line 1, column 4001: statements nested deeper than 500 levels"),
              std::string::npos);
    // At the bound (499 groups and the cube): parsed, converted and evaluated.
    const SdfNodePtr deep = parse_openscad_csg(repeat("group(){", 499) + "cube(size=[2,2,2], center=true);" +
                                               repeat("}", 499), "deep.csg");
    EXPECT_NEAR(deep->evaluate(Vec3(3, 0, 0)), 2.0, 1e-12);

    const std::string nodes = "{\"root\":" + repeat(R"({"type": "transform", "child": )", 20000) +
                              R"({"type": "sphere", "radius": 1})" + repeat("}", 20000) + "}";
    EXPECT_NE(refusal([&] { parse_scene_json(nodes, "n.json"); }).find("nodes nested deeper than 256 levels"),
              std::string::npos);
    const std::string at_bound = "{\"root\":" + repeat(R"({"type": "transform", "translate": [1, 0, 0], "child": )", 255) +
                                 R"({"type": "sphere", "radius": 1})" + repeat("}", 255) + "}";
    EXPECT_NEAR(parse_scene_json(at_bound, "ok.json").root->evaluate(Vec3(255, 0, 0)), -1.0, 1e-9);
}
