// Voxel quads: inside test, boundary faces of inside cubes, manifold splitting, positions (see voxel_quads.h).
#include "rangequad/quad/voxel_quads.h"

#include <algorithm>
#include <array>
#include <chrono>
#include <cmath>
#include <stdexcept>
#include <string>
#include <unordered_map>
#include <vector>

#include <tbb/blocked_range.h>
#include <tbb/parallel_for.h>

#include "rangequad/core/error.h"
#include "rangequad/core/union_find.h"
#include "rangequad/quad/self_intersections.h"

namespace rangequad {
namespace {

// The voxel grid: voxel (i, j, k) has its centre at origin + (i + 1/2, j + 1/2, k + 1/2) h; grid point
// (i, j, k) (a voxel corner) sits at origin + (i, j, k) h.
struct Grid {
    Vec3 origin = Vec3::Zero();
    double h = 1.0;
    int n[3] = {0, 0, 0};
    size_t voxel(int i, int j, int k) const { return size_t(i) + size_t(n[0]) * (size_t(j) + size_t(n[1]) * size_t(k)); }
    uint64_t point(int i, int j, int k) const {
        return uint64_t(i) + uint64_t(n[0] + 1) * (uint64_t(j) + uint64_t(n[1] + 1) * uint64_t(k));
    }
    Vec3 centre(int i, int j, int k) const { return origin + h * Vec3(i + 0.5, j + 0.5, k + 0.5); }
    Vec3 point_position(uint64_t id) const {
        const uint64_t nx = uint64_t(n[0] + 1), ny = uint64_t(n[1] + 1);
        return origin + h * Vec3(double(id % nx), double((id / nx) % ny), double(id / (nx * ny)));
    }
    size_t voxel_count() const { return size_t(n[0]) * size_t(n[1]) * size_t(n[2]); }
};

// Inside by the parity of the hits in front of a point, voted over the orthographic views.
class HitParity {
public:
    explicit HitParity(const RangeImageSet& set) {
        for (const RangeView& v : set.views)
            if (v.camera.projection == Projection::Orthographic) views_.push_back(&v);
    }
    bool usable() const { return !views_.empty(); }
    bool inside(const Vec3& p) const {
        int votes = 0;
        for (const RangeView* view : views_) {
            double u, v, depth;
            if (!view->camera.project(p, u, v, depth)) continue;
            const long iu = std::lround(u), iv = std::lround(v);
            if (iu < 0 || iv < 0 || iu >= view->width() || iv >= view->height()) continue;  // outside the frame: outside
            const size_t px = size_t(iv) * size_t(view->width()) + size_t(iu);
            int in_front = 0;
            for (uint32_t s = view->sample_offset[px]; s < view->sample_offset[px + 1]; ++s) in_front += view->depth[s] < depth;
            votes += in_front & 1;
        }
        return 2 * votes > int(views_.size());
    }

private:
    std::vector<const RangeView*> views_;
};

Box3 sample_bounds(const RangeImageSet& set) {
    Box3 b;
    for (const RangeView& view : set.views)
        for (int v = 0; v < view.height(); ++v)
            for (int u = 0; u < view.width(); ++u) {
                const size_t px = size_t(v) * size_t(view.width()) + size_t(u);
                for (uint32_t s = view.sample_offset[px]; s < view.sample_offset[px + 1]; ++s) b.extend(view.sample_point(u, v, s));
            }
    return b;
}

struct Face {
    std::array<uint64_t, 4> corner;  // grid points, counter-clockwise seen from the outside voxel
    size_t inside_voxel = 0;
    Vec3 crossing = Vec3::Zero();     // where the segment between the two voxel centres meets the surface
    Vec3 centre = Vec3::Zero();       // the face's centre
};

// Parts of the solid thinner than a voxel (a tail, a horn tip, a spoke) can miss every voxel centre along a
// stretch, which cuts the voxel solid into pieces the true solid does not have. Outside voxels that hold some
// of the solid (an inside point among 8 samples at their octant centres: "thin" voxels) mark where such a
// part runs; chains of them that join two pieces become inside, shortest chains first, until every piece
// reachable that way is joined (a Kruskal forest over the pieces, bridges measured in voxels). Pieces no chain
// reaches stay apart: they are apart in the solid too, or closer than the grid can tell. Needs the distance
// (the samples and the choice of voxels near the surface). Returns the number of voxels made inside; their
// distances are set just inside, so the crossings of their faces lie near the chain's axis.
size_t join_thin_parts(const Grid& g, const SceneSource& surface, std::vector<uint8_t>& inside, std::vector<float>& distance) {
    const size_t count = g.voxel_count();
    auto coords = [&](size_t v, int c[3]) {
        c[0] = int(v % size_t(g.n[0]));
        c[1] = int((v / size_t(g.n[0])) % size_t(g.n[1]));
        c[2] = int(v / (size_t(g.n[0]) * size_t(g.n[1])));
    };
    auto for_each_face_neighbour = [&](size_t v, auto&& visit) {
        int c[3];
        coords(v, c);
        for (int a = 0; a < 3; ++a)
            for (int s = -1; s <= 1; s += 2) {
                int d[3] = {c[0], c[1], c[2]};
                d[a] += s;
                // The outer two layers stay outside (see the caller).
                if (d[a] < 2 || d[a] >= g.n[a] - 2) continue;
                visit(g.voxel(d[0], d[1], d[2]));
            }
    };
    // Pieces: face-connected inside parts.
    std::vector<uint32_t> label(count, UINT32_MAX);
    uint32_t pieces = 0;
    {
        std::vector<size_t> stack;
        for (size_t v0 = 0; v0 < count; ++v0) {
            if (!inside[v0] || label[v0] != UINT32_MAX) continue;
            label[v0] = pieces;
            stack.assign(1, v0);
            while (!stack.empty()) {
                const size_t v = stack.back();
                stack.pop_back();
                for_each_face_neighbour(v, [&](size_t w) {
                    if (inside[w] && label[w] == UINT32_MAX) label[w] = pieces, stack.push_back(w);
                });
            }
            ++pieces;
        }
    }
    if (pieces < 2) return 0;
    // Thin voxels: outside, within reach of the surface, with an inside octant sample.
    std::vector<uint8_t> thin(count, 0);
    const double reach = 0.5 * std::sqrt(3.0) * g.h;
    tbb::parallel_for(tbb::blocked_range<size_t>(0, count, 4096), [&](const tbb::blocked_range<size_t>& r) {
        for (size_t v = r.begin(); v != r.end(); ++v) {
            if (inside[v] || !(distance[v] < reach)) continue;
            int c[3];
            coords(v, c);
            if (c[0] < 2 || c[1] < 2 || c[2] < 2 || c[0] >= g.n[0] - 2 || c[1] >= g.n[1] - 2 || c[2] >= g.n[2] - 2) continue;
            const Vec3 centre = g.centre(c[0], c[1], c[2]);
            for (int o = 0; o < 8 && !thin[v]; ++o) {
                const Vec3 q = centre + 0.25 * g.h * Vec3((o & 1) ? 1 : -1, (o & 2) ? 1 : -1, (o & 4) ? 1 : -1);
                if (surface.signed_distance(q) < 0.0) thin[v] = 1;
            }
        }
    });
    // Grow every piece through thin voxels at once (breadth first, in voxel order: deterministic); where two
    // fronts meet, a bridge between their pieces of length (steps from one + steps from the other + 1).
    std::vector<uint32_t> from(count, UINT32_MAX);  // the thin voxel's predecessor (a piece voxel or a thin one)
    std::vector<uint32_t> steps(count, 0);
    std::vector<size_t> front, next;
    for (size_t v = 0; v < count; ++v)
        if (inside[v]) front.push_back(v);
    struct Bridge {
        uint32_t length;
        size_t a, b;  // adjacent voxels reached from two different pieces
    };
    std::vector<Bridge> bridges;
    while (!front.empty()) {
        next.clear();
        for (size_t v : front)
            for_each_face_neighbour(v, [&](size_t w) {
                if (label[w] == UINT32_MAX && thin[w]) {
                    label[w] = label[v];
                    from[w] = uint32_t(v);
                    steps[w] = steps[v] + 1;
                    next.push_back(w);
                } else if (label[w] != UINT32_MAX && label[w] != label[v]) {
                    bridges.push_back({steps[v] + steps[w], v, w});
                }
            });
        front.swap(next);
    }
    std::stable_sort(bridges.begin(), bridges.end(), [](const Bridge& x, const Bridge& y) { return x.length < y.length; });
    UnionFind joined(pieces);
    size_t made = 0;
    for (const Bridge& b : bridges) {
        if (joined.find(label[b.a]) == joined.find(label[b.b])) continue;
        joined.unite(label[b.a], label[b.b]);
        for (size_t end : {b.a, b.b})
            for (size_t v = end; !inside[v]; v = from[v]) {
                inside[v] = 1;
                distance[v] = float(-0.1 * g.h);
                ++made;
            }
    }
    return made;
}

}  // namespace

PolyMesh voxel_quad_mesh(const RangeImageSet& images, const SceneSource* surface, const VoxelQuadOptions& options,
                         VoxelQuadStats* stats_out) {
    const auto start = std::chrono::steady_clock::now();
    if (!(options.voxel_size > 0.0) || !std::isfinite(options.voxel_size))
        throw InputError("voxel_quad_mesh: VoxelQuadOptions::voxel_size must be positive and finite, got " + std::to_string(options.voxel_size));
    const bool from_distance = surface && surface->has_distance();
    const HitParity parity(images);
    if (!from_distance && !parity.usable())
        throw InputError("voxel quads need an inside test: a source with a distance, or orthographic range images with every hit recorded");
    VoxelQuadStats st;
    st.inside_from_distance = from_distance;

    // The grid: the bounds plus two voxels of outside all round.
    const Box3 bounds = surface ? surface->bounds() : sample_bounds(images);
    if (bounds.isEmpty()) throw InputError("voxel quads: the input has no surface (empty bounds)");
    Grid g;
    g.h = options.voxel_size;
    st.voxel_size = g.h;
    g.origin = bounds.min() - Vec3::Constant(2.0 * g.h);
    for (int a = 0; a < 3; ++a) {
        const double cells = std::ceil(bounds.sizes()[a] / g.h) + 4.0;
        if (cells > double(options.max_voxels_per_axis))
            throw InputError("voxel quads: " + std::to_string(long(cells)) + " voxels along an axis (voxel size " +
                             std::to_string(g.h) + "), above the limit of " + std::to_string(options.max_voxels_per_axis) +
                             ": use a larger quad size");
        g.n[a] = int(cells);
        st.grid[a] = g.n[a];
    }

    // 1. Inside / outside (and the signed distance, for the crossings) at every voxel centre.
    std::vector<float> distance(from_distance ? g.voxel_count() : 0);
    std::vector<uint8_t> inside(g.voxel_count(), 0);
    tbb::parallel_for(tbb::blocked_range<int>(0, g.n[2]), [&](const tbb::blocked_range<int>& r) {
        for (int k = r.begin(); k != r.end(); ++k)
            for (int j = 0; j < g.n[1]; ++j)
                for (int i = 0; i < g.n[0]; ++i) {
                    const size_t v = g.voxel(i, j, k);
                    const Vec3 c = g.centre(i, j, k);
                    if (from_distance) {
                        const double d = surface->signed_distance(c);
                        distance[v] = float(d);
                        inside[v] = d < 0.0;
                    } else {
                        inside[v] = parity.inside(c);
                    }
                }
    });
    // The outer two layers are outside whatever the test said (a closed mesh needs an outside all round).
    for (int k = 0; k < g.n[2]; ++k)
        for (int j = 0; j < g.n[1]; ++j)
            for (int i = 0; i < g.n[0]; ++i)
                if (i == 0 || j == 0 || k == 0 || i == g.n[0] - 1 || j == g.n[1] - 1 || k == g.n[2] - 1) inside[g.voxel(i, j, k)] = 0;
    if (from_distance && options.join_thin_parts) st.thin_voxels = join_thin_parts(g, *surface, inside, distance);
    // Two inside voxels meeting along an edge only (the other two around it outside) would put four faces
    // on that edge. The outside voxel nearer the surface of the two joins the inside, so the solids that
    // touch there become one (the union of touching parts); repeated until no such edge is left (the
    // inside only grows, so this ends). After it every grid edge has 0 or 2 faces.
    auto fill_edge_contacts = [&] {
        size_t filled = 0;
        for (int axis = 0; axis < 3; ++axis) {
            const int a1 = (axis + 1) % 3, a2 = (axis + 2) % 3;
            int idx[3];
            for (idx[2] = 0; idx[2] < g.n[2]; ++idx[2])
                for (idx[1] = 0; idx[1] < g.n[1]; ++idx[1])
                    for (idx[0] = 0; idx[0] < g.n[0]; ++idx[0]) {
                        // The four voxels around the edge through corner idx + (0, 1, 1) in (axis, a1, a2).
                        if (idx[a1] + 1 >= g.n[a1] || idx[a2] + 1 >= g.n[a2]) continue;
                        size_t v[4];
                        for (int q = 0; q < 4; ++q) {
                            int c[3] = {idx[0], idx[1], idx[2]};
                            c[a1] += (q == 1 || q == 2);
                            c[a2] += (q >= 2);
                            v[q] = g.voxel(c[0], c[1], c[2]);
                        }
                        // Around the edge in order: v0 (0,0), v1 (1,0), v2 (1,1), v3 (0,1).
                        const bool diagonal = inside[v[0]] == inside[v[2]] && inside[v[1]] == inside[v[3]] && inside[v[0]] != inside[v[1]];
                        if (!diagonal) continue;
                        size_t x = inside[v[0]] ? v[1] : v[0], y = inside[v[0]] ? v[3] : v[2];
                        if (from_distance && distance[y] < distance[x]) std::swap(x, y);
                        inside[x] = 1;
                        ++filled;
                    }
        }
        return filled;
    };
    for (size_t filled = fill_edge_contacts(); filled > 0; filled = fill_edge_contacts()) st.filled_voxels += filled;
    // Specks (after the joining, so a chain of voxels meeting along edges counts as one part): face-connected
    // inside parts of fewer than min_part_voxels voxels (a part the grid barely resolves, such as where a
    // broken mesh's fin tips the winding number over 1/2) go outside, unless there is nothing else; and
    // enclosed outside parts that small (bubbles, as where a soup's double layers dip the winding number below
    // 1/2 inside the solid) go inside. Neither makes new edge contacts: each part meets the others only in
    // faces (after the filling above) or in single points.
    if (options.min_part_voxels > 1) {
        auto small_parts = [&](uint8_t value, size_t& parts, size_t& voxels) {
            std::vector<uint32_t> part(inside.size(), UINT32_MAX);
            std::vector<size_t> part_size;
            std::vector<size_t> stack;
            for (size_t v0 = 0; v0 < inside.size(); ++v0) {
                if (inside[v0] != value || part[v0] != UINT32_MAX) continue;
                const uint32_t id = uint32_t(part_size.size());
                part_size.push_back(0);
                stack.assign(1, v0);
                part[v0] = id;
                while (!stack.empty()) {
                    const size_t v = stack.back();
                    stack.pop_back();
                    ++part_size[id];
                    const int i = int(v % size_t(g.n[0])), j = int((v / size_t(g.n[0])) % size_t(g.n[1])),
                              k = int(v / (size_t(g.n[0]) * size_t(g.n[1])));
                    const int nb[6][3] = {{i - 1, j, k}, {i + 1, j, k}, {i, j - 1, k}, {i, j + 1, k}, {i, j, k - 1}, {i, j, k + 1}};
                    for (const auto& c : nb) {
                        if (c[0] < 0 || c[1] < 0 || c[2] < 0 || c[0] >= g.n[0] || c[1] >= g.n[1] || c[2] >= g.n[2]) continue;
                        const size_t w = g.voxel(c[0], c[1], c[2]);
                        if (inside[w] == value && part[w] == UINT32_MAX) part[w] = id, stack.push_back(w);
                    }
                }
            }
            // The largest part stays (for the outside: the exterior, which holds the grid's outer layers).
            const size_t largest = part_size.empty() ? 0 : *std::max_element(part_size.begin(), part_size.end());
            auto small = [&](size_t n) { return n < size_t(options.min_part_voxels) && n < largest; };
            for (size_t v = 0; v < inside.size(); ++v)
                if (inside[v] == value && small(part_size[part[v]])) {
                    inside[v] = value ? 0 : 1;
                    ++voxels;
                }
            for (size_t n : part_size) parts += small(n);
        };
        small_parts(1, st.dropped_parts, st.dropped_voxels);
        small_parts(0, st.filled_bubbles, st.bubble_voxels);
    }
    for (uint8_t x : inside) st.inside_voxels += x;

    // 2. Boundary faces, in a fixed order (axis, then voxel order).
    std::vector<Face> faces;
    for (int axis = 0; axis < 3; ++axis) {
        const int a1 = (axis + 1) % 3, a2 = (axis + 2) % 3;
        int idx[3];
        for (idx[2] = 0; idx[2] < g.n[2]; ++idx[2])
            for (idx[1] = 0; idx[1] < g.n[1]; ++idx[1])
                for (idx[0] = 0; idx[0] < g.n[0]; ++idx[0]) {
                    int nb[3] = {idx[0], idx[1], idx[2]};
                    if (++nb[axis] >= g.n[axis]) continue;
                    const size_t va = g.voxel(idx[0], idx[1], idx[2]), vb = g.voxel(nb[0], nb[1], nb[2]);
                    if (inside[va] == inside[vb]) continue;
                    // The shared face lies at grid coordinate nb[axis] along `axis`; its corners span a1, a2.
                    Face f;
                    const bool a_inside = inside[va] != 0;
                    f.inside_voxel = a_inside ? va : vb;
                    std::array<std::array<int, 2>, 4> square = {{{0, 0}, {1, 0}, {1, 1}, {0, 1}}};
                    // (a1, a2) counter-clockwise has normal +axis: right when the outside voxel is on the + side.
                    if (!a_inside) std::reverse(square.begin(), square.end());
                    for (int c = 0; c < 4; ++c) {
                        int p[3];
                        p[axis] = nb[axis];
                        p[a1] = idx[a1] + square[size_t(c)][0];
                        p[a2] = idx[a2] + square[size_t(c)][1];
                        f.corner[size_t(c)] = g.point(p[0], p[1], p[2]);
                    }
                    const Vec3 ca = g.centre(idx[0], idx[1], idx[2]), cb = g.centre(nb[0], nb[1], nb[2]);
                    double t = 0.5;
                    if (from_distance) {
                        const double da = distance[va], db = distance[vb];
                        if (da != db) t = std::clamp(da / (da - db), 0.0, 1.0);
                    }
                    f.crossing = ca + t * (cb - ca);
                    f.centre = 0.5 * (ca + cb);
                    faces.push_back(f);
                }
    }
    st.faces = faces.size();

    // 3. Pair the two faces around every grid edge.
    const uint64_t stride_y = uint64_t(g.n[0] + 1);
    auto edge_key = [&](uint64_t p, uint64_t q) {
        const uint64_t lo = std::min(p, q), d = std::max(p, q) - lo;
        return 3 * lo + (d == 1 ? 0 : d == stride_y ? 1 : 2);
    };
    std::unordered_map<uint64_t, std::vector<uint32_t>> around;  // edge -> uses (4 * face + side)
    around.reserve(2 * faces.size());
    for (size_t f = 0; f < faces.size(); ++f)
        for (int s = 0; s < 4; ++s) around[edge_key(faces[f].corner[size_t(s)], faces[f].corner[size_t((s + 1) % 4)])].push_back(uint32_t(4 * f + size_t(s)));
    UnionFind corners(4 * faces.size());
    for (const auto& [key, uses] : around) {
        if (uses.size() != 2) throw std::logic_error("voxel_quad_mesh: a grid edge with " + std::to_string(uses.size()) + " faces");
        // Side s of a face runs from its corner s to s + 1; its twin runs the other way.
        const uint32_t fa = uses[0] / 4, sa = uses[0] % 4, fb = uses[1] / 4, sb = uses[1] % 4;
        corners.unite(4 * fa + sa, 4 * fb + (sb + 1) % 4);
        corners.unite(4 * fa + (sa + 1) % 4, 4 * fb + sb);
    }

    // 4. One vertex per cycle of corners around a grid point, numbered in face order.
    PolyMesh mesh;
    std::vector<uint32_t> vertex_of_root(4 * faces.size(), UINT32_MAX);
    std::vector<double> weight;
    std::vector<Vec3> mid;  // each vertex at the mean of its faces' centres: the staircase, smoothed once
    std::unordered_map<uint64_t, uint32_t> copies;  // grid point -> vertices made there
    for (size_t f = 0; f < faces.size(); ++f) {
        uint32_t quad[4];
        for (int c = 0; c < 4; ++c) {
            const uint32_t root = corners.find(uint32_t(4 * f + size_t(c)));
            if (vertex_of_root[root] == UINT32_MAX) {
                vertex_of_root[root] = uint32_t(mesh.positions.size());
                mesh.positions.push_back(Vec3::Zero());
                weight.push_back(0.0);
                ++copies[faces[f].corner[size_t(c)]];
            }
            const uint32_t v = vertex_of_root[root];
            mesh.positions[v] += faces[f].crossing;
            if (mid.size() <= v) mid.resize(v + 1, Vec3::Zero());
            mid[v] += faces[f].centre;
            weight[v] += 1.0;
            quad[c] = v;
        }
        mesh.add_face(quad, quad + 4);
    }
    for (const auto& [point, n] : copies) st.split_vertices += n > 1;
    for (size_t v = 0; v < mesh.positions.size(); ++v) mesh.positions[v] /= weight[v], mid[v] /= weight[v];
    const std::vector<Vec3> nets = mesh.positions;  // surface nets: each vertex inside its dual cell

    // 5. Smoothing along the surface, then onto it.
    const bool snap = options.snap_to_surface && from_distance;
    auto project = [&](std::vector<Vec3>& p) {
        if (!snap) return;
        tbb::parallel_for(tbb::blocked_range<size_t>(0, p.size()), [&](const tbb::blocked_range<size_t>& r) {
            for (size_t v = r.begin(); v != r.end(); ++v) {
                const Vec3 q = surface->closest_point(p[v]);
                if (q.allFinite()) p[v] = q;
            }
        });
    };
    project(mesh.positions);
    if (options.smoothing_rounds > 0) {
        std::vector<std::vector<uint32_t>> neighbours(mesh.positions.size());
        for (size_t f = 0; f < mesh.face_count(); ++f)
            for (int c = 0; c < 4; ++c) {
                const uint32_t a = mesh.face(f)[c], b = mesh.face(f)[(c + 1) % 4];
                neighbours[a].push_back(b);
                neighbours[b].push_back(a);
            }
        for (auto& n : neighbours) {
            std::sort(n.begin(), n.end());
            n.erase(std::unique(n.begin(), n.end()), n.end());
        }
        for (int round = 0; round < options.smoothing_rounds; ++round) {
            std::vector<Vec3> normal(mesh.positions.size(), Vec3::Zero());
            for (size_t f = 0; f < mesh.face_count(); ++f) {
                const uint32_t* q = mesh.face(f);
                const Vec3 n = (mesh.positions[q[2]] - mesh.positions[q[0]]).cross(mesh.positions[q[3]] - mesh.positions[q[1]]);
                for (int c = 0; c < 4; ++c) normal[q[c]] += n;
            }
            std::vector<Vec3> next(mesh.positions.size());
            tbb::parallel_for(tbb::blocked_range<size_t>(0, next.size()), [&](const tbb::blocked_range<size_t>& r) {
                for (size_t v = r.begin(); v != r.end(); ++v) {
                    Vec3 mean = Vec3::Zero();
                    for (uint32_t w : neighbours[v]) mean += mesh.positions[w];
                    mean /= double(neighbours[v].size());
                    Vec3 step = 0.5 * (mean - mesh.positions[v]);
                    const double len = normal[v].norm();
                    if (len > 0.0) {
                        const Vec3 n = normal[v] / len;
                        step -= n * n.dot(step);  // along the surface only: smoothing must not shrink it
                    }
                    next[v] = mesh.positions[v] + step;
                }
            });
            project(next);
            mesh.positions.swap(next);
        }
    }
    // 6. Where the moves made faces cross (closest points of neighbours collapse onto a sharp edge, thin
    // walls), the vertices of the faces involved go back to their surface-nets places, which lie in their
    // own cells. Surface nets can still cross where the distance varies wildly between neighbouring voxels (a
    // part one voxel thick); there the vertices go back further, to the means of their faces' centres (the
    // staircase smoothed once), which do not cross.
    if (options.untangle) {
        std::vector<uint8_t> reverted(mesh.positions.size(), 0);
        auto untangle_towards = [&](const std::vector<Vec3>& fallback) {
            std::vector<uint8_t> moved(mesh.positions.size(), 0);
            for (int round = 0; round < 10; ++round) {
                const auto pairs = find_self_intersections(mesh);
                if (pairs.empty()) return true;
                for (const auto& [f, g] : pairs)
                    for (uint32_t face : {f, g})
                        for (int c = 0; c < 4; ++c) {
                            const uint32_t v = mesh.face(face)[c];
                            if (round > 0 || !moved[v]) mesh.positions[v] = fallback[v];
                            moved[v] = reverted[v] = 1;
                        }
                if (round > 0) {
                    // Their neighbours too: the crossing partner may be a face none of whose corners moved.
                    for (size_t f = 0; f < mesh.face_count(); ++f) {
                        bool touches = false;
                        for (int c = 0; c < 4; ++c) touches |= moved[mesh.face(f)[c]] != 0;
                        if (touches)
                            for (int c = 0; c < 4; ++c) {
                                const uint32_t v = mesh.face(f)[c];
                                mesh.positions[v] = fallback[v];
                                reverted[v] = 1;
                            }
                    }
                }
            }
            return find_self_intersections(mesh).empty();
        };
        if (!untangle_towards(nets)) untangle_towards(mid);
        for (uint8_t r : reverted) st.unsnapped_vertices += r;
    }
    st.seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
    if (stats_out) *stats_out = st;
    return mesh;
}

}  // namespace rangequad
