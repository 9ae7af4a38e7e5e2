// Benchmark (not a test): the quality of voxel quads on one input at a given voxel size, without the
// range-image rendering `rangequad mesh` does first (so only for sources with a distance). Prints one line:
// validity, genus, corner angles, valence histogram, distance to the surface, time.
// Usage: rangequad_bench_voxel_quads INPUT VOXEL_SIZE [rounds=N] [relax=laplacian|square] [step=F] [lap=W]
//        [fix=0|1] [collapse=0|1] [rotate=0|1] [turn=DEG] [fold=DEG] [crease=DEG] [features=0|1] [fangle=DEG]
//        [write=OUT.obj] [eval=MESH.obj] [worst=1]
// Distances are printed in units of VOXEL_SIZE (pass the quad size with eval= to get them in quad sizes).
// eval= measures a mesh made elsewhere (such as by an older build) against INPUT instead of meshing.
#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <string>

#include "rangequad/io/poly_mesh_io.h"
#include "rangequad/pipeline/mesh_distance.h"
#include "rangequad/quad/mesh_check.h"
#include "rangequad/quad/voxel_quads.h"
#include "rangequad/scene/load_scene.h"

using namespace rangequad;

int main(int argc, char** argv) {
    if (argc < 3) {
        std::fprintf(stderr, "usage: %s INPUT VOXEL_SIZE [key=value ...]\n", argv[0]);
        return 2;
    }
    const LoadedScene scene = load_scene(argv[1]);
    VoxelQuadOptions o;
    o.voxel_size = std::atof(argv[2]);
    std::string write_path, eval_path;
    bool show_worst = false;
    for (int a = 3; a < argc; ++a) {
        const std::string arg = argv[a];
        const size_t eq = arg.find('=');
        const std::string key = arg.substr(0, eq), value = eq == std::string::npos ? "" : arg.substr(eq + 1);
        if (key == "rounds") o.smoothing_rounds = std::atoi(value.c_str());
        else if (key == "relax") o.relaxation = value == "square" ? VoxelRelaxation::SquareFit : VoxelRelaxation::Laplacian;
        else if (key == "step") o.relaxation_step = std::atof(value.c_str());
        else if (key == "lap") o.laplacian_weight = std::atof(value.c_str());
        else if (key == "fix") o.fix_connectivity = value != "0";
        else if (key == "collapse") o.valence.diagonal_collapses = value != "0";
        else if (key == "rotate") o.valence.edge_rotations = value != "0";
        else if (key == "fold") o.valence.max_fold_deg = std::atof(value.c_str());
        else if (key == "crease") o.valence.max_crease_deg = std::atof(value.c_str());
        else if (key == "turn") o.valence.max_normal_turn_deg = std::atof(value.c_str());
        else if (key == "lookahead") o.valence.lookahead_depth = std::atoi(value.c_str());
        else if (key == "refixes") o.connectivity_refixes = std::atoi(value.c_str());
        else if (key == "features") o.keep_features = value != "0";
        else if (key == "fangle") o.feature_angle_deg = std::atof(value.c_str());
        else if (key == "write") write_path = value;
        else if (key == "worst") show_worst = value != "0";
        else if (key == "eval") eval_path = value;
        else {
            std::fprintf(stderr, "unknown option %s\n", arg.c_str());
            return 2;
        }
    }
    const auto t0 = std::chrono::steady_clock::now();
    VoxelQuadStats st;
    const PolyMesh mesh = eval_path.empty() ? voxel_quad_mesh(RangeImageSet{}, scene.source.get(), o, &st) : read_poly_mesh(eval_path);
    const double seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
    if (!write_path.empty()) write_poly_mesh(mesh, write_path);
    const MeshReport r = check_mesh(mesh);
    const SurfaceDistance d = mesh_to_surface_distance(mesh, *scene.source);
    double vertex_max = 0.0;
    for (const Vec3& p : mesh.positions) vertex_max = std::max(vertex_max, (p - scene.source->closest_point(p)).norm());
    std::string genus, valence;
    for (const auto& c : r.components) genus += (genus.empty() ? "" : "+") + std::to_string(c.genus);
    for (const auto& [v, n] : r.valence_histogram) valence += " " + std::to_string(v) + ":" + std::to_string(n);
    std::printf("%-16s %s faces %zu genus %s good %.1f%% angle min %.1f max %.1f | val%s | dist max %.3f mean %.4f vtx %.3f (voxels) | %.2f s unsnapped %zu collapses %zu rotations %zu features %zu%s\n",
                scene.name.c_str(), r.validity.valid ? "valid" : validity_summary(r).c_str(), r.faces, genus.c_str(),
                100.0 * r.good_corner_fraction, r.quad_corner_angles_deg.min, r.quad_corner_angles_deg.max, valence.c_str(),
                d.max / o.voxel_size, d.mean / o.voxel_size, vertex_max / o.voxel_size, seconds, st.unsnapped_vertices,
                st.diagonal_collapses, st.edge_rotations, st.feature_vertices, st.connectivity_fix_undone ? " UNDONE" : "");
    if (show_worst) {
        std::printf("  farthest from the surface: (%.4f %.4f %.4f)\n", d.worst.x(), d.worst.y(), d.worst.z());
        // The five sharpest corners: where, at which valence, how far their vertex moved off the surface.
        std::vector<size_t> valence(mesh.vertex_count(), 0);
        for (size_t f = 0; f < mesh.face_count(); ++f)
            for (uint32_t c = 0; c < mesh.face_size(f); ++c) ++valence[mesh.face(f)[c]];
        std::vector<std::pair<double, uint32_t>> corners;
        for (size_t f = 0; f < mesh.face_count(); ++f)
            for (int c = 0; c < 4; ++c) {
                const uint32_t* q = mesh.face(f);
                const Vec3 a = mesh.positions[q[(c + 3) % 4]] - mesh.positions[q[c]], b = mesh.positions[q[(c + 1) % 4]] - mesh.positions[q[c]];
                corners.emplace_back(std::acos(std::clamp(a.normalized().dot(b.normalized()), -1.0, 1.0)) * 57.29577951, q[c]);
            }
        std::sort(corners.begin(), corners.end());
        for (size_t i = 0; i < 5 && i < corners.size(); ++i) {
            const Vec3 p = mesh.positions[corners[i].second];
            std::printf("  %.1f deg at vertex %u valence %zu (%.3f %.3f %.3f)\n", corners[i].first, corners[i].second,
                        valence[corners[i].second], p.x(), p.y(), p.z());
        }
    }
    return 0;
}
