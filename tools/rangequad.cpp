// rangequad command line: parses, calls the library, reports. Exit codes: 0 success, 2 bad input or usage,
// 1 internal failure.
#include <algorithm>
#include <cmath>
#include <chrono>
#include <cstdio>
#include <filesystem>
#include <iostream>
#include <memory>
#include <optional>
#include <string>

#include <unistd.h>

#include <CLI/CLI.hpp>
#include <nlohmann/json.hpp>
#include <tbb/global_control.h>

#include "rangequad/acquire/acquire.h"
#include "rangequad/atlas/atlas.h"
#include "rangequad/core/atomic_file.h"
#include "rangequad/core/error.h"
#include "rangequad/field/atlas_field.h"
#include "rangequad/field/field_io.h"
#include "rangequad/io/poly_mesh_io.h"
#include "rangequad/pipeline/pipeline.h"
#include "rangequad/pipeline/quad_mesher.h"
#include "rangequad/pipeline/regression.h"
#include "rangequad/io/mesh_preview.h"
#include "rangequad/io/preview.h"
#include "rangequad/io/range_image_io.h"
#include "rangequad/pipeline/mesh_distance.h"
#include "rangequad/quad/bem_check.h"
#include "rangequad/quad/check_report.h"
#include "rangequad/quad/mesh_check.h"
#include "rangequad/quad/quad_mesh_repair.h"
#include "rangequad/scene/load_scene.h"

using namespace rangequad;

