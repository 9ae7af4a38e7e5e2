// The cross-field on the atlas and its topology: spanning tree, relabelling, rotations, cycle violations,
// singularities (paper Sec. 6.1 and 7).
#include "rangequad/field/atlas_field.h"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <fstream>
#include <limits>
#include <map>
#include <numeric>
#include <sstream>

#include <tbb/parallel_for.h>

#include "rangequad/core/error.h"
#include "rangequad/core/union_find.h"

namespace rangequad {
namespace {

constexpr double kPi = 3.14159265358979323846;

double seconds_since(std::chrono::steady_clock::time_point t) {
    return std::chrono::duration<double>(std::chrono::steady_clock::now() - t).count();
}

// A quarter turn of u about n.
Vec3 quarter_turn(const Vec3& n, const Vec3& u, int k) {
    Vec3 v = u;
    for (int i = 0; i < ((k % 4) + 4) % 4; ++i) v = n.cross(v);
    return v;
}

Vec3 project_to_plane(const Vec3& v, const Vec3& n) { return v - v.dot(n) * n; }

// The corner samples of a triangle (index into its view's sample arrays), -1 if missing.
std::array<int64_t, 3> corner_samples(const Atlas& atlas, const RangeImageSet& set, uint32_t t) {
    const AtlasImage& img = atlas.images[atlas.triangle_image[t]];
    const RangeView& view = set.views[size_t(img.view)];
    std::array<int64_t, 3> s{};
    for (int c = 0; c < 3; ++c) {
        const auto px = atlas.corner_pixel(t, c);
        s[size_t(c)] = view.sample_index(px[0], px[1], img.layer);
    }
    return s;
}

// Builds the smoothness graph and the alignment terms.
FieldGraph make_field_graph(const Atlas& atlas, const RangeImageSet& set, const SurfaceFeatures& features,
                            const AtlasFieldOptions& options, std::vector<FieldEdge>& edges) {
    const size_t n = atlas.triangle_count();
    FieldGraph g;
    g.normal.resize(n);
    g.area.resize(n);
    g.align_direction.assign(n, Vec3::Zero());
    g.align_weight.assign(n, 0.0);
    tbb::parallel_for(size_t(0), n, [&](size_t t) {
        g.normal[t] = atlas.triangle_normal[t].cast<double>().normalized();
        g.area[t] = double(atlas.energy_weight.empty() ? atlas.triangle_area[t] : atlas.energy_weight[t]);
    });
    // The smoothness terms are dimensionless (edge weights are 1 or area ratios) but the alignment terms
    // integrate over area: in scene units their balance would go with the square of the unit, a terrain in
    // metres aligning 1e6 times harder to its (faceted, noisy) curvature than the same terrain in km, which
    // gave it dozens of singularities and thousands of cycle-violating triangles where the km version had
    // none. Areas are therefore measured in units of R^2, R = sqrt(A / 4 pi) the radius of the sphere of
    // the same (Eq. 9, overlaps once) area A: scale-invariant, and the unit sphere, near which the scenes
    // the defaults were tuned on lie, keeps the balance it had.
    {
        double total = 0.0;
        for (size_t t = 0; t < n; ++t) total += g.area[t];
        if (total > 0.0) {
            const double per_unit = 4.0 * kPi / total;
            for (double& a : g.area) a *= per_unit;
        }
    }
    // Edges: same-image adjacencies and overlaps, each unordered pair once (a < b), sorted by (a, b). Built in
    // order, without a global sort: per node the (at most three) same-image neighbours above it, sorted, are
    // merged with its overlap list above it (already sorted by `other`); counted first, then filled in
    // parallel.
    auto same_image_above = [&](uint32_t t, std::array<uint32_t, 3>& out) {
        int k = 0;
        for (int64_t nb : atlas.edge_neighbors(t))
            if (nb > int64_t(t)) out[size_t(k++)] = uint32_t(nb);
        std::sort(out.begin(), out.begin() + k);
        return k;
    };
    auto overlaps_above = [&](uint32_t t) {
        const auto first = atlas.overlaps.begin() + atlas.overlap_offset[t];
        const auto last = atlas.overlaps.begin() + atlas.overlap_offset[t + 1];
        return std::upper_bound(first, last, t, [](uint32_t x, const Overlap& o) { return x < o.other; });
    };
    std::vector<size_t> first_edge(n + 1, 0);
    tbb::parallel_for(size_t(0), n, [&](size_t t) {
        std::array<uint32_t, 3> nb;
        const int k = same_image_above(uint32_t(t), nb);
        first_edge[t + 1] = size_t(k) + size_t(atlas.overlaps.begin() + atlas.overlap_offset[t + 1] - overlaps_above(uint32_t(t)));
    });
    for (size_t t = 0; t < n; ++t) first_edge[t + 1] += first_edge[t];
    const size_t m = first_edge[n];
    edges.resize(m);
    g.edges.resize(m);
    g.edge_weight.resize(m);
    // A_ba / A_b of the pair, from b's list.
    auto ratio = [&](uint32_t a, uint32_t b) {
        const auto first = atlas.overlaps.begin() + atlas.overlap_offset[a];
        const auto last = atlas.overlaps.begin() + atlas.overlap_offset[a + 1];
        auto it = std::lower_bound(first, last, b, [](const Overlap& o, uint32_t x) { return o.other < x; });
        return it != last && it->other == b ? double(it->area_ratio) : 0.0;
    };
    tbb::parallel_for(tbb::blocked_range<size_t>(0, n, 1024), [&](const tbb::blocked_range<size_t>& range) {
        for (size_t t = range.begin(); t != range.end(); ++t) {
            const uint32_t a = uint32_t(t);
            std::array<uint32_t, 3> nb;
            const int k = same_image_above(a, nb);
            auto o = overlaps_above(a);
            const auto o_end = atlas.overlaps.begin() + atlas.overlap_offset[t + 1];
            size_t out = first_edge[t];
            int i = 0;
            while (i < k || o != o_end) {
                if (o == o_end || (i < k && nb[size_t(i)] < o->other)) {
                    edges[out] = {a, nb[size_t(i)], true, false, 0};
                    g.edge_weight[out] = 1.0;
                    ++i;
                } else {
                    edges[out] = {a, o->other, false, false, 0};
                    g.edge_weight[out] = options.overlap_edge_weight *
                                         std::max(0.5 * (double(o->area_ratio) + ratio(o->other, a)), 1e-3);
                    ++o;
                }
                g.edges[out] = {a, edges[out].b};
                ++out;
            }
        }
    });
    // Alignment from the corner samples: a crease anywhere on the triangle fixes the field to it; otherwise
    // the most anisotropic corner's principal direction pulls softly.
    if (!features.crease_direction.empty()) {
        tbb::parallel_for(uint32_t(0), uint32_t(n), [&](uint32_t t) {
            const AtlasImage& img = atlas.images[atlas.triangle_image[t]];
            const auto s = corner_samples(atlas, set, t);
            const size_t v = size_t(img.view);
            Vec3 crease = Vec3::Zero();
            Vec3 principal = Vec3::Zero();
            double best_aniso = 0.0, mean_aniso = 0.0;
            for (int64_t si : s) {
                if (si < 0) continue;
                const Vec3 c = features.crease_direction[v][size_t(si)].cast<double>();
                if (crease.squaredNorm() == 0.0 && c.squaredNorm() > 0.5) crease = c;
                const double a = features.anisotropy[v][size_t(si)];
                mean_aniso += a / 3.0;
                if (a > best_aniso) best_aniso = a, principal = features.principal_direction[v][size_t(si)].cast<double>();
            }
            const Vec3& nt = g.normal[t];
            if (options.crease_constraints && crease.squaredNorm() > 0.0) {
                const Vec3 d = project_to_plane(crease, nt);
                if (d.norm() > 0.3) {
                    g.align_direction[t] = d.normalized();
                    g.align_weight[t] = FieldGraph::hard;
                    return;
                }
            }
            if (options.curvature_alignment > 0.0 && mean_aniso > 0.0 && principal.squaredNorm() > 0.0) {
                const Vec3 d = project_to_plane(principal, nt);
                if (d.norm() > 0.3) {
                    g.align_direction[t] = d.normalized();
                    g.align_weight[t] = options.curvature_alignment * mean_aniso;
                }
            }
        });
    }
    return g;
}

// Kruskal over the edges not touching removed triangles: same-image edges first (so that the tree restricted
// to each connected part of each image is a spanning tree of it), then overlaps by decreasing weight, ties by
// edge index.
//
// The overlap phase does not sort all overlap edges. After the same-image phase the components are fixed,
// and of the overlap edges joining the same two components only the first in Kruskal's order (largest
// weight, then smallest index) can enter the tree: when a later one comes up, the first has already joined
// its two components. So one pass keeps the first edge per pair of components, and Kruskal runs on those
// (a few thousand instead of millions). Same tree as the full sort.
void mark_spanning_tree(std::vector<FieldEdge>& edges, const std::vector<double>& weight,
                        const std::vector<uint8_t>& removed, size_t node_count, size_t& components) {
    UnionFind uf(node_count);
    size_t merges = 0;
    for (FieldEdge& e : edges) {
        e.tree = false;
        if (!e.same_image || removed[e.a] || removed[e.b]) continue;
        if (uf.unite(e.a, e.b)) e.tree = true, ++merges;
    }
    std::vector<uint32_t> root(node_count);
    for (uint32_t t = 0; t < node_count; ++t) root[t] = uf.find(t);

    // The first overlap edge in Kruskal's order per pair of components, per block of edges, then merged:
    // "first" is a strict total order, so the result does not depend on the blocks.
    struct Best {
        uint64_t key;
        uint32_t edge;
    };
    auto before = [&](uint32_t x, uint32_t y) { return weight[x] > weight[y] || (weight[x] == weight[y] && x < y); };
    constexpr size_t block = 1 << 16;
    const size_t blocks = (edges.size() + block - 1) / block;
    std::vector<std::vector<Best>> found(blocks);
    tbb::parallel_for(size_t(0), blocks, [&](size_t bi) {
        std::vector<Best>& out = found[bi];
        for (size_t i = bi * block, end = std::min(edges.size(), i + block); i < end; ++i) {
            const FieldEdge& e = edges[i];
            if (e.same_image || removed[e.a] || removed[e.b]) continue;
            uint32_t ra = root[e.a], rb = root[e.b];
            if (ra == rb) continue;
            if (ra > rb) std::swap(ra, rb);
            const uint64_t key = (uint64_t(ra) << 32) | rb;
            // Edges are sorted by (a, b), so runs of one pair of components are common: check the last first.
            if (!out.empty() && out.back().key == key) {
                if (before(uint32_t(i), out.back().edge)) out.back().edge = uint32_t(i);
                continue;
            }
            out.push_back({key, uint32_t(i)});
        }
        std::sort(out.begin(), out.end(), [&](const Best& x, const Best& y) {
            return x.key != y.key ? x.key < y.key : before(x.edge, y.edge);
        });
        out.erase(std::unique(out.begin(), out.end(), [](const Best& x, const Best& y) { return x.key == y.key; }),
                  out.end());
    });
    std::vector<uint32_t> order;
    {
        std::vector<Best> all;
        for (const auto& f : found) all.insert(all.end(), f.begin(), f.end());
        std::sort(all.begin(), all.end(), [&](const Best& x, const Best& y) {
            return x.key != y.key ? x.key < y.key : before(x.edge, y.edge);
        });
        for (size_t k = 0; k < all.size(); ++k)
            if (k == 0 || all[k].key != all[k - 1].key) order.push_back(all[k].edge);
    }
    std::sort(order.begin(), order.end(), before);
    for (uint32_t i : order) {
        FieldEdge& e = edges[i];
        if (uf.unite(e.a, e.b)) e.tree = true, ++merges;
    }
    size_t alive = 0;
    for (size_t t = 0; t < node_count; ++t) alive += !removed[t];
    components = alive - merges;
}

// Relabels the field so that the matching across every tree edge is zero (breadth first from the smallest
// node of each tree), then sets the rotation of every edge.
void relabel_and_match(const std::vector<Vec3>& normal, std::vector<Vec3>& u, std::vector<FieldEdge>& edges,
                       const std::vector<uint8_t>& removed) {
    const size_t n = normal.size();
    // Tree adjacency in compressed rows, each row in edge order (b of a's edges, a of b's edges interleaved
    // as the edges come), which fixes the breadth-first order.
    std::vector<uint32_t> offset(n + 1, 0);
    for (const FieldEdge& e : edges)
        if (e.tree) ++offset[e.a + 1], ++offset[e.b + 1];
    for (size_t i = 0; i < n; ++i) offset[i + 1] += offset[i];
    std::vector<uint32_t> adjacent(offset[n]);
    {
        std::vector<uint32_t> fill(offset.begin(), offset.end() - 1);
        for (const FieldEdge& e : edges)
            if (e.tree) adjacent[fill[e.a]++] = e.b, adjacent[fill[e.b]++] = e.a;
    }
    std::vector<uint8_t> seen(n, 0);
    std::vector<uint32_t> queue;
    queue.reserve(n);
    for (uint32_t root = 0; root < n; ++root) {
        if (seen[root] || removed[root]) continue;
        seen[root] = 1;
        queue.assign(1, root);
        for (size_t qi = 0; qi < queue.size(); ++qi) {
            const uint32_t p = queue[qi];
            for (uint32_t k = offset[p]; k < offset[p + 1]; ++k) {
                const uint32_t c = adjacent[k];
                if (seen[c]) continue;
                seen[c] = 1;
                const int m = cross_matching(normal[p], u[p], normal[c], u[c]);
                u[c] = quarter_turn(normal[c], u[c], 4 - m);
                queue.push_back(c);
            }
        }
    }
    tbb::parallel_for(size_t(0), edges.size(), [&](size_t i) {
        FieldEdge& e = edges[i];
        e.rotation = uint8_t(cross_matching(normal[e.a], u[e.a], normal[e.b], u[e.b]));
    });
}

// 3-cycles of the graph violating r_ab + r_bc + r_ca = 0 (mod 4).
std::vector<std::array<uint32_t, 3>> violated_cycles(const std::vector<FieldEdge>& edges, size_t n,
                                                      const std::vector<uint8_t>& removed) {
    // Forward adjacency (to larger ids) with the edge's rotation, sorted.
    std::vector<uint32_t> offset(n + 1, 0);
    for (const FieldEdge& e : edges)
        if (!removed[e.a] && !removed[e.b]) ++offset[e.a + 1];
    for (size_t i = 0; i < n; ++i) offset[i + 1] += offset[i];
    std::vector<std::pair<uint32_t, uint8_t>> fwd(offset[n]);
    std::vector<uint32_t> fill(offset.begin(), offset.end() - 1);
    for (const FieldEdge& e : edges)
        if (!removed[e.a] && !removed[e.b]) fwd[fill[e.a]++] = {e.b, e.rotation};  // edges are sorted by (a, b)
    std::vector<std::vector<std::array<uint32_t, 3>>> found(n);
    tbb::parallel_for(size_t(0), n, [&](size_t a) {
        for (uint32_t i = offset[a]; i < offset[a + 1]; ++i) {
            const uint32_t b = fwd[i].first;
            const int r_ab = fwd[i].second;
            // c > b adjacent to both a and b: merge the two sorted lists.
            uint32_t p = i + 1, q = offset[b];
            while (p < offset[a + 1] && q < offset[b + 1]) {
                if (fwd[p].first < fwd[q].first) ++p;
                else if (fwd[p].first > fwd[q].first) ++q;
                else {
                    const int r_ac = fwd[p].second, r_bc = fwd[q].second;
                    if (((r_ab + r_bc - r_ac) % 4 + 4) % 4 != 0) found[a].push_back({uint32_t(a), b, fwd[p].first});
                    ++p, ++q;
                }
            }
        }
    });
    std::vector<std::array<uint32_t, 3>> out;
    for (auto& f : found) out.insert(out.end(), f.begin(), f.end());
    return out;
}

double corner_angle(const Vec3& p, const Vec3& a, const Vec3& b) {
    const Vec3 x = a - p, y = b - p;
    return std::atan2(x.cross(y).norm(), x.dot(y));
}

std::vector<ImageSingularity> find_image_singularities(const Atlas& atlas, const std::vector<Vec3>& normal,
                                                       const std::vector<Vec3>& u) {
    std::vector<std::vector<ImageSingularity>> per_image(atlas.images.size());
    tbb::parallel_for(size_t(0), atlas.images.size(), [&](size_t i) {
        const AtlasImage& img = atlas.images[i];
        for (int r = img.cell_v0 + 1; r < img.cell_v0 + img.cells_h; ++r)
            for (int uu = img.cell_u0 + 1; uu < img.cell_u0 + img.cells_w; ++uu) {
                const auto fan = atlas.vertex_fan(uint32_t(i), uu, r);
                // Removed triangles still carry the field: the index is a property of the field, and the
                // triangles removed for cycle violations are exactly those around singularities.
                bool full = true;
                for (int64_t t : fan) full = full && t >= 0;
                if (!full) continue;
                double turn = 0.0;
                for (int k = 0; k < 6; ++k) {
                    const size_t a = size_t(fan[size_t(k)]), b = size_t(fan[size_t((k + 1) % 6)]);
                    turn += cross_rotation_angle(normal[a], u[a], normal[b], u[b]);
                }
                // Angle defect at the vertex: the holonomy of parallel transport around it.
                const Vec3 p = img.vertex_position[img.vertex_index(uu, r)].cast<double>();
                double angles = 0.0;
                for (int64_t t : fan) {
                    const auto& c = atlas.triangle_corners[size_t(t)];
                    int at = 0;
                    double best = 1e300;
                    for (int m = 0; m < 3; ++m) {
                        const double d = (c[size_t(m)].cast<double>() - p).squaredNorm();
                        if (d < best) best = d, at = m;
                    }
                    angles += corner_angle(c[size_t(at)].cast<double>(), c[size_t((at + 1) % 3)].cast<double>(),
                                           c[size_t((at + 2) % 3)].cast<double>());
                }
                const double defect = 2.0 * kPi - angles;
                const int quarters = int(std::lround((turn + defect) / (0.5 * kPi)));
                if (quarters != 0) per_image[i].push_back({uint32_t(i), uu, r, quarters, p});
            }
    });
    std::vector<ImageSingularity> out;
    for (auto& v : per_image) out.insert(out.end(), v.begin(), v.end());
    return out;
}

double pixel_footprint(const AtlasImage& img, const Vec3& p) {
    if (img.camera.projection == Projection::Orthographic) return img.camera.pixel_spacing;
    double u, v, depth;
    img.camera.project(p, u, v, depth);
    return std::abs(depth) / img.camera.fx;
}

// Whether image i sees the whole disk of radius `radius` around surface point p as interior: every pixel
// within that radius of p's projection has its full fan of six triangles, on the same sheet as p.
bool sees_disk(const Atlas& atlas, uint32_t i, const Vec3& p, double radius) {
    const AtlasImage& img = atlas.images[i];
    double u, v, depth;
    if (!img.camera.project(p, u, v, depth)) return false;
    const double footprint = pixel_footprint(img, p);
    const int reach = int(std::ceil(radius / footprint));
    const int cu = int(std::lround(u)), cv = int(std::lround(v));
    for (int pv = cv - reach; pv <= cv + reach; ++pv)
        for (int pu = cu - reach; pu <= cu + reach; ++pu) {
            if ((pu - cu) * (pu - cu) + (pv - cv) * (pv - cv) > reach * reach) continue;
            if (pu <= img.cell_u0 || pv <= img.cell_v0 || pu >= img.cell_u0 + img.cells_w || pv >= img.cell_v0 + img.cells_h)
                return false;
            for (int64_t t : atlas.vertex_fan(i, pu, pv))
                if (t < 0) return false;
            const Vec3 q = img.vertex_position[img.vertex_index(pu, pv)].cast<double>();
            if ((q - p).norm() > 2.0 * radius + 2.0 * footprint) return false;  // another sheet
        }
    return true;
}

// Merges the singularities that several images see at one place. Image singularities closer than two pixel
// footprints form a cluster. Every image that sees the whole disk around the cluster (its extent plus a
// margin) as interior votes with the sum of its own singularities inside that disk -- 0 if it has none --
// and the cluster gets the index most images agree on (ties to the smaller magnitude). Images that only
// see part of the disk abstain. So a singularity one image alone reports where the others see a regular
// field drops out, two close singularities seen together by some images and apart by others are counted
// once, and every singularity is counted once however many images see it.
// The carrier of a kept cluster is chosen among the images that voted for its index (that see the whole
// disk, or failing those that report it): the one whose singularities there lie nearest the cluster's
// centre, where the images agree the cone is (a carrier a fifth of a quad off the others' consensus
// folds its own fan: measured on a sphere at 32 px, where the most head-on view was such an outlier).
// Its singularities in the cluster are marked.
std::vector<SurfaceSingularity> merge_singularities(const Atlas& atlas, std::vector<ImageSingularity>& s) {
    const size_t n = s.size();
    UnionFind uf(n);
    std::vector<double> reach(n);
    // Two pixel footprints: the copies of one singularity in different images lie within about a pixel of
    // each other, while distinct singularities can be a few pixels apart. Measured on tori of genus 2 and 3,
    // the default scene and a box minus a sphere, 2 gets every index sum right and 3 or more merges too much.
    for (size_t i = 0; i < n; ++i) reach[i] = 2.0 * pixel_footprint(atlas.images[s[i].image], s[i].position);
    std::vector<uint32_t> order(n);
    std::iota(order.begin(), order.end(), uint32_t(0));
    std::sort(order.begin(), order.end(), [&](uint32_t a, uint32_t b) { return s[a].position.x() < s[b].position.x(); });
    const double max_reach = n ? *std::max_element(reach.begin(), reach.end()) : 0.0;
    for (size_t i = 0; i < n; ++i)
        for (size_t j = i + 1; j < n && s[order[j]].position.x() - s[order[i]].position.x() <= max_reach; ++j) {
            const uint32_t a = order[i], b = order[j];
            if ((s[a].position - s[b].position).norm() <= std::max(reach[a], reach[b])) uf.unite(a, b);
        }
    std::map<uint32_t, std::vector<uint32_t>> clusters;
    for (uint32_t i = 0; i < n; ++i) clusters[uf.find(i)].push_back(i);
    std::vector<std::pair<uint32_t, std::vector<uint32_t>>> list(clusters.begin(), clusters.end());
    std::vector<SurfaceSingularity> result(list.size());
    std::vector<uint8_t> keep(list.size(), 0);
    std::vector<int64_t> carrier(list.size(), -1);
    tbb::parallel_for(size_t(0), list.size(), [&](size_t c) {
        const auto& members = list[c].second;
        Vec3 sum = Vec3::Zero();
        double margin = 0.0;
        for (uint32_t m : members) sum += s[m].position, margin = std::max(margin, reach[m]);
        const Vec3 centre = sum / double(members.size());
        double radius = margin;
        for (uint32_t m : members) radius = std::max(radius, (s[m].position - centre).norm() + margin);
        std::map<uint32_t, int> per_image;
        for (uint32_t m : members) per_image[s[m].image] += s[m].index_quarters;
        std::map<int, int> votes;
        std::vector<uint32_t> voters;  // images with a non-zero vote
        for (uint32_t i = 0; i < atlas.images.size(); ++i) {
            if (!sees_disk(atlas, i, centre, radius)) continue;
            auto it = per_image.find(i);
            ++votes[it == per_image.end() ? 0 : it->second];
            if (it != per_image.end()) voters.push_back(i);
        }
        if (votes.empty())  // no image sees the whole disk: trust the images that report it
            for (const auto& [img, q] : per_image) ++votes[q], voters.push_back(img);
        int best = 0, best_votes = -1;
        for (const auto& [q, v] : votes)
            if (v > best_votes || (v == best_votes && std::abs(q) < std::abs(best))) best = q, best_votes = v;
        if (best == 0) return;
        result[c] = {centre, best, int(per_image.size())};
        keep[c] = 1;
        double least = std::numeric_limits<double>::infinity();
        for (uint32_t i : voters) {
            if (per_image[i] != best) continue;
            Vec3 at = Vec3::Zero();
            int count = 0;
            for (uint32_t m : members)
                if (s[m].image == i) at += s[m].position, ++count;
            const double d = (at / count - centre).norm();
            if (d < least) least = d, carrier[c] = i;
        }
    });
    std::vector<SurfaceSingularity> out;
    for (size_t c = 0; c < list.size(); ++c) {
        if (!keep[c]) continue;
        out.push_back(result[c]);
        for (uint32_t m : list[c].second)
            if (int64_t(s[m].image) == carrier[c]) s[m].carrier = true;
    }
    return out;
}

}  // namespace

AtlasField compute_atlas_field(const Atlas& atlas, const RangeImageSet& set, const AtlasFieldOptions& options) {
    const size_t n = atlas.triangle_count();
    AtlasField out;
    auto step = [&](const char* name) {
        if (options.progress) options.progress(name);
    };
    step("features");
    auto t0 = std::chrono::steady_clock::now();
    SurfaceFeatures features;
    if (options.given_directions.empty() && (options.crease_constraints || options.curvature_alignment > 0.0)) {
        // Only the corner samples of the atlas's triangles are read (make_field_graph): with 26 views the
        // exit layers and the grazing samples, dropped by the atlas, are most of the samples.
        std::vector<std::vector<uint8_t>> used(set.views.size());
        tbb::parallel_for(size_t(0), set.views.size(), [&](size_t v) {
            used[v].assign(set.views[v].sample_count(), 0);
            for (const AtlasImage& img : atlas.images) {
                if (size_t(img.view) != v) continue;
                for (uint32_t t = img.first_triangle; t < img.first_triangle + img.triangle_count; ++t)
                    for (int64_t s : corner_samples(atlas, set, t))
                        if (s >= 0) used[v][size_t(s)] = 1;
            }
        });
        features = estimate_surface_features(set, options.features, &used);
    }
    out.seconds_features = seconds_since(t0);

    step("graph");
    t0 = std::chrono::steady_clock::now();
    FieldGraph graph = make_field_graph(atlas, set, features, options, out.edges);
    out.seconds_graph = seconds_since(t0);
    step("solve");
    const auto t_solver = std::chrono::steady_clock::now();
    std::vector<Vec3> u(n);
    if (!options.given_directions.empty()) {
        if (options.given_directions.size() != n)
            throw InputError("field: " + std::to_string(options.given_directions.size()) + " directions given for " +
                             std::to_string(n) + " triangles");
        for (size_t t = 0; t < n; ++t) {
            const Vec3 d = project_to_plane(options.given_directions[t].cast<double>(), graph.normal[t]);
            if (!(d.norm() > 1e-6))
                throw InputError("field: direction " + std::to_string(t) + " is zero or normal to its triangle");
            u[t] = d.normalized();
        }
    } else {
        CrossFieldResult solved = solve_cross_field(graph, options.solver);
        u = std::move(solved.direction);
        out.hard_constraints = solved.hard_constraints;
    }
    out.seconds_solver = seconds_since(t_solver);
    out.seconds_solve = seconds_since(t0);

    step("topology");
    t0 = std::chrono::steady_clock::now();
    out.removed.assign(n, 0);
    mark_spanning_tree(out.edges, graph.edge_weight, out.removed, n, out.components);
    relabel_and_match(graph.normal, u, out.edges, out.removed);
    out.seconds_tree = seconds_since(t0);
    // Singularities first: the index is a property of the field (removed triangles still carry it, and
    // relabelling does not change it), and the removal below needs to know the carriers.
    auto t_step = std::chrono::steady_clock::now();
    out.image_singularities = find_image_singularities(atlas, graph.normal, u);
    out.singularities = merge_singularities(atlas, out.image_singularities);
    for (const auto& s : out.singularities) out.singularity_index_sum_quarters += s.index_quarters;
    out.seconds_singularities = seconds_since(t_step);
    t_step = std::chrono::steady_clock::now();
    // Break the 3-cycles that violate the rotation cycle condition, removing greedily the triangle that
    // takes part in most of them. Every triangle of another image that overlaps a singularity violates one
    // (paper Sec. 7); each fan triangle of the singularity takes part in the cycles of all of them, so a
    // plain greedy choice removes the fan's own triangles, in every image that sees the singularity, and no
    // image keeps a closed fan around it: the parametrization then has no singular vertex there and must
    // fold or leave a hole. The fans of the carriers are therefore kept (a triangle of them is removed only
    // if a cycle has nothing else to remove), and first the triangles of the other images that overlap
    // them are removed (options.clear_around_carriers): near the cone the other images' fields turn about
    // their own copies of it, a fraction of a quad away, and their gradients would pull against the
    // carrier's there. What they covered is covered by the carrier's fan and the ring around it.
    std::vector<uint8_t> kept(n, 0);
    for (const ImageSingularity& s : out.image_singularities)
        if (s.carrier)
            for (int64_t t : atlas.vertex_fan(s.image, s.u, s.r)) kept[size_t(t)] = 1;
    if (options.clear_around_carriers)
        for (size_t t = 0; t < n; ++t) {
            if (!kept[t]) continue;
            for (uint32_t k = atlas.overlap_offset[t]; k < atlas.overlap_offset[t + 1]; ++k) {
                const uint32_t o = atlas.overlaps[k].other;
                if (!kept[o] && !out.removed[o]) out.removed[o] = 1, ++out.removed_count, ++out.cleared_count;
            }
        }
    const auto bad = violated_cycles(out.edges, n, out.removed);
    out.violated_cycles = bad.size();
    out.seconds_cycles = seconds_since(t_step);
    if (!bad.empty()) {
        std::vector<uint32_t> count(n, 0);
        for (const auto& c : bad)
            for (uint32_t t : c) ++count[t];
        for (const auto& c : bad) {
            if (out.removed[c[0]] || out.removed[c[1]] || out.removed[c[2]]) continue;
            uint32_t pick = c[0];
            auto better = [&](uint32_t t) {
                if (kept[t] != kept[pick]) return kept[t] < kept[pick];
                return count[t] > count[pick] || (count[t] == count[pick] && t < pick);
            };
            for (uint32_t t : c)
                if (better(t)) pick = t;
            out.removed[pick] = 1;
            ++out.removed_count;
        }
    }
    if (out.removed_count > 0) {
        // The tree and labels change with the graph; the cycle conditions do not (they are invariant under
        // relabelling), so one more pass settles it.
        t_step = std::chrono::steady_clock::now();
        mark_spanning_tree(out.edges, graph.edge_weight, out.removed, n, out.components);
        relabel_and_match(graph.normal, u, out.edges, out.removed);
        out.seconds_tree += seconds_since(t_step);
    }
    out.direction.resize(n);
    for (size_t t = 0; t < n; ++t) out.direction[t] = u[t].cast<float>();
    out.seconds_topology = seconds_since(t0);
    return out;
}

std::vector<Vec3f> read_field_file(const std::string& path, size_t triangle_count) {
    std::ifstream in(path);
    if (!in) throw IoError(path + ": no such file or not readable");
    std::vector<Vec3f> out;
    std::string line;
    size_t line_no = 0;
    while (std::getline(in, line)) {
        ++line_no;
        const auto hash = line.find('#');
        if (hash != std::string::npos) line.resize(hash);
        std::istringstream s(line);
        double x, y, z;
        if (!(s >> x)) continue;  // blank
        if (!(s >> y >> z) || !std::isfinite(x) || !std::isfinite(y) || !std::isfinite(z))
            throw InputError(path + ": line " + std::to_string(line_no) + ": expected three numbers \"dx dy dz\"");
        out.push_back(Vec3f(float(x), float(y), float(z)));
    }
    if (out.size() != triangle_count)
        throw InputError(path + ": " + std::to_string(out.size()) + " directions, but the atlas has " +
                         std::to_string(triangle_count) + " triangles");
    return out;
}

}  // namespace rangequad
