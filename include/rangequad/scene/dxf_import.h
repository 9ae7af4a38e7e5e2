#pragma once
// The planar shape OpenSCAD 2021 makes of a DXF file in `import(file = "x.dxf", layer = ..., origin = ...,
// scale = ...)`: closed rings whose even-odd fill is that shape, ready for make_polygon_2d (sdf_2d.h).
//
// What is read, as OpenSCAD 2021 reads it (its DxfData; the behaviours marked * were checked against the
// installed openscad 2021.01 by exporting linear_extrude(1) of the import and measuring the volume):
//   - ASCII DXF: pairs of lines, a group code then its value; CRLF, CR and LF line ends; values trimmed.
//   - Sections ENTITIES (the drawing) and BLOCKS (definitions used by INSERT); everything else is ignored.
//   - LINE; LWPOLYLINE (flag 70 bit 1 closes it; bulges, code 42, are ignored*: straight chords);
//     CIRCLE and ARC (counter-clockwise from code 50 to 51 degrees) flattened to openscad_fragments(r) pieces
//     per turn (an arc gets ceil(n * sweep / 360)), the circle's first vertex at angle 0;
//     ELLIPSE (major axis end 11/21 relative to the centre, ratio 40, parameters 41..42 in radians);
//     INSERT of a block: its lines scaled by 41/42, rotated by 50 degrees, then times `scale` and moved to the
//     insertion point (the block's base point is ignored, like OpenSCAD). Blocks keep their own coordinates
//     and ignore the layer filter; the INSERT's layer is what is filtered.
//   - Not drawn (counted in DxfImportStats::skipped, OpenSCAD warns "Unsupported DXF Entity"): POLYLINE /
//     VERTEX / SEQEND* (unless DxfImportOptions::polylines), SPLINE, TEXT, HATCH, ... DIMENSION is data for
//     dxf_dim(), never geometry.
//   - Every end point is snapped to a 0.001 grid, merging with an existing point in a neighbouring cell
//     (OpenSCAD's Grid2d, GRID_COARSE); segments are chained through shared points: first the chains that
//     start at a free end (open), then the loops. An open chain is closed by a straight segment between its
//     ends* (OpenSCAD's "closing them to be compatible"), or dropped with DxfImportOptions::close_open_paths
//     false; both are counted in DxfImportStats::open_paths. The rings are filled by the even-odd rule*
//     (OpenSCAD's Clipper sanitize), so overlapping loops cancel.
//   - Quirks kept so the shape is OpenSCAD's: `origin` is also subtracted from an ELLIPSE's major-axis vector
//     (11/21) and `scale` multiplies its axis ratio (40) as it does radii.
//
// Where it departs from OpenSCAD (which warns and goes on, or stops reading silently): malformed input is an
// InputError "FILE: line L: ..." (a group code that is not an integer, a number that does not parse or is not
// finite, an entity without the coordinates it needs, a group code without a value at the end, a file that
// ends inside a drawn entity, a binary DXF, more than 2 million segments); an unreadable file is an IoError.
// A grid-polluting quirk of OpenSCAD (block lines registered at the global lines' points) is not reproduced;
// it can only change which of several loops through a point an open chain starts from.
//
// Thread safety: pure functions.
#include <cstddef>
#include <map>
#include <string>
#include <vector>

#include "rangequad/scene/sdf_2d.h"

namespace rangequad {

struct DxfImportOptions {
    std::string layer;      // empty: every layer (OpenSCAD's default and its export's layer = "")
    Vec2 origin{0.0, 0.0};  // subtracted from every entity's coordinates before scaling
    double scale = 1.0;     // multiplies coordinates and radii after the origin is subtracted; <= 0 reads as 1
                            // (OpenSCAD's rule)
    // Fragment settings of the import statement ($fn, $fa, $fs) for circles, arcs and ellipses, read with
    // openscad_fragments() (openscad.h). fn > 0 wins; otherwise fa and fs must be positive.
    double fn = 0.0;
    double fa = 12.0;
    double fs = 2.0;
    // OpenSCAD 2021 closes an open chain with a straight segment between its ends; false drops it.
    bool close_open_paths = true;
    // Also draw POLYLINE/VERTEX/SEQEND (2D polylines; straight segments, closed by flag 70 bit 1). OpenSCAD
    // 2021 skips them, so the default keeps its shape.
    bool polylines = false;
};

struct DxfImportStats {
    std::map<std::string, size_t> entities;  // drawn entities of the layer, by type (blocks' contents not counted)
    std::map<std::string, size_t> skipped;   // entities of the layer (and in blocks) not drawn, by type
    size_t segments = 0;                     // straight pieces after flattening, before chaining
    size_t closed_paths = 0;                 // chains that came back to their start
    size_t open_paths = 0;                   // chains with free ends (closed straight, or dropped: see options)
    size_t degenerate_paths = 0;             // chains of fewer than 3 distinct points (no area), left out
};

// Reads the DXF file at `path`. Returns rings of at least 3 points, no repeated closing point, no two
// consecutive points equal; possibly none (an empty layer). Fills *stats when given.
// Throws IoError when the file cannot be read, InputError as described above (naming `path` and the line),
// and InputError for options out of range (a non-finite origin or scale, fn <= 0 with fa or fs not
// positive, fragment counts beyond a million).
std::vector<std::vector<Vec2>> read_dxf_rings(const std::string& path, const DxfImportOptions& options = {},
                                              DxfImportStats* stats = nullptr);

// The same from the text of a DXF file; `file` names it in messages.
std::vector<std::vector<Vec2>> parse_dxf_rings(const std::string& text, const std::string& file,
                                               const DxfImportOptions& options = {}, DxfImportStats* stats = nullptr);

}  // namespace rangequad
