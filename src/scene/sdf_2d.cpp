// Planar signed distances and the extrusions built from them (see sdf_2d.h for the Lipschitz bounds).
#include "rangequad/scene/sdf_2d.h"

#include <algorithm>
#include <cmath>
#include <limits>
#include <string>

#include <Eigen/LU>
#include <Eigen/SVD>

#include "rangequad/core/error.h"

namespace rangequad {
namespace {

constexpr double kInf = std::numeric_limits<double>::infinity();
constexpr double kPi = 3.14159265358979323846;

double box_distance_3d(const Box3& b, const Vec3& p) {
    const Vec3 c = b.center(), h = 0.5 * b.sizes();
    const Vec3 q = (p - c).cwiseAbs() - h;
    return q.cwiseMax(0.0).norm() + std::min(q.maxCoeff(), 0.0);
}

// Central-difference gradient, for nodes whose analytic gradient is not worth deriving (it is only needed
// at hits, for normals).
Vec3 numeric_gradient(const SdfNode& n, const Vec3& p, double h) {
    Vec3 g;
    for (int i = 0; i < 3; ++i) {
        Vec3 a = p, b = p;
        a[i] += h, b[i] -= h;
        g[i] = (n.evaluate(a) - n.evaluate(b)) / (2 * h);
    }
    const double len = g.norm();
    return len > 0 ? Vec3(g / len) : Vec3::UnitZ();
}

double box_reach(const Box2& b) {
    return std::max({b.min().norm(), b.max().norm(), Vec2(b.min().x(), b.max().y()).norm(),
                     Vec2(b.max().x(), b.min().y()).norm()});
}

class Circle2 final : public Sdf2Node {
public:
    explicit Circle2(double r) : r_(r) {}
    double evaluate(const Vec2& p) const override { return p.norm() - r_; }
    Box2 bounds() const override { return Box2(Vec2(-r_, -r_), Vec2(r_, r_)); }
    double reach() const override { return r_; }

private:
    double r_;
};

class Polygon2 final : public Sdf2Node {
public:
    explicit Polygon2(const std::vector<std::vector<Vec2>>& rings) {
        for (const auto& r : rings)
            for (const auto& v : r) box_.extend(v), reach_ = std::max(reach_, v.norm());
        for (const auto& ring : rings)
            for (size_t i = 0, j = ring.size() - 1; i < ring.size(); j = i++) edges_.push_back({ring[j], ring[i]});
        if (edges_.size() > kDirectEdges) build_index();
    }
    // Distance to the nearest edge; inside by even-odd crossings of the ray towards +x. Polygons of many
    // edges (text, imported drawings) find both through an index, with the same arithmetic per edge.
    double evaluate(const Vec2& p) const override {
        double d2 = kInf;
        bool inside = false;
        if (nodes_.empty()) {
            for (const Edge& e : edges_) d2 = std::min(d2, e.squared_distance(p)), inside ^= e.crosses_right_of(p);
        } else {
            d2 = nearest_squared_distance(p);
            const double t = (p.y() - box_.min().y()) / bin_height_;
            if (t >= 0.0 && t < double(bins_.size() - 1))
                for (uint32_t e = bins_[size_t(t)]; e < bins_[size_t(t) + 1]; ++e) inside ^= edges_[bin_edges_[e]].crosses_right_of(p);
        }
        const double d = std::sqrt(d2);
        return inside ? -d : d;
    }
    Box2 bounds() const override { return box_; }
    double reach() const override { return reach_; }

private:
    struct Edge {
        Vec2 a, b;
        double squared_distance(const Vec2& p) const {
            const Vec2 e = b - a, w = p - a;
            const double ee = e.squaredNorm();
            const double t = ee > 0 ? std::clamp(w.dot(e) / ee, 0.0, 1.0) : 0.0;
            return (w - t * e).squaredNorm();
        }
        bool crosses_right_of(const Vec2& p) const {
            if ((a.y() > p.y()) == (b.y() > p.y())) return false;
            return p.x() < a.x() + (p.y() - a.y()) / (b.y() - a.y()) * (b.x() - a.x());
        }
    };
    struct Node {
        Box2 box;
        uint32_t first = 0, count = 0;  // leaf: edges [first, first + count) of order_
        uint32_t left = 0, right = 0;   // inner: children
    };
    static constexpr size_t kDirectEdges = 32, kLeafEdges = 4;

