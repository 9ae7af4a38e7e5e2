// OpenSCAD CSG statements to SDF trees (the subset and the accuracy are documented in openscad.h).
#include <algorithm>
#include <cctype>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <map>
#include <optional>
#include <random>
#include <sstream>

#include "rangequad/core/error.h"
#include "shell_quote.h"
#include "rangequad/io/mesh_io.h"
#include "rangequad/scene/dxf_import.h"
#include "rangequad/scene/openscad.h"
#include "rangequad/scene/openscad_surface.h"
#include "rangequad/scene/openscad_text.h"
#include "rangequad/scene/sdf_2d.h"
#include "rangequad/scene/sdf_solids.h"

namespace rangequad {
namespace {

constexpr double kPi = 3.14159265358979323846;
using Kind = ScadValue::Kind;

// f - r: the rounded offset (Minkowski sum with a ball) of an exact distance.
class Offset3 final : public SdfNode {
public:
    Offset3(SdfNodePtr child, double r) : child_(std::move(child)), r_(r) {
        box_ = child_->bounds();
        box_.min().array() -= r_;
        box_.max().array() += r_;
    }
    double evaluate(const Vec3& p, Vec3* g) const override { return child_->evaluate(p, g) - r_; }
    Box3 bounds() const override { return box_; }
    bool exact() const override { return child_->exact(); }
    int primitive_count() const override { return child_->primitive_count(); }

private:
    SdfNodePtr child_;
    double r_;
    Box3 box_;
};

Mat4 translation(const Vec3& t) {
    Mat4 m = Mat4::Identity();
    m.topRightCorner<3, 1>() = t;
    return m;
}

class Converter {
public:
    Converter(const std::string& file, const OpenScadOptions& o) : file_(file), o_(o) {}

    SdfNodePtr solid_list(const std::vector<ScadStatement>& list) {
        std::vector<SdfNodePtr> parts;
        for (const auto& st : list)
            if (SdfNodePtr n = solid(st)) parts.push_back(std::move(n));
        return union_of(std::move(parts));
    }

private:
    [[noreturn]] void fail(const ScadStatement& st, const std::string& what) const {
        throw InputError(file_ + ": line " + std::to_string(st.line) + ": " + st.name + "(): " + what);
    }
    [[noreturn]] void unsupported(const ScadStatement& st, const std::string& why) const {
        throw InputError(file_ + ": line " + std::to_string(st.line) + ": " + st.name + "() is not supported (" + why +
                         ")");
    }

    // The argument called `name`, else the positional one at `position` (-1: none).
    const ScadValue* arg(const ScadStatement& st, const std::string& name, int position = -1) const {
        for (const auto& a : st.arguments)
            if (a.name == name) return &a.value;
        int k = 0;
        for (const auto& a : st.arguments)
            if (a.name.empty() && k++ == position) return &a.value;
        return nullptr;
    }
    double number(const ScadStatement& st, const std::string& name, int position, double fallback) const {
        const ScadValue* v = arg(st, name, position);
        if (!v || v->kind == Kind::Undef) return fallback;
        if (v->kind != Kind::Number) fail(st, name + " must be a number");
        if (!std::isfinite(v->number)) fail(st, name + " must be finite");
        return v->number;
    }
    bool boolean(const ScadStatement& st, const std::string& name, int position, bool fallback) const {
        const ScadValue* v = arg(st, name, position);
        if (!v || v->kind == Kind::Undef) return fallback;
        if (v->kind == Kind::Bool) return v->boolean;
        if (v->kind == Kind::Number) return v->number != 0.0;
        fail(st, name + " must be true or false");
    }
    std::vector<double> numbers(const ScadStatement& st, const ScadValue& v, const std::string& what) const {
        std::vector<double> out;
        if (v.kind != Kind::Vector) fail(st, what + " must be a vector of numbers");
        for (const auto& x : v.items) {
            if (x.kind != Kind::Number || !std::isfinite(x.number)) fail(st, what + " must be a vector of finite numbers");
            out.push_back(x.number);
        }
        return out;
    }
    int fragments(const ScadStatement& st, double r) const {
        return openscad_fragments(r, number(st, "$fn", -1, 0.0), number(st, "$fs", -1, 2.0), number(st, "$fa", -1, 12.0));
    }
    Mat4 matrix(const ScadStatement& st) const {
        const ScadValue* v = arg(st, "m", 0);
        if (!v || v->kind != Kind::Vector || v->items.size() < 3 || v->items.size() > 4)
            fail(st, "m must be a 4x4 (or 3x4) matrix");
        Mat4 m = Mat4::Identity();
        for (size_t r = 0; r < v->items.size(); ++r) {
            const std::vector<double> row = numbers(st, v->items[r], "m");
            if (row.size() != 4) fail(st, "m must be a 4x4 (or 3x4) matrix: row " + std::to_string(r) + " has " +
                                          std::to_string(row.size()) + " entries");
            for (int c = 0; c < 4; ++c) m(int(r), c) = row[c];
        }
        return m;
    }
    bool skipped(const ScadStatement& st) const { return st.modifier == '*' || st.modifier == '%'; }

    SdfNodePtr union_of(std::vector<SdfNodePtr> parts) const {
        if (parts.empty()) return nullptr;
        if (parts.size() > 8 && o_.bvh_unions) {
            bool bounded = true;
            for (const auto& p : parts) {
                const Box3 b = p->bounds();
                bounded = bounded && b.min().allFinite() && b.max().allFinite();
            }
            if (bounded) return make_bvh_union(std::move(parts));
        }
        return make_union(std::move(parts));
    }

