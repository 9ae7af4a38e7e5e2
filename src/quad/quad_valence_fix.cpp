// Greedy diagonal collapses and edge rotations toward valence 4 (see quad_valence_fix.h).
#include "rangequad/quad/quad_valence_fix.h"

#include <algorithm>
#include <array>
#include <climits>
#include <cmath>
#include <string>
#include <tuple>
#include <unordered_map>

#include "rangequad/core/error.h"

namespace rangequad {
namespace {

using Quad = std::array<uint32_t, 4>;

// What the gain functions return for an operation that is not allowed (or gains less than asked).
constexpr int kRefused = INT_MIN;

int irregularity(size_t valence) {
    const int d = int(valence) - 4;
    return d * d;
}

// The mesh while it changes: faces with their corners, the faces around every vertex (closed and manifold,
// so a vertex has as many edges as faces), and where each input vertex went.
class EditableQuads {
public:
    EditableQuads(const PolyMesh& mesh, double max_normal_turn_deg, double max_fold_deg, double max_crease_deg)
        : cos_max_turn_(std::cos(max_normal_turn_deg * 3.14159265358979323846 / 180.0)),
          cos_max_fold_(std::cos(max_fold_deg * 3.14159265358979323846 / 180.0)) {
        const size_t nv = mesh.vertex_count();
        pos_ = mesh.positions;
        weight_.assign(nv, 1.0);
        merged_into_.resize(nv);
        for (uint32_t v = 0; v < nv; ++v) merged_into_[v] = v;
        around_.resize(nv);
        std::unordered_map<uint64_t, int> directed;  // directed edge -> uses
        directed.reserve(4 * mesh.face_count());
        for (size_t f = 0; f < mesh.face_count(); ++f) {
            if (mesh.face_size(f) != 4) throw InputError("improve_quad_valences: face " + std::to_string(f) + " is not a quad");
            Quad q;
            for (int c = 0; c < 4; ++c) q[size_t(c)] = mesh.face(f)[c];
            for (int c = 0; c < 4; ++c) {
                for (int e = c + 1; e < 4; ++e)
                    if (q[size_t(c)] == q[size_t(e)]) throw InputError("improve_quad_valences: face " + std::to_string(f) + " repeats a vertex");
                ++directed[key(q[size_t(c)], q[size_t((c + 1) % 4)])];
                around_[q[size_t(c)]].push_back(uint32_t(f));
            }
            faces_.push_back(q);
        }
        alive_.assign(faces_.size(), 1);
        // Creases, at the input positions: the faces around a vertex whose normals part by more than the
        // limit (on a sharp edge of the surface, where collapses and rotations would pull quads across it).
        const double cos_crease = std::cos(max_crease_deg * 3.14159265358979323846 / 180.0);
        on_crease_.assign(nv, 0);
        for (uint32_t v = 0; v < nv; ++v)
            for (size_t i = 0; i < around_[v].size() && !on_crease_[v]; ++i)
                for (size_t j = i + 1; j < around_[v].size() && !on_crease_[v]; ++j) {
                    const Vec3 a = normal_of(corners(faces_[around_[v][i]])), b = normal_of(corners(faces_[around_[v][j]]));
                    on_crease_[v] = a.dot(b) < cos_crease * a.norm() * b.norm();
                }
        for (const auto& [k, uses] : directed) {
            const uint32_t a = uint32_t(k >> 32), b = uint32_t(k & 0xffffffffu);
            const auto twin = directed.find(key(b, a));
            if (uses != 1 || twin == directed.end() || twin->second != 1)
                throw InputError("improve_quad_valences: the mesh is not closed and 2-manifold (edge " + std::to_string(a) + "-" +
                                 std::to_string(b) + ")");
        }
    }

    size_t valence(uint32_t v) const { return around_[v].size(); }
    size_t face_count() const { return faces_.size(); }
    bool alive(size_t f) const { return alive_[f] != 0; }
    const Quad& face(size_t f) const { return faces_[f]; }
    size_t irregular_vertices() const {
        size_t n = 0;
        for (const auto& a : around_) n += !a.empty() && a.size() != 4;
        return n;
    }

