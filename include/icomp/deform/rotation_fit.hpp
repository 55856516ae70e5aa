// Best rotations: the rotation R maximizing tr(Rᵀ S) for a 3×3 covariance S (the ARAP local step,
// Sorkine & Alexa 2007, §5.2) and the weighted rigid (Procrustes/Kabsch) fit of one point set onto
// another (the per-loop rigid motions of §5.2). Rotations only: reflections are never returned.
#pragma once

#include <Eigen/Core>
#include <Eigen/Geometry>
#include <Eigen/SVD>
#include <Eigen/Eigenvalues>
#include <cmath>

namespace icomp {

// The reference method: R = U diag(1, 1, det(U Vᵀ)) Vᵀ from the SVD S = U Σ Vᵀ. Flipping U's last
// column (the smallest singular value) is the reflection fix.
inline Eigen::Matrix3d closest_rotation_svd(const Eigen::Matrix3d& S) {
  const Eigen::JacobiSVD<Eigen::Matrix3d> svd(S, Eigen::ComputeFullU | Eigen::ComputeFullV);
  Eigen::Matrix3d U = svd.matrixU();
  const Eigen::Matrix3d& V = svd.matrixV();
  if ((U * V.transpose()).determinant() < 0) U.col(2) = -U.col(2);
  return U * V.transpose();
}

// Same result about 3× faster than JacobiSVD (it is the ARAP hot loop). The two largest singular
// directions v1, v2 come from the closed-form eigen-decomposition of SᵀS; u_i = S v_i / σ_i, and the
// rotation is the unique one taking v1 → u1, v2 → u2 (so v1×v2 → u1×u2, which is the reflection fix).
// The closed form loses accuracy in nearly degenerate cases, so one Newton step on the rotation
// manifold polishes the result to machine precision; when σ2 < rank_tolerance·σ1 (the best rotation
// is ill-determined) the SVD is used instead.
inline Eigen::Matrix3d closest_rotation(const Eigen::Matrix3d& S, double rank_tolerance = 1e-3) {
  Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d> eigen;
  eigen.computeDirect(S.transpose() * S);
  const Eigen::Vector3d v1 = eigen.eigenvectors().col(2);  // eigenvalues ascend
  Eigen::Vector3d v2 = eigen.eigenvectors().col(1);
  Eigen::Vector3d u1 = S * v1;
  const double sigma1 = u1.norm();
  if (!(sigma1 > 0)) return Eigen::Matrix3d::Identity();  // S = 0: every rotation is optimal
  u1 /= sigma1;
  v2 -= v2.dot(v1) * v1;
  v2.normalize();
  Eigen::Vector3d u2 = S * v2;
  u2 -= u2.dot(u1) * u1;
  const double sigma2 = u2.norm();
  if (!(sigma2 > rank_tolerance * sigma1)) return closest_rotation_svd(S);
  u2 /= sigma2;
  Eigen::Matrix3d U, V;
  U << u1, u2, u1.cross(u2);
  V << v1, v2, v1.cross(v2);
  Eigen::Matrix3d R = U * V.transpose();
  // Newton step for max tr((R exp[ω])ᵀ S): gradient is the axial vector of M − Mᵀ, M = Rᵀ S;
  // Hessian is tr(M) I − sym(M), positive definite near the optimum. The step is applied as a
  // Cayley rotation (exactly orthogonal, no trigonometry): I + 2/(1+|c|²)([c] + [c]²), c = ω/2.
  const Eigen::Matrix3d M = R.transpose() * S;
  const Eigen::Vector3d g(M(2, 1) - M(1, 2), M(0, 2) - M(2, 0), M(1, 0) - M(0, 1));
  const Eigen::Matrix3d H = M.trace() * Eigen::Matrix3d::Identity() - 0.5 * (M + M.transpose());
  const double det = H.determinant();
  if (!(det > 0)) return R;
  const Eigen::Vector3d c = 0.5 * (H.inverse() * g);
  const double c2 = c.squaredNorm();
  if (!(c2 < 1e-4)) return R;  // far from the optimum: the Newton model does not hold
  Eigen::Matrix3d C;
  C << 0, -c.z(), c.y(), c.z(), 0, -c.x(), -c.y(), c.x(), 0;
  return R * (Eigen::Matrix3d::Identity() + (2 / (1 + c2)) * (C + C * C));
}

// The same rotation found by Newton steps from a nearby guess (ARAP: the previous iteration's
// rotation of the cell), which are several times cheaper than the closed form; it falls back to
// closest_rotation when the guess is far, the Newton model indefinite, or four steps do not settle.
inline Eigen::Matrix3d closest_rotation_near(const Eigen::Matrix3d& S, const Eigen::Matrix3d& guess) {
  Eigen::Matrix3d R = guess;
  for (int step = 0; step < 4; ++step) {
    const Eigen::Matrix3d M = R.transpose() * S;
    const Eigen::Vector3d g(M(2, 1) - M(1, 2), M(0, 2) - M(2, 0), M(1, 0) - M(0, 1));
    const Eigen::Matrix3d H = M.trace() * Eigen::Matrix3d::Identity() - 0.5 * (M + M.transpose());
    // Positive definite (Sylvester): only then is the stationary point Newton aims at the maximum.
    const double minor2 = H(0, 0) * H(1, 1) - H(0, 1) * H(1, 0), det = H.determinant();
    if (!(H(0, 0) > 0 && minor2 > 0 && det > 0)) break;
    const Eigen::Vector3d c = 0.5 * (H.inverse() * g);
    const double c2 = c.squaredNorm();
    if (!(c2 < 1e-2)) break;
    Eigen::Matrix3d C;
    C << 0, -c.z(), c.y(), c.z(), 0, -c.x(), -c.y(), c.x(), 0;
    R = R * (Eigen::Matrix3d::Identity() + (2 / (1 + c2)) * (C + C * C));
    // Quadratic convergence: what this step left is of order c², below rounding; a further step
    // (which most fits took before) would only confirm it.
    if (c2 < 1e-16) return R;
  }
  return closest_rotation(S);
}

struct RigidMotion {
  Eigen::Matrix3d R = Eigen::Matrix3d::Identity();
  Eigen::Vector3d s = Eigen::Vector3d::Zero();
  Eigen::Vector3d apply(const Eigen::Vector3d& x) const { return R * x + s; }
};

// min over rotations R and translations s of Σ_i w_i ‖R from_i + s − to_i‖²; from, to: #P by 3,
// weights: #P (empty = all 1). With fewer than three non-collinear points R is not unique; the
// rotation closest to the identity among the optimal ones is not guaranteed.
inline RigidMotion fit_rigid_motion(const Eigen::MatrixXd& from, const Eigen::MatrixXd& to,
                                    const Eigen::VectorXd& weights = Eigen::VectorXd()) {
  RigidMotion motion;
  const Eigen::Index n = from.rows();
  if (n == 0 || to.rows() != n) return motion;
  double total = 0;
  Eigen::Vector3d from_mean = Eigen::Vector3d::Zero(), to_mean = Eigen::Vector3d::Zero();
  for (Eigen::Index i = 0; i < n; ++i) {
    const double w = weights.size() == n ? weights(i) : 1.0;
    total += w;
    from_mean += w * from.row(i).transpose();
    to_mean += w * to.row(i).transpose();
  }
  if (!(total > 0)) return motion;
  from_mean /= total;
  to_mean /= total;
  Eigen::Matrix3d S = Eigen::Matrix3d::Zero();
  for (Eigen::Index i = 0; i < n; ++i) {
    const double w = weights.size() == n ? weights(i) : 1.0;
    S += w * (to.row(i).transpose() - to_mean) * (from.row(i).transpose() - from_mean).transpose();
  }
  motion.R = closest_rotation_svd(S);
  motion.s = to_mean - motion.R * from_mean;
  return motion;
}

}  // namespace icomp
