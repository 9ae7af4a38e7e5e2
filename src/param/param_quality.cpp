// Quality figures of a parametrization: flips, distortion, and how well overlapping images agree.
#include <algorithm>
#include <cmath>
#include <limits>

#include "param_internal.h"

namespace rangequad::param_detail {

namespace {

constexpr double kPi = 3.14159265358979323846;

// The value at `phi` (barycentric) of the linear interpolation of the corners.
Vec2 interpolate(const std::array<Vec2, 3>& q, const std::array<float, 3>& phi) {
    return double(phi[0]) * q[0] + double(phi[1]) * q[1] + double(phi[2]) * q[2];
}

double quantile(std::vector<double>& v, double q) {
    if (v.empty()) return 0.0;
    const size_t k = std::min(v.size() - 1, size_t(q * double(v.size() - 1) + 0.5));
    std::nth_element(v.begin(), v.begin() + long(k), v.end());
    return v[k];
}

}  // namespace

void measure_quality(const Atlas& atlas, const AtlasField& field, const Parametrization& param, ParamStats& stats) {
    (void)field;
    const size_t nt = atlas.triangle_count();
    std::vector<double> angle, area_log;
    stats.flipped_triangles = 0;
    for (size_t t = 0; t < nt; ++t) {
        if (!param.active[t]) continue;
        const auto& q = param.corner_uv[t];
        const double uv_area = 0.5 * ((q[1] - q[0]).x() * (q[2] - q[0]).y() - (q[1] - q[0]).y() * (q[2] - q[0]).x());
        if (!(uv_area > 0.0)) ++stats.flipped_triangles;
        const auto& c = atlas.triangle_corners[t];
        const Vec3 p[3] = {c[0].cast<double>(), c[1].cast<double>(), c[2].cast<double>()};
        Vec3 n = (p[1] - p[0]).cross(p[2] - p[0]);
        const double twice_area = n.norm();
        if (!(twice_area > 0.0)) continue;
        n /= twice_area;
        Vec3 gu = Vec3::Zero(), gv = Vec3::Zero();
        for (int m = 0; m < 3; ++m) {
            const Vec3 g = n.cross(p[(m + 2) % 3] - p[(m + 1) % 3]) / twice_area;
            gu += q[size_t(m)].x() * g, gv += q[size_t(m)].y() * g;
        }
        const double lu = gu.norm(), lv = gv.norm();
        if (lu > 0.0 && lv > 0.0) angle.push_back(std::abs(90.0 - std::acos(std::clamp(gu.dot(gv) / (lu * lv), -1.0, 1.0)) * 180.0 / kPi));
        const double jac = gu.cross(gv).dot(n) * param.quad_size * param.quad_size;
        area_log.push_back(jac > 0.0 ? std::abs(std::log(jac)) : 1e9);
    }
    stats.angle_distortion_median_deg = quantile(angle, 0.5);
    stats.angle_distortion_p95_deg = quantile(angle, 0.95);
    stats.area_distortion_median = quantile(area_log, 0.5);
    stats.area_distortion_p95 = quantile(area_log, 0.95);

    std::vector<double> residual;
    for (const ParamEdge& e : param.edges) {
        if (e.same_image) {
            // Eq. (8) holds exactly: the translation implied at the shared corners is an integer.
            for (int i = 0; i < 3; ++i)
                for (int j = 0; j < 3; ++j)
                    if (atlas.corner_pixel(e.a, i) == atlas.corner_pixel(e.b, j)) {
                        const Vec2 t = param.corner_uv[e.b][size_t(j)] - rotate_quarters(param.corner_uv[e.a][size_t(i)], e.rotation);
                        stats.seam_residual_max = std::max({stats.seam_residual_max, std::abs(t.x() - std::round(t.x())),
                                                            std::abs(t.y() - std::round(t.y()))});
                    }
            continue;
        }
        const Overlap* o = find_overlap(atlas, e.a, e.b);
        if (!o) continue;
        const Vec2 qa = interpolate(param.corner_uv[e.a], o->barycenter_self);
        const Vec2 qb = interpolate(param.corner_uv[e.b], o->barycenter_other);
        residual.push_back((qb - e.a_to_b(qa)).norm());
    }
    stats.overlap_residual_max = residual.empty() ? 0.0 : *std::max_element(residual.begin(), residual.end());
    stats.overlap_residual_p95 = quantile(residual, 0.95);
    stats.overlap_residual_median = quantile(residual, 0.5);
}

}  // namespace rangequad::param_detail

namespace rangequad {

void assign_sample_uv(const Atlas& atlas, const Parametrization& param, RangeImageSet& set) {
    const float nan = std::numeric_limits<float>::quiet_NaN();
    for (auto& view : set.views) view.uv.assign(view.sample_count(), Eigen::Vector2f(nan, nan));
    for (uint32_t i = 0; i < atlas.images.size(); ++i) {
        const AtlasImage& img = atlas.images[i];
        RangeView& view = set.views[size_t(img.view)];
        for (uint32_t k = 0; k < img.triangle_count; ++k) {
            const uint32_t t = img.first_triangle + k;
            if (!param.active[t]) continue;
            for (int c = 0; c < 3; ++c) {
                const auto px = atlas.corner_pixel(t, c);
                const int64_t s = view.sample_index(px[0], px[1], img.layer);
                if (s < 0 || !std::isnan(view.uv[size_t(s)].x())) continue;
                view.uv[size_t(s)] = param.corner_uv[t][size_t(c)].cast<float>();
            }
        }
    }
}

}  // namespace rangequad
