#pragma once
// OpenVDB grids as a scene source: FloatGrid level sets (signed distance, negative inside) and scalar grids
// that are not distances (CT and density volumes, fog volumes) at an iso value. OpenVDB headers stay inside
// src/scene/vdb_source.cpp.
#include <array>
#include <cstdint>
#include <functional>
#include <memory>
#include <optional>
#include <string>
#include <vector>

#include "rangequad/core/geometry.h"
#include "rangequad/scene/scene_source.h"

namespace rangequad {

enum class InsideSide {
    Auto,   // level sets: below; other grids: the grid's metadata if it says, else above (densities)
    Below,  // values below the iso value are inside
    Above,  // values above the iso value are inside
};

struct VdbSourceOptions {
    std::string grid_name;      // empty: the first FloatGrid in the file
    std::optional<double> iso;  // level sets: default 0; other grids: required unless the metadata gives it
    InsideSide inside = InsideSide::Auto;
};

// Loads one FloatGrid (options.grid_name, else the first FloatGrid in the file) as a scene source whose surface
// is the iso surface of the grid's trilinear interpolant (index space, voxel values at integer coordinates).
//
// Iso value: options.iso; else 0 for level sets; else float/double/int/string grid (then file) metadata named
// "isovalue", "iso_value", "iso", "isolevel" or "iso_level" (case and '_'/'-'/' ' ignored).
// Inside side: options.inside; else Below for level sets; else a string metadata "inside" (or "inside_side")
// that says "value > isovalue" / "above" (Above) or "value < isovalue" / "below" (Below); else Above.
// The grid's transform must be linear (any affine map, non-uniform voxels included); frustum maps are refused.
//
// The source (SceneSource contract, thread-safe; the grid is read-only and every query uses its own accessors):
// - intersect_all: every sign change of f = value - iso along the ray. The ray is walked cell by cell (cells
//   between 8 voxel centres) through the leaf nodes and active tiles it crosses; in each cell f is a cubic in t,
//   split at its extrema and every bracketed root refined to ~1e-6 voxel, so thin features and double crossings
//   inside one cell are found, and a crossing exactly on a sample or cell face is reported once. Inactive
//   regions between leaves are assumed to hold one sign (true for a valid level set or a pruned density grid);
//   a sign change across such a gap is still found, an even number of changes inside a gap is not.
//   Normals: gradient of the trilinearly interpolated central differences, mapped to world space by the
//   inverse-transpose of the transform, out of the solid. At grazing hits where that smoothed normal disagrees
//   with the crossing direction it is mirrored across the plane normal to the ray, so hits always alternate.
// - has_distance(): true for level sets only. signed_distance is the interpolated (value - iso), negated for
//   inside=Above; beyond the narrow band it is +-background (a bound, not the distance). closest_point
//   projects by Newton steps; from beyond the narrow band it starts at the nearest surface voxel (a linear scan,
//   slow, exact to about a voxel).
// - bounds(): level sets: the world box of the active voxels. Other grids: the world box of the voxels on the
//   inside side, expanded by one voxel (the whole tree's box if the background itself is inside).
//
// Throws InputError (no float grid, no grid of that name, a scalar grid with no iso value, an iso value the
// grid never crosses, a frustum transform, unintelligible "inside" metadata) or IoError (missing or unreadable
// file), naming the file.
std::unique_ptr<SceneSource> load_vdb_source(const std::string& path, const VdbSourceOptions& options = {});

// A scalar grid built in memory (a sampled winding number, say), handed over as dense blocks of
// kBlockDim^3 voxels plus constant tiles of the same size; everything else holds `background`.
struct ScalarGridBlocks {
    static constexpr int kBlockDim = 8;  // OpenVDB's FloatTree leaf size
    struct Block {
        std::array<int32_t, 3> origin{};  // index of the block's first voxel; each a multiple of kBlockDim
        std::vector<float> values;         // kBlockDim^3 values, value of (x, y, z) at ((x * 8) + y) * 8 + z
    };
    struct Tile {
        std::array<int32_t, 3> origin{};  // as Block::origin
        float value = 0.0f;
    };
    double voxel_size = 1.0;       // world = origin + voxel_size * index
    Vec3 origin = Vec3::Zero();
    float background = 0.0f;
    std::vector<Block> blocks;     // block voxels are active; a block wins over a tile at the same origin
    std::vector<Tile> tiles;       // inactive constant regions (each one leaf's worth)
    double iso = 0.5;
    InsideSide inside = InsideSide::Above;  // Above or Below (Auto means Above)
    // When > 0, distance_scale x (value - iso), negated on the inside, is a signed distance in world units
    // (near the surface; a bound farther away): the source then has_distance() like a level set. 0: the
    // values are no distance.
    double distance_scale = 0.0;
    std::string description;       // description() of the source; empty: the vdb source's own
};

// The source of load_vdb_source (scalar grid, same ray casting, same contract; a distance when
// grid.distance_scale > 0) over a grid built from `grid`; `name` stands for the file in messages. Throws
// InputError (naming `name`) for a voxel size that is not positive, a negative distance scale, a block origin that is not a multiple of kBlockDim, a block without kBlockDim^3 values, a
// value that is not finite, or an iso value the grid never crosses.
std::unique_ptr<SceneSource> make_scalar_grid_source(const ScalarGridBlocks& grid, const std::string& name);

// Samples `signed_distance` over `bounds` on a grid of `voxel_size` and writes it as an OpenVDB FloatGrid of
// class level set (narrow band of `half_width_voxels` voxels each side, background = half width in world
// units) named `grid_name`. Atomic. Used to build .vdb scenes from analytic ones.
// Samples densely (in parallel) at voxel centres index * voxel_size over `bounds` grown by half_width + 1 voxels;
// everything outside that box is outside (+background), so `bounds` must contain the solid. Voxels with
// |distance| < half width are active, the rest become inactive +-background tiles (pruned level set).
// Throws InputError (voxel_size or half_width_voxels not positive, empty bounds, more than 2^31 samples, a
// NaN distance) or IoError (cannot write), naming the function or the file.
void write_level_set_vdb(const std::function<double(const Vec3&)>& signed_distance, const Box3& bounds,
                         double voxel_size, const std::string& path, const std::string& grid_name = "surface",
                         double half_width_voxels = 3.0);

}  // namespace rangequad
