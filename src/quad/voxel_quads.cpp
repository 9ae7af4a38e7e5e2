// Voxel quads: inside test, boundary faces of inside cubes, manifold splitting, positions (see voxel_quads.h).
#include "rangequad/quad/voxel_quads.h"

#include <algorithm>
#include <array>
#include <chrono>
#include <optional>
#include <cmath>
#include <stdexcept>
#include <string>
#include <unordered_map>
#include <vector>

#include <Eigen/Eigenvalues>
#include <tbb/blocked_range.h>
#include <tbb/parallel_for.h>

#include "rangequad/core/error.h"
#include "rangequad/core/union_find.h"
#include "rangequad/quad/quad_valence_fix.h"
#include "rangequad/quad/self_intersections.h"
#include "voxel_grid.h"

namespace rangequad {
namespace {

using voxel::Grid;

// Each refinement for the topology shrinks the voxels by this (about 1.3 x the faces).
constexpr double kTopologyRefinementStep = 0.87;
// The solid at twice the resolution is not built beyond this many voxels (8 bytes and more per voxel).
constexpr size_t kMaxFineVoxels = size_t(1) << 26;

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

// Where the feature snapping put a vertex: free (0 planes), on an edge (2: it may slide along `along`) or on a
// corner (3: it stays).
struct FeatureConstraint {
    uint8_t planes = 0;
    Vec3 along = Vec3::Zero();
};

// One round of relaxation: every vertex moves relaxation_step of the way toward its target, along the
// surface only (the component along the vertex normal is removed: smoothing must not shrink the solid).
void relax_along_surface(const PolyMesh& mesh, const std::vector<std::vector<uint32_t>>& neighbours, VoxelRelaxation kind,
                         double step_fraction, double laplacian_weight, const std::vector<FeatureConstraint>& features,
                         std::vector<Vec3>& next) {
    const std::vector<Vec3>& p = mesh.positions;
    const size_t nv = p.size(), nf = mesh.face_count();
    std::vector<Vec3> normal(nv, Vec3::Zero());
    // The square fitted to each quad, corner by corner (SquareFit only).
    std::vector<std::array<Vec3, 4>> square(kind == VoxelRelaxation::SquareFit ? nf : 0);
    tbb::parallel_for(tbb::blocked_range<size_t>(0, square.size()), [&](const tbb::blocked_range<size_t>& r) {
        for (size_t f = r.begin(); f != r.end(); ++f) {
            const uint32_t* q = mesh.face(f);
            Vec3 n = (p[q[2]] - p[q[0]]).cross(p[q[3]] - p[q[1]]);
            const Vec3 c = 0.25 * (p[q[0]] + p[q[1]] + p[q[2]] + p[q[3]]);
            const double len = n.norm();
            if (!(len > 0.0)) {
                for (int k = 0; k < 4; ++k) square[f][size_t(k)] = p[q[k]];
                continue;
            }
            n /= len;
            // Corner k of a counter-clockwise square is corner 0 turned by k quarter turns about n: the best
            // fit's corner-0 offset is the mean of the offsets turned back by k quarter turns.
            auto flat = [&](int k) {
                const Vec3 z = p[q[k]] - c;
                return Vec3(z - n * n.dot(z));
            };
            const Vec3 u = 0.25 * (flat(0) + flat(1).cross(n) - flat(2) + n.cross(flat(3)));
            const Vec3 v = n.cross(u);
            square[f] = {c + u, c + v, c - u, c - v};
        }
    });
    std::vector<Vec3> fitted(square.empty() ? 0 : nv, Vec3::Zero());
    std::vector<int> fits(fitted.size(), 0);
    for (size_t f = 0; f < nf; ++f) {
        const uint32_t* q = mesh.face(f);
        const Vec3 n = (p[q[2]] - p[q[0]]).cross(p[q[3]] - p[q[1]]);
        for (int c = 0; c < 4; ++c) {
            normal[q[c]] += n;
            if (!square.empty()) fitted[q[c]] += square[f][size_t(c)], ++fits[q[c]];
        }
    }
    next.resize(nv);
    tbb::parallel_for(tbb::blocked_range<size_t>(0, nv), [&](const tbb::blocked_range<size_t>& r) {
        for (size_t v = r.begin(); v != r.end(); ++v) {
            Vec3 target = Vec3::Zero();
            for (uint32_t w : neighbours[v]) target += p[w];
            target /= double(neighbours[v].size());
            if (!square.empty() && fits[v] > 0) target = (1.0 - laplacian_weight) * fitted[v] / double(fits[v]) + laplacian_weight * target;
            Vec3 step = step_fraction * (target - p[v]);
            const double len = normal[v].norm();
            if (len > 0.0) {
                const Vec3 n = normal[v] / len;
                step -= n * n.dot(step);
            }
            if (!features.empty() && features[v].planes >= 2)
                step = features[v].planes == 3 ? Vec3::Zero() : Vec3(features[v].along * features[v].along.dot(step));
            next[v] = p[v] + step;
        }
    });
}

constexpr int kFeatureRounds = 6;

// Every vertex onto the surface (where the source has a closest point); nothing without a surface.
void project_onto(const SceneSource* surface, std::vector<Vec3>& p) {
    if (!surface) return;
    tbb::parallel_for(tbb::blocked_range<size_t>(0, p.size()), [&](const tbb::blocked_range<size_t>& r) {
        for (size_t v = r.begin(); v != r.end(); ++v) {
            const Vec3 q = surface->closest_point(p[v]);
            if (q.allFinite()) p[v] = q;
        }
    });
}

// Vertices near a sharp edge or corner of the surface onto it. The surface's normals at the closest points of
// the vertex and of its edges' midpoints and faces' centres tell planes apart (more than feature_angle_deg
// between two of them); the point nearest the vertex that is on all of them (the least-squares meeting point
// of their tangent planes, as in dual contouring) is taken when it is on the surface, within half a voxel
// and nearer this vertex than any neighbour (one vertex per piece of edge).
void snap_to_features(PolyMesh& mesh, const std::vector<std::vector<uint32_t>>& neighbours,
                      const std::vector<std::vector<uint32_t>>& faces_around, const SceneSource& surface, double h,
                      double feature_angle_deg, std::vector<FeatureConstraint>& constraint) {
    const std::vector<Vec3>& p = mesh.positions;
    const double cos_feature = std::cos(feature_angle_deg * 3.14159265358979323846 / 180.0), e = 1e-3 * h;
    // Corners of the quads a snap may make: within [30, 150] degrees on an edge; a corner of the surface is
    // one point worth more (its vertex often has four quads, not three), within [10, 170].
    auto cos_deg = [](double d) { return std::cos(d * 3.14159265358979323846 / 180.0); };
    const double cos_widest = cos_deg(150.0), cos_narrowest = cos_deg(30.0), cos_widest_corner = cos_deg(170.0), cos_narrowest_corner = cos_deg(10.0);
    auto normal_at = [&](const Vec3& q) {
        Vec3 g;
        for (int a = 0; a < 3; ++a) {
            Vec3 d = Vec3::Zero();
            d[a] = e;
            g[a] = surface.signed_distance(q + d) - surface.signed_distance(q - d);
        }
        const double len = g.norm();
        return len > 0.0 ? Vec3(g / len) : Vec3(Vec3::Zero());
    };
    // First every vertex's candidate place, then which candidates are taken (each decision reads the others'
    // candidates only, so the result does not depend on the order).
    std::vector<Vec3> candidate = p;
    std::vector<FeatureConstraint> found(p.size());
    tbb::parallel_for(tbb::blocked_range<size_t>(0, p.size()), [&](const tbb::blocked_range<size_t>& r) {
        std::vector<Vec3> at, normal;
        for (size_t v = r.begin(); v != r.end(); ++v) {
            at.assign(1, p[v]);
            for (uint32_t w : neighbours[v]) at.push_back(surface.closest_point(0.5 * (p[v] + p[w])));
            for (uint32_t f : faces_around[v]) {
                const uint32_t* q = mesh.face(f);
                at.push_back(surface.closest_point(0.25 * (p[q[0]] + p[q[1]] + p[q[2]] + p[q[3]])));
            }
            normal.clear();
            bool feature = false;
            for (const Vec3& q : at) {
                normal.push_back(normal_at(q));
                for (size_t i = 0; i + 1 < normal.size(); ++i) feature |= normal[i].dot(normal.back()) < cos_feature;
            }
            if (!feature) continue;
            Eigen::Matrix3d a = Eigen::Matrix3d::Zero();
            Vec3 b = Vec3::Zero();
            for (size_t i = 0; i < at.size(); ++i) {
                if (!at[i].allFinite() || normal[i].isZero()) continue;
                const Eigen::Matrix3d nn = normal[i] * normal[i].transpose();
                a += nn;
                b += nn * (at[i] - p[v]);
            }
            // Least squares about the vertex: directions the planes do not fix (along the edge) keep its place.
            const Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d> eig(a);
            Vec3 x = p[v];
            const double largest = eig.eigenvalues()[2];
            int rank = 0;
            Vec3 free_direction = Vec3::Zero();
            for (int k = 0; k < 3; ++k) {
                const double l = eig.eigenvalues()[k];
                if (!(l > 0.02 * largest)) {
                    free_direction = eig.eigenvectors().col(k);
                    continue;
                }
                ++rank;
                const Vec3 u = eig.eigenvectors().col(k);
                x += u * (u.dot(b) / l);
            }
            // A corner is one point: the nearest vertex takes it from up to a voxel away.
            if (rank < 2 || (x - p[v]).norm() > (rank == 3 ? 1.0 : 0.5) * h || std::abs(surface.signed_distance(x)) > 0.02 * h) continue;
            candidate[v] = x;
            found[v].planes = uint8_t(rank);
            found[v].along = free_direction;
        }
    });
    // Corners first, then edges against the corners' new places (an edge vertex beside a corner must not
    // line up with it in a quad).
    std::vector<Vec3> next = p;
    constraint.assign(p.size(), FeatureConstraint{});
    for (const int planes : {3, 2}) {
        const std::vector<Vec3> current = next;
        tbb::parallel_for(tbb::blocked_range<size_t>(0, p.size()), [&](const tbb::blocked_range<size_t>& r) {
            for (size_t v = r.begin(); v != r.end(); ++v) {
                if (found[v].planes != planes) continue;
                const Vec3 x = candidate[v];
                // One vertex per piece of edge, one per corner: a neighbour with a candidate of as many planes
                // that is nearer to this place takes it.
                bool nearest = true;
                for (uint32_t w : neighbours[v]) nearest &= found[w].planes < planes || (x - p[v]).norm() < (x - p[w]).norm();
                if (!nearest) continue;
                // Not where it would flatten or fold a corner of its quads (an edge running across them diagonally).
                bool shapely = true;
                for (uint32_t f : faces_around[v]) {
                    const uint32_t* q = mesh.face(f);
                    for (int c = 0; c < 4 && shapely; ++c) {
                        auto at_ = [&](int k) { return q[k] == v ? x : current[q[k]]; };
                        const Vec3 u = (at_((c + 3) % 4) - at_(c)).normalized(), w = (at_((c + 1) % 4) - at_(c)).normalized();
                        shapely = planes == 3 ? u.dot(w) > cos_widest_corner && u.dot(w) < cos_narrowest_corner
                                              : u.dot(w) > cos_widest && u.dot(w) < cos_narrowest;
                    }
                }
                if (!shapely) continue;
                next[v] = x;
                constraint[v] = found[v];
            }
        });
    }
    mesh.positions.swap(next);
}

// Relaxation rounds, each followed by the move onto the surface; then where the moves made faces cross
// (closest points of neighbours collapsing onto a sharp edge, thin walls), the vertices of the faces involved
// go back to their surface-nets places `nets`, which lie in their own cells. Surface nets can still cross
// where the distance varies wildly between neighbouring voxels (a part one voxel thick); there the vertices
// go back further, to `mid`, the means of their faces' centres (the staircase smoothed once). False if faces
// still cross after that (never for the staircase connectivity, whose places do not cross; true when
// untangling is off).
bool place_along_surface(PolyMesh& mesh, const std::vector<Vec3>& nets, const std::vector<Vec3>& mid, const SceneSource* surface,
                         const VoxelQuadOptions& options, size_t& unsnapped, size_t* feature_vertices) {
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
        std::vector<std::vector<uint32_t>> faces_around(options.keep_features && surface ? mesh.positions.size() : 0);
        for (size_t f = 0; f < mesh.face_count() && !faces_around.empty(); ++f)
            for (int c = 0; c < 4; ++c) faces_around[mesh.face(f)[c]].push_back(uint32_t(f));
        std::vector<FeatureConstraint> constraint;
        for (int round = 0; round < options.smoothing_rounds; ++round) {
            std::vector<Vec3> next;
            relax_along_surface(mesh, neighbours, options.relaxation, options.relaxation_step, options.laplacian_weight, constraint, next);
            project_onto(surface, next);
            mesh.positions.swap(next);
            // The last rounds only: the normals cost six distances per sample, and the edges need the
            // neighbours settled first.
            if (!faces_around.empty() && round >= options.smoothing_rounds - kFeatureRounds)
                snap_to_features(mesh, neighbours, faces_around, *surface, options.voxel_size, options.feature_angle_deg, constraint);
        }
        if (feature_vertices) {
            *feature_vertices = 0;
            for (const FeatureConstraint& c : constraint) *feature_vertices += c.planes >= 2;
        }
    }
    unsnapped = 0;
    if (!options.untangle) return true;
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
    const bool clean = untangle_towards(nets) || untangle_towards(mid);
    for (uint8_t r : reverted) unsnapped += r;
    return clean;
}

// Voxels along an axis for an extent of the bounds: the extent plus two voxels of outside each side.
double voxels_along(double extent, double h) { return std::ceil(extent / h) + 4.0; }

// The voxel solid: inside / outside at the voxel centres of a grid of spacing h, with the octant samples where
// they were taken, after the steps that fix its topology (thin parts, loops, edge contacts, specks, bubbles).
struct VoxelSolid {
    Grid g;
    std::vector<float> distance;   // signed, at the voxel centres (empty without a distance)
    std::vector<uint8_t> inside;
    std::vector<uint8_t> octants;  // voxel::octant_masks (empty when not taken)
};

VoxelSolid build_voxel_solid(const RangeImageSet& images, const SceneSource* surface, const HitParity& parity, double h,
                             const VoxelQuadOptions& options, VoxelQuadStats& st) {
    const bool from_distance = st.inside_from_distance;
    VoxelSolid solid;
    // The grid: the bounds plus two voxels of outside all round.
    const Box3 bounds = surface ? surface->bounds() : sample_bounds(images);
    if (bounds.isEmpty()) throw InputError("voxel quads: the input has no surface (empty bounds)");
    Grid& g = solid.g;
    g.h = h;
    st.voxel_size = g.h;
    g.origin = bounds.min() - Vec3::Constant(2.0 * g.h);
    for (int a = 0; a < 3; ++a) {
        const double cells = voxels_along(bounds.sizes()[a], g.h);
        if (cells > double(options.max_voxels_per_axis))
            throw InputError("voxel quads: " + std::to_string(long(cells)) + " voxels along an axis (voxel size " +
                             std::to_string(g.h) + "), above the limit of " + std::to_string(options.max_voxels_per_axis) +
                             ": ask for fewer quads (--quads) or larger ones (--quad-size)");
        g.n[a] = int(cells);
        st.grid[a] = g.n[a];
    }

    // 1. Inside / outside (and the signed distance, for the crossings) at every voxel centre.
    solid.distance.assign(from_distance ? g.voxel_count() : 0, 0.0f);
    solid.inside.assign(g.voxel_count(), 0);
    std::vector<float>& distance = solid.distance;
    std::vector<uint8_t>& inside = solid.inside;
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
    if (from_distance && (options.join_thin_parts || options.keep_thin_handles || options.grow_thin_tips || options.max_topology_refinement >= 1.0)) {
        solid.octants = voxel::octant_masks(g, *surface, inside, distance);
        const std::vector<uint8_t>& octants = solid.octants;
        if (options.join_thin_parts) st.thin_voxels = voxel::join_thin_parts(g, octants, inside, distance);
        if (options.keep_thin_handles) {
            const voxel::SubvoxelTopologyStats t = voxel::keep_subvoxel_handles(g, octants, inside, distance);
            st.thin_handles = t.handles, st.handle_voxels = t.handle_voxels;
            st.thin_tunnels = t.tunnels, st.tunnel_voxels = t.tunnel_voxels;
        }
        if (options.grow_thin_tips) st.tip_voxels = voxel::grow_thin_tips(g, octants, inside, distance);
    }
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
        voxel::drop_small_parts(g, inside, 1, size_t(options.min_part_voxels), st.dropped_parts, st.dropped_voxels);
        voxel::drop_small_parts(g, inside, 0, size_t(options.min_part_voxels), st.filled_bubbles, st.bubble_voxels);
    }
    for (uint8_t x : inside) st.inside_voxels += x;
    return solid;
}

