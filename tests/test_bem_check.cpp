// BEM readiness on meshes with known answers: the closed-form 1/r integral against independent quadrature,
// sphere and cube capacitances against their analytic values, a torus between rigorous bounds, solid angles
// of closed, cavity and broken components, element quality of regular and graded grids.
#include <gtest/gtest.h>

#include <chrono>
#include <cmath>

#include "poly_mesh_fixtures.h"
#include "rangequad/core/error.h"
#include "rangequad/quad/bem_check.h"
#include "rangequad/quad/mesh_check.h"
#include "rangequad/quad/single_layer_integral.h"

using namespace rangequad;
using namespace rangequad::test;

namespace {

// Integral of 1/|p - y| over triangle (a, b, c) for p in the triangle's plane, in polar coordinates about p:
// each edge seen from p contributes the integral over its angle of the distance to it (sign by orientation),
// by Simpson's rule on a smooth integrand.
double in_plane_reference(const Vec3& a, const Vec3& b, const Vec3& c, const Vec3& p) {
    const Vec3 n = (b - a).cross(c - a).normalized();
    const Vec3 v[3] = {a, b, c};
    double total = 0;
    for (int i = 0; i < 3; ++i) {
        const Vec3 e0 = v[i] - p, e1 = v[(i + 1) % 3] - p;
        // p on this edge's line (between its ends, or beyond): the sub-triangle has no area.
        if (std::abs(n.dot(e0.cross(e1))) <= 1e-12 * e0.norm() * e1.norm()) continue;
        const double angle = std::atan2(n.dot(e0.cross(e1)), e0.dot(e1));  // signed, about n
        const Vec3 x = e0.normalized(), y = n.cross(x);
        const int steps = 20000;
        double sum = 0;
        for (int k = 0; k <= steps; ++k) {
            const double t = angle * k / steps;
            const Vec3 dir = std::cos(t) * x + std::sin(t) * y;
            // Distance from p along dir to the line through e0, e1 (in the plane).
            const Vec3 edge = e1 - e0;
            const Vec3 m = dir.cross(edge);
            const double rho = e0.cross(edge).dot(n) / m.dot(n);
            sum += rho * (k == 0 || k == steps ? 1 : k % 2 ? 4 : 2);
        }
        total += sum * angle / steps / 3.0;
    }
    return total;
}

// Off the plane the integrand is smooth: 4^levels sub-triangles, 3-point rule each.
double off_plane_reference(const Vec3& a, const Vec3& b, const Vec3& c, const Vec3& p, int levels = 6) {
    if (levels == 0) {
        const double w = 0.5 * (b - a).cross(c - a).norm() / 3.0;
        const Vec3 v[3] = {a, b, c};
        double s = 0;
        for (int k = 0; k < 3; ++k) s += w / ((2.0 / 3.0) * v[k] + (1.0 / 6.0) * (v[(k + 1) % 3] + v[(k + 2) % 3]) - p).norm();
        return s;
    }
    const Vec3 ab = 0.5 * (a + b), bc = 0.5 * (b + c), ca = 0.5 * (c + a);
    return off_plane_reference(a, ab, ca, p, levels - 1) + off_plane_reference(ab, b, bc, p, levels - 1) +
           off_plane_reference(ca, bc, c, p, levels - 1) + off_plane_reference(ab, bc, ca, p, levels - 1);
}

BemReport bem_of(const PolyMesh& mesh, const BemCheckOptions& o = {}) { return check_bem(mesh, check_mesh(mesh), o); }

}  // namespace

