#include <cstdio>
#include <cstring>

#include "rangequad/core/atomic_file.h"
#include "rangequad/core/error.h"
#include "rangequad/field/field_io.h"

namespace rangequad {

void write_field_ply(const Atlas& atlas, const AtlasField& field, const std::string& path, int stride, double length) {
    struct Point {
        float x, y, z;
        uint8_t r, g, b;
    };
    std::vector<Point> points;
    std::vector<std::array<int32_t, 2>> segments;
    stride = std::max(stride, 1);
    for (size_t t = 0; t < atlas.triangle_count(); t += size_t(stride)) {
        if (!field.removed.empty() && field.removed[t]) continue;
        const auto& c = atlas.triangle_corners[t];
        const Vec3f centre = (c[0] + c[1] + c[2]) / 3.0f;
        const AtlasImage& img = atlas.images[atlas.triangle_image[t]];
        const float half = float(0.5 * (length > 0.0 ? length
                                                     : 0.8 * (img.camera.projection == Projection::Orthographic
                                                                  ? img.camera.pixel_spacing
                                                                  : (c[0] - img.camera.camera_origin().cast<float>()).norm() /
                                                                        img.camera.fx)));
        const Vec3f u = field.direction[t];
        const Vec3f v = atlas.triangle_normal[t].cross(u);
        for (const Vec3f& d : {u, v}) {
            const int32_t base = int32_t(points.size());
            const Vec3f a = centre - half * d, b = centre + half * d;
            points.push_back({a.x(), a.y(), a.z(), 160, 160, 160});
            points.push_back({b.x(), b.y(), b.z(), 160, 160, 160});
            segments.push_back({base, base + 1});
        }
    }
    for (const auto& s : field.singularities) {
        uint8_t r = 255, g = 220, b = 0;
        if (s.index_quarters == 1) r = 230, g = 30, b = 30;
        if (s.index_quarters == -1) r = 30, g = 60, b = 230;
        points.push_back({float(s.position.x()), float(s.position.y()), float(s.position.z()), r, g, b});
    }
    write_file_atomically(path, [&](const std::string& temp) {
        FILE* f = std::fopen(temp.c_str(), "wb");
        if (!f) throw IoError(path + ": cannot open for writing");
        std::fprintf(f,
                     "ply\nformat binary_little_endian 1.0\ncomment rangequad cross-field: segments = the cross per "
                     "triangle, coloured points = singularities (red +1/4, blue -1/4)\nelement vertex %zu\nproperty float "
                     "x\nproperty float y\nproperty float z\nproperty uchar red\nproperty uchar green\nproperty uchar "
                     "blue\nelement edge %zu\nproperty int vertex1\nproperty int vertex2\nend_header\n",
                     points.size(), segments.size());
        bool ok = true;
        for (const Point& p : points) {
            unsigned char buf[15];
            std::memcpy(buf, &p.x, 4), std::memcpy(buf + 4, &p.y, 4), std::memcpy(buf + 8, &p.z, 4);
            buf[12] = p.r, buf[13] = p.g, buf[14] = p.b;
            ok = ok && std::fwrite(buf, 1, 15, f) == 15;
        }
        for (const auto& s : segments) ok = ok && std::fwrite(s.data(), 4, 2, f) == 2;
        ok = std::fclose(f) == 0 && ok;
        if (!ok) throw IoError(path + ": write failed (disk full?)");
    });
}

}  // namespace rangequad