    // Gain in sum (valence - 4)^2 of collapsing face f's diagonal from corner `first` (0 or 1) to first + 2,
    // or kRefused if the collapse is not allowed or gains less than min_gain.
    int collapse_gain(size_t f, int first, int min_gain) const {
        if (!alive(f)) return kRefused;
        const Quad& q = faces_[f];
        const uint32_t a = q[size_t(first)], b = q[size_t(first + 1)], c = q[size_t(first + 2)], d = q[size_t((first + 3) % 4)];
        const size_t va = valence(a), vb = valence(b), vc = valence(c), vd = valence(d);
        const int gain = irregularity(va) + irregularity(vb) + irregularity(vc) + irregularity(vd) -
                         irregularity(va + vc - 2) - irregularity(vb - 1) - irregularity(vd - 1);
        if (gain < min_gain || vb < 4 || vd < 4) return kRefused;
        for (uint32_t v : q)
            if (on_crease_[v]) return kRefused;
        // Another face holding both would lose a corner; a neighbour of both besides b and d would get an edge
        // of four faces; an edge a-c would become a loop.
        for (uint32_t g : around_[a])
            if (g != f && contains(faces_[g], c)) return kRefused;
        std::vector<uint32_t> na = neighbours(a), nc = neighbours(c);
        if (std::binary_search(na.begin(), na.end(), c)) return kRefused;
        std::vector<uint32_t> common;
        std::set_intersection(na.begin(), na.end(), nc.begin(), nc.end(), std::back_inserter(common));
        if (common.size() != 2) return kRefused;
        // The faces around the merged vertex, at the merged position, must stay convex and facing.
        const Vec3 m = merged_position(a, c);
        for (uint32_t v : {a, c})
            for (uint32_t g : around_[v]) {
                if (g == f) continue;
                std::array<Vec3, 4> after;
                for (int k = 0; k < 4; ++k) {
                    const uint32_t w = faces_[g][size_t(k)];
                    after[size_t(k)] = w == a || w == c ? m : pos_[w];
                }
                const std::array<Vec3, 4> before = corners(faces_[g]);
                if (!acceptable(after, normal_of(before), std::min(cos_max_fold_, flatness(before)))) return kRefused;
            }
        return gain;
    }

    // The faces and vertices an operation changes, as they were, to put them back.
    struct Undo {
        struct Face {
            uint32_t f;
            Quad corners;
            uint8_t alive;
        };
        struct Vertex {
            uint32_t v;
            std::vector<uint32_t> around;
            Vec3 pos;
            double weight;
            uint32_t merged_into;
        };
        std::vector<Face> faces;
        std::vector<Vertex> vertices;
    };

    void revert(const Undo& undo) {
        for (const Undo::Face& s : undo.faces) faces_[s.f] = s.corners, alive_[s.f] = s.alive;
        for (const Undo::Vertex& s : undo.vertices)
            around_[s.v] = s.around, pos_[s.v] = s.pos, weight_[s.v] = s.weight, merged_into_[s.v] = s.merged_into;
    }

    // Collapses face f's diagonal from corner `first`; returns the vertices left around it (the merged one
    // and the two others). With `undo`, records what it changes.
    std::array<uint32_t, 3> collapse(size_t f, int first, Undo* undo = nullptr) {
        const Quad q = faces_[f];
        const uint32_t a = q[size_t(first)], c = q[size_t(first + 2)];
        if (undo) {
            for (uint32_t v : {a, c})
                for (uint32_t g : around_[v])
                    if (v == a || !contains(faces_[g], a)) undo->faces.push_back({g, faces_[g], alive_[g]});
            for (uint32_t v : q) undo->vertices.push_back({v, around_[v], pos_[v], weight_[v], merged_into_[v]});
        }
        pos_[a] = merged_position(a, c);
        weight_[a] += weight_[c];
        merged_into_[c] = a;
        alive_[f] = 0;
        for (uint32_t v : q) erase(around_[v], uint32_t(f));
        for (uint32_t g : around_[c]) {
            for (uint32_t& w : faces_[g])
                if (w == c) w = a;
            around_[a].push_back(g);
        }
        around_[c].clear();
        return {a, q[size_t(first + 1)], q[size_t((first + 3) % 4)]};
    }