// What the topology check compares: the Euler characteristic and the number of parts (one part of genus 3
// and two of genus 4 and 0 have the same characteristic).
struct SolidTopology {
    long euler = 0;
    size_t parts = 0;
    bool operator==(const SolidTopology& o) const { return euler == o.euler && parts == o.parts; }
    bool operator!=(const SolidTopology& o) const { return !(*this == o); }
};

SolidTopology solid_topology(const Grid& g, const std::vector<uint8_t>& inside) {
    return {voxel::solid_euler_characteristic(g, inside), voxel::solid_part_count(g, inside)};
}

// The solid at twice the resolution (its octant samples), with its specks and bubbles dropped as the voxel
// solid's are (the same volume), and its topology; nullopt when it would exceed kMaxFineVoxels.
std::optional<SolidTopology> fine_solid_topology(const VoxelSolid& solid, const VoxelQuadOptions& options) {
    if (solid.octants.empty()) return std::nullopt;
    const Grid fine = voxel::fine_grid(solid.g);
    if (fine.voxel_count() > kMaxFineVoxels) return std::nullopt;
    std::vector<uint8_t> inside = voxel::fine_solid(solid.g, solid.octants);
    if (options.min_part_voxels > 1) {
        size_t parts = 0, voxels = 0;
        voxel::drop_small_parts(fine, inside, 1, 8 * size_t(options.min_part_voxels), parts, voxels);
        voxel::drop_small_parts(fine, inside, 0, 8 * size_t(options.min_part_voxels), parts, voxels);
    }
    return solid_topology(fine, inside);
}

