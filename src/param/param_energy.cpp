// The quadratic energy of the parametrization: the per-triangle gradient terms of Eq. (1), weighted per
// Eq. (9), and the cross-image consistency penalty of Eq. (7), assembled row by row.
//
// Penalty. The paper imposes q_i = X q_j between overlapping triangles of different images in the L2
// sense, with a one-point quadrature at the overlap's barycenter (Appendix B): the weights
// w_mn = A_ij / A_i phi_n(tau(c_ij)) phi_m(c_ij). Its normal equations are those of the least-squares term
//     omega / H^2 * A_ij * | q_j(tau(c_ij)) - X q_i(c_ij) |^2
// per overlapping pair, which is what is assembled here: the gradient of this term with respect to the
// corner q_m^i is exactly A_ij phi_m(c_ij) (q^i(c) - X q^j(tau c)), the FEM-weighted residual of Eq. (10).
// Each pair is stored twice in the atlas (measured in each triangle's image): the two measurements are
// averaged into one term, so the form is symmetric in i and j (the symmetrization of Eq. (5)). The 1/H^2
// makes omega dimensionless: a mismatch of one quad over an area costs omega times a 100 % gradient error
// over the same area.
#include <algorithm>

#include <tbb/enumerable_thread_specific.h>
#include <tbb/parallel_for.h>

#include "param_internal.h"

