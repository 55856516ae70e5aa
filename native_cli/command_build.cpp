// `icomp build <collection> --out DIR [options]`: the whole run (§4 → §5.1 → §5.2 → §6) on a
// collection, writing DIR/kit.json, DIR/report.json, DIR/components/ and DIR/heatmaps/.
#include <cmath>
#include <cstdio>
#include <map>
#include <string>

#include "cli_support.hpp"
#include "commands.hpp"
#include "icomp/build_option_table.hpp"
#include "icomp/build_options_json.hpp"
#include "icomp/collection/load_collection.hpp"
#include "icomp/io/kit_io.hpp"
#include "icomp/pipeline.hpp"
#include "output_folder.hpp"

namespace icomp_cli {

// The options' lines come from the option table (icomp/build_option_table.hpp).
std::string build_usage() {
  return "usage: icomp build <collection> --out DIR [options]\n\n"
         "  <collection>                 a collection.json manifest, a folder holding one, or a folder of\n"
         "                               meshes with label files (as for icomp inspect)\n"
         "  --out DIR                    the kit folder: kit.json, report.json, components/, heatmaps/\n"
         "  --force                      replace DIR even when it is not empty and not a kit icomp wrote\n"
         "  --allow-outside              read manifest files and glTF buffers outside their folder (absolute, ../, links)\n"
         "  --max-input-mb N             read input files of up to N MiB (default " +
         std::to_string(icomp::kMaxInputFileBytes >> 20) + ", at most 65536)\n" +
         icomp::option_help_lines() +
         "  --options FILE.json          options as JSON (keys in docs/cli.md); flags given after it win\n\n"
         "progress goes to stderr; exit status: 0 kit written, 1 the collection or a stage failed, 2 usage error\n";
}

int run_build(const Args& args) {
  std::string collection_path, out, error;
  bool force = false;
  icomp::CollectionReadOptions read;
  icomp::BuildOptions options;
  auto usage_error = [](const std::string& message) {
    std::fprintf(stderr, "icomp build: %s\n\n%s", message.c_str(), build_usage().c_str());
    return 2;
  };
  for (size_t i = 0; i < args.size(); ++i) {
    const std::string& a = args[i];
    const bool has_value = i + 1 < args.size();
    const icomp::BuildOptionSpec* spec = nullptr;
    for (const icomp::BuildOptionSpec& s : icomp::build_option_table())
      if (s.flag && a == s.flag) spec = &s;
    if (parse_read_flag(args, i, true, read.allow_outside, read.max_file_bytes, error)) {
      if (!error.empty()) return usage_error(error);
    } else if (spec && spec->kind == icomp::OptionKind::Switch) {
      *spec->boolean(options) = spec->flag_sets;
    } else if (spec && spec->kind == icomp::OptionKind::Choice) {
      if (!has_value) return usage_error(std::string(spec->flag) + " needs one of " + spec->choices);
      if (icomp::Status s = icomp::check_option_choice(*spec, args[i + 1]); !s) return usage_error(s.error().message);
      *spec->text(options) = args[++i];
    } else if (spec) {
      double v = 0;
      if (!has_value || !parse_double(args[i + 1], -HUGE_VAL, HUGE_VAL, v))
        return usage_error(std::string(spec->flag) + " needs a number");
      if (icomp::Status s = icomp::set_option_number(*spec, v, options); !s) return usage_error(s.error().message);
      ++i;
    } else if (a == "--force") force = true;
    else if (a == "--out" && has_value) out = args[++i];
    else if (a == "--options" && has_value) {
      const std::string file = args[++i];
      icomp::Expected<std::string> text = icomp::read_file(file, read.max_file_bytes);
      icomp::Status s = text ? icomp::apply_build_options_json(*text, options, file) : icomp::Status(text.error());
      if (!s) {
        std::fprintf(stderr, "icomp build: %s\n", s.error().message.c_str());
        return 1;
      }
    } else if (a == "--help-options-markdown") {
      std::printf("%s", icomp::option_table_markdown().c_str());
      return 0;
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
  icomp::Expected<icomp::Collection> collection = icomp::load_collection(collection_path, progress, read);
  if (!collection) {
    end_progress_line();
    std::fprintf(stderr, "icomp build: %s\n", collection.error().message.c_str());
    return 1;
  }
  if (icomp::Status s = icomp::collection_status(*collection); !s) {
    end_progress_line();
    std::fprintf(stderr, "icomp build: %s cannot be built:\n%s\n", collection_path.c_str(), s.error().message.c_str());
    // The errors often follow from warnings (meshes or labels left out); they say what to mend.
    for (const auto& p : collection->problems)
      if (p.severity == icomp::Severity::Warning) std::fprintf(stderr, "  warning: %s\n", p.message.c_str());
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
  int collection_notes = 0;
  for (const icomp::Problem& p : build->report.collection)
    if (p.severity == icomp::Severity::Note) ++collection_notes;
    else std::fprintf(stderr, "icomp build: warning: %s\n", p.message.c_str());
  if (collection_notes > 0)
    std::fprintf(stderr, "icomp build: %d note(s) on the collection (repairs and choices): report.json \"collection\", or icomp inspect\n",
                 collection_notes);
  for (const icomp::Problem& w : build->report.warnings) std::fprintf(stderr, "icomp build: warning: %s\n", w.message.c_str());
  for (const auto& b : build->report.borders)
    for (const icomp::Problem& w : b.warnings) std::fprintf(stderr, "icomp build: warning: %s\n", w.message.c_str());
  int watertight = 0;
  double worst_mismatch = 0;
  for (const auto& c : build->report.components) watertight += c.watertight ? 1 : 0;
  for (const auto& b : build->report.borders) worst_mismatch = std::max(worst_mismatch, b.max_loop_mismatch_rel);
  std::printf("kit written to %s: %zu slots, %zu borders, %zu components (%d watertight), %.0f combinations\n",
              out.c_str(), build->kit.slots.size(), build->kit.borders.size(), build->kit.components.size(), watertight,
              icomp::combination_count(build->kit));
  std::printf("coverage %.1f%%: %zu components of %d (meshes × the slots of the input)\n", 100.0 * build->report.coverage(),
              build->report.components.size(), build->report.coverage_possible);
  {
    // Which connector every border got, and the print heights at which they all would get one.
    std::map<std::string, int> kinds;
    for (const icomp::KitBorder& b : build->kit.borders) ++kinds[b.connector.kind.empty() ? "none" : b.connector.kind];
    std::string line;
    for (const auto& [kind, count] : kinds) line += (line.empty() ? "" : ", ") + kind + " " + std::to_string(count);
    const icomp::KitPrintHeights heights = icomp::kit_print_heights(build->report.borders);
    auto height = [](double mm) { return std::isfinite(mm) ? icomp::mm_text(mm) : std::string("none up to 16 times the height"); };
    std::printf("connectors: %s; print height %s: every border keyed from %s, every border with at least a pin from %s\n",
                line.c_str(), icomp::mm_text(build->report.print_height_mm).c_str(), height(heights.keyed_mm).c_str(),
                height(heights.any_mm).c_str());
  }
  for (const icomp::CycleReport& c : build->report.cycles) {
    std::string slots;
    for (const auto& cycle : c.cycles) {
      std::string one;
      for (const std::string& s : cycle) one += (one.empty() ? "" : " - ") + s;
      slots += (slots.empty() ? "" : "; ") + one;
    }
    std::printf("cycle closed (§7.2): %s (%zu borders move as one in every mesh; --no-close-cycles builds it as a tree)\n",
                slots.c_str(), c.borders.size());
  }
  if (build->report.stability_samples > 0)
    std::printf("stability: %d of %d random picks stand on their own (%.1f%%; icomp assemble --json says why one tips)\n",
                build->report.stability_standing, build->report.stability_samples,
                100.0 * build->report.stability_standing / build->report.stability_samples);
  std::printf("worst loop mismatch %.2e of the bbox diagonal; %.1f s, peak memory %.0f MB\n", worst_mismatch,
              build->report.total_seconds, peak_memory_mb());
  return 0;
}

}  // namespace icomp_cli
