// Atlas + cross-field benchmark: per-step wall and CPU seconds, the peak memory each step adds, the counts,
// and a checksum of everything the steps compute (overlaps with their figures, energy weights, field
// directions, edge rotations, removed triangles, singularities), so that an optimisation can be checked to
// leave the results unchanged bit for bit.
// Usage: rangequad_bench_atlas INPUT|default [--resolution R] [--views N] [--threads T] [--max-view-angle DEG]
//        [--closure-passes K]
// Diagnostics (environment): RQ_ANALYSE=1 prints the triangles' view angles, images per point and what a
// best-view selection would keep; RQ_COMPONENTS=1 lists the components of G_ov and the singularities.
#include <sys/resource.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <ctime>
#include <fstream>
#include <map>
#include <memory>
#include <string>
#include <vector>

#include <tbb/global_control.h>

#include "rangequad/acquire/acquire.h"
#include "rangequad/atlas/atlas.h"
#include "rangequad/core/union_find.h"
#include "rangequad/field/atlas_field.h"
#include "rangequad/scene/load_scene.h"

using namespace rangequad;

namespace {

double cpu_seconds() {
    timespec ts{};
    clock_gettime(CLOCK_PROCESS_CPUTIME_ID, &ts);
    return double(ts.tv_sec) + 1e-9 * double(ts.tv_nsec);
}

// Peak resident set since the last reset, in MB (Linux: VmHWM; reset through clear_refs).
double peak_rss_mb() {
    std::ifstream in("/proc/self/status");
    std::string line;
    while (std::getline(in, line))
        if (line.rfind("VmHWM:", 0) == 0) return std::atof(line.c_str() + 6) / 1024.0;
    return 0.0;
}
double rss_mb() {
    std::ifstream in("/proc/self/status");
    std::string line;
    while (std::getline(in, line))
        if (line.rfind("VmRSS:", 0) == 0) return std::atof(line.c_str() + 6) / 1024.0;
    return 0.0;
}
void reset_peak() {
    std::ofstream out("/proc/self/clear_refs");
    out << "5";
}

// FNV-1a over values.
struct Hash {
    uint64_t h = 1469598103934665603ull;
    template <class T>
    void add(const T& v) {
        const unsigned char* p = reinterpret_cast<const unsigned char*>(&v);
        for (size_t i = 0; i < sizeof(T); ++i) h = (h ^ p[i]) * 1099511628211ull;
    }
};

}  // namespace

