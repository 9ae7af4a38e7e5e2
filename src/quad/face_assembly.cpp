// Steps 3 (faces) and 6 of quad extraction: the traced half-edges of every merged vertex, their twins, the
// faces as cycles of "turn left" (QEx's face builder), the checks that keep the mesh manifold, and the
// output positions.
//
// Each vertex has its outgoing directions in counter-clockwise order (four for a regular vertex, indexed by
// direction in the vertex's chart; three or five for a singular one, from its fan). The half-edge v -> w in
// slot k pairs with w's slot j pointing back at v: found from the direction the trace arrived in, mapped
// through the charts' rotations, or for singular vertices by its target. The face left of v -> w goes on
// with w's slot j - 1 (the next one clockwise from the way back). Every half-edge is then in at most one
// face, so no face is emitted twice and every edge is in at most two faces, one per direction.
#include <algorithm>
#include <functional>
#include <sstream>
#include <unordered_map>
#include <unordered_set>

#include <tbb/parallel_for.h>

#include "quad_internal.h"

namespace rangequad {
namespace quad_detail {

namespace {

constexpr uint32_t kMaxFaceSize = 8;

uint8_t rot_in(const GridPoints& grid, uint32_t point, uint32_t t) {
    for (uint32_t k = grid.triangle_offset[t]; k < grid.triangle_offset[t + 1]; ++k)
        if (grid.triangle_points[k].point == point) return grid.triangle_points[k].rot;
    return 0;
}

struct ProblemLog {
    std::vector<ExtractionProblem>& out;
    void add(const std::string& kind, const Vec3& where, const std::string& detail) { add_problem(out, kind, where, detail); }
};

struct HalfEdge {
    uint32_t target = kNone;      // vertex
    int32_t reverse = -1;         // the target's slot back, -1 if to be found by target
    uint32_t end_point = kNone;   // the grid point reached, and the arrival direction in its chart
    uint8_t end_dir = 0;
    bool completed = false;       // not traced this way: taken from the trace back
    std::string failure;
};

struct Traced {
    std::vector<uint32_t> primary;  // per vertex, the grid point whose directions are the vertex's
    std::vector<uint32_t> slot_offset;
    std::vector<HalfEdge> he;       // per vertex and slot
    uint32_t slots(uint32_t v) const { return slot_offset[v + 1] - slot_offset[v]; }
};

Traced trace_all(const Context& ctx) {
    const GridPoints& grid = ctx.grid;
    const VertexSets& sets = ctx.sets;
    const size_t nv = sets.vertex_count();
    Traced tr;
    // The member whose image holds the vertex's whole neighbourhood speaks for it; a singular one first.
    std::vector<uint32_t>& primary = tr.primary;
    primary.resize(nv);
    tbb::parallel_for(size_t(0), nv, [&](size_t v) {
        int best_score = 99;
        for (uint32_t k = sets.member_offset[v]; k < sets.member_offset[v + 1]; ++k) {
            const GridPoint& g = grid.points[sets.members[k]];
            const int score = g.singular ? (g.closed ? 0 : 3) : (g.closed ? 1 : 2);
            if (score < best_score) {
                best_score = score;
                primary[v] = sets.members[k];
            }
        }
    });
    std::vector<std::vector<Slot>> slots(nv);
    std::vector<uint32_t>& slot_offset = tr.slot_offset;
    slot_offset.assign(nv + 1, 0);
    tbb::parallel_for(size_t(0), nv, [&](size_t v) {
        const GridPoint& p = grid.points[primary[v]];
        if (p.singular)
            slots[v] = singular_slots(ctx, primary[v]);
        else
            slots[v].resize(4);
    });
    for (size_t v = 0; v < nv; ++v) slot_offset[v + 1] = slot_offset[v] + uint32_t(slots[v].size());
    const uint32_t nh = slot_offset[nv];

    // Trace every slot; a regular vertex whose own trace fails tries its other grid points' images.
    std::vector<HalfEdge>& he = tr.he;
    he.resize(nh);
    tbb::parallel_for(size_t(0), nv, [&](size_t v) {
        const uint32_t p = primary[v];
        const bool singular = grid.points[p].singular;
        for (uint32_t k = 0; k < slots[v].size(); ++k) {
            TraceEnd end;
            if (singular) {
                end = trace_from_slot(ctx, p, slots[v][k].triangle, slots[v][k].dir);
            } else {
                end = trace_from_point(ctx, p, int(k));
                for (uint32_t m = sets.member_offset[v]; end.point == kNone && m < sets.member_offset[v + 1]; ++m) {
                    const uint32_t g = sets.members[m];
                    if (g == p || grid.points[g].singular) continue;
                    const int d = (int(k) + sets.rot_to_vertex[p] - sets.rot_to_vertex[g] + 8) & 3;
                    TraceEnd other = trace_from_point(ctx, g, d);
                    if (other.point != kNone) end = other;
                }
            }
            HalfEdge& h = he[slot_offset[v] + k];
            if (end.point == kNone) {
                h.failure = end.failure;
                continue;
            }
            const uint32_t w = sets.vertex_of_point[end.point];
            if (w == v) {
                h.failure = "the line came back to its own vertex";
                continue;
            }
            h.target = w;
            h.end_point = end.point;
            h.end_dir = uint8_t((end.dir - rot_in(grid, end.point, end.triangle) + 4) & 3);  // in end_point's chart
            const GridPoint& hp = grid.points[end.point];
            if (!hp.singular && !grid.points[primary[w]].singular)
                h.reverse = (h.end_dir + 2 + sets.rot_to_vertex[end.point] - sets.rot_to_vertex[primary[w]] + 8) & 3;
        }
    });
    return tr;
}

// Vertices the merge missed (QEx merges vertices with the same local integer coordinates): v's line reaches
// w, but w's line back reaches v' != v, within merge_distance of v. Both are one unit back from w along
// one iso-line, so they are one vertex.
std::vector<Link> missed_merges(const Context& ctx, const Traced& tr) {
    const GridPoints& grid = ctx.grid;
    const double max_distance = ctx.options.merge_distance * ctx.param.quad_size;
    std::vector<Link> links;
    for (uint32_t v = 0; v + 1 < tr.slot_offset.size(); ++v) {
        const uint32_t p = tr.primary[v];
        if (grid.points[p].singular) continue;
        for (uint32_t k = 0; k < tr.slots(v); ++k) {
            const HalfEdge& h = tr.he[tr.slot_offset[v] + k];
            if (h.target == kNone || h.reverse < 0) continue;
            const HalfEdge& back = tr.he[tr.slot_offset[h.target] + uint32_t(h.reverse)];
            if (back.target == kNone || back.target == v || grid.points[back.end_point].singular) continue;
            const uint32_t q = back.end_point;
            const double dist = (grid.points[q].position - grid.points[p].position).norm();
            if (!(dist <= max_distance)) continue;
            // The direction towards w: k in p's chart, back.end_dir + 2 in q's.
            const uint8_t rot = uint8_t((int(k) - back.end_dir - 2 + 8) & 3);  // q's chart -> p's
            if (q < p)
                links.push_back({distance_key(dist), q, p, rot});
            else
                links.push_back({distance_key(dist), p, q, uint8_t((4 - rot) & 3)});
        }
    }
    std::sort(links.begin(), links.end(), [](const Link& x, const Link& y) {
        if (x.distance != y.distance) return x.distance < y.distance;
        if (x.g != y.g) return x.g < y.g;
        return x.h < y.h;
    });
    links.erase(std::unique(links.begin(), links.end(), [](const Link& x, const Link& y) { return x.g == y.g && x.h == y.h; }),
                links.end());
    return links;
}

}  // namespace

void assemble_mesh(Context& ctx, const SceneSource* surface, QuadExtraction& out) {
    ProblemLog log{ctx.problems};
    Traced tr = trace_all(ctx);
    // Each round of joins can reveal more (the vertices' primaries change); a few rounds settle it.
    for (int round = 0; round < 4; ++round) {
        const std::vector<Link> links = missed_merges(ctx, tr);
        const size_t joined = links.empty() ? 0 : apply_links(ctx, links);
        out.stats.repair_merges += joined;
        if (joined == 0) break;
        tr = trace_all(ctx);
    }
    const GridPoints& grid = ctx.grid;
    const VertexSets& sets = ctx.sets;
    const size_t nv = sets.vertex_count();
    const std::vector<uint32_t>& primary = tr.primary;
    const std::vector<uint32_t>& slot_offset = tr.slot_offset;
    std::vector<HalfEdge>& he = tr.he;
    const uint32_t nh = slot_offset[nv];

    std::vector<uint32_t> source(nh);
    for (uint32_t v = 0; v < nv; ++v)
        for (uint32_t k = slot_offset[v]; k < slot_offset[v + 1]; ++k) source[k] = v;

    // A line traced one way only (the other way ended nowhere) is the edge both ways.
    for (uint32_t h = 0; h < nh; ++h) {
        const HalfEdge& e = he[h];
        if (e.target == kNone || e.reverse < 0 || e.completed) continue;
        HalfEdge& back = he[slot_offset[e.target] + uint32_t(e.reverse)];
        if (back.target != kNone) continue;
        back.target = source[h];
        back.reverse = int32_t(h - slot_offset[source[h]]);
        back.completed = true;
        ++out.stats.completed_edges;
    }

    // Twins.
    std::vector<int32_t> back(nh, -1);  // the target's slot index back
    for (uint32_t h = 0; h < nh; ++h) {
        const HalfEdge& e = he[h];
        if (e.target == kNone) continue;
        if (e.reverse >= 0) {
            back[h] = e.reverse;
            continue;
        }
        int found = -1, count = 0;
        for (uint32_t j = slot_offset[e.target]; j < slot_offset[e.target + 1]; ++j)
            if (he[j].target == source[h]) {
                found = int(j - slot_offset[e.target]);
                ++count;
            }
        if (count == 1) back[h] = found;
    }
    std::vector<uint32_t> twin(nh, kNone);
    size_t traced = 0, failed = 0, unpaired = 0;
    for (uint32_t h = 0; h < nh; ++h) {
        const HalfEdge& e = he[h];
        const Vec3& at = grid.points[primary[source[h]]].position;
        if (e.target == kNone) {
            ++failed;
            log.add("open_trace", at, "direction " + std::to_string(h - slot_offset[source[h]]) + ": " + e.failure);
            continue;
        }
        ++traced;
        if (back[h] < 0) {
            ++unpaired;
            log.add("unpaired_edge", at, "no unique edge of the reached vertex leads back");
            continue;
        }
        const uint32_t t = slot_offset[e.target] + uint32_t(back[h]);
        if (he[t].target == source[h] && back[t] == int32_t(h - slot_offset[source[h]]))
            twin[h] = t;
        else {
            ++unpaired;
            log.add("unpaired_edge", at, "the reached vertex's edge back leads elsewhere");
        }
    }

    // Faces: cycles of next(h) = the target's slot clockwise from the twin.
    auto next = [&](uint32_t h) -> uint32_t {
        if (twin[h] == kNone) return kNone;
        const uint32_t w = he[h].target;
        const uint32_t val = slot_offset[w + 1] - slot_offset[w];
        const uint32_t j = twin[h] - slot_offset[w];
        const uint32_t n = slot_offset[w] + (j + val - 1) % val;
        return he[n].target == kNone ? kNone : n;
    };
    std::vector<uint8_t> visited(nh, 0);
    std::vector<std::vector<uint32_t>> faces, face_cycles;
    std::vector<uint32_t> cycle;
    for (uint32_t h0 = 0; h0 < nh; ++h0) {
        if (visited[h0] || twin[h0] == kNone) continue;
        cycle.assign(1, h0);
        visited[h0] = 1;
        uint32_t h = next(h0);
        while (h != kNone && h != h0 && !visited[h] && cycle.size() <= kMaxFaceSize) {
            cycle.push_back(h);
            visited[h] = 1;
            h = next(h);
        }
        if (h != h0) continue;
        std::vector<uint32_t> f;
        for (uint32_t x : cycle) f.push_back(source[x]);
        faces.push_back(std::move(f));
        face_cycles.push_back(cycle);
    }

    // Keep faces that leave the mesh manifold: distinct corners, each directed edge once.
    std::unordered_set<uint64_t> directed;
    auto key = [](uint32_t a, uint32_t b) { return (uint64_t(a) << 32) | b; };
    std::vector<std::vector<uint32_t>> kept, kept_cycles;
    size_t rejected = 0;
    for (size_t fi = 0; fi < faces.size(); ++fi) {
        auto& f = faces[fi];
        const Vec3& at = grid.points[primary[f[0]]].position;
        std::vector<uint32_t> sorted = f;
        std::sort(sorted.begin(), sorted.end());
        bool ok = f.size() >= 3 && std::adjacent_find(sorted.begin(), sorted.end()) == sorted.end();
        for (size_t i = 0; ok && i < f.size(); ++i) ok = !directed.count(key(f[i], f[(i + 1) % f.size()]));
        if (!ok) {
            ++rejected;
            log.add("nonmanifold_face_rejected", at,
                    "a " + std::to_string(f.size()) + "-sided face repeating a corner or an edge of another face");
            continue;
        }
        for (size_t i = 0; i < f.size(); ++i) directed.insert(key(f[i], f[(i + 1) % f.size()]));
        kept.push_back(std::move(f));
        kept_cycles.push_back(std::move(face_cycles[fi]));
    }

    // Output vertices: those used, in vertex order.
    std::vector<uint32_t> out_index(nv, kNone);
    for (const auto& f : kept)
        for (uint32_t v : f) out_index[v] = 0;
    std::vector<uint32_t> used;
    for (uint32_t v = 0; v < nv; ++v)
        if (out_index[v] != kNone) {
            out_index[v] = uint32_t(used.size());
            used.push_back(v);
        }
    if (ctx.diagnostics) {
        // Why the face across each boundary edge is missing: walk its would-be cycle from the twin.
        auto describe = [&](uint32_t h) {
            const bool singular = grid.points[primary[source[h]]].singular;
            std::string who = singular ? "singular vertex: " : "";
            return who + (he[h].target == kNone ? "open_trace: " + he[h].failure : std::string("unpaired_edge"));
        };
        for (size_t fi = 0; fi < kept.size(); ++fi) {
            const auto& f = kept[fi];
            for (size_t i = 0; i < f.size(); ++i) {
                const uint32_t a = f[i], b = f[(i + 1) % f.size()];
                if (directed.count(key(b, a))) continue;
                const uint32_t t0 = twin[kept_cycles[fi][i]];
                std::string cause;
                uint32_t h = t0;
                for (uint32_t step = 0; step <= kMaxFaceSize + 1 && cause.empty(); ++step) {
                    if (twin[h] == kNone) {
                        cause = describe(h);
                        break;
                    }
                    const uint32_t w = he[h].target;
                    const uint32_t val = slot_offset[w + 1] - slot_offset[w];
                    const uint32_t n = slot_offset[w] + (twin[h] - slot_offset[w] + val - 1) % val;
                    if (he[n].target == kNone) {
                        cause = describe(n);
                        break;
                    }
                    h = n;
                    if (h == t0) cause = "face_rejected (repeats a corner or an edge)";
                }
                if (cause.empty()) cause = "face_cycle_too_long";
                ctx.diagnostics->boundary.push_back({out_index[a], out_index[b], cause});
            }
        }
    }
    PolyMesh& mesh = out.mesh;
    mesh.positions.resize(used.size());
    const bool snap = ctx.options.snap_to_surface && surface && surface->has_distance();
    tbb::parallel_for(size_t(0), used.size(), [&](size_t i) {
        const uint32_t v = used[i];
        Vec3 sum = Vec3::Zero();
        for (uint32_t k = sets.member_offset[v]; k < sets.member_offset[v + 1]; ++k) sum += grid.points[sets.members[k]].position;
        Vec3 p = sum / double(sets.member_offset[v + 1] - sets.member_offset[v]);
        if (snap) p = surface->closest_point(p);
        mesh.positions[i] = p;
    });
    if (ctx.options.write_uv) {
        mesh.uv.resize(used.size());
        for (size_t i = 0; i < used.size(); ++i) {
            const GridPoint& g = grid.points[primary[used[i]]];
            mesh.uv[i] = Vec2(g.qu, g.qv);
        }
    }
    QuadExtractionStats& st = out.stats;
    for (const auto& f : kept) {
        std::vector<uint32_t> fo;
        for (uint32_t v : f) fo.push_back(out_index[v]);
        mesh.add_face(fo.begin(), fo.end());
        if (f.size() != 4)
            log.add("non_quad_face", grid.points[primary[f[0]]].position,
                    "a face with " + std::to_string(f.size()) + " sides (the parametrization is not seamless here)");
        if (f.size() == 4)
            ++st.quads;
        else if (f.size() == 3)
            ++st.triangles;
        else if (f.size() == 5)
            ++st.pentagons;
        else
            ++st.other_faces;
    }

    // Boundary loops and non-manifold vertices, reported with positions.
    std::unordered_map<uint32_t, std::vector<uint32_t>> boundary_out;  // output vertex -> boundary successors
    for (const auto& f : kept)
        for (size_t i = 0; i < f.size(); ++i) {
            const uint32_t a = f[i], b = f[(i + 1) % f.size()];
            if (!directed.count(key(b, a))) boundary_out[out_index[b]].push_back(out_index[a]);
        }
    {
        std::vector<uint32_t> starts;
        for (const auto& [v, succ] : boundary_out) starts.push_back(v);
        std::sort(starts.begin(), starts.end());
        for (uint32_t s : starts) {
            auto& succ = boundary_out[s];
            while (!succ.empty()) {
                size_t length = 0;
                uint32_t v = s;
                while (true) {
                    auto it = boundary_out.find(v);
                    if (it == boundary_out.end() || it->second.empty()) break;
                    const uint32_t w = it->second.back();
                    it->second.pop_back();
                    ++length;
                    v = w;
                    if (v == s) break;
                }
                log.add("boundary_loop", mesh.positions[s], "a boundary loop of " + std::to_string(length) + " edges");
                ++st.boundary_loops;
            }
        }
    }
    {
        // Corners around each vertex, joined across shared edges: more than one fan is a non-manifold vertex.
        std::vector<std::vector<std::pair<uint32_t, uint32_t>>> corners(used.size());  // (prev, next)
        for (size_t f = 0; f < mesh.face_count(); ++f) {
            const uint32_t* fv = mesh.face(f);
            const uint32_t n = mesh.face_size(f);
            for (uint32_t i = 0; i < n; ++i) corners[fv[i]].push_back({fv[(i + n - 1) % n], fv[(i + 1) % n]});
        }
        for (size_t v = 0; v < used.size(); ++v) {
            auto& cs = corners[v];
            std::vector<uint32_t> comp(cs.size());
            for (size_t i = 0; i < cs.size(); ++i) comp[i] = uint32_t(i);
            std::function<uint32_t(uint32_t)> root = [&](uint32_t x) { return comp[x] == x ? x : comp[x] = root(comp[x]); };
            for (size_t i = 0; i < cs.size(); ++i)
                for (size_t j = 0; j < cs.size(); ++j)
                    if (i != j && cs[i].second == cs[j].first) comp[root(uint32_t(i))] = root(uint32_t(j));
            size_t fans = 0;
            for (size_t i = 0; i < cs.size(); ++i) fans += root(uint32_t(i)) == i;
            if (fans > 1) {
                ++st.nonmanifold_vertices;
                log.add("nonmanifold_vertex", mesh.positions[v], std::to_string(fans) + " separate fans of faces meet here");
            }
        }
    }
    st.grid_points = grid.points.size();
    st.vertices = used.size();
    st.traced_edges = traced;
    st.failed_traces = failed;
    st.unpaired_edges = unpaired;
    st.rejected_faces = rejected;
}

}  // namespace quad_detail
}  // namespace rangequad
