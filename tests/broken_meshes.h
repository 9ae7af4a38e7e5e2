#pragma once
// Closed triangle meshes with known topology and the ways test meshes are broken: an icosphere, a torus, boxes,
// and holes, fins, duplicated reversed faces, flipped faces and jittered soups made of them.
#include <algorithm>
#include <array>
#include <cmath>
#include <map>
#include <random>
#include <set>
#include <vector>

#include "rangequad/core/triangle_mesh.h"

namespace rangequad::test {

// The square [0, s] x [0, s] at z = 0 (or a faceted height field over it), n x n cells of two triangles.
inline TriangleMesh sheet(double s, int n, double bump = 0.0) {
    TriangleMesh m;
    for (int j = 0; j <= n; ++j)
        for (int i = 0; i <= n; ++i) {
            const double x = s * i / n, y = s * j / n;
            const double z = bump * s * std::sin(5.0 * x / s) * std::cos(4.0 * y / s);
            m.vertices.push_back(Vec3(x, y, z));
        }
    auto id = [&](int i, int j) { return uint32_t(j * (n + 1) + i); };
    for (int j = 0; j < n; ++j)
        for (int i = 0; i < n; ++i) {
            m.triangles.push_back({id(i, j), id(i + 1, j), id(i + 1, j + 1)});
            m.triangles.push_back({id(i, j), id(i + 1, j + 1), id(i, j + 1)});
        }
    return m;
}

// Unit icosphere, outward winding.
inline TriangleMesh icosphere(int subdivisions) {
    const double t = (1 + std::sqrt(5.0)) / 2;
    TriangleMesh m;
    for (const Vec3& v : {Vec3(-1, t, 0), Vec3(1, t, 0), Vec3(-1, -t, 0), Vec3(1, -t, 0), Vec3(0, -1, t), Vec3(0, 1, t),
                          Vec3(0, -1, -t), Vec3(0, 1, -t), Vec3(t, 0, -1), Vec3(t, 0, 1), Vec3(-t, 0, -1), Vec3(-t, 0, 1)})
        m.vertices.push_back(v.normalized());
    m.triangles = {{0, 11, 5}, {0, 5, 1},  {0, 1, 7},   {0, 7, 10}, {0, 10, 11}, {1, 5, 9}, {5, 11, 4},
                   {11, 10, 2}, {10, 7, 6}, {7, 1, 8},   {3, 9, 4},  {3, 4, 2},   {3, 2, 6}, {3, 6, 8},
                   {3, 8, 9},  {4, 9, 5},  {2, 4, 11},  {6, 2, 10}, {8, 6, 7},   {9, 8, 1}};
    for (int s = 0; s < subdivisions; ++s) {
        std::map<std::pair<uint32_t, uint32_t>, uint32_t> mid;
        auto midpoint = [&](uint32_t a, uint32_t b) {
            const auto key = std::minmax(a, b);
            auto it = mid.find(key);
            if (it != mid.end()) return it->second;
            m.vertices.push_back((m.vertices[a] + m.vertices[b]).normalized());
            return mid[key] = uint32_t(m.vertices.size() - 1);
        };
        std::vector<std::array<uint32_t, 3>> next;
        for (const auto& f : m.triangles) {
            const uint32_t a = midpoint(f[0], f[1]), b = midpoint(f[1], f[2]), c = midpoint(f[2], f[0]);
            next.push_back({f[0], a, c});
            next.push_back({f[1], b, a});
            next.push_back({f[2], c, b});
            next.push_back({a, b, c});
        }
        m.triangles = std::move(next);
    }
    return m;
}

// Axis-aligned box [lo, hi], outward winding, its own 8 vertices.
inline void append_box(TriangleMesh& m, const Vec3& lo, const Vec3& hi) {
    const uint32_t base = uint32_t(m.vertices.size());
    for (int c = 0; c < 8; ++c)
        m.vertices.push_back(Vec3((c & 1) ? hi.x() : lo.x(), (c & 2) ? hi.y() : lo.y(), (c & 4) ? hi.z() : lo.z()));
    const uint32_t q[6][4] = {{0, 2, 3, 1}, {4, 5, 7, 6}, {0, 1, 5, 4}, {2, 6, 7, 3}, {0, 4, 6, 2}, {1, 3, 7, 5}};
    for (const auto& f : q) {
        m.triangles.push_back({base + f[0], base + f[1], base + f[2]});
        m.triangles.push_back({base + f[0], base + f[2], base + f[3]});
    }
}

// Torus about the z axis (tube centre radius R, tube radius r), n segments around z, m around the tube,
// outward winding.
inline TriangleMesh torus_mesh(double R, double r, int n, int m) {
    TriangleMesh t;
    const double pi = 3.14159265358979323846;
    for (int i = 0; i < n; ++i)
        for (int j = 0; j < m; ++j) {
            const double u = 2 * pi * i / n, v = 2 * pi * j / m;
            t.vertices.push_back(Vec3((R + r * std::cos(v)) * std::cos(u), (R + r * std::cos(v)) * std::sin(u), r * std::sin(v)));
        }
    auto id = [&](int i, int j) { return uint32_t(((i + n) % n) * m + (j + m) % m); };
    for (int i = 0; i < n; ++i)
        for (int j = 0; j < m; ++j) {
            t.triangles.push_back({id(i, j), id(i + 1, j), id(i + 1, j + 1)});
            t.triangles.push_back({id(i, j), id(i + 1, j + 1), id(i, j + 1)});
        }
    return t;
}

enum class Damage { Holes, Fins, DuplicatedReversed, Flipped, Soup };

// A clean closed mesh (at least 1001 triangles and 301 vertices) broken in one way; `holes` receives the
// centres of what was cut away.
inline TriangleMesh damaged(const TriangleMesh& clean, Damage damage, std::vector<Vec3>& holes) {
    TriangleMesh m = clean;
    std::mt19937 rng(4242);
    switch (damage) {
        case Damage::Holes: {
            // Faces within 1, 2 and 3 rings of three vertices.
            const uint32_t centres[3] = {5, 40, 300};
            const int rings[3] = {1, 2, 3};
            std::vector<char> drop(m.triangles.size(), 0);
            for (int h = 0; h < 3; ++h) {
                std::set<uint32_t> ring = {centres[h]};
                for (int r = 0; r < rings[h]; ++r) {
                    std::set<uint32_t> grown = ring;
                    for (size_t f = 0; f < m.triangles.size(); ++f)
                        for (uint32_t v : m.triangles[f])
                            if (ring.count(v)) {
                                drop[f] = 1;
                                for (uint32_t x : m.triangles[f]) grown.insert(x);
                            }
                    ring = grown;
                }
                holes.push_back(m.vertices[centres[h]]);
            }
            std::vector<std::array<uint32_t, 3>> kept;
            for (size_t f = 0; f < m.triangles.size(); ++f)
                if (!drop[f]) kept.push_back(m.triangles[f]);
            m.triangles = kept;
            break;
        }
        case Damage::Fins:
            // An extra triangle on 4 edges, standing out along the face normal (1.5 edge lengths).
            for (size_t f : {3u, 100u, 555u, 1000u}) {
                const auto t = m.triangles[f];
                const Vec3 a = m.vertices[t[0]], b = m.vertices[t[1]];
                const Vec3 normal = (b - a).cross(m.vertices[t[2]] - a).normalized();
                const Vec3 tip = 0.5 * (a + b) + 1.5 * (b - a).norm() * normal;
                m.vertices.push_back(tip);
                m.triangles.push_back({t[0], t[1], uint32_t(m.vertices.size() - 1)});
            }
            break;
        case Damage::DuplicatedReversed:
            for (size_t f = 0; f < clean.triangles.size(); f += 37) {
                auto t = clean.triangles[f];
                m.triangles.push_back({t[0], t[2], t[1]});
            }
            break;
        case Damage::Flipped:
            for (size_t f = 0; f < m.triangles.size(); f += 50) std::swap(m.triangles[f][1], m.triangles[f][2]);
            break;
        case Damage::Soup: {
            // No shared vertices, every corner jittered by up to 1e-4 x diagonal, 5% duplicated (half reversed).
            std::uniform_real_distribution<double> u(-1, 1);
            const double jitter = 1e-4 * clean.bounds().diagonal().norm();
            TriangleMesh soup;
            auto emit = [&](std::array<uint32_t, 3> t, bool reverse) {
                if (reverse) std::swap(t[1], t[2]);
                std::array<uint32_t, 3> nt;
                for (int k = 0; k < 3; ++k) {
                    Vec3 d(u(rng), u(rng), u(rng));
                    soup.vertices.push_back(clean.vertices[t[k]] + jitter * u(rng) * d.normalized());
                    nt[k] = uint32_t(soup.vertices.size() - 1);
                }
                soup.triangles.push_back(nt);
            };
            for (size_t f = 0; f < clean.triangles.size(); ++f) {
                emit(clean.triangles[f], false);
                if (f % 20 == 0) emit(clean.triangles[f], (f / 20) % 2 == 1);
            }
            std::shuffle(soup.triangles.begin(), soup.triangles.end(), rng);
            m = soup;
            break;
        }
    }
    return m;
}


}  // namespace rangequad::test
