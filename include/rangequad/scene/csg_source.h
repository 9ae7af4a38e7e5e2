#pragma once
// An SDF / CSG tree as a scene source.
//
// Ray intersection brackets every sign change of f along the ray and refines it, instead of trusting sphere
// tracing to land on the surface: f is only a distance bound under CSG operations and non-uniform scales,
// where plain sphere tracing stalls at grazing hits and misses thin walls. The march steps by
// max(|f|, min_feature): since f is 1-Lipschitz, a step of |f| cannot cross the surface, so only features
// thinner than min_feature along the ray can be stepped over.
#include <memory>
#include <string>

#include "rangequad/scene/scene_source.h"
#include "rangequad/scene/sdf.h"

namespace rangequad {

struct CsgSourceOptions {
    // Smallest feature (along a ray) that is guaranteed to be found, relative to the bounding-box diagonal.
    double min_feature = 1e-5;
    // Roots are refined to this, relative to the bounding-box diagonal.
    double root_tolerance = 1e-9;
};

class CsgSource final : public SceneSource {
public:
    // Throws InputError if the solid is unbounded (e.g. a lone half-space).
    CsgSource(SdfNodePtr root, std::string name, const CsgSourceOptions& options = {});

    Box3 bounds() const override { return bounds_; }
    void intersect_all(const Ray& ray, double t_min, double t_max, std::vector<RayHit>& hits) const override;
    bool has_distance() const override { return true; }
    // Exact for a primitive under rigid motions and uniform scales; otherwise a 1-Lipschitz bound with the
    // right sign, and then closest_point is a point on the surface found by projection, not the closest one.
    double signed_distance(const Vec3& p) const override { return root_->evaluate(p, nullptr); }
    Vec3 closest_point(const Vec3& p) const override;
    std::string description() const override;

    const SdfNode& root() const { return *root_; }

private:
    SdfNodePtr root_;
    std::string name_;
    CsgSourceOptions options_;
    Box3 bounds_;
    double diagonal_ = 1.0;
};

}  // namespace rangequad
