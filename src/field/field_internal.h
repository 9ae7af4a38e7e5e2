#pragma once
// Shared by the field stage's sources; not installed.
#include "rangequad/core/geometry.h"

namespace rangequad::field_detail {

struct TangentFrame {
    Vec3 e1, e2;  // e1 deterministic from the normal, e2 = n x e1
};

// The local frame of a unit normal n.
TangentFrame tangent_frame(const Vec3& n);

}  // namespace rangequad::field_detail
