// The voxel solid's topology: small parts, the Euler characteristic, and the solid at twice the resolution
// (voxel_grid.h).
#include <algorithm>
#include <cstdlib>
#include <array>
#include <vector>

#include <tbb/blocked_range.h>
#include <tbb/parallel_reduce.h>

#include "rangequad/core/union_find.h"
#include "voxel_grid.h"

namespace rangequad::voxel {

namespace {

// Labels the connected parts of the voxels equal to `value` in one pass over the grid (each voxel joined to
// its already visited neighbours: the face neighbours at -x, -y, -z, or with `edges` the 9 of its 18 face
// and edge neighbours that come before it), so the memory is walked in order rather than by a flood fill's
// jumps. The sets' roots are the parts.
UnionFind label_parts(const Grid& g, const std::vector<uint8_t>& inside, uint8_t value, bool edges) {
    UnionFind parts(inside.size());
    const size_t sx = 1, sy = size_t(g.n[0]), sz = size_t(g.n[0]) * size_t(g.n[1]);
    auto same = [&](size_t v) { return (inside[v] != 0) == (value != 0); };
    for (int k = 0; k < g.n[2]; ++k)
        for (int j = 0; j < g.n[1]; ++j)
            for (int i = 0; i < g.n[0]; ++i) {
                const size_t v = g.voxel(i, j, k);
                if (!same(v)) continue;
                if (!edges) {
                    if (i > 0 && same(v - sx)) parts.unite(uint32_t(v), uint32_t(v - sx));
                    if (j > 0 && same(v - sy)) parts.unite(uint32_t(v), uint32_t(v - sy));
                    if (k > 0 && same(v - sz)) parts.unite(uint32_t(v), uint32_t(v - sz));
                    continue;
                }
                for (int dz = -1; dz <= 0; ++dz)
                    for (int dy = -1; dy <= 1; ++dy)
                        for (int dx = -1; dx <= 1; ++dx) {
                            // The face and edge neighbours before v in voxel order.
                            if (dz == 0 && (dy > 0 || (dy == 0 && dx >= 0))) continue;
                            if (std::abs(dx) + std::abs(dy) + std::abs(dz) == 3) continue;
                            const int x = i + dx, y = j + dy, z = k + dz;
                            if (x < 0 || y < 0 || z < 0 || x >= g.n[0] || y >= g.n[1]) continue;
                            const size_t w = g.voxel(x, y, z);
                            if (same(w)) parts.unite(uint32_t(v), uint32_t(w));
                        }
            }
    return parts;
}

}  // namespace

void drop_small_parts(const Grid& g, std::vector<uint8_t>& inside, uint8_t value, size_t min_voxels, size_t& parts,
                      size_t& voxels) {
    UnionFind label = label_parts(g, inside, value, /*edges=*/false);
    std::vector<uint32_t> size(inside.size(), 0);  // by root
    for (size_t v = 0; v < inside.size(); ++v)
        if ((inside[v] != 0) == (value != 0)) ++size[label.find(uint32_t(v))];
    // The largest part stays (for the outside: the exterior, which holds the grid's outer layers).
    const uint32_t largest = size.empty() ? 0 : *std::max_element(size.begin(), size.end());
    auto small = [&](uint32_t n) { return n > 0 && n < min_voxels && n < largest; };
    for (size_t v = 0; v < inside.size(); ++v)
        if (size[v] > 0 && small(size[v])) ++parts;  // v is a root
    for (size_t v = 0; v < inside.size(); ++v)
        if ((inside[v] != 0) == (value != 0) && small(size[label.find(uint32_t(v))])) {
            inside[v] = value ? 0 : 1;
            ++voxels;
        }
}

long solid_euler_characteristic(const Grid& g, const std::vector<uint8_t>& inside) {
    // Each grid point, and the edges and faces that start at it toward +x, +y, +z, belongs to the union of
    // closed cubes when one of the voxels around it is inside. Points on the grid's border touch only outer
    // voxels, which are outside.
    // Points 1 .. n - 1 along each axis: the 8 voxels around each are all in the grid.
    const size_t sy = size_t(g.n[0]), sz = size_t(g.n[0]) * size_t(g.n[1]);
    const size_t offset[8] = {0, 1, sy, sy + 1, sz, sz + 1, sz + sy, sz + sy + 1};
    return tbb::parallel_reduce(
        tbb::blocked_range<int>(1, g.n[2]), 0L,
        [&](const tbb::blocked_range<int>& r, long sum) {
            for (int k = r.begin(); k != r.end(); ++k)
                for (int j = 1; j < g.n[1]; ++j)
                    for (int i = 1; i < g.n[0]; ++i) {
                        // The 8 voxels around point (i, j, k): bit (dx | dy << 1 | dz << 2) for voxel
                        // (i - 1 + dx, j - 1 + dy, k - 1 + dz).
                        const size_t base = g.voxel(i - 1, j - 1, k - 1);
                        unsigned around = 0;
                        for (int o = 0; o < 8; ++o)
                            if (inside[base + offset[o]]) around |= 1u << o;
                        if (!around) continue;
                        // Two voxels meeting at this point only (opposite corners of the block) are one piece of
                        // the union of closed cubes, but the mesh gives the point a vertex for each: counted as
                        // the mesh will have it.
                        const bool pinch = around == 0x81 || around == 0x42 || around == 0x24 || around == 0x18;
                        sum += pinch ? 2 : 1;  // the point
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
    UnionFind label = label_parts(g, inside, 1, /*edges=*/true);
    size_t parts = 0;
    for (size_t v = 0; v < inside.size(); ++v) parts += inside[v] && label.find(uint32_t(v)) == v;
    return parts;
}

}  // namespace rangequad::voxel
