// Pieces the commands share: a progress printer for stderr (a bar on a
// terminal, plain lines otherwise), number and pick parsing and peak memory. Writing results: output_folder.hpp.
#pragma once

#include <sys/resource.h>
#include <unistd.h>

#include <algorithm>
#include <chrono>
#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <map>
#include <memory>
#include <string>
#include <vector>

#include "icomp/core/error.hpp"
#include "icomp/core/progress.hpp"
#include "icomp/io/file.hpp"

namespace icomp_cli {

inline bool parse_double(const std::string& s, double lo, double hi, double& out) {
  char* end = nullptr;
  const double v = std::strtod(s.c_str(), &end);
  if (s.empty() || *end != '\0' || !(v >= lo && v <= hi)) return false;
  out = v;
  return true;
}

inline bool parse_int(const std::string& s, long long lo, long long hi, long long& out) {
  char* end = nullptr;
  const long long v = std::strtoll(s.c_str(), &end, 10);
  if (s.empty() || *end != '\0' || v < lo || v > hi) return false;
  out = v;
  return true;
}

// The chimera a command is about: --pick slot=mesh,… (text) or --random SEED (seed ≥ 0).
struct PickChoice {
  std::string text;
  long long seed = -1;
};

// True when args[i] is --pick or --random with its value (i moved past it); `error` is set when
// the seed is not a whole number ≥ 0.
inline bool parse_pick_flag(const std::vector<std::string>& args, size_t& i, PickChoice& choice, std::string& error) {
  if (i + 1 >= args.size() || (args[i] != "--pick" && args[i] != "--random")) return false;
  if (args[i] == "--pick") choice.text = args[++i];
  else if (!parse_int(args[++i], 0, 9000000000000000LL, choice.seed)) error = "--random needs a whole number ≥ 0";
  return true;
}

// --pick slot=mesh,slot=mesh,… into `pick` (slot → mesh); false with `error` set on a malformed entry.
inline bool parse_pick(const std::string& text, std::map<std::string, std::string>& pick, std::string& error) {
  size_t start = 0;
  while (start <= text.size()) {
    const size_t comma = std::min(text.find(',', start), text.size());
    const std::string item = text.substr(start, comma - start);
    const size_t eq = item.find('=');
    if (eq == std::string::npos || eq == 0 || eq + 1 == item.size()) {
      error = "--pick entries are slot=mesh, got '" + item + "'";
      return false;
    }
    pick[item.substr(0, eq)] = item.substr(eq + 1);
    start = comma + 1;
  }
  return true;
}

// The usage lines of the reading flags (parse_read_flag), as literals so the commands' usage
// texts can stay literals too.
#define ICOMP_CLI_ALLOW_OUTSIDE_USAGE \
  "  --allow-outside   read manifest files and glTF buffers outside their folder (absolute, ../, links)\n"
#define ICOMP_CLI_MAX_INPUT_USAGE "  --max-input-mb N  read input files of up to N MiB (default 1024, at most 65536)\n"
static_assert(icomp::kMaxInputFileBytes == std::uint64_t(1024) << 20, "ICOMP_CLI_MAX_INPUT_USAGE states the default");

// --allow-outside (when `outside`) and --max-input-mb N: true when args[i] is one of them, with
// i moved past its value; `error` is set when the value is wrong.
inline bool parse_read_flag(const std::vector<std::string>& args, size_t& i, bool outside, bool& allow_outside,
                            std::uint64_t& max_bytes, std::string& error) {
  if (outside && args[i] == "--allow-outside") {
    allow_outside = true;
    return true;
  }
  if (args[i] != "--max-input-mb") return false;
  double mb = 0;
  if (i + 1 >= args.size() || !parse_double(args[i + 1], 1, 65536, mb) || mb != static_cast<double>(static_cast<int>(mb)))
    error = "--max-input-mb needs a whole number of MiB from 1 to 65536";
  else max_bytes = static_cast<std::uint64_t>(mb) << 20;
  ++i;
  return true;
}

inline double peak_memory_mb() {
  struct rusage usage;
  if (::getrusage(RUSAGE_SELF, &usage) != 0) return -1;
  return usage.ru_maxrss / 1024.0;  // Linux reports KiB
}

// "about 12 s left" for a stage `fraction` done after `elapsed` seconds, assuming it goes on at
// the same pace; "" while too little is done to tell.
inline std::string time_left_text(double fraction, double elapsed) {
  if (!(fraction >= 0.05 && fraction < 1) || elapsed < 2) return "";
  const double left = elapsed * (1 - fraction) / fraction;
  char text[48];
  if (left < 90) std::snprintf(text, sizeof text, "about %.0f s left", left);
  else if (left < 5400) std::snprintf(text, sizeof text, "about %.0f min left", left / 60);
  else std::snprintf(text, sizeof text, "about %.1f h left", left / 3600);
  return text;
}

// Prints "stage  42%" lines (or a redrawn bar on a terminal) when the stage or the whole percent
// changes, with the stage's time left once it can be estimated (time_left_text).
inline icomp::Progress stderr_progress(const std::string& command) {
  using clock = std::chrono::steady_clock;
  const bool tty = ::isatty(2) != 0;
  auto last_stage = std::make_shared<std::string>();
  auto last_percent = std::make_shared<int>(-1);
  auto stage_start = std::make_shared<clock::time_point>(clock::now());
  return icomp::Progress([=](const std::string& stage, double fraction) {
    const int percent = static_cast<int>(fraction * 100);
    if (stage == *last_stage && (tty ? percent == *last_percent : percent / 25 == *last_percent / 25)) return true;
    if (stage != *last_stage) *stage_start = clock::now();
    const std::string left = time_left_text(fraction, std::chrono::duration<double>(clock::now() - *stage_start).count());
    if (tty) {
      const int width = 30, filled = percent * width / 100;
      // A new stage starts a new line, so each finished stage's bar stays on screen.
      if (stage != *last_stage && !last_stage->empty()) std::fprintf(stderr, "\n");
      std::fprintf(stderr, "\r%s: %-14s [%s%s] %3d%% %-20s", command.c_str(), stage.c_str(), std::string(filled, '#').c_str(),
                   std::string(width - filled, '.').c_str(), percent, left.c_str());
    } else {
      std::fprintf(stderr, "%s: %s %d%%%s\n", command.c_str(), stage.c_str(), percent, left.empty() ? "" : (" (" + left + ")").c_str());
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
