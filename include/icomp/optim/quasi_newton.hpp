// Quasi-Newton approximations of the Hessian of the Lagrangian for interior-point solves whose
// second derivatives are not supplied. Both use Powell's damping, which keeps the approximation
// positive definite although the Lagrangian need not be convex (Nocedal & Wright, Procedure 18.2).
//   DampedBfgs         a dense n×n matrix, for small problems;
//   LimitedMemoryBfgs  the last few pairs in compact form σI − V M⁻¹ Vᵀ, for large sparse ones: the
//                      KKT factorization adds the low-rank part through Sherman–Morrison–Woodbury
//                      (optim/kkt_factorization.hpp), so no dense n×n matrix is ever formed.
#pragma once

#include <Eigen/Core>
#include <Eigen/LU>

#include <algorithm>
#include <deque>

namespace icomp {

namespace quasi_newton_detail {

// Powell's damped gradient change r = θy + (1 − θ)Bs with sᵀr ≥ 0.2 sᵀBs. Returns false when the
// pair carries no usable curvature (s = 0 or Bs numerically zero) and must be skipped.
inline bool damped_gradient_change(const Eigen::VectorXd& step, const Eigen::VectorXd& gradient_change,
                                   const Eigen::VectorXd& Bs, Eigen::VectorXd& r) {
  const double sBs = step.dot(Bs), sy = step.dot(gradient_change);
  if (!(sBs > 1e-300)) return false;
  const double theta = sy >= 0.2 * sBs ? 1.0 : 0.8 * sBs / (sBs - sy);
  r = theta * gradient_change + (1.0 - theta) * Bs;
  return step.dot(r) > 1e-300;
}

}  // namespace quasi_newton_detail

class DampedBfgs {
 public:
  explicit DampedBfgs(int n) : B_(Eigen::MatrixXd::Identity(n, n)) {}

  const Eigen::MatrixXd& matrix() const { return B_; }

  // step = x_new − x_old; gradient_change = ∇ₓL(x_new, λ_new) − ∇ₓL(x_old, λ_new).
  void update(const Eigen::VectorXd& step, const Eigen::VectorXd& gradient_change) {
    if (!(step.squaredNorm() > 0)) return;
    const double sy = step.dot(gradient_change);
    if (!updated_ && sy > 0) {
      // Shanno–Phua scaling of the initial matrix: the curvature seen along the first step.
      B_ *= gradient_change.squaredNorm() / sy;
    }
    const Eigen::VectorXd Bs = B_ * step;
    Eigen::VectorXd r;
    if (!quasi_newton_detail::damped_gradient_change(step, gradient_change, Bs, r)) return;
    B_ += -(Bs * Bs.transpose()) / step.dot(Bs) + (r * r.transpose()) / step.dot(r);
    updated_ = true;
  }

 private:
  Eigen::MatrixXd B_;
  bool updated_ = false;
};

// B = σI − V M⁻¹ Vᵀ with V = [σS  Y] (n × 2k) and M = [σSᵀS  L; Lᵀ  −D] (2k × 2k), built from the
// last k ≤ history pairs (s_i, y_i), oldest first; L is the strictly lower triangle of SᵀY and D its
// diagonal (Byrd, Nocedal & Schnabel 1994, Theorem 2.3). This equals k BFGS updates of σI. σ is the
// Shanno–Phua scaling yᵀy / sᵀy of the newest pair, kept within [1e-8, 1e8] as IPOPT does.
class LimitedMemoryBfgs {
 public:
  LimitedMemoryBfgs(int n, int history) : n_(n), history_(std::max(1, history)), V_(n, 0), M_(0, 0) {}

  int pairs() const { return static_cast<int>(s_.size()); }
  double sigma() const { return sigma_; }
  const Eigen::MatrixXd& low_rank() const { return V_; }  // V, n × 2·pairs()
  const Eigen::MatrixXd& middle() const { return M_; }    // M, 2·pairs() square, symmetric indefinite

  // B·v without forming B.
  Eigen::VectorXd times(const Eigen::VectorXd& v) const {
    Eigen::VectorXd r = sigma_ * v;
    if (pairs() > 0) r -= V_ * M_lu_.solve(V_.transpose() * v);
    return r;
  }

  // B as a dense matrix; for tests and small problems only.
  Eigen::MatrixXd dense() const {
    Eigen::MatrixXd B = sigma_ * Eigen::MatrixXd::Identity(n_, n_);
    if (pairs() > 0) B -= V_ * M_lu_.solve(V_.transpose());
    return B;
  }

  // step = x_new − x_old; gradient_change = ∇ₓL(x_new, λ_new) − ∇ₓL(x_old, λ_new). Powell-damped
  // against the current B, so every stored pair has sᵀy > 0 and B stays positive definite.
  void update(const Eigen::VectorXd& step, const Eigen::VectorXd& gradient_change) {
    if (!(step.squaredNorm() > 0)) return;
    Eigen::VectorXd r;
    if (pairs() == 0) {
      // The first pair sets the scale before it is damped, as DampedBfgs does.
      const double sy = step.dot(gradient_change);
      if (sy > 0) sigma_ = std::min(1e8, std::max(1e-8, gradient_change.squaredNorm() / sy));
    }
    if (!quasi_newton_detail::damped_gradient_change(step, gradient_change, times(step), r)) return;
    s_.push_back(step);
    y_.push_back(r);
    if (pairs() > history_) {
      s_.pop_front();
      y_.pop_front();
    }
    sigma_ = std::min(1e8, std::max(1e-8, r.squaredNorm() / step.dot(r)));
    rebuild();
  }

 private:
  void rebuild() {
    const int k = pairs();
    V_.resize(n_, 2 * k);
    M_.setZero(2 * k, 2 * k);
    for (int i = 0; i < k; ++i) {
      V_.col(i) = sigma_ * s_[i];
      V_.col(k + i) = y_[i];
    }
    for (int i = 0; i < k; ++i)
      for (int j = 0; j < k; ++j) {
        M_(i, j) = sigma_ * s_[i].dot(s_[j]);
        if (i > j) M_(i, k + j) = M_(k + j, i) = s_[i].dot(y_[j]);
      }
    for (int i = 0; i < k; ++i) M_(k + i, k + i) = -s_[i].dot(y_[i]);
    M_lu_.compute(M_);
  }

  int n_, history_;
  std::deque<Eigen::VectorXd> s_, y_;
  double sigma_ = 1.0;
  Eigen::MatrixXd V_, M_;
  Eigen::FullPivLU<Eigen::MatrixXd> M_lu_;
};

}  // namespace icomp
