// The scene library (scenes/): enough documented scenes, every spec readable, and the topology each one
// expects (components, genus) true of the solid itself, checked independently of the pipeline by the
// Euler characteristic of a fine voxelization of its signed distance.
#include <gtest/gtest.h>

#include <atomic>
#include <filesystem>
#include <numeric>
#include <queue>

#include <tbb/parallel_for.h>

#include "rangequad/pipeline/regression.h"
#include "rangequad/scene/load_scene.h"

using namespace rangequad;
namespace fs = std::filesystem;

namespace {

// Topology of the union X of closed voxel cubes whose centres are inside the solid.
struct VoxelTopology {
    long long euler_characteristic = 0;  // of X: vertices - edges + faces - cubes of its cell complex
    int solids = 0;                      // components of X (cubes sharing a vertex are joined)
    int cavities = 0;                    // bounded components of the complement (joined across faces)
    // The boundary of X is the disjoint union of solids + cavities closed surfaces S_i, and
    // sum_i (1 - genus_i) = euler_characteristic (since chi(boundary) = 2 chi(X) for a 3-manifold).
};

VoxelTopology voxel_topology(const SceneSource& source, double voxel) {
    Box3 b = source.bounds();
    const Vec3 lo = b.min() - Vec3::Constant(2.0 * voxel);
    const Vec3 size = b.max() - b.min() + Vec3::Constant(4.0 * voxel);
    const int nx = int(std::ceil(size.x() / voxel)), ny = int(std::ceil(size.y() / voxel)), nz = int(std::ceil(size.z() / voxel));
    auto id = [&](int i, int j, int k) { return (size_t(k) * ny + j) * nx + i; };
    std::vector<uint8_t> in(size_t(nx) * ny * nz, 0);
    tbb::parallel_for(0, nz, [&](int k) {
        for (int j = 0; j < ny; ++j)
            for (int i = 0; i < nx; ++i)
                in[id(i, j, k)] = source.signed_distance(lo + voxel * Vec3(i + 0.5, j + 0.5, k + 0.5)) < 0.0;
    });
    // Components by flood fill: inside with 26 neighbours, outside with 6 (the closed cubes of X touch across
    // vertices, the open complement only across faces). Returns the component sizes by label.
    std::vector<int> label(in.size(), -1);
    auto label_all = [&](std::vector<size_t>& sizes, std::vector<uint8_t>& solid_of) {
        std::fill(label.begin(), label.end(), -1);
        sizes.clear(), solid_of.clear();
        for (size_t start = 0; start < in.size(); ++start) {
            if (label[start] >= 0) continue;
            const bool solid = in[start] != 0;
            const int l = int(sizes.size());
            size_t count = 0;
            std::queue<size_t> q;
            q.push(start);
            label[start] = l;
            while (!q.empty()) {
                const size_t s = q.front();
                q.pop();
                ++count;
                const int i = int(s % nx), j = int((s / nx) % ny), k = int(s / (size_t(nx) * ny));
                for (int dk = -1; dk <= 1; ++dk)
                    for (int dj = -1; dj <= 1; ++dj)
                        for (int di = -1; di <= 1; ++di) {
                            if (!solid && std::abs(di) + std::abs(dj) + std::abs(dk) != 1) continue;
                            const int x = i + di, y = j + dj, z = k + dk;
                            if (x < 0 || y < 0 || z < 0 || x >= nx || y >= ny || z >= nz) continue;
                            const size_t n = id(x, y, z);
                            if (label[n] >= 0 || bool(in[n]) != solid) continue;
                            label[n] = l;
                            q.push(n);
                        }
            }
            sizes.push_back(count);
            solid_of.push_back(solid);
        }
    };
    // Specks of a few voxels are sampling noise (an air voxel walled in at a sharp concave crease), not
    // parts of the scene, whose smallest features span hundreds: they take the other side.
    std::vector<size_t> sizes;
    std::vector<uint8_t> solid_of;
    label_all(sizes, solid_of);
    bool flipped = false;
    for (size_t s = 0; s < in.size(); ++s)
        if (sizes[label[s]] < 27) in[s] = !in[s], flipped = true;
    if (flipped) label_all(sizes, solid_of);
    VoxelTopology t;
    int outside = 0;
    for (size_t l = 0; l < sizes.size(); ++l) (solid_of[l] ? t.solids : outside)++;
    auto inside = [&](int i, int j, int k) {
        return i >= 0 && j >= 0 && k >= 0 && i < nx && j < ny && k < nz && in[id(i, j, k)];
    };
    // Cells of the complex: lattice vertex (i, j, k) is the corner shared by cubes i-1..i etc.; a cell belongs
    // to X when any cube having it as a face is inside. Cell of type (a, b, c), a, b, c in {0, 1}: extends
    // along the axes with 1; its cubes are offsets {-1, 0} along the other axes.
    long long chi = 0;
    for (int type = 0; type < 8; ++type) {
        const int a = type & 1, bb = (type >> 1) & 1, c = (type >> 2) & 1;
        const int dim = a + bb + c;
        std::vector<long long> per_slice(size_t(nz) + 1, 0);  // integer sums: any order gives the same total
        tbb::parallel_for(0, nz + 1, [&](int k) {
            long long n = 0;
            for (int j = 0; j <= ny; ++j)
                for (int i = 0; i <= nx; ++i) {
                    bool any = false;
                    for (int dk = c ? 0 : -1; dk <= 0 && !any; ++dk)
                        for (int dj = bb ? 0 : -1; dj <= 0 && !any; ++dj)
                            for (int di = a ? 0 : -1; di <= 0 && !any; ++di) any = inside(i + di, j + dj, k + dk);
                    n += any;
                }
            per_slice[k] = n;
        });
        const long long count = std::accumulate(per_slice.begin(), per_slice.end(), 0LL);
        chi += (dim % 2 == 0 ? 1 : -1) * count;
    }
    t.euler_characteristic = chi;
    t.cavities = outside - 1;  // the padding makes the unbounded outside one component
    return t;
}

std::vector<RegressionScene> library() { return collect_regression_scenes({RQ_SCENES_DIR}); }

}  // namespace

