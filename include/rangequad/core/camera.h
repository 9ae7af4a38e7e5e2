#pragma once
// The camera model of a range image. Every projection between 3D and a range image's pixels goes through
// here, so rendered (orthographic) views and captured (pinhole) scans are handled alike.
//
// Axes follow OpenCV: camera +x right, +y down, +z forward (into the scene). Pixel (u, v): u is the column
// from the left, v the row from the top, the pixel centre at integer (u, v).
//   Orthographic: camera point = ((u - cx) * pixel_spacing, (v - cy) * pixel_spacing, z)
//   Pinhole:      camera point = z * ((u - cx) / fx, (v - cy) / fy, 1)
// where z is the depth along +z (DepthKind::ZDepth), or is derived from the distance along the pixel's ray
// (DepthKind::RayDistance). world point = world_from_camera * camera point; world_from_camera is rigid.
#include <string>

#include "rangequad/core/geometry.h"

namespace rangequad {

enum class Projection { Orthographic, Pinhole };
enum class DepthKind { ZDepth, RayDistance };

const char* to_string(Projection p);
const char* to_string(DepthKind d);

struct Camera {
    Projection projection = Projection::Orthographic;
    DepthKind depth_kind = DepthKind::ZDepth;
    int width = 0;
    int height = 0;
    double pixel_spacing = 1.0;  // orthographic only: scene units between pixel centres
    double fx = 1.0, fy = 1.0;   // pinhole only: focal lengths in pixels
    double cx = 0.0, cy = 0.0;   // principal point (both kinds), in pixels
    Mat4 world_from_camera = Mat4::Identity();

    // The ray through pixel position (u, v), in world coordinates, unit direction. Orthographic rays start on
    // the camera plane z = 0, pinhole rays at the centre of projection; for both, with DepthKind::RayDistance
    // the stored depth is the ray parameter, and with ZDepth the ray parameter is depth / ray_z_per_unit_t.
    Ray ray(double u, double v) const;

    // The 3D point of a depth sample at pixel position (u, v), in camera / world coordinates.
    Vec3 camera_point(double u, double v, double depth) const;
    Vec3 world_point(double u, double v, double depth) const;

    // The stored depth of the point at ray parameter t along ray(u, v).
    double depth_from_ray_parameter(double u, double v, double t) const;

    // Projects a world point into pixel coordinates and depth (of this camera's DepthKind). Returns false for
    // points behind a pinhole camera.
    bool project(const Vec3& world, double& u, double& v, double& depth) const;

    // The world direction of +z (the viewing direction of an orthographic camera).
    Vec3 forward() const { return world_from_camera.block<3, 1>(0, 2); }
    Vec3 camera_origin() const { return world_from_camera.block<3, 1>(0, 3); }

    // Throws InputError (naming `where`) if the camera is not usable: non-positive size, spacing or focal
    // length, a world_from_camera that is not rigid.
    void validate(const std::string& where) const;
};

}  // namespace rangequad
