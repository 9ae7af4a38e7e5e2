#pragma once
// Meshes built in code for the cross-field tests (faces = nodes, face adjacency = edges), and the index of
// the field at every vertex. Shared by test_cross_field.cpp and test_cross_field_multilevel.cpp.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <map>

#include "rangequad/field/cross_field.h"

using namespace rangequad;

namespace {

constexpr double kPi = 3.14159265358979323846;

struct Mesh {
    std::vector<Vec3> vertex;
    std::vector<std::array<int, 3>> face;  // counter-clockwise seen from outside
};

Mesh icosphere(int subdivisions) {
    const double t = (1.0 + std::sqrt(5.0)) / 2.0;
    Mesh m;
    m.vertex = {{-1, t, 0}, {1, t, 0}, {-1, -t, 0}, {1, -t, 0}, {0, -1, t}, {0, 1, t},
                {0, -1, -t}, {0, 1, -t}, {t, 0, -1}, {t, 0, 1}, {-t, 0, -1}, {-t, 0, 1}};
    for (auto& v : m.vertex) v.normalize();
    m.face = {{0, 11, 5}, {0, 5, 1}, {0, 1, 7}, {0, 7, 10}, {0, 10, 11}, {1, 5, 9}, {5, 11, 4},
              {11, 10, 2}, {10, 7, 6}, {7, 1, 8}, {3, 9, 4}, {3, 4, 2}, {3, 2, 6}, {3, 6, 8},
              {3, 8, 9}, {4, 9, 5}, {2, 4, 11}, {6, 2, 10}, {8, 6, 7}, {9, 8, 1}};
    for (int s = 0; s < subdivisions; ++s) {
        std::map<std::pair<int, int>, int> midpoint;
        auto mid = [&](int a, int b) {
            const auto key = std::minmax(a, b);
            auto it = midpoint.find(key);
            if (it != midpoint.end()) return it->second;
            m.vertex.push_back((m.vertex[a] + m.vertex[b]).normalized());
            return midpoint[key] = int(m.vertex.size()) - 1;
        };
        std::vector<std::array<int, 3>> next;
        for (const auto& f : m.face) {
            const int a = mid(f[0], f[1]), b = mid(f[1], f[2]), c = mid(f[2], f[0]);
            next.push_back({f[0], a, c});
            next.push_back({f[1], b, a});
            next.push_back({f[2], c, b});
            next.push_back({a, b, c});
        }
        m.face = next;
    }
    return m;
}

Vec3 torus_point(double R, double r, double theta, double phi) {
    return Vec3((R + r * std::cos(phi)) * std::cos(theta), (R + r * std::cos(phi)) * std::sin(theta), r * std::sin(phi));
}

// Parametric grid: theta around the axis (nu steps), phi around the tube (nv steps).
Mesh torus(double R, double r, int nu, int nv) {
    Mesh m;
    for (int i = 0; i < nu; ++i)
        for (int j = 0; j < nv; ++j) m.vertex.push_back(torus_point(R, r, 2 * kPi * i / nu, 2 * kPi * j / nv));
    auto id = [&](int i, int j) { return ((i % nu) * nv) + (j % nv); };
    for (int i = 0; i < nu; ++i)
        for (int j = 0; j < nv; ++j) {
            m.face.push_back({id(i, j), id(i + 1, j), id(i + 1, j + 1)});
            m.face.push_back({id(i, j), id(i + 1, j + 1), id(i, j + 1)});
        }
    return m;
}

// Cube [-1, 1]^3, each face an n x n grid of split squares (2 n^2 triangles per face).
Mesh cube(int n) {
    Mesh m;
    std::map<std::array<long, 3>, int> index;
    auto vertex = [&](const Vec3& p) {
        const std::array<long, 3> key{std::lround(p.x() * 1e6), std::lround(p.y() * 1e6), std::lround(p.z() * 1e6)};
        auto it = index.find(key);
        if (it != index.end()) return it->second;
        m.vertex.push_back(p);
        return index[key] = int(m.vertex.size()) - 1;
    };
    for (int axis = 0; axis < 3; ++axis)
        for (int side : {-1, 1}) {
            Vec3 nrm = Vec3::Zero();
            nrm[axis] = side;
            Vec3 a = Vec3::Zero(), b = Vec3::Zero();
            a[(axis + 1) % 3] = 1;
            b[(axis + 2) % 3] = 1;
            if (a.cross(b).dot(nrm) < 0) std::swap(a, b);  // (a, b, n) right-handed: CCW from outside
            auto p = [&](int i, int j) { return vertex(nrm + a * (2.0 * i / n - 1) + b * (2.0 * j / n - 1)); };
            for (int i = 0; i < n; ++i)
                for (int j = 0; j < n; ++j) {
                    m.face.push_back({p(i, j), p(i + 1, j), p(i + 1, j + 1)});
                    m.face.push_back({p(i, j), p(i + 1, j + 1), p(i, j + 1)});
                }
        }
    return m;
}

Vec3 face_normal(const Mesh& m, int f) {
    const auto& t = m.face[f];
    return (m.vertex[t[1]] - m.vertex[t[0]]).cross(m.vertex[t[2]] - m.vertex[t[0]]).normalized();
}
Vec3 face_centroid(const Mesh& m, int f) {
    const auto& t = m.face[f];
    return (m.vertex[t[0]] + m.vertex[t[1]] + m.vertex[t[2]]) / 3.0;
}

FieldGraph mesh_graph(const Mesh& m) {
    FieldGraph g;
    std::map<std::pair<int, int>, int> first_face;
    for (int f = 0; f < int(m.face.size()); ++f) {
        const auto& t = m.face[f];
        g.normal.push_back(face_normal(m, f));
        g.area.push_back(0.5 * (m.vertex[t[1]] - m.vertex[t[0]]).cross(m.vertex[t[2]] - m.vertex[t[0]]).norm());
        for (int c = 0; c < 3; ++c) {
            const auto key = std::minmax(t[c], t[(c + 1) % 3]);
            auto it = first_face.find(key);
            if (it == first_face.end()) first_face[key] = f;
            else g.edges.push_back({uint32_t(it->second), uint32_t(f)});
        }
    }
    g.edge_weight.assign(g.edges.size(), 1.0);
    return g;
}

// Index of every vertex in quarters: the field's rotation over the vertex's fan, counter-clockwise about the
// outward normal, plus the angle defect (the transport's holonomy), over pi/2.
std::vector<int> singularity_quarters(const Mesh& m, const FieldGraph& g, const std::vector<Vec3>& u) {
    struct Corner { int next_from, next_to, face; };  // face (v, next_from, next_to) in CCW order
    std::vector<std::vector<Corner>> fan(m.vertex.size());
    std::vector<double> angle_sum(m.vertex.size(), 0.0);
    for (int f = 0; f < int(m.face.size()); ++f)
        for (int c = 0; c < 3; ++c) {
            const int v = m.face[f][c], x = m.face[f][(c + 1) % 3], y = m.face[f][(c + 2) % 3];
            fan[v].push_back({x, y, f});
            const Vec3 ex = (m.vertex[x] - m.vertex[v]).normalized(), ey = (m.vertex[y] - m.vertex[v]).normalized();
            angle_sum[v] += std::acos(std::clamp(ex.dot(ey), -1.0, 1.0));
        }
    std::vector<int> quarters(m.vertex.size(), 0);
    for (size_t v = 0; v < m.vertex.size(); ++v) {
        double total = 2 * kPi - angle_sum[v];
        Corner cur = fan[v][0];
        for (size_t step = 0; step < fan[v].size(); ++step) {
            const Corner* next = nullptr;
            for (const auto& c : fan[v])
                if (c.next_from == cur.next_to) next = &c;
            EXPECT_NE(next, nullptr) << "vertex " << v << " is not manifold";
            if (!next) return quarters;
            total += cross_rotation_angle(g.normal[cur.face], u[cur.face], g.normal[next->face], u[next->face]);
            cur = *next;
        }
        const double q = total / (0.5 * kPi);
        EXPECT_NEAR(q, std::round(q), 1e-6) << "vertex " << v;  // the cross closes up around every vertex
        quarters[v] = int(std::lround(q));
    }
    return quarters;
}

int sum(const std::vector<int>& q) {
    int s = 0;
    for (int x : q) s += x;
    return s;
}
int count_nonzero(const std::vector<int>& q) {
    int c = 0;
    for (int x : q) c += x != 0;
    return c;
}

Vec3 rotate_about(const Vec3& v, const Vec3& axis, double angle) { return Eigen::AngleAxisd(angle, axis) * v; }

// Smallest angle between two crosses in the same tangent plane, in degrees.
double cross_difference_deg(const Vec3& n, const Vec3& u, const Vec3& w) {
    return std::abs(cross_rotation_angle(n, u, n, w)) * 180 / kPi;
}

}  // namespace
