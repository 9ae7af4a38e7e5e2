// write_points_ply(): every sample as a point with its normal, binary little-endian PLY.
#include <cstring>
#include <fstream>

#include "rangequad/core/atomic_file.h"
#include "rangequad/core/error.h"
#include "rangequad/io/range_image_io.h"

namespace rangequad {

namespace {

void put_float_le(std::string& out, float f) {
    uint32_t bits;
    std::memcpy(&bits, &f, 4);
    const char b[4] = {char(bits & 0xff), char((bits >> 8) & 0xff), char((bits >> 16) & 0xff), char(bits >> 24)};
    out.append(b, 4);
}

}  // namespace

void write_points_ply(const RangeImageSet& set, const std::string& path) {
    size_t count = 0;
    for (const RangeView& view : set.views) {
        if (view.sample_offset.empty()) continue;
        if (view.sample_offset.size() != view.pixel_count() + 1 || view.sample_offset.back() != view.depth.size() ||
            (view.has_normals() && view.normal.size() != view.depth.size()))
            throw InputError("write_points_ply: " + path + ": view " + std::to_string(view.view_index) +
                             " has inconsistent sample arrays");
        count += view.sample_count();
    }

    std::string body;
    body.reserve(count * 24);
    for (const RangeView& view : set.views) {
        if (view.sample_offset.empty()) continue;
        for (int v = 0; v < view.height(); ++v)
            for (int u = 0; u < view.width(); ++u) {
                const size_t p = size_t(v) * size_t(view.width()) + size_t(u);
                for (uint32_t s = view.sample_offset[p]; s < view.sample_offset[p + 1]; ++s) {
                    const Vec3 x = view.sample_point(u, v, s);
                    const Vec3f n = view.has_normals() ? view.normal[s] : Vec3f::Zero();
                    for (int c = 0; c < 3; ++c) put_float_le(body, float(x[c]));
                    for (int c = 0; c < 3; ++c) put_float_le(body, n[c]);
                }
            }
    }

    const std::string header = "ply\nformat binary_little_endian 1.0\ncomment rangequad range image samples\n"
                               "element vertex " + std::to_string(count) +
                               "\nproperty float x\nproperty float y\nproperty float z\n"
                               "property float nx\nproperty float ny\nproperty float nz\nend_header\n";
    write_file_atomically(path, [&](const std::string& temp) {
        std::ofstream out(temp, std::ios::binary | std::ios::trunc);
        if (!out) throw IoError(path + ": cannot create the file");
        out.write(header.data(), std::streamsize(header.size()));
        out.write(body.data(), std::streamsize(body.size()));
        out.close();
        if (!out) throw IoError(path + ": cannot write the file");
    });
}

}  // namespace rangequad
