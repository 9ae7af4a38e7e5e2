#include "rangequad/scene/dxf_import.h"

#include <algorithm>
#include <charconv>
#include <cmath>
#include <cstdint>
#include <filesystem>
#include <fstream>
#include <set>
#include <sstream>
#include <string_view>
#include <unordered_map>

#include "rangequad/core/error.h"
#include "rangequad/scene/openscad.h"

namespace rangequad {
namespace {

constexpr double kPi = 3.14159265358979323846;
constexpr double kGrid = 1.0 / 1024;          // OpenSCAD 2021 GRID_COARSE (measured: 2^-10, not 0.001)
constexpr double kMaxCoordinate = 1e12;       // keeps grid cells (coordinate / kGrid) far inside int64
constexpr size_t kMaxSegments = 2'000'000;    // a bound on memory for hostile fragment settings or sweeps
constexpr double kMaxFragments = 1e6;

std::string_view trimmed(std::string_view s) {
    const char* space = " \t\v\f";
    const size_t b = s.find_first_not_of(space);
    if (b == std::string_view::npos) return {};
    return s.substr(b, s.find_last_not_of(space) - b + 1);
}

// The lines of a text, numbered from 1; CRLF, LF and lone CR all end a line.
class LineReader {
public:
    explicit LineReader(std::string_view text) : text_(text) {
        if (text_.substr(0, 3) == "\xEF\xBB\xBF") pos_ = 3;  // UTF-8 byte order mark
    }
    bool next(std::string_view& line) {
        if (pos_ >= text_.size()) return false;
        size_t end = pos_;
        while (end < text_.size() && text_[end] != '\n' && text_[end] != '\r') ++end;
        line = text_.substr(pos_, end - pos_);
        if (end < text_.size() && text_[end] == '\r' && end + 1 < text_.size() && text_[end + 1] == '\n') ++end;
        pos_ = end + 1;
        ++number_;
        return true;
    }
    int number() const { return number_; }
    bool only_blank_lines_left() const {
        return text_.find_first_not_of(" \t\v\f\r\n", pos_) == std::string_view::npos;
    }

private:
    std::string_view text_;
    size_t pos_ = 0;
    int number_ = 0;
};

// What one entity said, collected until the next group 0 ends it (OpenSCAD's reading: the coordinates of
// codes 10/11 and 20/21 are appended in the order they come, whatever the entity).
struct Entity {
    std::string kind;
    int line = 0;  // of its group 0
    std::string layer, name;
    std::vector<double> xs, ys;
    double radius = 0.0;        // 40
    double code41 = 0.0;        // ELLIPSE start parameter, INSERT x scale
    double code42 = 0.0;        // ELLIPSE end parameter, INSERT y scale
    double code50 = 0.0;        // ARC start angle, INSERT rotation
    double code51 = 0.0;        // ARC end angle
    int flags = 0;              // 70
};

struct Segment {
    int a, b;  // point ids
};

struct CellKey {
    int64_t x, y;
    bool operator==(const CellKey& o) const { return x == o.x && y == o.y; }
};
struct CellHash {
    size_t operator()(const CellKey& k) const {
        return size_t(uint64_t(k.x) * 0x9E3779B97F4A7C15ull ^ uint64_t(k.y));  // unsigned: wraps, no overflow
    }
};

class DxfReader {
public:
    DxfReader(const std::string& file, const DxfImportOptions& options, DxfImportStats& stats)
        : file_(file), o_(options), stats_(stats) {
        if (!std::isfinite(o_.origin.x()) || !std::isfinite(o_.origin.y()) || !std::isfinite(o_.scale))
            throw InputError(file_ + ": DXF import: origin and scale must be finite");
        scale_ = o_.scale > 0.0 ? o_.scale : 1.0;
        if (!std::isfinite(o_.fn) || (!(o_.fn > 0.0) && !(o_.fa > 0.0 && o_.fs > 0.0)))
            throw InputError(file_ + ": DXF import: $fn must be finite, and $fa and $fs positive when $fn is 0 (got $fn = " +
                             std::to_string(o_.fn) + ", $fa = " + std::to_string(o_.fa) + ", $fs = " + std::to_string(o_.fs) + ")");
    }

