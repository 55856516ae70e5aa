// The heat map's distortion (Fig. 23): per vertex, how far its one-ring is from a rotated copy of
// its rest shape, relative to the ring's size. Zero for any rigid motion; the ARAP energy's cells,
// each normalized on its own so small cells show as much as large ones.
#pragma once

#include <Eigen/Core>
#include <vector>
#include "icomp/deform/cotangent_weights.hpp"
#include "icomp/deform/rotation_fit.hpp"

namespace icomp {

// Per-vertex ARAP cell energy Σ_j w_ij ‖(x_i − x_j) − R_i (p_i − p_j)‖² with R_i fitted, divided by
// the cell's rest energy Σ_j w_ij ‖p_i − p_j‖²: a dimensionless local distortion for the heat map.
inline Eigen::VectorXd vertex_distortion(const Eigen::MatrixXd& rest, const Eigen::MatrixXd& deformed,
                                         const Eigen::MatrixXi& F) {
  const int nv = static_cast<int>(rest.rows());
  Eigen::VectorXd out = Eigen::VectorXd::Zero(nv);
  auto weights = cotangent_weights(rest, F);
  if (!weights) return out;
  const EdgeWeights& w = *weights;
  std::vector<Eigen::Matrix3d> S(nv, Eigen::Matrix3d::Zero());
  for (Eigen::Index e = 0; e < w.E.rows(); ++e) {
    const int i = w.E(e, 0), j = w.E(e, 1);
    const Eigen::Vector3d p = (rest.row(i) - rest.row(j)).transpose(), x = (deformed.row(i) - deformed.row(j)).transpose();
    // S = Σ w x pᵀ, as in the ARAP local step: its closest rotation takes rest edges onto deformed ones.
    S[i] += w.w(e) * x * p.transpose();
    S[j] += w.w(e) * x * p.transpose();
  }
  std::vector<Eigen::Matrix3d> R(nv);
  for (int i = 0; i < nv; ++i) R[i] = closest_rotation(S[i]);
  Eigen::VectorXd rest_energy = Eigen::VectorXd::Zero(nv);
  for (Eigen::Index e = 0; e < w.E.rows(); ++e) {
    const int i = w.E(e, 0), j = w.E(e, 1);
    const Eigen::Vector3d p = (rest.row(i) - rest.row(j)).transpose(), x = (deformed.row(i) - deformed.row(j)).transpose();
    out(i) += w.w(e) * (x - R[i] * p).squaredNorm();
    out(j) += w.w(e) * (x - R[j] * p).squaredNorm();
    rest_energy(i) += w.w(e) * p.squaredNorm();
    rest_energy(j) += w.w(e) * p.squaredNorm();
  }
  for (int i = 0; i < nv; ++i) out(i) = rest_energy(i) > 0 ? out(i) / rest_energy(i) : 0.0;
  return out;
}

}  // namespace icomp