    static bool is_2d(const std::string& n) {
        return n == "circle" || n == "square" || n == "polygon" || n == "offset" || n == "text" || n == "projection";
    }
    static bool is_group(const std::string& n) { return n == "group" || n == "union" || n == "render" || n == "color"; }

    [[noreturn]] void refuse_outside_subset(const ScadStatement& st) const {
        const std::string& n = st.name;
        if (n == "resize") unsupported(st, "resize needs the evaluated bounds of its children");
        if (n == "roof" || n == "fill") unsupported(st, "experimental OpenSCAD feature");
        unsupported(st, "not part of the OpenSCAD CSG subset rangequad reads");
    }

    SdfNodePtr solid(const ScadStatement& st) {
        if (skipped(st)) return nullptr;
        const std::string& n = st.name;
        try {
            if (is_group(n)) return solid_list(st.children);
            if (n == "intersection") {
                std::vector<SdfNodePtr> parts;
                for (const auto& c : st.children) {
                    if (skipped(c)) continue;
                    SdfNodePtr x = solid(c);
                    if (!x) return nullptr;  // intersecting with nothing
                    parts.push_back(std::move(x));
                }
                return parts.empty() ? nullptr : make_intersection(std::move(parts));
            }
            if (n == "difference") {
                std::vector<SdfNodePtr> parts;
                bool first = true;
                for (const auto& c : st.children) {
                    if (skipped(c)) continue;
                    SdfNodePtr x = solid(c);
                    if (first && !x) return nullptr;
                    first = false;
                    if (x) parts.push_back(std::move(x));
                }
                return parts.empty() ? nullptr : make_difference(std::move(parts));
            }
            if (n == "multmatrix") {
                SdfNodePtr c = solid_list(st.children);
                return c ? make_transform(std::move(c), matrix(st)) : nullptr;
            }
            if (n == "cube") return cube(st);
            if (n == "sphere") return sphere(st);
            if (n == "cylinder") return cylinder(st);
            if (n == "polyhedron") return polyhedron(st);
            if (n == "hull") {
                // Equal spheres (the rounded box idiom): exact and cheap, the centres' hull offset by r.
                std::vector<Vec3> centres;
                double r = -1.0;
                if (!o_.facets && equal_spheres(st.children, Mat4::Identity(), centres, r) && !centres.empty() &&
                    centres.size() <= 64 && r > 0.0)
                    return make_rounded_hull(std::move(centres), r);
                std::optional<ConvexSupport> k = convex_list(st.children);
                if (!k) return nullptr;
                return make_convex_solid(*k);
            }
            if (n == "minkowski") return minkowski(st);
            if (n == "import") return import_solid(st);
            if (n == "surface") return surface(st);
            if (n == "linear_extrude") return linear_extrude(st);
            if (n == "rotate_extrude") return rotate_extrude(st);
        } catch (const InputError& e) {
            const std::string what = e.what();
            if (what.rfind(file_ + ":", 0) == 0) throw;  // already located
            fail(st, what);
        }
        if (is_2d(n)) fail(st, "a 2D shape outside linear_extrude / rotate_extrude (only 3D models can be rendered)");
        refuse_outside_subset(st);
    }

    // ---- text(): the glyphs' outlines, each glyph a polygon (even-odd), their union the text
    std::string string_arg(const ScadStatement& st, const std::string& name, int position, const std::string& fallback) const {
        const ScadValue* v = arg(st, name, position);
        if (!v || v->kind == Kind::Undef) return fallback;
        if (v->kind == Kind::String) return v->text;
        if (v->kind == Kind::Number) {  // OpenSCAD prints numbers given as text with str()
            char buf[64];
            std::snprintf(buf, sizeof buf, "%g", v->number);
            return buf;
        }
        fail(st, name + " must be a string");
    }
    Sdf2Ptr text(const ScadStatement& st) {
        TextLayoutOptions t;
        t.text = string_arg(st, "text", 0, "");
        t.size = number(st, "size", 1, 10.0);
        t.font = string_arg(st, "font", 2, "");
        t.halign = string_arg(st, "halign", -1, "left");
        t.valign = string_arg(st, "valign", -1, "baseline");
        t.spacing = number(st, "spacing", -1, 1.0);
        t.direction = string_arg(st, "direction", -1, "ltr");
        const TextOutlines outlines = layout_openscad_text(t);
        std::vector<Sdf2Ptr> glyphs;
        for (const auto& g : outlines.glyphs) glyphs.push_back(make_polygon_2d(g));
        if (glyphs.empty()) return nullptr;  // blank text: nothing, as in OpenSCAD
        return glyphs.size() == 1 ? glyphs.front() : make_union_2d(std::move(glyphs));
    }

