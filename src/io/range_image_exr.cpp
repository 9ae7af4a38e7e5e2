// OpenEXR range images: our deep multi-part layout (written and read bit-exactly) and flat / deep depth
// images made elsewhere. OpenEXR stays inside this file.
//
// Our layout, one part per view (docs/range-image-input.md, "Files written by rangequad"):
//   part name "view<index>", type deepscanline, ZIPS compression, data window = (0, 0) - (width - 1,
//   height - 1) (the view's image), display window = the union of all views' data windows (OpenEXR wants
//   the same display window in every part); pixel (u, v) is EXR pixel x = u, y = v (top row first). Per pixel one deep
//   sample per hit, front to back, channels Z, (if the view has normals) N.X, N.Y, N.Z and (if it has
//   parametric coordinates) U, V, all FLOAT.
//   Attributes:
//     rangequad:format_version  int     1
//     rangequad:view_index      int     the view's index
//     rangequad:view_name       string
//     rangequad:projection      string  "orthographic" / "pinhole"
//     rangequad:depth_kind      string  "z_depth" / "ray_distance"
//     rangequad:pixel_spacing, rangequad:fx, rangequad:fy, rangequad:cx, rangequad:cy   double
//     rangequad:world_from_camera  M44d  stored TRANSPOSED, in Imath's row-vector convention:
//                                        m[i][j] = world_from_camera(j, i), so world = [camera point, 1] * m in
//                                        Imath (m[3][0..2] is the camera position). Exact: no arithmetic.
//     rangequad:source          string  the set's source
//     worldToCamera             M44f    standard OpenEXR attribute for other tools: Imath row-vector convention,
//                                        into OpenEXR's camera frame (x right, y UP, z forward), i.e. our camera
//                                        frame with y negated. Informational: never read back.
#include <algorithm>
#include <array>
#include <cctype>
#include <cstdint>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <limits>
#include <map>
#include <mutex>
#include <numeric>

#include <Iex.h>
#include <ImfChannelList.h>
#include <ImfDeepFrameBuffer.h>
#include <ImfDeepScanLineInputPart.h>
#include <ImfDeepScanLineOutputPart.h>
#include <ImfDeepTiledInputPart.h>
#include <ImfDoubleAttribute.h>
#include <ImfFrameBuffer.h>
#include <ImfHeader.h>
#include <ImfInputPart.h>
#include <ImfIntAttribute.h>
#include <ImfMatrixAttribute.h>
#include <ImfMultiPartInputFile.h>
#include <ImfMultiPartOutputFile.h>
#include <ImfPartType.h>
#include <ImfStandardAttributes.h>
#include <ImfStringAttribute.h>

#include "range_image_io_internal.h"
#include "rangequad/core/atomic_file.h"
#include "rangequad/core/error.h"
#include "rangequad/io/range_image_io.h"

