#pragma once
// How far a mesh lies from the true surface: the regression runner's distance figure.
#include <algorithm>
#include <cstddef>
#include <memory>
#include <string>
#include <vector>

#include "rangequad/core/geometry.h"
#include "rangequad/core/poly_mesh.h"
#include "rangequad/scene/scene_source.h"

namespace rangequad {

struct SurfaceDistance {
    size_t points = 0;   // points measured
    double max = 0.0, mean = 0.0;
    double p95 = 0.0;    // 95th percentile of the points' distances: the max without its few worst points
    Vec3 worst = Vec3::Zero();  // the point of the mesh farthest from the surface
};

// |p - surface.closest_point(p)| at every vertex, every edge midpoint and every face centroid (the corners'
// mean) of `mesh`: one-sided, mesh to surface. Vertices snapped onto the surface measure ~0; midpoints and
// centroids measure how far the flat faces cut the curved surface. Where the source's closest point is only
// a point on the surface near p (CSG operations), the figure is an upper bound of the true distance, so a
// bound checked against it stays safe. Parallel, deterministic (fixed summation order).
// Throws InputError if !surface.has_distance().
SurfaceDistance mesh_to_surface_distance(const PolyMesh& mesh, const SceneSource& surface);

// The points mesh_to_surface_distance measures, in its order: the vertices, then per face its edge midpoints
// and its centroid.
std::vector<Vec3> distance_sample_points(const PolyMesh& mesh);

// The faces of `mesh`, triangulated, as a mesh source (mesh_source.h: exact closest points). Throws
// InputError if the mesh is malformed or has no faces.
std::unique_ptr<SceneSource> make_faces_source(const PolyMesh& mesh);

// The same figure against another mesh's faces (triangulated, traced as a mesh source with exact closest
// points): mesh_to_surface_distance(from, faces of `to`). Run it both ways for a two-sided (sampled
// Hausdorff) distance: one way misses a part of `to` that `from` lacks. Throws InputError if `to` has no faces
// or is malformed (make_faces_source).
SurfaceDistance mesh_to_mesh_distance(const PolyMesh& from, const PolyMesh& to);

// A mesh against a reference of the true surface, both ways (`check --reference`).
struct ReferenceDistance {
    double diagonal = 0.0;              // of the reference's bounding box: the scale distances are judged by
    SurfaceDistance mesh_to_reference;  // how far the mesh strays from the surface
    SurfaceDistance reference_to_mesh;  // what of the surface the mesh misses (lost thin parts, rounded edges)
    double two_sided_max() const { return std::max(mesh_to_reference.max, reference_to_mesh.max); }
};
// Throws InputError (naming the file) if the reference cannot be read or has no faces.
ReferenceDistance measure_reference_distance(const PolyMesh& mesh, const std::string& reference_file);

}  // namespace rangequad
