// `icomp eval <collection> [--json] [--heatmap FILE.glb]`: the paper's Fig. 25 experiment — the
// ARAP energy each mesh needs to become interchangeable, with and without §4 contour optimization.
#include <cstdio>
#include <optional>
#include <string>

#include "cli_support.hpp"
#include "commands.hpp"
#include "icomp/collection/load_collection.hpp"
#include "icomp/io/gltf.hpp"
#include "icomp/io/kit_io.hpp"
#include "icomp/pipeline.hpp"
#include "output_folder.hpp"

namespace icomp_cli {

const char* const eval_usage =
    "usage: icomp eval <collection> [--json] [--heatmap DIR] [--threads N] [--allow-outside] [--max-input-mb N]\n\n"
    "  builds the collection twice up to the joint refinement (§5.2), with and without contour\n"
    "  optimization (§4), and prints per mesh the ARAP energy both ways and the improvement in %\n"
    "  --json         print one JSON object {meshes: [...], total: {...}}\n"
    "  --heatmap DIR  write DIR/<mesh>.glb: the optimized deformation, per-vertex ARAP energy as colour\n"
    "  --threads N    worker threads (default 1; the energies do not depend on it)\n"
    ICOMP_CLI_ALLOW_OUTSIDE_USAGE ICOMP_CLI_MAX_INPUT_USAGE "\n"
    "exit status: 0 done, 1 the collection or a stage failed, 2 usage error\n";

int run_eval(const Args& args) {
  std::string path, heatmap_dir, error;
  bool json = false;
  icomp::CollectionReadOptions read;
  int threads = 1;
  auto usage_error = [](const std::string& message) {
    std::fprintf(stderr, "icomp eval: %s\n\n%s", message.c_str(), eval_usage);
    return 2;
  };
  for (size_t i = 0; i < args.size(); ++i) {
    const std::string& a = args[i];
    if (parse_read_flag(args, i, true, read.allow_outside, read.max_file_bytes, error)) {
      if (!error.empty()) return usage_error(error);
    } else if (a == "--json") json = true;
    else if (a == "--heatmap" && i + 1 < args.size()) heatmap_dir = args[++i];
    else if (a == "--threads") {
      double n = 0;
      if (i + 1 >= args.size() || !parse_double(args[i + 1], 1, 256, n) || n != static_cast<int>(n))
        return usage_error("--threads needs a whole number from 1 to 256");
      threads = static_cast<int>(n);
      ++i;
    }
    else if (!a.empty() && a[0] == '-') return usage_error("unknown or incomplete option '" + a + "'");
    else if (path.empty()) path = a;
    else return usage_error("more than one collection given");
  }
  if (path.empty()) return usage_error("no collection given");
  std::optional<OutputFolder> heatmap_folder;  // claimed before the work, as build claims its --out
  if (!heatmap_dir.empty()) {
    icomp::Expected<OutputFolder> folder = OutputFolder::claim(heatmap_dir, false, {path});
    if (!folder) {
      std::fprintf(stderr, "icomp eval: %s\n", folder.error().message.c_str());
      return 1;
    }
    for (const std::string& note : folder->notes()) std::fprintf(stderr, "icomp eval: %s\n", note.c_str());
    heatmap_folder = std::move(*folder);
  }
  const icomp::Progress progress = stderr_progress("icomp eval");
  icomp::Expected<icomp::Collection> collection = icomp::load_collection(path, progress, read);
  icomp::Status ok = collection ? icomp::collection_status(*collection) : icomp::Status(collection.error());
  if (!ok) {
    end_progress_line();
    std::fprintf(stderr, "icomp eval: %s\n", ok.error().message.c_str());
    return 1;
  }
  icomp::BuildOptions options;
  options.build_components = false;
  options.threads = threads;
  options.fold_rounds = 0;  // the paper's evaluation (Fig. 25) is of §5.2's plain energy, without the fold guard's pose terms
  icomp::KitBuild runs[2];
  for (int optimized = 0; optimized < 2; ++optimized) {
    options.contour.optimize = optimized == 1;
    icomp::Expected<icomp::KitBuild> build = icomp::build_kit(*collection, options, progress);
    if (!build) {
      end_progress_line();
      std::fprintf(stderr, "icomp eval: %s\n", build.error().message.c_str());
      return 1;
    }
    runs[optimized] = std::move(*build);
  }
  end_progress_line();
  nlohmann::json meshes = nlohmann::json::array();
  int improved = 0;
  const size_t n = runs[0].report.meshes.size();
  for (size_t m = 0; m < n; ++m) {
    const double without = runs[0].report.meshes[m].arap_energy, with = runs[1].report.meshes[m].arap_energy;
    const double improvement = without > 0 ? 100.0 * (without - with) / without : 0.0;
    improved += with < without ? 1 : 0;
    meshes.push_back({{"name", runs[0].report.meshes[m].name}, {"arap_energy_without", without},
                      {"arap_energy_with", with}, {"improvement_percent", improvement}});
  }
  const double total_without = runs[0].report.total_arap_energy, total_with = runs[1].report.total_arap_energy;
  const nlohmann::json total = {{"arap_energy_without", total_without}, {"arap_energy_with", total_with},
                                {"improvement_percent", total_without > 0 ? 100.0 * (total_without - total_with) / total_without : 0.0},
                                {"meshes_improved", improved}, {"meshes", n}};
  if (json) std::printf("%s\n", nlohmann::json({{"meshes", meshes}, {"total", total}}).dump(2).c_str());
  else {
    std::printf("%-20s %14s %14s %12s\n", "mesh", "E without §4", "E with §4", "improvement");
    for (const auto& m : meshes)
      std::printf("%-20s %14.6g %14.6g %11.1f%%\n", m["name"].get<std::string>().c_str(), m["arap_energy_without"].get<double>(),
                  m["arap_energy_with"].get<double>(), m["improvement_percent"].get<double>());
    std::printf("%-20s %14.6g %14.6g %11.1f%%   (%d of %zu meshes improved)\n", "total", total_without, total_with,
                total["improvement_percent"].get<double>(), improved, n);
  }
  if (heatmap_folder) {
    icomp::FileSet files;
    icomp::Expected<icomp::FileSet> heatmaps = icomp::heatmap_files(runs[1]);
    if (!heatmaps) {
      std::fprintf(stderr, "icomp eval: %s\n", heatmaps.error().message.c_str());
      return 1;
    }
    for (const icomp::FileEntry& f : *heatmaps)
      files.push_back({f.path.substr(f.path.find('/') + 1), f.bytes});
    if (icomp::Status s = heatmap_folder->write(files); !s) {
      std::fprintf(stderr, "icomp eval: %s\n", s.error().message.c_str());
      return 1;
    }
    std::fprintf(stderr, "icomp eval: heat maps written to %s\n", heatmap_dir.c_str());
  }
  return 0;
}

}  // namespace icomp_cli
