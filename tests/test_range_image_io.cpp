// Range image I/O: our EXR layout round trip, foreign inputs (hand-made flat EXR, PFM + sidecar, the shared
// bunny scan), list files and folders, error messages, the points PLY and the preview PNG.
#include <gtest/gtest.h>
#include <zlib.h>

#include <cmath>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <limits>
#include <random>
#include <string>
#include <vector>

#include "rangequad/core/error.h"
#include "rangequad/io/preview.h"
#include "rangequad/io/range_image_io.h"

namespace rq = rangequad;
namespace fs = std::filesystem;

namespace {

class TempDir {
public:
    TempDir() {
        std::random_device rd;
        path_ = fs::temp_directory_path() / ("rangequad_io_test_" + std::to_string(rd()) + std::to_string(rd()));
        fs::create_directories(path_);
    }
    ~TempDir() {
        std::error_code ec;
        fs::remove_all(path_, ec);
    }
    std::string file(const std::string& name) const { return (path_ / name).string(); }
    const fs::path& path() const { return path_; }

private:
    fs::path path_;
};

void write_bytes(const std::string& path, const std::string& bytes) {
    std::ofstream out(path, std::ios::binary);
    out.write(bytes.data(), std::streamsize(bytes.size()));
}
std::string read_bytes(const std::string& path) {
    std::ifstream in(path, std::ios::binary);
    return std::string((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
}

template <class T>
void put(std::string& out, T x) {
    out.append(reinterpret_cast<const char*>(&x), sizeof(T));  // little-endian host (x86)
}

// A rotation that is not exact in float, so the doubles must be stored as doubles.
rq::Mat4 some_pose(double angle, const rq::Vec3& t) {
    rq::Mat4 m = rq::Mat4::Identity();
    m.topLeftCorner<3, 3>() = Eigen::AngleAxisd(angle, rq::Vec3(1, 2, 3).normalized()).toRotationMatrix();
    m.topRightCorner<3, 1>() = t;
    return m;
}

// Three views: ortho with normals and 0..4 hits per pixel; pinhole ray-distance without normals; a pinhole
// view with no hits at all.
rq::RangeImageSet synthetic_set() {
    rq::RangeImageSet set;
    set.source = "synthetic test scene";
    {
        rq::Camera cam;
        cam.projection = rq::Projection::Orthographic;
        cam.width = 5;
        cam.height = 4;
        cam.pixel_spacing = 0.1;
        cam.cx = 2.0;
        cam.cy = 1.5;
        cam.world_from_camera = some_pose(0.7, rq::Vec3(0.1, -2.3, 4.7));
        rq::RangeViewBuilder b(cam);
        for (size_t p = 0; p < 20; ++p) {
            const int hits = int((p * 3) % 5);  // 0, 3, 1, 4, 2, ...
            if (!hits) continue;
            b.begin_pixel(p);
            for (int k = 0; k < hits; ++k) {
                const rq::Vec3f n = rq::Vec3f(float(p) * 0.1f + 0.3f, float(k) - 1.7f, 0.9f).normalized();
                b.add_sample(1.0f / 3.0f + float(p) * 0.71f + float(k) * 0.123f, n);
            }
        }
        set.views.push_back(b.finish(0, "ortho view (+1,-1,0)"));
    }
    {
        rq::Camera cam;
        cam.projection = rq::Projection::Pinhole;
        cam.depth_kind = rq::DepthKind::RayDistance;
        cam.width = 3;
        cam.height = 2;
        cam.fx = 100.1;
        cam.fy = 99.7;
        cam.cx = 1.1;
        cam.cy = 0.45;
        cam.world_from_camera = some_pose(-2.1, rq::Vec3(10.0 / 3.0, 0.2, -1.0));
        rq::RangeViewBuilder b(cam);
        b.begin_pixel(1);
        for (float d : {0.5f, 0.5f, 2.25f, 7.1f}) b.add_sample(d);  // equal depths keep their order
        b.begin_pixel(5);
        b.add_sample(3.0e-7f);
        set.views.push_back(b.finish(1, "pinhole"));
    }
    {
        rq::Camera cam;
        cam.projection = rq::Projection::Pinhole;
        cam.width = 2;
        cam.height = 3;
        cam.fx = cam.fy = 50.0;
        cam.cx = 0.5;
        cam.cy = 1.0;
        set.views.push_back(rq::RangeViewBuilder(cam).finish(2, "empty"));
    }
    return set;
}

void expect_same_bits(const std::vector<float>& a, const std::vector<float>& b) {
    ASSERT_EQ(a.size(), b.size());
    if (!a.empty())  // (memcmp of an empty vector's null data() is undefined, even for 0 bytes)
        EXPECT_EQ(0, std::memcmp(a.data(), b.data(), a.size() * sizeof(float)));
}

void expect_same_view(const rq::RangeView& a, const rq::RangeView& b) {
    EXPECT_EQ(a.view_index, b.view_index);
    EXPECT_EQ(a.name, b.name);
    EXPECT_EQ(a.camera.projection, b.camera.projection);
    EXPECT_EQ(a.camera.depth_kind, b.camera.depth_kind);
    EXPECT_EQ(a.camera.width, b.camera.width);
    EXPECT_EQ(a.camera.height, b.camera.height);
    EXPECT_EQ(a.camera.pixel_spacing, b.camera.pixel_spacing);
    EXPECT_EQ(a.camera.fx, b.camera.fx);
    EXPECT_EQ(a.camera.fy, b.camera.fy);
    EXPECT_EQ(a.camera.cx, b.camera.cx);
    EXPECT_EQ(a.camera.cy, b.camera.cy);
    EXPECT_TRUE(a.camera.world_from_camera == b.camera.world_from_camera) << b.camera.world_from_camera;
    EXPECT_EQ(a.sample_offset, b.sample_offset);
    expect_same_bits(a.depth, b.depth);
    ASSERT_EQ(a.normal.size(), b.normal.size());
    for (size_t i = 0; i < a.normal.size(); ++i) EXPECT_TRUE(a.normal[i] == b.normal[i]) << i;
    ASSERT_EQ(a.uv.size(), b.uv.size());
    if (!a.uv.empty())  // (as above)
        EXPECT_EQ(0, std::memcmp(a.uv.data(), b.uv.data(), a.uv.size() * sizeof(Eigen::Vector2f)));  // NaN too
}

// Expects `f` to throw E with every one of `parts` in its message.
template <class E, class F>
void expect_error(F&& f, std::initializer_list<std::string> parts) {
    try {
        f();
        ADD_FAILURE() << "no exception";
    } catch (const E& e) {
        for (const std::string& p : parts) EXPECT_NE(std::string(e.what()).find(p), std::string::npos) << e.what();
    } catch (const std::exception& e) {
        ADD_FAILURE() << "wrong exception type: " << e.what();
    }
}

std::string pfm(const char* magic, int w, int h, bool little, const std::vector<float>& rows_bottom_up) {
    std::string s = std::string(magic) + "\n" + std::to_string(w) + " " + std::to_string(h) + "\n" +
                    (little ? "-1.0" : "1.0") + "\n";
    for (float f : rows_bottom_up) {
        char b[4];
        std::memcpy(b, &f, 4);
        if (!little) std::swap(b[0], b[3]), std::swap(b[1], b[2]);
        s.append(b, 4);
    }
    return s;
}

const char* kPinholeSidecar = R"({
  "camera_model": "pinhole, no distortion",
  "width": 3, "height": 2,
  "fx": 10.0, "fy": 10.0, "cx": 1.0, "cy": 0.5,
  "depth": "ray distance",
  "invalid_value": -1
})";

}  // namespace

