// The winding-number solid of a triangle set as a scalar-grid source, and the repair mode switch.
#include "rangequad/scene/winding_source.h"

#include <algorithm>
#include <atomic>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <optional>

#include <tbb/blocked_range.h>
#include <tbb/parallel_for.h>

#include "rangequad/core/error.h"
#include "rangequad/scene/vdb_source.h"

namespace rangequad {

namespace {

constexpr int kDim = ScalarGridBlocks::kBlockDim;

double seconds_since(std::chrono::steady_clock::time_point start) {
    return std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
}

// Distance from p to triangle (a, b, c), bounded below cheaply: exact enough for block selection.
double point_triangle_distance(const Vec3& p, const Vec3& a, const Vec3& b, const Vec3& c) {
    // Ericson, Real-Time Collision Detection, Sec. 5.1.5 (closest point), inlined for the distance only.
    const Vec3 ab = b - a, ac = c - a, ap = p - a;
    const double d1 = ab.dot(ap), d2 = ac.dot(ap);
    if (d1 <= 0 && d2 <= 0) return ap.norm();
    const Vec3 bp = p - b;
    const double d3 = ab.dot(bp), d4 = ac.dot(bp);
    if (d3 >= 0 && d4 <= d3) return bp.norm();
    const double vc = d1 * d4 - d3 * d2;
    if (vc <= 0 && d1 >= 0 && d3 <= 0) return (a + (d1 / (d1 - d3)) * ab - p).norm();
    const Vec3 cp = p - c;
    const double d5 = ab.dot(cp), d6 = ac.dot(cp);
    if (d6 >= 0 && d5 <= d6) return cp.norm();
    const double vb = d5 * d2 - d1 * d6;
    if (vb <= 0 && d2 >= 0 && d6 <= 0) return (a + (d2 / (d2 - d6)) * ac - p).norm();
    const double va = d3 * d6 - d5 * d4;
    if (va <= 0 && (d4 - d3) >= 0 && (d5 - d6) >= 0)
        return (b + ((d4 - d3) / ((d4 - d3) + (d5 - d6))) * (c - b) - p).norm();
    const double denom = va + vb + vc;
    if (!(std::abs(denom) > 0)) return std::min({ap.norm(), bp.norm(), cp.norm()});
    return (a + (vb / denom) * ab + (vc / denom) * ac - p).norm();
}

// The winding-number solid with a distance. Signed distance: the grid's (w's sign times the distance to the
// triangles, interpolated; across holes the membrane's). Closest points: on the input triangles where they
// bound the solid, so sharp edges and corners stay as sharp as the mesh has them; elsewhere (the membrane
// across a hole, a fin, a wall thinner than a voxel) the grid's iso-surface, by Newton steps.
class WindingSolidSource final : public SceneSource {
public:
    WindingSolidSource(std::unique_ptr<SceneSource> grid, WindingNumber triangles, double voxel)
        : grid_(std::move(grid)), triangles_(std::move(triangles)), voxel_(voxel) {}

    Box3 bounds() const override { return grid_->bounds(); }
    void intersect_all(const Ray& ray, double t_min, double t_max, std::vector<RayHit>& hits) const override {
        grid_->intersect_all(ray, t_min, t_max, hits);
    }
    std::string description() const override { return grid_->description(); }
    SourceQueryStats query_stats() const override { return grid_->query_stats(); }
    bool has_distance() const override { return true; }
    double signed_distance(const Vec3& p) const override { return grid_->signed_distance(p); }

