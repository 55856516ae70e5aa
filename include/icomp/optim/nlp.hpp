// A smooth nonlinear program described by callbacks on plain Eigen types, and a finite-difference
// check of its derivatives. Solved by optim/interior_point.hpp; the §5.1 common loop is one such
// problem (the paper uses IPOPT, whose problem convention this follows).
#pragma once

#include <Eigen/Core>
#include <Eigen/SparseCore>

#include <algorithm>
#include <cmath>
#include <functional>
#include <limits>
#include <string>

#include "icomp/core/error.hpp"

namespace icomp {

// min f(x)  s.t.  g_lower <= g(x) <= g_upper,  x_lower <= x <= x_upper   (±infinity allowed).
// An equality c_E(x) = 0 is a row with g_lower = g_upper = 0; an inequality c_I(x) >= 0 is a row
// with g_lower = 0, g_upper = +infinity. Every callback returns false when it cannot evaluate at x
// (outside its domain); the solver then shortens its step.
struct NlpProblem {
  int num_variables = 0;
  Eigen::VectorXd x_lower, x_upper;  // num_variables each; empty means unbounded
  Eigen::VectorXd g_lower, g_upper;  // one per constraint (#g); empty when there are no constraints

  std::function<bool(const Eigen::VectorXd& x, double& f)> objective;
  std::function<bool(const Eigen::VectorXd& x, Eigen::VectorXd& gradient)> gradient;  // num_variables
  std::function<bool(const Eigen::VectorXd& x, Eigen::VectorXd& g)> constraints;      // #g
  // #g by num_variables. Keep the sparsity pattern the same at every x (store zeros explicitly).
  std::function<bool(const Eigen::VectorXd& x, Eigen::SparseMatrix<double>& jacobian)> jacobian;
  // Hessian of the Lagrangian  sigma·∇²f(x) + Σ_i lambda_i ∇²g_i(x), num_variables squared. Only
  // entries with row >= column are read, so either the lower triangle or the full matrix will do.
  // Leave empty to have the solver build a quasi-Newton approximation.
  std::function<bool(const Eigen::VectorXd& x, double sigma, const Eigen::VectorXd& lambda,
                     Eigen::SparseMatrix<double>& hessian)>
      hessian;
  // Optional, with `hessian`: a further term U·C·Uᵀ of the Hessian (U num_variables by r, C
  // symmetric r by r and given as its inverse, for this sigma and lambda), for a Hessian that is
  // sparse but for a term of low rank (a mean over many blocks): the KKT solves then factor the
  // sparse part alone and add the term by the Woodbury identity.
  std::function<bool(const Eigen::VectorXd& x, double sigma, const Eigen::VectorXd& lambda, Eigen::MatrixXd& U,
                     Eigen::MatrixXd& C_inverse)>
      hessian_low_rank;

