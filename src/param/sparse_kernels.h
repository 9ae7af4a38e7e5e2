#pragma once
// Sparse kernels of the mixed-integer solver, TBB-parallel with results independent of the thread count:
// every output entry is computed by one task in a fixed order, and reductions add fixed-size blocks in
// block order. Internal to src/param.
#include <cstddef>
#include <cstdint>
#include <vector>

#include <Eigen/Core>
#include <Eigen/SparseCore>

namespace rangequad {
namespace mi_detail {

using SparseMatrix = Eigen::SparseMatrix<double>;                         // column-major
using SparseMatrixRows = Eigen::SparseMatrix<double, Eigen::RowMajor>;

// Deterministic dot product and squared norm (fixed blocks summed in order).
double dot(const Eigen::VectorXd& a, const Eigen::VectorXd& b);
inline double squared_norm(const Eigen::VectorXd& a) { return dot(a, a); }

// y = M x for a symmetric M (column c of M is row c): y_c = M(:, c) . x, one column per task. With `skip`
// (one flag per column, may be null) the flagged entries of y are set to 0 instead.
void multiply_symmetric(const SparseMatrix& M, const Eigen::VectorXd& x, Eigen::VectorXd& y,
                        const std::vector<uint8_t>* skip = nullptr);

// y = P x (P by rows) and y = P^T x (P by columns).
void multiply_rows(const SparseMatrixRows& P, const Eigen::VectorXd& x, Eigen::VectorXd& y);
void multiply_transpose(const SparseMatrix& P, const Eigen::VectorXd& x, Eigen::VectorXd& y);

// C = A B (both column-major).
SparseMatrix multiply(const SparseMatrix& A, const SparseMatrix& B);

// P^T A P for a symmetric A, with P given both by columns and by rows. Each column of the result is
// accumulated as P^T (A P(:, c)) through two sparse accumulators, without forming A P.
SparseMatrix galerkin_product(const SparseMatrix& A, const SparseMatrix& P_columns, const SparseMatrixRows& P_rows);

}  // namespace mi_detail
}  // namespace rangequad
