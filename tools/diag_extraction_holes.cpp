// Diagnostic: why the parametrization's quads have holes. Runs a regression scene (its resolution and quad
// count) through the parametrization, then quad extraction with its assembly diagnostics: per boundary edge
// of the extracted mesh, why the face on its open side is missing (the trace that failed and why, an
// unpaired edge, a rejected face), counted by cause; then the repair, and per loop it leaves open, the
// extraction causes along it.
// Usage: rangequad_diag_extraction_holes SCENE [--resolution R] [--quads N]
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <map>
#include <regex>
#include <string>
#include <vector>

#include "quad/quad_internal.h"
#include "rangequad/acquire/acquire.h"
#include "rangequad/pipeline/pipeline.h"
#include "rangequad/pipeline/regression.h"
#include "rangequad/quad/mesh_check.h"
#include "rangequad/quad/quad_mesh_repair.h"
#include "rangequad/scene/load_scene.h"

using namespace rangequad;
using rangequad::quad_detail::corner_position;

namespace {

// The cause without its numbers, so causes group.
std::string cause_class(const std::string& cause) {
    // Counts of partners: 0 or some.
    std::string s = std::regex_replace(cause, std::regex("[1-9][0-9]* "), "some ");
    return s;
}

}  // namespace

int main(int argc, char** argv) {
    if (argc < 2) {
        std::fprintf(stderr, "usage: %s SCENE [--resolution R] [--quads N]\n", argv[0]);
        return 2;
    }
    std::vector<RegressionScene> scenes = collect_regression_scenes({argv[1]});
    if (scenes.empty()) return 2;
    const RegressionScene& scene = scenes[0];
    const RegressionParameters& p = scene.spec.parameters;
    int resolution = p.resolution.value_or(48);
    double quads = p.quads.value_or(300);
    int margin = ParamOptions{}.view_selection_margin;
    for (int i = 2; i + 1 < argc; i += 2) {
        if (!std::strcmp(argv[i], "--resolution")) resolution = std::atoi(argv[i + 1]);
        if (!std::strcmp(argv[i], "--quads")) quads = std::atof(argv[i + 1]);
        if (!std::strcmp(argv[i], "--margin")) margin = std::atoi(argv[i + 1]);
    }
    LoadedScene loaded = load_scene(scene.input);
    AcquisitionOptions ao;
    apply_acquisition_settings(loaded.acquisition, ao);
    ao.resolution = resolution;
    const RangeImageSet set = acquire_range_images(*loaded.source, ao);
    PipelineOptions po;
    po.param.target_quads = quads;
    po.param.view_selection_margin = margin;
    const ParametrizedAtlas pa = parametrize_range_images(set, po);
    std::printf("%s: resolution %d, %zu atlas triangles, %zu flipped parametrization triangles\n", scene.name.c_str(), resolution,
                pa.atlas.triangle_count(), pa.param.stats.flipped_triangles);

    quad_detail::AssemblyDiagnostics diag;
    quad_detail::Context ctx{pa.atlas, pa.param, po.quads, {}, {}, {}, {}, &diag};
    QuadExtraction out;
    quad_detail::build_charts(ctx);
    quad_detail::find_grid_points(ctx);
    quad_detail::merge_grid_points(ctx);
    quad_detail::assemble_mesh(ctx, loaded.source.get(), out);
    std::printf("charts: %zu flipped, %zu degenerate, %zu stretched, %zu set aside, %zu singular fans; untangled %zu regions (%zu triangles), %zu not\n",
                ctx.charts.flipped, ctx.charts.degenerate, ctx.charts.stretched, ctx.charts.excluded, ctx.charts.singular_fans,
                ctx.charts.untangled_regions, ctx.charts.untangled_triangles, ctx.charts.tangled_regions);
    std::printf("untangle failures: %zu inconsistent, %zu attempts flipped, %zu attempts bad valence\n", ctx.charts.untangle.inconsistent,
                ctx.charts.untangle.failed_orientation, ctx.charts.untangle.failed_valence);
    std::printf("extraction: %zu faces, %zu boundary loops, %zu boundary edges, %zu failed traces, %zu unpaired, %zu rejected\n",
                out.mesh.face_count(), out.stats.boundary_loops, diag.boundary.size(), out.stats.failed_traces,
                out.stats.unpaired_edges, out.stats.rejected_faces);
    std::map<std::string, size_t> kinds;
    for (const auto& pr : ctx.problems) ++kinds[pr.kind];
    for (const auto& [k, n] : kinds) std::printf("  problem %-28s %zu\n", k.c_str(), n);
    // Set-aside triangles: does some other image have a usable triangle over them?
    const quad_detail::Charts& ch = ctx.charts;
    const Atlas& atlas = pa.atlas;
    std::vector<Vec3> aside_everywhere, aside_somewhere;
    for (uint32_t t = 0; t < atlas.triangle_count(); ++t) {
        if (!ch.active[t] || ch.usable[t]) continue;
        bool covered = false;
        for (uint32_t k = atlas.overlap_offset[t]; k < atlas.overlap_offset[t + 1] && !covered; ++k)
            covered = ch.usable[atlas.overlaps[k].other] != 0;
        const Vec3 c = (corner_position(atlas, t, 0) + corner_position(atlas, t, 1) + corner_position(atlas, t, 2)) / 3.0;
        (covered ? aside_somewhere : aside_everywhere).push_back(c);
    }
    {
        // Flipped triangles: how many touch their image's boundary (a corner with an open fan), and of the
        // set-aside triangles no image covers, how many are within 2 rings of a flipped one at the boundary.
        size_t flipped = 0, at_boundary = 0, near_boundary = 0;
        for (uint32_t t = 0; t < atlas.triangle_count(); ++t) {
            if (!ch.active[t]) continue;
            const auto& c = ch.corner[t];
            if (quad_detail::sign(quad_detail::orient(c[0], c[1], c[2])) > 0) continue;
            ++flipped;
            bool open = false, near_open = false;
            for (int k = 0; k < 3; ++k) {
                const quad_detail::Fan fan = quad_detail::fan_around(ch, t, k);
                open = open || !fan.closed;
                for (const auto& [m, mc] : fan.members)
                    for (int j = 0; j < 3; ++j) near_open = near_open || !quad_detail::fan_around(ch, m, j).closed;
            }
            at_boundary += open;
            near_boundary += near_open;
        }
        std::printf("flipped: %zu, with a corner on their image's boundary %zu, within a ring of it %zu\n", flipped, at_boundary, near_boundary);
    }
    std::printf("set aside: %zu covered by a usable triangle of another image, %zu not\n", aside_somewhere.size(),
                aside_everywhere.size());
    auto nearest = [](const std::vector<Vec3>& pts, const Vec3& x) {
        double best = 1e30;
        for (const Vec3& q : pts) best = std::min(best, (q - x).norm());
        return best;
    };
    const double h = pa.param.quad_size;
    size_t near_uncovered = 0, near_any = 0;
    for (const auto& b : diag.boundary) {
        const Vec3 m = 0.5 * (out.mesh.positions[b.a] + out.mesh.positions[b.b]);
        const double du = nearest(aside_everywhere, m) / h, ds = nearest(aside_somewhere, m) / h;
        near_uncovered += du < 1.0;
        near_any += std::min(du, ds) < 1.0;
    }
    std::printf("boundary edges within a quad of: set-aside triangles no image covers %zu, any set-aside triangle %zu (of %zu)\n",
                near_uncovered, near_any, diag.boundary.size());
    std::map<std::string, size_t> causes;
    for (const auto& b : diag.boundary) ++causes[cause_class(b.cause)];
    std::printf("boundary edges by cause:\n");
    for (const auto& [c, n] : causes) std::printf("  %4zu  %s\n", n, c.c_str());

    // Repair, and the causes along the loops it leaves.
    PolyMesh mesh = out.mesh;
    const std::vector<Vec3> raw_positions = mesh.positions;
    const QuadRepairReport rep = repair_quad_mesh(mesh, loaded.source.get(), po.repair_options);
    std::printf("repair: %s\n", repair_summary(rep).c_str());
    // Raw boundary edges by their end positions (repair keeps the positions of the vertices it keeps).
    auto near = [](const Vec3& a, const Vec3& b) { return (a - b).norm() < 1e-9; };
    for (const QuadRepairLoop& loop : rep.loops_left) {
        std::printf("  loop left: %zu edges at (%.3f %.3f %.3f): %s\n", loop.edges, loop.position.x(), loop.position.y(),
                    loop.position.z(), loop.reason.c_str());
    }
    // Final boundary edges matched to raw ones.
    std::map<std::pair<uint32_t, uint32_t>, int> count;
    for (size_t f = 0; f < mesh.face_count(); ++f) {
        const uint32_t* fv = mesh.face(f);
        const uint32_t n = mesh.face_size(f);
        for (uint32_t i = 0; i < n; ++i) ++count[{fv[i], fv[(i + 1) % n]}];
    }
    std::map<std::string, size_t> final_causes;
    size_t final_edges = 0, unmatched = 0;
    for (const auto& [e, c] : count) {
        if (count.count({e.second, e.first})) continue;
        ++final_edges;
        const Vec3 a = mesh.positions[e.first], b = mesh.positions[e.second];
        bool matched = false;
        for (const auto& be : diag.boundary)
            if (near(raw_positions[be.a], a) && near(raw_positions[be.b], b)) {
                ++final_causes[cause_class(be.cause)];
                matched = true;
                break;
            }
        unmatched += !matched;
    }
    std::printf("after repair: %zu boundary edges (%zu not edges of the extraction's boundary), by extraction cause:\n",
                final_edges, unmatched);
    for (const auto& [c, n] : final_causes) std::printf("  %4zu  %s\n", n, c.c_str());
    return 0;
}
