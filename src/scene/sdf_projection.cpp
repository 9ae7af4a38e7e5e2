// projection() of a solid onto z = 0 as a planar signed distance (see sdf_2d.h).
#include <algorithm>
#include <cmath>
#include <limits>
#include <utility>
#include <vector>

#include <tbb/blocked_range.h>
#include <tbb/parallel_for.h>

#include "rangequad/core/error.h"
#include "rangequad/scene/sdf_2d.h"

namespace rangequad {
namespace {

// min over z of f(x, y, z) to within `tolerance`, by branch and bound: an interval of length L holds no
// value below f(middle) - L/2, so intervals that cannot beat the best value so far are dropped.
double shadow_value(const SdfNode& solid, double x, double y, double z0, double z1, double tolerance) {
    auto f = [&](double z) { return solid.evaluate(Vec3(x, y, z)); };
    struct Interval {
        double lo, hi, value;  // value at the middle
    };
    std::vector<Interval> stack{{z0, z1, f(0.5 * (z0 + z1))}};
    double best = stack.back().value;
    while (!stack.empty()) {
        const Interval i = stack.back();
        stack.pop_back();
        if (i.value - 0.5 * (i.hi - i.lo) >= best - tolerance) continue;
        const double m = 0.5 * (i.lo + i.hi);
        for (const auto& [lo, hi] : {std::pair{i.lo, m}, std::pair{m, i.hi}}) {
            const double v = f(0.5 * (lo + hi));
            best = std::min(best, v);
            stack.push_back({lo, hi, v});
        }
    }
    return best;
}

class Slice2 final : public Sdf2Node {
public:
    Slice2(SdfNodePtr solid, const Box2& box, double reach) : solid_(std::move(solid)), box_(box), reach_(reach) {}
    double evaluate(const Vec2& p) const override { return solid_->evaluate(Vec3(p.x(), p.y(), 0.0)); }
    Box2 bounds() const override { return box_; }
    double reach() const override { return reach_; }

private:
    SdfNodePtr solid_;
    Box2 box_;
    double reach_;
};

// The shadow, sampled once on a grid over the solid's box (each sample a branch and bound over z, which costs
// tens of evaluations of the solid: far too many per query), read back by bilinear interpolation. That has a
// gradient up to sqrt(2) times the samples' Lipschitz bound, hence the division; beyond the box the distance to
// it bounds the value from below.
class Shadow2 final : public Sdf2Node {
public:
    Shadow2(const SdfNode& solid, const Box3& b, double reach) : reach_(reach) {
        box_ = Box2(b.min().head<2>(), b.max().head<2>());
        const double side = std::max(box_.sizes().maxCoeff(), 1e-12);
        h_ = side / kSamplesAlong;
        // One cell of margin all round, so the boundary of the shadow is inside the sampled grid.
        origin_ = box_.min() - Vec2::Constant(h_);
        nx_ = int(std::ceil(box_.sizes().x() / h_)) + 3;
        ny_ = int(std::ceil(box_.sizes().y() / h_)) + 3;
        values_.resize(size_t(nx_) * size_t(ny_));
        const double tolerance = 0.05 * h_;  // well under the interpolation error
        tbb::parallel_for(tbb::blocked_range<int>(0, ny_), [&](const tbb::blocked_range<int>& r) {
            for (int j = r.begin(); j != r.end(); ++j)
                for (int i = 0; i < nx_; ++i)
                    values_[size_t(j) * size_t(nx_) + size_t(i)] = float(
                        shadow_value(solid, origin_.x() + i * h_, origin_.y() + j * h_, b.min().z(), b.max().z(), tolerance));
        });
    }
    double evaluate(const Vec2& p) const override {
        const Vec2 lo = origin_, hi = origin_ + h_ * Vec2(nx_ - 1, ny_ - 1);
        const Vec2 c = p.cwiseMax(lo).cwiseMin(hi);
        const double outside = (p - c).norm();
        const double u = (c.x() - lo.x()) / h_, v = (c.y() - lo.y()) / h_;
        const int i = std::min(int(u), nx_ - 2), j = std::min(int(v), ny_ - 2);
        const double s = u - i, t = v - j;
        auto at = [&](int a, int b) { return double(values_[size_t(b) * size_t(nx_) + size_t(a)]); };
        const double value = ((1 - s) * (1 - t) * at(i, j) + s * (1 - t) * at(i + 1, j) + (1 - s) * t * at(i, j + 1) +
                              s * t * at(i + 1, j + 1)) / std::sqrt(2.0);
        // The grid's margin lies outside the shadow, so beyond the grid the value only grows.
        return outside > 0.0 ? std::max(outside, value) : value;
    }
    Box2 bounds() const override { return box_; }
    double reach() const override { return reach_; }

private:
    static constexpr int kSamplesAlong = 384;
    Box2 box_;
    Vec2 origin_;
    double h_ = 0, reach_ = 0;
    int nx_ = 0, ny_ = 0;
    std::vector<float> values_;
};

}  // namespace

Sdf2Ptr make_projection_2d(SdfNodePtr solid, bool cut) {
    const Box3 b = solid->bounds();
    if (!b.min().allFinite() || !b.max().allFinite())
        throw InputError("projection(): the solid is unbounded (a half-space)");
    const Box2 box(b.min().head<2>(), b.max().head<2>());
    // The box's corner farthest from the origin bounds every boundary point's distance to it.
    const double reach = box.min().cwiseAbs().cwiseMax(box.max().cwiseAbs()).norm();
    if (cut) return std::make_shared<Slice2>(std::move(solid), box, reach);
    return std::make_shared<Shadow2>(*solid, b, reach);
}

}  // namespace rangequad
