// The mixed-integer solver against independent truth: dense KKT solves (Eigen, dense) for the equality-
// constrained relaxation, brute-force enumeration of the integers for the rounding, exact integrality and
// constraint satisfaction, and first-order optimality on a large parametrization-like problem.
#include <gtest/gtest.h>

#include <tbb/global_control.h>

#include <chrono>
#include <cmath>
#include <cstdio>
#include <functional>
#include <limits>
#include <random>
#include <stdexcept>

#include <Eigen/Dense>

#include "mixed_integer_problems.h"
#include "rangequad/param/mixed_integer_solver.h"

using namespace rangequad;

namespace {

double energy_of(const MixedIntegerProblem& p, const Eigen::VectorXd& x) {
    return 0.5 * x.dot(p.A * x) - p.b.dot(x);
}

double constraint_residual(const MixedIntegerProblem& p, const Eigen::VectorXd& x) {
    double worst = 0.0;
    for (const LinearConstraint& row : p.constraints) {
        double s = -row.rhs;
        for (const auto& [v, c] : row.terms) s += c * x[v];
        worst = std::max(worst, std::abs(s));
    }
    return worst;
}

// The constrained minimiser from the dense KKT system [A C^T; C 0] (least squares, so dependent rows are
// harmless), with extra rows x_v = value. `feasible` is false when the rows are inconsistent.
Eigen::VectorXd dense_kkt(const MixedIntegerProblem& p, const std::vector<std::pair<uint32_t, double>>& fixes,
                          bool* feasible = nullptr) {
    const int n = int(p.A.rows());
    const int k = int(p.constraints.size() + fixes.size());
    Eigen::MatrixXd K = Eigen::MatrixXd::Zero(n + k, n + k);
    Eigen::VectorXd r = Eigen::VectorXd::Zero(n + k);
    K.topLeftCorner(n, n) = Eigen::MatrixXd(p.A);
    r.head(n) = p.b;
    int row = n;
    for (const LinearConstraint& c : p.constraints) {
        for (const auto& [v, coef] : c.terms) {
            K(row, v) += coef;
            K(v, row) += coef;
        }
        r[row++] = c.rhs;
    }
    for (const auto& [v, value] : fixes) {
        K(row, v) = K(v, row) = 1.0;
        r[row++] = value;
    }
    const Eigen::VectorXd z = K.completeOrthogonalDecomposition().solve(r);
    if (feasible) *feasible = (K * z - r).norm() <= 1e-8 * (1.0 + r.norm());
    return z.head(n);
}

Eigen::SparseMatrix<double> random_spd(int n, std::mt19937& rng, double shift) {
    std::normal_distribution<double> g;
    Eigen::MatrixXd B = Eigen::MatrixXd::Zero(n, n);
    for (int i = 0; i < n; ++i)
        for (int t = 0; t < 3; ++t) B(i, int(rng() % uint32_t(n))) += g(rng);
    Eigen::MatrixXd A = B.transpose() * B + shift * Eigen::MatrixXd::Identity(n, n);
    return A.sparseView();
}

// A random SPD problem with `rows` random sparse constraints (2 to 4 terms, mixed coefficients).
MixedIntegerProblem random_problem(int n, int rows, std::mt19937& rng) {
    std::normal_distribution<double> g;
    MixedIntegerProblem p;
    p.A = random_spd(n, rng, 0.5);
    p.b = Eigen::VectorXd::NullaryExpr(n, [&] { return 3.0 * g(rng); });
    const double coefficients[] = {1.0, -1.0, 2.0, -0.5, 1.5};
    for (int c = 0; c < rows; ++c) {
        LinearConstraint row;
        const int terms = 2 + int(rng() % 3);
        for (int t = 0; t < terms; ++t) {
            const double coef = (rng() % 3 == 0) ? g(rng) : coefficients[rng() % 5];
            row.terms.push_back({uint32_t(rng() % uint32_t(n)), coef});
        }
        row.rhs = g(rng);
        p.constraints.push_back(row);
    }
    return p;
}

void expect_integral(const MixedIntegerProblem& p, const Eigen::VectorXd& x) {
    for (uint32_t v : p.integer_variables) EXPECT_EQ(x[v], std::round(x[v])) << "variable " << v;
}

// Brute force: the best energy over integer assignments within +-radius of `centre` (per integer variable),
// each completed by the dense constrained minimiser; infeasible assignments skipped.
double brute_force(const MixedIntegerProblem& p, const std::vector<double>& centre, int radius,
                   Eigen::VectorXd* best_x = nullptr) {
    const size_t k = p.integer_variables.size();
    std::vector<int> offset(k, -radius);
    double best = std::numeric_limits<double>::infinity();
    for (;;) {
        std::vector<std::pair<uint32_t, double>> fixes;
        for (size_t i = 0; i < k; ++i) fixes.push_back({p.integer_variables[i], std::round(centre[i]) + offset[i]});
        bool feasible = false;
        const Eigen::VectorXd x = dense_kkt(p, fixes, &feasible);
        if (feasible) {
            const double e = energy_of(p, x);
            if (e < best) {
                best = e;
                if (best_x) *best_x = x;
            }
        }
        size_t i = 0;
        while (i < k && ++offset[i] > radius) offset[i++] = -radius;
        if (i == k) break;
    }
    return best;
}

MixedIntegerOptions direct_options() {
    MixedIntegerOptions o;
    o.linear_solver = MixedIntegerLinearSolver::Direct;
    return o;
}

MixedIntegerOptions multigrid_options() {
    MixedIntegerOptions o;
    o.linear_solver = MixedIntegerLinearSolver::Multigrid;
    o.multigrid_coarsest_size = 8;  // several levels even on small problems
    return o;
}

}  // namespace

