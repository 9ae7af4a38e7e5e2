// The mixed-integer quadratic solver (see the header): validation, elimination, the reduced system, the
// relaxed solve, greedy rounding with cheap re-solves, the final solve.
#include "rangequad/param/mixed_integer_solver.h"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <memory>
#include <numeric>
#include <stdexcept>
#include <string>

#include "constraint_elimination.h"
#include "conjugate_gradient.h"
#include "multigrid.h"
#include "rangequad/core/error.h"
#include "sparse_cholesky.h"
#include "sparse_kernels.h"

namespace rangequad {

using namespace mi_detail;

namespace {

using Clock = std::chrono::steady_clock;
double seconds_since(Clock::time_point t0) { return std::chrono::duration<double>(Clock::now() - t0).count(); }

[[noreturn]] void invalid(const std::string& what) { throw std::invalid_argument("solve_mixed_integer: " + what); }

void validate(const MixedIntegerProblem& p, const MixedIntegerOptions& o) {
    const Eigen::Index n = p.A.rows();
    if (p.A.cols() != n)
        invalid("A is " + std::to_string(p.A.rows()) + " x " + std::to_string(p.A.cols()) + ", not square");
    if (p.b.size() != n) invalid("b has " + std::to_string(p.b.size()) + " entries, A has " + std::to_string(n) + " rows");
    for (Eigen::Index c = 0; c < p.A.outerSize(); ++c)
        for (SparseMatrix::InnerIterator it(p.A, c); it; ++it)
            if (!std::isfinite(it.value()))
                invalid("A(" + std::to_string(it.row()) + ", " + std::to_string(c) + ") is not finite");
    for (Eigen::Index i = 0; i < n; ++i)
        if (!std::isfinite(p.b[i])) invalid("b[" + std::to_string(i) + "] is not finite");
    for (size_t c = 0; c < p.constraints.size(); ++c) {
        const LinearConstraint& row = p.constraints[c];
        if (!std::isfinite(row.rhs)) invalid("constraint " + std::to_string(c) + ": rhs is not finite");
        for (size_t t = 0; t < row.terms.size(); ++t) {
            if (Eigen::Index(row.terms[t].first) >= n)
                invalid("constraint " + std::to_string(c) + ", term " + std::to_string(t) + ": variable " +
                        std::to_string(row.terms[t].first) + " out of range (n = " + std::to_string(n) + ")");
            if (!std::isfinite(row.terms[t].second))
                invalid("constraint " + std::to_string(c) + ", term " + std::to_string(t) + ": coefficient is not finite");
        }
    }
    std::vector<uint8_t> seen(size_t(n), 0);
    for (size_t k = 0; k < p.integer_variables.size(); ++k) {
        const uint32_t v = p.integer_variables[k];
        if (Eigen::Index(v) >= n)
            invalid("integer_variables[" + std::to_string(k) + "] = " + std::to_string(v) + " out of range (n = " +
                    std::to_string(n) + ")");
        if (seen[v]) invalid("integer_variables[" + std::to_string(k) + "] = " + std::to_string(v) + " is repeated");
        seen[v] = 1;
    }
    if (!(o.rounding_budget >= 0.0)) invalid("options.rounding_budget must be >= 0");
    if (!(o.max_round_fraction > 0.0 && o.max_round_fraction <= 1.0))
        invalid("options.max_round_fraction must be in (0, 1]");
    if (o.max_rounds < 1) invalid("options.max_rounds must be >= 1");
    if (o.cg_max_iterations < 1) invalid("options.cg_max_iterations must be >= 1");
    if (!(o.cg_tolerance > 0.0) || !(o.rounding_cg_tolerance > 0.0)) invalid("options: CG tolerances must be > 0");
}

// M with the rows and columns of the held unknowns replaced by those of the identity (scaled by their
// diagonal): a matrix of the same pattern whose factorization or multigrid serves the free subsystem.
SparseMatrix held_matrix(const SparseMatrix& M, const std::vector<uint8_t>& fixed) {
    SparseMatrix H = M;
    for (Eigen::Index c = 0; c < H.outerSize(); ++c)
        for (SparseMatrix::InnerIterator it(H, c); it; ++it)
            if ((fixed[size_t(c)] || fixed[size_t(it.row())]) && it.row() != c) it.valueRef() = 0.0;
    return H;
}

class DirectPreconditioner : public Preconditioner {
public:
    explicit DirectPreconditioner(const SparseCholesky& f) : factor_(f) {}
    void apply(const Eigen::VectorXd& r, Eigen::VectorXd& z, const std::vector<uint8_t>&) const override {
        factor_.solve(r, z);
    }

private:
    const SparseCholesky& factor_;
};

// Solves the reduced system with some unknowns held, by conjugate gradients preconditioned by a
// factorization or a multigrid hierarchy of M with the unknowns held *when it was built*. Holding more
// unknowns later changes the matrix by a low-rank term, which such a stale preconditioner turns into
// outlying eigenvalues, one or so per newly held unknown: CG still converges but slows down. A converged
// solve therefore rebuilds first when most held unknowns are new since the build, and otherwise allows a
// stale preconditioner max(kStaleMinimum, kStaleFactor x the iterations of the first solve after the build)
// iterations, beyond which it is rebuilt for the unknowns held now and CG continues from where it stopped.
// A multigrid that does not converge at all falls back to a factorization.
class ReducedSolver {
public:
    static constexpr int kStaleMinimum = 20, kStaleFactor = 1;