TEST(RangeImageExr, RoundTripIsBitExact) {
    TempDir dir;
    const rq::RangeImageSet set = synthetic_set();
    ASSERT_EQ(set.views[0].layer_count(), 4);
    ASSERT_EQ(set.views[2].sample_count(), 0u);
    const std::string path = dir.file("set.exr");
    rq::write_range_images_exr(set, path);
    const rq::RangeImageSet back = rq::read_range_images(path);
    EXPECT_EQ(back.source, set.source);
    ASSERT_EQ(back.views.size(), set.views.size());
    for (size_t i = 0; i < set.views.size(); ++i) {
        SCOPED_TRACE(i);
        expect_same_view(set.views[i], back.views[i]);
    }
    EXPECT_FALSE(back.views[1].has_normals());
    // The file is what the layout promises: multi-part with deep scanline parts and our attribute names.
    const std::string bytes = read_bytes(path);
    ASSERT_GE(bytes.size(), 8u);
    EXPECT_EQ(bytes.substr(0, 4), std::string("\x76\x2f\x31\x01", 4));
    EXPECT_TRUE(bytes[5] & 0x10) << "multi-part flag";
    EXPECT_TRUE(bytes[5] & 0x08) << "deep data flag";
    for (const char* s : {"deepscanline", "view0", "view2", "rangequad:world_from_camera", "m44d", "worldToCamera",
                          "rangequad:depth_kind", "ray_distance", "ortho view (+1,-1,0)"})
        EXPECT_NE(bytes.find(s), std::string::npos) << s;
}

TEST(RangeImageExr, ParametricCoordinatesRoundTripBitExact) {
    TempDir dir;
    rq::RangeImageSet set = synthetic_set();
    // Views 0 (with normals) and 1 (without) get per-sample (U, V): values not exact in decimal, negative,
    // large, and NaN (with a payload) for samples without a coordinate.
    float nan_with_payload;
    const uint32_t bits = 0x7fc01234u;
    std::memcpy(&nan_with_payload, &bits, 4);
    for (int v = 0; v < 2; ++v) {
        rq::RangeView& view = set.views[size_t(v)];
        for (size_t s = 0; s < view.sample_count(); ++s)
            view.uv.push_back(s % 5 == 3 ? Eigen::Vector2f(nan_with_payload, nan_with_payload)
                                         : Eigen::Vector2f(float(s) / 3.0f - 7.0f, -1.0e5f / float(s + 1)));
    }
    const std::string path = dir.file("uv.exr");
    rq::write_range_images_exr(set, path);
    const rq::RangeImageSet back = rq::read_range_images(path);
    ASSERT_EQ(back.views.size(), 3u);
    for (size_t i = 0; i < 3; ++i) {
        SCOPED_TRACE(i);
        expect_same_view(set.views[i], back.views[i]);
    }
    EXPECT_TRUE(back.views[0].has_uv());
    EXPECT_TRUE(back.views[1].has_uv());
    EXPECT_FALSE(back.views[1].has_normals());
    EXPECT_FALSE(back.views[2].has_uv());
    // A uv array that does not match the samples is refused.
    set.views[0].uv.pop_back();
    expect_error<rq::InputError>([&] { rq::write_range_images_exr(set, dir.file("bad.exr")); }, {"view 0", "uv"});
}