    // The hexagon of the two faces on the edge leaving face f's corner `side`: h0 = that corner, then
    // counter-clockwise; the edge is h0-h3. False when the hexagon is not six distinct vertices.
    bool hexagon(size_t f, int side, std::array<uint32_t, 6>& h, uint32_t& twin) const {
        if (!alive(f)) return false;
        const Quad& q = faces_[f];
        const uint32_t x = q[size_t(side)], y = q[size_t((side + 1) % 4)];
        for (uint32_t g : around_[x]) {
            if (g == f) continue;
            const Quad& p = faces_[g];
            for (int t = 0; t < 4; ++t)
                if (p[size_t(t)] == y && p[size_t((t + 1) % 4)] == x) {
                    h = {x, p[size_t((t + 2) % 4)], p[size_t((t + 3) % 4)], y, q[size_t((side + 2) % 4)], q[size_t((side + 3) % 4)]};
                    twin = g;
                    for (int i = 0; i < 6; ++i)
                        for (int j = i + 1; j < 6; ++j)
                            if (h[size_t(i)] == h[size_t(j)]) return false;
                    return true;
                }
        }
        return false;
    }

    // Gain of turning the edge at face f's `side` to the diagonal from hexagon corner `shift` (1 or 2) to
    // shift + 3, or kRefused if not allowed or gaining less than min_gain.
    int rotation_gain(size_t f, int side, int shift, int min_gain) const {
        std::array<uint32_t, 6> h;
        uint32_t twin = 0;
        if (!hexagon(f, side, h, twin)) return kRefused;
        const uint32_t x = h[0], y = h[3], u = h[size_t(shift)], w = h[size_t(shift + 3)];
        const size_t vx = valence(x), vy = valence(y), vu = valence(u), vw = valence(w);
        const int gain = irregularity(vx) + irregularity(vy) + irregularity(vu) + irregularity(vw) - irregularity(vx - 1) -
                         irregularity(vy - 1) - irregularity(vu + 1) - irregularity(vw + 1);
        if (gain < min_gain || vx < 4 || vy < 4) return kRefused;
        for (uint32_t v : h)
            if (on_crease_[v]) return kRefused;
        const std::vector<uint32_t> nu = neighbours(u);
        if (std::binary_search(nu.begin(), nu.end(), w)) return kRefused;  // that edge exists already
        const Vec3 reference = normal_of(corners(faces_[f])) + normal_of(corners(faces_[twin]));
        const double fold = std::min({cos_max_fold_, flatness(corners(faces_[f])), flatness(corners(faces_[twin]))});
        for (const Quad& g : rotated(h, shift))
            if (!acceptable(corners(g), reference, fold)) return kRefused;
        return gain;
    }

    // Turns the edge (see rotation_gain); returns the hexagon's corners. With `undo`, records what it changes.
    std::array<uint32_t, 6> rotate(size_t f, int side, int shift, Undo* undo = nullptr) {
        std::array<uint32_t, 6> h;
        uint32_t twin = 0;
        if (!hexagon(f, side, h, twin)) return h;
        if (undo) {
            for (uint32_t g : {uint32_t(f), twin}) undo->faces.push_back({g, faces_[g], alive_[g]});
            for (uint32_t v : h) undo->vertices.push_back({v, around_[v], pos_[v], weight_[v], merged_into_[v]});
        }
        for (uint32_t v : faces_[f]) erase(around_[v], uint32_t(f));
        for (uint32_t v : faces_[twin]) erase(around_[v], twin);
        const std::array<Quad, 2> made = rotated(h, shift);
        faces_[f] = made[0];
        faces_[twin] = made[1];
        for (uint32_t v : faces_[f]) around_[v].push_back(uint32_t(f));
        for (uint32_t v : faces_[twin]) around_[v].push_back(twin);
        return h;
    }

