// The voxel solid's topology: small parts, the Euler characteristic, and the solid at twice the resolution
// (voxel_grid.h).
#include <algorithm>
#include <array>
#include <vector>

#include <tbb/blocked_range.h>
#include <tbb/parallel_reduce.h>

#include "voxel_grid.h"

namespace rangequad::voxel {

void drop_small_parts(const Grid& g, std::vector<uint8_t>& inside, uint8_t value, size_t min_voxels, size_t& parts,
                      size_t& voxels) {
    std::vector<uint32_t> part(inside.size(), UINT32_MAX);
    std::vector<size_t> part_size;
    std::vector<size_t> stack;
    for (size_t v0 = 0; v0 < inside.size(); ++v0) {
        if (inside[v0] != value || part[v0] != UINT32_MAX) continue;
        const uint32_t id = uint32_t(part_size.size());
        part_size.push_back(0);
        stack.assign(1, v0);
        part[v0] = id;
        while (!stack.empty()) {
            const size_t v = stack.back();
            stack.pop_back();
            ++part_size[id];
            int c[3];
            g.coords(v, c);
            for (int axis = 0; axis < 3; ++axis)
                for (const int step : {-1, 1}) {
                    int d[3] = {c[0], c[1], c[2]};
                    d[axis] += step;
                    if (d[axis] < 0 || d[axis] >= g.n[axis]) continue;
                    const size_t w = g.voxel(d[0], d[1], d[2]);
                    if (inside[w] == value && part[w] == UINT32_MAX) part[w] = id, stack.push_back(w);
                }
        }
    }
    // The largest part stays (for the outside: the exterior, which holds the grid's outer layers).
    const size_t largest = part_size.empty() ? 0 : *std::max_element(part_size.begin(), part_size.end());
    auto small = [&](size_t n) { return n < min_voxels && n < largest; };
    for (size_t v = 0; v < inside.size(); ++v)
        if (inside[v] == value && small(part_size[part[v]])) {
            inside[v] = value ? 0 : 1;
            ++voxels;
        }
    for (size_t n : part_size) parts += small(n);
}

long solid_euler_characteristic(const Grid& g, const std::vector<uint8_t>& inside) {
    // Each grid point, and the edges and faces that start at it toward +x, +y, +z, belongs to the union of
    // closed cubes when one of the voxels around it is inside. Points on the grid's border touch only outer
    // voxels, which are outside.
    auto in = [&](int i, int j, int k) {
        return i >= 0 && j >= 0 && k >= 0 && i < g.n[0] && j < g.n[1] && k < g.n[2] && inside[g.voxel(i, j, k)] != 0;
    };
    return tbb::parallel_reduce(
        tbb::blocked_range<int>(1, g.n[2]), 0L,
        [&](const tbb::blocked_range<int>& r, long sum) {
            for (int k = r.begin(); k != r.end(); ++k)
                for (int j = 1; j < g.n[1]; ++j)
                    for (int i = 1; i < g.n[0]; ++i) {
                        // The 8 voxels around point (i, j, k): bit (dx | dy << 1 | dz << 2) for voxel
                        // (i - 1 + dx, j - 1 + dy, k - 1 + dz).
                        unsigned around = 0;
                        for (int o = 0; o < 8; ++o)
                            if (in(i - 1 + (o & 1), j - 1 + ((o >> 1) & 1), k - 1 + ((o >> 2) & 1))) around |= 1u << o;
                        if (!around) continue;
                        sum += 1;  // the point
                        // Edge toward +axis: the 4 voxels on the + side of the point along that axis.
                        for (int axis = 0; axis < 3; ++axis) {
                            unsigned edge = 0;
                            for (int o = 0; o < 8; ++o)
                                if ((o >> axis) & 1) edge |= around & (1u << o);
                            sum -= edge != 0;
                        }
                        // Face spanned by the two other axes from the point: the 2 voxels beside it that are on
                        // the + side along both of them.
                        for (int normal = 0; normal < 3; ++normal) {
                            unsigned face = 0;
                            for (int o = 0; o < 8; ++o) {
                                bool plus = true;
                                for (int a = 0; a < 3; ++a)
                                    if (a != normal) plus = plus && ((o >> a) & 1);
                                if (plus) face |= around & (1u << o);
                            }
                            sum += face != 0;
                        }
                        sum -= (around >> 7) & 1;  // the voxel whose lowest corner is the point
                    }
            return sum;
        },
        [](long a, long b) { return a + b; });
}

Grid fine_grid(const Grid& g) {
    Grid fine;
    fine.origin = g.origin;
    fine.h = 0.5 * g.h;
    for (int a = 0; a < 3; ++a) fine.n[a] = 2 * g.n[a];
    return fine;
}

std::vector<uint8_t> fine_solid(const Grid& g, const std::vector<uint8_t>& octants) {
    const Grid fine = fine_grid(g);
    std::vector<uint8_t> inside(fine.voxel_count(), 0);
    for (size_t v = 0; v < octants.size(); ++v) {
        if (!octants[v]) continue;
        int c[3];
        g.coords(v, c);
        for (int o = 0; o < 8; ++o)
            if ((octants[v] >> o) & 1)
                inside[fine.voxel(2 * c[0] + (o & 1), 2 * c[1] + ((o >> 1) & 1), 2 * c[2] + ((o >> 2) & 1))] = 1;
    }
    return inside;
}

}  // namespace rangequad::voxel

namespace rangequad::voxel {

size_t solid_part_count(const Grid& g, const std::vector<uint8_t>& inside) {
    std::vector<uint8_t> seen(inside.size(), 0);
    std::vector<size_t> stack;
    size_t parts = 0;
    for (size_t v0 = 0; v0 < inside.size(); ++v0) {
        if (!inside[v0] || seen[v0]) continue;
        ++parts;
        seen[v0] = 1;
        stack.assign(1, v0);
        while (!stack.empty()) {
            const size_t v = stack.back();
            stack.pop_back();
            int c[3];
            g.coords(v, c);
            for (int dz = -1; dz <= 1; ++dz)
                for (int dy = -1; dy <= 1; ++dy)
                    for (int dx = -1; dx <= 1; ++dx) {
                        const int x = c[0] + dx, y = c[1] + dy, z = c[2] + dz;
                        if (x < 0 || y < 0 || z < 0 || x >= g.n[0] || y >= g.n[1] || z >= g.n[2]) continue;
                        const size_t w = g.voxel(x, y, z);
                        if (inside[w] && !seen[w]) seen[w] = 1, stack.push_back(w);
                    }
        }
    }
    return parts;
}

}  // namespace rangequad::voxel
