#pragma once
// OpenSCAD's text(): the outlines of a line of text in a font, as OpenSCAD 2021 lays it out.
//
// The font is found as OpenSCAD finds it, through fontconfig (the fc-match program) from a pattern such as
// "Liberation Sans:style=Bold" (empty: "Liberation Sans", OpenSCAD's default); without fc-match, the
// Liberation or DejaVu fonts in the usual Debian folders. The glyphs' outlines (FreeType, unhinted, in font
// units) are scaled so that the em square is size x 100 / 72 (OpenSCAD sets the character size in points at
// 100 dpi: a capital of Liberation Sans is about 0.69 size x 1.39). They are placed along the baseline by
// their advances (times spacing) and the font's kerning, both times 1000 / 1024 as OpenSCAD's are, and
// aligned: halign by the advances' total (left, center, right), valign by the outlines' bounds (baseline,
// bottom, center, top; that offset times 1000 / 1024 as well). Quadratic and cubic pieces are flattened to
// within 2e-4 size of the curve, in at most curve_segments straight steps. Only left-to-right text on one
// line is laid out (no shaping beyond kerning: ligatures and complex scripts come out as separate glyphs).
#include <string>
#include <vector>

#include "rangequad/scene/sdf_2d.h"

namespace rangequad {

struct TextLayoutOptions {
    std::string text;           // UTF-8
    double size = 10.0;
    std::string font;           // fontconfig pattern; empty: "Liberation Sans"
    std::string halign = "left", valign = "baseline";
    double spacing = 1.0;
    std::string direction = "ltr";
    int curve_segments = 16;    // at most this many straight steps per quadratic or cubic piece of an outline
};

struct TextOutlines {
    // Per glyph, its closed contours (even-odd within a glyph gives the glyph; glyphs may overlap, so take
    // their union).
    std::vector<std::vector<std::vector<Vec2>>> glyphs;
    std::string font_file;  // the font used
};

// Throws InputError (the message says what to install or change) for a font that cannot be found or
// loaded, text that is not UTF-8, a direction other than ltr, a size that is not positive, or an unknown
// alignment.
TextOutlines layout_openscad_text(const TextLayoutOptions& options);

}  // namespace rangequad