    // ---- External geometry: meshes (import) and height maps (surface), paths relative to the model's folder
    std::filesystem::path external_file(const ScadStatement& st) const {
        const ScadValue* v = arg(st, "file", 0);
        if (!v || v->kind != Kind::String || v->text.empty()) fail(st, "file must name a file");
        std::filesystem::path f(v->text);
        if (f.is_relative()) {
            const std::filesystem::path base = o_.base_directory.empty() ? std::filesystem::path(file_).parent_path()
                                                                           : std::filesystem::path(o_.base_directory);
            f = base / f;
        }
        if (!std::filesystem::exists(f)) fail(st, "cannot find " + f.string());
        return f;
    }
    static std::string lower_extension(const std::filesystem::path& f) {
        std::string e = f.extension().string();
        std::transform(e.begin(), e.end(), e.begin(), [](unsigned char c) { return char(std::tolower(c)); });
        return e;
    }
    SdfNodePtr import_solid(const ScadStatement& st) {
        const std::filesystem::path f = external_file(st);
        const std::string e = lower_extension(f);
        if (e == ".dxf" || e == ".svg")
            fail(st, "a 2D file (" + e + ") outside linear_extrude / rotate_extrude (only 3D models can be rendered)");
        if (e != ".stl" && e != ".off" && e != ".obj" && e != ".ply")
            unsupported(st, "import of " + (e.empty() ? std::string("files without an extension") : e + " files") +
                                "; meshes (.stl .off .obj .ply) are read");
        // A file imported several times (example016's four copies) is read and indexed once.
        const std::string key = std::filesystem::weakly_canonical(f).string();
        if (auto it = imported_.find(key); it != imported_.end()) return it->second;
        // OpenSCAD applies origin and scale to 2D imports only; a mesh is taken as it is.
        SdfNodePtr solid = make_mesh_solid(read_triangle_mesh(f.string()), f.string());
        imported_.emplace(key, solid);
        return solid;
    }
    // A DXF layer (2D import, inside an extrusion): OpenSCAD's origin, scale and fragments apply.
    Sdf2Ptr import_shape(const ScadStatement& st) {
        const std::filesystem::path f = external_file(st);
        const std::string e = lower_extension(f);
        if (e != ".dxf")
            unsupported(st, "2D import of " + (e.empty() ? std::string("files without an extension") : e + " files") +
                                "; DXF drawings are read");
        DxfImportOptions d;
        d.layer = string_arg(st, "layer", -1, "");
        if (const ScadValue* v = arg(st, "origin"); v && v->kind != Kind::Undef) {
            const std::vector<double> xy = numbers(st, *v, "origin");
            if (xy.size() != 2) fail(st, "origin must be [x, y]");
            d.origin = Vec2(xy[0], xy[1]);
        }
        d.scale = number(st, "scale", -1, 1.0);
        d.fn = number(st, "$fn", -1, 0.0);
        d.fa = number(st, "$fa", -1, 12.0);
        d.fs = number(st, "$fs", -1, 2.0);
        std::vector<std::vector<Vec2>> rings = read_dxf_rings(f.string(), d);
        return rings.empty() ? nullptr : make_polygon_2d(std::move(rings));
    }
    SdfNodePtr surface(const ScadStatement& st) {
        const std::filesystem::path f = external_file(st);
        const std::string e = lower_extension(f);
        if (e == ".png") unsupported(st, "surface() of PNG images; height maps in .dat text are read");
        return make_mesh_solid(read_openscad_surface(f.string(), boolean(st, "center", 1, false)), f.string());
    }

    // ---- 3D primitives
    SdfNodePtr cube(const ScadStatement& st) {
        Vec3 size = Vec3::Ones();
        if (const ScadValue* v = arg(st, "size", 0)) {
            if (v->kind == Kind::Number) size = Vec3::Constant(v->number);
            else if (v->kind == Kind::Vector) {
                const std::vector<double> s = numbers(st, *v, "size");
                if (s.size() != 3) fail(st, "size must be a number or [x, y, z]");
                size = Vec3(s[0], s[1], s[2]);
            } else fail(st, "size must be a number or [x, y, z]");
        }
        if (!size.allFinite()) fail(st, "size must be finite");
        if (size.minCoeff() <= 0.0) return nullptr;  // OpenSCAD makes nothing of it
        const bool center = boolean(st, "center", 1, false);
        SdfNodePtr box = make_box(size);
        return center ? box : make_transform(box, translation(0.5 * size));
    }

    double sphere_radius(const ScadStatement& st) const {
        double r = number(st, "r", 0, 1.0);
        if (const ScadValue* d = arg(st, "d"); d && d->kind == Kind::Number) r = 0.5 * d->number;
        return r;
    }
    struct CylinderArgs {
        double h, r1, r2;
        bool center;
    };
    CylinderArgs cylinder_args(const ScadStatement& st) const {
        CylinderArgs c;
        c.h = number(st, "h", 0, 1.0);
        const double r = number(st, "r", -1, 1.0);
        c.r1 = number(st, "r1", 1, r);
        c.r2 = number(st, "r2", 2, r);
        c.center = boolean(st, "center", 3, false);
        return c;
    }

