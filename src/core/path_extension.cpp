#include "rangequad/core/path_extension.h"

#include <algorithm>
#include <cctype>
#include <filesystem>

namespace rangequad {

std::string lower_extension(const std::string& path) {
    std::string e = std::filesystem::path(path).extension().string();
    std::transform(e.begin(), e.end(), e.begin(), [](unsigned char c) { return char(std::tolower(c)); });
    return e;
}

}  // namespace rangequad
