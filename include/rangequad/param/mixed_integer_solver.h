#pragma once
// A mixed-integer quadratic solver in the spirit of CoMISo (Bommes et al. 2009), written for rangequad:
//
//   minimise  1/2 x^T A x - b^T x   subject to   C x = d,   x_k integer for k in `integer_variables`.
//
// A is symmetric positive semi-definite; the caller makes the constrained problem well posed (it fixes the
// gauge, for instance one vertex at (0, 0), with a constraint). Method:
//  1. Constraints are made independent by exact Gauss elimination, sparsest rows first, pivoting on a real
//     variable with the largest coefficient where the row has one (so integer variables stay integral),
//     otherwise on an integer variable with coefficient +-1 (integer rows are scaled to integers and
//     normalised by their gcd; a row without a +-1 gets one by a unimodular change of variables, which adds an
//     auxiliary integer variable); dependent rows (0 = 0) are dropped; an inconsistent row (0 = c, c != 0), or
//     an integer row whose gcd does not divide its right-hand side, is an error. Each eliminated variable
//     becomes an affine combination of the others, x = P y + p0, and each eliminated integer variable an
//     integer combination of free integer variables plus an integer: once those are rounded it is exactly
//     integral too (checked).
//  2. The relaxed reduced problem P^T A P y = P^T (b - A p0) is solved by conjugate gradients preconditioned
//     by a sparse Cholesky factorization (CHOLMOD's supernodal LLT where the build has it, Eigen's
//     SimplicialLDLT otherwise; then CG converges in an iteration or two) or, for large systems, by a
//     smoothed-aggregation multigrid (src/param/multigrid.h).
//  3. Greedy rounding in at most `max_rounds` rounds: the free integer variables ordered by distance to the
//     nearest integer; each round fixes from the front until the summed rounding distance would pass
//     `rounding_budget` (at least one variable, at most `max_round_fraction` of those left, but at least
//     remaining / rounds left), moves them to the right-hand side, and updates the others: local Gauss-Seidel
//     on the neighbourhood of the fixed variables, then at most `rounding_cg_iterations` warm-started CG
//     iterations with the preconditioner at hand.
//  4. A final solve with every integer fixed, to `cg_tolerance`. A preconditioner built before the latest
//     integers were fixed is rebuilt (refactorization, or a new hierarchy) only when CG with it is slow.
// No diagonal regularisation is added: a singular reduced system is reported, not perturbed.
// Deterministic: the same problem gives the same x bit for bit whatever the thread count (TBB loops write
// disjoint entries and reduce in a fixed order; CHOLMOD runs on one thread of the BLAS).
//
// Cost, measured on parametrization-like problems (tests/mixed_integer_problems.h) on 2 cores shared with
// other work (load 4-6): 90k unknowns and 500 integers in about 3 s, 320k unknowns and 1500-5000 integers
// in 13-15 s (setup of the hierarchy ~2.5 s, twice; relaxed solve ~70 CG iterations; 12 rounds of 8; final
// solve ~17). The multigrid's iterations grow with the number of free integer *translations*: each couples
// weakly to a whole seam and makes a near-null mode of the energy (its compensated energy is 1-5% of its
// own) that the hierarchy only approximates (about 20 iterations without them, 35-55 with 80 of them on
// 90k unknowns, 65-80 with 360 on 300k). A direct factorization of a surface-like system costs about n^1.5
// (1 s for 90k, 7 s for 300k unknowns with Debian's reference BLAS; an optimised BLAS is several times
// faster), and each CG iteration it preconditions costs two triangular solves.
#include <functional>
#include <cstddef>
#include <cstdint>
#include <utility>
#include <vector>

#include <Eigen/Core>
#include <Eigen/SparseCore>

