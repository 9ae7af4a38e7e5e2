// Step 1 of the atlas: every range image (view, layer) triangulated on its own pixel grid (Sec. 5 "Notation",
// Sec. 7). Only the kept triangles get ids; the grid is the connectivity.
#include <cmath>
#include <limits>

#include <tbb/parallel_for.h>

#include "atlas_internal.h"

namespace rangequad {
namespace atlas_detail {

namespace {

constexpr float kNaN = std::numeric_limits<float>::quiet_NaN();

// One image's triangles before they get global ids.
struct ImageTriangles {
    AtlasImage image;
    std::vector<std::array<Vec3f, 3>> corners;
    std::vector<Vec3f> normal;
    std::vector<float> area, footprint;
    std::vector<uint32_t> cell;
    size_t dropped_grazing = 0, dropped_stretched = 0, dropped_back_facing = 0;
};

// The corner pixels of cell (u, r) half h, in the order of atlas.h.
inline std::array<std::array<int, 2>, 3> cell_corners(int u, int r, int h) {
    if (h == 0) return {{{u, r}, {u, r + 1}, {u + 1, r}}};
    return {{{u + 1, r}, {u, r + 1}, {u + 1, r + 1}}};
}

ImageTriangles triangulate_one(const RangeView& view, int view_index, int layer, const AtlasOptions& options) {
    ImageTriangles out;
    const int w = view.width(), h = view.height();
    if (w < 2 || h < 2) return out;
    const ImageProjector proj(view.camera);
    const bool normals = view.has_normals();

    // Positions (and sample normals) of this layer over the whole grid; NaN where the pixel has fewer hits.
    std::vector<Vec3f> pos(size_t(w) * size_t(h), Vec3f::Constant(kNaN));
    std::vector<Vec3f> nrm(normals ? pos.size() : 0, Vec3f::Zero());
    for (int r = 0; r < h; ++r)
        for (int u = 0; u < w; ++u) {
            const int64_t s = view.sample_index(u, r, layer);
            if (s < 0) continue;
            const size_t p = size_t(r) * size_t(w) + size_t(u);
            pos[p] = view.camera.world_point(u, r, view.depth[size_t(s)]).cast<float>();
            if (normals) nrm[p] = view.normal[size_t(s)];
        }

    const double cos_view = std::cos(options.max_view_angle_deg * M_PI / 180.0);
    // Kept flags over the full cell grid first: the image's rectangle is their bounding box.
    const int cw = w - 1, ch = h - 1;
    std::vector<uint8_t> kept(size_t(cw) * size_t(ch) * 2, 0);
    int u_min = cw, u_max = -1, r_min = ch, r_max = -1;
    for (int r = 0; r < ch; ++r)
        for (int u = 0; u < cw; ++u)
            for (int half = 0; half < 2; ++half) {
                const auto cp = cell_corners(u, r, half);
                std::array<Vec3, 3> x;
                bool present = true;
                for (int c = 0; c < 3; ++c) {
                    const Vec3f& q = pos[size_t(cp[size_t(c)][1]) * size_t(w) + size_t(cp[size_t(c)][0])];
                    if (std::isnan(q.x())) { present = false; break; }
                    x[size_t(c)] = q.cast<double>();
                }
                if (!present) continue;
                // Edge test: an edge between grid neighbours spans about its pixel length (1 for axis edges,
                // sqrt 2 for the diagonal) times the footprint, unless it jumps a depth discontinuity or
                // bridges a silhouette to whatever lies behind.
                bool stretched = false;
                for (int c = 0; c < 3 && !stretched; ++c) {
                    const int d = (c + 1) % 3;
                    const int du = std::abs(cp[size_t(c)][0] - cp[size_t(d)][0]);
                    const int dv = std::abs(cp[size_t(c)][1] - cp[size_t(d)][1]);
                    const double len_px = (du + dv == 2) ? std::sqrt(2.0) : 1.0;
                    const double fp = std::max(proj.footprint(x[size_t(c)]), proj.footprint(x[size_t(d)]));
                    if ((x[size_t(c)] - x[size_t(d)]).norm() > options.max_edge_stretch * fp * len_px) stretched = true;
                }
                if (stretched) { ++out.dropped_stretched; continue; }
                const Vec3 centroid = (x[0] + x[1] + x[2]) / 3.0;
                const Vec3 to_camera = proj.direction_to_camera(centroid);
                if (normals) {
                    Vec3 ns = Vec3::Zero();
                    for (int c = 0; c < 3; ++c)
                        ns += nrm[size_t(cp[size_t(c)][1]) * size_t(w) + size_t(cp[size_t(c)][0])].cast<double>();
                    if (ns.dot(to_camera) <= 0.0) { ++out.dropped_back_facing; continue; }
                }
                // The geometric normal, from the corner order (which winds it towards the camera).
                Vec3 n = (x[1] - x[0]).cross(x[2] - x[0]);
                const double len = n.norm();
                if (!(len > 0.0) || n.dot(to_camera) / len < cos_view) { ++out.dropped_grazing; continue; }
                kept[(size_t(r) * size_t(cw) + size_t(u)) * 2 + size_t(half)] = 1;
                u_min = std::min(u_min, u); u_max = std::max(u_max, u);
                r_min = std::min(r_min, r); r_max = std::max(r_max, r);
            }
    if (u_max < 0) return out;  // nothing kept: the image is not in the atlas

    AtlasImage& img = out.image;
    img.view = view_index;
    img.layer = layer;
    img.camera = view.camera;
    img.cell_u0 = u_min;
    img.cell_v0 = r_min;
    img.cells_w = u_max - u_min + 1;
    img.cells_h = r_max - r_min + 1;
    img.triangle_of_cell.assign(size_t(img.cells_w) * size_t(img.cells_h) * 2, -1);
    img.vertex_position.resize(size_t(img.cells_w + 1) * size_t(img.cells_h + 1));
    for (int r = r_min; r <= r_max + 1; ++r)
        for (int u = u_min; u <= u_max + 1; ++u)
            img.vertex_position[img.vertex_index(u, r)] = pos[size_t(r) * size_t(w) + size_t(u)];

    int32_t next = 0;
    for (int r = r_min; r <= r_max; ++r)
        for (int u = u_min; u <= u_max; ++u)
            for (int half = 0; half < 2; ++half) {
                if (!kept[(size_t(r) * size_t(cw) + size_t(u)) * 2 + size_t(half)]) continue;
                const uint32_t cell = uint32_t(((r - r_min) * img.cells_w + (u - u_min)) * 2 + half);
                img.triangle_of_cell[cell] = next++;
                const auto cp = cell_corners(u, r, half);
                std::array<Vec3f, 3> xf;
                for (int c = 0; c < 3; ++c) xf[size_t(c)] = pos[size_t(cp[size_t(c)][1]) * size_t(w) + size_t(cp[size_t(c)][0])];
                // Normal and area from the stored (float) corners, so every later step sees one geometry.
                const Vec3 x0 = xf[0].cast<double>(), x1 = xf[1].cast<double>(), x2 = xf[2].cast<double>();
                const Vec3 n = (x1 - x0).cross(x2 - x0);
                out.corners.push_back(xf);
                out.normal.push_back(n.normalized().cast<float>());
                out.area.push_back(float(0.5 * n.norm()));
                out.footprint.push_back(float(proj.footprint((x0 + x1 + x2) / 3.0)));
                out.cell.push_back(cell);
            }
    img.triangle_count = uint32_t(next);
    return out;
}

}  // namespace

void triangulate_images(const RangeImageSet& set, const AtlasOptions& options, Atlas& atlas, BuildContext& ctx) {
    // Every (view, layer) is one range image; they are triangulated independently and numbered in this order.
    std::vector<std::array<int, 2>> jobs;
    for (size_t v = 0; v < set.views.size(); ++v) {
        const RangeView& view = set.views[v];
        if (view.sample_offset.empty()) continue;
        const int layers = view.layer_count();
        for (int k = 0; k < layers; ++k) jobs.push_back({int(v), k});
    }
    std::vector<ImageTriangles> parts(jobs.size());
    tbb::parallel_for(size_t(0), jobs.size(), [&](size_t i) {
        parts[i] = triangulate_one(set.views[size_t(jobs[i][0])], jobs[i][0], jobs[i][1], options);
    });

    size_t total = 0;
    for (const auto& p : parts) total += p.corners.size();
    atlas.triangle_image.reserve(total);
    atlas.triangle_corners.reserve(total);
    atlas.triangle_normal.reserve(total);
    atlas.triangle_area.reserve(total);
    atlas.triangle_cell.reserve(total);
    atlas.triangle_footprint.reserve(total);
    for (auto& p : parts) {
        atlas.stats.dropped_grazing += p.dropped_grazing;
        atlas.stats.dropped_stretched += p.dropped_stretched;
        atlas.stats.dropped_back_facing += p.dropped_back_facing;
        if (p.corners.empty()) continue;
        const uint32_t image = uint32_t(atlas.images.size());
        p.image.first_triangle = uint32_t(atlas.triangle_image.size());
        atlas.triangle_image.insert(atlas.triangle_image.end(), p.corners.size(), image);
        atlas.triangle_corners.insert(atlas.triangle_corners.end(), p.corners.begin(), p.corners.end());
        atlas.triangle_normal.insert(atlas.triangle_normal.end(), p.normal.begin(), p.normal.end());
        atlas.triangle_area.insert(atlas.triangle_area.end(), p.area.begin(), p.area.end());
        atlas.triangle_cell.insert(atlas.triangle_cell.end(), p.cell.begin(), p.cell.end());
        atlas.triangle_footprint.insert(atlas.triangle_footprint.end(), p.footprint.begin(), p.footprint.end());
        ctx.projector.emplace_back(p.image.camera);
        atlas.images.push_back(std::move(p.image));
        p = ImageTriangles();  // release the per-image buffers early
    }
}

}  // namespace atlas_detail
}  // namespace rangequad
