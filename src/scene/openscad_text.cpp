// OpenSCAD's text() through FreeType (see openscad_text.h).
#include "rangequad/scene/openscad_text.h"

#include <algorithm>
#include <array>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <limits>
#include <memory>

#include <ft2build.h>
#include FT_FREETYPE_H
#include FT_OUTLINE_H

#include "rangequad/core/error.h"
#include "shell_quote.h"

namespace rangequad {
namespace {

// Curves are flattened to within this fraction of the size (0.02 of a stroke of Liberation Sans).
constexpr double kFlatness = 2e-4;

// fc-match's answer for the pattern, or empty when it is not installed or finds nothing.
std::string fc_match(const std::string& pattern) {
    const std::string cmd = "fc-match -f '%{file}' " + shell_quote(pattern) + " 2>/dev/null";
    std::unique_ptr<FILE, int (*)(FILE*)> pipe(popen(cmd.c_str(), "r"), pclose);
    if (!pipe) return {};
    std::string out;
    char buf[512];
    while (size_t n = std::fread(buf, 1, sizeof buf, pipe.get())) out.append(buf, n);
    return std::filesystem::exists(out) ? out : std::string();
}

std::string find_font(const std::string& pattern) {
    const std::string wanted = pattern.empty() ? "Liberation Sans" : pattern;
    if (std::string f = fc_match(wanted); !f.empty()) return f;
    const bool bold = wanted.find("Bold") != std::string::npos, italic = wanted.find("Italic") != std::string::npos ||
                                                                         wanted.find("Oblique") != std::string::npos;
    const std::string style = bold && italic ? "BoldItalic" : bold ? "Bold" : italic ? "Italic" : "Regular";
    for (const std::string& f :
         {"/usr/share/fonts/truetype/liberation2/LiberationSans-" + style + ".ttf",
          "/usr/share/fonts/truetype/liberation/LiberationSans-" + style + ".ttf",
          std::string("/usr/share/fonts/truetype/dejavu/DejaVuSans.ttf")})
        if (std::filesystem::exists(f)) return f;
    throw InputError("text(): no font found for '" + wanted + "' (install fontconfig and fonts-liberation2, "
                     "OpenSCAD's default font)");
}

std::vector<uint32_t> utf8_code_points(const std::string& s) {
    std::vector<uint32_t> out;
    for (size_t i = 0; i < s.size();) {
        const unsigned char c = static_cast<unsigned char>(s[i]);
        const int n = c < 0x80 ? 1 : (c >> 5) == 6 ? 2 : (c >> 4) == 14 ? 3 : (c >> 3) == 30 ? 4 : 0;
        if (n == 0 || i + size_t(n) > s.size()) throw InputError("text(): the text is not valid UTF-8");
        uint32_t cp = n == 1 ? c : n == 2 ? (c & 0x1F) : n == 3 ? (c & 0x0F) : (c & 0x07);
        for (int k = 1; k < n; ++k) {
            const unsigned char d = static_cast<unsigned char>(s[i + size_t(k)]);
            if ((d >> 6) != 2) throw InputError("text(): the text is not valid UTF-8");
            cp = (cp << 6) | (d & 0x3F);
        }
        out.push_back(cp);
        i += size_t(n);
    }
    return out;
}

// Collects one glyph's contours, flattening its curves.
struct OutlineSink {
    std::vector<std::vector<Vec2>> contours;
    Vec2 pen = Vec2::Zero(), offset = Vec2::Zero();
    double scale = 1.0, tolerance = 1e-3;
    int segments = 16;

