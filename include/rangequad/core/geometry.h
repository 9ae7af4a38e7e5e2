#pragma once
// Small geometric vocabulary shared by every stage.
#include <algorithm>
#include <cmath>

#include <Eigen/Core>
#include <Eigen/Geometry>

namespace rangequad {

using Vec3 = Eigen::Vector3d;
using Vec3f = Eigen::Vector3f;
using Mat3 = Eigen::Matrix3d;
using Mat4 = Eigen::Matrix4d;

// Axis-aligned box; empty when min > max on some axis.
using Box3 = Eigen::AlignedBox3d;

// A ray origin + t * direction. `direction` is unit length wherever a Ray is produced by this library,
// so t is a distance in scene units.
struct Ray {
    Vec3 origin = Vec3::Zero();
    Vec3 direction = Vec3::UnitZ();
    Vec3 at(double t) const { return origin + t * direction; }
};

// Applies a 4x4 affine transform to a point / a direction.
inline Vec3 transform_point(const Mat4& m, const Vec3& p) {
    return m.topLeftCorner<3, 3>() * p + m.topRightCorner<3, 1>();
}
inline Vec3 transform_vector(const Mat4& m, const Vec3& v) { return m.topLeftCorner<3, 3>() * v; }

// The angle between two vectors in degrees, in [0, 180]; 0 when either is zero.
inline double vector_angle_deg(const Vec3& a, const Vec3& b) {
    const double denom = a.norm() * b.norm();
    if (!(denom > 0.0)) return 0.0;
    return std::acos(std::clamp(a.dot(b) / denom, -1.0, 1.0)) * (180.0 / 3.14159265358979323846);
}

}  // namespace rangequad
