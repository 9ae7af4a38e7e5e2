// libFuzzer target: DXF text (dxf_import.h) read into rings with OpenSCAD's default fragment settings and with
// fine ones, every ring checked against the header's promise.
#include <cmath>

#include "fuzz_input.h"
#include "rangequad/scene/dxf_import.h"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
    const std::string text(rangequad::fuzz::as_text(data, size));
    for (const double fn : {0.0, 64.0}) {
        rangequad::DxfImportOptions options;
        options.fn = fn;
        rangequad::fuzz::expect_only_input_errors([&] {
            for (const auto& ring : rangequad::parse_dxf_rings(text, "fuzz.dxf", options)) {
                if (ring.size() < 3) std::abort();
                for (size_t i = 0; i < ring.size(); ++i)
                    if (!ring[i].allFinite() || ring[i] == ring[(i + 1) % ring.size()]) std::abort();
            }
        });
    }
    return 0;
}
