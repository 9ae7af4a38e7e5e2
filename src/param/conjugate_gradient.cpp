#include "conjugate_gradient.h"

#include <cmath>

#include <tbb/blocked_range.h>
#include <tbb/parallel_for.h>

#include "sparse_kernels.h"

namespace rangequad {
namespace mi_detail {
namespace {

void mask(Eigen::VectorXd& v, const std::vector<uint8_t>& fixed) {
    for (Eigen::Index i = 0; i < v.size(); ++i)
        if (fixed[size_t(i)]) v[i] = 0.0;
}

}  // namespace

CgResult conjugate_gradient(const SparseMatrix& M, const Eigen::VectorXd& rhs, const std::vector<uint8_t>& fixed,
                            const Preconditioner& preconditioner, double tolerance, int max_iterations,
                            Eigen::VectorXd& y) {
    const Eigen::Index n = M.cols();
    CgResult out;
    // The effective right-hand side rhs_S - M_SK y_K, for the relative residual.
    Eigen::VectorXd held = y, r(n);
    for (Eigen::Index i = 0; i < n; ++i)
        if (!fixed[size_t(i)]) held[i] = 0.0;
    multiply_symmetric(M, held, r, &fixed);
    r = rhs - r;
    mask(r, fixed);
    const double b_norm = std::sqrt(squared_norm(r));
    if (b_norm == 0.0) {  // the free unknowns are zero
        for (Eigen::Index i = 0; i < n; ++i)
            if (!fixed[size_t(i)]) y[i] = 0.0;
        out.converged = true;
        return out;
    }
    multiply_symmetric(M, y, r, &fixed);
    r = rhs - r;
    mask(r, fixed);
    double r_norm = std::sqrt(squared_norm(r));
    out.relative_residual = r_norm / b_norm;
    if (out.relative_residual <= tolerance) {
        out.converged = true;
        return out;
    }
    Eigen::VectorXd z(n), p(n), q(n);
    preconditioner.apply(r, z, fixed);
    mask(z, fixed);
    p = z;
    double rz = dot(r, z);
    for (int it = 1; it <= max_iterations; ++it) {
        multiply_symmetric(M, p, q, &fixed);
        const double pq = dot(p, q);
        if (!(pq > 0.0) || !(rz > 0.0)) break;  // not positive definite on the free subspace (or breakdown)
        const double alpha = rz / pq;
        y += alpha * p;
        r -= alpha * q;
        r_norm = std::sqrt(squared_norm(r));
        out.iterations = it;
        out.relative_residual = r_norm / b_norm;
        if (out.relative_residual <= tolerance) {
            out.converged = true;
            break;
        }
        preconditioner.apply(r, z, fixed);
        mask(z, fixed);
        const double rz_next = dot(r, z);
        const double beta = rz_next / rz;
        rz = rz_next;
        p = z + beta * p;
    }
    return out;
}

}  // namespace mi_detail
}  // namespace rangequad
