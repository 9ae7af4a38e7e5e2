// OpenSCAD .csg input: the parser, the conversion against analytic answers, and the shared OpenSCAD references.
#include <gtest/gtest.h>

#include <cstdlib>

#include "test_helpers.h"

#include <chrono>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <random>
#include <sstream>

#include "rangequad/acquire/acquire.h"
#include "rangequad/core/error.h"
#include "rangequad/io/mesh_io.h"
#include "rangequad/scene/csg_source.h"
#include "rangequad/scene/load_scene.h"
#include "rangequad/scene/mesh_source.h"
#include "rangequad/scene/openscad.h"
#include "rangequad/scene/openscad_surface.h"
#include "rangequad/scene/openscad_text.h"
#include "rangequad/scene/mesh_analysis.h"
#include "test_files.h"

using namespace rangequad;

namespace {

constexpr double kPi = 3.14159265358979323846;

std::string error_of(const std::string& text, const OpenScadOptions& o = {}) {
    try {
        parse_openscad_csg(text, "m.csg", o);
    } catch (const InputError& e) {
        return e.what();
    }
    return "(no error)";
}

double f(const SdfNodePtr& n, double x, double y, double z) { return n->evaluate(Vec3(x, y, z)); }

// Every hit along a ray through the source.
std::vector<Vec3> hits_along(const CsgSource& s, const Vec3& origin, const Vec3& dir) {
    std::vector<RayHit> hits;
    Ray r{origin, dir.normalized()};
    s.intersect_all(r, 0.0, 1e9, hits);
    std::vector<Vec3> out;
    for (const auto& h : hits) out.push_back(r.at(h.t));
    return out;
}

using test::compare_renderings;
using Agreement = test::RenderAgreement;

// Renders the .csg and a mesh through identical cameras framed on the mesh.
Agreement against_mesh(const std::string& csg, const std::string& ply, const OpenScadOptions& o, double* diagonal) {
    const std::string dir = RQ_SHARED_DATA_DIR "/csg/";
    CsgSource ours(read_openscad_csg(dir + csg, o), csg);
    TriangleMesh mesh = read_triangle_mesh(dir + ply);
    const Box3 box = mesh.bounds();
    const auto ref = make_mesh_source(std::move(mesh));
    AcquisitionOptions ao;
    ao.resolution = 64;
    ao.views = 6;
    ao.frame = box;
    *diagonal = box.diagonal().norm();
    return compare_renderings(acquire_range_images(ours, ao), acquire_range_images(*ref, ao), 0.005 * *diagonal);
}

}  // namespace

// ---------------------------------------------------------------- parser

TEST(OpenScadParser, NumbersInEverySpelling) {
    const auto st = parse_openscad_statements(
        "f(1, 1.0, 1e-3, -0, .5, 2.5E+2, -7, true, false, undef, \"a\\\"b\", [1, [2, -3]], []);", "m.csg");
    ASSERT_EQ(st.size(), 1u);
    const auto& a = st[0].arguments;
    ASSERT_EQ(a.size(), 13u);
    EXPECT_EQ(a[0].value.number, 1.0);
    EXPECT_EQ(a[1].value.number, 1.0);
    EXPECT_EQ(a[2].value.number, 1e-3);
    EXPECT_EQ(a[3].value.number, 0.0);
    EXPECT_TRUE(std::signbit(a[3].value.number));
    EXPECT_EQ(a[4].value.number, 0.5);
    EXPECT_EQ(a[5].value.number, 250.0);
    EXPECT_EQ(a[6].value.number, -7.0);
    EXPECT_EQ(a[7].value.kind, ScadValue::Kind::Bool);
    EXPECT_TRUE(a[7].value.boolean);
    EXPECT_FALSE(a[8].value.boolean);
    EXPECT_EQ(a[9].value.kind, ScadValue::Kind::Undef);
    EXPECT_EQ(a[10].value.text, "a\"b");
    ASSERT_EQ(a[11].value.items.size(), 2u);
    EXPECT_EQ(a[11].value.items[1].items[1].number, -3.0);
    EXPECT_EQ(a[12].value.kind, ScadValue::Kind::Vector);
    EXPECT_TRUE(a[12].value.items.empty());
}

TEST(OpenScadParser, NestedGroupsCommentsNamedArgumentsAndModifiers) {
    const auto st = parse_openscad_statements(
        "// header\n/* block\n comment */ group() {\n  group() { cube(size = [1, 2, 3], center = true); }\n"
        "  *sphere(r = 1); %sphere(2); #cylinder($fn = 8, h = 1, r1 = 1, r2 = 0);\n  group();\n};\n",
        "m.csg");
    ASSERT_EQ(st.size(), 1u);
    ASSERT_EQ(st[0].children.size(), 5u);
    EXPECT_EQ(st[0].line, 3);
    const auto& cube = st[0].children[0].children[0];
    EXPECT_EQ(cube.name, "cube");
    EXPECT_EQ(cube.line, 4);
    EXPECT_EQ(cube.arguments[0].name, "size");
    EXPECT_EQ(cube.arguments[1].value.boolean, true);
    EXPECT_EQ(st[0].children[1].modifier, '*');
    EXPECT_EQ(st[0].children[2].modifier, '%');
    EXPECT_EQ(st[0].children[3].modifier, '#');
    EXPECT_EQ(st[0].children[3].arguments[0].name, "$fn");
    EXPECT_TRUE(st[0].children[4].children.empty());
    // `*` and `%` drop their statement: only the cube and the cone remain.
    const SdfNodePtr n = parse_openscad_csg("group() { cube(1); *sphere(5); %sphere(5); }", "m.csg");
    EXPECT_GT(f(n, 3, 0, 0), 1.0);
}

TEST(OpenScadParser, MalformedTextNamesLineAndColumn) {
    EXPECT_EQ(error_of("cube(1);\n  cube(size = [1, 2 3]);"), "m.csg: line 2, column 21: expected ',' or ']', found number 3");
    EXPECT_EQ(error_of("group() {\n cube(1);\n"), "m.csg: line 3, column 1: expected '}', found end of file");
    EXPECT_EQ(error_of("cube(1)\nsphere(1);"), "m.csg: line 2, column 1: expected ';' or '{', found 'sphere'");
    EXPECT_EQ(error_of("cube(1);\n/* open"), "m.csg: line 2, column 1: unterminated /* comment");
    EXPECT_EQ(error_of("text(\"abc);"), "m.csg: line 1, column 6: unterminated string");
    EXPECT_EQ(error_of("cube(1e+);"), "m.csg: line 1, column 6: malformed number '1e+'");
    EXPECT_EQ(error_of("cube(@);"), "m.csg: line 1, column 6: unexpected character '@'");
    EXPECT_EQ(error_of("cube(size = foo);"), "m.csg: line 1, column 13: expected a value, found 'foo'");
}

