// Mesh readers and the PLY writer: fixtures written in code, exact error messages, and every real mesh of
// the shared test set against the counts MANIFEST.md states.
#include <gtest/gtest.h>

#include <cstring>
#include <filesystem>
#include <fstream>
#include <set>
#include <sstream>
#include <string>
#include <unistd.h>

#include "rangequad/core/error.h"
#include "rangequad/io/mesh_io.h"
#include "test_files.h"

namespace fs = std::filesystem;
using namespace rangequad;
using rangequad::test::message_of;

namespace {

const std::string kData = RQ_SHARED_DATA_DIR;

// A fresh folder under the system temp directory, removed at the end of the test.
class TempDir {
public:
    TempDir() {
        static int counter = 0;
        path_ = fs::temp_directory_path() /
                ("rangequad_mesh_io_" + std::to_string(::getpid()) + "_" + std::to_string(counter++));
        fs::remove_all(path_);
        fs::create_directories(path_);
    }
    ~TempDir() {
        std::error_code ec;
        fs::remove_all(path_, ec);
    }
    std::string file(const std::string& name) const { return (path_ / name).string(); }
    const fs::path& path() const { return path_; }

private:
    fs::path path_;
};

std::string write_file(const std::string& path, const std::string& content) {
    std::ofstream out(path, std::ios::binary);
    out << content;
    return path;
}

void put_u32(std::string& s, uint32_t v) { s.append(reinterpret_cast<const char*>(&v), 4); }
void put_f32(std::string& s, float f) { s.append(reinterpret_cast<const char*>(&f), 4); }

// Binary STL bytes of the given triangles (little-endian host assumed, as the fixtures are made here).
std::string binary_stl(const std::string& header80, const std::vector<std::array<Vec3, 3>>& tris,
                       uint32_t declared_count) {
    std::string s = header80;
    s.resize(80, ' ');
    put_u32(s, declared_count);
    for (const auto& t : tris) {
        for (int i = 0; i < 3; ++i) put_f32(s, 0.0f);
        for (const Vec3& p : t)
            for (int a = 0; a < 3; ++a) put_f32(s, static_cast<float>(p[a]));
        s.append(2, '\0');
    }
    return s;
}

// A unit tetrahedron, outward by the right-hand rule.
std::vector<std::array<Vec3, 3>> tetrahedron() {
    const Vec3 a(0, 0, 0), b(1, 0, 0), c(0, 1, 0), d(0, 0, 1);
    return {{a, c, b}, {a, b, d}, {a, d, c}, {b, c, d}};
}

void expect_valid_indices(const TriangleMesh& mesh) {
    for (const auto& t : mesh.triangles)
        for (uint32_t v : t) ASSERT_LT(v, mesh.vertices.size());
}

}  // namespace

TEST(MeshIo, ObjCornerFormsNegativeIndicesAndFans) {
    TempDir dir;
    const std::string path = write_file(dir.file("quad.obj"),
                                        "# a comment\n"
                                        "mtllib x.mtl\n"
                                        "v 0 0 0\nv 1 0 0\nv 1 1 0\nv 0 1 0\n"
                                        "vt 0 0\nvn 0 0 1\n"
                                        "g group\ns off\nusemtl m\n"
                                        "f 1/1/1 2/1/1 3/1/1 4/1/1\n"  // quad -> 2 triangles
                                        "v 0 0 1\n"
                                        "f -5//1 -4//1 -1//1\r\n"       // relative: 1 2 5
                                        "f 2/1 3/1 5/1   # trailing comment\n");
    const TriangleMesh mesh = read_triangle_mesh(path);
    ASSERT_EQ(mesh.vertices.size(), 5u);
    ASSERT_EQ(mesh.triangles.size(), 4u);
    EXPECT_EQ(mesh.triangles[0], (std::array<uint32_t, 3>{0, 1, 2}));
    EXPECT_EQ(mesh.triangles[1], (std::array<uint32_t, 3>{0, 2, 3}));
    EXPECT_EQ(mesh.triangles[2], (std::array<uint32_t, 3>{0, 1, 4}));
    EXPECT_EQ(mesh.triangles[3], (std::array<uint32_t, 3>{1, 2, 4}));
    EXPECT_EQ(mesh.vertices[4], Vec3(0, 0, 1));
}