    void read(std::string_view text) {
        if (text.substr(0, 18) == "AutoCAD Binary DXF") throw InputError(file_ + ": binary DXF is not supported (save as ASCII DXF)");
        LineReader lines(text);
        std::string_view code_line, value_line;
        while (lines.next(code_line)) {
            const int line = lines.number();
            const std::string_view code_text = trimmed(code_line);
            if (code_text.empty() && lines.only_blank_lines_left()) break;
            int code = 0;
            const auto [end, err] = std::from_chars(code_text.data(), code_text.data() + code_text.size(), code);
            if (err != std::errc() || end != code_text.data() + code_text.size() || code_text.empty())
                fail(line, "group code '" + std::string(code_text.substr(0, 40)) + "' is not an integer");
            if (!lines.next(value_line)) fail(line, "group code " + std::to_string(code) + " has no value (the file ends)");
            group(code, trimmed(value_line), lines.number());
        }
        if (drawn_kind(entity_.kind) && in_section())
            fail(entity_.line, "the file ends inside " + entity_.kind + " (truncated?)");
        if (polyline_open_) fail(polyline_line_, "the file ends inside POLYLINE (no SEQEND)");
    }

    std::vector<std::vector<Vec2>> rings();

private:
    [[noreturn]] void fail(int line, const std::string& what) const {
        throw InputError(file_ + ": line " + std::to_string(line) + ": " + what);
    }

    bool in_section() const { return in_entities_ || in_blocks_; }
    bool in_layer(const std::string& layer) const { return o_.layer.empty() || layer == o_.layer; }
    bool drawn_kind(const std::string& k) const {
        return k == "LINE" || k == "LWPOLYLINE" || k == "CIRCLE" || k == "ARC" || k == "ELLIPSE" || k == "INSERT" ||
               (o_.polylines && (k == "POLYLINE" || k == "VERTEX"));
    }

    double number(std::string_view v, int line) const {
        if (!v.empty() && v.front() == '+') v.remove_prefix(1);
        double x = 0.0;
        const auto [end, err] = std::from_chars(v.data(), v.data() + v.size(), x);
        if (err != std::errc() || end != v.data() + v.size() || v.empty() || !std::isfinite(x))
            fail(line, "'" + std::string(v.substr(0, 40)) + "' is not a finite number");
        return x;
    }
    int integer(std::string_view v, int line) const {
        if (!v.empty() && v.front() == '+') v.remove_prefix(1);
        int x = 0;
        const auto [end, err] = std::from_chars(v.data(), v.data() + v.size(), x);
        if (err != std::errc() || end != v.data() + v.size() || v.empty())
            fail(line, "'" + std::string(v.substr(0, 40)) + "' is not an integer");
        return x;
    }

    void group(int code, std::string_view value, int line) {
        if (code == 0) {
            end_entity();
            entity_ = Entity();
            entity_.kind = std::string(value);
            entity_.line = line - 1;
            if (entity_.kind == "INSERT") entity_.code41 = entity_.code42 = 1.0;  // default scale
            return;
        }
        if (code == 2) entity_.name = std::string(value);
        if (code == 8) entity_.layer = std::string(value);
        // Numbers only matter (and are only checked) in the entities that are drawn.
        if (!in_section() || !drawn_kind(entity_.kind)) return;
        switch (code) {
        case 10: case 11:
            entity_.xs.push_back(in_blocks_ ? number(value, line) : (number(value, line) - o_.origin.x()) * scale_);
            break;
        case 20: case 21:
            entity_.ys.push_back(in_blocks_ ? number(value, line) : (number(value, line) - o_.origin.y()) * scale_);
            break;
        case 40: entity_.radius = number(value, line) * (in_blocks_ ? 1.0 : scale_); break;
        case 41: entity_.code41 = number(value, line); break;
        case 42: entity_.code42 = number(value, line); break;
        case 50: entity_.code50 = number(value, line); break;
        case 51: entity_.code51 = number(value, line); break;
        case 70: entity_.flags = integer(value, line); break;
        default: break;
        }
    }