TEST(MixedIntegerSolver, RelaxedSolveMatchesDenseKkt) {
    std::mt19937 rng(3);
    for (int trial = 0; trial < 20; ++trial) {
        const int n = 20 + int(rng() % 30);
        const MixedIntegerProblem p = random_problem(n, 2 + int(rng() % 10), rng);
        bool feasible = false;
        const Eigen::VectorXd truth = dense_kkt(p, {}, &feasible);
        if (!feasible) continue;  // random rows may be inconsistent; covered elsewhere
        for (const MixedIntegerOptions& o : {direct_options(), multigrid_options()}) {
            MixedIntegerStats stats;
            const Eigen::VectorXd x = solve_mixed_integer(p, o, &stats);
            EXPECT_LT((x - truth).norm(), 1e-7 * (1.0 + truth.norm())) << "trial " << trial;
            EXPECT_LT(constraint_residual(p, x), 1e-9);
            EXPECT_NEAR(stats.energy, energy_of(p, truth), 1e-8 * (1.0 + std::abs(stats.energy)));
            EXPECT_EQ(stats.constraints_independent + stats.constraints_dependent, p.constraints.size());
        }
    }
}

TEST(MixedIntegerSolver, GreedyRoundingIsOptimalOnWellSeparatedIntegers) {
    // Integers tied to targets near integers (distances 0.05..0.35, distinct), weakly coupled to each
    // other through real variables and constraints: the greedy order cannot go wrong, and brute force says
    // what the optimum is.
    std::mt19937 rng(5);
    std::uniform_real_distribution<double> u(0.0, 1.0);
    for (int trial = 0; trial < 10; ++trial) {
        const int reals = 8, integers = 5, n = reals + integers;
        MixedIntegerProblem p;
        Eigen::MatrixXd A = 0.05 * Eigen::MatrixXd(random_spd(n, rng, 0.0)) / n;
        p.b = Eigen::VectorXd::Zero(n);
        for (int i = 0; i < reals; ++i) {
            A(i, i) += 1.0;
            p.b[i] = 4.0 * (u(rng) - 0.5);
        }
        for (int k = 0; k < integers; ++k) {
            const int v = reals + k;
            const double target = double(int(rng() % 7) - 3) + (u(rng) < 0.5 ? -1 : 1) * (0.05 + 0.07 * k);
            A(v, v) += 10.0;
            p.b[v] = 10.0 * target;
            p.integer_variables.push_back(uint32_t(v));
        }
        p.A = A.sparseView();
        // x_0 - x_int0 - x_1 = 0.3 (real pivot), x_2 + x_3 = 1.
        p.constraints.push_back({{{0, 1.0}, {uint32_t(reals), -1.0}, {1, -1.0}}, 0.3});
        p.constraints.push_back({{{2, 1.0}, {3, 1.0}}, 1.0});

        MixedIntegerStats stats;
        MixedIntegerOptions options = direct_options();
        std::vector<std::pair<size_t, size_t>> rounds;  // the progress reports: rounded so far, total
        options.rounding_progress = [&](size_t done, size_t all) { rounds.push_back({done, all}); };
        const Eigen::VectorXd x = solve_mixed_integer(p, options, &stats);
        // One report per round, rounding more each time, the last with every free integer rounded.
        ASSERT_EQ(rounds.size(), size_t(stats.rounding_rounds)) << "trial " << trial;
        for (size_t r = 0; r < rounds.size(); ++r) {
            EXPECT_EQ(rounds[r].second, stats.integer_variables_free);
            if (r > 0) EXPECT_GT(rounds[r].first, rounds[r - 1].first);
        }
        EXPECT_EQ(rounds.back().first, stats.integer_variables_free);
        std::vector<double> centre;
        const Eigen::VectorXd relaxed = dense_kkt(p, {});
        for (uint32_t v : p.integer_variables) centre.push_back(relaxed[v]);
        Eigen::VectorXd best_x;
        const double best = brute_force(p, centre, 1, &best_x);
        EXPECT_NEAR(stats.energy, best, 1e-9 * (1.0 + std::abs(best))) << "trial " << trial;
        for (uint32_t v : p.integer_variables)
            EXPECT_EQ(x[v], std::round(best_x[v])) << "trial " << trial << " variable " << v;
        EXPECT_NEAR(stats.energy_relaxed, energy_of(p, relaxed), 1e-6 * (1.0 + std::abs(stats.energy_relaxed)));
        EXPECT_GE(stats.energy, stats.energy_relaxed - 1e-9);
        expect_integral(p, x);
        EXPECT_LT(constraint_residual(p, x), 1e-9);
    }
}