    Vec2 at(const FT_Vector* v) const { return offset + scale * Vec2(double(v->x), double(v->y)); }
    static OutlineSink& of(void* user) { return *static_cast<OutlineSink*>(user); }
    static int move_to(const FT_Vector* to, void* user) {
        OutlineSink& s = of(user);
        s.contours.emplace_back();
        s.pen = s.at(to);
        s.contours.back().push_back(s.pen);
        return 0;
    }
    static int line_to(const FT_Vector* to, void* user) {
        OutlineSink& s = of(user);
        s.pen = s.at(to);
        s.contours.back().push_back(s.pen);
        return 0;
    }
    // Steps for a piece whose curve leaves its chord by up to `deviation`: the error of n steps falls as
    // 1 / n^2, so sqrt(deviation / tolerance) keeps it within the tolerance; at most `segments`.
    int steps(double deviation) const {
        return std::clamp(int(std::ceil(std::sqrt(deviation / tolerance))), 1, segments);
    }
    static int conic_to(const FT_Vector* control, const FT_Vector* to, void* user) {
        OutlineSink& s = of(user);
        const Vec2 a = s.pen, b = s.at(control), c = s.at(to);
        const int n = s.steps(0.25 * (a - 2 * b + c).norm());
        for (int k = 1; k <= n; ++k) {
            const double t = double(k) / n;
            s.contours.back().push_back((1 - t) * (1 - t) * a + 2 * (1 - t) * t * b + t * t * c);
        }
        s.pen = c;
        return 0;
    }
    static int cubic_to(const FT_Vector* c1, const FT_Vector* c2, const FT_Vector* to, void* user) {
        OutlineSink& s = of(user);
        const Vec2 a = s.pen, b = s.at(c1), c = s.at(c2), d = s.at(to);
        const int n = s.steps(0.75 * std::max((a - 2 * b + c).norm(), (b - 2 * c + d).norm()));
        for (int k = 1; k <= n; ++k) {
            const double t = double(k) / n, u = 1 - t;
            s.contours.back().push_back(u * u * u * a + 3 * u * u * t * b + 3 * u * t * t * c + t * t * t * d);
        }
        s.pen = d;
        return 0;
    }
};

}  // namespace

TextOutlines layout_openscad_text(const TextLayoutOptions& o) {
    if (!(o.size > 0.0) || !std::isfinite(o.size)) throw InputError("text(): size must be a positive number");
    if (!std::isfinite(o.spacing)) throw InputError("text(): spacing must be a finite number");
    if (o.direction != "ltr")
        throw InputError("text(): direction \"" + o.direction + "\" is not supported (left to right, \"ltr\", only)");
    if (o.halign != "left" && o.halign != "center" && o.halign != "right")
        throw InputError("text(): halign must be \"left\", \"center\" or \"right\", not \"" + o.halign + "\"");
    if (o.valign != "baseline" && o.valign != "bottom" && o.valign != "center" && o.valign != "top")
        throw InputError("text(): valign must be \"baseline\", \"bottom\", \"center\" or \"top\", not \"" + o.valign + "\"");
    const std::vector<uint32_t> code_points = utf8_code_points(o.text);
    TextOutlines out;
    out.font_file = find_font(o.font);

    FT_Library library = nullptr;
    if (FT_Init_FreeType(&library)) throw InputError("text(): FreeType could not start");
    std::unique_ptr<FT_LibraryRec_, FT_Error (*)(FT_Library)> library_guard(library, FT_Done_FreeType);
    FT_Face face = nullptr;
    if (FT_New_Face(library, out.font_file.c_str(), 0, &face))
        throw InputError("text(): cannot load the font " + out.font_file);
    std::unique_ptr<FT_FaceRec_, FT_Error (*)(FT_Face)> face_guard(face, FT_Done_Face);
    if (!FT_IS_SCALABLE(face) || face->units_per_EM == 0)
        throw InputError("text(): the font " + out.font_file + " has no outlines");

    OutlineSink sink;
    sink.scale = o.size * 100.0 / 72.0 / double(face->units_per_EM);
    sink.segments = std::max(1, o.curve_segments);
    sink.tolerance = kFlatness * o.size;
    FT_Outline_Funcs funcs{};
    funcs.move_to = &OutlineSink::move_to;
    funcs.line_to = &OutlineSink::line_to;
    funcs.conic_to = &OutlineSink::conic_to;
    funcs.cubic_to = &OutlineSink::cubic_to;
    // OpenSCAD 2021 advances the pen by HarfBuzz's advances in 1/64 units read as 1/1000 of its own scale
    // while the outlines are read at that scale, so the glyphs stand 1000/1024 of their advances apart
    // (measured: "HHHH" in Liberation Sans at size 10 spans 38.282 in its render, the advances 39.0).
    const double advance_scale = sink.scale * 1000.0 / 1024.0;
    double pen_x = 0.0;
    FT_UInt previous = 0;
    for (uint32_t cp : code_points) {
        const FT_UInt glyph = FT_Get_Char_Index(face, cp);
        if (previous && glyph && FT_HAS_KERNING(face)) {
            FT_Vector kern;
            if (!FT_Get_Kerning(face, previous, glyph, FT_KERNING_UNSCALED, &kern)) pen_x += advance_scale * double(kern.x);
        }
        if (FT_Load_Glyph(face, glyph, FT_LOAD_NO_SCALE | FT_LOAD_NO_HINTING | FT_LOAD_NO_BITMAP))
            throw InputError("text(): cannot load the glyph of U+" + std::to_string(cp) + " from " + out.font_file);
        sink.contours.clear();
        sink.offset = Vec2(pen_x, 0.0);
        if (face->glyph->format == FT_GLYPH_FORMAT_OUTLINE) FT_Outline_Decompose(&face->glyph->outline, &funcs, &sink);
        std::vector<std::vector<Vec2>> rings;
        for (auto& c : sink.contours) {
            // The closing point repeats the first; contours of fewer than three points enclose nothing.
            if (c.size() > 1 && (c.front() - c.back()).norm() < 1e-12 * o.size) c.pop_back();
            if (c.size() >= 3) rings.push_back(std::move(c));
        }
        if (!rings.empty()) out.glyphs.push_back(std::move(rings));
        pen_x += o.spacing * advance_scale * double(face->glyph->advance.x);
        previous = glyph;
    }
    // Alignment: horizontally by the advances, vertically by the outlines.
    double lo = std::numeric_limits<double>::infinity(), hi = -lo;
    for (const auto& g : out.glyphs)
        for (const auto& r : g)
            for (const Vec2& p : r) lo = std::min(lo, p.y()), hi = std::max(hi, p.y());
    const double dx = o.halign == "center" ? -0.5 * pen_x : o.halign == "right" ? -pen_x : 0.0;
    double dy = 0.0;
    if (!out.glyphs.empty()) dy = o.valign == "top" ? -hi : o.valign == "bottom" ? -lo : o.valign == "center" ? -0.5 * (lo + hi) : 0.0;
    dy *= 1000.0 / 1024.0;  // OpenSCAD measures the bounds at its advances' scale too (see above)
    for (auto& g : out.glyphs)
        for (auto& r : g)
            for (Vec2& p : r) p += Vec2(dx, dy);
    return out;
}

}  // namespace rangequad