// A deep file from elsewhere: our file with the camera attribute renamed (same length, the header is not
// compressed), so the reader must take the cameras from a sidecar with one entry per part.
TEST(RangeImageExr, ForeignDeepWithPerPartSidecar) {
    TempDir dir;
    const rq::RangeImageSet set = synthetic_set();
    const std::string ours = dir.file("ours.exr"), path = dir.file("deep.exr");
    rq::write_range_images_exr(set, ours);
    std::string bytes = read_bytes(ours);
    size_t renamed = 0;
    for (size_t at = bytes.find("rangequad:projection"); at != std::string::npos;
         at = bytes.find("rangequad:projection", at + 1), ++renamed)
        bytes[at + 19] = 'X';
    ASSERT_EQ(renamed, 3u);
    write_bytes(path, bytes);
    write_bytes(dir.file("deep.json"), R"({"camera_model": "pinhole", "fx": 2, "fy": 3, "cx": 0.5, "cy": 0.25,
        "views": [{"width": 5, "height": 4}, {"depth": "ray_distance"}, {"camera_model": "orthographic", "pixel_spacing": 0.5}]})");
    const rq::RangeImageSet back = rq::read_range_images(path);
    ASSERT_EQ(back.views.size(), 3u);
    EXPECT_EQ(back.source, path);
    for (size_t i = 0; i < 3; ++i) {
        SCOPED_TRACE(i);
        EXPECT_EQ(back.views[i].name, "deep.exr:view" + std::to_string(i));
        // A foreign image is its display window: here the 5 x 4 shared by all parts; smaller data windows
        // leave the rest without hits.
        const rq::RangeView &a = set.views[i], &b = back.views[i];
        ASSERT_EQ(b.width(), 5);
        ASSERT_EQ(b.height(), 4);
        for (int v = 0; v < 4; ++v)
            for (int u = 0; u < 5; ++u)
                EXPECT_EQ(b.hit_count(u, v), u < a.width() && v < a.height() ? a.hit_count(u, v) : 0) << u << "," << v;
        expect_same_bits(b.depth, a.depth);
        EXPECT_EQ(back.views[i].normal.size(), set.views[i].normal.size());
    }
    EXPECT_EQ(back.views[0].camera.fy, 3.0);
    EXPECT_EQ(back.views[1].camera.depth_kind, rq::DepthKind::RayDistance);
    EXPECT_EQ(back.views[2].camera.projection, rq::Projection::Orthographic);
    EXPECT_EQ(back.views[2].camera.pixel_spacing, 0.5);
    // Without the sidecar the file has no camera.
    fs::remove(dir.file("deep.json"));
    expect_error<rq::InputError>([&] { rq::read_range_images(path); }, {path, "part 0", "sidecar"});
}

TEST(RangeImageExr, TruncatedAndMissingFilesAreIoErrors) {
    TempDir dir;
    const std::string path = dir.file("set.exr"), cut = dir.file("cut.exr");
    rq::write_range_images_exr(synthetic_set(), path);
    const std::string bytes = read_bytes(path);
    write_bytes(cut, bytes.substr(0, bytes.size() / 2));
    expect_error<rq::IoError>([&] { rq::read_range_images(cut); }, {cut});

    write_bytes(cut, bytes.substr(0, 20));  // cut inside the header
    expect_error<rq::IoError>([&] { rq::read_range_images(cut); }, {cut});
    const std::string missing = dir.file("nothing.exr");
    expect_error<rq::IoError>([&] { rq::read_range_images(missing); }, {missing + ": no such file"});
}

TEST(RangeImageExr, FailedWriteLeavesNoFile) {
    TempDir dir;
    rq::RangeImageSet set = synthetic_set();
    ASSERT_EQ(set.views[0].hit_count(1, 0), 3);
    set.views[0].depth[1] = -1.0f;  // breaks the front-to-back order of pixel (1, 0)
    const std::string path = dir.file("bad.exr");
    expect_error<rq::InputError>([&] { rq::write_range_images_exr(set, path); }, {"view 0", "sorted"});
    EXPECT_TRUE(fs::is_empty(dir.path()));
    const std::string unwritable = dir.file("no_such_folder/set.exr");
    expect_error<rq::IoError>([&] { rq::write_range_images_exr(synthetic_set(), unwritable); }, {unwritable});
    EXPECT_TRUE(fs::is_empty(dir.path()));
    // The whole file gets written, then cannot replace the target (a non-empty folder): the temporary goes.
    const std::string taken = dir.file("taken.exr");
    fs::create_directories(fs::path(taken) / "inside");
    expect_error<rq::IoError>([&] { rq::write_range_images_exr(synthetic_set(), taken); }, {taken});
    std::vector<fs::path> left;
    for (const auto& e : fs::directory_iterator(dir.path())) left.push_back(e.path());
    EXPECT_EQ(left, std::vector<fs::path>{fs::path(taken)});
}

