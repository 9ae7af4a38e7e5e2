#include "rangequad/pipeline/pipeline.h"

#include <algorithm>
#include <optional>

#include <chrono>
#include <cstdio>
#include <string>

#include "rangequad/core/error.h"
#include "rangequad/pipeline/origin_shift.h"

namespace rangequad {

namespace {

template <class F>
double timed(F&& f) {
    const auto start = std::chrono::steady_clock::now();
    f();
    return std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
}

// Marks `report` invalid when the mesh covers less than `required` of the seen surface, with the largest
// uncovered regions as its problems.
void require_coverage(const SurfaceCoverage& coverage, double required, MeshReport& report) {
    MeshValidity& v = report.validity;
    v.coverage_fraction = coverage.fraction;
    v.coverage_required = required;
    v.covers_seen_surface = !(coverage.fraction < required);
    if (v.covers_seen_surface) return;
    v.valid = false;
    std::vector<MeshProblem> uncovered;
    for (const UncoveredRegion& region : coverage.largest_uncovered) {
        MeshProblem problem;
        problem.kind = "uncovered_region";
        problem.position = region.position;
        char detail[96];
        std::snprintf(detail, sizeof detail, "%.3g%% of the seen surface (area %.4g) has no quads", 100.0 * region.area / coverage.seen_area, region.area);
        problem.detail = detail;
        uncovered.push_back(problem);
    }
    // First: they explain the boundary loops listed after them.
    report.problems.insert(report.problems.begin(), uncovered.begin(), uncovered.end());
    report.problem_counts["uncovered_region"] = coverage.uncovered_regions;
}

}  // namespace

std::string over_sample_budget(const std::string& samples_text, size_t budget) {
    return "the range images " + samples_text + ", above the " + std::to_string(budget) +
           " the parametrization takes in reasonable time (--max-param-samples; fewer quads or a lower --resolution reduce it)";
}

ParametrizedAtlas parametrize_range_images(const RangeImageSet& set, const PipelineOptions& options) {
    auto stage = [&](const char* name) {
        if (options.progress) options.progress(name);
    };
    ParametrizedAtlas out;
    if (set.sample_count() == 0)
        throw InputError((set.source.empty() ? std::string("the range images") : set.source) +
                         ": no pixel holds a hit (every depth is NaN, infinite or the invalid value), so there is "
                         "no surface to mesh");
    if (options.max_param_samples > 0 && set.sample_count() > options.max_param_samples)
        throw SolverError(over_sample_budget("have " + std::to_string(set.sample_count()) + " samples", options.max_param_samples));
    // Noisy scans (views without normals) smoothed first: see scan_smoothing.h.
    std::optional<RangeImageSet> smoothed;
    if (options.smooth_scans && std::any_of(set.views.begin(), set.views.end(), [](const RangeView& v) { return !v.has_normals(); }))
        smoothed = smooth_scan_views(set, options.scan_smoothing, &out.scan_smoothing);
    const RangeImageSet* images_ptr = smoothed ? &*smoothed : &set;
    // Range images far finer than the quads (scans made elsewhere) thinned to a few pixels per quad edge.
    // The quad size here is a lower bound when it comes from the count (the area as the largest area one view
    // sees), so no view ends up with fewer pixels per quad than asked.
    std::optional<RangeImageSet> decimated;
    if (options.decimate) {
        double h = options.param.quad_size;
        if (!(h > 0.0)) {
            const double target = options.param.target_quads > 0.0 ? options.param.target_quads : kDefaultTargetQuads;
            h = std::sqrt(largest_view_area(*images_ptr) / target);
        }
        // Copied only when some view is thinned (rendered views at 4 pixels per quad edge are not).
        if (h > 0.0) {
            const std::vector<int> factor = decimation_factors(*images_ptr, h, options.decimation);
            if (std::any_of(factor.begin(), factor.end(), [](int k) { return k > 1; })) {
                decimated = decimate_range_images(*images_ptr, h, options.decimation, &out.decimation);
                images_ptr = &*decimated;
            } else {
                out.decimation.factor = factor;
                out.decimation.samples_before = out.decimation.samples_after = images_ptr->sample_count();
            }
        }
    }
    const RangeImageSet& images = *images_ptr;
    AtlasOptions atlas_options = options.atlas;
    AtlasFieldOptions field_options = options.field;
    if (options.step_progress) {
        atlas_options.progress = [&](const std::string& s) { options.step_progress("atlas: " + s, 0, 0); };
        field_options.progress = [&](const std::string& s) { options.step_progress("field: " + s, 0, 0); };
    }
    stage("atlas");
    out.seconds.atlas = timed([&] { out.atlas = build_atlas(images, atlas_options); });
    stage("field");
    out.seconds.field = timed([&] { out.field = compute_atlas_field(out.atlas, images, field_options); });
    stage("param");
    ParamOptions param = options.param;
    if (options.step_progress) {
        param.progress = [&](const std::string& s) { options.step_progress("param: " + s, 0, 0); };
        param.rounding_progress = [&](size_t done, size_t all) { options.step_progress("rounding", done, all); };
    }
    out.seconds.param = timed([&] { out.param = compute_parametrization(out.atlas, out.field, param); });
    return out;
}

MeshedAtlas mesh_range_images(const RangeImageSet& set, const SceneSource* surface, const PipelineOptions& options) {
    // Far from the origin, the whole job runs next to it and the quads are moved back (origin_shift.h).
    const Vec3 shift = far_origin_shift(set);
    if (shift != Vec3::Zero()) {
        const RangeImageSet near_origin = shift_range_images(set, shift);
        const std::unique_ptr<SceneSource> near_surface = surface ? shift_scene_source(*surface, shift) : nullptr;
        MeshedAtlas out = mesh_range_images(near_origin, near_surface.get(), options);
        for (Vec3& p : out.quads.mesh.positions) p += shift;
        for (ExtractionProblem& problem : out.quads.problems)
            if (problem.position != Vec3::Zero()) problem.position += shift;  // zero: a summary
        for (MeshProblem& problem : out.report.problems) problem.position += shift;
        for (UncoveredRegion& region : out.coverage.largest_uncovered) region.position += shift;
        out.origin_shift = shift;
        return out;
    }
    if (!(options.min_open_coverage >= 0.0 && options.min_open_coverage <= 1.0))
        throw InputError("mesh_range_images: PipelineOptions::min_open_coverage (--min-coverage) must be in [0, 1], got " +
                         std::to_string(options.min_open_coverage));
    MeshedAtlas out;
    out.parametrized = parametrize_range_images(set, options);
    if (options.progress) options.progress("quads");
    ParametrizedAtlas& p = out.parametrized;
    p.seconds.quads = timed([&] { out.quads = extract_quads(p.atlas, p.param, surface, options.quads); });
    if (options.repair) {
        if (options.progress) options.progress("repair");
        // New vertices go onto the surface exactly when extraction's do.
        const SceneSource* onto = options.quads.snap_to_surface ? surface : nullptr;
        out.seconds_repair = timed([&] { out.repair = repair_quad_mesh(out.quads.mesh, onto, options.repair_options); });
    }
    if (options.progress) options.progress("check");
    out.seconds_check = timed([&] {
        out.report = check_mesh(out.quads.mesh, options.check);
        out.coverage = measure_surface_coverage(p.atlas, out.quads.mesh, p.param.quad_size, options.coverage);
        require_coverage(out.coverage, options.check.require_closed ? 0.0 : options.min_open_coverage, out.report);
    });
    return out;
}

}  // namespace rangequad
