// Step 1 of repair_quad_mesh: any polygon mesh down to a manifold, consistently oriented quad mesh with
// boundary loops, by removing (and flipping) faces.
#include <algorithm>
#include <map>
#include <numeric>
#include <unordered_map>

#include "quad_repair_internal.h"
#include "rangequad/core/poly_mesh_geometry.h"

namespace rangequad {
namespace quad_repair_detail {

namespace {

struct Faces {
    std::vector<Quad> quad;
    std::vector<uint8_t> alive;
    size_t count() const { return quad.size(); }
};

// One use of an undirected edge: the edge's key, the face, whether it runs from the lower vertex up.
struct EdgeUse {
    uint64_t key;
    uint32_t face;
    bool forward;
    bool operator<(const EdgeUse& o) const { return key != o.key ? key < o.key : face < o.face; }
};

std::vector<EdgeUse> edge_uses(const Faces& faces) {
    std::vector<EdgeUse> uses;
    for (uint32_t f = 0; f < faces.count(); ++f) {
        if (!faces.alive[f]) continue;
        for (int k = 0; k < 4; ++k) {
            const uint32_t a = faces.quad[f][k], b = faces.quad[f][(k + 1) % 4];
            uses.push_back({undirected_key(a, b), f, a < b});
        }
    }
    std::sort(uses.begin(), uses.end());
    return uses;
}

// Calls visit(begin, end) for each run of uses of one edge.
template <class Visit>
void for_each_edge(const std::vector<EdgeUse>& uses, Visit&& visit) {
    for (size_t i = 0; i < uses.size();) {
        size_t j = i + 1;
        while (j < uses.size() && uses[j].key == uses[i].key) ++j;
        visit(i, j);
        i = j;
    }
}

size_t remove_marked(Faces& faces, const std::vector<uint8_t>& marked) {
    size_t n = 0;
    for (size_t f = 0; f < faces.count(); ++f)
        if (marked[f] && faces.alive[f]) faces.alive[f] = 0, ++n;
    return n;
}

size_t remove_on_non_manifold_edges(Faces& faces) {
    const std::vector<EdgeUse> uses = edge_uses(faces);
    std::vector<uint8_t> marked(faces.count(), 0);
    for_each_edge(uses, [&](size_t i, size_t j) {
        if (j - i > 2)
            for (size_t u = i; u < j; ++u) marked[uses[u].face] = 1;
    });
    return remove_marked(faces, marked);
}

// Orients each patch (faces joined across two-use edges) by a breadth-first walk from its lowest face, then
// flips the smaller side. Faces on an edge the walk could not make consistent (a Moebius-like patch) are
// removed instead, and nothing is flipped in that round. Returns {removed, flipped}.
std::pair<size_t, size_t> orient(Faces& faces) {
    const std::vector<EdgeUse> uses = edge_uses(faces);
    // Neighbour across each two-use edge, and whether the two faces run the edge the same way.
    struct Link {
        uint32_t other;
        bool same_way;
    };
    std::vector<std::vector<Link>> links(faces.count());
    for_each_edge(uses, [&](size_t i, size_t j) {
        if (j - i != 2) return;
        const bool same = uses[i].forward == uses[i + 1].forward;
        links[uses[i].face].push_back({uses[i + 1].face, same});
        links[uses[i + 1].face].push_back({uses[i].face, same});
    });
    std::vector<int8_t> flip(faces.count(), -1);
    std::vector<uint8_t> conflict(faces.count(), 0);
    std::vector<std::vector<uint32_t>> patches;
    std::vector<uint32_t> queue;
    bool any_conflict = false;
    for (uint32_t seed = 0; seed < faces.count(); ++seed) {
        if (!faces.alive[seed] || flip[seed] >= 0) continue;
        flip[seed] = 0;
        queue.assign(1, seed);
        for (size_t head = 0; head < queue.size(); ++head) {
            const uint32_t f = queue[head];
            for (const Link& l : links[f]) {
                const int8_t wanted = int8_t(flip[f] ^ int8_t(l.same_way));
                if (flip[l.other] < 0) {
                    flip[l.other] = wanted;
                    queue.push_back(l.other);
                } else if (flip[l.other] != wanted) {
                    conflict[f] = conflict[l.other] = 1;
                    any_conflict = true;
                }
            }
        }
        patches.push_back(queue);
    }
    if (any_conflict) return {remove_marked(faces, conflict), 0};
    size_t flipped = 0;
    for (const auto& patch : patches) {
        size_t n = 0;
        for (uint32_t f : patch) n += flip[f];
        const bool invert = 2 * n > patch.size();
        for (uint32_t f : patch)
            if (bool(flip[f]) != invert) {
                std::swap(faces.quad[f][1], faces.quad[f][3]);
                ++flipped;
            }
    }
    return {0, flipped};
}

// Removes the faces around every vertex whose faces do not form one fan (a disk or a half-disk): its link,
// the edges (previous, next) of its corners, must be one path or one cycle.
size_t remove_around_non_manifold_vertices(Faces& faces) {
    struct Corner {
        uint32_t vertex, previous, next, face;
        bool operator<(const Corner& o) const { return vertex != o.vertex ? vertex < o.vertex : face < o.face; }
    };
    std::vector<Corner> corners;
    for (uint32_t f = 0; f < faces.count(); ++f) {
        if (!faces.alive[f]) continue;
        for (int k = 0; k < 4; ++k)
            corners.push_back({faces.quad[f][k], faces.quad[f][(k + 3) % 4], faces.quad[f][(k + 1) % 4], f});
    }
    std::sort(corners.begin(), corners.end());
    std::vector<uint8_t> marked(faces.count(), 0);
    std::vector<uint32_t> nodes, parent, degree;
    for (size_t i = 0; i < corners.size();) {
        size_t j = i + 1;
        while (j < corners.size() && corners[j].vertex == corners[i].vertex) ++j;
        nodes.clear();
        for (size_t c = i; c < j; ++c) nodes.push_back(corners[c].previous), nodes.push_back(corners[c].next);
        std::sort(nodes.begin(), nodes.end());
        nodes.erase(std::unique(nodes.begin(), nodes.end()), nodes.end());
        parent.resize(nodes.size());
        std::iota(parent.begin(), parent.end(), 0u);
        degree.assign(nodes.size(), 0);
        auto find = [&](uint32_t x) {
            while (parent[x] != x) x = parent[x] = parent[parent[x]];
            return x;
        };
        auto node = [&](uint32_t w) { return uint32_t(std::lower_bound(nodes.begin(), nodes.end(), w) - nodes.begin()); };
        for (size_t c = i; c < j; ++c) {
            const uint32_t a = node(corners[c].previous), b = node(corners[c].next);
            ++degree[a], ++degree[b];
            const uint32_t ra = find(a), rb = find(b);
            if (ra != rb) parent[std::max(ra, rb)] = std::min(ra, rb);
        }
        size_t roots = 0;
        for (uint32_t n = 0; n < nodes.size(); ++n) roots += find(n) == n;
        if (roots > 1 || *std::max_element(degree.begin(), degree.end()) > 2)
            for (size_t c = i; c < j; ++c) marked[corners[c].face] = 1;
        i = j;
    }
    return remove_marked(faces, marked);
}

// Removes open components of fewer than `min_faces` faces; returns {faces, components}.
std::pair<size_t, size_t> remove_fragments(Faces& faces, size_t min_faces) {
    const std::vector<EdgeUse> uses = edge_uses(faces);
    std::vector<uint32_t> parent(faces.count());
    std::iota(parent.begin(), parent.end(), 0u);
    auto find = [&](uint32_t x) {
        while (parent[x] != x) x = parent[x] = parent[parent[x]];
        return x;
    };
    std::vector<uint8_t> touches_boundary(faces.count(), 0);
    for_each_edge(uses, [&](size_t i, size_t j) {
        if (j - i == 1) touches_boundary[uses[i].face] = 1;
        for (size_t u = i + 1; u < j; ++u) {
            const uint32_t a = find(uses[i].face), b = find(uses[u].face);
            if (a != b) parent[std::max(a, b)] = std::min(a, b);
        }
    });
    std::vector<size_t> size(faces.count(), 0);
    std::vector<uint8_t> open(faces.count(), 0);
    for (uint32_t f = 0; f < faces.count(); ++f) {
        if (!faces.alive[f]) continue;
        ++size[find(f)];
        open[find(f)] |= touches_boundary[f];
    }
    std::vector<uint8_t> marked(faces.count(), 0);
    size_t components = 0;
    for (uint32_t f = 0; f < faces.count(); ++f) {
        if (!faces.alive[f]) continue;
        const uint32_t root = find(f);
        const bool fragment = open[root] && size[root] < min_faces;
        marked[f] = fragment;
        components += fragment && root == f;
    }
    return {remove_marked(faces, marked), components};
}

}  // namespace

QuadSoup clean_to_manifold_quads(const PolyMesh& mesh, const QuadRepairOptions& options, QuadRepairReport& report) {
    Faces faces;
    faces.quad.resize(mesh.face_count());
    faces.alive.assign(mesh.face_count(), 0);
    Box3 bounds;
    for (const Vec3& p : mesh.positions) bounds.extend(p);
    const double diagonal = mesh.positions.empty() ? 1.0 : bounds.diagonal().norm();
    std::map<Quad, uint32_t> first_of_vertex_set;
    for (size_t f = 0; f < mesh.face_count(); ++f) {
        if (mesh.face_size(f) != 4) {
            ++report.removed_non_quad;
            continue;
        }
        Quad q{};
        std::copy(mesh.face(f), mesh.face(f) + 4, q.begin());
        Quad sorted = q;
        std::sort(sorted.begin(), sorted.end());
        if (std::adjacent_find(sorted.begin(), sorted.end()) != sorted.end()) {
            ++report.removed_repeated_vertex;
            continue;
        }
        // Zero area up to rounding of the coordinates: such a face has no normal and no shape to keep.
        if (!(face_area(mesh, f) > 1e-14 * diagonal * diagonal)) {
            ++report.removed_zero_area;
            continue;
        }
        if (!first_of_vertex_set.emplace(sorted, uint32_t(f)).second) {
            ++report.removed_duplicate;
            continue;
        }
        faces.quad[f] = q;
        faces.alive[f] = 1;
    }
    // Each removal can make a new problem of another kind (removing faces around a vertex can pinch its
    // neighbours), so repeat until a round removes nothing; every round removes at least one face or ends.
    for (;;) {
        size_t removed = 0;
        const size_t edge = remove_on_non_manifold_edges(faces);
        report.removed_non_manifold_edge += edge;
        const auto [non_orientable, flipped] = orient(faces);
        report.removed_non_orientable += non_orientable;
        report.flipped_faces += flipped;
        removed += edge + non_orientable;
        if (removed) continue;
        const size_t vertex = remove_around_non_manifold_vertices(faces);
        report.removed_non_manifold_vertex += vertex;
        if (!vertex) break;
    }
    const auto [fragment_faces, fragments] = remove_fragments(faces, options.min_component_faces);
    report.removed_fragment_faces += fragment_faces;
    report.removed_fragments += fragments;

    QuadSoup soup;
    soup.positions = mesh.positions;
    soup.uv = mesh.uv;
    for (size_t f = 0; f < faces.count(); ++f)
        if (faces.alive[f]) soup.quads.push_back(faces.quad[f]);
    return soup;
}

}  // namespace quad_repair_detail
}  // namespace rangequad
