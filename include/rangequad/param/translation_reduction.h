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
//            these ties gets one representative variable (breadth-first from the smallest edge index);
//   what remains are cycles with three or more representatives: returned as linear constraints over the
//   representatives (with the gcd-free integer coefficients +-1, +-i), each cycle once, rows that reduce to
//   0 = 0 dropped. A cycle whose rotations do not compose to the identity is skipped and counted.
// Deterministic and independent of the thread count.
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
    size_t variables_after_step3 = 0;  // representatives after step III
    size_t three_cycles = 0;           // 3-cycles found in the graph
    size_t extra_cycles = 0;           // cycles given by the caller
    size_t cycles_rotation_inconsistent = 0;
    size_t constraints_remaining = 0;  // rows in `constraints`
    double seconds = 0.0;
};

// A complex linear term: coefficient i^rotation (times sign, folded in: rotation 2 is -1) on representative
// variable `variable`.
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

// node_count bounds the node ids. Throws std::invalid_argument on an edge with a == b, a node id out of
// range, a repeated edge, or a cycle step naming a missing edge or not forming a closed walk.
TranslationReduction reduce_translations(size_t node_count, const std::vector<TransitionEdge>& edges,
                                         const std::vector<std::vector<CycleStep>>& extra_cycles = {});

}  // namespace rangequad
