// Triangle meshes as a scene source, ray-traced with Embree 3. The only file that includes Embree.
//
// Every hit along a ray: one rtcIntersect1 per query over the whole line through the (enlarged) bounds, with a
// context filter function that records each candidate hit and rejects it (valid[i] = 0), so traversal goes on
// to the end of the line (Embree's tutorials/next_hit pattern). The recorded hits are refined in double
// precision against the triangle's plane, sorted by (t, triangle), merged when closer than the merge
// tolerance (duplicated faces, shared edges and vertices of the robust traversal) and oriented by parity.
#include "rangequad/scene/mesh_source.h"

#include <embree3/rtcore.h>

#include <algorithm>
#include <array>
#include <atomic>
#include <cmath>
#include <limits>

#include "rangequad/core/error.h"
#include "rangequad/core/triangle_geometry.h"
#include "rangequad/io/mesh_io.h"

namespace rangequad {

namespace {

// One candidate hit as Embree reports it: the line parameter (relative to the caller's ray origin) and the
// triangle. The normal is looked up afterwards from the per-triangle table (the unit geometric normal
// computed in double by the right-hand rule), so the filter stays small.
struct RawHit {
    double t;
    uint32_t triangle;
};

// Embree hands the filter a pointer to `context`; it is the first member of a standard-layout struct, so
// the filter can recover the whole collector from it.
struct HitCollector {
    RTCIntersectContext context;
    std::vector<RawHit>* hits;
    double t_offset;  // line parameter of the Embree ray's origin
};
static_assert(std::is_standard_layout<HitCollector>::value, "HitCollector must be standard layout");

void record_and_reject(const RTCFilterFunctionNArguments* args) {
    auto* collector = reinterpret_cast<HitCollector*>(args->context);
    for (unsigned i = 0; i < args->N; ++i) {
        if (args->valid[i] != -1) continue;
        const float t = RTCRayN_tfar(args->ray, args->N, i);
        const unsigned triangle = RTCHitN_primID(args->hit, args->N, i);
        collector->hits->push_back({collector->t_offset + static_cast<double>(t), triangle});
        args->valid[i] = 0;  // reject: traversal continues and the ray's tfar is unchanged
    }
}


class EmbreeMeshSource;

struct ClosestPointQuery {
    const EmbreeMeshSource* source;
    Vec3 p;
    double best_squared = std::numeric_limits<double>::infinity();
    Vec3 best = Vec3::Zero();
    float radius_margin;
};

bool closest_point_callback(RTCPointQueryFunctionArguments* args);

class EmbreeMeshSource final : public SceneSource {
public:
    EmbreeMeshSource(TriangleMesh mesh, const MeshSourceOptions& options, std::string name)
        : mesh_(std::move(mesh)), options_(options), name_(std::move(name)) {
        const std::string where = name_ + ": make_mesh_source: ";
        if (mesh_.triangles.empty()) throw InputError(where + "the mesh has no triangles");
        if (!(options_.merge_tolerance >= 0) || !std::isfinite(options_.merge_tolerance))
            throw InputError(where + "merge_tolerance " + std::to_string(options_.merge_tolerance) +
                             " is not a finite value >= 0");
        const size_t nv = mesh_.vertices.size();
        for (size_t v = 0; v < nv; ++v)
            if (!mesh_.vertices[v].allFinite())
                throw InputError(where + "vertex " + std::to_string(v) + " has a coordinate that is not finite");
        normals_.resize(mesh_.triangles.size());
        for (size_t f = 0; f < mesh_.triangles.size(); ++f) {
            const auto& tri = mesh_.triangles[f];
            for (uint32_t v : tri)
                if (v >= nv)
                    throw InputError(where + "triangle " + std::to_string(f) + " has vertex index " +
                                     std::to_string(v) + ", out of range (the mesh has " + std::to_string(nv) +
                                     " vertices)");
            const Vec3 n = (mesh_.vertices[tri[1]] - mesh_.vertices[tri[0]])
                               .cross(mesh_.vertices[tri[2]] - mesh_.vertices[tri[0]]);
            const double len = n.norm();
            normals_[f] = len > 0 ? Vec3(n / len) : Vec3::Zero();  // zero: degenerate, its hits are ignored
            bounds_.extend(mesh_.vertices[tri[0]]).extend(mesh_.vertices[tri[1]]).extend(mesh_.vertices[tri[2]]);
        }
        diagonal_ = bounds_.diagonal().norm();
        merge_distance_ = options_.merge_tolerance * diagonal_;
        // Lines start and end outside the surface: the box is enlarged a little (also for flat meshes).
        const double pad = 1e-3 * diagonal_ + 1e-9 * bounds_.max().cwiseAbs().maxCoeff() + 1e-30;
        trace_box_ = Box3(bounds_.min() - Vec3::Constant(pad), bounds_.max() + Vec3::Constant(pad));
        build_scene();
    }

