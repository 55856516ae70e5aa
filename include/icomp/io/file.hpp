// Whole-file reads and writes for the io readers and writers (the input/output edge, no § of the
// paper): every reader parses bytes in memory, so the same code serves files natively and buffers
// in wasm. Errors name the path.
#pragma once

#include <fcntl.h>
#include <sys/stat.h>
#include <unistd.h>

#include <algorithm>
#include <cerrno>
#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <string>
#include <string_view>

#include "icomp/core/error.hpp"

namespace icomp {

// Input files larger than this are refused before they are read (documented in docs/reliability.md).
inline constexpr std::uint64_t kMaxInputFileBytes = std::uint64_t(1) << 30;

// Reads a whole regular file. A folder, FIFO or device is refused by name before anything is read
// (a FIFO would block, /dev/zero never end), and so is a file over `max_bytes`.
inline Expected<std::string> read_file(const std::string& path, std::uint64_t max_bytes = kMaxInputFileBytes) {
  // O_NONBLOCK: opening a FIFO for reading would otherwise wait for a writer before fstat can tell.
  const int fd = ::open(path.c_str(), O_RDONLY | O_NONBLOCK | O_CLOEXEC);
  if (fd < 0 && errno == EISDIR) return make_error(ErrorCode::Io, path + ": is a folder, not a file");
  if (fd < 0) return make_error(ErrorCode::Io, path + ": cannot open for reading: " + std::strerror(errno));
  struct stat st;
  if (::fstat(fd, &st) != 0 || !S_ISREG(st.st_mode)) {
    const bool folder = S_ISDIR(st.st_mode);
    ::close(fd);
    return make_error(ErrorCode::Io, path + (folder ? ": is a folder, not a file" : ": is not a regular file (a device, FIFO or socket)"));
  }
  if (static_cast<std::uint64_t>(st.st_size) > max_bytes) {
    ::close(fd);
    return make_error(ErrorCode::Io, path + ": " + std::to_string(st.st_size) + " bytes, more than the " +
                                         std::to_string(max_bytes) + " an input file may have");
  }
  std::string bytes(static_cast<size_t>(st.st_size), '\0');
  size_t used = 0;
  for (;;) {  // on to EOF (a file may grow while read), but never past the limit
    if (used == bytes.size()) {
      char probe;
      if (bytes.size() >= max_bytes && ::read(fd, &probe, 1) > 0) {
        ::close(fd);
        return make_error(ErrorCode::Io, path + ": grew past the " + std::to_string(max_bytes) + " bytes an input file may have");
      }
      if (bytes.size() >= max_bytes) break;
      bytes.resize(std::min<std::uint64_t>(max_bytes, bytes.size() + 65536));
    }
    const ssize_t n = ::read(fd, &bytes[used], bytes.size() - used);
    if (n < 0 && (errno == EINTR || errno == EAGAIN)) continue;
    if (n < 0) {
      ::close(fd);
      return make_error(ErrorCode::Io, path + ": read failed: " + std::strerror(errno));
    }
    if (n == 0) break;
    used += static_cast<size_t>(n);
  }
  ::close(fd);
  bytes.resize(used);
  return bytes;
}

// True when `path` resolves, through every link, to a place inside the real location of `folder`;
// false when either cannot be resolved (a missing file, a dangling link).
inline bool resolves_inside(const std::string& path, const std::string& folder) {
  char* real = ::realpath(path.c_str(), nullptr);
  char* base = ::realpath(folder.c_str(), nullptr);
  bool inside = false;
  if (real && base) {
    std::string prefix = base;
    if (prefix.back() != '/') prefix += '/';
    inside = std::string(real).compare(0, prefix.size(), prefix) == 0;
  }
  std::free(real);
  std::free(base);
  return inside;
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
