// Generalized winding numbers: exact per-triangle solid angles and a BVH with far-field expansions.
#include "rangequad/scene/winding_number.h"

#include <algorithm>
#include <cmath>
#include <limits>
#include <numeric>
#include <string>

#include <tbb/blocked_range.h>
#include <tbb/parallel_for.h>

#include "rangequad/core/error.h"
#include "rangequad/core/triangle_geometry.h"

namespace rangequad {

namespace {

constexpr double kInvFourPi = 0.079577471545947667884;  // 1 / (4 pi)


}  // namespace

double triangle_solid_angle(const Vec3& a, const Vec3& b, const Vec3& c, const Vec3& p) {
    // tan(Omega / 2) = a.(b x c) / (|a||b||c| + (a.b)|c| + (a.c)|b| + (b.c)|a|), with a, b, c relative to p.
    const Vec3 x = a - p, y = b - p, z = c - p;
    const double lx = x.norm(), ly = y.norm(), lz = z.norm();
    const double numerator = x.dot(y.cross(z));
    const double denominator = lx * ly * lz + x.dot(y) * lz + x.dot(z) * ly + y.dot(z) * lx;
    // In the plane (to rounding) or on a corner: the principal value 0, not a rounding-signed +-2 pi, so that
    // coincident faces of opposite winding cancel exactly.
    if (!(std::abs(numerator) > 1e-12 * lx * ly * lz)) return 0.0;
    return 2.0 * std::atan2(numerator, denominator);
}

double winding_number_direct(const TriangleMesh& mesh, const Vec3& p) {
    double sum = 0;
    for (const auto& t : mesh.triangles)
        sum += triangle_solid_angle(mesh.vertices[t[0]], mesh.vertices[t[1]], mesh.vertices[t[2]], p);
    return sum * kInvFourPi;
}

struct WindingNumber::Impl {
    struct Node {
        Vec3 box_min, box_max;  // bounds of the node's triangles (distance queries)
        Vec3 centre;            // area-weighted centroid c
        double radius2 = 0;     // (beta r)^2: far when |p - c|^2 exceeds it
        Vec3 normal_sum;        // N = sum a_t n_t (dipole, Barill Eq. (7))
        uint32_t first = 0, count = 0;  // leaf: triangles [first, first + count) of `corners`
        uint32_t left = 0, right = 0;   // inner node: children (count == 0)
    };
    std::vector<std::array<Vec3, 3>> corners;  // triangles in BVH order
    std::vector<uint32_t> input_index;         // each one's index in the mesh given
    std::vector<Node> nodes;
    double beta2 = 4.0;

