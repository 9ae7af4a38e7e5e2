// A triangle mesh as an SDF node through the winding-number hierarchy (OpenSCAD's import() of meshes).
#include <cmath>

#include "rangequad/core/error.h"
#include "rangequad/scene/mesh_analysis.h"
#include "rangequad/scene/sdf_solids.h"
#include "rangequad/scene/winding_number.h"

namespace rangequad {
namespace {

class MeshSolid final : public SdfNode {
public:
    MeshSolid(TriangleMesh mesh, bool closed)
        : mesh_(std::move(mesh)), w_(mesh_), box_(mesh_.bounds()), closed_(closed) {}

    double evaluate(const Vec3& p, Vec3* gradient) const override {
        Vec3 c;
        const uint32_t t = w_.nearest_triangle(p, &c);
        const auto& f = mesh_.triangles[t];
        const Vec3 &a = mesh_.vertices[f[0]], &b = mesh_.vertices[f[1]], &e = mesh_.vertices[f[2]];
        const Vec3 cross = (b - a).cross(e - a);
        const Vec3 normal = cross.normalized();
        const double d = (p - c).norm();
        // Of a clean closed mesh, a nearest point inside a face tells the side by that face's normal (the
        // winding number would say the same, at some twenty times the cost); on an edge or a corner the faces
        // around disagree, and broken meshes need the winding number everywhere.
        double sign = 0.0;
        if (closed_ && d > 0.0) {
            const double area2 = cross.squaredNorm();
            const double u = (b - c).cross(e - c).dot(cross) / area2, v = (e - c).cross(a - c).dot(cross) / area2;
            if (u > kInterior && v > kInterior && 1.0 - u - v > kInterior) sign = (p - c).dot(normal) > 0.0 ? 1.0 : -1.0;
        }
        if (sign == 0.0) sign = std::abs(w_(p)) > 0.5 ? -1.0 : 1.0;
        if (gradient) {
            // Away from the surface the direction to the closest point; on it (or nearly) the face's normal,
            // which clean_for_winding turned outward.
            *gradient = d > 1e-12 * (1.0 + box_.diagonal().norm()) ? Vec3(sign * (p - c) / d) : normal;
        }
        return sign * d;
    }
    Box3 bounds() const override { return box_; }
    bool exact() const override { return true; }
    int primitive_count() const override { return 1; }

private:
    static constexpr double kInterior = 1e-6;  // barycentric margin of a face's inside
    TriangleMesh mesh_;
    WindingNumber w_;
    Box3 box_;
    bool closed_;
};

}  // namespace

SdfNodePtr make_mesh_solid(const TriangleMesh& mesh, const std::string& name) {
    if (mesh.triangles.empty()) throw InputError(name + ": the mesh has no triangles");
    for (size_t i = 0; i < mesh.vertices.size(); ++i)
        if (!mesh.vertices[i].allFinite())
            throw InputError(name + ": vertex " + std::to_string(i) + " has a coordinate that is not finite");
    TriangleMesh cleaned = clean_for_winding(mesh);  // checks the indices
    if (cleaned.triangles.empty())
        throw InputError(name + ": no triangles left after cancelling duplicates and dropping degenerate faces");
    const bool closed = analyze_mesh(cleaned).is_clean_closed_manifold();
    return std::make_shared<MeshSolid>(std::move(cleaned), closed);
}

}  // namespace rangequad
