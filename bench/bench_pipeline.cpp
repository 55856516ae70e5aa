// End-to-end benchmark of build_kit (issue target: the 13 FourLeg animals in ≤ 20 s, peak memory
// ≤ 1 GB, native, single thread), per-stage seconds, plus the built-in example.
// usage: bench_pipeline [--repeats N] [collection folder ...]
//   (default: 3 repeats of the example and of ../shared/data/lpsb/FourLeg)
#define ICOMP_GLTF_IMPLEMENTATION
#include "icomp/io/gltf.hpp"

#include <cstdio>
#include <cstdlib>
#include <map>
#include <optional>
#include <string>
#include <vector>

#include "bench_support.hpp"
#include "icomp/collection/build_collection.hpp"
#include "icomp/collection/example_creatures.hpp"
#include "icomp/collection/load_collection.hpp"
#include "icomp/pipeline.hpp"

namespace {

double median_of(std::vector<double> v) {
  std::sort(v.begin(), v.end());
  return v[v.size() / 2];
}

// `repeats` full builds (this machine's timings vary by ±15 % between identical runs): the median
// total and per-stage seconds, with the fastest and slowest total.
void run(icomp_bench::Report& report, const std::string& name, const icomp::Collection& collection, int repeats) {
  std::vector<double> totals;
  std::map<std::string, std::vector<double>> stage_times;
  std::optional<icomp::KitBuild> build;
  for (int r = 0; r < repeats; ++r) {
    const double start = icomp_bench::now_seconds();
    auto built = icomp::build_kit(collection, icomp::BuildOptions{});
    totals.push_back(icomp_bench::now_seconds() - start);
    if (!built) {
      std::fprintf(stderr, "bench_pipeline: %s: %s\n", name.c_str(), built.error().message.c_str());
      return;
    }
    for (const auto& s : built->report.stages) stage_times[s.name].push_back(s.seconds);
    build = std::move(*built);
  }
  nlohmann::json stages = nlohmann::json::object();
  for (const auto& [stage, t] : stage_times) stages[stage] = median_of(t);
  int watertight = 0;
  double mismatch = 0;
  for (const auto& c : build->report.components) watertight += c.watertight;
  for (const auto& b : build->report.borders) mismatch = std::max(mismatch, b.max_loop_mismatch_rel);
  report.add("build_kit " + name, std::to_string(collection.meshes.size()) + " meshes", median_of(totals), repeats,
             {{"stages_median_seconds", stages}, {"fastest_seconds", *std::min_element(totals.begin(), totals.end())},
              {"slowest_seconds", *std::max_element(totals.begin(), totals.end())},
              {"components", build->report.components.size()}, {"watertight", watertight},
              {"max_loop_mismatch_rel", mismatch}, {"target_seconds", name == "FourLeg" ? 20.0 : -1.0},
              {"target_peak_memory_mb", 1024}});
}

}  // namespace

int main(int argc, char** argv) {
  icomp_bench::Report report;
  std::vector<std::string> folders;
  int repeats = 3;
  for (int i = 1; i < argc; ++i) {
    const std::string arg = argv[i];
    if (arg == "--repeats" && i + 1 < argc) {
      repeats = std::atoi(argv[++i]);
      if (repeats < 1) {
        std::fprintf(stderr, "bench_pipeline: --repeats needs a positive count\n");
        return 2;
      }
    } else {
      folders.push_back(arg);
    }
  }
  if (folders.empty()) {
    icomp::ExampleOptions eo;
    auto meshes = icomp::example_creatures(eo);
    if (meshes) {
      auto c = icomp::build_collection(*meshes, icomp::CollectionOptions{});
      if (c) run(report, "example", *c, repeats);
    }
    folders.push_back(std::string(ICOMP_SHARED_DATA_DIR) + "/lpsb/FourLeg");
  }
  for (const std::string& folder : folders) {
    auto c = icomp::load_collection(folder);
    if (!c) {
      std::fprintf(stderr, "bench_pipeline: %s\n", c.error().message.c_str());
      continue;
    }
    const size_t slash = folder.find_last_of('/');
    run(report, slash == std::string::npos ? folder : folder.substr(slash + 1), *c, repeats);
  }
  report.print();
  return 0;
}
