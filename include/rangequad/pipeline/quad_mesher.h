#pragma once
// The product's main job with its safety net: the paper's quads (parametrization, extraction) where they come
// out valid, voxel quads (voxel_quads.h) where they do not, so a closed input always gives a closed,
// manifold pure-quad mesh, and the result says which method made it and why.
#include <optional>
#include <string>

#include "rangequad/pipeline/pipeline.h"
#include "rangequad/quad/voxel_quads.h"

namespace rangequad {

enum class MeshMethod {
    Auto,             // the parametrization; voxel quads when its mesh is invalid or its solve fails
    Parametrization,  // the parametrization only (the mesh may be invalid: see the report)
    Voxel,            // voxel quads only (fast; quads follow the grid, not a cross-field)
};
// "auto", "param", "voxel"; throws InputError for anything else.
MeshMethod parse_mesh_method(const std::string& name);
const char* to_string(MeshMethod m);

struct QuadMeshResult {
    PolyMesh mesh;
    MeshReport report;                 // check_mesh of mesh
    MeshMethod method_used = MeshMethod::Parametrization;
    std::string fallback_reason;       // why Auto fell back to voxel quads (empty otherwise)
    std::optional<MeshedAtlas> param;  // the parametrization's run, when one was made (even if not used)
    VoxelQuadStats voxel;              // when voxel quads were made
    double quad_size = 0.0;            // target edge length used
    double seconds_voxel = 0.0, seconds_check = 0.0;
};

// Voxel quads are sized to the parametrization's quad size (or, without one, to the options' quad size or
// count over the range images' surface area): voxel = 1.16 x quad size gives about the same count on
// curved surfaces (more on flat, axis-aligned parts).
// Throws what the stages throw; in Auto mode a SolverError of the parametrization, or a ResolutionError (the
// quad count asks for quads finer than the range images resolve; not when a quad size is given), is caught
// and reported as the fallback reason instead. When options.check.require_closed is false (an open surface
// is meant, --open) there is no fallback: voxel quads bound closed solids, so the parametrization's mesh is
// returned whatever its validity, its errors are thrown, and MeshMethod::Voxel is refused (InputError).
QuadMeshResult mesh_quads(const RangeImageSet& set, const SceneSource* surface, const PipelineOptions& options,
                          MeshMethod method = MeshMethod::Auto);

}  // namespace rangequad