namespace rangequad {

// sum_k coefficient_k * x_{variable_k} = rhs. Repeated variables are summed.
struct LinearConstraint {
    std::vector<std::pair<uint32_t, double>> terms;
    double rhs = 0.0;
};

struct MixedIntegerProblem {
    Eigen::SparseMatrix<double> A;   // n x n, symmetric (both triangles stored)
    Eigen::VectorXd b;               // n
    std::vector<LinearConstraint> constraints;
    std::vector<uint32_t> integer_variables;  // distinct indices < n
};

enum class MixedIntegerLinearSolver {
    Automatic,  // Direct up to `direct_max_unknowns` reduced unknowns, Multigrid above
    Direct,     // sparse Cholesky (CHOLMOD supernodal LLT, or Eigen's SimplicialLDLT), as preconditioner too
    Multigrid,  // conjugate gradients preconditioned by smoothed-aggregation multigrid
};

struct MixedIntegerOptions {
    double rounding_budget = 0.5;      // summed |x - round(x)| allowed per round
    double max_round_fraction = 0.25;  // at most this fraction of the remaining integers per round ...
    int max_rounds = 12;               // ... unless more are needed to finish within this many rounds (>= 1)
    int cg_max_iterations = 200;
    double cg_tolerance = 1e-10;       // relative residual of the final solve (and of the relaxed one when
                                       // round_integers is false)
    double rounding_cg_tolerance = 1e-6;  // relative residual of the relaxed and intermediate solves that
                                          // only decide the rounding ...
    int rounding_cg_iterations = 8;       // ... and the iterations an intermediate solve may take at most
    // Local Gauss-Seidel updates around the integers fixed in a round, before the conjugate gradients
    // (0 disables them).
    size_t gauss_seidel_max_updates = 100000;
    bool round_integers = true;        // false: stop after the relaxed solve (integers stay real)
    MixedIntegerLinearSolver linear_solver = MixedIntegerLinearSolver::Automatic;
    // Automatic: the largest reduced system solved with a direct factorization (see Cost above).
    size_t direct_max_unknowns = 40000;
    size_t multigrid_coarsest_size = 2000;  // multigrid levels are coarsened down to about this many unknowns
    // The Cholesky factorization declares the reduced system singular when its smallest pivot falls below
    // this fraction of its largest. A well-posed system has a ratio above 1 / condition number (0.04 for a
    // gauge-fixed 300 x 300 grid Laplacian, 3e-7 with a 1e6 times stiffer gauge); round-off leaves a singular
    // one at about n * 1e-17 (8e-13 for that grid without gauge), which CHOLMOD does not reject by itself.
    double singular_pivot_ratio = 1e-10;
    // Called from the calling thread after each rounding round: integers rounded so far, and their total.
    std::function<void(size_t rounded, size_t total)> rounding_progress;
};

struct MixedIntegerStats {
    size_t variables = 0;               // n
    size_t constraints_given = 0;
    size_t constraints_independent = 0; // after elimination (= eliminated original variables)
    size_t constraints_dependent = 0;   // dropped (reduced to 0 = 0)
    size_t reduced_variables = 0;       // n - eliminated
    size_t auxiliary_integer_variables = 0;  // made by unimodular changes (integer rows without a +-1)
    size_t reduced_nonzeros = 0;        // of P^T A P
    size_t integer_variables = 0;       // integer variables given ...
    size_t integer_variables_free = 0;  // ... of which not eliminated (the ones rounded, with the auxiliaries)
    int rounding_rounds = 0;
    int factorizations = 0;
    int multigrid_builds = 0;
    bool used_multigrid = false;
    size_t multigrid_levels = 0;
    double multigrid_operator_complexity = 0.0;
    int cg_solves = 0;
    int cg_iterations = 0;              // summed over all solves
    int cg_iterations_final = 0;        // of the final solve
    size_t gauss_seidel_updates = 0;
    double energy_relaxed = 0.0;        // 1/2 x^T A x - b^T x at the relaxed solution
    double energy = 0.0;                // ... at the returned solution
    double constraint_residual_max = 0.0;  // max |C x - d| at the returned solution
    double seconds_elimination = 0.0, seconds_assembly = 0.0, seconds_relaxed_solve = 0.0,
           seconds_rounding = 0.0, seconds_final_solve = 0.0;
};

// Returns x (size n) satisfying every constraint to round-off and, when round_integers, with every integer
// variable exactly integral (including those eliminated in terms of others). Throws std::invalid_argument on
// invalid input (sizes, non-finite values, out-of-range or repeated indices, invalid options), inconsistent
// constraints, integer constraints without integer solution (or whose coefficients no small multiple makes
// integers), or a singular reduced system (naming which), and
// SolverError (rangequad/core/error.h) when CG does not converge even with a fresh factorization. A is
// assumed symmetric (not checked).
Eigen::VectorXd solve_mixed_integer(const MixedIntegerProblem& problem, const MixedIntegerOptions& options = {},
                                    MixedIntegerStats* stats = nullptr);

}  // namespace rangequad
