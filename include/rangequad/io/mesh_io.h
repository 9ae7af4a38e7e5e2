#pragma once
// Triangle mesh files: OBJ, PLY (ASCII, binary little and big endian), STL (ASCII and binary; a binary STL
// whose 80-byte header begins with "solid" is still read as binary), OFF. Polygons are fan-triangulated.
#include <string>

#include "rangequad/core/triangle_mesh.h"

namespace rangequad {

// Throws InputError naming the file and the line (text formats) or the element (binary formats) on malformed
// content, including out-of-range or negative vertex indices; IoError for a missing, unreadable or truncated
// file. Degenerate and duplicated triangles are kept: the mesh is read as it is. STL corners are welded where
// their positions are exactly equal (STL stores each triangle's corners separately).
TriangleMesh read_triangle_mesh(const std::string& path);

// Whether `path` has a mesh extension this reader knows (.obj .ply .stl .off, any case).
bool is_mesh_path(const std::string& path);

// Binary little-endian PLY (float32 x y z, uchar/int vertex_indices). Atomic. Throws IoError; InputError
// (before anything is written) if a triangle's index is out of range.
void write_triangle_mesh_ply(const TriangleMesh& mesh, const std::string& path);

}  // namespace rangequad