TEST(OpenScadParser, UnsupportedConstructsNameConstructAndLine) {
    // Files the model reads are looked for beside it (here: the working folder, which has none of them).
    EXPECT_EQ(error_of("group() {\n  cube(1);\n  import(file = \"no_such_part.stl\");\n}"),
              "m.csg: line 3: import(): cannot find no_such_part.stl");
    EXPECT_EQ(error_of("surface(file = \"no_such_map.dat\");"), "m.csg: line 1: surface(): cannot find no_such_map.dat");
    EXPECT_EQ(error_of("\nlinear_extrude(height = 1) { text(\"hi\", direction = \"ttb\"); }"),
              "m.csg: line 2: text(): text(): direction \"ttb\" is not supported (left to right, \"ltr\", only)");
    EXPECT_EQ(error_of("projection(cut = false) { cube(1); }"),
              "m.csg: line 1: projection(): a 2D shape outside linear_extrude / rotate_extrude (only 3D models can be "
              "rendered)");
    EXPECT_EQ(error_of("resize(newsize = [1, 2, 3]) { cube(1); }"),
              "m.csg: line 1: resize() is not supported (resize needs the evaluated bounds of its children)");
    EXPECT_EQ(error_of("linear_extrude(height = 1) { offset(delta = 1) { square(1); } }"),
              "m.csg: line 1: offset() is not supported (sharp offsets (delta, chamfer); only the rounded offset r is "
              "supported)");
    EXPECT_EQ(error_of("frobnicate();"),
              "m.csg: line 1: frobnicate() is not supported (not part of the OpenSCAD CSG subset rangequad reads)");
    EXPECT_EQ(error_of("group() {\n square(2);\n}"),
              "m.csg: line 2: square(): a 2D shape outside linear_extrude / rotate_extrude (only 3D models can be "
              "rendered)");
    EXPECT_EQ(error_of("multmatrix([[1, 0, 0], [0, 1, 0, 0], [0, 0, 1, 0]]) { cube(1); }"),
              "m.csg: line 1: multmatrix(): m must be a 4x4 (or 3x4) matrix: row 0 has 3 entries");
    EXPECT_EQ(error_of("group();"), "m.csg: the model is empty (no 3D solid)");
    // A polygon OpenSCAD computed nothing for is empty, as in OpenSCAD's render (example023 without its fonts).
    EXPECT_EQ(error_of("linear_extrude(height = 1) { polygon(points = undef, paths = undef); }"),
              "m.csg: the model is empty (no 3D solid)");
    EXPECT_NO_THROW(parse_openscad_csg("cube(1); linear_extrude(height = 1) { polygon(points = undef); }", "m.csg"));
}

TEST(OpenScadParser, FragmentCountsFollowOpenScadsRule) {
    EXPECT_EQ(openscad_fragments(2, 0, 2, 12), 7);   // torus_shell_cut's outer circle (MANIFEST: a 7-gon)
    EXPECT_EQ(openscad_fragments(1, 0, 2, 12), 5);   // its inner circle
    EXPECT_EQ(openscad_fragments(7, 0, 2, 12), 22);  // its sweep
    EXPECT_EQ(openscad_fragments(25, 0, 2, 12), 30); // 360 / $fa wins
    EXPECT_EQ(openscad_fragments(5, 2, 2, 12), 3);   // $fn below 3
    EXPECT_EQ(openscad_fragments(5, 64, 2, 12), 64);
}

// ---------------------------------------------------------------- geometry against analytic answers

TEST(OpenScadGeometry, PrimitivePlacement) {
    const SdfNodePtr corner = parse_openscad_csg("cube(size = [2, 4, 6], center = false);", "m.csg");
    EXPECT_NEAR(f(corner, 1, 2, 3), -1.0, 1e-12);       // centre of the non-centred cube
    EXPECT_NEAR(f(corner, -0.5, 2, 3), 0.5, 1e-12);     // corner at the origin
    EXPECT_NEAR(f(corner, 1, 2, 6.25), 0.25, 1e-12);
    const SdfNodePtr centred = parse_openscad_csg("cube(size = 2, center = true);", "m.csg");
    EXPECT_NEAR(f(centred, 0, 0, 1.5), 0.5, 1e-12);
    const SdfNodePtr ball = parse_openscad_csg("sphere($fn = 6, r = 3);", "m.csg");
    EXPECT_NEAR(f(ball, 0, 4, 0), 1.0, 1e-12);          // smooth whatever $fn says
    const SdfNodePtr cyl = parse_openscad_csg("cylinder(h = 4, r1 = 1, r2 = 1, center = false);", "m.csg");
    EXPECT_NEAR(f(cyl, 0, 0, -0.5), 0.5, 1e-12);        // base at z = 0
    EXPECT_NEAR(f(cyl, 0, 0, 4.5), 0.5, 1e-12);
    EXPECT_NEAR(f(cyl, 2, 0, 2), 1.0, 1e-12);
    const SdfNodePtr cone = parse_openscad_csg("cylinder(h = 2, r1 = 2, r2 = 0, center = true);", "m.csg");
    EXPECT_LT(f(cone, 1.9, 0, -0.99), 0.0);
    EXPECT_GT(f(cone, 0.2, 0, 0.9), 0.0);               // r at z = 0.9 is 0.1
    EXPECT_NEAR(f(cone, 0, 0, -1.5), 0.5, 1e-12);
}

TEST(OpenScadGeometry, MultmatrixWithShearAndNonUniformScaleHitsTheMappedSurface) {
    Mat4 m;
    m << 2.0, 0.7, 0.0, 1.0,  //
        0.0, 0.5, 0.3, -2.0,  //
        0.2, 0.0, 3.0, 0.5,   //
        0, 0, 0, 1;
    std::ostringstream text;
    text << "multmatrix([[2, 0.7, 0, 1], [0, 0.5, 0.3, -2], [0.2, 0, 3, 0.5], [0, 0, 0, 1]]) { sphere(r = 1); }";
    CsgSource s(parse_openscad_csg(text.str(), "m.csg"), "m");
    const Mat4 inv = m.inverse();
    std::mt19937 rng(7);
    std::uniform_real_distribution<double> u(-1, 1);
    int hits = 0;
    for (int i = 0; i < 200; ++i) {
        const Vec3 target = transform_point(m, 0.9 * Vec3(u(rng), u(rng), u(rng)).normalized() * std::abs(u(rng)));
        const Vec3 dir = Vec3(u(rng), u(rng), u(rng)).normalized();
        for (const Vec3& p : hits_along(s, target - 20 * dir, dir)) {
            EXPECT_NEAR(transform_point(inv, p).norm(), 1.0, 1e-6);
            ++hits;
        }
    }
    EXPECT_GE(hits, 400);  // every ray passes through the inside: two hits each
}

