#pragma once
// OpenSCAD's surface(file = "x.dat", center): the solid under a height map, as OpenSCAD 2021 builds it.
//
// The file holds rows of numbers separated by spaces or tabs (lines starting with '#' and empty lines are
// skipped). Row i, column j is the height z at (x, y) = (j, i), shifted by -((columns - 1) / 2, (rows - 1) / 2)
// with center (z is not centred). Each cell's top is four triangles about its centre, at the mean of its four
// corners' heights; the sides are vertical and the bottom is flat at min(0, lowest height - 1).
#include <string>

#include "rangequad/core/triangle_mesh.h"

namespace rangequad {

// The closed, outward-oriented triangle mesh of that solid. Throws IoError when the file cannot be read and
// InputError naming the file and line for a value that is not a finite number, rows of different lengths, or
// fewer than 2 rows or columns.
TriangleMesh read_openscad_surface(const std::string& path, bool center);

}  // namespace rangequad
