#pragma once
// PNG contact sheets of range image sets, for a person to look at.
#include <cstdint>
#include <string>
#include <vector>

#include "rangequad/core/range_image.h"

namespace rangequad {

enum class PreviewShading { Normal, Depth };

struct PreviewOptions {
    PreviewShading shading = PreviewShading::Normal;  // Normal: RGB from the world normal; Depth: grey ramp
    int tile_size = 160;        // pixels of the longer side of each tile (images are resampled)
    int max_layers = 4;         // per view, the first layers are shown side by side; 0 = all
    // Views with parametric coordinates (RangeView::uv): a checkerboard of their integer grid over the
    // shading, cells of one parametric unit, those with odd floor(U) + floor(V) darkened.
    bool uv_checkerboard = true;
};

// One tile per range image (view, layer), a view's layers side by side, the views in rows (about 3:2 across), labelled by view and layer index; missing samples
// are drawn in a neutral background colour, samples with NaN uv without the checkerboard. Written
// atomically. Throws IoError.
void write_preview_png(const RangeImageSet& set, const std::string& path, const PreviewOptions& options = {});

// Writes an 8-bit RGB image (rgb has 3 * width * height bytes, rows from the top). Atomic. Throws IoError.
void write_png_rgb(const std::string& path, int width, int height, const std::vector<uint8_t>& rgb);

}  // namespace rangequad
