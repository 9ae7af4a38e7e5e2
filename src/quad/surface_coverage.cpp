// Coverage of the seen surface by a quad mesh: a uniform grid of the faces' fan triangles (each entered in the
// cells its box, grown by the tolerance, meets), one lookup per atlas triangle centroid, then the uncovered
// centroids grouped by a union-find over occupied cells.
#include "rangequad/quad/surface_coverage.h"

#include <algorithm>
#include <array>
#include <cmath>
#include <cstdint>
#include <cstdio>
#include <map>
#include <sstream>

#include <tbb/parallel_for.h>

#include "rangequad/core/error.h"
#include "rangequad/core/triangle_geometry.h"
#include "rangequad/core/union_find.h"

namespace rangequad {

namespace {

constexpr double kPi = 3.14159265358979323846;

using Cell = std::array<int64_t, 3>;

Cell cell_of(const Vec3& p, const Vec3& origin, double size) {
    return {int64_t(std::floor((p.x() - origin.x()) / size)), int64_t(std::floor((p.y() - origin.y()) / size)),
            int64_t(std::floor((p.z() - origin.z()) / size))};
}

struct FanTriangle {
    Vec3 a, b, c, normal;  // unit normal (zero for a degenerate triangle)
};

}  // namespace

SurfaceCoverage measure_surface_coverage(const Atlas& atlas, const PolyMesh& mesh, double quad_size,
                                         const SurfaceCoverageOptions& options) {
    auto fail = [](const std::string& what) { throw InputError("measure_surface_coverage: " + what); };
    if (!(quad_size > 0.0 && std::isfinite(quad_size))) fail("quad_size must be finite and positive, got " + std::to_string(quad_size));
    if (!(options.quad_tolerance >= 0.0 && options.footprint_tolerance >= 0.0 && options.quad_tolerance + options.footprint_tolerance > 0.0))
        fail("quad_tolerance and footprint_tolerance must be >= 0, not both 0");
    if (!(options.boundary_reach >= 0.0 && std::isfinite(options.boundary_reach)))
        fail("boundary_reach must be finite and >= 0, got " + std::to_string(options.boundary_reach));
    if (!(options.max_normal_angle_deg >= 0.0 && options.max_normal_angle_deg <= 90.0))
        fail("max_normal_angle_deg must be in [0, 90], got " + std::to_string(options.max_normal_angle_deg));

    SurfaceCoverage out;
    out.measured = true;
    const size_t nt = atlas.triangle_count();
    for (size_t t = 0; t < nt; ++t) out.seen_area += double(atlas.energy_weight[t]);

    std::vector<float> footprints(atlas.triangle_footprint.begin(), atlas.triangle_footprint.end());
    double footprint = 0.0;
    if (!footprints.empty()) {
        std::nth_element(footprints.begin(), footprints.begin() + long(footprints.size() / 2), footprints.end());
        footprint = double(footprints[footprints.size() / 2]);
    }
    const double tol = options.quad_tolerance * quad_size + options.footprint_tolerance * footprint;
    out.tolerance = tol;
    const double min_cos = std::cos(options.max_normal_angle_deg * kPi / 180.0);

    // Fan triangles of the faces.
    std::vector<FanTriangle> fans;
    for (size_t f = 0; f < mesh.face_count(); ++f) {
        const uint32_t* v = mesh.face(f);
        for (uint32_t k = 1; k + 1 < mesh.face_size(f); ++k) {
            FanTriangle ft{mesh.positions[v[0]], mesh.positions[v[k]], mesh.positions[v[k + 1]], Vec3::Zero()};
            const Vec3 n = (ft.b - ft.a).cross(ft.c - ft.a);
            out.mesh_area += 0.5 * n.norm();
            if (n.norm() > 0.0) ft.normal = n.normalized();
            fans.push_back(ft);
        }
    }

    // Cells of size 2 tol: a triangle sits in every cell its box grown by tol meets, so a centroid needs its
    // own cell only.
    const double cell = 2.0 * tol;
    Vec3 origin = Vec3::Zero();
    if (!mesh.positions.empty()) {
        origin = mesh.positions[0];
        for (const Vec3& p : mesh.positions) origin = origin.cwiseMin(p);
    }
    std::map<Cell, std::vector<uint32_t>> grid;
    for (size_t i = 0; i < fans.size(); ++i) {
        const FanTriangle& ft = fans[i];
        const Vec3 lo = ft.a.cwiseMin(ft.b).cwiseMin(ft.c) - Vec3::Constant(tol);
        const Vec3 hi = ft.a.cwiseMax(ft.b).cwiseMax(ft.c) + Vec3::Constant(tol);
        const Cell c0 = cell_of(lo, origin, cell), c1 = cell_of(hi, origin, cell);
        // A face far larger than the tolerance (a mesh much coarser than its quad size) would fill too many
        // cells: refuse rather than run for minutes.
        const double cells = double(c1[0] - c0[0] + 1) * double(c1[1] - c0[1] + 1) * double(c1[2] - c0[2] + 1);
        if (cells > 1e6) fail("face " + std::to_string(i) + " is far larger than the quad size " + std::to_string(quad_size));
        for (int64_t x = c0[0]; x <= c1[0]; ++x)
            for (int64_t y = c0[1]; y <= c1[1]; ++y)
                for (int64_t z = c0[2]; z <= c1[2]; ++z) grid[{x, y, z}].push_back(uint32_t(i));
    }

    // Boundary edges of the mesh (one use), in cells of 2 reach likewise.
    const double reach = options.boundary_reach * quad_size;
    std::vector<std::array<Vec3, 2>> boundary;
    std::map<Cell, std::vector<uint32_t>> boundary_grid;
    if (reach > 0.0) {
        std::map<std::pair<uint32_t, uint32_t>, int> uses;
        for (size_t f = 0; f < mesh.face_count(); ++f) {
            const uint32_t* v = mesh.face(f);
            const uint32_t n = mesh.face_size(f);
            for (uint32_t k = 0; k < n; ++k) ++uses[std::minmax(v[k], v[(k + 1) % n])];
        }
        for (const auto& [e, count] : uses)
            if (count == 1) boundary.push_back({mesh.positions[e.first], mesh.positions[e.second]});
        for (size_t i = 0; i < boundary.size(); ++i) {
            const Vec3 lo = boundary[i][0].cwiseMin(boundary[i][1]) - Vec3::Constant(reach);
            const Vec3 hi = boundary[i][0].cwiseMax(boundary[i][1]) + Vec3::Constant(reach);
            const Cell c0 = cell_of(lo, origin, 2.0 * reach), c1 = cell_of(hi, origin, 2.0 * reach);
            for (int64_t x = c0[0]; x <= c1[0]; ++x)
                for (int64_t y = c0[1]; y <= c1[1]; ++y)
                    for (int64_t z = c0[2]; z <= c1[2]; ++z) boundary_grid[{x, y, z}].push_back(uint32_t(i));
        }
    }
    auto near_boundary = [&](const Vec3& p) {
        if (boundary.empty()) return false;
        const auto it = boundary_grid.find(cell_of(p, origin, 2.0 * reach));
        if (it == boundary_grid.end()) return false;
        for (uint32_t i : it->second) {
            const Vec3 a = boundary[i][0], d = boundary[i][1] - a;
            const double len2 = d.squaredNorm();
            const double s = len2 > 0.0 ? std::clamp((p - a).dot(d) / len2, 0.0, 1.0) : 0.0;
            if ((a + s * d - p).squaredNorm() <= reach * reach) return true;
        }
        return false;
    };

    // 0 uncovered, 1 covered by a face, 2 by the boundary band only.
    std::vector<uint8_t> covered(nt, 0);
    std::vector<Vec3> centroid(nt);
    tbb::parallel_for(tbb::blocked_range<size_t>(0, nt, 1024), [&](const tbb::blocked_range<size_t>& range) {
        for (size_t t = range.begin(); t != range.end(); ++t) {
            const auto& c = atlas.triangle_corners[t];
            const Vec3 p = (c[0].cast<double>() + c[1].cast<double>() + c[2].cast<double>()) / 3.0;
            centroid[t] = p;
            const auto it = grid.find(cell_of(p, origin, cell));
            const Vec3 n = atlas.triangle_normal[t].cast<double>();
            if (it != grid.end())
                for (uint32_t i : it->second) {
                    const FanTriangle& ft = fans[i];
                    if (!(std::abs(ft.normal.dot(n)) >= min_cos)) continue;
                    if ((closest_point_on_triangle(p, ft.a, ft.b, ft.c) - p).squaredNorm() <= tol * tol) {
                        covered[t] = 1;
                        break;
                    }
                }
            if (!covered[t] && near_boundary(p)) covered[t] = 2;
        }
    });
    for (size_t t = 0; t < nt; ++t) {
        if (covered[t]) out.covered_area += double(atlas.energy_weight[t]);
        if (covered[t] == 2) out.boundary_band_area += double(atlas.energy_weight[t]);
    }
    out.fraction = out.seen_area > 0.0 ? std::min(1.0, out.covered_area / out.seen_area) : 1.0;

    // Uncovered regions: cells of one quad size holding uncovered centroids, joined with their 26 neighbours.
    std::map<Cell, uint32_t> region_cell;
    std::vector<uint32_t> cell_of_triangle(nt, UINT32_MAX);
    for (size_t t = 0; t < nt; ++t) {
        if (covered[t] || !(atlas.energy_weight[t] > 0.0f)) continue;
        const auto [it, added] = region_cell.emplace(cell_of(centroid[t], origin, quad_size), uint32_t(region_cell.size()));
        cell_of_triangle[t] = it->second;
    }
    UnionFind uf(region_cell.size());
    for (const auto& [c, id] : region_cell)
        for (int dx = -1; dx <= 1; ++dx)
            for (int dy = -1; dy <= 1; ++dy)
                for (int dz = -1; dz <= 1; ++dz) {
                    const auto it = region_cell.find({c[0] + dx, c[1] + dy, c[2] + dz});
                    if (it != region_cell.end()) uf.unite(id, it->second);
                }
    std::map<uint32_t, UncoveredRegion> regions;  // by root
    std::map<uint32_t, Vec3> weighted;
    for (size_t t = 0; t < nt; ++t) {
        if (cell_of_triangle[t] == UINT32_MAX) continue;
        const uint32_t root = uf.find(cell_of_triangle[t]);
        UncoveredRegion& r = regions[root];
        r.area += double(atlas.energy_weight[t]);
        ++r.triangles;
        auto [w, added] = weighted.emplace(root, Vec3::Zero());
        w->second += double(atlas.energy_weight[t]) * centroid[t];
    }
    // Position: the region's triangle centroid nearest its area centroid (on the surface, unlike the mean).
    std::map<uint32_t, double> best;
    for (size_t t = 0; t < nt; ++t) {
        if (cell_of_triangle[t] == UINT32_MAX) continue;
        const uint32_t root = uf.find(cell_of_triangle[t]);
        const Vec3 mean = weighted[root] / regions[root].area;
        const double d = (centroid[t] - mean).squaredNorm();
        auto [b, added] = best.emplace(root, d);
        if (added || d < b->second) b->second = d, regions[root].position = centroid[t];
    }
    out.uncovered_regions = regions.size();
    for (const auto& [root, r] : regions) out.largest_uncovered.push_back(r);
    std::stable_sort(out.largest_uncovered.begin(), out.largest_uncovered.end(),
                     [](const UncoveredRegion& a, const UncoveredRegion& b) { return a.area > b.area; });
    if (out.largest_uncovered.size() > options.max_regions) out.largest_uncovered.resize(options.max_regions);
    return out;
}

std::string coverage_summary(const SurfaceCoverage& c, size_t max_regions) {
    if (!c.measured) return "coverage not measured";
    char buf[160];
    std::snprintf(buf, sizeof buf, "covers %.1f%% of the surface the range images see (%.4g of %.4g)", 100.0 * c.fraction,
                  c.covered_area, c.seen_area);
    std::string s = buf;
    const size_t n = std::min(max_regions, c.largest_uncovered.size());
    if (n > 0) {
        s += n == 1 ? "; largest uncovered region: " : "; largest uncovered regions: ";
        for (size_t k = 0; k < n; ++k) {
            const UncoveredRegion& r = c.largest_uncovered[k];
            std::snprintf(buf, sizeof buf, "%s%.3g%% at (%.6g, %.6g, %.6g)", k ? ", " : "",
                          c.seen_area > 0.0 ? 100.0 * r.area / c.seen_area : 0.0, r.position.x(), r.position.y(), r.position.z());
            s += buf;
        }
    }
    return s;
}

}  // namespace rangequad
