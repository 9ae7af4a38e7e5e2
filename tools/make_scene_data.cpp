// rangequad_make_scene_data SCENES_DIR: regenerates the derived scene files of scenes/ (scripts/make_scene_data.sh):
//   torus_levelset.vdb  the level set of torus.json (OpenVDB FloatGrid, voxel 0.07, narrow band 3 voxels)
//   torus_soup.obj      a triangle soup of the same torus (32 x 12 cells): no shared vertices, every corner
//                       moved by up to 1e-4 of the diagonal, triangles shuffled, 5% of them twice (half of
//                       those with the opposite winding). Fixed seed: the files are the same on every run.
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <string>
#include <vector>

#include "rangequad/core/atomic_file.h"
#include "rangequad/core/error.h"
#include "rangequad/scene/load_scene.h"
#include "rangequad/scene/vdb_source.h"

using namespace rangequad;

namespace {

constexpr double kPi = 3.14159265358979323846;

// A small fixed-seed generator (the files must not change between runs or platforms).
struct Lcg {
    uint64_t s;
    double uniform() {  // [0, 1)
        s = s * 6364136223846793005ull + 1442695040888963407ull;
        return double(s >> 11) * 0x1.0p-53;
    }
};

void write_torus_soup(const std::string& path, double big, double small) {
    const int nu = 32, nv = 12;
    auto point = [&](int i, int j) {
        const double u = 2.0 * kPi * i / nu, v = 2.0 * kPi * j / nv;
        return Vec3((big + small * std::cos(v)) * std::cos(u), (big + small * std::cos(v)) * std::sin(u), small * std::sin(v));
    };
    std::vector<std::array<Vec3, 3>> tris;
    for (int i = 0; i < nu; ++i)
        for (int j = 0; j < nv; ++j) {
            // Counter-clockwise seen from outside: u grows around z, v around the tube.
            tris.push_back({point(i, j), point(i + 1, j), point(i + 1, j + 1)});
            tris.push_back({point(i, j), point(i + 1, j + 1), point(i, j + 1)});
        }
    Lcg rng{2026};
    const double diagonal = 2.0 * std::sqrt(2.0 * (big + small) * (big + small) + small * small);
    const size_t base = tris.size();
    for (size_t t = 0; t < base; ++t)
        if (rng.uniform() < 0.05) {
            auto d = tris[t];
            if (rng.uniform() < 0.5) std::swap(d[1], d[2]);
            tris.push_back(d);
        }
    for (size_t t = tris.size(); t > 1; --t) std::swap(tris[t - 1], tris[size_t(rng.uniform() * double(t))]);
    for (auto& t : tris)
        for (auto& p : t) {
            Vec3 dir(rng.uniform() - 0.5, rng.uniform() - 0.5, rng.uniform() - 0.5);
            if (dir.norm() < 1e-6) dir = Vec3::UnitX();
            p += dir.normalized() * (rng.uniform() * 1e-4 * diagonal);
        }
    write_file_atomically(path, [&](const std::string& temp) {
        std::FILE* f = std::fopen(temp.c_str(), "wb");
        if (!f) throw IoError(path + ": cannot open for writing");
        std::fprintf(f, "# torus R = %g, r = %g as a triangle soup: made by rangequad_make_scene_data (tools/make_scene_data.cpp)\n", big, small);
        for (const auto& t : tris)
            for (const auto& p : t) std::fprintf(f, "v %.6f %.6f %.6f\n", p.x(), p.y(), p.z());
        for (size_t t = 0; t < tris.size(); ++t) std::fprintf(f, "f %zu %zu %zu\n", 3 * t + 1, 3 * t + 2, 3 * t + 3);
        if (std::fclose(f) != 0) throw IoError(path + ": write failed");
    });
    std::printf("wrote %s (%zu triangles)\n", path.c_str(), tris.size());
}

}  // namespace

int main(int argc, char** argv) {
    if (argc != 2) {
        std::fprintf(stderr, "usage: rangequad_make_scene_data SCENES_DIR\n");
        return 2;
    }
    const std::string dir = argv[1];
    try {
        const LoadedScene torus = load_scene(dir + "/torus.json");
        const SceneSource& s = *torus.source;
        write_level_set_vdb([&](const Vec3& p) { return s.signed_distance(p); }, s.bounds(), 0.07, dir + "/torus_levelset.vdb",
                            "torus");
        std::printf("wrote %s/torus_levelset.vdb\n", dir.c_str());
        write_torus_soup(dir + "/torus_soup.obj", 1.0, 0.35);
    } catch (const std::exception& e) {
        std::fprintf(stderr, "rangequad_make_scene_data: %s\n", e.what());
        return 1;
    }
    return 0;
}
