// Local relaxation: umbrella smoothing of the vertices near given points. Where a deformation
// leaves a crease (a vertex pushed through its neighbours' faces, a surface turned in over a cap's
// rim), smoothing a few vertices around it undoes the crease while everything farther, and every
// vertex the caller fixes (the loops, so every part still mates), stays exactly where it was.
#pragma once

#include <Eigen/Core>
#include <vector>

#include "icomp/core/topology.hpp"

namespace icomp {

// V (#V by 3) with each vertex within `radius` of one of `points`, unless `fixed` (#V, or empty for
// none) marks it, moved `iterations` times half way towards the mean of its neighbours in
// `topology` (umbrella weights; each step from the positions of the step before).
inline Eigen::MatrixXd relax_near(const Eigen::MatrixXd& V, const Topology& topology, const std::vector<Eigen::Vector3d>& points,
                                  const std::vector<char>& fixed, double radius, int iterations = 10) {
  const int nv = static_cast<int>(V.rows());
  std::vector<char> free(static_cast<size_t>(nv), 0);
  for (int v = 0; v < nv; ++v) {
    if (!fixed.empty() && fixed[static_cast<size_t>(v)]) continue;
    for (const Eigen::Vector3d& p : points) free[static_cast<size_t>(v)] |= (V.row(v).transpose() - p).norm() <= radius;
  }
  Eigen::MatrixXd out = V;
  for (int it = 0; it < iterations; ++it) {
    const Eigen::MatrixXd previous = out;
    for (int v = 0; v < nv; ++v) {
      const int first = topology.vv_start[v], last = topology.vv_start[v + 1];
      if (!free[static_cast<size_t>(v)] || first == last) continue;
      Eigen::RowVector3d mean = Eigen::RowVector3d::Zero();
      for (int i = first; i < last; ++i) mean += previous.row(topology.vv[i]);
      out.row(v) = 0.5 * previous.row(v) + 0.5 * mean / static_cast<double>(last - first);
    }
  }
  return out;
}

}  // namespace icomp
