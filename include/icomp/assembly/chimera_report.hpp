// What is known about one assembled chimera, as JSON: its seams' gaps, the pins and magnets it
// needs, where each component goes, whether it stands and which parts pass through each other.
// `icomp assemble --json` prints it; the wasm module's chimeraReport returns it to the page.
#pragma once

#include <nlohmann/json.hpp>

#include <algorithm>
#include <vector>

#include "icomp/assembly/assemble.hpp"
#include "icomp/assembly/inserts.hpp"
#include "icomp/assembly/interference.hpp"
#include "icomp/assembly/kit.hpp"
#include "icomp/assembly/seam_gap.hpp"
#include "icomp/assembly/stability.hpp"

namespace icomp {

// Keys: pick, clearance_mm, seams, max_seam_gap_mm, inserts, placements (component, 4x4
// transform row-major), stability, interference (docs/cli.md, `icomp assemble`).
inline Expected<nlohmann::json> chimera_report_json(const Kit& kit, const Pick& pick, const std::vector<Placement>& placed) {
  ICOMP_TRY_ASSIGN(const Stability stability, chimera_stability(kit, placed));
  const std::vector<Overlap> overlaps = chimera_overlaps(kit, placed);
  const std::vector<SeamGap> gaps = seam_gaps(kit, placed);
  double largest = 0;
  for (const SeamGap& g : gaps) largest = std::max(largest, g.gap_mm);
  nlohmann::json picked = nlohmann::json::object();
  for (const auto& [slot, mesh] : pick) picked[slot] = mesh;
  nlohmann::json placements = nlohmann::json::array();
  for (const Placement& p : placed) {
    nlohmann::json m = nlohmann::json::array();
    for (int r = 0; r < 4; ++r)
      for (int c = 0; c < 4; ++c) m.push_back(p.transform(r, c));
    placements.push_back({{"component", kit.components[p.component].id}, {"transform", m}});
  }
  const Eigen::Vector3d& com = stability.centre_of_mass;
  const nlohmann::json standing = {{"stands", stability.stands},       {"margin_mm", stability.margin_mm},
                                   {"contacts", stability.contacts},   {"volume_mm3", stability.volume_mm3},
                                   {"centre_of_mass_mm", {com.x(), com.y(), com.z()}},
                                   {"tilt_deg", stability.tilt_deg},   {"tips_side", stability.tips_side}};
  nlohmann::json interference = nlohmann::json::array();
  for (const Overlap& o : overlaps)
    interference.push_back({{"a", kit.components[placed[o.a].component].id}, {"b", kit.components[placed[o.b].component].id},
                            {"volume_mm3", o.volume_mm3}, {"thickness_mm", o.thickness_mm}, {"interferes", o.interferes}});
  return nlohmann::json{{"pick", picked},
                        {"clearance_mm", kit.clearance_mm},
                        {"seams", seam_gaps_json(kit, gaps)},
                        {"max_seam_gap_mm", largest},
                        {"inserts", inserts_json(kit, chimera_inserts(kit, gaps))},
                        {"placements", placements},
                        {"stability", standing},
                        {"interference", interference}};
}

}  // namespace icomp
