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

#include "icomp/core/topology.hpp"
#include "icomp/spatial/aabb_tree.hpp"

namespace icomp {

struct EdgeFaceCrossing {
  int a = -1, b = -1;          // the edge's vertices, a < b
  int face = -1;               // the face it passes through
  Eigen::Vector3d point = Eigen::Vector3d::Zero();
};

// Every edge of F (once) against every face that shares no vertex with it, the crossing strictly
// inside both: an edge through a face's edge or corner, and faces meeting in a plane, do not
// count (their neighbours do). Sorted by edge, then face. `topology`: build_topology(F, #V) and
// `tree`: TriangleTree(V, F), when the caller has them; `region`: when given, only edges whose
// bounding box meets it are tried (a crossing lies on its edge, so none inside the region is missed).
inline std::vector<EdgeFaceCrossing> edge_face_crossings(const Eigen::MatrixXd& V, const Eigen::MatrixXi& F,
                                                         const Topology& topology, const TriangleTree& tree,
                                                         const Eigen::AlignedBox3d* region = nullptr) {
  std::vector<EdgeFaceCrossing> out;
  for (int e = 0; e < topology.num_edges(); ++e) {
    const int a = topology.E(e, 0), b = topology.E(e, 1);
    const Eigen::Vector3d p = V.row(a).transpose(), q = V.row(b).transpose();
    if (region && !region->intersects(Eigen::AlignedBox3d(p.cwiseMin(q), p.cwiseMax(q)))) continue;
    for (const RayHit& h : tree.all_hits(p, q - p, 1.0)) {
      if (!(h.t > 1e-9 && h.t < 1 - 1e-9) || h.barycentric.minCoeff() <= 1e-9) continue;
      const auto touches = [&](int v) { return F(h.face, 0) == v || F(h.face, 1) == v || F(h.face, 2) == v; };
      if (touches(a) || touches(b)) continue;
      out.push_back({a, b, h.face, p + h.t * (q - p)});
    }
  }
  std::sort(out.begin(), out.end(), [](const EdgeFaceCrossing& x, const EdgeFaceCrossing& y) {
    return std::tie(x.a, x.b, x.face) < std::tie(y.a, y.b, y.face);
  });
  return out;
}

inline std::vector<EdgeFaceCrossing> edge_face_crossings(const Eigen::MatrixXd& V, const Eigen::MatrixXi& F) {
  return edge_face_crossings(V, F, build_topology(F, static_cast<int>(V.rows())), TriangleTree(V, F));
}

}  // namespace icomp
