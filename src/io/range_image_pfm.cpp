// PFM depth maps ("Pf": one float channel, "PF": three, of which the first is the depth). Header: the magic,
// width, height and scale as ASCII separated by whitespace, then exactly one whitespace byte and the raster.
// A negative scale means little-endian floats. Rows are stored bottom to top: the first row in the file is
// image row v = height - 1. The camera comes from the JSON sidecar (range_image_sidecar.cpp).
#include <cctype>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <sstream>

#include "range_image_io_internal.h"
#include "rangequad/core/error.h"

namespace rangequad::io_detail {

namespace {

// Reads one whitespace-delimited header token starting at `pos`.
std::string next_token(const std::string& data, size_t& pos) {
    while (pos < data.size() && std::isspace(static_cast<unsigned char>(data[pos]))) ++pos;
    const size_t start = pos;
    while (pos < data.size() && !std::isspace(static_cast<unsigned char>(data[pos]))) ++pos;
    return data.substr(start, pos - start);
}

bool host_is_little_endian() {
    const uint32_t one = 1;
    unsigned char b;
    std::memcpy(&b, &one, 1);
    return b == 1;
}

}  // namespace

RangeImageSet read_pfm_file(const std::string& path, const std::string& sidecar_path) {
    require_regular_file(path);
    std::ifstream in(path, std::ios::binary);
    if (!in) throw IoError(path + ": cannot open the file");
    std::string data((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
    if (in.bad()) throw IoError(path + ": cannot read the file");

    size_t pos = 0;
    const std::string magic = next_token(data, pos);
    if (magic != "Pf" && magic != "PF")
        throw InputError(path + ": not a PFM file (the header must start with \"Pf\" or \"PF\")");
    const int channels = magic == "Pf" ? 1 : 3;
    const std::string w_text = next_token(data, pos), h_text = next_token(data, pos), s_text = next_token(data, pos);
    if (s_text.empty() || pos >= data.size()) throw IoError(path + ": truncated PFM header");
    long width = 0, height = 0;
    double scale = 0.0;
    try {
        size_t used = 0;
        width = std::stol(w_text, &used);
        if (used != w_text.size()) throw std::invalid_argument("width");
        height = std::stol(h_text, &used);
        if (used != h_text.size()) throw std::invalid_argument("height");
        scale = std::stod(s_text, &used);
        if (used != s_text.size()) throw std::invalid_argument("scale");
    } catch (const std::exception&) {
        throw InputError(path + ": malformed PFM header (width, height, scale): \"" + w_text + " " + h_text + " " +
                         s_text + "\"");
    }
    if (width <= 0 || height <= 0 || width > 1 << 20 || height > 1 << 20)
        throw InputError(path + ": PFM image size must be positive, got " + w_text + " x " + h_text);
    if (scale == 0.0) throw InputError(path + ": PFM scale must not be 0 (its sign gives the byte order)");
    ++pos;  // the single whitespace byte that ends the header

    const size_t values = size_t(width) * size_t(height) * size_t(channels);
    const size_t expected = values * sizeof(float);
    if (data.size() - pos < expected)
        throw IoError(path + ": truncated PFM file: " + std::to_string(expected) + " bytes of pixels expected, " +
                      std::to_string(data.size() - pos) + " present");

    const bool swap = (scale < 0.0) != host_is_little_endian();
    auto value = [&](size_t i) {
        unsigned char b[4];
        std::memcpy(b, data.data() + pos + 4 * i, 4);
        if (swap) {
            std::swap(b[0], b[3]);
            std::swap(b[1], b[2]);
        }
        float f;
        std::memcpy(&f, b, 4);
        return f;
    };

    const std::optional<Sidecar> sidecar = find_sidecar(path, sidecar_path);
    if (!sidecar)
        throw InputError(path + ": a PFM file carries no camera and there is no sidecar " +
                         std::filesystem::path(path).replace_extension(".json").string());
    const SidecarCamera sc = sidecar->camera_for(0, 1, int(width), int(height), path);

    RangeViewBuilder builder(sc.camera);
    for (long v = 0; v < height; ++v) {
        const size_t file_row = size_t(height - 1 - v);  // bottom-to-top storage
        for (long u = 0; u < width; ++u) {
            const float d = value((file_row * size_t(width) + size_t(u)) * size_t(channels));
            if (!is_valid_depth(d, sc.invalid_value)) continue;
            builder.begin_pixel(size_t(v) * size_t(width) + size_t(u));
            builder.add_sample(d);
        }
    }
    RangeImageSet set;
    set.views.push_back(builder.finish(0, std::filesystem::path(path).filename().string()));
    set.source = path;
    return set;
}

}  // namespace rangequad::io_detail
