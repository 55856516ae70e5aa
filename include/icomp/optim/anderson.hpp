// Anderson acceleration of a fixed-point iteration (Walker & Ni 2011; its use on ARAP's
// local/global map: Peng, Deng, Zhang, Zhang, "Anderson Acceleration for Geometry Optimization and
// Physics Simulation", SIGGRAPH 2018).
#pragma once

#include <Eigen/Cholesky>
#include <Eigen/Core>
#include <limits>
#include <optional>
#include <vector>

namespace icomp {

// Anderson acceleration (type II) of a fixed-point iteration x → G(x): from the last `window`
// differences of residuals f = G(x) − x and of G(x), the next iterate G(x_k) − ΔG θ with θ the
// least-squares fit of f_k by ΔF. The caller keeps it only when it is better (it may not be).
class AndersonMixer {
 public:
  explicit AndersonMixer(int window) : window_(window) {}
  // Returns nothing on the first call after a restart (only G(x_k) is known then).
  std::optional<Eigen::VectorXd> mix(const Eigen::VectorXd& x, const Eigen::VectorXd& g) {
    const Eigen::VectorXd f = g - x;
    std::optional<Eigen::VectorXd> out;
    if (have_previous_ && window_ > 0) {
      if (static_cast<int>(dF_.size()) == window_) {
        dF_.erase(dF_.begin());
        dG_.erase(dG_.begin());
      }
      dF_.push_back(f - f_previous_);
      dG_.push_back(g - g_previous_);
      const int n = static_cast<int>(dF_.size());
      Eigen::MatrixXd normal(n, n);
      Eigen::VectorXd rhs(n);
      for (int i = 0; i < n; ++i) {
        rhs(i) = dF_[i].dot(f);
        for (int j = 0; j <= i; ++j) normal(i, j) = normal(j, i) = dF_[i].dot(dF_[j]);
      }
      // A relative ridge keeps θ bounded when the residual differences are nearly dependent.
      normal.diagonal().array() += 1e-10 * normal.diagonal().maxCoeff() + std::numeric_limits<double>::min();
      const Eigen::VectorXd theta = normal.ldlt().solve(rhs);
      if (theta.allFinite()) {
        Eigen::VectorXd next = g;
        for (int i = 0; i < n; ++i) next -= theta(i) * dG_[i];
        out = std::move(next);
      }
    }
    f_previous_ = f;
    g_previous_ = g;
    have_previous_ = true;
    return out;
  }
  void restart() {
    dF_.clear();
    dG_.clear();
    have_previous_ = false;
  }

 private:
  int window_;
  bool have_previous_ = false;
  Eigen::VectorXd f_previous_, g_previous_;
  std::vector<Eigen::VectorXd> dF_, dG_;
};

}  // namespace icomp
