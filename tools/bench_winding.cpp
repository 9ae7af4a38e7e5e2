// Benchmark (not a test): the winding-number grid of a ~1M-triangle mesh at 256 voxels across (time and
// memory), against the direct O(n) sum on a sample of points. Usage: rangequad_bench_winding [triangles/2^20]
#include <sys/resource.h>

#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <random>

#include "rangequad/scene/winding_number.h"
#include "rangequad/scene/winding_source.h"

using namespace rangequad;

namespace {

double now() { return std::chrono::duration<double>(std::chrono::steady_clock::now().time_since_epoch()).count(); }
double max_rss_mb() {
    rusage u{};
    getrusage(RUSAGE_SELF, &u);
    return double(u.ru_maxrss) / 1024.0;
}

// A bumpy UV sphere with 2 * nu * nv triangles (closed; the pole triangles are degenerate slivers).
TriangleMesh bumpy_sphere(int nu, int nv) {
    TriangleMesh m;
    const double pi = 3.14159265358979323846;
    for (int j = 0; j <= nv; ++j)
        for (int i = 0; i < nu; ++i) {
            const double th = pi * j / nv, ph = 2 * pi * i / nu;
            const double r = 1 + 0.1 * std::sin(5 * th) * std::sin(4 * ph);
            m.vertices.push_back(r * Vec3(std::sin(th) * std::cos(ph), std::sin(th) * std::sin(ph), std::cos(th)));
        }
    auto id = [&](int i, int j) { return uint32_t(j * nu + (i % nu)); };
    for (int j = 0; j < nv; ++j)
        for (int i = 0; i < nu; ++i) {
            m.triangles.push_back({id(i, j), id(i, j + 1), id(i + 1, j + 1)});
            m.triangles.push_back({id(i, j), id(i + 1, j + 1), id(i + 1, j)});
        }
    return m;
}

}  // namespace

int main(int argc, char** argv) {
    const double scale = argc > 1 ? std::atof(argv[1]) : 1.0;
    const int nv = int(std::round(512 * std::sqrt(scale))), nu = 2 * nv;
    const TriangleMesh mesh = bumpy_sphere(nu, nv);
    std::printf("mesh: %zu triangles, %zu vertices; peak RSS %.0f MB\n", mesh.triangles.size(), mesh.vertices.size(),
                max_rss_mb());

    double t = now();
    const WindingNumber w(mesh);
    std::printf("hierarchy: %zu nodes in %.2f s; peak RSS %.0f MB\n", w.node_count(), now() - t, max_rss_mb());

    std::mt19937 rng(1);
    std::uniform_real_distribution<double> u(-1.3, 1.3);
    std::vector<Vec3> points(64);
    for (auto& p : points) p = Vec3(u(rng), u(rng), u(rng));
    t = now();
    std::vector<double> direct(points.size());
    for (size_t i = 0; i < points.size(); ++i) direct[i] = winding_number_direct(mesh, points[i]);
    const double direct_s = (now() - t) / double(points.size());
    t = now();
    double worst = 0;
    for (size_t i = 0; i < points.size(); ++i) worst = std::max(worst, std::abs(w(points[i]) - direct[i]));
    const double fast_s = (now() - t) / double(points.size());
    std::printf("per point (one thread): direct %.3g ms, fast %.3g us (%.0fx); worst |fast - direct| %.2g\n",
                direct_s * 1e3, fast_s * 1e6, direct_s / fast_s, worst);

    WindingSourceOptions o;
    o.resolution = 256;
    WindingGridStats st;
    t = now();
    const auto source = make_winding_source(mesh, o, "bumpy sphere", &st);
    const double total = now() - t;
    std::printf("grid at %d voxels across (voxel %.4g): %.2f s in all (clean + hierarchy %.2f, samples %.2f, grid %.2f)\n",
                o.resolution, st.voxel_size, total, st.seconds_bvh, st.seconds_samples, st.seconds_grid);
    std::printf("  %zu dense blocks (%zu voxel samples), %zu inside tiles, %zu corner samples, %.1f MB of samples; "
                "peak RSS %.0f MB\n",
                st.dense_blocks, st.voxel_samples, st.inside_tiles, st.corner_samples, double(st.bytes) / 1048576.0,
                max_rss_mb());
    std::printf("  the same samples by direct summation would take about %.0f s on one thread\n",
                double(st.voxel_samples + st.corner_samples) * direct_s);
    return 0;
}
