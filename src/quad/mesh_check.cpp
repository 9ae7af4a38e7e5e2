#include "rangequad/quad/mesh_check.h"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <limits>
#include <memory>
#include <numeric>

#include "rangequad/core/error.h"
#include "rangequad/core/poly_mesh_geometry.h"
#include "rangequad/core/poly_mesh_topology.h"
#include "rangequad/core/poly_mesh_triangulation.h"
#include "rangequad/quad/self_intersections.h"
#include "rangequad/scene/winding_number.h"

namespace rangequad {

namespace {

constexpr double kPi = 3.14159265358979323846;

std::string fmt(const char* format, double a, double b = 0, double c = 0) {
    char buf[160];
    std::snprintf(buf, sizeof buf, format, a, b, c);
    return buf;
}

// Collects problems, keeping the first `cap` of each kind and counting all.
class Problems {
public:
    Problems(MeshReport& report, size_t cap) : report_(report), cap_(cap) {}
    void add(const std::string& kind, const Vec3& position, const std::string& detail) {
        if (report_.problem_counts[kind]++ < cap_) report_.problems.push_back({kind, position, detail});
    }

private:
    MeshReport& report_;
    size_t cap_;
};

// Fewer than 3 corners, a repeated vertex, or a zero area (of the centroid fan).
bool is_degenerate(const PolyMesh& mesh, size_t f, std::string& why) {
    const uint32_t n = mesh.face_size(f);
    const uint32_t* c = mesh.face(f);
    if (n < 3) {
        why = std::to_string(n) + " corners";
        return true;
    }
    for (uint32_t i = 0; i < n; ++i)
        for (uint32_t j = i + 1; j < n; ++j)
            if (c[i] == c[j]) {
                why = "vertex " + std::to_string(c[i]) + " repeated";
                return true;
            }
    double longest = 0;
    for (uint32_t i = 0; i < n; ++i)
        longest = std::max(longest, (mesh.positions[c[(i + 1) % n]] - mesh.positions[c[i]]).squaredNorm());
    const double area = face_area(mesh, f);
    // Relative to the face's own size: a small face is fine, a face with no extent across is not.
    if (longest == 0 || area <= 1e-10 * longest) {
        why = "zero area";
        return true;
    }
    return false;
}

// Signed volume enclosed by the faces (centroid fans), about `origin` to keep the sum well conditioned.
double signed_volume(const PolyMesh& mesh, const std::vector<uint32_t>& faces, const Vec3& origin) {
    double volume = 0;
    for (uint32_t f : faces)
        for_each_fan_triangle(mesh, f, [&](const Vec3& c, const Vec3& a, const Vec3& b) {
            volume += (c - origin).dot((a - origin).cross(b - origin)) / 6.0;
        });
    return volume;
}

}  // namespace

double faces_winding_number(const PolyMesh& mesh, const std::vector<uint32_t>& faces, const Vec3& p) {
    double angle = 0;
    for (uint32_t f : faces)
        for_each_fan_triangle(mesh, f, [&](const Vec3& c, const Vec3& a, const Vec3& b) { angle += triangle_solid_angle(c, a, b, p); });
    // triangle_solid_angle is positive seen from the back: inside an outward surface the sum is +4 pi.
    return angle / (4 * kPi);
}

Distribution summarize(std::vector<double>& values) {
    Distribution d;
    d.count = values.size();
    if (values.empty()) return d;
    std::sort(values.begin(), values.end());
    d.min = values.front();
    d.max = values.back();
    const size_t n = values.size();
    d.median = n % 2 ? values[n / 2] : 0.5 * (values[n / 2 - 1] + values[n / 2]);
    d.p95 = values[std::min(n - 1, static_cast<size_t>(std::ceil(0.95 * double(n))) - 1)];
    // Summed in sorted order: the same mean whatever order the values came in.
    d.mean = std::accumulate(values.begin(), values.end(), 0.0) / double(n);
    return d;
}

MeshReport check_mesh(const PolyMesh& mesh, const MeshCheckOptions& options) {
    const auto start = std::chrono::steady_clock::now();
    validate_poly_mesh(mesh, "check_mesh");
    if (!(options.good_angle_min_deg >= 0 && options.good_angle_min_deg <= options.good_angle_max_deg &&
          options.good_angle_max_deg <= 180))
        throw InputError("check_mesh: the good corner angle range [" + std::to_string(options.good_angle_min_deg) +
                         ", " + std::to_string(options.good_angle_max_deg) + "] is not within [0, 180]");
    MeshReport r;
    Problems problems(r, options.max_problems_per_kind);
    const size_t nv = mesh.vertex_count(), nf = mesh.face_count();
    const auto& pos = mesh.positions;
    r.vertices = nv;
    r.faces = nf;

    // Faces: sizes, degenerate ones.
    std::vector<uint8_t> referenced(nv, 0);
    for (size_t f = 0; f < nf; ++f) {
        const uint32_t n = mesh.face_size(f);
        ++r.faces_by_size[n];
        for (uint32_t k = 0; k < n; ++k) referenced[mesh.face(f)[k]] = 1;
        if (n != 4) problems.add("non_quad_face", face_centroid(mesh, f), "face " + std::to_string(f) + " has " + std::to_string(n) + " corners");
        std::string why;
        if (is_degenerate(mesh, f, why)) {
            ++r.degenerate_faces;
            problems.add("degenerate_face", face_centroid(mesh, f), "face " + std::to_string(f) + ": " + why);
        }
    }
    const size_t referenced_count = std::accumulate(referenced.begin(), referenced.end(), size_t(0));
    r.unreferenced_vertices = nv - referenced_count;

    // Edges: boundary, non-manifold, orientation.
    const PolyMeshEdges edges = build_edges(mesh);
    r.edges = edges.count();
    std::vector<uint8_t> boundary_vertex(nv, 0), on_bad_edge(nv, 0);
    for (size_t e = 0; e < edges.count(); ++e) {
        const uint32_t uses = edges.use_count(e);
        const auto& ends = edges.ends[e];
        const Vec3 mid = 0.5 * (pos[ends[0]] + pos[ends[1]]);
        if (uses == 1) {
            ++r.boundary_edges;
            boundary_vertex[ends[0]] = boundary_vertex[ends[1]] = 1;
        } else if (uses > 2) {
            ++r.non_manifold_edges;
            on_bad_edge[ends[0]] = on_bad_edge[ends[1]] = 1;
            problems.add("non_manifold_edge", mid, "edge " + std::to_string(ends[0]) + "-" + std::to_string(ends[1]) +
                                                       " has " + std::to_string(uses) + " faces");
        } else {
            const uint32_t c0 = edges.use_corners[edges.use_offsets[e]], c1 = edges.use_corners[edges.use_offsets[e] + 1];
            if (edges.runs_forward(mesh, c0) == edges.runs_forward(mesh, c1)) ++r.inconsistent_edges;
        }
    }

    // Boundary loops: boundary edges joined at shared vertices (union-find over vertices).
    std::vector<uint32_t> parent(nv);
    std::iota(parent.begin(), parent.end(), 0u);
    auto find = [&](uint32_t x) {
        while (parent[x] != x) x = parent[x] = parent[parent[x]];
        return x;
    };
    for (size_t e = 0; e < edges.count(); ++e)
        if (edges.use_count(e) == 1) {
            const uint32_t a = find(edges.ends[e][0]), b = find(edges.ends[e][1]);
            if (a != b) parent[std::max(a, b)] = std::min(a, b);
        }
    struct Loop {
        size_t edges = 0;
        double length = 0;
        uint32_t first_vertex = kNoEdge;
        uint32_t component = 0;
    };
    std::vector<uint32_t> loop_of_root(nv, kNoEdge);
    std::vector<Loop> loops;

    // Components.
    const FaceComponents comps = face_components(mesh, edges);
    r.components.resize(comps.count);
    std::vector<std::vector<uint32_t>> faces_of(comps.count);
    for (size_t f = 0; f < nf; ++f) faces_of[comps.of_face[f]].push_back(static_cast<uint32_t>(f));
    for (size_t e = 0; e < edges.count(); ++e) {
        const uint32_t comp = comps.of_face[edges.face_of_corner[edges.use_corners[edges.use_offsets[e]]]];
        ComponentReport& cr = r.components[comp];
        ++cr.edges;
        const uint32_t uses = edges.use_count(e);
        if (uses == 1) {
            ++cr.boundary_edges;
            const uint32_t root = find(edges.ends[e][0]);
            if (loop_of_root[root] == kNoEdge) {
                loop_of_root[root] = static_cast<uint32_t>(loops.size());
                loops.push_back({0, 0, root, comp});
            }
            Loop& loop = loops[loop_of_root[root]];
            ++loop.edges;
            loop.length += (pos[edges.ends[e][0]] - pos[edges.ends[e][1]]).norm();
        } else if (uses > 2) {
            ++cr.non_manifold_edges;
        } else {
            const uint32_t c0 = edges.use_corners[edges.use_offsets[e]], c1 = edges.use_corners[edges.use_offsets[e] + 1];
            cr.inconsistent_edges += edges.runs_forward(mesh, c0) == edges.runs_forward(mesh, c1);
        }
    }
    r.boundary_loops = loops.size();
    for (const Loop& loop : loops) {
        ++r.components[loop.component].boundary_loops;
        problems.add("boundary_loop", pos[loop.first_vertex],
                     std::to_string(loop.edges) + " edges, length " + fmt("%.6g", loop.length) + ", component " +
                         std::to_string(loop.component + 1));
    }

    // Vertices: corners around each, the fan test, valence.
    std::vector<uint32_t> corner_offsets(nv + 1, 0), corners_of(mesh.face_vertices.size());
    for (uint32_t v : mesh.face_vertices) ++corner_offsets[v + 1];
    std::partial_sum(corner_offsets.begin(), corner_offsets.end(), corner_offsets.begin());
    {
        std::vector<uint32_t> fill(corner_offsets.begin(), corner_offsets.end() - 1);
        for (uint32_t c = 0; c < mesh.face_vertices.size(); ++c) corners_of[fill[mesh.face_vertices[c]]++] = c;
    }
    std::vector<uint32_t> previous_corner(mesh.face_vertices.size());
    for (uint32_t c = 0; c < mesh.face_vertices.size(); ++c) previous_corner[edges.next_corner[c]] = c;
    std::vector<uint8_t> non_manifold_vertex(nv, 0);
    std::vector<uint32_t> link_nodes, link_parent, link_degree;
    for (uint32_t v = 0; v < nv; ++v) {
        if (!referenced[v]) continue;
        // The link: for each corner at v, the edge between its previous and next vertex.
        link_nodes.clear();
        for (uint32_t k = corner_offsets[v]; k < corner_offsets[v + 1]; ++k) {
            const uint32_t c = corners_of[k];
            const uint32_t prev = mesh.face_vertices[previous_corner[c]], next = mesh.face_vertices[edges.next_corner[c]];
            if (prev != v) link_nodes.push_back(prev);
            if (next != v) link_nodes.push_back(next);
        }
        std::sort(link_nodes.begin(), link_nodes.end());
        link_nodes.erase(std::unique(link_nodes.begin(), link_nodes.end()), link_nodes.end());
        const size_t valence = link_nodes.size();  // distinct neighbours = distinct edges at v
        if (boundary_vertex[v]) ++r.boundary_valence_histogram[static_cast<uint32_t>(valence)];
        else {
            ++r.valence_histogram[static_cast<uint32_t>(valence)];
            r.irregular_vertices += valence != 4;
        }
        if (on_bad_edge[v]) continue;  // its problem is the non-manifold edge
        link_parent.resize(valence);
        link_degree.assign(valence, 0);
        std::iota(link_parent.begin(), link_parent.end(), 0u);
        auto lfind = [&](uint32_t x) {
            while (link_parent[x] != x) x = link_parent[x] = link_parent[link_parent[x]];
            return x;
        };
        auto node = [&](uint32_t w) {
            return static_cast<uint32_t>(std::lower_bound(link_nodes.begin(), link_nodes.end(), w) - link_nodes.begin());
        };
        for (uint32_t k = corner_offsets[v]; k < corner_offsets[v + 1]; ++k) {
            const uint32_t c = corners_of[k];
            const uint32_t prev = mesh.face_vertices[previous_corner[c]], next = mesh.face_vertices[edges.next_corner[c]];
            if (prev == v || next == v || prev == next) continue;
            const uint32_t a = node(prev), b = node(next);
            ++link_degree[a];
            ++link_degree[b];
            const uint32_t ra = lfind(a), rb = lfind(b);
            if (ra != rb) link_parent[std::max(ra, rb)] = std::min(ra, rb);
        }
        // One disk (a cycle) or one half-disk (a path): connected, no node of degree above 2.
        size_t roots = 0;
        for (uint32_t i = 0; i < valence; ++i) roots += lfind(i) == i;
        const bool fan_ok = roots <= 1 && *std::max_element(link_degree.begin(), link_degree.end()) <= 2;
        if (!fan_ok) {
            non_manifold_vertex[v] = 1;
            ++r.non_manifold_vertices;
            problems.add("non_manifold_vertex", pos[v],
                         "vertex " + std::to_string(v) + ": its faces form " + std::to_string(roots) + " fans");
        }
    }

    // Per component: vertices, Euler characteristic, genus, volume.
    {
        std::vector<uint32_t> last_component(nv, kNoEdge);
        for (uint32_t comp = 0; comp < comps.count; ++comp) {
            ComponentReport& cr = r.components[comp];
            cr.faces = faces_of[comp].size();
            for (uint32_t f : faces_of[comp])
                for (uint32_t k = 0; k < mesh.face_size(f); ++k) {
                    const uint32_t v = mesh.face(f)[k];
                    cr.bounds.extend(pos[v]);
                    if (last_component[v] != comp) {
                        last_component[v] = comp;
                        ++cr.vertices;
                        cr.non_manifold_vertices += non_manifold_vertex[v];
                    }
                }
            cr.euler_characteristic = static_cast<long long>(cr.vertices) - static_cast<long long>(cr.edges) +
                                      static_cast<long long>(cr.faces);
            cr.closed = cr.boundary_edges == 0;
            const long long twice_genus = 2 - cr.euler_characteristic - static_cast<long long>(cr.boundary_loops);
            if (cr.non_manifold_edges == 0 && cr.non_manifold_vertices == 0 && cr.inconsistent_edges == 0 &&
                twice_genus >= 0 && twice_genus % 2 == 0)
                cr.genus = static_cast<int>(twice_genus / 2);
            if (cr.closed) cr.signed_volume = signed_volume(mesh, faces_of[comp], cr.bounds.center());
        }
    }
    r.euler_characteristic = static_cast<long long>(referenced_count) - static_cast<long long>(r.edges) +
                             static_cast<long long>(nf);

    // Orientation patches: faces joined across two-use edges, each face's parity relative to its patch seed.
    {
        std::vector<int8_t> parity(nf, -1);
        std::vector<uint32_t> queue;
        for (size_t seed = 0; seed < nf; ++seed) {
            if (parity[seed] >= 0) continue;
            parity[seed] = 0;
            queue.assign(1, static_cast<uint32_t>(seed));
            std::vector<uint32_t> members;
            bool orientable = true;
            Vec3 conflict_at = Vec3::Zero();
            for (size_t qi = 0; qi < queue.size(); ++qi) {
                const uint32_t f = queue[qi];
                members.push_back(f);
                for (uint32_t c = mesh.face_offsets[f]; c < mesh.face_offsets[f + 1]; ++c) {
                    const uint32_t e = edges.edge_of_corner[c];
                    if (e == kNoEdge || edges.use_count(e) != 2) continue;
                    const uint32_t c0 = edges.use_corners[edges.use_offsets[e]], c1 = edges.use_corners[edges.use_offsets[e] + 1];
                    const uint32_t other = c0 == c ? c1 : c0;
                    const uint32_t g = edges.face_of_corner[other];
                    if (g == f) continue;
                    // Consistent across the edge: same parity; used the same way twice: opposite parity.
                    const int8_t want = static_cast<int8_t>(parity[f] ^ (edges.runs_forward(mesh, c) == edges.runs_forward(mesh, other)));
                    if (parity[g] < 0) {
                        parity[g] = want;
                        queue.push_back(g);
                    } else if (parity[g] != want && orientable) {
                        orientable = false;
                        conflict_at = 0.5 * (pos[edges.ends[e][0]] + pos[edges.ends[e][1]]);
                    }
                }
            }
            if (!orientable) {
                ++r.non_orientable_patches;
                problems.add("non_orientable_patch", conflict_at,
                             std::to_string(members.size()) + " faces that no choice of winding makes consistent");
                continue;
            }
            size_t odd = 0;
            for (uint32_t f : members) odd += parity[f];
            const int8_t minority = odd * 2 < members.size() ? 1 : odd * 2 > members.size() ? 0 : 1;
            for (uint32_t f : members)
                if (parity[f] == minority) {
                    ++r.flipped_faces;
                    problems.add("flipped_face", face_centroid(mesh, f),
                                 "face " + std::to_string(f) + " is wound against its neighbours");
                }
        }
    }

    // Nesting of closed, oriented, manifold components: the fewest enclosing components over a few sample
    // points of each (interpenetrating parts have some samples outside).
    {
        std::vector<uint32_t> sound;
        for (uint32_t comp = 0; comp < comps.count; ++comp) {
            const ComponentReport& cr = r.components[comp];
            if (cr.closed && cr.genus >= 0) sound.push_back(comp);
        }
        // Large components answer through the fast winding number (BVH and far field, built when first
        // needed); its error (below 0.05) does not matter against the threshold 1/2.
        constexpr size_t kDirectFaces = 2000;
        std::vector<std::unique_ptr<WindingNumber>> fast(comps.count);
        auto winding = [&](uint32_t comp, const Vec3& p) {
            if (faces_of[comp].size() < kDirectFaces) return faces_winding_number(mesh, faces_of[comp], p);
            if (!fast[comp]) {
                TriangleMesh triangles;
                triangles.vertices = mesh.positions;
                for (uint32_t f : faces_of[comp]) append_face_triangles(mesh, f, triangles.triangles);
                fast[comp] = std::make_unique<WindingNumber>(triangles);
            }
            return (*fast[comp])(p);
        };
        for (uint32_t comp : sound) {
            ComponentReport& cr = r.components[comp];
            const auto& faces = faces_of[comp];
            const size_t samples = std::min<size_t>(8, faces.size());
            int depth = std::numeric_limits<int>::max();
            for (size_t s = 0; s < samples; ++s) {
                const Vec3 p = face_centroid(mesh, faces[s * faces.size() / samples]);
                int enclosing = 0;
                for (uint32_t other : sound)
                    if (other != comp && r.components[other].bounds.contains(p) && std::abs(winding(other, p)) > 0.5)
                        ++enclosing;
                depth = std::min(depth, enclosing);
            }
            cr.nesting_depth = depth == std::numeric_limits<int>::max() ? 0 : depth;
            const bool want_positive = cr.nesting_depth % 2 == 0;
            cr.outward = want_positive ? cr.signed_volume > 0 : cr.signed_volume < 0;
            if (!cr.outward)
                problems.add("inward_component", face_centroid(mesh, faces.front()),
                             "component " + std::to_string(comp + 1) + " (inside " + std::to_string(cr.nesting_depth) +
                                 " others) has signed volume " + fmt("%.6g", cr.signed_volume) + ", expected " +
                                 (want_positive ? "> 0" : "< 0") + ": its faces point into the solid");
        }
    }

    // Self-intersections.
    if (options.find_self_intersections) {
        r.self_intersections_tested = true;
        const auto pairs = find_self_intersections(mesh, options.threaded);
        r.self_intersecting_pairs = pairs.size();
        std::vector<uint32_t> faces;
        for (const auto& [f, g] : pairs) {
            faces.push_back(f);
            faces.push_back(g);
            problems.add("self_intersection", 0.5 * (face_centroid(mesh, f) + face_centroid(mesh, g)),
                         "faces " + std::to_string(f) + " and " + std::to_string(g));
        }
        std::sort(faces.begin(), faces.end());
        r.self_intersecting_faces = std::unique(faces.begin(), faces.end()) - faces.begin();
    }

    // Quality: quad corner angles, edge lengths.
    {
        std::vector<double> angles;
        size_t good = 0;
        for (size_t f = 0; f < nf; ++f) {
            if (mesh.face_size(f) != 4) continue;
            const uint32_t* c = mesh.face(f);
            for (int k = 0; k < 4; ++k) {
                const Vec3 a = pos[c[(k + 3) % 4]] - pos[c[k]], b = pos[c[(k + 1) % 4]] - pos[c[k]];
                if (a.norm() == 0 || b.norm() == 0) continue;  // a degenerate corner has no angle
                const double deg = vector_angle_deg(a, b);
                angles.push_back(deg);
                good += deg >= options.good_angle_min_deg && deg <= options.good_angle_max_deg;
            }
        }
        r.good_corner_fraction = angles.empty() ? 0.0 : double(good) / double(angles.size());
        r.quad_corner_angles_deg = summarize(angles);
        std::vector<double> lengths(edges.count());
        for (size_t e = 0; e < edges.count(); ++e) lengths[e] = (pos[edges.ends[e][0]] - pos[edges.ends[e][1]]).norm();
        r.edge_lengths = summarize(lengths);
        if (r.edge_lengths.count)
            r.edge_length_ratio = r.edge_lengths.min > 0 ? r.edge_lengths.max / r.edge_lengths.min
                                                         : std::numeric_limits<double>::infinity();
    }

    MeshValidity& v = r.validity;
    v.not_empty = nf > 0;
    v.pure_quad = nf > 0 && r.faces_by_size.size() == 1 && r.faces_by_size.count(4);
    v.manifold = r.non_manifold_edges == 0 && r.non_manifold_vertices == 0;
    v.watertight = r.boundary_edges == 0;
    v.oriented = r.inconsistent_edges == 0;
    v.outward = std::all_of(r.components.begin(), r.components.end(), [](const ComponentReport& c) { return c.outward; });
    v.no_self_intersections = r.self_intersecting_pairs == 0;
    v.no_degenerate_faces = r.degenerate_faces == 0;
    v.pure_quad_required = options.require_pure_quad;
    v.closed_required = options.require_closed;
    v.valid = v.not_empty && (v.pure_quad || !options.require_pure_quad) && v.manifold &&
              (v.watertight || !options.require_closed) && v.oriented && v.outward && v.no_self_intersections &&
              v.no_degenerate_faces;
    r.seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
    return r;
}

std::string validity_summary(const MeshReport& r) {
    const MeshValidity& v = r.validity;
    std::vector<std::string> why;
    if (!v.not_empty) why.push_back("no faces");
    if (!v.pure_quad && v.not_empty && v.pure_quad_required) {
        size_t other = 0;
        for (const auto& [size, count] : r.faces_by_size) other += size != 4 ? count : 0;
        why.push_back("not pure quad (" + std::to_string(other) + " other faces)");
    }
    if (!v.manifold)
        why.push_back("not manifold (" + std::to_string(r.non_manifold_edges) + " non-manifold edges, " +
                      std::to_string(r.non_manifold_vertices) + " non-manifold vertices)");
    if (!v.watertight && v.closed_required)
        why.push_back("not watertight (" + std::to_string(r.boundary_loops) + " boundary loops, " +
                      std::to_string(r.boundary_edges) + " boundary edges)");
    if (!v.oriented)
        why.push_back("not consistently oriented (" + std::to_string(r.inconsistent_edges) + " edges, " +
                      std::to_string(r.flipped_faces) + " flipped faces)");
    if (!v.outward) why.push_back("not oriented outward");
    if (!v.no_self_intersections)
        why.push_back(std::to_string(r.self_intersecting_pairs) + " self-intersecting face pairs");
    if (!v.no_degenerate_faces) why.push_back(std::to_string(r.degenerate_faces) + " degenerate faces");
    if (!v.covers_seen_surface) {
        char buf[160];
        std::snprintf(buf, sizeof buf, "covers only %.1f%% of the surface the range images see (at least %.1f%% required)",
                      100.0 * v.coverage_fraction, 100.0 * v.coverage_required);
        why.push_back(buf);
    }
    if (why.empty()) return "valid";
    std::string out;
    for (size_t i = 0; i < why.size(); ++i) out += (i ? ", " : "") + why[i];
    return out;
}

}  // namespace rangequad