    void build_index() {
        // Distance: a bounding-volume hierarchy over the edges (median splits of the longer side).
        order_.resize(edges_.size());
        for (uint32_t i = 0; i < order_.size(); ++i) order_[i] = i;
        build_node(0, uint32_t(order_.size()));
        // Crossings: horizontal bins over the box; each edge is listed in every bin its y range meets, so
        // the edges a ray at height y may cross are those of y's bin.
        const size_t nb = std::clamp<size_t>(size_t(std::sqrt(double(edges_.size()))), 8, 4096);
        bin_height_ = std::max(box_.sizes().y(), 1e-300) / double(nb);
        std::vector<std::vector<uint32_t>> lists(nb);
        for (uint32_t i = 0; i < edges_.size(); ++i) {
            const double lo = std::min(edges_[i].a.y(), edges_[i].b.y()), hi = std::max(edges_[i].a.y(), edges_[i].b.y());
            const size_t b0 = size_t(std::clamp((lo - box_.min().y()) / bin_height_, 0.0, double(nb - 1)));
            const size_t b1 = size_t(std::clamp((hi - box_.min().y()) / bin_height_, 0.0, double(nb - 1)));
            for (size_t b = b0; b <= b1; ++b) lists[b].push_back(i);
        }
        bins_.assign(1, 0);
        for (const auto& l : lists) {
            bin_edges_.insert(bin_edges_.end(), l.begin(), l.end());
            bins_.push_back(uint32_t(bin_edges_.size()));
        }
    }
    uint32_t build_node(uint32_t begin, uint32_t end) {
        const uint32_t id = uint32_t(nodes_.size());
        nodes_.emplace_back();
        Box2 box;
        for (uint32_t i = begin; i < end; ++i) box.extend(edges_[order_[i]].a), box.extend(edges_[order_[i]].b);
        nodes_[id].box = box;
        if (end - begin <= kLeafEdges) {
            nodes_[id].first = begin;
            nodes_[id].count = end - begin;
            return id;
        }
        const int axis = box.sizes().x() >= box.sizes().y() ? 0 : 1;
        const uint32_t mid = begin + (end - begin) / 2;
        std::nth_element(order_.begin() + begin, order_.begin() + mid, order_.begin() + end, [&](uint32_t x, uint32_t y) {
            const double cx = edges_[x].a[axis] + edges_[x].b[axis], cy = edges_[y].a[axis] + edges_[y].b[axis];
            return cx < cy || (cx == cy && x < y);
        });
        const uint32_t left = build_node(begin, mid), right = build_node(mid, end);
        nodes_[id].left = left;
        nodes_[id].right = right;
        return id;
    }
    double nearest_squared_distance(const Vec2& p) const {
        double best = kInf;
        uint32_t stack[64];
        int top = 0;
        stack[top++] = 0;
        while (top > 0) {
            const Node& n = nodes_[stack[--top]];
            if (n.box.squaredExteriorDistance(p) >= best) continue;
            if (n.count > 0) {
                for (uint32_t i = n.first; i < n.first + n.count; ++i) best = std::min(best, edges_[order_[i]].squared_distance(p));
                continue;
            }
            // Nearer child last, so it is taken first.
            const double dl = nodes_[n.left].box.squaredExteriorDistance(p), dr = nodes_[n.right].box.squaredExteriorDistance(p);
            if (dl < dr) stack[top++] = n.right, stack[top++] = n.left;
            else stack[top++] = n.left, stack[top++] = n.right;
        }
        return best;
    }

