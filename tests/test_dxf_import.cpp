// The DXF reader of OpenSCAD's 2D import(): small files written here against analytic areas and bounds,
// malformed and corrupted files, and the DXF examples shipped with OpenSCAD against OpenSCAD itself.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <fstream>
#include <random>
#include <sstream>

#include "rangequad/core/error.h"
#include "rangequad/scene/dxf_import.h"
#include "test_files.h"

using namespace rangequad;
using rangequad::test::message_of;
using rangequad::test::TestFolder;

namespace {

constexpr double kPi = 3.14159265358979323846;
constexpr double kGrid = 1.0 / 1024;  // OpenSCAD 2021 snaps end points to this grid

using Rings = std::vector<std::vector<Vec2>>;

// The even-odd area of a set of rings, exact for straight edges, independent of the reader: the plane is cut
// into horizontal slabs at every vertex and every edge crossing; inside a slab no edges cross, so sorting them
// by x at mid-height and pairing them (even-odd) gives trapezoids.
double even_odd_area(const Rings& rings) {
    std::vector<std::pair<Vec2, Vec2>> edges;
    std::vector<double> ys;
    for (const auto& r : rings)
        for (size_t i = 0; i < r.size(); ++i) {
            const Vec2 a = r[i], b = r[(i + 1) % r.size()];
            ys.push_back(a.y());
            if (a.y() != b.y()) edges.emplace_back(a, b);
        }
    for (size_t i = 0; i < edges.size(); ++i)
        for (size_t j = i + 1; j < edges.size(); ++j) {
            const Vec2 p = edges[i].first, r = edges[i].second - p;
            const Vec2 q = edges[j].first, s = edges[j].second - q;
            const double d = r.x() * s.y() - r.y() * s.x();
            if (d == 0.0) continue;
            const Vec2 qp = q - p;
            const double t = (qp.x() * s.y() - qp.y() * s.x()) / d, u = (qp.x() * r.y() - qp.y() * r.x()) / d;
            if (t > 0 && t < 1 && u > 0 && u < 1) ys.push_back(p.y() + t * r.y());
        }
    std::sort(ys.begin(), ys.end());
    ys.erase(std::unique(ys.begin(), ys.end()), ys.end());
    double area = 0.0;
    std::vector<double> xs;
    for (size_t k = 0; k + 1 < ys.size(); ++k) {
        const double y = 0.5 * (ys[k] + ys[k + 1]);
        xs.clear();
        for (const auto& [a, b] : edges)
            if ((a.y() < y) != (b.y() < y)) xs.push_back(a.x() + (y - a.y()) / (b.y() - a.y()) * (b.x() - a.x()));
        std::sort(xs.begin(), xs.end());
        for (size_t i = 0; i + 1 < xs.size(); i += 2) area += (xs[i + 1] - xs[i]) * (ys[k + 1] - ys[k]);
    }
    return area;
}

Box2 bounds_of(const Rings& rings) {
    Box2 b;
    for (const auto& r : rings)
        for (const Vec2& p : r) b.extend(p);
    return b;
}

// Every ring as the header promises: >= 3 points, no repeated closing point, no two consecutive points equal.
void expect_well_formed(const Rings& rings) {
    for (const auto& r : rings) {
        ASSERT_GE(r.size(), 3u);
        for (size_t i = 0; i < r.size(); ++i) EXPECT_NE(r[i], r[(i + 1) % r.size()]) << "ring point " << i;
    }
}

std::string num(double v) {
    std::ostringstream s;
    s.precision(17);
    s << v;
    return s.str();
}

// Group-code pairs of entities, as a CAD program writes them (with the Z codes OpenSCAD ignores).
std::string line(double x1, double y1, double x2, double y2, const std::string& layer = "0") {
    return "0\nLINE\n8\n" + layer + "\n10\n" + num(x1) + "\n20\n" + num(y1) + "\n30\n0.0\n11\n" + num(x2) + "\n21\n" +
           num(y2) + "\n31\n0.0\n";
}
std::string lwpolyline(const std::vector<Vec2>& points, bool closed, const std::string& layer = "0") {
    std::string s = "0\nLWPOLYLINE\n8\n" + layer + "\n90\n" + std::to_string(points.size()) + "\n70\n" +
                    (closed ? "1" : "0") + "\n";
    for (const Vec2& p : points) s += "10\n" + num(p.x()) + "\n20\n" + num(p.y()) + "\n";
    return s;
}
std::string circle(Vec2 c, double r, const std::string& layer = "0") {
    return "0\nCIRCLE\n8\n" + layer + "\n10\n" + num(c.x()) + "\n20\n" + num(c.y()) + "\n30\n0\n40\n" + num(r) + "\n";
}
std::string arc(Vec2 c, double r, double start_deg, double stop_deg, const std::string& layer = "0") {
    return "0\nARC\n8\n" + layer + "\n10\n" + num(c.x()) + "\n20\n" + num(c.y()) + "\n30\n0\n40\n" + num(r) + "\n50\n" +
           num(start_deg) + "\n51\n" + num(stop_deg) + "\n";
}
std::string square(double x0, double y0, double side, const std::string& layer = "0") {
    // Deliberately out of order and with one side reversed: the chaining must not rely on either.
    return line(x0 + side, y0 + side, x0, y0 + side, layer) + line(x0, y0, x0 + side, y0, layer) +
           line(x0, y0, x0, y0 + side, layer) + line(x0 + side, y0, x0 + side, y0 + side, layer);
}
std::string entities(const std::string& body) { return "0\nSECTION\n2\nENTITIES\n" + body + "0\nENDSEC\n0\nEOF\n"; }

Rings parse(const std::string& text, const DxfImportOptions& o = {}, DxfImportStats* stats = nullptr) {
    return parse_dxf_rings(text, "t.dxf", o, stats);
}

// The area of the regular n-gon inscribed in a circle of radius r.
double ngon_area(int n, double r) { return 0.5 * n * r * r * std::sin(2 * kPi / n); }

// How far snapping every vertex to the 2^-10 grid can move an area: each vertex moves at most kGrid / sqrt 2,
// so the area changes by at most perimeter times that.
double snap_tolerance(double perimeter) { return perimeter * kGrid; }

}  // namespace

