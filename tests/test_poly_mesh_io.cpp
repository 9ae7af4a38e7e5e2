// Polygon mesh files: exact round trips through every written format (positions, faces, uv), the
// triangulation option, MSH physical groups, Gmsh itself opening the written .msh files, and malformed input
// named by file and line.
#include <gtest/gtest.h>

#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <regex>
#include <set>

#include "poly_mesh_fixtures.h"
#include "test_files.h"
#include "rangequad/core/error.h"
#include "rangequad/io/mesh_io.h"
#include "rangequad/io/poly_mesh_io.h"

using namespace rangequad;
using namespace rangequad::test;

namespace {

class PolyMeshIo : public ::testing::Test {
protected:
    std::string path(const std::string& name) const { return folder_.path(name); }
    std::string write(const std::string& name, const std::string& text) const { return folder_.write(name, text); }
    static std::string slurp(const std::string& p) { return TestFolder::slurp(p); }
    size_t file_count() const { return folder_.file_count(); }

    TestFolder folder_{"rangequad_poly_io"};
};

void expect_same_mesh(const PolyMesh& a, const PolyMesh& b, bool with_uv) {
    ASSERT_EQ(a.positions.size(), b.positions.size());
    for (size_t v = 0; v < a.positions.size(); ++v) ASSERT_EQ(a.positions[v], b.positions[v]) << "vertex " << v;
    EXPECT_EQ(a.face_offsets, b.face_offsets);
    EXPECT_EQ(a.face_vertices, b.face_vertices);
    if (with_uv) {
        ASSERT_EQ(a.uv.size(), b.uv.size());
        for (size_t v = 0; v < a.uv.size(); ++v) ASSERT_EQ(a.uv[v], b.uv[v]) << "uv " << v;
    } else {
        EXPECT_TRUE(b.uv.empty());
    }
}

// A cube-sphere with coordinates that need all 17 digits, and uv on every vertex.
PolyMesh sphere_with_uv() {
    PolyMesh mesh = cube_sphere(5, 1.0 / 3.0, Vec3(0.1, 1e-7, -2.5));
    for (const Vec3& p : mesh.positions) mesh.uv.emplace_back(std::atan2(p.y(), p.x()) * 7.1, p.z() / 3.0);
    return mesh;
}

bool have_gmsh() { return std::system("command -v gmsh >/dev/null 2>&1") == 0; }

// Runs a shell command, returning its exit code and its output (stdout and stderr together).
int run(const std::string& command, std::string& output) {
    output.clear();
    FILE* pipe = ::popen((command + " 2>&1").c_str(), "r");
    if (!pipe) return -1;
    char buf[4096];
    size_t n;
    while ((n = std::fread(buf, 1, sizeof buf, pipe)) > 0) output.append(buf, n);
    const int status = ::pclose(pipe);
    return WIFEXITED(status) ? WEXITSTATUS(status) : -1;
}

}  // namespace

TEST_F(PolyMeshIo, EveryFormatRoundTripsExactly) {
    const PolyMesh mesh = sphere_with_uv();
    for (const char* name : {"m.obj", "m.ply", "M.OBJ", "m.msh"}) {
        write_poly_mesh(mesh, path(name));
        const bool uv = std::string(name) != "m.msh";  // MSH has no place for uv
        expect_same_mesh(mesh, read_poly_mesh(path(name)), uv);
    }
    PolyMeshWriteOptions legacy;
    legacy.msh_version = MshVersion::V22;
    write_poly_mesh(mesh, path("legacy.msh"), legacy);
    expect_same_mesh(mesh, read_poly_mesh(path("legacy.msh")), false);
    EXPECT_EQ(slurp(path("legacy.msh")).rfind("$MeshFormat\n2.2 0 8\n", 0), 0u);
    EXPECT_EQ(slurp(path("m.msh")).rfind("$MeshFormat\n4.1 0 8\n", 0), 0u);

    PolyMeshWriteOptions no_uv;
    no_uv.write_uv = false;
    write_poly_mesh(mesh, path("plain.obj"), no_uv);
    write_poly_mesh(mesh, path("plain.ply"), no_uv);
    expect_same_mesh(mesh, read_poly_mesh(path("plain.obj")), false);
    expect_same_mesh(mesh, read_poly_mesh(path("plain.ply")), false);
    EXPECT_EQ(slurp(path("plain.obj")).find("vt"), std::string::npos);
    // Only the written files: no temporary left behind.
    EXPECT_EQ(file_count(), 7u);
}

