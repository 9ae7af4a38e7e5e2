// libFuzzer target: OpenSCAD .csg text (openscad.h), parsed and converted in memory, the tree then probed.
#include "fuzz_input.h"
#include "rangequad/scene/openscad.h"
#include "sdf_probe.h"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
    const std::string text(rangequad::fuzz::as_text(data, size));
    rangequad::fuzz::expect_only_input_errors([&] {
        const rangequad::SdfNodePtr root = rangequad::parse_openscad_csg(text, "fuzz.csg");
        if (root) rangequad::fuzz::probe_sdf(*root);
    });
    return 0;
}