    Vec3 closest_point(const Vec3& p) const override {
        Vec3 normal;
        const Vec3 q = triangles_.closest_point(p, &normal);
        // The nearest triangle is the surface there when p is about as far from it as from the solid's
        // boundary and the solid changes side across it: not so for a fin or a face inside the solid (no
        // change of side), nor for a hole's rim seen from the middle of its membrane (farther than the
        // boundary).
        const double d = std::abs(grid_->signed_distance(p));
        if ((q - p).norm() <= d + voxel_ && normal.squaredNorm() > 0) {
            const bool front_inside = grid_->signed_distance(q + 0.5 * voxel_ * normal) < 0;
            const bool back_inside = grid_->signed_distance(q - 0.5 * voxel_ * normal) < 0;
            if (front_inside != back_inside) return q;
        }
        return grid_->closest_point(p);
    }

private:
    std::unique_ptr<SceneSource> grid_;
    WindingNumber triangles_;
    double voxel_;
};

std::string fmt(double v) {
    char buf[64];
    std::snprintf(buf, sizeof buf, "%g", v);
    return buf;
}

}  // namespace

std::unique_ptr<SceneSource> make_winding_source(const TriangleMesh& input, const WindingSourceOptions& o,
                                                 const std::string& name, WindingGridStats* stats_out) {
    const std::string where = name + ": winding-number solid: ";
    if (o.resolution < 2) throw InputError(where + "resolution must be >= 2, got " + std::to_string(o.resolution));
    if (!(o.voxels_per_pixel > 0 && o.voxels_per_pixel <= 16))
        throw InputError(where + "voxels_per_pixel must be in (0, 16], got " + fmt(o.voxels_per_pixel));
    if (!(o.band_voxels >= 1 && o.band_voxels <= 64))
        throw InputError(where + "band_voxels must be in [1, 64], got " + fmt(o.band_voxels));
    if (input.triangles.empty()) throw InputError(where + "the mesh has no triangles");
    for (size_t i = 0; i < input.vertices.size(); ++i)
        if (!input.vertices[i].allFinite())
            throw InputError(where + "vertex " + std::to_string(i) + " has a coordinate that is not finite");
    WindingGridStats stats;
    auto start = std::chrono::steady_clock::now();
    const TriangleMesh mesh = o.clean ? clean_for_winding(input) : input;  // clean_for_winding checks indices
    if (mesh.triangles.empty()) throw InputError(where + "no triangles left after cancelling duplicates");
    WindingNumber w(mesh, o.winding);
    stats.seconds_bvh = seconds_since(start);
    start = std::chrono::steady_clock::now();

    const Box3 bounds = mesh.bounds();
    const double longest = bounds.sizes().maxCoeff();
    if (!(longest > 0)) throw InputError(where + "the mesh bounds are flat");
    const double h = longest / (o.resolution * o.voxels_per_pixel);
    stats.voxel_size = h;
    // Voxel centres off the bounds' planes (and off the half, third and quarter planes): a sample exactly on a
    // face of an axis-aligned part reads w = 1/2 up to rounding, which would leave a sliver of either sign.
    const Vec3 origin = bounds.min() - Vec3::Constant(0.5371 * h);
    auto world = [&](double i, double j, double k) { return Vec3(origin + h * Vec3(i, j, k)); };

    // Block range: the bounds in index space, plus the band and one block.
    const int pad = int(std::ceil(o.band_voxels)) + kDim;
    int b0[3], nb[3];
    double total = 1;
    for (int a = 0; a < 3; ++a) {
        const double hi = std::ceil(bounds.sizes()[a] / h);
        b0[a] = int(std::floor(double(-pad) / kDim));
        nb[a] = int(std::floor((hi + pad) / kDim)) - b0[a] + 1;
        total *= double(nb[a]) * kDim;
    }
    if (total > double(1u << 31)) throw InputError(where + "more than 2^31 voxels: lower the resolution");
    const size_t block_count = size_t(nb[0]) * nb[1] * nb[2];
    auto block_id = [&](int i, int j, int k) { return (size_t(k) * nb[1] + j) * nb[0] + i; };

    // Dense blocks: every block within band_voxels (+ one cell) of a triangle, by block-centre distance.
    std::vector<std::atomic<char>> dense(block_count);
    for (auto& d : dense) d.store(0, std::memory_order_relaxed);
    const double reach = (0.5 * std::sqrt(3.0) * (kDim - 1) + o.band_voxels + 1.0) * h;
    tbb::parallel_for(tbb::blocked_range<size_t>(0, mesh.triangles.size(), 1024), [&](const tbb::blocked_range<size_t>& r) {
        for (size_t t = r.begin(); t < r.end(); ++t) {
            const Vec3& a = mesh.vertices[mesh.triangles[t][0]];
            const Vec3& b = mesh.vertices[mesh.triangles[t][1]];
            const Vec3& c = mesh.vertices[mesh.triangles[t][2]];
            Box3 box;
            box.extend(a), box.extend(b), box.extend(c);
            int lo[3], hi[3];
            for (int ax = 0; ax < 3; ++ax) {
                lo[ax] = std::max(0, int(std::floor(((box.min()[ax] - origin[ax] - reach) / h) / kDim)) - b0[ax]);
                hi[ax] = std::min(nb[ax] - 1, int(std::floor(((box.max()[ax] - origin[ax] + reach) / h) / kDim)) - b0[ax]);
            }
            for (int k = lo[2]; k <= hi[2]; ++k)
                for (int j = lo[1]; j <= hi[1]; ++j)
                    for (int i = lo[0]; i <= hi[0]; ++i) {
                        auto& flag = dense[block_id(i, j, k)];
                        if (flag.load(std::memory_order_relaxed)) continue;
                        const double half = 0.5 * (kDim - 1);
                        const Vec3 centre = world((b0[0] + i) * kDim + half, (b0[1] + j) * kDim + half, (b0[2] + k) * kDim + half);
                        if (point_triangle_distance(centre, a, b, c) <= reach) flag.store(1, std::memory_order_relaxed);
                    }
        }
    });

    // w at the block corners: decides the other blocks (tile inside, nothing outside, or dense).
    const int cx = nb[0] + 1, cy = nb[1] + 1, cz = nb[2] + 1;
    std::vector<Vec3> corners;
    corners.reserve(size_t(cx) * cy * cz);
    for (int k = 0; k < cz; ++k)
        for (int j = 0; j < cy; ++j)
            for (int i = 0; i < cx; ++i) corners.push_back(world((b0[0] + i) * kDim, (b0[1] + j) * kDim, (b0[2] + k) * kDim));
    std::vector<double> wc;
    w.evaluate(corners, wc);
    stats.corner_samples = corners.size();
    auto corner = [&](int i, int j, int k) { return wc[(size_t(k) * cy + j) * cx + i]; };

    ScalarGridBlocks grid;
    grid.voxel_size = h;
    grid.origin = origin;
    grid.background = 0.0f;
    grid.iso = 0.5;
    grid.inside = InsideSide::Above;
    std::vector<size_t> dense_ids;
    for (int k = 0; k < nb[2]; ++k)
        for (int j = 0; j < nb[1]; ++j)
            for (int i = 0; i < nb[0]; ++i) {
                const size_t id = block_id(i, j, k);
                if (dense[id].load(std::memory_order_relaxed)) {
                    dense_ids.push_back(id);
                    continue;
                }
                int above = 0;
                bool clear = true;
                double mean = 0;
                for (int c = 0; c < 8; ++c) {
                    const double v = corner(i + (c & 1), j + ((c >> 1) & 1), k + ((c >> 2) & 1));
                    above += v > 0.5;
                    clear = clear && std::abs(v - 0.5) >= 0.3;
                    mean += v / 8;
                }
                if (!clear || (above != 0 && above != 8)) {
                    dense_ids.push_back(id);
                } else if (above == 8) {
                    const float value = o.field == WindingField::SignedDistance ? 1.0f : float(mean);
                    grid.tiles.push_back({{(b0[0] + i) * kDim, (b0[1] + j) * kDim, (b0[2] + k) * kDim}, value});
                } else if (o.field == WindingField::WindingNumber && mean != 0) {
                    grid.tiles.push_back({{(b0[0] + i) * kDim, (b0[1] + j) * kDim, (b0[2] + k) * kDim}, float(mean)});
                }
            }
    std::sort(dense_ids.begin(), dense_ids.end());

    // Every voxel of the dense blocks, in parallel (one block per task; results do not depend on threads).
    grid.blocks.resize(dense_ids.size());
    const double band = o.band_voxels * h;
    tbb::parallel_for(tbb::blocked_range<size_t>(0, dense_ids.size(), 1), [&](const tbb::blocked_range<size_t>& r) {
        for (size_t n = r.begin(); n < r.end(); ++n) {
            const size_t id = dense_ids[n];
            const int i = int(id % size_t(nb[0])), j = int((id / size_t(nb[0])) % size_t(nb[1])),
                      k = int(id / (size_t(nb[0]) * nb[1]));
            ScalarGridBlocks::Block& block = grid.blocks[n];
            block.origin = {(b0[0] + i) * kDim, (b0[1] + j) * kDim, (b0[2] + k) * kDim};
            block.values.resize(kDim * kDim * kDim);
            for (int x = 0; x < kDim; ++x)
                for (int y = 0; y < kDim; ++y)
                    for (int z = 0; z < kDim; ++z) {
                        const Vec3 p = world(block.origin[0] + x, block.origin[1] + y, block.origin[2] + z);
                        const double wn = w(p);
                        double v = wn;
                        if (o.field == WindingField::SignedDistance) {
                            const double d = w.unsigned_distance(p);
                            // Never exactly 1/2 (a voxel on a cancelled internal face would read as outside).
                            v = 0.5 + 0.5 * (wn > 0.5 ? 1.0 : -1.0) * std::clamp(d / band, 1e-4, 1.0);
                        }
                        block.values[(x * kDim + y) * kDim + z] = float(v);
                    }
        }
    });
    stats.dense_blocks = grid.blocks.size();
    stats.inside_tiles = grid.tiles.size();
    stats.voxel_samples = grid.blocks.size() * kDim * kDim * kDim;
    stats.bytes = grid.blocks.size() * (sizeof(ScalarGridBlocks::Block) + kDim * kDim * kDim * sizeof(float)) +
                  grid.tiles.size() * sizeof(ScalarGridBlocks::Tile) + block_count + corners.size() * 32;
    stats.seconds_samples = seconds_since(start);
    start = std::chrono::steady_clock::now();

    bool any_inside = false;
    for (const auto& t : grid.tiles) any_inside = any_inside || t.value > 0.5f;
    for (size_t n = 0; n < grid.blocks.size() && !any_inside; ++n)
        for (float v : grid.blocks[n].values)
            if (v > 0.5f) any_inside = true;
    if (!any_inside)
        throw InputError(where + "the winding number is below 1/2 everywhere: the triangles bound no solid (an open "
                                 "sheet?); use --open or --repair none");

    grid.description = "winding-number solid of mesh " + name + ": " + std::to_string(mesh.triangles.size()) +
                       " triangles, voxel " + fmt(h) + ", " + std::to_string(grid.blocks.size()) + " dense blocks";
    // The stored value is 1/2 + (1/2) sign d / band inside the band: world distance = 2 band (value - 1/2).
    if (o.field == WindingField::SignedDistance) grid.distance_scale = 2.0 * band;
    std::unique_ptr<SceneSource> source = make_scalar_grid_source(grid, name);
    if (o.field == WindingField::SignedDistance)
        source = std::make_unique<WindingSolidSource>(std::move(source), std::move(w), h);
    stats.seconds_grid = seconds_since(start);
    if (stats_out) *stats_out = stats;
    return source;
}

RepairedMesh make_repaired_mesh_source(TriangleMesh mesh, const MeshRepairOptions& repair,
                                       const MeshSourceOptions& mesh_options, const std::string& name) {
    RepairedMesh out;
    out.analysis = analyze_mesh(mesh);
    const std::string problems = out.analysis.summary();
    const bool clean = out.analysis.is_clean_closed_manifold();
    std::optional<TriangleMesh> cleaned;
    if (!repair.open && repair.mode == RepairMode::Auto && !clean && repair.open_when_undecided < 1.0) {
        cleaned = clean_for_winding(mesh);
        out.undecided_winding = undecided_winding_fraction(*cleaned);
    }
    const bool found_open = out.undecided_winding > repair.open_when_undecided;
    if (repair.open || found_open) {
        MeshSourceOptions mo = mesh_options;
        mo.trust_winding = true;
        out.source = make_mesh_source(cleaned ? std::move(*cleaned) : clean_for_winding(mesh), mo, name);
        out.open = true;
        if (found_open) {
            char pct[32];
            std::snprintf(pct, sizeof pct, "%.0f%%", 100.0 * out.undecided_winding);
            out.summary = "open surface found: the winding number does not tell inside from outside beside " +
                          std::string(pct) + " of the triangles' area (" + problems +
                          "), so they bound no solid: meshed as an open surface, by direct ray casting "
                          "(--repair winding forces the winding-number solid)";
        } else {
            out.summary = "open surface: direct ray casting, no solid (" + problems + ")";
        }
        return out;
    }
    if (repair.mode == RepairMode::None || (repair.mode == RepairMode::Auto && clean)) {
        out.source = make_mesh_source(std::move(mesh), mesh_options, name);
        out.summary = clean ? "repair: none needed (" + problems + ")"
                            : "repair: none (--repair none; " + problems + ")";
        return out;
    }
    if (cleaned) {  // already cleaned for the undecided-winding measure: not again
        WindingSourceOptions wo = repair.winding;
        wo.clean = false;
        out.source = make_winding_source(*cleaned, wo, name);
    } else {
        out.source = make_winding_source(mesh, repair.winding, name);
    }
    out.winding = true;
    out.summary = "repair: winding number (" + problems + ")";
    if (out.undecided_winding >= 0) {
        char pct[96];
        std::snprintf(pct, sizeof pct, "; undecided beside %.1f%% of the area", 100.0 * out.undecided_winding);
        out.summary.insert(out.summary.size() - 1, pct);
    }
    return out;
}

}  // namespace rangequad