    Box2 box_;
    double reach_ = 0.0;
    std::vector<Edge> edges_;
    std::vector<Node> nodes_;
    std::vector<uint32_t> order_;
    std::vector<uint32_t> bins_, bin_edges_;  // bin b's edges: bin_edges_[bins_[b] .. bins_[b + 1])
    double bin_height_ = 1.0;
};

enum class Op2 { Union, Intersection, Difference };

class Boolean2 final : public Sdf2Node {
public:
    Boolean2(Op2 op, std::vector<Sdf2Ptr> c) : op_(op), children_(std::move(c)) {
        box_ = children_.front()->bounds();
        for (size_t i = 1; i < children_.size(); ++i) {
            const Box2 b = children_[i]->bounds();
            if (op_ == Op2::Union) box_.extend(b);
            if (op_ == Op2::Intersection) box_ = box_.intersection(b);
        }
        for (const auto& x : children_) reach_ = std::max(reach_, x->reach());
    }
    double evaluate(const Vec2& p) const override {
        double v = children_.front()->evaluate(p);
        for (size_t i = 1; i < children_.size(); ++i) {
            const double w = children_[i]->evaluate(p);
            if (op_ == Op2::Union) v = std::min(v, w);
            else if (op_ == Op2::Intersection) v = std::max(v, w);
            else v = std::max(v, -w);
        }
        return v;
    }
    Box2 bounds() const override { return box_; }
    double reach() const override { return reach_; }

private:
    Op2 op_;
    std::vector<Sdf2Ptr> children_;
    Box2 box_;
    double reach_ = 0.0;
};

class Transform2 final : public Sdf2Node {
public:
    Transform2(Sdf2Ptr child, const Eigen::Matrix3d& m) : child_(std::move(child)) {
        const Eigen::Matrix2d a = m.topLeftCorner<2, 2>();
        const Vec2 t = m.topRightCorner<2, 1>();
        inv_ = a.inverse();
        off_ = -inv_ * t;
        const Eigen::JacobiSVD<Eigen::Matrix2d> svd(a);
        scale_ = svd.singularValues().minCoeff();
        const Box2 cb = child_->bounds();
        for (int i = 0; i < 4; ++i) box_.extend(a * cb.corner(Box2::CornerType(i)) + t);
        reach_ = svd.singularValues().maxCoeff() * child_->reach() + t.norm();
    }
    double evaluate(const Vec2& p) const override { return scale_ * child_->evaluate(inv_ * p + off_); }
    Box2 bounds() const override { return box_; }
    double reach() const override { return reach_; }

private:
    Sdf2Ptr child_;
    Eigen::Matrix2d inv_;
    Vec2 off_;
    double scale_ = 1.0;
    Box2 box_;
    double reach_ = 0.0;
};

class Offset2 final : public Sdf2Node {
public:
    Offset2(Sdf2Ptr child, double r) : child_(std::move(child)), r_(r) {
        box_ = child_->bounds();
        box_.min().array() -= std::max(r_, 0.0);
        box_.max().array() += std::max(r_, 0.0);
    }
    double evaluate(const Vec2& p) const override { return child_->evaluate(p) - r_; }
    Box2 bounds() const override { return box_; }
    double reach() const override { return child_->reach() + std::abs(r_); }

private:
    Sdf2Ptr child_;
    double r_;
    Box2 box_;
};

// Exact combination of a 2D distance and a slab distance (the 2D analogue of the box distance).
inline double combine(double a, double b) {
    const double oa = std::max(a, 0.0), ob = std::max(b, 0.0);
    return std::sqrt(oa * oa + ob * ob) + std::min(std::max(a, b), 0.0);
}

class LinearExtrude final : public SdfNode {
public:
    LinearExtrude(Sdf2Ptr shape, const LinearExtrudeOptions& o) : shape_(std::move(shape)), o_(o) {
        z0_ = o_.center ? -0.5 * o_.height : 0.0;
        twist_rad_ = o_.twist * kPi / 180.0;
        plain_ = o_.twist == 0.0 && o_.scale.x() == 1.0 && o_.scale.y() == 1.0;
        // Bounds: the shape's reach covers every rotation; scaled by the larger of 1 and the top scale.
        const Box2 sb = shape_->bounds();
        if (plain_) {
            box_ = Box3(Vec3(sb.min().x(), sb.min().y(), z0_), Vec3(sb.max().x(), sb.max().y(), z0_ + o_.height));
        } else {
            const double s = std::max({1.0, o_.scale.x(), o_.scale.y()});
            const double r = s * box_reach(sb);
            box_ = Box3(Vec3(-r, -r, z0_), Vec3(r, r, z0_ + o_.height));
        }
        cull_box_ = box_;
        const double grow = 0.1 * box_.diagonal().norm();
        cull_box_.min().array() -= grow;
        cull_box_.max().array() += grow;
        const double rho = std::max({Vec2(cull_box_.min().x(), cull_box_.min().y()).norm(),
                                     Vec2(cull_box_.max().x(), cull_box_.max().y()).norm(),
                                     Vec2(cull_box_.min().x(), cull_box_.max().y()).norm(),
                                     Vec2(cull_box_.max().x(), cull_box_.min().y()).norm()});
        const Vec2 ds = (o_.scale - Vec2(1.0, 1.0)) / o_.height;
        const double dtheta = std::abs(twist_rad_) / o_.height;
        double lz;
        if (o_.scale.x() == o_.scale.y()) {
            lz = std::abs(ds.x()) * shape_->reach() + dtheta * rho;
        } else {
            const double s_lo = std::min({1.0, o_.scale.x(), o_.scale.y()});
            lz = ds.cwiseAbs().maxCoeff() * (2.0 * rho / std::max(s_lo, 1e-12) + shape_->reach()) + dtheta * rho;
        }
        inv_lipschitz_ = 1.0 / std::sqrt(1.0 + lz * lz);
        h_ = 1e-7 * box_.diagonal().norm();
    }
    double evaluate(const Vec3& p, Vec3* g) const override {
        if (g) *g = numeric_gradient(*this, p, h_);
        const double dz = std::abs(p.z() - (z0_ + 0.5 * o_.height)) - 0.5 * o_.height;
        if (plain_) return combine(shape_->evaluate(Vec2(p.x(), p.y())), dz);
        // Evaluated at the projection onto the grown box, where the Lipschitz bound holds (the projection is
        // 1-Lipschitz and fixes the solid), and never below the box distance: 1-Lipschitz everywhere.
        const double outer = box_distance_3d(box_, p);
        const Vec3 pc = p.cwiseMax(cull_box_.min()).cwiseMin(cull_box_.max());
        return std::max(outer, twisted(pc));
    }
    double twisted(const Vec3& p) const {
        const double dz = std::abs(p.z() - (z0_ + 0.5 * o_.height)) - 0.5 * o_.height;
        const double t = std::clamp((p.z() - z0_) / o_.height, 0.0, 1.0);
        const double sx = 1.0 + (o_.scale.x() - 1.0) * t, sy = 1.0 + (o_.scale.y() - 1.0) * t;
        const double s_min = std::min(sx, sy);
        // Scale 0: the shape has shrunk to a point, and s d2(p / s) tends to |p| (its distance).
        if (s_min <= 0.0) return combine(Vec2(p.x(), p.y()).norm() * inv_lipschitz_, dz);
        const double c = std::cos(twist_rad_ * t), s = std::sin(twist_rad_ * t);
        // Undo the clockwise twist (rotate counterclockwise by theta), then the scale.
        const Vec2 q((c * p.x() - s * p.y()) / sx, (s * p.x() + c * p.y()) / sy);
        return combine(s_min * shape_->evaluate(q) * inv_lipschitz_, dz);
    }
    Box3 bounds() const override { return box_; }
    bool exact() const override { return false; }
    int primitive_count() const override { return 1; }

private:
    Sdf2Ptr shape_;
    LinearExtrudeOptions o_;
    double z0_ = 0.0, twist_rad_ = 0.0, inv_lipschitz_ = 1.0, h_ = 1e-7;
    bool plain_ = true;
    Box3 box_, cull_box_;
};

class RotateExtrude final : public SdfNode {
public:
    RotateExtrude(Sdf2Ptr shape, bool mirror, int fragments, double sweep_rad, double sign)
        : shape_(std::move(shape)), mirror_(mirror), fragments_(fragments), sign_(sign) {
        const Box2 b = shape_->bounds();
        const double r = std::max(std::abs(b.min().x()), std::abs(b.max().x()));
        box_ = Box3(Vec3(-r, -r, b.min().y()), Vec3(r, r, b.max().y()));
        if (fragments_ > 0) {
            step_ = sweep_rad / fragments_;
            cos_half_ = std::cos(0.5 * step_);
        }
        h_ = 1e-7 * box_.diagonal().norm();
    }
    double evaluate(const Vec3& p, Vec3* g) const override {
        if (g) *g = numeric_gradient(*this, p, h_);
        double rho = std::sqrt(p.x() * p.x() + p.y() * p.y());
        double factor = 1.0;
        if (fragments_ > 0 && rho > 0.0) {
            // The polygonal radius within the sweep step containing p (steps start at +x).
            double phi = std::atan2(sign_ * p.y(), p.x());  // clockwise sweeps count steps clockwise
            if (phi < 0) phi += 2 * kPi;
            const double mid = (std::floor(phi / step_) + 0.5) * step_;
            rho = rho * std::cos(phi - mid) / cos_half_;
            factor = cos_half_;
        }
        return factor * shape_->evaluate(Vec2(mirror_ ? -rho : rho, p.z()));
    }
    Box3 bounds() const override { return box_; }
    bool exact() const override { return false; }
    int primitive_count() const override { return 1; }

private:
    Sdf2Ptr shape_;
    bool mirror_;
    int fragments_;
    double sign_;
    double step_ = 0.0, cos_half_ = 1.0, h_ = 1e-7;
    Box3 box_;
};

template <class T>
void require_2d_children(const std::vector<T>& c, const char* op) {
    if (c.empty()) throw InputError(std::string(op) + " needs at least one child");
    for (const auto& x : c)
        if (!x) throw InputError(std::string(op) + ": a child is empty");
}

}  // namespace

Sdf2Ptr make_circle_2d(double radius) {
    if (!(radius > 0.0) || !std::isfinite(radius))
        throw InputError("circle radius must be positive, got " + std::to_string(radius));
    return std::make_shared<Circle2>(radius);
}

Sdf2Ptr make_polygon_2d(std::vector<std::vector<Vec2>> rings) {
    if (rings.empty()) throw InputError("polygon needs at least one ring");
    for (size_t i = 0; i < rings.size(); ++i) {
        if (rings[i].size() < 3)
            throw InputError("polygon ring " + std::to_string(i) + " has " + std::to_string(rings[i].size()) +
                             " points (needs 3)");
        for (const auto& v : rings[i])
            if (!v.allFinite()) throw InputError("polygon ring " + std::to_string(i) + " has a non-finite point");
    }
    return std::make_shared<Polygon2>(std::move(rings));
}

Sdf2Ptr make_union_2d(std::vector<Sdf2Ptr> c) {
    require_2d_children(c, "union (2D)");
    return c.size() == 1 ? c.front() : std::make_shared<Boolean2>(Op2::Union, std::move(c));
}
Sdf2Ptr make_intersection_2d(std::vector<Sdf2Ptr> c) {
    require_2d_children(c, "intersection (2D)");
    return c.size() == 1 ? c.front() : std::make_shared<Boolean2>(Op2::Intersection, std::move(c));
}
Sdf2Ptr make_difference_2d(std::vector<Sdf2Ptr> c) {
    require_2d_children(c, "difference (2D)");
    return c.size() == 1 ? c.front() : std::make_shared<Boolean2>(Op2::Difference, std::move(c));
}

Sdf2Ptr make_transform_2d(Sdf2Ptr child, const Eigen::Matrix3d& m) {
    if (!child) throw InputError("transform (2D): the child is empty");
    if (!m.allFinite()) throw InputError("transform (2D) matrix has non-finite entries");
    const Eigen::JacobiSVD<Eigen::Matrix2d> svd(Eigen::Matrix2d(m.topLeftCorner<2, 2>()));
    const Vec2 s = svd.singularValues();
    if (!(s.minCoeff() > 1e-12 * std::max(1.0, s.maxCoeff())))
        throw InputError("transform (2D) matrix is singular in the xy plane");
    if (m.isIdentity(0.0)) return child;
    return std::make_shared<Transform2>(std::move(child), m);
}

Sdf2Ptr make_offset_2d(Sdf2Ptr child, double r) {
    if (!child) throw InputError("offset: the child is empty");
    if (!std::isfinite(r)) throw InputError("offset radius must be finite");
    return std::make_shared<Offset2>(std::move(child), r);
}

SdfNodePtr make_linear_extrude(Sdf2Ptr shape, const LinearExtrudeOptions& o) {
    if (!shape) throw InputError("linear_extrude: the shape is empty");
    if (!(o.height > 0.0) || !std::isfinite(o.height))
        throw InputError("linear_extrude height must be positive, got " + std::to_string(o.height));
    if (!(o.scale.minCoeff() >= 0.0) || !o.scale.allFinite())
        throw InputError("linear_extrude scale must be >= 0");
    if (!std::isfinite(o.twist)) throw InputError("linear_extrude twist must be finite");
    return std::make_shared<LinearExtrude>(std::move(shape), o);
}

SdfNodePtr make_rotate_extrude(Sdf2Ptr shape, double angle_degrees, int sweep_fragments) {
    if (!shape) throw InputError("rotate_extrude: the shape is empty");
    if (!std::isfinite(angle_degrees) || angle_degrees == 0.0 || std::abs(angle_degrees) > 360.0)
        throw InputError("rotate_extrude angle must be in [-360, 0) or (0, 360], got " + std::to_string(angle_degrees));
    const Box2 b = shape->bounds();
    const double tol = 1e-9 * std::max(1.0, b.sizes().maxCoeff());
    if (b.min().x() < -tol && b.max().x() > tol)
        throw InputError("rotate_extrude: the 2D shape lies on both sides of the axis (x from " +
                         std::to_string(b.min().x()) + " to " + std::to_string(b.max().x()) + ")");
    const bool mirror = b.max().x() <= tol;
    const double sweep = std::abs(angle_degrees) * kPi / 180.0;
    const double sign = angle_degrees < 0 ? -1.0 : 1.0;
    SdfNodePtr solid = std::make_shared<RotateExtrude>(std::move(shape), mirror, sweep_fragments, sweep, sign);
    if (std::abs(angle_degrees) >= 360.0) return solid;
    // The wedge of polar angles [0, sweep]: above the x axis, and on the inner side of the plane at `sweep`
    // (intersection up to 180 degrees, union beyond). A negative angle mirrors it to y <= 0.
    const SdfNodePtr above = make_half_space(Vec3(0, -sign, 0), 0.0);
    const SdfNodePtr before_end = make_half_space(Vec3(-std::sin(sweep), sign * std::cos(sweep), 0), 0.0);
    const SdfNodePtr wedge = sweep <= kPi ? make_intersection({above, before_end}) : make_union({above, before_end});
    return make_intersection({solid, wedge});
}

}  // namespace rangequad
