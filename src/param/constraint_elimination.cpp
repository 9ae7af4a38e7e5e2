// Exact sparse Gauss elimination of the constraints (see constraint_elimination.h).
//
// Forward pass: each row, in the processing order, is reduced by the pivot rows found before it, always the
// one of smallest elimination index first; a pivot row only mentions free variables and pivots of later
// index, so the smallest index present keeps growing and the reduction ends. Back pass: the pivot rows in
// reverse order are resolved into expressions over free variables only. Both passes are serial and
// visit everything in a fixed order, so the result does not depend on threads.
#include "constraint_elimination.h"

#include <algorithm>
#include <cmath>
#include <cstdlib>
#include <functional>
#include <numeric>
#include <queue>
#include <stdexcept>
#include <string>

namespace rangequad {
namespace mi_detail {
namespace {

struct Term {
    uint32_t var;
    double coef;
};
using Row = std::vector<Term>;  // sorted by var, no zero coefficients

// x_var = sum(expr) + constant
struct PivotRow {
    uint32_t var = 0;
    Row expr;
    double constant = 0.0;
};

// Coefficients whose sum cancels to within this fraction of the summands are zero (only real rows can
// produce such residues; integer arithmetic in doubles is exact).
constexpr double kCancellation = 1e-12;
// A reduced row whose largest coefficient fell below this fraction of its original largest one is treated
// as numerically dependent.
constexpr double kDependentRow = 1e-10;
// Right-hand sides within this fraction of the magnitudes summed into them count as zero (or as integers).
constexpr double kRhsTolerance = 1e-9;
// Integer coefficients must stay exactly representable (far below 2^53).
constexpr double kMaxIntegerCoefficient = 4503599627370496.0;  // 2^52

std::string constraint_name(size_t index) {
    return "solve_mixed_integer: constraint " + std::to_string(index);
}

class Eliminator {
public:
    Eliminator(size_t n, const std::vector<uint8_t>& is_integer, std::vector<uint32_t> occurrences, bool integral)
        : n_(n), integer_(is_integer), occurrences_(std::move(occurrences)), pivot_of_(n, -1), integral_(integral) {}

    // Reduces and pivots one constraint row (already merged and sorted).
    void process(Row row, double rhs, size_t index) {
        double coef_scale = 0.0;
        for (const Term& t : row) coef_scale = std::max(coef_scale, std::abs(t.coef));
        double rhs_scale = std::abs(rhs);
        reduce(row, rhs, rhs_scale);

        double largest = 0.0;
        for (const Term& t : row) largest = std::max(largest, std::abs(t.coef));
        if (row.empty() || largest <= kDependentRow * coef_scale) {
            if (std::abs(rhs) <= kRhsTolerance * std::max(1.0, rhs_scale)) {
                ++dependent_;
                return;
            }
            throw std::invalid_argument(constraint_name(index) +
                                        " is inconsistent with the constraints before it: it reduces to 0 = " +
                                        std::to_string(rhs));
        }

        bool has_real = false;
        for (const Term& t : row) has_real |= !integer_[t.var];
        if (has_real || !integral_) {
            pivot_largest(row, rhs, has_real);
            return;
        }
        pivot_integer(row, rhs, rhs_scale, index);
    }

    ConstraintElimination finish() const;
    size_t dependent() const { return dependent_; }

private:
    bool is_pivot(uint32_t v) const { return pivot_of_[v] >= 0; }

    // The tie-break between equally good pivots: fewer occurrences (less fill), then the smaller index.
    bool better_tie(uint32_t a, uint32_t b) const {
        if (occurrences_[a] != occurrences_[b]) return occurrences_[a] < occurrences_[b];
        return a < b;
    }

    // row += c * expr (both sorted), rhs -= c * constant; pushes new pivot variables onto `heap`.
    template <class Heap>
    void add_scaled(Row& row, const Row& expr, double c, Heap& heap) {
        Row out;
        out.reserve(row.size() + expr.size());
        size_t i = 0, j = 0;
        while (i < row.size() || j < expr.size()) {
            if (j == expr.size() || (i < row.size() && row[i].var < expr[j].var)) {
                out.push_back(row[i++]);
            } else if (i == row.size() || expr[j].var < row[i].var) {
                const double v = c * expr[j].coef;
                if (v != 0.0) {
                    out.push_back({expr[j].var, v});
                    if (is_pivot(expr[j].var)) heap.push(pivot_of_[expr[j].var]);
                }
                ++j;
            } else {
                const double a = row[i].coef, b = c * expr[j].coef;
                const double s = a + b;
                if (s != 0.0 && std::abs(s) > kCancellation * std::max(std::abs(a), std::abs(b)))
                    out.push_back({row[i].var, s});
                ++i, ++j;
            }
        }
        row.swap(out);
    }