    // OpenSCAD's polygonal sphere: rings of `fragments` points at polar angles 180 (i + 0.5) / rings, with the
    // flat faces between rings and the two polar caps.
    ConvexSupport faceted_sphere(const ScadStatement& st, double r) const {
        const int n = fragments(st, r), rings = (n + 1) / 2;
        std::vector<Vec3> pts;
        for (int i = 0; i < rings; ++i) {
            const double phi = kPi * (i + 0.5) / rings, rr = r * std::sin(phi), z = r * std::cos(phi);
            for (int j = 0; j < n; ++j) pts.emplace_back(rr * std::cos(2 * kPi * j / n), rr * std::sin(2 * kPi * j / n), z);
        }
        std::vector<Vec3> normals = {Vec3::UnitZ(), -Vec3::UnitZ()};
        for (int i = 0; i + 1 < rings; ++i)
            for (int j = 0; j < n; ++j) {
                const Vec3 &a = pts[i * n + j], &b = pts[i * n + (j + 1) % n];
                const Vec3 &c = pts[(i + 1) * n + (j + 1) % n], &d = pts[(i + 1) * n + j];
                add_outward(normals, (c - a).cross(d - b), 0.25 * (a + b + c + d));
            }
        ConvexSupport k = convex_points(pts);
        k.face_normals = normals;
        k.reference_points = {Vec3::Zero()};
        return k;
    }
    // OpenSCAD's polygonal cylinder / frustum: two rings (or a ring and an apex), axis z, centred.
    ConvexSupport faceted_frustum(const ScadStatement& st, const CylinderArgs& c) const {
        const int n = fragments(st, std::max(c.r1, c.r2));
        std::vector<Vec3> bottom, top;
        for (int j = 0; j < n; ++j) {
            const double a = 2 * kPi * j / n;
            bottom.emplace_back(c.r1 * std::cos(a), c.r1 * std::sin(a), -0.5 * c.h);
            top.emplace_back(c.r2 * std::cos(a), c.r2 * std::sin(a), 0.5 * c.h);
        }
        std::vector<Vec3> normals = {Vec3::UnitZ(), -Vec3::UnitZ()};
        for (int j = 0; j < n; ++j) {
            const int k = (j + 1) % n;
            add_outward(normals, (top[k] - bottom[j]).cross(top[j] - bottom[k]),
                        0.25 * (bottom[j] + bottom[k] + top[j] + top[k]));
        }
        std::vector<Vec3> pts = bottom;
        pts.insert(pts.end(), top.begin(), top.end());
        ConvexSupport k = convex_points(pts);
        k.face_normals = normals;
        k.reference_points = {Vec3(0, 0, -0.5 * c.h), Vec3(0, 0, 0.5 * c.h)};
        return k;
    }
    static void add_outward(std::vector<Vec3>& normals, Vec3 n, const Vec3& face_centre) {
        if (n.norm() == 0.0) return;
        n.normalize();
        if (n.dot(face_centre) < 0) n = -n;  // the solids are centred on the origin
        normals.push_back(n);
    }

    SdfNodePtr sphere(const ScadStatement& st) {
        const double r = sphere_radius(st);
        if (r <= 0.0) return nullptr;
        if (!o_.facets) return make_sphere(r);
        ConvexSolidOptions exact_faces;
        exact_faces.lattice_directions = 0;
        return make_convex_solid(faceted_sphere(st, r), exact_faces);
    }
    SdfNodePtr cylinder(const ScadStatement& st) {
        const CylinderArgs c = cylinder_args(st);
        if (c.h <= 0.0 || c.r1 < 0.0 || c.r2 < 0.0 || (c.r1 == 0.0 && c.r2 == 0.0)) return nullptr;
        SdfNodePtr s;
        if (o_.facets) {
            ConvexSolidOptions exact_faces;
            exact_faces.lattice_directions = 0;
            s = make_convex_solid(faceted_frustum(st, c), exact_faces);
        } else {
            s = c.r1 == c.r2 ? make_cylinder(c.r1, c.h) : make_cone(c.r1, c.r2, c.h);
        }
        return c.center ? s : make_transform(s, translation(Vec3(0, 0, 0.5 * c.h)));
    }

    std::vector<Vec3> points3(const ScadStatement& st, const ScadValue* v) const {
        if (!v || v->kind != Kind::Vector) fail(st, "points must be a vector of [x, y, z]");
        std::vector<Vec3> out;
        for (const auto& p : v->items) {
            const std::vector<double> c = numbers(st, p, "points");
            if (c.size() != 3) fail(st, "points must be a vector of [x, y, z]");
            out.emplace_back(c[0], c[1], c[2]);
        }
        return out;
    }
    TriangleMesh polyhedron_mesh(const ScadStatement& st) const {
        TriangleMesh m;
        m.vertices = points3(st, arg(st, "points", 0));
        const ScadValue* f = arg(st, "faces", 1);
        if (!f || f->kind == Kind::Undef) f = arg(st, "triangles");
        if (!f || f->kind != Kind::Vector) fail(st, "faces must be a vector of index lists");
        for (size_t i = 0; i < f->items.size(); ++i) {
            const std::vector<double> idx = numbers(st, f->items[i], "faces");
            if (idx.size() < 3) fail(st, "face " + std::to_string(i) + " has fewer than 3 points");
            for (double x : idx)
                if (x < 0 || x != std::floor(x) || x >= double(m.vertices.size()))
                    fail(st, "face " + std::to_string(i) + " uses point " + std::to_string(x) + " of " +
                                 std::to_string(m.vertices.size()));
            for (size_t k = 1; k + 1 < idx.size(); ++k)  // fan: faces are planar polygons
                m.triangles.push_back({uint32_t(idx[0]), uint32_t(idx[k]), uint32_t(idx[k + 1])});
        }
        return m;
    }
    SdfNodePtr polyhedron(const ScadStatement& st) { return make_polyhedron(polyhedron_mesh(st)); }