TEST(MeshIo, ObjOutOfRangeIndexNamesFileLineAndCount) {
    TempDir dir;
    std::string text;
    for (int i = 0; i < 8; ++i) text += "v " + std::to_string(i) + " 0 0\n";
    text += "f 1 2 3\nf 1 12 3\n";  // line 10
    const std::string path = write_file(dir.file("bad.obj"), text);
    EXPECT_EQ(message_of<InputError>([&] { read_triangle_mesh(path); }),
              path + ": line 10: face index 12 is out of range (the file has 8 vertices)");
    const std::string negative = write_file(dir.file("neg.obj"), "v 0 0 0\nv 1 0 0\nf -1 -2 -3\n");
    EXPECT_EQ(message_of<InputError>([&] { read_triangle_mesh(negative); }),
              negative + ": line 3: face index -3 is out of range (only 2 vertices precede it)");
    const std::string zero = write_file(dir.file("zero.obj"), "v 0 0 0\nv 1 0 0\nv 0 1 0\nf 0 1 2\n");
    EXPECT_EQ(message_of<InputError>([&] { read_triangle_mesh(zero); }),
              zero + ": line 4: face index 0 is invalid (OBJ indices start at 1)");
    const std::string junk = write_file(dir.file("junk.obj"), "v 0 0 zero\n");
    EXPECT_EQ(message_of<InputError>([&] { read_triangle_mesh(junk); }), junk + ": line 1: 'zero' is not a number");
}

TEST(MeshIo, OffCommentsHeaderVariantsAndPolygons) {
    TempDir dir;
    const std::string path = write_file(dir.file("q.off"),
                                        "COFF\n# comment line\n\n4 2 0 # counts\n"
                                        "0 0 0 255 0 0 255\n1 0 0 255 0 0 255\n1 1 0 0 0 0 0\n0 1 0 1 1 1 1\n"
                                        "4 0 1 2 3 200 10 10\n"
                                        "3 0 2 1\n");
    const TriangleMesh mesh = read_triangle_mesh(path);
    ASSERT_EQ(mesh.vertices.size(), 4u);
    ASSERT_EQ(mesh.triangles.size(), 3u);
    EXPECT_EQ(mesh.triangles[1], (std::array<uint32_t, 3>{0, 2, 3}));
    EXPECT_EQ(mesh.triangles[2], (std::array<uint32_t, 3>{0, 2, 1}));
    const std::string one_line = write_file(dir.file("one.off"), "OFF 3 1 0\n0 0 0\n1 0 0\n0 1 0\n3 0 1 2\n");
    EXPECT_EQ(read_triangle_mesh(one_line).triangles.size(), 1u);
    const std::string no_header = write_file(dir.file("nohdr.off"), "3 1 0\n0 0 0\n1 0 0\n0 1 0\n3 0 1 2\n");
    EXPECT_EQ(read_triangle_mesh(no_header).vertices.size(), 3u);
}

TEST(MeshIo, OffOutOfRangeIndexAndHeaderLie) {
    TempDir dir;
    std::string text = "OFF\n8 2 0\n";
    for (int i = 0; i < 8; ++i) text += std::to_string(i) + " 0 0\n";
    text += "3 0 1 2\n3 0 12 2\n";  // line 12
    const std::string path = write_file(dir.file("bad.off"), text);
    EXPECT_EQ(message_of<InputError>([&] { read_triangle_mesh(path); }),
              path + ": line 12: face index 12 is out of range (the file has 8 vertices)");
    // The header claims 10 faces; the file holds 2.
    const std::string lie = write_file(dir.file("lie.off"), "OFF\n3 10 0\n0 0 0\n1 0 0\n0 1 0\n3 0 1 2\n3 0 2 1\n");
    EXPECT_EQ(message_of<InputError>([&] { read_triangle_mesh(lie); }),
              lie + ": line 7: the file ends after 2 of the 10 faces declared on line 2");
}

