// read_range_images(): dispatch by extension to the per-format readers; list files and folders become the
// views of one set.
#include <algorithm>
#include <cctype>
#include <filesystem>
#include <fstream>

#include "range_image_io_internal.h"
#include "rangequad/core/error.h"
#include "rangequad/core/path_extension.h"
#include "rangequad/io/range_image_io.h"

namespace rangequad {

namespace {

namespace fs = std::filesystem;

bool is_image_extension(const std::string& e) { return e == ".exr" || e == ".pfm"; }
bool is_list_extension(const std::string& e) { return e == ".txt" || e == ".lst"; }

RangeImageSet read_image_file(const std::string& path, const std::string& sidecar_path) {
    const std::string e = lower_extension(path);
    if (e == ".exr") return io_detail::read_exr_file(path, sidecar_path);
    if (e == ".pfm") return io_detail::read_pfm_file(path, sidecar_path);
    throw InputError(path + ": not a range image file (expected .exr or .pfm)");
}

// The views of several files as one set, renumbered in order.
RangeImageSet merge(const std::vector<std::string>& files) {
    RangeImageSet set;
    for (const std::string& f : files) {
        RangeImageSet one = read_image_file(f, "");
        if (!set.source.empty()) set.source += "; ";
        set.source += one.source;
        for (RangeView& v : one.views) {
            v.view_index = int(set.views.size());
            set.views.push_back(std::move(v));
        }
    }
    return set;
}

std::vector<std::string> list_file_entries(const std::string& path) {
    std::ifstream in(path);
    if (!in) throw IoError(path + ": cannot open the file");
    std::vector<std::string> files;
    std::string line;
    int number = 0;
    const fs::path folder = fs::path(path).parent_path();
    while (std::getline(in, line)) {
        ++number;
        const size_t hash = line.find('#');
        if (hash != std::string::npos) line.erase(hash);
        const auto not_space = [](unsigned char c) { return !std::isspace(c); };
        line.erase(line.begin(), std::find_if(line.begin(), line.end(), not_space));
        line.erase(std::find_if(line.rbegin(), line.rend(), not_space).base(), line.end());
        if (line.empty()) continue;
        const fs::path entry = fs::path(line).is_absolute() ? fs::path(line) : folder / line;
        if (!is_image_extension(lower_extension(entry)))
            throw InputError(path + ": line " + std::to_string(number) + ": '" + line +
                             "' is not a range image file (expected .exr or .pfm)");
        std::error_code ec;
        if (!fs::is_regular_file(entry, ec))
            throw IoError(path + ": line " + std::to_string(number) + ": " + entry.string() + ": no such file");
        files.push_back(entry.string());
    }
    if (in.bad()) throw IoError(path + ": cannot read the file");
    if (files.empty()) throw InputError(path + ": the list names no range image files");
    return files;
}

}  // namespace

bool is_range_image_path(const std::string& path) {
    std::error_code ec;
    if (fs::is_directory(path, ec)) return true;
    const std::string e = lower_extension(path);
    return is_image_extension(e) || is_list_extension(e);
}

RangeImageSet read_range_images(const std::string& path, const RangeImageReadOptions& options) {
    std::error_code ec;
    const fs::file_status st = fs::status(path, ec);
    if (!fs::exists(st)) throw IoError(path + ": no such file");
    if (fs::is_directory(st)) {
        std::vector<std::string> files;
        for (const auto& entry : fs::directory_iterator(path, ec))
            if (entry.is_regular_file(ec) && is_image_extension(lower_extension(entry.path())))
                files.push_back(entry.path().string());
        if (ec) throw IoError(path + ": cannot list the folder (" + ec.message() + ")");
        if (files.empty()) throw InputError(path + ": the folder holds no .exr or .pfm files");
        std::sort(files.begin(), files.end());
        return merge(files);
    }
    if (is_list_extension(lower_extension(path))) return merge(list_file_entries(path));
    RangeImageSet set = read_image_file(path, options.sidecar_path);
    for (size_t i = 0; i < set.views.size(); ++i) set.views[i].view_index = int(i);
    return set;
}

}  // namespace rangequad
