// Whole-file reads and writes for the io readers and writers (the input/output edge, no § of the
// paper): every reader parses bytes in memory, so the same code serves files natively and buffers
// in wasm. Errors name the path.
#pragma once

#include <cerrno>
#include <cstdio>
#include <cstring>
#include <string>
#include <string_view>

#include "icomp/core/error.hpp"

namespace icomp {

inline Expected<std::string> read_file(const std::string& path) {
  std::FILE* file = std::fopen(path.c_str(), "rb");
  if (!file)
    return make_error(ErrorCode::Io, path + ": cannot open for reading: " + std::strerror(errno));
  // Read at the size the file reports, then on until EOF (pipes report none; files may grow).
  std::string bytes;
  if (std::fseek(file, 0, SEEK_END) == 0) {
    const long size = std::ftell(file);
    if (size > 0) bytes.resize(static_cast<size_t>(size));
    std::rewind(file);
  }
  size_t used = std::fread(&bytes[0], 1, bytes.size(), file);
  for (;;) {
    if (used == bytes.size()) bytes.resize(bytes.size() + 4096);
    const size_t n = std::fread(&bytes[used], 1, bytes.size() - used, file);
    if (n == 0) break;
    used += n;
  }
  bytes.resize(used);
  const bool failed = std::ferror(file) != 0;
  std::fclose(file);
  if (failed) return make_error(ErrorCode::Io, path + ": read failed");
  return bytes;
}

inline Status write_file(const std::string& path, std::string_view bytes) {
  std::FILE* file = std::fopen(path.c_str(), "wb");
  if (!file)
    return make_error(ErrorCode::Io, path + ": cannot open for writing: " + std::strerror(errno));
  const bool written = std::fwrite(bytes.data(), 1, bytes.size(), file) == bytes.size();
  const bool closed = std::fclose(file) == 0;
  if (!written || !closed) return make_error(ErrorCode::Io, path + ": write failed");
  return {};
}

// "dir/sub/a.off" → "a.off".
inline std::string file_name_of(const std::string& path) {
  const size_t slash = path.find_last_of("/\\");
  return slash == std::string::npos ? path : path.substr(slash + 1);
}

// "dir/A.OFF" → ".off" (lower case); "" when the name has no dot.
inline std::string extension_of(const std::string& path) {
  const std::string name = file_name_of(path);
  const size_t dot = name.find_last_of('.');
  if (dot == std::string::npos) return "";
  std::string ext = name.substr(dot);
  for (char& c : ext)
    if (c >= 'A' && c <= 'Z') c = static_cast<char>(c - 'A' + 'a');
  return ext;
}

}  // namespace icomp
