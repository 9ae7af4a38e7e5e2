// Smooth cross-fields by one sparse Hermitian solve.
//
// The energy is Bommes et al. 2009's smoothness term sum_e w_e (theta_a - theta_b - kappa_ab + pi/2 p_e)^2
// with the integer period jumps p_e removed by the complex-power representation z = exp(4 i theta) (the
// "n-RoSy as z^n" idea, Knoeppel et al. 2013, "Globally optimal direction fields", Sec. 4-5):
//     E(z) = sum_e w_e |z_a - rho_ab z_b|^2 + lambda sum_i c_i |z_i - a_i|^2,  rho_ab = exp(4 i kappa_ab),
// a Hermitian quadratic form z^H A z - 2 Re(z^H b) + const, minimised by A z = b. Hard alignment fixes z_i
// and moves its couplings to the right-hand side. A component without any alignment has the trivial
// minimiser z = 0; there, like Knoeppel et al. (Sec. 5.1, the "smoothest" field), we take the eigenvector of
// the smallest eigenvalue of the component's connection Laplacian, by inverse power iteration with the same
// factorization. The matchings (period jumps) are read off afterwards with cross_matching().
#include <chrono>
#include <cmath>
#include <complex>
#include <numeric>
#include <string>

#include <Eigen/SparseCholesky>
#include <Eigen/SparseCore>
#include <tbb/parallel_for.h>
#ifdef RANGEQUAD_HAVE_CHOLMOD
#include <Eigen/CholmodSupport>
#endif

#include "field_internal.h"
#include "rangequad/core/error.h"
#include "rangequad/field/cross_field.h"