    ReducedSolver(const SparseMatrix& M, const Eigen::VectorXd& rhs, const MixedIntegerOptions& o,
                  MixedIntegerStats& stats)
        : M_(M), rhs_(rhs), options_(o), stats_(stats) {
        const size_t m = size_t(M.rows());
        multigrid_ = o.linear_solver == MixedIntegerLinearSolver::Multigrid ||
                     (o.linear_solver == MixedIntegerLinearSolver::Automatic && m > o.direct_max_unknowns);
    }

    // An intermediate solve between rounds: at most `max_iterations`, with whatever preconditioner there is
    // (it only informs the next rounding decisions; the final solve is converged).
    void improve(Eigen::VectorXd& y, const std::vector<uint8_t>& fixed, double tolerance, int max_iterations) {
        if (!preconditioner_) build(fixed);
        run(y, fixed, tolerance, max_iterations);
        fresh_ = false;
    }

    void solve(Eigen::VectorXd& y, const std::vector<uint8_t>& fixed, double tolerance) {
        // Most of the held unknowns new since the build: rebuild right away.
        const auto held = size_t(std::count(fixed.begin(), fixed.end(), uint8_t(1)));
        if (!preconditioner_ || held > 2 * held_when_built_ + kStaleMinimum) build(fixed);
        if (fixed != built_for_) {
            const int cap = std::min(options_.cg_max_iterations, std::max(kStaleMinimum, kStaleFactor * fresh_iterations_));
            if (run(y, fixed, tolerance, cap).converged) return;
            build(fixed);
        }
        CgResult r = run(y, fixed, tolerance, options_.cg_max_iterations);
        if (fresh_) fresh_iterations_ = r.iterations;
        fresh_ = false;
        if (r.converged) return;
        if (multigrid_) {  // last resort: a factorization
            multigrid_ = false;
            build(fixed);
            r = run(y, fixed, tolerance, options_.cg_max_iterations);
            if (r.converged) return;
        }
        throw SolverError("solve_mixed_integer: conjugate gradients did not converge (relative residual " +
                          std::to_string(r.relative_residual) + " after " + std::to_string(r.iterations) +
                          " iterations, tolerance " + std::to_string(tolerance) + ")");
    }

private:
    CgResult run(Eigen::VectorXd& y, const std::vector<uint8_t>& fixed, double tolerance, int max_iterations) {
        const CgResult r = conjugate_gradient(M_, rhs_, fixed, *preconditioner_, tolerance, max_iterations, y);
        ++stats_.cg_solves;
        stats_.cg_iterations += r.iterations;
        return r;
    }

