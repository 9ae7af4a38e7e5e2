#include "sparse_cholesky.h"

#include <algorithm>
#include <cmath>

#include <Eigen/SparseCholesky>
#ifdef RANGEQUAD_HAVE_CHOLMOD
#include <Eigen/CholmodSupport>
#endif

namespace rangequad {
namespace mi_detail {

#ifdef RANGEQUAD_HAVE_CHOLMOD
namespace {
// Eigen's wrapper keeps the factor to itself; the pivot check needs its diagonal (cholmod_rcond).
class CholmodLlt : public Eigen::CholmodSupernodalLLT<SparseMatrix, Eigen::Lower> {
public:
    double diagonal_ratio() { return m_cholmodFactor ? cholmod_rcond(m_cholmodFactor, &cholmod()) : 0.0; }
};
}  // namespace

struct SparseCholesky::Impl {
    CholmodLlt llt;
    bool analyzed = false;
};

SparseCholesky::SparseCholesky() : impl_(std::make_unique<Impl>()) {
    // CHOLMOD's own choice of AMD or METIS ordering. Failures are reported by factorize(): no printing.
    impl_->llt.cholmod().print = 0;
}

bool SparseCholesky::factorize(const SparseMatrix& M, double singular_ratio) {
    if (!impl_->analyzed) {
        impl_->llt.analyzePattern(M);
        impl_->analyzed = true;
    }
    impl_->llt.factorize(M);
    if (impl_->llt.info() != Eigen::Success) {
        pivot_ratio_ = 0.0;
        return false;
    }
    pivot_ratio_ = impl_->llt.diagonal_ratio();
    return pivot_ratio_ >= singular_ratio;
}

void SparseCholesky::solve(const Eigen::VectorXd& r, Eigen::VectorXd& z) const { z = impl_->llt.solve(r); }

const char* SparseCholesky::backend_name() { return "CHOLMOD supernodal LLT"; }

#else

struct SparseCholesky::Impl {
    Eigen::SimplicialLDLT<SparseMatrix, Eigen::Lower> ldlt;
    bool analyzed = false;
};

SparseCholesky::SparseCholesky() : impl_(std::make_unique<Impl>()) {}

bool SparseCholesky::factorize(const SparseMatrix& M, double singular_ratio) {
    if (!impl_->analyzed) {
        impl_->ldlt.analyzePattern(M);
        impl_->analyzed = true;
    }
    impl_->ldlt.factorize(M);
    if (impl_->ldlt.info() != Eigen::Success) {
        pivot_ratio_ = 0.0;
        return false;
    }
    const Eigen::VectorXd& d = impl_->ldlt.vectorD();
    if (d.size() == 0) {
        pivot_ratio_ = 1.0;
        return true;
    }
    const double lo = d.minCoeff(), hi = d.maxCoeff();
    pivot_ratio_ = hi > 0.0 ? lo / hi : 0.0;
    return lo > 0.0 && pivot_ratio_ >= singular_ratio;
}

void SparseCholesky::solve(const Eigen::VectorXd& r, Eigen::VectorXd& z) const { z = impl_->ldlt.solve(r); }

const char* SparseCholesky::backend_name() { return "Eigen SimplicialLDLT"; }

#endif

SparseCholesky::~SparseCholesky() = default;

}  // namespace mi_detail
}  // namespace rangequad
