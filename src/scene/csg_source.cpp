#include "rangequad/scene/csg_source.h"

#include <algorithm>
#include <cmath>
#include <limits>
#include <sstream>

#include "rangequad/core/error.h"

namespace rangequad {
namespace {

// The ray's parameter interval inside box b (empty if lo > hi).
void clip_to_box(const Ray& ray, const Box3& b, double& lo, double& hi) {
    for (int i = 0; i < 3; ++i) {
        const double d = ray.direction[i];
        const double o = ray.origin[i];
        if (d == 0.0) {
            if (o < b.min()[i] || o > b.max()[i]) {
                lo = 1.0, hi = 0.0;
                return;
            }
            continue;
        }
        double t0 = (b.min()[i] - o) / d, t1 = (b.max()[i] - o) / d;
        if (t0 > t1) std::swap(t0, t1);
        lo = std::max(lo, t0);
        hi = std::min(hi, t1);
    }
}

// A root of f in [a, b], where f(a) and f(b) have opposite signs (f < 0 counts as inside), by the Illinois
// method (modified regula falsi: safe like bisection, superlinear in practice). Stops when the interval or
// the secant's estimate of the remaining error is below tol.
template <class F>
double illinois_root(const F& f, double a, double fa, double b, double fb, double tol) {
    int side = 0;
    for (int it = 0; it < 100 && b - a > tol; ++it) {
        double c = (a * fb - b * fa) / (fb - fa);
        if (!(c > a && c < b)) c = 0.5 * (a + b);
        const double fc = f(c);
        if (std::abs(fc) * (b - a) <= tol * std::abs(fb - fa)) return c;
        if ((fc < 0.0) == (fb < 0.0)) {
            b = c, fb = fc;
            if (side == -1) fa *= 0.5;
            side = -1;
        } else {
            a = c, fa = fc;
            if (side == 1) fb *= 0.5;
            side = 1;
        }
    }
    return 0.5 * (a + b);
}

}  // namespace

CsgSource::CsgSource(SdfNodePtr root, std::string name, const CsgSourceOptions& options)
    : root_(std::move(root)), name_(std::move(name)), options_(options) {
    if (!root_) throw InputError(name_ + ": the scene has no solid");
    bounds_ = root_->bounds();
    if (bounds_.isEmpty()) throw InputError(name_ + ": the solid is empty (an intersection of disjoint parts?)");
    if (!bounds_.min().allFinite() || !bounds_.max().allFinite())
        throw InputError(name_ + ": the solid is unbounded (intersect a half_space with a bounded solid)");
    diagonal_ = bounds_.diagonal().norm();
    // A little slack so rays starting on the box faces see surfaces lying on them.
    const double pad = 1e-6 * diagonal_ + 1e-12;
    bounds_.min().array() -= pad;
    bounds_.max().array() += pad;
}

std::string CsgSource::description() const {
    std::ostringstream s;
    s << "csg " << name_ << ": " << root_->primitive_count() << " primitives";
    return s.str();
}

void CsgSource::intersect_all(const Ray& ray, double t_min, double t_max, std::vector<RayHit>& hits) const {
    hits.clear();
    double lo = t_min, hi = t_max;
    clip_to_box(ray, bounds_, lo, hi);
    if (!(lo <= hi)) return;
    const SdfNode& f = *root_;
    const double min_step = options_.min_feature * diagonal_;
    const double tol = options_.root_tolerance * diagonal_;

    // Relaxed sphere tracing (after Keinert et al. 2014): try a step longer than |f0|, predicted from the
    // slope seen so far, and keep it only if the unbounding spheres at both ends still cover the step
    // (|f0| + |f1| >= step) and the sign did not change; a covered step can hide no surface, so the march
    // stays as safe as plain sphere tracing. Otherwise the safe step max(|f0|, min_step) is taken.
    double t0 = lo;
    double f0 = f.evaluate(ray.at(t0));
    double slope = 0.0;  // d|f|/dt estimated from the last step (-1 approaching head-on, +1 leaving)
    while (t0 < hi) {
        const double safe = std::max(std::abs(f0), min_step);
        double t1, f1;
        const double omega = std::clamp(0.9 * 2.0 / (1.0 - std::min(slope, 0.95)), 1.0, 8.0);
        const double relaxed = std::abs(f0) * omega;
        if (relaxed > safe) {
            t1 = std::min(t0 + relaxed, hi);
            f1 = f.evaluate(ray.at(t1));
            if ((f0 < 0.0) != (f1 < 0.0) || std::abs(f0) + std::abs(f1) < t1 - t0) {
                t1 = std::min(t0 + safe, hi);
                f1 = f.evaluate(ray.at(t1));
            }
        } else {
            t1 = std::min(t0 + safe, hi);
            f1 = f.evaluate(ray.at(t1));
        }
        if (t1 > t0) slope = (std::abs(f1) - std::abs(f0)) / (t1 - t0);
        if ((f0 < 0.0) != (f1 < 0.0)) {
            // Bracketed a crossing in [t0, t1].
            RayHit hit;
            hit.t = illinois_root([&](double t) { return f.evaluate(ray.at(t)); }, t0, f0, t1, f1, tol);
            Vec3 g;
            f.evaluate(ray.at(hit.t), &g);
            const double n = g.norm();
            hit.normal = n > 0.0 ? Vec3(g / n) : Vec3(-ray.direction);
            // The normal must agree with the crossing's direction (entering: against the ray).
            const bool entering = f1 < 0.0;
            if ((hit.normal.dot(ray.direction) < 0.0) != entering) {
                // Near-tangent or at a crease the gradient can disagree in sign: keep its tangential part and
                // tilt it just enough to the side the crossing says.
                Vec3 tangential = hit.normal - hit.normal.dot(ray.direction) * ray.direction;
                tangential += (entering ? -1e-3 : 1e-3) * ray.direction;
                hit.normal = tangential.normalized();
            }
            hits.push_back(hit);
        }
        t0 = t1;
        f0 = f1;
    }
}

Vec3 CsgSource::closest_point(const Vec3& p) const {
    // Projection along the gradient: one step for an exact distance. Where f is only a bound (CSG creases)
    // the steps can zigzag across the surface; then the last pair of iterates on opposite sides brackets it
    // and the crossing on that segment is refined instead.
    const double tol = 1e-9 * diagonal_;
    Vec3 q = p;
    Vec3 g;
    double v = root_->evaluate(q, &g);
    for (int it = 0; it < 30; ++it) {
        const double g2 = g.squaredNorm();
        if (std::abs(v) <= tol || g2 == 0.0) return q;
        const Vec3 next = q - v * g / g2;
        Vec3 g_next;
        const double v_next = root_->evaluate(next, &g_next);
        if ((v < 0.0) != (v_next < 0.0) && std::abs(v_next) > tol) {
            // Bracketed on the segment [q, next].
            const Vec3 d = next - q;
            const double len = d.norm();
            const double w = illinois_root([&](double x) { return root_->evaluate(q + x * d); }, 0.0, v, 1.0, v_next,
                                           tol / len);
            return q + w * d;
        }
        q = next, v = v_next, g = g_next;
    }
    // Still zigzagging into a crease from one side (the gradient jumps there, so no single direction is
    // reliable): the nearest crossing along the 26 cube directions and the gradient line.
    std::vector<Vec3> dirs;
    if (g.squaredNorm() > 0.0) dirs.push_back(g.normalized()), dirs.push_back(-g.normalized());
    for (int x = -1; x <= 1; ++x)
        for (int y = -1; y <= 1; ++y)
            for (int z = -1; z <= 1; ++z)
                if (x || y || z) dirs.push_back(Vec3(x, y, z).normalized());
    std::vector<RayHit> hits;
    double best = std::numeric_limits<double>::infinity();
    Vec3 best_point = q;
    for (const Vec3& d : dirs) {
        intersect_all(Ray{q, d}, 0.0, std::min(best, diagonal_), hits);
        if (!hits.empty() && hits.front().t < best) best = hits.front().t, best_point = q + best * d;
    }
    return best_point;
}

}  // namespace rangequad
