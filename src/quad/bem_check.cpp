#include "rangequad/quad/bem_check.h"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <limits>
#include <numeric>

#include <Eigen/Dense>
#include <tbb/blocked_range.h>
#include <tbb/parallel_for.h>

#include "rangequad/core/error.h"
#include "rangequad/core/poly_mesh_geometry.h"
#include "rangequad/core/poly_mesh_topology.h"
#include "rangequad/quad/single_layer_integral.h"

namespace rangequad {

namespace {

// Capacitance of the unit cube in units of 4 pi epsilon_0 (Hwang, Mascagni, Won 2010: 0.66067813).
constexpr double kUnitCubeCapacitance = 0.66067813;

double seconds_since(std::chrono::steady_clock::time_point start) {
    return std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
}

// Distance along the ray origin + t dir (t > min_t) to triangle (a, b, c) (Moeller-Trumbore), or +infinity.
double ray_triangle(const Vec3& origin, const Vec3& dir, const Vec3& a, const Vec3& b, const Vec3& c, double min_t) {
    const Vec3 e1 = b - a, e2 = c - a;
    const Vec3 pv = dir.cross(e2);
    const double det = e1.dot(pv);
    if (std::abs(det) < 1e-300) return std::numeric_limits<double>::infinity();
    const double inv = 1.0 / det;
    const Vec3 tv = origin - a;
    const double u = tv.dot(pv) * inv;
    if (u < 0 || u > 1) return std::numeric_limits<double>::infinity();
    const Vec3 qv = tv.cross(e1);
    const double v = dir.dot(qv) * inv;
    if (v < 0 || u + v > 1) return std::numeric_limits<double>::infinity();
    const double t = e2.dot(qv) * inv;
    return t > min_t ? t : std::numeric_limits<double>::infinity();
}

// Nearest hit of the ray from face f's centroid along `dir` on the other faces of the list.
double nearest_hit(const PolyMesh& mesh, const std::vector<uint32_t>& faces, uint32_t f, const Vec3& origin,
                   const Vec3& dir, double min_t) {
    double best = std::numeric_limits<double>::infinity();
    for (uint32_t g : faces) {
        if (g == f) continue;
        for_each_fan_triangle(mesh, g, [&](const Vec3& c, const Vec3& a, const Vec3& b) {
            best = std::min(best, ray_triangle(origin, dir, c, a, b, min_t));
        });
    }
    return best;
}

// (a): a point enclosed by the component, halfway from a face to the next surface along its normal, on the
// side where the winding number is larger in magnitude (the faces' winding jumps by exactly 1 across a face,
// so a closed component gives {1, 0} for outward faces, {0, -1} for inward ones).
SolidAngleResult solid_angle_of(const PolyMesh& mesh, const std::vector<uint32_t>& faces, const ComponentReport& cr,
                                size_t component, const BemCheckOptions& options) {
    SolidAngleResult out;
    out.component = component;
    out.expected = cr.nesting_depth % 2 == 0 ? 1 : -1;
    const double diagonal = cr.bounds.diagonal().norm();
    // Largest faces first (ties by index): the most room for a point beside them.
    std::vector<std::pair<double, uint32_t>> by_area;
    for (uint32_t f : faces) by_area.emplace_back(-face_area(mesh, f), f);
    const size_t tries = std::min<size_t>(5, by_area.size());
    std::partial_sort(by_area.begin(), by_area.begin() + tries, by_area.end());
    for (size_t t = 0; t < tries; ++t) {
        const uint32_t f = by_area[t].second;
        const Vec3 normal = face_vector_area(mesh, f);
        if (!(normal.norm() > 0)) continue;
        const Vec3 n = normal.normalized(), c = face_centroid(mesh, f);
        const double min_t = 1e-9 * diagonal;
        double best_w = 0;
        bool any = false;
        for (double side : {-1.0, 1.0}) {
            const double hit = nearest_hit(mesh, faces, f, c, side * n, min_t);
            if (!std::isfinite(hit)) continue;  // nothing beyond this side: outside
            const Vec3 p = c + side * 0.5 * hit * n;
            const double w = faces_winding_number(mesh, faces, p);
            if (!any || std::abs(w) > std::abs(best_w)) best_w = w, out.point = p;
            any = true;
        }
        if (!any) continue;
        out.found_point = true;
        out.over_4pi = best_w;
        out.ok = std::abs(best_w - out.expected) < options.solid_angle_tolerance;
        if (out.ok) break;  // else try another face: a fold near this one may have misled the ray
    }
    return out;
}

// Face data for the collocation: centroid, diameter, fan triangles and their 3-point rule.
struct CollocationFaces {
    std::vector<Vec3> centroid;
    std::vector<double> diameter, area;
    std::vector<uint32_t> fan_offset{0};  // triangles of face i: fan[fan_offset[i] .. fan_offset[i + 1])
    std::vector<std::array<Vec3, 3>> fan;
    std::vector<uint32_t> rule_offset{0};
    std::vector<Vec3> rule_point;
    std::vector<double> rule_weight;
};

CollocationFaces collocation_faces(const PolyMesh& mesh, const std::vector<uint32_t>& faces) {
    CollocationFaces cf;
    for (uint32_t f : faces) {
        cf.centroid.push_back(face_centroid(mesh, f));
        cf.diameter.push_back(face_diameter(mesh, f));
        cf.area.push_back(face_area(mesh, f));
        for_each_fan_triangle(mesh, f, [&](const Vec3& c, const Vec3& a, const Vec3& b) {
            cf.fan.push_back({c, a, b});
            // Degree-2 rule: barycentric (2/3, 1/6, 1/6) and its permutations, weight area / 3 each.
            const double w = 0.5 * (a - c).cross(b - c).norm() / 3.0;
            const Vec3 v[3] = {c, a, b};
            for (int k = 0; k < 3; ++k) {
                cf.rule_point.push_back((2.0 / 3.0) * v[k] + (1.0 / 6.0) * (v[(k + 1) % 3] + v[(k + 2) % 3]));
                cf.rule_weight.push_back(w);
            }
        });
        cf.fan_offset.push_back(static_cast<uint32_t>(cf.fan.size()));
        cf.rule_offset.push_back(static_cast<uint32_t>(cf.rule_point.size()));
    }
    return cf;
}

// Capacitance of the listed faces (all of positive area).
double capacitance_of(const PolyMesh& mesh, const std::vector<uint32_t>& faces, const BemCheckOptions& options) {
    const CollocationFaces cf = collocation_faces(mesh, faces);
    const size_t n = faces.size();
    Eigen::MatrixXd matrix(n, n);
    // Row i: the potential at centroid i of a unit density on each face j.
    auto rows = [&](const tbb::blocked_range<size_t>& range) {
        for (size_t i = range.begin(); i != range.end(); ++i) {
            const Vec3& x = cf.centroid[i];
            for (size_t j = 0; j < n; ++j) {
                double value = 0;
                if ((x - cf.centroid[j]).norm() < options.near_field_diameters * cf.diameter[j]) {
                    for (uint32_t t = cf.fan_offset[j]; t < cf.fan_offset[j + 1]; ++t)
                        value += triangle_inverse_distance_integral(cf.fan[t][0], cf.fan[t][1], cf.fan[t][2], x);
                } else {
                    for (uint32_t q = cf.rule_offset[j]; q < cf.rule_offset[j + 1]; ++q)
                        value += cf.rule_weight[q] / (x - cf.rule_point[q]).norm();
                }
                matrix(static_cast<Eigen::Index>(i), static_cast<Eigen::Index>(j)) = value;
            }
        }
    };
    const tbb::blocked_range<size_t> all(0, n, 16);
    if (options.threaded) tbb::parallel_for(all, rows);
    else rows(all);
    const Eigen::PartialPivLU<Eigen::MatrixXd> lu(matrix);
    const Eigen::VectorXd density = lu.solve(Eigen::VectorXd::Ones(static_cast<Eigen::Index>(n)));
    if (!density.allFinite()) throw SolverError("check_bem: the collocation system is singular");
    double charge = 0;
    for (size_t j = 0; j < n; ++j) charge += density[static_cast<Eigen::Index>(j)] * cf.area[j];
    return charge;
}

// Sphere (all vertices equidistant from their mean, to 1e-6) or axis-aligned cube (equal sides, every vertex
// on the box's surface, the enclosed volume the box's): the shape and its capacitance; empty otherwise.
std::string recognise_shape(const PolyMesh& mesh, const MeshReport& report, double& capacitance) {
    if (report.components.size() != 1 || !report.components[0].closed || mesh.positions.empty()) return "";
    Vec3 mean = Vec3::Zero();
    for (const Vec3& p : mesh.positions) mean += p;
    mean /= double(mesh.positions.size());
    double rmin = std::numeric_limits<double>::infinity(), rmax = 0;
    for (const Vec3& p : mesh.positions) {
        const double r = (p - mean).norm();
        rmin = std::min(rmin, r), rmax = std::max(rmax, r);
    }
    if (rmax > 0 && rmax - rmin <= 1e-6 * rmax) {
        capacitance = 0.5 * (rmin + rmax);
        return "sphere";
    }
    const Box3& box = report.components[0].bounds;
    const Vec3 sides = box.sizes();
    const double side = sides.maxCoeff(), tol = 1e-9 * side;
    if (!(side > 0) || sides.minCoeff() < side - tol) return "";
    for (const Vec3& p : mesh.positions) {
        bool on_surface = false;
        for (int a = 0; a < 3; ++a)
            on_surface |= std::abs(p[a] - box.min()[a]) <= tol || std::abs(p[a] - box.max()[a]) <= tol;
        if (!on_surface) return "";
    }
    if (std::abs(report.components[0].signed_volume - side * side * side) > 1e-6 * side * side * side) return "";
    capacitance = kUnitCubeCapacitance * side;
    return "cube";
}

void element_quality(const PolyMesh& mesh, BemReport& out) {
    std::vector<double> aspect, skew, gradation;
    std::vector<double> size(mesh.face_count());
    for (size_t f = 0; f < mesh.face_count(); ++f) {
        const uint32_t n = mesh.face_size(f);
        size[f] = std::sqrt(face_area(mesh, f));
        if (n < 3) continue;
        const uint32_t* c = mesh.face(f);
        double shortest = std::numeric_limits<double>::infinity(), longest = 0;
        double amin = 180, amax = 0;
        for (uint32_t k = 0; k < n; ++k) {
            const Vec3& p = mesh.positions[c[k]];
            const Vec3 a = mesh.positions[c[(k + n - 1) % n]] - p, b = mesh.positions[c[(k + 1) % n]] - p;
            shortest = std::min(shortest, b.norm());
            longest = std::max(longest, b.norm());
            const double angle = vector_angle_deg(a, b);
            amin = std::min(amin, angle), amax = std::max(amax, angle);
        }
        aspect.push_back(shortest > 0 ? longest / shortest : std::numeric_limits<double>::infinity());
        const double ideal = 180.0 * (n - 2) / n;
        skew.push_back(std::max((amax - ideal) / (180 - ideal), (ideal - amin) / ideal));
    }
    const PolyMeshEdges edges = build_edges(mesh);
    for (size_t e = 0; e < edges.count(); ++e) {
        if (edges.use_count(e) != 2) continue;
        const double a = size[edges.face_of_corner[edges.use_corners[edges.use_offsets[e]]]];
        const double b = size[edges.face_of_corner[edges.use_corners[edges.use_offsets[e] + 1]]];
        if (std::min(a, b) > 0) gradation.push_back(std::max(a, b) / std::min(a, b));
    }
    out.aspect_ratio = summarize(aspect);
    out.skew = summarize(skew);
    out.size_gradation = summarize(gradation);
}

void validate_options(const BemCheckOptions& o) {
    if (!(o.near_field_diameters >= 0 && std::isfinite(o.near_field_diameters)))
        throw InputError("check_bem: near_field_diameters " + std::to_string(o.near_field_diameters) + " must be >= 0");
    if (!(o.solid_angle_tolerance > 0))
        throw InputError("check_bem: solid_angle_tolerance " + std::to_string(o.solid_angle_tolerance) + " must be > 0");
}

std::vector<uint32_t> faces_with_area(const PolyMesh& mesh) {
    std::vector<uint32_t> faces;
    for (size_t f = 0; f < mesh.face_count(); ++f)
        if (mesh.face_size(f) >= 3 && face_area(mesh, f) > 0) faces.push_back(static_cast<uint32_t>(f));
    return faces;
}

}  // namespace

double collocation_capacitance(const PolyMesh& mesh, const BemCheckOptions& options) {
    validate_poly_mesh(mesh, "collocation_capacitance");
    validate_options(options);
    return capacitance_of(mesh, faces_with_area(mesh), options);
}

BemReport check_bem(const PolyMesh& mesh, const MeshReport& report, const BemCheckOptions& options) {
    validate_poly_mesh(mesh, "check_bem");
    validate_options(options);
    BemReport out;
    const PolyMeshEdges edges = build_edges(mesh);
    const FaceComponents comps = face_components(mesh, edges);
    if (comps.count != report.components.size())
        throw InputError("check_bem: the report has " + std::to_string(report.components.size()) +
                         " components, the mesh " + std::to_string(comps.count) + " (not the same mesh?)");

    if (options.solid_angle) {
        const auto start = std::chrono::steady_clock::now();
        std::vector<std::vector<uint32_t>> faces_of(comps.count);
        for (size_t f = 0; f < mesh.face_count(); ++f) faces_of[comps.of_face[f]].push_back(static_cast<uint32_t>(f));
        for (size_t c = 0; c < comps.count; ++c) {
            if (!report.components[c].closed) continue;
            out.solid_angles.push_back(solid_angle_of(mesh, faces_of[c], report.components[c], c, options));
            out.solid_angle_ok = out.solid_angle_ok && out.solid_angles.back().ok;
        }
        out.seconds_solid_angle = seconds_since(start);
    }

    if (options.capacitance) {
        const auto start = std::chrono::steady_clock::now();
        const std::vector<uint32_t> faces = faces_with_area(mesh);
        if (faces.empty()) {
            out.capacitance_note = "no face of positive area";
        } else if (faces.size() > options.max_capacitance_faces) {
            out.capacitance_note = std::to_string(faces.size()) + " faces is more than the dense solve's limit of " +
                                   std::to_string(options.max_capacitance_faces);
        } else {
            out.capacitance = capacitance_of(mesh, faces, options);
            out.capacitance_computed = true;
            if (faces.size() < mesh.face_count())
                out.capacitance_note = std::to_string(mesh.face_count() - faces.size()) + " faces of zero area left out";
            out.reference_shape = recognise_shape(mesh, report, out.reference_capacitance);
            if (!out.reference_shape.empty())
                out.capacitance_relative_error = (out.capacitance - out.reference_capacitance) / out.reference_capacitance;
        }
        out.seconds_capacitance = seconds_since(start);
    }

    element_quality(mesh, out);
    return out;
}

}  // namespace rangequad
