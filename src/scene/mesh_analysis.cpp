// Mesh analysis (boundary, non-manifold, duplicated, flipped faces, components, overlaps) and the clean-up
// that precedes the winding-number repair.
#include "rangequad/scene/mesh_analysis.h"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <numeric>
#include <tuple>

#include "rangequad/core/error.h"
#include "rangequad/scene/winding_number.h"

namespace rangequad {

namespace {

using Face = std::array<uint32_t, 3>;

bool is_degenerate(const TriangleMesh& m, const Face& f) {
    if (f[0] == f[1] || f[1] == f[2] || f[0] == f[2]) return true;
    const Vec3 &a = m.vertices[f[0]], &b = m.vertices[f[1]], &c = m.vertices[f[2]];
    return !((b - a).cross(c - a).squaredNorm() > 0);
}

void check_indices(const TriangleMesh& m, const char* function) {
    for (size_t t = 0; t < m.triangles.size(); ++t)
        for (uint32_t v : m.triangles[t])
            if (v >= m.vertices.size())
                throw InputError(std::string(function) + ": triangle " + std::to_string(t) + " has vertex index " +
                                 std::to_string(v) + " out of range (" + std::to_string(m.vertices.size()) +
                                 " vertices)");
}

// One face's use of an edge: the edge (lo, hi), the face, and whether the face runs lo -> hi.
struct EdgeUse {
    uint64_t key;
    uint32_t face;
    bool forward;
    bool operator<(const EdgeUse& o) const { return std::tie(key, face) < std::tie(o.key, o.face); }
};

std::vector<EdgeUse> edge_uses(const std::vector<Face>& faces, const std::vector<char>& skip) {
    std::vector<EdgeUse> uses;
    uses.reserve(3 * faces.size());
    for (uint32_t f = 0; f < faces.size(); ++f) {
        if (skip[f]) continue;
        for (int k = 0; k < 3; ++k) {
            const uint32_t a = faces[f][k], b = faces[f][(k + 1) % 3];
            const uint32_t lo = std::min(a, b), hi = std::max(a, b);
            uses.push_back({(uint64_t(lo) << 32) | hi, f, a == lo});
        }
    }
    std::sort(uses.begin(), uses.end());
    return uses;
}

// Orientable patches: faces joined across edges of exactly two faces. flip[f] = 1 where f's winding
// disagrees with the patch's majority; returns (flipped count, non-orientable patch count).
std::pair<size_t, size_t> orientation_patches(const std::vector<Face>& faces, const std::vector<char>& skip,
                                              const std::vector<EdgeUse>& uses, std::vector<char>& flip) {
    const size_t n = faces.size();
    // Adjacency across two-face edges: (neighbour, same direction?) per face.
    std::vector<std::vector<std::pair<uint32_t, bool>>> adj(n);
    for (size_t i = 0; i < uses.size();) {
        size_t j = i;
        while (j < uses.size() && uses[j].key == uses[i].key) ++j;
        if (j - i == 2 && uses[i].face != uses[i + 1].face) {
            const bool same = uses[i].forward == uses[i + 1].forward;  // consistent faces run an edge oppositely
            adj[uses[i].face].push_back({uses[i + 1].face, same});
            adj[uses[i + 1].face].push_back({uses[i].face, same});
        }
        i = j;
    }
    flip.assign(n, 0);
    std::vector<int> parity(n, -1);
    std::vector<uint32_t> patch, queue;
    size_t flipped = 0, non_orientable = 0;
    for (uint32_t seed = 0; seed < n; ++seed) {
        if (skip[seed] || parity[seed] >= 0) continue;
        patch.clear();
        queue.assign(1, seed);
        parity[seed] = 0;
        bool consistent = true;
        for (size_t q = 0; q < queue.size(); ++q) {
            const uint32_t f = queue[q];
            patch.push_back(f);
            for (const auto& [g, same] : adj[f]) {
                const int want = parity[f] ^ int(same);
                if (parity[g] < 0) {
                    parity[g] = want;
                    queue.push_back(g);
                } else if (parity[g] != want) {
                    consistent = false;
                }
            }
        }
        if (!consistent) {
            ++non_orientable;
            continue;
        }
        size_t ones = 0;
        for (uint32_t f : patch) ones += size_t(parity[f]);
        // The minority is flipped; on a tie the seed's (lowest index) winding wins.
        const int minority = ones * 2 > patch.size() ? 0 : 1;
        for (uint32_t f : patch)
            if (parity[f] == minority) flip[f] = 1, ++flipped;
    }
    return {flipped, non_orientable};
}

double signed_volume_of(const TriangleMesh& m, const std::vector<Face>& faces) {
    double v = 0;
    for (const Face& f : faces) v += m.vertices[f[0]].dot(m.vertices[f[1]].cross(m.vertices[f[2]]));
    return v / 6.0;
}

std::array<uint32_t, 3> sorted(Face f) {
    std::sort(f.begin(), f.end());
    return f;
}

// Even permutation of the sorted triple?
bool is_even_of_sorted(const Face& f) {
    const Face s = sorted(f);
    const int k = int(std::find(f.begin(), f.end(), s[0]) - f.begin());
    return f[(k + 1) % 3] == s[1];
}

}  // namespace

std::string MeshAnalysis::summary() const {
    std::string out;
    auto add = [&](size_t count, const char* one, const char* many) {
        if (!count) return;
        if (!out.empty()) out += ", ";
        out += std::to_string(count) + " " + (count == 1 ? one : many);
    };
    if (triangles > 0 && shared_edges == 0 && triangles > 1) out = "triangle soup (no shared edges)";
    else add(boundary_edges, "boundary edge", "boundary edges");
    add(non_manifold_edges, "non-manifold edge", "non-manifold edges");
    add(duplicate_faces, "duplicated face", "duplicated faces");
    add(flipped_faces, "flipped face", "flipped faces");
    add(non_orientable_patches, "non-orientable patch", "non-orientable patches");
    add(degenerate_faces, "degenerate face", "degenerate faces");
    add(overlapping_faces, "face inside another part", "faces inside other parts");
    if (out.empty()) out = "closed manifold";
    if (components > 1) out += ", " + std::to_string(components) + " components";
    return out;
}

MeshAnalysis analyze_mesh(const TriangleMesh& mesh) {
    check_indices(mesh, "analyze_mesh");
    MeshAnalysis a;
    const auto& faces = mesh.triangles;
    a.triangles = faces.size();
    std::vector<char> skip(faces.size(), 0);
    for (size_t f = 0; f < faces.size(); ++f)
        if (is_degenerate(mesh, faces[f])) skip[f] = 1, ++a.degenerate_faces;

    const std::vector<EdgeUse> uses = edge_uses(faces, skip);
    for (size_t i = 0; i < uses.size();) {
        size_t j = i;
        while (j < uses.size() && uses[j].key == uses[i].key) ++j;
        if (j - i == 1) ++a.boundary_edges;
        if (j - i >= 2) ++a.shared_edges;
        if (j - i >= 3) ++a.non_manifold_edges;
        i = j;
    }

    std::vector<std::pair<Face, uint32_t>> keyed;
    for (uint32_t f = 0; f < faces.size(); ++f)
        if (!skip[f]) keyed.push_back({sorted(faces[f]), f});
    std::sort(keyed.begin(), keyed.end());
    for (size_t i = 1; i < keyed.size(); ++i)
        if (keyed[i].first == keyed[i - 1].first) ++a.duplicate_faces;

    std::vector<char> flip;
    std::tie(a.flipped_faces, a.non_orientable_patches) = orientation_patches(faces, skip, uses, flip);

    std::vector<uint32_t> parent(mesh.vertices.size());
    std::iota(parent.begin(), parent.end(), 0u);
    auto find = [&](uint32_t x) {
        while (parent[x] != x) x = parent[x] = parent[parent[x]];
        return x;
    };
    std::vector<char> used(mesh.vertices.size(), 0);
    for (size_t f = 0; f < faces.size(); ++f) {
        if (skip[f]) continue;
        for (uint32_t v : faces[f]) used[v] = 1;
        const uint32_t r0 = find(faces[f][0]);
        for (int k = 1; k < 3; ++k) {
            const uint32_t r = find(faces[f][k]);
            if (r != r0) parent[std::max(r, r0)] = std::min(r, r0);
        }
    }
    for (uint32_t v = 0; v < mesh.vertices.size(); ++v)
        if (used[v] && find(v) == v) ++a.components;
    a.signed_volume = signed_volume_of(mesh, faces);

    if (a.is_clean_closed_manifold()) {
        // Each face should have outside (w ~ 0) in front and inside (w ~ 1) behind; a face with another part
        // around it sees w ~ 1 or 2 on both sides. Up to 20000 faces, evenly spread, are tested.
        const WindingNumber w(mesh);
        const double s = a.signed_volume < 0 ? -1.0 : 1.0;
        const size_t stride = std::max<size_t>(1, faces.size() / 20000);
        // Four samples per face (centroid and halfway to each corner), each just in front and just behind.
        std::vector<Vec3> points;
        for (size_t f = 0; f < faces.size(); f += stride) {
            const Vec3 &p = mesh.vertices[faces[f][0]], &q = mesh.vertices[faces[f][1]], &r = mesh.vertices[faces[f][2]];
            const Vec3 c = (p + q + r) / 3.0;
            const Vec3 n = (q - p).cross(r - p);
            const Vec3 offset = s * 1e-3 * std::sqrt(0.5 * n.norm()) * n.normalized();
            for (const Vec3& x : {c, Vec3(0.5 * (c + p)), Vec3(0.5 * (c + q)), Vec3(0.5 * (c + r))}) {
                points.push_back(x + offset);
                points.push_back(x - offset);
            }
        }
        std::vector<double> values;
        w.evaluate(points, values);
        for (size_t i = 0; i < values.size(); i += 8) {
            bool bad = false;
            for (size_t k = i; k < i + 8; k += 2) bad = bad || s * values[k] > 0.25 || s * values[k + 1] < 0.75;
            if (bad) a.overlapping_faces += stride;
        }
        a.overlapping_faces = std::min(a.overlapping_faces, faces.size());
    }
    return a;
}

double undecided_winding_fraction(const TriangleMesh& mesh) {
    check_indices(mesh, "undecided_winding_fraction");
    if (mesh.triangles.empty()) return 0.0;
    const WindingNumber w(mesh);
    const size_t stride = std::max<size_t>(1, mesh.triangles.size() / 20000);
    std::vector<Vec3> points;
    std::vector<double> areas;
    for (size_t f = 0; f < mesh.triangles.size(); f += stride) {
        const Face& t = mesh.triangles[f];
        const Vec3 &p = mesh.vertices[t[0]], &q = mesh.vertices[t[1]], &r = mesh.vertices[t[2]];
        const Vec3 n = (q - p).cross(r - p);
        const double area = 0.5 * n.norm();
        if (!(area > 0)) continue;
        const Vec3 c = (p + q + r) / 3.0;
        // Off the face by a thousandth of its size: beside it, not beside its neighbours.
        const Vec3 offset = 1e-3 * std::sqrt(area) * n.normalized();
        for (const Vec3& x : {c, Vec3(0.5 * (c + p)), Vec3(0.5 * (c + q)), Vec3(0.5 * (c + r))}) {
            points.push_back(x + offset);
            points.push_back(x - offset);
        }
        areas.push_back(area);
    }
    std::vector<double> values;
    w.evaluate(points, values);
    double undecided = 0, total = 0;
    for (size_t i = 0; i < areas.size(); ++i) {
        int open = 0;  // sample points with either side undecided
        for (size_t k = 8 * i; k < 8 * i + 8; k += 2)
            open += std::abs(values[k] - 0.5) < 0.25 || std::abs(values[k + 1] - 0.5) < 0.25;
        undecided += areas[i] * open / 4.0;
        total += areas[i];
    }
    return total > 0 ? undecided / total : 0.0;
}

TriangleMesh clean_for_winding(const TriangleMesh& mesh) {
    check_indices(mesh, "clean_for_winding");
    TriangleMesh out;
    out.vertices = mesh.vertices;
    // Duplicates cancel by winding; degenerate faces go.
    std::vector<std::pair<Face, uint32_t>> keyed;
    for (uint32_t f = 0; f < mesh.triangles.size(); ++f)
        if (!is_degenerate(mesh, mesh.triangles[f])) keyed.push_back({sorted(mesh.triangles[f]), f});
    std::sort(keyed.begin(), keyed.end());
    std::vector<uint32_t> kept;
    for (size_t i = 0; i < keyed.size();) {
        size_t j = i;
        int net = 0;
        for (; j < keyed.size() && keyed[j].first == keyed[i].first; ++j)
            net += is_even_of_sorted(mesh.triangles[keyed[j].second]) ? 1 : -1;
        if (j - i == 1) {
            kept.push_back(keyed[i].second);
        } else if (net != 0) {
            // The first copy (lowest index) with the majority winding.
            uint32_t best = UINT32_MAX;
            for (size_t k = i; k < j; ++k)
                if ((is_even_of_sorted(mesh.triangles[keyed[k].second]) ? 1 : -1) == (net > 0 ? 1 : -1))
                    best = std::min(best, keyed[k].second);
            kept.push_back(best);
        }
        i = j;
    }
    std::sort(kept.begin(), kept.end());  // input order
    for (uint32_t f : kept) out.triangles.push_back(mesh.triangles[f]);

    const std::vector<char> skip(out.triangles.size(), 0);
    std::vector<char> flip;
    orientation_patches(out.triangles, skip, edge_uses(out.triangles, skip), flip);
    for (size_t f = 0; f < out.triangles.size(); ++f)
        if (flip[f]) std::swap(out.triangles[f][1], out.triangles[f][2]);
    if (signed_volume_of(out, out.triangles) < 0)
        for (auto& f : out.triangles) std::swap(f[1], f[2]);
    return out;
}

}  // namespace rangequad
