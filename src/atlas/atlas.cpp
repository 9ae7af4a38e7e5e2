// The atlas: grid queries and the driver that runs the steps (triangulate, overlaps, closure, weights).
#include "rangequad/atlas/atlas.h"

#include <chrono>
#include <cmath>
#include <sstream>

#include <tbb/parallel_for.h>

#include "atlas_internal.h"
#include "rangequad/core/error.h"

namespace rangequad {

int32_t AtlasImage::local_triangle(int u, int r, int h) const {
    if (u < cell_u0 || r < cell_v0 || u >= cell_u0 + cells_w || r >= cell_v0 + cells_h || h < 0 || h > 1) return -1;
    return triangle_of_cell[(size_t(r - cell_v0) * size_t(cells_w) + size_t(u - cell_u0)) * 2 + size_t(h)];
}

TriangleRef Atlas::triangle_ref(uint32_t t) const {
    TriangleRef ref;
    ref.image = triangle_image[t];
    const AtlasImage& img = images[ref.image];
    const uint32_t cell = triangle_cell[t];
    ref.half = int(cell & 1u);
    const uint32_t c = cell >> 1;
    ref.u = img.cell_u0 + int(c % uint32_t(img.cells_w));
    ref.r = img.cell_v0 + int(c / uint32_t(img.cells_w));
    return ref;
}

int64_t Atlas::triangle_at(uint32_t image, int u, int r, int h) const {
    if (image >= images.size()) return -1;
    const AtlasImage& img = images[image];
    const int32_t local = img.local_triangle(u, r, h);
    return local < 0 ? -1 : int64_t(img.first_triangle) + local;
}

std::array<int64_t, 3> Atlas::edge_neighbors(uint32_t t) const {
    const TriangleRef f = triangle_ref(t);
    // Half 0 (u,r) (u,r+1) (u+1,r): edge 0 is the left side, shared with half 1 of the cell to the left;
    // edge 1 the diagonal, shared with half 1 of the same cell; edge 2 the top side, shared with half 1 of
    // the cell above. Half 1 (u+1,r) (u,r+1) (u+1,r+1): edge 0 the diagonal (half 0 of the same cell),
    // edge 1 the bottom side (half 0 of the cell below), edge 2 the right side (half 0 of the cell right).
    if (f.half == 0)
        return {triangle_at(f.image, f.u - 1, f.r, 1), triangle_at(f.image, f.u, f.r, 1), triangle_at(f.image, f.u, f.r - 1, 1)};
    return {triangle_at(f.image, f.u, f.r, 0), triangle_at(f.image, f.u, f.r + 1, 0), triangle_at(f.image, f.u + 1, f.r, 0)};
}

std::array<int, 2> Atlas::corner_pixel(uint32_t t, int c) const {
    const TriangleRef f = triangle_ref(t);
    static const int corner[2][3][2] = {{{0, 0}, {0, 1}, {1, 0}}, {{1, 0}, {0, 1}, {1, 1}}};
    return {f.u + corner[f.half][c][0], f.r + corner[f.half][c][1]};
}

std::array<int64_t, 6> Atlas::vertex_fan(uint32_t image, int u, int r) const {
    // With the split above the fan, clockwise on screen (x right, y down, seen from the camera, i.e. from
    // outside), is cell(u,r)h0, cell(u-1,r)h1, cell(u-1,r)h0, cell(u-1,r-1)h1, cell(u,r-1)h0, cell(u,r-1)h1;
    // counter-clockwise is the reverse.
    const std::array<int64_t, 6> cw = {triangle_at(image, u, r, 0),         triangle_at(image, u - 1, r, 1),
                                       triangle_at(image, u - 1, r, 0),     triangle_at(image, u - 1, r - 1, 1),
                                       triangle_at(image, u, r - 1, 0),     triangle_at(image, u, r - 1, 1)};
    return {cw[0], cw[5], cw[4], cw[3], cw[2], cw[1]};
}

namespace {

void check_options(const AtlasOptions& o) {
    auto fail = [](const char* name, double value, const char* what) {
        std::ostringstream s;
        s << "build_atlas: AtlasOptions::" << name << " must be " << what << ", got " << value;
        throw InputError(s.str());
    };
    // Negated comparisons so NaN fails too.
    if (!(o.max_view_angle_deg > 0.0 && o.max_view_angle_deg <= 90.0)) fail("max_view_angle_deg", o.max_view_angle_deg, "in (0, 90]");
    if (!(o.max_edge_stretch >= 1.0 && std::isfinite(o.max_edge_stretch))) fail("max_edge_stretch", o.max_edge_stretch, "finite and >= 1");
    if (!(o.epsilon_d > 0.0 && std::isfinite(o.epsilon_d))) fail("epsilon_d", o.epsilon_d, "finite and positive");
    if (!(o.epsilon_n_deg > 0.0 && o.epsilon_n_deg <= 180.0)) fail("epsilon_n_deg", o.epsilon_n_deg, "in (0, 180]");
    if (o.closure_passes < 0) fail("closure_passes", o.closure_passes, ">= 0");
    if (o.energy_weight_samples < 1 || o.energy_weight_samples > 4096)
        fail("energy_weight_samples", o.energy_weight_samples, "in [1, 4096]");
}

void check_set(const RangeImageSet& set) {
    for (size_t v = 0; v < set.views.size(); ++v) {
        const RangeView& view = set.views[v];
        const std::string where = "build_atlas: view " + std::to_string(v);
        view.camera.validate(where);
        if (!view.sample_offset.empty() && view.sample_offset.size() != view.pixel_count() + 1)
            throw InputError(where + ": sample_offset has " + std::to_string(view.sample_offset.size()) +
                             " entries, expected width * height + 1 = " + std::to_string(view.pixel_count() + 1));
        if (!view.sample_offset.empty() && view.sample_offset.back() != view.depth.size())
            throw InputError(where + ": sample_offset does not end at the sample count");
        if (view.has_normals() && view.normal.size() != view.depth.size())
            throw InputError(where + ": normal and depth arrays differ in size");
    }
}

double seconds_since(std::chrono::steady_clock::time_point t0) {
    return std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
}

}  // namespace

Atlas build_atlas(const RangeImageSet& set, const AtlasOptions& options) {
    check_options(options);
    check_set(set);
    Atlas atlas;
    atlas_detail::BuildContext ctx;
    auto step = [&](const char* name) {
        if (options.progress) options.progress(name);
    };
    step("triangulation");
    auto t0 = std::chrono::steady_clock::now();
    atlas_detail::triangulate_images(set, options, atlas, ctx);
    atlas.stats.seconds_triangulation = seconds_since(t0);
    step("overlaps");
    t0 = std::chrono::steady_clock::now();
    ctx.centroid.resize(atlas.triangle_count());
    tbb::parallel_for(size_t(0), atlas.triangle_count(), [&](size_t t) {
        const auto& c = atlas.triangle_corners[t];
        ctx.centroid[t] = (c[0].cast<double>() + c[1].cast<double>() + c[2].cast<double>()) / 3.0;
    });
    auto closure_candidates = atlas_detail::find_overlaps(options, ctx, atlas);
    atlas.stats.seconds_overlaps = seconds_since(t0);
    step("closure");
    t0 = std::chrono::steady_clock::now();
    atlas_detail::close_overlaps(options, ctx, std::move(closure_candidates), atlas);
    atlas.stats.seconds_closure = seconds_since(t0);
    step("weights");
    t0 = std::chrono::steady_clock::now();
    atlas_detail::compute_energy_weights(options, ctx, atlas);
    atlas.stats.seconds_weights = seconds_since(t0);
    return atlas;
}

}  // namespace rangequad