// ---------------------------------------------------------------- entities against analytic shapes

TEST(DxfImport, SquareOfFourLinesIsOneRing) {
    DxfImportStats stats;
    const Rings rings = parse(entities(square(1, 2, 10)), {}, &stats);
    ASSERT_EQ(rings.size(), 1u);
    expect_well_formed(rings);
    EXPECT_EQ(rings[0].size(), 4u);
    EXPECT_NEAR(even_odd_area(rings), 100.0, 1e-9);
    const Box2 b = bounds_of(rings);
    EXPECT_NEAR((b.min() - Vec2(1, 2)).norm(), 0.0, 1e-9);
    EXPECT_NEAR((b.max() - Vec2(11, 12)).norm(), 0.0, 1e-9);
    EXPECT_EQ(stats.entities["LINE"], 4u);
    EXPECT_EQ(stats.segments, 4u);
    EXPECT_EQ(stats.closed_paths, 1u);
    EXPECT_EQ(stats.open_paths, 0u);
}

TEST(DxfImport, LwpolylineWithAHoleFillsEvenOdd) {
    const std::string body = lwpolyline({{0, 0}, {10, 0}, {10, 10}, {0, 10}}, true) +
                             lwpolyline({{3, 3}, {7, 3}, {7, 7}, {3, 7}}, true);
    const Rings rings = parse(entities(body));
    ASSERT_EQ(rings.size(), 2u);
    expect_well_formed(rings);
    EXPECT_NEAR(even_odd_area(rings), 100.0 - 16.0, 1e-9);
    // Without flag 70 the polyline is open: OpenSCAD closes the outline straight anyway, which here is the
    // same square, but counts it as open.
    DxfImportStats stats;
    const Rings open = parse(entities(lwpolyline({{0, 0}, {10, 0}, {10, 10}, {0, 10}}, false)), {}, &stats);
    EXPECT_NEAR(even_odd_area(open), 100.0, 1e-9);
    EXPECT_EQ(stats.open_paths, 1u);
}