    Vec2 point(size_t i, const char* what) const {
        if (i >= entity_.xs.size() || i >= entity_.ys.size())
            fail(entity_.line, entity_.kind + " lacks its " + what);
        return Vec2(entity_.xs[i], entity_.ys[i]);
    }

    int fragments(double r) const {
        const double wanted = o_.fn > 0.0 ? o_.fn : std::max(std::min(360.0 / o_.fa, r * 2 * kPi / o_.fs), 5.0);
        if (!(wanted <= kMaxFragments))
            fail(entity_.line, entity_.kind + ": more than " + std::to_string(int(kMaxFragments)) +
                                   " fragments per turn (check $fn, $fa, $fs)");
        return openscad_fragments(r, o_.fn, o_.fs, o_.fa);
    }
    // Angles far beyond a turn would make OpenSCAD's "add a turn until past the start" loop endless.
    double angle(double a) const {
        if (!(std::abs(a) <= 1e6)) fail(entity_.line, entity_.kind + ": an angle beyond 1e6");
        return a;
    }
    int pieces(double fragments_per_turn, double fraction) const {
        const double n = std::ceil(fragments_per_turn * fraction);
        if (!(n <= double(kMaxSegments))) fail(entity_.line, entity_.kind + ": the sweep needs too many segments");
        return int(n);
    }

