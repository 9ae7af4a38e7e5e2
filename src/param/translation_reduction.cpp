// Integer translation reduction on the overlap graph (paper Sec. 6.2, cycle condition Eq. 4).
//
// Layout of the work, chosen for atlases of ~15M edges whose 3-cycles number tens of millions:
//  - a sorted CSR adjacency (neighbour, edge) per node: the 3-cycles through an edge (a, b) are the common
//    neighbours of a and b, found by merging two sorted lists, so no 3-cycle is ever stored just to be found;
//  - step II is a breadth-first propagation in rounds: each round visits, in parallel, the 3-cycles and
//    caller cycles through the edges zeroed by the round before. The zero set it reaches is the unique
//    closure of the rule, so the result does not depend on the order (or the thread count);
//  - one enumeration of every 3-cycle a < b < c (node chunks in parallel, consumed in node order) applies
//    the cycles with two non-zero edges as ties as they come and keeps those with three (rows);
//  - ties go into a union-find whose links carry quarter turns (t_x = i^rot t_parent); rows are rewritten
//    over its roots as Gaussian-integer combinations until no row yields a zero or a tie any more.
#include "rangequad/param/translation_reduction.h"

#include <algorithm>
#include <array>
#include <atomic>
#include <chrono>
#include <cstdlib>
#include <memory>
#include <stdexcept>
#include <string>
#include <unordered_set>

#include <tbb/enumerable_thread_specific.h>
#include <tbb/parallel_for.h>

