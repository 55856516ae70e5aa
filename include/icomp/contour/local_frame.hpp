// The local frame a closed loop is compared in (§4 alignment; reused by §5.1 common loops and §6 caps):
// the rigid transform taking the loop's centroid to the origin and its least-squares plane to the
// xy-plane, the plane normal (+z) pointing from side 0 to side 1, in-plane rotation fixed by an "up" axis.
#pragma once

#include <Eigen/Core>
#include <Eigen/Eigenvalues>
#include <cmath>

namespace icomp {

// local = rotation · (world − origin). Rows of `rotation` are the frame's x, y and z (normal) axes.
struct LocalFrame {
  Eigen::Vector3d origin = Eigen::Vector3d::Zero();
  Eigen::Matrix3d rotation = Eigen::Matrix3d::Identity();

  Eigen::Vector3d to_local(const Eigen::Vector3d& p) const { return rotation * (p - origin); }
  Eigen::Vector3d direction_to_local(const Eigen::Vector3d& d) const { return rotation * d; }
  Eigen::Vector3d to_world(const Eigen::Vector3d& q) const { return rotation.transpose() * q + origin; }
  Eigen::Vector3d normal() const { return rotation.row(2).transpose(); }

  // #P by 3 points into the frame.
  Eigen::MatrixXd points_to_local(const Eigen::MatrixXd& P) const {
    return (P.rowwise() - origin.transpose()) * rotation.transpose();
  }
  Eigen::MatrixXd directions_to_local(const Eigen::MatrixXd& D) const { return D * rotation.transpose(); }
};

// How a frame's axes are fixed once the plane is known.
struct LocalFrameOptions {
  // Shared up axis of the aligned meshes: its projection onto the loop plane becomes local +y, so
  // loops of different meshes are compared without an arbitrary spin about their normal.
  Eigen::Vector3d up = Eigen::Vector3d::UnitY();
  // Used instead of `up` when |up · normal| exceeds parallel_threshold (the projection is unstable).
  Eigen::Vector3d fallback_up = Eigen::Vector3d::UnitZ();
  double parallel_threshold = 0.9;
};

// The up axis a whole border should use, chosen once from a representative plane normal so every
// loop of the border uses the same one (switching per loop would spin some loops by 90°).
inline Eigen::Vector3d frame_up_axis(const Eigen::Vector3d& normal, const LocalFrameOptions& options) {
  const Eigen::Vector3d up = options.up.normalized();
  const double n = normal.norm();
  if (n > 0 && std::abs(up.dot(normal / n)) > options.parallel_threshold) return options.fallback_up.normalized();
  return up;
}

// Orientation of a closed polyline whose side 0 lies on its left seen from outside the surface:
// minus its vector area, i.e. a direction from side 0 towards side 1 (zero for a degenerate loop).
inline Eigen::Vector3d side0_to_side1_direction(const Eigen::MatrixXd& P) {
  Eigen::Vector3d area = Eigen::Vector3d::Zero();
  const Eigen::Index n = P.rows();
  if (n == 0) return area;
  const Eigen::Vector3d c = P.colwise().mean().transpose();
  for (Eigen::Index i = 0; i < n; ++i) {
    const Eigen::Vector3d a = P.row(i).transpose() - c, b = P.row((i + 1) % n).transpose() - c;
    area += a.cross(b);
  }
  return -0.5 * area;
}

// A fitted frame with what its derivative needs: the covariance eigen-decomposition and the up axis used.
struct LocalFrameFit {
  LocalFrame frame;
  Eigen::Vector3d eigenvalues = Eigen::Vector3d::Zero();      // ascending
  Eigen::Matrix3d eigenvectors = Eigen::Matrix3d::Identity();  // columns
  Eigen::Vector3d up = Eigen::Vector3d::UnitY();               // the axis actually projected to +y
};

// Frame of #P by 3 points (uniform samples of a loop work best: the fit then ignores tessellation).
// `side_direction` orients the plane normal (side0_to_side1_direction of the loop); `up` is the axis
// whose projection becomes +y (frame_up_axis); when up is parallel to the normal, fallback_up is used.
// The result equals the minimal rotation taking the plane normal to +z followed by the spin about z
// that takes the projected up axis to +y.
inline LocalFrameFit fit_local_frame_with_basis(const Eigen::MatrixXd& P, const Eigen::Vector3d& side_direction,
                                                const Eigen::Vector3d& up, const LocalFrameOptions& options = {}) {
  LocalFrameFit fit;
  LocalFrame& frame = fit.frame;
  if (P.rows() == 0) return fit;
  frame.origin = P.colwise().mean().transpose();
  const Eigen::MatrixXd Q = P.rowwise() - frame.origin.transpose();
  const Eigen::Matrix3d covariance = Q.transpose() * Q;
  Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d> eig(covariance);
  fit.eigenvalues = eig.eigenvalues();
  fit.eigenvectors = eig.eigenvectors();
  Eigen::Vector3d normal = eig.eigenvectors().col(0);  // smallest eigenvalue: least-squares plane normal
  if (normal.dot(side_direction) < 0) normal = -normal;
  fit.up = up.normalized();
  if (std::abs(fit.up.dot(normal)) > options.parallel_threshold) fit.up = options.fallback_up.normalized();
  Eigen::Vector3d y = fit.up - fit.up.dot(normal) * normal;
  if (y.norm() < 1e-12) y = normal.unitOrthogonal();  // up == fallback_up given parallel to the normal
  y.normalize();
  const Eigen::Vector3d x = y.cross(normal);
  frame.rotation.row(0) = x.transpose();
  frame.rotation.row(1) = y.transpose();
  frame.rotation.row(2) = normal.transpose();
  return fit;
}

inline LocalFrame fit_local_frame(const Eigen::MatrixXd& P, const Eigen::Vector3d& side_direction,
                                  const Eigen::Vector3d& up, const LocalFrameOptions& options = {}) {
  return fit_local_frame_with_basis(P, side_direction, up, options).frame;
}

// Back-propagation through the fit: given dE/d(rotation) (3 by 3) and dE/d(origin), the gradient on
// the fitted points (#P by 3), from the origin (the mean) and the plane normal (an eigenvector of
// the covariance, perturbed as Σ_i e_i e_iᵀ dC n / (λ_0 − λ_i)); the up axis is held fixed.
inline Eigen::MatrixXd local_frame_backward(const LocalFrameFit& fit, const Eigen::MatrixXd& P,
                                            const Eigen::Matrix3d& g_rotation, const Eigen::Vector3d& g_origin) {
  const Eigen::Index n = P.rows();
  Eigen::MatrixXd G = Eigen::MatrixXd::Zero(n, 3);
  if (n == 0) return G;
  const Eigen::Matrix3d& R = fit.frame.rotation;
  const Eigen::Vector3d nu = R.row(2).transpose(), yhat = R.row(1).transpose();
  const Eigen::Vector3d gx = g_rotation.row(0).transpose(), gy = g_rotation.row(1).transpose();
  // x = y × ν, y = normalize(w), w = up − (up·ν)ν.
  const Eigen::Vector3d w = fit.up - fit.up.dot(nu) * nu;
  const double wn = w.norm();
  Eigen::Vector3d g_nu = g_rotation.row(2).transpose() + gx.cross(yhat);
  if (wn > 0) {
    const Eigen::Vector3d g_y = gy + nu.cross(gx);
    const Eigen::Vector3d g_w = (g_y - yhat * yhat.dot(g_y)) / wn;
    g_nu += -fit.up * nu.dot(g_w) - fit.up.dot(nu) * g_w;
  }
  const Eigen::MatrixXd Q = P.rowwise() - fit.frame.origin.transpose();
  const double scale = std::max(1e-300, fit.eigenvalues.cwiseAbs().maxCoeff());
  for (int i = 1; i < 3; ++i) {
    const double gap = fit.eigenvalues(0) - fit.eigenvalues(i);
    if (std::abs(gap) < 1e-12 * scale) continue;  // plane normal undefined: no derivative
    const Eigen::Vector3d e = fit.eigenvectors.col(i);
    const double c = g_nu.dot(e) / gap;
    // eᵀ dC ν with C = Σ q qᵀ: Σ_k (e·dq_k)(q_k·ν) + (e·q_k)(ν·dq_k); the mean's share cancels (Σ q_k = 0).
    G += c * ((Q * nu) * e.transpose() + (Q * e) * nu.transpose());
  }
  G.rowwise() += (g_origin / static_cast<double>(n)).transpose();
  return G;
}

}  // namespace icomp
