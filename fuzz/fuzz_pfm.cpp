// libFuzzer target: PFM range images through read_range_images (range_image_io.h), which takes paths: the
// bytes go to a scratch file, and an optional JSON sidecar in front of them ("{...}" NUL image) to another.
#include "fuzz_input.h"
#include "rangequad/io/range_image_io.h"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
    static rangequad::fuzz::ScratchFile image("image.pfm"), sidecar("image.json");
    const auto input = rangequad::fuzz::split_sidecar(rangequad::fuzz::as_text(data, size));
    rangequad::RangeImageReadOptions options;
    if (!input.sidecar.empty()) options.sidecar_path = sidecar.write(input.sidecar);
    const std::string& path = image.write(input.image);
    rangequad::RangeImageSet set;
    rangequad::fuzz::expect_only_input_errors([&] { set = rangequad::read_range_images(path, options); });
    // What the reader returns must be a valid set whatever the bytes (a failed check here is a finding).
    for (size_t v = 0; v < set.views.size(); ++v) {
        try {
            set.views[v].validate("fuzz: view " + std::to_string(v));
        } catch (const rangequad::InputError& e) {
            std::fprintf(stderr, "the reader returned an invalid view: %s\n", e.what());
            std::abort();
        }
    }
    return 0;
}
