// OpenVDB grids as a scene source, and writing sampled level sets. The only file that includes OpenVDB.
#include "rangequad/scene/vdb_source.h"

#include <algorithm>
#include <atomic>
#include <cctype>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <limits>
#include <mutex>
#include <sstream>

#include <Eigen/SVD>
#include <openvdb/openvdb.h>
#include <openvdb/io/Stream.h>
#include <openvdb/math/DDA.h>
#include <openvdb/math/Ray.h>
#include <openvdb/tools/Prune.h>
#include <tbb/blocked_range.h>
#include <tbb/parallel_for.h>

#include "rangequad/core/atomic_file.h"
#include "rangequad/core/error.h"

namespace rangequad {
namespace {

using openvdb::Coord;
using openvdb::FloatGrid;
using openvdb::FloatTree;
// Unregistered accessor: the tree never changes after loading, so no accessor needs to hear of changes.
using Accessor = openvdb::tree::ValueAccessor<const FloatTree, /*IsSafe=*/false>;
using IndexRay = openvdb::math::Ray<double>;
// Hierarchical walk from the root's children down to leaves and active tiles.
using LeafSpanWalker = openvdb::math::VolumeHDDA<FloatTree, IndexRay, FloatTree::RootNodeType::ChildNodeType::LEVEL>;

void initialize_openvdb() {
    static std::once_flag flag;
    std::call_once(flag, [] { openvdb::initialize(); });
}

std::string format_number(double v) {
    char buf[64];
    std::snprintf(buf, sizeof buf, "%g", v);
    return buf;
}

// "isovalue", "Iso_Value", "iso-level" -> "isovalue", "isovalue", "isolevel".
std::string normalized_key(const std::string& name) {
    std::string out;
    for (char c : name)
        if (c != '_' && c != '-' && c != ' ') out += static_cast<char>(std::tolower(static_cast<unsigned char>(c)));
    return out;
}

std::optional<double> metadata_number(const openvdb::Metadata& m) {
    if (auto* f = dynamic_cast<const openvdb::FloatMetadata*>(&m)) return f->value();
    if (auto* d = dynamic_cast<const openvdb::DoubleMetadata*>(&m)) return d->value();
    if (auto* i = dynamic_cast<const openvdb::Int32Metadata*>(&m)) return i->value();
    if (auto* l = dynamic_cast<const openvdb::Int64Metadata*>(&m)) return static_cast<double>(l->value());
    if (auto* s = dynamic_cast<const openvdb::StringMetadata*>(&m)) {
        try {
            size_t used = 0;
            const double v = std::stod(s->value(), &used);
            if (s->value().find_first_not_of(" \t", used) == std::string::npos) return v;
        } catch (const std::exception&) {
        }
    }
    return std::nullopt;
}

// The grid's (then the file's) iso metadata, with the key it was found under.
std::optional<std::pair<double, std::string>> find_iso_metadata(const openvdb::MetaMap& grid,
                                                               const openvdb::MetaMap& file) {
    static const char* const keys[] = {"isovalue", "iso", "isolevel"};
    for (const openvdb::MetaMap* map : {&grid, &file})
        for (auto it = map->beginMeta(); it != map->endMeta(); ++it) {
            const std::string key = normalized_key(it->first);
            if (std::find(std::begin(keys), std::end(keys), key) == std::end(keys)) continue;
            if (auto v = metadata_number(*it->second)) return std::make_pair(*v, it->first);
        }
    return std::nullopt;
}

// The "inside" metadata: Above, Below, or nullopt when absent. Throws on text it cannot read.
std::optional<InsideSide> find_inside_metadata(const openvdb::MetaMap& grid, const openvdb::MetaMap& file,
                                               const std::string& path) {
    for (const openvdb::MetaMap* map : {&grid, &file})
        for (auto it = map->beginMeta(); it != map->endMeta(); ++it) {
            const std::string key = normalized_key(it->first);
            if (key != "inside" && key != "insideside") continue;
            auto* s = dynamic_cast<const openvdb::StringMetadata*>(it->second.get());
            if (!s) continue;
            std::string text;
            for (char c : s->value()) text += static_cast<char>(std::tolower(static_cast<unsigned char>(c)));
            const bool above = text.find('>') != std::string::npos || text.find("above") != std::string::npos ||
                               text.find("greater") != std::string::npos;
            const bool below = text.find('<') != std::string::npos || text.find("below") != std::string::npos ||
                               text.find("less") != std::string::npos;
            if (above != below) return above ? InsideSide::Above : InsideSide::Below;
            throw InputError(path + ": metadata " + it->first + "='" + s->value() +
                             "' does not say which side is inside (expected e.g. 'value > isovalue' or "
                             "'value < isovalue'): pass --inside");
        }
    return std::nullopt;
}


class VdbSource final : public SceneSource {
public:
    VdbSource(const std::string& path, FloatGrid::ConstPtr grid, bool level_set, double iso, InsideSide inside,
              const std::string& iso_origin)
        : path_(path), grid_(std::move(grid)), level_set_(level_set), distance_scale_(level_set ? 1.0 : 0.0), iso_(iso),
          inside_(inside) {
        // index -> world: world = A * index + b (OpenVDB matrices act on row vectors: transpose).
        const openvdb::Mat4d m = grid_->transform().baseMap()->getAffineMap()->getMat4();
        for (int r = 0; r < 3; ++r)
            for (int c = 0; c < 3; ++c) index_to_world_(r, c) = m(c, r);
        translation_ = Vec3(m(3, 0), m(3, 1), m(3, 2));
        world_to_index_ = index_to_world_.inverse();
        gradient_to_world_ = world_to_index_.transpose();
        sign_ = inside_ == InsideSide::Above ? -1.0f : 1.0f;
        background_g_ = g(grid_->background());
        min_voxel_ = grid_->voxelSize().x();
        for (int i = 1; i < 3; ++i) min_voxel_ = std::min(min_voxel_, grid_->voxelSize()[i]);

        // Every value the interpolant can take at a voxel: the tree's values and, outside it, the background.
        openvdb::CoordBBox inside_box;
        double lo = std::numeric_limits<double>::infinity(), hi = -lo;
        double g_lo = background_g_, g_hi = background_g_;
        for (auto it = grid_->tree().cbeginValueAll(); it; ++it) {
            const float v = *it;
            if (it.isValueOn()) lo = std::min(lo, double(v)), hi = std::max(hi, double(v));
            const double gv = g(v);
            g_lo = std::min(g_lo, gv);
            g_hi = std::max(g_hi, gv);
            if (gv < 0) inside_box.expand(it.getBoundingBox());
        }
        if (!(lo <= hi)) lo = hi = grid_->background();
        if (!(g_lo < 0 && g_hi >= 0))
            throw InputError(path_ + ": grid '" + grid_->getName() + "': iso value " + format_number(iso_) + " (" +
                             iso_origin + ") is never crossed (the grid's values range from " + format_number(lo) +
                             " to " + format_number(hi) + ", background " + format_number(grid_->background()) +
                             ")");

        // Where the walk can find anything: the leaves and tiles, one more voxel each side; beyond: background.
        openvdb::CoordBBox tree_box;
        grid_->tree().evalLeafBoundingBox(tree_box);
        openvdb::CoordBBox active_box = grid_->evalActiveVoxelBoundingBox();
        for (auto it = grid_->tree().cbeginValueAll(); it; ++it)
            if (!it.isVoxelValue()) tree_box.expand(it.getBoundingBox());
        tree_box.expand(active_box);
        walk_min_ = Vec3(tree_box.min().x(), tree_box.min().y(), tree_box.min().z()) - Vec3::Constant(1.0);
        walk_max_ = Vec3(tree_box.max().x(), tree_box.max().y(), tree_box.max().z()) + Vec3::Constant(1.0);

        openvdb::CoordBBox bounds_box;
        if (level_set_) {
            bounds_box = active_box;
        } else if (background_g_ < 0) {
            bounds_box = tree_box;
            bounds_box.expand(1);
        } else {
            bounds_box = inside_box;
            bounds_box.expand(1);
        }
        for (int corner = 0; corner < 8; ++corner) {
            const Vec3 index((corner & 1) ? bounds_box.max().x() : bounds_box.min().x(),
                             (corner & 2) ? bounds_box.max().y() : bounds_box.min().y(),
                             (corner & 4) ? bounds_box.max().z() : bounds_box.min().z());
            bounds_.extend(to_world(index));
        }

        compute_cell_signs();

        std::ostringstream d;
        const openvdb::Vec3d vs = grid_->voxelSize();
        d << "vdb " << path_ << ": grid '" << grid_->getName() << "' (";
        if (level_set_)
            d << "level set";
        else
            d << "scalar, iso " << format_number(iso_) << " from " << iso_origin << ", inside "
              << (inside_ == InsideSide::Above ? "above" : "below");
        if (vs.x() == vs.y() && vs.y() == vs.z())
            d << ", voxel " << format_number(vs.x()) << ")";
        else
            d << ", voxel " << format_number(vs.x()) << " x " << format_number(vs.y()) << " x "
              << format_number(vs.z()) << ")";
        description_ = d.str();
    }