TEST(MixedIntegerSolver, RoundedSolutionsAreFeasibleAndNoBetterThanTheOptimum) {
    // General random problems: the greedy need not be optimal, but its answer is integral, feasible, not below
    // the relaxed energy nor below the brute-force optimum, and its real part is the exact constrained
    // minimiser for its integers.
    std::mt19937 rng(9);
    int optimal = 0, trials = 0;
    for (int trial = 0; trial < 25; ++trial) {
        const int n = 10 + int(rng() % 6);
        MixedIntegerProblem p = random_problem(n, 1 + int(rng() % 3), rng);
        for (int k = 0; k < 4; ++k) {
            const uint32_t v = uint32_t(n - 1 - k);
            p.integer_variables.push_back(v);
        }
        bool feasible = false;
        const Eigen::VectorXd relaxed = dense_kkt(p, {}, &feasible);
        if (!feasible) continue;
        Eigen::VectorXd x;
        MixedIntegerStats stats;
        try {
            x = solve_mixed_integer(p, direct_options(), &stats);
        } catch (const std::invalid_argument&) {
            continue;  // a random integer row without integer solution
        }
        ++trials;
        expect_integral(p, x);
        EXPECT_LT(constraint_residual(p, x), 1e-9);
        EXPECT_GE(stats.energy, energy_of(p, relaxed) - 1e-9 * (1.0 + std::abs(stats.energy)));
        std::vector<std::pair<uint32_t, double>> fixes;
        for (uint32_t v : p.integer_variables) fixes.push_back({v, x[v]});
        const Eigen::VectorXd completed = dense_kkt(p, fixes);
        EXPECT_LT((x - completed).norm(), 1e-7 * (1.0 + x.norm())) << "trial " << trial;
        std::vector<double> centre;
        for (uint32_t v : p.integer_variables) centre.push_back(relaxed[v]);
        const double best = brute_force(p, centre, 2);
        EXPECT_GE(stats.energy, best - 1e-9 * (1.0 + std::abs(best)));
        optimal += stats.energy <= best + 1e-9 * (1.0 + std::abs(best));
    }
    EXPECT_GE(trials, 15);
    std::printf("[          ] greedy rounding optimal in %d of %d random problems\n", optimal, trials);
}

