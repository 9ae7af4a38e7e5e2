// Diagnostic: what the parametrization and the quad extraction make of each field singularity.
// Usage: rangequad_diag_singularities INPUT|default [--resolution R] [--quads N]
// Per surface singularity of the field: each image singularity near it, whether its fan is whole and
// active, the rotation its fan's parametric transitions compose to, its corners' coordinates, the flipped
// triangles in and near its fan; then the extraction's counts.
#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <map>
#include <set>
#include <string>
#include <vector>

#include "rangequad/acquire/acquire.h"
#include "rangequad/atlas/atlas.h"
#include "rangequad/field/atlas_field.h"
#include "rangequad/param/parametrization.h"
#include "rangequad/quad/quad_extraction.h"
#include "rangequad/scene/load_scene.h"

using namespace rangequad;

namespace {

double uv_area(const std::array<Vec2, 3>& q) {
    return 0.5 * ((q[1] - q[0]).x() * (q[2] - q[0]).y() - (q[1] - q[0]).y() * (q[2] - q[0]).x());
}

const ParamEdge* find_edge(const Parametrization& p, uint32_t a, uint32_t b) {
    if (a > b) std::swap(a, b);
    auto it = std::lower_bound(p.edges.begin(), p.edges.end(), std::make_pair(a, b), [](const ParamEdge& e, const std::pair<uint32_t, uint32_t>& x) {
        return e.a != x.first ? e.a < x.first : e.b < x.second;
    });
    return it != p.edges.end() && it->a == a && it->b == b ? &*it : nullptr;
}

}  // namespace

