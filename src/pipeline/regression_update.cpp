// updated_expectations (`rangequad regress --update`): the "regress"/"expect" object of a scene file or
// sidecar rewritten from the measured figures, the rest of the file left byte for byte as it was.
#include <algorithm>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <sstream>

#include <nlohmann/json.hpp>

#include "rangequad/core/error.h"
#include "rangequad/pipeline/regression.h"

namespace rangequad {
namespace {

using ojson = nlohmann::ordered_json;

// Where things sit in a JSON text known to be well formed (it parsed): just enough to find an object member.
class JsonSpans {
public:
    explicit JsonSpans(const std::string& text) : t_(text) {}

    struct Member {
        size_t key_begin = 0;                  // the key's opening quote
        size_t value_begin = 0, value_end = 0;  // [begin, end) of the value
    };

    // The value starting at or after `pos` (whitespace skipped): [begin, end).
    std::pair<size_t, size_t> value(size_t pos) const {
        pos = skip(pos);
        const size_t begin = pos;
        return {begin, value_end(pos)};
    }

    // The member `key` of the object whose '{' is at `object_begin`, if present.
    std::optional<Member> find(size_t object_begin, const std::string& key) const {
        size_t pos = skip(object_begin + 1);
        while (pos < t_.size() && t_[pos] != '}') {
            Member m;
            m.key_begin = pos;
            const size_t key_end = string_end(pos);
            const std::string k = nlohmann::json::parse(t_.substr(pos, key_end - pos)).get<std::string>();
            pos = skip(key_end);  // at ':'
            m.value_begin = skip(pos + 1);
            m.value_end = value_end(m.value_begin);
            if (k == key) return m;
            pos = skip(m.value_end);
            if (pos < t_.size() && t_[pos] == ',') pos = skip(pos + 1);
        }
        return std::nullopt;
    }

    // The position of the '}' closing the object at `object_begin`.
    size_t object_close(size_t object_begin) const { return value_end(object_begin) - 1; }
    // Whether the object at `object_begin` has no members.
    bool empty_object(size_t object_begin) const { return t_[skip(object_begin + 1)] == '}'; }

