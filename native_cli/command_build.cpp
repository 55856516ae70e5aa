// `icomp build <collection> --out DIR [options]`: the whole run (§4 → §5.1 → §5.2 → §6) on a
// collection, writing DIR/kit.json, DIR/report.json, DIR/components/ and DIR/heatmaps/.
#include <cstdio>
#include <string>

#include "cli_support.hpp"
#include "commands.hpp"
#include "icomp/build_options_json.hpp"
#include "icomp/collection/load_collection.hpp"
#include "icomp/io/kit_io.hpp"
#include "icomp/pipeline.hpp"
#include "output_folder.hpp"

namespace icomp_cli {

const char* const build_usage =
    "usage: icomp build <collection> --out DIR [options]\n\n"
    "  <collection>                 a collection.json manifest, a folder holding one, or a folder of\n"
    "                               meshes with label files (as for icomp inspect)\n"
    "  --out DIR                    the kit folder: kit.json, report.json, components/, heatmaps/\n"
    "  --force                      replace DIR even when it is not empty and not a kit icomp wrote\n"
    "  --no-contour-optimization    keep the semantic borders as they are (skip §4)\n"
    "  --no-c1                      skip §7.1 (normals matched across every seam)\n"
    "  --alpha A                    §4 normal weight α (default 0.1)\n"
    "  --contour-smoothness B       §4 length term β keeping the contours smooth (default 0.5; 0 = the paper's flow)\n"
    "  --no-contour-cut             §4 snaps the contours to mesh vertices instead of cutting the mesh along them\n"
    "  --lambda L                   §5.1 weight of E_def against E_reg (default 0.9)\n"
    "  --pose-weight P              §5.2 cost of turning a part away from where it pointed (default 0: the\n"
    "                               paper's plain ARAP, where parts may swing about their rims; try 0.03)\n"
    "  --fold-rounds N              when §5.2 folds a mesh through itself, solve again up to N times with\n"
    "                               pose weight on the parts that crossed (default 5; 0 = off)\n"
    "  --print-height-mm H          assembled height of the reference mesh in mm (default 80)\n"
    "  --connector-size MM          base of the triangular connector (default 6)\n"
    "  --connector-depth MM         prism height (default 4)\n"
    "  --clearance MM               fit clearance, > 0 slip fit, < 0 press fit (default 0.15)\n"
    "  --min-wall MM                material kept around a connector (default 1.2)\n"
    "  --no-connectors              caps only\n"
    "  --strict-connectors          a connector that does not fit its cap is an error (default: it is\n"
    "                               shrunk, down to 2 mm, and dropped below that, with a warning)\n"
    "  --options FILE.json          options as JSON (keys as in docs/cli.md); flags given after it win\n"
    "  --threads N                  worker threads: borders in §4, meshes in §5.2 (default 1; same bytes for any N)\n\n"
    "progress goes to stderr; exit status: 0 kit written, 1 the collection or a stage failed, 2 usage error\n";

int run_build(const Args& args) {
  std::string collection_path, out;
  bool force = false;
  icomp::BuildOptions options;
  auto usage_error = [](const std::string& message) {
    std::fprintf(stderr, "icomp build: %s\n\n%s", message.c_str(), build_usage);
    return 2;
  };
  for (size_t i = 0; i < args.size(); ++i) {
    const std::string& a = args[i];
    const bool has_value = i + 1 < args.size();
    double v = 0;
    auto number = [&](double lo, double hi, double& target) {
      if (!has_value || !parse_double(args[i + 1], lo, hi, v)) return false;
      target = v;
      ++i;
      return true;
    };
    if (a == "--force") force = true;
    else if (a == "--no-contour-optimization") options.contour.optimize = false;
    else if (a == "--no-c1") options.c1_continuity = false;
    else if (a == "--no-contour-cut") options.contour.cut_mesh = false;
    else if (a == "--no-connectors") options.components.add_connectors = false;
    else if (a == "--strict-connectors") options.fit_connectors = false;
    else if (a == "--out" && has_value) out = args[++i];
    else if (a == "--alpha") { if (!number(0, 100, options.contour.alpha)) return usage_error("--alpha needs a number ≥ 0"); }
    else if (a == "--contour-smoothness") {
      if (!number(0, 1e3, options.contour.smoothness)) return usage_error("--contour-smoothness needs a number ≥ 0");
    }
    else if (a == "--pose-weight") { if (!number(0, 1e3, options.refinement.arap.pose_weight)) return usage_error("--pose-weight needs a number ≥ 0"); }
    else if (a == "--fold-rounds") {
      double n = 3;
      if (!number(0, 10, n) || n != static_cast<int>(n)) return usage_error("--fold-rounds needs a whole number from 0 to 10");
      options.fold_rounds = static_cast<int>(n);
    }
    else if (a == "--lambda") { if (!number(0, 1, options.common_loop.lambda)) return usage_error("--lambda needs a number in [0, 1]"); }
    else if (a == "--print-height-mm") { if (!number(1e-3, 1e5, options.print.print_height_mm)) return usage_error("--print-height-mm needs a positive number"); }
    else if (a == "--connector-size") { if (!number(1e-3, 1e4, options.components.connector.size)) return usage_error("--connector-size needs a positive number"); }
    else if (a == "--connector-depth") { if (!number(1e-3, 1e4, options.components.connector.depth)) return usage_error("--connector-depth needs a positive number"); }
    else if (a == "--clearance") { if (!number(-1e3, 1e3, options.components.connector.clearance)) return usage_error("--clearance needs a number in mm"); }
    else if (a == "--min-wall") { if (!number(0, 1e4, options.components.connector.min_wall)) return usage_error("--min-wall needs a number ≥ 0"); }
    else if (a == "--threads") {
      double n = 1;
      if (!number(1, 256, n) || n != static_cast<int>(n)) return usage_error("--threads needs a whole number from 1 to 256");
      options.threads = static_cast<int>(n);
    } else if (a == "--options" && has_value) {
      const std::string file = args[++i];
      icomp::Expected<std::string> text = icomp::read_file(file);
      icomp::Status s = text ? icomp::apply_build_options_json(*text, options, file) : icomp::Status(text.error());
      if (!s) {
        std::fprintf(stderr, "icomp build: %s\n", s.error().message.c_str());
        return 1;
      }
    } else if (!a.empty() && a[0] == '-') return usage_error("unknown or incomplete option '" + a + "'");
    else if (collection_path.empty()) collection_path = a;
    else return usage_error("more than one collection given");
  }
  if (collection_path.empty()) return usage_error("no collection given");
  if (out.empty()) return usage_error("no --out folder given");

  // The folder is checked and locked before any work: a refusal costs nothing, and no second
  // build can write there meanwhile.
  icomp::Expected<OutputFolder> folder = OutputFolder::claim(out, force, {collection_path});
  if (!folder) {
    std::fprintf(stderr, "icomp build: %s\n", folder.error().message.c_str());
    return 1;
  }
  for (const std::string& note : folder->notes()) std::fprintf(stderr, "icomp build: %s\n", note.c_str());
  const icomp::Progress progress = stderr_progress("icomp build");
  icomp::Expected<icomp::Collection> collection = icomp::load_collection(collection_path, progress);
  if (!collection) {
    end_progress_line();
    std::fprintf(stderr, "icomp build: %s\n", collection.error().message.c_str());
    return 1;
  }
  if (icomp::Status s = icomp::collection_status(*collection); !s) {
    end_progress_line();
    std::fprintf(stderr, "icomp build: %s cannot be built:\n%s\n", collection_path.c_str(), s.error().message.c_str());
    return 1;
  }
  icomp::Expected<icomp::KitBuild> build = icomp::build_kit(*collection, options, progress);
  end_progress_line();
  if (!build) {
    std::fprintf(stderr, "icomp build: %s\n", build.error().message.c_str());
    return 1;
  }
  icomp::Expected<icomp::FileSet> files = icomp::kit_files(*build, peak_memory_mb());
  icomp::Status written = files ? folder->write(*files) : icomp::Status(files.error());
  if (!written) {
    std::fprintf(stderr, "icomp build: %s\n", written.error().message.c_str());
    return 1;
  }
  for (const std::string& w : build->report.warnings) std::fprintf(stderr, "icomp build: warning: %s\n", w.c_str());
  for (const auto& b : build->report.borders)
    for (const std::string& w : b.warnings) std::fprintf(stderr, "icomp build: warning: %s\n", w.c_str());
  int watertight = 0;
  double worst_mismatch = 0;
  for (const auto& c : build->report.components) watertight += c.watertight ? 1 : 0;
  for (const auto& b : build->report.borders) worst_mismatch = std::max(worst_mismatch, b.max_loop_mismatch_rel);
  std::printf("kit written to %s: %zu slots, %zu borders, %zu components (%d watertight), %.0f combinations\n",
              out.c_str(), build->kit.slots.size(), build->kit.borders.size(), build->kit.components.size(), watertight,
              static_cast<double>(icomp::count_combinations(build->kit)));
  std::printf("worst loop mismatch %.2e of the bbox diagonal; %.1f s, peak memory %.0f MB\n", worst_mismatch,
              build->report.total_seconds, peak_memory_mb());
  return 0;
}

}  // namespace icomp_cli
