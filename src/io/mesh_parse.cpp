#include "mesh_parse.h"

#include <algorithm>
#include <cctype>
#include <charconv>
#include <cmath>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <system_error>

#include "rangequad/core/atomic_file.h"

namespace rangequad::mesh_io_detail {

std::string read_file_bytes(const std::string& path) {
    namespace fs = std::filesystem;
    std::error_code ec;
    const fs::file_status status = fs::status(path, ec);
    if (!fs::exists(status)) throw IoError(path + ": no such file");
    if (fs::is_directory(status)) throw IoError(path + ": cannot read (it is a directory)");
    std::ifstream in(path, std::ios::binary);
    if (!in) throw IoError(path + ": cannot read (" + std::strerror(errno) + ")");
    std::string bytes;
    const auto size = fs::file_size(path, ec);
    if (!ec) bytes.reserve(static_cast<size_t>(size));
    bytes.assign(std::istreambuf_iterator<char>(in), std::istreambuf_iterator<char>());
    if (in.bad()) throw IoError(path + ": cannot read (I/O error)");
    return bytes;
}

void write_file_bytes(const std::string& path, const std::string& bytes) {
    write_file_atomically(path, [&](const std::string& temp) {
        std::ofstream file(temp, std::ios::binary | std::ios::trunc);
        if (!file) throw IoError(path + ": cannot write the file (cannot create " + temp + ")");
        file.write(bytes.data(), static_cast<std::streamsize>(bytes.size()));
        file.close();
        if (!file) throw IoError(path + ": cannot write the file (write failed)");
    });
}

void put_le32(std::string& out, uint32_t v) {
    for (int i = 0; i < 4; ++i) out.push_back(static_cast<char>((v >> (8 * i)) & 0xFFu));
}

void put_float_le(std::string& out, float f) {
    uint32_t u;
    std::memcpy(&u, &f, sizeof u);
    put_le32(out, u);
}

void put_double_le(std::string& out, double d) {
    uint64_t u;
    std::memcpy(&u, &d, sizeof u);
    put_le32(out, static_cast<uint32_t>(u & 0xFFFFFFFFu));
    put_le32(out, static_cast<uint32_t>(u >> 32));
}

void put_shortest(std::string& out, double v) {
    char buf[32];
    const auto result = std::to_chars(buf, buf + sizeof buf, v);
    out.append(buf, result.ptr);
}

void throw_at_line(const std::string& path, size_t line, const std::string& what) {
    throw InputError(path + ": line " + std::to_string(line) + ": " + what);
}

void throw_at_element(const std::string& path, const char* element, size_t index, const std::string& what) {
    throw InputError(path + ": " + element + " " + std::to_string(index) + ": " + what);
}

bool LineReader::next(std::string_view& line) {
    if (pos_ >= text_.size()) return false;
    size_t end = pos_;
    while (end < text_.size() && text_[end] != '\n' && text_[end] != '\r') ++end;
    line = text_.substr(pos_, end - pos_);
    if (end < text_.size()) {
        if (text_[end] == '\r' && end + 1 < text_.size() && text_[end + 1] == '\n') ++end;
        ++end;
    }
    pos_ = end;
    ++next_line_;
    return true;
}

void split_tokens(std::string_view line, std::vector<std::string_view>& out, char comment) {
    out.clear();
    size_t i = 0;
    const size_t n = line.size();
    while (i < n) {
        while (i < n && (line[i] == ' ' || line[i] == '\t' || line[i] == '\f' || line[i] == '\v')) ++i;
        if (i >= n || (comment != '\0' && line[i] == comment)) return;
        size_t j = i;
        while (j < n && !(line[j] == ' ' || line[j] == '\t' || line[j] == '\f' || line[j] == '\v') &&
               !(comment != '\0' && line[j] == comment))
            ++j;
        out.push_back(line.substr(i, j - i));
        i = j;
    }
}

bool parse_double(std::string_view token, double& value) {
    if (!token.empty() && token.front() == '+') token.remove_prefix(1);
    if (token.empty()) return false;
    const auto [ptr, ec] = std::from_chars(token.data(), token.data() + token.size(), value);
    return ec == std::errc() && ptr == token.data() + token.size();
}

bool parse_int(std::string_view token, long long& value) {
    if (!token.empty() && token.front() == '+') token.remove_prefix(1);
    if (token.empty()) return false;
    const auto [ptr, ec] = std::from_chars(token.data(), token.data() + token.size(), value);
    return ec == std::errc() && ptr == token.data() + token.size();
}

double parse_coordinate(const std::string& path, size_t line, std::string_view token) {
    double value = 0.0;
    if (!parse_double(token, value)) throw_at_line(path, line, "'" + std::string(token) + "' is not a number");
    if (!std::isfinite(value))
        throw_at_line(path, line, "coordinate '" + std::string(token) + "' is not finite");
    return value;
}

bool TokenReader::next(std::string_view& token) {
    while (next_token_ >= tokens_.size()) {
        std::string_view line;
        if (!lines_.next(line)) return false;
        split_tokens(line, tokens_);
        next_token_ = 0;
    }
    token = tokens_[next_token_++];
    return true;
}

VertexWelder::VertexWelder(std::vector<Vec3>& positions, size_t expected_vertices) : positions_(positions) {
    index_.reserve(expected_vertices);
    positions_.reserve(positions_.size() + expected_vertices);
}

size_t VertexWelder::KeyHash::operator()(const Key& k) const {
    auto bits = [](double d) {
        uint64_t u;
        std::memcpy(&u, &d, sizeof u);
        return u;
    };
    uint64_t h = bits(k.x) * 0x9E3779B97F4A7C15ull;
    h ^= bits(k.y) + 0x7F4A7C159E3779B9ull + (h << 6) + (h >> 2);
    h ^= bits(k.z) + 0x94D049BB133111EBull + (h << 6) + (h >> 2);
    return static_cast<size_t>(h ^ (h >> 31));
}

uint32_t VertexWelder::add(const Vec3& p) {
    // Adding 0.0 turns -0 into +0 so that both hash alike (they already compare equal).
    const Key key{p.x() + 0.0, p.y() + 0.0, p.z() + 0.0};
    const auto [it, inserted] = index_.emplace(key, static_cast<uint32_t>(positions_.size()));
    if (inserted) positions_.push_back(p);
    return it->second;
}

}  // namespace rangequad::mesh_io_detail