// A flat scanline EXR written byte by byte (independent of OpenEXR): two hit layers "0.Z" (FLOAT) and "1.Z"
// (HALF), a data window narrower than the display window, invalid depths (0, inf, NaN), unsorted layers.
TEST(RangeImageExr, ForeignFlatLayersWithSidecar) {
    std::string f("\x76\x2f\x31\x01", 4);
    put<int32_t>(f, 2);
    auto attribute = [&](const std::string& name, const std::string& type, const std::string& value) {
        f += name + '\0' + type + '\0';
        put<int32_t>(f, int32_t(value.size()));
        f += value;
    };
    std::string ch;
    for (auto [name, type] : {std::pair<const char*, int32_t>{"0.Z", 2}, {"1.Z", 1}}) {
        ch += std::string(name) + '\0';
        put<int32_t>(ch, type);
        ch += std::string(4, '\0');  // pLinear + reserved
        put<int32_t>(ch, 1);
        put<int32_t>(ch, 1);
    }
    ch += '\0';
    auto box = [](int x0, int y0, int x1, int y1) {
        std::string b;
        for (int v : {x0, y0, x1, y1}) put<int32_t>(b, v);
        return b;
    };
    std::string one, center, zero;
    put<float>(one, 1.0f);
    put<float>(center, 0.0f);
    put<float>(center, 0.0f);
    attribute("channels", "chlist", ch);
    attribute("compression", "compression", std::string(1, '\0'));
    attribute("dataWindow", "box2i", box(0, 0, 2, 1));
    attribute("displayWindow", "box2i", box(0, 0, 3, 1));
    attribute("lineOrder", "lineOrder", std::string(1, '\0'));
    attribute("pixelAspectRatio", "float", one);
    attribute("screenWindowCenter", "v2f", center);
    attribute("screenWindowWidth", "float", one);
    f += '\0';
    const float inf = std::numeric_limits<float>::infinity(), nan = std::numeric_limits<float>::quiet_NaN();
    const std::vector<std::vector<float>> z0 = {{2.0f, 0.0f, 5.0f}, {inf, 1.0f, nan}};
    const std::vector<std::vector<uint16_t>> z1 = {{0x3E00, 0x4200, 0x0000}, {0x3800, 0x7C00, 0x4000}};  // half
    const size_t chunk = 8 + 3 * 4 + 3 * 2;
    const size_t table_end = f.size() + 2 * 8;
    for (int y = 0; y < 2; ++y) put<uint64_t>(f, table_end + size_t(y) * chunk);
    for (int y = 0; y < 2; ++y) {
        put<int32_t>(f, y);
        put<int32_t>(f, 3 * 4 + 3 * 2);
        for (float v : z0[size_t(y)]) put<float>(f, v);
        for (uint16_t v : z1[size_t(y)]) put<uint16_t>(f, v);
    }
    TempDir dir;
    const std::string path = dir.file("layers.exr");
    write_bytes(path, f);
    write_bytes(dir.file("layers.json"), R"({"projection": "orthographic", "width": 4, "height": 2,
        "pixel_spacing": 0.25, "cx": 1.5, "cy": 0.5, "depth_kind": "z_depth",
        "world_from_camera": [[1,0,0,10],[0,1,0,20],[0,0,1,30],[0,0,0,1]]})");

    const rq::RangeImageSet set = rq::read_range_images(path);
    ASSERT_EQ(set.views.size(), 1u);
    const rq::RangeView& v = set.views[0];
    EXPECT_EQ(v.width(), 4);
    EXPECT_EQ(v.height(), 2);
    EXPECT_EQ(v.camera.projection, rq::Projection::Orthographic);
    EXPECT_EQ(v.sample_offset, (std::vector<uint32_t>{0, 2, 3, 4, 4, 5, 6, 7, 7}));
    EXPECT_EQ(v.depth, (std::vector<float>{1.5f, 2.0f, 3.0f, 5.0f, 0.5f, 1.0f, 2.0f}));
    EXPECT_FALSE(v.has_normals());
    const rq::Vec3 p = v.sample_point(0, 0, 0);
    EXPECT_NEAR((p - rq::Vec3(10 - 1.5 * 0.25, 20 - 0.5 * 0.25, 31.5)).norm(), 0.0, 1e-12);

    // The same file with a sidecar whose size disagrees.
    const std::string bad = dir.file("bad_size.json");
    write_bytes(bad, R"({"projection": "orthographic", "width": 5, "height": 2, "pixel_spacing": 1, "cx": 0, "cy": 0})");
    rq::RangeImageReadOptions options;
    options.sidecar_path = bad;
    expect_error<rq::InputError>([&] { rq::read_range_images(path, options); }, {bad, "'width'"});
}