    ~EmbreeMeshSource() override {
        if (scene_) rtcReleaseScene(scene_);
        if (device_) rtcReleaseDevice(device_);
    }
    EmbreeMeshSource(const EmbreeMeshSource&) = delete;
    EmbreeMeshSource& operator=(const EmbreeMeshSource&) = delete;

    Box3 bounds() const override { return bounds_; }

    void intersect_all(const Ray& ray, double t_min, double t_max, std::vector<RayHit>& hits) const override {
        hits.clear();
        thread_local std::vector<RawHit> line_hits;
        size_t merged = 0;
        const bool paired = trace_line(ray, line_hits, merged);
        const Vec3& d = ray.direction;
        for (size_t k = 0; k < line_hits.size(); ++k) {
            const RawHit& h = line_hits[k];
            if (h.t < t_min || h.t > t_max) continue;
            Vec3 n = normals_[h.triangle];
            if (paired && !options_.trust_winding) {
                // Parity: the k-th crossing of the whole line enters the solid when k is even.
                const bool entering = (k % 2) == 0;
                const double s = n.dot(d);
                if (entering ? s > 0 : s < 0) n = -n;
            }
            hits.push_back({h.t, n});
        }
        StatStripe& stripe = stripes_[stripe_index()];
        stripe.rays.fetch_add(1, std::memory_order_relaxed);
        if (!paired) stripe.unpaired_rays.fetch_add(1, std::memory_order_relaxed);
        if (merged) stripe.merged_hits.fetch_add(merged, std::memory_order_relaxed);
    }

    bool has_distance() const override { return true; }

    Vec3 closest_point(const Vec3& p) const override {
        if (!p.allFinite()) throw InputError(name_ + ": closest_point: the point is not finite");
        RTC_ALIGN(16) RTCPointQuery query;
        query.x = static_cast<float>(p.x());
        query.y = static_cast<float>(p.y());
        query.z = static_cast<float>(p.z());
        query.time = 0.0f;
        query.radius = std::numeric_limits<float>::infinity();
        RTCPointQueryContext context;
        rtcInitPointQueryContext(&context);
        // The query point is p rounded to float: the radius keeps a margin for that rounding.
        ClosestPointQuery state{this, p, std::numeric_limits<double>::infinity(), Vec3::Zero(),
                                static_cast<float>(1e-6 * (diagonal_ + p.cwiseAbs().maxCoeff()))};
        rtcPointQuery(scene_, &query, &context, closest_point_callback, &state);
        if (!std::isfinite(state.best_squared)) {
            // Every triangle was culled (cannot happen with an infinite radius); answer by brute force.
            for (size_t f = 0; f < mesh_.triangles.size(); ++f) consider_triangle(state, static_cast<uint32_t>(f));
        }
        return state.best;
    }

    // Stopgap until generalized winding numbers arrive: |p - closest_point(p)| with the sign from a majority
    // vote of parity along the three axis-aligned lines through p (inside when the merged crossing count
    // before p is odd). Wrong for points near holes or non-manifold parts where the lines disagree badly.
    double signed_distance(const Vec3& p) const override {
        const double distance = (closest_point(p) - p).norm();
        thread_local std::vector<RawHit> line_hits;
        int inside_votes = 0;
        for (int axis = 0; axis < 3; ++axis) {
            Ray line;
            line.origin = p;
            line.direction = Vec3::Unit(axis);
            size_t merged = 0;
            trace_line(line, line_hits, merged);
            size_t before = 0;
            for (const RawHit& h : line_hits) before += h.t < 0 ? 1 : 0;
            inside_votes += (before % 2 == 1) ? 1 : 0;
        }
        return inside_votes >= 2 ? -distance : distance;
    }

    std::string description() const override {
        return "mesh " + name_ + ": " + std::to_string(mesh_.triangles.size()) + " triangles";
    }

    SourceQueryStats query_stats() const override {
        SourceQueryStats stats;
        for (const StatStripe& s : stripes_) {
            stats.rays += s.rays.load(std::memory_order_relaxed);
            stats.unpaired_rays += s.unpaired_rays.load(std::memory_order_relaxed);
            stats.merged_hits += s.merged_hits.load(std::memory_order_relaxed);
        }
        return stats;
    }

