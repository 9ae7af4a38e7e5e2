#pragma once
// Shared by the libFuzzer targets of fuzz/ (README "Hardening"). Bad input must end in InputError or IoError,
// the documented reaction (core/error.h); every other exception escapes LLVMFuzzerTestOneInput and libFuzzer
// reports it as a crash, like a sanitizer finding, an abort, a leak, a hang or an oversized allocation.
#include <unistd.h>

#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <string>
#include <string_view>

#include "rangequad/core/error.h"

namespace rangequad::fuzz {

// Runs `parse`; the project's input and I/O errors are the right answer to bad bytes and end the run quietly.
template <class Parse>
void expect_only_input_errors(Parse&& parse) {
    try {
        parse();
    } catch (const InputError&) {
    } catch (const IoError&) {
    }
}

// For parsers that only take a path: one file per process (its name has the pid, so parallel fuzzers do not
// collide), rewritten for every input and removed at exit.
class ScratchFile {
public:
    explicit ScratchFile(const std::string& file_name) {
        const char* shm = "/dev/shm";
        const std::filesystem::path folder =
            std::filesystem::is_directory(shm) ? std::filesystem::path(shm) : std::filesystem::temp_directory_path();
        path_ = (folder / ("rangequad_fuzz_" + std::to_string(::getpid()) + "_" + file_name)).string();
    }
    ~ScratchFile() { std::remove(path_.c_str()); }
    ScratchFile(const ScratchFile&) = delete;
    ScratchFile& operator=(const ScratchFile&) = delete;

    const std::string& write(std::string_view bytes) {
        std::ofstream out(path_, std::ios::binary | std::ios::trunc);
        out.write(bytes.data(), static_cast<std::streamsize>(bytes.size()));
        out.close();
        if (!out) {
            std::fprintf(stderr, "fuzz: cannot write %s\n", path_.c_str());
            std::abort();
        }
        return path_;
    }
    const std::string& path() const { return path_; }

private:
    std::string path_;
};

// Range image inputs carry their JSON sidecar in front: "{...}" NUL image-bytes. An input that does not begin
// with '{' (or has no NUL) is the image alone, without a sidecar.
struct ImageWithSidecar {
    std::string_view sidecar;  // empty: none
    std::string_view image;
};
inline ImageWithSidecar split_sidecar(std::string_view bytes) {
    if (!bytes.empty() && bytes.front() == '{') {
        const size_t nul = bytes.find('\0');
        if (nul != std::string_view::npos) return {bytes.substr(0, nul), bytes.substr(nul + 1)};
    }
    return {{}, bytes};
}

inline std::string_view as_text(const uint8_t* data, size_t size) {
    return std::string_view(reinterpret_cast<const char*>(data), size);
}

}  // namespace rangequad::fuzz
