#pragma once
// The one interface every scene source answers: analytic SDF/CSG trees, OpenVDB grids and triangle meshes.
//
// Thread safety: all const member functions may be called concurrently from any number of threads.
// Implementations that need per-thread query state (Embree contexts, OpenVDB accessors) keep it internally.
#include <string>
#include <vector>

#include "rangequad/core/geometry.h"

namespace rangequad {

// One crossing of the surface along a ray.
struct RayHit {
    double t = 0.0;                // ray parameter (distance along the unit direction)
    Vec3 normal = Vec3::UnitZ();   // unit surface normal, pointing out of the solid
};

// Counters a source accumulates while it answers queries (for reports; summed over threads).
struct SourceQueryStats {
    size_t rays = 0;
    size_t unpaired_rays = 0;      // rays whose hits do not alternate enter / leave (mesh sources)
    size_t merged_hits = 0;        // coincident hits merged into one (duplicated faces)
};

class SceneSource {
public:
    virtual ~SceneSource() = default;

    // A box containing the whole surface.
    virtual Box3 bounds() const = 0;

    // Every crossing of the surface by the ray with t in [t_min, t_max], appended to `hits` in increasing t
    // (hits is cleared first). Each hit's normal points out of the solid, so for a closed solid the hits
    // alternate entering (normal . direction < 0) and leaving.
    virtual void intersect_all(const Ray& ray, double t_min, double t_max, std::vector<RayHit>& hits) const = 0;

    // Whether signed_distance and closest_point are available.
    virtual bool has_distance() const { return false; }
    // Signed distance (negative inside), or a bound of it where the source is not exact (CSG operations,
    // non-uniform scale: see the source's documentation). Throws Error if !has_distance().
    virtual double signed_distance(const Vec3& p) const;
    // A point on the surface near p (the closest one where the distance is exact). Throws if !has_distance().
    virtual Vec3 closest_point(const Vec3& p) const;

    // One line for reports: what kind of source, what it was read from.
    virtual std::string description() const = 0;

    // Statistics of the queries answered so far; sources without any return zeros.
    virtual SourceQueryStats query_stats() const { return {}; }
};

}  // namespace rangequad
