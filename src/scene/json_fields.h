#pragma once
// Internal: reading fields of a JSON document with errors that name the file and the field (a JSON
// pointer), and "did you mean" suggestions for unknown names. Shared by the scene file and regression spec
// parsers.
#include <algorithm>
#include <cmath>
#include <set>
#include <sstream>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "rangequad/core/error.h"

namespace rangequad::json_fields {

// Edit distance, for "did you mean" suggestions.
inline size_t edit_distance(const std::string& a, const std::string& b) {
    std::vector<size_t> row(b.size() + 1);
    for (size_t j = 0; j <= b.size(); ++j) row[j] = j;
    for (size_t i = 1; i <= a.size(); ++i) {
        size_t diag = row[0];
        row[0] = i;
        for (size_t j = 1; j <= b.size(); ++j) {
            const size_t up = row[j];
            row[j] = std::min({row[j] + 1, row[j - 1] + 1, diag + (a[i - 1] != b[j - 1])});
            diag = up;
        }
    }
    return row[b.size()];
}

// " (did you mean 'x'?)" for the closest option within two edits, else "".
inline std::string suggestion(const std::string& word, const std::set<std::string>& options) {
    std::string best;
    size_t best_d = 3;
    for (const auto& o : options) {
        const size_t d = edit_distance(word, o);
        if (d < best_d) best_d = d, best = o;
    }
    return best.empty() ? std::string() : " (did you mean '" + best + "'?)";
}

inline std::string join(const std::set<std::string>& s) {
    std::string out;
    for (const auto& x : s) out += (out.empty() ? "" : ", ") + x;
    return out;
}

inline std::string format_number(double v) {
    std::ostringstream s;
    s << v;
    return s.str();
}

// Field readers for one file: every failure throws InputError "FILE: POINTER: what".
class Reader {
public:
    explicit Reader(std::string source) : source_(std::move(source)) {}
    const std::string& source() const { return source_; }

    [[noreturn]] void fail(const std::string& pointer, const std::string& what) const {
        throw InputError(source_ + ": " + (pointer.empty() ? std::string("/") : pointer) + ": " + what);
    }

    // Unknown keys are errors; keys starting with '_' and "comment" are notes.
    void check_keys(const nlohmann::json& obj, const std::set<std::string>& allowed, const std::string& at) const {
        for (auto it = obj.begin(); it != obj.end(); ++it) {
            const std::string& k = it.key();
            if (allowed.count(k) || k.rfind("_", 0) == 0 || k == "comment") continue;
            fail(at + "/" + k, "unknown field '" + k + "'" + suggestion(k, allowed) + "; allowed here: " + join(allowed));
        }
    }
    const nlohmann::json& object(const nlohmann::json& j, const std::string& at) const {
        if (!j.is_object()) fail(at, "must be an object, got " + std::string(j.type_name()));
        return j;
    }
    double number(const nlohmann::json& j, const std::string& at) const {
        if (!j.is_number()) fail(at, "must be a number, got " + std::string(j.type_name()));
        const double v = j.get<double>();
        if (!std::isfinite(v)) fail(at, "must be finite");
        return v;
    }
    double positive(const nlohmann::json& j, const std::string& at) const {
        const double v = number(j, at);
        if (!(v > 0.0)) fail(at, "must be positive, got " + format_number(v));
        return v;
    }
    double non_negative(const nlohmann::json& j, const std::string& at) const {
        const double v = number(j, at);
        if (!(v >= 0.0)) fail(at, "must be zero or positive, got " + format_number(v));
        return v;
    }
    double in_range(const nlohmann::json& j, const std::string& at, double lo, double hi) const {
        const double v = number(j, at);
        if (!(v >= lo && v <= hi))
            fail(at, "must be in [" + format_number(lo) + ", " + format_number(hi) + "], got " + format_number(v));
        return v;
    }
    // An integer in [lo, hi] (a number with no fractional part).
    long long integer(const nlohmann::json& j, const std::string& at, long long lo, long long hi) const {
        if (!j.is_number() || std::floor(j.get<double>()) != j.get<double>())
            fail(at, "must be an integer, got " + (j.is_number() ? format_number(j.get<double>()) : std::string(j.type_name())));
        const double v = j.get<double>();
        if (v < double(lo) || v > double(hi))
            fail(at, "must be an integer in [" + std::to_string(lo) + ", " + std::to_string(hi) + "], got " + format_number(v));
        return (long long)v;
    }
    bool boolean(const nlohmann::json& j, const std::string& at) const {
        if (!j.is_boolean()) fail(at, "must be true or false, got " + std::string(j.type_name()));
        return j.get<bool>();
    }
    std::string string(const nlohmann::json& j, const std::string& at) const {
        if (!j.is_string()) fail(at, "must be a string, got " + std::string(j.type_name()));
        return j.get<std::string>();
    }

private:
    std::string source_;
};

// "line L, column C" of the byte at 0-based `offset` in `text`.
inline std::string line_and_column(const std::string& text, size_t offset) {
    size_t line = 1, column = 1;
    for (size_t i = 0; i < text.size() && i < offset; ++i) {
        if (text[i] == '\n') ++line, column = 1;
        else ++column;
    }
    return "line " + std::to_string(line) + ", column " + std::to_string(column);
}

// The JSON document of `text`; InputError "SOURCE: line L, column C: malformed JSON: WHY" otherwise. A number
// beyond double ("1e999") is nlohmann's out_of_range, not a parse_error, and carries no position: its token,
// quoted in the message, is looked up in the text.
inline nlohmann::json parse_document(const std::string& text, const std::string& source) {
    try {
        return nlohmann::json::parse(text);
    } catch (const nlohmann::json::parse_error& e) {
        // nlohmann's text reads "[json.exception.parse_error.101] parse error at line 3, column 5: ...";
        // keep its explanation after the location and put our own location first (e.byte is 1-based).
        const std::string what = e.what();
        const auto colon = what.find(": ", what.find("parse error"));
        throw InputError(source + ": " + line_and_column(text, e.byte > 0 ? e.byte - 1 : 0) + ": malformed JSON: " +
                         (colon == std::string::npos ? what : what.substr(colon + 2)));
    } catch (const nlohmann::json::exception& e) {
        std::string what = e.what();
        if (const size_t bracket = what.find("] "); bracket != std::string::npos) what = what.substr(bracket + 2);
        const size_t open = what.find('\''), close = what.rfind('\'');
        const size_t at = open < close ? text.find(what.substr(open + 1, close - open - 1)) : std::string::npos;
        throw InputError(source + ": " + (at == std::string::npos ? std::string() : line_and_column(text, at) + ": ") +
                         "malformed JSON: " + what);
    }
}

}  // namespace rangequad::json_fields
