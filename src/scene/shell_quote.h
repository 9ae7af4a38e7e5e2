#pragma once
// A string as one word for /bin/sh (single quotes, each ' written as '\''): for the external programs the
// scene sources run (openscad, fc-match).
#include <string>

namespace rangequad {

inline std::string shell_quote(const std::string& s) {
    std::string out = "'";
    for (char c : s) out += c == '\'' ? std::string("'\\''") : std::string(1, c);
    return out + "'";
}

}  // namespace rangequad
