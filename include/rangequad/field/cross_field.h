#pragma once
// Smooth 4-direction (cross) fields on a graph of small planar elements: the smoothness energy of Bommes et
// al. 2009, written in the complex representation of 4-RoSy fields (z = exp(4 i theta) in a local frame per
// node, compared across an edge through the rotation that carries one node's tangent plane onto the
// other's), solved with Eigen's sparse solvers. The paper (Sec. 7) uses the overlap graph of the range
// images in place of a mesh's face adjacency; any graph works.
#include <array>
#include <cstdint>
#include <limits>
#include <vector>

#include "rangequad/core/geometry.h"

namespace rangequad {

struct FieldGraph {
    std::vector<Vec3> normal;    // per node: unit normal of its tangent plane
    std::vector<double> area;    // per node: its weight in the alignment terms
    std::vector<std::array<uint32_t, 2>> edges;
    std::vector<double> edge_weight;  // per edge, > 0
    // Optional alignment per node (empty vectors: none): a tangent direction, and its weight: 0 none,
    // finite: soft (a penalty), infinity: hard (the node's field is fixed to this direction).
    std::vector<Vec3> align_direction;
    std::vector<double> align_weight;

    static constexpr double hard = std::numeric_limits<double>::infinity();
};

enum class CrossFieldSolver {
    Automatic,       // CHOLMOD's supernodal Cholesky where the build has it, else SimplicialLdlt
    SimplicialLdlt,  // Eigen's SimplicialLDLT with AMD ordering (always available)
    Cholmod,         // CHOLMOD supernodal LLT (its own AMD / METIS ordering); InputError if not built in
};

enum class CrossFieldMethod {
    Automatic,   // Direct below multilevel_threshold free nodes, Multilevel from there on
    Direct,      // one sparse factorization of the whole system: exact, but its fill-in explodes on dense graphs
    Multilevel,  // aggregation hierarchy, direct solve on the coarsest level only, smoothing on the way up
};

struct CrossFieldOptions {
    // Which sparse factorization the direct solves use (the whole system, or the multilevel's coarsest level).
    CrossFieldSolver solver = CrossFieldSolver::Automatic;
    CrossFieldMethod method = CrossFieldMethod::Automatic;
    // Automatic picks Multilevel from this many free (not hard) nodes on. Below it the direct factorization
    // takes well under a second even on overlap graphs, and is exact.
    size_t multilevel_threshold = 20000;
    // Multilevel: coarsen until a level has at most this many nodes (that level is factored directly).
    size_t multilevel_coarsest = 3000;
    // Multilevel: nodes per aggregate the greedy aggregation aims at (>= 2).
    int multilevel_aggregate_size = 12;
    // Multilevel: smoothing iterations per level on the way up (>= 0): preconditioned CG iterations on
    // aligned components, damped Jacobi sweeps of the unit field on unaligned ones.
    int multilevel_smoothing_iterations = 100;
    // Overall scale of the soft alignment terms against smoothness (lambda: the term of node i is
    // lambda * area_i * align_weight_i * |z_i - a_i|^2). >= 0.
    double alignment_strength = 1.0;
    // Inverse power iterations for components without alignment (each one is a back-substitution with the
    // factorization already made for the alignment solve). The iteration stops earlier once the field of
    // every such component moves by less than eigen_tolerance (relative, in the 2-norm of z).
    int max_eigen_iterations = 40;
    double eigen_tolerance = 1e-7;
};

struct CrossFieldResult {
    std::vector<Vec3> direction;  // per node: unit tangent vector u; the cross is u, n x u, -u, -n x u
    // sum_e w_e |z_a - rho_ab z_b|^2 of the returned (unit) field: the smoothness term alone.
    double smoothness_energy = 0.0;
    int hard_constraints = 0;
    int components = 0;            // connected components of the graph (isolated nodes count)
    int unaligned_components = 0;  // of them, those with no alignment (solved as an eigenproblem)
    int eigen_iterations = 0;      // inverse power iterations used (0 if every component is aligned)
    // Wall-clock seconds of the stages, for the pipeline's report (not part of the deterministic output).
    // Multilevel: assemble counts the hierarchy's construction, factor and solve the coarsest level's, and
    // the smoothing on the way up is in solve too.
    double assemble_seconds = 0.0, factor_seconds = 0.0, solve_seconds = 0.0;
    // Multilevel only (empty for Direct): the hierarchy, finest first.
    struct Level {
        size_t nodes = 0, entries = 0;  // unknowns, and off-diagonal entries of the level's matrix
        double build_seconds = 0.0;     // coarsening this level into the next one and assembling that one
        double smooth_seconds = 0.0;    // prolongation onto this level and its smoothing (coarsest: its solve)
        int smoothing_iterations = 0;   // CG iterations or Jacobi sweeps done on this level
    };
    std::vector<Level> levels;
};

// Preconditions (checked on entry, InputError naming the field and the offending index otherwise):
// normal and area have one entry per node; normals unit (within 1e-4; renormalised); areas finite, >= 0;
// edge_weight has one entry per edge, finite, > 0; edge endpoints are node indices and differ;
// align_direction and align_weight are both empty or both one per node; weights are >= 0 (or hard), not NaN;
// a weighted node's direction has a non-zero tangent part (it is projected into the tangent plane).
// Nodes of a connected component with no alignment at all get the smoothest field of that component (the
// eigenvector of the smallest eigenvalue of its connection Laplacian). Deterministic: the same result for any
// number of threads (parallel loops write disjoint entries, sums are reduced in a fixed order).
// Multilevel (large graphs): greedy aggregation in node order along the strongest couplings, the coarse
// systems by Galerkin projection through the transport of each aggregate's frame to its members, a direct
// solve of the coarsest one, then on each finer level the prolonged field smoothed by Jacobi-preconditioned CG
// (aligned components) or damped Jacobi sweeps of the unit field (unaligned ones). Approximate: its energy
// is within a few percent of the direct solve's on the tests' meshes (see tests/test_cross_field_multilevel).
// Throws SolverError if a factorization fails.
CrossFieldResult solve_cross_field(const FieldGraph& graph, const CrossFieldOptions& options = {});

// The rotation, in multiples of pi/2 (0..3), that best matches node a's cross to node b's: the k for which
// u_b is nearest to the transport of (u_a rotated by k * pi/2 about n_a) into b's tangent plane.
int cross_matching(const Vec3& normal_a, const Vec3& u_a, const Vec3& normal_b, const Vec3& u_b);

// The signed angle from the transport of u_a into b's tangent plane to u_b, reduced to (-pi/4, pi/4] (the
// field's rotation across the edge, modulo the cross's symmetry).
double cross_rotation_angle(const Vec3& normal_a, const Vec3& u_a, const Vec3& normal_b, const Vec3& u_b);

// Rotates v by the smallest rotation that takes unit vector from to unit vector to.
Vec3 transport(const Vec3& v, const Vec3& from, const Vec3& to);

}  // namespace rangequad