    // Used by the point-query callback.
    void consider_triangle(ClosestPointQuery& state, uint32_t f) const {
        const auto& tri = mesh_.triangles[f];
        const Vec3 q = closest_point_on_triangle(state.p, mesh_.vertices[tri[0]], mesh_.vertices[tri[1]],
                                                 mesh_.vertices[tri[2]]);
        const double d2 = (q - state.p).squaredNorm();
        if (d2 < state.best_squared) {
            state.best_squared = d2;
            state.best = q;
        }
    }

private:
    // Every crossing of the whole line through ray.origin along ray.direction, as line parameters of that
    // ray: sorted by (t, triangle), coincident ones merged (their count added to `merged`). Returns whether
    // the merged count is even (the crossings pair up into enter / leave).
    bool trace_line(const Ray& ray, std::vector<RawHit>& out, size_t& merged) const {
        out.clear();
        const Vec3& o = ray.origin;
        const Vec3& d = ray.direction;
        if (!o.allFinite() || !d.allFinite() || d.squaredNorm() == 0) return true;
        // Slab test of the line (all t) against the enlarged box.
        double t0 = -std::numeric_limits<double>::infinity(), t1 = std::numeric_limits<double>::infinity();
        for (int a = 0; a < 3; ++a) {
            if (d[a] == 0) {
                if (o[a] < trace_box_.min()[a] || o[a] > trace_box_.max()[a]) return true;
                continue;
            }
            double ta = (trace_box_.min()[a] - o[a]) / d[a], tb = (trace_box_.max()[a] - o[a]) / d[a];
            if (ta > tb) std::swap(ta, tb);
            t0 = std::max(t0, ta);
            t1 = std::min(t1, tb);
        }
        if (!(t0 <= t1)) return true;

        HitCollector collector;
        rtcInitIntersectContext(&collector.context);
        collector.context.filter = record_and_reject;
        collector.hits = &out;
        collector.t_offset = t0;
        RTCRayHit rayhit;
        const Vec3 start = o + t0 * d;
        rayhit.ray.org_x = static_cast<float>(start.x());
        rayhit.ray.org_y = static_cast<float>(start.y());
        rayhit.ray.org_z = static_cast<float>(start.z());
        rayhit.ray.dir_x = static_cast<float>(d.x());
        rayhit.ray.dir_y = static_cast<float>(d.y());
        rayhit.ray.dir_z = static_cast<float>(d.z());
        rayhit.ray.tnear = 0.0f;
        rayhit.ray.tfar = static_cast<float>((t1 - t0) * (1.0 + 1e-6));
        rayhit.ray.time = 0.0f;
        rayhit.ray.mask = 0xFFFFFFFFu;
        rayhit.ray.id = 0;
        rayhit.ray.flags = 0;
        rayhit.hit.geomID = RTC_INVALID_GEOMETRY_ID;
        rayhit.hit.primID = RTC_INVALID_GEOMETRY_ID;
        rayhit.hit.instID[0] = RTC_INVALID_GEOMETRY_ID;
        rtcIntersect1(scene_, &collector.context, &rayhit);

        // Refine t in double against the triangle's plane (Embree's float t differs between the triangles
        // of a shared edge by a few ulps; the planes through the edge meet the line at the same point).
        size_t kept = 0;
        for (const RawHit& h : out) {
            const Vec3& n = normals_[h.triangle];
            const double s = n.dot(d);
            if (s == 0) {
                if (n.squaredNorm() == 0) continue;  // degenerate triangle: no crossing of its own
                out[kept++] = h;
                continue;
            }
            const double t = n.dot(mesh_.vertices[mesh_.triangles[h.triangle][0]] - o) / s;
            out[kept++] = {std::abs(t - h.t) <= 1e-3 * diagonal_ ? t : h.t, h.triangle};
        }
        out.resize(kept);
        std::sort(out.begin(), out.end(), [](const RawHit& a, const RawHit& b) {
            return a.t < b.t || (a.t == b.t && a.triangle < b.triangle);
        });
        // Merge runs of hits within the tolerance of the run's first hit; the first (smallest t, then
        // smallest triangle) represents the run.
        size_t count = 0;
        for (size_t i = 0; i < out.size(); ++i) {
            if (count > 0 && out[i].t - out[count - 1].t <= merge_distance_) {
                ++merged;
                continue;
            }
            out[count++] = out[i];
        }
        out.resize(count);
        return count % 2 == 0;
    }