namespace {

// `--log FILE` (or `-` for stderr): a JSON Lines record of the run for scripts, one object per line, flushed as
// written, each with "t" (seconds since the start): {"event": "start", "argv": [...]}, {"event": "stage",
// "stage": ...} as each pipeline stage starts, {"event": "progress", "stage": "rendering", "done": k, "all": n},
// and last {"event": "end", "exit": code} with "error" when the run failed. Independent of -q and the terminal.
class RunLog {
public:
    void open(const std::string& path) {
        if (path == "-") {
            file_ = stderr;
        } else {
            file_ = std::fopen(path.c_str(), "w");
            if (!file_) throw IoError(path + ": cannot write the log file");
            owned_ = true;
        }
    }
    ~RunLog() {
        if (owned_) std::fclose(file_);
    }
    bool active() const { return file_ != nullptr; }
    void write(nlohmann::json event) {
        if (!file_) return;
        event["t"] = std::chrono::duration<double>(std::chrono::steady_clock::now() - start_).count();
        std::fprintf(file_, "%s\n", event.dump().c_str());
        std::fflush(file_);
    }

private:
    std::FILE* file_ = nullptr;
    bool owned_ = false;
    std::chrono::steady_clock::time_point start_ = std::chrono::steady_clock::now();
};
RunLog run_log;

// Where the range images come from: a scene rendered with these settings, or range images read from files.
struct InputArgs {
    std::string input;
    std::optional<int> views;
    std::optional<int> resolution;
    std::optional<double> margin;
    int max_hits = 0;
    std::string grid;
    std::optional<double> iso;
    std::string inside = "auto";
    bool trust_winding = false;
    bool openscad_facets = false;
    std::optional<double> merge_tolerance;
    std::string repair = "auto";
    bool open = false;
    bool quiet = false;
};

struct RenderArgs {
    InputArgs in;
    std::string output;
    std::string points;
    std::string preview;
};

// Atlas and field options shared by the commands that build an atlas.
struct AtlasArgs {
    double max_view_angle = 60.0;
    double epsilon_d = 1.0;
    double epsilon_n = 30.0;
    std::string field_file;
};

struct FieldArgs {
    InputArgs in;
    AtlasArgs atlas;
    std::string output;
    std::string stats;
    std::string preview;
    bool verbose = false;
};

struct ParamArgs {
    InputArgs in;
    AtlasArgs atlas;
    std::string output;
    std::string stats;
    bool verbose = false;
    double quad_size = 0.0;
    double quads = 0.0;
    double omega = ParamOptions{}.omega;
    double view_selection_angle = ParamOptions{}.view_selection_angle_deg;
    bool relaxed = false;
};

struct MeshArgs {
    InputArgs in;
    AtlasArgs atlas;
    std::string output;
    std::string stats;
    bool verbose = false;
    double quad_size = 0.0;
    double quads = 0.0;
    double view_selection_angle = ParamOptions{}.view_selection_angle_deg;
    bool triangulate = false;
    bool msh22 = false;
    bool uv = false;
    bool keep_invalid = false;
    std::string method = "auto";
    size_t max_param_samples = kDefaultMaxParamSamples;
    bool no_repair = false;
    bool voxel_features = false;
    double topology_refinement = VoxelQuadOptions{}.max_topology_refinement;
    double min_coverage = PipelineOptions{}.min_open_coverage;
};

struct PreviewArgs {
    std::string input;
    std::string output;
    std::string shading = "normal";
    int tile = 160;
    bool tile_set = false;
    int layers = 4;
    int views = 3;
};

void require_output_folder(const std::string& path) {
    const auto parent = std::filesystem::absolute(path).parent_path();
    std::error_code ec;
    if (!std::filesystem::is_directory(parent, ec)) throw IoError(path + ": the folder " + parent.string() + " does not exist");
}

// Writes `text` to `path` atomically.
void write_text_file(const std::string& path, const std::string& text) {
    write_file_atomically(path, [&](const std::string& temp) {
        std::FILE* f = std::fopen(temp.c_str(), "wb");
        if (!f) throw IoError(path + ": cannot open for writing");
        const bool ok = std::fwrite(text.data(), 1, text.size(), f) == text.size();
        if (std::fclose(f) != 0 || !ok) throw IoError(path + ": write failed");
    });
}

// CLI11's PositiveNumber and NonNegativeNumber name the largest double in their message ("not in range
// 0.000000 to 1797693...") : these say what is wrong in words.
const CLI::Validator kPositive(
    [](std::string& text) {
        double v = 0.0;
        if (!CLI::detail::lexical_cast(text, v) || !(v > 0.0) || !std::isfinite(v)) return "must be a positive number, got " + text;
        return std::string();
    },
    "POSITIVE");
const CLI::Validator kNonNegative(
    [](std::string& text) {
        double v = 0.0;
        if (!CLI::detail::lexical_cast(text, v) || !(v >= 0.0) || !std::isfinite(v)) return "must be 0 or more, got " + text;
        return std::string();
    },
    "NONNEGATIVE");

void print_summary(const RangeImageSet& set) {
    size_t covered = 0, pixels = 0;
    for (const auto& v : set.views) covered += v.covered_pixel_count(), pixels += v.pixel_count();
    std::printf("%zu views, %zu range images (view x layer), %zu samples, %.1f%% of pixels covered\n", set.views.size(),
                set.range_image_count(), set.sample_count(), pixels ? 100.0 * double(covered) / double(pixels) : 0.0);
}

void add_input_options(CLI::App* cmd, InputArgs& a) {
    cmd->add_option("input", a.input,
                    "Scene .json, OpenSCAD .csg/.scad, .vdb grid, mesh (.obj .ply .stl .off), or range images (.exr .pfm, list, folder); "
                    "omitted: the built-in default scene");
    cmd->add_option("--views", a.views, "Number of orthographic views (26: cube directions)")->check(CLI::Range(1, 10000));
    cmd->add_option("--resolution", a.resolution, "Pixels across the longest side of the bounds (default 200; param and mesh: chosen from the quad size, 4 pixels per quad edge, mesh --method auto: 3.3 when that keeps the parametrization within --max-param-samples)")
        ->check(CLI::Range(2, 16384));
    cmd->add_option("--margin", a.margin, "Border around the bounds, relative to the longest side (default 0.05)")
        ->check(CLI::Range(0.0, 10.0));
    cmd->add_option("--max-hits", a.max_hits, "Keep at most this many hits per pixel (0: all)")->check(kNonNegative);
    cmd->add_option("--grid", a.grid, ".vdb input: the grid's name (default: the first float grid)");
    cmd->add_option("--iso", a.iso, ".vdb input: iso value of a scalar (non level set) grid");
    cmd->add_option("--inside", a.inside, ".vdb input: which side of the iso value is inside")
        ->check(CLI::IsMember({"auto", "below", "above"}));
    cmd->add_flag("--openscad-facets", a.openscad_facets,
                  ".csg/.scad input: OpenSCAD's polygons from $fn/$fa/$fs instead of the smooth surfaces");
    cmd->add_flag("--trust-winding", a.trust_winding,
                  "Mesh input: orient hits by the faces' winding instead of by entering/leaving parity");
    cmd->add_option("--merge-tolerance", a.merge_tolerance,
                    "Mesh input: hits closer than this (relative to the bounding-box diagonal) along a ray are one")
        ->check(CLI::Range(0.0, 0.01));
    cmd->add_option("--repair", a.repair,
                    "Mesh input: auto (winding-number solid unless the mesh is a clean closed manifold), winding, none")
        ->check(CLI::IsMember({"auto", "winding", "none"}));
    cmd->add_flag("--open", a.open,
                  "Mesh input: the surface is meant to stay open: no solid, hits oriented by the (made consistent) "
                  "face winding; rays then do not pair up. Without it, meshes whose winding number is undecided "
                  "beside most of their area (a terrain, a flat scan) and perspective range images are taken as "
                  "open surfaces anyway, and say so");
    cmd->add_flag("-q,--quiet", a.quiet, "Print nothing but errors");
}

void add_atlas_options(CLI::App* cmd, AtlasArgs& a) {
    cmd->add_option("--max-view-angle", a.max_view_angle,
                    "Keep triangles facing their camera within this angle (degrees, default 60)")
        ->check(CLI::Range(1.0, 90.0));
    cmd->add_option("--epsilon-d", a.epsilon_d, "Overlap plane distance threshold, in pixel spacings (default 1)")
        ->check(CLI::Range(0.0, 100.0));
    cmd->add_option("--epsilon-n", a.epsilon_n, "Overlap normal threshold, degrees (default 30)")
        ->check(CLI::Range(0.0, 180.0));
    cmd->add_option("--field-file", a.field_file, "Use this per-triangle field (lines \"dx dy dz\") instead of solving");
}

void add_quad_size_options(CLI::App* cmd, double& quad_size, double& quads) {
    auto* h = cmd->add_option("--quad-size", quad_size, "Edge length of the output quads, in scene units")->check(kPositive);
    cmd->add_option("--quads", quads, "Approximate number of quads (default 3000)")->check(kPositive)->excludes(h);
}

void add_view_selection_option(CLI::App* cmd, double& angle) {
    cmd->add_option("--view-selection-angle", angle,
                    "Parametrize each part of the surface only in the images facing it within this angle, plus overlap "
                    "margins and what those miss (degrees, default " + std::to_string(int(ParamOptions{}.view_selection_angle_deg)) +
                        "; 0: every atlas triangle)")
        ->check(CLI::Range(0.0, 180.0));
}

AtlasOptions atlas_options(const AtlasArgs& a) {
    AtlasOptions o;
    o.max_view_angle_deg = a.max_view_angle;
    o.epsilon_d = a.epsilon_d;
    o.epsilon_n_deg = a.epsilon_n;
    return o;
}

// Renders the input scene, or reads the input range images.
// What the output quads should be, for choosing the resolution when neither --resolution nor the scene file
// sets it: quad size in scene units, or a count (0: the parametrization's default count).
// With a sample budget (mesh --method auto), 3.3 pixels per quad edge instead of 4 when that keeps the
// parametrization within it (resolution_for_mesh).
struct QuadTarget {
    double quad_size = 0.0;
    double quads = 0.0;
    size_t max_param_samples = 0;
    // Voxel quads need no range images when the source has a distance: with this set, the views are not
    // rendered when the method is voxel, or auto and the samples expected at the chosen resolution are well
    // above max_param_samples (the parametrization would be skipped anyway).
    bool voxel_only = false;
    bool voxel_may_skip_render = false;
};
// What obtain_range_images decided when it did not render (RenderSkipped::skipped false: it rendered).
struct RenderSkipped {
    bool skipped = false;
    double quad_size = 0.0, expected_samples = 0.0;  // from the probe
    int resolution = 0;
};
// Auto skips the rendering when the estimate (within 2-3 % of the rendered count on the shared models) is
// above this multiple of the budget.
constexpr double kSkipRenderMargin = 1.25;

RangeImageSet obtain_range_images(const InputArgs& a, std::unique_ptr<SceneSource>* source_out = nullptr,
                                  const QuadTarget* auto_resolution = nullptr, size_t* mesh_components = nullptr,
                                  RenderSkipped* skipped = nullptr, bool* open_surface = nullptr) {
    if (open_surface) *open_surface = a.open;
    if (!a.input.empty() && is_range_image_path(a.input)) {
        RangeImageSet set = read_range_images(a.input);
        if (!a.quiet) std::printf("read %s\n", a.input.c_str());
        // Only orthographic views with every hit recorded tell inside from outside (by the hits' parity):
        // scans through a lens bound no solid, whatever they see.
        const bool orthographic = std::any_of(set.views.begin(), set.views.end(), [](const RangeView& v) {
            return v.camera.projection == Projection::Orthographic;
        });
        if (open_surface && !a.open && !orthographic) {
            *open_surface = true;
            if (!a.quiet)
                std::printf("open surface: perspective views (scans) bound no solid: meshed as an open surface, "
                            "with its boundary\n");
        }
        return set;
    }
    SceneLoadOptions lo;
    lo.vdb.grid_name = a.grid;
    lo.vdb.iso = a.iso;
    lo.vdb.inside = a.inside == "below" ? InsideSide::Below : a.inside == "above" ? InsideSide::Above : InsideSide::Auto;
    lo.mesh.trust_winding = a.trust_winding;
    lo.openscad.facets = a.openscad_facets;
    if (a.merge_tolerance) lo.mesh.merge_tolerance = *a.merge_tolerance;
    lo.repair.mode = a.repair == "winding" ? RepairMode::Winding : a.repair == "none" ? RepairMode::None : RepairMode::Auto;
    lo.repair.open = a.open;
    lo.repair.winding.resolution = a.resolution.value_or(AcquisitionOptions{}.resolution);  // one voxel per pixel
    LoadedScene scene = load_scene(a.input, lo);
    if (mesh_components) *mesh_components = scene.mesh_components;
    const bool open = a.open || scene.open_surface;  // asked for, or found by the repair
    if (open_surface) *open_surface = open;
    AcquisitionOptions ao;
    apply_acquisition_settings(scene.acquisition, ao);
    apply_acquisition_settings({a.views, a.resolution, a.margin}, ao);
    ao.max_hits_per_pixel = a.max_hits;
    if (!a.quiet) std::printf("scene: %s\n", scene.source->description().c_str());
    if (!a.quiet && !scene.repair_summary.empty()) std::printf("%s\n", scene.repair_summary.c_str());
    if (auto_resolution && !a.resolution && !scene.acquisition.resolution) {
        // A coarse rendering gives the surface area, the area the quad size, the quad size the resolution.
        const MeshResolution m = resolution_for_mesh(*scene.source, ao, auto_resolution->quad_size,
                                                     auto_resolution->quads > 0.0 ? auto_resolution->quads : kDefaultTargetQuads,
                                                     open ? 0 : auto_resolution->max_param_samples);
        ao.resolution = m.quads.resolution;
        const double h = m.quads.quad_size, area = m.quads.area;
        if (!a.quiet)
            std::printf("resolution: %d px across, for quads of size %.4g (%.4g units of area, about %.0f quads; %.3g pixels per quad edge, "
                        "about %.0f samples; --resolution sets it)\n",
                        ao.resolution, h, area, area / (h * h), m.pixels_per_quad, m.expected_samples);
        const bool over_budget = auto_resolution->max_param_samples > 0 &&
                                 m.expected_samples > kSkipRenderMargin * double(auto_resolution->max_param_samples);
        if (skipped && auto_resolution->voxel_may_skip_render && !open && scene.source->has_distance() &&
            (auto_resolution->voxel_only || over_budget)) {
            *skipped = {true, h, m.expected_samples, ao.resolution};
            if (!a.quiet) std::printf("views not rendered: voxel quads need only the source's distance\n");
            if (source_out) *source_out = std::move(scene.source);
            return RangeImageSet{};
        }
    }
    const bool show = !a.quiet && isatty(fileno(stderr));
    if (show || run_log.active()) {
        ao.progress = [show](int done, int all) {
            run_log.write({{"event", "progress"}, {"stage", "rendering"}, {"done", done}, {"all", all}});
            if (!show) return;
            std::fprintf(stderr, "\rrendering views %d/%d", done, all);
            if (done == all) std::fprintf(stderr, "\n");
        };
    }
    AcquisitionReport rep;
    RangeImageSet set = acquire_range_images(*scene.source, ao, &rep);
    if (source_out) *source_out = std::move(scene.source);
    if (!a.quiet) {
        std::printf("%d views at %d px across, pixel spacing %.6g: %zu rays, %zu hits in %.2f s (%.2f M hits/s)\n",
                    ao.views, ao.resolution, rep.pixel_spacing, rep.rays, rep.hits, rep.seconds,
                    rep.seconds > 0 ? double(rep.hits) / rep.seconds * 1e-6 : 0.0);
        if (rep.unpaired_rays && !open)  // an open surface is seen once per ray
            std::printf("warning: %zu rays had hits that do not pair up into enter/leave (open or broken surface)\n",
                        rep.unpaired_rays);
        if (rep.dropped_hits) std::printf("note: %zu hits beyond --max-hits were dropped\n", rep.dropped_hits);
    }
    return set;
}

int run_render(const RenderArgs& a) {
    require_output_folder(a.output);
    if (!a.points.empty()) require_output_folder(a.points);
    if (!a.preview.empty()) require_output_folder(a.preview);
    const auto start = std::chrono::steady_clock::now();
    const RangeImageSet set = obtain_range_images(a.in);
    write_range_images_exr(set, a.output);
    if (!a.points.empty()) write_points_ply(set, a.points);
    if (!a.preview.empty()) write_preview_png(set, a.preview);
    if (!a.in.quiet) {
        print_summary(set);
        std::printf("wrote %s", a.output.c_str());
        if (!a.points.empty()) std::printf(", %s", a.points.c_str());
        if (!a.preview.empty()) std::printf(", %s", a.preview.c_str());
        std::printf(" (%.2f s in all)\n",
                    std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count());
    }
    return 0;
}

int run_field(const FieldArgs& a) {
    if (!a.output.empty()) require_output_folder(a.output);
    if (!a.stats.empty()) require_output_folder(a.stats);
    if (!a.preview.empty()) require_output_folder(a.preview);
    const auto start = std::chrono::steady_clock::now();
    const RangeImageSet set = obtain_range_images(a.in);
    const double seconds_acquire = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
    const Atlas atlas = build_atlas(set, atlas_options(a.atlas));
    AtlasFieldOptions fo;
    if (!a.atlas.field_file.empty()) fo.given_directions = read_field_file(a.atlas.field_file, atlas.triangle_count());
    const AtlasField field = compute_atlas_field(atlas, set, fo);
    const AtlasStats& st = atlas.stats;
    if (!a.in.quiet) {
        std::printf("atlas: %zu range images, %zu triangles, %zu overlap pairs (%zu by closure)\n", atlas.images.size(),
                    atlas.triangle_count(), st.overlap_pairs, st.closure_pairs);
        std::printf("field: %d hard constraints, %zu triangles removed for %zu rotation cycle violations, %zu components\n",
                    field.hard_constraints, field.removed_count, field.violated_cycles, field.components);
        int plus = 0, minus = 0, other = 0;
        for (const auto& s : field.singularities)
            (s.index_quarters == 1 ? plus : s.index_quarters == -1 ? minus : other)++;
        std::printf("singularities: %zu (%d of +1/4, %d of -1/4, %d other), index sum %g (Euler characteristic if closed)\n",
                    field.singularities.size(), plus, minus, other, field.singularity_index_sum_quarters / 4.0);
    }
    if (a.verbose)
        std::printf("seconds: acquisition %.3f, triangulation %.3f, overlaps %.3f, weights %.3f, features %.3f, solve "
                    "%.3f, topology %.3f\n",
                    seconds_acquire, st.seconds_triangulation, st.seconds_overlaps, st.seconds_weights,
                    field.seconds_features, field.seconds_solve, field.seconds_topology);
    if (!a.output.empty()) {
        write_field_ply(atlas, field, a.output);
        if (!a.in.quiet) std::printf("wrote %s\n", a.output.c_str());
    }
    if (!a.preview.empty()) {
        write_field_preview_png(atlas, field, a.preview);
        if (!a.in.quiet) std::printf("wrote %s\n", a.preview.c_str());
    }
    if (!a.stats.empty()) {
        nlohmann::json j;
        j["input"] = a.in.input.empty() ? "<default scene>" : a.in.input;
        nlohmann::json images = nlohmann::json::array();
        for (const auto& img : atlas.images)
            images.push_back({{"view", img.view}, {"layer", img.layer}, {"triangles", img.triangle_count}});
        j["images"] = images;
        j["triangles"] = atlas.triangle_count();
        j["overlap_pairs"] = st.overlap_pairs;
        j["closure_pairs"] = st.closure_pairs;
        j["triangles_removed_for_cycle_violations"] = field.removed_count;
        j["violated_cycles"] = field.violated_cycles;
        j["components"] = field.components;
        j["hard_constraints"] = field.hard_constraints;
        nlohmann::json sing = nlohmann::json::array();
        for (const auto& s : field.singularities)
            sing.push_back({{"position", {s.position.x(), s.position.y(), s.position.z()}},
                            {"index", s.index_quarters / 4.0},
                            {"images", s.images}});
        j["singularities"] = sing;
        j["singularity_index_sum"] = field.singularity_index_sum_quarters / 4.0;
        j["seconds"] = {{"acquisition", seconds_acquire},     {"triangulation", st.seconds_triangulation},
                        {"overlaps", st.seconds_overlaps},     {"weights", st.seconds_weights},
                        {"features", field.seconds_features},  {"solve", field.seconds_solve},
                        {"topology", field.seconds_topology}};
        write_text_file(a.stats, j.dump(2) + "\n");
        if (!a.in.quiet) std::printf("wrote %s\n", a.stats.c_str());
    }
    return 0;
}

nlohmann::json param_stats_json(const ParametrizedAtlas& r, double seconds_acquire) {
    const ParamStats& s = r.param.stats;
    nlohmann::json j;
    j["triangles"] = s.triangles;
    j["atlas_triangles"] = r.atlas.triangle_count();
    j["selection_uncovered"] = s.selection_uncovered;
    j["quad_size"] = r.param.quad_size;
    j["flipped_triangles"] = s.flipped_triangles;
    j["flipped_before_stiffening"] = s.flipped_before_stiffening;
    j["stiffening_passes"] = s.stiffening_passes;
    j["seam_residual_max"] = s.seam_residual_max;
    j["overlap_residual_median"] = s.overlap_residual_median;
    j["overlap_residual_p95"] = s.overlap_residual_p95;
    j["overlap_residual_max"] = s.overlap_residual_max;
    j["integer_variables"] = s.integer_variables;
    j["integer_variables_free"] = s.integer_variables_free;
    j["singularity_index_sum"] = s.singularity_index_sum_quarters / 4.0;
    j["singularities"] = r.param.singularities.size();
    j["unknowns"] = {{"corners", s.corner_unknowns},
                     {"vertices", s.vertex_unknowns},
                     {"solver_variables", s.solver_variables},
                     {"after_elimination", s.reduced_variables}};
    j["translation_variables"] = {{"edges", s.translation_variables_initial},
                                  {"after_step1", s.translation_variables_step1},
                                  {"after_step2", s.translation_variables_step2},
                                  {"after_step3", s.translation_variables_step3}};
    j["constraints"] = s.constraints;
    j["rounding_rounds"] = s.rounding_rounds;
    j["energy"] = s.energy;
    j["angle_distortion_deg"] = {{"median", s.angle_distortion_median_deg}, {"p95", s.angle_distortion_p95_deg}};
    j["area_distortion"] = {{"median", s.area_distortion_median}, {"p95", s.area_distortion_p95}};
    j["seconds"] = {{"acquisition", seconds_acquire}, {"atlas", r.seconds.atlas},        {"field", r.seconds.field},
                    {"param", r.seconds.param},       {"param_setup", s.seconds_setup},  {"param_selection", s.seconds_selection},  {"param_reduction", s.seconds_reduction},
                    {"param_assembly", s.seconds_assembly}, {"param_solve", s.seconds_solve}};
    return j;
}

// On a terminal, one line per pipeline stage as it starts, with the time since the first one.
std::function<void(const std::string&)> stage_progress(bool quiet) {
    const bool show = !quiet && isatty(fileno(stderr));
    if (!show && !run_log.active()) return nullptr;
    const auto start = std::make_shared<std::chrono::steady_clock::time_point>(std::chrono::steady_clock::now());
    return [start, show](const std::string& stage) {
        run_log.write({{"event", "stage"}, {"stage", stage}});
        if (!show) return;
        const double t = std::chrono::duration<double>(std::chrono::steady_clock::now() - *start).count();
        std::fprintf(stderr, "[%7.1f s] %s\n", t, stage.c_str());
    };
}

// Steps within a stage (the parametrization's rounding rounds): a line each on a terminal, and the log.
std::function<void(const std::string&, size_t, size_t)> step_progress(bool quiet) {
    const bool show = !quiet && isatty(fileno(stderr));
    if (!show && !run_log.active()) return nullptr;
    return [show](const std::string& step, size_t done, size_t all) {
        nlohmann::json event = {{"event", "progress"}, {"stage", step}};
        if (all > 0) event["done"] = done, event["all"] = all;
        run_log.write(event);
        if (!show) return;
        if (all > 0) std::fprintf(stderr, "           %s %zu/%zu\n", step.c_str(), done, all);
        else std::fprintf(stderr, "           %s\n", step.c_str());
    };
}

PipelineOptions pipeline_options(const AtlasArgs& atlas, double quad_size, double quads, double view_selection_angle) {
    PipelineOptions o;
    o.atlas = atlas_options(atlas);
    o.param.quad_size = quad_size;
    o.param.target_quads = quads;
    o.param.view_selection_angle_deg = view_selection_angle;
    return o;
}

void print_param_summary(const ParametrizedAtlas& r) {
    const ParamStats& s = r.param.stats;
    std::printf("atlas: %zu range images, %zu triangles, %zu overlap pairs; field: %zu singularities, %zu triangles removed\n",
                r.atlas.images.size(), r.atlas.triangle_count(), r.atlas.stats.overlap_pairs, r.field.singularities.size(),
                r.field.removed_count);
    std::printf("param: quad size %.6g, %zu triangles, %zu vertex unknowns, translations %zu -> %zu -> %zu -> %zu, "
                "%zu integers (%zu free), %d rounding rounds\n",
                r.param.quad_size, s.triangles, s.vertex_unknowns, s.translation_variables_initial, s.translation_variables_step1,
                s.translation_variables_step2, s.translation_variables_step3, s.integer_variables, s.integer_variables_free,
                s.rounding_rounds);
    std::printf("quality: %zu flipped triangles, overlap residual median %.3g p95 %.3g max %.3g (quads), seam residual %.2g, "
                "angle distortion median %.2f deg\n",
                s.flipped_triangles, s.overlap_residual_median, s.overlap_residual_p95, s.overlap_residual_max,
                s.seam_residual_max, s.angle_distortion_median_deg);
}

int run_param(const ParamArgs& a) {
    if (!a.output.empty()) require_output_folder(a.output);
    if (!a.stats.empty()) require_output_folder(a.stats);
    const auto start = std::chrono::steady_clock::now();
    const QuadTarget target{a.quad_size, a.quads};
    RangeImageSet set = obtain_range_images(a.in, nullptr, &target);
    const double seconds_acquire = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
    PipelineOptions o = pipeline_options(a.atlas, a.quad_size, a.quads, a.view_selection_angle);
    o.progress = stage_progress(a.in.quiet);
    o.step_progress = step_progress(a.in.quiet);
    o.param.omega = a.omega;
    o.param.round_integers = !a.relaxed;
    if (!a.atlas.field_file.empty()) {
        // The field file is per atlas triangle: build the atlas first to know the count.
        const Atlas probe = build_atlas(set, o.atlas);
        o.field.given_directions = read_field_file(a.atlas.field_file, probe.triangle_count());
    }
    const ParametrizedAtlas r = parametrize_range_images(set, o);
    if (!a.in.quiet) print_param_summary(r);
    if (a.verbose)
        std::printf("seconds: acquisition %.3f, atlas %.3f, field %.3f, param %.3f (setup %.3f, reduction %.3f, assembly "
                    "%.3f, solve %.3f)\n",
                    seconds_acquire, r.seconds.atlas, r.seconds.field, r.seconds.param, r.param.stats.seconds_setup,
                    r.param.stats.seconds_reduction, r.param.stats.seconds_assembly, r.param.stats.seconds_solve);
    if (!a.output.empty()) {
        assign_sample_uv(r.atlas, r.param, set);
        write_range_images_exr(set, a.output);
        if (!a.in.quiet) std::printf("wrote %s (range images with U, V; `rangequad preview` draws them as a checkerboard)\n", a.output.c_str());
    }
    if (!a.stats.empty()) {
        nlohmann::json j = param_stats_json(r, seconds_acquire);
        j["input"] = a.in.input.empty() ? "<default scene>" : a.in.input;
        write_text_file(a.stats, j.dump(2) + "\n");
        if (!a.in.quiet) std::printf("wrote %s\n", a.stats.c_str());
    }
    return 0;
}

nlohmann::json repair_json(const QuadRepairReport& r) {
    nlohmann::json left = nlohmann::json::array();
    for (const auto& l : r.loops_left)
        left.push_back({{"edges", l.edges}, {"length", l.length}, {"position", {l.position.x(), l.position.y(), l.position.z()}},
                        {"reason", l.reason}});
    return {{"faces_before", r.faces_before},
            {"faces_after", r.faces_after},
            {"faces_removed", r.faces_removed()},
            {"removed",
             {{"non_quad", r.removed_non_quad},
              {"repeated_vertex", r.removed_repeated_vertex},
              {"zero_area", r.removed_zero_area},
              {"duplicate", r.removed_duplicate},
              {"non_manifold_edge", r.removed_non_manifold_edge},
              {"non_orientable", r.removed_non_orientable},
              {"non_manifold_vertex", r.removed_non_manifold_vertex},
              {"fragment", r.removed_fragment_faces},
              {"hole_spike", r.removed_spikes}}},
            {"fragments", r.removed_fragments},
            {"flipped_faces", r.flipped_faces},
            {"loops_found", r.loops_found},
            {"odd_loops", r.odd_loops},
            {"parity_paths", r.parity_paths},
            {"parity_path_faces", r.parity_path_faces},
            {"loops_filled", r.loops_filled},
            {"faces_added", r.faces_added},
            {"vertices_added", r.vertices_added},
            {"new_corner_min_deg", r.new_corner_min_deg},
            {"loops_left", left},
            {"seconds", r.seconds}};
}

int run_mesh(const MeshArgs& a) {
    if (!is_poly_mesh_output_path(a.output))
        throw InputError(a.output + ": the output must end in .obj, .ply or .msh");
    require_output_folder(a.output);
    if (!a.stats.empty()) require_output_folder(a.stats);
    if (a.in.open && parse_mesh_method(a.method) == MeshMethod::Voxel)
        throw InputError("--method voxel with --open: voxel quads bound closed solids only; an open surface is "
                         "meshed by the parametrization (--method auto or param)");
    const auto start = std::chrono::steady_clock::now();
    InputArgs in = a.in;
    std::unique_ptr<SceneSource> source;
    const MeshMethod method = parse_mesh_method(a.method);
    QuadTarget target{a.quad_size, a.quads, method == MeshMethod::Auto ? a.max_param_samples : 0};
    target.voxel_only = method == MeshMethod::Voxel;
    target.voxel_may_skip_render = method != MeshMethod::Parametrization && !a.in.open && a.atlas.field_file.empty();
    size_t mesh_components = 0;
    RenderSkipped render;
    bool open = a.in.open;
    const RangeImageSet set = obtain_range_images(in, &source, &target, &mesh_components, &render, &open);
    if (open && !a.in.open && method == MeshMethod::Voxel)
        throw InputError(a.in.input + ": an open surface (see above); voxel quads bound closed solids only: use "
                         "--method auto or param, or --repair winding to mesh the winding-number solid");
    const double seconds_acquire = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
    PipelineOptions o = pipeline_options(a.atlas, a.quad_size, a.quads, a.view_selection_angle);
    o.progress = stage_progress(a.in.quiet);
    o.step_progress = step_progress(a.in.quiet);
    o.quads.write_uv = a.uv;
    o.repair = !a.no_repair;
    o.check.require_closed = !open;  // an open surface keeps its boundary loops
    o.min_open_coverage = a.min_coverage;
    if (!a.atlas.field_file.empty()) {
        const Atlas probe = build_atlas(set, o.atlas);
        o.field.given_directions = read_field_file(a.atlas.field_file, probe.triangle_count());
    }
    // An open surface has no voxel-quad fallback: the budget would only refuse it.
    if (method == MeshMethod::Auto && !open) o.max_param_samples = a.max_param_samples;
    o.voxel.keep_features = a.voxel_features;
    o.voxel.max_topology_refinement = a.topology_refinement;
    if (render.skipped) o.param.quad_size = render.quad_size;  // the voxel size needs it: no images to measure
    QuadMeshResult r = mesh_quads(set, source.get(), o, render.skipped ? MeshMethod::Voxel : method);
    if (render.skipped && method == MeshMethod::Auto)
        r.fallback_reason = over_sample_budget("would have about " + std::to_string(long(render.expected_samples)) + " samples at " +
                                                   std::to_string(render.resolution) + " px",
                                               a.max_param_samples) +
                            "; not rendered";
    const MeshReport& rep = r.report;
    if (!a.in.quiet) {
        if (r.param) {
            print_param_summary(r.param->parametrized);
            const MeshReport& pr = r.param->report;
            const size_t quads = pr.faces_by_size.count(4) ? pr.faces_by_size.at(4) : 0;
            std::printf("param quads: %zu faces (%zu quads, %zu other), %zu vertices, %zu singular vertices, %zu boundary loops; %s\n",
                        pr.faces, quads, pr.faces - quads, pr.vertices, pr.irregular_vertices, pr.boundary_loops,
                        validity_summary(pr).c_str());
        }
        if (r.method_used == MeshMethod::Voxel) {
            if (!r.fallback_reason.empty()) std::printf("fallback: %s: voxel quads instead\n", r.fallback_reason.c_str());
            std::printf("voxel quads: grid %d x %d x %d of %.4g, %zu faces, %zu voxels joining the pieces of thin parts, %zu loops of thin parts and %zu narrow holes kept (%zu and %zu voxels), %zu voxels growing thin tips back, %zu voxels filled to join parts touching along an edge, %zu specks dropped, %zu points split, "
                        "inside from %s, %zu vertices kept off the surface where faces crossed\n",
                        r.voxel.grid[0], r.voxel.grid[1], r.voxel.grid[2], r.voxel.voxel_size, r.voxel.faces,
                        r.voxel.thin_voxels, r.voxel.thin_handles, r.voxel.thin_tunnels, r.voxel.handle_voxels, r.voxel.tunnel_voxels, r.voxel.tip_voxels, r.voxel.filled_voxels, r.voxel.dropped_parts, r.voxel.split_vertices, r.voxel.inside_from_distance ? "the distance" : "the hits' parity", r.voxel.unsnapped_vertices);
            std::printf("voxel quads: %zu diagonal collapses, %zu edge rotations toward valence 4%s", r.voxel.diagonal_collapses, r.voxel.edge_rotations,
                        r.voxel.connectivity_fix_undone ? " (undone: faces crossed)" : "");
            if (a.voxel_features) std::printf(", %zu vertices on sharp edges or corners", r.voxel.feature_vertices);
            std::printf("\n");
            if (r.voxel.topology_matched && r.voxel.voxel_size < r.voxel.requested_voxel_size)
                std::printf("voxel quads: voxels of %.4g instead of %.4g (%zu smaller sizes probed) so that the solid keeps "
                            "the topology its sampling at twice the resolution shows (%zu parts, Euler characteristic %ld): "
                            "features thinner than the requested quads need more of them\n",
                            r.voxel.voxel_size, r.voxel.requested_voxel_size, r.voxel.topology_refinements,
                            r.voxel.solid_parts, r.voxel.solid_euler_characteristic);
            if (r.voxel.topology_checked && !r.voxel.topology_matched)
                std::fprintf(stderr,
                             "warning: the voxel solid (%zu parts, Euler characteristic %ld) is not what its sampling at "
                             "twice the resolution shows (%zu parts, %ld), even with up to %.3g times the quads: features "
                             "thinner than the quads may have lost or gained loops or parts; ask for more quads (--quads) "
                             "to keep them\n",
                             r.voxel.solid_parts, r.voxel.solid_euler_characteristic, r.voxel.fine_solid_parts,
                             r.voxel.fine_solid_euler_characteristic, a.topology_refinement);
        }
        std::printf("quads: %zu faces by %s, %zu vertices, %zu irregular vertices, %zu boundary loops; %.1f%% of corners in [70, 110] deg\n",
                    rep.faces, r.method_used == MeshMethod::Voxel ? "voxel quads" : "the parametrization", rep.vertices,
                    rep.irregular_vertices, rep.boundary_loops, 100.0 * rep.good_corner_fraction);
        if (r.param && r.method_used == MeshMethod::Parametrization)
            std::printf("coverage: %s\n", coverage_summary(r.param->coverage).c_str());
        std::printf("check: %s\n", validity_summary(rep).c_str());
        if (mesh_components > 0 && mesh_components != rep.components.size() && !open)
            std::printf("parts: the input's %zu pieces of triangles (connected by shared vertices) make %zu closed "
                        "parts: pieces that touch or overlap are one solid, and so are pieces closer than the "
                        "resolution can tell (bounds of each part in --stats, \"components\")\n",
                        mesh_components, rep.components.size());
    }
    if (a.verbose) {
        if (r.param && !a.no_repair) std::printf("repair: %s\n", repair_summary(r.param->repair).c_str());
        std::printf("seconds: acquisition %.3f", seconds_acquire);
        if (r.param)
            std::printf(", atlas %.3f, field %.3f, param %.3f, quads %.3f", r.param->parametrized.seconds.atlas,
                        r.param->parametrized.seconds.field, r.param->parametrized.seconds.param, r.param->parametrized.seconds.quads);
        if (r.param && !a.no_repair) std::printf(", repair %.3f", r.param->seconds_repair);
        if (r.method_used == MeshMethod::Voxel) std::printf(", voxel quads %.3f", r.seconds_voxel);
        std::printf(", check %.3f\n", r.seconds_check);
    }
    const bool valid = rep.validity.valid;
    if (!valid) {
        size_t shown = 0;
        for (const auto& pr : rep.problems) {
            if (shown++ == 10) break;
            std::fprintf(stderr, "  %s at (%.6g, %.6g, %.6g)%s%s\n", pr.kind.c_str(), pr.position.x(), pr.position.y(),
                         pr.position.z(), pr.detail.empty() ? "" : ": ", pr.detail.c_str());
        }
        if (r.param && r.method_used == MeshMethod::Parametrization)
            for (const auto& pr : r.param->quads.problems) {
                if (shown++ >= 20) break;
                std::fprintf(stderr, "  extraction: %s at (%.6g, %.6g, %.6g)%s%s\n", pr.kind.c_str(), pr.position.x(),
                             pr.position.y(), pr.position.z(), pr.detail.empty() ? "" : ": ", pr.detail.c_str());
            }
    }
    if (valid || a.keep_invalid) {
        PolyMeshWriteOptions wo;
        wo.triangulate = a.triangulate;
        wo.write_uv = a.uv && r.method_used == MeshMethod::Parametrization;
        if (a.msh22) wo.msh_version = MshVersion::V22;
        write_poly_mesh(r.mesh, a.output, wo);
        if (!a.in.quiet) std::printf("wrote %s%s\n", a.output.c_str(), valid ? "" : " (invalid: kept as asked)");
    } else {
        std::fprintf(stderr, "rangequad: the mesh is not valid (%s); nothing written (--keep-invalid writes it anyway)\n",
                     validity_summary(rep).c_str());
    }
    if (!a.stats.empty()) {
        nlohmann::json j = r.param ? param_stats_json(r.param->parametrized, seconds_acquire) : nlohmann::json::object();
        if (!r.param) j["seconds"]["acquisition"] = seconds_acquire;
        j["input"] = a.in.input.empty() ? "<default scene>" : a.in.input;
        j["method"] = to_string(r.method_used);
        j["open_surface"] = open;  // asked for (--open) or found
        if (!r.fallback_reason.empty()) j["fallback_reason"] = r.fallback_reason;
        j["quad_size"] = r.quad_size;
        if (r.param) {
            const MeshReport& pr = r.param->report;
            j["param_quads"] = {{"faces", pr.faces}, {"quads", pr.faces_by_size.count(4) ? pr.faces_by_size.at(4) : 0},
                                {"extracted_quads", r.param->quads.stats.quads},
                                {"valid", r.param->report.validity.valid}, {"validity", validity_summary(r.param->report)},
                                {"boundary_loops", r.param->report.boundary_loops}};
            const SurfaceCoverage& c = r.param->coverage;
            nlohmann::json regions = nlohmann::json::array();
            for (const UncoveredRegion& u : c.largest_uncovered)
                regions.push_back({{"position", {u.position.x(), u.position.y(), u.position.z()}}, {"area", u.area}, {"triangles", u.triangles}});
            j["param_quads"]["coverage"] = {{"fraction", c.fraction}, {"required", r.param->report.validity.coverage_required},
                                            {"seen_area", c.seen_area}, {"covered_area", c.covered_area}, {"boundary_band_area", c.boundary_band_area}, {"mesh_area", c.mesh_area},
                                            {"tolerance", c.tolerance}, {"uncovered_regions", c.uncovered_regions},
                                            {"largest_uncovered", regions}};
            j["seconds"]["quads"] = r.param->parametrized.seconds.quads;
            j["seconds"]["repair"] = r.param->seconds_repair;
        }
        if (r.method_used == MeshMethod::Voxel) {
            j["voxel"] = {{"grid", {r.voxel.grid[0], r.voxel.grid[1], r.voxel.grid[2]}}, {"faces", r.voxel.faces},
                          {"thin_voxels", r.voxel.thin_voxels}, {"thin_handles", r.voxel.thin_handles}, {"handle_voxels", r.voxel.handle_voxels}, {"thin_tunnels", r.voxel.thin_tunnels}, {"tunnel_voxels", r.voxel.tunnel_voxels}, {"tip_voxels", r.voxel.tip_voxels}, {"filled_voxels", r.voxel.filled_voxels}, {"dropped_specks", r.voxel.dropped_parts}, {"filled_bubbles", r.voxel.filled_bubbles}, {"split_vertices", r.voxel.split_vertices},
                          {"inside_from_distance", r.voxel.inside_from_distance}, {"diagonal_collapses", r.voxel.diagonal_collapses},
                          {"edge_rotations", r.voxel.edge_rotations}, {"connectivity_fix_undone", r.voxel.connectivity_fix_undone},
                          {"feature_vertices", r.voxel.feature_vertices}, {"corner_fix_vertices", r.voxel.corner_fix_vertices}, {"voxel_size", r.voxel.voxel_size},
                          {"requested_voxel_size", r.voxel.requested_voxel_size}, {"topology_checked", r.voxel.topology_checked},
                          {"topology_matched", r.voxel.topology_matched}, {"topology_refinements", r.voxel.topology_refinements},
                          {"solid_euler_characteristic", r.voxel.solid_euler_characteristic},
                          {"fine_solid_euler_characteristic", r.voxel.fine_solid_euler_characteristic},
                          {"solid_parts", r.voxel.solid_parts}, {"fine_solid_parts", r.voxel.fine_solid_parts}};
            j["seconds"]["voxel_quads"] = r.seconds_voxel;
        }
        j["quads"] = rep.faces_by_size.count(4) ? rep.faces_by_size.at(4) : 0;
        j["faces"] = rep.faces;
        j["vertices"] = rep.vertices;
        j["valid"] = valid;
        j["validity"] = validity_summary(rep);
        j["boundary_loops"] = rep.boundary_loops;
        nlohmann::json valence = nlohmann::json::object();
        for (const auto& [v, n] : rep.valence_histogram) valence[std::to_string(v)] = n;
        j["valence_histogram"] = valence;
        j["singular_vertices"] = rep.irregular_vertices;
        nlohmann::json genus = nlohmann::json::array();
        for (const auto& c : rep.components) genus.push_back(c.genus);
        j["genus"] = genus;
        nlohmann::json components = nlohmann::json::array();
        for (const auto& c : rep.components)
            components.push_back({{"faces", c.faces}, {"genus", c.genus}, {"closed", c.closed},
                                  {"bounds", {{c.bounds.min().x(), c.bounds.min().y(), c.bounds.min().z()},
                                              {c.bounds.max().x(), c.bounds.max().y(), c.bounds.max().z()}}}});
        j["components"] = components;
        if (mesh_components > 0) j["input_mesh_pieces"] = mesh_components;
        j["good_corner_fraction"] = rep.good_corner_fraction;
        j["self_intersecting_pairs"] = rep.self_intersecting_pairs;
        j["repair"] = r.param && !a.no_repair ? repair_json(r.param->repair) : nlohmann::json(nullptr);
        j["seconds"]["check"] = r.seconds_check;
        write_text_file(a.stats, j.dump(2) + "\n");
        if (!a.in.quiet) std::printf("wrote %s\n", a.stats.c_str());
    }
    return valid ? 0 : 1;
}

int run_info(const std::string& input, bool as_json) {
    const RangeImageSet set = read_range_images(input);
    if (as_json) {
        nlohmann::json j;
        j["file"] = input;
        j["source"] = set.source;
        j["views"] = nlohmann::json::array();
        for (const auto& v : set.views) {
            const Camera& c = v.camera;
            j["views"].push_back({{"index", v.view_index},
                                  {"name", v.name},
                                  {"projection", to_string(c.projection)},
                                  {"depth_kind", to_string(c.depth_kind)},
                                  {"width", c.width},
                                  {"height", c.height},
                                  {"pixel_spacing", c.pixel_spacing},
                                  {"fx", c.fx},
                                  {"fy", c.fy},
                                  {"layers", v.layer_count()},
                                  {"samples", v.sample_count()},
                                  {"covered_pixels", v.covered_pixel_count()},
                                  {"has_normals", v.has_normals()}});
        }
        j["samples"] = set.sample_count();
        j["range_images"] = set.range_image_count();
        std::cout << j.dump(2) << "\n";
        return 0;
    }
    std::printf("%s: %s\n", input.c_str(), set.source.empty() ? "(no source recorded)" : set.source.c_str());
    std::printf("%5s  %-12s  %11s  %-12s  %6s  %9s  %8s  %s\n", "view", "projection", "size", "spacing/f", "layers",
                "samples", "covered", "name");
    for (const auto& v : set.views) {
        const Camera& c = v.camera;
        char size[32], spacing[32];
        std::snprintf(size, sizeof size, "%dx%d", c.width, c.height);
        std::snprintf(spacing, sizeof spacing, "%.5g", c.projection == Projection::Orthographic ? c.pixel_spacing : c.fx);
        std::printf("%5d  %-12s  %11s  %-12s  %6d  %9zu  %7.1f%%  %s\n", v.view_index, to_string(c.projection), size,
                    spacing, v.layer_count(), v.sample_count(),
                    v.pixel_count() ? 100.0 * double(v.covered_pixel_count()) / double(v.pixel_count()) : 0.0,
                    v.name.c_str());
    }
    print_summary(set);
    return 0;
}

int run_preview(const PreviewArgs& a) {
    require_output_folder(a.output);
    if (!is_range_image_path(a.input) && is_poly_mesh_input_path(a.input)) {
        MeshPreviewOptions o;
        o.tile_size = a.tile_set ? a.tile : 480;
        o.views = a.views;
        write_mesh_preview_png(read_poly_mesh(a.input), a.output, o);
        std::printf("wrote %s\n", a.output.c_str());
        return 0;
    }
    const RangeImageSet set = read_range_images(a.input);
    PreviewOptions o;
    o.shading = a.shading == "depth" ? PreviewShading::Depth : PreviewShading::Normal;
    o.tile_size = a.tile;
    o.max_layers = a.layers;
    write_preview_png(set, a.output, o);
    std::printf("wrote %s\n", a.output.c_str());
    return 0;
}

// `rangequad check MESH [--json OUT.json] [--bem]`: exit 0 when the mesh is valid, 1 when it is not (the
// report says where), 2 when it cannot be read.
struct CheckArgs {
    std::string input;
    std::string json;
    bool bem = false;
    bool open = false;
    bool any_polygons = false;
    bool skip_self_intersections = false;
    size_t max_bem_faces = BemCheckOptions{}.max_capacitance_faces;
    std::string reference;
    double max_distance_percent = -1.0;  // < 0: report the distance only
    bool quiet = false;
};

CLI::App* add_check_command(CLI::App& app, CheckArgs& a) {
    CLI::App* cmd = app.add_subcommand(
        "check", "Validate a polygon mesh for boundary elements: topology, orientation, self-intersections, quality");
    cmd->add_option("mesh", a.input, "Mesh (.obj .ply .off .stl .msh)")->required();
    cmd->add_option("--json", a.json, "Also write the full report as JSON");
    cmd->add_flag("--bem", a.bem, "Also run the BEM readiness checks: solid angle, capacitance, element quality");
    cmd->add_flag("--open", a.open, "Boundaries are allowed (an open surface is meant)");
    cmd->add_flag("--any-polygons", a.any_polygons, "Faces other than quads are allowed");
    cmd->add_flag("--no-self-intersections", a.skip_self_intersections, "Skip the self-intersection test");
    cmd->add_option("--max-bem-faces", a.max_bem_faces,
                    "Largest face count for the capacitance's dense solve (default 5000)")
        ->check(CLI::Range(size_t(1), size_t(50000)));
    auto* ref = cmd->add_option("--reference", a.reference,
                                "Also measure the two-sided distance to this mesh (the true surface: .obj .ply .off .stl .msh), "
                                "sampled at vertices, edge midpoints and face centres of each mesh");
    cmd->add_option("--max-distance", a.max_distance_percent,
                    "With --reference: fail (exit 1) when the two-sided distance exceeds this, in percent of the "
                    "reference's bounding-box diagonal")
        ->check(kPositive)
        ->needs(ref);
    cmd->add_flag("-q,--quiet", a.quiet, "Print nothing but errors; the exit code says valid (0) or not (1)");
    return cmd;
}

std::string reference_distance_text(const ReferenceDistance& d, double max_percent) {
    const auto pct = [&](double x) { return 100.0 * x / d.diagonal; };
    char buf[512];
    std::snprintf(buf, sizeof buf,
                  "distance to the reference (%% of its diagonal %.4g):\n"
                  "  mesh to reference: max %.3f %%, p95 %.3f %%, mean %.3f %% (worst at %.4g %.4g %.4g)\n"
                  "  reference to mesh: max %.3f %%, p95 %.3f %%, mean %.3f %% (worst at %.4g %.4g %.4g)\n",
                  d.diagonal, pct(d.mesh_to_reference.max), pct(d.mesh_to_reference.p95), pct(d.mesh_to_reference.mean),
                  d.mesh_to_reference.worst.x(), d.mesh_to_reference.worst.y(), d.mesh_to_reference.worst.z(),
                  pct(d.reference_to_mesh.max), pct(d.reference_to_mesh.p95), pct(d.reference_to_mesh.mean),
                  d.reference_to_mesh.worst.x(), d.reference_to_mesh.worst.y(), d.reference_to_mesh.worst.z());
    std::string out = buf;
    if (max_percent >= 0.0) {
        const bool ok = pct(d.two_sided_max()) <= max_percent;
        std::snprintf(buf, sizeof buf, "  two-sided max %.3f %% %s the allowed %.3f %%\n", pct(d.two_sided_max()),
                      ok ? "within" : "EXCEEDS", max_percent);
        out += buf;
    }
    return out;
}

nlohmann::json reference_distance_json(const ReferenceDistance& d, double max_percent) {
    const auto side = [&](const SurfaceDistance& s) {
        return nlohmann::json{{"points", s.points},
                              {"max", s.max},
                              {"p95", s.p95},
                              {"mean", s.mean},
                              {"max_percent", 100.0 * s.max / d.diagonal},
                              {"worst", {s.worst.x(), s.worst.y(), s.worst.z()}}};
    };
    nlohmann::json j = {{"diagonal", d.diagonal},
                        {"mesh_to_reference", side(d.mesh_to_reference)},
                        {"reference_to_mesh", side(d.reference_to_mesh)},
                        {"two_sided_max_percent", 100.0 * d.two_sided_max() / d.diagonal}};
    if (max_percent >= 0.0) {
        j["max_distance_percent"] = max_percent;
        j["passed"] = 100.0 * d.two_sided_max() / d.diagonal <= max_percent;
    }
    return j;
}

int run_check(const CheckArgs& a) {
    if (!a.json.empty()) require_output_folder(a.json);
    const PolyMesh mesh = read_poly_mesh(a.input);
    MeshCheckOptions mo;
    mo.require_closed = !a.open;
    mo.require_pure_quad = !a.any_polygons;
    mo.find_self_intersections = !a.skip_self_intersections;
    const MeshReport report = check_mesh(mesh, mo);
    std::optional<BemReport> bem;
    if (a.bem) {
        BemCheckOptions bo;
        bo.max_capacitance_faces = a.max_bem_faces;
        bem = check_bem(mesh, report, bo);
    }
    const BemReport* bem_report = bem ? &*bem : nullptr;
    std::optional<ReferenceDistance> distance;
    if (!a.reference.empty()) distance = measure_reference_distance(mesh, a.reference);
    const bool distance_passed = !distance || a.max_distance_percent < 0.0 ||
                                 distance->two_sided_max() <= 0.01 * a.max_distance_percent * distance->diagonal;
    if (!a.quiet) {
        std::fputs(check_report_text(a.input, report, bem_report).c_str(), stdout);
        if (distance) std::fputs(reference_distance_text(*distance, a.max_distance_percent).c_str(), stdout);
    }
    if (!a.json.empty()) {
        std::string text = check_report_json(a.input, report, bem_report);
        if (distance) {
            nlohmann::json j = nlohmann::json::parse(text);
            j["reference_distance"] = reference_distance_json(*distance, a.max_distance_percent);
            text = j.dump(2) + "\n";
        }
        write_text_file(a.json, text);
        if (!a.quiet) std::printf("wrote %s\n", a.json.c_str());
    }
    return check_passed(report, bem_report) && distance_passed ? 0 : 1;
}

// `rangequad regress [SCENES...] [--fast] [--update] [--out DIR]`: every scene through the pipeline,
// compared with its stored expectations; exit 0 when all pass, 1 when any fails.
struct RegressArgs {
    std::vector<std::string> scenes;
    std::string out = "out/regress";
    bool fast = false;
    bool update = false;
    bool quiet = false;
    bool previews = false;
};

CLI::App* add_regress_command(CLI::App& app, RegressArgs& a) {
    CLI::App* cmd = app.add_subcommand(
        "regress", "Run scenes through the whole pipeline and compare with the expectations stored with them");
    cmd->add_option("scenes", a.scenes,
                    "Scene files, sidecars (NAME.regress.json) or folders of them (a folder: its scenes with expectations)")
        ->required();
    cmd->add_flag("--fast", a.fast, "Only the scenes marked \"fast\": true");
    cmd->add_flag("--update", a.update,
                  "Rewrite the stored expectations from the current results (after a deliberate change), showing the diff");
    cmd->add_option("--out", a.out, "Folder for the table (regress.json, regress.md) and the meshes (default out/regress)");
    cmd->add_flag("-q,--quiet", a.quiet, "Print only the table's failures and the summary");
    cmd->add_flag("--previews", a.previews, "Also a picture of each mesh (NAME.png beside it), shown in regress.md");
    return cmd;
}

int run_regress(const RegressArgs& a) {
    std::error_code ec;
    std::filesystem::create_directories(a.out, ec);
    if (!std::filesystem::is_directory(a.out, ec)) throw IoError(a.out + ": cannot create the output folder");
    const std::vector<RegressionScene> scenes = collect_regression_scenes(a.scenes, a.fast);
    if (scenes.empty())
        throw InputError(std::string("no scenes to run") + (a.fast ? " in the fast subset" : "") +
                         ": a folder's scenes need a \"regress\" block or a NAME.regress.json sidecar (scenes/README.md)");
    RegressionRunOptions ro;
    ro.output_folder = a.out;
    ro.previews = a.previews;
    const bool tty = isatty(fileno(stderr));
    size_t index = 0;
    if (tty && !a.quiet)
        ro.progress = [&](const std::string& name, const std::string& stage) {
            std::fprintf(stderr, "\r\033[K[%zu/%zu] %s: %s", index + 1, scenes.size(), name.c_str(), stage.c_str());
        };
    if (!a.quiet) std::fputs(regression_table_header().c_str(), stdout);
    std::vector<RegressionResult> results;
    for (; index < scenes.size(); ++index) {
        results.push_back(run_regression_scene(scenes[index], ro));
        if (tty && !a.quiet) std::fprintf(stderr, "\r\033[K");
        if (!a.quiet || !results.back().passed) std::fputs(regression_table_row(results.back()).c_str(), stdout);
        std::fflush(stdout);
    }
    const std::string json_path = (std::filesystem::path(a.out) / "regress.json").string();
    const std::string md_path = (std::filesystem::path(a.out) / "regress.md").string();
    write_text_file(json_path, regression_table_json(results));
    write_text_file(md_path, regression_table_markdown(results));
    size_t passed = 0;
    for (const auto& r : results) passed += r.passed;
    std::printf("%zu of %zu scenes pass; table: %s, %s\n", passed, results.size(), md_path.c_str(), json_path.c_str());
    if (!a.update) return passed == results.size() ? 0 : 1;

    bool all_updated = true;
    for (const auto& r : results) {
        if (!r.figures.ran) {
            std::printf("update: %s: left alone, its run failed (%s)\n", r.scene.name.c_str(), r.figures.error.c_str());
            all_updated = false;
            continue;
        }
        const ExpectationUpdate u = updated_expectations(r);
        if (!u.changed()) continue;
        std::printf("--- %s%s\n+++ %s /regress/expect\n", u.old_text.empty() ? "/dev/null" : u.file.c_str(),
                    u.old_text.empty() ? "" : " /regress/expect", u.file.c_str());
        for (const auto& line : u.diff) std::printf("%s\n", line.c_str());
        write_text_file(u.file, u.new_text);
    }
    return all_updated ? 0 : 1;
}

}  // namespace

