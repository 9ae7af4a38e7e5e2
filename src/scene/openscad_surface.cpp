// OpenSCAD's surface() height maps as closed triangle meshes (see openscad_surface.h).
#include "rangequad/scene/openscad_surface.h"

#include <algorithm>
#include <cmath>
#include <fstream>
#include <sstream>
#include <vector>

#include "rangequad/core/error.h"

namespace rangequad {

TriangleMesh read_openscad_surface(const std::string& path, bool center) {
    std::ifstream in(path, std::ios::binary);
    if (!in) throw IoError(path + ": cannot open");
    std::vector<std::vector<double>> rows;
    std::string line;
    int line_number = 0, first_row_line = 0;
    while (std::getline(in, line)) {
        ++line_number;
        if (!line.empty() && line.back() == '\r') line.pop_back();
        const size_t start = line.find_first_not_of(" \t");
        if (start == std::string::npos || line[start] == '#') continue;
        std::vector<double> row;
        std::istringstream words(line);
        std::string word;
        while (words >> word) {
            char* end = nullptr;
            const double v = std::strtod(word.c_str(), &end);
            if (end == word.c_str() || *end != '\0' || !std::isfinite(v))
                throw InputError(path + ": line " + std::to_string(line_number) + ": '" + word +
                                 "' is not a finite number (a height map holds rows of numbers)");
            row.push_back(v);
        }
        if (rows.empty()) first_row_line = line_number;
        else if (row.size() != rows.front().size())
            throw InputError(path + ": line " + std::to_string(line_number) + ": " + std::to_string(row.size()) +
                             " heights, but the first row (line " + std::to_string(first_row_line) + ") has " +
                             std::to_string(rows.front().size()));
        rows.push_back(std::move(row));
    }
    if (in.bad()) throw IoError(path + ": read failed");
    if (rows.size() < 2 || rows.front().size() < 2)
        throw InputError(path + ": a height map needs at least 2 rows of 2 numbers (found " + std::to_string(rows.size()) +
                         " rows of " + std::to_string(rows.empty() ? 0 : rows.front().size()) + ")");
    const size_t ny = rows.size(), nx = rows.front().size();
    double lowest = 0.0;
    for (const auto& r : rows)
        for (double v : r) lowest = std::min(lowest, v - 1.0);
    const double ox = center ? -0.5 * double(nx - 1) : 0.0, oy = center ? -0.5 * double(ny - 1) : 0.0;

    TriangleMesh m;
    // Top grid points, then bottom grid points, then cell centres.
    auto top = [&](size_t i, size_t j) { return uint32_t(i * nx + j); };
    auto bottom = [&](size_t i, size_t j) { return uint32_t(nx * ny + i * nx + j); };
    for (size_t i = 0; i < ny; ++i)
        for (size_t j = 0; j < nx; ++j) m.vertices.push_back(Vec3(ox + double(j), oy + double(i), rows[i][j]));
    for (size_t i = 0; i < ny; ++i)
        for (size_t j = 0; j < nx; ++j) m.vertices.push_back(Vec3(ox + double(j), oy + double(i), lowest));
    for (size_t i = 0; i + 1 < ny; ++i)
        for (size_t j = 0; j + 1 < nx; ++j) {
            const double z = 0.25 * (rows[i][j] + rows[i][j + 1] + rows[i + 1][j] + rows[i + 1][j + 1]);
            const uint32_t c = uint32_t(m.vertices.size());
            m.vertices.push_back(Vec3(ox + double(j) + 0.5, oy + double(i) + 0.5, z));
            // Counter-clockwise seen from above: the top faces up.
            const uint32_t a = top(i, j), b = top(i, j + 1), d = top(i + 1, j + 1), e = top(i + 1, j);
            m.triangles.push_back({a, b, c});
            m.triangles.push_back({b, d, c});
            m.triangles.push_back({d, e, c});
            m.triangles.push_back({e, a, c});
            // The bottom faces down.
            const uint32_t ba = bottom(i, j), bb = bottom(i, j + 1), bd = bottom(i + 1, j + 1), be = bottom(i + 1, j);
            m.triangles.push_back({ba, bd, bb});
            m.triangles.push_back({ba, be, bd});
        }
    // Walls along the border, facing out: wall(p, q) for each border edge p -> q running counter-clockwise
    // around the grid seen from above.
    auto wall = [&](uint32_t p, uint32_t q, uint32_t bp, uint32_t bq) {
        m.triangles.push_back({p, bp, bq});
        m.triangles.push_back({p, bq, q});
    };
    for (size_t j = 0; j + 1 < nx; ++j) {
        wall(top(0, j), top(0, j + 1), bottom(0, j), bottom(0, j + 1));                              // y min
        wall(top(ny - 1, j + 1), top(ny - 1, j), bottom(ny - 1, j + 1), bottom(ny - 1, j));          // y max
    }
    for (size_t i = 0; i + 1 < ny; ++i) {
        wall(top(i, nx - 1), top(i + 1, nx - 1), bottom(i, nx - 1), bottom(i + 1, nx - 1));          // x max
        wall(top(i + 1, 0), top(i, 0), bottom(i + 1, 0), bottom(i, 0));                              // x min
    }
    return m;
}

}  // namespace rangequad
