#pragma once
// Writing output files so that a failure never leaves a partial file behind.
#include <functional>
#include <string>

namespace rangequad {

// Calls `write(temp_path)` with a temporary path in the same folder as `path`, then renames the temporary
// file onto `path`. If `write` throws, the temporary file is removed and the exception propagates; `path`
// is left untouched. Throws IoError if the rename fails.
void write_file_atomically(const std::string& path, const std::function<void(const std::string& temp_path)>& write);

}  // namespace rangequad
