#pragma once
// An indexed triangle mesh as read from a file: no connectivity is assumed (soups, non-manifold edges and
// duplicated faces are all representable).
#include <array>
#include <cstdint>
#include <vector>

#include "rangequad/core/geometry.h"

namespace rangequad {

struct TriangleMesh {
    std::vector<Vec3> vertices;
    std::vector<std::array<uint32_t, 3>> triangles;

    Box3 bounds() const {
        Box3 b;
        for (const auto& v : vertices) b.extend(v);
        return b;
    }
};

}  // namespace rangequad