    void build_scene() {
        device_ = rtcNewDevice(nullptr);
        if (!device_)
            throw Error(name_ + ": make_mesh_source: cannot create the Embree device (error " +
                        std::to_string(static_cast<int>(rtcGetDeviceError(nullptr))) + ")");
        scene_ = rtcNewScene(device_);
        rtcSetSceneFlags(scene_, static_cast<RTCSceneFlags>(RTC_SCENE_FLAG_ROBUST |
                                                            RTC_SCENE_FLAG_CONTEXT_FILTER_FUNCTION));
        rtcSetSceneBuildQuality(scene_, RTC_BUILD_QUALITY_HIGH);
        RTCGeometry geometry = rtcNewGeometry(device_, RTC_GEOMETRY_TYPE_TRIANGLE);
        auto* vertices = static_cast<float*>(rtcSetNewGeometryBuffer(
            geometry, RTC_BUFFER_TYPE_VERTEX, 0, RTC_FORMAT_FLOAT3, 3 * sizeof(float), mesh_.vertices.size()));
        auto* indices = static_cast<unsigned*>(rtcSetNewGeometryBuffer(
            geometry, RTC_BUFFER_TYPE_INDEX, 0, RTC_FORMAT_UINT3, 3 * sizeof(unsigned), mesh_.triangles.size()));
        if (!vertices || !indices) {
            rtcReleaseGeometry(geometry);
            throw Error(name_ + ": make_mesh_source: Embree cannot allocate the mesh buffers");
        }
        for (size_t v = 0; v < mesh_.vertices.size(); ++v)
            for (int a = 0; a < 3; ++a) vertices[3 * v + a] = static_cast<float>(mesh_.vertices[v][a]);
        for (size_t f = 0; f < mesh_.triangles.size(); ++f)
            for (int a = 0; a < 3; ++a) indices[3 * f + a] = mesh_.triangles[f][a];
        rtcCommitGeometry(geometry);
        rtcAttachGeometry(scene_, geometry);
        rtcReleaseGeometry(geometry);
        rtcCommitScene(scene_);
        const RTCError error = rtcGetDeviceError(device_);
        if (error != RTC_ERROR_NONE)
            throw Error(name_ + ": make_mesh_source: Embree failed to build the scene (error " +
                        std::to_string(static_cast<int>(error)) + ")");
    }

    // Threads take stripes round-robin on first use, so up to kStripes threads never share a cache line.
    static size_t stripe_index() {
        static std::atomic<size_t> next_stripe{0};
        thread_local const size_t index = next_stripe.fetch_add(1, std::memory_order_relaxed) % kStripes;
        return index;
    }

    // Query counters, striped over cache lines so that concurrent callers rarely share one.
    struct alignas(64) StatStripe {
        std::atomic<size_t> rays{0};
        std::atomic<size_t> unpaired_rays{0};
        std::atomic<size_t> merged_hits{0};
    };
    static constexpr size_t kStripes = 16;

    TriangleMesh mesh_;
    MeshSourceOptions options_;
    std::string name_;
    std::vector<Vec3> normals_;
    Box3 bounds_;
    Box3 trace_box_;
    double diagonal_ = 0.0;
    double merge_distance_ = 0.0;
    RTCDevice device_ = nullptr;
    RTCScene scene_ = nullptr;
    mutable std::array<StatStripe, kStripes> stripes_;
};

bool closest_point_callback(RTCPointQueryFunctionArguments* args) {
    auto* state = static_cast<ClosestPointQuery*>(args->userPtr);
    const double before = state->best_squared;
    state->source->consider_triangle(*state, args->primID);
    if (state->best_squared < before) {
        // Shrink the search to the best distance so far (plus the float-rounding margin of the query point).
        args->query->radius = static_cast<float>(std::sqrt(state->best_squared)) * (1.0f + 1e-6f) +
                              state->radius_margin;
        return true;
    }
    return false;
}

}  // namespace

std::unique_ptr<SceneSource> make_mesh_source(TriangleMesh mesh, const MeshSourceOptions& options,
                                              const std::string& name) {
    return std::make_unique<EmbreeMeshSource>(std::move(mesh), options, name);
}

std::unique_ptr<SceneSource> load_mesh_source(const std::string& path, const MeshSourceOptions& options) {
    return make_mesh_source(read_triangle_mesh(path), options, path);
}

}  // namespace rangequad