    uint32_t build(std::vector<uint32_t>& order, const std::vector<Vec3>& centroids, const std::vector<double>& areas,
                   const std::vector<Vec3>& normals, uint32_t begin, uint32_t end, int leaf_size,
                   const std::vector<std::array<Vec3, 3>>& input);
    double evaluate(const Vec3& p) const;
    // The nearest point on the triangles (p itself, with infinite distance, for an empty mesh) and the index
    // (into `corners`) of its triangle.
    Vec3 nearest(const Vec3& p, double& distance2, uint32_t& triangle) const;
    double distance(const Vec3& p) const;
};

uint32_t WindingNumber::Impl::build(std::vector<uint32_t>& order, const std::vector<Vec3>& centroids,
                                    const std::vector<double>& areas, const std::vector<Vec3>& normals,
                                    uint32_t begin, uint32_t end, int leaf_size,
                                    const std::vector<std::array<Vec3, 3>>& input) {
    const uint32_t index = uint32_t(nodes.size());
    nodes.emplace_back();
    Node node;
    Box3 box, centroid_box;
    double area = 0;
    Vec3 weighted = Vec3::Zero(), n_sum = Vec3::Zero();
    for (uint32_t i = begin; i < end; ++i) {
        const uint32_t t = order[i];
        for (const Vec3& v : input[t]) box.extend(v);
        centroid_box.extend(centroids[t]);
        area += areas[t];
        weighted += areas[t] * centroids[t];
        n_sum += areas[t] * normals[t];
    }
    node.box_min = box.min();
    node.box_max = box.max();
    node.centre = area > 0 ? Vec3(weighted / area) : box.center();
    node.normal_sum = n_sum;
    double r2 = 0;
    for (uint32_t i = begin; i < end; ++i) {
        const uint32_t t = order[i];
        for (const Vec3& v : input[t]) r2 = std::max(r2, (v - node.centre).squaredNorm());
    }
    node.radius2 = beta2 * r2;
    if (end - begin <= uint32_t(leaf_size)) {
        node.first = begin;
        node.count = end - begin;
    } else {
        // Median split along the longest axis of the centroids; ties broken by triangle index (deterministic).
        int axis = 0;
        const Vec3 extent = centroid_box.sizes();
        if (extent.y() > extent[axis]) axis = 1;
        if (extent.z() > extent[axis]) axis = 2;
        const uint32_t mid = begin + (end - begin) / 2;
        std::nth_element(order.begin() + begin, order.begin() + mid, order.begin() + end, [&](uint32_t a, uint32_t b) {
            const double ca = centroids[a][axis], cb = centroids[b][axis];
            return ca < cb || (ca == cb && a < b);
        });
        node.left = build(order, centroids, areas, normals, begin, mid, leaf_size, input);
        node.right = build(order, centroids, areas, normals, mid, end, leaf_size, input);
    }
    nodes[index] = node;
    return index;
}

double WindingNumber::Impl::evaluate(const Vec3& p) const {
    if (nodes.empty()) return 0.0;
    double sum = 0;  // of solid angles / 4 pi contributions, in traversal order
    uint32_t stack[128];
    int top = 0;
    stack[top++] = 0;
    while (top > 0) {
        const Node& n = nodes[stack[--top]];
        const Vec3 r = n.centre - p;  // x - p at the expansion centre
        const double d2 = r.squaredNorm();
        if (d2 > n.radius2) {
            // Far field: integral of (x - p).n / |x - p|^3 over the node, its dipole about c (Barill Eq. (7)).
            const double inv_d = 1.0 / std::sqrt(d2);
            const double inv_d3 = inv_d * inv_d * inv_d;
            const double dipole = r.dot(n.normal_sum) * inv_d3;
            sum += dipole * kInvFourPi;
            continue;
        }
        if (n.count > 0) {
            double s = 0;
            for (uint32_t i = n.first; i < n.first + n.count; ++i)
                s += triangle_solid_angle(corners[i][0], corners[i][1], corners[i][2], p);
            sum += s * kInvFourPi;
            continue;
        }
        // Right pushed first so the left subtree is summed first (any fixed order is deterministic).
        stack[top++] = n.right;
        stack[top++] = n.left;
    }
    return sum;
}

Vec3 WindingNumber::Impl::nearest(const Vec3& p, double& best2, uint32_t& triangle) const {
    best2 = std::numeric_limits<double>::infinity();
    Vec3 best = p;
    if (nodes.empty()) return best;
    auto box_distance2 = [&](const Node& n) {
        const Vec3 q = p.cwiseMax(n.box_min).cwiseMin(n.box_max);
        return (q - p).squaredNorm();
    };
    uint32_t stack[128];
    int top = 0;
    stack[top++] = 0;
    while (top > 0) {
        const Node& n = nodes[stack[--top]];
        if (box_distance2(n) >= best2) continue;
        if (n.count > 0) {
            for (uint32_t i = n.first; i < n.first + n.count; ++i) {
                const Vec3 q = closest_point_on_triangle(p, corners[i][0], corners[i][1], corners[i][2]);
                const double d2 = (q - p).squaredNorm();
                if (d2 < best2) best2 = d2, best = q, triangle = i;
            }
            continue;
        }
        // Nearer child last, so it is visited first.
        const double dl = box_distance2(nodes[n.left]), dr = box_distance2(nodes[n.right]);
        if (dl < dr) {
            stack[top++] = n.right;
            stack[top++] = n.left;
        } else {
            stack[top++] = n.left;
            stack[top++] = n.right;
        }
    }
    return best;
}

double WindingNumber::Impl::distance(const Vec3& p) const {
    double d2;
    uint32_t t;
    nearest(p, d2, t);
    return std::sqrt(d2);
}

WindingNumber::WindingNumber(const TriangleMesh& mesh, const WindingNumberOptions& options)
    : impl_(std::make_unique<Impl>()) {
    if (!(options.beta > 1) || !std::isfinite(options.beta))
        throw InputError("WindingNumber: beta must be finite and > 1, got " + std::to_string(options.beta));
    if (options.leaf_size < 1)
        throw InputError("WindingNumber: leaf_size must be >= 1, got " + std::to_string(options.leaf_size));
    for (size_t i = 0; i < mesh.vertices.size(); ++i)
        if (!mesh.vertices[i].allFinite())
            throw InputError("WindingNumber: vertex " + std::to_string(i) + " has a coordinate that is not finite");
    const size_t n = mesh.triangles.size();
    if (n >= (size_t(1) << 31)) throw InputError("WindingNumber: too many triangles (" + std::to_string(n) + ")");
    impl_->beta2 = options.beta * options.beta;
    std::vector<std::array<Vec3, 3>> input(n);
    std::vector<Vec3> centroids(n), normals(n);
    std::vector<double> areas(n);
    for (size_t t = 0; t < n; ++t) {
        for (int k = 0; k < 3; ++k) {
            const uint32_t v = mesh.triangles[t][k];
            if (v >= mesh.vertices.size())
                throw InputError("WindingNumber: triangle " + std::to_string(t) + " has vertex index " +
                                 std::to_string(v) + " out of range (" + std::to_string(mesh.vertices.size()) +
                                 " vertices)");
            input[t][k] = mesh.vertices[v];
        }
        const Vec3 cross = (input[t][1] - input[t][0]).cross(input[t][2] - input[t][0]);
        const double len = cross.norm();
        areas[t] = 0.5 * len;
        normals[t] = len > 0 ? Vec3(cross / len) : Vec3::Zero();
        centroids[t] = (input[t][0] + input[t][1] + input[t][2]) / 3.0;
    }
    if (n == 0) return;
    std::vector<uint32_t> order(n);
    std::iota(order.begin(), order.end(), 0u);
    impl_->nodes.reserve(2 * n / size_t(options.leaf_size) + 2);
    impl_->build(order, centroids, areas, normals, 0, uint32_t(n), options.leaf_size, input);
    impl_->corners.resize(n);
    for (size_t i = 0; i < n; ++i) impl_->corners[i] = input[order[i]];
    impl_->input_index = std::move(order);
}

WindingNumber::~WindingNumber() = default;
WindingNumber::WindingNumber(WindingNumber&&) noexcept = default;
WindingNumber& WindingNumber::operator=(WindingNumber&&) noexcept = default;

double WindingNumber::operator()(const Vec3& p) const { return impl_->evaluate(p); }

void WindingNumber::evaluate(const std::vector<Vec3>& points, std::vector<double>& out, bool threaded) const {
    out.resize(points.size());
    auto run = [&](size_t begin, size_t end) {
        for (size_t i = begin; i < end; ++i) out[i] = impl_->evaluate(points[i]);
    };
    if (threaded)
        tbb::parallel_for(tbb::blocked_range<size_t>(0, points.size(), 256),
                          [&](const tbb::blocked_range<size_t>& r) { run(r.begin(), r.end()); });
    else
        run(0, points.size());
}

double WindingNumber::unsigned_distance(const Vec3& p) const { return impl_->distance(p); }

Vec3 WindingNumber::closest_point(const Vec3& p, Vec3* normal) const {
    double d2;
    uint32_t t = 0;
    const Vec3 q = impl_->nearest(p, d2, t);
    if (normal) {
        *normal = Vec3::Zero();
        if (std::isfinite(d2)) {
            const auto& c = impl_->corners[t];
            const Vec3 cross = (c[1] - c[0]).cross(c[2] - c[0]);
            if (cross.norm() > 0) *normal = cross.normalized();
        }
    }
    return q;
}

uint32_t WindingNumber::nearest_triangle(const Vec3& p, Vec3* point) const {
    double d2;
    uint32_t t = UINT32_MAX;
    const Vec3 q = impl_->nearest(p, d2, t);
    if (point) *point = q;
    return std::isfinite(d2) ? impl_->input_index[t] : UINT32_MAX;
}

size_t WindingNumber::triangle_count() const { return impl_->corners.size(); }
size_t WindingNumber::node_count() const { return impl_->nodes.size(); }

}  // namespace rangequad