// What the topology check found: whether it ran, whether a value agreed, the smaller sizes probed, the
// topology of the solid used and the agreed one (else the first try's finer sampling).
struct TopologyCheck {
    bool checked = false, matched = false;
    size_t refinements = 0;
    SolidTopology used, fine;
};

// Where the voxel solid's topology (Euler characteristic and parts) differs from that of its octant samples
// (the solid at twice the resolution), features thinner than a voxel were lost, merged or cut in ways the
// steps of build_voxel_solid could not mend, or the finer sampling itself is wrong (it perforates walls
// thinner than its spacing). So smaller voxels are tried until two sizes in a row agree with their own finer
// sampling on one value, up to max_topology_refinement times the faces (one more size may be probed to
// confirm); then the largest size tried whose solid has that value is used (the requested one if it had it):
// h, solid and its build's stats are replaced by that size's. Without such a value they stay.
TopologyCheck refine_for_topology(const RangeImageSet& images, const SceneSource& surface, const HitParity& parity,
                                  const VoxelQuadOptions& options, const VoxelQuadStats& pristine, double& h,
                                  VoxelSolid& solid, VoxelQuadStats& stats) {
    const Box3 box = surface.bounds();
    auto fits = [&](double size) {
        for (int a = 0; a < 3; ++a)
            if (voxels_along(box.sizes()[a], size) > double(options.max_voxels_per_axis)) return false;
        return true;
    };
    struct Try {
        double h;
        SolidTopology coarse;
        std::optional<SolidTopology> fine;
        bool agrees() const { return fine && *fine == coarse; }
    };
    std::vector<Try> tries = {{h, solid_topology(solid.g, solid.inside), fine_solid_topology(solid, options)}};
    std::optional<SolidTopology> agreed;
    if (tries[0].agrees()) agreed = tries[0].coarse;
    VoxelSolid last;
    VoxelQuadStats last_stats;
    for (double next = h; tries[0].fine && !agreed;) {
        next *= kTopologyRefinementStep;
        const bool confirming = tries.back().agrees();
        const double faces = options.voxel_size * options.voxel_size / (next * next);
        if ((!confirming && faces > options.max_topology_refinement) || !fits(next)) break;
        last_stats = pristine;
        last = build_voxel_solid(images, &surface, parity, next, options, last_stats);
        tries.push_back({next, solid_topology(last.g, last.inside), fine_solid_topology(last, options)});
        const Try& previous = tries[tries.size() - 2];
        if (tries.back().agrees() && previous.agrees() && previous.coarse == tries.back().coarse) agreed = previous.coarse;
        if (!tries.back().fine) break;
    }
    size_t chosen = 0;
    if (agreed) {
        while (tries[chosen].coarse != *agreed) ++chosen;
        if (chosen > 0) {
            h = tries[chosen].h;
            if (chosen + 1 == tries.size()) {
                solid = std::move(last), stats = last_stats;
            } else {
                stats = pristine;
                solid = build_voxel_solid(images, &surface, parity, h, options, stats);
            }
        }
    }
    TopologyCheck out;
    out.checked = tries[0].fine.has_value();
    out.matched = agreed.has_value();
    out.refinements = tries.size() - 1;
    out.used = tries[chosen].coarse;
    out.fine = agreed ? *agreed : tries[0].fine.value_or(tries[0].coarse);
    return out;
}

