#pragma once
// What is wrong with a triangle mesh, and the light clean-up the winding-number repair starts from.
//
// Edges are keyed by their two vertex indices (vertices are taken as they are: a soup whose corners are not
// shared has no shared edges). Degenerate faces (a repeated index or zero area) are counted and left out of
// the edge counts.
#include <string>

#include "rangequad/core/triangle_mesh.h"

namespace rangequad {

struct MeshAnalysis {
    size_t triangles = 0;
    size_t degenerate_faces = 0;    // a repeated vertex index or zero area
    size_t boundary_edges = 0;      // edges of exactly one face
    size_t non_manifold_edges = 0;  // edges of three faces or more
    size_t duplicate_faces = 0;     // faces on the same three vertices as an earlier face (either winding)
    // Faces whose winding disagrees with the majority of the faces they are connected to across two-face
    // edges (the smaller side of each orientable patch is counted as flipped).
    size_t flipped_faces = 0;
    size_t non_orientable_patches = 0;  // patches where no consistent winding exists (Moebius-like)
    size_t components = 0;              // connected by shared vertices
    size_t shared_edges = 0;            // edges of two faces or more (0 for a soup)
    // Faces of a closed manifold that do not have w ~ 0 just in front and w ~ 1 just behind (sampled at the
    // centroid and halfway to each corner): they lie inside another part (interpenetrating parts,
    // self-intersection). Only evaluated by analyze_mesh when the topology is clean; 0 otherwise.
    size_t overlapping_faces = 0;
    double signed_volume = 0;  // by the right-hand rule; negative for an inside-out mesh

    // No boundary, no non-manifold edge, no duplicate, degenerate or flipped face, no overlap.
    bool is_clean_closed_manifold() const {
        return triangles > 0 && boundary_edges == 0 && non_manifold_edges == 0 && duplicate_faces == 0 &&
               degenerate_faces == 0 && flipped_faces == 0 && non_orientable_patches == 0 && overlapping_faces == 0;
    }
    // "42 boundary edges, 13 non-manifold edges, 3 duplicated faces": the problems only ("closed manifold" if
    // none).
    std::string summary() const;
};

// Topology counts; when the topology is clean, also the overlap test (one winding-number evaluation per face,
// O(n log n)). Throws InputError for an index out of range.
MeshAnalysis analyze_mesh(const TriangleMesh& mesh);

// The fraction of the triangles' area next to which the winding number does not tell inside from outside:
// just in front of or just behind the face (sampled at the centroid and halfway to each corner, up to 20000
// faces evenly spread, weighted by area) it lies within 1/4 of 1/2 on either side. A closed mesh, or one with holes small
// against it, has w ~ 0 on one side and ~ 1 on the other (or ~ 1 and ~ 2 for a face inside another part)
// nearly everywhere, and so does a cup (w ~ 0.8 inside its wall: the solid is the cup with a lid). An open
// sheet (a terrain, a nearly flat scan) has w ~ +-1/2 beside most of it, and {w > 1/2} is then no solid the
// input was meant to bound. In [0, 1]; 0 for an empty mesh.
// Orientation-free (either side may be the inside). Throws InputError for an index out of range.
double undecided_winding_fraction(const TriangleMesh& mesh);

// The clean-up before a winding number is computed (it changes nothing on a clean mesh):
// - degenerate faces are dropped;
// - faces on the same three vertices cancel by winding: k copies one way and m the other leave |k - m|
//   copies collapsed to one (of the majority winding), or none (a coincident double layer of opposite
//   windings bounds nothing; the winding number would cancel it anyway, and a lone kept copy would be
//   an interior wall);
// - within each orientable patch (faces joined across two-face edges) the minority winding is flipped;
// - if the whole mesh then has negative signed volume, every face is flipped (inside-out input).
// Single faces not joined to anything across a two-face edge (soups, fins) keep their winding.
TriangleMesh clean_for_winding(const TriangleMesh& mesh);

}  // namespace rangequad