    // The faces around the given vertices, sorted, each once.
    std::vector<uint32_t> faces_around(const uint32_t* vertices, size_t n) const {
        std::vector<uint32_t> out;
        for (size_t i = 0; i < n; ++i) out.insert(out.end(), around_[vertices[i]].begin(), around_[vertices[i]].end());
        std::sort(out.begin(), out.end());
        out.erase(std::unique(out.begin(), out.end()), out.end());
        return out;
    }

    PolyMesh result(std::vector<uint32_t>* vertex_of) const {
        PolyMesh out;
        std::vector<uint32_t> index(pos_.size(), UINT32_MAX);
        for (uint32_t v = 0; v < pos_.size(); ++v)
            if (!around_[v].empty()) index[v] = uint32_t(out.positions.size()), out.positions.push_back(pos_[v]);
        for (size_t f = 0; f < faces_.size(); ++f) {
            if (!alive(f)) continue;
            Quad q;
            for (int c = 0; c < 4; ++c) q[size_t(c)] = index[faces_[f][size_t(c)]];
            out.add_face(q.begin(), q.end());
        }
        if (vertex_of) {
            vertex_of->resize(pos_.size());
            for (uint32_t v = 0; v < pos_.size(); ++v) {
                uint32_t r = v;
                while (merged_into_[r] != r) r = merged_into_[r];
                (*vertex_of)[v] = index[r];
            }
        }
        return out;
    }

private:
    static uint64_t key(uint32_t a, uint32_t b) { return (uint64_t(a) << 32) | b; }
    static bool contains(const Quad& q, uint32_t v) { return std::find(q.begin(), q.end(), v) != q.end(); }
    static void erase(std::vector<uint32_t>& list, uint32_t x) { list.erase(std::find(list.begin(), list.end(), x)); }
    static Vec3 normal_of(const std::array<Vec3, 4>& p) { return (p[2] - p[0]).cross(p[3] - p[1]); }
    // The faces of the hexagon split by the diagonal from h[shift] to h[shift + 3], counter-clockwise.
    static std::array<Quad, 2> rotated(const std::array<uint32_t, 6>& h, int shift) {
        auto at = [&](int i) { return h[size_t((shift + i) % 6)]; };
        return {Quad{at(0), at(1), at(2), at(3)}, Quad{at(3), at(4), at(5), at(0)}};
    }

    std::array<Vec3, 4> corners(const Quad& q) const { return {pos_[q[0]], pos_[q[1]], pos_[q[2]], pos_[q[3]]}; }
    Vec3 merged_position(uint32_t a, uint32_t c) const { return (weight_[a] * pos_[a] + weight_[c] * pos_[c]) / (weight_[a] + weight_[c]); }

    // Sorted edge neighbours of v.
    std::vector<uint32_t> neighbours(uint32_t v) const {
        std::vector<uint32_t> n;
        for (uint32_t g : around_[v]) {
            const Quad& q = faces_[g];
            const int c = int(std::find(q.begin(), q.end(), v) - q.begin());
            n.push_back(q[size_t((c + 1) % 4)]);
            n.push_back(q[size_t((c + 3) % 4)]);
        }
        std::sort(n.begin(), n.end());
        n.erase(std::unique(n.begin(), n.end()), n.end());
        return n;
    }

    // The cosine of the largest angle between a corner's plane (the triangle of it and its two neighbours)
    // and the quad's normal: 1 for a flat quad, small for one folded over a crease.
    static double flatness(const std::array<Vec3, 4>& p) {
        const Vec3 n = normal_of(p).normalized();
        double worst = 1.0;
        for (int k = 0; k < 4; ++k) {
            const Vec3 turn = (p[size_t(k)] - p[size_t((k + 3) % 4)]).cross(p[size_t((k + 1) % 4)] - p[size_t(k)]);
            const double len = turn.norm();
            worst = std::min(worst, len > 0.0 ? turn.dot(n) / len : -1.0);
        }
        return worst;
    }

