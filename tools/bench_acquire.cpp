// Acquisition benchmark: hits per second and peak memory for one input, as the median of several runs.
// Usage: rangequad_bench INPUT [--views N] [--resolution R] [--runs K] [--threads T]
// Prints one JSON line. scripts/bench.sh runs it for every source kind (one process each, so that the
// peak memory is the input's own).
#include <sys/resource.h>

#include <algorithm>
#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <memory>
#include <string>
#include <vector>

#include <tbb/global_control.h>

#include "rangequad/acquire/acquire.h"
#include "rangequad/core/error.h"
#include "rangequad/scene/load_scene.h"

using namespace rangequad;

int main(int argc, char** argv) {
    if (argc < 2 || std::strcmp(argv[1], "--help") == 0) {
        std::fprintf(stderr, "usage: %s INPUT [--views N] [--resolution R] [--runs K] [--threads T]\n", argv[0]);
        return 2;
    }
    std::string input = argv[1];
    if (input == "default") input.clear();
    AcquisitionOptions o;
    o.resolution = 256;
    int runs = 5, threads = 0;
    for (int i = 2; i + 1 < argc; i += 2) {
        const std::string k = argv[i];
        const int v = std::atoi(argv[i + 1]);
        if (k == "--views") o.views = v;
        else if (k == "--resolution") o.resolution = v;
        else if (k == "--runs") runs = std::max(1, v);
        else if (k == "--threads") threads = v;
        else {
            std::fprintf(stderr, "unknown option %s\n", k.c_str());
            return 2;
        }
    }
    std::unique_ptr<tbb::global_control> limit;
    if (threads > 0) limit = std::make_unique<tbb::global_control>(tbb::global_control::max_allowed_parallelism, threads);
    try {
        const auto t0 = std::chrono::steady_clock::now();
        LoadedScene scene = load_scene(input);
        const double load_s = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
        std::vector<double> seconds;
        size_t hits = 0, rays = 0;
        for (int r = 0; r < runs; ++r) {
            AcquisitionReport rep;
            const RangeImageSet set = acquire_range_images(*scene.source, o, &rep);
            seconds.push_back(rep.seconds);
            hits = rep.hits;
            rays = rep.rays;
        }
        std::sort(seconds.begin(), seconds.end());
        const double median = seconds[seconds.size() / 2];
        rusage ru{};
        getrusage(RUSAGE_SELF, &ru);
        std::printf("{\"input\": \"%s\", \"source\": \"%s\", \"views\": %d, \"resolution\": %d, \"rays\": %zu, \"hits\": %zu, "
                    "\"load_s\": %.3f, \"median_s\": %.4f, \"min_s\": %.4f, \"max_s\": %.4f, \"mhits_per_s\": %.3f, "
                    "\"peak_rss_mb\": %.1f}\n",
                    input.empty() ? "default" : input.c_str(), scene.source->description().c_str(), o.views, o.resolution,
                    rays, hits, load_s, median, seconds.front(), seconds.back(), double(hits) / median * 1e-6,
                    double(ru.ru_maxrss) / 1024.0);
    } catch (const std::exception& e) {
        std::fprintf(stderr, "rangequad_bench: %s\n", e.what());
        return 1;
    }
    return 0;
}
