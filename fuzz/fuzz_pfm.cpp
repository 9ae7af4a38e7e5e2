// libFuzzer target: PFM range images (and their sidecar) through read_range_images; see range_image_target.h.
#include "range_image_target.h"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
    static rangequad::fuzz::ScratchFile image("image.pfm"), sidecar("image.json");
    return rangequad::fuzz::read_range_images_from_bytes(data, size, image, sidecar);
}
