// A picture of the cross-field on the range images, for a person to check creases, alignment and
// singularities at a glance.
#include <algorithm>
#include <cmath>

#include "rangequad/core/error.h"
#include "rangequad/field/field_io.h"
#include "rangequad/io/preview.h"

namespace rangequad {
namespace {

struct Canvas {
    int w, h;
    std::vector<uint8_t> rgb;
    Canvas(int w_, int h_) : w(w_), h(h_), rgb(size_t(w_) * size_t(h_) * 3, 18) {}
    void put(int x, int y, uint8_t r, uint8_t g, uint8_t b) {
        if (x < 0 || y < 0 || x >= w || y >= h) return;
        uint8_t* p = &rgb[(size_t(y) * size_t(w) + size_t(x)) * 3];
        p[0] = r, p[1] = g, p[2] = b;
    }
    void line(double x0, double y0, double x1, double y1, uint8_t r, uint8_t g, uint8_t b) {
        const int steps = int(std::ceil(std::max(std::abs(x1 - x0), std::abs(y1 - y0)))) + 1;
        for (int i = 0; i <= steps; ++i) {
            const double s = double(i) / steps;
            put(int(std::lround(x0 + s * (x1 - x0))), int(std::lround(y0 + s * (y1 - y0))), r, g, b);
        }
    }
    void dot(double x, double y, int radius, uint8_t r, uint8_t g, uint8_t b) {
        for (int dy = -radius; dy <= radius; ++dy)
            for (int dx = -radius; dx <= radius; ++dx)
                if (dx * dx + dy * dy <= radius * radius) put(int(std::lround(x)) + dx, int(std::lround(y)) + dy, r, g, b);
    }
};

}  // namespace

void write_field_preview_png(const Atlas& atlas, const AtlasField& field, const std::string& path, int max_images,
                             int stride) {
    std::vector<uint32_t> shown;
    for (uint32_t i = 0; i < atlas.images.size() && int(shown.size()) < max_images; ++i)
        if (atlas.images[i].layer == 0 && atlas.images[i].triangle_count > 0) shown.push_back(i);
    if (shown.empty()) throw InputError(path + ": the atlas has no triangles to draw");
    // Each image at an integer zoom so that its kept rectangle spans about 200 canvas pixels.
    int extent = 1;
    for (uint32_t i : shown) extent = std::max({extent, atlas.images[i].cells_w, atlas.images[i].cells_h});
    const int zoom = std::max(1, 200 / extent);
    const int tile = extent * zoom + 8;
    const int columns = std::min<int>(6, int(shown.size()));
    const int rows = int((shown.size() + size_t(columns) - 1) / size_t(columns));
    Canvas canvas(columns * tile, rows * tile);
    stride = std::max(stride, 1);
    for (size_t k = 0; k < shown.size(); ++k) {
        const AtlasImage& img = atlas.images[shown[k]];
        const double ox = double(k % size_t(columns)) * tile + 4, oy = double(k / size_t(columns)) * tile + 4;
        auto to_canvas = [&](double u, double v, double& x, double& y) {
            x = ox + (u - img.cell_u0) * zoom;
            y = oy + (v - img.cell_v0) * zoom;
        };
        // Kept triangles, shaded by their normal.
        for (uint32_t lt = 0; lt < img.triangle_count; ++lt) {
            const uint32_t t = img.first_triangle + lt;
            const TriangleRef ref = atlas.triangle_ref(t);
            const Vec3f n = atlas.triangle_normal[t];
            const bool removed = !field.removed.empty() && field.removed[t];
            const uint8_t r = removed ? 255 : uint8_t(90 + 80 * (n.x() + 1)), g = removed ? 0 : uint8_t(90 + 80 * (n.y() + 1)),
                          b = removed ? 255 : uint8_t(90 + 80 * (n.z() + 1));
            // Half 0 is the upper-left half of its cell, half 1 the lower-right.
            for (int y = 0; y < zoom; ++y)
                for (int x = 0; x < zoom; ++x) {
                    const bool upper_left = x + y < zoom;
                    if (upper_left != (ref.half == 0)) continue;
                    double cx, cy;
                    to_canvas(ref.u, ref.r, cx, cy);
                    canvas.put(int(cx) + x, int(cy) + y, r, g, b);
                }
        }
        // The cross of every stride-th cell's first triangle.
        for (uint32_t lt = 0; lt < img.triangle_count; ++lt) {
            const uint32_t t = img.first_triangle + lt;
            const TriangleRef ref = atlas.triangle_ref(t);
            if (ref.half != 0 || ref.u % stride || ref.r % stride) continue;
            const auto& c = atlas.triangle_corners[t];
            const Vec3 centre = ((c[0] + c[1] + c[2]) / 3.0f).cast<double>();
            const Vec3 n = atlas.triangle_normal[t].cast<double>();
            const Vec3 u = field.direction[t].cast<double>();
            const double len = 0.45 * stride * atlas.triangle_footprint[t];
            for (const Vec3& d : {u, Vec3(n.cross(u))}) {
                double u0, v0, u1, v1, depth;
                img.camera.project(centre - len * d, u0, v0, depth);
                img.camera.project(centre + len * d, u1, v1, depth);
                double x0, y0, x1, y1;
                to_canvas(u0, v0, x0, y0);
                to_canvas(u1, v1, x1, y1);
                canvas.line(x0, y0, x1, y1, 20, 20, 20);
            }
        }
        // Singularities this image sees (in front of its kept triangles).
        for (const auto& s : field.singularities) {
            double u, v, depth;
            if (!img.camera.project(s.position, u, v, depth)) continue;
            const int pu = int(std::lround(u)), pv = int(std::lround(v));
            if (pu < img.cell_u0 || pv < img.cell_v0 || pu > img.cell_u0 + img.cells_w || pv > img.cell_v0 + img.cells_h)
                continue;
            const Vec3f& p = img.vertex_position[img.vertex_index(pu, pv)];
            if (!p.allFinite() || (p.cast<double>() - s.position).norm() > 4.0 * img.camera.pixel_spacing + 1e-12) continue;
            double x, y;
            to_canvas(u, v, x, y);
            const int radius = std::max(2, zoom);
            if (s.index_quarters == 1) canvas.dot(x, y, radius, 230, 30, 30);
            else if (s.index_quarters == -1) canvas.dot(x, y, radius, 40, 80, 240);
            else canvas.dot(x, y, radius, 250, 220, 0);
        }
    }
    write_png_rgb(path, canvas.w, canvas.h, canvas.rgb);
}

}  // namespace rangequad