TEST(MixedIntegerSolver, IntegerOnlyRowsKeepEliminatedIntegersIntegral) {
    // Translations t0..t5 related by cycle rows with +-1 coefficients, reals pulled to non-integer targets
    // and tied to the translations: eliminated translations must come out integral through the others.
    const int reals = 6, ints = 6, n = reals + ints;
    MixedIntegerProblem p;
    Eigen::MatrixXd A = Eigen::MatrixXd::Identity(n, n);
    for (int i = 0; i + 1 < n; ++i) A(i, i + 1) = A(i + 1, i) = -0.3;
    A.diagonal().array() += 0.6;
    p.A = A.sparseView();
    p.b = Eigen::VectorXd::LinSpaced(n, -2.3, 3.7);
    for (int k = 0; k < ints; ++k) p.integer_variables.push_back(uint32_t(reals + k));
    auto t = [&](int k) { return uint32_t(reals + k); };
    p.constraints.push_back({{{t(0), 1.0}, {t(1), 1.0}, {t(2), -1.0}}, 0.0});
    p.constraints.push_back({{{t(2), 1.0}, {t(3), -1.0}, {t(4), 1.0}}, 1.0});
    p.constraints.push_back({{{t(4), -1.0}, {t(5), 1.0}, {t(0), 1.0}, {t(1), -1.0}}, 0.0});
    p.constraints.push_back({{{0, 1.0}, {t(0), -1.0}, {1, 1.0}}, 0.25});  // a real row with an integer
    MixedIntegerStats stats;
    const Eigen::VectorXd x = solve_mixed_integer(p, direct_options(), &stats);
    EXPECT_EQ(stats.constraints_independent, 4u);
    EXPECT_EQ(stats.integer_variables_free, 3u);  // three integer rows eliminate three translations
    EXPECT_EQ(stats.auxiliary_integer_variables, 0u);
    expect_integral(p, x);
    EXPECT_LT(constraint_residual(p, x), 1e-12);
    std::vector<double> centre;
    const Eigen::VectorXd relaxed = dense_kkt(p, {});
    for (uint32_t v : p.integer_variables) centre.push_back(relaxed[v]);
    EXPECT_GE(stats.energy, brute_force(p, centre, 2) - 1e-9);
}