    // ---- hull and minkowski: convex parts by support function
    std::optional<ConvexSupport> convex_list(const std::vector<ScadStatement>& list) {
        std::vector<ConvexSupport> parts;
        for (const auto& c : list)
            if (auto k = convex(c)) parts.push_back(std::move(*k));
        if (parts.empty()) return std::nullopt;
        return convex_hull_of(std::move(parts));
    }
    std::optional<ConvexSupport> convex(const ScadStatement& st) {
        if (skipped(st)) return std::nullopt;
        const std::string& n = st.name;
        if (is_group(n) || n == "hull") return convex_list(st.children);
        if (n == "multmatrix") {
            auto k = convex_list(st.children);
            if (!k) return k;
            return convex_transform(*k, matrix(st));
        }
        if (n == "sphere") {
            const double r = sphere_radius(st);
            if (r <= 0.0) return std::nullopt;
            return o_.facets ? faceted_sphere(st, r) : convex_sphere(r);
        }
        if (n == "cube") {
            SdfNodePtr probe = cube(st);
            if (!probe) return std::nullopt;
            const Box3 b = probe->bounds();
            return convex_transform(convex_box(b.sizes()), translation(b.center()));
        }
        if (n == "cylinder") {
            const CylinderArgs c = cylinder_args(st);
            if (c.h <= 0.0 || c.r1 < 0.0 || c.r2 < 0.0 || (c.r1 == 0.0 && c.r2 == 0.0)) return std::nullopt;
            ConvexSupport k = o_.facets ? faceted_frustum(st, c) : convex_frustum(c.r1, c.r2, c.h);
            return c.center ? k : convex_transform(k, translation(Vec3(0, 0, 0.5 * c.h)));
        }
        if (n == "polyhedron") {
            std::vector<Vec3> pts = polyhedron_mesh(st).vertices;
            return pts.size() <= 64 ? convex_polytope(std::move(pts)) : convex_points(std::move(pts));
        }
        if (n == "minkowski") {
            std::vector<ConvexSupport> parts;
            for (const auto& c : st.children)
                if (auto k = convex(c)) parts.push_back(std::move(*k));
            if (parts.empty()) return std::nullopt;
            return convex_minkowski_sum(std::move(parts));
        }
        unsupported(st, "inside hull() or minkowski() only convex primitives (cube, sphere, cylinder, polyhedron), "
                        "their transforms, groups, hulls and sums are supported");
    }

    // minkowski(): of convex parts exactly by support functions; of any solid with spheres (translated or not)
    // as the rounded offset f - r.
    SdfNodePtr minkowski(const ScadStatement& st) {
        std::vector<const ScadStatement*> kids;
        for (const auto& c : st.children)
            if (!skipped(c)) kids.push_back(&c);
        if (kids.empty()) return nullptr;
        if (kids.size() == 1) return solid(*kids.front());
        bool all_convex = true;
        for (const auto* c : kids) all_convex = all_convex && is_convex(*c);
        if (all_convex) {
            std::vector<ConvexSupport> parts;
            for (const auto* c : kids)
                if (auto k = convex(*c)) parts.push_back(std::move(*k));
            if (parts.empty()) return nullptr;
            return make_convex_solid(convex_minkowski_sum(std::move(parts)));
        }
        // Not all convex: the first child offset by the spheres that follow. The offset f - r is the sum only
        // where f is the exact distance outside the solid. Below a difference() or intersection() f is a bound
        // (max of the operands) that can be far too small: a bore whose cylinder pokes out of the plate by
        // less than r is plugged, and creases bulge by up to (sqrt 3 - 1) r. Refuse rather than mesh that.
        if (const ScadStatement* inexact = inexact_distance_below(*kids.front()))
            unsupported(st, "minkowski() of a non-convex solid is supported only for unions of primitives and "
                            "their transforms: child 1 contains " + inexact->name + "() at line " +
                            std::to_string(inexact->line) + ", whose distance is only a bound, so the rounded "
                            "offset would fill holes; round the parts first and apply the " + inexact->name +
                            "() to the results");
        SdfNodePtr base = solid(*kids.front());
        if (!base) return nullptr;
        double r = 0.0;
        Vec3 shift = Vec3::Zero();
        for (size_t i = 1; i < kids.size(); ++i) {
            if (!ball(*kids[i], r, shift))
                unsupported(st, "minkowski() of a non-convex solid is supported only with spheres (translated by "
                                "multmatrix); child " + std::to_string(i + 1) + " at line " +
                                std::to_string(kids[i]->line) + " is " + kids[i]->name + "()");
        }
        if (shift.norm() > 0) base = make_transform(base, translation(shift));
        return r > 0 ? std::make_shared<Offset3>(base, r) : base;
    }
    // Whether `list` (under the transform m) holds only spheres of one radius, through groups, hulls and
    // multmatrix similarities; their centres and radius are appended / set (r < 0 on entry: not yet known).
    bool equal_spheres(const std::vector<ScadStatement>& list, const Mat4& m, std::vector<Vec3>& centres, double& r) const {
        for (const auto& c : list) {
            if (skipped(c)) continue;
            const std::string& n = c.name;
            if (is_group(n) || n == "hull") {
                if (!equal_spheres(c.children, m, centres, r)) return false;
            } else if (n == "multmatrix") {
                if (!equal_spheres(c.children, m * matrix(c), centres, r)) return false;
            } else if (n == "sphere") {
                const Mat3 a = m.topLeftCorner<3, 3>();
                const double scale = std::cbrt(std::abs(a.determinant()));
                if (!(scale > 0) || !(a.transpose() * a).isApprox(scale * scale * Mat3::Identity(), 1e-9)) return false;
                const double radius = sphere_radius(c) * scale;
                if (r < 0) r = radius;
                if (!(radius > 0) || std::abs(radius - r) > 1e-9 * std::max(1.0, r)) return false;
                centres.push_back(m.topRightCorner<3, 1>());
            } else {
                return false;
            }
        }
        return true;
    }
    // The first statement below st (st included, modifiers respected) whose distance is only a bound
    // outside the solid, where the offset of minkowski() needs the exact one: difference() and
    // intersection() (the max of their operands). Null when there is none.
    const ScadStatement* inexact_distance_below(const ScadStatement& st) const {
        if (skipped(st)) return nullptr;
        if (st.name == "difference" || st.name == "intersection") return &st;
        for (const auto& c : st.children)
            if (const ScadStatement* k = inexact_distance_below(c)) return k;
        return nullptr;
    }
    // Whether st is certainly a convex solid (so its support function describes it, not its hull).
    bool is_convex(const ScadStatement& st) const {
        const std::string& n = st.name;
        if (n == "sphere" || n == "cube" || n == "cylinder" || n == "hull") return true;
        if (n == "minkowski") {
            for (const auto& c : st.children)
                if (!skipped(c) && !is_convex(c)) return false;
            return true;
        }
        if (is_group(n) || n == "multmatrix") {
            const ScadStatement* only = nullptr;
            for (const auto& c : st.children) {
                if (skipped(c)) continue;
                if (only) return false;  // a union of several parts
                only = &c;
            }
            return only && is_convex(*only);
        }
        return false;  // polyhedra may be non-convex; extrusions and booleans are not described by support
    }
    // Whether st is a sphere, possibly under groups and translations; adds its radius and offset.
    bool ball(const ScadStatement& st, double& r, Vec3& shift) const {
        if (st.name == "sphere") {
            const double s = sphere_radius(st);
            r += std::max(s, 0.0);
            return true;
        }
        const bool wrapper = is_group(st.name) || st.name == "multmatrix";
        if (!wrapper || st.children.size() != 1) return false;
        Vec3 t = Vec3::Zero();
        if (st.name == "multmatrix") {
            const Mat4 m = matrix(st);
            if (!m.topLeftCorner<3, 3>().isIdentity(1e-12)) return false;
            t = m.topRightCorner<3, 1>();
        }
        if (!ball(st.children.front(), r, shift)) return false;
        shift += t;
        return true;
    }

