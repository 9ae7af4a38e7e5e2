#include "rangequad/core/atomic_file.h"

#include <atomic>
#include <cstdio>
#include <filesystem>
#include <system_error>
#include <unistd.h>

#include "rangequad/core/error.h"

namespace rangequad {

void write_file_atomically(const std::string& path, const std::function<void(const std::string&)>& write) {
    namespace fs = std::filesystem;
    static std::atomic<unsigned> counter{0};
    const fs::path target(path);
    // Keep the real extension last: some writers (OpenEXR, PNG encoders) look at it.
    const std::string temp = (target.parent_path() / ("." + target.stem().string() + ".tmp" +
                                                      std::to_string(::getpid()) + "_" +
                                                      std::to_string(counter++) + target.extension().string()))
                                 .string();
    try {
        write(temp);
    } catch (...) {
        std::error_code ec;
        fs::remove(temp, ec);
        throw;
    }
    std::error_code ec;
    fs::rename(temp, target, ec);
    if (ec) {
        fs::remove(temp, ec);
        throw IoError(path + ": cannot write the file (" + ec.message() + ")");
    }
}

}  // namespace rangequad
