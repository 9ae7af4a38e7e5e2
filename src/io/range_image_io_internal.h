#pragma once
// Shared pieces of the range image readers (internal to src/io/, not installed): the JSON sidecar and the
// per-format readers that read_range_images() dispatches to.
#include <cmath>
#include <optional>
#include <string>
#include <vector>

#include "rangequad/core/camera.h"
#include "rangequad/core/range_image.h"

namespace rangequad::io_detail {

// The camera of an image file that carries none, read from its JSON sidecar (fields: docs/range-image-input.md).
struct SidecarCamera {
    Camera camera;                    // width / height are 0 unless the sidecar gives them
    bool has_size = false;            // the sidecar gave width and height: check them against the image
    float invalid_value = 0.0f;       // depth meaning "no hit" (besides +-inf and NaN)
    bool has_invalid_value = false;   // the sidecar set invalid_value explicitly
};

struct Sidecar {
    std::string path;
    // One camera for every part / image, or (sidecar with a "views" array) one per part, in order.
    std::vector<SidecarCamera> cameras;

    // The camera for part `index` of an image `width` x `height`; throws InputError naming the sidecar and
    // the field if the size differs or there is no entry for that part. `image` names the image in messages.
    SidecarCamera camera_for(size_t index, size_t part_count, int width, int height, const std::string& image) const;
};

// Parses a sidecar file. Throws IoError (missing / unreadable), InputError (malformed JSON with line and column,
// a missing or mistyped field, naming the file and the field).
Sidecar read_sidecar(const std::string& path);

// The sidecar to use for `image_path`: `explicit_path` if not empty, else "<stem>.json" beside the image if it
// exists; nullopt if there is none.
std::optional<Sidecar> find_sidecar(const std::string& image_path, const std::string& explicit_path);

// Converts a byte offset into `text` to a 1-based line and column.
void line_and_column(const std::string& text, size_t byte_offset, size_t& line, size_t& column);

// Per-format readers. `sidecar_path` as in RangeImageReadOptions. The views get view_index 0, 1, ... in file
// order; the caller renumbers them when it merges several files.
RangeImageSet read_exr_file(const std::string& path, const std::string& sidecar_path);
RangeImageSet read_pfm_file(const std::string& path, const std::string& sidecar_path);

// Whether the depth value is a hit: finite and not the invalid value.
inline bool is_valid_depth(float depth, float invalid_value) { return std::isfinite(depth) && depth != invalid_value; }

// Throws IoError "PATH: no such file" if `path` does not exist, "PATH: is a folder" etc.
void require_regular_file(const std::string& path);

}  // namespace rangequad::io_detail
