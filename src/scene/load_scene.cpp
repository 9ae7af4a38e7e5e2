#include "rangequad/scene/load_scene.h"

#include <algorithm>
#include <cctype>
#include <filesystem>

#include "rangequad/core/error.h"
#include "rangequad/io/mesh_io.h"
#include "rangequad/core/path_extension.h"

namespace rangequad {

SceneKind scene_kind_of(const std::string& path) {
    const std::string ext = lower_extension(path);
    if (ext == ".json") return SceneKind::SceneFile;
    if (ext == ".vdb") return SceneKind::Vdb;
    if (is_mesh_path(path)) return SceneKind::Mesh;
    if (ext == ".csg") return SceneKind::OpenScadCsg;
    if (ext == ".scad") return SceneKind::OpenScad;
    return SceneKind::Unknown;
}

LoadedScene load_scene(const std::string& path, const SceneLoadOptions& options) {
    LoadedScene out;
    if (path.empty()) {
        SceneFile scene = parse_scene_json(default_scene_json(), "<default scene>");
        out.source = std::make_unique<CsgSource>(scene.root, scene.name, options.csg);
        out.acquisition = scene.acquisition;
        out.name = scene.name;
        return out;
    }
    out.name = std::filesystem::path(path).stem().string();
    switch (scene_kind_of(path)) {
        case SceneKind::SceneFile: {
            SceneFile scene = read_scene_file(path);
            out.source = std::make_unique<CsgSource>(scene.root, path, options.csg);
            out.acquisition = scene.acquisition;
            out.name = scene.name;
            return out;
        }
        case SceneKind::Vdb: out.source = load_vdb_source(path, options.vdb); return out;
        case SceneKind::Mesh: {
            RepairedMesh repaired = make_repaired_mesh_source(read_triangle_mesh(path), options.repair, options.mesh, path);
            out.source = std::move(repaired.source);
            out.repair_summary = std::move(repaired.summary);
            out.mesh_components = repaired.analysis.components;
            out.open_surface = repaired.open;
            return out;
        }
        case SceneKind::OpenScadCsg:
            out.source = std::make_unique<CsgSource>(read_openscad_csg(path, options.openscad), path, options.csg);
            return out;
        case SceneKind::OpenScad:
            out.source = std::make_unique<CsgSource>(read_openscad_scad(path, options.openscad), path, options.csg);
            return out;
        case SceneKind::Unknown: break;
    }
    throw InputError(path + ": unknown input kind (expected a scene .json, a .vdb grid, a mesh .obj/.ply/.stl/.off, "
                            "an OpenSCAD .csg/.scad, or range images .exr/.pfm)");
}

}  // namespace rangequad
