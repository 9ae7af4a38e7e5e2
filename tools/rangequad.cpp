// rangequad command line: parses, calls the library, reports. Exit codes: 0 success, 2 bad input or usage,
// 1 internal failure.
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
#include "rangequad/core/error.h"
#include "rangequad/io/preview.h"
#include "rangequad/io/range_image_io.h"
#include "rangequad/scene/load_scene.h"

using namespace rangequad;

namespace {

struct RenderArgs {
    std::string input;
    std::string output;
    std::string points;
    std::string preview;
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
    bool quiet = false;
};

struct PreviewArgs {
    std::string input;
    std::string output;
    std::string shading = "normal";
    int tile = 160;
    int layers = 4;
};

void require_output_folder(const std::string& path) {
    const auto parent = std::filesystem::absolute(path).parent_path();
    std::error_code ec;
    if (!std::filesystem::is_directory(parent, ec)) throw IoError(path + ": the folder " + parent.string() + " does not exist");
}

void print_summary(const RangeImageSet& set) {
    size_t covered = 0, pixels = 0;
    for (const auto& v : set.views) covered += v.covered_pixel_count(), pixels += v.pixel_count();
    std::printf("%zu views, %zu range images (view x layer), %zu samples, %.1f%% of pixels covered\n", set.views.size(),
                set.range_image_count(), set.sample_count(), pixels ? 100.0 * double(covered) / double(pixels) : 0.0);
}

int run_render(const RenderArgs& a) {
    require_output_folder(a.output);
    if (!a.points.empty()) require_output_folder(a.points);
    if (!a.preview.empty()) require_output_folder(a.preview);
    RangeImageSet set;
    const auto start = std::chrono::steady_clock::now();
    if (!a.input.empty() && is_range_image_path(a.input)) {
        // Range images made elsewhere: read, normalise into our layout.
        set = read_range_images(a.input);
        if (!a.quiet) std::printf("read %s\n", a.input.c_str());
    } else {
        SceneLoadOptions lo;
        lo.vdb.grid_name = a.grid;
        lo.vdb.iso = a.iso;
        lo.vdb.inside = a.inside == "below" ? InsideSide::Below : a.inside == "above" ? InsideSide::Above : InsideSide::Auto;
        lo.mesh.trust_winding = a.trust_winding;
        lo.openscad.facets = a.openscad_facets;
        if (a.merge_tolerance) lo.mesh.merge_tolerance = *a.merge_tolerance;
        LoadedScene scene = load_scene(a.input, lo);
        AcquisitionOptions ao;
        if (scene.acquisition.views) ao.views = *scene.acquisition.views;
        if (scene.acquisition.resolution) ao.resolution = *scene.acquisition.resolution;
        if (scene.acquisition.margin) ao.margin = *scene.acquisition.margin;
        if (a.views) ao.views = *a.views;
        if (a.resolution) ao.resolution = *a.resolution;
        if (a.margin) ao.margin = *a.margin;
        ao.max_hits_per_pixel = a.max_hits;
        if (!a.quiet) std::printf("scene: %s\n", scene.source->description().c_str());
        if (!a.quiet && isatty(fileno(stderr))) {
            ao.progress = [](int done, int all) {
                std::fprintf(stderr, "\rrendering views %d/%d", done, all);
                if (done == all) std::fprintf(stderr, "\n");
            };
        }
        AcquisitionReport rep;
        set = acquire_range_images(*scene.source, ao, &rep);
        if (!a.quiet) {
            std::printf("%d views at %d px across, pixel spacing %.6g: %zu rays, %zu hits in %.2f s (%.2f M hits/s)\n",
                        ao.views, ao.resolution, rep.pixel_spacing, rep.rays, rep.hits, rep.seconds,
                        rep.seconds > 0 ? double(rep.hits) / rep.seconds * 1e-6 : 0.0);
            if (rep.unpaired_rays)
                std::printf("warning: %zu rays had hits that do not pair up into enter/leave (open or broken surface)\n",
                            rep.unpaired_rays);
            if (rep.dropped_hits) std::printf("note: %zu hits beyond --max-hits were dropped\n", rep.dropped_hits);
        }
    }
    write_range_images_exr(set, a.output);
    if (!a.points.empty()) write_points_ply(set, a.points);
    if (!a.preview.empty()) write_preview_png(set, a.preview);
    if (!a.quiet) {
        print_summary(set);
        std::printf("wrote %s", a.output.c_str());
        if (!a.points.empty()) std::printf(", %s", a.points.c_str());
        if (!a.preview.empty()) std::printf(", %s", a.preview.c_str());
        std::printf(" (%.2f s in all)\n",
                    std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count());
    }
    return 0;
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
    const RangeImageSet set = read_range_images(a.input);
    PreviewOptions o;
    o.shading = a.shading == "depth" ? PreviewShading::Depth : PreviewShading::Normal;
    o.tile_size = a.tile;
    o.max_layers = a.layers;
    write_preview_png(set, a.output, o);
    std::printf("wrote %s\n", a.output.c_str());
    return 0;
}

}  // namespace