TEST(DxfImport, CircleWithFn8IsTheOctagon) {
    DxfImportOptions o;
    o.fn = 8;
    const Rings rings = parse(entities(circle({2, 3}, 5)), o);
    ASSERT_EQ(rings.size(), 1u);
    expect_well_formed(rings);
    EXPECT_EQ(rings[0].size(), 8u);
    EXPECT_NEAR(even_odd_area(rings), ngon_area(8, 5), snap_tolerance(8 * 2 * 5 * std::sin(kPi / 8)));
    // OpenSCAD's first vertex is at angle 0, so the octagon's x extent is the full radius.
    const Box2 b = bounds_of(rings);
    EXPECT_NEAR(b.max().x(), 7.0, 1e-9);
    EXPECT_NEAR(b.min().x(), -3.0, 1e-9);
    // $fa / $fs decide without $fn: r = 5, fa = 12, fs = 2 gives min(30, 15.7) -> 16 fragments.
    const Rings by_fs = parse(entities(circle({0, 0}, 5)));
    ASSERT_EQ(by_fs.size(), 1u);
    EXPECT_EQ(by_fs[0].size(), 16u);
}

TEST(DxfImport, ArcAndLineChainIntoADShape) {
    // A half disc: the arc from -90 to 90 degrees (given as 270 -> 90, which wraps) closed by a chord.
    DxfImportOptions o;
    o.fn = 36;
    DxfImportStats stats;
    const Rings rings = parse(entities(arc({0, 0}, 5, 270, 90) + line(0, 5, 0, -5)), o, &stats);
    ASSERT_EQ(rings.size(), 1u);
    expect_well_formed(rings);
    EXPECT_EQ(rings[0].size(), 19u);  // 18 arc pieces (half of 36) share their ends with the chord
    EXPECT_NEAR(even_odd_area(rings), 0.5 * ngon_area(36, 5), snap_tolerance(kPi * 5 + 10));
    EXPECT_EQ(stats.closed_paths, 1u);
    EXPECT_EQ(stats.open_paths, 0u);
    const Box2 b = bounds_of(rings);
    EXPECT_NEAR(b.min().x(), 0.0, 1e-9);
    EXPECT_NEAR(b.max().x(), 5.0, 1e-9);
}

TEST(DxfImport, EndsWithinTheGridJoin) {
    // Ends 0.0004 apart join (same 2^-10 cell or a neighbour); a corner gap does not and is closed straight.
    DxfImportStats stats;
    const Rings joined = parse(entities(line(0, 0, 10, 0) + line(10.0004, -0.0004, 10, 10) + line(10, 10, 0, 10) +
                                        line(0.0003, 10.0002, 0, 0)),
                               {}, &stats);
    ASSERT_EQ(joined.size(), 1u);
    EXPECT_EQ(stats.open_paths, 0u);
    EXPECT_NEAR(even_odd_area(joined), 100.0, snap_tolerance(40));
    const Rings gap = parse(entities(line(0, 0, 10, 0) + line(10, 0, 10, 9) + line(9, 10, 0, 10) + line(0, 10, 0, 0)),
                            {}, &stats);
    EXPECT_EQ(stats.open_paths, 1u);
    ASSERT_EQ(gap.size(), 1u);
    EXPECT_NEAR(even_odd_area(gap), 100.0 - 0.5, 1e-9);  // the straight closing cuts the corner off
}

TEST(DxfImport, OpenChainsAreClosedStraightOrDropped) {
    const std::string three_sides = entities(line(0, 0, 10, 0) + line(10, 0, 10, 10) + line(10, 10, 0, 10));
    DxfImportStats stats;
    const Rings closed = parse(three_sides, {}, &stats);
    EXPECT_EQ(stats.open_paths, 1u);
    EXPECT_NEAR(even_odd_area(closed), 100.0, 1e-9);  // what OpenSCAD 2021 makes of it
    DxfImportOptions drop;
    drop.close_open_paths = false;
    EXPECT_TRUE(parse(three_sides, drop, &stats).empty());
    EXPECT_EQ(stats.open_paths, 1u);
    // A lone line is a degenerate chain: no area, no ring.
    EXPECT_TRUE(parse(entities(line(0, 0, 5, 5)), {}, &stats).empty());
    EXPECT_EQ(stats.degenerate_paths, 1u);
}