TEST_F(PolyMeshIo, PolygonsStayPolygonsAndTheTriangleReaderStillFans) {
    const std::string off = write("p.off", "OFF\n6 2 0\n0 0 0\n1 0 0\n2 0 0\n2 1 0\n1 1 0\n0 1 0\n4 0 1 4 5\n5 1 2 3 4 4\n");
    const PolyMesh poly = read_poly_mesh(off);
    ASSERT_EQ(poly.face_count(), 2u);
    EXPECT_EQ(poly.face_size(0), 4u);
    EXPECT_EQ(poly.face_size(1), 5u);  // a repeated corner is kept as the file has it
    EXPECT_EQ(read_triangle_mesh(off).triangles.size(), 2u + 3u);

    // A pentagon through OBJ and PLY; MSH fans it (it has no polygon element).
    PolyMesh pentagon;
    for (int k = 0; k < 5; ++k) pentagon.positions.emplace_back(std::cos(1.2566 * k), std::sin(1.2566 * k), 0);
    pentagon.add_face({0, 1, 2, 3, 4});
    for (const char* name : {"five.obj", "five.ply"}) {
        write_poly_mesh(pentagon, path(name));
        expect_same_mesh(pentagon, read_poly_mesh(path(name)), false);
    }
    write_poly_mesh(pentagon, path("five.msh"));
    const PolyMesh fanned = read_poly_mesh(path("five.msh"));
    EXPECT_EQ(fanned.face_count(), 3u);
    EXPECT_EQ(fanned.face_vertices, (std::vector<uint32_t>{0, 1, 2, 0, 2, 3, 0, 3, 4}));

    // STL: triangles, corners welded.
    const std::string stl = write("t.stl", "solid t\nfacet normal 0 0 1\nouter loop\nvertex 0 0 0\nvertex 1 0 0\nvertex 0 1 0\n"
                                           "endloop\nendfacet\nfacet normal 0 0 1\nouter loop\nvertex 1 0 0\nvertex 1 1 0\n"
                                           "vertex 0 1 0\nendloop\nendfacet\nendsolid t\n");
    const PolyMesh s = read_poly_mesh(stl);
    EXPECT_EQ(s.vertex_count(), 4u);
    EXPECT_EQ(s.face_count(), 2u);
}

TEST_F(PolyMeshIo, TriangulateSplitsAlongTheShorterDiagonal) {
    // A kite: diagonal 0-2 has length 3, diagonal 1-3 length 1.
    PolyMesh kite;
    kite.positions = {Vec3(0, 0, 0), Vec3(1.5, -0.5, 0), Vec3(3, 0, 0), Vec3(1.5, 0.5, 0)};
    kite.add_face({0, 1, 2, 3});
    PolyMeshWriteOptions tri;
    tri.triangulate = true;
    for (const char* name : {"k.obj", "k.ply", "k.msh"}) {
        write_poly_mesh(kite, path(name), tri);
        const PolyMesh t = read_poly_mesh(path(name));
        ASSERT_EQ(t.face_count(), 2u) << name;
        EXPECT_EQ(t.face_vertices, (std::vector<uint32_t>{0, 1, 3, 1, 2, 3})) << name;
    }
    const PolyMesh cube = cube_grid(3);
    write_poly_mesh(cube, path("c.msh"), tri);
    const std::string text = slurp(path("c.msh"));
    EXPECT_NE(text.find("\n1 108 1 108\n"), std::string::npos);  // one block, 108 elements, tags 1..108
    EXPECT_NE(text.find("\n2 1 2 108\n"), std::string::npos);    // the block: surface 1, triangles
}

