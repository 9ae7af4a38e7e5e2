#pragma once
// Internal to the voxel quads (voxel_quads.h): the voxel grid, and the steps that fix the voxel solid's
// topology where features are thinner than a voxel (voxel_thin_features.cpp). Not part of the public API.
#include <cstddef>
#include <cstdint>
#include <vector>

#include "rangequad/core/geometry.h"
#include "rangequad/scene/scene_source.h"

namespace rangequad::voxel {

// Voxel (i, j, k) has its centre at origin + (i + 1/2, j + 1/2, k + 1/2) h; grid point (i, j, k) (a voxel
// corner) sits at origin + (i, j, k) h. The outer two layers of voxels are always outside.
struct Grid {
    Vec3 origin = Vec3::Zero();
    double h = 1.0;
    int n[3] = {0, 0, 0};
    size_t voxel(int i, int j, int k) const { return size_t(i) + size_t(n[0]) * (size_t(j) + size_t(n[1]) * size_t(k)); }
    void coords(size_t v, int c[3]) const {
        c[0] = int(v % size_t(n[0]));
        c[1] = int((v / size_t(n[0])) % size_t(n[1]));
        c[2] = int(v / (size_t(n[0]) * size_t(n[1])));
    }
    // Not in the outer two layers (which stay outside).
    bool interior(const int c[3]) const {
        return c[0] >= 2 && c[1] >= 2 && c[2] >= 2 && c[0] < n[0] - 2 && c[1] < n[1] - 2 && c[2] < n[2] - 2;
    }
    uint64_t point(int i, int j, int k) const {
        return uint64_t(i) + uint64_t(n[0] + 1) * (uint64_t(j) + uint64_t(n[1] + 1) * uint64_t(k));
    }
    Vec3 centre(int i, int j, int k) const { return origin + h * Vec3(i + 0.5, j + 0.5, k + 0.5); }
    Vec3 point_position(uint64_t id) const {
        const uint64_t nx = uint64_t(n[0] + 1), ny = uint64_t(n[1] + 1);
        return origin + h * Vec3(double(id % nx), double((id / nx) % ny), double(id / (nx * ny)));
    }
    size_t voxel_count() const { return size_t(n[0]) * size_t(n[1]) * size_t(n[2]); }
};

// Which of a voxel's 8 octant centres (at +-h/4 from its centre; bit o: +x if o & 1, +y if o & 2, +z if o & 4)
// are inside the solid: the solid sampled at twice the grid's resolution. Sampled only where the voxel is
// within reach of the surface (|distance| below half its diagonal); elsewhere all octants take the centre's side.
std::vector<uint8_t> octant_masks(const Grid& g, const SceneSource& surface, const std::vector<uint8_t>& inside,
                                  const std::vector<float>& distance);

// Pieces of parts thinner than a voxel joined (see voxel_thin_features.cpp). Returns the voxels made inside.
size_t join_thin_parts(const Grid& g, const std::vector<uint8_t>& octants, std::vector<uint8_t>& inside, std::vector<float>& distance);

struct SubvoxelTopologyStats {
    size_t handles = 0, handle_voxels = 0;  // thin bars kept: chains made inside that each close a loop
    size_t tunnels = 0, tunnel_voxels = 0;  // narrow holes kept: chains made outside that each open one
};

// Handles and tunnels the finer sampling sees but the voxel centres miss, restored (see voxel_thin_features.cpp).
SubvoxelTopologyStats keep_subvoxel_handles(const Grid& g, const std::vector<uint8_t>& octants, std::vector<uint8_t>& inside,
                                            std::vector<float>& distance);

// Parts thinner than a voxel that end (tips, fins, thin walls), grown back from the body where the octant
// samples see them, keeping the topology (see voxel_thin_features.cpp). Returns the voxels made inside.
size_t grow_thin_tips(const Grid& g, const std::vector<uint8_t>& octants, std::vector<uint8_t>& inside, std::vector<float>& distance);

// Face-connected parts of `value` (1: inside, 0: outside) with fewer than min_voxels voxels switch sides,
// unless they are the largest part of that value (for the outside: the exterior). Adds to parts and voxels.
void drop_small_parts(const Grid& g, std::vector<uint8_t>& inside, uint8_t value, size_t min_voxels, size_t& parts,
                      size_t& voxels);

// Euler characteristic of the union of the inside voxels as closed cubes (points - edges + faces - cubes),
// with a point where two voxels meet at a corner only counted twice, as the mesh splits it: for a solid whose
// boundary is a closed surface, half the surface's (1 - genus per part, +1 per cavity).
long solid_euler_characteristic(const Grid& g, const std::vector<uint8_t>& inside);

// Parts of the inside voxels as the mesh makes them: cubes meeting in a face or an edge are one part (the
// mesh fills edge contacts), cubes meeting at a corner only are two (the mesh splits the point).
size_t solid_part_count(const Grid& g, const std::vector<uint8_t>& inside);

// The grid at twice the resolution (same origin, half the spacing), and the solid its octant samples show.
Grid fine_grid(const Grid& g);
std::vector<uint8_t> fine_solid(const Grid& g, const std::vector<uint8_t>& octants);

}  // namespace rangequad::voxel
