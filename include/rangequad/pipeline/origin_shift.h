#pragma once
// Scenes far from the origin: the atlas keeps its positions in float (7 significant digits), so a part 1e6
// units away would be stored to 0.06 units, coarser than its pixels. The pipeline moves such a set next to the
// origin first (an exact change of the cameras' translations, in double) and moves the quads back at the end.
#include <memory>

#include "rangequad/core/range_image.h"
#include "rangequad/scene/scene_source.h"

namespace rangequad {

// The shift that brings `set` next to the origin: the centre of its samples' box when that centre lies
// farther from the origin than the box is across (where float positions start to lose digits the pixels
// need), else zero. Zero for a set without samples.
Vec3 far_origin_shift(const RangeImageSet& set);

// `set` with every camera moved by -shift (world' = world - shift); the samples are unchanged.
RangeImageSet shift_range_images(const RangeImageSet& set, const Vec3& shift);

// `source` seen in the shifted frame (world' = world - shift); answers every query of the SceneSource
// contract by shifting back. `source` must outlive the result. Thread-safe like `source`.
std::unique_ptr<SceneSource> shift_scene_source(const SceneSource& source, const Vec3& shift);

}  // namespace rangequad
