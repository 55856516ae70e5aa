// Cotangent edge weights w_ij = ½ (cot α_ij + cot β_ij), the Laplace–Beltrami weights of the ARAP
// energy (Sorkine & Alexa 2007; used by §5.2 and §7). CLAMPED, not intrinsic-Delaunay: corner angles
// are clamped to [min_angle, 180° − min_angle] so slivers give bounded cotangents, and every edge
// weight is floored at a small positive fraction of the mean |w| so the Laplacian stays positive
// definite on each constrained component (negative weights across obtuse pairs become that floor).
#pragma once

#include <Eigen/Core>
#include <algorithm>
#include <cmath>
#include <string>

#include "icomp/core/error.hpp"
#include "icomp/core/mesh.hpp"
#include "icomp/core/topology.hpp"

namespace icomp {

struct CotangentOptions {
  double min_angle_degrees = 1.0;     // corner angles below this (or above 180° minus it) are clamped
  double min_weight_fraction = 1e-3;  // edge weight floor, as a fraction of the mean |w_ij|
};

struct EdgeWeights {
  Eigen::MatrixXi E;  // #E by 2 undirected edges, E(e,0) < E(e,1) (core Topology order)
  Eigen::VectorXd w;  // #E clamped cotangent weights, all > 0
};

// V: #V by 3, F: #F by 3. Fails when F references a missing vertex or the mesh has no edge.
inline Expected<EdgeWeights> cotangent_weights(const Eigen::MatrixXd& V, const Eigen::MatrixXi& F,
                                               const CotangentOptions& options = {}) {
  if (V.cols() != 3 || F.cols() != 3)
    return make_error(ErrorCode::InvalidArgument, "cotangent weights: V and F must have 3 columns");
  for (Eigen::Index f = 0; f < F.rows(); ++f)
    for (int c = 0; c < 3; ++c)
      if (F(f, c) < 0 || F(f, c) >= V.rows())
        return make_error(ErrorCode::InvalidArgument,
                          "cotangent weights: face " + std::to_string(f) + " references vertex " +
                              std::to_string(F(f, c)) + " of " + std::to_string(V.rows()));
  if (!(options.min_angle_degrees > 0 && options.min_angle_degrees < 60) ||
      !(options.min_weight_fraction > 0 && options.min_weight_fraction < 1))
    return make_error(ErrorCode::InvalidArgument,
                      "cotangent weights: min_angle_degrees must be in (0, 60) and min_weight_fraction in (0, 1)");
  const Topology topology = build_topology(F, static_cast<int>(V.rows()));
  if (topology.num_edges() == 0)
    return make_error(ErrorCode::Topology, "cotangent weights: the mesh has no edges");
  const double min_angle = options.min_angle_degrees * M_PI / 180.0;
  EdgeWeights out;
  out.E = topology.E;
  out.w = Eigen::VectorXd::Zero(topology.num_edges());
  for (Eigen::Index f = 0; f < F.rows(); ++f)
    for (int k = 0; k < 3; ++k) {
      const Eigen::Vector3d a = V.row(F(f, k)), b = V.row(F(f, (k + 1) % 3)), c = V.row(F(f, (k + 2) % 3));
      const Eigen::Vector3d ab = b - a, ac = c - a;
      // atan2 of (|cross|, dot) stays accurate for needles and flat corners alike.
      const double angle = std::clamp(std::atan2(ab.cross(ac).norm(), ab.dot(ac)), min_angle, M_PI - min_angle);
      out.w(topology.FE(f, k)) += 0.5 / std::tan(angle);
    }
  const double floor = options.min_weight_fraction * out.w.cwiseAbs().mean();
  for (Eigen::Index e = 0; e < out.w.size(); ++e) out.w(e) = std::max(out.w(e), floor);
  return out;
}

}  // namespace icomp
