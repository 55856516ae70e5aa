// Pieces the build, assemble and eval commands share: a progress printer for stderr (a bar on a
// terminal, plain lines otherwise), number parsing and peak memory. Writing results: output_folder.hpp.
#pragma once

#include <sys/resource.h>
#include <unistd.h>

#include <cstdio>
#include <cstdlib>
#include <memory>
#include <string>

#include "icomp/core/error.hpp"
#include "icomp/core/progress.hpp"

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

}  // namespace icomp_cli
