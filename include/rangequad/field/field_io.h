#pragma once
// Writing a cross-field for a look in any viewer.
#include <string>

#include "rangequad/atlas/atlas.h"
#include "rangequad/field/atlas_field.h"

namespace rangequad {

// A PLY with, per kept triangle (every `stride`-th, to keep files small), the cross as two short line
// segments through its centroid (edges, grey), and every surface singularity as a coloured point (red: index
// +1/4, blue: -1/4, yellow: other). Segment length: `length` (scene units; 0 = 0.8 pixel footprints).
// Atomic. Throws IoError.
void write_field_ply(const Atlas& atlas, const AtlasField& field, const std::string& path, int stride = 1,
                     double length = 0.0);

}  // namespace rangequad

namespace rangequad {

// A PNG contact sheet of the field: each range image of hit layer 0 (up to `max_images`), shaded by normal,
// with the cross of every `stride`-th triangle drawn as two short dark strokes and the surface singularities
// as dots (red +1/4, blue -1/4, yellow other). Atomic. Throws IoError.
void write_field_preview_png(const Atlas& atlas, const AtlasField& field, const std::string& path, int max_images = 26,
                             int stride = 3);

}  // namespace rangequad