TEST(BemCheck, ClosedFormTriangleIntegralMatchesQuadrature) {
    const Vec3 a(0.1, -0.2, 0.3), b(1.3, 0.1, 0.2), c(0.4, 0.9, 0.5);
    const Vec3 n = (b - a).cross(c - a).normalized();
    const Vec3 centroid = (a + b + c) / 3.0;
    // In the plane: centroid, a corner, an edge midpoint, outside beyond an edge, outside beyond a corner.
    for (const Vec3& p : {centroid, a, Vec3(0.5 * (b + c)), Vec3(0.5 * (a + b) - 0.3 * (c - 0.5 * (a + b))),
                          Vec3(a + 0.5 * (a - centroid))}) {
        const double exact = triangle_inverse_distance_integral(a, b, c, p);
        EXPECT_NEAR(exact, in_plane_reference(a, b, c, p), 1e-8 * std::abs(exact)) << p.transpose();
    }
    // Off the plane, near and far, above the inside and outside.
    for (const Vec3& p : {Vec3(centroid + 0.05 * n), Vec3(centroid - 0.3 * n), Vec3(b + 0.2 * n + 0.1 * (b - a)),
                          Vec3(centroid + 5.0 * n + Vec3(3, 1, 0))}) {
        const double exact = triangle_inverse_distance_integral(a, b, c, p);
        EXPECT_NEAR(exact, off_plane_reference(a, b, c, p), 2e-5 * exact) << p.transpose();
    }
    // Far away: the area over the distance.
    const Vec3 far = centroid + Vec3(300, -200, 100);
    EXPECT_NEAR(triangle_inverse_distance_integral(a, b, c, far) * (far - centroid).norm(),
                0.5 * (b - a).cross(c - a).norm(), 1e-5);
    // Winding does not matter; zero area gives zero.
    EXPECT_NEAR(triangle_inverse_distance_integral(a, c, b, centroid), triangle_inverse_distance_integral(a, b, c, centroid),
                1e-12);
    EXPECT_EQ(triangle_inverse_distance_integral(a, b, 0.5 * (a + b), centroid), 0.0);
}

TEST(BemCheck, SphereCapacitanceIsItsRadius) {
    const double radius = 1.3;
    const PolyMesh sphere = cube_sphere(18, radius, Vec3(0.2, -0.1, 0.4));  // 1944 quads
    const auto start = std::chrono::steady_clock::now();
    const BemReport b = bem_of(sphere);
    std::printf("sphere, %zu quads: capacitance %.6f (R = %.3f, error %+.3f%%) in %.2f s\n", sphere.face_count(),
                b.capacitance, radius, 100 * (b.capacitance / radius - 1),
                std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count());
    ASSERT_TRUE(b.capacitance_computed);
    EXPECT_NEAR(b.capacitance, radius, 0.01 * radius);
    EXPECT_EQ(b.reference_shape, "sphere");
    EXPECT_NEAR(b.reference_capacitance, radius, 1e-9);
    EXPECT_LT(std::abs(b.capacitance_relative_error), 0.01);
    ASSERT_EQ(b.solid_angles.size(), 1u);
    EXPECT_TRUE(b.solid_angles[0].ok);
    EXPECT_NEAR(b.solid_angles[0].over_4pi, 1.0, 1e-9);
    EXPECT_TRUE(b.solid_angle_ok);
    // Coarser meshes are further off: the discretisation converges towards R.
    const double coarse = collocation_capacitance(cube_sphere(6, radius));
    EXPECT_GT(std::abs(coarse - radius), std::abs(b.capacitance - radius));
}

TEST(BemCheck, CubeCapacitanceNearTheKnownValue) {
    // Grid lines graded towards the edges, where the charge density is singular.
    const PolyMesh cube = cube_grid(14, 2.0, Vec3(-1, 3, 0), 0.5);  // 1176 quads
    const BemReport b = bem_of(cube);
    const double reference = 0.66067813 * 2.0;
    std::printf("cube, %zu quads: capacitance %.6f (reference %.6f, error %+.3f%%)\n", cube.face_count(), b.capacitance,
                reference, 100 * (b.capacitance / reference - 1));
    EXPECT_NEAR(b.capacitance, reference, 0.015 * reference);
    EXPECT_EQ(b.reference_shape, "cube");
    EXPECT_NEAR(b.reference_capacitance, reference, 1e-9);
    EXPECT_TRUE(b.solid_angle_ok);
    // Uniform grid: still within 2%, and the same to the last bit without threads.
    const double uniform = collocation_capacitance(cube_grid(12));
    EXPECT_NEAR(uniform, 0.66067813, 0.02 * 0.66067813);
    BemCheckOptions serial;
    serial.threaded = false;
    EXPECT_EQ(collocation_capacitance(cube_grid(12), serial), uniform);
}

TEST(BemCheck, TorusBetweenRigorousBoundsAndConverging) {
    const double R = 1.0, r = 0.35;
    const BemReport b = bem_of(quad_torus(48, 20, R, r));
    const double fine = collocation_capacitance(quad_torus(72, 30, R, r));
    std::printf("torus: capacitance %.6f (960 quads), %.6f (2160 quads)\n", b.capacitance, fine);
    // Inside the ball of radius R + r (capacitance is monotone under inclusion) and above the volume radius
    // (Poincare-Szego).
    const double volume_radius = std::cbrt(3.0 / (4 * kFixturePi) * 2 * kFixturePi * kFixturePi * R * r * r);
    EXPECT_LT(b.capacitance, R + r);
    EXPECT_GT(b.capacitance, volume_radius);
    EXPECT_NEAR(b.capacitance, fine, 0.01 * fine);
    EXPECT_TRUE(b.reference_shape.empty());
    ASSERT_EQ(b.solid_angles.size(), 1u);
    EXPECT_NEAR(b.solid_angles[0].over_4pi, 1.0, 1e-9);
}

