#include "rangequad/pipeline/quad_mesher.h"

#include <chrono>
#include <cmath>

#include "rangequad/acquire/acquire.h"
#include "rangequad/core/error.h"

namespace rangequad {

namespace {

double seconds_since(std::chrono::steady_clock::time_point t) {
    return std::chrono::duration<double>(std::chrono::steady_clock::now() - t).count();
}

// The staircase of cubes has about 1.5 x area / voxel^2 faces, and the valence fixes' diagonal collapses take
// up to a tenth of them away on curved surfaces: this ratio gives about the quad size's count there (flat,
// axis-aligned parts lose none and get up to a fifth more).
constexpr double kVoxelPerQuadSize = 1.16;

}  // namespace

MeshMethod parse_mesh_method(const std::string& name) {
    if (name == "auto") return MeshMethod::Auto;
    if (name == "param") return MeshMethod::Parametrization;
    if (name == "voxel") return MeshMethod::Voxel;
    throw InputError("unknown mesh method '" + name + "': use auto, param or voxel");
}

const char* to_string(MeshMethod m) {
    switch (m) {
        case MeshMethod::Auto: return "auto";
        case MeshMethod::Parametrization: return "param";
        case MeshMethod::Voxel: return "voxel";
    }
    return "?";
}

QuadMeshResult mesh_quads(const RangeImageSet& set, const SceneSource* surface, const PipelineOptions& options,
                          MeshMethod method) {
    QuadMeshResult out;
    // An open surface is meant (boundaries allowed): voxel quads would close it into a solid.
    const bool open_surface = !options.check.require_closed;
    if (open_surface && method == MeshMethod::Voxel)
        throw InputError("voxel quads bound closed solids only: an open surface (--open) is meshed by the "
                         "parametrization (--method auto or param)");
    if (method != MeshMethod::Voxel) {
        try {
            out.param = mesh_range_images(set, surface, options);
            out.quad_size = out.param->parametrized.param.quad_size;
            if (out.param->report.validity.valid || method == MeshMethod::Parametrization || open_surface) {
                out.mesh = out.param->quads.mesh;
                out.report = out.param->report;
                out.method_used = MeshMethod::Parametrization;
                out.seconds_check = out.param->seconds_check;
                return out;
            }
            out.fallback_reason = "the parametrization's quads are not valid (" + validity_summary(out.param->report) + ")";
        } catch (const SolverError& e) {
            if (method == MeshMethod::Parametrization) throw;
            if (open_surface)
                throw SolverError(std::string(e.what()) + "; an open surface has no voxel-quad fallback (voxel quads "
                                  "bound closed solids only)");
            out.fallback_reason = std::string("the parametrization failed (") + e.what() + ")";
        } catch (const ResolutionError& e) {
            // A quad count finer than the pixels (a large scene of small parts at the clamped automatic
            // resolution): voxels of that size still resolve it. An explicit quad size stays refused.
            if (method == MeshMethod::Parametrization || options.param.quad_size > 0.0 || open_surface) throw;
            out.fallback_reason = std::string("the parametrization cannot resolve these quads (") + e.what() + ")";
        }
    }
    if (!(out.quad_size > 0.0)) {
        out.quad_size = options.param.quad_size;
        if (!(out.quad_size > 0.0)) {
            const double area = estimate_surface_area(set);
            const double count = options.param.target_quads > 0.0 ? options.param.target_quads : ParamOptions{}.target_quads;
            if (!(area > 0.0)) throw InputError("voxel quads: the range images saw no surface");
            out.quad_size = std::sqrt(area / count);
        }
    }
    if (options.progress) options.progress("voxel quads");
    const auto t = std::chrono::steady_clock::now();
    VoxelQuadOptions vo = options.voxel;
    vo.voxel_size = kVoxelPerQuadSize * out.quad_size;
    vo.snap_to_surface = options.quads.snap_to_surface;
    try {
        out.mesh = voxel_quad_mesh(set, surface, vo, &out.voxel);
    } catch (const InputError& e) {
        if (out.fallback_reason.empty()) throw;
        // Range images that bound no solid (one scan, a terrain, with no distance to tell inside from outside
        // and no orthographic views whose hits' parity would): say what to do.
        bool orthographic = false;
        for (const RangeView& view : set.views) orthographic = orthographic || view.camera.projection == Projection::Orthographic;
        const bool no_inside_test = !(surface && surface->has_distance()) && !orthographic;
        throw InputError(std::string(e.what()) + "; the fallback was needed because " + out.fallback_reason +
                         (no_inside_test ? ": if the surface is meant to stay open (a single scan, a terrain), use --open" : ""));
    }
    out.method_used = MeshMethod::Voxel;
    out.seconds_voxel = seconds_since(t);
    if (options.progress) options.progress("check");
    const auto tc = std::chrono::steady_clock::now();
    out.report = check_mesh(out.mesh, options.check);
    out.seconds_check = seconds_since(tc);
    return out;
}

}  // namespace rangequad
