#include "rangequad/pipeline/origin_shift.h"

namespace rangequad {

namespace {

class ShiftedSource : public SceneSource {
public:
    ShiftedSource(const SceneSource& source, const Vec3& shift) : source_(source), shift_(shift) {}

    Box3 bounds() const override {
        const Box3 b = source_.bounds();
        return b.isEmpty() ? b : Box3(b.min() - shift_, b.max() - shift_);
    }
    void intersect_all(const Ray& ray, double t_min, double t_max, std::vector<RayHit>& hits) const override {
        // The same line, so the same parameters t.
        Ray world = ray;
        world.origin += shift_;
        source_.intersect_all(world, t_min, t_max, hits);
    }
    bool has_distance() const override { return source_.has_distance(); }
    double signed_distance(const Vec3& p) const override { return source_.signed_distance(p + shift_); }
    Vec3 closest_point(const Vec3& p) const override { return source_.closest_point(p + shift_) - shift_; }
    std::string description() const override { return source_.description(); }
    SourceQueryStats query_stats() const override { return source_.query_stats(); }

private:
    const SceneSource& source_;
    Vec3 shift_;
};

}  // namespace

Vec3 far_origin_shift(const RangeImageSet& set) {
    const Box3 box = set.sample_bounds();
    if (box.isEmpty()) return Vec3::Zero();
    const Vec3 centre = box.center();
    return centre.norm() > box.diagonal().norm() ? centre : Vec3::Zero();
}

RangeImageSet shift_range_images(const RangeImageSet& set, const Vec3& shift) {
    RangeImageSet out = set;
    for (RangeView& view : out.views) view.camera.world_from_camera.topRightCorner<3, 1>() -= shift;
    return out;
}

std::unique_ptr<SceneSource> shift_scene_source(const SceneSource& source, const Vec3& shift) {
    return std::make_unique<ShiftedSource>(source, shift);
}

}  // namespace rangequad
