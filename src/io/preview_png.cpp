// PNG contact sheets of range image sets, and the small PNG encoder behind them (zlib deflate, filter 0).
//
// Sheet layout: one block per view, one tile per layer 0 .. max_layers - 1 side by side in it, the blocks in
// rows of about sqrt(1.5 x views / layers) so the sheet is about 3:2 across (26 views of one layer: 7 x 4),
// in view order, an extra gap between blocks. Each tile is the range image resampled (nearest) so that its
// longer side is tile_size, centred in a tile_size square cell with a 4-pixel gap. Normal shading shows the world normal as RGB = (n + 1) / 2; a view without stored normals
// gets normals estimated from neighbouring samples of the same layer (central differences of the world
// points, oriented towards the camera). Depth shading is a grey ramp, near = light, over that view's depth
// range. A view with parametric coordinates gets the checkerboard of their integer grid: a sample whose cell
// (floor(U), floor(V)) has an odd sum is drawn at kCheckerDark of its shade (per sample, like the nearest
// resampling). Pixels without a sample are dark grey; the sheet background is near-black. Each tile is
// labelled "v<view> k<layer>" in its top-left corner with a built-in 3x5 pixel font.
#include <algorithm>
#include <array>
#include <cmath>
#include <cstring>
#include <fstream>
#include <limits>

#include <zlib.h>

#include "rangequad/core/atomic_file.h"
#include "rangequad/core/error.h"
#include "rangequad/io/preview.h"

