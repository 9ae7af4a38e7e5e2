#pragma once
// Exact Gauss elimination of sparse linear constraints C x = d (step 1 of solve_mixed_integer): the
// constrained variables are expressed in terms of free ones, x = P y + p0. Internal to src/param.
//
// Rows are taken sparsest first (ties by their index) and each is reduced by the pivots found before it.
// A reduced row that still has a real (non-integer) variable pivots on the real variable of largest |coef|
// (ties: the variable that occurs in the fewest constraints, then the smallest index). A row of integer
// variables only is scaled to integer coefficients, divided by their gcd (its right-hand side must then be an
// integer: otherwise the constraint has no integer solution), and pivots on a coefficient +-1. If it has
// none, a unimodular change of variables creates one (Euclid's algorithm on the coefficients): x_i = s -
// sum_j q_j x_j with a new auxiliary integer variable s, q_j = round(c_j / c_i), repeated until some
// coefficient is +-1. Every eliminated integer variable is therefore an integer combination (integer
// coefficients, integer constant) of free integer variables: once those are integers, so is it, exactly.
// Rows that reduce to 0 = 0 are dropped; a row that reduces to 0 = c, c != 0, throws std::invalid_argument.
#include <cstddef>
#include <cstdint>
#include <utility>
#include <vector>

#include <Eigen/Core>
#include <Eigen/SparseCore>

#include "rangequad/param/mixed_integer_solver.h"

namespace rangequad {
namespace mi_detail {

using SparseMatrix = Eigen::SparseMatrix<double>;                         // column-major
using SparseMatrixRows = Eigen::SparseMatrix<double, Eigen::RowMajor>;

struct ConstraintElimination {
    size_t variables = 0;     // n
    size_t auxiliary = 0;     // auxiliary integer variables made by the unimodular changes
    size_t independent = 0;   // constraint rows that eliminated a variable
    size_t dependent = 0;     // rows that reduced to 0 = 0
    // The reduced unknowns y: the free original variables in increasing order, then the auxiliaries.
    std::vector<uint32_t> column_variable;  // per column: its variable (>= n for an auxiliary)
    std::vector<uint8_t> column_integer;    // per column: 1 for an integer unknown
    std::vector<int32_t> variable_column;   // per original variable: its column, -1 if eliminated
    SparseMatrixRows P;                     // n x columns: x = P y + p0
    Eigen::VectorXd p0;                     // n
    // Eliminated original integer variables, whose rows of P must come out integral.
    std::vector<uint32_t> eliminated_integers;
};

// `is_integer` has one entry per original variable. With `integral` false (the caller will not round)
// integer-only rows are eliminated like the others and their right-hand sides are not checked for
// integrality. Throws std::invalid_argument naming the constraint (its index in `constraints`).
ConstraintElimination eliminate_constraints(size_t n, const std::vector<LinearConstraint>& constraints,
                                            const std::vector<uint8_t>& is_integer, bool integral);

}  // namespace mi_detail
}  // namespace rangequad
