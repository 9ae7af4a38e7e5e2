#pragma once
// Internal to src/io: the per-format polygon mesh writers poly_mesh_io.cpp dispatches to. Each returns the
// file's bytes (the dispatcher writes them atomically); the mesh has passed validate_poly_mesh and is already
// triangulated when the options ask for it.
#include <string>

#include "rangequad/io/poly_mesh_io.h"

namespace rangequad::mesh_io_detail {

std::string obj_bytes(const PolyMesh& mesh, bool write_uv);
// Throws InputError naming `path` for a face of more than 255 corners.
std::string ply_bytes(const PolyMesh& mesh, bool write_uv, const std::string& path);
std::string msh_bytes(const PolyMesh& mesh, MshVersion version);

}  // namespace rangequad::mesh_io_detail
