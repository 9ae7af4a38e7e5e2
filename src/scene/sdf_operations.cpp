// CSG operations and transforms over 1-Lipschitz distance functions.
#include <algorithm>
#include <cmath>
#include <limits>

#include <Eigen/LU>
#include <Eigen/SVD>

#include "rangequad/core/error.h"
#include "rangequad/core/triangle_geometry.h"
#include "rangequad/scene/sdf.h"

namespace rangequad {
namespace {

constexpr double kInf = std::numeric_limits<double>::infinity();


bool is_bounded(const Box3& b) { return !b.isEmpty() && b.min().allFinite() && b.max().allFinite(); }

struct Child {
    SdfNodePtr node;
    Box3 box;
};

std::vector<Child> with_boxes(const std::vector<SdfNodePtr>& nodes) {
    std::vector<Child> out;
    for (const auto& n : nodes) out.push_back({n, n->bounds()});
    return out;
}

int count_primitives(const std::vector<SdfNodePtr>& c) {
    int n = 0;
    for (const auto& x : c) n += x->primitive_count();
    return n;
}

int count_primitives(const std::vector<Child>& c) {
    int n = 0;
    for (const auto& x : c) n += x.node->primitive_count();
    return n;
}

// min over children. A child whose box is farther than the current minimum cannot lower it (its solid is
// at least that far away), so it is skipped; once the point is inside a child the rest are skipped too
// (the sign is settled and the depth inside that child bounds the depth inside the union). Either way the
// value keeps the right sign and stays a safe marching step.
class Union final : public SdfNode {
public:
    explicit Union(std::vector<SdfNodePtr> c) : children_(with_boxes(c)) {
        for (const auto& x : children_) box_.extend(x.box);
    }
    double evaluate(const Vec3& p, Vec3* g) const override {
        double best = kInf;
        const SdfNode* arg = nullptr;
        for (const auto& c : children_) {
            // Once inside a child nothing can change the sign, and the value so far is a safe step.
            if (best <= 0.0 || squared_distance_to_box(c.box, p) >= best * best) continue;
            const double v = c.node->evaluate(p, nullptr);
            if (v < best) best = v, arg = c.node.get();
        }
        if (g) arg->evaluate(p, g);
        return best;
    }
    Box3 bounds() const override { return box_; }
    bool exact() const override { return false; }
    int primitive_count() const override { return count_primitives(children_); }

private:
    std::vector<Child> children_;
    Box3 box_;
};

class Intersection final : public SdfNode {
public:
    explicit Intersection(std::vector<SdfNodePtr> c) : children_(std::move(c)) {
        box_ = children_.front()->bounds();
        for (size_t i = 1; i < children_.size(); ++i) box_ = box_.intersection(children_[i]->bounds());
    }
    double evaluate(const Vec3& p, Vec3* g) const override {
        double best = -kInf;
        const SdfNode* arg = nullptr;
        for (const auto& c : children_) {
            const double v = c->evaluate(p, nullptr);
            if (v > best) best = v, arg = c.get();
        }
        if (g) arg->evaluate(p, g);
        return best;
    }
    Box3 bounds() const override { return box_; }
    bool exact() const override { return false; }
    int primitive_count() const override { return count_primitives(children_); }

private:
    std::vector<SdfNodePtr> children_;
    Box3 box_;
};

// max(f0, -f1, -f2, ...). A subtracted child whose box is a distance b > 0 away contributes at most -b
// (its solid is at least b away), so it is skipped while -b cannot raise the current maximum.
class Difference final : public SdfNode {
public:
    explicit Difference(std::vector<SdfNodePtr> c) : children_(with_boxes(c)) {}
    double evaluate(const Vec3& p, Vec3* g) const override {
        double best = children_.front().node->evaluate(p, nullptr);
        const SdfNode* arg = children_.front().node.get();
        bool negate = false;
        for (size_t i = 1; i < children_.size(); ++i) {
            const Child& c = children_[i];
            // Skip when b > 0 and -b <= best, i.e. b >= -best.
            const double b2 = squared_distance_to_box(c.box, p);
            if (b2 > 0.0 && (best >= 0.0 || b2 >= best * best)) continue;
            const double v = -c.node->evaluate(p, nullptr);
            if (v > best) best = v, arg = c.node.get(), negate = true;
        }
        if (g) {
            arg->evaluate(p, g);
            if (negate) *g = -*g;
        }
        return best;
    }
    Box3 bounds() const override { return children_.front().box; }
    bool exact() const override { return false; }
    int primitive_count() const override { return count_primitives(children_); }

private:
    std::vector<Child> children_;
};

// Polynomial smooth minimum, folded over the children. Its partial derivatives are convex weights, so it
// stays 1-Lipschitz; it lies at most radius/4 below min, so the solid grows by at most that much.
class SmoothUnion final : public SdfNode {
public:
    SmoothUnion(std::vector<SdfNodePtr> c, double k) : children_(std::move(c)), k_(k) {
        for (const auto& x : children_) box_.extend(x->bounds());
        box_.min().array() -= k_;
        box_.max().array() += k_;
    }
    double evaluate(const Vec3& p, Vec3* g) const override {
        Vec3 ga, gb;
        double a = children_.front()->evaluate(p, g ? &ga : nullptr);
        for (size_t i = 1; i < children_.size(); ++i) {
            const double b = children_[i]->evaluate(p, g ? &gb : nullptr);
            const double h = std::max(k_ - std::abs(a - b), 0.0) / k_;
            const double lo = std::min(a, b);
            if (g) {
                const double w_small = 1.0 - 0.5 * h, w_large = 0.5 * h;
                ga = a <= b ? Vec3(w_small * ga + w_large * gb) : Vec3(w_small * gb + w_large * ga);
            }
            a = lo - h * h * k_ * 0.25;
        }
        if (g) *g = ga;
        return a;
    }
    Box3 bounds() const override { return box_; }
    bool exact() const override { return false; }
    int primitive_count() const override { return count_primitives(children_); }

private:
    std::vector<SdfNodePtr> children_;
    double k_;
    Box3 box_;
};

// f(A^-1 p) * sigma_min(A): dividing by the Lipschitz constant of p -> A^-1 p keeps the result 1-Lipschitz,
// and for a similarity (rigid motion times uniform scale) the result is the exact distance.
class Transform final : public SdfNode {
public:
    Transform(SdfNodePtr child, const Mat4& parent_from_child) : child_(std::move(child)) {
        const Mat3 a = parent_from_child.topLeftCorner<3, 3>();
        const Vec3 t = parent_from_child.topRightCorner<3, 1>();
        linear_inv_ = a.inverse();
        offset_inv_ = -linear_inv_ * t;
        const Eigen::JacobiSVD<Mat3> svd(a);
        const Vec3 s = svd.singularValues();
        scale_ = s.minCoeff();
        similarity_ = s.maxCoeff() - s.minCoeff() <= 1e-12 * s.maxCoeff();
        gradient_map_ = scale_ * linear_inv_.transpose();
        const Box3 cb = child_->bounds();
        if (!is_bounded(cb)) {
            box_ = cb;
        } else {
            for (int i = 0; i < 8; ++i) box_.extend(a * cb.corner(Box3::CornerType(i)) + t);
        }
    }
    double evaluate(const Vec3& p, Vec3* g) const override {
        const Vec3 q = linear_inv_ * p + offset_inv_;
        if (!g) return scale_ * child_->evaluate(q, nullptr);
        Vec3 gc;
        const double v = child_->evaluate(q, &gc);
        *g = gradient_map_ * gc;
        return scale_ * v;
    }
    Box3 bounds() const override { return box_; }
    bool exact() const override { return similarity_ && child_->exact(); }
    int primitive_count() const override { return child_->primitive_count(); }

private:
    SdfNodePtr child_;
    Mat3 linear_inv_;
    Vec3 offset_inv_;
    Mat3 gradient_map_;
    double scale_ = 1.0;
    bool similarity_ = true;
    Box3 box_;
};

void require_children(const std::vector<SdfNodePtr>& c, size_t least, const char* op) {
    if (c.size() < least)
        throw InputError(std::string(op) + " needs at least " + std::to_string(least) + " child" +
                         (least > 1 ? "ren" : "") + ", got " + std::to_string(c.size()));
    for (const auto& n : c)
        if (!n) throw InputError(std::string(op) + ": a child is empty");
}

}  // namespace

SdfNodePtr make_union(std::vector<SdfNodePtr> children) {
    require_children(children, 1, "union");
    if (children.size() == 1) return children.front();
    return std::make_shared<Union>(std::move(children));
}

SdfNodePtr make_intersection(std::vector<SdfNodePtr> children) {
    require_children(children, 1, "intersection");
    if (children.size() == 1) return children.front();
    return std::make_shared<Intersection>(std::move(children));
}

SdfNodePtr make_difference(std::vector<SdfNodePtr> children) {
    require_children(children, 1, "difference");
    if (children.size() == 1) return children.front();
    return std::make_shared<Difference>(std::move(children));
}

SdfNodePtr make_smooth_union(std::vector<SdfNodePtr> children, double radius) {
    require_children(children, 1, "smooth_union");
    if (!(radius > 0.0) || !std::isfinite(radius))
        throw InputError("smooth_union radius must be positive, got " + std::to_string(radius));
    if (children.size() == 1) return children.front();
    return std::make_shared<SmoothUnion>(std::move(children), radius);
}

SdfNodePtr make_transform(SdfNodePtr child, const Mat4& parent_from_child) {
    if (!child) throw InputError("transform: the child is empty");
    if (!parent_from_child.allFinite()) throw InputError("transform matrix has non-finite entries");
    const Eigen::RowVector4d last = parent_from_child.row(3);
    if (!last.isApprox(Eigen::RowVector4d(0, 0, 0, 1), 1e-12))
        throw InputError("transform matrix must be affine (last row 0 0 0 1)");
    const Mat3 a = parent_from_child.topLeftCorner<3, 3>();
    const Eigen::JacobiSVD<Mat3> svd(a);
    const Vec3 s = svd.singularValues();
    if (!(s.minCoeff() > 1e-12 * std::max(1.0, s.maxCoeff())))
        throw InputError("transform matrix is singular (a scale of zero?)");
    if (parent_from_child.isIdentity(0.0)) return child;
    return std::make_shared<Transform>(std::move(child), parent_from_child);
}

}  // namespace rangequad