TEST(RangeImagePfm, SidecarConventionsAndErrors) {
    TempDir dir;
    // Image rows (top first): [1 2 3], [4 -1 inf]; the file stores the bottom row first.
    const std::vector<float> bottom_up = {4.0f, -1.0f, std::numeric_limits<float>::infinity(), 1.0f, 2.0f, 3.0f};
    for (bool little : {true, false}) {
        const std::string path = dir.file(little ? "le.pfm" : "be.pfm");
        write_bytes(path, pfm("Pf", 3, 2, little, bottom_up));
        write_bytes(fs::path(path).replace_extension(".json").string(), kPinholeSidecar);
        const rq::RangeImageSet set = rq::read_range_images(path);
        ASSERT_EQ(set.views.size(), 1u);
        const rq::RangeView& v = set.views[0];
        EXPECT_EQ(v.camera.projection, rq::Projection::Pinhole);
        EXPECT_EQ(v.camera.depth_kind, rq::DepthKind::RayDistance);
        EXPECT_EQ(v.sample_offset, (std::vector<uint32_t>{0, 1, 2, 3, 4, 4, 4}));
        EXPECT_EQ(v.depth, (std::vector<float>{1.0f, 2.0f, 3.0f, 4.0f}));
    }
    // "PF": three channels, the first is depth.
    const std::string rgb = dir.file("rgb.pfm");
    write_bytes(rgb, pfm("PF", 3, 2, true, {4, 0, 0, 5, 0, 0, 6, 0, 0, 1, 9, 9, 2, 9, 9, 3, 9, 9}));
    write_bytes(dir.file("rgb.json"), kPinholeSidecar);
    EXPECT_EQ(rq::read_range_images(rgb).views[0].depth, (std::vector<float>{1, 2, 3, 4, 5, 6}));

    // Truncated raster.
    const std::string cut = dir.file("cut.pfm");
    const std::string whole = pfm("Pf", 3, 2, true, bottom_up);
    write_bytes(cut, whole.substr(0, whole.size() - 3));
    write_bytes(dir.file("cut.json"), kPinholeSidecar);
    expect_error<rq::IoError>([&] { rq::read_range_images(cut); }, {cut, "truncated"});

    // Sidecar problems name the sidecar and the field (or the line and column).
    const std::string img = dir.file("img.pfm");
    write_bytes(img, whole);
    rq::RangeImageReadOptions options;
    options.sidecar_path = dir.file("no_fx.json");
    write_bytes(options.sidecar_path, R"({"camera_model": "pinhole", "fy": 1, "cx": 0, "cy": 0})");
    expect_error<rq::InputError>([&] { rq::read_range_images(img, options); },
                                 {options.sidecar_path + ": field 'fx' is missing"});
    options.sidecar_path = dir.file("height.json");
    write_bytes(options.sidecar_path, R"({"camera_model": "pinhole", "width": 3, "height": 4, "fx": 1, "fy": 1, "cx": 0, "cy": 0})");
    expect_error<rq::InputError>([&] { rq::read_range_images(img, options); }, {options.sidecar_path, "'height'"});
    options.sidecar_path = dir.file("broken.json");
    write_bytes(options.sidecar_path, "{\n  \"fx\": 1,\n  \"fy\": ,\n}");
    expect_error<rq::InputError>([&] { rq::read_range_images(img, options); },
                                 {options.sidecar_path + ": line 3, column 9"});
    options.sidecar_path = dir.file("type.json");
    write_bytes(options.sidecar_path, R"({"camera_model": "pinhole", "fx": "ten", "fy": 1, "cx": 0, "cy": 0})");
    expect_error<rq::InputError>([&] { rq::read_range_images(img, options); }, {options.sidecar_path, "'fx'", "number"});
    options.sidecar_path = dir.file("absent.json");
    expect_error<rq::IoError>([&] { rq::read_range_images(img, options); }, {options.sidecar_path + ": no such file"});
    // No sidecar at all.
    const std::string lonely = dir.file("lonely.pfm");
    write_bytes(lonely, whole);
    expect_error<rq::InputError>([&] { rq::read_range_images(lonely); }, {lonely, "sidecar"});
}

