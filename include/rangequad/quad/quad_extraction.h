#pragma once
// Quad extraction from a parametrized range-image atlas (paper Sec. 7 "Quadrangulation", made robust the way
// QEx, Ebke et al. 2013, is): the integer grid of the parametrization, found in every range image, traced
// along iso-lines within and across images, merged into one polygon mesh. No triangle mesh of the surface is
// reconstructed: quads come from the range images' own parametrization.
#include <cstddef>
#include <string>
#include <vector>

#include "rangequad/atlas/atlas.h"
#include "rangequad/core/poly_mesh.h"
#include "rangequad/param/parametrization.h"
#include "rangequad/scene/scene_source.h"

namespace rangequad {

struct QuadExtractionOptions {
    // Two grid points with the same integer coordinates under the transitions are one vertex only if they are
    // also this close in 3D, in quad sizes (so two sheets of a thin wall are never joined).
    double merge_distance = 0.5;
    // Move each output vertex onto the true surface (SceneSource::closest_point) when a source is given.
    bool snap_to_surface = true;
    bool write_uv = false;          // fill PolyMesh::uv with each vertex's parametric coordinates
};

// Something extraction could not make right, with where it is.
struct ExtractionProblem {
    std::string kind;               // e.g. "open_trace", "nonmanifold_face_rejected", "boundary_loop"
    Vec3 position = Vec3::Zero();
    std::string detail;
};

struct QuadExtractionStats {
    size_t grid_points = 0;         // integer points found in triangles (all images, before merging)
    size_t vertices = 0;            // after merging
    size_t traced_edges = 0;
    size_t failed_traces = 0;
    size_t quads = 0, triangles = 0, pentagons = 0, other_faces = 0;
    size_t rejected_faces = 0;      // faces that would have made the mesh non-manifold
    double seconds = 0.0;
};

struct QuadExtraction {
    PolyMesh mesh;
    std::vector<ExtractionProblem> problems;
    QuadExtractionStats stats;
};

// `surface` may be null (positions are then the average of the vertex's images).
QuadExtraction extract_quads(const Atlas& atlas, const Parametrization& param, const SceneSource* surface,
                             const QuadExtractionOptions& options = {});

}  // namespace rangequad
