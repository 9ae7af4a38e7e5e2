#pragma once
// A mixed-integer quadratic solver in the spirit of CoMISo (Bommes et al. 2009), written for rangequad:
//
//   minimise  1/2 x^T A x - b^T x   subject to   C x = d,   x_k integer for k in `integer_variables`.
//
// A is symmetric positive semi-definite; the caller makes the constrained problem well posed (it fixes the
// gauge, for instance one vertex at (0, 0), with a constraint). Method:
//  1. Constraints are made independent by exact Gauss elimination, sparsest rows first, pivoting on a real
//     variable with a large coefficient where the row has one (so integer variables stay integral),
//     otherwise on an integer variable with coefficient +-1 (integer rows are normalised by their gcd);
//     dependent rows (0 = 0) are dropped; an inconsistent row (0 = c, c != 0) is an error.
//     Each eliminated variable becomes an affine combination of the others: x = P y + p0.
//  2. The relaxed reduced problem P^T A P y = P^T (b - A p0) is solved by a sparse Cholesky factorization
//     (CHOLMOD where the build has it, Eigen's SimplicialLDLT otherwise).
//  3. Greedy rounding: integer variables ordered by distance to the nearest integer; each round fixes from the
//     front until the summed rounding distance would pass `rounding_budget` (at least one variable, at most
//     `max_round_fraction` of those left), substitutes them, and re-solves (warm-started conjugate gradients on
//     the reduced system, falling back to a new factorization when CG does not converge), until none is left.
//     A final solve with every integer fixed.
// Deterministic: the same problem gives the same x bit for bit whatever the thread count.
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

struct MixedIntegerOptions {
    double rounding_budget = 0.5;      // summed |x - round(x)| allowed per round
    double max_round_fraction = 0.25;  // at most this fraction of the remaining integers per round
    int cg_max_iterations = 200;
    double cg_tolerance = 1e-10;       // relative residual
    bool round_integers = true;        // false: stop after the relaxed solve (integers stay real)
};

struct MixedIntegerStats {
    size_t variables = 0;               // n
    size_t constraints_given = 0;
    size_t constraints_independent = 0; // after elimination (= eliminated variables)
    size_t reduced_variables = 0;       // n - eliminated
    size_t integer_variables = 0;       // integer variables given ...
    size_t integer_variables_free = 0;  // ... of which not eliminated (the ones rounded)
    int rounding_rounds = 0;
    int factorizations = 0;
    int cg_solves = 0;
    double energy_relaxed = 0.0;        // 1/2 x^T A x - b^T x at the relaxed solution
    double energy = 0.0;                // ... at the returned solution
    double seconds_elimination = 0.0, seconds_relaxed_solve = 0.0, seconds_rounding = 0.0;
};

// Returns x (size n) satisfying every constraint to round-off and, when round_integers, with every integer
// variable exactly integral (including those eliminated in terms of others). Throws std::invalid_argument on
// inconsistent constraints, out-of-range indices or a singular reduced system (names which).
Eigen::VectorXd solve_mixed_integer(const MixedIntegerProblem& problem, const MixedIntegerOptions& options = {},
                                    MixedIntegerStats* stats = nullptr);

}  // namespace rangequad