TEST(OpenScadGeometry, DifferenceAndIntersection) {
    const SdfNodePtr d = parse_openscad_csg(
        "difference() { cube(size = 4, center = true); cylinder(h = 10, r1 = 1, r2 = 1, center = true); }", "m.csg");
    EXPECT_GT(f(d, 0, 0, 0), 0.0);
    EXPECT_LT(f(d, 1.5, 0, 0), 0.0);
    CsgSource ds(d, "d");
    const auto along_x = hits_along(ds, Vec3(-5, 0, 0), Vec3::UnitX());
    ASSERT_EQ(along_x.size(), 4u);
    EXPECT_NEAR(along_x[0].x(), -2, 1e-7);
    EXPECT_NEAR(along_x[1].x(), -1, 1e-7);
    EXPECT_NEAR(along_x[2].x(), 1, 1e-7);
    EXPECT_NEAR(along_x[3].x(), 2, 1e-7);
    const SdfNodePtr i = parse_openscad_csg("intersection() { cube(size = 4, center = true); sphere(r = 2.5); }", "m.csg");
    EXPECT_LT(f(i, 1.9, 0, 0), 0.0);
    EXPECT_GT(f(i, 1.9, 1.9, 0), 0.0);  // in the cube, outside the sphere
    CsgSource is(i, "i");
    const auto diag = hits_along(is, Vec3(-5, -5, -5), Vec3(1, 1, 1));
    ASSERT_EQ(diag.size(), 2u);
    EXPECT_NEAR(diag[0].norm(), 2.5, 1e-7);
}

TEST(OpenScadGeometry, HullOfEightSpheresIsARoundedBox) {
    std::ostringstream t;
    t << "hull() {";
    for (int k = 0; k < 8; ++k)
        t << "multmatrix([[1,0,0," << (k & 1 ? 3 : -3) << "],[0,1,0," << (k & 2 ? 2 : -2) << "],[0,0,1,"
          << (k & 4 ? 1 : -1) << "],[0,0,0,1]]) { sphere(r = 0.5); }";
    t << "}";
    const SdfNodePtr hull = parse_openscad_csg(t.str(), "m.csg");
    const SdfNodePtr truth = make_rounded_box(Vec3(7, 5, 3), 0.5);
    const double diag = Vec3(7, 5, 3).norm();
    std::mt19937 rng(3);
    std::uniform_real_distribution<double> u(-4, 4);
    double worst = 0.0;
    for (int i = 0; i < 5000; ++i) {
        const Vec3 p(u(rng), 0.7 * u(rng), 0.5 * u(rng));
        const double exact = truth->evaluate(p);
        if (std::abs(exact) < 0.05) worst = std::max(worst, std::abs(hull->evaluate(p) - exact));
    }
    std::printf("hull of 8 spheres vs rounded box near the surface: worst %.3g (%.3g%% of the diagonal)\n", worst,
                100 * worst / diag);
    EXPECT_LT(worst, 0.005 * diag);
    // Equal spheres take the exact path (make_rounded_hull): the signed distance everywhere within the box
    // grown by 5% (beyond it the box distance), not only near the surface, and no support-plane error.
    double worst_anywhere = 0.0;
    for (int i = 0; i < 2000; ++i) {
        const Vec3 p(0.95 * u(rng), 0.7 * u(rng), 0.45 * u(rng));
        worst_anywhere = std::max(worst_anywhere, std::abs(hull->evaluate(p) - truth->evaluate(p)));
    }
    EXPECT_LT(worst_anywhere, 1e-9);
}

// Flat and collinear sets of equal spheres: a rounded slab and a capsule, against their distances by hand.
TEST(OpenScadGeometry, HullOfEqualSpheresInAPlaneOrOnALine) {
    const SdfNodePtr slab = parse_openscad_csg(
        "hull() { sphere(r = 1); multmatrix([[1,0,0,4],[0,1,0,0],[0,0,1,0],[0,0,0,1]]) { sphere(r = 1); }"
        " multmatrix([[1,0,0,0],[0,1,0,3],[0,0,1,0],[0,0,0,1]]) { sphere(r = 1); }"
        " multmatrix([[1,0,0,4],[0,1,0,3],[0,0,1,0],[0,0,0,1]]) { sphere(r = 1); } }", "m.csg");
    EXPECT_NEAR(f(slab, 2, 1.5, 3), 2.0, 1e-12);                       // above the rectangle of centres
    EXPECT_NEAR(f(slab, 2, 1.5, 0), -1.0, 1e-12);                      // on it: one radius deep
    EXPECT_NEAR(f(slab, 5.2, 4.2, 0), std::sqrt(2 * 1.2 * 1.2) - 1.0, 1e-12);  // beyond a corner centre
    EXPECT_NEAR(f(slab, 6, 1, 0), 1.0, 1e-12);                         // beside an edge
    const SdfNodePtr capsule = parse_openscad_csg(
        "hull() { sphere(r = 0.5); multmatrix([[1,0,0,0],[0,1,0,0],[0,0,1,2],[0,0,0,1]]) { sphere(r = 0.5); }"
        " multmatrix([[1,0,0,0],[0,1,0,0],[0,0,1,1],[0,0,0,1]]) { sphere(r = 0.5); } }", "m.csg");
    EXPECT_NEAR(f(capsule, 2, 0, 1), 1.5, 1e-12);
    EXPECT_NEAR(f(capsule, 0, 0, 4), 1.5, 1e-12);
    EXPECT_NEAR(f(capsule, 0, 0, 1), -0.5, 1e-12);
}