TEST(MixedIntegerSolver, IntegerRowsWithoutUnitCoefficientsGetAuxiliaryIntegers) {
    // 6 t0 + 10 t1 + 15 t2 = 1 has integer solutions (gcd 1) but no coefficient +-1; 4 t3 - 6 t4 = 2 becomes
    // 2 t3 - 3 t4 = 1 after the gcd. Unimodular changes of variables keep every integer integral.
    const int n = 7;
    MixedIntegerProblem p;
    Eigen::MatrixXd A = Eigen::MatrixXd::Identity(n, n) * 2.0;
    A(5, 0) = A(0, 5) = 0.5;
    A(6, 3) = A(3, 6) = -0.5;
    p.A = A.sparseView();
    p.b = (Eigen::VectorXd(n) << 1.3, -2.2, 4.1, 0.7, 3.3, 1.0, -1.0).finished();
    for (uint32_t v = 0; v < 5; ++v) p.integer_variables.push_back(v);
    p.constraints.push_back({{{0, 6.0}, {1, 10.0}, {2, 15.0}}, 1.0});
    p.constraints.push_back({{{3, 4.0}, {4, -6.0}}, 2.0});
    MixedIntegerStats stats;
    const Eigen::VectorXd x = solve_mixed_integer(p, direct_options(), &stats);
    EXPECT_GT(stats.auxiliary_integer_variables, 0u);
    expect_integral(p, x);
    EXPECT_LT(constraint_residual(p, x), 1e-12);
    const Eigen::VectorXd relaxed = dense_kkt(p, {});
    EXPECT_GE(stats.energy, energy_of(p, relaxed) - 1e-9);
    std::vector<double> centre;
    for (uint32_t v : p.integer_variables) centre.push_back(relaxed[v]);
    const double best = brute_force(p, centre, 3);
    EXPECT_GE(stats.energy, best - 1e-9);
    EXPECT_LT(stats.energy, best + 2.0);  // near the optimum (not asserted optimal: greedy)
}

TEST(MixedIntegerSolver, DependentConstraintsAreDropped) {
    std::mt19937 rng(17);
    const int n = 30;
    MixedIntegerProblem p;
    p.A = random_spd(n, rng, 0.5);
    p.b = Eigen::VectorXd::LinSpaced(n, -1.0, 1.0);
    p.constraints.push_back({{{0, 1.0}, {1, -1.0}}, 0.5});
    p.constraints.push_back({{{1, 1.0}, {2, 2.0}, {3, -1.0}}, 1.0});
    p.constraints.push_back({{{1, -2.0}, {0, 2.0}}, 1.0});                        // 2 x (row 0)
    p.constraints.push_back({{{0, 1.0}, {2, 2.0}, {3, -1.0}}, 1.5});              // row 0 + row 1
    p.constraints.push_back({{{5, 1.0}, {5, 1.0}, {6, 0.0}}, 4.0});               // repeated variable: 2 x5 = 4
    p.constraints.push_back({{{4, 1.0}, {4, -1.0}}, 0.0});                        // 0 = 0
    MixedIntegerStats stats;
    const Eigen::VectorXd x = solve_mixed_integer(p, direct_options(), &stats);
    EXPECT_EQ(stats.constraints_independent, 3u);
    EXPECT_EQ(stats.constraints_dependent, 3u);
    EXPECT_EQ(stats.reduced_variables, size_t(n - 3));
    EXPECT_NEAR(x[5], 2.0, 1e-14);
    const Eigen::VectorXd truth = dense_kkt(p, {});
    EXPECT_LT((x - truth).norm(), 1e-9 * (1.0 + truth.norm()));
}

TEST(MixedIntegerSolver, ConstraintsThatDetermineEverything) {
    // x0 = 1, x0 + x1 = 3, integer t2 with t2 - x1 = 0: no unknown left to solve for.
    MixedIntegerProblem p;
    p.A = (Eigen::MatrixXd(3, 3) << 2, -1, 0, -1, 2, -1, 0, -1, 2).finished().sparseView();
    p.b = Eigen::VectorXd::Ones(3);
    p.integer_variables = {2};
    p.constraints.push_back({{{0, 1.0}}, 1.0});
    p.constraints.push_back({{{0, 1.0}, {1, 1.0}}, 3.0});
    p.constraints.push_back({{{2, 1.0}, {1, -1.0}}, 0.0});
    MixedIntegerStats stats;
    const Eigen::VectorXd x = solve_mixed_integer(p, {}, &stats);
    EXPECT_EQ(stats.reduced_variables, 0u);
    EXPECT_EQ(x, Eigen::Vector3d(1.0, 2.0, 2.0));
    EXPECT_NEAR(stats.energy, energy_of(p, x), 1e-12);
}

