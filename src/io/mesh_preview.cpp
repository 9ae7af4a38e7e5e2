// Mesh pictures: one orthographic ray per pixel through the mesh source (Embree), Lambert shading, edges and
// irregular vertices drawn over it with a depth test against the first hits.
#include "rangequad/io/mesh_preview.h"

#include <algorithm>
#include <cmath>
#include <limits>
#include <set>
#include <vector>

#include <tbb/blocked_range.h>
#include <tbb/parallel_for.h>

#include "rangequad/core/error.h"
#include "rangequad/core/poly_mesh_triangulation.h"
#include "rangequad/io/preview.h"
#include "rangequad/scene/mesh_source.h"

namespace rangequad {

void write_mesh_preview_png(const PolyMesh& mesh, const std::string& path, const MeshPreviewOptions& options) {
    if (mesh.face_count() == 0) throw InputError(path + ": the mesh has no faces to draw");
    if (options.tile_size < 16 || options.tile_size > 4096) throw InputError("mesh preview: tile size must be in [16, 4096]");
    if (options.views < 1 || options.views > 4) throw InputError("mesh preview: views must be 1 to 4");

    TriangleMesh tm;
    tm.vertices = mesh.positions;
    std::vector<std::array<uint32_t, 3>> tris;
    for (size_t f = 0; f < mesh.face_count(); ++f) append_face_triangles(mesh, f, tris);
    tm.triangles = tris;
    MeshSourceOptions mo;
    mo.trust_winding = true;
    mo.merge_tolerance = 0.0;
    const auto source = make_mesh_source(tm, mo, "preview");
    const Box3 box = tm.bounds();
    const Vec3 centre = box.center();
    const double radius = std::max(0.5 * box.diagonal().norm(), 1e-300);

    // Edges (each once) and the vertices whose valence is not 4.
    std::set<std::pair<uint32_t, uint32_t>> edges;
    for (size_t f = 0; f < mesh.face_count(); ++f)
        for (uint32_t c = 0; c < mesh.face_size(f); ++c) {
            uint32_t a = mesh.face(f)[c], b = mesh.face(f)[(c + 1) % mesh.face_size(f)];
            if (a > b) std::swap(a, b);
            edges.emplace(a, b);
        }
    std::vector<int> valence(mesh.vertex_count(), 0);
    for (const auto& [a, b] : edges) ++valence[a], ++valence[b];

    const Vec3 directions[4] = {Vec3(-1.0, -1.4, -0.9), Vec3(1.0, 1.4, -0.9), Vec3(0.0, -0.2, -1.0), Vec3(0.2, 0.0, 1.0)};
    const int n = options.tile_size, w = n * options.views;
    std::vector<uint8_t> rgb(size_t(3) * size_t(w) * size_t(n), 0);
    for (int view = 0; view < options.views; ++view) {
        const Vec3 d = directions[view].normalized();
        const Vec3 up = std::abs(d.z()) < 0.9 ? Vec3::UnitZ() : Vec3::UnitY();
        const Vec3 x = d.cross(up).normalized(), y = d.cross(x);  // y: down the picture
        const double scale = 2.1 * radius / n;                    // scene units per pixel
        const Vec3 origin = centre - 2.0 * radius * d;
        auto ray_at = [&](double px, double py) {
            Ray r;
            r.origin = origin + x * ((px - 0.5 * n) * scale) + y * ((py - 0.5 * n) * scale);
            r.direction = d;
            return r;
        };
        std::vector<double> depth(size_t(n) * size_t(n), std::numeric_limits<double>::infinity());
        tbb::parallel_for(tbb::blocked_range<int>(0, n), [&](const tbb::blocked_range<int>& rows) {
            std::vector<RayHit> hits;
            for (int py = rows.begin(); py != rows.end(); ++py)
                for (int px = 0; px < n; ++px) {
                    source->intersect_all(ray_at(px, py), 0.0, 4.0 * radius, hits);
                    uint8_t* p = &rgb[3 * (size_t(py) * size_t(w) + size_t(view * n + px))];
                    if (hits.empty()) {
                        p[0] = 245, p[1] = 245, p[2] = 248;
                        continue;
                    }
                    depth[size_t(py) * size_t(n) + size_t(px)] = hits[0].t;
                    const double light = 0.25 + 0.75 * std::abs(hits[0].normal.dot((-d + 0.4 * y - 0.3 * x).normalized()));
                    p[0] = uint8_t(std::min(255.0, 180.0 * light + 20)), p[1] = uint8_t(std::min(255.0, 190.0 * light + 20)),
                    p[2] = uint8_t(std::min(255.0, 215.0 * light + 25));
                }
        });
        // The depth of a point seen in this view, and its pixel.
        auto project = [&](const Vec3& p, double& px, double& py) {
            const Vec3 q = p - origin;
            px = q.dot(x) / scale + 0.5 * n, py = q.dot(y) / scale + 0.5 * n;
            return q.dot(d);
        };
        const double tolerance = 0.004 * radius + 1.5 * scale;
        auto visible = [&](const Vec3& p, int& ix, int& iy) {
            double px, py;
            const double t = project(p, px, py);
            ix = int(std::lround(px)), iy = int(std::lround(py));
            if (ix < 0 || iy < 0 || ix >= n || iy >= n) return false;
            return t <= depth[size_t(iy) * size_t(n) + size_t(ix)] + tolerance;
        };
        auto paint = [&](int ix, int iy, uint8_t r, uint8_t g, uint8_t b) {
            if (ix < 0 || iy < 0 || ix >= n || iy >= n) return;
            uint8_t* p = &rgb[3 * (size_t(iy) * size_t(w) + size_t(view * n + ix))];
            p[0] = r, p[1] = g, p[2] = b;
        };
        if (options.draw_edges)
            for (const auto& [a, b] : edges) {
                const Vec3 &pa = mesh.positions[a], &pb = mesh.positions[b];
                const int steps = std::max(2, int(std::ceil(1.5 * (pb - pa).norm() / scale)));
                for (int s = 0; s <= steps; ++s) {
                    int ix, iy;
                    if (visible(pa + (pb - pa) * (double(s) / steps), ix, iy)) paint(ix, iy, 40, 45, 60);
                }
            }
        if (options.mark_irregular_vertices)
            for (size_t v = 0; v < mesh.vertex_count(); ++v) {
                if (valence[v] == 4 || valence[v] == 0) continue;
                int ix, iy;
                if (!visible(mesh.positions[v], ix, iy)) continue;
                const uint8_t r = valence[v] == 3 ? 220 : 30, g = valence[v] == 3 || valence[v] == 5 ? 40 : 170,
                              b = valence[v] == 5 ? 230 : 40;
                for (int dy = -3; dy <= 3; ++dy)
                    for (int dx = -3; dx <= 3; ++dx)
                        if (dx * dx + dy * dy <= 9) paint(ix + dx, iy + dy, r, g, b);
            }
    }
    write_png_rgb(path, w, n, rgb);
}

}  // namespace rangequad
