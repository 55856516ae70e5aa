// Seam gaps of an assembled chimera: per border between two placed components, how far apart the
// two sides put the border's common loop. Borders of place_components' spanning tree close by
// construction; a border closing a cycle of the slot graph (§7.2) closes only if the kit's frames
// are consistent around the cycle.
#pragma once

#include <Eigen/Core>
#include <nlohmann/json.hpp>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <string>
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
    const KitConnection* k = connection_on(kit.components[p.component], b.name);
    return k ? &k->frame : nullptr;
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

// The kit's borders that lie on a cycle of its slot graph, grouped: borders share a group when one
// cycle passes through both (the union of the fundamental cycles of a spanning tree, cycles that
// share a border joined). Per border its group, -1 for a border on no cycle (a bridge).
inline std::vector<int> kit_cycle_groups(const Kit& kit) {
  const int ns = static_cast<int>(kit.slots.size()), nb = static_cast<int>(kit.borders.size());
  std::vector<int> group(nb, -1), parent(ns, -1), parent_border(ns, -1), depth(ns, -1);
  std::vector<int> root(nb);
  for (int b = 0; b < nb; ++b) root[b] = b;
  auto find = [&](int b) {
    while (root[b] != b) b = root[b] = root[root[b]];
    return b;
  };
  for (int start = 0; start < ns; ++start) {  // a BFS forest of the slot graph
    if (depth[start] >= 0) continue;
    depth[start] = 0;
    std::vector<int> queue{start};
    for (size_t head = 0; head < queue.size(); ++head)
      for (int b = 0; b < nb; ++b) {
        const int sa = kit.slot_index(kit.borders[b].slot_a), sb = kit.slot_index(kit.borders[b].slot_b);
        if (sa < 0 || sb < 0 || (sa != queue[head] && sb != queue[head])) continue;
        const int other = sa == queue[head] ? sb : sa;
        if (depth[other] >= 0) continue;
        depth[other] = depth[queue[head]] + 1;
        parent[other] = queue[head];
        parent_border[other] = b;
        queue.push_back(other);
      }
  }
  std::vector<char> on_cycle(nb, 0);
  for (int b = 0; b < nb; ++b) {
    int u = kit.slot_index(kit.borders[b].slot_a), v = kit.slot_index(kit.borders[b].slot_b);
    if (u < 0 || v < 0 || parent_border[u] == b || parent_border[v] == b) continue;
    on_cycle[b] = 1;  // b closes a cycle: join it with every tree border on the path between its slots
    while (u != v) {
      int& deeper = depth[u] >= depth[v] ? u : v;
      const int e = parent_border[deeper];
      on_cycle[e] = 1;
      root[find(e)] = find(b);
      deeper = parent[deeper];
    }
  }
  for (int b = 0; b < nb; ++b)
    if (on_cycle[b]) group[b] = find(b);
  return group;
}

// §7.2's promise, checked on the kit alone: every pick closes every cycle. It does when, in every
// slot, the motion between two of its borders on one cycle is the same for all its components —
// then any pick's way round a cycle is the way round of one mesh, which closes. Returns what breaks
// it (the slot, the borders, the two components and by how much, in mm over the second border's
// common loop), or "" when every such pair agrees to within tolerance_mm.
inline std::string cycle_closure_problem(const Kit& kit, double tolerance_mm) {
  const std::vector<int> group = kit_cycle_groups(kit);
  auto frame = [](const KitComponent& c, const std::string& border) -> const Eigen::Matrix4d* {
    const KitConnection* k = connection_on(c, border);
    return k ? &k->frame : nullptr;
  };
  for (const KitSlot& slot : kit.slots)
    for (size_t b1 = 0; b1 < kit.borders.size(); ++b1)
      for (size_t b2 = b1 + 1; b2 < kit.borders.size(); ++b2) {
        const KitBorder &x = kit.borders[b1], &y = kit.borders[b2];
        if (group[b1] < 0 || group[b1] != group[b2]) continue;
        if ((x.slot_a != slot.name && x.slot_b != slot.name) || (y.slot_a != slot.name && y.slot_b != slot.name)) continue;
        const KitComponent* first = nullptr;
        Eigen::Matrix4d first_relative = Eigen::Matrix4d::Identity();
        for (const KitComponent& c : kit.components) {
          if (c.slot != slot.name) continue;
          const Eigen::Matrix4d *fx = frame(c, x.name), *fy = frame(c, y.name);
          if (!fx || !fy) continue;
          const Eigen::Matrix4d relative = fx->inverse() * *fy;
          if (!first) { first = &c, first_relative = relative; continue; }
          const Eigen::Matrix<double, 3, 4> D = (relative - first_relative).topRows<3>();
          const Eigen::MatrixXd loop = y.common_loop.rows() ? y.common_loop : Eigen::MatrixXd::Zero(1, 3);
          const double apart = ((loop * D.leftCols<3>().transpose()).rowwise() + D.col(3).transpose()).rowwise().norm().maxCoeff();
          if (apart > tolerance_mm) {
            char text[64];
            std::snprintf(text, sizeof text, "%.3g", apart);
            return "slot " + slot.name + ": borders " + x.name + " and " + y.name + " lie on one cycle, but " + c.id +
                   " places them " + text + " mm apart from where " + first->id + " does, so a pick of the two does not close it";
          }
        }
      }
  return {};
}

}  // namespace icomp