int main(int argc, char** argv) {
    if (argc < 2) {
        std::fprintf(stderr, "usage: %s INPUT|default [--resolution R] [--views N] [--threads T] [--max-view-angle DEG]\n", argv[0]);
        return 2;
    }
    std::string input = argv[1];
    if (input == "default") input.clear();
    AcquisitionOptions ao;
    AtlasOptions atlas_options;
    int threads = 0;
    for (int i = 2; i + 1 < argc; i += 2) {
        const std::string k = argv[i];
        const double v = std::atof(argv[i + 1]);
        if (k == "--resolution") ao.resolution = int(v);
        else if (k == "--views") ao.views = int(v);
        else if (k == "--threads") threads = int(v);
        else if (k == "--max-view-angle") atlas_options.max_view_angle_deg = v;
        else if (k == "--closure-passes") atlas_options.closure_passes = int(v);
        else {
            std::fprintf(stderr, "unknown option %s\n", k.c_str());
            return 2;
        }
    }
    std::unique_ptr<tbb::global_control> limit;
    if (threads > 0) limit = std::make_unique<tbb::global_control>(tbb::global_control::max_allowed_parallelism, threads);

    LoadedScene scene = load_scene(input);
    const RangeImageSet set = acquire_range_images(*scene.source, ao);
    std::printf("input %s, %d px, %zu samples, rss %.0f MB\n", input.empty() ? "default" : input.c_str(), ao.resolution,
                set.sample_count(), rss_mb());

    reset_peak();
    double base = rss_mb();
    auto w0 = std::chrono::steady_clock::now();
    double c0 = cpu_seconds();
    const Atlas atlas = build_atlas(set, atlas_options);
    const double atlas_wall = std::chrono::duration<double>(std::chrono::steady_clock::now() - w0).count();
    const double atlas_cpu = cpu_seconds() - c0;
    const double atlas_peak = peak_rss_mb() - base;
    const double atlas_kept = rss_mb() - base;

    if (std::getenv("RQ_ANALYSE")) {  // ANALYSE
        const size_t nt = atlas.triangle_count();
        std::vector<double> angle(nt);
        for (size_t t = 0; t < nt; ++t) {
            const Vec3 f = atlas.images[atlas.triangle_image[t]].camera.forward().normalized();
            angle[t] = std::acos(std::clamp(-f.dot(atlas.triangle_normal[t].cast<double>()), -1.0, 1.0)) * 180 / M_PI;
        }
        std::vector<size_t> hist(10, 0);
        double images_sum = 0;
        for (size_t t = 0; t < nt; ++t) {
            hist[std::min<size_t>(9, size_t(angle[t] / 10))]++;
            std::vector<uint32_t> imgs;
            for (uint32_t k = atlas.overlap_offset[t]; k < atlas.overlap_offset[t + 1]; ++k) imgs.push_back(atlas.triangle_image[atlas.overlaps[k].other]);
            std::sort(imgs.begin(), imgs.end());
            images_sum += 1 + double(std::unique(imgs.begin(), imgs.end()) - imgs.begin());
        }
        std::printf("angle histogram (10 deg bins):");
        for (size_t h : hist) std::printf(" %zu", h);
        std::printf("\nmean images per triangle %.2f, mean partners %.2f\n", images_sum / nt, double(atlas.overlaps.size()) / nt);
        for (double delta : {5.0, 10.0, 15.0, 20.0, 25.0, 30.0}) {
            std::vector<uint8_t> keep(nt);
            size_t kept = 0;
            for (size_t t = 0; t < nt; ++t) {
                double best = angle[t];
                for (uint32_t k = atlas.overlap_offset[t]; k < atlas.overlap_offset[t + 1]; ++k) best = std::min(best, angle[atlas.overlaps[k].other]);
                keep[t] = angle[t] <= best + delta;
                kept += keep[t];
            }
            size_t pairs = 0;
            for (size_t t = 0; t < nt; ++t)
                for (uint32_t k = atlas.overlap_offset[t]; k < atlas.overlap_offset[t + 1]; ++k) pairs += keep[t] && keep[atlas.overlaps[k].other];
            std::printf("delta %.0f: kept %zu (%.1f%%), pairs %zu (%.1f%%)\n", delta, kept, 100.0 * kept / nt, pairs / 2, 100.0 * pairs / atlas.overlaps.size());
        }
    }
    reset_peak();
    base = rss_mb();
    w0 = std::chrono::steady_clock::now();
    c0 = cpu_seconds();
    const AtlasField field = compute_atlas_field(atlas, set);
    const double field_wall = std::chrono::duration<double>(std::chrono::steady_clock::now() - w0).count();
    const double field_cpu = cpu_seconds() - c0;
    const double field_peak = peak_rss_mb() - base;

    const AtlasStats& st = atlas.stats;
    std::printf("atlas: %zu images, %zu triangles, %zu candidates, %zu overlap pairs (%zu closure, %zu rejected, %d passes)\n",
                atlas.images.size(), atlas.triangle_count(), st.candidate_pairs, st.overlap_pairs, st.closure_pairs,
                st.closure_rejected_zero_area, st.closure_passes_run);
    std::printf("dropped: grazing %zu stretched %zu back-facing %zu\n", st.dropped_grazing, st.dropped_stretched,
                st.dropped_back_facing);
    std::printf("atlas seconds: triangulation %.3f overlaps %.3f closure %.3f weights %.3f | wall %.3f cpu %.3f | "
                "peak +%.0f MB, kept +%.0f MB\n",
                st.seconds_triangulation, st.seconds_overlaps, st.seconds_closure, st.seconds_weights, atlas_wall, atlas_cpu,
                atlas_peak, atlas_kept);
    std::printf("field: %zu edges, %d hard, %zu removed for %zu violated cycles, %zu components, %zu image singularities, "
                "%zu singularities, index sum %g\n",
                field.edges.size(), field.hard_constraints, field.removed_count, field.violated_cycles, field.components,
                field.image_singularities.size(), field.singularities.size(), field.singularity_index_sum_quarters / 4.0);
    std::printf("field seconds: features %.3f solve %.3f topology %.3f | wall %.3f cpu %.3f | peak +%.0f MB\n",
                field.seconds_features, field.seconds_solve, field.seconds_topology, field_wall, field_cpu, field_peak);
    std::printf("field split: graph %.3f solver %.3f tree %.3f cycles %.3f singularities %.3f\n", field.seconds_graph,
                field.seconds_solver, field.seconds_tree, field.seconds_cycles, field.seconds_singularities);
    int plus = 0, minus = 0, other = 0;
    for (const auto& s : field.singularities) (s.index_quarters == 1 ? plus : s.index_quarters == -1 ? minus : other)++;
    std::printf("singularities: +1/4 %d, -1/4 %d, other %d\n", plus, minus, other);

    if (std::getenv("RQ_COMPONENTS")) {  // ANALYSE
        UnionFind uf(atlas.triangle_count());
        for (const auto& e : field.edges)
            if (!field.removed[e.a] && !field.removed[e.b]) uf.unite(e.a, e.b);
        std::map<uint32_t, std::pair<size_t, Box3>> comp;
        for (uint32_t t = 0; t < atlas.triangle_count(); ++t) {
            if (field.removed[t]) continue;
            auto& c = comp[uf.find(t)];
            ++c.first;
            for (const auto& x : atlas.triangle_corners[t]) c.second.extend(x.cast<double>());
        }
        std::map<uint32_t, std::map<uint32_t, size_t>> comp_images;
        for (uint32_t t = 0; t < atlas.triangle_count(); ++t)
            if (!field.removed[t]) ++comp_images[uf.find(t)][atlas.triangle_image[t]];
        for (const auto& [root, m] : comp_images) {
            if (comp[root].first < 100) continue;
            std::printf("component %u images:", root);
            for (const auto& [img, k] : m) {
                const Vec3 f = atlas.images[img].camera.forward();
                std::printf(" %u(v%d l%d dir %.2f %.2f %.2f: %zu)", img, atlas.images[img].view, atlas.images[img].layer, f.x(), f.y(), f.z(), k);
            }
            std::printf("\n");
        }
        for (const auto& [root, c] : comp)
            std::printf("component %u: %zu triangles, box (%.2f %.2f %.2f)-(%.2f %.2f %.2f)\n", root, c.first, c.second.min().x(),
                        c.second.min().y(), c.second.min().z(), c.second.max().x(), c.second.max().y(), c.second.max().z());
        for (const auto& s : field.singularities)
            std::printf("singularity %+d at (%.3f %.3f %.3f), %d images\n", s.index_quarters, s.position.x(), s.position.y(), s.position.z(), s.images);
    }
    Hash ha, hw, hf;
    for (uint32_t o : atlas.overlap_offset) ha.add(o);
    for (const Overlap& o : atlas.overlaps) {
        ha.add(o.other);
        ha.add(o.area_ratio);
        ha.add(o.barycenter_self);
        ha.add(o.barycenter_other);
        ha.add(o.from_closure);
    }
    for (float w : atlas.energy_weight) hw.add(w);
    for (const auto& d : field.direction) hf.add(d);
    for (const auto& e : field.edges) {
        hf.add(e.a), hf.add(e.b), hf.add(e.same_image), hf.add(e.tree), hf.add(e.rotation);
    }
    for (uint8_t r : field.removed) hf.add(r);
    for (const auto& s : field.image_singularities) hf.add(s.image), hf.add(s.u), hf.add(s.r), hf.add(s.index_quarters);
    std::printf("checksums: overlaps %016llx weights %016llx field %016llx\n", (unsigned long long)ha.h,
                (unsigned long long)hw.h, (unsigned long long)hf.h);
    rusage ru{};
    getrusage(RUSAGE_SELF, &ru);
    std::printf("process peak rss %.0f MB\n", double(ru.ru_maxrss) / 1024.0);
    return 0;
}