  int num_constraints() const { return static_cast<int>(g_lower.size()); }
};

// Checks sizes, bound order and the presence of the callbacks a solve needs; names the offender.
inline Status validate_nlp(const NlpProblem& p) {
  const int n = p.num_variables, m = p.num_constraints();
  if (n <= 0) return make_error(ErrorCode::InvalidArgument, "nlp: num_variables must be positive");
  if ((p.x_lower.size() != 0 && p.x_lower.size() != n) || (p.x_upper.size() != 0 && p.x_upper.size() != n))
    return make_error(ErrorCode::InvalidArgument, "nlp: x_lower/x_upper must be empty or have num_variables entries");
  if (p.g_upper.size() != m)
    return make_error(ErrorCode::InvalidArgument, "nlp: g_lower and g_upper differ in size");
  if (!p.objective || !p.gradient)
    return make_error(ErrorCode::InvalidArgument, "nlp: objective and gradient callbacks are required");
  if (m > 0 && (!p.constraints || !p.jacobian))
    return make_error(ErrorCode::InvalidArgument, "nlp: constraints and jacobian callbacks are required when #g > 0");
  if (p.hessian_low_rank && !p.hessian)
    return make_error(ErrorCode::InvalidArgument, "nlp: hessian_low_rank is a term added to hessian, which is missing");
  for (int i = 0; i < n; ++i) {
    const double l = p.x_lower.size() ? p.x_lower[i] : -INFINITY, u = p.x_upper.size() ? p.x_upper[i] : INFINITY;
    if (std::isnan(l) || std::isnan(u) || l > u)
      return make_error(ErrorCode::InvalidArgument, "nlp: variable " + std::to_string(i) + " has bounds lower > upper");
  }
  for (int i = 0; i < m; ++i)
    if (std::isnan(p.g_lower[i]) || std::isnan(p.g_upper[i]) || p.g_lower[i] > p.g_upper[i])
      return make_error(ErrorCode::InvalidArgument, "nlp: constraint " + std::to_string(i) + " has bounds lower > upper");
  return {};
}

// Largest relative error |analytic − central difference| / max(1, |analytic|) of each derivative
// callback at x; a test oracle for hand-written gradients, Jacobians and Hessians.
struct DerivativeCheck {
  double gradient = 0, jacobian = 0, hessian = 0;
};

inline Expected<DerivativeCheck> check_derivatives(const NlpProblem& p, const Eigen::VectorXd& x,
                                                   const Eigen::VectorXd& lambda, double step = 1e-6) {
  ICOMP_TRY(validate_nlp(p));
  const int n = p.num_variables, m = p.num_constraints();
  auto fail = [](const char* what) { return make_error(ErrorCode::Numerical, std::string("nlp: ") + what + " failed at the check point"); };
  auto rel = [](double a, double b) { return std::abs(a - b) / std::max(1.0, std::abs(a)); };
  DerivativeCheck out;
  Eigen::VectorXd grad(n), g(m);
  Eigen::SparseMatrix<double> J(m, n), H(n, n);
  if (!p.gradient(x, grad)) return fail("gradient");
  if (m > 0 && !p.jacobian(x, J)) return fail("jacobian");
  const Eigen::MatrixXd Jd = Eigen::MatrixXd(J);
  Eigen::MatrixXd Hd;
  if (p.hessian) {
    if (!p.hessian(x, 1.0, lambda, H)) return fail("hessian");
    Hd = Eigen::MatrixXd(H).triangularView<Eigen::Lower>();
    Hd = Hd + Hd.transpose() - Eigen::MatrixXd(Hd.diagonal().asDiagonal());
    if (p.hessian_low_rank) {
      Eigen::MatrixXd U, C_inverse;
      if (!p.hessian_low_rank(x, 1.0, lambda, U, C_inverse) || U.rows() != n || C_inverse.rows() != U.cols())
        return fail("hessian_low_rank");
      Hd += U * C_inverse.inverse() * U.transpose();
    }
  }
  for (int j = 0; j < n; ++j) {
    Eigen::VectorXd xp = x, xm = x;
    xp[j] += step;
    xm[j] -= step;
    double fp, fm;
    if (!p.objective(xp, fp) || !p.objective(xm, fm)) return fail("objective");
    out.gradient = std::max(out.gradient, rel(grad[j], (fp - fm) / (2 * step)));
    if (m > 0) {
      Eigen::VectorXd gp(m), gm(m);
      if (!p.constraints(xp, gp) || !p.constraints(xm, gm)) return fail("constraints");
      for (int i = 0; i < m; ++i) out.jacobian = std::max(out.jacobian, rel(Jd(i, j), (gp[i] - gm[i]) / (2 * step)));
    }
    if (p.hessian) {
      Eigen::VectorXd gradp(n), gradm(n);
      if (!p.gradient(xp, gradp) || !p.gradient(xm, gradm)) return fail("gradient");
      Eigen::VectorXd column = (gradp - gradm) / (2 * step);
      if (m > 0) {
        Eigen::SparseMatrix<double> Jp(m, n), Jm(m, n);
        if (!p.jacobian(xp, Jp) || !p.jacobian(xm, Jm)) return fail("jacobian");
        column += (Eigen::MatrixXd(Jp) - Eigen::MatrixXd(Jm)).transpose() * lambda / (2 * step);
      }
      for (int i = 0; i < n; ++i) out.hessian = std::max(out.hessian, rel(Hd(i, j), column[i]));
    }
  }
  return out;
}

}  // namespace icomp