    void build(const std::vector<uint8_t>& fixed) {
        preconditioner_.reset();
        const bool any_fixed = std::find(fixed.begin(), fixed.end(), uint8_t(1)) != fixed.end();
        if (any_fixed) held_ = held_matrix(M_, fixed);
        const SparseMatrix& matrix = any_fixed ? held_ : M_;  // the multigrid keeps a reference to it
        if (multigrid_) {
            try {
                MultigridOptions mo;
                mo.coarsest_size = options_.multigrid_coarsest_size;
                mo.singular_pivot_ratio = options_.singular_pivot_ratio;
                auto mg = std::make_unique<Multigrid>(matrix, mo);
                ++stats_.multigrid_builds;
                stats_.used_multigrid = true;
                stats_.multigrid_levels = mg->levels();
                stats_.multigrid_operator_complexity = mg->operator_complexity();
                preconditioner_ = std::move(mg);
            } catch (const SolverError&) {
                multigrid_ = false;  // a singular coarsest level: let the factorization say what is wrong
            }
        }
        if (!multigrid_) {
            if (!factor_) factor_ = std::make_unique<SparseCholesky>();
            ++stats_.factorizations;
            if (!factor_->factorize(matrix, options_.singular_pivot_ratio))
                invalid("the reduced system (" + std::to_string(M_.rows()) +
                        " unknowns) is singular: the constraints leave a null space of the energy (is the gauge "
                        "fixed?); pivot ratio " + std::to_string(factor_->pivot_ratio()));
            preconditioner_ = std::make_unique<DirectPreconditioner>(*factor_);
        }
        built_for_ = fixed;
        held_when_built_ = size_t(std::count(fixed.begin(), fixed.end(), uint8_t(1)));
        fresh_ = true;
    }