TEST_F(PolyMeshIo, MshHasOneNamedPhysicalGroupPerComponent) {
    const PolyMesh two = concatenate(cube_grid(2), cube_grid(1, 1.0, Vec3(3, 0, 0)));
    write_poly_mesh(two, path("two.msh"));
    const std::string text = slurp(path("two.msh"));
    EXPECT_NE(text.find("$PhysicalNames\n2\n2 1 \"component_1\"\n2 2 \"component_2\"\n$EndPhysicalNames"), std::string::npos);
    EXPECT_NE(text.find("$Entities\n0 0 2 0\n"), std::string::npos);
    EXPECT_NE(text.find("\n2 1 3 24\n"), std::string::npos);  // component 1: 24 quads
    EXPECT_NE(text.find("\n2 2 3 6\n"), std::string::npos);   // component 2: 6 quads
    const PolyMesh back = read_poly_mesh(path("two.msh"));
    expect_same_mesh(two, back, false);

    PolyMeshWriteOptions legacy;
    legacy.msh_version = MshVersion::V22;
    write_poly_mesh(two, path("two22.msh"), legacy);
    const std::string t22 = slurp(path("two22.msh"));
    // Element 25 is the second cube's first quad: type 3, 2 tags (physical 2, elementary 2).
    EXPECT_NE(t22.find("\n25 3 2 2 2 27 "), std::string::npos);
    expect_same_mesh(two, read_poly_mesh(path("two22.msh")), false);
}

TEST_F(PolyMeshIo, GmshOpensTheWrittenFilesWithTheSameElementCount) {
    if (!have_gmsh()) GTEST_SKIP() << "gmsh is not installed (apt-get install gmsh); skipping the Gmsh check";
    const PolyMesh mesh = concatenate(cube_sphere(6), quad_torus(16, 8, 1.0, 0.3));
    const size_t faces = mesh.face_count();
    PolyMeshWriteOptions v22, tri;
    v22.msh_version = MshVersion::V22;
    tri.triangulate = true;
    const struct {
        const char* name;
        PolyMeshWriteOptions options;
        size_t elements;
    } cases[] = {{"m41.msh", {}, faces}, {"m22.msh", v22, faces}, {"tri.msh", tri, 2 * faces}};
    for (const auto& c : cases) {
        write_poly_mesh(mesh, path(c.name), c.options);
        std::string out;
        ASSERT_EQ(run("gmsh -check " + path(c.name), out), 0) << out;
        EXPECT_EQ(out.find("Error"), std::string::npos) << out;
        std::smatch m;
        ASSERT_TRUE(std::regex_search(out, m, std::regex("Info *: ([0-9]+) elements"))) << out;
        EXPECT_EQ(std::stoul(m[1]), c.elements) << c.name;
        // Gmsh re-writes it (as 2.2): the same elements come back, in the two physical groups.
        const std::string again = path(std::string("gmsh_") + c.name);
        ASSERT_EQ(run("gmsh " + path(c.name) + " -0 -format msh22 -o " + again, out), 0) << out;
        const PolyMesh back = read_poly_mesh(again);
        EXPECT_EQ(back.face_count(), c.elements) << c.name;
        EXPECT_NE(slurp(again).find("2 2 \"component_2\""), std::string::npos);
    }
}