namespace {

// The same two-triangle mesh (a quad with vertex_index lists of different widths) in the three PLY
// encodings, with extra properties and an extra element that must be skipped by their types.
std::string ply_fixture(const std::string& format) {
    std::string s = "ply\nformat " + format + " 1.0\ncomment fixture\n"
                    "element vertex 4\nproperty double x\nproperty float y\nproperty uchar red\n"
                    "property float z\nproperty list uchar short extra\nproperty int16 w\n"
                    "element face 1\nproperty uint8 flags\nproperty list ushort uint vertex_index\n"
                    "property float quality\n"
                    "element edge 1\nproperty int vertex1\nproperty int vertex2\n"
                    "end_header\n";
    const double xs[4] = {0.5, 1.5, 1.5, 0.5}, ys[4] = {-1, -1, 2, 2}, zs[4] = {3, 3, 3, 3.25};
    const bool big = format == "binary_big_endian";
    auto put = [&](const void* data, size_t n) {
        const char* c = static_cast<const char*>(data);
        if (big)
            for (size_t i = n; i-- > 0;) s.push_back(c[i]);
        else
            s.append(c, n);
    };
    if (format == "ascii") {
        for (int i = 0; i < 4; ++i) {
            std::ostringstream line;
            line << xs[i] << ' ' << ys[i] << " 200 " << zs[i] << " 2 7 -8 5\n";
            s += line.str();
        }
        s += "9 4 0 1 2 3 0.5\n1 2\n";
        return s;
    }
    for (int i = 0; i < 4; ++i) {
        const double x = xs[i];
        const float y = static_cast<float>(ys[i]), z = static_cast<float>(zs[i]);
        const uint8_t red = 200, n = 2;
        const int16_t extra[2] = {7, -8}, w = 5;
        put(&x, 8), put(&y, 4), put(&red, 1), put(&z, 4), put(&n, 1), put(&extra[0], 2), put(&extra[1], 2),
            put(&w, 2);
    }
    const uint8_t flags = 9;
    const uint16_t count = 4;
    put(&flags, 1), put(&count, 2);
    for (uint32_t v = 0; v < 4; ++v) put(&v, 4);
    const float quality = 0.5f;
    put(&quality, 4);
    const int32_t e0 = 1, e1 = 2;
    put(&e0, 4), put(&e1, 4);
    return s;
}

}  // namespace

TEST(MeshIo, PlyAllThreeEncodingsReadTheSameMesh) {
    TempDir dir;
    for (const std::string format : {"ascii", "binary_little_endian", "binary_big_endian"}) {
        SCOPED_TRACE(format);
        const TriangleMesh mesh = read_triangle_mesh(write_file(dir.file(format + ".PLY"), ply_fixture(format)));
        ASSERT_EQ(mesh.vertices.size(), 4u);
        ASSERT_EQ(mesh.triangles.size(), 2u);
        EXPECT_EQ(mesh.vertices[1], Vec3(1.5, -1, 3));
        EXPECT_EQ(mesh.vertices[3], Vec3(0.5, 2, 3.25));
        EXPECT_EQ(mesh.triangles[0], (std::array<uint32_t, 3>{0, 1, 2}));
        EXPECT_EQ(mesh.triangles[1], (std::array<uint32_t, 3>{0, 2, 3}));
    }
}

TEST(MeshIo, PlyErrorsNameTheElement) {
    TempDir dir;
    const std::string header = "ply\nformat binary_little_endian 1.0\nelement vertex 4\nproperty float x\n"
                               "property float y\nproperty float z\nelement face 2\n"
                               "property list uchar int vertex_indices\nend_header\n";
    std::string body;
    for (int i = 0; i < 12; ++i) put_f32(body, static_cast<float>(i));
    std::string faces = body;
    faces.push_back(3), put_u32(faces, 0), put_u32(faces, 1), put_u32(faces, 2);
    faces.push_back(3), put_u32(faces, 0), put_u32(faces, 9), put_u32(faces, 2);
    const std::string bad = write_file(dir.file("bad.ply"), header + faces);
    EXPECT_EQ(message_of<InputError>([&] { read_triangle_mesh(bad); }),
              bad + ": face 1: face index 9 is out of range (the file has 4 vertices)");
    // A header lie: 4 vertices and 2 faces declared, only the vertices and half a face present.
    const std::string lie = write_file(dir.file("lie.ply"), header + body + std::string("\x03\0\0\0\0", 5));
    EXPECT_EQ(message_of<IoError>([&] { read_triangle_mesh(lie); }),
              lie + ": truncated (the file ends in face 0 of the 2 the header declares)");
    const std::string ascii = write_file(dir.file("a.ply"), "ply\nformat ascii 1.0\nelement vertex 1\n"
                                                            "property float x\nproperty float y\n"
                                                            "property float z\nend_header\n0 0 oops\n");
    EXPECT_EQ(message_of<InputError>([&] { read_triangle_mesh(ascii); }), ascii + ": line 8: 'oops' is not a number");
    const std::string noz = write_file(dir.file("noz.ply"), "ply\nformat ascii 1.0\nelement vertex 1\n"
                                                            "property float x\nproperty float y\nend_header\n0 0\n");
    EXPECT_EQ(message_of<InputError>([&] { read_triangle_mesh(noz); }),
              noz + ": the vertex element has no property 'z'");
}