TEST(MixedIntegerSolver, InvalidProblemsThrowNamingTheCulprit) {
    MixedIntegerProblem p;
    p.A = Eigen::MatrixXd::Identity(4, 4).sparseView();
    p.b = Eigen::VectorXd::Ones(4);
    auto message = [](const MixedIntegerProblem& q) -> std::string {
        try {
            solve_mixed_integer(q);
        } catch (const std::invalid_argument& e) {
            return e.what();
        }
        return "";
    };
    {
        MixedIntegerProblem q = p;  // x0 + x1 = 1 and 2 x0 + 2 x1 = 3
        q.constraints.push_back({{{0, 1.0}, {1, 1.0}}, 1.0});
        q.constraints.push_back({{{0, 2.0}, {1, 2.0}}, 3.0});
        EXPECT_NE(message(q).find("constraint 1 is inconsistent"), std::string::npos) << message(q);
    }
    {
        MixedIntegerProblem q = p;  // 2 t0 + 4 t1 = 1 has no integer solution
        q.integer_variables = {0, 1};
        q.constraints.push_back({{{0, 2.0}, {1, 4.0}}, 1.0});
        EXPECT_NE(message(q).find("no integer solution"), std::string::npos) << message(q);
        MixedIntegerOptions relaxed;
        relaxed.round_integers = false;  // ... but a real one
        const Eigen::VectorXd x = solve_mixed_integer(q, relaxed);
        EXPECT_NEAR(2 * x[0] + 4 * x[1], 1.0, 1e-12);
    }
    {
        MixedIntegerProblem q = p;
        q.constraints.push_back({{{0, 1.0}, {7, 1.0}}, 1.0});
        EXPECT_NE(message(q).find("variable 7 out of range"), std::string::npos) << message(q);
    }
    {
        MixedIntegerProblem q = p;
        q.integer_variables = {2, 3, 2};
        EXPECT_NE(message(q).find("is repeated"), std::string::npos) << message(q);
    }
    {
        // A path Laplacian without a gauge: singular.
        MixedIntegerProblem q;
        Eigen::MatrixXd L = Eigen::MatrixXd::Zero(5, 5);
        for (int i = 0; i + 1 < 5; ++i) {
            L(i, i) += 1;
            L(i + 1, i + 1) += 1;
            L(i, i + 1) = L(i + 1, i) = -1;
        }
        q.A = L.sparseView();
        q.b = Eigen::VectorXd::Zero(5);
        EXPECT_NE(message(q).find("singular"), std::string::npos) << message(q);
        q.constraints.push_back({{{2, 1.0}}, 0.5});  // gauge fixed: fine
        const Eigen::VectorXd x = solve_mixed_integer(q);
        EXPECT_LT((x - Eigen::VectorXd::Constant(5, 0.5)).norm(), 1e-12);
    }
    {
        // A 60 x 60 grid Laplacian without a gauge: round-off leaves its last pivot slightly positive, which
        // the factorization alone accepts. Both solvers report it.
        const int g = 60;
        std::vector<Eigen::Triplet<double>> t;
        for (int i = 0; i < g; ++i)
            for (int j = 0; j < g; ++j)
                for (int d = 0; d < 2; ++d) {
                    const int p = i * g + j, q2 = d ? p + g : p + 1;
                    if ((d == 0 && j + 1 == g) || (d == 1 && i + 1 == g)) continue;
                    const double w = 1.0 + 0.5 * ((i * 7 + j) % 3);
                    t.insert(t.end(), {{p, p, w}, {q2, q2, w}, {p, q2, -w}, {q2, p, -w}});
                }
        MixedIntegerProblem q;
        q.A.resize(g * g, g * g);
        q.A.setFromTriplets(t.begin(), t.end());
        q.b = Eigen::VectorXd::Zero(g * g);
        q.b[0] = 1.0;
        q.b[g * g - 1] = -1.0;
        for (const MixedIntegerOptions& o : {direct_options(), multigrid_options()}) {
            try {
                solve_mixed_integer(q, o);
                ADD_FAILURE() << "singular grid Laplacian accepted";
            } catch (const std::invalid_argument& e) {
                EXPECT_NE(std::string(e.what()).find("singular"), std::string::npos) << e.what();
            }
        }
    }
}