TEST(OpenScadGeometry, ExtrusionsMatchAnalyticSolids) {
    const SdfNodePtr le = parse_openscad_csg("linear_extrude(height = 4, center = true) { circle(r = 1.5); }", "m.csg");
    const SdfNodePtr cyl = make_cylinder(1.5, 4);
    const SdfNodePtr re = parse_openscad_csg(
        "rotate_extrude(angle = 360) { multmatrix([[1,0,0,3],[0,1,0,0],[0,0,1,0],[0,0,0,1]]) { circle(r = 1); } }",
        "m.csg");
    const SdfNodePtr torus = make_torus(3, 1);
    std::mt19937 rng(5);
    std::uniform_real_distribution<double> u(-5, 5);
    for (int i = 0; i < 2000; ++i) {
        const Vec3 p(u(rng), u(rng), u(rng));
        EXPECT_NEAR(le->evaluate(p), cyl->evaluate(p), 1e-9);
        EXPECT_NEAR(re->evaluate(p), torus->evaluate(p), 1e-9);
    }
    // A half sweep keeps y >= 0 only.
    const SdfNodePtr half = parse_openscad_csg(
        "rotate_extrude(angle = 180) { multmatrix([[1,0,0,3],[0,1,0,0],[0,0,1,0],[0,0,0,1]]) { circle(r = 1); } }",
        "m.csg");
    EXPECT_LT(f(half, 0, 3, 0), 0.0);
    EXPECT_GT(f(half, 0, -3, 0), 0.0);
    // A polygon with a hole (even-odd), extruded.
    const SdfNodePtr ring = parse_openscad_csg(
        "linear_extrude(height = 1) { polygon(points = [[-2,-2],[2,-2],[2,2],[-2,2],[-1,-1],[1,-1],[1,1],[-1,1]], "
        "paths = [[0,1,2,3],[4,5,6,7]]); }",
        "m.csg");
    EXPECT_GT(f(ring, 0, 0, 0.5), 0.0);
    EXPECT_NEAR(f(ring, 1.5, 0, 0.5), -0.5, 1e-12);
    EXPECT_NEAR(f(ring, 0, 0, 0.5), 1.0, 1e-12);  // to the hole's edge
}

TEST(OpenScadGeometry, TwistedScaledExtrusionIsOneLipschitzAndTwistsClockwise) {
    const SdfNodePtr tw = parse_openscad_csg(
        "linear_extrude(height = 10, center = false, twist = 90, scale = [0.5, 0.8]) { square(size = [4, 1], center = true); }",
        "m.csg");
    // The bottom is the square; the top is rotated clockwise by 90 degrees (long side along y) and scaled.
    EXPECT_LT(f(tw, 1.8, 0, 0.01), 0.0);
    EXPECT_GT(f(tw, 0, 1.8, 0.01), 0.0);
    EXPECT_LT(f(tw, 0, 1.0, 9.99), 0.0);   // 4 * 0.5 / 2 = 1 half length... scaled by the x factor, along y
    EXPECT_GT(f(tw, 1.0, 0, 9.99), 0.0);
    std::mt19937 rng(11);
    std::uniform_real_distribution<double> u(-4, 12);
    double worst_ratio = 0.0;
    for (int i = 0; i < 20000; ++i) {
        const Vec3 p(0.5 * u(rng), 0.5 * u(rng), u(rng));
        const Vec3 q = p + 0.05 * Vec3(u(rng), u(rng), u(rng)).normalized();
        worst_ratio = std::max(worst_ratio, std::abs(tw->evaluate(p) - tw->evaluate(q)) / (p - q).norm());
    }
    EXPECT_LE(worst_ratio, 1.0 + 1e-6);
}

TEST(OpenScadGeometry, PolyhedronIsAnExactSolidEitherOrientation) {
    const std::string cube_faces =
        "polyhedron(points = [[0,0,0],[2,0,0],[2,2,0],[0,2,0],[0,0,2],[2,0,2],[2,2,2],[0,2,2]], "
        "faces = [[0,1,2,3],[4,5,1,0],[7,6,5,4],[5,6,2,1],[6,7,3,2],[7,4,0,3]], convexity = 1);";
    const SdfNodePtr p = parse_openscad_csg(cube_faces, "m.csg");
    const SdfNodePtr truth = make_transform(make_box(Vec3(2, 2, 2)), [] {
        Mat4 m = Mat4::Identity();
        m.topRightCorner<3, 1>() = Vec3(1, 1, 1);
        return m;
    }());
    std::mt19937 rng(2);
    std::uniform_real_distribution<double> u(-1, 3);
    for (int i = 0; i < 1000; ++i) {
        const Vec3 q(u(rng), u(rng), u(rng));
        EXPECT_NEAR(p->evaluate(q), truth->evaluate(q), 1e-9) << q.transpose();
    }
    EXPECT_EQ(error_of("polyhedron(points = [[0,0,0],[1,0,0],[0,1,0]], faces = [[0,1,5]]);"),
              "m.csg: line 1: polyhedron(): face 0 uses point 5.000000 of 3");
}

TEST(OpenScadGeometry, MinkowskiWithSphereRoundsABox) {
    const SdfNodePtr m = parse_openscad_csg("minkowski() { cube(size = [4, 2, 2], center = true); sphere(r = 0.5); }", "m.csg");
    const SdfNodePtr truth = make_rounded_box(Vec3(5, 3, 3), 0.5);
    std::mt19937 rng(9);
    std::uniform_real_distribution<double> u(-3, 3);
    double worst = 0.0;
    for (int i = 0; i < 3000; ++i) {
        const Vec3 p(u(rng), u(rng), u(rng));
        if (std::abs(truth->evaluate(p)) < 0.05) worst = std::max(worst, std::abs(m->evaluate(p) - truth->evaluate(p)));
    }
    EXPECT_LT(worst, 0.002 * Vec3(5, 3, 3).norm());
    // A non-convex solid offset by a sphere: f - r.
    const SdfNodePtr nc = parse_openscad_csg(
        "minkowski() { union() { cube(size = 2, center = true); multmatrix([[1,0,0,3],[0,1,0,0],[0,0,1,0],[0,0,0,1]]) "
        "{ cube(size = 2, center = true); } } sphere(r = 0.25); }", "m.csg");
    EXPECT_NEAR(f(nc, 0, 0, 1.5), 0.25, 1e-12);
    EXPECT_NEAR(f(nc, 1.5, 0, 0), 0.25, 1e-12);
}

// The offset of a difference's distance bound would plug the bore (the subtracted cylinder pokes out of the
// plate by 1, less than the radius 1.5): refused, naming the minkowski and the difference with their lines.
TEST(OpenScadGeometry, MinkowskiOfADifferenceIsRefusedNamingIt) {
    const std::string msg = error_of(
        "minkowski() {\n difference() {\n  cube(size = [10, 10, 4]);\n"
        "  multmatrix([[1,0,0,5],[0,1,0,5],[0,0,1,-1],[0,0,0,1]]) { cylinder(h = 6, r1 = 3, r2 = 3); }\n }\n"
        " sphere(r = 1.5);\n}");
    EXPECT_EQ(msg.rfind("m.csg: line 1: minkowski() is not supported (", 0), 0u) << msg;
    EXPECT_NE(msg.find("contains difference() at line 2"), std::string::npos) << msg;
    // The same parts rounded first and drilled afterwards are read.
    EXPECT_NO_THROW(parse_openscad_csg(
        "difference() { minkowski() { cube(size = [10, 10, 4]); sphere(r = 1.5); }\n"
        "multmatrix([[1,0,0,5],[0,1,0,5],[0,0,1,-3],[0,0,0,1]]) { cylinder(h = 10, r1 = 1.5, r2 = 1.5); } }", "m.csg"));
}