    void set_description(std::string d) { description_ = std::move(d); }
    Box3 bounds() const override { return bounds_; }
    std::string description() const override { return description_; }
    bool has_distance() const override { return distance_scale_ > 0; }
    // g times this is a signed distance in world units (within the narrow band); 0: g is no distance.
    void set_distance_scale(double scale) { distance_scale_ = scale; }
    double lipschitz_distance_scale() const;
    SourceQueryStats query_stats() const override {
        SourceQueryStats s;
        s.rays = rays_.load(std::memory_order_relaxed);
        return s;
    }

    void intersect_all(const Ray& ray, double t_min, double t_max, std::vector<RayHit>& hits) const override;
    double signed_distance(const Vec3& p) const override;
    Vec3 closest_point(const Vec3& p) const override;

private:
    // f with the solid on the negative side: g < 0 inside, g >= 0 outside (a zero counts as outside).
    double g(float value) const { return sign_ * (double(value) - iso_); }
    Vec3 to_world(const Vec3& index) const { return index_to_world_ * index + translation_; }
    Vec3 to_index(const Vec3& world) const { return world_to_index_ * (world - translation_); }

    void fetch_corners(Accessor& acc, const Coord& c, double v[2][2][2]) const;  // g at c + {0,1}^3
    double sample(Accessor& acc, const Vec3& x) const;                 // trilinear g at index point x
    Vec3 index_gradient(Accessor& acc, const Vec3& x) const;           // smoothed grad g, index space
    void walk(Accessor& acc, const Vec3& o, const Vec3& d, double ta, double tb, bool& negative,
              const Vec3& world_dir, std::vector<RayHit>& hits) const;
    RayHit make_hit(Accessor& acc, const Vec3& o, const Vec3& d, double t, bool entering,
                    const Vec3& world_dir) const;
    void build_surface_points() const;
    void compute_cell_signs();

    // For the 8^3 cells whose origin voxel lies in one leaf, bit n (the leaf offset of the origin) of `positive`
    // / `negative`: all 8 corner values of the cell are > 0 / < 0, so walk() has nothing to solve there when the
    // running sign is that sign.
    struct CellSigns {
        uint64_t positive[FloatTree::LeafNodeType::SIZE / 64];
        uint64_t negative[FloatTree::LeafNodeType::SIZE / 64];
    };

