// Quad extraction: the driver that runs the steps (charts, grid points, merging, tracing and faces).
#include "rangequad/quad/quad_extraction.h"

#include <chrono>
#include <cmath>
#include <map>
#include <sstream>

#include "quad_internal.h"
#include "rangequad/core/error.h"

namespace rangequad {

namespace {

void check_options(const QuadExtractionOptions& o) {
    auto fail = [](const char* name, double value, const char* what) {
        std::ostringstream s;
        s << "extract_quads: QuadExtractionOptions::" << name << " must be " << what << ", got " << value;
        throw InputError(s.str());
    };
    if (!(o.merge_distance > 0.0 && o.merge_distance <= 2.0)) fail("merge_distance", o.merge_distance, "in (0, 2]");
    if (!(o.snap_tolerance >= 0.0 && o.snap_tolerance < 0.01)) fail("snap_tolerance", o.snap_tolerance, "in [0, 0.01)");
}

// Beyond a hundred problems of one kind, one entry gives the count (a broken input must not make a huge
// report).
std::vector<ExtractionProblem> capped(std::vector<ExtractionProblem> all) {
    constexpr size_t kMaxPerKind = 100;
    std::map<std::string, size_t> count;
    std::vector<ExtractionProblem> kept;
    for (auto& p : all)
        if (++count[p.kind] <= kMaxPerKind) kept.push_back(std::move(p));
    for (const auto& [kind, n] : count)
        if (n > kMaxPerKind)
            kept.push_back({kind, Vec3::Zero(),
                            std::to_string(n - kMaxPerKind) + " more of this kind not listed (" + std::to_string(n) + " in all)"});
    return kept;
}

}  // namespace

QuadExtraction extract_quads(const Atlas& atlas, const Parametrization& param, const SceneSource* surface,
                             const QuadExtractionOptions& options) {
    const auto t0 = std::chrono::steady_clock::now();
    auto lap = [last = t0]() mutable {
        const auto now = std::chrono::steady_clock::now();
        const double s = std::chrono::duration<double>(now - last).count();
        last = now;
        return s;
    };
    check_options(options);
    quad_detail::Context ctx{atlas, param, options, {}, {}, {}, {}};
    QuadExtraction out;
    quad_detail::build_charts(ctx);
    out.stats.seconds_charts = lap();
    quad_detail::find_grid_points(ctx);
    out.stats.seconds_grid_points = lap();
    quad_detail::merge_grid_points(ctx);
    out.stats.seconds_merge = lap();
    quad_detail::assemble_mesh(ctx, surface, out);
    out.stats.seconds_faces = lap();
    out.problems = capped(std::move(ctx.problems));
    out.stats.singular_vertices = ctx.charts.singular_fans;
    out.stats.set_aside_triangles = ctx.charts.excluded;
    out.stats.untangled_triangles = ctx.charts.untangled_triangles;
    out.stats.untangled_regions = ctx.charts.untangled_regions;
    out.stats.tangled_regions = ctx.charts.tangled_regions;
    out.stats.merge_links = ctx.sets.links;
    out.stats.seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
    return out;
}

}  // namespace rangequad
