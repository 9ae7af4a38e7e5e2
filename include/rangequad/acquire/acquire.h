#pragma once
// Acquisition: renders a scene source into a set of orthographic range images, recording every hit along
// every ray (the paper's depth peeling, Sec. 7 "Producing artificial range images").
#include <functional>
#include <string>
#include <vector>

#include "rangequad/core/range_image.h"
#include "rangequad/scene/scene_file.h"
#include "rangequad/scene/scene_source.h"

namespace rangequad {

struct AcquisitionOptions {
    // 26: the face, edge and corner directions of the 3x3x3 cube (no surface normal is more than about 28
    // degrees from a view); any other count: directions spread uniformly over the sphere (Fibonacci lattice).
    int views = 26;
    // Pixels across the longest side of the scene's bounding box (the paper used 150-200). Every view has the
    // same pixel spacing; each image covers the projection of the bounds plus the margin.
    int resolution = 200;
    // Extra border around the bounds, relative to the longest side.
    double margin = 0.05;
    // The box the views frame; empty (the default): the source's bounds. Setting it renders several sources
    // of one scene (CSG, its level set, its mesh) through identical cameras.
    Box3 frame;
    // Hits beyond this many per pixel are dropped (and counted); 0 = keep all.
    int max_hits_per_pixel = 0;
    // Progress callback: (views done, views in all). Called from the calling thread between views.
    std::function<void(int, int)> progress;
};

struct AcquisitionReport {
    size_t rays = 0;
    size_t hits = 0;
    size_t dropped_hits = 0;   // beyond max_hits_per_pixel
    size_t unpaired_rays = 0;  // rays whose hits do not alternate enter / leave
    double pixel_spacing = 0.0;
    double seconds = 0.0;
};

// The view directions used for `count` views (unit vectors, in a fixed order).
std::vector<Vec3> view_directions(int count);

// The orthographic camera of view direction `direction` for a scene of `bounds` (see AcquisitionOptions).
Camera orthographic_view_camera(const Box3& bounds, const Vec3& direction, const AcquisitionOptions& options);

// Renders `source`. The result does not depend on the number of threads. Throws InputError for invalid
// options (naming the option) and for a source with empty or unbounded bounds.
RangeImageSet acquire_range_images(const SceneSource& source, const AcquisitionOptions& options = {},
                                   AcquisitionReport* report = nullptr);

// The area of the surface that orthographic range images saw, by the Cauchy-Crofton formula: a line in
// direction d crosses the surface sum |cos| times per unit area, and |cos| averages 1/2 over directions, so
// area = 2 x the mean over views of (hits x pixel area). Cheap (a count), and good to a few percent with
// 26 views (a cube: 6 % low), which is what choosing a resolution needs. Pinhole views are skipped; 0 when
// there is no orthographic view.
double estimate_surface_area(const RangeImageSet& set);

// Each setting that is given replaces its value in `options` (a scene file's settings, then the command
// line's or a regression spec's over them).
void apply_acquisition_settings(const SceneAcquisitionSettings& settings, AcquisitionOptions& options);

// The smallest AcquisitionOptions::resolution whose pixel spacing is at most `spacing` for `bounds` and
// `margin` (see orthographic_view_camera), at least 2.
int resolution_for_pixel_spacing(const Box3& bounds, double spacing, double margin);

// The resolution giving `pixels_per_quad` pixel spacings per edge of quads of size `quad_size` (see
// resolution_for_pixel_spacing), clamped to [32, 512].
int resolution_for_quad_edge(const Box3& bounds, double margin, double quad_size, double pixels_per_quad);

// The range-image samples that `views` orthographic views at `resolution` take of a surface of `area` framed by
// `bounds` (estimate_surface_area backwards: views x area / (2 x pixel spacing^2)); what a 64 px probe's
// hits, scaled by the ratio of pixel areas, predict for the real rendering.
double expected_sample_count(const Box3& bounds, double margin, int views, int resolution, double area);

// The resolution to render at for quads of a given size, when nothing else sets it (`rangequad param` and
// `mesh`, `rangequad regress`): the quad size is `quad_size`, or when that is 0, sqrt(area / quads) with the
// area estimated from a 64 px rendering with `options`' views and margin; the resolution gives
// `pixels_per_quad` pixel spacings per quad edge (the parametrization refuses below 3), clamped to
// [32, 512]. Throws InputError when neither quad_size nor quads is positive, and what acquisition throws.
struct QuadResolution {
    int resolution = 0;
    double quad_size = 0.0;
    double area = 0.0;  // the estimate
};
QuadResolution resolution_for_quads(const SceneSource& source, const AcquisitionOptions& options, double quad_size,
                                    double quads, double pixels_per_quad = 4.0);

}  // namespace rangequad
