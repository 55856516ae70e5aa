// Semantic borders of one mesh (§3): for every pair of adjacent slots, the mesh edges between
// them chained into individual edge loops, oriented so slot_a's faces lie on the loop's left
// (seen from outside). Every way a border fails to be one closed simple loop is reported.
#pragma once

#include <Eigen/Core>
#include <algorithm>
#include <map>
#include <utility>
#include <vector>

#include "icomp/core/mesh.hpp"
#include "icomp/core/topology.hpp"

namespace icomp {

// The border between slots a < b in one mesh, as the mesh has it.
struct MeshBorder {
  int slot_a = -1, slot_b = -1;
  int num_edges = 0;
  // Chains of directed border edges (slot_a on the left). A closed chain repeats no vertex
  // except through a pinch; an open chain ends where the border meets the mesh boundary or a
  // non-manifold edge.
  std::vector<std::vector<int>> closed_chains;
  std::vector<std::vector<int>> open_chains;
  std::vector<int> pinch_vertices;  // vertices the border passes through more than once
  double length = 0;

  // The border is usable as an individual edge loop.
  bool is_simple_loop() const {
    return closed_chains.size() == 1 && open_chains.empty() && pinch_vertices.empty();
  }
};

// Every border of a mesh, sorted by (slot_a, slot_b). face_slot is #F (-1 = no slot); faces in
// no slot make no border with anything.
inline std::vector<MeshBorder> mesh_borders(const Mesh& mesh, const Topology& t, const Eigen::VectorXi& face_slot) {
  // Directed border half-edges per slot pair, taken from slot_a's face so slot_a is on the left.
  std::map<std::pair<int, int>, std::vector<std::pair<int, int>>> directed;
  for (int f = 0; f < t.num_faces(); ++f) {
    const int a = face_slot(f);
    if (a < 0) continue;
    for (int k = 0; k < 3; ++k) {
      const int e = t.FE(f, k);
      if (t.edge_face_count[e] != 2) continue;
      const int g = t.opposite_face(e, f);
      const int b = face_slot(g);
      if (b <= a) continue;  // b < 0, same slot, or seen from the other side
      directed[{a, b}].push_back({mesh.F(f, (k + 1) % 3), mesh.F(f, (k + 2) % 3)});
    }
  }
  std::vector<MeshBorder> borders;
  for (auto& entry : directed) {
    const std::pair<int, int>& key = entry.first;
    std::vector<std::pair<int, int>>& edges = entry.second;  // captured below: no structured binding
    MeshBorder mb;
    mb.slot_a = key.first;
    mb.slot_b = key.second;
    mb.num_edges = static_cast<int>(edges.size());
    std::sort(edges.begin(), edges.end());
    for (const auto& [u, v] : edges) mb.length += (mesh.V.row(u) - mesh.V.row(v)).norm();
    // Out-degree and in-degree per vertex find pinches and open ends.
    std::map<int, int> out_degree, in_degree;
    for (const auto& [u, v] : edges) { ++out_degree[u]; ++in_degree[v]; }
    for (const auto& [v, d] : out_degree)
      if (d > 1) mb.pinch_vertices.push_back(v);
    std::vector<char> used(edges.size(), 0);
    auto next_unused = [&](int from) -> int {
      auto it = std::lower_bound(edges.begin(), edges.end(), std::make_pair(from, -1));
      for (; it != edges.end() && it->first == from; ++it)
        if (!used[it - edges.begin()]) return static_cast<int>(it - edges.begin());
      return -1;
    };
    // Open chains first: they start at vertices with no incoming edge.
    auto walk = [&](int first_edge) {
      std::vector<int> chain{edges[first_edge].first};
      int e = first_edge;
      while (e >= 0) {
        used[e] = 1;
        const int v = edges[e].second;
        if (v == chain.front()) return std::make_pair(chain, true);
        chain.push_back(v);
        e = next_unused(v);
      }
      return std::make_pair(chain, false);
    };
    for (size_t i = 0; i < edges.size(); ++i) {
      if (used[i] || in_degree.count(edges[i].first)) continue;
      mb.open_chains.push_back(walk(static_cast<int>(i)).first);
    }
    for (size_t i = 0; i < edges.size(); ++i) {
      if (used[i]) continue;
      auto [chain, closed] = walk(static_cast<int>(i));
      if (closed) {
        // Start every loop at its smallest vertex id so results do not depend on edge order.
        std::rotate(chain.begin(), std::min_element(chain.begin(), chain.end()), chain.end());
        mb.closed_chains.push_back(std::move(chain));
      } else {
        mb.open_chains.push_back(std::move(chain));
      }
    }
    borders.push_back(std::move(mb));
  }
  return borders;
}

}  // namespace icomp
