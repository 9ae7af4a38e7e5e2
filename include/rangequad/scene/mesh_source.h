#pragma once
// Triangle meshes as a scene source, ray-traced with Embree: every hit along a ray is collected.
//
// A mesh's own winding cannot be trusted for soups, flipped or duplicated faces. By default each hit is
// therefore oriented by parity along the whole line through the mesh's bounds (traced from outside even when
// [t_min, t_max] starts inside): after coincident hits are merged (duplicated faces, hits on shared edges),
// odd-numbered hits enter the solid and even-numbered ones leave it. Lines whose merged hit count is odd
// cannot be paired; they are counted (query_stats().unpaired_rays) and their hits keep the face winding.
// Normals are the flat unit geometric normals of the triangles hit.
//
// Thread safety: every const member function may be called concurrently (the Embree scene is built once in
// make_mesh_source; each query uses its own intersection context and per-thread buffers).
//
// Distances: closest_point is exact (closest point on the triangles, by an Embree point query).
// signed_distance is a stopgap until generalized winding numbers arrive: |p - closest_point(p)|, negative
// when a majority of the three axis-aligned lines through p cross the surface an odd number of times before
// p. It can be wrong near holes and non-manifold parts.
//
// description(): "mesh NAME: N triangles" (NAME is the file for load_mesh_source).
#include <memory>
#include <string>

#include "rangequad/core/triangle_mesh.h"
#include "rangequad/scene/scene_source.h"

namespace rangequad {

struct MeshSourceOptions {
    // Hits closer than merge_tolerance * (bounding-box diagonal) along a ray are one hit. Must be finite and
    // >= 0. The default, 1e-4, merges exact duplicates, hits on shared edges and vertices, and copies of a face
    // moved apart by small jitter (soup/homer_soup.stl: corners jittered by up to 1e-4 x diagonal leaves 0.9%
    // of its rays unpaired at 1e-4, 3.3% at 1e-7); two faces closer than that are taken for one, which at the
    // default resolution (200 px across) is about a thirtieth of a pixel.
    double merge_tolerance = 1e-4;
    // Orient hits by the faces' winding (outward by the right-hand rule) instead of by parity.
    bool trust_winding = false;
};

// Throws InputError if the mesh has no triangles, indices out of range, a coordinate that is not finite, or
// an invalid merge_tolerance; Error if Embree cannot build the scene. Degenerate (zero-area) triangles are
// kept but never reported as hits.
std::unique_ptr<SceneSource> make_mesh_source(TriangleMesh mesh, const MeshSourceOptions& options = {},
                                              const std::string& name = "mesh");

// read_triangle_mesh + make_mesh_source.
std::unique_ptr<SceneSource> load_mesh_source(const std::string& path, const MeshSourceOptions& options = {});

}  // namespace rangequad
