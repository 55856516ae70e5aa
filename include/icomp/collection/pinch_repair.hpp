// Pinches: where the faces around a vertex visit one slot in two separate sectors (two regions
// touching at a single vertex, a tail resting on a wing; a border pinched through itself), no
// border there is one simple loop, or two borders' loops share the vertex. The repair a user would
// make by hand: the smallest sector lying between two sectors of one slot joins that slot, until
// every slot is one sector around the vertex. A change that would split a region in two is not made.
#pragma once

#include <Eigen/Core>

#include <algorithm>
#include <vector>

#include "icomp/core/topology.hpp"

namespace icomp {

struct PinchRepair {
  int vertex = -1;
  int from_slot = -1, to_slot = -1;
  std::vector<int> faces;  // the faces that changed slot
};

namespace pinch_detail {

// The faces around v in order (each shares an edge with the next), or empty where v is on the
// mesh boundary or not manifold.
inline std::vector<int> ordered_fan(const Eigen::MatrixXi& F, const Topology& t, int v) {
  const int begin = t.vf_start[v], end = t.vf_start[v + 1];
  std::vector<int> fan;
  if (end - begin < 3) return fan;
  // Face (v, a, b) in its winding is followed by the face (v, b, c).
  auto after = [&](int f) {
    for (int k = 0; k < 3; ++k)
      if (F(f, k) == v) return F(f, (k + 2) % 3);
    return -1;
  };
  auto before = [&](int f) {
    for (int k = 0; k < 3; ++k)
      if (F(f, k) == v) return F(f, (k + 1) % 3);
    return -1;
  };
  fan.push_back(t.vf[begin]);
  for (int step = 1; step < end - begin; ++step) {
    const int b = after(fan.back());
    int next = -1;
    for (int i = begin; i < end; ++i)
      if (before(t.vf[i]) == b) {
        if (next >= 0) return {};  // two faces continue the fan: not manifold here
        next = t.vf[i];
      }
    if (next < 0 || std::find(fan.begin(), fan.end(), next) != fan.end()) return {};
    fan.push_back(next);
  }
  if (before(fan.front()) != after(fan.back())) return {};
  return fan;
}

// How many edge-connected regions the faces of `slot` form.
inline int regions(const Topology& t, const Eigen::VectorXi& face_slot, int slot) {
  std::vector<char> seen(face_slot.size(), 0);
  int count = 0;
  for (Eigen::Index start = 0; start < face_slot.size(); ++start) {
    if (face_slot(start) != slot || seen[start]) continue;
    ++count;
    std::vector<int> stack{static_cast<int>(start)};
    seen[start] = 1;
    while (!stack.empty()) {
      const int f = stack.back();
      stack.pop_back();
      for (int k = 0; k < 3; ++k) {
        const int g = t.opposite_face(t.FE(f, k), f);
        if (g >= 0 && !seen[g] && face_slot(g) == slot) { seen[g] = 1; stack.push_back(g); }
      }
    }
  }
  return count;
}

}  // namespace pinch_detail

// Repairs every pinch of `face_slot` (#F slot per face; -1 counts as a slot of its own) in place
// and returns what changed, vertex by vertex.
inline std::vector<PinchRepair> repair_pinches(const Eigen::MatrixXi& F, const Topology& t, Eigen::VectorXi& face_slot) {
  using namespace pinch_detail;
  std::vector<PinchRepair> out;
  for (int v = 0; v < t.num_vertices; ++v) {
    // Cheap test first: a vertex inside one slot cannot pinch.
    bool mixed = false;
    for (int i = t.vf_start[v]; i < t.vf_start[v + 1] && !mixed; ++i) mixed = face_slot(t.vf[i]) != face_slot(t.vf[t.vf_start[v]]);
    if (!mixed) continue;
    const std::vector<int> fan = ordered_fan(F, t, v);
    if (fan.size() < 4) continue;
    for (int guard = 0; guard < static_cast<int>(fan.size()); ++guard) {
      // Sectors: maximal runs of one slot around v (cyclic).
      const int n = static_cast<int>(fan.size());
      int start = 0;
      while (start < n && face_slot(fan[start]) == face_slot(fan[(start + n - 1) % n])) ++start;
      if (start == n) break;  // one slot all around
      std::vector<std::vector<int>> sectors;
      std::vector<int> sector_slot;
      for (int i = 0; i < n; ++i) {
        const int f = fan[(start + i) % n];
        if (sectors.empty() || face_slot(f) != sector_slot.back()) { sectors.emplace_back(); sector_slot.push_back(face_slot(f)); }
        sectors.back().push_back(f);
      }
      const int ns = static_cast<int>(sectors.size());
      bool repeats = false;
      for (int a = 0; a < ns && !repeats; ++a)
        for (int b = a + 1; b < ns; ++b) repeats |= sector_slot[a] == sector_slot[b];
      if (!repeats) break;
      // The smallest sector whose two neighbours are one slot joins it, unless that splits its region.
      std::vector<int> order(ns);
      for (int i = 0; i < ns; ++i) order[i] = i;
      std::sort(order.begin(), order.end(), [&](int a, int b) { return sectors[a].size() < sectors[b].size(); });
      bool changed = false;
      for (int s : order) {
        const int left = sector_slot[(s + ns - 1) % ns], right = sector_slot[(s + 1) % ns];
        if (left != right || left < 0 || left == sector_slot[s]) continue;
        const int from = sector_slot[s];
        const int before = from >= 0 ? regions(t, face_slot, from) : 0;
        for (int f : sectors[s]) face_slot(f) = left;
        if (from >= 0 && regions(t, face_slot, from) > before) {
          for (int f : sectors[s]) face_slot(f) = from;
          continue;
        }
        out.push_back({v, from, left, sectors[s]});
        changed = true;
        break;
      }
      if (!changed) break;
    }
  }
  return out;
}

}  // namespace icomp
