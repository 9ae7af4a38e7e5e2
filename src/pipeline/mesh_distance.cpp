#include "rangequad/pipeline/mesh_distance.h"

#include <algorithm>
#include <vector>

#include <tbb/parallel_for.h>

#include "rangequad/core/error.h"
#include "rangequad/core/poly_mesh_topology.h"
#include "rangequad/core/poly_mesh_triangulation.h"
#include "rangequad/io/poly_mesh_io.h"
#include "rangequad/scene/mesh_source.h"

namespace rangequad {

std::vector<Vec3> distance_sample_points(const PolyMesh& mesh) {
    std::vector<Vec3> points(mesh.positions.begin(), mesh.positions.end());
    for (size_t f = 0; f < mesh.face_count(); ++f) {
        const uint32_t n = mesh.face_size(f);
        const uint32_t* c = mesh.face(f);
        if (n == 0) continue;
        Vec3 centroid = Vec3::Zero();
        for (uint32_t i = 0; i < n; ++i) {
            const uint32_t a = c[i], b = c[(i + 1) % n];
            centroid += mesh.positions[a];
            // Each interior edge twice (once per face): harmless for a max, a slight weight in the mean.
            points.push_back(0.5 * (mesh.positions[a] + mesh.positions[b]));
        }
        points.push_back(centroid / double(n));
    }
    return points;
}

SurfaceDistance mesh_to_surface_distance(const PolyMesh& mesh, const SceneSource& surface) {
    if (!surface.has_distance())
        throw InputError("mesh_to_surface_distance: the surface (" + surface.description() + ") has no distance");
    const std::vector<Vec3> points = distance_sample_points(mesh);
    std::vector<double> d(points.size());
    tbb::parallel_for(size_t(0), points.size(), [&](size_t i) { d[i] = (points[i] - surface.closest_point(points[i])).norm(); });
    SurfaceDistance out;
    out.points = points.size();
    double sum = 0.0;
    for (size_t i = 0; i < d.size(); ++i) {
        sum += d[i];
        if (d[i] > out.max) out.max = d[i], out.worst = points[i];
    }
    out.mean = d.empty() ? 0.0 : sum / double(d.size());
    if (!d.empty()) {
        const size_t k = std::min(d.size() - 1, size_t(0.95 * double(d.size())));
        std::nth_element(d.begin(), d.begin() + std::ptrdiff_t(k), d.end());
        out.p95 = d[k];
    }
    return out;
}

std::unique_ptr<SceneSource> make_faces_source(const PolyMesh& mesh) {
    validate_poly_mesh(mesh, "make_faces_source");
    const PolyMesh triangles = triangulate_faces(mesh);
    TriangleMesh t;
    t.vertices = triangles.positions;
    t.triangles.reserve(triangles.face_count());
    for (size_t f = 0; f < triangles.face_count(); ++f) {
        const uint32_t* c = triangles.face(f);
        t.triangles.push_back({c[0], c[1], c[2]});
    }
    if (t.triangles.empty()) throw InputError("make_faces_source: the mesh has no faces");
    return make_mesh_source(std::move(t), {}, "faces");
}

SurfaceDistance mesh_to_mesh_distance(const PolyMesh& from, const PolyMesh& to) {
    return mesh_to_surface_distance(from, *make_faces_source(to));
}

ReferenceDistance measure_reference_distance(const PolyMesh& mesh, const std::string& reference_file) {
    const PolyMesh reference = read_poly_mesh(reference_file);
    if (reference.face_count() == 0 || reference.positions.empty())
        throw InputError(reference_file + ": the reference has no faces to measure the distance to");
    ReferenceDistance out;
    Box3 box;
    for (const Vec3& p : reference.positions) box.extend(p);
    out.diagonal = box.diagonal().norm();
    out.mesh_to_reference = mesh_to_mesh_distance(mesh, reference);
    out.reference_to_mesh = mesh_to_mesh_distance(reference, mesh);
    return out;
}

}  // namespace rangequad