// How far the mesh's worst corner is from flat or shut (90 at best).
double worst_corner(const PolyMesh& mesh) {
    double worst = 90.0;
    for (size_t f = 0; f < mesh.face_count(); ++f) {
        const uint32_t n = mesh.face_size(f);
        const uint32_t* q = mesh.face(f);
        for (uint32_t c = 0; c < n; ++c) {
            const Vec3& p = mesh.positions[q[c]];
            const double a = vector_angle_deg(mesh.positions[q[(c + n - 1) % n]] - p, mesh.positions[q[(c + 1) % n]] - p);
            worst = std::min(worst, std::min(a, 180.0 - a));
        }
    }
    return worst;
}

// A few corners per mesh come out nearly flat or folded shut (2-10 degrees: where the relaxation and the moves
// onto the surface pulled a vertex onto a crease, or between the two sides of a thin part). Each vertex of a
// corner outside [bad_deg, 180 - bad_deg] tries a few places (its neighbours' mean, its quads' centres, and
// halfway to each, moved onto the surface) and takes the one whose quads have the best worst corner, if that
// beats its own; vertices in order, a few passes. Faces that cross afterwards get their vertices back.
// Returns the vertices moved and kept.
size_t improve_worst_corners(PolyMesh& mesh, const SceneSource* surface, double bad_deg) {
    const size_t nv = mesh.positions.size();
    std::vector<std::vector<uint32_t>> faces_of(nv);
    for (size_t f = 0; f < mesh.face_count(); ++f)
        for (uint32_t c = 0; c < mesh.face_size(f); ++c) faces_of[mesh.face(f)[c]].push_back(uint32_t(f));
    auto corner = [&](const std::vector<Vec3>& p, size_t f, uint32_t c) {
        const uint32_t n = mesh.face_size(f);
        const uint32_t* q = mesh.face(f);
        return vector_angle_deg(p[q[(c + n - 1) % n]] - p[q[c]], p[q[(c + 1) % n]] - p[q[c]]);
    };
    // How far the worst corner of v's quads is from flat or shut (90 at best).
    auto worst_around = [&](const std::vector<Vec3>& p, uint32_t v) {
        double worst = 90.0;
        for (uint32_t f : faces_of[v])
            for (uint32_t c = 0; c < mesh.face_size(f); ++c) {
                const double a = corner(p, f, c);
                worst = std::min(worst, std::min(a, 180.0 - a));
            }
        return worst;
    };
    std::vector<Vec3>& p = mesh.positions;
    const std::vector<Vec3> before = p;
    std::vector<uint8_t> moved(nv, 0);
    for (int pass = 0; pass < 3; ++pass) {
        bool any = false;
        for (uint32_t v = 0; v < nv; ++v) {
            const double current = worst_around(p, v);
            if (current >= bad_deg) continue;
            std::vector<Vec3> candidates;
            Vec3 mean = Vec3::Zero();
            size_t neighbours = 0;
            for (uint32_t f : faces_of[v]) {
                const uint32_t n = mesh.face_size(f);
                const uint32_t* q = mesh.face(f);
                Vec3 centre = Vec3::Zero();
                for (uint32_t c = 0; c < n; ++c) {
                    centre += p[q[c]];
                    if (q[c] == v) mean += p[q[(c + 1) % n]] + p[q[(c + n - 1) % n]], neighbours += 2;
                }
                candidates.push_back(centre / double(n));
            }
            if (neighbours == 0) continue;
            candidates.push_back(mean / double(neighbours));
            for (size_t k = 0, count = candidates.size(); k < count; ++k) candidates.push_back(0.5 * (p[v] + candidates[k]));
            const Vec3 keep = p[v];
            Vec3 best = keep;
            double best_score = current;
            for (Vec3 x : candidates) {
                if (surface) {
                    const Vec3 q = surface->closest_point(x);
                    if (q.allFinite()) x = q;
                }
                p[v] = x;
                const double score = worst_around(p, v);
                if (score > best_score + 1e-9) best_score = score, best = x;
            }
            p[v] = best;
            if (best != keep) moved[v] = 1, any = true;
        }
        if (!any) break;
    }
    if (std::find(moved.begin(), moved.end(), uint8_t(1)) == moved.end()) return 0;
    // Nothing may cross that did not: faces of moved vertices that cross get all their vertices back.
    for (int round = 0; round < 4; ++round) {
        bool reverted = false;
        for (const auto& [f, g] : find_self_intersections(mesh))
            for (uint32_t face : {f, g}) {
                bool touched = false;
                for (uint32_t c = 0; c < mesh.face_size(face); ++c) touched |= moved[mesh.face(face)[c]] != 0;
                if (!touched) continue;
                for (uint32_t c = 0; c < mesh.face_size(face); ++c) {
                    const uint32_t v = mesh.face(face)[c];
                    if (moved[v]) p[v] = before[v], moved[v] = 0, reverted = true;
                }
            }
        if (!reverted) break;
    }
    size_t kept = 0;
    for (uint8_t m : moved) kept += m;
    return kept;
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

    double h = options.voxel_size;
    const VoxelQuadStats pristine = st;  // the stats before any solid is built (the counts add up per build)
    VoxelQuadStats first = pristine;
    VoxelSolid solid = build_voxel_solid(images, surface, parity, h, options, first);

    st = first;
    if (options.max_topology_refinement >= 1.0 && from_distance) {
        const TopologyCheck check = refine_for_topology(images, *surface, parity, options, pristine, h, solid, st);
        st.topology_checked = check.checked;
        st.topology_matched = check.matched;
        st.topology_refinements = check.refinements;
        st.solid_euler_characteristic = check.used.euler;
        st.solid_parts = check.used.parts;
        st.fine_solid_euler_characteristic = check.fine.euler;
        st.fine_solid_parts = check.fine.parts;
    }
    st.voxel_size = h;
    st.requested_voxel_size = options.voxel_size;
    Grid& g = solid.g;
    std::vector<float>& distance = solid.distance;
    std::vector<uint8_t>& inside = solid.inside;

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

    // 5. Onto the surface; fewer irregular vertices (on a copy: the staircase connectivity is the one whose
    // surface-nets places are known not to cross); smoothing along the surface, each round followed by the
    // move onto it; untangling. If the changed connectivity leaves faces crossing, the staircase one is used.
    const bool snap = options.snap_to_surface && from_distance;
    project_onto(snap ? surface : nullptr, mesh.positions);
    if (options.fix_connectivity) {
        // The fixes on `from` (its places `from_nets`, `from_mid`), then the placement; false (nothing
        // changed) if faces cross after it.
        auto fix = [&](const PolyMesh& from, const std::vector<Vec3>& from_nets, const std::vector<Vec3>& from_mid,
                       PolyMesh& to, std::vector<Vec3>& to_nets, std::vector<Vec3>& to_mid, QuadValenceStats& vs,
                       size_t& unsnapped) {
            std::vector<uint32_t> vertex_of;
            PolyMesh fixed = improve_quad_valences(from, options.valence, &vertex_of, &vs);
            std::vector<Vec3> fixed_nets(fixed.vertex_count(), Vec3::Zero()), fixed_mid(fixed.vertex_count(), Vec3::Zero());
            std::vector<int> merged(fixed.vertex_count(), 0);
            for (size_t v = 0; v < vertex_of.size(); ++v)
                fixed_nets[vertex_of[v]] += from_nets[v], fixed_mid[vertex_of[v]] += from_mid[v], ++merged[vertex_of[v]];
            for (size_t v = 0; v < fixed_nets.size(); ++v) fixed_nets[v] /= double(merged[v]), fixed_mid[v] /= double(merged[v]);
            project_onto(snap ? surface : nullptr, fixed.positions);
            if (!place_along_surface(fixed, fixed_nets, fixed_mid, snap ? surface : nullptr, options, unsnapped, &st.feature_vertices))
                return false;
            to = std::move(fixed);
            to_nets = std::move(fixed_nets);
            to_mid = std::move(fixed_mid);
            return true;
        };
        QuadValenceStats vs;
        size_t unsnapped = 0;
        PolyMesh fixed;
        std::vector<Vec3> fixed_nets, fixed_mid;
        if (fix(mesh, nets, mid, fixed, fixed_nets, fixed_mid, vs, unsnapped)) {
            st.diagonal_collapses = vs.diagonal_collapses;
            st.edge_rotations = vs.edge_rotations;
            st.unsnapped_vertices = unsnapped;
            // Again on the relaxed places, where quads the staircase had folded are flat and convex enough for
            // the operations' checks.
            for (int again = 0; again < options.connectivity_refixes; ++again) {
                QuadValenceStats vs2;
                PolyMesh refixed;
                std::vector<Vec3> refixed_nets, refixed_mid;
                size_t refixed_unsnapped = 0;
                if (!fix(fixed, fixed_nets, fixed_mid, refixed, refixed_nets, refixed_mid, vs2, refixed_unsnapped)) break;
                if (vs2.diagonal_collapses + vs2.edge_rotations == 0) break;
                // The placement starts again from the surface-nets places, where a quad the new operations
                // made may fold nearly shut beyond what the worst-corner fix mends; then the round is not kept
                // (candle stand: 25 -> 4 degrees).
                if (options.worst_corner_deg > 0.0) {
                    PolyMesh mended_before = fixed, mended_after = refixed;
                    improve_worst_corners(mended_before, snap ? surface : nullptr, options.worst_corner_deg);
                    improve_worst_corners(mended_after, snap ? surface : nullptr, options.worst_corner_deg);
                    const double worst_before = worst_corner(mended_before), worst_after = worst_corner(mended_after);
                    if (worst_after < worst_before && worst_after < options.worst_corner_deg) break;
                }
                unsnapped = refixed_unsnapped;
                st.diagonal_collapses += vs2.diagonal_collapses;
                st.edge_rotations += vs2.edge_rotations;
                st.unsnapped_vertices = unsnapped;
                fixed = std::move(refixed);
                fixed_nets = std::move(refixed_nets);
                fixed_mid = std::move(refixed_mid);
            }
            mesh = std::move(fixed);
        } else {
            st.connectivity_fix_undone = true;
        }
    }
    if (!options.fix_connectivity || st.connectivity_fix_undone)
        place_along_surface(mesh, nets, mid, snap ? surface : nullptr, options, st.unsnapped_vertices, &st.feature_vertices);
    if (options.worst_corner_deg > 0.0)
        st.corner_fix_vertices = improve_worst_corners(mesh, snap ? surface : nullptr, options.worst_corner_deg);
    st.seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
    if (stats_out) *stats_out = st;
    return mesh;
}

}  // namespace rangequad
