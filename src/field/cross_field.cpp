// Smooth cross-fields by one sparse Hermitian solve.
//
// The energy is Bommes et al. 2009's smoothness term sum_e w_e (theta_a - theta_b - kappa_ab + pi/2 p_e)^2
// with the integer period jumps p_e removed by the complex-power representation z = exp(4 i theta) (the
// "n-RoSy as z^n" idea, Knoeppel et al. 2013, "Globally optimal direction fields", Sec. 4-5):
//     E(z) = sum_e w_e |z_a - rho_ab z_b|^2 + lambda sum_i c_i |z_i - a_i|^2,  rho_ab = exp(4 i kappa_ab),
// a Hermitian quadratic form z^H A z - 2 Re(z^H b) + const, minimised by A z = b. Hard alignment fixes z_i
// and moves its couplings to the right-hand side. A component without any alignment has the trivial
// minimiser z = 0; there, like Knoeppel et al. (Sec. 5.1, the "smoothest" field), we take the eigenvector of
// the smallest eigenvalue of the component's connection Laplacian, by inverse power iteration with the same
// factorization. The matchings (period jumps) are read off afterwards with cross_matching().
#include <chrono>
#include <cmath>
#include <algorithm>
#include <complex>
#include <limits>
#include <numeric>
#include <string>

#include <Eigen/SparseCholesky>
#include <Eigen/SparseCore>
#include <tbb/parallel_for.h>
#ifdef RANGEQUAD_HAVE_CHOLMOD
#include <Eigen/CholmodSupport>
#endif

#include "field_internal.h"
#include "rangequad/core/error.h"
#include "rangequad/field/cross_field.h"

