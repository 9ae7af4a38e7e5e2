#pragma once
// The body of the EXR and PFM targets: range images through read_range_images (range_image_io.h), which takes
// paths, so the bytes go to a scratch file named with the format's extension, and an optional JSON sidecar in
// front of them ("{...}" NUL image) to another. What the reader returns must be a valid set whatever the
// bytes: a view that fails its own validation is a finding (abort).
#include <cstdio>
#include <cstdlib>
#include <string>

#include "fuzz_input.h"
#include "rangequad/io/range_image_io.h"

namespace rangequad::fuzz {

inline int read_range_images_from_bytes(const uint8_t* data, size_t size, ScratchFile& image, ScratchFile& sidecar) {
    const auto input = split_sidecar(as_text(data, size));
    RangeImageReadOptions options;
    if (!input.sidecar.empty()) options.sidecar_path = sidecar.write(input.sidecar);
    const std::string& path = image.write(input.image);
    RangeImageSet set;
    expect_only_input_errors([&] { set = read_range_images(path, options); });
    for (size_t v = 0; v < set.views.size(); ++v) {
        try {
            set.views[v].validate("fuzz: view " + std::to_string(v));
        } catch (const InputError& e) {
            std::fprintf(stderr, "the reader returned an invalid view: %s\n", e.what());
            std::abort();
        }
    }
    return 0;
}

}  // namespace rangequad::fuzz