    // The whitespace before `pos` on its line, when only whitespace precedes it there.
    std::string indent_of(size_t pos) const {
        size_t line = t_.rfind('\n', pos == 0 ? 0 : pos - 1);
        line = line == std::string::npos ? 0 : line + 1;
        const std::string lead = t_.substr(line, pos - line);
        return lead.find_first_not_of(" \t") == std::string::npos ? lead : std::string();
    }

private:
    size_t skip(size_t pos) const {
        while (pos < t_.size() && std::isspace((unsigned char)t_[pos])) ++pos;
        return pos;
    }
    size_t string_end(size_t pos) const {  // pos at the opening quote
        for (++pos; pos < t_.size(); ++pos) {
            if (t_[pos] == '\\') ++pos;
            else if (t_[pos] == '"') return pos + 1;
        }
        return t_.size();
    }
    size_t value_end(size_t pos) const {
        if (pos >= t_.size()) return pos;
        const char c = t_[pos];
        if (c == '"') return string_end(pos);
        if (c == '{' || c == '[') {
            int depth = 0;
            for (; pos < t_.size(); ++pos) {
                const char d = t_[pos];
                if (d == '"') pos = string_end(pos) - 1;
                else if (d == '{' || d == '[') ++depth;
                else if ((d == '}' || d == ']') && --depth == 0) return pos + 1;
            }
            return t_.size();
        }
        while (pos < t_.size() && !std::isspace((unsigned char)t_[pos]) && t_[pos] != ',' && t_[pos] != '}' && t_[pos] != ']')
            ++pos;
        return pos;
    }
    const std::string& t_;
};

// One line per value: {"a": 1, "b": [1, 2]}.
std::string inline_json(const ojson& j) {
    if (j.is_object()) {
        std::string s = "{";
        bool first = true;
        for (auto it = j.begin(); it != j.end(); ++it) {
            s += (first ? "" : ", ") + ojson(it.key()).dump() + ": " + inline_json(it.value());
            first = false;
        }
        return s + "}";
    }
    if (j.is_array()) {
        std::string s = "[";
        for (size_t i = 0; i < j.size(); ++i) s += (i ? ", " : "") + inline_json(j[i]);
        return s + "]";
    }
    return j.dump();
}

double floor_to(double v, double step) { return std::floor(v / step + 1e-9) * step; }
double ceil_to(double v, double step) { return std::ceil(v / step - 1e-9) * step; }
// Rounded to 1/100 without binary noise in the written text (0.83, not 0.83000000000000007).
double hundredths(double v) { return std::round(v * 100.0) / 100.0; }

// The new expect object: the old one's members in their order, each taken from the figures (tolerances and
// requirements kept, notes verbatim); with no old object, every expectation the figures can give.
ojson new_expectations(const ojson& old, bool had_expect, const RegressionFigures& f, const RegressionSpec& spec) {
    const bool genus_known = std::all_of(f.genus.begin(), f.genus.end(), [](int g) { return g >= 0; });
    const auto dist = f.max_distance_quads();
    ojson keys = old;
    if (!had_expect) {
        keys = ojson::object();
        keys["method"] = nullptr;
        keys["valid"] = nullptr;
        if (!spec.expect.closed) keys["closed"] = false, keys["boundary_loops"] = nullptr;
        keys["components"] = nullptr;
        keys["genus"] = nullptr;
        keys["quads"] = nullptr;
        keys["singular_vertices"] = nullptr;
        keys["corner_angles"] = nullptr;
        keys["max_distance_quads"] = nullptr;
    }
    ojson out = ojson::object();
    for (auto it = keys.begin(); it != keys.end(); ++it) {
        const std::string& k = it.key();
        const ojson& o = it.value();
        if (k == "valid") out[k] = f.valid;
        else if (k == "method") out[k] = f.method;
        else if (k == "components") out[k] = f.components;
        else if (k == "genus") {
            if (genus_known) out[k] = f.genus;
            else if (!o.is_null()) out[k] = o;  // an invalid mesh has no genus to take
        } else if (k == "quads") {
            ojson q = ojson::object();
            q["target"] = f.quads;
            q["relative_tolerance"] = o.is_object() && o.contains("relative_tolerance") ? o["relative_tolerance"] : ojson(0.25);
            out[k] = q;
        } else if (k == "singular_vertices" || k == "boundary_loops") {
            const size_t m = k == "singular_vertices" ? f.singular_vertices : f.boundary_loops;
            ojson c = ojson::object();
            c["target"] = m;
            c["tolerance"] = o.is_object() && o.contains("tolerance") ? o["tolerance"]
                                                                       : ojson(std::max<long long>(2, (long long)std::ceil(0.25 * double(m))));
            out[k] = c;
        } else if (k == "corner_angles") {
            if (f.quads == 0) {
                if (!o.is_null()) out[k] = o;
                continue;
            }
            ojson sub = o.is_object() ? o : ojson({{"min_deg", nullptr}, {"max_deg", nullptr}, {"good_fraction", nullptr}});
            ojson a = ojson::object();
            for (auto s = sub.begin(); s != sub.end(); ++s) {
                if (s.key() == "min_deg") a["min_deg"] = floor_to(f.min_corner_deg, 1.0);
                else if (s.key() == "max_deg") a["max_deg"] = ceil_to(f.max_corner_deg, 1.0);
                else if (s.key() == "good_fraction") a["good_fraction"] = hundredths(floor_to(f.good_corner_fraction, 0.01));
                else a[s.key()] = s.value();
            }
            out[k] = a;
        } else if (k == "max_distance_quads") {
            if (dist) out[k] = hundredths(ceil_to(*dist, 0.01));
            else if (!o.is_null()) out[k] = o;
        } else {
            out[k] = o;  // "closed" (a requirement) and notes
        }
    }
    return out;
}

std::string format_object(const ojson& j, const std::string& indent) {
    if (j.empty()) return "{}";
    std::string s = "{\n";
    size_t i = 0;
    for (auto it = j.begin(); it != j.end(); ++it, ++i)
        s += indent + "  " + ojson(it.key()).dump() + ": " + inline_json(it.value()) + (i + 1 < j.size() ? ",\n" : "\n");
    return s + indent + "}";
}

std::vector<std::string> diff_lines(const ojson& old, const ojson& now) {
    std::vector<std::string> out;
    std::vector<std::string> keys;
    for (auto it = old.begin(); it != old.end(); ++it) keys.push_back(it.key());
    for (auto it = now.begin(); it != now.end(); ++it)
        if (!old.contains(it.key())) keys.push_back(it.key());
    for (const auto& k : keys) {
        const bool in_old = old.contains(k), in_new = now.contains(k);
        if (in_old && in_new && old[k] == now[k]) continue;
        if (in_old) out.push_back("-    \"" + k + "\": " + inline_json(old[k]));
        if (in_new) out.push_back("+    \"" + k + "\": " + inline_json(now[k]));
    }
    return out;
}

std::string read_text(const std::string& path) {
    std::ifstream in(path, std::ios::binary);
    if (!in) throw IoError(path + ": cannot open the file for reading");
    std::ostringstream s;
    s << in.rdbuf();
    return s.str();
}

}  // namespace

ExpectationUpdate updated_expectations(const RegressionResult& result) {
    const RegressionScene& scene = result.scene;
    if (!result.figures.ran)
        throw InputError(scene.spec_file + ": no expectations to take: the run failed (" + result.figures.error + ")");
    ExpectationUpdate u;
    u.file = scene.spec_file;
    std::error_code ec;
    const bool exists = std::filesystem::exists(u.file, ec);
    if (!exists) {
        // A new sidecar beside the input.
        const ojson now = new_expectations(ojson::object(), false, result.figures, scene.spec);
        std::string text = "{\n  \"name\": " + ojson(scene.name).dump() + ",\n  \"description\": " +
                           ojson(scene.description).dump() + ",\n  \"input\": " +
                           ojson(std::filesystem::path(scene.input).filename().string()).dump() +
                           ",\n  \"regress\": {\n    \"expect\": " + format_object(now, "    ") + "\n  }\n}\n";
        u.new_text = text;
        u.diff = diff_lines(ojson::object(), now);
        return u;
    }
    u.old_text = read_text(u.file);
    const ojson doc = ojson::parse(u.old_text, nullptr, false);
    if (doc.is_discarded() || !doc.is_object()) throw InputError(u.file + ": not a JSON object; cannot update it");
    const JsonSpans spans(u.old_text);
    const size_t top = spans.value(0).first;
    const ojson old_expect = doc.contains("regress") && doc["regress"].contains("expect") ? doc["regress"]["expect"] : ojson::object();
    const bool had_expect = doc.contains("regress") && doc["regress"].contains("expect");
    const ojson now = new_expectations(old_expect, had_expect, result.figures, scene.spec);
    u.diff = diff_lines(old_expect, now);
    std::string& t = u.new_text;
    t = u.old_text;
    if (const auto reg = spans.find(top, "regress")) {
        if (const auto ex = spans.find(reg->value_begin, "expect")) {
            t.replace(ex->value_begin, ex->value_end - ex->value_begin, format_object(now, spans.indent_of(ex->key_begin)));
        } else {
            // Appended as the last member of "regress".
            const std::string ind = spans.indent_of(reg->key_begin) + "  ";
            const size_t close = spans.object_close(reg->value_begin);
            const bool empty = spans.empty_object(reg->value_begin);
            size_t at = close;
            while (at > reg->value_begin + 1 && std::isspace((unsigned char)t[at - 1])) --at;
            t.replace(at, close - at, std::string(empty ? "" : ",") + "\n" + ind + "\"expect\": " + format_object(now, ind) + "\n" +
                                          spans.indent_of(reg->key_begin));
        }
    } else {
        const size_t close = spans.object_close(top);
        size_t at = close;
        while (at > top + 1 && std::isspace((unsigned char)t[at - 1])) --at;
        t.replace(at, close - at, std::string(spans.empty_object(top) ? "" : ",") + "\n  \"regress\": {\n    \"expect\": " +
                                      format_object(now, "    ") + "\n  }\n");
    }
    // The new text must still parse (a safety net for the span arithmetic).
    if (ojson::parse(t, nullptr, false).is_discarded())
        throw Error(u.file + ": internal error: the updated text does not parse; the file was left alone");
    return u;
}

}  // namespace rangequad