TEST(DxfImport, OverlappingLoopsCancelEvenOdd) {
    const Rings rings = parse(entities(square(0, 0, 10) + square(5, 5, 10)));
    ASSERT_EQ(rings.size(), 2u);
    EXPECT_NEAR(even_odd_area(rings), 100 + 100 - 2 * 25, 1e-9);
}

TEST(DxfImport, LayerFilter) {
    const std::string text = entities(square(0, 0, 10, "A") + square(20, 0, 4, "B") + circle({50, 0}, 1, "B"));
    DxfImportOptions o;
    o.fn = 6;
    DxfImportStats stats;
    EXPECT_NEAR(even_odd_area(parse(text, o, &stats)), 100 + 16 + ngon_area(6, 1), snap_tolerance(6));
    EXPECT_EQ(stats.entities["LINE"], 8u);
    o.layer = "A";
    EXPECT_NEAR(even_odd_area(parse(text, o, &stats)), 100, 1e-9);
    EXPECT_EQ(stats.entities["LINE"], 4u);
    EXPECT_EQ(stats.entities.count("CIRCLE"), 0u);
    o.layer = "B";
    const Rings b = parse(text, o);
    EXPECT_EQ(b.size(), 2u);
    EXPECT_NEAR(bounds_of(b).min().x(), 20, 1e-9);
    o.layer = "no such layer";
    EXPECT_TRUE(parse(text, o).empty());
}

TEST(DxfImport, OriginIsSubtractedThenScaled) {
    DxfImportOptions o;
    o.origin = Vec2(10, 10);
    o.scale = 2;
    o.fn = 8;
    const Rings rings = parse(entities(square(10, 10, 10) + circle({40, 10}, 1)), o);
    ASSERT_EQ(rings.size(), 2u);
    const Box2 b = bounds_of(rings);
    EXPECT_NEAR((b.min() - Vec2(0, -2)).norm(), 0.0, 1e-9);  // the circle (60, 0) r 2 reaches y = -2 (8-gon)
    EXPECT_NEAR((b.max() - Vec2(62, 20)).norm(), 0.0, 1e-9);
    EXPECT_NEAR(even_odd_area(rings), 400 + ngon_area(8, 2), snap_tolerance(16));
    // scale <= 0 reads as 1 (OpenSCAD's rule).
    o.scale = 0;
    o.origin = Vec2(0, 0);
    EXPECT_NEAR(even_odd_area(parse(entities(square(0, 0, 10)), o)), 100, 1e-9);
}

TEST(DxfImport, CrlfAndPaddedValuesReadTheSame) {
    std::string text = entities(square(0, 0, 3));
    std::string crlf;
    for (char c : text) crlf += c == '\n' ? std::string("\r\n") : std::string(1, c);
    EXPECT_NEAR(even_odd_area(parse(crlf)), 9, 1e-9);
    // Codes right-aligned in three columns, as AutoCAD writes them, and a trailing blank line.
    std::string padded;
    std::istringstream in(text);
    for (std::string l; std::getline(in, l);) padded += "  " + l + " \n";
    EXPECT_NEAR(even_odd_area(parse(padded + "\n")), 9, 1e-9);
}

