// Damped BFGS approximation of the Hessian of the Lagrangian (Powell's damping keeps it positive
// definite although the Lagrangian need not be convex) for interior-point solves of small problems
// whose second derivatives are not supplied (Nocedal & Wright, Procedure 18.2).
#pragma once

#include <Eigen/Core>

namespace icomp {

class DampedBfgs {
 public:
  explicit DampedBfgs(int n) : B_(Eigen::MatrixXd::Identity(n, n)) {}

  const Eigen::MatrixXd& matrix() const { return B_; }

  // step = x_new − x_old; gradient_change = ∇ₓL(x_new, λ_new) − ∇ₓL(x_old, λ_new).
  void update(const Eigen::VectorXd& step, const Eigen::VectorXd& gradient_change) {
    const double ss = step.squaredNorm();
    if (!(ss > 0)) return;
    const double sy = step.dot(gradient_change);
    if (!updated_ && sy > 0) {
      // Shanno–Phua scaling of the initial matrix: the curvature seen along the first step.
      B_ *= gradient_change.squaredNorm() / sy;
    }
    const Eigen::VectorXd Bs = B_ * step;
    const double sBs = step.dot(Bs);
    if (!(sBs > 1e-300)) return;
    // Powell damping: blend y towards Bs until sᵀr >= 0.2 sᵀBs.
    const double theta = sy >= 0.2 * sBs ? 1.0 : 0.8 * sBs / (sBs - sy);
    const Eigen::VectorXd r = theta * gradient_change + (1.0 - theta) * Bs;
    const double sr = step.dot(r);
    if (!(sr > 1e-300)) return;
    B_ += -(Bs * Bs.transpose()) / sBs + (r * r.transpose()) / sr;
    updated_ = true;
  }

 private:
  Eigen::MatrixXd B_;
  bool updated_ = false;
};

}  // namespace icomp
