#pragma once
// How much of the surface the range images see a quad mesh covers. The mesh check cannot tell a boundary that
// is meant (an open scan, a terrain) from a region the extraction dropped: both are boundary loops. So an
// open mesh is also measured against the atlas: the seen area is the sum of the atlas's Eq. (9) energy
// weights (each triangle's area divided among the images that overlap it, so overlaps count once), and an
// atlas triangle counts as covered when its centroid lies within `tolerance` of a face of the mesh whose
// plane is not steeply inclined to the triangle (a face across a crease does not cover the other side), or
// within about a quad of the mesh's boundary (whole quads cannot follow a ragged boundary of the seen
// surface; see boundary_reach).
// Uncovered triangles are grouped by proximity (cells of one quad size, joined across shared cell faces,
// edges and corners) into regions, reported largest first with a position on the surface.
//
// Limitations: two sheets closer than the tolerance (a thin wall's sides) cover each other; faces are
// split into triangle fans from their first corner (non-planar quads are measured as two triangles).
// Deterministic and independent of the thread count.
#include <cstddef>
#include <string>
#include <vector>

#include "rangequad/atlas/atlas.h"
#include "rangequad/core/geometry.h"
#include "rangequad/core/poly_mesh.h"

namespace rangequad {

struct SurfaceCoverageOptions {
    // An atlas triangle is covered within tolerance = quad_tolerance x quad size + footprint_tolerance x the
    // atlas's median pixel footprint of a face: the chord error of quads on curved surfaces and the sub-pixel
    // offset of the range images' triangles from the quads stay inside it. Holes narrower than about twice
    // the tolerance (a quad or so at the default 3-4 pixels per quad edge) are not seen: this measures
    // regions missing, not single quads (those are boundary loops the repair and the check report).
    double quad_tolerance = 0.25;
    double footprint_tolerance = 1.0;
    // A mesh of whole quads stops up to a quad short of a ragged boundary of the seen surface (a scan's
    // silhouette): seen surface within boundary_reach x quad size (in 3D) of a boundary edge of the mesh
    // counts as covered (boundary_band_area). Regions missing inside the surface still show, less this band
    // around them. 0: only the faces cover.
    double boundary_reach = 1.0;
    // Faces whose normal is further than this from the triangle's (either orientation) do not cover it.
    double max_normal_angle_deg = 75.0;
    // Uncovered regions reported (the largest ones).
    size_t max_regions = 5;
};

struct UncoveredRegion {
    Vec3 position = Vec3::Zero();  // the centroid of one of its triangles, nearest the region's area centroid
    double area = 0.0;             // seen area (Eq. 9 weights)
    size_t triangles = 0;
};

struct SurfaceCoverage {
    bool measured = false;
    double seen_area = 0.0;     // sum of the atlas's energy weights
    double covered_area = 0.0;  // of it, the covered triangles' (by the faces, or by the boundary band)
    double boundary_band_area = 0.0;  // of covered_area, what only the boundary band covers
    double mesh_area = 0.0;     // the faces' own area (fans), for comparison
    double fraction = 1.0;      // covered_area / seen_area (1 when nothing is seen)
    double tolerance = 0.0;
    std::vector<UncoveredRegion> largest_uncovered;  // at most max_regions, largest first
    size_t uncovered_regions = 0;                    // all of them
};

// Throws InputError when quad_size is not positive or the options are out of range.
SurfaceCoverage measure_surface_coverage(const Atlas& atlas, const PolyMesh& mesh, double quad_size,
                                         const SurfaceCoverageOptions& options = {});

// "covers 52.3% of the surface the range images see (largest uncovered regions: 1.2e+06 at (2400, 300, 20),
// ...)".
std::string coverage_summary(const SurfaceCoverage& coverage, size_t max_regions = 3);

}  // namespace rangequad
