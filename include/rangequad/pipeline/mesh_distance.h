#pragma once
// How far a mesh lies from the true surface: the regression runner's distance figure.
#include <cstddef>

#include "rangequad/core/geometry.h"
#include "rangequad/core/poly_mesh.h"
#include "rangequad/scene/scene_source.h"

namespace rangequad {

struct SurfaceDistance {
    size_t points = 0;   // points measured
    double max = 0.0, mean = 0.0;
    Vec3 worst = Vec3::Zero();  // the point of the mesh farthest from the surface
};

// |p - surface.closest_point(p)| at every vertex, every edge midpoint and every face centroid (the corners'
// mean) of `mesh`: one-sided, mesh to surface. Vertices snapped onto the surface measure ~0; midpoints and
// centroids measure how far the flat faces cut the curved surface. Where the source's closest point is only
// a point on the surface near p (CSG operations), the figure is an upper bound of the true distance, so a
// bound checked against it stays safe. Parallel, deterministic (fixed summation order).
// Throws InputError if !surface.has_distance().
SurfaceDistance mesh_to_surface_distance(const PolyMesh& mesh, const SceneSource& surface);

}  // namespace rangequad