TEST(OpenScadGeometry, ScadWithoutOpenScadSaysWhatToDo) {
    OpenScadOptions o;
    o.openscad_program = "rangequad-no-such-openscad";
    const std::string path = RQ_SHARED_DATA_DIR "/csg/cone_box.scad";
    try {
        read_openscad_scad(path, o);
        FAIL() << "no error";
    } catch (const InputError& e) {
        EXPECT_NE(std::string(e.what()).find("install OpenSCAD"), std::string::npos) << e.what();
        EXPECT_NE(std::string(e.what()).find("export the model with `openscad -o model.csg"), std::string::npos);
    }
    EXPECT_EQ(scene_kind_of("a/B.SCAD"), SceneKind::OpenScad);
    EXPECT_EQ(scene_kind_of("a/b.csg"), SceneKind::OpenScadCsg);
}

// With the openscad program installed, a .scad file goes through OpenSCAD's own .csg export: the result must
// be the tree of the shipped export of the same model, evaluated at the same points.
TEST(OpenScadGeometry, ScadThroughOpenScadMatchesItsCsgExport) {
    if (std::system("command -v openscad >/dev/null 2>&1") != 0) GTEST_SKIP() << "openscad is not installed";
    for (const std::string name : {"sphere_bores", "cone_box", "torus_shell_cut"}) {
        const SdfNodePtr from_scad = read_openscad_scad(RQ_SHARED_DATA_DIR "/csg/" + name + ".scad");
        const SdfNodePtr from_csg = read_openscad_csg(RQ_SHARED_DATA_DIR "/csg/" + name + ".csg");
        const Box3 b = from_csg->bounds();
        ASSERT_TRUE(b.isApprox(from_scad->bounds(), 1e-9)) << name;
        for (int i = 0; i < 1000; ++i) {
            const Vec3 p = b.min() + b.sizes().cwiseProduct(Vec3(std::fmod(0.618034 * i, 1.0), std::fmod(0.414214 * i, 1.0),
                                                                  std::fmod(0.732051 * i, 1.0)));
            ASSERT_NEAR(from_scad->evaluate(p), from_csg->evaluate(p), 1e-9) << name << " at " << p.transpose();
        }
    }
}

// ---------------------------------------------------------------- against OpenSCAD's own exports

class OpenScadReference : public ::testing::TestWithParam<const char*> {};

TEST_P(OpenScadReference, SmoothReadingMatchesTheDenseExport) {
    const std::string name = GetParam();
    double diag = 0.0;
    const Agreement a = against_mesh(name + ".csg", name + ".ref.ply", {}, &diag);
    std::printf("%s vs ref.ply: %zu hits compared, %.3f%% beyond 0.5%% of the diagonal, worst %.3g (%.3g%% of "
                "diagonal), %.2f%% of %zu pixels differ in count\n",
                name.c_str(), a.compared, 100.0 * a.beyond() / std::max<size_t>(a.compared, 1), a.worst,
                100 * a.worst / diag, 100.0 * a.count_mismatch / std::max<size_t>(a.covered, 1), a.covered);
    EXPECT_GT(a.compared, 3000u);
    EXPECT_LT(double(a.beyond()), 0.01 * double(a.compared));
    EXPECT_LT(double(a.count_mismatch), 0.03 * double(a.covered));
}

INSTANTIATE_TEST_SUITE_P(SharedModels, OpenScadReference,
                         ::testing::Values("sphere_bores", "pavilion", "candle_stand", "torus_shell_cut", "cone_box"));

TEST(OpenScadReference, FacetsOptionMatchesOpenScadsCoarseRender) {
    double diag = 0.0;
    OpenScadOptions facets;
    facets.facets = true;
    const Agreement with = against_mesh("torus_shell_cut.csg", "torus_shell_cut.facets.ply", facets, &diag);
    const Agreement without = against_mesh("torus_shell_cut.csg", "torus_shell_cut.facets.ply", {}, &diag);
    std::printf("torus_shell_cut vs facets.ply: with --openscad-facets worst %.3g%% of diagonal, %.3f%% beyond 0.5%%, "
                "%.2f%% count mismatch; smooth: worst %.3g%%, %.3f%% beyond\n",
                100 * with.worst / diag, 100.0 * with.beyond() / with.compared, 100.0 * with.count_mismatch / with.covered,
                100 * without.worst / diag, 100.0 * without.beyond() / without.compared);
    EXPECT_LT(double(with.beyond()), 0.01 * double(with.compared));
    EXPECT_LT(double(with.count_mismatch), 0.03 * double(with.covered));
    EXPECT_LT(with.worst, 0.5 * without.worst);  // the facets are what makes the difference
}

// ---------------------------------------------------------------- benchmark (reported, not asserted)

TEST(OpenScadBenchmark, TwoHundredPrimitivesWithAndWithoutBvh) {
    std::ostringstream t;
    t << "union() {";
    for (int i = 0; i < 10; ++i)
        for (int j = 0; j < 20; ++j) {
            t << "multmatrix([[1,0,0," << 3 * i << "],[0,1,0," << 3 * j << "],[0,0,1,0],[0,0,0,1]]) { ";
            if ((i + j) % 2) t << "sphere(r = 1.2);";
            else t << "cylinder(h = 3, r1 = 1, r2 = 1, center = true);";
            t << " }";
        }
    t << "}";
    for (bool bvh : {false, true}) {
        OpenScadOptions o;
        o.bvh_unions = bvh;
        CsgSource s(parse_openscad_csg(t.str(), "grid.csg", o), "grid");
        AcquisitionOptions ao;
        ao.resolution = 100;
        ao.views = 6;
        AcquisitionReport rep;
        acquire_range_images(s, ao, &rep);
        std::printf("200-primitive union, %s: %zu hits in %.3f s = %.3g M hits/s\n", bvh ? "BVH" : "flat list", rep.hits,
                    rep.seconds, rep.hits / rep.seconds * 1e-6);
        EXPECT_GT(rep.hits, 0u);
    }
}