// The shared simulated scan, read as it is.
TEST(RangeImagePfm, BunnyScan) {
    const std::string path = std::string(RQ_SHARED_DATA_DIR) + "/range/bunny_scan.pfm";
    const rq::RangeImageSet set = rq::read_range_images(path);
    ASSERT_EQ(set.views.size(), 1u);
    const rq::RangeView& v = set.views[0];
    EXPECT_EQ(v.width(), 640);
    EXPECT_EQ(v.height(), 480);
    EXPECT_EQ(v.sample_count(), 119854u);
    EXPECT_EQ(v.covered_pixel_count(), 119854u);
    EXPECT_EQ(v.camera.projection, rq::Projection::Pinhole);
    EXPECT_EQ(v.camera.depth_kind, rq::DepthKind::ZDepth);
    EXPECT_EQ(v.camera.fx, 1194.2562584220407);
    EXPECT_EQ(v.camera.fy, 1194.2562584220407);
    EXPECT_EQ(v.camera.cx, 319.5);
    EXPECT_EQ(v.camera.cy, 239.5);
    EXPECT_EQ(v.camera.world_from_camera(0, 3), 7.9951875);
    EXPECT_EQ(v.camera.world_from_camera(2, 0), -0.2940858488375231);

    // Back-projected points against the bunny's bbox (MANIFEST.md). Every point lies inside the bbox grown
    // by 1% of its diagonal (the depth noise is sigma ~0.013, 0.1%). The camera looks roughly along world -z
    // from +z, so it sees the x and y extents and the +z side: those the points reach within 5%.
    // Measured: reading the rows top-to-bottom (no flip) puts points 0.45 below and 0.39 above the bbox in y.
    const rq::Box3 ref(rq::Vec3(-4.95847, -0.003149, -3.72983), rq::Vec3(4.94885, 9.65475, 3.81064));
    const double margin = 0.01 * ref.diagonal().norm(), reach = 0.05 * ref.diagonal().norm();
    const rq::Box3 got = set.sample_bounds();
    for (int a = 0; a < 3; ++a) {
        EXPECT_GT(got.min()[a], ref.min()[a] - margin) << "axis " << a;
        EXPECT_LT(got.max()[a], ref.max()[a] + margin) << "axis " << a;
    }
    EXPECT_NEAR(got.min().x(), ref.min().x(), reach);
    EXPECT_NEAR(got.max().x(), ref.max().x(), reach);
    EXPECT_NEAR(got.min().y(), ref.min().y(), reach);
    EXPECT_NEAR(got.max().y(), ref.max().y(), reach);
    EXPECT_NEAR(got.max().z(), ref.max().z(), reach);
    // Upright: the body (low y) has more visible surface than the ears, so the centroid sits below the
    // middle of the bbox (measured 4.05 against 4.83; a vertical flip gives 6.09).
    rq::Vec3 centroid = rq::Vec3::Zero();
    for (int y = 0; y < v.height(); ++y)
        for (int x = 0; x < v.width(); ++x)
            if (const int64_t s = v.sample_index(x, y, 0); s >= 0) centroid += v.sample_point(x, y, size_t(s));
    centroid /= double(v.sample_count());
    EXPECT_LT(centroid.y(), ref.center().y() - 0.05 * ref.sizes().y());
}

TEST(RangeImageRead, ListFilesAndFolders) {
    TempDir dir;
    fs::create_directories(dir.path() / "scans");
    const std::string exr = dir.file("scans/b_set.exr"), a = dir.file("scans/a.pfm");
    rq::write_range_images_exr(synthetic_set(), exr);
    write_bytes(a, pfm("Pf", 3, 2, true, {4, 5, 6, 1, 2, 3}));
    write_bytes(dir.file("scans/a.json"), kPinholeSidecar);
    write_bytes(dir.file("list.txt"), "# two files\nscans/b_set.exr   # three views\n\n  scans/a.pfm\n");

    const rq::RangeImageSet listed = rq::read_range_images(dir.file("list.txt"));
    ASSERT_EQ(listed.views.size(), 4u);
    for (int i = 0; i < 4; ++i) EXPECT_EQ(listed.views[size_t(i)].view_index, i);
    EXPECT_EQ(listed.views[0].name, "ortho view (+1,-1,0)");
    EXPECT_EQ(listed.views[3].name, "a.pfm");
    EXPECT_EQ(listed.views[3].depth, (std::vector<float>{1, 2, 3, 4, 5, 6}));

    const rq::RangeImageSet folder = rq::read_range_images(dir.file("scans"));  // sorted: a.pfm, b_set.exr
    ASSERT_EQ(folder.views.size(), 4u);
    EXPECT_EQ(folder.views[0].name, "a.pfm");
    EXPECT_EQ(folder.views[1].name, "ortho view (+1,-1,0)");
    EXPECT_EQ(folder.views[3].view_index, 3);
    EXPECT_EQ(folder.views[1].depth, synthetic_set().views[0].depth);

    write_bytes(dir.file("bad.lst"), "scans/a.pfm\nscans/missing.pfm\n");
    expect_error<rq::IoError>([&] { rq::read_range_images(dir.file("bad.lst")); }, {"bad.lst: line 2", "missing.pfm"});
    EXPECT_TRUE(rq::is_range_image_path(dir.file("scans")));
    EXPECT_TRUE(rq::is_range_image_path("x.EXR"));
    EXPECT_TRUE(rq::is_range_image_path("x.lst"));
    EXPECT_FALSE(rq::is_range_image_path("x.obj"));
}

TEST(PointsPly, WritesEverySampleWithWorldPositions) {
    TempDir dir;
    const rq::RangeImageSet set = synthetic_set();
    const std::string path = dir.file("points.ply");
    rq::write_points_ply(set, path);
    const std::string bytes = read_bytes(path);
    const std::string end = "end_header\n";
    const size_t body = bytes.find(end);
    ASSERT_NE(body, std::string::npos);
    const std::string header = bytes.substr(0, body);
    EXPECT_NE(header.find("format binary_little_endian 1.0"), std::string::npos);
    EXPECT_NE(header.find("element vertex " + std::to_string(set.sample_count()) + "\n"), std::string::npos);
    ASSERT_EQ(bytes.size() - body - end.size(), set.sample_count() * 24);
    std::vector<float> values(set.sample_count() * 6);
    std::memcpy(values.data(), bytes.data() + body + end.size(), values.size() * 4);
    // The first samples are view 0's, pixel by pixel.
    const rq::RangeView& v = set.views[0];
    size_t i = 0;
    for (int y = 0; y < v.height(); ++y)
        for (int x = 0; x < v.width(); ++x)
            for (uint32_t s = v.sample_offset[size_t(y * v.width() + x)]; s < v.sample_offset[size_t(y * v.width() + x) + 1];
                 ++s, ++i) {
                const rq::Vec3 p = v.sample_point(x, y, s);
                for (int c = 0; c < 3; ++c) {
                    EXPECT_FLOAT_EQ(values[i * 6 + size_t(c)], float(p[c]));
                    EXPECT_EQ(values[i * 6 + 3 + size_t(c)], v.normal[s][c]);
                }
            }
    // View 1 has no normals: zeros.
    EXPECT_EQ(values[i * 6 + 3], 0.0f);
    EXPECT_EQ(values[i * 6 + 5], 0.0f);
}