    // The entity read so far is complete (a group 0 follows): draw it, as OpenSCAD does at that moment.
    void end_entity() {
        const std::string& k = entity_.kind;
        if (polyline_open_ && k != "VERTEX") flush_polyline();
        if (k == "SECTION") {
            in_entities_ = entity_.name == "ENTITIES";
            in_blocks_ = entity_.name == "BLOCKS";
            return;
        }
        if (k == "BLOCK") { current_block_ = entity_.name; return; }
        if (k == "ENDBLK") { current_block_.clear(); return; }
        if (k.empty() || k == "ENDSEC" || k == "EOF" || !in_section()) return;
        const bool counted = in_entities_ && in_layer(entity_.layer);
        if (!drawn_kind(k) || (k == "VERTEX" && !polyline_open_)) {
            if (in_blocks_ || counted) ++stats_.skipped[k];
            return;
        }
        if (counted) ++stats_.entities[k];
        if (k == "LINE") {
            add_segment(point(0, "start point (10/20)"), point(1, "end point (11/21)"));
        } else if (k == "LWPOLYLINE") {
            if (entity_.xs.size() != entity_.ys.size()) fail(entity_.line, "LWPOLYLINE has unpaired vertex coordinates");
            const size_t n = entity_.xs.size();
            for (size_t i = 1; i < n; ++i) add_segment(point(i - 1, ""), point(i, ""));
            if ((entity_.flags & 1) && n > 0) add_segment(point(n - 1, ""), point(0, ""));
        } else if (k == "CIRCLE") {
            const Vec2 c = point(0, "centre (10/20)");
            const double r = entity_.radius;
            const int n = fragments(r);
            for (int i = 0; i < n; ++i) {
                const double a1 = (2 * kPi * i) / n, a2 = (2 * kPi * (i + 1)) / n;
                add_segment(Vec2(std::cos(a1) * r + c.x(), std::sin(a1) * r + c.y()),
                            Vec2(std::cos(a2) * r + c.x(), std::sin(a2) * r + c.y()));
            }
        } else if (k == "ARC") {
            const Vec2 c = point(0, "centre (10/20)");
            const double r = entity_.radius, start = angle(entity_.code50);
            double stop = angle(entity_.code51);
            if (start > stop) stop += 360.0 * std::ceil((start - stop) / 360.0);  // OpenSCAD adds 360 until past start
            while (start > stop) stop += 360.0;
            const double sweep = stop - start;
            const int n = pieces(fragments(r), sweep / 360);
            for (int i = 0; i < n; ++i) {
                const double a1 = (start + (sweep * i) / n) * kPi / 180.0;
                const double a2 = (start + (sweep * (i + 1)) / n) * kPi / 180.0;
                add_segment(Vec2(std::cos(a1) * r + c.x(), std::sin(a1) * r + c.y()),
                            Vec2(std::cos(a2) * r + c.x(), std::sin(a2) * r + c.y()));
            }
        } else if (k == "ELLIPSE") {
            const Vec2 c = point(0, "centre (10/20)");
            const Vec2 major = point(1, "major axis (11/21)");  // origin already subtracted: OpenSCAD's quirk
            const double start = angle(entity_.code41);
            double stop = angle(entity_.code42);
            if (start > stop) stop += 2 * kPi * std::ceil((start - stop) / (2 * kPi));
            while (start > stop) stop += 2 * kPi;
            const double r_major = major.norm();
            if (!(r_major > 0.0)) return;  // no axis, no area
            const double rot = major.y() < 0.0 ? 2 * kPi - std::acos(std::clamp(major.x() / r_major, -1.0, 1.0))
                                               : std::acos(std::clamp(major.x() / r_major, -1.0, 1.0));
            const double r_minor = r_major * entity_.radius;
            const double sweep = stop - start;
            const int n = pieces(fragments(r_major), sweep / (2 * kPi));
            Vec2 previous(0.0, 0.0);
            for (int i = 0; i <= n && n > 0; ++i) {
                const double a = start + sweep * i / n;
                const Vec2 local(std::cos(a) * r_major, std::sin(a) * r_minor);
                const Vec2 p(std::cos(rot) * local.x() - std::sin(rot) * local.y() + c.x(),
                             std::sin(rot) * local.x() + std::cos(rot) * local.y() + c.y());
                if (i > 0) add_segment(previous, p);
                previous = p;
            }
        } else if (k == "INSERT") {
            const auto it = blocks_.find(entity_.name);
            if (it == blocks_.end()) return;  // undefined (or later) block: nothing, as in OpenSCAD
            const Vec2 at = point(0, "insertion point (10/20)");
            const double a = entity_.code50 * kPi / 180.0, sx = entity_.code41, sy = entity_.code42;
            // A copy: drawing into a block (an INSERT inside a BLOCK) may grow the map or this very block.
            const std::vector<std::pair<Vec2, Vec2>> block = it->second;
            for (const auto& [p, q] : block) {
                const double lx1 = p.x() * sx, ly1 = p.y() * sy, lx2 = q.x() * sx, ly2 = q.y() * sy;
                add_segment(Vec2((std::cos(a) * lx1 - std::sin(a) * ly1) * scale_ + at.x(),
                                 (std::sin(a) * lx1 + std::cos(a) * ly1) * scale_ + at.y()),
                            Vec2((std::cos(a) * lx2 - std::sin(a) * ly2) * scale_ + at.x(),
                                 (std::sin(a) * lx2 + std::cos(a) * ly2) * scale_ + at.y()));
            }
        } else if (k == "POLYLINE") {
            // 3D meshes and polyface meshes (flags 16, 64) are not outlines.
            if (entity_.flags & (16 | 64)) {
                if (counted) { --stats_.entities[k]; ++stats_.skipped[k + " (mesh)"]; }
                return;
            }
            polyline_open_ = true;
            polyline_line_ = entity_.line;
            polyline_closed_ = entity_.flags & 1;
            polyline_layer_ = entity_.layer;
            polyline_.clear();
        } else if (k == "VERTEX") {
            polyline_.push_back(point(0, "position (10/20)"));
        }
    }