    // Substitutes every pivot variable of the row by its pivot row, the smallest elimination index first.
    void reduce(Row& row, double& rhs, double& rhs_scale) {
        std::priority_queue<int32_t, std::vector<int32_t>, std::greater<int32_t>> heap;
        for (const Term& t : row)
            if (is_pivot(t.var)) heap.push(pivot_of_[t.var]);
        while (!heap.empty()) {
            const int32_t k = heap.top();
            heap.pop();
            const PivotRow& pr = pivots_[size_t(k)];
            auto it = std::lower_bound(row.begin(), row.end(), pr.var,
                                       [](const Term& t, uint32_t v) { return t.var < v; });
            if (it == row.end() || it->var != pr.var) continue;  // already substituted or cancelled
            const double c = it->coef;
            row.erase(it);
            rhs -= c * pr.constant;
            rhs_scale += std::abs(c * pr.constant);
            add_scaled(row, pr.expr, c, heap);
        }
    }

    // Records x_p = (rhs - sum_{j != p} c_j x_j) / c_p.
    void record_pivot(const Row& row, double rhs, size_t p_pos) {
        const Term p = row[p_pos];
        PivotRow pr;
        pr.var = p.var;
        pr.constant = rhs / p.coef;
        pr.expr.reserve(row.size() - 1);
        for (size_t i = 0; i < row.size(); ++i)
            if (i != p_pos) pr.expr.push_back({row[i].var, -row[i].coef / p.coef});
        pivot_of_[p.var] = int32_t(pivots_.size());
        pivots_.push_back(std::move(pr));
    }

    // Pivot on the (real, if `real_only`) variable of largest |coefficient|.
    void pivot_largest(const Row& row, double rhs, bool real_only) {
        size_t best = row.size();
        for (size_t i = 0; i < row.size(); ++i) {
            if (real_only && integer_[row[i].var]) continue;
            if (best == row.size()) {
                best = i;
                continue;
            }
            const double a = std::abs(row[i].coef), b = std::abs(row[best].coef);
            if (a > b || (a == b && better_tie(row[i].var, row[best].var))) best = i;
        }
        record_pivot(row, rhs, best);
    }

    // An integer-only row: integer coefficients, divided by their gcd, pivot on +-1 (made by unimodular
    // changes of variables where the row has none).
    void pivot_integer(Row& row, double& rhs, double rhs_scale, size_t index) {
        make_integral(row, rhs, rhs_scale, index);
        for (;;) {
            size_t unit = row.size(), smallest = 0;
            for (size_t i = 0; i < row.size(); ++i) {
                const double a = std::abs(row[i].coef);
                if (a == 1.0 && (unit == row.size() || better_tie(row[i].var, row[unit].var))) unit = i;
                const double s = std::abs(row[smallest].coef);
                if (a < s || (a == s && better_tie(row[i].var, row[smallest].var))) smallest = i;
            }
            if (unit != row.size()) {
                record_pivot(row, rhs, unit);
                return;
            }
            euclid_step(row, smallest);
        }
    }

    // Scales the row to integer coefficients with gcd 1; its right-hand side must then be an integer.
    void make_integral(Row& row, double& rhs, double rhs_scale, size_t index) {
        double smallest = std::abs(row[0].coef);
        for (const Term& t : row) smallest = std::min(smallest, std::abs(t.coef));
        auto integral_after = [&](double s) {
            for (const Term& t : row) {
                const double v = t.coef * s;
                if (std::abs(v - std::round(v)) > 1e-9 * std::max(1.0, std::abs(v))) return false;
            }
            return true;
        };
        double scale = 0.0;
        if (integral_after(1.0)) {
            scale = 1.0;
        } else {
            // Rational coefficients with a small denominator (relative to the smallest one).
            for (int k = 1; k <= 64 && scale == 0.0; ++k)
                if (integral_after(k / smallest)) scale = k / smallest;
        }
        if (scale == 0.0)
            throw std::invalid_argument(constraint_name(index) +
                                        " constrains integer variables only, with coefficients that no small "
                                        "multiple makes integers: integrality cannot be kept");
        int64_t g = 0;
        for (Term& t : row) {
            t.coef = std::round(t.coef * scale);
            if (std::abs(t.coef) >= kMaxIntegerCoefficient)
                throw std::invalid_argument(constraint_name(index) + ": integer coefficients grew too large (" +
                                            std::to_string(t.coef) + ") during elimination");
            g = std::gcd(g, int64_t(std::abs(t.coef)));
        }
        rhs *= scale;
        rhs_scale *= scale;
        for (Term& t : row) t.coef /= double(g);
        rhs /= double(g);
        rhs_scale /= double(g);
        const double r = std::round(rhs);
        if (std::abs(rhs - r) > kRhsTolerance * std::max(1.0, rhs_scale))
            throw std::invalid_argument(constraint_name(index) +
                                        " has no integer solution: on integer variables only, its right-hand side "
                                        "reduces to " + std::to_string(rhs) + ", not an integer, with integer "
                                        "coefficients of gcd 1");
        rhs = r;
    }