TEST(DxfImport, BlocksAreInsertedScaledRotatedAndMoved) {
    // A 1 x 1 block at (0,0)-(1,1); inserted at (5,5) scaled 2 x 3 and rotated 90 degrees: the rectangle
    // [-3, 0] x [0, 2] moved by (5, 5).
    const std::string block = "0\nSECTION\n2\nBLOCKS\n0\nBLOCK\n8\n0\n2\nunit\n70\n0\n10\n0\n20\n0\n" +
                              square(0, 0, 1, "whatever") + "0\nENDBLK\n8\n0\n0\nENDSEC\n";
    const std::string insert = "0\nINSERT\n8\nparts\n2\nunit\n10\n5\n20\n5\n41\n2\n42\n3\n50\n90\n";
    const std::string text = block + entities(insert + "0\nINSERT\n8\nother\n2\nunit\n10\n20\n20\n20\n");
    DxfImportOptions o;
    o.layer = "parts";
    DxfImportStats stats;
    const Rings rings = parse(text, o, &stats);
    ASSERT_EQ(rings.size(), 1u);
    EXPECT_NEAR(even_odd_area(rings), 6, 1e-9);
    const Box2 b = bounds_of(rings);
    EXPECT_NEAR((b.min() - Vec2(2, 5)).norm(), 0.0, 1e-9);
    EXPECT_NEAR((b.max() - Vec2(5, 7)).norm(), 0.0, 1e-9);
    EXPECT_EQ(stats.entities["INSERT"], 1u);
    // All layers: the second INSERT (default scale 1, no rotation) adds a unit square at (20, 20); the origin
    // moves insertion points only, scale multiplies the block's lines too.
    o.layer.clear();
    o.origin = Vec2(1, 1);
    o.scale = 2;
    const Rings all = parse(text, o);
    EXPECT_NEAR(even_odd_area(all), 4 * 6 + 4 * 1, 1e-9);
    EXPECT_NEAR((bounds_of(all).max() - Vec2(40, 40)).norm(), 0.0, 1e-9);
}

TEST(DxfImport, EllipseIsAnAffineRegularPolygon) {
    // Centre (1, 2), major axis (0, 6) (rotated 90 degrees), ratio 0.5, a full turn with $fn = 32: the image of
    // the regular 32-gon under an affine map of determinant a b / r^2.
    const std::string e = "0\nELLIPSE\n8\n0\n10\n1\n20\n2\n30\n0\n11\n0\n21\n6\n31\n0\n40\n0.5\n41\n0\n42\n" +
                          num(2 * kPi) + "\n";
    DxfImportOptions o;
    o.fn = 32;
    const Rings rings = parse(entities(e), o);
    ASSERT_EQ(rings.size(), 1u);
    EXPECT_EQ(rings[0].size(), 32u);
    EXPECT_NEAR(even_odd_area(rings), ngon_area(32, 1) * 6 * 3, snap_tolerance(2 * kPi * 6));
    const Box2 b = bounds_of(rings);
    EXPECT_NEAR(b.max().y(), 8.0, 1e-9);  // the major axis end
    EXPECT_NEAR(b.max().x(), 1 + 3 * std::cos(kPi / 2 - 2 * kPi * 8 / 32), 1e-3);
}

// OpenSCAD 2021 subtracts the origin from the major-axis vector too and scales the axis ratio like a radius
// (measured with openscad 2021.01, $fn = 64: 39.2089, 53.3224 with origin [0, 3], 313.662 with scale 2).
TEST(DxfImport, EllipseKeepsOpenScadsOriginAndScaleQuirks) {
    const std::string e = entities("0\nELLIPSE\n8\n0\n10\n10\n20\n0\n11\n5\n21\n0\n40\n0.5\n41\n0\n42\n" +
                                   num(2 * kPi) + "\n");
    DxfImportOptions o;
    o.fn = 64;
    EXPECT_NEAR(even_odd_area(parse(e, o)), ngon_area(64, 1) * 5 * 2.5, snap_tolerance(2 * kPi * 5));
    o.origin = Vec2(0, 3);  // the major axis becomes (5, -3)
    EXPECT_NEAR(even_odd_area(parse(e, o)), ngon_area(64, 1) * 34 * 0.5, snap_tolerance(2 * kPi * 6));
    o.origin = Vec2(0, 0);
    o.scale = 2;  // axis 10, ratio 1: a circle
    EXPECT_NEAR(even_odd_area(parse(e, o)), ngon_area(64, 10), snap_tolerance(2 * kPi * 10));
}

