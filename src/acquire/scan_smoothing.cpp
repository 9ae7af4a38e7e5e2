// Plane-fit smoothing of noisy range images without normals (see scan_smoothing.h).
#include "rangequad/acquire/scan_smoothing.h"

#include <algorithm>
#include <array>
#include <cmath>

#include <Eigen/Eigenvalues>
#include <tbb/parallel_for.h>

#include "rangequad/core/error.h"

namespace rangequad {

namespace {

constexpr double kDegree = M_PI / 180.0;

using ViewPoints = ViewSamplePoints;

struct Plane {
    Vec3 point = Vec3::Zero();
    Vec3 normal = Vec3::Zero();  // zero: no plane (too few samples, or collinear ones)
};

// The least-squares plane of the depth-continuous samples of s's layer within `radius` pixels of (u, v).
Plane fit_plane(const RangeView& view, const ViewPoints& g, int u, int v, size_t s, int radius, double stretch) {
    const int layer = g.layer[s];
    Vec3 mean = Vec3::Zero();
    Eigen::Matrix3d second = Eigen::Matrix3d::Zero();
    int n = 0;
    for (int dv = -radius; dv <= radius; ++dv)
        for (int du = -radius; du <= radius; ++du) {
            if (du * du + dv * dv > radius * radius + radius) continue;  // a disc; radius 1 is the 3 x 3 square
            const int uu = u + du, vv = v + dv;
            if (uu < 0 || vv < 0 || uu >= view.width() || vv >= view.height()) continue;
            const int64_t t = view.sample_index(uu, vv, layer);
            if (t < 0) continue;
            const Vec3 d = g.point[size_t(t)] - g.point[s];  // relative to the centre: no cancellation
            if (d.norm() > stretch * g.footprint[s] * std::sqrt(double(du * du + dv * dv))) continue;
            mean += d;
            second += d * d.transpose();
            ++n;
        }
    Plane plane;
    if (n < 4) return plane;
    mean /= double(n);
    const Eigen::Matrix3d covariance = second / double(n) - mean * mean.transpose();
    Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d> eig(covariance);
    if (!(eig.eigenvalues()[2] > 0.0) || !(eig.eigenvalues()[1] > 1e-3 * eig.eigenvalues()[2])) return plane;
    Vec3 normal = eig.eigenvectors().col(0).normalized();
    const Vec3 toward_camera = -view.camera.ray(u, v).direction;
    if ((normal.dot(toward_camera) < 0.0) != (layer % 2 == 1)) normal = -normal;
    plane.point = g.point[s] + mean;
    plane.normal = normal;
    return plane;
}

int choose_radius(const RangeView& view, const ViewPoints& g, const ScanSmoothingOptions& o) {
    const size_t count = view.sample_count();
    const size_t step = std::max<size_t>(1, count / 2000);
    std::vector<std::array<int, 3>> probes;  // u, v, sample
    for (int v = 0; v < view.height(); ++v)
        for (int u = 0; u + 1 < view.width(); ++u) {
            const size_t p = size_t(v) * size_t(view.width()) + size_t(u);
            for (uint32_t s = view.sample_offset[p]; s < view.sample_offset[p + 1]; ++s)
                if (s % step == 0) probes.push_back({u, v, int(s)});
        }
    for (int radius : {1, 2, 3, 4, 6}) {
        std::vector<double> turns;
        for (const auto& [u, v, s] : probes) {
            const int64_t t = view.sample_index(u + 1, v, g.layer[size_t(s)]);
            if (t < 0 || (g.point[size_t(t)] - g.point[size_t(s)]).norm() > o.max_edge_stretch * g.footprint[size_t(s)]) continue;
            const Plane a = fit_plane(view, g, u, v, size_t(s), radius, o.max_edge_stretch);
            const Plane b = fit_plane(view, g, u + 1, v, size_t(t), radius, o.max_edge_stretch);
            if (a.normal.squaredNorm() == 0.0 || b.normal.squaredNorm() == 0.0) continue;
            turns.push_back(std::acos(std::clamp(a.normal.dot(b.normal), -1.0, 1.0)));
        }
        if (turns.empty()) return radius;
        std::nth_element(turns.begin(), turns.begin() + turns.size() / 2, turns.end());
        if (turns[turns.size() / 2] < o.max_median_turn_deg * kDegree) return radius;
    }
    return 8;
}

}  // namespace

RangeImageSet smooth_scan_views(RangeImageSet set, const ScanSmoothingOptions& o, ScanSmoothingReport* report) {
    if (!(o.max_median_turn_deg > 0.0 && o.max_median_turn_deg < 90.0))
        throw InputError("smooth_scan_views: max_median_turn_deg must be in (0, 90), got " + std::to_string(o.max_median_turn_deg));
    if (!(o.max_edge_stretch >= 1.0) || !std::isfinite(o.max_edge_stretch))
        throw InputError("smooth_scan_views: max_edge_stretch must be finite and >= 1, got " + std::to_string(o.max_edge_stretch));
    ScanSmoothingReport rep;
    rep.radius.assign(set.views.size(), 0);
    for (size_t vi = 0; vi < set.views.size(); ++vi) {
        RangeView& view = set.views[vi];
        if (view.has_normals() || view.sample_count() == 0) continue;
        const ViewPoints g = view_sample_points(view);
        const int radius = choose_radius(view, g, o);
        rep.radius[vi] = radius;
        if (radius <= 1) continue;
        ++rep.smoothed_views;
        std::vector<float> depth = view.depth;
        std::vector<Vec3f> normal(view.sample_count(), Vec3f::Zero());
        std::vector<size_t> moved(size_t(view.height()), 0);
        tbb::parallel_for(0, view.height(), [&](int v) {
            for (int u = 0; u < view.width(); ++u) {
                const size_t p = size_t(v) * size_t(view.width()) + size_t(u);
                const Ray ray = view.camera.ray(u, v);
                bool ordered = true;
                for (uint32_t s = view.sample_offset[p]; s < view.sample_offset[p + 1]; ++s) {
                    const Plane plane = fit_plane(view, g, u, v, s, radius, o.max_edge_stretch);
                    // Without a plane (an isolated sample, a one-pixel strip) the sample stays and faces the camera.
                    normal[s] = plane.normal.squaredNorm() > 0.0 ? plane.normal.cast<float>()
                                                                  : Vec3f((g.layer[s] % 2 ? 1.0 : -1.0) * ray.direction.cast<float>());
                    if (plane.normal.squaredNorm() == 0.0) continue;
                    const double along = plane.normal.dot(ray.direction);
                    if (std::abs(along) < 0.2) continue;  // grazing: the ray meets the plane far away
                    const double t = plane.normal.dot(plane.point - ray.origin) / along;
                    const double d = view.camera.depth_from_ray_parameter(u, v, t);
                    if (!std::isfinite(d) || !(d > 0.0)) continue;
                    depth[s] = float(d);
                    ++moved[size_t(v)];
                    if (s > view.sample_offset[p] && !(depth[s] > depth[s - 1])) ordered = false;
                }
                if (!ordered)
                    for (uint32_t s = view.sample_offset[p]; s < view.sample_offset[p + 1]; ++s) depth[s] = view.depth[s];
            }
        });
        view.depth.swap(depth);
        view.normal.swap(normal);
        for (size_t m : moved) rep.moved_samples += m;
    }
    if (report) *report = rep;
    return set;
}

}  // namespace rangequad