namespace {
struct DecodedPng {
    int width = 0, height = 0;
    std::vector<uint8_t> rgb;
    const uint8_t* at(int x, int y) const { return &rgb[(size_t(y) * size_t(width) + size_t(x)) * 3]; }
};
uint32_t be32(const std::string& s, size_t at) {
    return uint32_t(uint8_t(s[at])) << 24 | uint32_t(uint8_t(s[at + 1])) << 16 | uint32_t(uint8_t(s[at + 2])) << 8 |
           uint32_t(uint8_t(s[at + 3]));
}
// Decodes the PNGs write_png_rgb makes (8-bit RGB, filter 0), checking every chunk's CRC.
DecodedPng decode_png(const std::string& path) {
    const std::string s = read_bytes(path);
    DecodedPng out;
    EXPECT_EQ(s.substr(0, 8), std::string("\x89PNG\r\n\x1a\n", 8));
    std::string idat;
    for (size_t at = 8; at + 12 <= s.size();) {
        const uint32_t n = be32(s, at);
        const std::string type = s.substr(at + 4, 4);
        EXPECT_EQ(be32(s, at + 8 + n), uint32_t(crc32(0, reinterpret_cast<const Bytef*>(s.data() + at + 4), n + 4)))
            << type;
        if (type == "IHDR") {
            out.width = int(be32(s, at + 8));
            out.height = int(be32(s, at + 12));
            EXPECT_EQ(s[at + 16], 8);
            EXPECT_EQ(s[at + 17], 2);
        } else if (type == "IDAT") {
            idat += s.substr(at + 8, n);
        }
        at += 12 + n;
    }
    std::vector<uint8_t> raw(size_t(out.width * 3 + 1) * size_t(out.height));
    uLongf size = uLongf(raw.size());
    EXPECT_EQ(uncompress(raw.data(), &size, reinterpret_cast<const Bytef*>(idat.data()), uLong(idat.size())), Z_OK);
    EXPECT_EQ(size, raw.size());
    for (int y = 0; y < out.height; ++y) {
        EXPECT_EQ(raw[size_t(y) * size_t(out.width * 3 + 1)], 0);
        out.rgb.insert(out.rgb.end(), raw.begin() + long(y) * (out.width * 3 + 1) + 1,
                       raw.begin() + long(y + 1) * (out.width * 3 + 1));
    }
    return out;
}
}  // namespace

TEST(PreviewPng, ContactSheetPixels) {
    TempDir dir;
    // One 8x4 orthographic view: layer 0 everywhere with normal +z, layer 1 only in the right half with -x.
    rq::Camera cam;
    cam.width = 8;
    cam.height = 4;
    rq::RangeViewBuilder b(cam);
    for (size_t p = 0; p < 32; ++p) {
        b.begin_pixel(p);
        b.add_sample(1.0f, rq::Vec3f(0, 0, 1));
        if (p % 8 >= 4) b.add_sample(2.0f, rq::Vec3f(-1, 0, 0));
    }
    rq::RangeImageSet set;
    set.views.push_back(b.finish(0, "v"));
    const std::string path = dir.file("sheet.png");
    rq::PreviewOptions options;
    options.tile_size = 32;  // 8x4 -> 32x16 tiles, centred in 32x32 cells with a 4-pixel gap
    rq::write_preview_png(set, path, options);
    const DecodedPng png = decode_png(path);
    EXPECT_EQ(png.width, 4 + 2 * 36);
    EXPECT_EQ(png.height, 4 + 36);
    auto rgb = [&](int x, int y) {
        const uint8_t* p = png.at(x, y);
        return std::vector<int>{p[0], p[1], p[2]};
    };
    // Tile k0 spans x 4..35, y 12..27; outside its label (x 5..25, y 13..19) the colour is (n + 1) / 2.
    EXPECT_EQ(rgb(30, 26), (std::vector<int>{128, 128, 255}));
    // Tile k1 at x 40..71: left half missing (dark grey), right half -x.
    EXPECT_EQ(rgb(42, 26), (std::vector<int>{48, 48, 48}));
    EXPECT_EQ(rgb(70, 26), (std::vector<int>{0, 128, 128}));
    // The background between tiles, and the label "v0 k0": the 'v' has a blank top row, its row 1 is lit.
    EXPECT_EQ(rgb(2, 2), (std::vector<int>{14, 14, 16}));
    EXPECT_EQ(rgb(6, 14), (std::vector<int>{0, 0, 0}));
    EXPECT_EQ(rgb(6, 15), (std::vector<int>{255, 255, 255}));

    options.shading = rq::PreviewShading::Depth;
    rq::write_preview_png(set, path, options);
    const DecodedPng depth = decode_png(path);
    EXPECT_EQ(depth.at(30, 26)[0], 255);  // nearest depth of the view: white
    EXPECT_EQ(depth.at(70, 26)[0], 77);   // farthest: 1 - 0.7 of full

    expect_error<rq::InputError>([&] { rq::write_png_rgb(path, 2, 2, std::vector<uint8_t>(5)); }, {"write_png_rgb"});

    // Six views of two layers: blocks of two tiles, ceil(sqrt(1.5 x 6 / 2)) = 3 to a row with a gap between
    // blocks, two rows; the fifth view's block starts the second row's second place.
    rq::RangeImageSet six;
    for (int i = 0; i < 6; ++i) {
        six.views.push_back(set.views[0]);
        six.views.back().view_index = i;
    }
    options.shading = rq::PreviewShading::Normal;
    rq::write_preview_png(six, path, options);
    const DecodedPng grid = decode_png(path);
    EXPECT_EQ(grid.width, 4 + 3 * (2 * 36 + 4) - 4);
    EXPECT_EQ(grid.height, 4 + 2 * 36);
    const int x5 = 4 + (2 * 36 + 4), y5 = 4 + 36;  // view 4's block
    const uint8_t* p = grid.at(x5 + 26, y5 + 22);
    EXPECT_EQ((std::vector<int>{p[0], p[1], p[2]}), (std::vector<int>{128, 128, 255}));
}