TEST(DxfImport, UnsupportedEntitiesAreSkippedAndCounted) {
    const std::string polyline = "0\nPOLYLINE\n8\n0\n66\n1\n70\n1\n0\nVERTEX\n8\n0\n10\n0\n20\n0\n0\nVERTEX\n8\n0\n10\n4\n20\n0\n"
                                 "0\nVERTEX\n8\n0\n10\n4\n20\n4\n0\nVERTEX\n8\n0\n10\n0\n20\n4\n0\nSEQEND\n8\n0\n";
    const std::string text = entities(square(10, 10, 1) + "0\nTEXT\n8\n0\n10\n0\n20\n0\n1\nhello\n" +
                                      "0\nSPLINE\n8\n0\n70\n8\n10\nnot a number in an unread entity\n" + polyline);
    DxfImportStats stats;
    const Rings rings = parse(text, {}, &stats);
    EXPECT_NEAR(even_odd_area(rings), 1, 1e-9);  // OpenSCAD 2021 draws neither the POLYLINE nor the SPLINE
    EXPECT_EQ(stats.skipped["TEXT"], 1u);
    EXPECT_EQ(stats.skipped["SPLINE"], 1u);
    EXPECT_EQ(stats.skipped["POLYLINE"], 1u);
    EXPECT_EQ(stats.skipped["VERTEX"], 4u);
    EXPECT_EQ(stats.skipped["SEQEND"], 1u);
    DxfImportOptions with_polylines;
    with_polylines.polylines = true;
    EXPECT_NEAR(even_odd_area(parse(text, with_polylines, &stats)), 1 + 16, 1e-9);
    EXPECT_EQ(stats.entities["POLYLINE"], 1u);
    EXPECT_EQ(stats.skipped.count("VERTEX"), 0u);
}

TEST(DxfImport, OnlyEntitiesAndBlocksSectionsDraw) {
    const std::string header = "0\nSECTION\n2\nHEADER\n9\n$EXTMIN\n10\n0\n20\n0\n" + square(0, 0, 50) + "0\nENDSEC\n";
    EXPECT_NEAR(even_odd_area(parse(header + entities(square(0, 0, 2)))), 4, 1e-9);
}

// ---------------------------------------------------------------- malformed and corrupt input

TEST(DxfImportErrors, MalformedInputNamesFileAndLine) {
    const std::string good = entities(square(0, 0, 1));
    // Lines 1-4 open the section, 5-8 are "0 LINE 8 0", line 9 is the first group code 10: make it "1O".
    std::string bad_code = good;
    bad_code.replace(bad_code.find("10\n"), 3, "1O\n");
    std::string m = message_of<InputError>([&] { parse(bad_code); });
    EXPECT_NE(m.find("t.dxf: line 9: group code '1O' is not an integer"), std::string::npos) << m;

    std::string bad_number = good;
    bad_number.replace(bad_number.find("\n21\n") + 4, 1, "x");
    m = message_of<InputError>([&] { parse(bad_number); });
    EXPECT_NE(m.find("t.dxf: line 18: "), std::string::npos) << m;
    EXPECT_NE(m.find("is not a finite number"), std::string::npos) << m;

    m = message_of<InputError>([&] { parse(entities("0\nLINE\n8\n0\n10\nnan\n20\n0\n11\n1\n21\n0\n")); });
    EXPECT_NE(m.find("not a finite number"), std::string::npos) << m;

    const std::string truncated = good.substr(0, good.rfind("0\nENDSEC"));
    m = message_of<InputError>([&] { parse(truncated); });
    EXPECT_NE(m.find("the file ends inside LINE"), std::string::npos) << m;
    EXPECT_NE(m.find("line 53:"), std::string::npos) << m;  // where that LINE began

    m = message_of<InputError>([&] { parse("0\nSECTION\n2\nENTITIES\n0\n"); });
    EXPECT_NE(m.find("line 5: group code 0 has no value"), std::string::npos) << m;

    m = message_of<InputError>([&] { parse(entities("0\nLINE\n8\n0\n10\n1\n20\n1\n")); });
    EXPECT_NE(m.find("LINE lacks its end point"), std::string::npos) << m;

    m = message_of<InputError>([&] { parse("AutoCAD Binary DXF\r\n\x1a"); });
    EXPECT_NE(m.find("binary DXF"), std::string::npos) << m;

    DxfImportOptions huge;
    huge.fn = 1e9;
    m = message_of<InputError>([&] { parse(entities(circle({0, 0}, 1)), huge); });
    EXPECT_NE(m.find("fragments"), std::string::npos) << m;
    DxfImportOptions no_fa;
    no_fa.fa = 0;
    EXPECT_THROW(parse(entities(circle({0, 0}, 1)), no_fa), InputError);
    m = message_of<InputError>([&] { parse(entities(arc({0, 0}, 1, 1e300, 0))); });
    EXPECT_NE(m.find("angle"), std::string::npos) << m;
}

