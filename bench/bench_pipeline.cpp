// End-to-end benchmark of build_kit (issue target: the 13 FourLeg animals in ≤ 20 s, peak memory
// ≤ 1 GB, native, single thread), per-stage seconds, plus the built-in example.
// usage: bench_pipeline [collection folder ...]   (default: ../shared/data/lpsb/FourLeg and the example)
#define ICOMP_GLTF_IMPLEMENTATION
#include "icomp/io/gltf.hpp"

#include <cstdio>
#include <string>
#include <vector>

#include "bench_support.hpp"
#include "icomp/collection/build_collection.hpp"
#include "icomp/collection/example_creatures.hpp"
#include "icomp/collection/load_collection.hpp"
#include "icomp/pipeline.hpp"

namespace {

void run(icomp_bench::Report& report, const std::string& name, const icomp::Collection& collection) {
  const double start = icomp_bench::now_seconds();
  auto build = icomp::build_kit(collection, icomp::BuildOptions{});
  const double seconds = icomp_bench::now_seconds() - start;
  if (!build) {
    std::fprintf(stderr, "bench_pipeline: %s: %s\n", name.c_str(), build.error().message.c_str());
    return;
  }
  nlohmann::json stages = nlohmann::json::object();
  for (const auto& s : build->report.stages) stages[s.name] = s.seconds;
  int watertight = 0;
  double mismatch = 0;
  for (const auto& c : build->report.components) watertight += c.watertight;
  for (const auto& b : build->report.borders) mismatch = std::max(mismatch, b.max_loop_mismatch_rel);
  report.add("build_kit " + name, std::to_string(collection.meshes.size()) + " meshes", seconds, 1,
             {{"stages_seconds", stages}, {"components", build->report.components.size()},
              {"watertight", watertight}, {"max_loop_mismatch_rel", mismatch},
              {"target_seconds", name == "FourLeg" ? 20.0 : -1.0}, {"target_peak_memory_mb", 1024}});
}

}  // namespace

int main(int argc, char** argv) {
  icomp_bench::Report report;
  std::vector<std::string> folders(argv + 1, argv + argc);
  if (folders.empty()) {
    icomp::ExampleOptions eo;
    auto meshes = icomp::example_creatures(eo);
    if (meshes) {
      auto c = icomp::build_collection(*meshes, icomp::CollectionOptions{});
      if (c) run(report, "example", *c);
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
    run(report, slash == std::string::npos ? folder : folder.substr(slash + 1), *c);
  }
  report.print();
  return 0;
}