int main(int argc, char** argv) {
    CLI::App app{"rangequad: scenes and range scans into range image sets (and, in later versions, quad meshes)"};
    app.require_subcommand(1);
    app.set_version_flag("--version", "rangequad 0.1.0");
    int threads = 0;
    app.add_option("--threads", threads, "Worker threads (default: all cores); results do not depend on it")
        ->check(CLI::Range(1, 1024));

    RenderArgs ra;
    CLI::App* render = app.add_subcommand(
        "render", "Render a scene into range images: every hit along every ray, written as one OpenEXR file");
    render->add_option("input", ra.input,
                       "Scene .json, .vdb grid, mesh (.obj .ply .stl .off), or range images (.exr .pfm, list, folder) "
                       "to convert; omitted: the built-in default scene");
    render->add_option("-o,--output", ra.output, "Output range image set (.exr)")->required();
    render->add_option("--views", ra.views, "Number of orthographic views (26: cube directions)")->check(CLI::Range(1, 10000));
    render->add_option("--resolution", ra.resolution, "Pixels across the longest side of the bounds (default 200)")
        ->check(CLI::Range(2, 16384));
    render->add_option("--margin", ra.margin, "Border around the bounds, relative to the longest side (default 0.05)")
        ->check(CLI::Range(0.0, 10.0));
    render->add_option("--max-hits", ra.max_hits, "Keep at most this many hits per pixel (0: all)")->check(CLI::NonNegativeNumber);
    render->add_option("--points", ra.points, "Also write every hit as a PLY point cloud with normals");
    render->add_option("--preview", ra.preview, "Also write a PNG contact sheet");
    render->add_option("--grid", ra.grid, ".vdb input: the grid's name (default: the first float grid)");
    render->add_option("--iso", ra.iso, ".vdb input: iso value of a scalar (non level set) grid");
    render->add_option("--inside", ra.inside, ".vdb input: which side of the iso value is inside")
        ->check(CLI::IsMember({"auto", "below", "above"}));
    render->add_flag("--openscad-facets", ra.openscad_facets,
                     ".csg/.scad input: OpenSCAD's polygons from $fn/$fa/$fs instead of the smooth surfaces");
    render->add_flag("--trust-winding", ra.trust_winding,
                     "Mesh input: orient hits by the faces' winding instead of by entering/leaving parity");
    render->add_option("--merge-tolerance", ra.merge_tolerance,
                       "Mesh input: hits closer than this (relative to the bounding-box diagonal) along a ray are one")
        ->check(CLI::Range(0.0, 0.01));
    render->add_flag("-q,--quiet", ra.quiet, "Print nothing but errors");

    std::string info_input;
    bool info_json = false;
    CLI::App* info = app.add_subcommand("info", "Show the views, layers, resolutions and coverage of range images");
    info->add_option("input", info_input, "Range images (.exr, .pfm, list file or folder)")->required();
    info->add_flag("--json", info_json, "Print JSON instead of a table");

    PreviewArgs pa;
    CLI::App* preview = app.add_subcommand("preview", "Write a PNG contact sheet of range images");
    preview->add_option("input", pa.input, "Range images (.exr, .pfm, list file or folder)")->required();
    preview->add_option("-o,--output", pa.output, "Output .png")->required();
    preview->add_option("--shading", pa.shading, "normal or depth")->check(CLI::IsMember({"normal", "depth"}));
    preview->add_option("--tile", pa.tile, "Tile size in pixels")->check(CLI::Range(16, 4096));
    preview->add_option("--layers", pa.layers, "Layers shown per view (0: all)")->check(CLI::NonNegativeNumber);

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
    try {
        if (*render) return run_render(ra);
        if (*info) return run_info(info_input, info_json);
        if (*preview) return run_preview(pa);
    } catch (const InputError& e) {
        std::fprintf(stderr, "rangequad: error: %s\n", e.what());
        return 2;
    } catch (const IoError& e) {
        std::fprintf(stderr, "rangequad: error: %s\n", e.what());
        return 2;
    } catch (const std::bad_alloc&) {
        std::fprintf(stderr, "rangequad: internal error: out of memory\n");
        return 1;
    } catch (const std::exception& e) {
        std::fprintf(stderr, "rangequad: internal error: %s\n", e.what());
        return 1;
    }
    return 1;
}
