// `icomp plate KIT (--pick slot=mesh,... | --random SEED | --all) [--bed WxH] [--gap MM] --out FILE.3mf`:
// the components of a chimera (or every component of the kit) turned to print and packed on beds,
// written as one 3MF (assembly/print_plate.hpp).
#include <cstdint>
#include <cstdio>
#include <filesystem>
#include <string>
#include <vector>

#include "cli_support.hpp"
#include "commands.hpp"
#include "icomp/assembly/assemble.hpp"
#include "icomp/assembly/print_plate.hpp"
#include "icomp/components/connector.hpp"  // mm_text
#include "icomp/io/kit_io.hpp"
#include "output_folder.hpp"

namespace icomp_cli {

const char* const plate_usage =
    "usage: icomp plate <kit folder> (--pick slot=mesh,... | --random SEED | --all) --out FILE.3mf\n"
    "                   [--bed WxH] [--gap MM] [--force] [--json] [--max-input-mb N]\n\n"
    "  --pick slot=mesh,...   the chimera's components, as for icomp assemble\n"
    "  --random SEED          a random chimera's (the same seed as icomp assemble --random)\n"
    "  --all                  every component of the kit\n"
    "  --bed WxH              the printer's bed in mm (default 220x220)\n"
    "  --gap MM               at least this far apart, half of it from the bed's edge (default 3)\n"
    "  --out FILE.3mf         one object per part named <mesh>/<slot>, a build item per part; the\n"
    "                         beds lie side by side along +X, 20 mm apart, each item's metadata\n"
    "                         icomp:plate (from 1) and icomp:rests_on (the border whose cap is on\n"
    "                         the bed, or surface)\n"
    "  --force                overwrite FILE\n"
    "  --json                 print the layout: plates, bed_mm, gap_mm, parts (component, plate,\n"
    "                         rests_on, footprint_mm [x0, y0, x1, y1], transform row-major 4x4)\n"
    ICOMP_CLI_MAX_INPUT_USAGE "\n"
    "A part lies on a cap that can lie flat, never on a male connector, which points up; where no\n"
    "cap holds it, on its flattest side.\n"
    "exit status: 0 written, 1 the kit, the pick or the bed cannot be used, 2 usage error\n";

int run_plate(const Args& args) {
  std::string kit_dir, out, error;
  std::uint64_t max_bytes = icomp::kMaxInputFileBytes;
  PickChoice choice;
  bool all = false, force = false, json = false;
  icomp::PlateOptions options;
  auto usage_error = [](const std::string& message) {
    std::fprintf(stderr, "icomp plate: %s\n\n%s", message.c_str(), plate_usage);
    return 2;
  };
  for (size_t i = 0; i < args.size(); ++i) {
    const std::string& a = args[i];
    const bool has_value = i + 1 < args.size();
    bool unused_allow_outside = false;  // a kit's files are always inside it
    if (parse_read_flag(args, i, false, unused_allow_outside, max_bytes, error)) {
      if (!error.empty()) return usage_error(error);
    } else if (parse_pick_flag(args, i, choice, error)) {
      if (!error.empty()) return usage_error(error);
    } else if (a == "--all") all = true;
    else if (a == "--bed" && has_value) {
      const std::string& v = args[++i];
      const size_t x = v.find('x');
      if (x == std::string::npos || !parse_double(v.substr(0, x), 1, 100000, options.bed_x_mm) ||
          !parse_double(v.substr(x + 1), 1, 100000, options.bed_y_mm))
        return usage_error("--bed takes WIDTHxDEPTH in mm, each 1 to 100000, e.g. 220x220; got '" + v + "'");
    } else if (a == "--gap" && has_value) {
      if (!parse_double(args[++i], 0, 1000, options.gap_mm)) return usage_error("--gap takes 0 to 1000 mm");
    } else if (a == "--out" && has_value) out = args[++i];
    else if (a == "--force") force = true;
    else if (a == "--json") json = true;
    else if (!a.empty() && a[0] == '-') return usage_error("unknown or incomplete option '" + a + "'");
    else if (kit_dir.empty()) kit_dir = a;
    else return usage_error("more than one kit given");
  }
  if (kit_dir.empty()) return usage_error("no kit folder given");
  if (out.empty()) return usage_error("no --out file given");
  if (icomp::extension_of(out) != ".3mf") return usage_error("--out must name a .3mf file, got '" + out + "'");
  if (int(!choice.text.empty()) + int(choice.seed >= 0) + int(all) != 1) return usage_error("give exactly one of --pick, --random and --all");
  if (const std::string problem = output_file_problem(out, force); !problem.empty()) {
    std::fprintf(stderr, "icomp plate: %s %s\n", out.c_str(), problem.c_str());
    return 1;
  }
  icomp::Expected<icomp::Kit> kit = icomp::read_kit(kit_dir, max_bytes);
  if (!kit) {
    std::fprintf(stderr, "icomp plate: %s\n", kit.error().message.c_str());
    return 1;
  }
  std::vector<int> components;
  if (all) {
    for (size_t k = 0; k < kit->components.size(); ++k) components.push_back(static_cast<int>(k));
  } else {
    icomp::Pick pick;
    if (choice.seed >= 0) pick = icomp::random_pick(*kit, static_cast<std::uint64_t>(choice.seed));
    else if (!parse_pick(choice.text, pick, error)) return usage_error(error);
    const icomp::Expected<std::vector<icomp::Placement>> placed = icomp::place_components(*kit, pick);
    if (!placed) {
      std::fprintf(stderr, "icomp plate: %s\n", placed.error().message.c_str());
      return 1;
    }
    for (const icomp::Placement& p : *placed) components.push_back(p.component);
  }
  const icomp::Expected<icomp::PlateLayout> layout = icomp::lay_out_plates(*kit, components, options);
  if (!layout) {
    std::fprintf(stderr, "icomp plate: %s\n", layout.error().message.c_str());
    return 1;
  }
  // Checked from the placed parts themselves before anything is written.
  const std::string problem = icomp::plate_layout_problem(*kit, *layout, options);
  if (!problem.empty()) {
    std::fprintf(stderr, "icomp plate: internal error, the layout is wrong: %s\n", problem.c_str());
    return 1;
  }
  const icomp::Expected<std::string> bytes = icomp::plates_3mf(*kit, *layout, options);
  const icomp::Status written = bytes ? write_file_atomically(out, *bytes, force) : icomp::Status(bytes.error());
  if (!written) {
    std::fprintf(stderr, "icomp plate: %s\n", written.error().message.c_str());
    return 1;
  }
  if (json) {
    nlohmann::json parts = nlohmann::json::array();
    for (const icomp::PlatedPart& p : layout->parts) {
      nlohmann::json m = nlohmann::json::array();
      for (int r = 0; r < 4; ++r)
        for (int c = 0; c < 4; ++c) m.push_back(p.transform(r, c));
      parts.push_back({{"component", kit->components[static_cast<size_t>(p.component)].id},
                       {"plate", p.plate + 1},
                       {"rests_on", p.pose.rests_on.empty() ? "surface" : p.pose.rests_on},
                       {"footprint_mm", {p.footprint_min.x(), p.footprint_min.y(), p.footprint_max.x(), p.footprint_max.y()}},
                       {"transform", m}});
    }
    const nlohmann::json report = {{"kit", kit_dir}, {"out", out}, {"plates", layout->plates},
                                   {"bed_mm", {options.bed_x_mm, options.bed_y_mm}}, {"gap_mm", options.gap_mm}, {"parts", parts}};
    std::printf("%s\n", report.dump(2, ' ', false, nlohmann::json::error_handler_t::replace).c_str());
    return 0;
  }
  std::printf("wrote %s: %zu parts on %d plate%s of %s x %s, %s apart\n", out.c_str(), layout->parts.size(), layout->plates,
              layout->plates == 1 ? "" : "s", icomp::mm_text(options.bed_x_mm).c_str(), icomp::mm_text(options.bed_y_mm).c_str(),
              icomp::mm_text(options.gap_mm).c_str());
  for (int plate = 0; plate < layout->plates; ++plate) {
    int count = 0, on_cap = 0;
    for (const icomp::PlatedPart& p : layout->parts)
      if (p.plate == plate) {
        ++count;
        on_cap += !p.pose.rests_on.empty();
      }
    std::printf("  plate %d: %d parts, %d on a cap\n", plate + 1, count, on_cap);
  }
  return 0;
}

}  // namespace icomp_cli
