// A bounding-volume hierarchy over union children: a march step visits only boxes closer than the best value.
#include <algorithm>
#include <cmath>
#include <limits>
#include <numeric>

#include "rangequad/core/error.h"
#include "rangequad/core/triangle_geometry.h"
#include "rangequad/scene/sdf_solids.h"

namespace rangequad {
namespace {


class BvhUnion final : public SdfNode {
public:
    explicit BvhUnion(std::vector<SdfNodePtr> children) : children_(std::move(children)) {
        std::vector<int> order(children_.size());
        std::iota(order.begin(), order.end(), 0);
        std::vector<Box3> boxes;
        for (const auto& c : children_) boxes.push_back(c->bounds());
        build(order, 0, int(order.size()), boxes);
        for (const auto& c : children_) count_ += c->primitive_count();
    }
    double evaluate(const Vec3& p, Vec3* g) const override {
        double best = std::numeric_limits<double>::infinity();
        int arg = -1;
        int stack[64];
        int top = 0;
        stack[top++] = 0;
        while (top > 0) {
            const Node& n = nodes_[stack[--top]];
            // Inside a child the sign is settled and the value so far is a safe step (as in make_union).
            if (best <= 0.0) break;
            if (squared_distance_to_box(n.box, p) >= best * best) continue;
            if (n.child >= 0) {
                const double v = children_[n.child]->evaluate(p, nullptr);
                if (v < best) best = v, arg = n.child;
                continue;
            }
            // Nearer box last, so it is popped first.
            const double dl = squared_distance_to_box(nodes_[n.left].box, p);
            const double dr = squared_distance_to_box(nodes_[n.right].box, p);
            if (dl < dr) stack[top++] = n.right, stack[top++] = n.left;
            else stack[top++] = n.left, stack[top++] = n.right;
        }
        if (arg < 0) arg = 0, best = children_[0]->evaluate(p, nullptr);
        if (g) children_[arg]->evaluate(p, g);
        return best;
    }
    Box3 bounds() const override { return nodes_.front().box; }
    bool exact() const override { return false; }
    int primitive_count() const override { return count_; }

private:
    struct Node {
        Box3 box;
        int left = -1, right = -1, child = -1;
    };
    int build(std::vector<int>& order, int lo, int hi, const std::vector<Box3>& boxes) {
        const int id = int(nodes_.size());
        nodes_.emplace_back();
        Box3 box;
        for (int i = lo; i < hi; ++i) box.extend(boxes[order[i]]);
        nodes_[id].box = box;
        if (hi - lo == 1) {
            nodes_[id].child = order[lo];
            return id;
        }
        int axis;
        box.sizes().maxCoeff(&axis);
        const int mid = (lo + hi) / 2;
        std::nth_element(order.begin() + lo, order.begin() + mid, order.begin() + hi, [&](int a, int b) {
            const double ca = boxes[a].center()[axis], cb = boxes[b].center()[axis];
            return ca < cb || (ca == cb && a < b);
        });
        const int l = build(order, lo, mid, boxes);
        const int r = build(order, mid, hi, boxes);
        nodes_[id].left = l;
        nodes_[id].right = r;
        return id;
    }
    std::vector<SdfNodePtr> children_;
    std::vector<Node> nodes_;
    int count_ = 0;
};

}  // namespace

SdfNodePtr make_bvh_union(std::vector<SdfNodePtr> children) {
    if (children.empty()) throw InputError("bvh union needs at least one child");
    for (const auto& c : children) {
        if (!c) throw InputError("bvh union: a child is empty");
        const Box3 b = c->bounds();
        if (b.isEmpty() || !b.min().allFinite() || !b.max().allFinite())
            throw InputError("bvh union: a child is unbounded (half-spaces need make_union)");
    }
    if (children.size() == 1) return children.front();
    return std::make_shared<BvhUnion>(std::move(children));
}

}  // namespace rangequad