    void flush_polyline() {
        polyline_open_ = false;
        const std::string layer = entity_.layer;
        entity_.layer = polyline_layer_;  // the segments belong to the POLYLINE's layer
        const size_t n = polyline_.size();
        for (size_t i = 1; i < n; ++i) add_segment(polyline_[i - 1], polyline_[i]);
        if (polyline_closed_ && n > 0) add_segment(polyline_[n - 1], polyline_[0]);
        entity_.layer = layer;
    }

    // OpenSCAD's Grid2d::align: the point's cell, or else the nearest existing neighbouring cell (smallest
    // Manhattan distance, first in x-then-y order), snapped to the cell's corner.
    int align(const Vec2& p) {
        int64_t ix = std::llround(p.x() / kGrid), iy = std::llround(p.y() / kGrid);
        if (!cells_.count({ix, iy})) {
            int best = 10;
            int64_t bx = ix, by = iy;
            for (int64_t jx = ix - 1; jx <= ix + 1; ++jx)
                for (int64_t jy = iy - 1; jy <= iy + 1; ++jy) {
                    if (!cells_.count({jx, jy})) continue;
                    const int d = int(std::abs(ix - jx) + std::abs(iy - jy));
                    if (d < best) best = d, bx = jx, by = jy;
                }
            ix = bx, iy = by;
        }
        const auto [it, added] = cells_.try_emplace(CellKey{ix, iy}, int(points_.size()));
        if (added) {
            points_.emplace_back(double(ix) * kGrid, double(iy) * kGrid);
            point_segments_.emplace_back();
        }
        return it->second;
    }

    void add_segment(const Vec2& a, const Vec2& b) {
        if (!in_section() || (in_entities_ && !in_layer(entity_.layer))) return;
        if (!(a.cwiseAbs().maxCoeff() <= kMaxCoordinate && b.cwiseAbs().maxCoeff() <= kMaxCoordinate))
            fail(entity_.line, entity_.kind + ": a coordinate beyond 1e12 (or not finite) after origin and scale");
        const int pa = align(a), pb = align(b);
        if (in_entities_) {
            if (segments_.size() >= kMaxSegments)
                fail(entity_.line, "more than " + std::to_string(kMaxSegments) + " segments (check $fn, $fa, $fs)");
            point_segments_[size_t(pa)].push_back(int(segments_.size()));
            point_segments_[size_t(pb)].push_back(int(segments_.size()));
            segments_.push_back({pa, pb});
        }
        if (in_blocks_ && !current_block_.empty()) {
            auto& block = blocks_[current_block_];
            if (block.size() >= kMaxSegments) fail(entity_.line, "a block of more than " + std::to_string(kMaxSegments) + " segments");
            block.emplace_back(points_[size_t(pa)], points_[size_t(pb)]);
        }
    }

    std::string file_;
    DxfImportOptions o_;
    DxfImportStats& stats_;
    double scale_ = 1.0;

    Entity entity_;
    bool in_entities_ = false, in_blocks_ = false;
    std::string current_block_;
    std::unordered_map<std::string, std::vector<std::pair<Vec2, Vec2>>> blocks_;  // in block coordinates

    bool polyline_open_ = false, polyline_closed_ = false;
    int polyline_line_ = 0;
    std::string polyline_layer_;
    std::vector<Vec2> polyline_;