TEST(DxfImportErrors, UnreadableFileIsAnIoError) {
    TestFolder folder("rq_dxf");
    EXPECT_THROW(read_dxf_rings(folder.path("missing.dxf")), IoError);
    EXPECT_THROW(read_dxf_rings(folder.path("")), IoError);  // the folder itself
    const std::string path = folder.write("ok.dxf", entities(square(0, 0, 2)));
    EXPECT_NEAR(even_odd_area(read_dxf_rings(path)), 4, 1e-9);
}

// Corrupted copies of a valid file (bytes flipped, lines cut, dropped or duplicated) and random bytes: every
// one either reads into well-formed rings or throws InputError, never anything else.
TEST(DxfImportErrors, CorruptInputNeverCrashes) {
    DxfImportOptions o;
    o.fn = 12;
    const std::string good = "0\nSECTION\n2\nBLOCKS\n0\nBLOCK\n2\nb\n" + square(0, 0, 1) + "0\nENDBLK\n0\nENDSEC\n" +
                             entities(square(0, 0, 10) + circle({3, 3}, 1) + arc({0, 0}, 4, 30, 200) +
                                      lwpolyline({{0, 0}, {1, 2}, {2, 0}}, true) +
                                      "0\nINSERT\n2\nb\n10\n5\n20\n5\n41\n2\n50\n30\n" +
                                      "0\nELLIPSE\n10\n0\n20\n0\n11\n3\n21\n1\n40\n0.3\n41\n0\n42\n6.28\n");
    ASSERT_FALSE(parse(good, o).empty());
    std::mt19937 rng(12345);
    const std::string alphabet = "0123456789.-+eE \n\r\tABCDEFGHIJKLMNOPQRSTUVWXYZ";
    size_t read_ok = 0, refused = 0;
    for (int trial = 0; trial < 3000; ++trial) {
        std::string text = good;
        const int edits = 1 + int(rng() % 4);
        for (int e = 0; e < edits; ++e) {
            const size_t at = rng() % text.size();
            switch (rng() % 4) {
            case 0: text[at] = alphabet[rng() % alphabet.size()]; break;
            case 1: text.erase(at, 1 + rng() % 12); break;
            case 2: text.insert(at, text.substr(rng() % text.size(), 1 + rng() % 30)); break;
            case 3: text.resize(at); break;
            }
            if (text.empty()) text = "0";
        }
        try {
            const Rings rings = parse(text, o);
            expect_well_formed(rings);
            ++read_ok;
        } catch (const InputError&) {
            ++refused;
        }
    }
    std::string noise(4096, ' ');
    for (char& c : noise) c = char(rng() % 256);
    EXPECT_THROW(parse(noise), InputError);
    std::printf("corrupt DXF: %zu read, %zu refused\n", read_ok, refused);
    EXPECT_GT(read_ok, 100u);
    EXPECT_GT(refused, 100u);
}

// ---------------------------------------------------------------- the examples shipped with OpenSCAD

