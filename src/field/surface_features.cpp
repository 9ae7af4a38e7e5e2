// Curvature directions and creases from range-image grid neighbourhoods.
//
// Curvature: the least-squares shape operator of Rusinkiewicz 2004 ("Estimating curvatures and their
// derivatives on triangle meshes"), which fits dn = S dx over a face's edges; here the "edges" are the
// differences from a sample to its depth-continuous grid neighbours. Creases: on CSG parts the normals on
// either side of a sharp edge are exact, so a neighbourhood that splits into two normal groups far apart
// straddles a crease, whose direction is the cross product of the two group means.
#include <algorithm>
#include <array>
#include <cmath>
#include <string>

#include <Eigen/Eigenvalues>
#include <tbb/parallel_for.h>

#include "field_internal.h"
#include "rangequad/core/error.h"
#include "rangequad/field/surface_features.h"

namespace rangequad {

namespace {

constexpr double kDegree = M_PI / 180.0;

// Sample positions, footprints and layers, plus a unit normal per sample (given or estimated).
struct ViewGeometry : ViewSamplePoints {
    std::vector<Vec3> normal;
};

ViewGeometry view_geometry(const RangeView& view) {
    ViewGeometry g;
    static_cast<ViewSamplePoints&>(g) = view_sample_points(view);
    return g;
}

// Neighbour j of sample i (pixel distance `pixels`) is on the same sheet when the 3D step is not much longer
// than the pixel step: a depth discontinuity stretches it far beyond that.
bool continuous(const ViewGeometry& g, size_t i, size_t j, double pixels, double stretch) {
    return (g.point[i] - g.point[j]).norm() <= stretch * g.footprint[i] * pixels;
}

// Normals for views without them: cross product of central (or one-sided) differences along the grid.
void estimate_normals(const RangeView& view, ViewGeometry& g, double stretch) {
    g.normal.assign(view.sample_count(), Vec3::Zero());
    const Camera& cam = view.camera;
    tbb::parallel_for(0, view.height(), [&](int v) {
        for (int u = 0; u < view.width(); ++u) {
            const size_t p = size_t(v) * size_t(view.width()) + size_t(u);
            for (uint32_t s = view.sample_offset[p]; s < view.sample_offset[p + 1]; ++s) {
                const int layer = g.layer[s];
                auto at = [&](int du, int dv) -> int64_t {
                    const int uu = u + du, vv = v + dv;
                    if (uu < 0 || vv < 0 || uu >= view.width() || vv >= view.height()) return -1;
                    const int64_t t = view.sample_index(uu, vv, layer);
                    return t >= 0 && continuous(g, s, size_t(t), 1.0, stretch) ? t : -1;
                };
                auto difference = [&](int du, int dv) -> Vec3 {
                    const int64_t plus = at(du, dv), minus = at(-du, -dv);
                    const Vec3 hi = plus >= 0 ? g.point[size_t(plus)] : g.point[s];
                    const Vec3 lo = minus >= 0 ? g.point[size_t(minus)] : g.point[s];
                    return hi - lo;
                };
                Vec3 n = difference(1, 0).cross(difference(0, 1));
                if (n.norm() == 0.0) continue;  // isolated sample: unknown normal
                n.normalize();
                const Vec3 toward_camera = -cam.ray(u, v).direction;
                if ((n.dot(toward_camera) < 0.0) != (layer % 2 == 1)) n = -n;
                g.normal[s] = n;
            }
        }
    });
}

struct Neighbour {
    size_t sample;
    double pixels;
    int du, dv;  // pixel offset from the centre sample
};

}  // namespace

SurfaceFeatures estimate_surface_features(const RangeImageSet& set, const SurfaceFeatureOptions& options,
                                          const std::vector<std::vector<uint8_t>>* only) {
    auto bad = [](const std::string& what) { throw InputError("estimate_surface_features: " + what); };
    if (options.radius < 1 || options.radius > 16) bad("radius must be between 1 and 16 pixels, got " + std::to_string(options.radius));
    if (!(options.crease_angle_deg > 0.0 && options.crease_angle_deg < 180.0))
        bad("crease_angle_deg must be in (0, 180), got " + std::to_string(options.crease_angle_deg));
    if (!(options.max_edge_stretch >= 1.0 && std::isfinite(options.max_edge_stretch)))
        bad("max_edge_stretch must be finite and >= 1, got " + std::to_string(options.max_edge_stretch));
    if (!(options.curvature_noise_deg >= 0.0 && options.curvature_noise_deg < 90.0))
        bad("curvature_noise_deg must be in [0, 90), got " + std::to_string(options.curvature_noise_deg));

    const double cos_crease = std::cos(options.crease_angle_deg * kDegree);
    const int r = options.radius;
    std::vector<std::array<int, 2>> offsets;  // the disc of pixel offsets, fixed order
    for (int dv = -r; dv <= r; ++dv)
        for (int du = -r; du <= r; ++du)
            if ((du != 0 || dv != 0) && du * du + dv * dv <= r * r) offsets.push_back({du, dv});

    SurfaceFeatures out;
    const size_t views = set.views.size();
    out.principal_direction.resize(views);
    out.anisotropy.resize(views);
    out.crease_direction.resize(views);

    for (size_t vi = 0; vi < views; ++vi) {
        const RangeView& view = set.views[vi];
        const size_t count = view.sample_count();
        out.principal_direction[vi].assign(count, Vec3f::Zero());
        out.anisotropy[vi].assign(count, 0.0f);
        out.crease_direction[vi].assign(count, Vec3f::Zero());
        if (count == 0) continue;
        if (only && (vi >= only->size() || (*only)[vi].size() != count))
            bad("the sample mask of view " + std::to_string(vi) + " does not match its sample count");
        if (only && std::none_of((*only)[vi].begin(), (*only)[vi].end(), [](uint8_t m) { return m != 0; })) continue;
        ViewGeometry g = view_geometry(view);
        if (view.has_normals()) {
            g.normal.resize(count);
            for (size_t s = 0; s < count; ++s) g.normal[s] = view.normal[s].cast<double>().normalized();
        } else {
            estimate_normals(view, g, options.max_edge_stretch);
        }

        tbb::parallel_for(0, view.height(), [&](int v) {
            std::vector<Neighbour> nb;
            std::vector<int> group;
            for (int u = 0; u < view.width(); ++u) {
                const size_t p = size_t(v) * size_t(view.width()) + size_t(u);
                for (uint32_t s = view.sample_offset[p]; s < view.sample_offset[p + 1]; ++s) {
                    if (only && !(*only)[vi][s]) continue;
                    const Vec3& n_i = g.normal[s];
                    if (n_i.squaredNorm() == 0.0) continue;
                    nb.clear();
                    for (const auto& [du, dv] : offsets) {
                        const int uu = u + du, vv = v + dv;
                        if (uu < 0 || vv < 0 || uu >= view.width() || vv >= view.height()) continue;
                        const int64_t t = view.sample_index(uu, vv, g.layer[s]);
                        if (t < 0 || g.normal[size_t(t)].squaredNorm() == 0.0) continue;
                        const double pixels = std::sqrt(double(du * du + dv * dv));
                        if (continuous(g, s, size_t(t), pixels, options.max_edge_stretch)) nb.push_back({size_t(t), pixels, du, dv});
                    }

                    // Crease test: the two most different normals of the neighbourhood (the sample included)
                    // seed a two-means split; the split is a crease when its means are still far apart.
                    auto normal_of = [&](size_t k) -> const Vec3& { return k == 0 ? n_i : g.normal[nb[k - 1].sample]; };
                    const size_t members = nb.size() + 1;
                    double lowest = 1.0;
                    size_t seed_a = 0, seed_b = 0;
                    for (size_t a = 0; a < members; ++a)
                        for (size_t b = a + 1; b < members; ++b) {
                            const double d = normal_of(a).dot(normal_of(b));
                            if (d < lowest) lowest = d, seed_a = a, seed_b = b;
                        }
                    bool crease = false;   // the neighbourhood splits into two groups of normals
                    bool is_jump = false;  // ... with a jump between adjacent samples: a real crease
                    Vec3 mean_own = n_i, mean_other = Vec3::Zero();
                    if (lowest < cos_crease) {
                        Vec3 ma = normal_of(seed_a), mb = normal_of(seed_b);
                        group.assign(members, 0);
                        for (int iter = 0; iter < 3; ++iter) {
                            Vec3 sa = Vec3::Zero(), sb = Vec3::Zero();
                            for (size_t k = 0; k < members; ++k) {
                                group[k] = normal_of(k).dot(ma) >= normal_of(k).dot(mb) ? 0 : 1;
                                (group[k] == 0 ? sa : sb) += normal_of(k);
                            }
                            if (sa.norm() == 0.0 || sb.norm() == 0.0) break;
                            ma = sa.normalized();
                            mb = sb.normalized();
                        }
                        crease = ma.dot(mb) < cos_crease;
                        // A crease is a jump between adjacent samples; a smooth but tightly curved surface
                        // (a thin tube at a coarse resolution) spreads the same angle over the whole
                        // neighbourhood and has no such jump.
                        if (crease) {
                            bool jump = false;
                            for (size_t a = 0; a < members && !jump; ++a) {
                                const int au = a == 0 ? 0 : nb[a - 1].du, av = a == 0 ? 0 : nb[a - 1].dv;
                                if (std::abs(au) > 1 || std::abs(av) > 1) continue;
                                for (size_t b = a + 1; b < members && !jump; ++b) {
                                    const int bu = nb[b - 1].du, bv = nb[b - 1].dv;
                                    if (std::abs(bu - au) > 1 || std::abs(bv - av) > 1) continue;
                                    jump = normal_of(a).dot(normal_of(b)) < cos_crease;
                                }
                            }
                            is_jump = jump;
                        }
                        if (crease) {
                            const bool own_is_a = n_i.dot(ma) >= n_i.dot(mb);
                            mean_own = own_is_a ? ma : mb;
                            mean_other = own_is_a ? mb : ma;
                        }
                    }
                    if (crease && is_jump) {
                        bool corner = false;
                        for (size_t k = 0; k < members && !corner; ++k)
                            corner = normal_of(k).dot(mean_own) < cos_crease && normal_of(k).dot(mean_other) < cos_crease;
                        Vec3 d = mean_own.cross(mean_other);
                        d -= n_i * n_i.dot(d);
                        if (!corner && d.norm() > 1e-6) out.crease_direction[vi][s] = d.normalized().cast<float>();
                    }

                    // Shape operator on the sample's own side of any crease: dn = S dx in the tangent frame,
                    // S = [[a, b], [b, c]], least squares over the neighbours.
                    const field_detail::TangentFrame f = field_detail::tangent_frame(n_i);
                    Eigen::Matrix3d M = Eigen::Matrix3d::Zero();
                    Eigen::Vector3d rhs = Eigen::Vector3d::Zero();
                    int used = 0;
                    for (const Neighbour& q : nb) {
                        const Vec3& n_j = g.normal[q.sample];
                        if (crease && (n_j.dot(mean_own) < n_j.dot(mean_other) || n_j.dot(mean_own) < cos_crease)) continue;
                        const Vec3 dx3 = g.point[q.sample] - g.point[s];
                        const Vec3 dn3 = n_j - n_i;
                        const double x = dx3.dot(f.e1), y = dx3.dot(f.e2);
                        const double nx = dn3.dot(f.e1), ny = dn3.dot(f.e2);
                        // Rows (x, y, 0) . (a, b, c) = nx and (0, x, y) . (a, b, c) = ny.
                        const Eigen::Vector3d r1(x, y, 0.0), r2(0.0, x, y);
                        M += r1 * r1.transpose() + r2 * r2.transpose();
                        rhs += r1 * nx + r2 * ny;
                        ++used;
                    }
                    if (used < 2) continue;
                    // Collinear neighbours (a one-pixel strip) leave S undetermined: require a well-conditioned fit.
                    Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d> conditioning(M, Eigen::EigenvaluesOnly);
                    if (!(conditioning.eigenvalues()[0] > 1e-3 * conditioning.eigenvalues()[2])) continue;
                    const Eigen::Vector3d abc = M.ldlt().solve(rhs);
                    Eigen::Matrix2d S;
                    S << abc[0], abc[1], abc[1], abc[2];
                    Eigen::SelfAdjointEigenSolver<Eigen::Matrix2d> eig(S);
                    const int big = std::abs(eig.eigenvalues()[1]) >= std::abs(eig.eigenvalues()[0]) ? 1 : 0;
                    const double k1 = std::abs(eig.eigenvalues()[big]), k2 = std::abs(eig.eigenvalues()[1 - big]);
                    const double noise = options.curvature_noise_deg * kDegree / (r * g.footprint[s]);
                    if (!(k1 > noise)) continue;  // flat within the noise: no direction
                    const Eigen::Vector2d e = eig.eigenvectors().col(big);
                    out.principal_direction[vi][s] = (f.e1 * e[0] + f.e2 * e[1]).normalized().cast<float>();
                    const double spread = k1 - k2;
                    const double damping = noise > 0.0 ? std::clamp((spread - noise) / noise, 0.0, 1.0) : 1.0;
                    out.anisotropy[vi][s] = float(spread / (k1 + k2) * damping);
                }
            }
        });
    }
    return out;
}

}  // namespace rangequad
