#include "rangequad/core/range_image.h"

#include <algorithm>
#include <cmath>

#include <tbb/parallel_for.h>

#include "rangequad/core/error.h"

namespace rangequad {

ViewSamplePoints view_sample_points(const RangeView& view) {
    ViewSamplePoints g;
    const size_t count = view.sample_count();
    g.point.resize(count);
    g.footprint.resize(count);
    g.layer.resize(count);
    const Camera& cam = view.camera;
    tbb::parallel_for(0, view.height(), [&](int v) {
        for (int u = 0; u < view.width(); ++u) {
            const size_t p = size_t(v) * size_t(view.width()) + size_t(u);
            for (uint32_t s = view.sample_offset[p]; s < view.sample_offset[p + 1]; ++s) {
                const Vec3 c = cam.camera_point(u, v, view.depth[s]);
                g.point[s] = transform_point(cam.world_from_camera, c);
                g.footprint[s] = cam.projection == Projection::Orthographic ? cam.pixel_spacing : c.z() / cam.fx;
                g.layer[s] = int(s - view.sample_offset[p]);
            }
        }
    });
    return g;
}

int RangeView::layer_count() const {
    uint32_t most = 0;
    for (size_t p = 0; p + 1 < sample_offset.size(); ++p) most = std::max(most, sample_offset[p + 1] - sample_offset[p]);
    return int(most);
}

size_t RangeView::covered_pixel_count() const {
    size_t n = 0;
    for (size_t p = 0; p + 1 < sample_offset.size(); ++p) n += sample_offset[p + 1] > sample_offset[p];
    return n;
}

void RangeView::validate(const std::string& where) const {
    camera.validate(where);
    auto fail = [&](const std::string& what) { throw InputError(where + ": " + what); };
    if (sample_offset.size() != pixel_count() + 1) fail("sample_offset must have width * height + 1 entries");
    if (sample_offset.front() != 0 || sample_offset.back() != depth.size()) fail("sample_offset does not match the samples");
    if (has_normals() && normal.size() != depth.size()) fail("normal count differs from depth count");
    if (has_uv() && uv.size() != depth.size()) fail("uv count differs from depth count");
    for (size_t p = 0; p < pixel_count(); ++p) {
        if (sample_offset[p + 1] < sample_offset[p]) fail("sample_offset is not monotone");
        for (uint32_t s = sample_offset[p]; s < sample_offset[p + 1]; ++s) {
            if (!std::isfinite(depth[s])) fail("a depth sample is not finite");
            if (s > sample_offset[p] && depth[s] < depth[s - 1]) fail("samples of a pixel are not sorted by depth");
        }
    }
}

size_t RangeImageSet::sample_count() const {
    size_t n = 0;
    for (const auto& v : views) n += v.sample_count();
    return n;
}

size_t RangeImageSet::range_image_count() const {
    size_t n = 0;
    for (const auto& v : views) n += size_t(v.layer_count());
    return n;
}

Box3 RangeImageSet::sample_bounds() const {
    Box3 box;
    for (const auto& view : views)
        for (int v = 0; v < view.height(); ++v)
            for (int u = 0; u < view.width(); ++u) {
                const size_t p = size_t(v) * size_t(view.width()) + size_t(u);
                for (uint32_t s = view.sample_offset[p]; s < view.sample_offset[p + 1]; ++s)
                    box.extend(view.sample_point(u, v, s));
            }
    return box;
}

RangeViewBuilder::RangeViewBuilder(const Camera& camera) {
    view_.camera = camera;
    view_.sample_offset.assign(size_t(camera.width) * size_t(camera.height) + 1, 0);
}

void RangeViewBuilder::begin_pixel(size_t p) {
    // Pixels skipped since the last call get no samples.
    const uint32_t n = uint32_t(view_.depth.size());
    while (next_pixel_ <= p) view_.sample_offset[next_pixel_++] = n;
}

void RangeViewBuilder::add_sample(float depth, const Vec3f& normal) {
    view_.depth.push_back(depth);
    view_.normal.push_back(normal);
}

void RangeViewBuilder::add_sample(float depth) { view_.depth.push_back(depth); }

RangeView RangeViewBuilder::finish(int view_index, const std::string& name) {
    const uint32_t n = uint32_t(view_.depth.size());
    while (next_pixel_ < view_.sample_offset.size()) view_.sample_offset[next_pixel_++] = n;
    view_.view_index = view_index;
    view_.name = name;
    RangeView out = std::move(view_);
    view_ = RangeView();
    return out;
}

}  // namespace rangequad