namespace {

// A 2 x 2 x 2 cube about the origin as OBJ text, its triangles wound outward (or all inward).
std::string cube_obj(bool inside_out) {
    std::string t;
    for (int i = 0; i < 8; ++i)
        t += "v " + std::to_string(i & 1 ? 1 : -1) + " " + std::to_string(i & 2 ? 1 : -1) + " " + std::to_string(i & 4 ? 1 : -1) + "\n";
    const int quads[6][4] = {{0, 2, 3, 1}, {4, 5, 7, 6}, {0, 1, 5, 4}, {2, 6, 7, 3}, {0, 4, 6, 2}, {1, 3, 7, 5}};
    for (const auto& q : quads) {
        const int a = q[0] + 1, b = q[1] + 1, c = q[2] + 1, d = q[3] + 1;
        if (inside_out) t += "f " + std::to_string(a) + " " + std::to_string(c) + " " + std::to_string(b) + "\nf " + std::to_string(a) + " " + std::to_string(d) + " " + std::to_string(c) + "\n";
        else t += "f " + std::to_string(a) + " " + std::to_string(b) + " " + std::to_string(c) + "\nf " + std::to_string(a) + " " + std::to_string(c) + " " + std::to_string(d) + "\n";
    }
    return t;
}

}  // namespace

TEST(OpenScadImport, ImportedMeshIsTheSolidItBounds) {
    const test::TestFolder dir("rq_scad_import");
    for (const bool inside_out : {false, true}) {
        std::ofstream(dir.path("cube.obj")) << cube_obj(inside_out);
        // The file name is relative to the .csg's folder, wherever the program runs.
        std::ofstream(dir.path("m.csg")) << "difference() {\n  import(file = \"cube.obj\", layer = \"\", origin = [0, 0], "
                                            "scale = 1, convexity = 2, $fn = 0, $fa = 12, $fs = 2, timestamp = 1);\n"
                                            "  sphere(r = 0.5);\n}\n";
        const SdfNodePtr root = read_openscad_csg(dir.path("m.csg"));
        // The exact distances of the cube minus the ball, on either side.
        EXPECT_NEAR(root->evaluate(Vec3(0, 0, 0)), 0.5, 1e-12) << inside_out;       // in the ball: removed
        EXPECT_NEAR(root->evaluate(Vec3(0.8, 0, 0)), -0.2, 1e-12) << inside_out;    // 0.2 inside the cube's face
        EXPECT_NEAR(root->evaluate(Vec3(2, 0.5, 0)), 1.0, 1e-12) << inside_out;     // 1 outside the face
        EXPECT_NEAR(root->evaluate(Vec3(2, 2, 1)), std::sqrt(2.0), 1e-12) << inside_out;  // off an edge
        EXPECT_NEAR(root->evaluate(Vec3(0.9, 0.9, 0.9)), -0.1, 1e-12) << inside_out;  // by a corner, inside
        Vec3 g;
        root->evaluate(Vec3(3, 0.2, -0.3), &g);
        EXPECT_NEAR((g - Vec3::UnitX()).norm(), 0.0, 1e-12);
        const Box3 box = root->bounds();
        EXPECT_NEAR((box.min() - Vec3::Constant(-1)).norm(), 0.0, 1e-12);
    }
    // A 2D file outside an extrusion, an unknown kind, a missing name: refused with the line.
    std::ofstream(dir.path("shape.dxf")) << "0\nEOF\n";
    std::ofstream(dir.path("part.3mf")) << "";
    auto error_in = [&](const std::string& text) {
        std::ofstream(dir.path("e.csg")) << text;
        try {
            read_openscad_csg(dir.path("e.csg"));
        } catch (const InputError& e) {
            return std::string(e.what());
        }
        return std::string("no error");
    };
    EXPECT_NE(error_in("cube(1);\nimport(file = \"shape.dxf\");").find("line 2: import(): a 2D file (.dxf)"), std::string::npos);
    EXPECT_NE(error_in("import(file = \"part.3mf\");").find("line 1: import() is not supported (import of .3mf files"), std::string::npos);
    EXPECT_NE(error_in("import(convexity = 3);").find("line 1: import(): file must name a file"), std::string::npos);
}

TEST(OpenScadSurface, HeightMapSolidIsBuiltAsOpenScadBuildsIt) {
    const test::TestFolder dir("rq_scad_surface");
    // 3 rows of 4 heights, a comment and a blank line, CRLF endings.
    const double z[3][4] = {{1, 2, 3, 4}, {2, 5, 1, 0.5}, {3, 3, 2, 1}};
    std::ofstream(dir.path("h.dat")) << "# a height map\r\n1 2 3 4\r\n\r\n2\t5 1 0.5\r\n3 3 2 1\r\n";
    for (const bool center : {false, true}) {
        const TriangleMesh m = read_openscad_surface(dir.path("h.dat"), center);
        const MeshAnalysis a = analyze_mesh(m);
        EXPECT_TRUE(a.is_clean_closed_manifold()) << a.summary();
        // The bottom is at min(0, lowest - 1) = -0.5; over each cell the four triangles about the mean of its
        // corners hold exactly the mean of the corners' heights above it.
        double volume = 0;
        for (int i = 0; i < 2; ++i)
            for (int j = 0; j < 3; ++j) volume += 0.25 * (z[i][j] + z[i][j + 1] + z[i + 1][j] + z[i + 1][j + 1]) + 0.5;
        EXPECT_NEAR(a.signed_volume, volume, 1e-12);
        const Box3 b = m.bounds();
        const Vec3 lo = center ? Vec3(-1.5, -1, -0.5) : Vec3(0, 0, -0.5), hi = center ? Vec3(1.5, 1, 5) : Vec3(3, 2, 5);
        EXPECT_NEAR((b.min() - lo).norm(), 0.0, 1e-12);
        EXPECT_NEAR((b.max() - hi).norm(), 0.0, 1e-12);
    }
    // Heights of 1 and more keep the bottom at 0; lower ones put it 1 below the lowest.
    std::ofstream(dir.path("high.dat")) << "4 5\n6 1\n";
    EXPECT_NEAR(read_openscad_surface(dir.path("high.dat"), false).bounds().min().z(), 0.0, 1e-12);
    std::ofstream(dir.path("low.dat")) << "-2 0\n0 0\n";
    EXPECT_NEAR(read_openscad_surface(dir.path("low.dat"), false).bounds().min().z(), -3.0, 1e-12);
    auto error_of_file = [&](const std::string& text) {
        std::ofstream(dir.path("bad.dat")) << text;
        try {
            read_openscad_surface(dir.path("bad.dat"), false);
        } catch (const InputError& e) {
            return std::string(e.what());
        }
        return std::string("no error");
    };
    EXPECT_NE(error_of_file("1 2 3\n# note\n1 2\n").find("line 3: 2 heights, but the first row (line 1) has 3"), std::string::npos);
    EXPECT_NE(error_of_file("1 2\n1 x\n").find("line 2: 'x' is not a finite number"), std::string::npos);
    EXPECT_NE(error_of_file("1 2 3\n").find("at least 2 rows of 2 numbers"), std::string::npos);
    EXPECT_THROW(read_openscad_surface(dir.path("missing.dat"), false), IoError);
}

