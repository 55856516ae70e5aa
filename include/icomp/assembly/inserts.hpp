// What a chimera needs besides its printed parts: per seam holding a pin, one pin to cut from
// filament; per seam holding magnets, two disc magnets, one in each cap, the pole facing the seam
// as the kit marks it (components/connector.hpp connection_role: north on slot_a's side).
#pragma once

#include <nlohmann/json.hpp>

#include <string>
#include <vector>

#include "icomp/assembly/kit.hpp"
#include "icomp/assembly/seam_gap.hpp"

namespace icomp {

struct Insert {
  int border = -1;     // index into Kit::borders
  std::string kind;    // "pin" or "magnet"
  double diameter_mm = 0, length_mm = 0;  // a magnet's length is its thickness
  int count = 0;
};

// The inserts of the chimera whose seams are `seams` (seam_gaps of its placements).
inline std::vector<Insert> chimera_inserts(const Kit& kit, const std::vector<SeamGap>& seams) {
  std::vector<Insert> out;
  for (const SeamGap& s : seams) {
    const KitConnector& c = kit.borders[s.border].connector;
    if (c.kind == "pin") out.push_back({s.border, c.kind, c.size_mm, c.length_mm, 1});
    if (c.kind == "magnet") out.push_back({s.border, c.kind, c.size_mm, c.length_mm, 2});
  }
  return out;
}

inline nlohmann::json inserts_json(const Kit& kit, const std::vector<Insert>& inserts) {
  nlohmann::json out = nlohmann::json::array();
  for (const Insert& i : inserts) {
    const KitBorder& b = kit.borders[i.border];
    nlohmann::json one = {{"border", b.name}, {"kind", i.kind}, {"count", i.count}, {"diameter_mm", i.diameter_mm}};
    if (i.kind == "pin") one["length_mm"] = i.length_mm;
    else one["thickness_mm"] = i.length_mm, one["facing_seam"] = {{b.slot_a, "north"}, {b.slot_b, "south"}};
    out.push_back(one);
  }
  return out;
}

}  // namespace icomp
