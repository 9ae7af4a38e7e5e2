#pragma once
// A smoothed-aggregation algebraic multigrid V-cycle (Vanek, Mandel and Brezina 1996), the preconditioner of
// the mixed-integer solver's conjugate gradients on large systems. Internal to src/param.
//
// Each level aggregates its unknowns greedily in index order along strong couplings (|a_ij| >= theta
// sqrt(a_ii a_jj)); each member enters its aggregate's tentative basis vector with the sign that makes the
// coupling to the node it joined through attractive (the quarter-turn transitions of a parametrization
// couple u with -v). The tentative prolongator is smoothed by one damped Jacobi step, the coarse matrix is
// the Galerkin product P^T A P, and the coarsest level is factored. Smoothing: Chebyshev polynomials in
// D^-1 A over [lambda_max / 30, lambda_max], lambda_max from power iterations (Gershgorin's bound, the
// usual safe choice, is dominated by the hubs' rows and leaves the ordinary unknowns under-smoothed).
// Unknowns with no coupling at all (held ones) are left to the smoother.
//
// Hubs: unknowns coupled to more than 4 times the median number of others (an integer translation is coupled
// weakly to every vertex along its seam) keep a coarse unknown of their own on every level. Its basis vector
// on the finest level is not one Jacobi step but the unknown's energy-minimising extension into 8 rings of
// its neighbourhood (zero beyond): a unit jump of the translation carries the vertices next to the seam
// along. A translation's mode is nearly in the energy's null space (the compensated energy is 1-5% of the
// raw one) and global, so the hierarchy still only approximates it: each free translation costs CG some
// iterations (on a 26k-unknown test atlas, 37 iterations instead of 86 without this treatment; about 20
// without free translations at all).
//
// Construction and application are deterministic whatever the thread count. Not thread-safe: apply() uses
// the hierarchy's scratch vectors.
#include <cstddef>
#include <cstdint>
#include <memory>
#include <vector>

#include <Eigen/Core>
#include <Eigen/SparseCore>

#include "conjugate_gradient.h"
#include "sparse_cholesky.h"

namespace rangequad {
namespace mi_detail {

using SparseMatrixRows = Eigen::SparseMatrix<double, Eigen::RowMajor>;

struct MultigridOptions {
    double strength = 0.08;     // theta of the strong-coupling test
    size_t coarsest_size = 2000;
    int chebyshev_degree = 1;   // per pre- and post-smoothing (2 takes ~15% fewer iterations, each ~60% dearer)
    int max_levels = 25;
    int hub_rings = 8;          // neighbourhood of a hub's basis vector on the finest level (1 on the others)
    int hub_iterations = 10;    // conjugate-gradient iterations of its local extension
    int eigenvalue_iterations = 12;  // power iterations estimating each level's largest eigenvalue
    double singular_pivot_ratio = 1e-10;  // of the coarsest level's factorization (see SparseCholesky)
};

class Multigrid : public Preconditioner {
public:
    // A must outlive the hierarchy (its finest level is A itself, not a copy). Throws SolverError when the
    // coarsest level cannot be factored.
    Multigrid(const SparseMatrix& A, const MultigridOptions& options);
    ~Multigrid() override;
    void apply(const Eigen::VectorXd& r, Eigen::VectorXd& z, const std::vector<uint8_t>& fixed) const override;

    size_t levels() const { return levels_.size(); }
    size_t level_size(size_t l) const;
    size_t hubs() const { return hubs_; }
    const SparseMatrix& prolongation(size_t l) const;
    const SparseMatrix& matrix(size_t l) const;
    double operator_complexity() const;  // sum of the levels' nonzeros over the finest's

private:
    struct Level;
    void cycle(size_t l, const Eigen::VectorXd& b, Eigen::VectorXd& x, const std::vector<uint8_t>* fixed) const;
    void smooth(Level& L, const Eigen::VectorXd& b, Eigen::VectorXd& x, bool zero_start,
                const std::vector<uint8_t>* fixed) const;

    MultigridOptions options_;
    std::vector<std::unique_ptr<Level>> levels_;
    SparseCholesky coarsest_;
    size_t hubs_ = 0;
};

}  // namespace mi_detail
}  // namespace rangequad
