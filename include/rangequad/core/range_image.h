#pragma once
// Range images: the data that flows from acquisition (or a scanner) into the atlas.
//
// A RangeView is one camera with, per pixel, every surface hit along its ray, ordered front to back (the
// paper's depth peeling, Sec. 7). Hit layer k of view v is the range image (v, k). Storage is "deep": per
// pixel a run of samples in flat arrays, so the k-th hit of pixel (u, v) is found in O(1) and the grid
// connectivity stays implicit.
#include <cstdint>
#include <string>
#include <vector>

#include "rangequad/core/camera.h"
#include "rangequad/core/geometry.h"

namespace rangequad {

struct RangeView {
    Camera camera;
    int view_index = 0;  // index among the views of its set (also written to the file)
    std::string name;    // free text, e.g. "view 3 (+1,-1,0)" or the scan's file name

    // Pixel p = v * width + u holds samples [sample_offset[p], sample_offset[p + 1]), sorted by depth.
    // sample_offset has width * height + 1 entries (or is empty for an empty view).
    std::vector<uint32_t> sample_offset;
    std::vector<float> depth;    // per sample, in the camera's DepthKind
    std::vector<Vec3f> normal;   // per sample, world frame, unit, pointing out of the solid; empty if unknown
    // Per sample, parametric coordinates (U, V) of the sample in a parametrization of its range image (not
    // the pixel position; one parametric unit is one quad); NaN where a sample has none; empty if none.
    std::vector<Eigen::Vector2f> uv;

    bool has_normals() const { return !normal.empty(); }
    bool has_uv() const { return !uv.empty(); }
    int width() const { return camera.width; }
    int height() const { return camera.height; }
    size_t pixel_count() const { return size_t(camera.width) * size_t(camera.height); }
    size_t sample_count() const { return depth.size(); }

    int hit_count(int u, int v) const {
        const size_t p = size_t(v) * size_t(camera.width) + size_t(u);
        return int(sample_offset[p + 1] - sample_offset[p]);
    }
    // Sample index of hit `layer` at (u, v), or -1 if the pixel has fewer hits.
    int64_t sample_index(int u, int v, int layer) const {
        const size_t p = size_t(v) * size_t(camera.width) + size_t(u);
        const uint32_t s = sample_offset[p] + uint32_t(layer);
        return s < sample_offset[p + 1] ? int64_t(s) : -1;
    }
    // The largest number of hits of any pixel: the number of range images (layers) of this view.
    int layer_count() const;
    // Pixels with at least one hit.
    size_t covered_pixel_count() const;
    // World position of sample s at pixel (u, v).
    Vec3 sample_point(int u, int v, size_t s) const { return camera.world_point(u, v, depth[s]); }

    // Checks the internal invariants (offsets monotone and sized, depths finite and sorted, normals unit, uv
    // sized like the depths); throws InputError naming `where` if violated.
    void validate(const std::string& where) const;
};

struct RangeImageSet {
    std::vector<RangeView> views;
    std::string source;  // what produced it: the scene file, scanner files

    size_t sample_count() const;
    // Total number of range images: the sum of layer counts.
    size_t range_image_count() const;
    // Bounds of all sample points.
    Box3 sample_bounds() const;
};

// Per sample of a view, in sample order: its world position, its footprint (the scene size of one pixel
// there: the pixel spacing, or depth / fx for a pinhole camera) and its layer (hit index in its pixel).
struct ViewSamplePoints {
    std::vector<Vec3> point;
    std::vector<double> footprint;
    std::vector<int> layer;
};
ViewSamplePoints view_sample_points(const RangeView& view);

// Builds the sample_offset / depth / normal arrays of a view from per-pixel hit lists. Used by acquisition
// and by readers of flat (one layer per image) files.
class RangeViewBuilder {
public:
    explicit RangeViewBuilder(const Camera& camera);
    // Appends a sample to pixel p; pixels must be filled in increasing p, samples in increasing depth.
    void begin_pixel(size_t p);
    void add_sample(float depth, const Vec3f& normal);
    void add_sample(float depth);
    RangeView finish(int view_index, const std::string& name);

private:
    RangeView view_;
    size_t next_pixel_ = 0;
};

}  // namespace rangequad
