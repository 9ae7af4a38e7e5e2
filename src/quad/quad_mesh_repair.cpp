// repair_quad_mesh: the three steps in order (clean-up, parity, filling), the shared half-edge and loop
// helpers, the output and the report.
#include "rangequad/quad/quad_mesh_repair.h"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <map>
#include <set>

#include "quad_repair_internal.h"
#include "rangequad/core/error.h"
#include "rangequad/core/poly_mesh_topology.h"

namespace rangequad {
namespace quad_repair_detail {

uint32_t QuadSoup::add_vertex(const Vec3& p, const std::vector<uint32_t>& from, const SceneSource* surface) {
    positions.push_back(onto_surface(surface, p));
    if (!uv.empty()) {
        Eigen::Vector2d sum = Eigen::Vector2d::Zero();
        for (uint32_t v : from) sum += uv[v];
        uv.push_back(from.empty() ? sum : Eigen::Vector2d(sum / double(from.size())));
    }
    return static_cast<uint32_t>(positions.size() - 1);
}

HalfEdges::HalfEdges(const QuadSoup& soup) {
    corner.reserve(soup.quads.size() * 4);
    for (size_t f = 0; f < soup.quads.size(); ++f)
        for (uint32_t k = 0; k < 4; ++k)
            corner.emplace(directed_key(soup.quads[f][k], soup.quads[f][(k + 1) % 4]), uint32_t(4 * f + k));
}

std::vector<uint32_t> quad_components(const QuadSoup& soup, const HalfEdges& half_edges, size_t* count) {
    const size_t nf = soup.quads.size();
    std::vector<uint32_t> parent(nf);
    for (size_t f = 0; f < nf; ++f) parent[f] = uint32_t(f);
    auto find = [&](uint32_t x) {
        while (parent[x] != x) x = parent[x] = parent[parent[x]];
        return x;
    };
    for (size_t f = 0; f < nf; ++f)
        for (uint32_t k = 0; k < 4; ++k) {
            const uint32_t twin = half_edges.find(soup.quads[f][(k + 1) % 4], soup.quads[f][k]);
            if (twin == kNone) continue;
            const uint32_t a = find(uint32_t(f)), b = find(twin / 4);
            if (a != b) parent[std::max(a, b)] = std::min(a, b);
        }
    std::vector<uint32_t> label(nf, kNone), out(nf);
    size_t n = 0;
    for (size_t f = 0; f < nf; ++f) {
        const uint32_t root = find(uint32_t(f));
        if (label[root] == kNone) label[root] = uint32_t(n++);
        out[f] = label[root];
    }
    if (count) *count = n;
    return out;
}

std::vector<BoundaryLoop> boundary_loops(const QuadSoup& soup, const HalfEdges& half_edges,
                                         const std::vector<uint32_t>& component_of_face) {
    // Outgoing boundary half-edge per vertex (with the face holding it), ordered by vertex.
    std::map<uint32_t, std::pair<uint32_t, uint32_t>> next;
    for (size_t f = 0; f < soup.quads.size(); ++f)
        for (uint32_t k = 0; k < 4; ++k) {
            const uint32_t a = soup.quads[f][k], b = soup.quads[f][(k + 1) % 4];
            if (half_edges.find(b, a) != kNone) continue;
            auto [it, inserted] = next.emplace(a, std::make_pair(b, uint32_t(f)));
            if (!inserted && b < it->second.first) it->second = {b, uint32_t(f)};  // not manifold: keep one
        }
    std::vector<BoundaryLoop> loops;
    std::map<uint32_t, bool> visited;
    for (const auto& [start, first] : next) {
        if (visited[start]) continue;
        BoundaryLoop loop;
        loop.component = component_of_face[first.second];
        uint32_t v = start;
        while (!visited[v]) {
            visited[v] = true;
            loop.vertices.push_back(v);
            const auto it = next.find(v);
            if (it == next.end()) break;
            v = it->second.first;
        }
        for (size_t i = 0; i < loop.vertices.size(); ++i) {
            const Vec3& p = soup.positions[loop.vertices[i]];
            loop.centroid += p;
            loop.length += (soup.positions[loop.vertices[(i + 1) % loop.vertices.size()]] - p).norm();
        }
        loop.centroid /= double(loop.vertices.size());
        loops.push_back(std::move(loop));
    }
    return loops;
}

double corner_angle(const Vec3& previous, const Vec3& corner, const Vec3& next, const Vec3& normal) {
    const Vec3 e1 = next - corner, e0 = previous - corner;
    const double length = normal.norm();
    double a = std::atan2(normal.dot(e1.cross(e0)) / (length > 0 ? length : 1.0), e1.dot(e0));
    if (a < 0) a += 2 * M_PI;
    return a;
}

double quad_shape(const std::array<Vec3, 4>& c, const Vec3& normal) {
    double worst = M_PI;
    for (int k = 0; k < 4; ++k) {
        const double a = corner_angle(c[(k + 3) % 4], c[k], c[(k + 1) % 4], normal);
        worst = std::min(worst, std::min(a, M_PI - a));
    }
    return worst;
}

Vec3 polygon_vector_area(const std::vector<Vec3>& points) {
    Vec3 centre = Vec3::Zero();
    for (const Vec3& p : points) centre += p;
    centre /= double(std::max<size_t>(points.size(), 1));
    Vec3 sum = Vec3::Zero();
    for (size_t i = 0; i < points.size(); ++i)
        sum += 0.5 * (points[i] - centre).cross(points[(i + 1) % points.size()] - centre);
    return sum;
}

}  // namespace quad_repair_detail

using namespace quad_repair_detail;

namespace {

QuadRepairLoop left_open(const BoundaryLoop& loop, const char* reason) {
    QuadRepairLoop out;
    out.edges = loop.edges();
    out.length = loop.length;
    out.position = loop.centroid;
    out.reason = reason;
    return out;
}

// The smallest corner angle (unsigned, in 3D) of the quads not in `kept`; 0 when all are.
double smallest_new_corner_deg(const QuadSoup& soup, const std::set<Quad>& kept) {
    double smallest = 180.0;
    bool any = false;
    for (const Quad& q : soup.quads) {
        if (q[0] == kNone || kept.count(q)) continue;
        any = true;
        for (int k = 0; k < 4; ++k) {
            const Vec3& p = soup.positions[q[k]];
            const Vec3 a = soup.positions[q[(k + 1) % 4]] - p, b = soup.positions[q[(k + 3) % 4]] - p;
            const double c = a.dot(b) / std::max(a.norm() * b.norm(), 1e-300);
            smallest = std::min(smallest, std::acos(std::clamp(c, -1.0, 1.0)) * 180.0 / M_PI);
        }
    }
    return any ? smallest : 0.0;
}

// The soup as a PolyMesh, without the vertices no face uses (the others in their order).
size_t write_back(const QuadSoup& soup, PolyMesh& mesh) {
    std::vector<uint32_t> remap(soup.positions.size(), kNone);
    for (const Quad& q : soup.quads)
        if (q[0] != kNone)
            for (uint32_t v : q) remap[v] = 0;
    PolyMesh out;
    for (size_t v = 0; v < soup.positions.size(); ++v) {
        if (remap[v] == kNone) continue;
        remap[v] = uint32_t(out.positions.size());
        out.positions.push_back(soup.positions[v]);
        if (!soup.uv.empty()) out.uv.push_back(soup.uv[v]);
    }
    out.face_vertices.reserve(4 * soup.quads.size());  // dead faces ({kNone...}, cut off spikes) are skipped
    out.face_offsets.reserve(soup.quads.size() + 1);
    for (const Quad& q : soup.quads)
        if (q[0] != kNone) out.add_face({remap[q[0]], remap[q[1]], remap[q[2]], remap[q[3]]});
    const size_t dropped = soup.positions.size() - out.positions.size();
    mesh = std::move(out);
    return dropped;
}

}  // namespace

QuadRepairReport repair_quad_mesh(PolyMesh& mesh, const SceneSource* surface, const QuadRepairOptions& options) {
    const auto start = std::chrono::steady_clock::now();
    validate_poly_mesh(mesh, "repair_quad_mesh");
    if (options.relax_iterations < 0)
        throw InputError("repair_quad_mesh: relax_iterations must be >= 0, not " + std::to_string(options.relax_iterations));
    if (!(options.max_projection_fraction > 0))
        throw InputError("repair_quad_mesh: max_projection_fraction must be > 0, not " +
                         std::to_string(options.max_projection_fraction));
    if (!(options.good_fill_angle_deg >= 0 && options.good_fill_angle_deg <= 90))
        throw InputError("repair_quad_mesh: good_fill_angle_deg must be in [0, 90], not " +
                         std::to_string(options.good_fill_angle_deg));
    QuadRepairReport report;
    report.faces_before = mesh.face_count();
    const size_t vertices_before = mesh.vertex_count();

    QuadSoup soup = clean_to_manifold_quads(mesh, options, report);
    const size_t faces_cleaned = soup.quads.size();
    const std::set<Quad> kept(soup.quads.begin(), soup.quads.end());
    {
        const HalfEdges he(soup);
        const std::vector<BoundaryLoop> loops = boundary_loops(soup, he, quad_components(soup, he));
        report.loops_found = loops.size();
        for (const BoundaryLoop& loop : loops) report.odd_loops += loop.edges() % 2;
    }
    if (options.fix_parity && report.odd_loops) fix_loop_parity(soup, surface, report);

    // Fill the even loops. Loops are disjoint (step 1 left no vertex on two), so each fill sees the others
    // as they were; only the half-edges it adds itself matter to it, and fill_loop tracks those.
    {
        const HalfEdges he(soup);
        const std::vector<BoundaryLoop> loops = boundary_loops(soup, he, quad_components(soup, he));
        std::vector<uint8_t> on_boundary(soup.positions.size(), 0);
        for (const BoundaryLoop& loop : loops)
            for (uint32_t v : loop.vertices) on_boundary[v] = 1;
        for (const BoundaryLoop& loop : loops) {
            if (loop.edges() % 2) {
                if (!options.fix_parity) report.loops_left.push_back(left_open(loop, "odd_unpaired"));
                continue;  // fix_loop_parity reported it
            }
            if (loop.edges() > options.max_hole_edges) {
                report.loops_left.push_back(left_open(loop, "too_large"));
                continue;
            }
            size_t spikes = 0;
            if (const char* why = fill_loop(soup, he, loop, on_boundary, surface, options, spikes))
                report.loops_left.push_back(left_open(loop, why));
            else ++report.loops_filled;
            report.removed_spikes += spikes;
        }
    }
    report.faces_added = soup.quads.size() - faces_cleaned;
    report.new_corner_min_deg = smallest_new_corner_deg(soup, kept);
    report.vertices_added = soup.positions.size() - vertices_before;
    report.vertices_removed = write_back(soup, mesh);
    report.faces_after = mesh.face_count();
    report.seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
    return report;
}

std::string repair_summary(const QuadRepairReport& r) {
    std::string out = "removed " + std::to_string(r.faces_removed()) + " faces";
    std::vector<std::pair<size_t, const char*>> reasons = {
        {r.removed_non_quad, "non-quad"},
        {r.removed_repeated_vertex, "repeated vertex"},
        {r.removed_zero_area, "zero area"},
        {r.removed_duplicate, "duplicate"},
        {r.removed_non_manifold_edge, "non-manifold edge"},
        {r.removed_non_orientable, "non-orientable"},
        {r.removed_non_manifold_vertex, "non-manifold vertex"},
        {r.removed_fragment_faces, "fragment"},
        {r.removed_spikes, "hole spike"}};
    std::string why;
    for (const auto& [n, name] : reasons)
        if (n) why += (why.empty() ? "" : ", ") + std::to_string(n) + " " + name;
    if (!why.empty()) out += " (" + why + ")";
    if (r.flipped_faces) out += ", flipped " + std::to_string(r.flipped_faces);
    out += "; " + std::to_string(r.loops_found) + " loops (" + std::to_string(r.odd_loops) + " odd): " +
           std::to_string(r.parity_paths) + " parity paths (" + std::to_string(r.parity_path_faces) + " faces), " +
           std::to_string(r.loops_filled) + " filled; +" + std::to_string(r.vertices_added) + " vertices; " +
           std::to_string(r.loops_left.size()) + " left open";
    if (!r.loops_left.empty()) {
        std::map<std::string, size_t> by;
        for (const auto& l : r.loops_left) ++by[l.reason];
        std::string list;
        for (const auto& [k, n] : by) list += (list.empty() ? "" : ", ") + std::to_string(n) + " " + k;
        out += " (" + list + ")";
    }
    return out;
}

}  // namespace rangequad
