#include "rangequad/scene/scene_source.h"

#include "rangequad/core/error.h"

namespace rangequad {

double SceneSource::signed_distance(const Vec3&) const {
    throw Error(description() + ": this source cannot evaluate a signed distance");
}

Vec3 SceneSource::closest_point(const Vec3&) const {
    throw Error(description() + ": this source cannot compute closest points");
}

}  // namespace rangequad