int main(int argc, char** argv) {
    std::string input = argc > 1 ? argv[1] : "default";
    int resolution = 48;
    double quads = 400;
    bool relaxed = false;
    int stiffen = ParamOptions{}.stiffening_passes;
    AtlasFieldOptions fo;
    for (int i = 2; i + 1 < argc; i += 2) {
        if (!std::strcmp(argv[i], "--resolution")) resolution = std::atoi(argv[i + 1]);
        if (!std::strcmp(argv[i], "--quads")) quads = std::atof(argv[i + 1]);
        if (!std::strcmp(argv[i], "--relaxed")) relaxed = std::atoi(argv[i + 1]) != 0;
        if (!std::strcmp(argv[i], "--stiffen")) stiffen = std::atoi(argv[i + 1]);
        if (!std::strcmp(argv[i], "--clear")) fo.clear_around_carriers = std::atoi(argv[i + 1]) != 0;
    }
    LoadedScene scene = load_scene(input == "default" ? "" : input);
    AcquisitionOptions ao;
    ao.resolution = resolution;
    const RangeImageSet set = acquire_range_images(*scene.source, ao);
    const Atlas atlas = build_atlas(set);
    const AtlasField field = compute_atlas_field(atlas, set, fo);
    std::printf("field: %zu singularities (index sum %d quarters), %zu image singularities, %zu removed (%zu cleared), %zu violated cycles, %zu components\n",
                field.singularities.size(), field.singularity_index_sum_quarters, field.image_singularities.size(),
                field.removed_count, field.cleared_count, field.violated_cycles, field.components);
    {
        std::map<int, int> per_cluster;
        size_t carriers = 0;
        for (const auto& s : field.image_singularities) carriers += s.carrier;
        std::printf("field: %zu triangles, %zu carriers\n", atlas.triangle_count(), carriers);
    }
    if (std::getenv("DIAG_FIELD_ONLY")) return 0;
    ParamOptions po;
    po.target_quads = quads;
    po.round_integers = !relaxed;
    po.stiffening_passes = stiffen;
    const auto t0 = std::chrono::steady_clock::now();
    const Parametrization param = compute_parametrization(atlas, field, po);
    const double seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
    std::printf("param: %zu flipped before stiffening, %d passes\n", param.stats.flipped_before_stiffening, param.stats.stiffening_passes);
    std::printf("param: %.1f s, %zu flipped, angle distortion median %.2f p95 %.2f\n", seconds, param.stats.flipped_triangles,
                param.stats.angle_distortion_median_deg, param.stats.angle_distortion_p95_deg);

    // Flipped triangles: positions.
    std::vector<Vec3> flipped;
    for (size_t t = 0; t < atlas.triangle_count(); ++t)
        if (param.active[t] && !(uv_area(param.corner_uv[t]) > 0))
            flipped.push_back(((atlas.triangle_corners[t][0] + atlas.triangle_corners[t][1] + atlas.triangle_corners[t][2]) / 3.0f).cast<double>());
    std::vector<Vec3> removed;
    for (size_t t = 0; t < atlas.triangle_count(); ++t)
        if (field.removed[t]) removed.push_back(((atlas.triangle_corners[t][0] + atlas.triangle_corners[t][1] + atlas.triangle_corners[t][2]) / 3.0f).cast<double>());

    const double H = param.quad_size;
    size_t flipped_near = 0, removed_near = 0;
    for (const Vec3& f : flipped) {
        bool near = false;
        for (const auto& s : field.singularities) near = near || (f - s.position).norm() < H;
        flipped_near += near;
    }
    for (const Vec3& f : removed) {
        bool near = false;
        for (const auto& s : field.singularities) near = near || (f - s.position).norm() < H;
        removed_near += near;
    }
    std::printf("flipped within one quad of a surface singularity: %zu of %zu; removed: %zu of %zu\n", flipped_near, flipped.size(), removed_near, removed.size());
    {
        std::map<int, int> per_view, per_distance;
        for (size_t t = 0; t < atlas.triangle_count(); ++t) {
            if (!param.active[t] || uv_area(param.corner_uv[t]) > 0) continue;
            ++per_view[atlas.images[atlas.triangle_image[t]].view];
            const Vec3 c = ((atlas.triangle_corners[t][0] + atlas.triangle_corners[t][1] + atlas.triangle_corners[t][2]) / 3.0f).cast<double>();
            double best = 1e9;
            for (const auto& ss : field.singularities) best = std::min(best, (c - ss.position).norm() / H);
            ++per_distance[int(std::floor(best * 2))];
        }
        std::printf("flipped per view:");
        for (const auto& [v, n] : per_view) std::printf(" %d:%d", v, n);
        std::printf("\nflipped per distance to the nearest singularity (half quads):");
        for (const auto& [d, n] : per_distance) std::printf(" %d:%d", d, n);
        std::printf("\n");
        if (std::getenv("DIAG_FLIPS"))
            for (size_t k = 0; k < flipped.size(); k += std::max<size_t>(1, flipped.size() / 60))
                std::printf("  flip at (%.3f %.3f %.3f)\n", flipped[k].x(), flipped[k].y(), flipped[k].z());
    }

    for (size_t k = 0; k < field.singularities.size(); ++k) {
        const SurfaceSingularity& ss = field.singularities[k];
        std::printf("singularity %zu at (%.3f %.3f %.3f) index %d, %d images\n", k, ss.position.x(), ss.position.y(), ss.position.z(),
                    ss.index_quarters, ss.images);
        int flips = 0, rem = 0;
        for (const Vec3& f : flipped) flips += (f - ss.position).norm() < H;
        for (const Vec3& f : removed) rem += (f - ss.position).norm() < H;
        std::printf("  within a quad: %d flipped, %d removed\n", flips, rem);
        for (const ImageSingularity& is : field.image_singularities) {
            const double d = (is.position - ss.position).norm();
            if (d > 0.5 * H) continue;
            const auto fan = atlas.vertex_fan(is.image, is.u, is.r);
            int present = 0, active = 0, removed_in = 0, flipped_in = 0;
            for (int64_t t : fan) {
                if (t < 0) continue;
                ++present;
                removed_in += field.removed[size_t(t)];
                if (param.active[size_t(t)]) {
                    ++active;
                    flipped_in += !(uv_area(param.corner_uv[size_t(t)]) > 0);
                }
            }
            int rot = 0;
            bool closed = active == 6;
            if (closed)
                for (int j = 0; j < 6; ++j) {
                    const uint32_t a = uint32_t(fan[size_t(j)]), b = uint32_t(fan[size_t((j + 1) % 6)]);
                    const ParamEdge* e = find_edge(param, a, b);
                    if (!e) {
                        closed = false;
                        break;
                    }
                    rot += e->a == a ? e->rotation : 4 - e->rotation;
                }
            std::printf("  image %u (view %d layer %d) pixel (%d %d) index %d dist %.3f: fan %d present %d active %d removed %d flipped",
                        is.image, atlas.images[is.image].view, atlas.images[is.image].layer, is.u, is.r, is.index_quarters, d / H, present, active,
                        removed_in, flipped_in);
            if (closed) std::printf(", param rotation %d", rot & 3);
            // Corner values.
            std::printf(", corners");
            std::set<std::pair<double, double>> values;
            for (int64_t t : fan) {
                if (t < 0 || !param.active[size_t(t)]) continue;
                for (int c = 0; c < 3; ++c)
                    if (atlas.corner_pixel(uint32_t(t), c) == std::array<int, 2>{is.u, is.r})
                        values.insert({param.corner_uv[size_t(t)][size_t(c)].x(), param.corner_uv[size_t(t)][size_t(c)].y()});
            }
            for (const auto& [u, v] : values) std::printf(" (%.3f %.3f)", u, v);
            std::printf("\n");
        }
    }

    const QuadExtraction qx = extract_quads(atlas, param, scene.source.get());
    std::map<std::string, int> kinds;
    for (const auto& p : qx.problems) ++kinds[p.kind];
    std::printf("extraction: %zu quads, %zu singular fans, %zu boundary loops, %zu set aside; problems:", qx.stats.quads, qx.stats.singular_vertices,
                qx.stats.boundary_loops, qx.stats.set_aside_triangles);
    for (const auto& [k, n] : kinds) std::printf(" %s %d", k.c_str(), n);
    std::printf("\n");
    for (const auto& p : qx.problems)
        if (p.kind == "boundary_loop" || p.kind == "fold_set_aside" || p.kind.rfind("singular", 0) == 0) {
            double best = 1e9;
            int which = -1;
            for (size_t k = 0; k < field.singularities.size(); ++k) {
                const double d = (p.position - field.singularities[k].position).norm() / H;
                if (d < best) best = d, which = int(k);
            }
            std::printf("  %s at (%.3f %.3f %.3f), %.2f quads from singularity %d: %s\n", p.kind.c_str(), p.position.x(), p.position.y(),
                        p.position.z(), best, which, p.detail.c_str());
        }
    // Valences of the output mesh: singular vertices = those with valence != 4.
    std::vector<int> valence(qx.mesh.vertex_count(), 0);
    for (uint32_t v : qx.mesh.face_vertices) ++valence[v];
    int index_sum = 0, irregular = 0;
    for (int v : valence)
        if (v != 4 && v > 0) index_sum += 4 - v, ++irregular;
    std::printf("mesh: %d irregular vertices, index sum %d quarters\n", irregular, index_sum);
    return 0;
}
