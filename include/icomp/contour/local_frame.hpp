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

// Frame of #P by 3 points (uniform samples of a loop work best: the fit then ignores tessellation).
// `side_direction` orients the plane normal (side0_to_side1_direction of the loop); `up` is the axis
// whose projection becomes +y (frame_up_axis); when up is parallel to the normal, fallback_up is used.
inline LocalFrame fit_local_frame(const Eigen::MatrixXd& P, const Eigen::Vector3d& side_direction,
                                  const Eigen::Vector3d& up, const LocalFrameOptions& options = {}) {
  LocalFrame frame;
  if (P.rows() == 0) return frame;
  frame.origin = P.colwise().mean().transpose();
  const Eigen::MatrixXd Q = P.rowwise() - frame.origin.transpose();
  const Eigen::Matrix3d covariance = Q.transpose() * Q;
  Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d> eig(covariance);
  Eigen::Vector3d normal = eig.eigenvectors().col(0);  // smallest eigenvalue: least-squares plane normal
  if (normal.dot(side_direction) < 0) normal = -normal;
  Eigen::Vector3d y = up.normalized();
  if (std::abs(y.dot(normal)) > options.parallel_threshold) y = options.fallback_up.normalized();
  y = y - y.dot(normal) * normal;
  if (y.norm() < 1e-12) {
    // up and fallback both parallel to the normal cannot happen for distinct axes; guard anyway.
    y = normal.unitOrthogonal();
  }
  y.normalize();
  const Eigen::Vector3d x = y.cross(normal);
  frame.rotation.row(0) = x.transpose();
  frame.rotation.row(1) = y.transpose();
  frame.rotation.row(2) = normal.transpose();
  return frame;
}

}  // namespace icomp
