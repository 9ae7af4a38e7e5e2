#pragma once
// Triangle meshes as a scene source, ray-traced with Embree: every hit along a ray is collected.
//
// A mesh's own winding cannot be trusted for soups, flipped or duplicated faces. By default each hit is
// therefore oriented by parity along the whole line through the mesh's bounds (traced from outside even when
// [t_min, t_max] starts inside): after coincident hits are merged (duplicated faces, hits on shared edges),
// odd-numbered hits enter the solid and even-numbered ones leave it. Lines whose merged hit count is odd
// cannot be paired; they are counted (query_stats().unpaired_rays) and their hits keep the face winding.
#include <memory>
#include <string>

#include "rangequad/core/triangle_mesh.h"
#include "rangequad/scene/scene_source.h"

namespace rangequad {

struct MeshSourceOptions {
    // Hits closer than merge_tolerance * (bounding-box diagonal) along a ray are one hit.
    double merge_tolerance = 1e-7;
    // Orient hits by the faces' winding (outward by the right-hand rule) instead of by parity.
    bool trust_winding = false;
};

// Throws InputError if the mesh has no triangles or indices out of range.
std::unique_ptr<SceneSource> make_mesh_source(TriangleMesh mesh, const MeshSourceOptions& options = {},
                                              const std::string& name = "mesh");

// read_triangle_mesh + make_mesh_source.
std::unique_ptr<SceneSource> load_mesh_source(const std::string& path, const MeshSourceOptions& options = {});

}  // namespace rangequad
