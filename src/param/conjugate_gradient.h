#pragma once
// Preconditioned conjugate gradients on a symmetric positive definite system with some unknowns held at
// given values (the integers fixed so far): solves M_SS y_S = rhs_S - M_SK y_K over the free set S.
// Internal to src/param.
#include <cstdint>
#include <vector>

#include <Eigen/Core>
#include <Eigen/SparseCore>

namespace rangequad {
namespace mi_detail {

using SparseMatrix = Eigen::SparseMatrix<double>;

// z ~ M^-1 r on the free unknowns. `fixed` (one flag per unknown) marks the held ones: r is zero there and
// z must be too. Symmetric positive definite on the free subspace.
class Preconditioner {
public:
    virtual ~Preconditioner() = default;
    virtual void apply(const Eigen::VectorXd& r, Eigen::VectorXd& z, const std::vector<uint8_t>& fixed) const = 0;
};

struct CgResult {
    int iterations = 0;
    double relative_residual = 0.0;  // ||r_S|| / ||rhs_S - M_SK y_K||
    bool converged = false;
};

// Warm-started from y (whose fixed entries hold their values and are not changed). Deterministic.
CgResult conjugate_gradient(const SparseMatrix& M, const Eigen::VectorXd& rhs, const std::vector<uint8_t>& fixed,
                            const Preconditioner& preconditioner, double tolerance, int max_iterations,
                            Eigen::VectorXd& y);

}  // namespace mi_detail
}  // namespace rangequad