namespace rangequad {

namespace {

using Complex = std::complex<double>;
using SparseMatrix = Eigen::SparseMatrix<Complex, Eigen::ColMajor, int>;
using ComplexVector = Eigen::VectorXcd;
using Clock = std::chrono::steady_clock;

double seconds_since(Clock::time_point t0) { return std::chrono::duration<double>(Clock::now() - t0).count(); }

[[noreturn]] void fail(const std::string& what) { throw InputError("solve_cross_field: " + what); }

void validate(const FieldGraph& g, const CrossFieldOptions& o) {
    const size_t n = g.normal.size();
    if (g.area.size() != n)
        fail("area has " + std::to_string(g.area.size()) + " entries for " + std::to_string(n) + " nodes");
    if (g.edge_weight.size() != g.edges.size())
        fail("edge_weight has " + std::to_string(g.edge_weight.size()) + " entries for " +
             std::to_string(g.edges.size()) + " edges");
    const bool aligned = !g.align_direction.empty() || !g.align_weight.empty();
    if (aligned && (g.align_direction.size() != n || g.align_weight.size() != n))
        fail("align_direction (" + std::to_string(g.align_direction.size()) + ") and align_weight (" +
             std::to_string(g.align_weight.size()) + ") must both be empty or have one entry per node (" +
             std::to_string(n) + ")");
    if (!(o.alignment_strength >= 0.0 && std::isfinite(o.alignment_strength)))
        fail("alignment_strength must be finite and >= 0, got " + std::to_string(o.alignment_strength));
    if (o.max_eigen_iterations < 1) fail("max_eigen_iterations must be >= 1");
    for (size_t i = 0; i < n; ++i) {
        const double len = g.normal[i].norm();
        if (!(std::abs(len - 1.0) <= 1e-4)) fail("normal " + std::to_string(i) + " is not unit (length " + std::to_string(len) + ")");
        if (!(std::isfinite(g.area[i]) && g.area[i] >= 0.0)) fail("area " + std::to_string(i) + " is negative or not finite");
    }
    for (size_t e = 0; e < g.edges.size(); ++e) {
        const auto [a, b] = g.edges[e];
        if (a >= n || b >= n)
            fail("edge " + std::to_string(e) + " (" + std::to_string(a) + ", " + std::to_string(b) +
                 ") refers to a node beyond the " + std::to_string(n) + " nodes");
        if (a == b) fail("edge " + std::to_string(e) + " joins node " + std::to_string(a) + " to itself");
        if (!(std::isfinite(g.edge_weight[e]) && g.edge_weight[e] > 0.0))
            fail("edge_weight " + std::to_string(e) + " must be finite and > 0, got " + std::to_string(g.edge_weight[e]));
    }
    if (aligned)
        for (size_t i = 0; i < n; ++i) {
            const double w = g.align_weight[i];
            if (std::isnan(w) || w < 0.0) fail("align_weight " + std::to_string(i) + " must be >= 0 or hard");
            if (w == 0.0) continue;
            const Vec3 n_i = g.normal[i].normalized();
            const Vec3& d = g.align_direction[i];
            const Vec3 t = d - n_i * n_i.dot(d);
            if (!(t.norm() > 1e-9 * std::max(1.0, d.norm())))
                fail("align_direction " + std::to_string(i) + " has no tangent part (zero or along the normal)");
        }
}

// Connected components, numbered in the order of their smallest node (deterministic).
std::vector<int> connected_components(size_t n, const std::vector<std::array<uint32_t, 2>>& edges, int& count) {
    std::vector<uint32_t> parent(n);
    std::iota(parent.begin(), parent.end(), 0u);
    auto find = [&](uint32_t x) {
        while (parent[x] != x) x = parent[x] = parent[parent[x]];
        return x;
    };
    for (const auto& e : edges) {
        const uint32_t a = find(e[0]), b = find(e[1]);
        if (a != b) parent[std::max(a, b)] = std::min(a, b);
    }
    std::vector<int> label(n, -1);
    count = 0;
    for (size_t i = 0; i < n; ++i) {
        const uint32_t r = find(uint32_t(i));
        if (label[r] < 0) label[r] = count++;
        label[i] = label[r];
    }
    return label;
}

// exp(4 i phi) of a tangent direction d at a node with frame f.
Complex fourth_power(const field_detail::TangentFrame& f, const Vec3& d) {
    const Complex c(d.dot(f.e1), d.dot(f.e2));
    const double r = std::abs(c);
    if (r == 0.0) return Complex(1.0, 0.0);
    const Complex unit = c / r;
    const Complex sq = unit * unit;
    return sq * sq;
}

// One factorization, many solves, behind the backend the options ask for. Both read the lower triangle.
class HermitianSolver {
public:
    explicit HermitianSolver(CrossFieldSolver kind) {
#ifdef RANGEQUAD_HAVE_CHOLMOD
        use_cholmod_ = kind != CrossFieldSolver::SimplicialLdlt;
#else
        if (kind == CrossFieldSolver::Cholmod) fail("solver Cholmod requested, but this build has no CHOLMOD");
#endif
    }
    bool compute(const SparseMatrix& A) {
#ifdef RANGEQUAD_HAVE_CHOLMOD
        if (use_cholmod_) {
            cholmod_.compute(A);
            return cholmod_.info() == Eigen::Success;
        }
#endif
        ldlt_.compute(A);
        return ldlt_.info() == Eigen::Success;
    }
    ComplexVector solve(const ComplexVector& b) {
#ifdef RANGEQUAD_HAVE_CHOLMOD
        if (use_cholmod_) return cholmod_.solve(b);
#endif
        return ldlt_.solve(b);
    }

private:
    Eigen::SimplicialLDLT<SparseMatrix, Eigen::Lower, Eigen::AMDOrdering<int>> ldlt_;
#ifdef RANGEQUAD_HAVE_CHOLMOD
    Eigen::CholmodSupernodalLLT<SparseMatrix, Eigen::Lower> cholmod_;
    bool use_cholmod_ = false;
#endif
};

}  // namespace

CrossFieldResult solve_cross_field(const FieldGraph& graph, const CrossFieldOptions& options) {
    validate(graph, options);
    const auto t_assemble = Clock::now();
    const size_t n = graph.normal.size();
    const size_t m = graph.edges.size();
    CrossFieldResult result;
    if (n == 0) return result;

    std::vector<Vec3> normal(n);
    std::vector<field_detail::TangentFrame> frame(n);
    tbb::parallel_for(size_t(0), n, [&](size_t i) {
        normal[i] = graph.normal[i].normalized();
        frame[i] = field_detail::tangent_frame(normal[i]);
    });

    // rho_e = exp(4 i kappa_ab): b's frame transported into a's tangent plane, read in a's frame.
    std::vector<Complex> rho(m);
    tbb::parallel_for(size_t(0), m, [&](size_t e) {
        const uint32_t a = graph.edges[e][0], b = graph.edges[e][1];
        rho[e] = fourth_power(frame[a], transport(frame[b].e1, normal[b], normal[a]));
    });

    // Alignment targets and weights c_i = lambda * area_i * w_i; hard nodes are eliminated.
    const bool has_alignment = !graph.align_weight.empty();
    std::vector<Complex> target(n, Complex(0.0, 0.0));
    std::vector<double> soft(n, 0.0);
    std::vector<char> hard(n, 0);
    if (has_alignment)
        for (size_t i = 0; i < n; ++i) {
            const double w = graph.align_weight[i];
            if (w == 0.0) continue;
            target[i] = fourth_power(frame[i], graph.align_direction[i]);
            if (w == FieldGraph::hard) {
                hard[i] = 1;
                ++result.hard_constraints;
            } else {
                soft[i] = options.alignment_strength * graph.area[i] * w;
            }
        }

    // Components: those with any effective alignment take the linear solve, the others the eigenproblem.
    const std::vector<int> component = connected_components(n, graph.edges, result.components);
    std::vector<char> component_aligned(size_t(result.components), 0);
    for (size_t i = 0; i < n; ++i)
        if (hard[i] || soft[i] > 0.0) component_aligned[size_t(component[i])] = 1;
    for (char c : component_aligned) result.unaligned_components += !c;

    std::vector<int> unknown(n, -1);
    std::vector<uint32_t> node_of_unknown;
    node_of_unknown.reserve(n);
    for (size_t i = 0; i < n; ++i)
        if (!hard[i]) {
            unknown[i] = int(node_of_unknown.size());
            node_of_unknown.push_back(uint32_t(i));
        }
    const int k = int(node_of_unknown.size());

    // Lower triangle of A (SimplicialLDLT reads only that), and b. The diagonal of a node counts its edges'
    // weights (|rho| = 1) and its soft alignment weight.
    std::vector<double> diagonal(size_t(k), 0.0);
    ComplexVector rhs = ComplexVector::Zero(k);
    std::vector<Eigen::Triplet<Complex, int>> triplets;
    triplets.reserve(m + size_t(k));
    for (size_t e = 0; e < m; ++e) {
        const uint32_t a = graph.edges[e][0], b = graph.edges[e][1];
        const double w = graph.edge_weight[e];
        const int ua = unknown[a], ub = unknown[b];
        if (ua >= 0) diagonal[size_t(ua)] += w;
        if (ub >= 0) diagonal[size_t(ub)] += w;
        if (ua >= 0 && ub >= 0) {
            // A_ab = -w rho, A_ba = -w conj(rho): keep the one below the diagonal.
            if (ua > ub) triplets.emplace_back(ua, ub, -w * rho[e]);
            else triplets.emplace_back(ub, ua, -w * std::conj(rho[e]));
        } else if (ua >= 0) {
            rhs[ua] += w * rho[e] * target[b];  // -A_ab z_b with z_b fixed
        } else if (ub >= 0) {
            rhs[ub] += w * std::conj(rho[e]) * target[a];
        }
    }
    // A component without alignment is singular or nearly so; a tiny shift keeps the factorization
    // definite and makes inverse iteration converge at (lambda_1 + s) / (lambda_2 + s).
    double mean_diagonal = 0.0;
    for (double d : diagonal) mean_diagonal += d;
    mean_diagonal = k > 0 ? std::max(mean_diagonal / k, 1e-300) : 1.0;
    const double shift = 1e-9 * mean_diagonal;
    for (int u = 0; u < k; ++u) {
        const uint32_t i = node_of_unknown[size_t(u)];
        double d = diagonal[size_t(u)] + soft[i];
        rhs[u] += soft[i] * target[i];
        if (!component_aligned[size_t(component[i])]) d += shift;
        // An isolated node with nothing at all: any field; the shift alone would do, keep it well scaled.
        if (d == 0.0) d = 1.0;
        triplets.emplace_back(u, u, Complex(d, 0.0));
    }
    SparseMatrix A(k, k);
    A.setFromTriplets(triplets.begin(), triplets.end());
    triplets.clear();
    triplets.shrink_to_fit();
    result.assemble_seconds = seconds_since(t_assemble);

    const auto t_factor = Clock::now();
    HermitianSolver solver(options.solver);
    if (k > 0) {
        if (!solver.compute(A))
            throw SolverError("solve_cross_field: the factorization of the " + std::to_string(k) + " x " +
                              std::to_string(k) + " smoothness system failed");
    }
    result.factor_seconds = seconds_since(t_factor);

    const auto t_solve = Clock::now();
    ComplexVector z = ComplexVector::Zero(k);
    if (k > 0) z = solver.solve(rhs);

    if (result.unaligned_components > 0) {
        // Inverse power iteration on the unaligned components, all at once: A is block diagonal over the
        // components and b vanishes on these, so their entries evolve independently. Start from z = 1 in
        // every local frame (deterministic); normalise per component every step.
        std::vector<int> free_component_unknowns;
        for (int u = 0; u < k; ++u)
            if (!component_aligned[size_t(component[node_of_unknown[size_t(u)]])]) free_component_unknowns.push_back(u);
        ComplexVector x = ComplexVector::Zero(k);
        for (int u : free_component_unknowns) x[u] = 1.0;
        std::vector<double> norm2(size_t(result.components));
        auto normalise = [&](ComplexVector& v) {
            std::fill(norm2.begin(), norm2.end(), 0.0);
            for (int u : free_component_unknowns) norm2[size_t(component[node_of_unknown[size_t(u)]])] += std::norm(v[u]);
            for (int u : free_component_unknowns) {
                const double s = norm2[size_t(component[node_of_unknown[size_t(u)]])];
                v[u] = s > 0.0 ? v[u] / std::sqrt(s) : Complex(1.0, 0.0);
            }
        };
        normalise(x);
        for (int it = 0; it < options.max_eigen_iterations; ++it) {
            ComplexVector y = solver.solve(x);
            normalise(y);
            // A^{-1} is Hermitian positive definite, so the phase of the converged vector is stable and a
            // plain difference measures convergence.
            std::vector<double> change(size_t(result.components), 0.0);
            for (int u : free_component_unknowns)
                change[size_t(component[node_of_unknown[size_t(u)]])] += std::norm(y[u] - x[u]);
            double worst = 0.0;
            for (double c : change) worst = std::max(worst, c);
            for (int u : free_component_unknowns) x[u] = y[u];
            result.eigen_iterations = it + 1;
            if (std::sqrt(worst) < options.eigen_tolerance) break;
        }
        for (int u : free_component_unknowns) z[u] = x[u];
    }
    result.solve_seconds = seconds_since(t_solve);

    // Unit field: z per node (hard nodes: their target), normalised; theta = arg(z) / 4.
    std::vector<Complex> unit(n);
    for (size_t i = 0; i < n; ++i) {
        const Complex zi = hard[i] ? target[i] : z[unknown[i]];
        const double r = std::abs(zi);
        // z = 0 exactly only at a node that sits on a singularity of the soft solve; any direction is as good.
        unit[i] = r > 0.0 ? zi / r : Complex(1.0, 0.0);
    }
    result.direction.resize(n);
    tbb::parallel_for(size_t(0), n, [&](size_t i) {
        const double theta = std::arg(unit[i]) / 4.0;
        result.direction[i] = frame[i].e1 * std::cos(theta) + frame[i].e2 * std::sin(theta);
    });
    double energy = 0.0;
    for (size_t e = 0; e < m; ++e)
        energy += graph.edge_weight[e] * std::norm(unit[graph.edges[e][0]] - rho[e] * unit[graph.edges[e][1]]);
    result.smoothness_energy = energy;
    return result;
}

}  // namespace rangequad