namespace {

// The x range of the vertices of an ASCII or binary STL (OpenSCAD writes ASCII).
std::pair<double, double> stl_x_range(const std::string& path) {
    const TriangleMesh m = read_triangle_mesh(path);
    const Box3 b = m.bounds();
    return {b.min().x(), b.max().x()};
}

double ring_area(const std::vector<Vec2>& r) {
    double a = 0;
    for (size_t i = 0; i < r.size(); ++i) {
        const Vec2 &p = r[i], &q = r[(i + 1) % r.size()];
        a += p.x() * q.y() - q.x() * p.y();
    }
    return 0.5 * a;
}

}  // namespace

TEST(OpenScadText, AlignmentAndErrors) {
    TextLayoutOptions t;
    t.text = "Hi there";
    const TextOutlines left = layout_openscad_text(t);
    ASSERT_EQ(left.glyphs.size(), 7u);  // the space has no outline
    EXPECT_TRUE(std::filesystem::exists(left.font_file));
    auto bounds = [](const TextOutlines& o) {
        Box2 b;
        for (const auto& g : o.glyphs)
            for (const auto& r : g)
                for (const Vec2& p : r) b.extend(p);
        return b;
    };
    const Box2 bl = bounds(left);
    EXPECT_GT(bl.min().x(), -0.5);  // a small left bearing at most
    EXPECT_NEAR(bl.min().y(), 0.0, 0.3);  // sits on the baseline (no descender in "Hi there")
    // valign center puts the outlines' bounds about the baseline (OpenSCAD's offset is 1000 / 1024 of the
    // centre's height, as its advances); halign right ends them near 0; size scales.
    t.valign = "center";
    t.halign = "right";
    const Box2 bc = bounds(layout_openscad_text(t));
    EXPECT_NEAR(bc.min().y() + bc.max().y(), (bl.min().y() + bl.max().y()) * (1.0 - 1000.0 / 1024.0), 1e-9);
    EXPECT_NEAR(bc.max().x() - bc.min().x(), bl.max().x() - bl.min().x(), 1e-9);
    EXPECT_LT(bc.max().x(), 0.5);
    t.size = 20;
    const Box2 b20 = bounds(layout_openscad_text(t));
    EXPECT_NEAR(b20.sizes().y(), 2 * bc.sizes().y(), 1e-9);
    // A glyph with a counter: outer and inner contours of opposite orientation, so even-odd leaves the hole.
    t = {};
    t.text = "O";
    const TextOutlines o = layout_openscad_text(t);
    ASSERT_EQ(o.glyphs.size(), 1u);
    ASSERT_EQ(o.glyphs[0].size(), 2u);
    EXPECT_LT(ring_area(o.glyphs[0][0]) * ring_area(o.glyphs[0][1]), 0.0);
    t.text = "bad \xff byte";
    EXPECT_THROW(layout_openscad_text(t), InputError);
    t.text = "ok";
    t.halign = "middle";
    EXPECT_THROW(layout_openscad_text(t), InputError);
}

TEST(OpenScadText, GlyphsStandWhereOpenScadPutsThem) {
    if (std::system("command -v openscad >/dev/null 2>&1") != 0) GTEST_SKIP() << "the openscad program is not installed";
    const test::TestFolder dir("rq_scad_text");
    // Straight-sided capitals: the render's extreme vertices are the outlines' own, so the layout (scale,
    // advances, bearings, alignment) must agree to the render's printed precision.
    for (const std::string& args : {std::string("\"H\", size = 10"), std::string("\"HIHI\", size = 7, spacing = 1.3"),
                                    std::string("\"TEXT\", size = 5, halign = \"center\", valign = \"top\"")}) {
        std::ofstream(dir.path("t.scad")) << "linear_extrude(height = 1) text(" << args << ");\n";
        ASSERT_EQ(std::system(("openscad -o " + dir.path("t.stl") + " " + dir.path("t.scad") + " >/dev/null 2>&1").c_str()), 0);
        ASSERT_EQ(std::system(("openscad -o " + dir.path("t.csg") + " " + dir.path("t.scad") + " >/dev/null 2>&1").c_str()), 0);
        const auto [lo, hi] = stl_x_range(dir.path("t.stl"));
        const SdfNodePtr ours = read_openscad_csg(dir.path("t.csg"));
        const Box3 b = ours->bounds();
        // The bounds of the extrusion are the outlines' box.
        EXPECT_NEAR(b.min().x(), lo, 2e-3) << args;
        EXPECT_NEAR(b.max().x(), hi, 2e-3) << args;
        const TriangleMesh stl = read_triangle_mesh(dir.path("t.stl"));
        EXPECT_NEAR(b.min().y(), stl.bounds().min().y(), 2e-3) << args;
        EXPECT_NEAR(b.max().y(), stl.bounds().max().y(), 2e-3) << args;
    }
}