TEST_F(PolyMeshIo, MalformedFilesNameFileAndLine) {
    const std::string obj = write("bad.obj", "v 0 0 0\nv 1 0 0\nv 0 1 0\nvt 0 0\nf 1/1 2/1 3/2\n");
    EXPECT_EQ(message_of<InputError>([&] { read_poly_mesh(obj); }),
              obj + ": line 5: texture index 2 is out of range (the file has 1 texture coordinates)");
    const std::string header = "$MeshFormat\n4.1 0 8\n$EndMeshFormat\n";
    const std::string nodes = "$Nodes\n1 3 1 3\n2 1 0 3\n1\n2\n3\n0 0 0\n1 0 0\n0 1 0\n$EndNodes\n";
    struct Case {
        std::string name, text, message;
    };
    const Case cases[] = {
        {"missing_node.msh", header + nodes + "$Elements\n1 1 1 1\n2 1 2 1\n1 1 2 9\n$EndElements\n",
         "line 17: element 1 names node 9, which $Nodes does not define"},
        {"bad_type.msh", header + nodes + "$Elements\n1 1 1 1\n2 1 99 1\n1 1 2 3\n$EndElements\n",
         "line 16: element type 99 is not supported"},
        {"bad_number.msh", header + "$Nodes\n1 1 1 1\n2 1 0 1\n1\n0 zero 0\n$EndNodes\n", "line 8: 'zero' is not a number"},
        {"binary.msh", "$MeshFormat\n4.1 1 8\n$EndMeshFormat\n", "line 2: binary MSH is not supported"},
        {"v3.msh", "$MeshFormat\n3.0 0 8\n$EndMeshFormat\n", "line 2: MSH version 3.0 is not supported"},
        {"no_end.msh", header + "$Nodes\n1 1 1 1\n2 1 0 1\n1\n0 0 0\n$Elements\n", "line 9: expected $EndNodes"},
        {"dup.msh", "$MeshFormat\n2.2 0 8\n$EndMeshFormat\n$Nodes\n2\n1 0 0 0\n1 1 0 0\n$EndNodes\n",
         "line 7: node 1 is defined twice"},
        {"lie.msh", header + "$Nodes\n1 99999999999 1 1\n", "line 5: node count 99999999999 is impossible"},
        {"not_msh.msh", "hello\n", "line 1: not a Gmsh MSH file"},
        {"volume.msh", "$MeshFormat\n2.2 0 8\n$EndMeshFormat\n$Nodes\n4\n1 0 0 0\n2 1 0 0\n3 0 1 0\n4 0 0 1\n$EndNodes\n"
                       "$Elements\n1\n1 4 2 1 1 1 2 3 4\n$EndElements\n",
         "1 volume elements and no surface element"},
    };
    for (const Case& c : cases) {
        const std::string p = write(c.name, c.text);
        const std::string message = message_of<InputError>([&] { read_poly_mesh(p); });
        EXPECT_EQ(message.rfind(p + ": ", 0), 0u) << message;
        EXPECT_NE(message.find(c.message), std::string::npos) << c.name << ": " << message;
    }
    const std::string truncated = write("short.msh", header + "$Nodes\n1 3 1 3\n2 1 0 3\n1\n2\n");
    EXPECT_NE(message_of<IoError>([&] { read_poly_mesh(truncated); }).find("truncated"), std::string::npos);
}

TEST_F(PolyMeshIo, BadPathsAndMeshesWriteNothing) {
    const PolyMesh cube = cube_grid(1);
    EXPECT_EQ(message_of<InputError>([&] { write_poly_mesh(cube, path("cube.stl")); }),
              path("cube.stl") + ": unknown output mesh format '.stl' (expected .obj, .ply or .msh)");
    EXPECT_NE(message_of<InputError>([&] { read_poly_mesh(path("cube.xyz")); }).find(path("cube.xyz")), std::string::npos);
    EXPECT_NE(message_of<IoError>([&] { read_poly_mesh(path("missing.obj")); }).find("no such file"), std::string::npos);
    PolyMesh bad = cube;
    bad.face_vertices[0] = 1000;
    EXPECT_NE(message_of<InputError>([&] { write_poly_mesh(bad, path("bad.obj")); }).find("out of range"), std::string::npos);
    PolyMesh huge;
    for (int k = 0; k < 300; ++k) huge.positions.emplace_back(std::cos(0.02 * k), std::sin(0.02 * k), 0);
    std::vector<uint32_t> all(300);
    for (uint32_t k = 0; k < 300; ++k) all[k] = k;
    huge.add_face(all.begin(), all.end());
    EXPECT_NE(message_of<InputError>([&] { write_poly_mesh(huge, path("huge.ply")); }).find("at most 255"), std::string::npos);
    EXPECT_THROW(write_poly_mesh(cube, path("no_such_folder/cube.obj")), IoError);
    EXPECT_EQ(file_count(), 0u);
}
