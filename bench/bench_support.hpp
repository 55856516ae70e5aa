// Benchmark helpers: time a callable over repeats (median seconds), read peak memory, and print
// results as one JSON document {"benchmarks": [{name, size, median_seconds, repeats, peak_memory_mb, ...}]}.
#pragma once

#include <nlohmann/json.hpp>

#include <algorithm>
#include <chrono>
#include <cstdio>
#include <fstream>
#include <functional>
#include <string>
#include <vector>

namespace icomp_bench {

inline double now_seconds() {
  using clock = std::chrono::steady_clock;
  return std::chrono::duration<double>(clock::now().time_since_epoch()).count();
}

// Median wall time of `repeats` calls of f (after one warm-up call when warm_up is true).
inline double median_seconds(const std::function<void()>& f, int repeats, bool warm_up = true) {
  if (warm_up) f();
  std::vector<double> t;
  for (int i = 0; i < repeats; ++i) {
    const double start = now_seconds();
    f();
    t.push_back(now_seconds() - start);
  }
  std::sort(t.begin(), t.end());
  return t[t.size() / 2];
}

// Peak resident set size of this process so far, in MiB (Linux VmHWM).
inline double peak_memory_mb() {
  std::ifstream status("/proc/self/status");
  std::string line;
  while (std::getline(status, line))
    if (line.rfind("VmHWM:", 0) == 0) return std::stod(line.substr(6)) / 1024.0;
  return -1.0;
}

class Report {
 public:
  // Adds a row; `extra` holds benchmark-specific fields (targets, ratios, counts).
  void add(const std::string& name, const std::string& size, double median, int repeats,
           nlohmann::json extra = nlohmann::json::object()) {
    nlohmann::json row = {{"name", name}, {"size", size}, {"median_seconds", median},
                          {"repeats", repeats}, {"peak_memory_mb", peak_memory_mb()}};
    for (auto it = extra.begin(); it != extra.end(); ++it) row[it.key()] = it.value();
    rows_.push_back(row);
  }
  void print() const { std::printf("%s\n", nlohmann::json({{"benchmarks", rows_}}).dump(2).c_str()); }

 private:
  nlohmann::json rows_ = nlohmann::json::array();
};

}  // namespace icomp_bench