TEST(MeshIo, StlBinaryAsciiWeldingAndSolidHeader) {
    TempDir dir;
    // Binary whose header starts with "solid": the size decides.
    const std::string bin = write_file(dir.file("tet.stl"), binary_stl("solid fooled you", tetrahedron(), 4));
    const TriangleMesh a = read_triangle_mesh(bin);
    EXPECT_EQ(a.triangles.size(), 4u);
    EXPECT_EQ(a.vertices.size(), 4u);  // welded
    expect_valid_indices(a);
    std::string text = "solid tet\n";
    for (const auto& t : tetrahedron()) {
        text += "  facet normal 0 0 0\n    outer loop\n";
        for (const Vec3& p : t) {
            std::ostringstream line;
            // -0 must weld with 0.
            line << "      vertex " << (p.x() == 0 ? "-0" : "1") << ' ' << p.y() << ' ' << p.z() << "\n";
            text += line.str();
        }
        text += "    endloop\n  endfacet\n";
    }
    text += "endsolid tet\n";
    const TriangleMesh b = read_triangle_mesh(write_file(dir.file("tet_ascii.STL"), text));
    EXPECT_EQ(b.triangles.size(), 4u);
    EXPECT_EQ(b.vertices.size(), 4u);
    for (size_t f = 0; f < 4; ++f)
        for (int c = 0; c < 3; ++c)
            EXPECT_EQ(a.vertices[a.triangles[f][c]], b.vertices[b.triangles[f][c]]) << f << " " << c;
}

TEST(MeshIo, StlTruncatedAndBadAscii) {
    TempDir dir;
    std::string bytes = binary_stl("binary", tetrahedron(), 10);  // 4 of 10 triangles present
    const std::string path = write_file(dir.file("short.stl"), bytes);
    EXPECT_EQ(message_of<IoError>([&] { read_triangle_mesh(path); }),
              path + ": truncated (expected 500 bytes of triangles, found 200)");
    // The same with a header that begins with "solid": still a (truncated) binary STL, not ASCII.
    const std::string solid = write_file(dir.file("short_solid.stl"), binary_stl("solid x", tetrahedron(), 10));
    EXPECT_EQ(message_of<IoError>([&] { read_triangle_mesh(solid); }),
              solid + ": truncated (expected 500 bytes of triangles, found 200)");
    const std::string extra = write_file(dir.file("extra.stl"), binary_stl("binary", tetrahedron(), 3));
    EXPECT_EQ(message_of<InputError>([&] { read_triangle_mesh(extra); }),
              extra + ": the header declares 3 triangles (150 bytes) but 200 bytes of triangle data follow it");
    std::vector<std::array<Vec3, 3>> nan = tetrahedron();
    nan[2][1].y() = std::numeric_limits<double>::quiet_NaN();
    const std::string nan_path = write_file(dir.file("nan.stl"), binary_stl("x", nan, 4));
    EXPECT_EQ(message_of<InputError>([&] { read_triangle_mesh(nan_path); }),
              nan_path + ": face 2: a vertex coordinate is not finite");
    const std::string ascii = write_file(dir.file("a.stl"), "solid s\nfacet normal 0 0 1\nouter loop\n"
                                                            "vertex 0 0 0\nvertex 1 0 0\nendloop\nendfacet\n");
    EXPECT_EQ(message_of<InputError>([&] { read_triangle_mesh(ascii); }),
              ascii + ": line 7: the facet begun on line 2 has 2 vertices (3 needed)");
}

TEST(MeshIo, MissingFileAndUnknownExtension) {
    TempDir dir;
    const std::string missing = dir.file("nothing.obj");
    EXPECT_EQ(message_of<IoError>([&] { read_triangle_mesh(missing); }), missing + ": no such file");
    const std::string other = write_file(dir.file("mesh.xyz"), "1 2 3\n");
    EXPECT_NE(message_of<InputError>([&] { read_triangle_mesh(other); }).find(other + ": unknown mesh format"),
              std::string::npos);
    EXPECT_TRUE(is_mesh_path("a/B.OBJ"));
    EXPECT_TRUE(is_mesh_path("x.Ply"));
    EXPECT_FALSE(is_mesh_path("x.vdb"));
    EXPECT_FALSE(is_mesh_path("stl"));
}

