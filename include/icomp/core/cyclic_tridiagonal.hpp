// Symmetric cyclic tridiagonal matrices: the Hessian of an energy over a closed chain whose terms
// couple only neighbours (a closed loop's parameters), solved in O(n) instead of a dense O(n³) LDLT.
#pragma once

#include <Eigen/Cholesky>  // ldlt, for n ≤ 2
#include <Eigen/Core>

#include <limits>

namespace icomp {

// A(i, i) = diagonal[i]; A(i, i+1) = A(i+1, i) = off[i], indices mod n (off[n−1] couples n−1 and 0).
// For n ≤ 2 the wrap-around entries land on entries already there and add to them.
struct SymmetricCyclicTridiagonal {
  Eigen::VectorXd diagonal, off;

  explicit SymmetricCyclicTridiagonal(Eigen::Index n = 0)
      : diagonal(Eigen::VectorXd::Zero(n)), off(Eigen::VectorXd::Zero(n)) {}
  Eigen::Index size() const { return diagonal.size(); }

  Eigen::MatrixXd dense() const {
    const Eigen::Index n = size();
    Eigen::MatrixXd A = diagonal.asDiagonal();
    for (Eigen::Index i = 0; i < n; ++i) {
      A(i, (i + 1) % n) += off[i];
      A((i + 1) % n, i) += off[i];
    }
    return A;
  }

  // x with A x = b, for A symmetric positive definite (no pivoting: elimination on an SPD
  // tridiagonal is stable). The wrap-around corners are taken out by Sherman–Morrison with
  // A = T + u uᵀ / γ, γ = −diagonal[0]: T = A + u uᵀ / diagonal[0] stays positive definite.
  // Entries are NaN when the elimination meets a pivot that is not positive (A not definite).
  Eigen::VectorXd solve(const Eigen::VectorXd& b) const {
    const Eigen::Index n = size();
    if (n <= 2) return dense().ldlt().solve(b);
    const double gamma = -diagonal[0];
    Eigen::VectorXd d = diagonal;
    d[0] -= gamma;
    d[n - 1] -= off[n - 1] * off[n - 1] / gamma;
    Eigen::MatrixXd rhs(n, 2);  // b and u, eliminated together
    rhs.col(0) = b;
    rhs.col(1).setZero();
    rhs(0, 1) = gamma;
    rhs(n - 1, 1) = off[n - 1];
    Eigen::VectorXd c(n);  // the upper factor's super-diagonal
    for (Eigen::Index i = 0; i < n; ++i) {
      const double pivot = i == 0 ? d[0] : d[i] - off[i - 1] * c[i - 1];
      if (!(pivot > 0)) return Eigen::VectorXd::Constant(n, std::numeric_limits<double>::quiet_NaN());
      if (i > 0) rhs.row(i) -= off[i - 1] * rhs.row(i - 1);
      rhs.row(i) /= pivot;
      c[i] = i + 1 < n ? off[i] / pivot : 0;
    }
    for (Eigen::Index i = n - 2; i >= 0; --i) rhs.row(i) -= c[i] * rhs.row(i + 1);
    // v = u / γ: x = y − (v·y) / (1 + v·z) z.
    const auto v_dot = [&](int col) { return rhs(0, col) + off[n - 1] / gamma * rhs(n - 1, col); };
    return rhs.col(0) - v_dot(0) / (1 + v_dot(1)) * rhs.col(1);
  }
};

}  // namespace icomp