    // Unimodular change of variables on the row's smallest coefficient c_i: x_i = s - sum_j q_j x_j with a new
    // integer variable s and q_j = round(c_j / c_i), leaving c_i s + sum_j (c_j - q_j c_i) x_j. The smallest
    // |coefficient| of the row strictly decreases (the gcd is 1, so not every remainder is zero).
    void euclid_step(Row& row, size_t i) {
        const double ci = row[i].coef;
        const uint32_t s = uint32_t(integer_.size());
        integer_.push_back(1);
        pivot_of_.push_back(-1);
        occurrences_.push_back(0);
        ++auxiliary_;

        PivotRow pr;
        pr.var = row[i].var;
        Row reduced;
        reduced.reserve(row.size());
        for (size_t j = 0; j < row.size(); ++j) {
            if (j == i) continue;
            const double q = std::round(row[j].coef / ci);
            if (q != 0.0) pr.expr.push_back({row[j].var, -q});
            const double r = row[j].coef - q * ci;
            if (r != 0.0) reduced.push_back({row[j].var, r});
        }
        pr.expr.push_back({s, 1.0});  // s is the largest index so far: the expression stays sorted
        reduced.push_back({s, ci});
        pivot_of_[pr.var] = int32_t(pivots_.size());
        pivots_.push_back(std::move(pr));
        row.swap(reduced);
    }