TEST(MixedIntegerSolver, RoundsStayWithinTheBound) {
    std::mt19937 rng(23);
    const int n = 120;
    MixedIntegerProblem p;
    p.A = random_spd(n, rng, 1.0);
    std::normal_distribution<double> g;
    p.b = Eigen::VectorXd::NullaryExpr(n, [&] { return 5.0 * g(rng); });
    for (uint32_t v = 0; v < 80; ++v) p.integer_variables.push_back(v);
    for (int max_rounds : {1, 3, 12}) {
        MixedIntegerOptions o = direct_options();
        o.max_rounds = max_rounds;
        o.rounding_budget = 0.01;  // would take a round per integer without the bound
        MixedIntegerStats stats;
        const Eigen::VectorXd x = solve_mixed_integer(p, o, &stats);
        EXPECT_LE(stats.rounding_rounds, max_rounds);
        EXPECT_GE(stats.rounding_rounds, 1);
        expect_integral(p, x);
        EXPECT_GE(stats.energy, stats.energy_relaxed - 1e-9);
    }
}

TEST(MixedIntegerSolver, BitIdenticalForAnyThreadCount) {
    test::TiledAtlasSpec spec;
    spec.tiles = 6;
    spec.tile_vertices = 14;
    spec.singular_vertices = 20;
    const test::TiledAtlas atlas = test::make_tiled_atlas(spec);
    for (const MixedIntegerOptions& base : {direct_options(), multigrid_options()}) {
        MixedIntegerOptions o = base;
        o.multigrid_coarsest_size = 200;
        std::vector<Eigen::VectorXd> results;
        for (int threads : {1, 2, 3, 1}) {
            tbb::global_control limit(tbb::global_control::max_allowed_parallelism, size_t(threads));
            results.push_back(solve_mixed_integer(atlas.problem, o));
        }
        for (size_t k = 1; k < results.size(); ++k)
            for (Eigen::Index i = 0; i < results[0].size(); ++i)
                ASSERT_EQ(results[k][i], results[0][i]) << "run " << k << " entry " << i;
    }
}

TEST(MixedIntegerSolver, MultigridAndDirectAgreeOnATiledAtlas) {
    test::TiledAtlasSpec spec;
    spec.tiles = 6;
    spec.tile_vertices = 20;
    spec.singular_vertices = 30;
    const test::TiledAtlas atlas = test::make_tiled_atlas(spec);
    MixedIntegerOptions relaxed_direct = direct_options(), relaxed_mg = multigrid_options();
    relaxed_direct.round_integers = relaxed_mg.round_integers = false;
    relaxed_mg.multigrid_coarsest_size = 300;
    MixedIntegerStats sd, sm;
    const Eigen::VectorXd xd = solve_mixed_integer(atlas.problem, relaxed_direct, &sd);
    const Eigen::VectorXd xm = solve_mixed_integer(atlas.problem, relaxed_mg, &sm);
    EXPECT_TRUE(sm.used_multigrid);
    EXPECT_GE(sm.multigrid_levels, 2u);
    EXPECT_LT((xd - xm).lpNorm<Eigen::Infinity>(), 1e-6);
    EXPECT_NEAR(sd.energy, sm.energy, 1e-9 * std::abs(sd.energy));
    // The free translations' basis vectors (multigrid.h, hubs) keep CG fast: without them the same solve
    // takes more than twice as many iterations (86 instead of 37).
    EXPECT_LE(sm.cg_iterations, 60);
    std::printf("[          ] %zu unknowns: multigrid %zu levels, %d CG iterations\n", sm.reduced_variables,
                sm.multigrid_levels, sm.cg_iterations);
}

