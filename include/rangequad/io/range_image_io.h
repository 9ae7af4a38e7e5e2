#pragma once
// Reading and writing range image sets.
//
// Written files: one multi-part OpenEXR file, one deep scanline part per view holding every hit of each pixel
// front to back (channels Z, N.X, N.Y, N.Z; float32), the view's camera in the part's header
// (docs/range-image-input.md, "Files written by rangequad", documents every attribute). Read: those files
// bit-exactly, and range images made elsewhere: flat or deep EXR depth images (one or several parts), and PFM
// depth maps, with the camera in the EXR's attributes or in a JSON sidecar (docs/range-image-input.md
// documents the sidecar fields).
#include <cstddef>
#include <string>

#include "rangequad/core/range_image.h"

namespace rangequad {

// The largest range image the readers accept, per view (EXR part or PFM file): more is refused with an
// InputError naming the file and the size, before anything is allocated, so a header that claims a huge image
// costs nothing. 2^25 pixels is 8192 x 4096 (a 4K render has 8.3M); 2^26 samples is two hits per pixel of
// the largest image; no side may exceed 65536 pixels.
constexpr int kMaxRangeImageSide = 65536;
constexpr size_t kMaxRangeImagePixels = size_t(1) << 25;
constexpr size_t kMaxRangeImageSamples = size_t(1) << 26;

// Writes the set to `path` (an .exr) through a temporary file, so a failure leaves no partial file.
// Throws IoError if the file cannot be written.
void write_range_images_exr(const RangeImageSet& set, const std::string& path);

struct RangeImageReadOptions {
    // JSON sidecar with the camera, for a single image file; empty: "<file without extension>.json" beside
    // the image if it exists (required when the file itself carries no camera).
    std::string sidecar_path;
};

// Reads a range image set from:
//   - an .exr written by write_range_images_exr, or any flat / deep EXR depth image (every part is a view;
//     in a flat part, each depth channel Z, Z1, Z2, ... or layer "k.Z" is one hit layer),
//   - a .pfm depth map (with its sidecar),
//   - a list file (.txt or .lst: one image path per line, relative to the list file; '#' starts a comment),
//   - a folder (every .exr and .pfm inside, sorted by name).
// Several files become the views of one set, in order. Throws InputError (bad content, naming the file and
// the attribute or field) or IoError (missing, unreadable or truncated file).
RangeImageSet read_range_images(const std::string& path, const RangeImageReadOptions& options = {});

// Whether `path` looks like range image input (by extension, or a folder).
bool is_range_image_path(const std::string& path);

// Writes every sample of the set as a binary PLY point cloud with normals (x y z nx ny nz, float32), for a
// look in any viewer. Atomic like write_range_images_exr.
void write_points_ply(const RangeImageSet& set, const std::string& path);

}  // namespace rangequad
