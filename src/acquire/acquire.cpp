#include "rangequad/acquire/acquire.h"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <sstream>

#include <tbb/blocked_range.h>
#include <tbb/parallel_for.h>

#include "rangequad/core/error.h"

namespace rangequad {
namespace {

constexpr double kPi = 3.14159265358979323846;

std::string direction_label(const Vec3& d) {
    std::ostringstream s;
    s.precision(3);
    s << "(" << d.x() << "," << d.y() << "," << d.z() << ")";
    return s.str();
}

void validate(const AcquisitionOptions& o) {
    if (o.views < 1 || o.views > 10000) throw InputError("views must be between 1 and 10000, got " + std::to_string(o.views));
    if (o.resolution < 2 || o.resolution > 16384)
        throw InputError("resolution must be between 2 and 16384, got " + std::to_string(o.resolution));
    if (!(o.margin >= 0.0 && o.margin <= 10.0)) throw InputError("margin must be between 0 and 10, got " + std::to_string(o.margin));
    if (o.max_hits_per_pixel < 0) throw InputError("max_hits_per_pixel must not be negative");
}

// The hits of one image row, before they are packed into the view.
struct RowHits {
    std::vector<uint32_t> count;  // per pixel
    std::vector<float> depth;
    std::vector<Vec3f> normal;
    size_t dropped = 0;
    size_t unpaired = 0;
};

}  // namespace

std::vector<Vec3> view_directions(int count) {
    std::vector<Vec3> dirs;
    if (count == 26) {
        // Faces first, then edges, then corners, each in lexicographic order.
        for (int kind = 1; kind <= 3; ++kind)
            for (int x = -1; x <= 1; ++x)
                for (int y = -1; y <= 1; ++y)
                    for (int z = -1; z <= 1; ++z)
                        if (std::abs(x) + std::abs(y) + std::abs(z) == kind) dirs.push_back(Vec3(x, y, z).normalized());
        return dirs;
    }
    // Fibonacci lattice: near-uniform, deterministic.
    const double golden = kPi * (3.0 - std::sqrt(5.0));
    for (int i = 0; i < count; ++i) {
        const double z = count == 1 ? 1.0 : 1.0 - 2.0 * (i + 0.5) / count;
        const double r = std::sqrt(std::max(0.0, 1.0 - z * z));
        dirs.push_back(Vec3(r * std::cos(golden * i), r * std::sin(golden * i), z));
    }
    return dirs;
}

Camera orthographic_view_camera(const Box3& bounds, const Vec3& direction, const AcquisitionOptions& options) {
    const Vec3 d = direction.normalized();
    // Image "up" follows world +z where it can (so previews look upright), else world +y.
    const Vec3 up = std::abs(d.z()) < 0.9 ? Vec3::UnitZ() : Vec3::UnitY();
    const Vec3 x = d.cross(up).normalized();
    const Vec3 y = d.cross(x);  // camera +y points down the image

    const double longest = bounds.sizes().maxCoeff();
    const double spacing = longest * (1.0 + 2.0 * options.margin) / (options.resolution - 1);
    const double pad = longest * options.margin;
    // Extent of the bounds in the image plane and along the view.
    double lo[3] = {1e300, 1e300, 1e300}, hi[3] = {-1e300, -1e300, -1e300};
    const Vec3 axes[3] = {x, y, d};
    for (int c = 0; c < 8; ++c) {
        const Vec3 p = bounds.corner(Box3::CornerType(c));
        for (int a = 0; a < 3; ++a) lo[a] = std::min(lo[a], axes[a].dot(p)), hi[a] = std::max(hi[a], axes[a].dot(p));
    }
    Camera cam;
    cam.projection = Projection::Orthographic;
    cam.depth_kind = DepthKind::ZDepth;
    cam.pixel_spacing = spacing;
    cam.width = int(std::ceil((hi[0] - lo[0] + 2 * pad) / spacing)) + 1;
    cam.height = int(std::ceil((hi[1] - lo[1] + 2 * pad) / spacing)) + 1;
    cam.cx = 0.5 * (cam.width - 1);
    cam.cy = 0.5 * (cam.height - 1);
    // The camera plane sits in front of the bounds; pixel (cx, cy) looks through the centre of the image box.
    const Vec3 origin = x * (0.5 * (lo[0] + hi[0])) + y * (0.5 * (lo[1] + hi[1])) + d * (lo[2] - pad);
    cam.world_from_camera.setIdentity();
    cam.world_from_camera.block<3, 1>(0, 0) = x;
    cam.world_from_camera.block<3, 1>(0, 1) = y;
    cam.world_from_camera.block<3, 1>(0, 2) = d;
    cam.world_from_camera.block<3, 1>(0, 3) = origin;
    return cam;
}

RangeImageSet acquire_range_images(const SceneSource& source, const AcquisitionOptions& options,
                                   AcquisitionReport* report) {
    validate(options);
    const auto start = std::chrono::steady_clock::now();
    const Box3 bounds = options.frame.isEmpty() ? source.bounds() : options.frame;
    if (bounds.isEmpty() || !bounds.min().allFinite() || !bounds.max().allFinite() || !(bounds.sizes().maxCoeff() > 0.0))
        throw InputError(source.description() + ": the scene's bounds are empty or unbounded: nothing to render");

    RangeImageSet set;
    set.source = source.description();
    AcquisitionReport rep;
    const std::vector<Vec3> dirs = view_directions(options.views);
    for (size_t vi = 0; vi < dirs.size(); ++vi) {
        const Camera cam = orthographic_view_camera(bounds, dirs[vi], options);
        // Rays run from the camera plane through the whole bounds.
        const double t_far = (bounds.diagonal().norm() + 4.0 * options.margin * bounds.sizes().maxCoeff()) * 1.01;
        std::vector<RowHits> rows(size_t(cam.height));
        tbb::parallel_for(tbb::blocked_range<int>(0, cam.height), [&](const tbb::blocked_range<int>& range) {
            std::vector<RayHit> hits;
            for (int v = range.begin(); v != range.end(); ++v) {
                RowHits& row = rows[size_t(v)];
                row.count.assign(size_t(cam.width), 0);
                for (int u = 0; u < cam.width; ++u) {
                    const Ray ray = cam.ray(u, v);
                    source.intersect_all(ray, 0.0, t_far, hits);
                    size_t keep = hits.size();
                    if (options.max_hits_per_pixel > 0 && keep > size_t(options.max_hits_per_pixel)) {
                        row.dropped += keep - size_t(options.max_hits_per_pixel);
                        keep = size_t(options.max_hits_per_pixel);
                    }
                    // A closed solid seen from outside: hits alternate entering and leaving, starting with entering.
                    bool paired = hits.size() % 2 == 0;
                    for (size_t k = 0; k < hits.size() && paired; ++k)
                        paired = (hits[k].normal.dot(ray.direction) < 0.0) == (k % 2 == 0);
                    row.unpaired += !paired;
                    row.count[size_t(u)] = uint32_t(keep);
                    for (size_t k = 0; k < keep; ++k) {
                        row.depth.push_back(float(cam.depth_from_ray_parameter(u, v, hits[k].t)));
                        row.normal.push_back(hits[k].normal.cast<float>());
                    }
                }
            }
        });
        // Pack rows in order: the layout is independent of how the rows were scheduled.
        RangeView view;
        view.camera = cam;
        view.view_index = int(vi);
        view.name = "view " + std::to_string(vi) + " " + direction_label(dirs[vi]);
        view.sample_offset.resize(size_t(cam.width) * size_t(cam.height) + 1, 0);
        size_t total = 0;
        for (const auto& r : rows) total += r.depth.size();
        view.depth.reserve(total);
        view.normal.reserve(total);
        size_t p = 0;
        uint32_t offset = 0;
        for (const auto& r : rows) {
            for (uint32_t c : r.count) {
                view.sample_offset[p++] = offset;
                offset += c;
            }
            view.depth.insert(view.depth.end(), r.depth.begin(), r.depth.end());
            view.normal.insert(view.normal.end(), r.normal.begin(), r.normal.end());
            rep.dropped_hits += r.dropped;
            rep.unpaired_rays += r.unpaired;
        }
        view.sample_offset[p] = offset;
        rep.rays += size_t(cam.width) * size_t(cam.height);
        rep.hits += view.depth.size();
        rep.pixel_spacing = cam.pixel_spacing;
        set.views.push_back(std::move(view));
        if (options.progress) options.progress(int(vi) + 1, int(dirs.size()));
    }
    rep.seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
    if (report) *report = rep;
    return set;
}

void apply_acquisition_settings(const SceneAcquisitionSettings& settings, AcquisitionOptions& options) {
    if (settings.views) options.views = *settings.views;
    if (settings.resolution) options.resolution = *settings.resolution;
    if (settings.margin) options.margin = *settings.margin;
}

double estimate_surface_area(const RangeImageSet& set) {
    double sum = 0.0;
    int views = 0;
    for (const RangeView& v : set.views) {
        if (v.camera.projection != Projection::Orthographic) continue;
        sum += double(v.sample_count()) * v.camera.pixel_spacing * v.camera.pixel_spacing;
        ++views;
    }
    return views ? 2.0 * sum / views : 0.0;
}

int resolution_for_pixel_spacing(const Box3& bounds, double spacing, double margin) {
    if (!(spacing > 0.0) || bounds.isEmpty()) return 2;
    const double across = bounds.sizes().maxCoeff() * (1.0 + 2.0 * margin) / spacing + 1.0;
    return int(std::min(1e9, std::max(2.0, std::ceil(across))));
}

QuadResolution resolution_for_quads(const SceneSource& source, const AcquisitionOptions& options, double quad_size,
                                    double quads, double pixels_per_quad) {
    if (!(quad_size > 0.0) && !(quads > 0.0))
        throw InputError("resolution_for_quads: give a positive quad_size or quads");
    if (!(pixels_per_quad > 0.0)) throw InputError("resolution_for_quads: pixels_per_quad must be positive");
    AcquisitionOptions probe = options;
    probe.resolution = 64;
    probe.progress = nullptr;
    QuadResolution r;
    r.area = estimate_surface_area(acquire_range_images(source, probe));
    r.quad_size = quad_size > 0.0 ? quad_size : std::sqrt(r.area / quads);
    r.resolution = resolution_for_quad_edge(source.bounds(), options.margin, r.quad_size, pixels_per_quad);
    return r;
}

int resolution_for_quad_edge(const Box3& bounds, double margin, double quad_size, double pixels_per_quad) {
    return std::clamp(resolution_for_pixel_spacing(bounds, quad_size / pixels_per_quad, margin), 32, 512);
}

double expected_sample_count(const Box3& bounds, double margin, int views, int resolution, double area) {
    if (bounds.isEmpty() || resolution < 2) return 0.0;
    const double spacing = bounds.sizes().maxCoeff() * (1.0 + 2.0 * margin) / (resolution - 1);  // as the cameras
    return spacing > 0.0 ? double(views) * area / (2.0 * spacing * spacing) : 0.0;
}

}  // namespace rangequad