namespace {

#ifndef RQ_OPENSCAD_EXAMPLES_DIR
#define RQ_OPENSCAD_EXAMPLES_DIR "/usr/share/openscad/examples/Old"
#endif

struct ExampleLayer {
    const char* file;
    const char* layer;
    Vec2 origin;
};

// The imports of examples 007, 008, 009 and 013 (their .scad files), with OpenSCAD's default $fa = 12, $fs = 2.
const ExampleLayer kExampleLayers[] = {
    {"example007.dxf", "cutout1", {0, 0}}, {"example007.dxf", "cutout2", {0, 0}}, {"example007.dxf", "dorn", {0, 0}},
    {"example008.dxf", "G", {0, 0}},       {"example008.dxf", "E", {0, 0}},       {"example008.dxf", "B", {0, 0}},
    {"example008.dxf", "X", {0, 0}},       {"example009.dxf", "body", {0, 0}},    {"example009.dxf", "plate", {0, 0}},
    {"example009.dxf", "fan_top", {0, 0}}, {"example009.dxf", "fan_side", {0, -40}}, {"example013.dxf", "", {0, 0}},
};

// The volume of an ASCII STL (the divergence theorem over its triangles).
double stl_volume(const std::string& path) {
    std::ifstream in(path);
    std::string word;
    std::vector<Vec3> v;
    double volume = 0.0;
    while (in >> word)
        if (word == "vertex") {
            Vec3 p;
            in >> p.x() >> p.y() >> p.z();
            v.push_back(p);
            if (v.size() == 3) {
                volume += v[0].dot(v[1].cross(v[2])) / 6.0;
                v.clear();
            }
        }
    return volume;
}

// The rings as OpenSCAD prints them in an STL: every coordinate with 6 significant digits ("%g").
Rings printed_like_openscad(Rings rings) {
    char text[64];
    for (auto& r : rings)
        for (Vec2& p : r)
            for (int i = 0; i < 2; ++i) {
                std::snprintf(text, sizeof text, "%g", p[i]);
                p[i] = std::strtod(text, nullptr);
            }
    return rings;
}

}  // namespace

TEST(DxfImportExamples, ShippedExampleLayersMatchOpenScad) {
    const std::string dir = RQ_OPENSCAD_EXAMPLES_DIR;
    if (!std::ifstream(dir + "/example007.dxf")) GTEST_SKIP() << "OpenSCAD's examples are not at " << dir;
    const bool have_openscad = std::system("command -v openscad >/dev/null 2>&1") == 0;
    TestFolder folder("rq_dxf_examples");
    for (const ExampleLayer& e : kExampleLayers) {
        const std::string path = dir + "/" + e.file;
        DxfImportOptions o;
        o.layer = e.layer;
        o.origin = e.origin;
        DxfImportStats stats;
        const Rings rings = read_dxf_rings(path, o, &stats);
        ASSERT_FALSE(rings.empty()) << e.file << " " << e.layer;
        expect_well_formed(rings);
        const double area = even_odd_area(rings);
        const Box2 b = bounds_of(rings);
        size_t skipped = 0;
        for (const auto& [kind, count] : stats.skipped) skipped += count;
        std::printf("%s layer '%s': %zu rings, %zu segments, %zu open, %zu skipped, area %.6f, box [%.3f %.3f]-[%.3f %.3f]",
                    e.file, e.layer, rings.size(), stats.segments, stats.open_paths, skipped, area, b.min().x(),
                    b.min().y(), b.max().x(), b.max().y());
        if (!have_openscad) {
            std::printf("\n");
            continue;
        }
        const std::string scad = folder.write("m.scad", "linear_extrude(height = 1) import(file = \"" + path +
                                                            "\", layer = \"" + e.layer + "\", origin = [" +
                                                            num(e.origin.x()) + ", " + num(e.origin.y()) + "]);\n");
        const std::string stl = folder.path("m.stl");
        std::remove(stl.c_str());
        ASSERT_EQ(std::system(("openscad -o '" + stl + "' '" + scad + "' >/dev/null 2>&1").c_str()), 0) << e.layer;
        const double reference = stl_volume(stl);  // height 1: the volume is the area
        // OpenSCAD prints 6 significant digits, which moves curved outlines by up to 5e-6 of their size; with
        // our points rounded the same way the areas must agree to rounding.
        const double printed = even_odd_area(printed_like_openscad(rings));
        std::printf(", OpenSCAD %.6f, relative difference %.2e (%.2e with 6 digits)\n", reference,
                    (area - reference) / reference, (printed - reference) / reference);
        EXPECT_NEAR(printed, reference, 1e-9 * reference) << e.file << " layer '" << e.layer << "'";
        EXPECT_NEAR(area, reference, 2e-5 * reference) << e.file << " layer '" << e.layer << "'";
    }
}
