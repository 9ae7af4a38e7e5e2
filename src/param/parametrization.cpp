// The seamless parametrization of the atlas: graph, translation reduction, unknowns, constraints, solve.
//
// Unknowns. Conceptually every triangle corner has its own q (paper Sec. 5). Across a same-image edge whose
// transition is the identity (zero rotation, translation reduced to zero) the two shared corners are the
// same unknown; a union-find over corners merges them, so an image contributes one complex unknown per
// vertex plus duplicates along its cuts. Across the other same-image edges Eq. (8), q_b = i^r q_a + t, is
// a hard linear constraint, one per shared corner. Translations are the representatives left by the
// reduction of Sec. 6.2 (translation_reduction.h), whose cycles are the 3-cycles of G_ov plus the fan of
// six triangles around every regular vertex of an image (the transitions around a regular vertex compose to
// the identity: this is what makes a range image's own cut edges collapse, as the pruning of a cut graph
// does in MIQ). Integers: the translations and the corners of singular vertices.
#include "rangequad/param/parametrization.h"

#include <algorithm>
#include <cstdio>
#include <cstdlib>
#include <chrono>
#include <cmath>
#include <limits>
#include <map>
#include <set>
#include <sstream>
#include <tuple>

#include "param_internal.h"
#include "rangequad/core/error.h"
#include "rangequad/core/union_find.h"
#include "rangequad/param/mixed_integer_solver.h"
#include "rangequad/param/view_selection.h"