    // ---- extrusions and 2D
    SdfNodePtr linear_extrude(const ScadStatement& st) {
        LinearExtrudeOptions le;
        le.height = number(st, "height", 0, 100.0);
        le.center = boolean(st, "center", 1, false);
        le.twist = number(st, "twist", -1, 0.0);
        if (const ScadValue* s = arg(st, "scale"); s && s->kind != Kind::Undef) {
            if (s->kind == Kind::Number) le.scale = Vec2(s->number, s->number);
            else {
                const std::vector<double> v = numbers(st, *s, "scale");
                if (v.size() != 2) fail(st, "scale must be a number or [sx, sy]");
                le.scale = Vec2(v[0], v[1]);
            }
        }
        if (le.height <= 0.0) return nullptr;
        Sdf2Ptr shape = shape_list(st.children);
        return shape ? make_linear_extrude(std::move(shape), le) : nullptr;
    }
    SdfNodePtr rotate_extrude(const ScadStatement& st) {
        const double angle = number(st, "angle", -1, 360.0);
        Sdf2Ptr shape = shape_list(st.children);
        if (!shape || angle == 0.0) return nullptr;
        int frags = 0;
        if (o_.facets) {
            const Box2 b = shape->bounds();
            const double r = std::max(std::abs(b.min().x()), std::abs(b.max().x()));
            frags = fragments(st, r);
            if (std::abs(angle) < 360.0) frags = std::max(int(std::ceil(frags * std::abs(angle) / 360.0)), 1);
        }
        return make_rotate_extrude(std::move(shape), std::clamp(angle, -360.0, 360.0), frags);
    }

    Sdf2Ptr shape_list(const std::vector<ScadStatement>& list) {
        std::vector<Sdf2Ptr> parts;
        for (const auto& st : list)
            if (Sdf2Ptr s = shape(st)) parts.push_back(std::move(s));
        return parts.empty() ? nullptr : make_union_2d(std::move(parts));
    }
    Eigen::Matrix3d matrix_2d(const ScadStatement& st) const {
        const Mat4 m = matrix(st);
        Eigen::Matrix3d a = Eigen::Matrix3d::Identity();
        a.topLeftCorner<2, 2>() = m.topLeftCorner<2, 2>();
        a(0, 2) = m(0, 3);
        a(1, 2) = m(1, 3);
        return a;
    }
    std::vector<Vec2> circle_points(const ScadStatement& st, double r, int n) const {
        (void)st;
        std::vector<Vec2> pts;
        for (int j = 0; j < n; ++j) pts.emplace_back(r * std::cos(2 * kPi * j / n), r * std::sin(2 * kPi * j / n));
        return pts;
    }
    double circle_radius(const ScadStatement& st) const {
        double r = number(st, "r", 0, 1.0);
        if (const ScadValue* d = arg(st, "d"); d && d->kind == Kind::Number) r = 0.5 * d->number;
        return r;
    }
    std::vector<Vec2> square_points(const ScadStatement& st) const {
        Vec2 size(1, 1);
        if (const ScadValue* v = arg(st, "size", 0)) {
            if (v->kind == Kind::Number) size = Vec2(v->number, v->number);
            else {
                const std::vector<double> s = numbers(st, *v, "size");
                if (s.size() != 2) fail(st, "size must be a number or [x, y]");
                size = Vec2(s[0], s[1]);
            }
        }
        if (size.minCoeff() <= 0.0) return {};
        const Vec2 lo = boolean(st, "center", 1, false) ? Vec2(-0.5 * size) : Vec2(0, 0);
        return {lo, lo + Vec2(size.x(), 0), lo + size, lo + Vec2(0, size.y())};
    }
    std::vector<std::vector<Vec2>> polygon_rings(const ScadStatement& st) const {
        const ScadValue* v = arg(st, "points", 0);
        // OpenSCAD exports `points = undef` where the .scad computed nothing (a missing library's table, as in
        // its example023) and renders such a polygon as empty: so does this reader.
        if (v && v->kind == Kind::Undef) return {};
        if (!v || v->kind != Kind::Vector) fail(st, "points must be a vector of [x, y]");
        std::vector<Vec2> pts;
        for (const auto& p : v->items) {
            const std::vector<double> c = numbers(st, p, "points");
            if (c.size() != 2) fail(st, "points must be a vector of [x, y]");
            pts.emplace_back(c[0], c[1]);
        }
        const ScadValue* paths = arg(st, "paths", 1);
        if (!paths || paths->kind == Kind::Undef) return {pts};
        if (paths->kind != Kind::Vector) fail(st, "paths must be a vector of index lists");
        std::vector<std::vector<Vec2>> rings;
        for (size_t i = 0; i < paths->items.size(); ++i) {
            std::vector<Vec2> ring;
            for (double x : numbers(st, paths->items[i], "paths")) {
                if (x < 0 || x != std::floor(x) || x >= double(pts.size()))
                    fail(st, "path " + std::to_string(i) + " uses point " + std::to_string(x) + " of " +
                                 std::to_string(pts.size()));
                ring.push_back(pts[size_t(x)]);
            }
            rings.push_back(std::move(ring));
        }
        return rings;
    }