TEST(MeshIo, PlyWriterRoundTripsAndLeavesNoTemporaryFile) {
    TempDir dir;
    TriangleMesh mesh;
    mesh.vertices = {Vec3(0, 0, 0), Vec3(1.25, 0, 0), Vec3(0, 2.5, 0), Vec3(0, 0, -3)};
    mesh.triangles = {{0, 2, 1}, {0, 1, 3}, {0, 3, 2}, {1, 2, 3}};
    const std::string path = dir.file("out.ply");
    write_triangle_mesh_ply(mesh, path);
    const TriangleMesh back = read_triangle_mesh(path);
    EXPECT_EQ(back.vertices, mesh.vertices);
    EXPECT_EQ(back.triangles, mesh.triangles);
    std::ifstream in(path, std::ios::binary);
    std::string header((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
    EXPECT_NE(header.find("format binary_little_endian 1.0"), std::string::npos);
    EXPECT_EQ(std::distance(fs::directory_iterator(dir.path()), fs::directory_iterator()), 1);
    TriangleMesh broken = mesh;
    broken.triangles.push_back({0, 1, 7});
    const std::string other = dir.file("broken.ply");
    EXPECT_THROW(write_triangle_mesh_ply(broken, other), InputError);
    EXPECT_FALSE(fs::exists(other));
}

TEST(MeshIo, RealMeshesMatchTheManifest) {
    struct Case {
        const char* file;
        size_t triangles;
        size_t vertices;  // 0: not stated
    };
    const Case cases[] = {
        {"mesh/bunny.obj", 3674, 1839},
        {"mesh/elephant.off", 5558, 2775},
        {"mesh/lever.stl", 774, 377},
        {"mesh/bad-stl-tardis.stl", 3636, 1796},
        {"mesh/adns2610_dev_circuit_inv.stl", 900, 424},
        {"mesh/terrain.stl", 3498, 1813},
        {"soup/homer_soup.stl", 10349, 31047},
        {"broken/bull_nonmanifold_holes.off", 12296, 6204},
    };
    for (const Case& c : cases) {
        SCOPED_TRACE(c.file);
        const TriangleMesh mesh = read_triangle_mesh(kData + "/" + c.file);
        EXPECT_EQ(mesh.triangles.size(), c.triangles);
        if (c.vertices) EXPECT_EQ(mesh.vertices.size(), c.vertices);
        expect_valid_indices(mesh);
    }
    // lever.stl's bbox per MANIFEST: proves the "solid" header did not send it to the ASCII reader.
    const Box3 lever = read_triangle_mesh(kData + "/mesh/lever.stl").bounds();
    EXPECT_NEAR(lever.min().x(), -163.057, 1e-3);
    EXPECT_NEAR(lever.max().z(), 42.3166, 1e-3);
}

TEST(MeshIo, ReferenceAndFacetPlysMatchTheirHeaders) {
    size_t files = 0;
    for (const char* folder : {"csg", "soup", "broken", "vdb"}) {
        for (const auto& entry : fs::directory_iterator(kData + "/" + folder)) {
            const std::string name = entry.path().filename().string();
            if (entry.path().extension() != ".ply") continue;
            SCOPED_TRACE(name);
            // The header's counts, read independently of the reader.
            std::ifstream in(entry.path(), std::ios::binary);
            std::string line;
            size_t nv = 0, nf = 0;
            while (std::getline(in, line) && line != "end_header") {
                std::istringstream words(line);
                std::string w, element;
                size_t n = 0;
                if (words >> w >> element >> n && w == "element") (element == "vertex" ? nv : nf) = n;
            }
            const TriangleMesh mesh = read_triangle_mesh(entry.path().string());
            EXPECT_EQ(mesh.vertices.size(), nv);
            EXPECT_EQ(mesh.triangles.size(), nf);  // all triangles in these files
            expect_valid_indices(mesh);
            ++files;
        }
    }
    EXPECT_GE(files, 14u);  // 5 ref + 5 facets (csg), homer.ref, bull.ref, fandisk.ref, skull_ct.ref
}
