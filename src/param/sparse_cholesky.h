#pragma once
// A sparse Cholesky factorization of a symmetric positive definite matrix: CHOLMOD's supernodal LLT where
// the build has it (RANGEQUAD_HAVE_CHOLMOD), Eigen's SimplicialLDLT otherwise. Only the lower triangle is
// read. Internal to src/param; CHOLMOD is included by the .cpp only.
#include <memory>
#include <vector>

#include <Eigen/Core>
#include <Eigen/SparseCore>

namespace rangequad {
namespace mi_detail {

using SparseMatrix = Eigen::SparseMatrix<double>;

class SparseCholesky {
public:
    SparseCholesky();
    ~SparseCholesky();
    SparseCholesky(const SparseCholesky&) = delete;
    SparseCholesky& operator=(const SparseCholesky&) = delete;

    // Factorizes M. The symbolic analysis of the first call is reused by later calls, which must pass a
    // matrix of the same pattern. False when M is not numerically positive definite: a pivot <= 0, or a
    // pivot ratio min/max (of LDLT's D, or of LLT's squared diagonal) below `singular_ratio`.
    bool factorize(const SparseMatrix& M, double singular_ratio);
    void solve(const Eigen::VectorXd& r, Eigen::VectorXd& z) const;
    double pivot_ratio() const { return pivot_ratio_; }
    static const char* backend_name();

private:
    struct Impl;
    std::unique_ptr<Impl> impl_;
    double pivot_ratio_ = 0.0;
};

}  // namespace mi_detail
}  // namespace rangequad
