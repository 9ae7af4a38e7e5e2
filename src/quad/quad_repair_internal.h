#pragma once
// Shared by the steps of repair_quad_mesh: a quad mesh being edited (faces as four vertex ids), its directed
// half-edges, boundary loops and components, and the small geometric helpers the steps agree on.
#include <array>
#include <cstdint>
#include <unordered_map>
#include <vector>

#include <Eigen/Core>

#include "rangequad/quad/quad_mesh_repair.h"

namespace rangequad {
namespace quad_repair_detail {

constexpr uint32_t kNone = 0xFFFFFFFFu;

using Quad = std::array<uint32_t, 4>;

struct QuadSoup {
    std::vector<Vec3> positions;
    std::vector<Eigen::Vector2d> uv;  // empty or one per vertex
    std::vector<Quad> quads;

    // A new vertex at p (onto the surface when given) whose uv is the average of `from`'s.
    uint32_t add_vertex(const Vec3& p, const std::vector<uint32_t>& from, const SceneSource* surface);
};

inline uint64_t directed_key(uint32_t a, uint32_t b) { return (uint64_t(a) << 32) | b; }
inline uint64_t undirected_key(uint32_t a, uint32_t b) { return a < b ? directed_key(a, b) : directed_key(b, a); }

// Directed half-edges of a manifold, consistently oriented quad mesh: (a, b) -> 4 * face + corner, where
// the corner's vertex is a and the next one b.
struct HalfEdges {
    std::unordered_map<uint64_t, uint32_t> corner;
    explicit HalfEdges(const QuadSoup& soup);
    uint32_t find(uint32_t a, uint32_t b) const {
        const auto it = corner.find(directed_key(a, b));
        return it == corner.end() ? kNone : it->second;
    }
    bool has_edge(uint32_t a, uint32_t b) const { return find(a, b) != kNone || find(b, a) != kNone; }
};

// A boundary loop: vertices[i] -> vertices[i + 1] is a face's half-edge with no twin, so the hole lies to the
// right of the loop; a face filling it runs the other way.
struct BoundaryLoop {
    std::vector<uint32_t> vertices;
    uint32_t component = 0;
    double length = 0.0;
    Vec3 centroid = Vec3::Zero();
    size_t edges() const { return vertices.size(); }
};

// Precondition: manifold, consistently oriented (every vertex has at most one outgoing boundary half-edge).
// Loops in the order of their lowest vertex, each starting there.
std::vector<BoundaryLoop> boundary_loops(const QuadSoup& soup, const HalfEdges& half_edges,
                                         const std::vector<uint32_t>& component_of_face);

// Faces joined across edges; numbered in the order of their lowest face.
std::vector<uint32_t> quad_components(const QuadSoup& soup, const HalfEdges& half_edges, size_t* count = nullptr);

// Corner angle of a polygon counter-clockwise about `normal` (any length), in [0, 2 pi): the turn from the
// direction to the next corner to the direction to the previous one, measured about the normal.
double corner_angle(const Vec3& previous, const Vec3& corner, const Vec3& next, const Vec3& normal);

// The worst corner of a quad (counter-clockwise about `normal`): min over corners of min(a, pi - a), so pi/2
// for a rectangle, small for a sliver, negative for a reflex corner.
double quad_shape(const std::array<Vec3, 4>& corners, const Vec3& normal);

// Sum of the fan triangles' area vectors about the centroid (the polygon's normal times its area).
Vec3 polygon_vector_area(const std::vector<Vec3>& points);

inline Vec3 onto_surface(const SceneSource* surface, const Vec3& p) {
    return surface && surface->has_distance() ? surface->closest_point(p) : p;
}

// Step 1: `mesh` (any faces) to a manifold, consistently oriented quad soup; counts in `report`.
QuadSoup clean_to_manifold_quads(const PolyMesh& mesh, const QuadRepairOptions& options, QuadRepairReport& report);

// Step 2: pairs the odd loops of each component by split paths; odd loops left without a partner are
// appended to report.loops_left.
void fix_loop_parity(QuadSoup& soup, const SceneSource* surface, QuadRepairReport& report);

// Step 3: fills `loop` (even) with quads appended to soup.quads and returns null; or, when no fill passes the
// checks, changes nothing and returns why (a QuadRepairLoop reason). Faces cut off the loop's spikes for a
// better fill become {kNone x 4} in soup.quads (dropped on output), counted in `spikes_removed`.
// `on_boundary`: per vertex, whether it is on any boundary loop.
const char* fill_loop(QuadSoup& soup, const HalfEdges& half_edges, const BoundaryLoop& loop, const std::vector<uint8_t>& on_boundary,
                      const SceneSource* surface, const QuadRepairOptions& options, size_t& spikes_removed);

}  // namespace quad_repair_detail
}  // namespace rangequad