TEST(PreviewPng, ParametricCheckerboard) {
    TempDir dir;
    // One 8x4 orthographic view, one layer, constant depth and normal +z; (U, V) linear in the pixel,
    // U = (u + 0.5) / 2 - 2, V = (v + 0.5) / 2 - 2, so cell (floor U, floor V) = (u / 2 - 2, v / 2 - 2): 2x2-pixel
    // cells, those with odd (u / 2 + v / 2) dark. Negative coordinates make floor and truncation differ.
    // Row v = 3 has no coordinates (NaN): plain shading.
    rq::Camera cam;
    cam.width = 8;
    cam.height = 4;
    rq::RangeViewBuilder b(cam);
    for (size_t p = 0; p < 32; ++p) {
        b.begin_pixel(p);
        b.add_sample(1.0f, rq::Vec3f(0, 0, 1));
    }
    rq::RangeImageSet set;
    set.views.push_back(b.finish(0, "v"));
    const float nan = std::numeric_limits<float>::quiet_NaN();
    for (int v = 0; v < 4; ++v)
        for (int u = 0; u < 8; ++u)
            set.views[0].uv.push_back(v == 3 ? Eigen::Vector2f(nan, nan)
                                             : Eigen::Vector2f((float(u) + 0.5f) / 2 - 2, (float(v) + 0.5f) / 2 - 2));
    const std::string path = dir.file("checker.png");
    rq::PreviewOptions options;
    options.tile_size = 32;  // 4 sheet pixels per image pixel; the tile spans x 4..35, y 12..27
    auto centre_of = [](int u, int v) { return std::pair<int, int>(4 + 4 * u + 2, 12 + 4 * v + 2); };
    for (auto shading : {rq::PreviewShading::Depth, rq::PreviewShading::Normal}) {
        options.shading = shading;
        rq::write_preview_png(set, path, options);
        const DecodedPng png = decode_png(path);
        // Depth: constant depth is white, dark cells 0.6 of it. Normal +z: (128, 128, 255), dark (77, 77, 153).
        const std::vector<int> light = shading == rq::PreviewShading::Depth ? std::vector<int>{255, 255, 255}
                                                                             : std::vector<int>{128, 128, 255};
        const std::vector<int> dark = shading == rq::PreviewShading::Depth ? std::vector<int>{153, 153, 153}
                                                                            : std::vector<int>{77, 77, 153};
        auto rgb = [&](int u, int v) {
            const auto [x, y] = centre_of(u, v);
            const uint8_t* p = png.at(x, y);
            return std::vector<int>{p[0], p[1], p[2]};
        };
        for (int u = 0; u < 8; ++u) {
            EXPECT_EQ(rgb(u, 2), ((u / 2 + 1) % 2 ? dark : light)) << "u " << u;  // row 2: v / 2 = 1
            EXPECT_EQ(rgb(u, 3), light) << "u " << u;                             // no coordinates
        }
        EXPECT_EQ(rgb(6, 0), dark);   // right of the label: cell (1, -2)
        EXPECT_EQ(rgb(7, 1), dark);
        // Without the option, no checkerboard.
        options.uv_checkerboard = false;
        rq::write_preview_png(set, path, options);
        const DecodedPng plain = decode_png(path);
        const uint8_t* p = plain.at(centre_of(0, 2).first, centre_of(0, 2).second);
        EXPECT_EQ((std::vector<int>{p[0], p[1], p[2]}), light);
        options.uv_checkerboard = true;
    }
}
