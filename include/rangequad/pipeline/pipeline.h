#pragma once
// The pipeline from range images to a parametrization (and, with quad extraction, to a quad mesh): one
// timed call per stage, so the CLI and scripts run the same thing.
#include <functional>
#include <string>

#include "rangequad/acquire/range_image_decimation.h"
#include "rangequad/acquire/scan_smoothing.h"
#include "rangequad/atlas/atlas.h"
#include "rangequad/core/range_image.h"
#include "rangequad/field/atlas_field.h"
#include "rangequad/param/parametrization.h"
#include "rangequad/quad/mesh_check.h"
#include "rangequad/quad/quad_extraction.h"
#include "rangequad/quad/quad_mesh_repair.h"
#include "rangequad/quad/surface_coverage.h"
#include "rangequad/quad/voxel_quads.h"
#include "rangequad/scene/scene_source.h"

namespace rangequad {

// The quad count the parametrization aims at when none is given (ParamOptions::target_quads = 0 means this).
constexpr double kDefaultTargetQuads = 3000.0;

struct PipelineOptions {
    // Range images without normals (scans) whose noise is large against their pixel spacing are smoothed by
    // local plane fits before the atlas (scan_smoothing.h); exact ones are left alone.
    bool smooth_scans = true;
    ScanSmoothingOptions scan_smoothing;
    // Range images with far more pixels per quad edge than needed are thinned (range_image_decimation.h).
    bool decimate = true;
    DecimationOptions decimation;
    AtlasOptions atlas;
    AtlasFieldOptions field;
    ParamOptions param;
    QuadExtractionOptions quads;
    // Repair what extraction leaves (small holes, odd faces, non-manifold spots) before the check.
    bool repair = true;
    QuadRepairOptions repair_options;
    MeshCheckOptions check;
    // The quads are measured against the surface the range images see (surface_coverage.h). To the check, a
    // region the extraction dropped is just one more boundary loop, which an open surface (check.require_closed
    // false) is allowed: such a mesh covering less than this fraction is invalid (validity.covers_seen_surface,
    // and a problem "uncovered_region" per large uncovered region). Closed meshes are measured and reported
    // only. In [0, 1]; 0 requires nothing (the coverage is still measured).
    double min_open_coverage = 0.9;
    SurfaceCoverageOptions coverage;
    // Voxel quads (mesh_quads): everything but voxel_size, which follows the quad size, and snap_to_surface,
    // which follows quads.snap_to_surface.
    VoxelQuadOptions voxel;
    // Above this many range-image samples (hits; the atlas makes somewhat fewer triangles) the
    // parametrization is not attempted (SolverError before the atlas): its solve grows faster than linearly
    // (see README, Performance) and would run for many minutes. 0 = no limit. mesh_quads in Auto mode then
    // makes voxel quads instead.
    size_t max_param_samples = 0;
    // Called from the calling thread before each stage with its name ("atlas", "field", "param", ...).
    std::function<void(const std::string&)> progress;
    // Called from the calling thread within a stage that takes a while: (step, done, all). The atlas's and
    // the field's steps as they start ("atlas: overlaps", 0, 0), and the parametrization's rounding after
    // each round ("rounding", integers rounded so far, all of them).
    std::function<void(const std::string&, size_t, size_t)> step_progress;
};

// Why the parametrization is not attempted (more range-image samples than `budget`,
// PipelineOptions::max_param_samples), with what to do about it; `samples_text` says how many ("have 640000
// samples"): "the range images <samples_text>, above the <budget> the parametrization takes ...".
std::string over_sample_budget(const std::string& samples_text, size_t budget);

struct StageSeconds {
    double atlas = 0.0, field = 0.0, param = 0.0, quads = 0.0;
};

struct ParametrizedAtlas {
    ScanSmoothingReport scan_smoothing;  // per view: the plane radius (0: had normals)
    DecimationReport decimation;         // per view: the factor (1: kept); empty when not looked at
    Atlas atlas;
    AtlasField field;
    Parametrization param;
    StageSeconds seconds;
};

// Atlas, cross-field and parametrization of `set`. Throws what the stages throw (InputError for bad
// options or an unusable quad size, SolverError when the solve fails).
ParametrizedAtlas parametrize_range_images(const RangeImageSet& set, const PipelineOptions& options = {});

struct MeshedAtlas {
    // A set far from the origin is meshed moved by -origin_shift (origin_shift.h): `parametrized` is in that
    // frame; the quads are moved back. Zero otherwise.
    Vec3 origin_shift = Vec3::Zero();
    ParametrizedAtlas parametrized;
    QuadExtraction quads;  // quads.mesh repaired when options.repair; quads.stats are extraction's own
    QuadRepairReport repair;  // all zero without options.repair
    MeshReport report;    // check_mesh of quads.mesh with options.check, and the coverage requirement
    SurfaceCoverage coverage;  // of the seen surface by quads.mesh
    double seconds_repair = 0.0, seconds_check = 0.0;
};

// The whole job: parametrize, extract the quads (snapped onto `surface` when given), repair, validate (check_mesh,
// and for an open surface the coverage, see PipelineOptions::min_open_coverage). The mesh is returned whether
// or not it is valid; the caller decides what to write. Throws InputError for min_open_coverage outside [0, 1].
MeshedAtlas mesh_range_images(const RangeImageSet& set, const SceneSource* surface, const PipelineOptions& options = {});

}  // namespace rangequad
