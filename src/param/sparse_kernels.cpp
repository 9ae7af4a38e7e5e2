#include "sparse_kernels.h"

#include <algorithm>

#include <tbb/blocked_range.h>
#include <tbb/enumerable_thread_specific.h>
#include <tbb/parallel_for.h>

namespace rangequad {
namespace mi_detail {
namespace {

// Reduction blocks: fixed, so sums do not depend on how TBB splits the work.
constexpr Eigen::Index kReductionBlock = 8192;
// Columns per task when building sparse products.
constexpr Eigen::Index kColumnBlock = 256;

// A dense accumulator with a list of touched rows; `stamp` says which column last touched a row.
struct Accumulator {
    std::vector<double> value;
    std::vector<int64_t> stamp;
    std::vector<int> touched;
    explicit Accumulator(Eigen::Index size) : value(size_t(size), 0.0), stamp(size_t(size), -1) {}
    void add(int row, double v, int64_t column) {
        if (stamp[size_t(row)] != column) {
            stamp[size_t(row)] = column;
            value[size_t(row)] = v;
            touched.push_back(row);
        } else {
            value[size_t(row)] += v;
        }
    }
};

// Builds a column-major matrix column by column: fill(c, acc) accumulates column c into `acc` (whose stamp
// for the column is c), and the touched rows are emitted in increasing order.
template <class Fill, class Scratch>
SparseMatrix build_by_columns(Eigen::Index rows, Eigen::Index cols, Scratch make_scratch, Fill fill) {
    const Eigen::Index blocks = (cols + kColumnBlock - 1) / kColumnBlock;
    struct Block {
        std::vector<int> count, index;
        std::vector<double> value;
    };
    std::vector<Block> out;
    out.resize(size_t(blocks));
    using ScratchT = decltype(make_scratch());
    tbb::enumerable_thread_specific<ScratchT> scratch(make_scratch);
    tbb::parallel_for(Eigen::Index(0), blocks, [&](Eigen::Index b) {
        ScratchT& s = scratch.local();
        Block& blk = out[size_t(b)];
        const Eigen::Index c0 = b * kColumnBlock, c1 = std::min(cols, c0 + kColumnBlock);
        for (Eigen::Index c = c0; c < c1; ++c) {
            Accumulator& acc = fill(c, s);
            std::sort(acc.touched.begin(), acc.touched.end());
            blk.count.push_back(int(acc.touched.size()));
            for (int r : acc.touched) {
                blk.index.push_back(r);
                blk.value.push_back(acc.value[size_t(r)]);
            }
            acc.touched.clear();
        }
    });
    SparseMatrix C(rows, cols);
    std::vector<Eigen::Index> block_start(size_t(blocks) + 1, 0);
    for (Eigen::Index b = 0; b < blocks; ++b)
        block_start[size_t(b) + 1] = block_start[size_t(b)] + Eigen::Index(out[size_t(b)].index.size());
    C.resizeNonZeros(block_start.back());
    int* outer = C.outerIndexPtr();
    outer[0] = 0;
    for (Eigen::Index b = 0, c = 0; b < blocks; ++b)
        for (int k : out[size_t(b)].count) {
            outer[c + 1] = outer[c] + k;
            ++c;
        }
    tbb::parallel_for(Eigen::Index(0), blocks, [&](Eigen::Index b) {
        const Block& blk = out[size_t(b)];
        std::copy(blk.index.begin(), blk.index.end(), C.innerIndexPtr() + block_start[size_t(b)]);
        std::copy(blk.value.begin(), blk.value.end(), C.valuePtr() + block_start[size_t(b)]);
    });
    return C;
}

}  // namespace

double dot(const Eigen::VectorXd& a, const Eigen::VectorXd& b) {
    const Eigen::Index n = a.size();
    const Eigen::Index blocks = (n + kReductionBlock - 1) / kReductionBlock;
    if (blocks <= 1) return a.dot(b);
    std::vector<double> partial(static_cast<size_t>(blocks), 0.0);
    tbb::parallel_for(Eigen::Index(0), blocks, [&](Eigen::Index k) {
        const Eigen::Index i0 = k * kReductionBlock, len = std::min(n, i0 + kReductionBlock) - i0;
        partial[size_t(k)] = a.segment(i0, len).dot(b.segment(i0, len));
    });
    double s = 0.0;
    for (double p : partial) s += p;
    return s;
}

void multiply_symmetric(const SparseMatrix& M, const Eigen::VectorXd& x, Eigen::VectorXd& y,
                        const std::vector<uint8_t>* skip) {
    const Eigen::Index n = M.cols();
    y.resize(n);
    const int* outer = M.outerIndexPtr();
    const int* inner = M.innerIndexPtr();
    const double* value = M.valuePtr();
    const double* xp = x.data();
    tbb::parallel_for(tbb::blocked_range<Eigen::Index>(0, n, 2048), [&](const tbb::blocked_range<Eigen::Index>& r) {
        for (Eigen::Index c = r.begin(); c < r.end(); ++c) {
            if (skip && (*skip)[size_t(c)]) {
                y[c] = 0.0;
                continue;
            }
            double s = 0.0;
            for (int k = outer[c]; k < outer[c + 1]; ++k) s += value[k] * xp[inner[k]];
            y[c] = s;
        }
    });
}

void multiply_rows(const SparseMatrixRows& P, const Eigen::VectorXd& x, Eigen::VectorXd& y) {
    const Eigen::Index n = P.rows();
    y.resize(n);
    tbb::parallel_for(tbb::blocked_range<Eigen::Index>(0, n, 4096), [&](const tbb::blocked_range<Eigen::Index>& r) {
        for (Eigen::Index i = r.begin(); i < r.end(); ++i) {
            double s = 0.0;
            for (SparseMatrixRows::InnerIterator it(P, i); it; ++it) s += it.value() * x[it.col()];
            y[i] = s;
        }
    });
}

void multiply_transpose(const SparseMatrix& P, const Eigen::VectorXd& x, Eigen::VectorXd& y) {
    const Eigen::Index m = P.cols();
    y.resize(m);
    tbb::parallel_for(tbb::blocked_range<Eigen::Index>(0, m, 2048), [&](const tbb::blocked_range<Eigen::Index>& r) {
        for (Eigen::Index c = r.begin(); c < r.end(); ++c) {
            double s = 0.0;
            for (SparseMatrix::InnerIterator it(P, c); it; ++it) s += it.value() * x[it.row()];
            y[c] = s;
        }
    });
}

SparseMatrix multiply(const SparseMatrix& A, const SparseMatrix& B) {
    const Eigen::Index rows = A.rows();
    return build_by_columns(
        rows, B.cols(), [rows] { return Accumulator(rows); },
        [&](Eigen::Index c, Accumulator& acc) -> Accumulator& {
            for (SparseMatrix::InnerIterator b(B, c); b; ++b)
                for (SparseMatrix::InnerIterator a(A, b.row()); a; ++a) acc.add(int(a.row()), a.value() * b.value(), c);
            return acc;
        });
}

SparseMatrix galerkin_product(const SparseMatrix& A, const SparseMatrix& P_columns, const SparseMatrixRows& P_rows) {
    const Eigen::Index n = A.rows(), m = P_columns.cols();
    struct Scratch {
        Accumulator fine, coarse;
    };
    return build_by_columns(
        m, m, [n, m] { return Scratch{Accumulator(n), Accumulator(m)}; },
        [&](Eigen::Index c, Scratch& s) -> Accumulator& {
            for (SparseMatrix::InnerIterator p(P_columns, c); p; ++p)
                for (SparseMatrix::InnerIterator a(A, p.row()); a; ++a) s.fine.add(int(a.row()), a.value() * p.value(), c);
            for (int r : s.fine.touched) {
                const double w = s.fine.value[size_t(r)];
                for (SparseMatrixRows::InnerIterator q(P_rows, r); q; ++q) s.coarse.add(int(q.col()), q.value() * w, c);
            }
            s.fine.touched.clear();
            return s.coarse;
        });
}

}  // namespace mi_detail
}  // namespace rangequad