namespace rangequad {

namespace {

using Rgb = std::array<uint8_t, 3>;
constexpr Rgb kBackground{14, 14, 16};
constexpr Rgb kMissing{48, 48, 48};
constexpr int kGap = 4;
constexpr double kCheckerDark = 0.6;

void put_u32_be(std::string& out, uint32_t x) {
    const char b[4] = {char(x >> 24), char((x >> 16) & 0xff), char((x >> 8) & 0xff), char(x & 0xff)};
    out.append(b, 4);
}

void put_chunk(std::string& out, const char type[4], const std::string& data) {
    put_u32_be(out, uint32_t(data.size()));
    std::string typed(type, 4);
    typed += data;
    out += typed;
    put_u32_be(out, uint32_t(crc32(0L, reinterpret_cast<const Bytef*>(typed.data()), uInt(typed.size()))));
}

// 3x5 glyphs, one 3-bit row each (bit 2 = left column).
const std::array<uint8_t, 5>* glyph(char c) {
    static const std::array<uint8_t, 5> digits[10] = {
        {7, 5, 5, 5, 7}, {2, 6, 2, 2, 7}, {7, 1, 7, 4, 7}, {7, 1, 7, 1, 7}, {5, 5, 7, 1, 1},
        {7, 4, 7, 1, 7}, {7, 4, 7, 5, 7}, {7, 1, 1, 1, 1}, {7, 5, 7, 5, 7}, {7, 5, 7, 1, 7}};
    static const std::array<uint8_t, 5> v{0, 5, 5, 5, 2}, k{4, 5, 6, 5, 5};
    if (c >= '0' && c <= '9') return &digits[c - '0'];
    if (c == 'v') return &v;
    if (c == 'k') return &k;
    return nullptr;  // space
}

class Canvas {
public:
    Canvas(int width, int height) : width_(width), height_(height), rgb_(size_t(width) * size_t(height) * 3) {
        for (size_t i = 0; i < rgb_.size(); i += 3) std::memcpy(&rgb_[i], kBackground.data(), 3);
    }
    void set(int x, int y, const Rgb& c) {
        if (x < 0 || y < 0 || x >= std::min(width_, clip_x_) || y >= std::min(height_, clip_y_)) return;
        std::memcpy(&rgb_[(size_t(y) * size_t(width_) + size_t(x)) * 3], c.data(), 3);
    }
    void fill(int x0, int y0, int w, int h, const Rgb& c) {
        for (int y = y0; y < y0 + h; ++y)
            for (int x = x0; x < x0 + w; ++x) set(x, y, c);
    }
    // Text with a one-pixel dark margin around it, `scale` canvas pixels per font pixel, clipped to
    // x < clip_x, y < clip_y (the tile it labels).
    void label(int x0, int y0, const std::string& text, int scale, int clip_x, int clip_y) {
        clip_x_ = clip_x;
        clip_y_ = clip_y;
        const int w = int(text.size()) * 4 * scale + scale, h = 7 * scale;
        fill(x0, y0, w, h, Rgb{0, 0, 0});
        for (size_t i = 0; i < text.size(); ++i) {
            const auto* g = glyph(text[i]);
            if (!g) continue;
            for (int r = 0; r < 5; ++r)
                for (int c = 0; c < 3; ++c)
                    if ((*g)[size_t(r)] & (4 >> c))
                        fill(x0 + scale + (int(i) * 4 + c) * scale, y0 + scale + r * scale, scale, scale,
                             Rgb{255, 255, 255});
        }
        clip_x_ = clip_y_ = std::numeric_limits<int>::max();
    }
    int width() const { return width_; }
    int height() const { return height_; }
    const std::vector<uint8_t>& rgb() const { return rgb_; }

private:
    int width_, height_;
    int clip_x_ = std::numeric_limits<int>::max(), clip_y_ = std::numeric_limits<int>::max();
    std::vector<uint8_t> rgb_;
};

uint8_t to_byte(double x) { return uint8_t(std::lround(std::clamp(x, 0.0, 1.0) * 255.0)); }

// Normal of sample `layer` at (u, v) estimated from the world points of the same layer at the neighbours.
bool estimate_normal(const RangeView& view, int u, int v, int layer, Vec3& n) {
    auto point = [&](int x, int y, Vec3& p) {
        if (x < 0 || y < 0 || x >= view.width() || y >= view.height()) return false;
        const int64_t s = view.sample_index(x, y, layer);
        if (s < 0) return false;
        p = view.sample_point(x, y, size_t(s));
        return true;
    };
    Vec3 c, a, b;
    if (!point(u, v, c)) return false;
    auto difference = [&](int dx, int dy, Vec3& d) {
        Vec3 plus, minus;
        const bool hp = point(u + dx, v + dy, plus), hm = point(u - dx, v - dy, minus);
        if (hp && hm) d = plus - minus;
        else if (hp) d = plus - c;
        else if (hm) d = c - minus;
        else return false;
        return true;
    };
    if (!difference(1, 0, a) || !difference(0, 1, b)) return false;
    n = a.cross(b);
    if (!(n.norm() > 0.0)) return false;
    n.normalize();
    if (n.dot(view.camera.ray(u, v).direction) > 0.0) n = -n;
    return true;
}

void draw_tile(Canvas& canvas, const RangeView& view, int layer, int view_row, const PreviewOptions& options,
               int x0, int y0) {
    const int size = options.tile_size;
    const double scale = double(size) / double(std::max(view.width(), view.height()));
    const int tw = std::max(1, int(std::lround(view.width() * scale)));
    const int th = std::max(1, int(std::lround(view.height() * scale)));
    const int ox = x0 + (size - tw) / 2, oy = y0 + (size - th) / 2;

    float dmin = std::numeric_limits<float>::max(), dmax = std::numeric_limits<float>::lowest();
    for (float d : view.depth) {
        dmin = std::min(dmin, d);
        dmax = std::max(dmax, d);
    }
    const bool shade_normals = options.shading == PreviewShading::Normal;
    for (int ty = 0; ty < th; ++ty) {
        const int v = std::min(view.height() - 1, int((ty + 0.5) / scale));
        for (int tx = 0; tx < tw; ++tx) {
            const int u = std::min(view.width() - 1, int((tx + 0.5) / scale));
            const int64_t s = view.sample_offset.empty() ? -1 : view.sample_index(u, v, layer);
            Rgb c = kMissing;
            if (s >= 0) {
                Vec3 n;
                if (shade_normals && view.has_normals()) {
                    n = view.normal[size_t(s)].cast<double>();
                    c = {to_byte((n.x() + 1) / 2), to_byte((n.y() + 1) / 2), to_byte((n.z() + 1) / 2)};
                } else if (shade_normals && estimate_normal(view, u, v, layer, n)) {
                    c = {to_byte((n.x() + 1) / 2), to_byte((n.y() + 1) / 2), to_byte((n.z() + 1) / 2)};
                } else {
                    const double t = dmax > dmin ? (view.depth[size_t(s)] - dmin) / double(dmax - dmin) : 0.0;
                    const uint8_t g = to_byte(1.0 - 0.7 * t);  // near light, far darker, never as dark as missing
                    c = {g, g, g};
                }
                if (options.uv_checkerboard && view.has_uv()) {
                    const Eigen::Vector2f& q = view.uv[size_t(s)];
                    if (std::isfinite(q.x()) && std::isfinite(q.y()) &&
                        ((int64_t(std::floor(double(q.x()))) + int64_t(std::floor(double(q.y())))) & 1))
                        for (uint8_t& x : c) x = to_byte(kCheckerDark * x / 255.0);
                }
            }
            canvas.set(ox + tx, oy + ty, c);
        }
    }
    canvas.label(ox + 1, oy + 1, "v" + std::to_string(view_row) + " k" + std::to_string(layer),
                 std::max(1, size / 80), ox + tw, oy + th);
}

}  // namespace

void write_png_rgb(const std::string& path, int width, int height, const std::vector<uint8_t>& rgb) {
    if (width <= 0 || height <= 0 || rgb.size() != size_t(width) * size_t(height) * 3)
        throw InputError("write_png_rgb: " + path + ": need width, height > 0 and 3 * width * height bytes, got " +
                         std::to_string(width) + " x " + std::to_string(height) + " and " +
                         std::to_string(rgb.size()) + " bytes");
    // Raw scanlines, each prefixed with filter type 0 (none).
    const size_t row = size_t(width) * 3;
    std::string raw;
    raw.reserve((row + 1) * size_t(height));
    for (int y = 0; y < height; ++y) {
        raw.push_back('\0');
        raw.append(reinterpret_cast<const char*>(rgb.data()) + size_t(y) * row, row);
    }
    uLongf packed_size = compressBound(uLong(raw.size()));
    std::string packed(packed_size, '\0');
    if (compress2(reinterpret_cast<Bytef*>(&packed[0]), &packed_size, reinterpret_cast<const Bytef*>(raw.data()),
                  uLong(raw.size()), 6) != Z_OK)
        throw IoError(path + ": cannot compress the PNG data");
    packed.resize(packed_size);

    std::string png("\x89PNG\r\n\x1a\n", 8);
    std::string ihdr;
    put_u32_be(ihdr, uint32_t(width));
    put_u32_be(ihdr, uint32_t(height));
    ihdr += std::string("\x08\x02\x00\x00\x00", 5);  // 8 bits, RGB, deflate, filter 0, no interlace
    put_chunk(png, "IHDR", ihdr);
    put_chunk(png, "IDAT", packed);
    put_chunk(png, "IEND", "");

    write_file_atomically(path, [&](const std::string& temp) {
        std::ofstream out(temp, std::ios::binary | std::ios::trunc);
        if (!out) throw IoError(path + ": cannot create the file");
        out.write(png.data(), std::streamsize(png.size()));
        out.close();
        if (!out) throw IoError(path + ": cannot write the file");
    });
}

void write_preview_png(const RangeImageSet& set, const std::string& path, const PreviewOptions& options) {
    if (options.tile_size < 8 || options.tile_size > 4096)
        throw InputError("write_preview_png: tile_size must be in [8, 4096], got " + std::to_string(options.tile_size));
    if (options.max_layers < 0)
        throw InputError("write_preview_png: max_layers must be >= 0, got " + std::to_string(options.max_layers));
    if (set.views.empty()) throw InputError("write_preview_png: " + path + ": the set has no views");
    int columns = 1;
    std::vector<int> layers(set.views.size());
    for (size_t i = 0; i < set.views.size(); ++i) {
        const RangeView& view = set.views[i];
        if (view.width() <= 0 || view.height() <= 0)
            throw InputError("write_preview_png: view " + std::to_string(i) + " has no pixels");
        if (!view.sample_offset.empty() && view.sample_offset.size() != view.pixel_count() + 1)
            throw InputError("write_preview_png: view " + std::to_string(i) + ": sample_offset has the wrong size");
        if (view.has_uv() && view.uv.size() != view.sample_count())
            throw InputError("write_preview_png: view " + std::to_string(i) + ": uv has the wrong size");
        layers[i] = std::max(1, view.layer_count());
        if (options.max_layers > 0) layers[i] = std::min(layers[i], options.max_layers);
        columns = std::max(columns, layers[i]);
    }
    const int cell = options.tile_size + kGap;
    const int views = int(set.views.size());
    const int per_row = std::clamp(int(std::ceil(std::sqrt(1.5 * views / columns))), 1, views);
    const int rows = (views + per_row - 1) / per_row;
    const int block = columns * cell + kGap;  // a view's tiles and the gap after them
    Canvas canvas(kGap + per_row * block - kGap, kGap + rows * cell);
    for (int i = 0; i < views; ++i) {
        const int x0 = kGap + (i % per_row) * block, y0 = kGap + (i / per_row) * cell;
        for (int k = 0; k < layers[size_t(i)]; ++k) draw_tile(canvas, set.views[size_t(i)], k, set.views[size_t(i)].view_index, options, x0 + k * cell, y0);
    }
    write_png_rgb(path, canvas.width(), canvas.height(), canvas.rgb());
}

}  // namespace rangequad
