#include "multigrid.h"

#include <algorithm>
#include <cmath>
#include <string>

#include <tbb/blocked_range.h>
#include <tbb/enumerable_thread_specific.h>
#include <tbb/parallel_for.h>

#include "rangequad/core/error.h"
#include "sparse_kernels.h"

namespace rangequad {
namespace mi_detail {
namespace {

// The Chebyshev smoother targets the upper part [lambda_max / kChebyshevRatio, lambda_max] of D^-1 A's
// spectrum, the part the coarse levels do not see.
constexpr double kChebyshevRatio = 30.0;
// Coarsening that keeps more than this fraction of the unknowns has stalled: factor that level instead.
constexpr double kStalledCoarsening = 0.85;
// Entries of a hub's basis vector below this (the hub's own entry is 1) are dropped.
constexpr double kHubDrop = 1e-3;

struct Aggregation {
    std::vector<int> aggregate;  // per node, -1 for a node with no coupling at all
    std::vector<int8_t> sign;
    std::vector<uint8_t> singleton;  // coupled, but strongly to nothing: a hub
    int count = 0;
};

// The strong couplings of every node (CSR over nodes, symmetric because A is).
struct StrongGraph {
    std::vector<int> start, index;
    std::vector<double> value;
    std::vector<uint8_t> coupled;  // any non-zero off-diagonal entry
};

// Couplings to or from hubs are never strong: hubs get aggregates of their own.
StrongGraph strong_graph(const SparseMatrix& A, const Eigen::VectorXd& diagonal, const std::vector<uint8_t>& hub,
                         double theta) {
    const Eigen::Index n = A.cols();
    StrongGraph g;
    g.start.assign(size_t(n) + 1, 0);
    g.coupled.assign(size_t(n), 0);
    auto strong = [&](Eigen::Index i, Eigen::Index j, double a) {
        return j != i && a != 0.0 && !hub[size_t(i)] && !hub[size_t(j)] &&
               std::abs(a) >= theta * std::sqrt(diagonal[i] * diagonal[j]);
    };
    tbb::parallel_for(tbb::blocked_range<Eigen::Index>(0, n, 4096), [&](const tbb::blocked_range<Eigen::Index>& r) {
        for (Eigen::Index i = r.begin(); i < r.end(); ++i) {
            int count = 0;
            for (SparseMatrix::InnerIterator it(A, i); it; ++it) {
                if (it.row() != i && it.value() != 0.0) g.coupled[size_t(i)] = 1;
                count += strong(i, it.row(), it.value());
            }
            g.start[size_t(i) + 1] = count;
        }
    });
    for (Eigen::Index i = 0; i < n; ++i) g.start[size_t(i) + 1] += g.start[size_t(i)];
    g.index.resize(size_t(g.start.back()));
    g.value.resize(size_t(g.start.back()));
    tbb::parallel_for(tbb::blocked_range<Eigen::Index>(0, n, 4096), [&](const tbb::blocked_range<Eigen::Index>& r) {
        for (Eigen::Index i = r.begin(); i < r.end(); ++i) {
            int k = g.start[size_t(i)];
            for (SparseMatrix::InnerIterator it(A, i); it; ++it)
                if (strong(i, it.row(), it.value())) {
                    g.index[size_t(k)] = int(it.row());
                    g.value[size_t(k)] = it.value();
                    ++k;
                }
        }
    });
    return g;
}

// Vanek's three phases, in node order: (1) a node whose strong neighbours are all free starts an aggregate
// with them; (2) a left-over node joins the phase-1 aggregate it is most strongly coupled to; (3) what is
// left forms aggregates with its free strong neighbours. Hubs, and coupled nodes without a strong
// neighbour, become aggregates of their own.
Aggregation aggregate(const StrongGraph& g, const std::vector<uint8_t>& hub, size_t n) {
    Aggregation a;
    a.aggregate.assign(n, -1);
    a.sign.assign(n, 1);
    auto attractive_sign = [](double coupling) -> int8_t { return coupling < 0.0 ? 1 : -1; };
    auto start_aggregate = [&](size_t i, bool require_all_free) {
        if (require_all_free)
            for (int k = g.start[i]; k < g.start[i + 1]; ++k)
                if (a.aggregate[size_t(g.index[size_t(k)])] >= 0) return;
        const int id = a.count++;
        a.aggregate[i] = id;
        a.sign[i] = 1;
        for (int k = g.start[i]; k < g.start[i + 1]; ++k) {
            const size_t j = size_t(g.index[size_t(k)]);
            if (a.aggregate[j] >= 0) continue;
            a.aggregate[j] = id;
            a.sign[j] = attractive_sign(g.value[size_t(k)]);
        }
    };
    for (size_t i = 0; i < n; ++i)
        if (a.aggregate[i] < 0 && g.start[i + 1] > g.start[i]) start_aggregate(i, true);
    const std::vector<int> phase1 = a.aggregate;
    const std::vector<int8_t> phase1_sign = a.sign;
    for (size_t i = 0; i < n; ++i) {
        if (a.aggregate[i] >= 0) continue;
        int best = -1;
        for (int k = g.start[i]; k < g.start[i + 1]; ++k) {
            if (phase1[size_t(g.index[size_t(k)])] < 0) continue;
            if (best < 0 || std::abs(g.value[size_t(k)]) > std::abs(g.value[size_t(best)])) best = k;
        }
        if (best < 0) continue;
        const size_t j = size_t(g.index[size_t(best)]);
        a.aggregate[i] = phase1[j];
        a.sign[i] = int8_t(phase1_sign[j] * attractive_sign(g.value[size_t(best)]));
    }
    for (size_t i = 0; i < n; ++i)
        if (a.aggregate[i] < 0 && g.start[i + 1] > g.start[i]) start_aggregate(i, false);
    a.singleton.assign(n, 0);
    for (size_t i = 0; i < n; ++i)
        if (a.aggregate[i] < 0 && (g.coupled[i] || hub[i])) {
            a.aggregate[i] = a.count++;
            a.singleton[i] = 1;
        }
    return a;
}

// Upper bound of the spectrum of D^-1 A (Gershgorin's discs of the similar D^-1/2 A D^-1/2).
double gershgorin_bound(const SparseMatrix& A, const Eigen::VectorXd& diagonal) {
    const Eigen::Index n = A.cols();
    std::vector<double> row(size_t(n), 0.0);
    tbb::parallel_for(tbb::blocked_range<Eigen::Index>(0, n, 4096), [&](const tbb::blocked_range<Eigen::Index>& r) {
        for (Eigen::Index i = r.begin(); i < r.end(); ++i) {
            double s = 0.0;
            for (SparseMatrix::InnerIterator it(A, i); it; ++it)
                s += std::abs(it.value()) / std::sqrt(diagonal[i] * diagonal[it.row()]);
            row[size_t(i)] = s;
        }
    });
    double m = 0.0;
    for (double v : row) m = std::max(m, v);
    return std::max(m, 1.0);
}

// The largest eigenvalue of D^-1 A for the Chebyshev smoother, which must not under-estimate it much: power
// iterations on D^-1/2 A D^-1/2 from a fixed pseudo-random start, the Rayleigh quotient with a 10% margin,
// capped by Gershgorin's bound. (Gershgorin alone is far too pessimistic next to a hub, whose many weak
// couplings sum up: the smoother would then miss the ordinary unknowns' high frequencies.)
double largest_eigenvalue(const SparseMatrix& A, const Eigen::VectorXd& diagonal, int iterations) {
    const Eigen::Index n = A.cols();
    const Eigen::VectorXd inv_sqrt = diagonal.cwiseSqrt().cwiseInverse();
    Eigen::VectorXd v(n), w;
    for (Eigen::Index i = 0; i < n; ++i) {
        uint64_t z = uint64_t(i) * 0x9E3779B97F4A7C15ull + 0x632BE59BD9B4E019ull;  // splitmix64
        z = (z ^ (z >> 30)) * 0xBF58476D1CE4E5B9ull;
        z = (z ^ (z >> 27)) * 0x94D049BB133111EBull;
        z ^= z >> 31;
        v[i] = double(z >> 11) * (1.0 / 9007199254740992.0) - 0.5;
    }
    double lambda = 0.0;
    for (int it = 0; it < iterations; ++it) {
        v /= std::sqrt(squared_norm(v));
        const Eigen::VectorXd scaled = inv_sqrt.cwiseProduct(v);
        multiply_symmetric(A, scaled, w);
        w = inv_sqrt.cwiseProduct(w);
        lambda = dot(v, w);
        v.swap(w);
    }
    return std::min(gershgorin_bound(A, diagonal), 1.1 * lambda);
}

// r = D^-1 (b - A x) (without D when inv_diagonal is null) on the free entries, zero on the fixed ones.
void scaled_residual(const SparseMatrix& A, const Eigen::VectorXd* inv_diagonal, const Eigen::VectorXd& b,
                     const Eigen::VectorXd& x, Eigen::VectorXd& r, const std::vector<uint8_t>* fixed) {
    const Eigen::Index n = A.cols();
    r.resize(n);
    const int* outer = A.outerIndexPtr();
    const int* inner = A.innerIndexPtr();
    const double* value = A.valuePtr();
    tbb::parallel_for(tbb::blocked_range<Eigen::Index>(0, n, 2048), [&](const tbb::blocked_range<Eigen::Index>& rg) {
        for (Eigen::Index c = rg.begin(); c < rg.end(); ++c) {
            if (fixed && (*fixed)[size_t(c)]) {
                r[c] = 0.0;
                continue;
            }
            double s = b[c];
            for (int k = outer[c]; k < outer[c + 1]; ++k) s -= value[k] * x[inner[k]];
            r[c] = inv_diagonal ? (*inv_diagonal)[c] * s : s;
        }
    });
}

// Hubs of the finest level: unknowns coupled to more than kHubDegree times the median number of unknowns
// (and to at least kHubMinDegree). Their coarse unknowns stay hubs on every level.
constexpr int kHubDegree = 4, kHubMinDegree = 16;

std::vector<uint8_t> finest_hubs(const SparseMatrix& A) {
    const Eigen::Index n = A.cols();
    std::vector<int> degree(static_cast<size_t>(n), 0);
    for (Eigen::Index c = 0; c < n; ++c) degree[size_t(c)] = A.outerIndexPtr()[c + 1] - A.outerIndexPtr()[c];
    std::vector<int> sorted = degree;
    std::nth_element(sorted.begin(), sorted.begin() + n / 2, sorted.end());
    const int limit = std::max(kHubMinDegree, kHubDegree * (n > 0 ? sorted[size_t(n / 2)] : 0));
    std::vector<uint8_t> hub(size_t(n), 0);
    for (Eigen::Index c = 0; c < n; ++c) hub[size_t(c)] = degree[size_t(c)] > limit;
    return hub;
}

// The local extension of a hub h: minimise the energy over the `rings` rings around h with h = 1 and zero
// beyond (and at other hubs), by Jacobi-preconditioned CG on that small Dirichlet problem. Emits the column
// (h and its neighbourhood) sorted by row.
struct HubScratch {
    std::vector<int> local;  // per node: index in the neighbourhood, -1 outside
    std::vector<int> nodes;
    std::vector<int> row_start, row_index;
    std::vector<double> row_value, rhs, x, r, z, p, q;
    explicit HubScratch(Eigen::Index n) : local(size_t(n), -1) {}
};

void hub_column(const SparseMatrix& A, const Eigen::VectorXd& inv_diagonal, int h, const std::vector<uint8_t>& excluded,
                int rings, const MultigridOptions& o, HubScratch& s, std::vector<std::pair<int, double>>& column) {
    s.nodes.clear();
    s.local[size_t(h)] = -2;
    size_t ring_begin = 0;
    for (int ring = 0; ring < rings; ++ring) {
        const size_t ring_end = s.nodes.size();
        auto visit = [&](int from) {
            for (SparseMatrix::InnerIterator it(A, from); it; ++it) {
                const int j = int(it.row());
                if (it.value() == 0.0 || s.local[size_t(j)] != -1 || excluded[size_t(j)]) continue;
                s.local[size_t(j)] = int(s.nodes.size());
                s.nodes.push_back(j);
            }
        };
        if (ring == 0)
            visit(h);
        else
            for (size_t k = ring_begin; k < ring_end; ++k) visit(s.nodes[k]);
        ring_begin = ring_end;
    }
    const size_t m = s.nodes.size();
    s.row_start.assign(m + 1, 0);
    s.row_index.clear();
    s.row_value.clear();
    s.rhs.assign(m, 0.0);
    for (size_t k = 0; k < m; ++k) {
        for (SparseMatrix::InnerIterator it(A, s.nodes[k]); it; ++it) {
            const int j = int(it.row());
            if (j == h) s.rhs[k] = -it.value();
            if (s.local[size_t(j)] < 0) continue;
            s.row_index.push_back(s.local[size_t(j)]);
            s.row_value.push_back(it.value());
        }
        s.row_start[k + 1] = int(s.row_index.size());
    }
    auto multiply_local = [&](const std::vector<double>& in, std::vector<double>& out) {
        for (size_t k = 0; k < m; ++k) {
            double v = 0.0;
            for (int e = s.row_start[k]; e < s.row_start[k + 1]; ++e) v += s.row_value[size_t(e)] * in[size_t(s.row_index[size_t(e)])];
            out[k] = v;
        }
    };
    s.x.assign(m, 0.0);
    s.r = s.rhs;
    s.z.resize(m);
    s.q.resize(m);
    double rz = 0.0, r0 = 0.0;
    for (size_t k = 0; k < m; ++k) {
        s.z[k] = inv_diagonal[s.nodes[k]] * s.r[k];
        rz += s.r[k] * s.z[k];
        r0 += s.r[k] * s.r[k];
    }
    s.p = s.z;
    for (int it = 0; it < o.hub_iterations && rz > 0.0; ++it) {
        multiply_local(s.p, s.q);
        double pq = 0.0;
        for (size_t k = 0; k < m; ++k) pq += s.p[k] * s.q[k];
        if (!(pq > 0.0)) break;
        const double alpha = rz / pq;
        double rr = 0.0, rz_next = 0.0;
        for (size_t k = 0; k < m; ++k) {
            s.x[k] += alpha * s.p[k];
            s.r[k] -= alpha * s.q[k];
            s.z[k] = inv_diagonal[s.nodes[k]] * s.r[k];
            rr += s.r[k] * s.r[k];
            rz_next += s.r[k] * s.z[k];
        }
        if (rr <= 1e-6 * r0) break;
        const double beta = rz_next / rz;
        rz = rz_next;
        for (size_t k = 0; k < m; ++k) s.p[k] = s.z[k] + beta * s.p[k];
    }
    column.clear();
    column.push_back({h, 1.0});
    for (size_t k = 0; k < m; ++k)
        if (std::abs(s.x[k]) > kHubDrop) column.push_back({s.nodes[k], s.x[k]});
    std::sort(column.begin(), column.end());
    for (int v : s.nodes) s.local[size_t(v)] = -1;
    s.local[size_t(h)] = -1;
}

// Smoothed-aggregation prolongator: (I - omega D^-1 A) T for the ordinary aggregates, the hub columns for the
// singletons.
SparseMatrix prolongator(const SparseMatrix& A, const Eigen::VectorXd& inv_diagonal, double lambda_max,
                         const Aggregation& agg, int rings, const MultigridOptions& o,
                         std::vector<uint8_t>& coarse_hub) {
    const Eigen::Index n = A.rows();
    std::vector<int> count(size_t(agg.count) + 1, 0);
    for (Eigen::Index i = 0; i < n; ++i)
        if (agg.aggregate[size_t(i)] >= 0) ++count[size_t(agg.aggregate[size_t(i)]) + 1];
    std::vector<int> hub_of_column(size_t(agg.count), -1);
    std::vector<uint8_t> excluded(size_t(n), 0);
    std::vector<int> hubs;
    for (Eigen::Index i = 0; i < n; ++i) {
        const int c = agg.aggregate[size_t(i)];
        if (c < 0) {
            excluded[size_t(i)] = 1;
        } else if (count[size_t(c) + 1] == 1 && agg.singleton[size_t(i)]) {
            hub_of_column[size_t(c)] = int(hubs.size());
            hubs.push_back(int(i));
            excluded[size_t(i)] = 1;
        }
    }
    coarse_hub.assign(size_t(agg.count), 0);
    for (int c = 0; c < agg.count; ++c) coarse_hub[size_t(c)] = hub_of_column[size_t(c)] >= 0;
    for (int c = 0; c < agg.count; ++c) count[size_t(c) + 1] += count[size_t(c)];
    SparseMatrix T(n, agg.count);
    T.resizeNonZeros(count.back());
    std::copy(count.begin(), count.end(), T.outerIndexPtr());
    std::vector<int> fill(count.begin(), count.end() - 1);
    for (Eigen::Index i = 0; i < n; ++i) {
        const int c = agg.aggregate[size_t(i)];
        if (c < 0) continue;
        const int k = fill[size_t(c)]++;
        T.innerIndexPtr()[k] = int(i);
        T.valuePtr()[k] = agg.sign[size_t(i)];
    }
    // A T's pattern contains T's.
    SparseMatrix P = multiply(A, T);
    const double omega = 4.0 / (3.0 * lambda_max);
    tbb::parallel_for(Eigen::Index(0), P.cols(), [&](Eigen::Index c) {
        for (SparseMatrix::InnerIterator it(P, c); it; ++it) it.valueRef() *= -omega * inv_diagonal[it.row()];
        const int* rows = P.innerIndexPtr();
        const int begin = P.outerIndexPtr()[c], end = P.outerIndexPtr()[c + 1];
        for (SparseMatrix::InnerIterator t(T, c); t; ++t) {
            const int* pos = std::lower_bound(rows + begin, rows + end, int(t.row()));
            P.valuePtr()[pos - rows] += t.value();
        }
    });
    if (hubs.empty()) return P;

    std::vector<std::vector<std::pair<int, double>>> hub_columns(hubs.size());
    tbb::enumerable_thread_specific<HubScratch> scratch([n] { return HubScratch(n); });
    tbb::parallel_for(size_t(0), hubs.size(), [&](size_t k) {
        hub_column(A, inv_diagonal, hubs[k], excluded, rings, o, scratch.local(), hub_columns[k]);
    });
    std::vector<int> outer(size_t(P.cols()) + 1, 0);
    for (Eigen::Index c = 0; c < P.cols(); ++c) {
        const int h = hub_of_column[size_t(c)];
        outer[size_t(c) + 1] = outer[size_t(c)] + (h >= 0 ? int(hub_columns[size_t(h)].size())
                                                          : P.outerIndexPtr()[c + 1] - P.outerIndexPtr()[c]);
    }
    SparseMatrix Q(n, P.cols());
    Q.resizeNonZeros(outer.back());
    std::copy(outer.begin(), outer.end(), Q.outerIndexPtr());
    tbb::parallel_for(Eigen::Index(0), P.cols(), [&](Eigen::Index c) {
        int k = outer[size_t(c)];
        const int h = hub_of_column[size_t(c)];
        if (h >= 0) {
            for (const auto& [row, value] : hub_columns[size_t(h)]) {
                Q.innerIndexPtr()[k] = row;
                Q.valuePtr()[k++] = value;
            }
        } else {
            for (SparseMatrix::InnerIterator it(P, c); it; ++it) {
                Q.innerIndexPtr()[k] = int(it.row());
                Q.valuePtr()[k++] = it.value();
            }
        }
    });
    return Q;
}

}  // namespace

struct Multigrid::Level {
    const SparseMatrix* A = nullptr;  // the caller's matrix on the finest level, `owned` on the others
    SparseMatrix owned;
    Eigen::VectorXd inv_diagonal;
    double lambda_max = 2.0;          // bound of D^-1 A's spectrum, for the Chebyshev smoother
    SparseMatrix P;                   // from the next coarser level to this one (this level's rows)
    SparseMatrixRows P_rows;
    // Scratch of apply().
    Eigen::VectorXd r, d, residual, coarse_b, coarse_x, correction;
};

Multigrid::~Multigrid() = default;

Multigrid::Multigrid(const SparseMatrix& A, const MultigridOptions& options) : options_(options) {
    std::vector<uint8_t> hub;  // of the current level
    for (int level = 0;; ++level) {
        auto L = std::make_unique<Level>();
        if (level == 0) {
            L->A = &A;
        } else {
            const Level& finer = *levels_.back();
            L->owned = galerkin_product(*finer.A, finer.P, finer.P_rows);
            L->A = &L->owned;
        }
        const SparseMatrix& M = *L->A;
        const Eigen::Index n = M.rows();
        const Eigen::VectorXd diagonal = M.diagonal();
        L->inv_diagonal.resize(n);
        for (Eigen::Index i = 0; i < n; ++i) {
            if (!(diagonal[i] > 0.0))
                throw SolverError("multigrid: level " + std::to_string(level) + " has a non-positive diagonal entry (" +
                                  std::to_string(diagonal[i]) + ") at unknown " + std::to_string(i));
            L->inv_diagonal[i] = 1.0 / diagonal[i];
        }
        L->lambda_max = largest_eigenvalue(M, diagonal, options_.eigenvalue_iterations);
        levels_.push_back(std::move(L));
        Level& current = *levels_.back();
        if (level == 0) hub = finest_hubs(M);
        if (size_t(n) <= options_.coarsest_size || level + 1 >= options_.max_levels) break;
        const Aggregation agg = aggregate(strong_graph(M, diagonal, hub, options_.strength), hub, size_t(n));
        if (agg.count == 0 || double(agg.count) > kStalledCoarsening * double(n)) break;
        if (level == 0) hubs_ = size_t(std::count(hub.begin(), hub.end(), uint8_t(1)));
        std::vector<uint8_t> coarse_hub;
        const int rings = level == 0 ? options_.hub_rings : 1;
        current.P = prolongator(M, current.inv_diagonal, current.lambda_max, agg, rings, options_, coarse_hub);
        current.P_rows = current.P;
        hub.swap(coarse_hub);
    }
    const SparseMatrix& coarsest = *levels_.back()->A;
    if (!coarsest_.factorize(coarsest, options_.singular_pivot_ratio))
        throw SolverError("multigrid: the coarsest level (" + std::to_string(coarsest.rows()) +
                          " unknowns) is not positive definite");
}

const SparseMatrix& Multigrid::prolongation(size_t l) const { return levels_[l]->P; }
const SparseMatrix& Multigrid::matrix(size_t l) const { return *levels_[l]->A; }
size_t Multigrid::level_size(size_t l) const { return size_t(levels_[l]->A->rows()); }

double Multigrid::operator_complexity() const {
    double total = 0.0;
    for (const auto& L : levels_) total += double(L->A->nonZeros());
    return total / double(std::max<Eigen::Index>(1, levels_.front()->A->nonZeros()));
}

void Multigrid::smooth(Level& L, const Eigen::VectorXd& b, Eigen::VectorXd& x, bool zero_start,
                       const std::vector<uint8_t>* fixed) const {
    const double hi = L.lambda_max, lo = hi / kChebyshevRatio;
    const double theta = 0.5 * (hi + lo), delta = 0.5 * (hi - lo);
    const double sigma = theta / delta;
    double rho = 1.0 / sigma;
    Eigen::VectorXd &r = L.r, &d = L.d;
    if (zero_start) {
        r = L.inv_diagonal.cwiseProduct(b);
        if (fixed)
            for (Eigen::Index i = 0; i < r.size(); ++i)
                if ((*fixed)[size_t(i)]) r[i] = 0.0;
        x = r / theta;
        d = x;
    } else {
        scaled_residual(*L.A, &L.inv_diagonal, b, x, r, fixed);
        d = r / theta;
        x += d;
    }
    for (int k = 1; k < options_.chebyshev_degree; ++k) {
        scaled_residual(*L.A, &L.inv_diagonal, b, x, r, fixed);
        const double rho_next = 1.0 / (2.0 * sigma - rho);
        d = (rho_next * rho) * d + (2.0 * rho_next / delta) * r;
        x += d;
        rho = rho_next;
    }
}

void Multigrid::cycle(size_t l, const Eigen::VectorXd& b, Eigen::VectorXd& x, const std::vector<uint8_t>* fixed) const {
    Level& L = *levels_[l];
    if (l + 1 == levels_.size()) {
        coarsest_.solve(b, x);
        if (fixed)
            for (Eigen::Index i = 0; i < x.size(); ++i)
                if ((*fixed)[size_t(i)]) x[i] = 0.0;
        return;
    }
    smooth(L, b, x, true, fixed);
    scaled_residual(*L.A, nullptr, b, x, L.residual, fixed);
    multiply_transpose(L.P, L.residual, L.coarse_b);
    cycle(l + 1, L.coarse_b, L.coarse_x, nullptr);
    multiply_rows(L.P_rows, L.coarse_x, L.correction);
    if (fixed)
        for (Eigen::Index i = 0; i < L.correction.size(); ++i)
            if ((*fixed)[size_t(i)]) L.correction[i] = 0.0;
    x += L.correction;
    smooth(L, b, x, false, fixed);
}

void Multigrid::apply(const Eigen::VectorXd& r, Eigen::VectorXd& z, const std::vector<uint8_t>& fixed) const {
    z.resize(r.size());
    cycle(0, r, z, &fixed);
}

}  // namespace mi_detail
}  // namespace rangequad
