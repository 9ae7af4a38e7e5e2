#pragma once
// Broken meshes as closed solids: the solid {w > 1/2} of the generalized winding number w of the triangles
// (see winding_number.h), sampled on a sparse grid and ray-cast as the 1/2 iso-surface of a scalar grid
// (make_scalar_grid_source in vdb_source.h), plus the mode switch between that and direct ray casting.
#include <memory>
#include <string>

#include "rangequad/core/triangle_mesh.h"
#include "rangequad/scene/mesh_analysis.h"
#include "rangequad/scene/mesh_source.h"
#include "rangequad/scene/winding_number.h"

namespace rangequad {

// What the grid stores (iso 1/2, inside above, in both cases).
enum class WindingField {
    // 1/2 + 1/2 sign(w - 1/2) clamp(d / (band_voxels * voxel), 1e-4, 1), d = distance to the nearest triangle: the
    // inside/outside of the winding number with the sub-voxel position of the triangles where they are, and
    // the w = 1/2 membrane (to within a voxel) across holes.
    SignedDistance,
    // w itself. Its jump at the triangles is smoothed by the trilinear interpolant: hits are within about half
    // a voxel of the triangles.
    WindingNumber,
};

struct WindingSourceOptions {
    // The acquisition resolution (pixels across the longest side of the bounds, AcquisitionOptions::
    // resolution). Voxel size = longest side of the mesh bounds / (resolution * voxels_per_pixel), so by
    // default one voxel is one pixel of the range images. Must be >= 2.
    int resolution = 200;
    double voxels_per_pixel = 1.0;  // must be in (0, 16]
    // Dense 8^3 blocks cover every voxel within band_voxels of a triangle; elsewhere w is sampled at the block
    // corners only, and a block becomes a constant tile (inside or outside) when its 8 corners all lie on one
    // side with |w - 1/2| >= 0.3, else it is sampled densely too (membranes across holes). Must be >= 1.
    double band_voxels = 3.0;
    WindingField field = WindingField::SignedDistance;
    WindingNumberOptions winding;
    // Run clean_for_winding (duplicates cancelled by winding, flipped faces reoriented) first.
    bool clean = true;
};

struct WindingGridStats {
    double voxel_size = 0;
    size_t dense_blocks = 0;      // 8^3 blocks sampled at every voxel
    size_t inside_tiles = 0;      // constant blocks inside the solid
    size_t voxel_samples = 0;     // w evaluations at voxels
    size_t corner_samples = 0;    // w evaluations at block corners
    size_t bytes = 0;             // approximate memory of the samples handed to the grid
    double seconds_bvh = 0, seconds_samples = 0, seconds_grid = 0;
};

// The winding-number solid of `mesh` as a scene source. With the SignedDistance field it has a distance
// (has_distance): the grid's signed distance, and closest points on the input triangles wherever they bound
// the solid (the grid's iso-surface across holes and at fins), so output vertices snap onto the mesh's own
// faces. The grid spans the mesh bounds plus a block and the
// band; outside it the solid is empty (w of a bounded mesh tends to 0; an open surface that encloses less
// than half the solid angle of any point beyond its bounds, i.e. any sensible one, has w < 1/2 there).
// `name` (a file) appears in messages and in description(). Throws InputError (naming `name`) for an empty
// mesh, an index out of range, a coordinate that is not finite, options out of range, a mesh whose solid is
// empty (w <= 1/2 everywhere sampled: an open sheet; use direct ray casting), or more than 2^31 samples.
std::unique_ptr<SceneSource> make_winding_source(const TriangleMesh& mesh, const WindingSourceOptions& options = {},
                                                 const std::string& name = "mesh", WindingGridStats* stats = nullptr);

enum class RepairMode {
    Auto,     // winding number unless analyze_mesh finds a clean closed manifold (then direct ray casting)
    Winding,  // always the winding-number solid
    None,     // always direct ray casting (parity-oriented hits, MeshSourceOptions)
};

struct MeshRepairOptions {
    RepairMode mode = RepairMode::Auto;
    // The surface is meant to stay open (a scan cut at the neck, a vessel with open ends, a terrain): no solid
    // is formed, whatever `mode` says. The mesh is cleaned (clean_for_winding) so its faces agree in winding,
    // then ray-cast directly with hits oriented by that winding (trust_winding): range images then hold the
    // surface's hits with normals to its front side, which do not pair up into enter/leave (the unpaired-ray
    // count reports how many rays saw it an odd number of times); later stages keep its boundary.
    bool open = false;
    // Auto only: a mesh that is not a clean closed manifold is taken as open too when the winding number is
    // undecided (undecided_winding_fraction) beside more than this fraction of its area: a terrain or a
    // one-sided scan bounds no solid, and {w > 1/2} would be slabs and shreds of it. Holes small against the
    // mesh leave it far below (the shared bull with six holes: 0.005); >= 1 never.
    double open_when_undecided = 0.5;
    WindingSourceOptions winding;
};

struct RepairedMesh {
    std::unique_ptr<SceneSource> source;
    MeshAnalysis analysis;
    bool winding = false;  // the winding-number solid was built
    // Ray-cast as an open surface: asked for (MeshRepairOptions::open) or found (open_when_undecided).
    bool open = false;
    double undecided_winding = -1.0;  // undecided_winding_fraction when measured, else -1
    // "repair: winding number (42 boundary edges, 13 non-manifold edges, 3 duplicated faces)",
    // "repair: none needed (closed manifold)", "repair: none (--repair none; ...)", "open surface: ...", "open surface found: ...".
    std::string summary;
};

// analyze_mesh, then the source the options ask for. Throws what make_mesh_source / make_winding_source throw.
RepairedMesh make_repaired_mesh_source(TriangleMesh mesh, const MeshRepairOptions& repair,
                                       const MeshSourceOptions& mesh_options = {}, const std::string& name = "mesh");

}  // namespace rangequad