namespace rangequad::param_detail {

Term EnergyTerms::gradient_term(uint32_t t, int k) const {
    const auto& c = atlas->triangle_corners[t];
    const Vec3 p[3] = {c[0].cast<double>(), c[1].cast<double>(), c[2].cast<double>()};
    Vec3 n = (p[1] - p[0]).cross(p[2] - p[0]);
    const double twice_area = n.norm();
    Term term;
    if (!(twice_area > 0.0)) return term;
    n /= twice_area;
    Vec3 u = field->direction[t].cast<double>();
    u -= u.dot(n) * n;
    // A field direction along the normal (or missing) has no tangent part: any tangent will do for one
    // triangle, and the edge direction keeps the energy finite.
    if (!(u.norm() > 1e-6)) u = p[1] - p[0];
    u.normalize();
    const Vec3 axis = k == 0 ? u : Vec3(n.cross(u));
    // grad f = sum_m f_m (n x e_m) / (2 A), e_m the edge opposite corner m, counter-clockwise.
    for (int m = 0; m < 3; ++m) {
        const Vec3 e = p[(m + 2) % 3] - p[(m + 1) % 3];
        const double g = n.cross(e).dot(axis) / twice_area;
        term.add(layout->corner_group[3 * size_t(t) + size_t(m)], Complex(g, 0.0));
    }
    // Target gradient w = (u^T + i v^T) / H: along u^T it is 1/H, along v^T it is i/H.
    term.target = k == 0 ? Complex(1.0 / quad_size, 0.0) : Complex(0.0, 1.0 / quad_size);
    term.weight = double(graph->energy_weight[t]);
    return term;
}

PenaltyGeometry EnergyTerms::penalty_geometry(uint32_t e) const {
    const TransitionEdge& edge = graph->edges[e];
    const uint32_t a = edge.a, b = edge.b;
    const Overlap* in_a = find_overlap(*atlas, a, b);
    const Overlap* in_b = find_overlap(*atlas, b, a);
    PenaltyGeometry out;
    if (!in_a && !in_b) return out;
    std::array<double, 3> phi_a{}, phi_b{};
    double area = 0.0;
    int measures = 0;
    // The overlap's barycenter c is exact in its own triangle; its partner point is taken as the orthogonal
    // projection of the same 3D point onto the partner's plane (unclamped barycentrics), not along the
    // partner image's ray as the atlas's tau does: two planes a fraction of a pixel apart then only differ
    // along the normal, which the parametrization does not see. Through the ray, the tangential offset
    // (gap times the tangent of the angle between the views) made the penalty fight every gradient, and the
    // map shrank as omega grew.
    auto partner = [&](uint32_t self, const std::array<float, 3>& phi_self, uint32_t other, std::array<double, 3>& phi_other) {
        const auto& cs = atlas->triangle_corners[self];
        const Vec3 x = double(phi_self[0]) * cs[0].cast<double>() + double(phi_self[1]) * cs[1].cast<double>() +
                       double(phi_self[2]) * cs[2].cast<double>();
        const auto& co = atlas->triangle_corners[other];
        const Vec3 p0 = co[0].cast<double>(), e1 = co[1].cast<double>() - p0, e2 = co[2].cast<double>() - p0, d = x - p0;
        const double g11 = e1.dot(e1), g12 = e1.dot(e2), g22 = e2.dot(e2), det = g11 * g22 - g12 * g12;
        if (!(det > 0.0)) return false;
        const double l1 = (g22 * e1.dot(d) - g12 * e2.dot(d)) / det, l2 = (g11 * e2.dot(d) - g12 * e1.dot(d)) / det;
        phi_other[0] += 1.0 - l1 - l2, phi_other[1] += l1, phi_other[2] += l2;
        return true;
    };
    if (in_a && partner(a, in_a->barycenter_self, b, phi_b)) {
        for (int m = 0; m < 3; ++m) phi_a[size_t(m)] += in_a->barycenter_self[size_t(m)];
        area += double(in_a->area_ratio) * double(atlas->triangle_area[a]);
        ++measures;
    }
    if (in_b && partner(b, in_b->barycenter_self, a, phi_a)) {
        for (int m = 0; m < 3; ++m) phi_b[size_t(m)] += in_b->barycenter_self[size_t(m)];
        area += double(in_b->area_ratio) * double(atlas->triangle_area[b]);
        ++measures;
    }
    if (measures == 0) return out;
    for (int m = 0; m < 3; ++m) out.phi_a[size_t(m)] = phi_a[size_t(m)] / measures, out.phi_b[size_t(m)] = phi_b[size_t(m)] / measures;
    out.weight = omega / (quad_size * quad_size) * area / measures;
    return out;
}

Term EnergyTerms::penalty_term(uint32_t e, const PenaltyGeometry& geometry) const {
    Term term;
    if (geometry.weight == 0.0) return term;
    const TransitionEdge& edge = graph->edges[e];
    const Complex rot = i_power(edge.rotation);
    // Residual q_b(c') - i^r q_a(c) - t_e.
    for (int m = 0; m < 3; ++m) {
        term.add(layout->corner_group[3 * size_t(edge.b) + size_t(m)], Complex(geometry.phi_b[size_t(m)], 0.0));
        term.add(layout->corner_group[3 * size_t(edge.a) + size_t(m)], -rot * geometry.phi_a[size_t(m)]);
    }
    const int32_t rep = reduction->representative[e];
    if (rep >= 0) term.add(uint32_t(layout->groups + size_t(rep)), -i_power(reduction->rotation_to_representative[e]));
    term.weight = geometry.weight;
    return term;
}

void assemble_energy(const EnergyTerms& terms, Eigen::SparseMatrix<double>& A, Eigen::VectorXd& b, double& constant) {
    const Atlas& atlas = *terms.atlas;
    const ParamGraph& graph = *terms.graph;
    const VariableLayout& layout = *terms.layout;
    const size_t nc = layout.complex_count();
    const size_t nt = atlas.triangle_count();

    // Which terms touch each complex variable: groups through their corners, translations through edges.
    std::vector<uint32_t> corner_offset(layout.groups + 1, 0), corners;
    for (size_t c = 0; c < 3 * nt; ++c)
        if (layout.corner_group[c] != UINT32_MAX) ++corner_offset[layout.corner_group[c] + 1];
    for (size_t g = 0; g < layout.groups; ++g) corner_offset[g + 1] += corner_offset[g];
    corners.resize(corner_offset.back());
    {
        std::vector<uint32_t> fill(corner_offset.begin(), corner_offset.end() - 1);
        for (size_t c = 0; c < 3 * nt; ++c)
            if (layout.corner_group[c] != UINT32_MAX) corners[fill[layout.corner_group[c]]++] = uint32_t(c);
    }
    std::vector<uint32_t> rep_offset(layout.translations + 1, 0), rep_edges;
    for (size_t e = 0; e < graph.edges.size(); ++e)
        if (!graph.same_image[e] && terms.reduction->representative[e] >= 0) ++rep_offset[size_t(terms.reduction->representative[e]) + 1];
    for (size_t r = 0; r < layout.translations; ++r) rep_offset[r + 1] += rep_offset[r];
    rep_edges.resize(rep_offset.back());
    {
        std::vector<uint32_t> fill(rep_offset.begin(), rep_offset.end() - 1);
        for (size_t e = 0; e < graph.edges.size(); ++e)
            if (!graph.same_image[e] && terms.reduction->representative[e] >= 0)
                rep_edges[fill[size_t(terms.reduction->representative[e])]++] = uint32_t(e);
    }

    // The penalty terms' geometry once per edge (two overlap look-ups and two projections): each term
    // reaches up to seven rows, and recomputing it in each was most of the assembly.
    std::vector<PenaltyGeometry> penalty(graph.edges.size());
    tbb::parallel_for(tbb::blocked_range<size_t>(0, graph.edges.size(), 4096), [&](const tbb::blocked_range<size_t>& range) {
        for (size_t e = range.begin(); e != range.end(); ++e)
            if (!graph.same_image[e]) penalty[e] = terms.penalty_geometry(uint32_t(e));
    });

    // Row j of the Hermitian form: H_jk = sum w conj(c_j) c_k, beta_j = sum w conj(c_j) target.
    struct RowScratch {
        std::vector<int32_t> slot;
        std::vector<uint32_t> cols;
        std::vector<Complex> vals;
    };
    tbb::enumerable_thread_specific<RowScratch> scratch([&] {
        RowScratch s;
        s.slot.assign(nc, -1);
        return s;
    });
    std::vector<std::vector<std::pair<uint32_t, Complex>>> rows(nc);
    std::vector<Complex> beta(nc);
    std::vector<double> row_constant(nc, 0.0);

    tbb::parallel_for(tbb::blocked_range<size_t>(0, nc, 256), [&](const tbb::blocked_range<size_t>& range) {
        RowScratch& s = scratch.local();
        for (size_t j = range.begin(); j != range.end(); ++j) {
            Complex bj(0.0, 0.0);
            double cj = 0.0;
            // Every row has its diagonal, zero if no term reaches it (a translation only constraints mention):
            // the caller adds a stiffness there, and inserting into the finished matrix moves all of it.
            s.slot[j] = 0;
            s.cols.push_back(uint32_t(j));
            s.vals.push_back(Complex(0.0, 0.0));
            auto accumulate = [&](const Term& term, bool count_constant) {
                Complex cjj(0.0, 0.0);
                bool found = false;
                for (int k = 0; k < term.count; ++k)
                    if (term.var[size_t(k)] == j) cjj = term.coef[size_t(k)], found = true;
                if (!found || term.weight == 0.0) return;
                const Complex w_conj = term.weight * std::conj(cjj);
                for (int k = 0; k < term.count; ++k) {
                    const uint32_t col = term.var[size_t(k)];
                    int32_t& at = s.slot[col];
                    if (at < 0) {
                        at = int32_t(s.cols.size());
                        s.cols.push_back(col);
                        s.vals.push_back(Complex(0.0, 0.0));
                    }
                    s.vals[size_t(at)] += w_conj * term.coef[size_t(k)];
                }
                bj += w_conj * term.target;
                if (count_constant) cj += term.weight * std::norm(term.target);
            };
            if (j < layout.groups) {
                for (uint32_t i = corner_offset[j]; i < corner_offset[j + 1]; ++i) {
                    const uint32_t corner = corners[i], t = corner / 3;
                    // The constant sum w |target|^2 is counted once per term: by its first corner's row.
                    const bool first = corner % 3 == 0;
                    accumulate(terms.gradient_term(t, 0), first);
                    accumulate(terms.gradient_term(t, 1), first);
                    for (uint32_t k = graph.incident_offset[t]; k < graph.incident_offset[t + 1]; ++k) {
                        const uint32_t e = graph.incident[k];
                        if (!graph.same_image[e]) accumulate(terms.penalty_term(e, penalty[e]), false);
                    }
                }
            } else {
                const size_t r = j - layout.groups;
                for (uint32_t i = rep_offset[r]; i < rep_offset[r + 1]; ++i) accumulate(terms.penalty_term(rep_edges[i], penalty[rep_edges[i]]), false);
            }
            std::vector<size_t> order(s.cols.size());
            for (size_t k = 0; k < order.size(); ++k) order[k] = k;
            std::sort(order.begin(), order.end(), [&](size_t x, size_t y) { return s.cols[x] < s.cols[y]; });
            auto& row = rows[j];
            row.reserve(order.size());
            for (size_t k : order) row.emplace_back(s.cols[k], s.vals[k]);
            for (uint32_t col : s.cols) s.slot[col] = -1;
            s.cols.clear();
            s.vals.clear();
            beta[j] = bj;
            row_constant[j] = cj;
        }
    });

    // Real form: a complex entry h = hr + i hi becomes the block [[hr, -hi], [hi, hr]]; times 2 for
    // 1/2 x^T A x - b^T x. Written straight into compressed columns: the form is Hermitian, so column 2j
    // (2j + 1) of the real matrix is its row 2j (2j + 1), and each row's columns are sorted.
    const size_t n = 2 * nc;
    A.resize(Eigen::Index(n), Eigen::Index(n));
    std::vector<size_t> row_start(nc + 1, 0);
    for (size_t j = 0; j < nc; ++j) row_start[j + 1] = row_start[j] + 4 * rows[j].size();
    A.resizeNonZeros(Eigen::Index(row_start[nc]));
    int* outer = A.outerIndexPtr();
    int* inner = A.innerIndexPtr();
    double* value = A.valuePtr();
    tbb::parallel_for(tbb::blocked_range<size_t>(0, nc, 1024), [&](const tbb::blocked_range<size_t>& range) {
        for (size_t j = range.begin(); j != range.end(); ++j) {
            const size_t m = rows[j].size();
            size_t p0 = row_start[j], p1 = p0 + 2 * m;
            outer[2 * j] = int(p0), outer[2 * j + 1] = int(p1);
            for (const auto& [k, h] : rows[j]) {
                inner[p0] = int(2 * k), value[p0++] = 2.0 * h.real();
                inner[p0] = int(2 * k + 1), value[p0++] = -2.0 * h.imag();
                inner[p1] = int(2 * k), value[p1++] = 2.0 * h.imag();
                inner[p1] = int(2 * k + 1), value[p1++] = 2.0 * h.real();
            }
        }
    });
    outer[n] = int(row_start[nc]);
    b.resize(Eigen::Index(n));
    constant = 0.0;
    for (size_t j = 0; j < nc; ++j) {
        b[Eigen::Index(2 * j)] = 2.0 * beta[j].real();
        b[Eigen::Index(2 * j + 1)] = 2.0 * beta[j].imag();
        constant += row_constant[j];
    }
}

void add_gradient_stiffness(const EnergyTerms& terms, const std::vector<double>& extra_weight, Eigen::SparseMatrix<double>& A,
                            Eigen::VectorXd& b, double& constant) {
    std::vector<Eigen::Triplet<double>> entries;
    for (size_t t = 0; t < extra_weight.size(); ++t) {
        if (!(extra_weight[t] > 0.0)) continue;
        for (int k = 0; k < 2; ++k) {
            const Term term = terms.gradient_term(uint32_t(t), k);
            const double w = term.weight * extra_weight[t];
            if (!(w > 0.0)) continue;
            // The same expansion as assemble_energy: H_jl = w conj(c_j) c_l, beta_j = w conj(c_j) target,
            // in the real form (a factor 2 for 1/2 x^T A x - b^T x).
            for (int j = 0; j < term.count; ++j) {
                const Complex cj = std::conj(term.coef[size_t(j)]);
                const Eigen::Index r0 = Eigen::Index(2 * term.var[size_t(j)]);
                for (int l = 0; l < term.count; ++l) {
                    const Complex h = w * cj * term.coef[size_t(l)];
                    const Eigen::Index c0 = Eigen::Index(2 * term.var[size_t(l)]);
                    entries.emplace_back(r0, c0, 2.0 * h.real());
                    entries.emplace_back(r0, c0 + 1, -2.0 * h.imag());
                    entries.emplace_back(r0 + 1, c0, 2.0 * h.imag());
                    entries.emplace_back(r0 + 1, c0 + 1, 2.0 * h.real());
                }
                const Complex beta = w * cj * term.target;
                b[r0] += 2.0 * beta.real();
                b[r0 + 1] += 2.0 * beta.imag();
            }
            constant += w * std::norm(term.target);
        }
    }
    Eigen::SparseMatrix<double> delta(A.rows(), A.cols());
    delta.setFromTriplets(entries.begin(), entries.end());
    A += delta;
    A.makeCompressed();
}

std::vector<double> gradient_error(const EnergyTerms& terms, const Eigen::VectorXd& x, size_t triangle_count) {
    std::vector<double> out(triangle_count, 0.0);
    const std::vector<uint32_t>& group = terms.layout->corner_group;
    tbb::parallel_for(size_t(0), triangle_count, [&](size_t t) {
        if (group[3 * t] == UINT32_MAX) return;
        double sum = 0.0;
        for (int k = 0; k < 2; ++k) {
            const Term term = terms.gradient_term(uint32_t(t), k);
            Complex r = -term.target;
            for (int j = 0; j < term.count; ++j) {
                const Eigen::Index v = Eigen::Index(term.var[size_t(j)]);
                r += term.coef[size_t(j)] * Complex(x[2 * v], x[2 * v + 1]);
            }
            sum += std::norm(r);
        }
        out[t] = std::sqrt(0.5 * sum) * terms.quad_size;
    });
    return out;
}

}  // namespace rangequad::param_detail
