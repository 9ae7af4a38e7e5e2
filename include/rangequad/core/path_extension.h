#pragma once
// File kinds are told by extension, in any case: "scan.EXR" is an EXR.
#include <string>

namespace rangequad {

// The extension of `path` with its dot, lowercased ("" if none): "Model.STL" -> ".stl".
std::string lower_extension(const std::string& path);

}  // namespace rangequad