    std::unordered_map<CellKey, int, CellHash> cells_;
    std::vector<Vec2> points_;
    std::vector<std::vector<int>> point_segments_;  // per point, the segments ending there (twice if both ends)
    std::vector<Segment> segments_;
};

// Chains the segments as OpenSCAD's DxfData does: repeatedly the lowest-numbered segment with a free end
// (no other unused segment at that point; its first end tried first) starts an open chain, then the lowest
// unused segment starts a loop; a chain goes on along the first unused segment listed at its current point.
std::vector<std::vector<Vec2>> DxfReader::rings() {
    const size_t m = segments_.size();
    stats_.segments = m;
    std::vector<char> used(m, 0);
    std::vector<int> unused_at(points_.size(), 0);  // unused segment ends at each point
    for (const Segment& s : segments_) ++unused_at[size_t(s.a)], ++unused_at[size_t(s.b)];

    auto free_end = [&](size_t s) -> int {  // 0 or 1: an end with no other unused segment; -1: none
        const Segment& g = segments_[s];
        const int own_at_a = 1 + (g.b == g.a), own_at_b = 1 + (g.a == g.b);
        if (unused_at[size_t(g.a)] == own_at_a) return 0;
        if (unused_at[size_t(g.b)] == own_at_b) return 1;
        return -1;
    };
    std::set<size_t> starts;  // unused segments with a free end, lowest first
    for (size_t s = 0; s < m; ++s)
        if (free_end(s) >= 0) starts.insert(s);

    size_t lowest_unused = 0;
    auto use = [&](size_t s) {
        used[s] = 1;
        starts.erase(s);
        for (const int p : {segments_[s].a, segments_[s].b}) --unused_at[size_t(p)];
        for (const int p : {segments_[s].a, segments_[s].b})
            for (const int t : point_segments_[size_t(p)])
                if (!used[size_t(t)] && free_end(size_t(t)) >= 0) starts.insert(size_t(t));
    };
    auto chain = [&](size_t s, int end) {
        std::vector<int> path{end == 0 ? segments_[s].a : segments_[s].b};
        while (true) {
            const int reached = end == 0 ? segments_[s].b : segments_[s].a;
            path.push_back(reached);
            use(s);
            const auto& here = point_segments_[size_t(reached)];
            const auto next = std::find_if(here.begin(), here.end(), [&](int t) { return !used[size_t(t)]; });
            if (next == here.end()) break;
            s = size_t(*next);
            end = segments_[s].a == reached ? 0 : 1;
        }
        return path;
    };

    std::vector<std::vector<Vec2>> result;
    auto emit = [&](const std::vector<int>& path, size_t first) {
        std::vector<Vec2> ring;
        for (size_t i = first; i < path.size(); ++i) {
            const Vec2& p = points_[size_t(path[i])];
            if (ring.empty() || p != ring.back()) ring.push_back(p);
        }
        while (ring.size() > 1 && ring.front() == ring.back()) ring.pop_back();
        if (ring.size() < 3) {
            ++stats_.degenerate_paths;
            return;
        }
        result.push_back(std::move(ring));
    };

    while (!starts.empty()) {
        const size_t s = *starts.begin();
        const std::vector<int> path = chain(s, free_end(s));
        ++stats_.open_paths;
        // OpenSCAD keeps every point and closes the outline straight from the last back to the first.
        if (o_.close_open_paths) emit(path, 0);
    }
    while (true) {
        while (lowest_unused < m && used[lowest_unused]) ++lowest_unused;
        if (lowest_unused == m) break;
        const std::vector<int> path = chain(lowest_unused, 0);
        ++stats_.closed_paths;
        emit(path, 1);  // OpenSCAD drops the first point, the repeat of the last
    }
    return result;
}

}  // namespace

std::vector<std::vector<Vec2>> parse_dxf_rings(const std::string& text, const std::string& file,
                                               const DxfImportOptions& options, DxfImportStats* stats) {
    DxfImportStats local;
    DxfImportStats& s = stats ? *stats : local;
    s = DxfImportStats();
    DxfReader reader(file, options, s);
    reader.read(text);
    return reader.rings();
}

std::vector<std::vector<Vec2>> read_dxf_rings(const std::string& path, const DxfImportOptions& options,
                                              DxfImportStats* stats) {
    std::error_code ec;
    if (std::filesystem::is_directory(path, ec)) throw IoError(path + ": is a folder, not a DXF file");
    std::ifstream in(path, std::ios::binary);
    if (!in) throw IoError(path + ": cannot open the DXF file");
    std::ostringstream text;
    text << in.rdbuf();
    if (in.bad()) throw IoError(path + ": cannot read the DXF file");
    return parse_dxf_rings(text.str(), path, options, stats);
}

}  // namespace rangequad