    const SparseMatrix& M_;
    const Eigen::VectorXd& rhs_;
    const MixedIntegerOptions& options_;
    MixedIntegerStats& stats_;
    bool multigrid_ = false;
    SparseMatrix held_;
    std::unique_ptr<SparseCholesky> factor_;
    std::unique_ptr<Preconditioner> preconditioner_;
    std::vector<uint8_t> built_for_;
    size_t held_when_built_ = 0;
    bool fresh_ = false;          // no solve since the last build
    int fresh_iterations_ = 0;    // iterations of the first solve after the last build
};

// Gauss-Seidel updates spreading from the neighbours of the newly fixed unknowns, each computing its own
// residual, a neighbour queued again while its residual exceeds `tolerance`; at most `max_updates`.
size_t local_gauss_seidel(const SparseMatrix& M, const Eigen::VectorXd& rhs, const std::vector<uint8_t>& fixed,
                          const std::vector<uint32_t>& newly_fixed, double tolerance, size_t max_updates,
                          Eigen::VectorXd& y) {
    const size_t m = size_t(M.rows());
    std::vector<uint8_t> queued(m, 0);
    std::vector<uint32_t> queue;
    size_t head = 0;
    auto push_neighbours = [&](uint32_t c) {
        for (SparseMatrix::InnerIterator it(M, c); it; ++it) {
            const size_t j = size_t(it.row());
            if (!fixed[j] && !queued[j]) {
                queued[j] = 1;
                queue.push_back(uint32_t(j));
            }
        }
    };
    for (uint32_t c : newly_fixed) push_neighbours(c);
    size_t updates = 0;
    while (head < queue.size() && updates < max_updates) {
        const uint32_t i = queue[head++];
        queued[i] = 0;
        double r = rhs[i], diagonal = 0.0;
        for (SparseMatrix::InnerIterator it(M, i); it; ++it) {
            r -= it.value() * y[it.row()];
            if (it.row() == Eigen::Index(i)) diagonal = it.value();
        }
        if (std::abs(r) <= tolerance) continue;
        y[i] += r / diagonal;
        ++updates;
        push_neighbours(i);
    }
    return updates;
}

double energy(const SparseMatrix& A, const Eigen::VectorXd& b, const Eigen::VectorXd& x) {
    Eigen::VectorXd Ax;
    multiply_symmetric(A, x, Ax);
    return 0.5 * dot(x, Ax) - dot(b, x);
}

double max_constraint_residual(const std::vector<LinearConstraint>& constraints, const Eigen::VectorXd& x) {
    double worst = 0.0;
    for (const LinearConstraint& row : constraints) {
        double s = -row.rhs;
        for (const auto& [v, c] : row.terms) s += c * x[v];
        worst = std::max(worst, std::abs(s));
    }
    return worst;
}

}  // namespace

Eigen::VectorXd solve_mixed_integer(const MixedIntegerProblem& problem, const MixedIntegerOptions& options,
                                    MixedIntegerStats* stats_out) {
    validate(problem, options);
    MixedIntegerStats stats;
    const size_t n = size_t(problem.A.rows());
    stats.variables = n;
    stats.constraints_given = problem.constraints.size();
    stats.integer_variables = problem.integer_variables.size();
    SparseMatrix compressed;
    if (!problem.A.isCompressed()) {
        compressed = problem.A;
        compressed.makeCompressed();
    }
    const SparseMatrix& A = problem.A.isCompressed() ? problem.A : compressed;

    // 1. Elimination: x = P y + p0.
    auto t0 = Clock::now();
    std::vector<uint8_t> is_integer(n, 0);
    for (uint32_t v : problem.integer_variables) is_integer[v] = 1;
    const ConstraintElimination elim =
        eliminate_constraints(n, problem.constraints, is_integer, options.round_integers);
    stats.constraints_independent = elim.independent;
    stats.constraints_dependent = elim.dependent;
    stats.auxiliary_integer_variables = elim.auxiliary;
    stats.reduced_variables = n - elim.independent;
    stats.seconds_elimination = seconds_since(t0);

    // The reduced system M y = rhs, M = P^T A P, rhs = P^T (b - A p0).
    t0 = Clock::now();
    const SparseMatrix P_columns = elim.P;
    const SparseMatrix M = galerkin_product(A, P_columns, elim.P);
    stats.reduced_nonzeros = size_t(M.nonZeros());
    Eigen::VectorXd rhs;
    {
        Eigen::VectorXd Ap0;
        multiply_symmetric(A, elim.p0, Ap0);
        multiply_transpose(P_columns, problem.b - Ap0, rhs);
    }
    const size_t m = size_t(M.rows());
    for (size_t c = 0; c < m; ++c) {
        const double d = M.coeff(Eigen::Index(c), Eigen::Index(c));
        if (!(d > 0.0)) {
            const uint32_t v = elim.column_variable[c];
            invalid("the reduced system is singular: " +
                    (v < n ? "variable " + std::to_string(v) : "an auxiliary integer variable") +
                    " has no energy (diagonal " + std::to_string(d) + ") and is not fixed by the constraints");
        }
    }
    stats.seconds_assembly = seconds_since(t0);

    if (m == 0) {  // the constraints determine everything
        const Eigen::VectorXd x = elim.p0;
        stats.energy_relaxed = stats.energy = energy(A, problem.b, x);
        stats.constraint_residual_max = max_constraint_residual(problem.constraints, x);
        if (stats_out) *stats_out = stats;
        return x;
    }

    // 2. The relaxed solve.
    t0 = Clock::now();
    ReducedSolver solver(M, rhs, options, stats);
    std::vector<uint8_t> fixed(m, 0);
    Eigen::VectorXd y = Eigen::VectorXd::Zero(Eigen::Index(m));
    std::vector<uint32_t> free_integers;
    for (size_t c = 0; c < m; ++c)
        if (elim.column_integer[c]) free_integers.push_back(uint32_t(c));
    stats.integer_variables_free = free_integers.size();
    const bool rounding = options.round_integers && !free_integers.empty();
    solver.solve(y, fixed, rounding ? options.rounding_cg_tolerance : options.cg_tolerance);
    auto to_x = [&](const Eigen::VectorXd& yy) {
        Eigen::VectorXd x;
        multiply_rows(elim.P, yy, x);
        return Eigen::VectorXd(x + elim.p0);
    };
    stats.energy_relaxed = energy(A, problem.b, to_x(y));
    stats.seconds_relaxed_solve = seconds_since(t0);

    // 3. Greedy rounding in at most max_rounds rounds.
    t0 = Clock::now();
    if (rounding) {
        const double rhs_scale = std::sqrt(squared_norm(rhs) / double(std::max<size_t>(1, m)));
        std::vector<uint32_t> remaining = free_integers;
        while (!remaining.empty()) {
            std::vector<std::pair<double, uint32_t>> order;
            order.reserve(remaining.size());
            for (uint32_t c : remaining) order.push_back({std::abs(y[c] - std::round(y[c])), c});
            std::sort(order.begin(), order.end());
            const size_t left = order.size();
            const int rounds_left = std::max(1, options.max_rounds - stats.rounding_rounds);
            const size_t at_least = (left + size_t(rounds_left) - 1) / size_t(rounds_left);
            const size_t cap = std::max<size_t>(1, size_t(options.max_round_fraction * double(left)));
            size_t count = 0;
            double spent = 0.0;
            while (count < left && (count == 0 || spent + order[count].first <= options.rounding_budget))
                spent += order[count++].first;
            count = std::min(std::max(std::min(count, cap), at_least), left);

            std::vector<uint32_t> newly_fixed;
            for (size_t k = 0; k < count; ++k) {
                const uint32_t c = order[k].second;
                y[c] = std::round(y[c]);
                fixed[c] = 1;
                newly_fixed.push_back(c);
            }
            remaining.clear();
            for (size_t k = count; k < left; ++k) remaining.push_back(order[k].second);
            std::sort(remaining.begin(), remaining.end());
            ++stats.rounding_rounds;
            if (options.rounding_progress) options.rounding_progress(free_integers.size() - remaining.size(), free_integers.size());
            if (remaining.empty()) break;  // the final solve follows
            if (options.gauss_seidel_max_updates > 0)
                stats.gauss_seidel_updates +=
                    local_gauss_seidel(M, rhs, fixed, newly_fixed, options.rounding_cg_tolerance * rhs_scale,
                                       options.gauss_seidel_max_updates, y);
            solver.improve(y, fixed, options.rounding_cg_tolerance, options.rounding_cg_iterations);
        }
    }
    stats.seconds_rounding = seconds_since(t0);

    // The final solve: every integer held (or, without rounding, the relaxed solve already was final).
    t0 = Clock::now();
    if (rounding) {
        const int before = stats.cg_iterations;
        solver.solve(y, fixed, options.cg_tolerance);
        stats.cg_iterations_final = stats.cg_iterations - before;
    }
    const Eigen::VectorXd x = to_x(y);
    stats.seconds_final_solve = seconds_since(t0);

    if (options.round_integers)
        for (uint32_t v : problem.integer_variables)
            if (x[v] != std::round(x[v]))
                throw std::logic_error("solve_mixed_integer: internal error: integer variable " + std::to_string(v) +
                                       " came out as " + std::to_string(x[v]));
    stats.energy = rounding ? energy(A, problem.b, x) : stats.energy_relaxed;
    stats.constraint_residual_max = max_constraint_residual(problem.constraints, x);
    if (stats_out) *stats_out = stats;
    return x;
}

}  // namespace rangequad
