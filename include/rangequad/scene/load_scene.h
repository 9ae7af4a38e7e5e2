#pragma once
// Opening any scene input by its kind: a JSON scene file, an OpenVDB grid, a triangle mesh.
#include <memory>
#include <string>

#include "rangequad/scene/csg_source.h"
#include "rangequad/scene/mesh_source.h"
#include "rangequad/scene/openscad.h"
#include "rangequad/scene/scene_file.h"
#include "rangequad/scene/vdb_source.h"
#include "rangequad/scene/winding_source.h"

namespace rangequad {

enum class SceneKind { SceneFile, Vdb, Mesh, OpenScadCsg, OpenScad, Unknown };

// By extension: .json, .vdb, .obj/.ply/.stl/.off, .csg, .scad (any case).
SceneKind scene_kind_of(const std::string& path);

struct SceneLoadOptions {
    VdbSourceOptions vdb;
    MeshSourceOptions mesh;
    CsgSourceOptions csg;
    OpenScadOptions openscad;
    // Meshes: direct ray casting or the winding-number solid (default: auto; see winding_source.h).
    MeshRepairOptions repair;
};

struct LoadedScene {
    std::unique_ptr<SceneSource> source;
    SceneAcquisitionSettings acquisition;  // only scene files carry settings
    std::string name;
    std::string repair_summary;  // meshes: what analyze_mesh found and which source was built
    size_t mesh_components = 0;  // meshes: pieces of the input triangles connected by shared vertices
    // Meshes: ray-cast as an open surface, asked for (MeshRepairOptions::open) or found (open_when_undecided).
    bool open_surface = false;
};

// Opens `path` (or the built-in default scene when path is empty). Throws InputError for an unknown kind
// (naming the extensions it knows) and whatever the source's loader throws.
LoadedScene load_scene(const std::string& path, const SceneLoadOptions& options = {});

}  // namespace rangequad