    // Convex (every corner turns the way of the quad's normal), facing within the allowed turn of `reference`,
    // and no more folded than `min_flatness` allows.
    bool acceptable(const std::array<Vec3, 4>& p, const Vec3& reference, double min_flatness) const {
        const Vec3 n = normal_of(p);
        const double ln = n.norm(), lr = reference.norm();
        if (!(ln > 0.0) || !(lr > 0.0) || n.dot(reference) < cos_max_turn_ * ln * lr) return false;
        for (int k = 0; k < 4; ++k) {
            const Vec3 turn = (p[size_t(k)] - p[size_t((k + 3) % 4)]).cross(p[size_t((k + 1) % 4)] - p[size_t(k)]);
            if (!(turn.dot(n) > 0.0)) return false;
        }
        return flatness(p) >= min_flatness;
    }

    double cos_max_turn_, cos_max_fold_;
    std::vector<uint8_t> on_crease_;  // vertices whose faces' normals disagree by more than max_crease_deg
    std::vector<Vec3> pos_;
    std::vector<double> weight_;
    std::vector<uint32_t> merged_into_;
    std::vector<Quad> faces_;
    std::vector<uint8_t> alive_;
    std::vector<std::vector<uint32_t>> around_;
};

// One operation: kind 0 = diagonal collapse of face f from corner `corner`, 1 = rotation of the edge at face
// f's side `corner` to the diagonal `shift`.
struct Operation {
    int kind;
    uint32_t f;
    int corner, shift;
};

// Chains of up to `depth` operations whose gains add up to more than zero although the first ones gain nothing
// (or lose a little): moving a valence 3-5 pair until it meets another it cancels with, which the greedy,
// taking gains only, never does. Each operation of a chain passes every check at the mesh it is applied to;
// a chain that does not end with a positive total is undone.
class LookAhead {
public:
    LookAhead(EditableQuads& mesh, const QuadValenceOptions& options) : m_(mesh), options_(options) {}

    // The operations on face f the options allow.
    std::vector<Operation> operations_on(uint32_t f) const {
        std::vector<Operation> ops;
        if (options_.diagonal_collapses)
            for (int first = 0; first < 2; ++first) ops.push_back({0, f, first, 0});
        if (options_.edge_rotations)
            for (int side = 0; side < 4; ++side)
                for (int shift = 1; shift <= 2; ++shift) ops.push_back({1, f, side, shift});
        return ops;
    }

    int gain(const Operation& op, int min_gain) const {
        return op.kind == 0 ? m_.collapse_gain(op.f, op.corner, min_gain) : m_.rotation_gain(op.f, op.corner, op.shift, min_gain);
    }

    // Starts a chain at `first`; true (and the chain applied, its operations in `applied`) when its total
    // gain comes out positive (last first), else the mesh is left as it was.
    bool try_chain(const Operation& first, std::vector<Operation>& applied) {
        const int g = gain(first, options_.lookahead_min_gain);
        if (g == kRefused) return false;
        EditableQuads::Undo undo;
        const std::vector<uint32_t> touched = apply(first, &undo);
        if (g > 0 || follow_up(touched, g, options_.lookahead_depth - 1, applied)) {
            applied.push_back(first);
            return true;
        }
        m_.revert(undo);
        return false;
    }

private:
    std::vector<uint32_t> apply(const Operation& op, EditableQuads::Undo* undo) {
        if (op.kind == 0) {
            const std::array<uint32_t, 3> t = m_.collapse(op.f, op.corner, undo);
            return m_.faces_around(t.data(), t.size());
        }
        const std::array<uint32_t, 6> t = m_.rotate(op.f, op.corner, op.shift, undo);
        return m_.faces_around(t.data(), t.size());
    }

    // After operations of total gain `total` (at most 0) that touched the faces `near`: up to `depth` more on
    // those faces (and, further on, on the faces those touch) that bring the total above zero.
    bool follow_up(const std::vector<uint32_t>& near, int total, int depth, std::vector<Operation>& applied) {
        if (depth <= 0) return false;
        for (uint32_t f : near) {
            if (!m_.alive(f)) continue;
            for (const Operation& op : operations_on(f)) {
                const int g = gain(op, (depth == 1 ? 1 : options_.lookahead_min_gain) - total);
                if (g == kRefused) continue;
                EditableQuads::Undo undo;
                const std::vector<uint32_t> touched = apply(op, &undo);
                if (total + g > 0 || follow_up(touched, total + g, depth - 1, applied)) {
                    applied.push_back(op);
                    return true;
                }
                m_.revert(undo);
            }
        }
        return false;
    }