namespace rangequad {

namespace {

constexpr const char* kPrefix = "rangequad:";
std::string attr(const char* name) { return std::string(kPrefix) + name; }

// OpenEXR addresses a frame buffer by the pointer of pixel (0, 0); our arrays start at the data window's corner.
char* origin_base(const void* data, const Imath::Box2i& window, size_t x_stride) {
    const intptr_t offset = (intptr_t(window.min.y) * intptr_t(window.max.x - window.min.x + 1) + window.min.x) *
                            intptr_t(x_stride);
    return reinterpret_cast<char*>(reinterpret_cast<intptr_t>(data) - offset);
}

Imath::M44d to_imath_transposed(const Mat4& m) {
    Imath::M44d out;
    for (int i = 0; i < 4; ++i)
        for (int j = 0; j < 4; ++j) out[i][j] = m(j, i);
    return out;
}

Mat4 from_imath_transposed(const Imath::M44d& m) {
    Mat4 out;
    for (int i = 0; i < 4; ++i)
        for (int j = 0; j < 4; ++j) out(j, i) = m[i][j];
    return out;
}

Imath::M44f exr_world_to_camera(const Mat4& world_from_camera) {
    const Mat3 r = world_from_camera.topLeftCorner<3, 3>();
    Mat4 camera_from_world = Mat4::Identity();
    camera_from_world.topLeftCorner<3, 3>() = r.transpose();
    camera_from_world.topRightCorner<3, 1>() = -r.transpose() * world_from_camera.topRightCorner<3, 1>();
    camera_from_world.row(1) *= -1.0;  // OpenCV y down -> OpenEXR y up
    Imath::M44f out;
    for (int i = 0; i < 4; ++i)
        for (int j = 0; j < 4; ++j) out[i][j] = float(camera_from_world(j, i));
    return out;
}

void check_view_for_writing(const RangeView& view, size_t index) {
    const std::string where = "write_range_images_exr: view " + std::to_string(index);
    view.camera.validate(where);
    if (view.sample_offset.empty()) {
        if (!view.depth.empty()) throw InputError(where + ": samples without sample_offset");
        return;
    }
    view.validate(where);
}

}  // namespace

void write_range_images_exr(const RangeImageSet& set, const std::string& path) {
    if (set.views.empty())
        throw InputError("write_range_images_exr: " + path + ": the set has no views (an EXR file needs a part)");
    for (size_t i = 0; i < set.views.size(); ++i) check_view_for_writing(set.views[i], i);

    // OpenEXR requires one display window for all parts of a file: the union of the views' images. Each
    // part's data window is its own image.
    Imath::Box2i display;
    for (const RangeView& view : set.views)
        display.extendBy(Imath::Box2i(Imath::V2i(0, 0), Imath::V2i(view.width() - 1, view.height() - 1)));
    std::vector<Imf::Header> headers;
    for (size_t i = 0; i < set.views.size(); ++i) {
        const RangeView& view = set.views[i];
        const Camera& cam = view.camera;
        const Imath::Box2i window(Imath::V2i(0, 0), Imath::V2i(cam.width - 1, cam.height - 1));
        Imf::Header h(display, window);
        h.setName("view" + std::to_string(i));
        h.setType(Imf::DEEPSCANLINE);
        h.compression() = Imf::ZIPS_COMPRESSION;
        h.channels().insert("Z", Imf::Channel(Imf::FLOAT));
        if (view.has_normals())
            for (const char* n : {"N.X", "N.Y", "N.Z"}) h.channels().insert(n, Imf::Channel(Imf::FLOAT));
        if (view.has_uv())
            for (const char* n : {"U", "V"}) h.channels().insert(n, Imf::Channel(Imf::FLOAT));
        h.insert(attr("format_version"), Imf::IntAttribute(1));
        h.insert(attr("view_index"), Imf::IntAttribute(view.view_index));
        h.insert(attr("view_name"), Imf::StringAttribute(view.name));
        h.insert(attr("projection"), Imf::StringAttribute(to_string(cam.projection)));
        h.insert(attr("depth_kind"), Imf::StringAttribute(to_string(cam.depth_kind)));
        h.insert(attr("pixel_spacing"), Imf::DoubleAttribute(cam.pixel_spacing));
        h.insert(attr("fx"), Imf::DoubleAttribute(cam.fx));
        h.insert(attr("fy"), Imf::DoubleAttribute(cam.fy));
        h.insert(attr("cx"), Imf::DoubleAttribute(cam.cx));
        h.insert(attr("cy"), Imf::DoubleAttribute(cam.cy));
        h.insert(attr("world_from_camera"), Imf::M44dAttribute(to_imath_transposed(cam.world_from_camera)));
        h.insert(attr("source"), Imf::StringAttribute(set.source));
        Imf::addWorldToCamera(h, exr_world_to_camera(cam.world_from_camera));
        headers.push_back(h);
    }

    write_file_atomically(path, [&](const std::string& temp) {
        try {
            Imf::MultiPartOutputFile file(temp.c_str(), headers.data(), int(headers.size()));
            for (size_t i = 0; i < set.views.size(); ++i) {
                const RangeView& view = set.views[i];
                const size_t w = size_t(view.width()), pixels = view.pixel_count();
                std::vector<unsigned> counts(pixels, 0);
                std::vector<const float*> z(pixels, nullptr);
                std::array<std::vector<const float*>, 3> n;
                std::array<std::vector<const float*>, 2> uv;
                if (view.has_normals())
                    for (auto& c : n) c.assign(pixels, nullptr);
                if (view.has_uv())
                    for (auto& c : uv) c.assign(pixels, nullptr);
                if (!view.sample_offset.empty())
                    for (size_t p = 0; p < pixels; ++p) {
                        const uint32_t s = view.sample_offset[p];
                        counts[p] = view.sample_offset[p + 1] - s;
                        if (counts[p] == 0) continue;
                        z[p] = view.depth.data() + s;
                        if (view.has_normals())
                            for (int c = 0; c < 3; ++c) n[c][p] = view.normal[s].data() + c;
                        if (view.has_uv())
                            for (int c = 0; c < 2; ++c) uv[c][p] = view.uv[s].data() + c;
                    }
                Imf::DeepFrameBuffer fb;
                fb.insertSampleCountSlice(
                    Imf::Slice(Imf::UINT, reinterpret_cast<char*>(counts.data()), sizeof(unsigned), sizeof(unsigned) * w));
                fb.insert("Z", Imf::DeepSlice(Imf::FLOAT, reinterpret_cast<char*>(z.data()), sizeof(float*),
                                              sizeof(float*) * w, sizeof(float)));
                if (view.has_normals()) {
                    const char* names[3] = {"N.X", "N.Y", "N.Z"};
                    for (int c = 0; c < 3; ++c)
                        fb.insert(names[c], Imf::DeepSlice(Imf::FLOAT, reinterpret_cast<char*>(n[c].data()),
                                                           sizeof(float*), sizeof(float*) * w, sizeof(Vec3f)));
                }
                if (view.has_uv()) {
                    const char* names[2] = {"U", "V"};
                    for (int c = 0; c < 2; ++c)
                        fb.insert(names[c], Imf::DeepSlice(Imf::FLOAT, reinterpret_cast<char*>(uv[c].data()),
                                                           sizeof(float*), sizeof(float*) * w, sizeof(Eigen::Vector2f)));
                }
                Imf::DeepScanLineOutputPart part(file, int(i));
                part.setFrameBuffer(fb);
                part.writePixels(view.height());
            }
        } catch (const Iex::BaseExc& e) {
            throw IoError(path + ": cannot write the EXR file (" + e.what() + ")");
        }
    });
}

namespace io_detail {

namespace {

// Everything one part needs to become a view.
struct PartContext {
    const std::string& path;
    std::string where;  // "FILE: part 1 ('view1')"
    const Imf::Header& header;
    Imath::Box2i display, data;
    Imath::Box2i image;  // the pixels of the view: the data window for our parts, else the display window
};

template <class A>
const A* typed(const Imf::Header& h, const std::string& name, const std::string& where, bool required) {
    if (const A* a = h.findTypedAttribute<A>(name)) return a;
    if (required) {
        if (h.find(name) != h.end())
            throw InputError(where + ": attribute '" + name + "' has type " + h[name].typeName() + ", expected " +
                             A::staticTypeName());
        throw InputError(where + ": attribute '" + name + "' is missing");
    }
    return nullptr;
}

// The camera from our attributes; throws InputError naming the attribute.
Camera camera_from_attributes(const PartContext& part) {
    const Imf::Header& h = part.header;
    Camera cam;
    const std::string projection = typed<Imf::StringAttribute>(h, attr("projection"), part.where, true)->value();
    if (projection == "orthographic")
        cam.projection = Projection::Orthographic;
    else if (projection == "pinhole")
        cam.projection = Projection::Pinhole;
    else
        throw InputError(part.where + ": attribute 'rangequad:projection' must be \"orthographic\" or \"pinhole\", got \"" +
                         projection + "\"");
    const std::string depth = typed<Imf::StringAttribute>(h, attr("depth_kind"), part.where, true)->value();
    if (depth == "z_depth")
        cam.depth_kind = DepthKind::ZDepth;
    else if (depth == "ray_distance")
        cam.depth_kind = DepthKind::RayDistance;
    else
        throw InputError(part.where + ": attribute 'rangequad:depth_kind' must be \"z_depth\" or \"ray_distance\", got \"" +
                         depth + "\"");
    auto number = [&](const char* name) { return typed<Imf::DoubleAttribute>(h, attr(name), part.where, true)->value(); };
    cam.pixel_spacing = number("pixel_spacing");
    cam.fx = number("fx");
    cam.fy = number("fy");
    cam.cx = number("cx");
    cam.cy = number("cy");
    cam.world_from_camera =
        from_imath_transposed(typed<Imf::M44dAttribute>(h, attr("world_from_camera"), part.where, true)->value());
    // Our parts: the image is the data window (the display window is shared by all parts).
    if (part.data.min != Imath::V2i(0, 0))
        throw InputError(part.where + ": a rangequad part's data window must start at (0, 0)");
    cam.width = part.data.max.x + 1;
    cam.height = part.data.max.y + 1;
    return cam;
}

struct Sample {
    float depth;
    Vec3f normal;
    Eigen::Vector2f uv = Eigen::Vector2f::Zero();
};

// Turns per-pixel sample lists of the data window into a view over the display window, dropping invalid
// depths and sorting each pixel's samples by depth (stable: equal depths keep the file order).
template <class PixelSamples>  // void(size_t data_pixel, std::vector<Sample>& out)
RangeView build_view(const PartContext& part, const Camera& camera, bool normals, float invalid_value,
                     const PixelSamples& samples_of, const std::string& name, bool with_uv = false) {
    RangeViewBuilder builder(camera);
    std::vector<Eigen::Vector2f> uv;  // in the order the samples are added
    const int dw = part.data.max.x - part.data.min.x + 1;
    std::vector<Sample> samples;
    for (int v = 0; v < camera.height; ++v) {
        const int y = v + part.image.min.y;
        if (y < part.data.min.y || y > part.data.max.y) continue;
        for (int u = 0; u < camera.width; ++u) {
            const int x = u + part.image.min.x;
            if (x < part.data.min.x || x > part.data.max.x) continue;
            samples.clear();
            samples_of(size_t(y - part.data.min.y) * size_t(dw) + size_t(x - part.data.min.x), samples);
            samples.erase(std::remove_if(samples.begin(), samples.end(),
                                         [&](const Sample& s) { return !is_valid_depth(s.depth, invalid_value); }),
                          samples.end());
            if (samples.empty()) continue;
            std::stable_sort(samples.begin(), samples.end(),
                             [](const Sample& a, const Sample& b) { return a.depth < b.depth; });
            builder.begin_pixel(size_t(v) * size_t(camera.width) + size_t(u));
            for (const Sample& s : samples) {
                if (normals)
                    builder.add_sample(s.depth, s.normal);
                else
                    builder.add_sample(s.depth);
                if (with_uv) uv.push_back(s.uv);
            }
        }
    }
    RangeView view = builder.finish(0, name);
    view.uv = std::move(uv);
    return view;
}

// The names of the three normal channels with `prefix` ("" or "3."), if all exist.
bool normal_channels(const Imf::ChannelList& channels, const std::string& prefix, std::array<std::string, 3>& out) {
    for (const char* axes : {"XYZ", "xyz"}) {
        bool all = true;
        for (int c = 0; c < 3; ++c) {
            out[c] = prefix + "N." + axes[c];
            all = all && channels.findChannel(out[c]) != nullptr;
        }
        if (all) return true;
    }
    return false;
}

RangeView read_deep_part(Imf::MultiPartInputFile& file, int index, const PartContext& part, const Camera& camera,
                         float invalid_value, const std::string& name, bool tiled) {
    const Imf::ChannelList& channels = part.header.channels();
    std::string z_name = channels.findChannel("Z") ? "Z" : channels.findChannel("depth") ? "depth" : "";
    if (z_name.empty()) throw InputError(part.where + ": deep part has no depth channel 'Z'");
    std::array<std::string, 3> n_names;
    const bool normals = normal_channels(channels, "", n_names);
    const bool with_uv = channels.findChannel("U") && channels.findChannel("V");

    const Imath::Box2i& dw = part.data;
    const size_t w = size_t(dw.max.x - dw.min.x + 1), pixels = w * size_t(dw.max.y - dw.min.y + 1);
    std::vector<unsigned> counts(pixels, 0);
    std::vector<float*> z_ptr(pixels, nullptr);
    std::array<std::vector<float*>, 3> n_ptr;
    std::array<std::vector<float*>, 2> uv_ptr;
    Imf::DeepFrameBuffer fb;
    fb.insertSampleCountSlice(Imf::Slice(Imf::UINT, origin_base(counts.data(), dw, sizeof(unsigned)), sizeof(unsigned),
                                         sizeof(unsigned) * w));
    fb.insert(z_name, Imf::DeepSlice(Imf::FLOAT, origin_base(z_ptr.data(), dw, sizeof(float*)), sizeof(float*),
                                     sizeof(float*) * w, sizeof(float)));
    if (normals)
        for (int c = 0; c < 3; ++c) {
            n_ptr[c].assign(pixels, nullptr);
            fb.insert(n_names[c], Imf::DeepSlice(Imf::FLOAT, origin_base(n_ptr[c].data(), dw, sizeof(float*)),
                                                 sizeof(float*), sizeof(float*) * w, sizeof(float)));
        }
    if (with_uv)
        for (int c = 0; c < 2; ++c) {
            uv_ptr[c].assign(pixels, nullptr);
            fb.insert(c == 0 ? "U" : "V", Imf::DeepSlice(Imf::FLOAT, origin_base(uv_ptr[c].data(), dw, sizeof(float*)),
                                                         sizeof(float*), sizeof(float*) * w, sizeof(float)));
        }

    std::vector<float> z;
    std::array<std::vector<float>, 3> n;
    std::array<std::vector<float>, 2> uv;
    auto allocate = [&] {
        const size_t total = std::accumulate(counts.begin(), counts.end(), size_t(0));
        if (total > kMaxRangeImageSamples)
            throw InputError(part.where + ": the deep part declares " + std::to_string(total) +
                             " samples; a range image may have at most " + std::to_string(kMaxRangeImageSamples));
        z.resize(total);
        if (normals)
            for (auto& c : n) c.resize(total);
        if (with_uv)
            for (auto& c : uv) c.resize(total);
        size_t s = 0;
        for (size_t p = 0; p < pixels; s += counts[p], ++p) {
            z_ptr[p] = z.data() + s;
            if (normals)
                for (int c = 0; c < 3; ++c) n_ptr[c][p] = n[c].data() + s;
            if (with_uv)
                for (int c = 0; c < 2; ++c) uv_ptr[c][p] = uv[c].data() + s;
        }
    };
    if (tiled) {
        Imf::DeepTiledInputPart in(file, index);
        in.setFrameBuffer(fb);
        const int tx = in.numXTiles(0) - 1, ty = in.numYTiles(0) - 1;
        in.readPixelSampleCounts(0, tx, 0, ty);
        allocate();
        in.readTiles(0, tx, 0, ty);
    } else {
        Imf::DeepScanLineInputPart in(file, index);
        in.setFrameBuffer(fb);
        in.readPixelSampleCounts(dw.min.y, dw.max.y);
        allocate();
        in.readPixels(dw.min.y, dw.max.y);
    }

    std::vector<size_t> first(pixels + 1, 0);
    for (size_t p = 0; p < pixels; ++p) first[p + 1] = first[p] + counts[p];
    return build_view(
        part, camera, normals, invalid_value,
        [&](size_t p, std::vector<Sample>& out) {
            for (size_t s = first[p]; s < first[p + 1]; ++s)
                out.push_back({z[s], normals ? Vec3f(n[0][s], n[1][s], n[2][s]) : Vec3f::Zero(),
                               with_uv ? Eigen::Vector2f(uv[0][s], uv[1][s]) : Eigen::Vector2f::Zero()});
        },
        name, with_uv);
}

// A hit layer of a flat part: its depth channel and, if present, its normal channels.
struct FlatLayer {
    std::string depth;
    std::array<std::string, 3> normal;
    bool has_normals = false;
};

std::vector<FlatLayer> flat_layers(const Imf::ChannelList& channels) {
    std::vector<FlatLayer> layers;
    const bool has_z = channels.findChannel("Z") != nullptr;
    for (auto it = channels.begin(); it != channels.end(); ++it) {
        const std::string name = it.name();
        FlatLayer layer;
        std::string normal_prefix;
        bool normals_possible = true;
        if (name == "Z" || (!has_z && (name == "depth" || name == "Depth"))) {
            normal_prefix = "";
        } else if (name.size() > 1 && name[0] == 'Z' &&
                   std::all_of(name.begin() + 1, name.end(), [](char c) { return std::isdigit((unsigned char)c); })) {
            normals_possible = false;  // "Z1", "Z2": no agreed normal naming
        } else if (name.size() > 2 && name.compare(name.size() - 2, 2, ".Z") == 0) {
            normal_prefix = name.substr(0, name.size() - 1);  // "3.Z" -> "3."
        } else if (name.size() > 6 && name.compare(name.size() - 6, 6, ".depth") == 0) {
            normal_prefix = name.substr(0, name.size() - 5);
        } else {
            continue;
        }
        layer.depth = name;
        layer.has_normals = normals_possible && normal_channels(channels, normal_prefix, layer.normal);
        layers.push_back(layer);
    }
    return layers;
}

RangeView read_flat_part(Imf::MultiPartInputFile& file, int index, const PartContext& part, const Camera& camera,
                         float invalid_value, const std::string& name) {
    const Imf::ChannelList& channels = part.header.channels();
    const std::vector<FlatLayer> layers = flat_layers(channels);
    if (layers.empty()) {
        std::string list;
        for (auto it = channels.begin(); it != channels.end(); ++it) list += (list.empty() ? "" : ", ") + std::string(it.name());
        throw InputError(part.where + ": no depth channel (expected 'Z', 'depth', 'Z1'... or '<layer>.Z'); channels: " +
                         list);
    }
    const bool normals = std::all_of(layers.begin(), layers.end(), [](const FlatLayer& l) { return l.has_normals; });

    const Imath::Box2i& dw = part.data;
    const size_t pixels = size_t(dw.max.x - dw.min.x + 1) * size_t(dw.max.y - dw.min.y + 1);
    // Per layer: depth then (optionally) the three normal components.
    std::vector<std::vector<float>> planes(layers.size() * (normals ? 4 : 1), std::vector<float>(pixels));
    Imf::FrameBuffer fb;
    for (size_t l = 0; l < layers.size(); ++l) {
        const size_t base = l * (normals ? 4 : 1);
        fb.insert(layers[l].depth, Imf::Slice::Make(Imf::FLOAT, planes[base].data(), dw));
        if (normals)
            for (int c = 0; c < 3; ++c)
                fb.insert(layers[l].normal[c], Imf::Slice::Make(Imf::FLOAT, planes[base + 1 + c].data(), dw));
    }
    Imf::InputPart in(file, index);
    in.setFrameBuffer(fb);
    in.readPixels(dw.min.y, dw.max.y);

    return build_view(
        part, camera, normals, invalid_value,
        [&](size_t p, std::vector<Sample>& out) {
            for (size_t l = 0; l < layers.size(); ++l) {
                const size_t base = l * (normals ? 4 : 1);
                out.push_back({planes[base][p], normals ? Vec3f(planes[base + 1][p], planes[base + 2][p],
                                                                planes[base + 3][p])
                                                        : Vec3f::Zero()});
            }
        },
        name);
}

// Refuses a window larger than the readers accept (range_image_io.h) before any pixel memory is allocated;
// `what` is "data window" or "display window"; `count_pixels`: also the pixel count, not only each side.
void check_window_size(const std::string& where, const Imath::Box2i& window, const char* what, bool count_pixels) {
    const int64_t w = int64_t(window.max.x) - int64_t(window.min.x) + 1;
    const int64_t h = int64_t(window.max.y) - int64_t(window.min.y) + 1;
    if (w <= 0 || h <= 0)
        throw InputError(where + ": the " + what + " is empty (" + std::to_string(w) + " x " + std::to_string(h) +
                         " pixels)");
    const int64_t far = int64_t(1) << 30;  // keeps pixel arithmetic in int far from overflow
    if (std::max({std::abs(int64_t(window.min.x)), std::abs(int64_t(window.min.y)), std::abs(int64_t(window.max.x)),
                  std::abs(int64_t(window.max.y))}) > far)
        throw InputError(where + ": the " + what + " reaches beyond pixel coordinate +-2^30");
    if (w > kMaxRangeImageSide || h > kMaxRangeImageSide ||
        (count_pixels && uint64_t(w) * uint64_t(h) > kMaxRangeImagePixels))
        throw InputError(where + ": the " + what + " is " + std::to_string(w) + " x " + std::to_string(h) +
                         " pixels; a range image may have at most " + std::to_string(kMaxRangeImagePixels) +
                         " pixels (8192 x 4096) and " + std::to_string(kMaxRangeImageSide) + " per side");
}

// Tiled parts: OpenEXR keeps a table entry per tile; 1 x 1 tiles of the largest image would make 2^25.
constexpr int64_t kMaxExrTiles = int64_t(1) << 20;

// The sizes of OpenEXR 3.1's fixed-layout attribute types.
const std::map<std::string, int32_t> kExrFixedSizes = {
    {"box2i", 16}, {"box2f", 16}, {"chromaticities", 32}, {"compression", 1}, {"deepImageState", 1},
    {"double", 8}, {"envmap", 1}, {"float", 4}, {"int", 4}, {"keycode", 28}, {"lineOrder", 1},
    {"m33f", 36}, {"m33d", 72}, {"m44f", 64}, {"m44d", 128}, {"rational", 8}, {"tiledesc", 9},
    {"timecode", 8}, {"v2i", 8}, {"v2f", 8}, {"v2d", 16}, {"v3i", 12}, {"v3f", 12}, {"v3d", 24},
};

// OpenEXR 3.1 allocates what the header declares before it checks anything: an attribute's size (read into a
// buffer of that size) and a part's chunkCount (its offset table). Walks the header(s) first and refuses sizes
// the file cannot hold. Layout: magic, version (bit 0x1000: multi-part), then per part attributes
// "name\0type\0" int32 size, value, ended by an empty name; a multi-part file ends its headers with one more
// empty name.
void check_exr_header_sizes(const std::string& path) {
    std::ifstream in(path, std::ios::binary);
    if (!in) throw IoError(path + ": cannot open the file");
    in.seekg(0, std::ios::end);
    const int64_t file_size = int64_t(in.tellg());
    in.seekg(0);
    auto truncated = [&] { return IoError(path + ": truncated EXR header"); };
    auto read_int = [&](int32_t& v) {
        unsigned char b[4];
        if (!in.read(reinterpret_cast<char*>(b), 4)) throw truncated();
        v = int32_t(uint32_t(b[0]) | uint32_t(b[1]) << 8 | uint32_t(b[2]) << 16 | uint32_t(b[3]) << 24);
    };
    auto read_name = [&](std::string& s) {  // at most 255 characters and the NUL
        s.clear();
        for (char c; in.get(c);) {
            if (c == '\0') return;
            if (s.size() == 255) throw InputError(path + ": an EXR header name is longer than 255 characters");
            s += c;
        }
        throw truncated();
    };
    int32_t magic = 0, version = 0;
    read_int(magic);
    if (magic != 20000630) return;  // not EXR: OpenEXR says so
    read_int(version);
    const bool multi_part = (version & 0x1000) != 0;
    std::string name, type;
    auto where = [&](int part) { return path + ": part " + std::to_string(part); };
    Imath::Box2i data, display;
    bool has_data = false, has_display = false;
    int32_t tile_w = 0, tile_h = 0;
    for (int part = 0;; ++part) {
        read_name(name);
        if (name.empty()) {
            if (!multi_part || part == 0) throw InputError(path + ": an EXR header without attributes");
            return;  // the empty header that ends a multi-part file's headers
        }
        for (; !name.empty(); read_name(name)) {
            read_name(type);
            int32_t size = 0;
            read_int(size);
            const int64_t left = file_size - int64_t(in.tellg());
            if (size < 0 || size > left)
                throw InputError(where(part) + ": attribute '" + name + "' declares " +
                                 std::to_string(size) + " bytes, more than the " + std::to_string(left) +
                                 " left in the file");
            // OpenEXR reads a known type by its own layout, not by the declared size: where the two differ
            // it goes on from another place than this walk (and took garbage for a size), so they must agree.
            const auto fixed = kExrFixedSizes.find(type);
            if (fixed != kExrFixedSizes.end() && size != fixed->second)
                throw InputError(where(part) + ": attribute '" + name + "' of type " + type + " declares " +
                                 std::to_string(size) + " bytes; that type takes " + std::to_string(fixed->second));
            const int64_t value_end = int64_t(in.tellg()) + size;
            auto refuse_value = [&](const std::string& what) {
                throw InputError(where(part) + ": attribute '" + name + "' of type " + type + ": " + what);
            };
            if (type == "chlist") {  // channels until an empty name: name, int32 type, 4 bytes, 2 int32 sampling
                std::string channel;
                for (read_name(channel); !channel.empty(); read_name(channel)) {
                    in.seekg(16, std::ios::cur);
                    if (int64_t(in.tellg()) > value_end) refuse_value("the channel list overruns its size");
                }
                if (int64_t(in.tellg()) != value_end) refuse_value("the channel list does not fill its size");
            } else if (type == "stringvector") {  // int32 length, then that many bytes, to the end
                while (int64_t(in.tellg()) < value_end) {
                    int32_t length = 0;
                    read_int(length);
                    if (length < 0 || int64_t(in.tellg()) + length > value_end)
                        refuse_value("a string of " + std::to_string(length) + " bytes overruns the attribute");
                    in.seekg(length, std::ios::cur);
                }
                if (int64_t(in.tellg()) != value_end) refuse_value("the strings overrun the attribute");
            } else if (type == "preview") {  // uint32 width, height, then 4 bytes per pixel
                int32_t w = 0, h = 0;
                if (size < 8) refuse_value("shorter than its size fields");
                read_int(w), read_int(h);
                if (uint64_t(uint32_t(w)) * uint64_t(uint32_t(h)) * 4 + 8 != uint64_t(size))
                    refuse_value(std::to_string(uint32_t(w)) + " x " + std::to_string(uint32_t(h)) +
                                 " preview pixels do not take its " + std::to_string(size) + " bytes");
                in.seekg(value_end);
            } else if (name == "chunkCount" && type == "int") {
                int32_t chunks = 0;
                read_int(chunks);
                if (chunks < 0 || int64_t(chunks) * 8 > file_size)
                    throw InputError(where(part) + ": attribute 'chunkCount' is " + std::to_string(chunks) +
                                     ", more chunks than the file can index");
            } else if ((name == "dataWindow" || name == "displayWindow") && type == "box2i") {
                Imath::Box2i& box = name == "dataWindow" ? data : display;
                read_int(box.min.x), read_int(box.min.y), read_int(box.max.x), read_int(box.max.y);
                (name == "dataWindow" ? has_data : has_display) = true;
            } else if (name == "tiles" && type == "tiledesc") {
                read_int(tile_w), read_int(tile_h);
                in.seekg(1, std::ios::cur);  // level and rounding mode
            } else {
                in.seekg(size, std::ios::cur);
            }
        }
        // The windows size every table OpenEXR makes (ours: range_image_io.h); the display window only per side,
        // since ours is the union of several views.
        if (has_data) check_window_size(where(part), data, "data window", true);
        if (has_display) check_window_size(where(part), display, "display window", false);
        if (has_data && tile_w != 0) {
            const int64_t w = int64_t(data.max.x) - data.min.x + 1, h = int64_t(data.max.y) - data.min.y + 1;
            const int64_t tw = uint32_t(tile_w), th = uint32_t(tile_h);
            if (tw == 0 || th == 0 || ((w + tw - 1) / tw) * ((h + th - 1) / th) > kMaxExrTiles)
                throw InputError(where(part) + ": tiles of " + std::to_string(tw) + " x " + std::to_string(th) +
                                 " pixels make more than " + std::to_string(kMaxExrTiles) + " tiles");
        }
        has_data = has_display = false;
        tile_w = tile_h = 0;
        if (!multi_part) return;
    }
}

// OpenEXR allocates its chunk tables from the header's windows while opening the file, before we see them:
// its own per-file size check (process-wide, set once) refuses absurd windows first.
void limit_openexr_image_size() {
    static std::once_flag once;
    std::call_once(once, [] {
        Imf::Header::setMaxImageSize(kMaxRangeImageSide, kMaxRangeImageSide);
        Imf::Header::setMaxTileSize(kMaxRangeImageSide, kMaxRangeImageSide);
    });
}

RangeImageSet read_exr_parts(const std::string& path, const std::string& sidecar_path) {
    limit_openexr_image_size();
    check_exr_header_sizes(path);
    Imf::MultiPartInputFile file(path.c_str());
    const int parts = file.parts();
    const std::string file_name = std::filesystem::path(path).filename().string();
    RangeImageSet set;
    set.source = path;
    std::optional<Sidecar> sidecar;
    bool sidecar_looked_up = false;

    for (int i = 0; i < parts; ++i) {
        const Imf::Header& h = file.header(i);
        const std::string part_name = h.hasName() ? h.name() : "";
        PartContext part{path, path + ": part " + std::to_string(i) + (part_name.empty() ? "" : " ('" + part_name + "')"),
                         h, h.displayWindow(), h.dataWindow(), h.displayWindow()};
        const std::string type = h.hasType() ? h.type() : (h.hasTileDescription() ? Imf::TILEDIMAGE : Imf::SCANLINEIMAGE);
        check_window_size(part.where, part.data, "data window", true);

        Camera camera;
        float invalid_value = 0.0f;
        std::string name;
        if (h.find(attr("projection")) != h.end()) {
            camera = camera_from_attributes(part);
            part.image = part.data;
            // Our own files hold only real hits: depth 0 is a valid sample (only non-finite depths are dropped).
            invalid_value = std::numeric_limits<float>::quiet_NaN();
            if (auto* n = typed<Imf::StringAttribute>(h, attr("view_name"), part.where, false)) name = n->value();
            if (i == 0)
                if (auto* s = typed<Imf::StringAttribute>(h, attr("source"), part.where, false)) set.source = s->value();
        } else {
            if (!sidecar_looked_up) {
                sidecar = find_sidecar(path, sidecar_path);
                sidecar_looked_up = true;
            }
            if (!sidecar)
                throw InputError(part.where + ": carries no rangequad camera attributes and there is no sidecar " +
                                 std::filesystem::path(path).replace_extension(".json").string());
            check_window_size(part.where, part.display, "display window", true);  // the image
            const int width = part.display.max.x - part.display.min.x + 1;
            const int height = part.display.max.y - part.display.min.y + 1;
            const SidecarCamera sc = sidecar->camera_for(size_t(i), size_t(parts), width, height, part.where);
            camera = sc.camera;
            const bool deep = Imf::isDeepData(type);
            // Deep samples are explicit hits: only an explicitly given invalid value removes any.
            invalid_value = deep && !sc.has_invalid_value ? std::numeric_limits<float>::quiet_NaN() : sc.invalid_value;
            name = parts > 1 && !part_name.empty() ? file_name + ":" + part_name : file_name;
        }
        camera.validate(part.where);

        RangeView view;
        if (type == Imf::DEEPSCANLINE || type == Imf::DEEPTILE)
            view = read_deep_part(file, i, part, camera, invalid_value, name, type == Imf::DEEPTILE);
        else if (type == Imf::SCANLINEIMAGE || type == Imf::TILEDIMAGE)
            view = read_flat_part(file, i, part, camera, invalid_value, name);
        else
            throw InputError(part.where + ": unsupported part type '" + type + "'");
        view.view_index = int(set.views.size());
        set.views.push_back(std::move(view));
    }
    return set;
}

}  // namespace

RangeImageSet read_exr_file(const std::string& path, const std::string& sidecar_path) {
    require_regular_file(path);
    try {
        return read_exr_parts(path, sidecar_path);
    } catch (const Error&) {
        throw;
    } catch (const Iex::InputExc& e) {  // includes truncated files ("unexpected end of file")
        throw IoError(path + ": cannot read the EXR file (" + e.what() + ")");
    } catch (const Iex::IoExc& e) {
        throw IoError(path + ": cannot read the EXR file (" + e.what() + ")");
    } catch (const Iex::ErrnoExc& e) {
        throw IoError(path + ": cannot read the EXR file (" + e.what() + ")");
    } catch (const Iex::BaseExc& e) {
        throw InputError(path + ": invalid EXR file (" + e.what() + ")");
    } catch (const std::bad_alloc&) {
        throw InputError(path + ": invalid EXR file (sizes too large to allocate)");
    } catch (const std::exception& e) {
        throw IoError(path + ": cannot read the EXR file (" + e.what() + ")");
    }
}

}  // namespace io_detail
}  // namespace rangequad