TEST(BemCheck, SolidAngleSeesCavitiesFlipsAndHoles) {
    BemCheckOptions no_solve;
    no_solve.capacitance = false;
    const PolyMesh outer = cube_grid(3, 3.0), inner = cube_grid(2, 1.0, Vec3(1, 1, 1));
    const BemReport hollow = bem_of(concatenate(outer, reversed(inner)), no_solve);
    ASSERT_EQ(hollow.solid_angles.size(), 2u);
    EXPECT_NEAR(hollow.solid_angles[0].over_4pi, 1.0, 1e-9);
    EXPECT_EQ(hollow.solid_angles[1].expected, -1);
    EXPECT_NEAR(hollow.solid_angles[1].over_4pi, -1.0, 1e-9);
    EXPECT_TRUE(hollow.solid_angle_ok);
    // The enclosed point is inside the outer cube and outside the cavity.
    const Vec3 p = hollow.solid_angles[0].point;
    EXPECT_TRUE((p.array() > 0).all() && (p.array() < 3).all());
    EXPECT_FALSE((p.array() > 1).all() && (p.array() < 2).all());

    const BemReport wrong = bem_of(concatenate(outer, inner), no_solve);
    EXPECT_FALSE(wrong.solid_angle_ok);
    EXPECT_NEAR(wrong.solid_angles[1].over_4pi, 1.0, 1e-9);

    // One flipped face: the faces no longer subtend a whole sphere.
    const BemReport flipped = bem_of(edited(cube_grid(3), -1, 4), no_solve);
    ASSERT_EQ(flipped.solid_angles.size(), 1u);
    EXPECT_FALSE(flipped.solid_angles[0].ok);
    EXPECT_GT(std::abs(flipped.solid_angles[0].over_4pi - 1.0), 1e-3);

    // An open component has no enclosed point to test.
    EXPECT_TRUE(bem_of(edited(cube_grid(3), 4), no_solve).solid_angles.empty());
}

TEST(BemCheck, ElementQualityOfRegularAndGradedGrids) {
    BemCheckOptions no_solve;
    no_solve.capacitance = false;
    const BemReport regular = bem_of(cube_grid(4), no_solve);
    EXPECT_NEAR(regular.aspect_ratio.max, 1.0, 1e-12);
    EXPECT_NEAR(regular.skew.max, 0.0, 1e-9);
    EXPECT_NEAR(regular.size_gradation.max, 1.0, 1e-12);
    EXPECT_EQ(regular.size_gradation.count, 12u * 16u);

    const BemReport graded = bem_of(cube_grid(8, 1.0, Vec3::Zero(), 1.0), no_solve);
    EXPECT_GT(graded.size_gradation.max, 1.2);
    EXPECT_GT(graded.aspect_ratio.max, 1.5);
    EXPECT_NEAR(graded.skew.max, 0.0, 1e-9);  // still rectangles

    // A rhombus: equal sides, 60 and 120 degree corners: skew (120 - 90) / 90.
    PolyMesh rhombus;
    rhombus.positions = {Vec3(0, 0, 0), Vec3(1, 0, 0), Vec3(1.5, std::sqrt(0.75), 0), Vec3(0.5, std::sqrt(0.75), 0)};
    rhombus.add_face({0, 1, 2, 3});
    const BemReport r = bem_of(rhombus, no_solve);
    EXPECT_NEAR(r.skew.max, 1.0 / 3.0, 1e-9);
    EXPECT_NEAR(r.aspect_ratio.max, 1.0, 1e-12);
}

TEST(BemCheck, LargeMeshSkipsTheDenseSolveWithANote) {
    BemCheckOptions o;
    o.max_capacitance_faces = 100;
    const BemReport b = bem_of(cube_grid(5), o);
    EXPECT_FALSE(b.capacitance_computed);
    EXPECT_NE(b.capacitance_note.find("150 faces"), std::string::npos) << b.capacitance_note;
    o.near_field_diameters = -1;
    EXPECT_THROW(bem_of(cube_grid(2), o), InputError);
    const PolyMesh two = concatenate(cube_grid(1), cube_grid(1, 1.0, Vec3(3, 0, 0)));
    EXPECT_THROW(check_bem(two, check_mesh(cube_grid(1))), InputError);  // a report of another mesh
}