int main(int argc, char** argv) {
    CLI::App app{"rangequad: implicit surfaces, CSG, level sets, meshes and range scans into watertight pure-quad meshes for boundary elements, through a global parametrization of range images"};
    app.require_subcommand(1);
    app.set_version_flag("--version", "rangequad 0.1.0");
    int threads = 0;
    app.add_option("--threads", threads, "Worker threads (default: all cores); results do not depend on it")
        ->check(CLI::Range(1, 1024));
    std::string log_path;
    app.add_option("--log", log_path,
                   "Write a JSON Lines log of the run (start, stages, rendering progress, end with the exit code and "
                   "any error) to this file, '-' for stderr; for scripts (works with -q)");

    RenderArgs ra;
    CLI::App* render = app.add_subcommand(
        "render", "Render a scene into range images: every hit along every ray, written as one OpenEXR file");
    add_input_options(render, ra.in);
    render->add_option("-o,--output", ra.output, "Output range image set (.exr)")->required();
    render->add_option("--points", ra.points, "Also write every hit as a PLY point cloud with normals");
    render->add_option("--preview", ra.preview, "Also write a PNG contact sheet");

    FieldArgs fa;
    CLI::App* field = app.add_subcommand(
        "field", "Range images, atlas (triangulation, overlaps) and cross-field with its singularities");
    add_input_options(field, fa.in);
    field->add_option("-o,--output", fa.output, "Write the field as a PLY of line segments and singular points");
    field->add_option("--stats", fa.stats, "Write statistics and singularities as JSON");
    field->add_option("--preview", fa.preview, "Write a PNG of the field drawn on the range images");
    field->add_flag("-v,--verbose", fa.verbose, "Print timings per stage");
    add_atlas_options(field, fa.atlas);

    ParamArgs pma;
    CLI::App* param = app.add_subcommand(
        "param", "Seamless global parametrization of the range images (mixed-integer Poisson over their overlaps)");
    add_input_options(param, pma.in);
    add_atlas_options(param, pma.atlas);
    add_quad_size_options(param, pma.quad_size, pma.quads);
    add_view_selection_option(param, pma.view_selection_angle);
    param->add_option("-o,--output", pma.output, "Write the range images with per-sample U, V channels (.exr)");
    param->add_option("--stats", pma.stats, "Write statistics (unknowns, integer variables, quality) as JSON");
    param->add_option("--omega", pma.omega, "Weight of the consistency penalty between overlapping images (default 300)")
        ->check(kPositive);
    param->add_flag("--relaxed", pma.relaxed, "Skip the integer rounding (diagnosis: the continuous solution)");
    param->add_flag("-v,--verbose", pma.verbose, "Print timings per stage");

    MeshArgs ma;
    CLI::App* mesh = app.add_subcommand(
        "mesh", "The whole job: a watertight, manifold, pure-quad mesh of the input (.obj, .ply, .msh)");
    add_input_options(mesh, ma.in);
    add_atlas_options(mesh, ma.atlas);
    add_quad_size_options(mesh, ma.quad_size, ma.quads);
    add_view_selection_option(mesh, ma.view_selection_angle);
    mesh->add_option("-o,--output", ma.output, "Output mesh: .obj, .ply, or .msh (Gmsh 4.1; --msh22 for 2.2)")->required();
    mesh->add_option("--stats", ma.stats, "Write statistics (stages, parametrization, quads, validity) as JSON");
    mesh->add_flag("--triangulate", ma.triangulate, "Split each quad along its shorter diagonal (solvers that take triangles only)");
    mesh->add_flag("--msh22", ma.msh22, "Write Gmsh MSH 2.2 instead of 4.1 (bempp-cl reads 2.2)");
    mesh->add_flag("--uv", ma.uv, "Write per-vertex parametric coordinates (OBJ vt, PLY u v)");
    mesh->add_flag("--keep-invalid", ma.keep_invalid, "Write the mesh even when it fails validation (exit code stays 1)");
    mesh->add_option("--min-coverage", ma.min_coverage,
                     "With --open: the fraction of the surface the range images see that the quads must cover, or the "
                     "mesh is invalid (a region dropped by the extraction is otherwise just one more boundary loop; "
                     "default " + std::to_string(PipelineOptions{}.min_open_coverage).substr(0, 4) + ", 0: no requirement)")
        ->check(CLI::Range(0.0, 1.0));
    mesh->add_flag("--no-repair", ma.no_repair, "Skip the repair of extraction's defects (small holes, odd faces) before the check");
    mesh->add_flag("-v,--verbose", ma.verbose, "Print timings per stage");
    mesh->add_option("--method", ma.method,
                     "auto (the parametrization's quads; voxel quads where those are not valid), param (those only), "
                     "voxel (voxel quads only: fast, grid-aligned)")
        ->check(CLI::IsMember({"auto", "param", "voxel"}));
    mesh->add_flag("--voxel-features", ma.voxel_features,
                   "voxel quads: put vertices beside sharp edges and corners onto them (CAD parts: closer to the "
                   "surface, somewhat worse corners along the edges; slower on mesh inputs)");
    mesh->add_option("--topology-refinement", ma.topology_refinement,
                     "voxel quads: where the voxel solid's topology differs from its sampling at twice the resolution, "
                     "refine the voxels up to this many times the quads (default 8; 1: never, keeping the count asked "
                     "for, with a warning when the topology may be wrong)")
        ->check(CLI::Range(1.0, 64.0));
    mesh->add_option("--max-param-samples", ma.max_param_samples,
                     "auto: above this many range-image samples, skip the parametrization (minutes of solve) for voxel "
                     "quads (default " + std::to_string(kDefaultMaxParamSamples) + "; 0: no limit); without --resolution, auto "
                     "renders at 3.3 pixels per quad edge instead of 4 when that keeps the samples within it");

    std::string info_input;
    bool info_json = false;
    CLI::App* info = app.add_subcommand("info", "Show the views, layers, resolutions and coverage of range images");
    info->add_option("input", info_input, "Range images (.exr, .pfm, list file or folder)")->required();
    info->add_flag("--json", info_json, "Print JSON instead of a table");

    PreviewArgs pa;
    CLI::App* preview = app.add_subcommand("preview", "Write a PNG: a contact sheet of range images (with a checkerboard of "
                                                          "their parametric coordinates where the files have them), or a "
                                                          "shaded picture of a mesh with its edges and irregular vertices");
    preview->add_option("input", pa.input, "Range images (.exr, .pfm, list file or folder) or a mesh (.obj .ply .off .stl .msh)")->required();
    preview->add_option("-o,--output", pa.output, "Output .png")->required();
    preview->add_option("--shading", pa.shading, "normal or depth")->check(CLI::IsMember({"normal", "depth"}));
    preview->add_option("--tile", pa.tile, "Tile size in pixels (default 160, meshes 480)")->check(CLI::Range(16, 4096))
        ->each([&](const std::string&) { pa.tile_set = true; });
    preview->add_option("--views", pa.views, "Meshes: directions drawn side by side (1-4, default 3)")->check(CLI::Range(1, 4));
    preview->add_option("--layers", pa.layers, "Layers shown per view (0: all)")->check(kNonNegative);

    CheckArgs ca;
    CLI::App* check = add_check_command(app, ca);

    RegressArgs rga;
    CLI::App* regress = add_regress_command(app, rga);

    try {
        app.parse(argc, argv);
    } catch (const CLI::CallForHelp& e) {
        return app.exit(e);
    } catch (const CLI::CallForAllHelp& e) {
        return app.exit(e);
    } catch (const CLI::CallForVersion& e) {
        return app.exit(e);
    } catch (const CLI::ParseError& e) {
        app.exit(e);  // prints the message and the usage
        return 2;
    }

    std::unique_ptr<tbb::global_control> limit;
    if (threads > 0) limit = std::make_unique<tbb::global_control>(tbb::global_control::max_allowed_parallelism, threads);
    // Runs the chosen command; every failure becomes a message and an exit code (2: the input or the files,
    // 1: the solve or an internal error).
    auto run = [&](std::string& error) -> int {
        auto fail = [&](int code, const std::string& kind, const char* what) {
            error = what;
            std::fprintf(stderr, "rangequad: %s: %s\n", kind.c_str(), what);
            return code;
        };
        try {
            if (!log_path.empty()) {
                run_log.open(log_path);
                run_log.write({{"event", "start"}, {"argv", std::vector<std::string>(argv, argv + argc)}});
            }
            if (*render) return run_render(ra);
            if (*field) return run_field(fa);
            if (*param) return run_param(pma);
            if (*mesh) return run_mesh(ma);
            if (*info) return run_info(info_input, info_json);
            if (*preview) return run_preview(pa);
            if (*check) return run_check(ca);
            if (*regress) return run_regress(rga);
        } catch (const InputError& e) {
            return fail(2, "error", e.what());
        } catch (const IoError& e) {
            return fail(2, "error", e.what());
        } catch (const SolverError& e) {
            return fail(1, "error", e.what());
        } catch (const std::bad_alloc&) {
            return fail(1, "internal error", "out of memory");
        } catch (const std::exception& e) {
            return fail(1, "internal error", e.what());
        }
        return 1;
    };
    std::string error;
    const int code = run(error);
    nlohmann::json end = {{"event", "end"}, {"exit", code}};
    if (!error.empty()) end["error"] = error;
    run_log.write(end);
    return code;
}