TEST(OpenScadImport, DxfLayerInAnExtrusionWithOriginAndScale) {
    const test::TestFolder dir("rq_scad_dxf");
    // Layer "plate": a 10 x 10 square of four LINEs; layer "hole": a CIRCLE of radius 2 about its centre.
    std::string dxf = "0\nSECTION\n2\nENTITIES\n";
    const double square[5][2] = {{0, 0}, {10, 0}, {10, 10}, {0, 10}, {0, 0}};
    for (int i = 0; i < 4; ++i)
        dxf += "0\nLINE\n8\nplate\n10\n" + std::to_string(square[i][0]) + "\n20\n" + std::to_string(square[i][1]) +
               "\n11\n" + std::to_string(square[i + 1][0]) + "\n21\n" + std::to_string(square[i + 1][1]) + "\n";
    dxf += "0\nCIRCLE\n8\nhole\n10\n5\n20\n5\n40\n2\n0\nENDSEC\n0\nEOF\n";
    std::ofstream(dir.path("part.dxf")) << dxf;
    std::ofstream(dir.path("m.csg"))
        << "difference() {\n"
           "  linear_extrude(height = 2, center = false, convexity = 1, scale = [1, 1], $fn = 0, $fa = 12, $fs = 2) {\n"
           "    import(file = \"part.dxf\", layer = \"plate\", origin = [5, 5], scale = 2, convexity = 1, $fn = 0, $fa = 12, $fs = 2, timestamp = 1);\n"
           "  }\n"
           "  linear_extrude(height = 40, center = true) { import(file = \"part.dxf\", layer = \"hole\", origin = [5, 5], scale = 2, $fn = 64); }\n"
           "}\n";
    const SdfNodePtr root = read_openscad_csg(dir.path("m.csg"));
    // The plate is (square - origin) x scale: [-10, 10]^2, 2 thick, with a hole of radius 4 (a 64-gon) at 0.
    const Box3 b = root->bounds();
    EXPECT_NEAR(b.min().x(), -10.0, 1e-9);
    EXPECT_NEAR(b.max().y(), 10.0, 1e-9);
    EXPECT_GT(root->evaluate(Vec3(0, 0, 1)), 3.9);       // in the hole
    EXPECT_NEAR(root->evaluate(Vec3(7, 0, 1)), -1.0, 1e-6);  // 1 below the top and bottom, 3 from the rim and edge
    EXPECT_NEAR(root->evaluate(Vec3(12, 0, 1)), 2.0, 1e-6);  // 2 beyond the side
    // 2D files in 3D, and other 2D kinds, are refused by line.
    std::ofstream(dir.path("e.csg")) << "linear_extrude(height = 1) { import(file = \"part.svg\"); }\n";
    std::ofstream(dir.path("part.svg")) << "<svg/>";
    try {
        read_openscad_csg(dir.path("e.csg"));
        ADD_FAILURE() << "no error";
    } catch (const InputError& e) {
        EXPECT_NE(std::string(e.what()).find("line 1: import() is not supported (2D import of .svg files"), std::string::npos) << e.what();
    }
}

TEST(OpenScadGeometry, ProjectionIsTheShadowOrTheSlice) {
    // A ball of radius 2 about (1, 0, 5) casts a disk of radius 2 about (1, 0); a torus (ring radius 3, tube 1,
    // about the origin in the xz plane after the rotation) is cut at z = 0 into two disks of radius 1 at x = +-3.
    const SdfNodePtr root = parse_openscad_csg(
        "linear_extrude(height = 1) { projection(cut = false) { multmatrix([[1, 0, 0, 1], [0, 1, 0, 0], [0, 0, 1, 5], [0, 0, 0, 1]]) { sphere(r = 2); } } }\n"
        "multmatrix([[1, 0, 0, 20], [0, 1, 0, 0], [0, 0, 1, 0], [0, 0, 0, 1]]) { linear_extrude(height = 1) { projection(cut = true) {"
        " multmatrix([[1, 0, 0, 0], [0, 0, -1, 0], [0, 1, 0, 0], [0, 0, 0, 1]]) { rotate_extrude() { multmatrix([[1, 0, 0, 3], [0, 1, 0, 0], [0, 0, 1, 0], [0, 0, 0, 1]]) { circle(r = 1); } } } } } }\n",
        "m.csg");
    // Outside the shadow the projection of an exact distance is the exact 2D distance, here up to the grid's
    // cell (1/384 of the 4-unit box) and the sqrt(2) the interpolation is divided by.
    const double cell = 4.0 / 384;
    EXPECT_NEAR(root->evaluate(Vec3(6, 0, 0.5)), 3.0, 2 * cell);
    EXPECT_NEAR(root->evaluate(Vec3(1, -4, 0.5)), 2.0, 2 * cell);
    EXPECT_NEAR(root->evaluate(Vec3(2.5, 0, 0.5)), -0.5 / std::sqrt(2.0), 2 * cell);  // inside: the depth, reduced
    EXPECT_LT(root->evaluate(Vec3(1, 1.9, 0.5)), 0.0);
    EXPECT_GT(root->evaluate(Vec3(1, 2.1, 0.5)), 0.0);
    // The torus's slice: inside the disks about (20 +- 3, 0), outside between them.
    EXPECT_LT(root->evaluate(Vec3(23, 0.9, 0.5)), 0.0);
    EXPECT_GT(root->evaluate(Vec3(23, 1.1, 0.5)), 0.0);
    EXPECT_NEAR(root->evaluate(Vec3(20, 0, 0.5)), 2.0, 1e-9);  // 2 from either disk
    EXPECT_LT(root->evaluate(Vec3(17, 0, 0.5)), 0.0);
    const Box3 b = root->bounds();
    EXPECT_NEAR(b.min().x(), -1.0, 1e-9);
    EXPECT_NEAR(b.min().y(), -2.0, 1e-9);
}

TEST(OpenScadGeometry, ManyEdgedPolygonsGiveTheBruteForceDistance) {
    // A wavy 300-gon with a 150-gon hole (an index is used above 32 edges) against the sum over every edge.
    std::vector<std::vector<Vec2>> rings(2);
    for (int i = 0; i < 300; ++i) {
        const double a = 2 * 3.14159265358979 * i / 300, r = 10 + 1.5 * std::sin(7 * a);
        rings[0].push_back(Vec2(r * std::cos(a), r * std::sin(a)));
    }
    for (int i = 0; i < 150; ++i) {
        const double a = 2 * 3.14159265358979 * i / 150;
        rings[1].push_back(Vec2(2 + 3 * std::cos(a), 1 + 2 * std::sin(a)));
    }
    const Sdf2Ptr poly = make_polygon_2d(rings);
    auto brute = [&](const Vec2& p) {
        double d2 = 1e300;
        bool inside = false;
        for (const auto& ring : rings)
            for (size_t i = 0, j = ring.size() - 1; i < ring.size(); j = i++) {
                const Vec2 &a = ring[j], &b = ring[i], e = b - a, w = p - a;
                const double t = std::clamp(w.dot(e) / e.squaredNorm(), 0.0, 1.0);
                d2 = std::min(d2, (w - t * e).squaredNorm());
                if ((a.y() > p.y()) != (b.y() > p.y()) && p.x() < a.x() + (p.y() - a.y()) / (b.y() - a.y()) * (b.x() - a.x()))
                    inside = !inside;
            }
        return inside ? -std::sqrt(d2) : std::sqrt(d2);
    };
    std::mt19937 rng(7);
    std::uniform_real_distribution<double> u(-14, 14);
    for (int k = 0; k < 5000; ++k) {
        // Also points at the vertices' heights, where a ray passes through a vertex.
        const Vec2 p = k % 5 == 0 ? Vec2(u(rng), rings[k % 2][size_t(k) % rings[k % 2].size()].y()) : Vec2(u(rng), u(rng));
        ASSERT_EQ(poly->evaluate(p), brute(p)) << p.transpose();
    }
}
