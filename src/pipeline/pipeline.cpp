#include "rangequad/pipeline/pipeline.h"

#include <chrono>
#include <string>

#include "rangequad/core/error.h"

namespace rangequad {

namespace {

template <class F>
double timed(F&& f) {
    const auto start = std::chrono::steady_clock::now();
    f();
    return std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
}

}  // namespace

ParametrizedAtlas parametrize_range_images(const RangeImageSet& set, const PipelineOptions& options) {
    auto stage = [&](const char* name) {
        if (options.progress) options.progress(name);
    };
    ParametrizedAtlas out;
    if (options.max_param_samples > 0 && set.sample_count() > options.max_param_samples)
        throw SolverError("the range images have " + std::to_string(set.sample_count()) + " samples, above the " +
                          std::to_string(options.max_param_samples) +
                          " the parametrization takes in reasonable time (--max-param-samples; fewer quads or a lower --resolution reduce it)");
    stage("atlas");
    out.seconds.atlas = timed([&] { out.atlas = build_atlas(set, options.atlas); });
    stage("field");
    out.seconds.field = timed([&] { out.field = compute_atlas_field(out.atlas, set, options.field); });
    stage("param");
    out.seconds.param = timed([&] { out.param = compute_parametrization(out.atlas, out.field, options.param); });
    return out;
}

MeshedAtlas mesh_range_images(const RangeImageSet& set, const SceneSource* surface, const PipelineOptions& options) {
    MeshedAtlas out;
    out.parametrized = parametrize_range_images(set, options);
    if (options.progress) options.progress("quads");
    ParametrizedAtlas& p = out.parametrized;
    p.seconds.quads = timed([&] { out.quads = extract_quads(p.atlas, p.param, surface, options.quads); });
    if (options.progress) options.progress("check");
    out.seconds_check = timed([&] { out.report = check_mesh(out.quads.mesh, options.check); });
    return out;
}

}  // namespace rangequad
