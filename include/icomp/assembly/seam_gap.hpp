// Seam gaps of an assembled chimera: per border between two placed components, how far apart the
// two sides put the border's common loop. Borders of place_components' spanning tree close by
// construction; a border closing a cycle of the slot graph (§7.2) closes only if the kit's frames
// are consistent around the cycle.
#pragma once

#include <Eigen/Core>
#include <nlohmann/json.hpp>

#include <algorithm>
#include <cmath>
#include <vector>

#include "icomp/assembly/assemble.hpp"
#include "icomp/assembly/kit.hpp"

namespace icomp {

struct SeamGap {
  int border = -1;             // index into Kit::borders
  int slot_a = -1, slot_b = -1;  // indices into Kit::slots (the border's slot_a, slot_b)
  bool closes_cycle = false;   // not a border of the spanning tree the components were placed along
  double gap_mm = 0;           // largest distance between the two sides' common loop (kit units are mm)
};

// Per border whose two slots are both placed, in kit order: the common loop (border frame, K by 3)
// mapped through each side, T_a · F_a,b and T_b · F_b,b, and the largest distance between
// corresponding vertices (the frame origin stands in for a border whose kit gives no loop).
// `placed` is place_components' result; a border a component has no frame on is left out.
inline std::vector<SeamGap> seam_gaps(const Kit& kit, const std::vector<Placement>& placed) {
  std::vector<const Placement*> at_slot(kit.slots.size(), nullptr);
  std::vector<char> tree_border(kit.borders.size(), 0);
  for (const Placement& p : placed) {
    at_slot[kit.slot_index(kit.components[p.component].slot)] = &p;
    if (p.border >= 0) tree_border[p.border] = 1;
  }
  auto side = [&](const Placement& p, const KitBorder& b) -> const Eigen::Matrix4d* {
    for (const KitConnection& k : kit.components[p.component].connections)
      if (k.border == b.name) return &k.frame;
    return nullptr;
  };
  std::vector<SeamGap> out;
  for (size_t i = 0; i < kit.borders.size(); ++i) {
    const KitBorder& b = kit.borders[i];
    const int sa = kit.slot_index(b.slot_a), sb = kit.slot_index(b.slot_b);
    if (!at_slot[sa] || !at_slot[sb]) continue;
    const Eigen::Matrix4d* fa = side(*at_slot[sa], b);
    const Eigen::Matrix4d* fb = side(*at_slot[sb], b);
    if (!fa || !fb) continue;
    const Eigen::Matrix4d A = at_slot[sa]->transform * *fa, B = at_slot[sb]->transform * *fb;
    // Both sides as one affine map applied to the loop: (A − B) · [p; 1].
    const Eigen::Matrix<double, 3, 4> D = (A - B).topRows<3>();
    const Eigen::MatrixXd loop = b.common_loop.rows() ? b.common_loop : Eigen::MatrixXd::Zero(1, 3);
    const Eigen::MatrixXd apart = (loop * D.leftCols<3>().transpose()).rowwise() + D.col(3).transpose();
    out.push_back({static_cast<int>(i), sa, sb, !tree_border[i], apart.rowwise().norm().maxCoeff()});
  }
  return out;
}

// Whether a seam opens wider than the connectors' fit takes up: gap > |clearance| (a press fit,
// clearance < 0, takes up as much as a slip fit of the same size).
inline bool over_clearance(const SeamGap& gap, const Kit& kit) { return gap.gap_mm > std::abs(kit.clearance_mm); }

// The seams as `icomp assemble --json` prints them:
// [{"border", "slots": [slot_a, slot_b], "closes_cycle", "gap_mm", "over_clearance"}, …].
inline nlohmann::json seam_gaps_json(const Kit& kit, const std::vector<SeamGap>& gaps) {
  nlohmann::json out = nlohmann::json::array();
  for (const SeamGap& g : gaps)
    out.push_back({{"border", kit.borders[g.border].name},
                   {"slots", nlohmann::json::array({kit.slots[g.slot_a].name, kit.slots[g.slot_b].name})},
                   {"closes_cycle", g.closes_cycle},
                   {"gap_mm", g.gap_mm},
                   {"over_clearance", over_clearance(g, kit)}});
  return out;
}

}  // namespace icomp
