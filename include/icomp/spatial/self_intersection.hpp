// Where a triangle mesh passes through itself: every edge that crosses a face it does not touch.
// A closed mesh can be a perfect oriented 2-manifold (what watertight.hpp and manifold-3d check)
// and still pass through itself, e.g. where a deformation folds a surface over its neighbour;
// a slicer then prints the overlap as solid or leaves it out. Two faces that cross generically
// make two such edge crossings (one edge of either through the other, or two edges of one).
#pragma once

#include <Eigen/Core>
#include <Eigen/Geometry>
#include <algorithm>
#include <tuple>
#include <vector>

#include "icomp/spatial/aabb_tree.hpp"

namespace icomp {

struct EdgeFaceCrossing {
  int a = -1, b = -1;          // the edge's vertices, a < b
  int face = -1;               // the face it passes through
  Eigen::Vector3d point = Eigen::Vector3d::Zero();
};

// Every edge of F (once) against every face that shares no vertex with it, the crossing strictly
// inside both: an edge through a face's edge or corner, and faces meeting in a plane, do not
// count (their neighbours do). Sorted by edge, then face. `tree`: TriangleTree(V, F), when the
// caller has it; `region`: when given, only edges whose bounding box meets it are tried (a
// crossing lies on its edge, so none inside the region is missed).
// An edge crossing a face lies in a face whose box overlaps that face's, so only the overlapping
// face pairs are tried, found in one descent of the tree against itself (on FourLeg's 383, 34 ms
// against 83 ms for a segment query per edge, with the same ray test and the same answer).
inline std::vector<EdgeFaceCrossing> edge_face_crossings(const Eigen::MatrixXd& V, const Eigen::MatrixXi& F,
                                                         const TriangleTree& tree,
                                                         const Eigen::AlignedBox3d* region = nullptr) {
  std::vector<EdgeFaceCrossing> out;
  // The edges of face f through face g (its query data).
  auto edges_through = [&](int f, int g, const TriangleQueryData& data) {
    for (int k = 0; k < 3; ++k) {
      const int a = std::min(F(f, k), F(f, (k + 1) % 3)), b = std::max(F(f, k), F(f, (k + 1) % 3));
      if (F(g, 0) == a || F(g, 1) == a || F(g, 2) == a || F(g, 0) == b || F(g, 1) == b || F(g, 2) == b) continue;
      const Eigen::Vector3d p = V.row(a).transpose(), q = V.row(b).transpose();
      if (region && !region->intersects(Eigen::AlignedBox3d(p.cwiseMin(q), p.cwiseMax(q)))) continue;
      double t, u, v;
      if (!ray_triangle_intersection(p, q - p, data.a, data.e1, data.e2, t, u, v) || !(t > 1e-9 && t < 1 - 1e-9)) continue;
      if (ray_hit_barycentric(u, v).minCoeff() <= 1e-9) continue;
      out.push_back({a, b, g, p + t * (q - p)});
    }
  };
  tree.overlapping_face_pairs(
      [&](int f, const TriangleQueryData& data_f, int g, const TriangleQueryData& data_g) {
        edges_through(f, g, data_g);
        edges_through(g, f, data_f);
      },
      region);
  // An edge is found once from each face on it.
  auto key = [](const EdgeFaceCrossing& x) { return std::tie(x.a, x.b, x.face); };
  std::sort(out.begin(), out.end(), [&](const EdgeFaceCrossing& x, const EdgeFaceCrossing& y) { return key(x) < key(y); });
  out.erase(std::unique(out.begin(), out.end(), [&](const EdgeFaceCrossing& x, const EdgeFaceCrossing& y) { return key(x) == key(y); }),
            out.end());
  return out;
}

inline std::vector<EdgeFaceCrossing> edge_face_crossings(const Eigen::MatrixXd& V, const Eigen::MatrixXi& F) {
  return edge_face_crossings(V, F, TriangleTree(V, F));
}

}  // namespace icomp
