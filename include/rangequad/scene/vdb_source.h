#pragma once
// OpenVDB grids as a scene source: FloatGrid level sets (signed distance, negative inside) and scalar grids
// that are not distances (CT and density volumes, fog volumes) at an iso value. OpenVDB headers stay inside
// src/scene/vdb_source.cpp.
#include <functional>
#include <memory>
#include <optional>
#include <string>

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

// Throws InputError (no float grid, no grid of that name, a scalar grid with no iso value, an iso value the
// grid never crosses) or IoError (missing or unreadable file), naming the file.
std::unique_ptr<SceneSource> load_vdb_source(const std::string& path, const VdbSourceOptions& options = {});

// Samples `signed_distance` over `bounds` on a grid of `voxel_size` and writes it as an OpenVDB FloatGrid of
// class level set (narrow band of `half_width_voxels` voxels each side, background = half width in world
// units) named `grid_name`. Atomic. Used to build .vdb scenes from analytic ones.
void write_level_set_vdb(const std::function<double(const Vec3&)>& signed_distance, const Box3& bounds,
                         double voxel_size, const std::string& path, const std::string& grid_name = "surface",
                         double half_width_voxels = 3.0);

}  // namespace rangequad
