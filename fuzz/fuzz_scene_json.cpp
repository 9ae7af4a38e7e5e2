// libFuzzer target: JSON scene files (scene_file.h), parsed in memory, the tree then probed (sdf_probe.h).
#include "fuzz_input.h"
#include "rangequad/scene/scene_file.h"
#include "sdf_probe.h"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
    const std::string text(rangequad::fuzz::as_text(data, size));
    rangequad::fuzz::expect_only_input_errors([&] {
        const rangequad::SceneFile scene = rangequad::parse_scene_json(text, "fuzz.json");
        if (scene.root) rangequad::fuzz::probe_sdf(*scene.root);
    });
    return 0;
}
