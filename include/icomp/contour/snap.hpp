// Snap (§4): every contour vertex goes to its nearest mesh vertex and the result becomes the new
// individual edge loop — a simple closed loop of mesh edges with side 0 on its left — together with
// the new side of every face (faces of region 0 may now belong to region 1 and vice versa).
//
// Done on faces rather than by chaining snapped vertices: a face the contour crosses keeps the side
// of its lone corner only when both crossing points snap away from that corner; every other face
// keeps its vertices' side. The loop is then the boundary between side-0 and side-1 faces, so it is
// closed by construction and no gap needs closing with edge paths; what remains to repair are
// islands (each side keeps its largest face-connected piece, the rest joins the other side) and
// pinch vertices (the minority side's faces around the vertex join the majority). Faces touching a
// vertex of a third region keep their side, so the new border never runs into another region.
#pragma once

#include <Eigen/Core>
#include <string>
#include <vector>

#include "icomp/contour/surface_contour.hpp"
#include "icomp/core/error.hpp"
#include "icomp/core/mesh.hpp"
#include "icomp/core/topology.hpp"

namespace icomp {

struct SnappedLoop {
  std::vector<int> loop;  // ordered mesh vertex ids, side 0 on the left seen from outside
  Eigen::VectorXi side;   // #F: 0, 1, or -1 (faces in neither region, unchanged)
};

namespace contour_detail {

// Faces of side s reached from `seed` across manifold edges.
inline void flood_side(const Topology& topo, const Eigen::VectorXi& side, int seed, int s, Eigen::VectorXi& label, int id,
                       int& count) {
  std::vector<int> stack{seed};
  label(seed) = id;
  count = 0;
  while (!stack.empty()) {
    const int f = stack.back();
    stack.pop_back();
    ++count;
    for (int k = 0; k < 3; ++k) {
      const int e = topo.FE(f, k);
      if (topo.edge_face_count[e] != 2) continue;
      const int g = topo.opposite_face(e, f);
      if (g >= 0 && side(g) == s && label(g) < 0) { label(g) = id; stack.push_back(g); }
    }
  }
}

// Keeps the largest connected piece of side s; the other pieces' unlocked faces take side 1 - s.
inline void keep_largest_piece(const Topology& topo, const std::vector<char>& locked, Eigen::VectorXi& side, int s) {
  const int nf = topo.num_faces();
  Eigen::VectorXi label = Eigen::VectorXi::Constant(nf, -1);
  std::vector<int> sizes;
  for (int f = 0; f < nf; ++f) {
    if (side(f) != s || label(f) >= 0) continue;
    int count = 0;
    flood_side(topo, side, f, s, label, static_cast<int>(sizes.size()), count);
    sizes.push_back(count);
  }
  if (sizes.size() <= 1) return;
  int best = 0;
  for (int i = 1; i < static_cast<int>(sizes.size()); ++i)
    if (sizes[i] > sizes[best]) best = i;
  for (int f = 0; f < nf; ++f)
    if (label(f) >= 0 && label(f) != best && !locked[f]) side(f) = 1 - s;
}

// Border half-edges (u → v) of side-0 faces whose neighbour is side 1; per vertex the count of
// border edges touching it.
inline void border_half_edges(const Mesh& mesh, const Topology& topo, const Eigen::VectorXi& side,
                              std::vector<std::pair<int, int>>& half, std::vector<int>& degree) {
  half.clear();
  degree.assign(mesh.num_vertices(), 0);
  for (int f = 0; f < mesh.num_faces(); ++f) {
    if (side(f) != 0) continue;
    for (int k = 0; k < 3; ++k) {
      const int e = topo.FE(f, k);
      if (topo.edge_face_count[e] != 2) continue;
      const int g = topo.opposite_face(e, f);
      if (g < 0 || side(g) != 1) continue;
      const int u = mesh.F(f, (k + 1) % 3), v = mesh.F(f, (k + 2) % 3);
      half.push_back({u, v});
      ++degree[u];
      ++degree[v];
    }
  }
}

}  // namespace contour_detail

// region_side: the #F side map the contour was built from (0 / 1 / -1); who names border and mesh.
inline Expected<SnappedLoop> snap_contour(const Mesh& mesh, const Topology& topo, const SurfaceContour& contour,
                                          const Eigen::VectorXi& region_side, const std::string& who) {
  SnappedLoop out;
  out.side = region_side;
  // Locked: faces outside the two regions and faces touching a vertex of a third region.
  std::vector<char> rim(mesh.num_vertices(), 0), locked(mesh.num_faces(), 0);
  for (int f = 0; f < mesh.num_faces(); ++f)
    if (region_side(f) < 0)
      for (int k = 0; k < 3; ++k) rim[mesh.F(f, k)] = 1;
  for (int f = 0; f < mesh.num_faces(); ++f)
    locked[f] = region_side(f) < 0 || rim[mesh.F(f, 0)] || rim[mesh.F(f, 1)] || rim[mesh.F(f, 2)];
  for (int f = 0; f < mesh.num_faces(); ++f) {
    if (locked[f]) continue;
    int s[3];
    for (int k = 0; k < 3; ++k) s[k] = contour.side[mesh.F(f, k)];
    if (s[0] == s[1] && s[1] == s[2]) { out.side(f) = s[0]; continue; }
    for (int k = 0; k < 3; ++k) {
      const int k1 = (k + 1) % 3, k2 = (k + 2) % 3;
      if (s[k] == s[k1] || s[k] == s[k2]) continue;
      const int a = mesh.F(f, k);
      // Crossing edges (a, corner k1) and (a, corner k2) are opposite corners k2 and k1.
      auto from_a = [&](int e) { return topo.E(e, 0) == a ? contour.t[e] : 1.0 - contour.t[e]; };
      const bool both_far = from_a(topo.FE(f, k2)) > 0.5 && from_a(topo.FE(f, k1)) > 0.5;
      out.side(f) = both_far ? s[k] : s[k1];
      break;
    }
  }
  std::vector<std::pair<int, int>> half;
  std::vector<int> degree;
  const int max_rounds = 16;
  for (int round = 0;; ++round) {
    contour_detail::keep_largest_piece(topo, locked, out.side, 0);
    contour_detail::keep_largest_piece(topo, locked, out.side, 1);
    contour_detail::border_half_edges(mesh, topo, out.side, half, degree);
    bool pinched = false;
    for (int v = 0; v < mesh.num_vertices(); ++v) {
      if (degree[v] <= 2) continue;
      pinched = true;
      int count[2] = {0, 0};
      for (int i = topo.vf_start[v]; i < topo.vf_start[v + 1]; ++i) {
        const int s = out.side(topo.vf[i]);
        if (s >= 0) ++count[s];
      }
      const int minority = count[0] < count[1] ? 0 : 1;
      for (int i = topo.vf_start[v]; i < topo.vf_start[v + 1]; ++i)
        if (out.side(topo.vf[i]) == minority && !locked[topo.vf[i]]) out.side(topo.vf[i]) = 1 - minority;
    }
    if (!pinched) break;
    if (round == max_rounds)
      return make_error(ErrorCode::Topology, who + ": snapped loop stays pinched after " + std::to_string(max_rounds) + " repairs");
  }
  if (half.empty()) return make_error(ErrorCode::Topology, who + ": snapping left one side empty");
  std::vector<int> next(mesh.num_vertices(), -1);
  for (const auto& h : half) next[h.first] = h.second;
  int u = half.front().first;
  for (const auto& h : half) u = std::min(u, h.first);  // deterministic start: the smallest vertex id
  const int start = u;
  do {
    out.loop.push_back(u);
    u = next[u];
    if (u < 0 || out.loop.size() > half.size())
      return make_error(ErrorCode::Topology, who + ": snapped border is not a closed loop");
  } while (u != start);
  if (out.loop.size() != half.size())
    return make_error(ErrorCode::Topology, who + ": snapped border splits into several loops (" +
                                               std::to_string(half.size() - out.loop.size()) + " edges off the main loop)");
  return out;
}

}  // namespace icomp