namespace rangequad {

using namespace param_detail;

namespace param_detail {

int64_t ParamGraph::find_edge(uint32_t a, uint32_t b) const {
    if (a > b) std::swap(a, b);
    const auto begin = edges.begin() + edge_offset[a], end = edges.begin() + edge_offset[a + 1];
    const auto it = std::lower_bound(begin, end, b, [](const TransitionEdge& e, uint32_t x) { return e.b < x; });
    return it != end && it->b == b ? int64_t(it - edges.begin()) : -1;
}

}  // namespace param_detail

namespace {

double seconds_since(std::chrono::steady_clock::time_point t) {
    return std::chrono::duration<double>(std::chrono::steady_clock::now() - t).count();
}

constexpr uint32_t kNone = std::numeric_limits<uint32_t>::max();

void check_options(const ParamOptions& o) {
    auto fail = [](const char* name, double value, const char* what) {
        std::ostringstream s;
        s << "compute_parametrization: ParamOptions::" << name << " must be " << what << ", got " << value;
        throw InputError(s.str());
    };
    if (!(o.quad_size >= 0.0 && std::isfinite(o.quad_size))) fail("quad_size (--quad-size)", o.quad_size, "finite and >= 0");
    if (!(o.target_quads >= 0.0 && std::isfinite(o.target_quads))) fail("target_quads (--quads)", o.target_quads, "finite and >= 0");
    if (!(o.omega > 0.0 && std::isfinite(o.omega))) fail("omega (--omega)", o.omega, "finite and positive");
    if (!(o.min_pixels_per_quad >= 0.0 && std::isfinite(o.min_pixels_per_quad)))
        fail("min_pixels_per_quad", o.min_pixels_per_quad, "finite and >= 0");
    if (o.stiffening_passes < 0) fail("stiffening_passes", o.stiffening_passes, ">= 0");
    if (!(o.stiffening_rate >= 0.0 && std::isfinite(o.stiffening_rate))) fail("stiffening_rate", o.stiffening_rate, "finite and >= 0");
    if (!(o.stiffening_cap >= 0.0 && std::isfinite(o.stiffening_cap))) fail("stiffening_cap", o.stiffening_cap, "finite and >= 0");
    if (!(o.view_selection_angle_deg >= 0.0 && o.view_selection_angle_deg <= 180.0))
        fail("view_selection_angle_deg (--view-selection-angle)", o.view_selection_angle_deg, "in [0, 180]");
    if (!(o.view_selection_margin >= 0 && o.view_selection_margin <= 64))
        fail("view_selection_margin", o.view_selection_margin, "in [0, 64]");
}

// CSR of edges by first node and of incident edges per triangle; components of the active triangles.
void index_graph(ParamGraph& g, size_t nt) {
    g.edge_offset.assign(nt + 1, 0);
    g.incident_offset.assign(nt + 1, 0);
    for (const auto& e : g.edges) ++g.edge_offset[e.a + 1], ++g.incident_offset[e.a + 1], ++g.incident_offset[e.b + 1];
    for (size_t t = 0; t < nt; ++t) g.edge_offset[t + 1] += g.edge_offset[t], g.incident_offset[t + 1] += g.incident_offset[t];
    g.incident.resize(g.incident_offset.back());
    std::vector<uint32_t> fill(g.incident_offset.begin(), g.incident_offset.end() - 1);
    for (size_t e = 0; e < g.edges.size(); ++e) {
        g.incident[fill[g.edges[e].a]++] = uint32_t(e);
        g.incident[fill[g.edges[e].b]++] = uint32_t(e);
    }
    UnionFind uf(nt);
    for (const auto& e : g.edges) uf.unite(e.a, e.b);
    g.component.assign(nt, kNone);
    std::vector<uint32_t> id(nt, kNone);
    g.component_count = 0;
    for (size_t t = 0; t < nt; ++t) {
        if (!g.active[t]) continue;
        const uint32_t root = uf.find(uint32_t(t));
        if (id[root] == kNone) id[root] = uint32_t(g.component_count++);
        g.component[t] = id[root];
    }
}

// Active triangles (not removed by the field, in components large enough to hold a quad) and the edges of
// G_ov between them with their parametric rotations. The field's rotation k says u_b ~ turn(u_a, k); the
// parametrization, whose gradients follow the field, then satisfies q_b = i^-k q_a + t.
// With view selection on, only the triangles it keeps (view_selection.h), with its Eq. (9) weights.
ParamGraph build_graph(const Atlas& atlas, const AtlasField& field, double quad_size, const ParamOptions& options, ParamStats& st) {
    const size_t nt = atlas.triangle_count();
    ParamGraph g;
    g.active.assign(nt, 0);
    // Degenerate triangles carry no gradient: left out.
    for (size_t t = 0; t < nt; ++t)
        g.active[t] = (field.removed.empty() || !field.removed[t]) && atlas.triangle_area[t] > 1e-9f * atlas.triangle_footprint[t] * atlas.triangle_footprint[t];
    ViewSelectionOptions vs;
    vs.angle_deg = options.view_selection_angle_deg;
    vs.margin = options.view_selection_margin;
    ViewSelection selection = select_views(atlas, field, g.active, vs);
    g.active = std::move(selection.kept);
    g.energy_weight = std::move(selection.energy_weight);
    g.pinned_singularity = std::move(selection.singularity_pinned);
    st.selection_uncovered = selection.stats.uncovered;
    st.seconds_selection = selection.stats.seconds;
    auto collect_edges = [&] {
        g.edges.clear();
        g.same_image.clear();
        for (const FieldEdge& fe : field.edges) {
            if (!g.active[fe.a] || !g.active[fe.b]) continue;
            TransitionEdge e;
            e.a = fe.a, e.b = fe.b;
            e.rotation = uint8_t((4 - fe.rotation) & 3);
            e.zero_translation = fe.tree;
            g.edges.push_back(e);
            g.same_image.push_back(fe.same_image ? 1 : 0);
        }
        // Zero translations on a spanning forest are a gauge (any integer shifts of the triangles' charts make
        // them so). The field's tree spans all of G_ov; restricted to the active triangles it falls apart
        // (into thousands of pieces once the view selection drops most of them), so it is completed with
        // same-image edges, then overlaps, in edge order. Nothing to add where the tree's triangles are all
        // active (no selection, no degenerate triangles).
        UnionFind uf(nt);
        for (const auto& e : g.edges)
            if (e.zero_translation) uf.unite(e.a, e.b);
        for (int pass = 0; pass < 2; ++pass)
            for (size_t k = 0; k < g.edges.size(); ++k)
                if (g.same_image[k] == (pass == 0 ? 1 : 0) && !g.edges[k].zero_translation && uf.unite(g.edges[k].a, g.edges[k].b))
                    g.edges[k].zero_translation = true;
    };
    collect_edges();
    index_graph(g, nt);
    // Components smaller than a quad cannot hold one (slivers the thresholds left isolated): dropped.
    std::vector<double> area(g.component_count, 0.0);
    for (size_t t = 0; t < nt; ++t)
        if (g.active[t]) area[g.component[t]] += double(g.energy_weight[t]);
    bool dropped = false;
    for (size_t t = 0; t < nt; ++t)
        if (g.active[t] && area[g.component[t]] < quad_size * quad_size) g.active[t] = 0, dropped = true;
    if (dropped) {
        collect_edges();
        index_graph(g, nt);
    }
    return g;
}

// The corners of triangles t and s (same image) at the same pixels, as pairs (corner of t, corner of s).
std::vector<std::pair<int, int>> shared_corners(const Atlas& atlas, uint32_t t, uint32_t s) {
    std::vector<std::pair<int, int>> out;
    for (int i = 0; i < 3; ++i)
        for (int j = 0; j < 3; ++j)
            if (atlas.corner_pixel(t, i) == atlas.corner_pixel(s, j)) out.emplace_back(i, j);
    return out;
}

// Real constraint rows of sum_k alpha_k z_k = 0 over complex variables (one row per real component).
void add_complex_constraint(const std::vector<std::pair<uint32_t, Complex>>& terms, std::vector<LinearConstraint>& out) {
    LinearConstraint re, im;
    for (const auto& [v, a] : terms) {
        // alpha z = (ar x - ai y) + i (ai x + ar y)
        if (a.real() != 0.0) re.terms.emplace_back(2 * v, a.real()), im.terms.emplace_back(2 * v + 1, a.real());
        if (a.imag() != 0.0) re.terms.emplace_back(2 * v + 1, -a.imag()), im.terms.emplace_back(2 * v, a.imag());
    }
    if (!re.terms.empty()) out.push_back(std::move(re));
    if (!im.terms.empty()) out.push_back(std::move(im));
}

}  // namespace

Parametrization compute_parametrization(const Atlas& atlas, const AtlasField& field, const ParamOptions& options) {
    check_options(options);
    if (options.progress) options.progress("setup");
    const auto t_setup = std::chrono::steady_clock::now();
    const size_t nt = atlas.triangle_count();
    if (field.direction.size() != nt)
        throw InputError("compute_parametrization: the field has " + std::to_string(field.direction.size()) +
                         " directions for " + std::to_string(nt) + " atlas triangles");
    Parametrization out;
    ParamStats& st = out.stats;

    // Target quad size: from the surface area (Eq. (9) weights count overlapped area once).
    double area = 0.0;
    std::vector<float> footprints;
    for (size_t t = 0; t < nt; ++t)
        if (field.removed.empty() || !field.removed[t]) area += double(atlas.energy_weight[t]), footprints.push_back(atlas.triangle_footprint[t]);
    if (footprints.empty()) throw InputError("compute_parametrization: the atlas has no triangles to parametrize (no surface was seen)");
    std::nth_element(footprints.begin(), footprints.begin() + long(footprints.size() / 2), footprints.end());
    const double footprint = double(footprints[footprints.size() / 2]);
    const double target = options.target_quads > 0.0 ? options.target_quads : 3000.0;
    const double H = options.quad_size > 0.0 ? options.quad_size : std::sqrt(area / target);
    if (H < options.min_pixels_per_quad * footprint) {
        std::ostringstream s;
        s << "quad size " << H << " is below " << options.min_pixels_per_quad << " pixel spacings (" << footprint
          << " each) of the range images: use a quad size of at least " << options.min_pixels_per_quad * footprint;
        if (options.quad_size <= 0.0) s << " (at most " << std::floor(area / std::pow(options.min_pixels_per_quad * footprint, 2)) << " quads)";
        s << ", or raise the resolution by a factor of " << std::ceil(10.0 * options.min_pixels_per_quad * footprint / H) / 10.0;
        throw ResolutionError(s.str());
    }
    out.quad_size = H;

    ParamGraph graph = build_graph(atlas, field, H, options, st);
    const size_t ne = graph.edges.size();

    // Fans around regular interior vertices of each image, as extra cycles for the reduction.
    std::set<std::tuple<uint32_t, int, int>> singular_pixels;
    for (const auto& s : field.image_singularities) singular_pixels.emplace(s.image, s.u, s.r);
    std::vector<std::vector<CycleStep>> fans;
    for (uint32_t i = 0; i < atlas.images.size(); ++i) {
        const AtlasImage& img = atlas.images[i];
        for (int r = img.cell_v0 + 1; r < img.cell_v0 + img.cells_h; ++r)
            for (int u = img.cell_u0 + 1; u < img.cell_u0 + img.cells_w; ++u) {
                const auto fan = atlas.vertex_fan(i, u, r);
                bool full = true;
                for (int64_t t : fan) full = full && t >= 0 && graph.active[size_t(t)];
                if (!full || singular_pixels.count({i, u, r})) continue;
                std::vector<CycleStep> cycle;
                for (int k = 0; k < 6; ++k) {
                    const uint32_t t0 = uint32_t(fan[size_t(k)]), t1 = uint32_t(fan[size_t((k + 1) % 6)]);
                    const int64_t e = graph.find_edge(t0, t1);
                    if (e < 0) {
                        cycle.clear();
                        break;
                    }
                    cycle.push_back({uint32_t(e), graph.edges[size_t(e)].a == t0});
                }
                if (!cycle.empty()) fans.push_back(std::move(cycle));
            }
    }
    st.seconds_setup = seconds_since(t_setup);

    if (options.progress) options.progress("translation reduction");
    const auto t_reduce = std::chrono::steady_clock::now();
    const TranslationReduction reduction = reduce_translations(nt, graph.edges, fans);
    fans.clear();
    fans.shrink_to_fit();
    st.translation_variables_initial = ne;
    st.translation_variables_step1 = reduction.stats.variables_initial;
    st.translation_variables_step2 = reduction.stats.variables_after_step2;
    st.translation_variables_step3 = reduction.stats.variables_after_step3;
    st.seconds_reduction = seconds_since(t_reduce);

    // Corner groups.
    if (options.progress) options.progress("assembly");
    const auto t_assembly = std::chrono::steady_clock::now();
    VariableLayout layout;
    {
        UnionFind uf(3 * nt);
        for (size_t e = 0; e < ne; ++e) {
            const TransitionEdge& edge = graph.edges[e];
            if (!graph.same_image[e] || edge.rotation != 0 || reduction.representative[e] >= 0) continue;
            for (const auto& [i, j] : shared_corners(atlas, edge.a, edge.b)) uf.unite(3 * edge.a + uint32_t(i), 3 * edge.b + uint32_t(j));
        }
        layout.corner_group.assign(3 * nt, kNone);
        std::vector<uint32_t> id(3 * nt, kNone);
        for (size_t c = 0; c < 3 * nt; ++c) {
            if (!graph.active[c / 3]) continue;
            const uint32_t root = uf.find(uint32_t(c));
            if (id[root] == kNone) id[root] = uint32_t(layout.groups++);
            layout.corner_group[c] = id[root];
        }
    }
    layout.translations = reduction.representatives;
    const size_t nc = layout.complex_count();
    st.triangles = 0;
    for (size_t t = 0; t < nt; ++t) st.triangles += graph.active[t];
    st.corner_unknowns = 3 * st.triangles;
    st.vertex_unknowns = layout.groups;

    MixedIntegerProblem problem;
    // Eq. (8) on same-image edges that are not the identity, once per (groups, relation).
    {
        std::set<std::tuple<uint32_t, uint32_t, int, int32_t, int>> seen;
        for (size_t e = 0; e < ne; ++e) {
            const TransitionEdge& edge = graph.edges[e];
            const int32_t rep = reduction.representative[e];
            if (!graph.same_image[e] || (edge.rotation == 0 && rep < 0)) continue;
            const int rep_rot = rep >= 0 ? reduction.rotation_to_representative[e] : 0;
            for (const auto& [i, j] : shared_corners(atlas, edge.a, edge.b)) {
                const uint32_t ga = layout.corner_group[3 * edge.a + uint32_t(i)], gb = layout.corner_group[3 * edge.b + uint32_t(j)];
                if (!seen.emplace(ga, gb, edge.rotation, rep, rep_rot).second) continue;
                std::vector<std::pair<uint32_t, Complex>> terms = {{gb, Complex(1.0, 0.0)}, {ga, -i_power(edge.rotation)}};
                if (ga == gb) terms = {{ga, Complex(1.0, 0.0) - i_power(edge.rotation)}};
                if (rep >= 0) terms.emplace_back(uint32_t(layout.groups + size_t(rep)), -i_power(rep_rot));
                add_complex_constraint(terms, problem.constraints);
            }
        }
    }
    // The reduction's remaining cycle constraints over translations.
    for (const auto& row : reduction.constraints) {
        std::vector<std::pair<uint32_t, Complex>> terms;
        for (const auto& term : row) terms.emplace_back(uint32_t(layout.groups + term.variable), i_power(term.rotation));
        add_complex_constraint(terms, problem.constraints);
    }
    // Gauge: the first corner group of every component at (0, 0).
    {
        std::vector<uint8_t> fixed(graph.component_count, 0);
        for (size_t t = 0; t < nt; ++t) {
            if (!graph.active[t] || fixed[graph.component[t]]) continue;
            fixed[graph.component[t]] = 1;
            const uint32_t g = layout.corner_group[3 * t];
            problem.constraints.push_back({{{2 * g, 1.0}}, 0.0});
            problem.constraints.push_back({{{2 * g + 1, 1.0}}, 0.0});
        }
    }
    // Integers: translations, and the corners of singular vertices: image singularities whose fan is
    // whole (a closed fan whose transitions compose to a rotation; its fixed point must be an integer
    // point). Where the removal of cycle-violating triangles opened the fan, the pixel is on the boundary of
    // a hole that other images cover (the singularity's carrier): nothing asks it to be an integer point,
    // and pinning it there, a fraction of a quad from the carrier's, would distort the map around it.
    for (size_t r = 0; r < layout.translations; ++r) {
        problem.integer_variables.push_back(uint32_t(2 * (layout.groups + r)));
        problem.integer_variables.push_back(uint32_t(2 * (layout.groups + r) + 1));
    }
    {
        std::set<uint32_t> singular_groups;
        for (size_t k = 0; k < field.image_singularities.size(); ++k) {
            const ImageSingularity& s = field.image_singularities[k];
            if (!graph.pinned_singularity[k]) continue;
            const auto fan = atlas.vertex_fan(s.image, s.u, s.r);
            const bool whole = std::all_of(fan.begin(), fan.end(), [&](int64_t t) { return t >= 0 && graph.active[size_t(t)]; });
            if (!whole) continue;
            for (int64_t t : fan) {
                for (int c = 0; c < 3; ++c)
                    if (atlas.corner_pixel(uint32_t(t), c) == std::array<int, 2>{s.u, s.r})
                        singular_groups.insert(layout.corner_group[3 * size_t(t) + size_t(c)]);
            }
            ParamSingularity ps;
            ps.image = s.image, ps.u = s.u, ps.r = s.r, ps.index_quarters = s.index_quarters, ps.position = s.position;
            out.singularities.push_back(ps);
        }
        for (uint32_t g : singular_groups) problem.integer_variables.push_back(2 * g), problem.integer_variables.push_back(2 * g + 1);
    }
    std::sort(problem.integer_variables.begin(), problem.integer_variables.end());
    problem.integer_variables.erase(std::unique(problem.integer_variables.begin(), problem.integer_variables.end()), problem.integer_variables.end());

    EnergyTerms terms;
    terms.atlas = &atlas, terms.field = &field, terms.graph = &graph, terms.layout = &layout, terms.reduction = &reduction;
    terms.quad_size = H, terms.omega = options.omega;
    double constant = 0.0;
    assemble_energy(terms, problem.A, problem.b, constant);
    // A translation that no energy term sees (only constraints mention it) would leave the reduced system
    // singular; a stiffness 1e-9 of the mean diagonal pulls such a one to 0. Only translations: on the
    // corners, which sit tens of units from the origin, even 1e-8 moves the solution by 1e-3.
    if (layout.translations > 0) {
        const double mean_diag = problem.A.diagonal().mean();
        for (size_t r = 0; r < 2 * layout.translations; ++r) {
            const Eigen::Index i = Eigen::Index(2 * layout.groups + r);
            problem.A.coeffRef(i, i) += 1e-9 * mean_diag;
        }
        problem.A.makeCompressed();  // coeffRef inserts the diagonals missing; an uncompressed matrix is O(n) per nonZeros()
    }
    st.constraints = problem.constraints.size();
    st.solver_variables = 2 * nc;
    st.integer_variables = problem.integer_variables.size();
    st.seconds_assembly = seconds_since(t_assembly);

    if (std::getenv("RQ_DEBUG")) {
        size_t bad = 0, neg = 0;
        const Eigen::Index nnz = problem.A.nonZeros();
        for (Eigen::Index k = 0; k < nnz; ++k) bad += !std::isfinite(problem.A.valuePtr()[k]);
        for (Eigen::Index i = 0; i < problem.A.rows(); ++i) neg += !(problem.A.coeff(i, i) > 0);
        std::fprintf(stderr, "param debug: %zu non-finite entries, %zu non-positive diagonal, %zu b non-finite\n", bad, neg,
                     size_t((!problem.b.array().isFinite()).count()));
    }
    if (std::getenv("RQ_DEBUG"))
        std::fprintf(stderr, "param debug: %zu groups, %zu translations (%zu -> %zu -> %zu), %zu constraint rows, %zu integers, %zu cycle rows, A %ld x %ld nnz %ld\n",
                     layout.groups, layout.translations, reduction.stats.variables_initial, reduction.stats.variables_after_step2,
                     reduction.stats.variables_after_step3, problem.constraints.size(), problem.integer_variables.size(),
                     reduction.constraints.size(), long(problem.A.rows()), long(problem.A.cols()), long(problem.A.nonZeros()));
    if (const char* dump = std::getenv("RQ_DUMP_MIP")) {
        // Debugging aid: the solver's problem as text (A as triplets, b, constraints, integers).
        std::FILE* f = std::fopen(dump, "w");
        if (f) {
            std::fprintf(f, "n %ld nnz %ld constraints %zu integers %zu\n", long(problem.A.rows()), long(problem.A.nonZeros()),
                         problem.constraints.size(), problem.integer_variables.size());
            for (int k = 0; k < problem.A.outerSize(); ++k)
                for (Eigen::SparseMatrix<double>::InnerIterator it(problem.A, k); it; ++it)
                    std::fprintf(f, "%ld %ld %.17g\n", long(it.row()), long(it.col()), it.value());
            for (Eigen::Index i = 0; i < problem.b.size(); ++i) std::fprintf(f, "%.17g\n", problem.b[i]);
            for (const auto& c : problem.constraints) {
                std::fprintf(f, "%zu %.17g", c.terms.size(), c.rhs);
                for (const auto& [v, a] : c.terms) std::fprintf(f, " %u %.17g", v, a);
                std::fprintf(f, "\n");
            }
            for (uint32_t v : problem.integer_variables) std::fprintf(f, "%u\n", v);
            std::fclose(f);
        }
    }
    if (options.progress) options.progress("solve");
    const auto t_solve = std::chrono::steady_clock::now();
    MixedIntegerOptions mi;
    mi.round_integers = options.round_integers;
    mi.rounding_progress = options.rounding_progress;
    // With an optimised BLAS (OpenBLAS, installed by scripts/setup.sh) one supernodal factorization beats
    // the multigrid at every size measured (sphere at 60 px: 29 s against 48 s).
    mi.direct_max_unknowns = 4000000;
    if (const char* d = std::getenv("RQ_DIRECT_MAX")) mi.direct_max_unknowns = size_t(std::atol(d));
    MixedIntegerStats mis;
    Eigen::VectorXd x;
    auto solve = [&] {
        try {
            x = solve_mixed_integer(problem, mi, &mis);
        } catch (const std::invalid_argument& e) {
            throw SolverError(std::string("compute_parametrization: the mixed-integer solve failed: ") + e.what());
        }
    };
    // Flipped triangles of solution x: parametric area not positive.
    auto count_flips = [&] {
        size_t flips = 0;
        for (size_t t = 0; t < nt; ++t) {
            if (!graph.active[t]) continue;
            Vec2 q[3];
            for (int c = 0; c < 3; ++c) {
                const Eigen::Index g = Eigen::Index(layout.corner_group[3 * t + size_t(c)]);
                q[c] = Vec2(x[2 * g], x[2 * g + 1]);
            }
            const Vec2 e1 = q[1] - q[0], e2 = q[2] - q[0];
            flips += !(e1.x() * e2.y() - e1.y() * e2.x() > 0.0);
        }
        return flips;
    };
    solve();
    // MIQ's local stiffening (Bommes et al. 2009, Sec. 6): while triangles are flipped, raise the weight
    // of every triangle's gradient terms by its relative gradient error and solve again (rounding afresh).
    // A fold-over is where the integer constraints force more distortion than the energy spreads out;
    // stiffer triangles there push it into the surrounding, undistorted ones.
    st.flipped_before_stiffening = count_flips();
    for (size_t flips = st.flipped_before_stiffening; flips > 0 && st.stiffening_passes < options.stiffening_passes;) {
        const std::vector<double> error = gradient_error(terms, x, nt);
        std::vector<double> extra(nt, 0.0);
        for (size_t t = 0; t < nt; ++t) extra[t] = std::min(options.stiffening_rate * error[t], options.stiffening_cap);
        add_gradient_stiffness(terms, extra, problem.A, problem.b, constant);
        solve();
        ++st.stiffening_passes;
        flips = count_flips();
        if (std::getenv("RQ_DEBUG")) std::fprintf(stderr, "param debug: stiffening pass %d: %zu flipped\n", st.stiffening_passes, flips);
    }
    st.reduced_variables = mis.reduced_variables;
    st.integer_variables_free = mis.integer_variables_free;
    st.rounding_rounds = mis.rounding_rounds;
    st.energy = mis.energy + constant;
    st.seconds_solve = seconds_since(t_solve);
    if (std::getenv("RQ_DEBUG"))
        std::fprintf(stderr, "param debug: solve %.2f s: elimination %.2f, assembly %.2f, relaxed %.2f, rounding %.2f, final %.2f; %d factorizations, %d CG solves, %d iterations\n",
                     st.seconds_solve, mis.seconds_elimination, mis.seconds_assembly, mis.seconds_relaxed_solve, mis.seconds_rounding,
                     mis.seconds_final_solve, mis.factorizations, mis.cg_solves, mis.cg_iterations);

    // Results: corners, transitions.
    out.active = graph.active;
    out.energy_weight = graph.energy_weight;
    for (size_t t = 0; t < nt; ++t)
        if (!graph.active[t]) out.energy_weight[t] = 0.0f;
    const double nan = std::numeric_limits<double>::quiet_NaN();
    out.corner_uv.assign(nt, {Vec2(nan, nan), Vec2(nan, nan), Vec2(nan, nan)});
    for (size_t t = 0; t < nt; ++t) {
        if (!graph.active[t]) continue;
        for (int c = 0; c < 3; ++c) {
            const uint32_t g = layout.corner_group[3 * t + size_t(c)];
            out.corner_uv[t][size_t(c)] = Vec2(x[Eigen::Index(2 * g)], x[Eigen::Index(2 * g + 1)]);
        }
    }
    out.edges.reserve(ne);
    for (size_t e = 0; e < ne; ++e) {
        ParamEdge pe;
        pe.a = graph.edges[e].a, pe.b = graph.edges[e].b;
        pe.same_image = graph.same_image[e] != 0;
        pe.rotation = graph.edges[e].rotation;
        const int32_t rep = reduction.representative[e];
        if (rep >= 0) {
            const size_t v = layout.groups + size_t(rep);
            const Vec2 t = rotate_quarters(Vec2(x[Eigen::Index(2 * v)], x[Eigen::Index(2 * v + 1)]), reduction.rotation_to_representative[e]);
            pe.translation = {int32_t(std::lround(t.x())), int32_t(std::lround(t.y()))};
            st.seam_residual_max = std::max({st.seam_residual_max, std::abs(t.x() - pe.translation[0]), std::abs(t.y() - pe.translation[1])});
        }
        out.edges.push_back(pe);
    }
    int index_sum = 0;
    for (const auto& s : field.singularities) index_sum += s.index_quarters;
    st.singularity_index_sum_quarters = index_sum;
    measure_quality(atlas, field, out, st);
    return out;
}

}  // namespace rangequad
