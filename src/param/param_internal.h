#pragma once
// Pieces of the parametrization shared by its translation units (not part of the public interface).
#include <algorithm>
#include <array>
#include <complex>
#include <cstdint>
#include <vector>

#include <Eigen/SparseCore>

#include "rangequad/atlas/atlas.h"
#include "rangequad/field/atlas_field.h"
#include "rangequad/param/parametrization.h"
#include "rangequad/param/translation_reduction.h"

namespace rangequad::param_detail {

using Complex = std::complex<double>;

inline Complex i_power(int k) {
    switch (k & 3) {
        case 0: return {1.0, 0.0};
        case 1: return {0.0, 1.0};
        case 2: return {-1.0, 0.0};
        default: return {0.0, -1.0};
    }
}

// Triangle `other`'s entry in t's overlap list (sorted by other), or null.
inline const Overlap* find_overlap(const Atlas& atlas, uint32_t t, uint32_t other) {
    const Overlap* begin = atlas.overlaps.data() + atlas.overlap_offset[t];
    const Overlap* end = atlas.overlaps.data() + atlas.overlap_offset[t + 1];
    const Overlap* it = std::lower_bound(begin, end, other, [](const Overlap& o, uint32_t x) { return o.other < x; });
    return it != end && it->other == other ? it : nullptr;
}

// The graph the parametrization works on: active triangles and the edges of G_ov between them, with the
// parametric rotation of each edge (q_b = i^rotation q_a + t).
struct ParamGraph {
    std::vector<uint8_t> active;           // per atlas triangle
    std::vector<float> energy_weight;      // per atlas triangle: Eq. (9) over the active ones
    std::vector<uint8_t> pinned_singularity;  // per field image singularity: its corners are integers
    std::vector<TransitionEdge> edges;     // sorted by (a, b)
    std::vector<uint8_t> same_image;       // per edge
    std::vector<uint32_t> edge_offset;     // CSR over a: edges with first node a are [edge_offset[a], edge_offset[a+1])
    std::vector<uint32_t> incident_offset; // CSR over triangles: incident edge ids (either end)
    std::vector<uint32_t> incident;
    std::vector<uint32_t> component;       // per triangle: component id (of active triangles), or UINT32_MAX
    size_t component_count = 0;

    // Edge id of the unordered pair {a, b}, or -1.
    int64_t find_edge(uint32_t a, uint32_t b) const;
};

// One quadratic term w |sum_k coef_k z_{var_k} - target|^2 over complex variables.
struct Term {
    int count = 0;
    std::array<uint32_t, 7> var{};
    std::array<Complex, 7> coef{};
    Complex target{0.0, 0.0};
    double weight = 0.0;
    void add(uint32_t v, Complex c) {
        for (int k = 0; k < count; ++k)
            if (var[size_t(k)] == v) {
                coef[size_t(k)] += c;
                return;
            }
        var[size_t(count)] = v, coef[size_t(count)] = c, ++count;
    }
};

// Variables: complex unknowns 0 .. groups-1 are corner groups (corners of one image that are one vertex of
// the parametrization), groups .. groups+translations-1 the translation representatives.
struct VariableLayout {
    std::vector<uint32_t> corner_group;   // per atlas corner (3 t + c): group, or UINT32_MAX if inactive
    size_t groups = 0;
    size_t translations = 0;
    size_t complex_count() const { return groups + translations; }
};

// What a penalty term needs besides its variables: the barycentric coordinates of its point in both
// triangles, and its weight (0: no term).
struct PenaltyGeometry {
    std::array<double, 3> phi_a{}, phi_b{};
    double weight = 0.0;
};

// The terms of the energy: per triangle two gradient terms, per cross-image edge one penalty term.
struct EnergyTerms {
    const Atlas* atlas = nullptr;
    const AtlasField* field = nullptr;
    const ParamGraph* graph = nullptr;
    const VariableLayout* layout = nullptr;
    const TranslationReduction* reduction = nullptr;
    double quad_size = 1.0;
    double omega = 100.0;

    // Gradient term k (0: along u^T, 1: along v^T) of triangle t.
    Term gradient_term(uint32_t t, int k) const;
    // Penalty term of cross-image edge e (both overlap measurements averaged), from its geometry.
    PenaltyGeometry penalty_geometry(uint32_t e) const;
    Term penalty_term(uint32_t e, const PenaltyGeometry& geometry) const;
    Term penalty_term(uint32_t e) const { return penalty_term(e, penalty_geometry(e)); }
};

// Assembles the Hermitian form of all terms into the real system (A = 2 Re-expanded H, b = 2 Re-expanded
// beta) over 2 * complex_count real variables (u then v of each complex variable), and the constant sum of
// w |target|^2. Parallel over rows; deterministic.
void assemble_energy(const EnergyTerms& terms, Eigen::SparseMatrix<double>& A, Eigen::VectorXd& b, double& constant);

// MIQ's local stiffening (Bommes et al. 2009, Sec. 6): adds extra_weight[t] (per atlas triangle, >= 0)
// times triangle t's gradient terms to the assembled system, so a re-solve distorts those triangles less.
void add_gradient_stiffness(const EnergyTerms& terms, const std::vector<double>& extra_weight, Eigen::SparseMatrix<double>& A,
                            Eigen::VectorXd& b, double& constant);

// Per atlas triangle: the relative error of its parametric gradients against their targets,
// sqrt((|grad u - u^T / H|^2 + |grad v - v^T / H|^2) / 2) * H (0 where the map follows the field exactly,
// 1 for a collapsed triangle, about 1.4 for one mirrored across the field); 0 for inactive triangles.
std::vector<double> gradient_error(const EnergyTerms& terms, const Eigen::VectorXd& x, size_t triangle_count);

// Quality figures of a finished parametrization (fills the quality fields of stats).
void measure_quality(const Atlas& atlas, const AtlasField& field, const Parametrization& param, ParamStats& stats);

}  // namespace rangequad::param_detail