    size_t n_;
    std::vector<uint8_t> integer_;        // per variable (original, then auxiliary)
    std::vector<uint32_t> occurrences_;   // per variable: constraint rows that mention it
    std::vector<int32_t> pivot_of_;       // per variable: its pivot row, -1 if free
    std::vector<PivotRow> pivots_;
    size_t auxiliary_ = 0, dependent_ = 0;
    bool integral_;
};

ConstraintElimination Eliminator::finish() const {
    const size_t total = integer_.size();
    const size_t k = pivots_.size();
    ConstraintElimination out;
    out.variables = n_;
    out.auxiliary = auxiliary_;
    out.independent = k - auxiliary_;
    out.dependent = dependent_;

    // Back pass: each pivot row over free variables only (later pivots are resolved before earlier ones).
    std::vector<Row> resolved(k);
    std::vector<double> resolved_constant(k, 0.0);
    std::vector<double> acc(total, 0.0);
    std::vector<uint8_t> touched_flag(total, 0);
    std::vector<uint32_t> touched;
    for (size_t idx = k; idx-- > 0;) {
        const PivotRow& pr = pivots_[idx];
        double constant = pr.constant;
        touched.clear();
        auto add = [&](uint32_t v, double c) {
            if (!touched_flag[v]) {
                touched_flag[v] = 1;
                touched.push_back(v);
            }
            acc[v] += c;
        };
        double largest = 0.0;
        for (const Term& t : pr.expr) {
            if (!is_pivot(t.var)) {
                add(t.var, t.coef);
                largest = std::max(largest, std::abs(t.coef));
                continue;
            }
            const size_t later = size_t(pivot_of_[t.var]);
            for (const Term& u : resolved[later]) {
                add(u.var, t.coef * u.coef);
                largest = std::max(largest, std::abs(t.coef * u.coef));
            }
            constant += t.coef * resolved_constant[later];
        }
        std::sort(touched.begin(), touched.end());
        Row& r = resolved[idx];
        r.reserve(touched.size());
        for (uint32_t v : touched) {
            const double c = acc[v];
            if (c != 0.0 && std::abs(c) > kCancellation * largest) r.push_back({v, c});
            acc[v] = 0.0;
            touched_flag[v] = 0;
        }
        resolved_constant[idx] = constant;
    }

    // Columns: free original variables ascending, then the auxiliaries (their indices are >= n, so the
    // column order is the variable order and every row of P comes out sorted).
    std::vector<int32_t> column_of(total, -1);
    for (uint32_t v = 0; v < total; ++v) {
        if (is_pivot(v)) continue;
        column_of[v] = int32_t(out.column_variable.size());
        out.column_variable.push_back(v);
        out.column_integer.push_back(integer_[v]);
    }
    out.variable_column.assign(column_of.begin(), column_of.begin() + std::ptrdiff_t(n_));

    const Eigen::Index m = Eigen::Index(out.column_variable.size());
    std::vector<int> row_start(n_ + 1, 0);
    for (size_t v = 0; v < n_; ++v)
        row_start[v + 1] = row_start[v] + (is_pivot(uint32_t(v)) ? int(resolved[size_t(pivot_of_[v])].size()) : 1);
    out.P.resize(Eigen::Index(n_), m);
    out.P.resizeNonZeros(Eigen::Index(row_start[n_]));
    std::copy(row_start.begin(), row_start.end(), out.P.outerIndexPtr());
    int* inner = out.P.innerIndexPtr();
    double* value = out.P.valuePtr();
    out.p0 = Eigen::VectorXd::Zero(Eigen::Index(n_));
    for (size_t v = 0; v < n_; ++v) {
        int pos = row_start[v];
        if (!is_pivot(uint32_t(v))) {
            inner[pos] = column_of[v];
            value[pos] = 1.0;
            continue;
        }
        const size_t idx = size_t(pivot_of_[v]);
        for (const Term& t : resolved[idx]) {
            inner[pos] = column_of[t.var];
            value[pos] = t.coef;
            ++pos;
        }
        out.p0[Eigen::Index(v)] = resolved_constant[idx];
        if (integer_[v]) out.eliminated_integers.push_back(uint32_t(v));
    }
    return out;
}

}  // namespace

ConstraintElimination eliminate_constraints(size_t n, const std::vector<LinearConstraint>& constraints,
                                            const std::vector<uint8_t>& is_integer, bool integral) {
    // Merge repeated variables, drop zero coefficients; count occurrences for the pivot tie-break.
    std::vector<Row> rows(constraints.size());
    std::vector<uint32_t> occurrences(n, 0);
    for (size_t c = 0; c < constraints.size(); ++c) {
        Row row;
        row.reserve(constraints[c].terms.size());
        for (const auto& [v, coef] : constraints[c].terms) row.push_back({v, coef});
        std::stable_sort(row.begin(), row.end(), [](const Term& a, const Term& b) { return a.var < b.var; });
        Row merged;
        for (const Term& t : row) {
            if (!merged.empty() && merged.back().var == t.var)
                merged.back().coef += t.coef;
            else
                merged.push_back(t);
        }
        merged.erase(std::remove_if(merged.begin(), merged.end(), [](const Term& t) { return t.coef == 0.0; }),
                     merged.end());
        for (const Term& t : merged) ++occurrences[t.var];
        rows[c] = std::move(merged);
    }
    // Sparsest rows first, ties in the given order.
    std::vector<uint32_t> order(constraints.size());
    std::iota(order.begin(), order.end(), 0u);
    std::stable_sort(order.begin(), order.end(),
                     [&](uint32_t a, uint32_t b) { return rows[a].size() < rows[b].size(); });

    Eliminator eliminator(n, is_integer, std::move(occurrences), integral);
    for (uint32_t c : order) eliminator.process(std::move(rows[c]), constraints[c].rhs, c);
    ConstraintElimination out = eliminator.finish();

    // The integrality argument of the header, checked: each eliminated integer is an integer combination of
    // integer columns plus an integer constant.
    if (integral) {
        for (uint32_t v : out.eliminated_integers) {
            bool ok = out.p0[v] == std::round(out.p0[v]);
            for (SparseMatrixRows::InnerIterator it(out.P, v); it; ++it)
                ok &= out.column_integer[size_t(it.col())] && it.value() == std::round(it.value());
            if (!ok)
                throw std::logic_error("solve_mixed_integer: internal error: eliminated integer variable " +
                                       std::to_string(v) + " is not an integer combination of free integers");
        }
    }
    return out;
}

}  // namespace mi_detail
}  // namespace rangequad