namespace {

struct AtlasRun {
    MixedIntegerStats stats;
    double seconds = 0.0;
    double gradient_max = 0.0;  // |A x - b| over the real variables in no constraint
};

AtlasRun solve_atlas(const test::TiledAtlas& atlas, const MixedIntegerOptions& o) {
    AtlasRun run;
    const auto t0 = std::chrono::steady_clock::now();
    const Eigen::VectorXd x = solve_mixed_integer(atlas.problem, o, &run.stats);
    run.seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
    const MixedIntegerProblem& p = atlas.problem;
    const Eigen::VectorXd gradient = p.A * x - p.b;
    for (Eigen::Index i = 0; i < x.size(); ++i)
        if (atlas.free_real[size_t(i)]) run.gradient_max = std::max(run.gradient_max, std::abs(gradient[i]));
    EXPECT_LT(constraint_residual(p, x), 1e-9);
    expect_integral(p, x);
    EXPECT_GE(run.stats.energy, run.stats.energy_relaxed - 1e-9 * std::abs(run.stats.energy_relaxed));
    return run;
}

void print_run(const char* label, const AtlasRun& r) {
    const MixedIntegerStats& s = r.stats;
    std::printf("[          ] %s: n %zu, reduced %zu (nnz %zu), integers %zu (free %zu), rows %zu (dependent %zu)\n"
                "[          ]   %.2f s: elimination %.2f, assembly %.2f, relaxed %.2f, rounding %.2f (%d rounds), "
                "final %.2f\n"
                "[          ]   %s, %zu levels (complexity %.2f), %d builds, %d factorizations, %d CG solves, %d "
                "iterations (final %d), %zu GS updates; energy relaxed %.6g rounded %.6g; max free gradient %.1e\n",
                label, s.variables, s.reduced_variables, s.reduced_nonzeros, s.integer_variables,
                s.integer_variables_free, s.constraints_given, s.constraints_dependent, r.seconds,
                s.seconds_elimination, s.seconds_assembly, s.seconds_relaxed_solve, s.seconds_rounding,
                s.rounding_rounds, s.seconds_final_solve, s.used_multigrid ? "multigrid" : "direct", s.multigrid_levels,
                s.multigrid_operator_complexity, s.multigrid_builds, s.factorizations, s.cg_solves, s.cg_iterations,
                s.cg_iterations_final, s.gauss_seidel_updates, s.energy_relaxed, s.energy, r.gradient_max);
}

}  // namespace

TEST(MixedIntegerSolver, TiledAtlasWith100kVariables) {
    test::TiledAtlasSpec spec;  // 10 x 10 charts of 22 x 22 vertices: 96.8k vertex unknowns, 500 integers
    const test::TiledAtlas atlas = test::make_tiled_atlas(spec);
    ASSERT_EQ(atlas.problem.integer_variables.size(), 500u);
    const AtlasRun run = solve_atlas(atlas, MixedIntegerOptions{});
    EXPECT_TRUE(run.stats.used_multigrid);
    EXPECT_LE(run.stats.rounding_rounds, MixedIntegerOptions{}.max_rounds);
    // The final solve is converged: the gradient vanishes at every unconstrained real variable (relative to
    // the largest right-hand side entry).
    EXPECT_LT(run.gradient_max, 1e-6 * atlas.problem.b.lpNorm<Eigen::Infinity>());
    print_run("tiled atlas 100k", run);
}

// Timing figures for the parametrization's sizes: run with --gtest_also_run_disabled_tests.
TEST(MixedIntegerSolverBenchmark, DISABLED_TiledAtlas300k) {
    for (int singular : {0, 750, 1750}) {
        test::TiledAtlasSpec spec;
        spec.tiles = 20;
        spec.tile_vertices = 20;  // 160k vertices: 320k vertex unknowns, 1520 translation integers
        spec.singular_vertices = singular;
        const test::TiledAtlas atlas = test::make_tiled_atlas(spec);
        char label[64];
        std::snprintf(label, sizeof label, "tiled atlas 320k, %zu integers", atlas.problem.integer_variables.size());
        print_run(label, solve_atlas(atlas, MixedIntegerOptions{}));
    }
}