TEST(SceneLibrary, HasFifteenDocumentedScenesWithReadableSpecs) {
    const auto scenes = library();
    EXPECT_GE(scenes.size(), 15u);
    size_t fast = 0;
    for (const auto& s : scenes) {
        EXPECT_TRUE(s.error.empty()) << s.spec_file << ": " << s.error;
        EXPECT_TRUE(s.has_spec) << s.name;
        EXPECT_GE(s.description.size(), 40u) << s.name << " needs a description";
        fast += s.spec.fast;
        // Inputs outside scenes/ (the shared data) may be absent on a machine without it; ours must exist.
        if (s.input.find("shared/scenes-data") == std::string::npos) EXPECT_TRUE(fs::exists(s.input)) << s.input;
    }
    EXPECT_GE(fast, 2u);
}

// The expectations are analytic truth, not copied output: the components and the genus sum each scene states
// agree with a voxelization of its solid at 1/128 of its size (its reference's when it has one, e.g. the
// box a broken mesh was made from). Sources without a sign (triangle soups) are skipped.
TEST(SceneLibrary, ExpectedTopologyIsTheSolidsOwn) {
    size_t checked = 0;
    for (const auto& s : library()) {
        const RegressionExpectations& e = s.spec.expect;
        if (!e.genus) continue;
        std::string truth = s.input;
        if (!s.spec.reference.empty() && fs::path(s.spec.reference).extension() == ".json") truth = s.spec.reference;
        const std::string ext = fs::path(truth).extension().string();
        if (ext != ".json" && ext != ".csg" && ext != ".vdb") continue;
        if (!fs::exists(truth)) continue;
        const LoadedScene loaded = load_scene(truth);
        const Vec3 size = loaded.source->bounds().sizes();
        const VoxelTopology t = voxel_topology(*loaded.source, size.maxCoeff() / 128.0);
        long long genus_sum = 0;
        for (int g : *e.genus) genus_sum += 1 - g;
        EXPECT_EQ(size_t(t.solids + t.cavities), e.genus->size())
            << s.name << ": " << t.solids << " solids, " << t.cavities << " cavities";
        EXPECT_EQ(t.euler_characteristic, genus_sum) << s.name << ": voxel Euler characteristic";
        ++checked;
    }
    EXPECT_GE(checked, 14u);
}

// The voxel count itself, on solids whose topology is known: it must be able to tell them apart.
TEST(SceneLibrary, VoxelTopologyTellsKnownSolidsApart) {
    struct Case {
        const char* json;
        int solids, cavities;
        long long chi;
    } cases[] = {
        {R"({"root": {"type": "sphere", "radius": 1}})", 1, 0, 1},
        {R"({"root": {"type": "torus", "major_radius": 1, "minor_radius": 0.3}})", 1, 0, 0},
        {R"({"root": {"type": "difference", "children": [{"type": "sphere", "radius": 1}, {"type": "sphere", "radius": 0.6}]}})", 1, 1, 2},
        {R"({"root": {"type": "union", "children": [{"type": "torus", "major_radius": 1, "minor_radius": 0.3, "center": [-0.9, 0, 0]},
                                                    {"type": "torus", "major_radius": 1, "minor_radius": 0.3, "center": [0.9, 0, 0]}]}})", 1, 0, -1},
    };
    for (const auto& c : cases) {
        const CsgSource source(parse_scene_json(c.json, "case.json").root, "case");
        const VoxelTopology t = voxel_topology(source, source.bounds().sizes().maxCoeff() / 100.0);
        EXPECT_EQ(t.solids, c.solids) << c.json;
        EXPECT_EQ(t.cavities, c.cavities) << c.json;
        EXPECT_EQ(t.euler_characteristic, c.chi) << c.json;
    }
}