    EditableQuads& m_;
    const QuadValenceOptions& options_;
};

}  // namespace

PolyMesh improve_quad_valences(const PolyMesh& mesh, const QuadValenceOptions& options, std::vector<uint32_t>* vertex_of,
                               QuadValenceStats* stats_out) {
    if (!(options.max_fold_deg >= 0.0 && options.max_fold_deg <= 180.0))
        throw InputError("improve_quad_valences: QuadValenceOptions::max_fold_deg must be in [0, 180], got " +
                         std::to_string(options.max_fold_deg));
    if (!(options.max_normal_turn_deg >= 0.0 && options.max_normal_turn_deg <= 180.0))
        throw InputError("improve_quad_valences: QuadValenceOptions::max_normal_turn_deg must be in [0, 180], got " +
                         std::to_string(options.max_normal_turn_deg));
    if (options.lookahead_depth < 1)
        throw InputError("improve_quad_valences: QuadValenceOptions::lookahead_depth must be at least 1, got " +
                         std::to_string(options.lookahead_depth));
    EditableQuads m(mesh, options.max_normal_turn_deg, options.max_fold_deg, options.max_crease_deg);
    QuadValenceStats st;
    st.irregular_before = m.irregular_vertices();
    // Candidates: (gain, kind, face, corner, shift); kind 0 = collapse, 1 = rotation. Best gain first, then a
    // fixed order; each is checked again when its turn comes, as earlier ones change the mesh around it.
    using Candidate = std::tuple<int, int, size_t, int, int>;
    std::vector<Candidate> candidates;
    LookAhead look_ahead(m, options);
    std::vector<Operation> chain;
    auto count = [&](const Operation& op) { ++(op.kind == 0 ? st.diagonal_collapses : st.edge_rotations); };
    for (int pass = 0; pass < options.max_passes; ++pass) {
        candidates.clear();
        for (size_t f = 0; f < m.face_count(); ++f) {
            if (!m.alive(f)) continue;
            if (options.diagonal_collapses)
                for (int first = 0; first < 2; ++first)
                    if (const int g = m.collapse_gain(f, first, 1); g != kRefused) candidates.emplace_back(-g, 0, f, first, 0);
            if (options.edge_rotations)
                for (int side = 0; side < 4; ++side) {
                    if (m.face(f)[size_t(side)] > m.face(f)[size_t((side + 1) % 4)]) continue;  // each edge once
                    for (int shift = 1; shift <= 2; ++shift)
                        if (const int g = m.rotation_gain(f, side, shift, 1); g != kRefused) candidates.emplace_back(-g, 1, f, side, shift);
                }
        }
        std::sort(candidates.begin(), candidates.end());
        size_t applied = 0;
        for (const auto& [neg_gain, kind, f, corner, shift] : candidates) {
            if (kind == 0) {
                if (m.collapse_gain(f, corner, 1) == kRefused) continue;
                m.collapse(f, corner);
            } else {
                if (m.rotation_gain(f, corner, shift, 1) == kRefused) continue;
                m.rotate(f, corner, shift);
            }
            count({kind, uint32_t(f), corner, shift});
            ++applied;
        }
        // Stuck: chains that start without a gain, in face order.
        if (applied == 0 && options.lookahead_depth > 1) {
            for (size_t f = 0; f < m.face_count(); ++f) {
                if (!m.alive(f)) continue;
                for (const Operation& op : look_ahead.operations_on(uint32_t(f))) {
                    chain.clear();
                    if (!look_ahead.try_chain(op, chain)) continue;
                    for (const Operation& done : chain) count(done);
                    ++applied;
                    ++st.chains;
                    if (!m.alive(f)) break;
                }
            }
        }
        st.passes = pass + 1;
        if (applied == 0) break;
    }
    st.irregular_after = m.irregular_vertices();
    if (stats_out) *stats_out = st;
    return m.result(vertex_of);
}

}  // namespace rangequad