    Sdf2Ptr shape(const ScadStatement& st) {
        if (skipped(st)) return nullptr;
        const std::string& n = st.name;
        try {
            if (is_group(n)) return shape_list(st.children);
            if (n == "intersection" || n == "difference") {
                std::vector<Sdf2Ptr> parts;
                bool first = true;
                for (const auto& c : st.children) {
                    if (skipped(c)) continue;
                    Sdf2Ptr x = shape(c);
                    if (!x && (first || n == "intersection")) return nullptr;
                    first = false;
                    if (x) parts.push_back(std::move(x));
                }
                if (parts.empty()) return nullptr;
                return n == "intersection" ? make_intersection_2d(std::move(parts)) : make_difference_2d(std::move(parts));
            }
            if (n == "multmatrix") {
                Sdf2Ptr c = shape_list(st.children);
                return c ? make_transform_2d(std::move(c), matrix_2d(st)) : nullptr;
            }
            if (n == "circle") {
                const double r = circle_radius(st);
                if (r <= 0.0) return nullptr;
                if (!o_.facets) return make_circle_2d(r);
                return make_polygon_2d({circle_points(st, r, fragments(st, r))});
            }
            if (n == "square") {
                std::vector<Vec2> pts = square_points(st);
                return pts.empty() ? nullptr : make_polygon_2d({std::move(pts)});
            }
            if (n == "polygon") {
                std::vector<std::vector<Vec2>> rings = polygon_rings(st);
                return rings.empty() ? nullptr : make_polygon_2d(std::move(rings));
            }
            if (n == "text") return text(st);
            if (n == "import") return import_shape(st);
            if (n == "projection") {
                SdfNodePtr solid = solid_list(st.children);
                return solid ? make_projection_2d(std::move(solid), boolean(st, "cut", 0, false)) : nullptr;
            }
            if (n == "offset") {
                const double delta = number(st, "delta", -1, 0.0);
                const ScadValue* r = arg(st, "r", 0);
                if ((!r || r->kind == Kind::Undef) && delta != 0.0)
                    unsupported(st, "sharp offsets (delta, chamfer); only the rounded offset r is supported");
                Sdf2Ptr c = shape_list(st.children);
                return c ? make_offset_2d(std::move(c), number(st, "r", 0, 0.0)) : nullptr;
            }
            if (n == "hull") {
                std::vector<Vec2> pts;
                for (const auto& c : st.children) hull_points(c, Eigen::Matrix3d::Identity(), pts);
                std::vector<Vec2> hull = convex_hull_2d(std::move(pts));
                return hull.size() >= 3 ? make_polygon_2d({std::move(hull)}) : nullptr;
            }
        } catch (const InputError& e) {
            const std::string what = e.what();
            if (what.rfind(file_ + ":", 0) == 0) throw;
            fail(st, what);
        }
        if (n == "cube" || n == "sphere" || n == "cylinder" || n == "polyhedron" || n == "linear_extrude" ||
            n == "rotate_extrude")
            fail(st, "a 3D solid inside a 2D context (linear_extrude / rotate_extrude take 2D shapes)");
        if (n == "minkowski") unsupported(st, "2D minkowski sums");
        refuse_outside_subset(st);
    }

