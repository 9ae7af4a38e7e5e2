#pragma once
// Integer translation variables on the edges of a graph of charts, and their reduction (paper Sec. 6.2).
//
// Every edge e = (a, b) carries an admissible transition q_b = i^r_e q_a + t_e between the parametrizations of
// its two nodes (complex q = u + i v; i^r is a rotation by r quarter turns counter-clockwise; t_e a complex
// integer). Rotations are known; translations are unknown unless the edge is marked zero (spanning-tree
// edges). A cycle of edges whose transitions compose to the identity (the parametrization cycle condition,
// Eq. 4) constrains the translations linearly: going around a -> b -> c -> a,
//     i^(r_ca + r_bc) t_ab + i^r_ca t_bc + t_ca = 0
// (an edge traversed against its direction contributes its inverse, q_a = i^-r q_b - i^-r t).
// Cycles are the graph's 3-cycles (found here) plus any the caller adds (for instance the fan of edges
// around a regular vertex of a range image).
//
// Reduction:
//   Step I   zero-marked edges have t = 0;
//   Step II  a cycle with exactly one edge not yet zero makes it zero (repeated until nothing changes);
//   Step III a cycle with exactly two non-zero edges ties them, t_e = i^k t_f; each connected component of
//            these ties gets one representative variable (numbered in the order of their smallest edge
//            index; that edge has rotation_to_representative 0). A component whose ties close a loop
//            t_e = i^k t_e with i^k != 1 (around a singular configuration) is zero;
//   what remains are cycles with three or more representatives: returned as linear constraints over the
//   representatives, each with the terms of one representative combined (i^k + i^m can cancel), divided by
//   the gcd of its coefficients, rows that reduce to 0 = 0 dropped, rows equal up to a unit factor kept once.
//   Rewriting over representatives can leave a row with one representative (c T = 0 with c != 0, so T = 0)
//   or two with unit coefficients (a further tie); these are applied and the rows rewritten again until
//   nothing changes, so every returned row has three or more representatives, or two with a coefficient
//   that is not a unit (2 T1 + T2 = 0, rare).
//   A cycle whose rotations do not compose to the identity is skipped and counted.
// Step II runs as a breadth-first propagation from the zero edges that finds the 3-cycles around each newly
// zero edge by intersecting sorted neighbour lists, and step III enumerates them once more, applying those
// with two unknowns as ties a batch at a time: of the 3-cycles (tens of millions on real atlases) only the
// ones with three unknowns after step II are stored. About 1 s and 80 MB per million edges at ~40
// neighbours per node (tools/bench_translation_reduction.cpp).
// Deterministic and independent of the thread count (TBB inside).
#include <cstddef>
#include <cstdint>
#include <vector>

namespace rangequad {

struct TransitionEdge {
    uint32_t a = 0, b = 0;      // a != b; edges are distinct unordered pairs
    uint8_t rotation = 0;       // r in quarter turns, 0..3: q_b = i^r q_a + t
    bool zero_translation = false;
};

// One edge of a caller-given cycle, traversed forward (a -> b) or backward.
struct CycleStep {
    uint32_t edge = 0;
    bool forward = true;
};

struct TranslationReductionStats {
    size_t edges = 0;
    size_t variables_initial = 0;      // edges not marked zero (the paper's Fig. 6, before step I ... )
    size_t variables_after_step2 = 0;  // ... non-zero after step II
    size_t variables_after_step3 = 0;  // representatives after step III and the rewriting (= representatives)
    size_t three_cycles = 0;           // 3-cycles found in the graph
    size_t extra_cycles = 0;           // cycles given by the caller
    size_t cycles_rotation_inconsistent = 0;
    size_t ties = 0;                   // cycles applied as a tie t_e = i^k t_f (step III and the rewriting)
    size_t tie_components_zeroed = 0;  // tie components found zero by a loop t = i^k t, i^k != 1
    size_t variables_zeroed_by_constraints = 0;  // representatives zeroed by a row c T = 0
    size_t constraints_remaining = 0;  // rows in `constraints`
    double seconds = 0.0;
};

// A complex linear term: coefficient i^rotation (times sign, folded in: rotation 2 is -1) on representative
// variable `variable`. A row's terms are sorted by variable; a variable has one term, except where its
// coefficient is not a unit (two edges of one cycle with the same representative): coefficient a + b i is
// then written as |a| terms of rotation 0 (a > 0) or 2 and |b| terms of rotation 1 (b > 0) or 3.
struct TranslationTerm {
    uint32_t variable = 0;
    uint8_t rotation = 0;
};

struct TranslationReduction {
    // Per edge: -1 if its translation is zero, else the representative variable index in [0, representatives),
    // with t_e = i^rotation_to_representative[e] * T[representative[e]].
    std::vector<int32_t> representative;
    std::vector<uint8_t> rotation_to_representative;
    size_t representatives = 0;
    // Each: sum over terms of i^rotation T[variable] = 0.
    std::vector<std::vector<TranslationTerm>> constraints;
    TranslationReductionStats stats;
};

// node_count bounds the node ids. A caller cycle is a closed walk (an edge may appear more than once; its
// terms are combined). Throws std::invalid_argument on an edge with a == b, a node id out of range, a
// rotation above 3, a repeated edge, an empty caller cycle, or a cycle step naming a missing edge or not
// forming a closed walk, and on 2^29 edges or more.
TranslationReduction reduce_translations(size_t node_count, const std::vector<TransitionEdge>& edges,
                                         const std::vector<std::vector<CycleStep>>& extra_cycles = {});

}  // namespace rangequad
