// run_regression_scene: one scene through the whole pipeline, as `rangequad mesh` runs it, then its figures.
#include <algorithm>
#include <chrono>
#include <filesystem>

#include "rangequad/acquire/acquire.h"
#include "rangequad/acquire/scan_defects.h"
#include "rangequad/core/error.h"
#include "rangequad/io/poly_mesh_io.h"
#include "rangequad/io/range_image_io.h"
#include "rangequad/pipeline/mesh_distance.h"
#include "rangequad/pipeline/pipeline.h"
#include "rangequad/pipeline/quad_mesher.h"
#include "rangequad/pipeline/regression.h"
#include "rangequad/io/mesh_preview.h"
#include "rangequad/scene/load_scene.h"

namespace rangequad {
namespace {

std::string file_safe(const std::string& name) {
    std::string out;
    for (char c : name) out += (std::isalnum((unsigned char)c) || c == '-' || c == '_' || c == '.') ? c : '_';
    return out.empty() ? std::string("scene") : out;
}

SceneLoadOptions load_options(const RegressionParameters& p, int resolution) {
    SceneLoadOptions lo;
    lo.vdb.grid_name = p.grid;
    lo.vdb.iso = p.iso;
    lo.repair.mode = p.repair == "winding" ? RepairMode::Winding : p.repair == "none" ? RepairMode::None : RepairMode::Auto;
    lo.repair.winding.resolution = resolution;  // one voxel per pixel, as the CLI does
    return lo;
}

void measure_distance(const PolyMesh& mesh, const SceneSource* source, const RegressionSpec& spec, RegressionFigures& f) {
    if (mesh.face_count() == 0) {
        f.distance_note = "no faces";
        return;
    }
    std::unique_ptr<SceneSource> reference;
    const SceneSource* surface = nullptr;
    if (!spec.reference.empty()) {
        SceneLoadOptions lo;
        lo.repair.mode = RepairMode::None;  // the reference's own triangles are the truth
        reference = load_scene(spec.reference, lo).source;
        surface = reference.get();
        f.distance_note = "to " + spec.reference;
    } else if (source && source->has_distance()) {
        surface = source;
        f.distance_note = "to the source";
    }
    if (!surface || !surface->has_distance()) {
        f.distance_note = "not measurable: the source has no distance (give the spec a \"reference\" mesh)";
        return;
    }
    const SurfaceDistance d = mesh_to_surface_distance(mesh, *surface);
    f.max_distance = d.max;
    f.mean_distance = d.mean;
}

}  // namespace

RegressionResult run_regression_scene(const RegressionScene& scene, const RegressionRunOptions& options) {
    RegressionResult r;
    r.scene = scene;
    RegressionFigures& f = r.figures;
    const RegressionParameters& p = scene.spec.parameters;
    f.quads_target = p.quads;
    auto stage = [&](const std::string& name) {
        if (options.progress) options.progress(scene.name, name);
    };
    const auto start = std::chrono::steady_clock::now();
    if (!scene.error.empty()) {
        f.error = scene.error;
    } else {
        try {
            RangeImageSet set;
            std::unique_ptr<SceneSource> source;
            stage("render");
            if (is_range_image_path(scene.input)) {
                set = read_range_images(scene.input);
            } else {
                // Spec parameters over the scene's own settings over `rangequad mesh`'s defaults.
                LoadedScene loaded = load_scene(scene.input, load_options(p, p.resolution.value_or(AcquisitionOptions{}.resolution)));
                AcquisitionOptions ao;
                apply_acquisition_settings(loaded.acquisition, ao);
                apply_acquisition_settings({p.views, p.resolution, p.margin}, ao);
                if (!p.resolution && !loaded.acquisition.resolution) {  // as `rangequad mesh` chooses it
                    const bool auto_method = parse_mesh_method(p.method) == MeshMethod::Auto;
                    ao.resolution = resolution_for_mesh(*loaded.source, ao, p.quad_size.value_or(0.0),
                                                        p.quads.value_or(kDefaultTargetQuads),
                                                        auto_method ? p.max_param_samples.value_or(kDefaultMaxParamSamples) : 0)
                                        .quads.resolution;
                }
                f.views = ao.views;
                f.resolution = ao.resolution;
                set = acquire_range_images(*loaded.source, ao);
                source = std::move(loaded.source);
            }
            const bool simulated_scan = p.depth_noise > 0.0 || p.views_from.has_value();
            if (simulated_scan) {
                ScanDefectOptions so;
                so.depth_noise = p.depth_noise;
                so.seed = p.noise_seed;
                so.views_from = p.views_from;
                so.views_within_deg = p.views_within_deg;
                set = simulate_scan_defects(std::move(set), so);
            }
            if (f.views == 0) f.views = int(set.views.size());
            PipelineOptions po;
            po.param.quad_size = p.quad_size.value_or(0.0);
            po.param.target_quads = p.quads.value_or(0.0);
            po.check.require_closed = scene.spec.expect.closed;
            po.progress = stage;
            const MeshMethod method = parse_mesh_method(p.method);
            if (method == MeshMethod::Auto) po.max_param_samples = p.max_param_samples.value_or(kDefaultMaxParamSamples);
            // A simulated scan is meshed as a real one would be, from its range images alone (positions not
            // snapped onto the true surface, which a scanner does not have); the distance still uses it.
            const QuadMeshResult m = mesh_quads(set, simulated_scan ? nullptr : source.get(), po, method);
            const MeshReport& rep = m.report;
            f.ran = true;
            f.method = to_string(m.method_used);
            f.fallback_reason = m.fallback_reason;
            f.quad_size = m.quad_size;
            f.valid = rep.validity.valid;
            f.validity = validity_summary(rep);
            f.faces = rep.faces;
            auto q = rep.faces_by_size.find(4);
            f.quads = q == rep.faces_by_size.end() ? 0 : q->second;
            f.vertices = rep.vertices;
            f.components = rep.components.size();
            for (const auto& c : rep.components) f.genus.push_back(c.genus);
            std::sort(f.genus.begin(), f.genus.end());
            f.singular_vertices = rep.irregular_vertices;
            f.boundary_loops = rep.boundary_loops;
            f.min_corner_deg = rep.quad_corner_angles_deg.min;
            f.max_corner_deg = rep.quad_corner_angles_deg.max;
            f.good_corner_fraction = rep.good_corner_fraction;
            stage("distance");
            measure_distance(m.mesh, source.get(), scene.spec, f);
            if (!options.output_folder.empty()) {
                const std::string path = (std::filesystem::path(options.output_folder) / (file_safe(scene.name) + ".obj")).string();
                write_poly_mesh(m.mesh, path);
                f.mesh_path = path;
                if (options.previews && m.mesh.face_count() > 0) {
                    const std::string picture = (std::filesystem::path(options.output_folder) / (file_safe(scene.name) + ".png")).string();
                    MeshPreviewOptions po;
                    po.tile_size = 320;
                    po.views = 2;
                    write_mesh_preview_png(m.mesh, picture, po);
                    f.preview_path = picture;
                }
            }
        } catch (const std::bad_alloc&) {
            f.error = "out of memory";
        } catch (const std::exception& e) {
            f.error = e.what();
        }
    }
    f.seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
    r.checks = compare_with_expectations(f, scene.spec);
    r.passed = std::all_of(r.checks.begin(), r.checks.end(), [](const RegressionCheck& c) { return c.passed; });
    return r;
}

}  // namespace rangequad
