// libFuzzer target: OpenVDB grids through load_vdb_source (vdb_source.h), which takes a path (a scratch
// file), then the source's bounds and one ray through them.
#include "fuzz_input.h"
#include <vector>

#include "rangequad/scene/vdb_source.h"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
    static rangequad::fuzz::ScratchFile grid("grid.vdb");
    const std::string& path = grid.write(rangequad::fuzz::as_text(data, size));
    rangequad::fuzz::expect_only_input_errors([&] {
        const auto source = rangequad::load_vdb_source(path);
        const rangequad::Box3 box = source->bounds();
        if (box.isEmpty() || !box.min().allFinite() || !box.max().allFinite()) return;
        const rangequad::Vec3 centre = box.center(), size3 = box.sizes();
        rangequad::Ray ray;
        ray.origin = centre - rangequad::Vec3(size3.x() + 1.0, 0.0, 0.0);
        ray.direction = rangequad::Vec3(1.0, 0.0, 0.0);
        std::vector<rangequad::RayHit> hits;
        source->intersect_all(ray, 0.0, 2.0 * size3.x() + 2.0, hits);
    });
    return 0;
}