namespace rangequad {

namespace {

using Complex = std::complex<double>;
using SparseMatrix = Eigen::SparseMatrix<Complex, Eigen::ColMajor, int>;
using ComplexVector = Eigen::VectorXcd;
using Clock = std::chrono::steady_clock;

double seconds_since(Clock::time_point t0) { return std::chrono::duration<double>(Clock::now() - t0).count(); }

[[noreturn]] void fail(const std::string& what) { throw InputError("solve_cross_field: " + what); }

void validate(const FieldGraph& g, const CrossFieldOptions& o) {
    const size_t n = g.normal.size();
    if (g.area.size() != n)
        fail("area has " + std::to_string(g.area.size()) + " entries for " + std::to_string(n) + " nodes");
    if (g.edge_weight.size() != g.edges.size())
        fail("edge_weight has " + std::to_string(g.edge_weight.size()) + " entries for " +
             std::to_string(g.edges.size()) + " edges");
    const bool aligned = !g.align_direction.empty() || !g.align_weight.empty();
    if (aligned && (g.align_direction.size() != n || g.align_weight.size() != n))
        fail("align_direction (" + std::to_string(g.align_direction.size()) + ") and align_weight (" +
             std::to_string(g.align_weight.size()) + ") must both be empty or have one entry per node (" +
             std::to_string(n) + ")");
    if (!(o.alignment_strength >= 0.0 && std::isfinite(o.alignment_strength)))
        fail("alignment_strength must be finite and >= 0, got " + std::to_string(o.alignment_strength));
    if (o.max_eigen_iterations < 1) fail("max_eigen_iterations must be >= 1");
    for (size_t i = 0; i < n; ++i) {
        const double len = g.normal[i].norm();
        if (!(std::abs(len - 1.0) <= 1e-4)) fail("normal " + std::to_string(i) + " is not unit (length " + std::to_string(len) + ")");
        if (!(std::isfinite(g.area[i]) && g.area[i] >= 0.0)) fail("area " + std::to_string(i) + " is negative or not finite");
    }
    for (size_t e = 0; e < g.edges.size(); ++e) {
        const auto [a, b] = g.edges[e];
        if (a >= n || b >= n)
            fail("edge " + std::to_string(e) + " (" + std::to_string(a) + ", " + std::to_string(b) +
                 ") refers to a node beyond the " + std::to_string(n) + " nodes");
        if (a == b) fail("edge " + std::to_string(e) + " joins node " + std::to_string(a) + " to itself");
        if (!(std::isfinite(g.edge_weight[e]) && g.edge_weight[e] > 0.0))
            fail("edge_weight " + std::to_string(e) + " must be finite and > 0, got " + std::to_string(g.edge_weight[e]));
    }
    if (aligned)
        for (size_t i = 0; i < n; ++i) {
            const double w = g.align_weight[i];
            if (std::isnan(w) || w < 0.0) fail("align_weight " + std::to_string(i) + " must be >= 0 or hard");
            if (w == 0.0) continue;
            const Vec3 n_i = g.normal[i].normalized();
            const Vec3& d = g.align_direction[i];
            const Vec3 t = d - n_i * n_i.dot(d);
            if (!(t.norm() > 1e-9 * std::max(1.0, d.norm())))
                fail("align_direction " + std::to_string(i) + " has no tangent part (zero or along the normal)");
        }
}

// Connected components, numbered in the order of their smallest node (deterministic).
std::vector<int> connected_components(size_t n, const std::vector<std::array<uint32_t, 2>>& edges, int& count) {
    std::vector<uint32_t> parent(n);
    std::iota(parent.begin(), parent.end(), 0u);
    auto find = [&](uint32_t x) {
        while (parent[x] != x) x = parent[x] = parent[parent[x]];
        return x;
    };
    for (const auto& e : edges) {
        const uint32_t a = find(e[0]), b = find(e[1]);
        if (a != b) parent[std::max(a, b)] = std::min(a, b);
    }
    std::vector<int> label(n, -1);
    count = 0;
    for (size_t i = 0; i < n; ++i) {
        const uint32_t r = find(uint32_t(i));
        if (label[r] < 0) label[r] = count++;
        label[i] = label[r];
    }
    return label;
}

// exp(4 i phi) of a tangent direction d at a node with frame f.
Complex fourth_power(const field_detail::TangentFrame& f, const Vec3& d) {
    const Complex c(d.dot(f.e1), d.dot(f.e2));
    const double r = std::abs(c);
    if (r == 0.0) return Complex(1.0, 0.0);
    const Complex unit = c / r;
    const Complex sq = unit * unit;
    return sq * sq;
}

// One factorization, many solves, behind the backend the options ask for. Both read the lower triangle.
class HermitianSolver {
public:
    explicit HermitianSolver(CrossFieldSolver kind) {
#ifdef RANGEQUAD_HAVE_CHOLMOD
        use_cholmod_ = kind != CrossFieldSolver::SimplicialLdlt;
#else
        if (kind == CrossFieldSolver::Cholmod) fail("solver Cholmod requested, but this build has no CHOLMOD");
#endif
    }
    bool compute(const SparseMatrix& A) {
#ifdef RANGEQUAD_HAVE_CHOLMOD
        if (use_cholmod_) {
            cholmod_.compute(A);
            return cholmod_.info() == Eigen::Success;
        }
#endif
        ldlt_.compute(A);
        return ldlt_.info() == Eigen::Success;
    }
    ComplexVector solve(const ComplexVector& b) {
#ifdef RANGEQUAD_HAVE_CHOLMOD
        if (use_cholmod_) return cholmod_.solve(b);
#endif
        return ldlt_.solve(b);
    }

private:
    Eigen::SimplicialLDLT<SparseMatrix, Eigen::Lower, Eigen::AMDOrdering<int>> ldlt_;
#ifdef RANGEQUAD_HAVE_CHOLMOD
    Eigen::CholmodSupernodalLLT<SparseMatrix, Eigen::Lower> cholmod_;
    bool use_cholmod_ = false;
#endif
};


// ---------------------------------------------------------------------------------------------------------
// Multilevel solve. Every level holds a Hermitian system E(z) = z^H A z - 2 Re(z^H b) over its free nodes,
// with A's off-diagonal entries in compressed rows. The finest level is the graph itself with the hard nodes
// eliminated: an edge from a free node to a hard one is exactly a soft alignment of the free node (weight w,
// target rho t), so coarser levels never need a notion of hard nodes. A coarse node (aggregate) has a
// normal and the usual frame; its member i relates to it by z_i = p_i Z (p_i: the aggregate frame's e1
// transported into i's tangent plane, to the 4th power, |p_i| = 1). The coarse system is the Galerkin
// projection P^H A P, P^H b: the energy of a prolonged field is exactly the coarse energy, and the coarse
// off-diagonal sum_e w_e conj(p_a) rho_ab p_b is the transport between the aggregates' normals up to the
// holonomy of the small loops it closes (which the exact projection keeps, in the coarse diagonal, instead
// of dropping it). Unit fields stay unit under prolongation, so the eigenvector case's unit field problem
// is consistent across levels too.

struct Level {
    size_t n = 0;
    std::vector<Vec3> normal;
    std::vector<uint32_t> row;  // n + 1 offsets into col / val
    std::vector<uint32_t> col;
    std::vector<Complex> val;  // A_ij, i != j (A_ji = conj(A_ij))
    std::vector<double> diag;  // A_ii
    std::vector<double> mass;  // (P^H P)_ii: the number of finest nodes below (the eigenproblem's metric)
    std::vector<Complex> b;
    std::vector<int> component;   // of the graph
    std::vector<char> aligned;    // the node's component has alignment: linear solve, else eigenproblem
    std::vector<uint32_t> parent;  // aggregate on the next coarser level
    std::vector<Complex> p;        // z_i = p_i Z_parent
};

// Sum of f(i) over [0, n), in parallel but in a fixed order: blocks of fixed size summed in index order,
// then the block sums in block order, so the result does not depend on the number of threads.
template <class F>
double deterministic_sum(size_t n, F f) {
    constexpr size_t block = 4096;
    const size_t blocks = (n + block - 1) / block;
    std::vector<double> part(blocks, 0.0);
    tbb::parallel_for(size_t(0), blocks, [&](size_t k) {
        double s = 0.0;
        for (size_t i = k * block, end = std::min(n, i + block); i < end; ++i) s += f(i);
        part[k] = s;
    });
    double s = 0.0;
    for (double x : part) s += x;
    return s;
}

// Greedy aggregation, serial and in node order (deterministic): an unassigned node with unassigned
// neighbours seeds an aggregate, which grows breadth first, each node's unassigned neighbours taken strongest
// coupling first, up to `target` nodes. A node whose neighbours were all taken before it could seed joins
// the neighbouring aggregate it is most strongly coupled to (isolated nodes stay alone). Returns the count.
uint32_t aggregate(const Level& L, int target, std::vector<uint32_t>& parent) {
    constexpr uint32_t none = std::numeric_limits<uint32_t>::max();
    parent.assign(L.n, none);
    uint32_t count = 0;
    std::vector<uint32_t> queue, leftover;
    std::vector<std::pair<double, uint32_t>> candidates;
    for (uint32_t seed = 0; seed < L.n; ++seed) {
        if (parent[seed] != none) continue;
        bool free_neighbour = false;
        for (uint32_t k = L.row[seed]; k < L.row[seed + 1] && !free_neighbour; ++k) free_neighbour = parent[L.col[k]] == none;
        if (!free_neighbour) {
            leftover.push_back(seed);
            continue;
        }
        const uint32_t id = count++;
        parent[seed] = id;
        queue.assign(1, seed);
        int size = 1;
        for (size_t q = 0; q < queue.size() && size < target; ++q) {
            const uint32_t i = queue[q];
            candidates.clear();
            for (uint32_t k = L.row[i]; k < L.row[i + 1]; ++k)
                if (parent[L.col[k]] == none) candidates.emplace_back(-std::abs(L.val[k]), L.col[k]);
            std::sort(candidates.begin(), candidates.end());  // strongest first, ties by index
            for (const auto& [strength, j] : candidates) {
                if (size >= target) break;
                if (parent[j] != none) continue;  // a repeated (parallel) edge
                parent[j] = id;
                queue.push_back(j);
                ++size;
            }
        }
    }
    for (uint32_t i : leftover) {
        double best = -1.0;
        uint32_t to = none;
        for (uint32_t k = L.row[i]; k < L.row[i + 1]; ++k) {
            const double s = std::abs(L.val[k]);
            if (parent[L.col[k]] != none && s > best) best = s, to = parent[L.col[k]];
        }
        parent[i] = to != none ? to : count++;
    }
    return count;
}

// The next coarser level of L (fills L.parent and L.p).
Level coarsen(Level& L, int target) {
    Level C;
    C.n = aggregate(L, target, L.parent);
    // Members of each aggregate, in node order (fixes every summation order below).
    std::vector<uint32_t> first(C.n + 1, 0), member(L.n);
    for (size_t i = 0; i < L.n; ++i) ++first[L.parent[i] + 1];
    for (size_t a = 0; a < C.n; ++a) first[a + 1] += first[a];
    {
        std::vector<uint32_t> fill(first.begin(), first.end() - 1);
        for (uint32_t i = 0; i < L.n; ++i) member[fill[L.parent[i]]++] = i;
    }
    C.normal.resize(C.n);
    C.mass.resize(C.n);
    C.component.resize(C.n);
    C.aligned.resize(C.n);
    tbb::parallel_for(size_t(0), C.n, [&](size_t a) {
        Vec3 s = Vec3::Zero();
        double m = 0.0;
        for (uint32_t k = first[a]; k < first[a + 1]; ++k) {
            s += L.mass[member[k]] * L.normal[member[k]];
            m += L.mass[member[k]];
        }
        const uint32_t lead = member[first[a]];
        // Members with (nearly) cancelling normals, e.g. both sides of a thin wall: take the leader's.
        C.normal[a] = s.norm() > 1e-3 * m ? Vec3(s.normalized()) : L.normal[lead];
        C.mass[a] = m;
        C.component[a] = L.component[lead];
        C.aligned[a] = L.aligned[lead];
    });
    L.p.resize(L.n);
    tbb::parallel_for(size_t(0), L.n, [&](size_t i) {
        const uint32_t a = L.parent[i];
        L.p[i] = fourth_power(field_detail::tangent_frame(L.normal[i]),
                              transport(field_detail::tangent_frame(C.normal[a]).e1, C.normal[a], L.normal[i]));
    });
    // Galerkin rows, one aggregate at a time in parallel: entries gathered in member / row order, stably
    // sorted by coarse column and summed in that order.
    std::vector<std::vector<std::pair<uint32_t, Complex>>> rows(C.n);
    C.diag.resize(C.n);
    C.b.resize(C.n);
    tbb::parallel_for(size_t(0), C.n, [&](size_t a) {
        auto& r = rows[a];
        double d = 0.0;
        Complex rhs(0.0, 0.0);
        for (uint32_t k = first[a]; k < first[a + 1]; ++k) {
            const uint32_t i = member[k];
            const Complex pi = std::conj(L.p[i]);
            d += L.diag[i];
            rhs += pi * L.b[i];
            for (uint32_t e = L.row[i]; e < L.row[i + 1]; ++e) {
                const uint32_t j = L.col[e];
                const Complex v = pi * L.val[e] * L.p[j];
                if (L.parent[j] == a) d += v.real();  // the pair ij, ji inside: 2 Re(conj(p_i) A_ij p_j)
                else r.emplace_back(L.parent[j], v);
            }
        }
        std::stable_sort(r.begin(), r.end(), [](const auto& x, const auto& y) { return x.first < y.first; });
        size_t out = 0;
        for (size_t k = 0; k < r.size(); ++k) {
            if (out > 0 && r[out - 1].first == r[k].first) r[out - 1].second += r[k].second;
            else r[out++] = r[k];
        }
        r.resize(out);
        C.diag[a] = d;
        C.b[a] = rhs;
    });
    C.row.assign(C.n + 1, 0);
    for (size_t a = 0; a < C.n; ++a) C.row[a + 1] = C.row[a] + uint32_t(rows[a].size());
    C.col.resize(C.row[C.n]);
    C.val.resize(C.row[C.n]);
    tbb::parallel_for(size_t(0), C.n, [&](size_t a) {
        uint32_t k = C.row[a];
        for (const auto& [c, v] : rows[a]) C.col[k] = c, C.val[k++] = v;
    });
    return C;
}

// The coarsest level, solved like the direct path: the linear system on aligned components, the smallest
// generalised eigenvector A x = mu M x (M: the aggregates' masses) on the others, normalised per node.
void solve_coarsest(const Level& L, const CrossFieldOptions& options, int components, std::vector<Complex>& z,
                    CrossFieldResult& result) {
    const int k = int(L.n);
    z.assign(L.n, Complex(0.0, 0.0));
    if (k == 0) return;
    double mean_diagonal = 0.0;
    for (double d : L.diag) mean_diagonal += d;
    const double shift = 1e-9 * std::max(mean_diagonal / k, 1e-300);
    std::vector<Eigen::Triplet<Complex, int>> triplets;
    triplets.reserve(L.val.size() / 2 + L.n);
    ComplexVector rhs(k);
    for (int i = 0; i < k; ++i) {
        for (uint32_t e = L.row[i]; e < L.row[i + 1]; ++e)
            if (int(L.col[e]) < i) triplets.emplace_back(i, int(L.col[e]), L.val[e]);
        double d = L.diag[i] + (L.aligned[i] ? 0.0 : shift * L.mass[i]);
        if (d == 0.0) d = 1.0;
        triplets.emplace_back(i, i, Complex(d, 0.0));
        rhs[i] = L.aligned[i] ? L.b[i] : Complex(0.0, 0.0);
    }
    SparseMatrix A(k, k);
    A.setFromTriplets(triplets.begin(), triplets.end());
    const auto t_factor = Clock::now();
    HermitianSolver solver(options.solver);
    if (!solver.compute(A))
        throw SolverError("solve_cross_field: the factorization of the " + std::to_string(k) + " x " +
                          std::to_string(k) + " coarsest multilevel system failed");
    result.factor_seconds = seconds_since(t_factor);
    ComplexVector x = solver.solve(rhs);
    bool any_unaligned = false;
    for (char a : L.aligned) any_unaligned |= !a;
    if (any_unaligned) {
        // Inverse iteration x <- A^{-1} M x, M-normalised per component, from z = 1 (as in the direct path).
        std::vector<double> norm2(static_cast<size_t>(components));
        auto normalise = [&](ComplexVector& v) {
            std::fill(norm2.begin(), norm2.end(), 0.0);
            for (int i = 0; i < k; ++i)
                if (!L.aligned[i]) norm2[size_t(L.component[i])] += L.mass[i] * std::norm(v[i]);
            for (int i = 0; i < k; ++i)
                if (!L.aligned[i]) {
                    const double s = norm2[size_t(L.component[i])];
                    v[i] = s > 0.0 ? v[i] / std::sqrt(s) : Complex(1.0, 0.0);
                }
        };
        ComplexVector y = ComplexVector::Zero(k);
        for (int i = 0; i < k; ++i)
            if (!L.aligned[i]) y[i] = 1.0;
        normalise(y);
        for (int it = 0; it < options.max_eigen_iterations; ++it) {
            ComplexVector my = ComplexVector::Zero(k);
            for (int i = 0; i < k; ++i)
                if (!L.aligned[i]) my[i] = L.mass[i] * y[i];
            ComplexVector next = solver.solve(my);
            normalise(next);
            std::vector<double> change(size_t(components), 0.0);
            for (int i = 0; i < k; ++i)
                if (!L.aligned[i]) change[size_t(L.component[i])] += L.mass[i] * std::norm(next[i] - y[i]);
            double worst = 0.0;
            for (double c : change) worst = std::max(worst, c);
            for (int i = 0; i < k; ++i)
                if (!L.aligned[i]) y[i] = next[i];
            result.eigen_iterations = it + 1;
            if (std::sqrt(worst) < options.eigen_tolerance) break;
        }
        for (int i = 0; i < k; ++i)
            if (!L.aligned[i]) x[i] = y[i];
    }
    for (int i = 0; i < k; ++i) z[size_t(i)] = x[i];
}

// (A z)_i, in parallel (each row written by one task, summed in row order).
void multiply(const Level& L, const std::vector<Complex>& z, std::vector<Complex>& out) {
    tbb::parallel_for(size_t(0), L.n, [&](size_t i) {
        Complex s = L.diag[i] * z[i];
        for (uint32_t e = L.row[i]; e < L.row[i + 1]; ++e) s += L.val[e] * z[L.col[e]];
        out[i] = s;
    });
}

// Jacobi-preconditioned CG on A z = b restricted to the rows with active[i] (a union of components: A does
// not couple them to the others, so masking the others out leaves an exact CG on the active subsystem).
// Warm start z; stops after `iterations` or at a relative residual of 1e-10 (rounding: more steps only add
// noise). Returns the iterations done.
int conjugate_gradient(const Level& L, const std::vector<char>& active, const std::vector<Complex>& b, int iterations,
                       std::vector<Complex>& z) {
    const size_t n = L.n;
    std::vector<Complex> r(n), y(n), p(n), q(n);
    auto inv_diag = [&](size_t i) { return L.diag[i] > 0.0 ? 1.0 / L.diag[i] : 0.0; };
    multiply(L, z, q);
    tbb::parallel_for(size_t(0), n, [&](size_t i) {
        r[i] = active[i] ? b[i] - q[i] : Complex(0.0, 0.0);
        y[i] = inv_diag(i) * r[i];
        p[i] = y[i];
    });
    double ry = deterministic_sum(n, [&](size_t i) { return (std::conj(r[i]) * y[i]).real(); });
    const double b2 = deterministic_sum(n, [&](size_t i) { return active[i] ? std::norm(b[i]) : 0.0; });
    int it = 0;
    for (; it < iterations; ++it) {
        const double r2 = deterministic_sum(n, [&](size_t i) { return std::norm(r[i]); });
        if (!(r2 > 1e-20 * b2)) break;
        multiply(L, p, q);
        const double pq = deterministic_sum(n, [&](size_t i) { return active[i] ? (std::conj(p[i]) * q[i]).real() : 0.0; });
        if (!(pq > 0.0)) break;
        const double alpha = ry / pq;
        tbb::parallel_for(size_t(0), n, [&](size_t i) {
            if (!active[i]) return;
            z[i] += alpha * p[i];
            r[i] -= alpha * q[i];
            y[i] = inv_diag(i) * r[i];
        });
        const double ry_next = deterministic_sum(n, [&](size_t i) { return (std::conj(r[i]) * y[i]).real(); });
        const double beta = ry_next / ry;
        ry = ry_next;
        tbb::parallel_for(size_t(0), n, [&](size_t i) { p[i] = y[i] + beta * p[i]; });
    }
    return it;
}

// Aligned components: CG on the level's linear system, warm started from the prolongation.
int smooth_linear(const Level& L, int iterations, std::vector<Complex>& z) {
    bool any = false;
    for (char a : L.aligned) any |= a != 0;
    return any ? conjugate_gradient(L, L.aligned, L.b, iterations, z) : 0;
}

// Unaligned components: one step of inverse iteration, A y = M x, solved inexactly by CG warm started from
// x / rho (rho: x's Rayleigh quotient in its component, so the start is exact along the eigenvector and
// the initial residual is only x's rough part, which CG removes first), then M-normalised per component.
// Smoothing the unnormalised eigenvector keeps the multilevel on the direct path's answer; damped Jacobi
// sweeps of the unit field ("average of transported neighbours, renormalised") lower the unit field's energy
// below the direct one's by cancelling singularity pairs (32k-face torus: 16 singularities become 12, the
// energy drops 18%), i.e. converge to a different field.
int smooth_eigen(const Level& L, int iterations, int components, std::vector<Complex>& z) {
    std::vector<char> active(L.n);
    bool any = false;
    for (size_t i = 0; i < L.n; ++i) any |= (active[i] = !L.aligned[i]) != 0;
    if (!any) return 0;
    std::vector<Complex> q(L.n), b(L.n, Complex(0.0, 0.0));
    multiply(L, z, q);
    std::vector<double> num(static_cast<size_t>(components), 0.0), den(static_cast<size_t>(components), 0.0);
    for (size_t i = 0; i < L.n; ++i)  // serial: a fixed summation order per component
        if (active[i]) {
            num[size_t(L.component[i])] += (std::conj(z[i]) * q[i]).real();
            den[size_t(L.component[i])] += L.mass[i] * std::norm(z[i]);
        }
    tbb::parallel_for(size_t(0), L.n, [&](size_t i) {
        if (!active[i]) return;
        const size_t c = size_t(L.component[i]);
        b[i] = L.mass[i] * z[i];
        // A zero quotient (a constant field on a flat component) is already the eigenvector: keep it.
        const double rho = den[c] > 0.0 ? num[c] / den[c] : 0.0;
        if (rho > 0.0) z[i] /= rho;
        else active[i] = 0;
    });
    const int done = conjugate_gradient(L, active, b, iterations, z);
    std::fill(den.begin(), den.end(), 0.0);
    for (size_t i = 0; i < L.n; ++i)
        if (!L.aligned[i]) den[size_t(L.component[i])] += L.mass[i] * std::norm(z[i]);
    tbb::parallel_for(size_t(0), L.n, [&](size_t i) {
        if (!L.aligned[i] && den[size_t(L.component[i])] > 0.0) z[i] /= std::sqrt(den[size_t(L.component[i])]);
    });
    return done;
}

// z per free node (numbered as node_of_unknown).
std::vector<Complex> solve_multilevel(const FieldGraph& graph, const CrossFieldOptions& options,
                                      const std::vector<Vec3>& normal, const std::vector<Complex>& rho,
                                      const std::vector<Complex>& target, const std::vector<double>& soft,
                                      const std::vector<int>& component,
                                      const std::vector<char>& component_aligned, const std::vector<int>& unknown,
                                      const std::vector<uint32_t>& node_of_unknown, CrossFieldResult& result) {
    const auto t_build = Clock::now();
    std::vector<Level> levels(1);
    {
        Level& F = levels[0];
        F.n = node_of_unknown.size();
        F.normal.resize(F.n);
        F.diag.assign(F.n, 0.0);
        F.mass.assign(F.n, 1.0);
        F.b.assign(F.n, Complex(0.0, 0.0));
        F.component.resize(F.n);
        F.aligned.resize(F.n);
        F.row.assign(F.n + 1, 0);
        for (const auto& e : graph.edges)
            if (unknown[e[0]] >= 0 && unknown[e[1]] >= 0) ++F.row[unknown[e[0]] + 1], ++F.row[unknown[e[1]] + 1];
        for (size_t u = 0; u < F.n; ++u) F.row[u + 1] += F.row[u];
        F.col.resize(F.row[F.n]);
        F.val.resize(F.row[F.n]);
        std::vector<uint32_t> fill(F.row.begin(), F.row.end() - 1);
        for (size_t e = 0; e < graph.edges.size(); ++e) {
            const uint32_t a = graph.edges[e][0], b = graph.edges[e][1];
            const double w = graph.edge_weight[e];
            const int ua = unknown[a], ub = unknown[b];
            if (ua >= 0) F.diag[size_t(ua)] += w;
            if (ub >= 0) F.diag[size_t(ub)] += w;
            if (ua >= 0 && ub >= 0) {
                F.col[fill[ua]] = uint32_t(ub), F.val[fill[ua]++] = -w * rho[e];
                F.col[fill[ub]] = uint32_t(ua), F.val[fill[ub]++] = -w * std::conj(rho[e]);
            } else if (ua >= 0) {
                F.b[size_t(ua)] += w * rho[e] * target[b];  // the hard neighbour as a soft target
            } else if (ub >= 0) {
                F.b[size_t(ub)] += w * std::conj(rho[e]) * target[a];
            }
        }
        for (size_t u = 0; u < F.n; ++u) {
            const uint32_t i = node_of_unknown[u];
            F.normal[u] = normal[i];
            F.diag[u] += soft[i];
            F.b[u] += soft[i] * target[i];
            F.component[u] = component[i];
            F.aligned[u] = component_aligned[size_t(component[i])];
        }
    }
    std::vector<double> build_seconds;
    while (levels.back().n > options.multilevel_coarsest) {
        const auto t0 = Clock::now();
        Level coarse = coarsen(levels.back(), options.multilevel_aggregate_size);
        build_seconds.push_back(seconds_since(t0));
        // Stalled (e.g. a graph of isolated nodes): stop and factor what there is.
        const bool stalled = coarse.n * 10 > levels.back().n * 9;
        levels.push_back(std::move(coarse));
        if (stalled) break;
    }
    build_seconds.push_back(0.0);
    result.assemble_seconds += seconds_since(t_build);

    const auto t_solve = Clock::now();
    result.levels.resize(levels.size());
    for (size_t l = 0; l < levels.size(); ++l) {
        result.levels[l].nodes = levels[l].n;
        result.levels[l].entries = levels[l].val.size();
        result.levels[l].build_seconds = build_seconds[l];
    }
    std::vector<Complex> z;
    {
        const auto t0 = Clock::now();
        solve_coarsest(levels.back(), options, result.components, z, result);
        result.levels.back().smooth_seconds = seconds_since(t0);
    }
    for (size_t l = levels.size() - 1; l-- > 0;) {
        const auto t0 = Clock::now();
        const Level& L = levels[l];
        std::vector<Complex> fine(L.n);
        tbb::parallel_for(size_t(0), L.n, [&](size_t i) { fine[i] = L.p[i] * z[L.parent[i]]; });
        z.swap(fine);
        const int cg = smooth_linear(L, options.multilevel_smoothing_iterations, z);
        const int sweeps = smooth_eigen(L, options.multilevel_smoothing_iterations, result.components, z);
        result.levels[l].smoothing_iterations = std::max(cg, sweeps);
        result.levels[l].smooth_seconds = seconds_since(t0);
    }
    result.solve_seconds = seconds_since(t_solve) - result.factor_seconds;
    return z;
}

}  // namespace

CrossFieldResult solve_cross_field(const FieldGraph& graph, const CrossFieldOptions& options) {
    validate(graph, options);
    const auto t_assemble = Clock::now();
    const size_t n = graph.normal.size();
    const size_t m = graph.edges.size();
    CrossFieldResult result;
    if (n == 0) return result;

    std::vector<Vec3> normal(n);
    std::vector<field_detail::TangentFrame> frame(n);
    tbb::parallel_for(size_t(0), n, [&](size_t i) {
        normal[i] = graph.normal[i].normalized();
        frame[i] = field_detail::tangent_frame(normal[i]);
    });

    // rho_e = exp(4 i kappa_ab): b's frame transported into a's tangent plane, read in a's frame.
    std::vector<Complex> rho(m);
    tbb::parallel_for(size_t(0), m, [&](size_t e) {
        const uint32_t a = graph.edges[e][0], b = graph.edges[e][1];
        rho[e] = fourth_power(frame[a], transport(frame[b].e1, normal[b], normal[a]));
    });

    // Alignment targets and weights c_i = lambda * area_i * w_i; hard nodes are eliminated.
    const bool has_alignment = !graph.align_weight.empty();
    std::vector<Complex> target(n, Complex(0.0, 0.0));
    std::vector<double> soft(n, 0.0);
    std::vector<char> hard(n, 0);
    if (has_alignment)
        for (size_t i = 0; i < n; ++i) {
            const double w = graph.align_weight[i];
            if (w == 0.0) continue;
            target[i] = fourth_power(frame[i], graph.align_direction[i]);
            if (w == FieldGraph::hard) {
                hard[i] = 1;
                ++result.hard_constraints;
            } else {
                soft[i] = options.alignment_strength * graph.area[i] * w;
            }
        }

    // Components: those with any effective alignment take the linear solve, the others the eigenproblem.
    const std::vector<int> component = connected_components(n, graph.edges, result.components);
    std::vector<char> component_aligned(size_t(result.components), 0);
    for (size_t i = 0; i < n; ++i)
        if (hard[i] || soft[i] > 0.0) component_aligned[size_t(component[i])] = 1;
    for (char c : component_aligned) result.unaligned_components += !c;

    std::vector<int> unknown(n, -1);
    std::vector<uint32_t> node_of_unknown;
    node_of_unknown.reserve(n);
    for (size_t i = 0; i < n; ++i)
        if (!hard[i]) {
            unknown[i] = int(node_of_unknown.size());
            node_of_unknown.push_back(uint32_t(i));
        }
    const int k = int(node_of_unknown.size());

    if (options.multilevel_aggregate_size < 2) fail("multilevel_aggregate_size must be >= 2");
    if (options.multilevel_smoothing_iterations < 0) fail("multilevel_smoothing_iterations must be >= 0");
    const bool multilevel = options.method == CrossFieldMethod::Multilevel ||
                            (options.method == CrossFieldMethod::Automatic && size_t(k) >= options.multilevel_threshold);
    ComplexVector z = ComplexVector::Zero(k);
    if (multilevel) {
        result.assemble_seconds = seconds_since(t_assemble);
        const std::vector<Complex> zm = solve_multilevel(graph, options, normal, rho, target, soft, component,
                                                         component_aligned, unknown, node_of_unknown, result);
        for (int u = 0; u < k; ++u) z[u] = zm[size_t(u)];
    } else {
    // Lower triangle of A (SimplicialLDLT reads only that), and b. The diagonal of a node counts its edges'
    // weights (|rho| = 1) and its soft alignment weight.
    std::vector<double> diagonal(size_t(k), 0.0);
    ComplexVector rhs = ComplexVector::Zero(k);
    std::vector<Eigen::Triplet<Complex, int>> triplets;
    triplets.reserve(m + size_t(k));
    for (size_t e = 0; e < m; ++e) {
        const uint32_t a = graph.edges[e][0], b = graph.edges[e][1];
        const double w = graph.edge_weight[e];
        const int ua = unknown[a], ub = unknown[b];
        if (ua >= 0) diagonal[size_t(ua)] += w;
        if (ub >= 0) diagonal[size_t(ub)] += w;
        if (ua >= 0 && ub >= 0) {
            // A_ab = -w rho, A_ba = -w conj(rho): keep the one below the diagonal.
            if (ua > ub) triplets.emplace_back(ua, ub, -w * rho[e]);
            else triplets.emplace_back(ub, ua, -w * std::conj(rho[e]));
        } else if (ua >= 0) {
            rhs[ua] += w * rho[e] * target[b];  // -A_ab z_b with z_b fixed
        } else if (ub >= 0) {
            rhs[ub] += w * std::conj(rho[e]) * target[a];
        }
    }
    // A component without alignment is singular or nearly so; a tiny shift keeps the factorization
    // definite and makes inverse iteration converge at (lambda_1 + s) / (lambda_2 + s).
    double mean_diagonal = 0.0;
    for (double d : diagonal) mean_diagonal += d;
    mean_diagonal = k > 0 ? std::max(mean_diagonal / k, 1e-300) : 1.0;
    const double shift = 1e-9 * mean_diagonal;
    for (int u = 0; u < k; ++u) {
        const uint32_t i = node_of_unknown[size_t(u)];
        double d = diagonal[size_t(u)] + soft[i];
        rhs[u] += soft[i] * target[i];
        if (!component_aligned[size_t(component[i])]) d += shift;
        // An isolated node with nothing at all: any field; the shift alone would do, keep it well scaled.
        if (d == 0.0) d = 1.0;
        triplets.emplace_back(u, u, Complex(d, 0.0));
    }
    SparseMatrix A(k, k);
    A.setFromTriplets(triplets.begin(), triplets.end());
    triplets.clear();
    triplets.shrink_to_fit();
    result.assemble_seconds = seconds_since(t_assemble);

    const auto t_factor = Clock::now();
    HermitianSolver solver(options.solver);
    if (k > 0) {
        if (!solver.compute(A))
            throw SolverError("solve_cross_field: the factorization of the " + std::to_string(k) + " x " +
                              std::to_string(k) + " smoothness system failed");
    }
    result.factor_seconds = seconds_since(t_factor);

    const auto t_solve = Clock::now();
    if (k > 0) z = solver.solve(rhs);

    if (result.unaligned_components > 0) {
        // Inverse power iteration on the unaligned components, all at once: A is block diagonal over the
        // components and b vanishes on these, so their entries evolve independently. Start from z = 1 in
        // every local frame (deterministic); normalise per component every step.
        std::vector<int> free_component_unknowns;
        for (int u = 0; u < k; ++u)
            if (!component_aligned[size_t(component[node_of_unknown[size_t(u)]])]) free_component_unknowns.push_back(u);
        ComplexVector x = ComplexVector::Zero(k);
        for (int u : free_component_unknowns) x[u] = 1.0;
        std::vector<double> norm2(size_t(result.components));
        auto normalise = [&](ComplexVector& v) {
            std::fill(norm2.begin(), norm2.end(), 0.0);
            for (int u : free_component_unknowns) norm2[size_t(component[node_of_unknown[size_t(u)]])] += std::norm(v[u]);
            for (int u : free_component_unknowns) {
                const double s = norm2[size_t(component[node_of_unknown[size_t(u)]])];
                v[u] = s > 0.0 ? v[u] / std::sqrt(s) : Complex(1.0, 0.0);
            }
        };
        normalise(x);
        for (int it = 0; it < options.max_eigen_iterations; ++it) {
            ComplexVector y = solver.solve(x);
            normalise(y);
            // A^{-1} is Hermitian positive definite, so the phase of the converged vector is stable and a
            // plain difference measures convergence.
            std::vector<double> change(size_t(result.components), 0.0);
            for (int u : free_component_unknowns)
                change[size_t(component[node_of_unknown[size_t(u)]])] += std::norm(y[u] - x[u]);
            double worst = 0.0;
            for (double c : change) worst = std::max(worst, c);
            for (int u : free_component_unknowns) x[u] = y[u];
            result.eigen_iterations = it + 1;
            if (std::sqrt(worst) < options.eigen_tolerance) break;
        }
        for (int u : free_component_unknowns) z[u] = x[u];
    }
    result.solve_seconds = seconds_since(t_solve);
    }  // direct

    // Unit field: z per node (hard nodes: their target), normalised; theta = arg(z) / 4.
    std::vector<Complex> unit(n);
    for (size_t i = 0; i < n; ++i) {
        const Complex zi = hard[i] ? target[i] : z[unknown[i]];
        const double r = std::abs(zi);
        // z = 0 exactly only at a node that sits on a singularity of the soft solve; any direction is as good.
        unit[i] = r > 0.0 ? zi / r : Complex(1.0, 0.0);
    }
    result.direction.resize(n);
    tbb::parallel_for(size_t(0), n, [&](size_t i) {
        const double theta = std::arg(unit[i]) / 4.0;
        result.direction[i] = frame[i].e1 * std::cos(theta) + frame[i].e2 * std::sin(theta);
    });
    double energy = 0.0;
    for (size_t e = 0; e < m; ++e)
        energy += graph.edge_weight[e] * std::norm(unit[graph.edges[e][0]] - rho[e] * unit[graph.edges[e][1]]);
    result.smoothness_energy = energy;
    return result;
}

}  // namespace rangequad
