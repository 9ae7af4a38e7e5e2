#pragma once
// Polygon meshes built in code with known answers, for the mesh I/O, check and BEM tests.
#include <algorithm>
#include <cmath>
#include <map>
#include <tuple>
#include <vector>

#include "rangequad/core/poly_mesh.h"

namespace rangequad::test {

constexpr double kFixturePi = 3.14159265358979323846;

// The surface of the cube [origin, origin + side]^3 as n x n quads per side (6 n^2 quads, 6 n^2 + 2 vertices,
// shared exactly), counter-clockwise seen from outside. `grading` > 0 spaces the grid lines towards the
// cube's edges (x = (1 - cos(pi t)) / 2 blended with t by `grading`), which collocation on a cube likes.
inline PolyMesh cube_grid(int n, double side = 1.0, const Vec3& origin = Vec3::Zero(), double grading = 0.0) {
    PolyMesh mesh;
    std::map<std::tuple<int, int, int>, uint32_t> index;
    auto coordinate = [&](int i) {
        const double t = double(i) / n;
        const double graded = 0.5 * (1.0 - std::cos(kFixturePi * t));
        return side * ((1.0 - grading) * t + grading * graded);
    };
    auto vertex = [&](int a, int b, int c) {
        const auto key = std::make_tuple(a, b, c);
        const auto it = index.find(key);
        if (it != index.end()) return it->second;
        const uint32_t v = static_cast<uint32_t>(mesh.positions.size());
        mesh.positions.push_back(origin + Vec3(coordinate(a), coordinate(b), coordinate(c)));
        index.emplace(key, v);
        return v;
    };
    for (int axis = 0; axis < 3; ++axis)
        for (int high = 0; high < 2; ++high) {
            const int u = (axis + 1) % 3, w = (axis + 2) % 3;
            for (int i = 0; i < n; ++i)
                for (int j = 0; j < n; ++j) {
                    uint32_t q[4];
                    const int corner[4][2] = {{i, j}, {i + 1, j}, {i + 1, j + 1}, {i, j + 1}};
                    for (int k = 0; k < 4; ++k) {
                        int g[3];
                        g[axis] = high ? n : 0;
                        g[u] = corner[k][0];
                        g[w] = corner[k][1];
                        q[k] = vertex(g[0], g[1], g[2]);
                    }
                    // e_u x e_w = e_axis: counter-clockwise from +axis; reversed on the low side.
                    if (high) mesh.add_face({q[0], q[1], q[2], q[3]});
                    else mesh.add_face({q[0], q[3], q[2], q[1]});
                }
        }
    return mesh;
}

// The cube grid projected onto the sphere of `radius` about `center`, each cube coordinate mapped by
// tan(pi/4 x) first (equi-angular: quads of nearly equal size).
inline PolyMesh cube_sphere(int n, double radius = 1.0, const Vec3& center = Vec3::Zero()) {
    PolyMesh mesh = cube_grid(n, 2.0, Vec3(-1, -1, -1));
    for (Vec3& p : mesh.positions) {
        for (int a = 0; a < 3; ++a) p[a] = std::tan(kFixturePi / 4 * p[a]);
        p = center + radius * p.normalized();
    }
    return mesh;
}

// Torus about the z axis: ring radius R, tube radius r, nu quads around the ring and nv around the tube,
// outward.
inline PolyMesh quad_torus(int nu, int nv, double R = 1.0, double r = 0.4) {
    PolyMesh mesh;
    for (int i = 0; i < nu; ++i)
        for (int j = 0; j < nv; ++j) {
            const double t = 2 * kFixturePi * i / nu, f = 2 * kFixturePi * j / nv;
            mesh.positions.emplace_back((R + r * std::cos(f)) * std::cos(t), (R + r * std::cos(f)) * std::sin(t),
                                        r * std::sin(f));
        }
    auto id = [&](int i, int j) { return static_cast<uint32_t>(((i + nu) % nu) * nv + (j + nv) % nv); };
    for (int i = 0; i < nu; ++i)
        for (int j = 0; j < nv; ++j) mesh.add_face({id(i, j), id(i + 1, j), id(i + 1, j + 1), id(i, j + 1)});
    return mesh;
}

// Faces of `b` appended to `a` (vertices not shared).
inline PolyMesh concatenate(const PolyMesh& a, const PolyMesh& b) {
    PolyMesh out = a;
    const uint32_t shift = static_cast<uint32_t>(a.positions.size());
    out.positions.insert(out.positions.end(), b.positions.begin(), b.positions.end());
    for (size_t f = 0; f < b.face_count(); ++f) {
        std::vector<uint32_t> face(b.face(f), b.face(f) + b.face_size(f));
        for (uint32_t& v : face) v += shift;
        out.add_face(face.begin(), face.end());
    }
    return out;
}

// Vertices at exactly equal positions merged into one.
inline PolyMesh weld(const PolyMesh& mesh) {
    PolyMesh out;
    std::map<std::tuple<double, double, double>, uint32_t> index;
    std::vector<uint32_t> remap(mesh.positions.size());
    for (size_t v = 0; v < mesh.positions.size(); ++v) {
        const Vec3& p = mesh.positions[v];
        const auto [it, inserted] = index.emplace(std::make_tuple(p.x(), p.y(), p.z()), uint32_t(out.positions.size()));
        if (inserted) out.positions.push_back(p);
        remap[v] = it->second;
    }
    for (size_t f = 0; f < mesh.face_count(); ++f) {
        std::vector<uint32_t> face(mesh.face(f), mesh.face(f) + mesh.face_size(f));
        for (uint32_t& v : face) v = remap[v];
        out.add_face(face.begin(), face.end());
    }
    return out;
}

// The mesh with face `skip` left out (and, if `flip` >= 0, face `flip` reversed; with `duplicate` >= 0, that
// face listed twice).
inline PolyMesh edited(const PolyMesh& mesh, int skip, int flip = -1, int duplicate = -1) {
    PolyMesh out;
    out.positions = mesh.positions;
    out.uv = mesh.uv;
    for (size_t f = 0; f < mesh.face_count(); ++f) {
        if (int(f) == skip) continue;
        std::vector<uint32_t> face(mesh.face(f), mesh.face(f) + mesh.face_size(f));
        if (int(f) == flip) std::reverse(face.begin(), face.end());
        out.add_face(face.begin(), face.end());
        if (int(f) == duplicate) out.add_face(face.begin(), face.end());
    }
    return out;
}

// Every face reversed (inside out).
inline PolyMesh reversed(const PolyMesh& mesh) {
    PolyMesh out;
    out.positions = mesh.positions;
    for (size_t f = 0; f < mesh.face_count(); ++f) {
        std::vector<uint32_t> face(mesh.face(f), mesh.face(f) + mesh.face_size(f));
        std::reverse(face.begin(), face.end());
        out.add_face(face.begin(), face.end());
    }
    return out;
}

}  // namespace rangequad::test
