// The smallest rotation taking one direction to another.
#pragma once

#include <Eigen/Core>
#include <Eigen/Geometry>  // cross

namespace icomp {

// The rotation by the angle between `from` and `to` about their common normal, so that
// R · from/|from| = to/|to| (for opposite directions, a half turn about some axis normal to both);
// the identity if either is zero.
// Written out (Rodrigues' formula) rather than Eigen's Quaternion::FromTwoVectors, whose
// opposite-direction branch instantiates a 2×3 JacobiSVD: 4 s (clang) to 11 s (g++) of compile
// in every translation unit that reaches it, for a case a cross product settles.
inline Eigen::Matrix3d rotation_between(const Eigen::Vector3d& from, const Eigen::Vector3d& to) {
  const Eigen::Vector3d a = from.normalized(), b = to.normalized();
  const Eigen::Vector3d v = a.cross(b);
  const double c = a.dot(b);
  if (c < -1 + 1e-12) {
    // (Nearly) opposite: the axis a × b is lost to rounding. A half turn about an axis normal to a
    // (a's cross product with the axis after a's largest component: never short) takes a to −a, and the
    // small rotation from −a to b finishes exactly, so R · a = b still holds to rounding.
    Eigen::Index largest;
    a.cwiseAbs().maxCoeff(&largest);
    const Eigen::Vector3d u = a.cross(Eigen::Vector3d::Unit((largest + 1) % 3)).normalized();
    return rotation_between(-a, b) * (2 * u * u.transpose() - Eigen::Matrix3d::Identity());
  }
  Eigen::Matrix3d K;
  K << 0, -v.z(), v.y(), v.z(), 0, -v.x(), -v.y(), v.x(), 0;
  // I + K + K²/(1 + c): exact for unit a, b with |v| = sin θ, c = cos θ; no angle is formed.
  return Eigen::Matrix3d::Identity() + K + K * K / (1 + c);
}

}  // namespace icomp
