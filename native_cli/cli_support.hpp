// Pieces the build, assemble and eval commands share: a progress printer for stderr (a bar on a
// terminal, plain lines otherwise), number parsing, peak memory, and writing a file set to a
// folder so that a half-written kit never looks complete.
#pragma once

#include <sys/resource.h>
#include <unistd.h>

#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <memory>
#include <string>

#include "icomp/core/error.hpp"
#include "icomp/core/progress.hpp"
#include "icomp/io/file.hpp"
#include "icomp/io/file_set.hpp"

namespace icomp_cli {

inline bool parse_double(const std::string& s, double lo, double hi, double& out) {
  char* end = nullptr;
  const double v = std::strtod(s.c_str(), &end);
  if (s.empty() || *end != '\0' || !(v >= lo && v <= hi)) return false;
  out = v;
  return true;
}

inline double peak_memory_mb() {
  struct rusage usage;
  if (::getrusage(RUSAGE_SELF, &usage) != 0) return -1;
  return usage.ru_maxrss / 1024.0;  // Linux reports KiB
}

// Prints "stage  42%" lines (or a redrawn bar on a terminal) when the stage or the whole percent changes.
inline icomp::Progress stderr_progress(const std::string& command) {
  const bool tty = ::isatty(2) != 0;
  auto last_stage = std::make_shared<std::string>();
  auto last_percent = std::make_shared<int>(-1);
  return icomp::Progress([=](const std::string& stage, double fraction) {
    const int percent = static_cast<int>(fraction * 100);
    if (stage == *last_stage && (tty ? percent == *last_percent : percent / 25 == *last_percent / 25)) return true;
    if (tty) {
      const int width = 30, filled = percent * width / 100;
      // A new stage starts a new line, so each finished stage's bar stays on screen.
      if (stage != *last_stage && !last_stage->empty()) std::fprintf(stderr, "\n");
      std::fprintf(stderr, "\r%s: %-14s [%s%s] %3d%%", command.c_str(), stage.c_str(), std::string(filled, '#').c_str(),
                   std::string(width - filled, '.').c_str(), percent);
    } else {
      std::fprintf(stderr, "%s: %s %d%%\n", command.c_str(), stage.c_str(), percent);
    }
    std::fflush(stderr);
    *last_stage = stage;
    *last_percent = percent;
    return true;
  });
}

inline void end_progress_line() {
  if (::isatty(2)) std::fprintf(stderr, "\n");
}

// Writes `files` as folder `dir`: first into a sibling temporary folder, then renamed into place,
// so an interrupted run never leaves a half-written kit behind under `dir`. An existing `dir` is
// replaced only when it is empty, holds a previous kit (kit.json), or `force` is set.
inline icomp::Status write_folder_atomically(const icomp::FileSet& files, const std::string& dir, bool force) {
  namespace fs = std::filesystem;
  std::error_code ec;
  const fs::path target(dir);
  if (fs::exists(target, ec)) {
    if (!fs::is_directory(target, ec))
      return icomp::make_error(icomp::ErrorCode::Io, dir + ": exists and is not a folder");
    const bool empty = fs::is_empty(target, ec);
    const bool previous_kit = fs::exists(target / "kit.json", ec);
    if (!empty && !previous_kit && !force)
      return icomp::make_error(icomp::ErrorCode::Io, dir + ": folder is not empty and holds no previous kit; "
                                                           "use --force to replace it");
  }
  const fs::path parent = target.parent_path().empty() ? fs::path(".") : target.parent_path();
  fs::create_directories(parent, ec);
  const fs::path temporary = parent / (target.filename().string() + ".tmp-" + std::to_string(::getpid()));
  fs::remove_all(temporary, ec);
  for (const icomp::FileEntry& f : files) {
    const fs::path path = temporary / f.path;
    fs::create_directories(path.parent_path(), ec);
    if (ec) return icomp::make_error(icomp::ErrorCode::Io, path.parent_path().string() + ": cannot create folder");
    ICOMP_TRY(icomp::write_file(path.string(), f.bytes));
  }
  const fs::path old = parent / (target.filename().string() + ".old-" + std::to_string(::getpid()));
  if (fs::exists(target, ec)) {
    fs::rename(target, old, ec);
    if (ec) return icomp::make_error(icomp::ErrorCode::Io, dir + ": cannot move the previous folder aside: " + ec.message());
  }
  fs::rename(temporary, target, ec);
  if (ec) return icomp::make_error(icomp::ErrorCode::Io, dir + ": cannot rename the new kit into place: " + ec.message());
  fs::remove_all(old, ec);
  return {};
}

}  // namespace icomp_cli
