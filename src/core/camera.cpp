#include "rangequad/core/camera.h"

#include <cmath>
#include <sstream>

#include "rangequad/core/error.h"

namespace rangequad {

const char* to_string(Projection p) { return p == Projection::Orthographic ? "orthographic" : "pinhole"; }
const char* to_string(DepthKind d) { return d == DepthKind::ZDepth ? "z_depth" : "ray_distance"; }

namespace {
// Direction in camera coordinates of the ray through (u, v), with z component 1 (pinhole).
Vec3 pinhole_direction(const Camera& c, double u, double v) { return Vec3((u - c.cx) / c.fx, (v - c.cy) / c.fy, 1.0); }
}  // namespace

Ray Camera::ray(double u, double v) const {
    Ray r;
    if (projection == Projection::Orthographic) {
        r.origin = transform_point(world_from_camera, Vec3((u - cx) * pixel_spacing, (v - cy) * pixel_spacing, 0.0));
        r.direction = forward().normalized();
    } else {
        r.origin = camera_origin();
        r.direction = transform_vector(world_from_camera, pinhole_direction(*this, u, v)).normalized();
    }
    return r;
}

Vec3 Camera::camera_point(double u, double v, double depth) const {
    if (projection == Projection::Orthographic)
        return Vec3((u - cx) * pixel_spacing, (v - cy) * pixel_spacing, depth);
    const Vec3 d = pinhole_direction(*this, u, v);
    if (depth_kind == DepthKind::ZDepth) return depth * d;
    return depth * d.normalized();
}

Vec3 Camera::world_point(double u, double v, double depth) const {
    return transform_point(world_from_camera, camera_point(u, v, depth));
}

double Camera::depth_from_ray_parameter(double u, double v, double t) const {
    if (projection == Projection::Orthographic || depth_kind == DepthKind::RayDistance) return t;
    return t / pinhole_direction(*this, u, v).norm();
}

bool Camera::project(const Vec3& world, double& u, double& v, double& depth) const {
    const Mat3 r = world_from_camera.topLeftCorner<3, 3>();
    const Vec3 p = r.transpose() * (world - camera_origin());
    if (projection == Projection::Orthographic) {
        u = p.x() / pixel_spacing + cx;
        v = p.y() / pixel_spacing + cy;
        depth = p.z();
        return true;
    }
    if (p.z() <= 0.0) return false;
    u = fx * p.x() / p.z() + cx;
    v = fy * p.y() / p.z() + cy;
    depth = depth_kind == DepthKind::ZDepth ? p.z() : p.norm();
    return true;
}

void Camera::validate(const std::string& where) const {
    auto fail = [&](const std::string& what) { throw InputError(where + ": " + what); };
    if (width <= 0 || height <= 0) {
        std::ostringstream s;
        s << "image size must be positive, got " << width << " x " << height;
        fail(s.str());
    }
    if (projection == Projection::Orthographic && !(pixel_spacing > 0.0 && std::isfinite(pixel_spacing)))
        fail("pixel_spacing must be positive, got " + std::to_string(pixel_spacing));
    if (projection == Projection::Pinhole && !(fx > 0.0 && fy > 0.0 && std::isfinite(fx) && std::isfinite(fy)))
        fail("focal lengths fx, fy must be positive");
    if (!std::isfinite(cx) || !std::isfinite(cy)) fail("the principal point cx, cy must be finite");
    if (!world_from_camera.allFinite()) fail("world_from_camera has non-finite entries");
    const Mat3 r = world_from_camera.topLeftCorner<3, 3>();
    if (!(r.transpose() * r).isApprox(Mat3::Identity(), 1e-4) || r.determinant() < 0.0)
        fail("world_from_camera must be a rigid motion (orthonormal rotation, determinant +1)");
    const Eigen::RowVector4d last = world_from_camera.row(3);
    if (!last.isApprox(Eigen::RowVector4d(0, 0, 0, 1), 1e-9)) fail("world_from_camera's last row must be 0 0 0 1");
}

}  // namespace rangequad