    // 2D hull: the convex hull of the children's points, circles sampled at 1440 points (or their facets).
    void hull_points(const ScadStatement& st, const Eigen::Matrix3d& m, std::vector<Vec2>& out) const {
        if (skipped(st)) return;
        auto put = [&](const Vec2& p) { out.push_back(m.topLeftCorner<2, 2>() * p + m.topRightCorner<2, 1>()); };
        const std::string& n = st.name;
        if (is_group(n) || n == "hull") {
            for (const auto& c : st.children) hull_points(c, m, out);
        } else if (n == "multmatrix") {
            const Eigen::Matrix3d mm = m * matrix_2d(st);
            for (const auto& c : st.children) hull_points(c, mm, out);
        } else if (n == "circle") {
            const double r = circle_radius(st);
            if (r > 0)
                for (const auto& p : circle_points(st, r, o_.facets ? fragments(st, r) : 1440)) put(p);
        } else if (n == "square") {
            for (const auto& p : square_points(st)) put(p);
        } else if (n == "polygon") {
            for (const auto& ring : polygon_rings(st))
                for (const auto& p : ring) put(p);
        } else {
            unsupported(st, "inside a 2D hull() only circle, square, polygon, their transforms and groups are supported");
        }
    }
    static std::vector<Vec2> convex_hull_2d(std::vector<Vec2> p) {  // monotone chain, counterclockwise
        std::sort(p.begin(), p.end(), [](const Vec2& a, const Vec2& b) { return a.x() < b.x() || (a.x() == b.x() && a.y() < b.y()); });
        if (p.size() < 3) return p;
        std::vector<Vec2> h(2 * p.size());
        size_t k = 0;
        auto cross = [](const Vec2& o, const Vec2& a, const Vec2& b) {
            return (a.x() - o.x()) * (b.y() - o.y()) - (a.y() - o.y()) * (b.x() - o.x());
        };
        for (size_t i = 0; i < p.size(); ++i) {
            while (k >= 2 && cross(h[k - 2], h[k - 1], p[i]) <= 0) --k;
            h[k++] = p[i];
        }
        for (size_t i = p.size() - 1, t = k + 1; i-- > 0;) {
            while (k >= t && cross(h[k - 2], h[k - 1], p[i]) <= 0) --k;
            h[k++] = p[i];
        }
        h.resize(k - 1);
        return h;
    }

    std::string file_;
    OpenScadOptions o_;
    std::map<std::string, SdfNodePtr> imported_;
};

}  // namespace

int openscad_fragments(double r, double fn, double fs, double fa) {
    if (!(r >= 1e-10)) return 3;
    if (fn > 0.0) return std::max(int(fn), 3);
    return int(std::ceil(std::max(std::min(360.0 / fa, r * 2 * kPi / fs), 5.0)));
}

SdfNodePtr openscad_to_sdf(const std::vector<ScadStatement>& statements, const std::string& file,
                           const OpenScadOptions& options) {
    SdfNodePtr root = Converter(file, options).solid_list(statements);
    if (!root) throw InputError(file + ": the model is empty (no 3D solid)");
    return root;
}

SdfNodePtr parse_openscad_csg(const std::string& text, const std::string& file, const OpenScadOptions& options) {
    return openscad_to_sdf(parse_openscad_statements(text, file), file, options);
}

SdfNodePtr read_openscad_csg(const std::string& path, const OpenScadOptions& options) {
    std::ifstream in(path, std::ios::binary);
    if (!in) throw IoError(path + ": cannot open");
    std::ostringstream text;
    text << in.rdbuf();
    if (in.bad()) throw IoError(path + ": read failed");
    return parse_openscad_csg(text.str(), path, options);
}

namespace {

bool on_path(const std::string& program) {
    if (program.find('/') != std::string::npos) return std::filesystem::exists(program);
    const char* path = std::getenv("PATH");
    if (!path) return false;
    std::stringstream dirs(path);
    std::string dir;
    while (std::getline(dirs, dir, ':'))
        if (!dir.empty() && std::filesystem::exists(std::filesystem::path(dir) / program)) return true;
    return false;
}

}  // namespace

SdfNodePtr read_openscad_scad(const std::string& path, const OpenScadOptions& options) {
    if (!std::filesystem::exists(path)) throw IoError(path + ": cannot open");
    if (!on_path(options.openscad_program))
        throw InputError(path + ": .scad input needs the openscad program on PATH (install OpenSCAD, e.g. "
                                "`apt-get install openscad`), or export the model with `openscad -o model.csg " +
                         path + "` and render the .csg");
    std::random_device rd;
    const auto dir = std::filesystem::temp_directory_path() / ("rangequad_scad_" + std::to_string(rd()) + "_" +
                                                               std::to_string(rd()));
    std::filesystem::create_directories(dir);
    const std::string csg = (dir / "model.csg").string(), err = (dir / "stderr.txt").string();
    const std::string cmd = shell_quote(options.openscad_program) + " -o " + shell_quote(csg) + " " +
                            shell_quote(path) + " >/dev/null 2>" + shell_quote(err);
    const int status = std::system(cmd.c_str());
    std::ifstream e(err);
    std::string stderr_text((std::istreambuf_iterator<char>(e)), std::istreambuf_iterator<char>());
    auto cleanup = [&] {
        std::error_code ec;
        std::filesystem::remove_all(dir, ec);
    };
    if (status != 0 || !std::filesystem::exists(csg)) {
        cleanup();
        throw InputError(path + ": openscad failed (exit status " + std::to_string(status) + "): " + stderr_text);
    }
    try {
        // import() and surface() name files relative to the .scad, not to the exported copy.
        OpenScadOptions o = options;
        if (o.base_directory.empty()) o.base_directory = std::filesystem::absolute(path).parent_path().string();
        SdfNodePtr root = read_openscad_csg(csg, o);
        cleanup();
        return root;
    } catch (const Error& ex) {
        cleanup();
        // Name the user's file; the line numbers refer to the exported CSG.
        throw InputError(path + " (exported CSG " + csg + "): " + ex.what());
    }
}

}  // namespace rangequad