    std::string path_;
    FloatGrid::ConstPtr grid_;
    bool level_set_;
    double distance_scale_;
    double iso_;
    InsideSide inside_;
    float sign_;
    double background_g_;
    double min_voxel_;
    Mat3 index_to_world_, world_to_index_, gradient_to_world_;
    Vec3 translation_;
    Vec3 walk_min_, walk_max_;  // index box outside which the value is the background
    Box3 bounds_;
    std::string description_;
    mutable std::atomic<size_t> rays_{0};
    std::vector<CellSigns> cell_signs_;  // for every leaf; computed at load
    // Index into cell_signs_ as a tile (level 1: one leaf's extent) at each leaf origin; -1 elsewhere.
    openvdb::Int32Tree cell_signs_index_{-1};
    // Fallback of closest_point far from the surface, built on first use.
    mutable std::once_flag surface_points_once_;
    mutable std::vector<Vec3> surface_points_;
};

void VdbSource::fetch_corners(Accessor& acc, const Coord& c, double v[2][2][2]) const {
    constexpr int kLast = int(FloatTree::LeafNodeType::DIM) - 1;
    if ((c.x() & kLast) != kLast && (c.y() & kLast) != kLast && (c.z() & kLast) != kLast) {
        // All 8 corners in one leaf-sized block (7 cells in 8): one probe, direct reads.
        if (const auto* leaf = acc.probeConstLeaf(c)) {
            const openvdb::Index base = FloatTree::LeafNodeType::coordToOffset(c);
            constexpr openvdb::Index dx = 1u << (2 * FloatTree::LeafNodeType::LOG2DIM);
            constexpr openvdb::Index dy = 1u << FloatTree::LeafNodeType::LOG2DIM;
            for (int a = 0; a < 2; ++a)
                for (int b = 0; b < 2; ++b)
                    for (int e = 0; e < 2; ++e) v[a][b][e] = g(leaf->getValue(base + a * dx + b * dy + e));
            return;
        }
        const double tile = g(acc.getValue(c));  // a tile or the background: one value for the block
        for (int a = 0; a < 2; ++a)
            for (int b = 0; b < 2; ++b)
                for (int e = 0; e < 2; ++e) v[a][b][e] = tile;
        return;
    }
    for (int a = 0; a < 2; ++a)
        for (int b = 0; b < 2; ++b)
            for (int e = 0; e < 2; ++e) v[a][b][e] = g(acc.getValue(c.offsetBy(a, b, e)));
}

// Whether the 8 corner values of a cell are all > 0 or all < 0 (a zero corner is neither).
inline void corner_signs(const double (&v)[2][2][2], bool& all_positive, bool& all_negative) {
    all_positive = all_negative = true;
    for (int a = 0; a < 2; ++a)
        for (int b = 0; b < 2; ++b)
            for (int e = 0; e < 2; ++e) {
                all_negative &= v[a][b][e] < 0;
                all_positive &= v[a][b][e] > 0;
            }
}

void VdbSource::compute_cell_signs() {
    using Leaf = FloatTree::LeafNodeType;
    std::vector<const Leaf*> leaves;
    for (auto it = grid_->tree().cbeginLeaf(); it; ++it) leaves.push_back(&*it);
    std::vector<CellSigns> signs(leaves.size());
    tbb::parallel_for(tbb::blocked_range<size_t>(0, leaves.size()), [&](const tbb::blocked_range<size_t>& r) {
        Accessor acc(grid_->tree());
        for (size_t i = r.begin(); i < r.end(); ++i) {
            CellSigns& s = signs[i];
            std::fill(std::begin(s.positive), std::end(s.positive), 0);
            std::fill(std::begin(s.negative), std::end(s.negative), 0);
            for (openvdb::Index n = 0; n < Leaf::SIZE; ++n) {
                double v[2][2][2];
                fetch_corners(acc, leaves[i]->offsetToGlobalCoord(n), v);  // exactly what walk() reads
                bool all_negative, all_positive;
                corner_signs(v, all_positive, all_negative);
                if (all_positive) s.positive[n >> 6] |= uint64_t(1) << (n & 63);
                if (all_negative) s.negative[n >> 6] |= uint64_t(1) << (n & 63);
            }
        }
    });
    for (size_t i = 0; i < leaves.size(); ++i)
        cell_signs_index_.addTile(1, leaves[i]->origin(), int32_t(i), /*active=*/true);
    cell_signs_ = std::move(signs);
}

double VdbSource::sample(Accessor& acc, const Vec3& x) const {
    const Vec3 f = x.array().floor();
    const Coord c(int(f.x()), int(f.y()), int(f.z()));
    const Vec3 u = x - f;
    double v[2][2][2];
    fetch_corners(acc, c, v);
    double vx[2][2];
    for (int b = 0; b < 2; ++b)
        for (int e = 0; e < 2; ++e) vx[b][e] = v[0][b][e] + u.x() * (v[1][b][e] - v[0][b][e]);
    const double vy0 = vx[0][0] + u.y() * (vx[1][0] - vx[0][0]);
    const double vy1 = vx[0][1] + u.y() * (vx[1][1] - vx[0][1]);
    return vy0 + u.z() * (vy1 - vy0);
}

Vec3 VdbSource::index_gradient(Accessor& acc, const Vec3& x) const {
    // Central differences at the 8 voxels around x, trilinearly interpolated: continuous across cells and
    // second-order accurate, unlike the gradient of the trilinear interpolant itself.
    const Vec3 f = x.array().floor();
    const Coord c(int(f.x()), int(f.y()), int(f.z()));
    const Vec3 u = x - f;
    Vec3 grad = Vec3::Zero();
    for (int a = 0; a < 2; ++a)
        for (int b = 0; b < 2; ++b)
            for (int e = 0; e < 2; ++e) {
                const Coord q = c.offsetBy(a, b, e);
                const Vec3 cd(0.5 * (g(acc.getValue(q.offsetBy(1, 0, 0))) - g(acc.getValue(q.offsetBy(-1, 0, 0)))),
                              0.5 * (g(acc.getValue(q.offsetBy(0, 1, 0))) - g(acc.getValue(q.offsetBy(0, -1, 0)))),
                              0.5 * (g(acc.getValue(q.offsetBy(0, 0, 1))) - g(acc.getValue(q.offsetBy(0, 0, -1)))));
                const double w = (a ? u.x() : 1 - u.x()) * (b ? u.y() : 1 - u.y()) * (e ? u.z() : 1 - u.z());
                grad += w * cd;
            }
    return grad;
}

RayHit VdbSource::make_hit(Accessor& acc, const Vec3& o, const Vec3& d, double t, bool entering,
                           const Vec3& world_dir) const {
    RayHit hit;
    hit.t = t;
    Vec3 n = gradient_to_world_ * index_gradient(acc, o + t * d);
    const double len = n.norm();
    if (!(len > 0) || !std::isfinite(len)) {
        hit.normal = entering ? Vec3(-world_dir) : world_dir;
        return hit;
    }
    n /= len;
    const double along = n.dot(world_dir);
    // Grazing: the smoothed normal may disagree with the crossing the cubic found; mirror it so hits alternate.
    if ((entering && along > 0) || (!entering && along < 0)) n -= 2 * along * world_dir;
    hit.normal = n.normalized();
    return hit;
}

// Walks the cells (8 voxel centres at their corners) that [ta, tb] of the index ray o + t d crosses. In a
// cell the trilinear interpolant along the ray is a cubic in t; it is cut at its extrema into monotone pieces
// and the sign is compared at every piece's end. `negative` carries the sign from the previous piece, so a
// root exactly on a piece boundary is counted once.
void VdbSource::walk(Accessor& acc, const Vec3& o, const Vec3& d, double ta, double tb, bool& negative,
                     const Vec3& world_dir, std::vector<RayHit>& hits) const {
    if (!(tb > ta)) return;
    const double index_speed = d.norm();
    const double tolerance = 1e-6 / index_speed;  // 1e-6 voxel in t
    const Vec3 start = o + ta * d;
    int cell[3], step[3];
    for (int a = 0; a < 3; ++a) {
        cell[a] = int(std::floor(start[a]));
        step[a] = d[a] > 0 ? 1 : (d[a] < 0 ? -1 : 0);
    }
    auto boundary_time = [&](int a) {
        if (step[a] == 0) return std::numeric_limits<double>::infinity();
        return (double(cell[a] + (step[a] > 0 ? 1 : 0)) - o[a]) / d[a];
    };
    double t_next[3] = {boundary_time(0), boundary_time(1), boundary_time(2)};
    double t = ta;
    // The leaf-sized block of cells being crossed and its signs (null: no leaf there).
    constexpr int kBlockMask = ~(int(FloatTree::LeafNodeType::DIM) - 1);
    Coord block;
    bool have_block = false;
    const CellSigns* block_signs = nullptr;
    openvdb::tree::ValueAccessor<const openvdb::Int32Tree, /*IsSafe=*/false> signs_acc(cell_signs_index_);
    while (true) {
        int axis = 0;
        if (t_next[1] < t_next[axis]) axis = 1;
        if (t_next[2] < t_next[axis]) axis = 2;
        const double t_exit = std::min(t_next[axis], tb);
        bool skip = false;
        if (t_exit > t) {
            const Coord cell_block(cell[0] & kBlockMask, cell[1] & kBlockMask, cell[2] & kBlockMask);
            if (!have_block || cell_block != block) {
                have_block = true;
                block = cell_block;
                const int32_t index = signs_acc.getValue(block);
                block_signs = index >= 0 ? &cell_signs_[size_t(index)] : nullptr;
            }
            if (block_signs) {
                // The test below, precomputed: every corner has the running sign, nothing to solve.
                const openvdb::Index n = FloatTree::LeafNodeType::coordToOffset(Coord(cell[0], cell[1], cell[2]));
                const uint64_t* same = negative ? block_signs->negative : block_signs->positive;
                skip = (same[n >> 6] >> (n & 63)) & 1;
            }
        }
        if (t_exit > t && !skip) {
            const Coord c(cell[0], cell[1], cell[2]);
            double v[2][2][2];
            fetch_corners(acc, c, v);
            bool all_negative, all_positive;
            corner_signs(v, all_positive, all_negative);
            // A convex combination of same-signed corners keeps the sign: nothing in this cell.
            if (!((all_positive && !negative) || (all_negative && negative))) {
                // Cubic in s = t - t: weights (alpha + beta s) per axis, combined axis by axis.
                const Vec3 p = o + t * d - Vec3(cell[0], cell[1], cell[2]);
                double lx[2][2][2];  // [b][e][coefficient]: linear in s
                for (int b = 0; b < 2; ++b)
                    for (int e = 0; e < 2; ++e) {
                        lx[b][e][0] = v[0][b][e] * (1 - p.x()) + v[1][b][e] * p.x();
                        lx[b][e][1] = (v[1][b][e] - v[0][b][e]) * d.x();
                    }
                double qy[2][3];  // [e][coefficient]: quadratic in s
                for (int e = 0; e < 2; ++e) {
                    const double a0 = 1 - p.y(), b0 = -d.y(), a1 = p.y(), b1 = d.y();
                    qy[e][0] = lx[0][e][0] * a0 + lx[1][e][0] * a1;
                    qy[e][1] = lx[0][e][0] * b0 + lx[0][e][1] * a0 + lx[1][e][0] * b1 + lx[1][e][1] * a1;
                    qy[e][2] = lx[0][e][1] * b0 + lx[1][e][1] * b1;
                }
                const double a0 = 1 - p.z(), b0 = -d.z(), a1 = p.z(), b1 = d.z();
                const double k0 = qy[0][0] * a0 + qy[1][0] * a1;
                const double k1 = qy[0][0] * b0 + qy[0][1] * a0 + qy[1][0] * b1 + qy[1][1] * a1;
                const double k2 = qy[0][1] * b0 + qy[0][2] * a0 + qy[1][1] * b1 + qy[1][2] * a1;
                const double k3 = qy[0][2] * b0 + qy[1][2] * b1;
                auto cubic = [&](double s) { return ((k3 * s + k2) * s + k1) * s + k0; };
                const double length = t_exit - t;
                // Extrema: roots of 3 k3 s^2 + 2 k2 s + k1 inside (0, length).
                double cuts[4];
                int n_cuts = 0;
                const double qa = 3 * k3, qb = 2 * k2, qc = k1;
                auto add_cut = [&](double s) {
                    if (s > 0 && s < length) cuts[n_cuts++] = s;
                };
                if (std::abs(qa) > 1e-14 * (std::abs(qb) + std::abs(qc))) {
                    const double disc = qb * qb - 4 * qa * qc;
                    if (disc > 0) {
                        const double r = std::sqrt(disc);
                        const double q = -0.5 * (qb + (qb >= 0 ? r : -r));
                        add_cut(q / qa);
                        if (q != 0) add_cut(qc / q);
                    }
                } else if (qb != 0) {
                    add_cut(-qc / qb);
                }
                if (n_cuts == 2 && cuts[0] > cuts[1]) std::swap(cuts[0], cuts[1]);
                cuts[n_cuts++] = length;
                double s_prev = 0;
                for (int i = 0; i < n_cuts; ++i) {
                    const double s_end = cuts[i];
                    const bool end_negative = cubic(s_end) < 0;
                    if (end_negative != negative) {
                        // Bisection on signs only: robust whatever the values at the bracket ends are.
                        double lo = s_prev, hi = s_end;
                        while (hi - lo > tolerance) {
                            const double mid = 0.5 * (lo + hi);
                            if ((cubic(mid) < 0) == negative)
                                lo = mid;
                            else
                                hi = mid;
                        }
                        hits.push_back(make_hit(acc, o, d, t + 0.5 * (lo + hi), !negative, world_dir));
                        negative = end_negative;
                    }
                    s_prev = s_end;
                }
            }
        }
        if (t_exit >= tb) break;
        t = t_exit;
        cell[axis] += step[axis];
        t_next[axis] = boundary_time(axis);
    }
}

void VdbSource::intersect_all(const Ray& ray, double t_min, double t_max, std::vector<RayHit>& hits) const {
    hits.clear();
    rays_.fetch_add(1, std::memory_order_relaxed);
    if (!(t_max >= t_min)) return;
    // Index-space ray with the same parameter t as the world ray (d is not unit length).
    const Vec3 o = to_index(ray.origin);
    const Vec3 d = world_to_index_ * ray.direction;
    // Clip to the box outside which every value is the background (constant: no crossing).
    double t0 = t_min, t1 = t_max;
    for (int a = 0; a < 3; ++a) {
        if (d[a] == 0) {
            if (o[a] < walk_min_[a] || o[a] > walk_max_[a]) return;
            continue;
        }
        double ta = (walk_min_[a] - o[a]) / d[a], tb = (walk_max_[a] - o[a]) / d[a];
        if (ta > tb) std::swap(ta, tb);
        t0 = std::max(t0, ta);
        t1 = std::min(t1, tb);
    }
    if (!(t1 >= t0)) return;

    Accessor acc(grid_->tree());
    // Spans of t over leaves and active tiles, each grown by a cell (a cell reaches one voxel below a leaf).
    thread_local std::vector<IndexRay::TimeSpan> spans;
    IndexRay index_ray(openvdb::Vec3d(o.x(), o.y(), o.z()), openvdb::Vec3d(d.x(), d.y(), d.z()), t0, t1);
    LeafSpanWalker hdda;
    hdda.hits(index_ray, acc, spans);
    const double margin = std::sqrt(3.0) / d.norm();

    const Vec3 world_dir = ray.direction;
    double t = t0;
    bool negative = sample(acc, o + t0 * d) < 0;
    auto walk_gap_if_crossed = [&](double t_end) {
        // Between spans only background/tile values: one sign, unless the data is inconsistent.
        if ((sample(acc, o + t_end * d) < 0) != negative) walk(acc, o, d, t, t_end, negative, world_dir, hits);
        t = t_end;
    };
    for (size_t i = 0; i < spans.size(); ++i) {
        double a = std::max(t0, spans[i].t0 - margin), b = std::min(t1, spans[i].t1 + margin);
        while (i + 1 < spans.size() && spans[i + 1].t0 - margin <= b) b = std::min(t1, spans[++i].t1 + margin);
        if (a < t) a = t;
        if (!(b > a)) continue;
        if (a > t) walk_gap_if_crossed(a);
        walk(acc, o, d, a, b, negative, world_dir, hits);
        t = b;
    }
    if (t1 > t) walk_gap_if_crossed(t1);
}

// 1 / (the largest world-space gradient the trilinear interpolant of g can have): g times it is never more
// than the distance to its zero set, since g changes by at most that gradient times the distance travelled.
// Along each index axis the interpolant's derivative is a blend of the differences between neighbouring
// values on that axis, so their largest magnitude bounds it; the world gradient is the transpose of
// world_to_index times the index gradient. Differences are taken at every voxel of every leaf to both
// neighbours on each axis (the neighbours may be in other leaves, tiles or the background), and at the six
// face centres of every tile; a tile's inside is constant.
double VdbSource::lipschitz_distance_scale() const {
    Accessor acc(grid_->tree());
    double largest[3] = {0, 0, 0};
    auto take = [&](int axis, float a, float b) { largest[axis] = std::max(largest[axis], std::abs(double(a) - double(b))); };
    for (auto leaf = grid_->tree().cbeginLeaf(); leaf; ++leaf)
        for (auto it = leaf->cbeginValueAll(); it; ++it) {
            const Coord c = it.getCoord();
            for (int axis = 0; axis < 3; ++axis) {
                Coord d(0, 0, 0);
                d[axis] = 1;
                take(axis, *it, acc.getValue(c + d));
                take(axis, *it, acc.getValue(c - d));
            }
        }
    for (auto it = grid_->tree().cbeginValueAll(); it; ++it) {
        if (it.isVoxelValue()) continue;
        const openvdb::CoordBBox box = it.getBoundingBox();
        const Coord mid((box.min().x() + box.max().x()) / 2, (box.min().y() + box.max().y()) / 2,
                        (box.min().z() + box.max().z()) / 2);
        for (int axis = 0; axis < 3; ++axis) {
            Coord lo = mid, hi = mid;
            lo[axis] = box.min()[axis] - 1;
            hi[axis] = box.max()[axis] + 1;
            take(axis, *it, acc.getValue(lo));
            take(axis, *it, acc.getValue(hi));
        }
    }
    const double index_gradient = Vec3(largest[0], largest[1], largest[2]).norm();
    const double stretch = Eigen::JacobiSVD<Mat3>(world_to_index_).singularValues()[0];  // largest
    const double world_gradient = index_gradient * stretch;
    return world_gradient > 0 && std::isfinite(world_gradient) ? 1.0 / world_gradient : 0.0;
}

double VdbSource::signed_distance(const Vec3& p) const {
    if (!has_distance()) return SceneSource::signed_distance(p);
    Accessor acc(grid_->tree());
    return distance_scale_ * sample(acc, to_index(p));
}

void VdbSource::build_surface_points() const {
    // Voxels within ~one voxel of the surface, each projected by one Newton step.
    Accessor acc(grid_->tree());
    const double near = std::abs(background_g_) > 0 ? 0.87 * grid_->voxelSize().length() : 0;
    for (auto it = grid_->tree().cbeginValueOn(); it; ++it) {
        if (!it.isVoxelValue() || distance_scale_ * std::abs(g(*it)) > near) continue;
        const Coord c = it.getCoord();
        const Vec3 x(c.x(), c.y(), c.z());
        const Vec3 grad = gradient_to_world_ * index_gradient(acc, x);
        const double gg = grad.squaredNorm();
        Vec3 w = to_world(x);
        if (gg > 0) w -= g(*it) * grad / gg;
        surface_points_.push_back(w);
    }
}

Vec3 VdbSource::closest_point(const Vec3& p) const {
    if (!has_distance()) return SceneSource::closest_point(p);
    Accessor acc(grid_->tree());
    Vec3 q = p;
    double f = sample(acc, to_index(q));
    // Beyond (or at the edge of) the narrow band the gradient is zero or clamped: start from the nearest
    // surface voxel instead.
    if (std::abs(f) >= 0.9 * std::abs(background_g_)) {
        std::call_once(surface_points_once_, [this] { build_surface_points(); });
        double best = std::numeric_limits<double>::infinity();
        for (const Vec3& s : surface_points_) {
            const double d2 = (s - p).squaredNorm();
            if (d2 < best) best = d2, q = s;
        }
        f = sample(acc, to_index(q));
    }
    // Newton steps along the smoothed gradient, each halved until |f| drops (a full step can overshoot where
    // the gradient is small, as in a scalar grid's flat regions); stops when no halving helps.
    for (int iter = 0; iter < 32 && distance_scale_ * std::abs(f) > 1e-6 * min_voxel_; ++iter) {
        const Vec3 grad = gradient_to_world_ * index_gradient(acc, to_index(q));
        const double gg = grad.squaredNorm();
        if (!(gg > 0)) break;
        const Vec3 step = f * grad / gg;
        bool improved = false;
        for (double t = 1.0; t > 1e-3 && !improved; t *= 0.5) {
            const Vec3 next = q - t * step;
            const double fn = sample(acc, to_index(next));
            if (std::abs(fn) < std::abs(f)) q = next, f = fn, improved = true;
        }
        if (!improved) break;
    }
    return q;
}

// OpenVDB sizes a string (and a metadata value) by the length the file declares before reading it: a corrupt
// length made it allocate and zero 4 GB for a 10 KB file (fuzz finding). Walks what comes before the first
// tree, as io::Stream reads it, and refuses a length beyond the end of the file: the header, the file's
// metadata, then per grid its descriptor (names, three positions), compression flags, metadata and the name of
// its transform's type; a grid whose end position is known is skipped to the next. Files older than format
// 222 are left to OpenVDB.
void check_vdb_lengths(const std::string& path) {
    std::ifstream in(path, std::ios::binary);
    if (!in) throw IoError(path + ": cannot open the file");
    in.seekg(0, std::ios::end);
    const int64_t file_size = int64_t(in.tellg());
    in.seekg(0);
    auto truncated = [&] { return IoError(path + ": not a readable OpenVDB file (it ends before the data it declares)"); };
    auto read = [&](void* out, size_t bytes) {
        if (!in.read(static_cast<char*>(out), std::streamsize(bytes))) throw truncated();
    };
    auto u32 = [&] {
        uint32_t v = 0;
        read(&v, 4);  // OpenVDB writes host (little-endian) order
        return v;
    };
    auto skip = [&](uint64_t bytes, const std::string& what) {
        const int64_t left = file_size - int64_t(in.tellg());
        if (bytes > uint64_t(left))
            throw IoError(path + ": not a readable OpenVDB file (" + what + " declares " + std::to_string(bytes) +
                          " bytes, more than the " + std::to_string(left) + " left in the file: truncated or corrupt)");
        in.seekg(std::streamoff(bytes), std::ios::cur);
    };
    auto string = [&](const std::string& what) { skip(u32(), what); };
    auto metadata = [&](const std::string& owner) {
        const uint32_t count = u32();
        for (uint32_t i = 0; i < count; ++i) {
            string(owner + " metadata name");
            string(owner + " metadata type");
            skip(u32(), owner + " metadata value");
        }
    };
    int64_t magic = 0;
    read(&magic, 8);
    if (magic != 0x56444220) return;  // not a .vdb: OpenVDB says so
    const uint32_t version = u32();
    if (version < 222) return;
    skip(4 + 4 + 1 + 36, "the header");  // library version, hasGridOffsets, UUID
    metadata("the file's");
    const uint32_t grids = u32();
    for (uint32_t g = 0; g < grids; ++g) {
        const std::string grid = "grid " + std::to_string(g) + "'s";
        string(grid + " name");
        string(grid + " type");
        string(grid + " instance parent");
        int64_t positions[3];
        read(positions, sizeof positions);  // grid, block and end position (0 when written to a stream)
        u32();                              // compression flags
        metadata(grid);
        string(grid + " transform type");   // the transform's own data follows: fixed by its type
        const int64_t end = positions[2];
        if (!(end > int64_t(in.tellg()) && end <= file_size)) return;  // unknown extent: the rest is OpenVDB's
        in.seekg(end);
    }
}

std::string grid_list(const openvdb::GridPtrVec& grids) {
    std::string out;
    for (const auto& gptr : grids) {
        if (!out.empty()) out += ", ";
        out += gptr->valueType() + " '" + gptr->getName() + "'";
    }
    return out;
}

}  // namespace

std::unique_ptr<SceneSource> load_vdb_source(const std::string& path, const VdbSourceOptions& options) {
    initialize_openvdb();
    std::error_code ec;
    if (!std::filesystem::is_regular_file(path, ec)) {
        if (std::filesystem::exists(path, ec)) throw IoError(path + ": not a regular file");
        throw IoError(path + ": no such file");
    }
    // Read through a stream that throws at the end of the file: OpenVDB's reader trusts the counts in the file
    // and, past its end, would go on making nodes from failed reads until memory runs out (a 10 KB file with a
    // corrupt child count took all of it). Every grid is read (grids are small next to the memory a scene
    // needs); the one wanted is kept.
    check_vdb_lengths(path);
    openvdb::GridPtrVecPtr grids;
    openvdb::MetaMap::Ptr file_meta;
    try {
        std::ifstream in(path, std::ios::binary);
        if (!in) throw IoError(path + ": cannot open the file");
        in.exceptions(std::ios::failbit | std::ios::badbit | std::ios::eofbit);
        openvdb::io::Stream stream(in, /*delayLoad=*/false);
        grids = stream.getGrids();
        file_meta = stream.getMetadata();
    } catch (const Error&) {
        throw;
    } catch (const std::ios_base::failure&) {
        throw IoError(path + ": not a readable OpenVDB file (it ends before the data it declares)");
    } catch (const std::bad_alloc&) {
        throw InputError(path + ": not a readable OpenVDB file (it declares sizes too large to allocate)");
    } catch (const std::exception& e) {
        throw IoError(path + ": not a readable OpenVDB file (" + e.what() + ")");
    }
    if (!grids || !file_meta) throw IoError(path + ": not a readable OpenVDB file");

    openvdb::GridBase::Ptr chosen;
    if (!options.grid_name.empty()) {
        for (const auto& g : *grids)
            if (!chosen && g->getName() == options.grid_name) chosen = g;
        if (!chosen)
            throw InputError(path + ": no grid named '" + options.grid_name + "' (grids: " +
                             (grids->empty() ? std::string("none") : grid_list(*grids)) + ")");
        if (!chosen->isType<FloatGrid>())
            throw InputError(path + ": grid '" + options.grid_name + "' holds " + chosen->valueType() +
                             " values, not float");
    } else {
        for (const auto& g : *grids)
            if (!chosen && g->isType<FloatGrid>()) chosen = g;
        if (!chosen)
            throw InputError(path + ": no float grid (the file has" +
                             (grids->empty() ? std::string(" no grids") : ": " + grid_list(*grids)) + ")");
    }
    const std::string name = chosen->getName();
    if (!chosen->transform().isLinear())
        throw InputError(path + ": grid '" + name + "' has a non-linear (" + chosen->transform().mapType() +
                         ") transform, which is not supported");
    const FloatGrid::Ptr grid = openvdb::gridPtrCast<FloatGrid>(chosen);
    if (!grid) throw IoError(path + ": cannot read grid '" + name + "'");
    // The source inverts the transform: a (nearly) singular one made OpenVDB throw ArithmeticError from
    // inside the source's constructor (fuzz finding).
    try {
        const openvdb::Vec3d voxel = grid->voxelSize();
        (void)grid->transform().baseMap()->getAffineMap();
        for (int a = 0; a < 3; ++a)
            if (!(std::isfinite(voxel[a]) && voxel[a] > 0.0))
                throw InputError(path + ": grid '" + name + "': the voxel size must be positive and finite");
    } catch (const openvdb::Exception& e) {
        throw InputError(path + ": grid '" + name + "' has a singular transform (" + e.what() + ")");
    }
    grids.reset();  // the others

    const bool level_set = grid->getGridClass() == openvdb::GRID_LEVEL_SET;
    double iso = 0;
    std::string iso_origin = "default";
    if (options.iso) {
        iso = *options.iso;
        iso_origin = "options";
        if (!std::isfinite(iso)) throw InputError(path + ": iso value " + format_number(iso) + " is not finite");
    } else if (!level_set) {
        auto found = find_iso_metadata(*grid, *file_meta);
        if (!found) {
            double lo = std::numeric_limits<double>::infinity(), hi = -lo;
            for (auto it = grid->tree().cbeginValueOn(); it; ++it)
                lo = std::min(lo, double(*it)), hi = std::max(hi, double(*it));
            if (!(lo <= hi)) lo = hi = grid->background();
            throw InputError(path + ": grid '" + name + "' is not a level set and has no iso value: pass --iso "
                             "VALUE (the grid's values range from " + format_number(lo) + " to " +
                             format_number(hi) + ")");
        }
        iso = found->first;
        iso_origin = "metadata '" + found->second + "'";
    }
    InsideSide inside = options.inside;
    if (inside == InsideSide::Auto) {
        if (level_set) {
            inside = InsideSide::Below;
        } else {
            auto found = find_inside_metadata(*grid, *file_meta, path);
            inside = found ? *found : InsideSide::Above;
        }
    }
    auto source = std::make_unique<VdbSource>(path, grid, level_set, iso, inside, iso_origin);
    // A scalar grid's value is no distance, but over its steepest gradient it is a lower bound of one: enough
    // for inside tests, crossings and Newton projection onto the iso surface (voxel quads, the snap).
    if (!level_set) source->set_distance_scale(source->lipschitz_distance_scale());
    return source;
}

std::unique_ptr<SceneSource> make_scalar_grid_source(const ScalarGridBlocks& in, const std::string& name) {
    constexpr int kDim = ScalarGridBlocks::kBlockDim;
    static_assert(kDim == int(FloatTree::LeafNodeType::DIM), "blocks must be FloatTree leaves");
    if (!(in.voxel_size > 0) || !std::isfinite(in.voxel_size))
        throw InputError(name + ": make_scalar_grid_source: voxel size must be positive, got " +
                         format_number(in.voxel_size));
    if (!in.origin.allFinite() || !std::isfinite(in.background) || !std::isfinite(in.iso))
        throw InputError(name + ": make_scalar_grid_source: origin, background and iso must be finite");
    initialize_openvdb();
    auto aligned = [](const std::array<int32_t, 3>& o) { return o[0] % kDim == 0 && o[1] % kDim == 0 && o[2] % kDim == 0; };
    FloatGrid::Ptr grid = FloatGrid::create(in.background);
    openvdb::math::Transform::Ptr xform = openvdb::math::Transform::createLinearTransform(in.voxel_size);
    xform->postTranslate(openvdb::Vec3d(in.origin.x(), in.origin.y(), in.origin.z()));
    grid->setTransform(xform);
    grid->setName("in-memory");
    FloatTree& tree = grid->tree();
    for (const auto& t : in.tiles) {
        if (!aligned(t.origin) || !std::isfinite(t.value))
            throw InputError(name + ": make_scalar_grid_source: tile at " + std::to_string(t.origin[0]) + " " +
                             std::to_string(t.origin[1]) + " " + std::to_string(t.origin[2]) +
                             " is not block-aligned or not finite");
        tree.addTile(1, Coord(t.origin[0], t.origin[1], t.origin[2]), t.value, /*active=*/false);
    }
    for (const auto& b : in.blocks) {
        if (!aligned(b.origin) || b.values.size() != size_t(kDim * kDim * kDim))
            throw InputError(name + ": make_scalar_grid_source: block at " + std::to_string(b.origin[0]) + " " +
                             std::to_string(b.origin[1]) + " " + std::to_string(b.origin[2]) +
                             " is not block-aligned or does not hold " + std::to_string(kDim * kDim * kDim) +
                             " values");
        auto* leaf = tree.touchLeaf(Coord(b.origin[0], b.origin[1], b.origin[2]));
        for (openvdb::Index n = 0; n < openvdb::Index(b.values.size()); ++n) {
            if (!std::isfinite(b.values[n])) throw InputError(name + ": make_scalar_grid_source: a value is not finite");
            leaf->setValueOn(n, b.values[n]);  // leaf offset (x << 6) | (y << 3) | z, as documented
        }
    }
    openvdb::tools::prune(tree);  // constant blocks and tiles merge into larger tiles
    const InsideSide inside = in.inside == InsideSide::Below ? InsideSide::Below : InsideSide::Above;
    if (!(in.distance_scale >= 0) || !std::isfinite(in.distance_scale))
        throw InputError(name + ": make_scalar_grid_source: distance_scale must be finite and >= 0, got " +
                         format_number(in.distance_scale));
    auto source = std::make_unique<VdbSource>(name, grid, /*level_set=*/false, in.iso, inside, "the caller");
    source->set_distance_scale(in.distance_scale);
    if (!in.description.empty()) source->set_description(in.description);
    return source;
}

void write_level_set_vdb(const std::function<double(const Vec3&)>& signed_distance, const Box3& bounds,
                         double voxel_size, const std::string& path, const std::string& grid_name,
                         double half_width_voxels) {
    if (!(voxel_size > 0) || !std::isfinite(voxel_size))
        throw InputError("write_level_set_vdb: voxel_size must be positive, got " + format_number(voxel_size));
    if (!(half_width_voxels > 0) || !std::isfinite(half_width_voxels))
        throw InputError("write_level_set_vdb: half_width_voxels must be positive, got " +
                         format_number(half_width_voxels));
    if (bounds.isEmpty() || !bounds.min().allFinite() || !bounds.max().allFinite())
        throw InputError("write_level_set_vdb: the bounds are empty or not finite");
    if (!signed_distance) throw InputError("write_level_set_vdb: no signed distance function");
    initialize_openvdb();

    const double background = half_width_voxels * voxel_size;
    const int pad = int(std::ceil(half_width_voxels)) + 1;
    int lo[3], dim[3];
    double samples = 1;
    for (int a = 0; a < 3; ++a) {
        const double l = std::floor(bounds.min()[a] / voxel_size) - pad;
        const double h = std::ceil(bounds.max()[a] / voxel_size) + pad;
        samples *= h - l + 1;
        if (std::abs(l) > 1e9 || std::abs(h) > 1e9 || samples > double(1u << 31))
            throw InputError("write_level_set_vdb: " + format_number(samples) +
                             "+ samples: bounds too large for voxel size " + format_number(voxel_size));
        lo[a] = int(l);
        dim[a] = int(h - l) + 1;
    }
    const size_t slice = size_t(dim[0]) * dim[1];
    std::vector<float> values(slice * dim[2]);
    std::atomic<bool> nan{false};
    tbb::parallel_for(tbb::blocked_range<int>(0, dim[2]), [&](const tbb::blocked_range<int>& r) {
        for (int k = r.begin(); k < r.end(); ++k)
            for (int j = 0; j < dim[1]; ++j)
                for (int i = 0; i < dim[0]; ++i) {
                    const Vec3 p(double(lo[0] + i) * voxel_size, double(lo[1] + j) * voxel_size,
                                 double(lo[2] + k) * voxel_size);
                    const double d = signed_distance(p);
                    if (std::isnan(d)) nan = true;
                    values[size_t(k) * slice + size_t(j) * dim[0] + i] =
                        float(std::clamp(d, -background, background));
                }
    });
    if (nan) throw InputError("write_level_set_vdb: the signed distance function returned NaN");

    FloatGrid::Ptr grid = FloatGrid::create(float(background));
    grid->setTransform(openvdb::math::Transform::createLinearTransform(voxel_size));
    grid->setGridClass(openvdb::GRID_LEVEL_SET);
    grid->setName(grid_name);
    grid->setSaveFloatAsHalf(false);
    {
        FloatGrid::Accessor acc = grid->getAccessor();
        const float bg = float(background);
        for (int k = 0; k < dim[2]; ++k)
            for (int j = 0; j < dim[1]; ++j)
                for (int i = 0; i < dim[0]; ++i) {
                    const float d = values[size_t(k) * slice + size_t(j) * dim[0] + i];
                    const Coord c(lo[0] + i, lo[1] + j, lo[2] + k);
                    if (std::abs(d) < bg)
                        acc.setValue(c, d);
                    else if (d < 0)
                        acc.setValueOff(c, -bg);
                }
    }
    openvdb::tools::pruneLevelSet(grid->tree());  // inactive leaves -> +-background tiles

    write_file_atomically(path, [&](const std::string& temp) {
        try {
            openvdb::io::File out(temp);
            out.write(openvdb::GridCPtrVec{grid});
            out.close();
        } catch (const std::exception& e) {
            throw IoError(path + ": cannot write the level set (" + e.what() + ")");
        }
    });
}

}  // namespace rangequad