namespace rangequad {
namespace {

double seconds_since(std::chrono::steady_clock::time_point t) {
    return std::chrono::duration<double>(std::chrono::steady_clock::now() - t).count();
}

[[noreturn]] void fail(const std::string& what) { throw std::invalid_argument("reduce_translations: " + what); }

// ---- Gaussian integers: the coefficients of a cycle equation once its terms are combined ----

struct Gaussian {
    int64_t re = 0, im = 0;
    bool is_zero() const { return re == 0 && im == 0; }
    bool is_unit() const { return std::abs(re) + std::abs(im) == 1; }
    bool operator==(const Gaussian& o) const { return re == o.re && im == o.im; }
};

Gaussian power_of_i(int k) {
    switch (k & 3) {
        case 0: return {1, 0};
        case 1: return {0, 1};
        case 2: return {-1, 0};
        default: return {0, -1};
    }
}
Gaussian operator*(const Gaussian& x, const Gaussian& y) {
    return {x.re * y.re - x.im * y.im, x.re * y.im + x.im * y.re};
}
Gaussian operator+(const Gaussian& x, const Gaussian& y) { return {x.re + y.re, x.im + y.im}; }
Gaussian operator-(const Gaussian& x, const Gaussian& y) { return {x.re - y.re, x.im - y.im}; }
int64_t norm(const Gaussian& x) { return x.re * x.re + x.im * x.im; }

// The exponent k of a unit i^k.
int unit_rotation(const Gaussian& u) { return u.re == 1 ? 0 : u.im == 1 ? 1 : u.re == -1 ? 2 : 3; }

// Nearest integer to p / n, n > 0.
int64_t divide_rounded(int64_t p, int64_t n) {
    const int64_t twice = 2 * p + n, den = 2 * n;
    return twice >= 0 ? twice / den : -((-twice + den - 1) / den);
}

// x = q y + remainder with the quotient rounded, so |remainder| < |y| (Euclid's algorithm in Z[i]).
Gaussian remainder(const Gaussian& x, const Gaussian& y) {
    const int64_t n = norm(y);
    const Gaussian num = x * Gaussian{y.re, -y.im};
    return x - Gaussian{divide_rounded(num.re, n), divide_rounded(num.im, n)} * y;
}

Gaussian gcd(Gaussian x, Gaussian y) {
    while (!y.is_zero()) {
        const Gaussian r = remainder(x, y);
        x = y;
        y = r;
    }
    return x;
}

Gaussian divide_exact(const Gaussian& x, const Gaussian& y) {
    const int64_t n = norm(y);
    const Gaussian num = x * Gaussian{y.re, -y.im};
    return {num.re / n, num.im / n};
}

// The unit u that brings a non-zero g to its canonical associate u g (re > 0, im >= 0).
Gaussian canonical_unit(const Gaussian& g) {
    for (int k = 0; k < 4; ++k) {
        const Gaussian a = power_of_i(k) * g;
        if (a.re > 0 && a.im >= 0) return power_of_i(k);
    }
    return {1, 0};  // unreachable for g != 0
}

// ---- rows: sum of coefficient * t[variable] = 0 ----

struct RowTerm {
    uint32_t variable = 0;
    int32_t re = 0, im = 0;
    Gaussian coefficient() const { return {re, im}; }
    bool operator==(const RowTerm& o) const { return variable == o.variable && re == o.re && im == o.im; }
};

// Sorts by variable, combines the terms of a variable, drops those that cancel, divides by the gcd of the
// coefficients and multiplies by the unit that makes the first coefficient canonical. Equal results mean
// equivalent rows (over Z[i], which has no zero divisors, c * row = 0 iff row = 0).
void canonicalize(std::vector<RowTerm>& row) {
    std::sort(row.begin(), row.end(), [](const RowTerm& x, const RowTerm& y) { return x.variable < y.variable; });
    std::vector<std::pair<uint32_t, Gaussian>> combined;
    combined.reserve(row.size());
    for (const RowTerm& t : row) {
        if (!combined.empty() && combined.back().first == t.variable)
            combined.back().second = combined.back().second + t.coefficient();
        else
            combined.emplace_back(t.variable, t.coefficient());
    }
    row.clear();
    Gaussian g;
    for (const auto& [v, c] : combined)
        if (!c.is_zero()) g = gcd(g, c);
    if (g.is_zero()) return;
    Gaussian scale;
    bool first = true;
    for (const auto& [v, c] : combined) {
        if (c.is_zero()) continue;
        Gaussian q = divide_exact(c, g);
        if (first) scale = canonical_unit(q), first = false;
        q = q * scale;
        row.push_back({v, int32_t(q.re), int32_t(q.im)});
    }
}

// Rows stored back to back, with a set that recognises a row already stored. The set's functors point at
// the heap-held storage, so a RowStore can be moved.
class RowStore {
public:
    RowStore() : data_(std::make_unique<Data>()), set_(64, Hash{data_.get()}, Equal{data_.get()}) {}
    size_t size() const { return data_->offset.size() - 1; }
    const RowTerm* begin(size_t r) const { return data_->begin(r); }
    const RowTerm* end(size_t r) const { return data_->end(r); }
    // Adds a canonical row unless an equal one is stored; returns whether it was added.
    bool insert(const std::vector<RowTerm>& row) {
        Data& d = *data_;
        d.terms.insert(d.terms.end(), row.begin(), row.end());
        d.offset.push_back(d.terms.size());
        if (set_.insert(uint32_t(size() - 1)).second) return true;
        d.offset.pop_back();
        d.terms.resize(d.offset.back());
        return false;
    }

private:
    struct Data {
        std::vector<RowTerm> terms;
        std::vector<size_t> offset{0};
        const RowTerm* begin(size_t r) const { return terms.data() + offset[r]; }
        const RowTerm* end(size_t r) const { return terms.data() + offset[r + 1]; }
    };
    struct Hash {
        const Data* d;
        size_t operator()(uint32_t r) const {
            uint64_t h = 1469598103934665603ull;
            for (const RowTerm* t = d->begin(r); t != d->end(r); ++t)
                for (uint64_t x : {uint64_t(t->variable), uint64_t(uint32_t(t->re)), uint64_t(uint32_t(t->im))})
                    h = (h ^ x) * 1099511628211ull;
            return size_t(h);
        }
    };
    struct Equal {
        const Data* d;
        bool operator()(uint32_t x, uint32_t y) const { return std::equal(d->begin(x), d->end(x), d->begin(y), d->end(y)); }
    };
    std::unique_ptr<Data> data_;
    std::unordered_set<uint32_t, Hash, Equal> set_;
};

// ---- cycle composition ----

// One step of a closed walk: an edge, traversed forward (a -> b) or backward, and the edge's rotation.
struct Step {
    uint32_t edge;
    bool forward;
    int rotation;
    int walk_rotation() const { return forward ? rotation : -rotation; }
    Step reversed() const { return {edge, !forward, rotation}; }
};

// For a closed walk, the exponent k_j of each step's translation in the cycle equation sum_j i^k_j t_j = 0
// (Eq. 4 applied along the walk: a step's translation is carried through the rotations of the steps after
// it; a backward step contributes its inverse's translation -i^-r t). Returns the total rotation mod 4.
template <class StepAt>
int compose_cycle(size_t n, StepAt step_at, uint8_t* exponent) {
    int suffix = 0;
    for (size_t j = n; j-- > 0;) {
        const Step s = step_at(j);
        exponent[j] = uint8_t((s.forward ? suffix : suffix + 2 - s.rotation) & 3);
        suffix += s.walk_rotation();
    }
    return suffix & 3;
}

// ---- the graph ----

constexpr uint32_t kEdgeBits = 29;
constexpr uint32_t kEdgeMask = (uint32_t(1) << kEdgeBits) - 1;

// An entry of a node's neighbour list: the neighbour and the step to it (edge, direction, rotation), packed
// so the 3-cycle tests never read the edge array.
struct Neighbour {
    uint32_t node;
    uint32_t packed;  // edge | forward << 29 | rotation << 30
    uint32_t edge() const { return packed & kEdgeMask; }
    Step step() const { return {edge(), ((packed >> kEdgeBits) & 1) != 0, int(packed >> 30)}; }
};

struct Adjacency {
    std::vector<size_t> offset;      // node_count + 1
    std::vector<size_t> upper;       // per node, the first entry with a larger neighbour
    std::vector<Neighbour> list;     // each node's neighbours, ascending
    const Neighbour* begin(uint32_t n) const { return list.data() + offset[n]; }
    const Neighbour* end(uint32_t n) const { return list.data() + offset[n + 1]; }
    const Neighbour* upper_begin(uint32_t n) const { return list.data() + upper[n]; }
};

Adjacency build_adjacency(size_t node_count, const std::vector<TransitionEdge>& edges) {
    Adjacency g;
    g.offset.assign(node_count + 1, 0);
    for (const TransitionEdge& e : edges) ++g.offset[e.a + 1], ++g.offset[e.b + 1];
    for (size_t n = 0; n < node_count; ++n) g.offset[n + 1] += g.offset[n];
    g.list.resize(g.offset[node_count]);
    std::vector<size_t> cursor(g.offset.begin(), g.offset.end() - 1);
    for (uint32_t e = 0; e < edges.size(); ++e) {
        const uint32_t rotation = uint32_t(edges[e].rotation) << 30;
        g.list[cursor[edges[e].a]++] = {edges[e].b, e | (uint32_t(1) << kEdgeBits) | rotation};
        g.list[cursor[edges[e].b]++] = {edges[e].a, e | rotation};
    }
    cursor = {};
    g.upper.resize(node_count);
    tbb::parallel_for(tbb::blocked_range<size_t>(0, node_count, 1024), [&](const tbb::blocked_range<size_t>& range) {
        for (size_t n = range.begin(); n != range.end(); ++n) {
            auto* b = g.list.data() + g.offset[n];
            auto* e = g.list.data() + g.offset[n + 1];
            std::sort(b, e, [](const Neighbour& x, const Neighbour& y) { return x.node < y.node || (x.node == y.node && x.edge() < y.edge()); });
            g.upper[n] = size_t(std::upper_bound(b, e, uint32_t(n), [](uint32_t v, const Neighbour& x) { return v < x.node; }) - g.list.data());
        }
    });
    for (size_t n = 0; n < node_count; ++n)
        for (size_t k = g.offset[n] + 1; k < g.offset[n + 1]; ++k)
            if (g.list[k].node == g.list[k - 1].node)
                fail("edges " + std::to_string(g.list[k - 1].edge()) + " and " + std::to_string(g.list[k].edge()) +
                     " repeat the pair (" + std::to_string(n) + ", " + std::to_string(g.list[k].node) + ")");
    return g;
}

// Calls f(c, entry a -> c, entry b -> c) for every common neighbour c of the sorted lists of a and b.
template <class F>
void for_common(const Neighbour* x, const Neighbour* x_end, const Neighbour* y, const Neighbour* y_end, F&& f) {
    while (x != x_end && y != y_end) {
        const uint32_t xn = x->node, yn = y->node;
        if (xn == yn) f(xn, *x, *y);
        x += xn <= yn;  // advances without a data-dependent branch: the lists interleave at random
        y += yn <= xn;
    }
}

// The steps of the 3-cycle a -> b -> c -> a from the entries a -> b, b -> c and a -> c.
std::array<Step, 3> triangle_steps(const Neighbour& ab, const Neighbour& bc, const Neighbour& ac) {
    return {ab.step(), bc.step(), ac.step().reversed()};
}
int triangle_rotation(const std::array<Step, 3>& s) {
    return (s[0].walk_rotation() + s[1].walk_rotation() + s[2].walk_rotation()) & 3;
}

// Per-edge zero flags, one bit each (they are read at random, so the smaller the better). Setting is atomic
// and reports whether this call set the bit.
class ZeroBits {
public:
    explicit ZeroBits(size_t n) : words_((n + 63) / 64), bits_(new std::atomic<uint64_t>[words_]) {
        for (size_t w = 0; w < words_; ++w) bits_[w].store(0, std::memory_order_relaxed);
    }
    bool test(uint32_t e) const { return (bits_[e >> 6].load(std::memory_order_relaxed) >> (e & 63)) & 1; }
    bool set(uint32_t e) {
        const uint64_t m = uint64_t(1) << (e & 63);
        return !(bits_[e >> 6].fetch_or(m, std::memory_order_relaxed) & m);
    }

private:
    size_t words_;
    std::unique_ptr<std::atomic<uint64_t>[]> bits_;
};

// Caller cycles that compose to the identity, each as combined terms over distinct edges (coefficients
// that cancel are dropped), and per edge the cycles holding it.
struct CallerCycles {
    std::vector<RowTerm> terms;
    std::vector<size_t> offset{0};
    std::vector<uint32_t> by_edge_offset, by_edge;
    size_t count() const { return offset.size() - 1; }
};

CallerCycles prepare_caller_cycles(const std::vector<TransitionEdge>& edges,
                                   const std::vector<std::vector<CycleStep>>& cycles, size_t& inconsistent) {
    CallerCycles out;
    std::vector<uint8_t> exponent;
    std::vector<RowTerm> row;
    for (size_t c = 0; c < cycles.size(); ++c) {
        const auto& steps = cycles[c];
        auto name = [c] { return "extra cycle " + std::to_string(c); };
        if (steps.empty()) fail(name() + " is empty");
        for (size_t j = 0; j < steps.size(); ++j)
            if (steps[j].edge >= edges.size())
                fail(name() + ", step " + std::to_string(j) + ": edge " + std::to_string(steps[j].edge) + " does not exist (" +
                     std::to_string(edges.size()) + " edges)");
        for (size_t j = 0; j < steps.size(); ++j) {
            const CycleStep &s = steps[j], &t = steps[(j + 1) % steps.size()];
            const uint32_t arrive = s.forward ? edges[s.edge].b : edges[s.edge].a;
            const uint32_t leave = t.forward ? edges[t.edge].a : edges[t.edge].b;
            if (arrive != leave)
                fail(name() + " is not a closed walk: step " + std::to_string(j) + " ends at node " + std::to_string(arrive) +
                     ", the next starts at node " + std::to_string(leave));
        }
        exponent.resize(steps.size());
        const int total = compose_cycle(
            steps.size(), [&](size_t j) { return Step{steps[j].edge, steps[j].forward, edges[steps[j].edge].rotation}; },
            exponent.data());
        if (total != 0) {
            ++inconsistent;
            continue;
        }
        row.clear();
        for (size_t j = 0; j < steps.size(); ++j) {
            const Gaussian u = power_of_i(exponent[j]);
            row.push_back({steps[j].edge, int32_t(u.re), int32_t(u.im)});
        }
        canonicalize(row);
        if (row.empty()) continue;  // a walk that retraces itself: no constraint
        out.terms.insert(out.terms.end(), row.begin(), row.end());
        out.offset.push_back(out.terms.size());
    }
    out.by_edge_offset.assign(edges.size() + 1, 0);
    for (const RowTerm& t : out.terms) ++out.by_edge_offset[t.variable + 1];
    for (size_t e = 0; e < edges.size(); ++e) out.by_edge_offset[e + 1] += out.by_edge_offset[e];
    out.by_edge.resize(out.terms.size());
    std::vector<uint32_t> cursor(out.by_edge_offset.begin(), out.by_edge_offset.end() - 1);
    for (size_t c = 0; c < out.count(); ++c)
        for (size_t k = out.offset[c]; k < out.offset[c + 1]; ++k) out.by_edge[cursor[out.terms[k].variable]++] = uint32_t(c);
    return out;
}

// ---- step II ----

ZeroBits propagate_zeros(const std::vector<TransitionEdge>& edges, const Adjacency& g, const CallerCycles& caller) {
    const size_t ne = edges.size();
    ZeroBits zero(ne);
    std::vector<uint32_t> frontier;
    for (uint32_t e = 0; e < ne; ++e)
        if (edges[e].zero_translation) zero.set(e), frontier.push_back(e);
    // Only the thread that sets an edge's bit reports it, so each edge enters one frontier once. Zeros seen
    // early from the same round are true facts too; a cycle whose last two zeros arrive in the same round is
    // seen again when the later one's round is processed.
    auto make_zero = [&](uint32_t e, std::vector<uint32_t>& found) {
        if (zero.set(e)) found.push_back(e);
    };
    tbb::enumerable_thread_specific<std::vector<uint32_t>> found_local;
    while (!frontier.empty()) {
        tbb::parallel_for(tbb::blocked_range<size_t>(0, frontier.size(), 64), [&](const tbb::blocked_range<size_t>& range) {
            auto& found = found_local.local();
            for (size_t i = range.begin(); i != range.end(); ++i) {
                const uint32_t e = frontier[i], a = edges[e].a, b = edges[e].b;
                const Step ab{e, true, edges[e].rotation};
                for_common(g.begin(a), g.end(a), g.begin(b), g.end(b), [&](uint32_t, const Neighbour& ac, const Neighbour& bc) {
                    const bool zac = zero.test(ac.edge()), zbc = zero.test(bc.edge());
                    if (zac == zbc) return;  // nothing to learn (both zero) or two unknowns left
                    if ((ab.walk_rotation() + bc.step().walk_rotation() - ac.step().walk_rotation()) & 3) return;
                    make_zero(zac ? bc.edge() : ac.edge(), found);
                });
                for (uint32_t k = caller.by_edge_offset[e]; k < caller.by_edge_offset[e + 1]; ++k) {
                    const uint32_t c = caller.by_edge[k];
                    uint32_t nonzero = 0, last = 0;
                    for (size_t t = caller.offset[c]; t < caller.offset[c + 1] && nonzero < 2; ++t)
                        if (!zero.test(caller.terms[t].variable)) ++nonzero, last = caller.terms[t].variable;
                    if (nonzero == 1) make_zero(last, found);
                }
            }
        });
        frontier.clear();
        for (auto& found : found_local) {
            frontier.insert(frontier.end(), found.begin(), found.end());
            found.clear();
        }
        std::sort(frontier.begin(), frontier.end());
    }
    return zero;
}

// ---- step III ----

// Union-find over edge variables whose links carry a rotation: t_x = i^rot[x] t_parent[x]. A root may be
// known zero, which makes its whole component zero.
class RotationUnionFind {
public:
    RotationUnionFind(size_t n, const ZeroBits& zero) : parent_(n), rot_(n, 0), rank_(n, 0), zero_(n) {
        for (uint32_t e = 0; e < n; ++e) parent_[e] = e, zero_[e] = zero.test(e);
    }
    // The root of x and k with t_x = i^k t_root; relinks the path straight to the root.
    std::pair<uint32_t, int> find(uint32_t x) {
        uint32_t root = x;
        int total = 0;
        while (parent_[root] != root) total += rot_[root], root = parent_[root];
        int remaining = total;  // rotation from y to the root
        for (uint32_t y = x; y != root && parent_[y] != root;) {
            const uint32_t next = parent_[y];
            const int own = rot_[y];
            parent_[y] = root;
            rot_[y] = uint8_t(remaining & 3);
            remaining -= own;
            y = next;
        }
        return {root, total & 3};
    }
    bool zero(uint32_t root) const { return zero_[root] != 0; }
    // Marks root's component zero; returns whether it was not already.
    bool make_zero(uint32_t root) {
        if (zero_[root]) return false;
        zero_[root] = 1;
        return true;
    }
    // Records t_e = i^k t_f. Returns true when this closes a loop t = i^k' t with k' != 0 in a component not
    // yet zero (which makes it zero).
    bool tie(uint32_t e, uint32_t f, int k) {
        const auto [re, ke] = find(e);
        const auto [rf, kf] = find(f);
        const int d = (k + kf - ke) & 3;  // t_re = i^d t_rf
        if (re == rf) return d != 0 && make_zero(re);
        if (rank_[re] < rank_[rf]) {
            parent_[re] = rf, rot_[re] = uint8_t(d);
            zero_[rf] |= zero_[re];
        } else {
            parent_[rf] = re, rot_[rf] = uint8_t((4 - d) & 3);
            zero_[re] |= zero_[rf];
            if (rank_[re] == rank_[rf]) ++rank_[re];
        }
        return false;
    }

private:
    std::vector<uint32_t> parent_;
    std::vector<uint8_t> rot_, rank_, zero_;
};

// A 3-cycle with two non-zero edges (t_e = i^k t_f) or three (a row of unit coefficients).
struct Tie {
    uint32_t e, f;
    uint8_t k;
};
struct TriangleRow {
    std::array<uint32_t, 3> edge;
    std::array<uint8_t, 3> exponent;
};

struct TriangleScan {
    size_t triangles = 0, inconsistent = 0;
    std::vector<Tie> ties;
    std::vector<TriangleRow> rows;
};

// Every 3-cycle a < b < c once: for each edge (a, b) with a < b, the common neighbours above b. Node chunks
// of about equal merge work (fixed by the graph alone) are scanned in parallel a batch at a time, and
// consume() gets each chunk's result in node order, so what it sees is independent of the thread count and
// only one batch of ties is held at once.
template <class Consume>
void scan_triangles(const Adjacency& g, const ZeroBits& zero, Consume&& consume) {
    const size_t nn = g.upper.size();
    std::vector<size_t> chunk_begin{0};
    size_t work = 0;
    for (size_t n = 0; n < nn; ++n) {
        const size_t up = g.offset[n + 1] - g.upper[n];
        work += up * (up + 8);
        if (work > (size_t(1) << 16)) chunk_begin.push_back(n + 1), work = 0;
    }
    if (chunk_begin.back() != nn) chunk_begin.push_back(nn);
    const size_t chunks = chunk_begin.size() - 1, batch = 256;
    std::vector<TriangleScan> part(std::min(chunks, batch));
    for (size_t first = 0; first < chunks; first += batch) {
        const size_t count = std::min(batch, chunks - first);
        tbb::parallel_for(size_t(0), count, [&](size_t k) {
            TriangleScan& out = part[k];
            uint8_t exponent[3];
            for (size_t an = chunk_begin[first + k]; an < chunk_begin[first + k + 1]; ++an) {
                const uint32_t a = uint32_t(an);
                for (const Neighbour* nb = g.upper_begin(a); nb != g.end(a); ++nb) {
                    const uint32_t b = nb->node;
                    for_common(nb + 1, g.end(a), g.upper_begin(b), g.end(b), [&](uint32_t, const Neighbour& ac, const Neighbour& bc) {
                        ++out.triangles;
                        const std::array<Step, 3> s = triangle_steps(*nb, bc, ac);
                        if (triangle_rotation(s) != 0) {
                            ++out.inconsistent;
                            return;
                        }
                        const std::array<uint32_t, 3> e{s[0].edge, s[1].edge, s[2].edge};
                        const std::array<bool, 3> z{zero.test(e[0]), zero.test(e[1]), zero.test(e[2])};
                        const int nonzero = !z[0] + !z[1] + !z[2];
                        if (nonzero == 0) return;
                        compose_cycle(3, [&](size_t j) { return s[j]; }, exponent);
                        if (nonzero == 2) {
                            const int x = z[0] ? 1 : 0, y = z[2] ? 1 : 2;  // the two unknowns
                            // i^p t_x + i^q t_y = 0  ->  t_x = i^(2 + q - p) t_y
                            out.ties.push_back({e[size_t(x)], e[size_t(y)], uint8_t((2 + exponent[y] - exponent[x]) & 3)});
                            return;
                        }
                        // Three unknowns; one cannot happen after step II, but a row handles it all the same.
                        out.rows.push_back({e, {exponent[0], exponent[1], exponent[2]}});
                    });
                }
            }
        });
        for (size_t k = 0; k < count; ++k) {
            consume(part[k]);
            part[k].triangles = part[k].inconsistent = 0;
            part[k].ties.clear();
            part[k].rows.clear();
        }
    }
}

void validate_edges(size_t node_count, const std::vector<TransitionEdge>& edges) {
    if (edges.size() > kEdgeMask) fail(std::to_string(edges.size()) + " edges (at most 2^29 - 1)");
    if (node_count > (size_t(1) << 32)) fail("node_count " + std::to_string(node_count) + " (at most 2^32)");
    for (size_t e = 0; e < edges.size(); ++e) {
        const TransitionEdge& x = edges[e];
        auto name = [&] { return "edge " + std::to_string(e) + " (" + std::to_string(x.a) + ", " + std::to_string(x.b) + ")"; };
        if (x.a == x.b) fail(name() + " joins a node to itself");
        if (x.a >= node_count || x.b >= node_count) fail(name() + ": node id out of range (node_count " + std::to_string(node_count) + ")");
        if (x.rotation > 3) fail(name() + ": rotation " + std::to_string(int(x.rotation)) + " (0..3)");
    }
}

}  // namespace

TranslationReduction reduce_translations(size_t node_count, const std::vector<TransitionEdge>& edges,
                                         const std::vector<std::vector<CycleStep>>& extra_cycles) {
    const auto t0 = std::chrono::steady_clock::now();
    validate_edges(node_count, edges);
    const size_t ne = edges.size();
    TranslationReduction out;
    TranslationReductionStats& st = out.stats;
    st.edges = ne;
    st.extra_cycles = extra_cycles.size();
    for (const TransitionEdge& e : edges) st.variables_initial += !e.zero_translation;

    const Adjacency graph = build_adjacency(node_count, edges);
    const CallerCycles caller = prepare_caller_cycles(edges, extra_cycles, st.cycles_rotation_inconsistent);

    // Steps I and II.
    const ZeroBits zero = propagate_zeros(edges, graph, caller);
    for (uint32_t e = 0; e < ne; ++e) st.variables_after_step2 += !zero.test(e);

    // Step III: the ties of the 3-cycles with two unknowns, applied as they are found; the rows kept.
    RotationUnionFind variables(ne, zero);
    std::vector<TriangleRow> triangle_rows;
    scan_triangles(graph, zero, [&](const TriangleScan& part) {
        st.three_cycles += part.triangles;
        st.cycles_rotation_inconsistent += part.inconsistent;
        for (const Tie& t : part.ties) st.tie_components_zeroed += variables.tie(t.e, t.f, t.k);
        st.ties += part.ties.size();
        triangle_rows.insert(triangle_rows.end(), part.rows.begin(), part.rows.end());
    });

    // The rows left (3-cycles with three unknowns, caller cycles with two or more), rewritten over the roots
    // until no row yields a zero or a tie: each pass reads the previous pass's distinct rows.
    std::vector<RowTerm> row;
    RowStore rows;
    bool changed = false;
    auto to_roots = [&](std::vector<RowTerm>& r) {
        size_t kept = 0;
        for (const RowTerm& t : r) {
            const auto [root, k] = variables.find(t.variable);
            if (variables.zero(root)) continue;
            const Gaussian c = t.coefficient() * power_of_i(k);
            r[kept++] = {root, int32_t(c.re), int32_t(c.im)};
        }
        r.resize(kept);
    };
    auto is_tie = [&] { return row.size() == 2 && row[0].coefficient().is_unit() && row[1].coefficient().is_unit(); };
    auto apply = [&](RowStore& into) {
        to_roots(row);
        // Two unknowns with unit coefficients are a tie, also when both have the same root: then the tie is a
        // loop that either agrees or makes the component zero (counted as such).
        if (!is_tie()) canonicalize(row);
        if (row.empty()) return;
        if (is_tie()) {
            const int x = unit_rotation(row[0].coefficient()), y = unit_rotation(row[1].coefficient());
            st.tie_components_zeroed += variables.tie(row[0].variable, row[1].variable, (2 + y - x) & 3);  // as in the scan
            ++st.ties;
            changed = true;
        } else if (row.size() == 1) {  // c T = 0 with c != 0
            st.variables_zeroed_by_constraints += variables.make_zero(row[0].variable);
            changed = true;
        } else {
            into.insert(row);
        }
    };
    for (const TriangleRow& t : triangle_rows) {
        row.clear();
        for (int s = 0; s < 3; ++s) {
            const Gaussian u = power_of_i(t.exponent[s]);
            row.push_back({t.edge[s], int32_t(u.re), int32_t(u.im)});
        }
        apply(rows);
    }
    triangle_rows = std::vector<TriangleRow>();
    for (size_t c = 0; c < caller.count(); ++c) {
        row.assign(caller.terms.begin() + caller.offset[c], caller.terms.begin() + caller.offset[c + 1]);
        apply(rows);
    }
    while (changed) {
        changed = false;
        RowStore next;
        for (size_t r = 0; r < rows.size(); ++r) {
            row.assign(rows.begin(r), rows.end(r));
            apply(next);
        }
        rows = std::move(next);
    }

    // Representatives numbered by their components' smallest edge; that edge gets rotation 0.
    out.representative.assign(ne, -1);
    out.rotation_to_representative.assign(ne, 0);
    std::vector<int32_t> index_of_root(ne, -1);
    std::vector<uint8_t> root_offset(ne, 0);  // t_root = i^root_offset T_representative
    for (uint32_t e = 0; e < ne; ++e) {
        const auto [root, k] = variables.find(e);
        if (variables.zero(root)) continue;
        if (index_of_root[root] < 0) {
            index_of_root[root] = int32_t(out.representatives++);
            root_offset[root] = uint8_t((4 - k) & 3);
        }
        out.representative[e] = index_of_root[root];
        out.rotation_to_representative[e] = uint8_t((k + root_offset[root]) & 3);
    }
    st.variables_after_step3 = out.representatives;

    RowStore final_rows;
    for (size_t r = 0; r < rows.size(); ++r) {
        row.clear();
        for (const RowTerm* t = rows.begin(r); t != rows.end(r); ++t) {
            const auto [root, k] = variables.find(t->variable);
            const Gaussian c = t->coefficient() * power_of_i(k + root_offset[root]);
            row.push_back({uint32_t(index_of_root[root]), int32_t(c.re), int32_t(c.im)});
        }
        canonicalize(row);
        if (!final_rows.insert(row)) continue;
        auto& terms = out.constraints.emplace_back();
        for (const RowTerm& t : row) {
            for (int32_t n = 0; n < std::abs(t.re); ++n) terms.push_back({t.variable, uint8_t(t.re > 0 ? 0 : 2)});
            for (int32_t n = 0; n < std::abs(t.im); ++n) terms.push_back({t.variable, uint8_t(t.im > 0 ? 1 : 3)});
        }
    }
    st.constraints_remaining = out.constraints.size();
    st.seconds = seconds_since(t0);
    return out;
}

}  // namespace rangequad
