// `icomp assemble DIR (--pick slot=mesh,... | --random SEED) --out FILE [--json]`: places one
// component per slot through the kit's connection frames and writes the chimera (.glb, .stl, .obj,
// .ply, .off); --json prints what is known about the chimera (its pick, its seam gaps).
#include <algorithm>
#include <cmath>
#include <cstdint>
#include <cstdio>
#include <string>
#include <vector>

#include "cli_support.hpp"
#include "commands.hpp"
#include "icomp/assembly/assemble.hpp"
#include "icomp/assembly/chimera_report.hpp"
#include "icomp/assembly/inserts.hpp"
#include "icomp/assembly/interference.hpp"
#include "icomp/assembly/seam_gap.hpp"
#include "icomp/assembly/stability.hpp"
#include "icomp/io/kit_io.hpp"
#include "icomp/io/mesh_io.hpp"
#include "output_folder.hpp"

namespace icomp_cli {

const char* const assemble_usage =
    "usage: icomp assemble <kit folder> (--pick slot=mesh,... | --random SEED) --out FILE [--json] [--max-input-mb N]\n\n"
    "  --pick slot=mesh,...   the component of `mesh` for each `slot` (every non-optional slot)\n"
    "  --random SEED          a random pick; the same seed gives the same chimera\n"
    "  --out FILE             .glb (one node per slot, a colour each), .stl, .obj, .ply or .off, in millimetres\n"
    "  --force                overwrite FILE\n"
    "  --json                 print one JSON object with keys kit, out, pick, clearance_mm, seams (per\n"
    "                         border between two picked slots: border, slots, closes_cycle, gap_mm,\n"
    "                         over_clearance), max_seam_gap_mm and inserts (the pins to cut and the\n"
    "                         magnets to fit: border, kind, count, diameter_mm, length_mm or\n"
    "                         thickness_mm and the pole facing the seam per slot), placements\n"
    "                         (component, 4x4 transform row-major), stability (stands, margin_mm,\n"
    "                         contacts, centre_of_mass_mm, tilt_deg, tips_side) and interference (every pair of\n"
    "                         components enclosing common volume: a, b, volume_mm3, thickness_mm,\n"
    "                         interferes when over 1 mm³)\n"
    ICOMP_CLI_MAX_INPUT_USAGE "\n"
    "exit status: 0 written, 1 the kit or the pick cannot be used, 2 usage error\n";

// A colour per part that tells neighbours apart: hues a golden angle apart, soft (saturation 0.45,
// value 0.85), in the linear RGB glTF wants.
std::vector<Eigen::Vector3d> part_colors(size_t count) {
  std::vector<Eigen::Vector3d> colors;
  for (size_t i = 0; i < count; ++i) {
    const double h = std::fmod(0.1 + 0.618033988749895 * double(i), 1.0) * 6, s = 0.45, v = 0.85;
    const double c = v * s, x = c * (1 - std::fabs(std::fmod(h, 2.0) - 1)), m = v - c;
    const int sector = static_cast<int>(h) % 6;
    const double rgb[6][3] = {{c, x, 0}, {x, c, 0}, {0, c, x}, {0, x, c}, {x, 0, c}, {c, 0, x}};
    Eigen::Vector3d srgb(rgb[sector][0] + m, rgb[sector][1] + m, rgb[sector][2] + m);
    for (int k = 0; k < 3; ++k) srgb[k] = srgb[k] <= 0.04045 ? srgb[k] / 12.92 : std::pow((srgb[k] + 0.055) / 1.055, 2.4);
    colors.push_back(srgb);
  }
  return colors;
}

int run_assemble(const Args& args) {
  std::string kit_dir, out, error;
  std::uint64_t max_bytes = icomp::kMaxInputFileBytes;
  PickChoice choice;
  bool force = false, json = false;
  auto usage_error = [](const std::string& message) {
    std::fprintf(stderr, "icomp assemble: %s\n\n%s", message.c_str(), assemble_usage);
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
    } else if (a == "--out" && has_value) out = args[++i];
    else if (a == "--force") force = true;
    else if (a == "--json") json = true;
    else if (!a.empty() && a[0] == '-') return usage_error("unknown or incomplete option '" + a + "'");
    else if (kit_dir.empty()) kit_dir = a;
    else return usage_error("more than one kit given");
  }
  if (kit_dir.empty()) return usage_error("no kit folder given");
  if (out.empty()) return usage_error("no --out file given");
  if (choice.text.empty() == (choice.seed < 0)) return usage_error("give exactly one of --pick and --random");
  if (const std::string problem = output_file_problem(out, force); !problem.empty()) {
    std::fprintf(stderr, "icomp assemble: %s %s\n", out.c_str(), problem.c_str());
    return 1;
  }
  icomp::Expected<icomp::Kit> kit = icomp::read_kit(kit_dir, max_bytes);
  if (!kit) {
    std::fprintf(stderr, "icomp assemble: %s\n", kit.error().message.c_str());
    return 1;
  }
  icomp::Pick pick;
  if (choice.seed >= 0) pick = icomp::random_pick(*kit, static_cast<std::uint64_t>(choice.seed));
  else if (!parse_pick(choice.text, pick, error)) return usage_error(error);
  const icomp::Expected<std::vector<icomp::Placement>> placed = icomp::place_components(*kit, pick);
  icomp::Expected<icomp::Mesh> chimera = placed ? icomp::assemble(*kit, *placed) : icomp::Expected<icomp::Mesh>(placed.error());
  icomp::Expected<std::string> bytes = chimera ? icomp::Expected<std::string>(std::string()) : chimera.error();
  if (chimera && icomp::extension_of(out) == ".glb") {
    // One node per component, so viewers list and select the parts, each in a colour of its own.
    icomp::GlbWriteOptions glb;
    glb.node_per_label = true;
    glb.label_colors = part_colors(chimera->label_names.size());
    bytes = icomp::write_glb_bytes(*chimera, glb);
  } else if (chimera) {
    bytes = icomp::write_mesh_bytes(*chimera, out);
  }
  icomp::Status written = bytes ? write_file_atomically(out, *bytes, force) : icomp::Status(bytes.error());
  if (!written) {
    std::fprintf(stderr, "icomp assemble: %s\n", written.error().message.c_str());
    return 1;
  }
  if (json) {
    icomp::Expected<nlohmann::json> report = icomp::chimera_report_json(*kit, pick, *placed);
    if (!report) {
      std::fprintf(stderr, "icomp assemble: %s\n", report.error().message.c_str());
      return 1;
    }
    (*report)["kit"] = kit_dir;
    (*report)["out"] = out;
    std::printf("%s\n", report->dump(2, ' ', false, nlohmann::json::error_handler_t::replace).c_str());
    return 0;
  }
  const icomp::Expected<icomp::Stability> stability = icomp::chimera_stability(*kit, *placed);
  if (!stability) {
    std::fprintf(stderr, "icomp assemble: %s\n", stability.error().message.c_str());
    return 1;
  }
  const std::vector<icomp::Overlap> overlaps = icomp::chimera_overlaps(*kit, *placed);
  std::string picked;
  for (const auto& [slot, mesh] : pick) picked += (picked.empty() ? "" : ",") + slot + "=" + mesh;
  std::printf("assembled %s\n  --pick %s\n", out.c_str(), picked.c_str());
  if (stability->stands)
    std::printf("  stands%s: its centre of mass is %s inside its footprint (%d points on the ground)\n",
                stability->tilt_deg > 0.05 ? (", leaning " + std::to_string(static_cast<int>(std::lround(stability->tilt_deg))) + "°").c_str() : "",
                icomp::mm_text(stability->margin_mm).c_str(), stability->contacts);
  else
    std::printf("  tips over to the %s: its centre of mass is %s beyond its footprint\n", stability->tips_side.c_str(),
                icomp::mm_text(-stability->margin_mm).c_str());
  for (const icomp::Overlap& o : overlaps)
    if (o.interferes)
      std::printf("  %s and %s pass through each other: %s³ in common, %s deep\n", kit->components[(*placed)[o.a].component].id.c_str(),
                  kit->components[(*placed)[o.b].component].id.c_str(), icomp::mm_text(o.volume_mm3).c_str(),
                  icomp::mm_text(o.thickness_mm).c_str());
  // The pins to cut and the magnets to fit, the list a user takes to the workbench.
  for (const icomp::Insert& i : icomp::chimera_inserts(*kit, icomp::seam_gaps(*kit, *placed))) {
    const icomp::KitBorder& b = kit->borders[static_cast<size_t>(i.border)];
    if (i.kind == "pin")
      std::printf("  pin for %s: %d x %s long, %s filament\n", b.name.c_str(), i.count, icomp::mm_text(i.length_mm).c_str(),
                  icomp::mm_text(i.diameter_mm).c_str());
    else
      std::printf("  magnets for %s: %d x %s x %s, north facing the seam in %s, south in %s\n", b.name.c_str(), i.count,
                  icomp::mm_text(i.diameter_mm).c_str(), icomp::mm_text(i.length_mm).c_str(), b.slot_a.c_str(), b.slot_b.c_str());
  }
  return 0;
}

}  // namespace icomp_cli
