// libFuzzer target: the OBJ reader, in memory (src/io/mesh_parse.h), and the invariants every reader
// promises: faces of at least 3 corners whose indices name vertices of the mesh, uv empty or one per vertex.
#include <cstdlib>

#include "fuzz_input.h"
#include "io/mesh_parse.h"
#include "mesh_invariants.h"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
    const std::string bytes(rangequad::fuzz::as_text(data, size));
    rangequad::fuzz::expect_only_input_errors([&] {
        rangequad::fuzz::check_mesh_invariants(rangequad::mesh_io_detail::read_obj("fuzz.obj", bytes));
    });
    return 0;
}
