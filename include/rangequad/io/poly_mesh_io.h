#pragma once
// Polygon mesh files, the product's output: writing OBJ, PLY and Gmsh MSH, and reading every mesh format
// rangequad knows with polygons kept as polygons (for `rangequad check`).
#include <string>

#include "rangequad/core/poly_mesh.h"

namespace rangequad {

enum class MshVersion {
    V41,  // Gmsh's current format (the default)
    V22,  // the legacy format that bempp-cl and older tools read
};

struct PolyMeshWriteOptions {
    // Split each quad along its shorter diagonal (larger polygons into a fan) for solvers that take
    // triangles only (bempp-cl drops quads).
    bool triangulate = false;
    // Write PolyMesh::uv when the mesh has it (OBJ: vt; PLY: vertex properties u, v; MSH has no place for it).
    bool write_uv = true;
    MshVersion msh_version = MshVersion::V41;
};

// Writes `mesh` in the format of the extension of `path` (any case):
// - .obj: "v x y z" (the shortest text that reads back exactly), "vt u v" and "f a/a b/b ..." when uv is
//   written, 1-based;
// - .ply: binary little-endian; double x y z (and double u v); faces as "list uchar int vertex_indices";
// - .msh: ASCII, elements of type 3 (quad) and 2 (triangle) (larger polygons are fan-triangulated: MSH has no
//   general polygon), one surface entity and one physical group of dimension 2 per connected component
//   (faces joined across edges) named "component_1", "component_2", ...; node tag = vertex index + 1, element
//   tags 1, 2, ... in face order.
// The write is atomic: a failure leaves no file. Throws InputError naming `path` for an unknown extension, a
// malformed mesh (validate_poly_mesh, or a face of fewer than 3 corners) or a PLY face of more than 255
// corners; IoError if the file cannot be written.
void write_poly_mesh(const PolyMesh& mesh, const std::string& path, const PolyMeshWriteOptions& options = {});

// Reads .obj .ply (ASCII, binary little and big endian) .off .stl (ASCII and binary) .msh (2.2 and 4.1 ASCII),
// polygons as the file lists them (STL corners welded where exactly equal). uv is filled from OBJ vt (when
// each vertex has one texture coordinate) and PLY u v. Throws InputError naming the file and the line (text
// formats) or the element (binary formats) on malformed content, or an unknown extension; IoError for a
// missing, unreadable or truncated file.
PolyMesh read_poly_mesh(const std::string& path);

// Whether write_poly_mesh / read_poly_mesh know the extension of `path`.
bool is_poly_mesh_output_path(const std::string& path);
bool is_poly_mesh_input_path(const std::string& path);

}  // namespace rangequad
