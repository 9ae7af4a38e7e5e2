// Pixel subsampling of range images much finer than the quads (see range_image_decimation.h).
#include "rangequad/acquire/range_image_decimation.h"

#include <algorithm>
#include <cmath>
#include <string>

#include "rangequad/core/error.h"

namespace rangequad {

namespace {

// Scene size of one pixel at the view's median sample.
double median_footprint(const RangeView& view) {
    if (view.camera.projection == Projection::Orthographic) return view.camera.pixel_spacing;
    std::vector<double> f = view_sample_points(view).footprint;
    if (f.empty()) return 0.0;
    std::nth_element(f.begin(), f.begin() + long(f.size() / 2), f.end());
    return f[f.size() / 2];
}

RangeView decimated(const RangeView& view, int k) {
    const int offset = k / 2;
    Camera cam = view.camera;
    cam.width = (view.width() - 1 - offset) / k + 1;
    cam.height = (view.height() - 1 - offset) / k + 1;
    // Old pixel u = k u' + offset: (u - cx) s = (u' - (cx - offset) / k) (k s).
    cam.cx = (view.camera.cx - offset) / k;
    cam.cy = (view.camera.cy - offset) / k;
    if (cam.projection == Projection::Orthographic) {
        cam.pixel_spacing = view.camera.pixel_spacing * k;
    } else {
        cam.fx = view.camera.fx / k;
        cam.fy = view.camera.fy / k;
    }
    RangeView out;
    out.camera = cam;
    out.view_index = view.view_index;
    out.name = view.name;
    out.sample_offset.reserve(size_t(cam.width) * size_t(cam.height) + 1);
    out.sample_offset.push_back(0);
    for (int v = 0; v < cam.height; ++v)
        for (int u = 0; u < cam.width; ++u) {
            const size_t p = size_t(k * v + offset) * size_t(view.width()) + size_t(k * u + offset);
            for (uint32_t s = view.sample_offset[p]; s < view.sample_offset[p + 1]; ++s) {
                out.depth.push_back(view.depth[s]);
                if (view.has_normals()) out.normal.push_back(view.normal[s]);
                if (view.has_uv()) out.uv.push_back(view.uv[s]);
            }
            out.sample_offset.push_back(uint32_t(out.depth.size()));
        }
    return out;
}

}  // namespace

double largest_view_area(const RangeImageSet& set) {
    double largest = 0.0;
    for (const RangeView& view : set.views) {
        double area = 0.0;
        if (view.camera.projection == Projection::Orthographic)
            area = double(view.sample_count()) * view.camera.pixel_spacing * view.camera.pixel_spacing;
        else
            for (double f : view_sample_points(view).footprint) area += f * f;
        largest = std::max(largest, area);
    }
    return largest;
}

std::vector<int> decimation_factors(const RangeImageSet& set, double quad_size, const DecimationOptions& o) {
    if (!(quad_size > 0.0) || !std::isfinite(quad_size))
        throw InputError("decimate_range_images: the quad size must be positive, got " + std::to_string(quad_size));
    if (!(o.target_pixels_per_quad >= 3.0) || !(o.above_pixels_per_quad >= o.target_pixels_per_quad) ||
        !std::isfinite(o.above_pixels_per_quad))
        throw InputError("decimate_range_images: need 3 <= target_pixels_per_quad <= above_pixels_per_quad, got " +
                         std::to_string(o.target_pixels_per_quad) + " and " + std::to_string(o.above_pixels_per_quad));
    std::vector<int> factor(set.views.size(), 1);
    for (size_t vi = 0; vi < set.views.size(); ++vi) {
        const RangeView& view = set.views[vi];
        if (view.sample_count() == 0 || view.width() < 2 || view.height() < 2) continue;
        const double footprint = median_footprint(view);
        if (!(footprint > 0.0)) continue;
        const double pixels_per_quad = quad_size / footprint;
        if (!(pixels_per_quad > o.above_pixels_per_quad)) continue;
        const int k = std::min({int(std::floor(pixels_per_quad / o.target_pixels_per_quad)), view.width() / 2, view.height() / 2});
        if (k >= 2) factor[vi] = k;
    }
    return factor;
}

RangeImageSet decimate_range_images(RangeImageSet set, double quad_size, const DecimationOptions& o,
                                    DecimationReport* report) {
    DecimationReport rep;
    rep.factor = decimation_factors(set, quad_size, o);
    rep.samples_before = set.sample_count();
    for (size_t vi = 0; vi < set.views.size(); ++vi)
        if (rep.factor[vi] > 1) set.views[vi] = decimated(set.views[vi], rep.factor[vi]);
    rep.samples_after = set.sample_count();
    if (report) *report = rep;
    return set;
}

}  // namespace rangequad
