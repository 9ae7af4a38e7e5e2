#pragma once
// A PNG picture of a polygon mesh, for a person to look at (`rangequad preview MESH.obj -o MESH.png`): the
// surface shaded and ray cast with Embree (through the mesh source), its face edges drawn where visible, and
// its irregular vertices marked (valence 3 red, 5 blue, other green), from several directions side by side.
#include <string>

#include "rangequad/core/poly_mesh.h"

namespace rangequad {

struct MeshPreviewOptions {
    int tile_size = 480;   // pixels per side of each view
    int views = 3;         // 1 to 4: front-right above, back-left above, from above, from below
    bool draw_edges = true;
    bool mark_irregular_vertices = true;
};

// Throws InputError for an empty mesh or bad options, IoError when the file cannot be written (atomic).
void write_mesh_preview_png(const PolyMesh& mesh, const std::string& path, const MeshPreviewOptions& options = {});

}  // namespace rangequad
