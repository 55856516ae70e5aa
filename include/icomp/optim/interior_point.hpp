// Primal-dual interior-point solver for smooth NLPs (optim/nlp.hpp), after Wächter & Biegler 2006
// (the algorithm of IPOPT, which the paper uses for §5.1): slacks for inequalities, log barrier with
// Fiacco–McCormick monotone mu update, fraction-to-the-boundary rule, inertia-corrected KKT
// factorization, filter line search with second-order corrections, and a restoration phase.
#pragma once

#include <Eigen/Core>
#include <Eigen/SparseCore>

#include <algorithm>
#include <cmath>
#include <limits>
#include <memory>
#include <string>
#include <utility>
#include <vector>

#include "icomp/core/error.hpp"
#include "icomp/optim/kkt_factorization.hpp"
#include "icomp/optim/nlp.hpp"
#include "icomp/optim/quasi_newton.hpp"

namespace icomp {

// Exact: the problem's hessian callback. DampedBfgs: a dense quasi-Newton matrix (small problems).
// LimitedMemoryBfgs: the last limited_memory_history pairs in compact form, added to the sparse KKT
// factorization as a low-rank term (large problems; IPOPT's hessian_approximation limited-memory).
enum class HessianApproximation { Exact, DampedBfgs, LimitedMemoryBfgs };
enum class KktSolver { Automatic, Dense, Sparse };
// Monotone: Fiacco–McCormick, mu shrinks once the barrier problem is solved to κ_ε·mu.
// Adaptive: every iteration mu follows the complementarity (LOQO rule, Vanderbei & Shanno 1999),
// never increasing and never far below the optimality error.
enum class BarrierUpdate { Monotone, Adaptive };
enum class SolverStatus { Optimal, IterationLimit, Infeasible, NumericalTrouble };

inline const char* to_string(SolverStatus s) {
  switch (s) {
    case SolverStatus::Optimal: return "optimal";
    case SolverStatus::IterationLimit: return "iteration limit";
    case SolverStatus::Infeasible: return "locally infeasible";
    case SolverStatus::NumericalTrouble: return "numerical trouble";
  }
  return "unknown";
}

// Defaults are IPOPT's (Wächter & Biegler 2006, Table 1) where it has the same parameter.
struct InteriorPointOptions {
  double tolerance = 1e-8;             // scaled KKT error at which the solve is optimal
  double constraint_tolerance = 1e-8;  // max violation of g and x bounds (relative to max(1, |bound|))
  int max_iterations = 3000;
  // Without a hessian callback, Exact means DampedBfgs up to dense_kkt_limit variables and
  // LimitedMemoryBfgs beyond.
  HessianApproximation hessian = HessianApproximation::Exact;
  int limited_memory_history = 6;       // pairs kept by LimitedMemoryBfgs (IPOPT's default)
  KktSolver kkt_solver = KktSolver::Automatic;
  BarrierUpdate barrier_update = BarrierUpdate::Monotone;
  int dense_kkt_limit = 200;            // Automatic uses dense LDLT up to this KKT size
  double mu_initial = 0.1;
  double mu_linear_factor = 0.2;        // κ_μ
  double mu_superlinear_power = 1.5;    // θ_μ
  double barrier_tolerance_factor = 10; // κ_ε: leave a barrier problem when its error ≤ κ_ε·mu
  double tau_min = 0.99;                // fraction-to-the-boundary τ = max(tau_min, 1 − mu)
  double bound_push = 1e-2;             // κ₁: initial distance from a bound, relative
  double bound_fraction = 1e-2;         // κ₂: at most this fraction of the bound interval
  double bound_relax_factor = 1e-8;     // bounds are relaxed by this, relative, before the solve
  double gradient_scaling_max = 100;    // scale f and each g_i so their gradient at x0 is ≤ this; 0 = off
  int max_second_order_corrections = 4;
  int max_restoration_iterations = 200;
};

struct NlpResult {
  SolverStatus status = SolverStatus::NumericalTrouble;
  std::string message;
  Eigen::VectorXd x;                  // num_variables
  Eigen::VectorXd lambda;             // #g, with ∇f + Jᵀλ − z_lower + z_upper = 0 at the optimum
  Eigen::VectorXd z_lower, z_upper;   // num_variables bound multipliers (0 for infinite bounds)
  double objective = 0;
  double constraint_violation = 0;    // max violation of g and x bounds, relative to max(1, |bound|)
  double kkt_error = 0;               // scaled optimality error at x
  int iterations = 0;
  int objective_evaluations = 0;
};

namespace interior_point_detail {

class Solver {
 public:
  Solver(const NlpProblem& p, const InteriorPointOptions& o) : p_(p), o_(o) {}

  NlpResult run(const Eigen::VectorXd& x0) {
    setup();
    if (!initialize(x0)) return finish(SolverStatus::NumericalTrouble, "evaluation failed at the starting point");
    for (iter_ = 0;; ++iter_) {
      if (!evaluate_derivatives()) return finish(SolverStatus::NumericalTrouble, "derivative evaluation failed");
      const double kkt = optimality_error(0.0);
      if (kkt <= o_.tolerance && unscaled_violation() <= o_.constraint_tolerance)
        return finish(SolverStatus::Optimal, "optimal");
      if (iter_ >= o_.max_iterations) return finish(SolverStatus::IterationLimit, "iteration limit reached");
      update_barrier();
      if (!evaluate_hessian()) return finish(SolverStatus::NumericalTrouble, "hessian evaluation failed");
      if (!factor_with_inertia_correction())
        return finish(SolverStatus::NumericalTrouble, "inertia correction failed (KKT matrix singular)");
      compute_search_direction();
      if (!d_.allFinite()) return finish(SolverStatus::NumericalTrouble, "non-finite search direction");
      if (tiny_steps_ >= 2 && mu_ <= o_.tolerance / 10)
        return finish(SolverStatus::NumericalTrouble, "search direction below rounding at the smallest mu");
      Eigen::VectorXd x_old, grad_old;
      Eigen::SparseMatrix<double> J_old;
      const bool quasi_newton = bfgs_ || lbfgs_;
      if (quasi_newton) {
        x_old = w_.head(n_);
        grad_old = grad_;
        J_old = J_;
      }
      SolverStatus failure = SolverStatus::NumericalTrouble;
      if (!line_search() && !restoration(failure)) return finish(failure, message_);
      if (quasi_newton) {
        // ∇ₓL at the old point with the new multipliers.
        Eigen::VectorXd gl_old = grad_old;
        if (m_ > 0) gl_old += J_old.transpose() * y_;
        if (!evaluate_derivatives()) return finish(SolverStatus::NumericalTrouble, "derivative evaluation failed");
        const Eigen::VectorXd step = w_.head(n_) - x_old, gradient_change = lagrangian_gradient_x(y_) - gl_old;
        if (bfgs_) bfgs_->update(step, gradient_change);
        else lbfgs_->update(step, gradient_change);
      }
    }
  }

 private:
  // ---- problem layout: w = (x, s), one slack per inequality row; c(w) = g(x) − g_L (equality
  // rows) or g(x) − s (inequality rows), all scaled.
  void setup() {
    n_ = p_.num_variables;
    m_ = p_.num_constraints();
    slack_of_row_.assign(m_, -1);
    for (int i = 0; i < m_; ++i)
      if (p_.g_lower[i] != p_.g_upper[i]) {
        slack_of_row_[i] = static_cast<int>(slack_rows_.size());
        slack_rows_.push_back(i);
      }
    ns_ = static_cast<int>(slack_rows_.size());
    N_ = n_ + ns_;
    HessianApproximation h = o_.hessian;
    if (h == HessianApproximation::Exact && !p_.hessian)
      h = n_ <= o_.dense_kkt_limit ? HessianApproximation::DampedBfgs : HessianApproximation::LimitedMemoryBfgs;
    if (h == HessianApproximation::DampedBfgs) bfgs_.reset(new DampedBfgs(n_));
    if (h == HessianApproximation::LimitedMemoryBfgs) lbfgs_.reset(new LimitedMemoryBfgs(n_, o_.limited_memory_history));
    const int kkt_size = N_ + m_;
    const bool dense = o_.kkt_solver == KktSolver::Dense ||
                       (o_.kkt_solver == KktSolver::Automatic && kkt_size <= o_.dense_kkt_limit);
    kkt_.reset(new KktFactorization(dense));
  }

  static double relax(double b, double factor, double sign) {
    return std::isfinite(b) ? b + sign * factor * std::max(1.0, std::abs(b)) : b;
  }

  // Pushes v strictly inside [l, u] (IPOPT's bound_push / bound_frac rule).
  double push_inside(double v, double l, double u) const {
    const double k1 = o_.bound_push, k2 = o_.bound_fraction;
    if (std::isfinite(l) && std::isfinite(u)) {
      const double pl = std::min(k1 * std::max(1.0, std::abs(l)), k2 * (u - l));
      const double pu = std::min(k1 * std::max(1.0, std::abs(u)), k2 * (u - l));
      return std::min(std::max(v, l + pl), u - pu);
    }
    if (std::isfinite(l)) return std::max(v, l + k1 * std::max(1.0, std::abs(l)));
    if (std::isfinite(u)) return std::min(v, u - k1 * std::max(1.0, std::abs(u)));
    return v;
  }

  bool initialize(const Eigen::VectorXd& x0) {
    // Scaling from the gradients at the (pushed) starting point.
    lw_.resize(N_);
    uw_.resize(N_);
    for (int i = 0; i < n_; ++i) {
      lw_[i] = p_.x_lower.size() ? p_.x_lower[i] : -INFINITY;
      uw_[i] = p_.x_upper.size() ? p_.x_upper[i] : INFINITY;
    }
    w_.resize(N_);
    for (int i = 0; i < n_; ++i) w_[i] = push_inside(x0[i], lw_[i], uw_[i]);
    const Eigen::VectorXd x = w_.head(n_);
    sf_ = 1.0;
    sg_ = Eigen::VectorXd::Ones(m_);
    if (o_.gradient_scaling_max > 0) {
      Eigen::VectorXd grad(n_);
      if (p_.gradient(x, grad) && grad.allFinite() && n_ > 0) {
        const double gmax = grad.lpNorm<Eigen::Infinity>();
        if (gmax > o_.gradient_scaling_max) sf_ = o_.gradient_scaling_max / gmax;
      }
      Eigen::SparseMatrix<double> J(m_, n_);
      if (m_ > 0 && p_.jacobian(x, J)) {
        Eigen::VectorXd rowmax = Eigen::VectorXd::Zero(m_);
        for (int k = 0; k < J.outerSize(); ++k)
          for (Eigen::SparseMatrix<double>::InnerIterator it(J, k); it; ++it)
            rowmax[it.row()] = std::max(rowmax[it.row()], std::abs(it.value()));
        for (int i = 0; i < m_; ++i)
          if (std::isfinite(rowmax[i]) && rowmax[i] > o_.gradient_scaling_max) sg_[i] = o_.gradient_scaling_max / rowmax[i];
      }
    }
    gl_ = Eigen::VectorXd(m_);
    gu_ = Eigen::VectorXd(m_);
    for (int i = 0; i < m_; ++i) {
      gl_[i] = p_.g_lower[i] * sg_[i];
      gu_[i] = p_.g_upper[i] * sg_[i];
    }
    for (int j = 0; j < ns_; ++j) {
      lw_[n_ + j] = gl_[slack_rows_[j]];
      uw_[n_ + j] = gu_[slack_rows_[j]];
    }
    // The solver works on slightly relaxed bounds so that a start on a bound still has an interior.
    for (int i = 0; i < N_; ++i) {
      lw_[i] = relax(lw_[i], o_.bound_relax_factor, -1.0);
      uw_[i] = relax(uw_[i], o_.bound_relax_factor, +1.0);
    }
    for (int i = 0; i < n_; ++i) w_[i] = push_inside(w_[i], lw_[i], uw_[i]);
    has_l_.assign(N_, false);
    has_u_.assign(N_, false);
    for (int i = 0; i < N_; ++i) {
      has_l_[i] = std::isfinite(lw_[i]);
      has_u_[i] = std::isfinite(uw_[i]);
    }
    if (!evaluate_functions(w_.head(n_), f_, g_)) return false;
    for (int j = 0; j < ns_; ++j) w_[n_ + j] = push_inside(g_[slack_rows_[j]], lw_[n_ + j], uw_[n_ + j]);
    zl_ = Eigen::VectorXd::Zero(N_);
    zu_ = Eigen::VectorXd::Zero(N_);
    for (int i = 0; i < N_; ++i) {
      if (has_l_[i]) zl_[i] = 1.0;
      if (has_u_[i]) zu_[i] = 1.0;
    }
    mu_ = o_.mu_initial;
    tau_ = std::max(o_.tau_min, 1.0 - mu_);
    y_ = Eigen::VectorXd::Zero(m_);
    if (!evaluate_derivatives()) return false;
    least_squares_multipliers();
    const double theta0 = theta(w_, g_);
    theta_max_ = 1e4 * std::max(1.0, theta0);
    theta_min_ = 1e-4 * std::max(1.0, theta0);
    return true;
  }

  // ---- evaluations (scaled)
  bool evaluate_functions(const Eigen::VectorXd& x, double& f, Eigen::VectorXd& g) {
    ++evaluations_;
    if (!p_.objective(x, f) || !std::isfinite(f)) return false;
    f *= sf_;
    g.resize(m_);
    if (m_ > 0) {
      if (!p_.constraints(x, g) || g.size() != m_ || !g.allFinite()) return false;
      g = g.cwiseProduct(sg_);
    }
    return true;
  }

  bool evaluate_derivatives() {
    const Eigen::VectorXd x = w_.head(n_);
    grad_.resize(n_);
    if (!p_.gradient(x, grad_) || grad_.size() != n_ || !grad_.allFinite()) return false;
    grad_ *= sf_;
    if (m_ > 0) {
      J_.resize(m_, n_);
      if (!p_.jacobian(x, J_) || J_.rows() != m_ || J_.cols() != n_) return false;
      J_ = sg_.asDiagonal() * J_;
      for (int k = 0; k < J_.outerSize(); ++k)
        for (Eigen::SparseMatrix<double>::InnerIterator it(J_, k); it; ++it)
          if (!std::isfinite(it.value())) return false;
    } else {
      J_.resize(0, n_);
    }
    return true;
  }

  bool evaluate_hessian() {
    W_.clear();
    if (bfgs_) {
      const Eigen::MatrixXd& B = bfgs_->matrix();
      for (int j = 0; j < n_; ++j)
        for (int i = j; i < n_; ++i) W_.emplace_back(i, j, B(i, j));
      return true;
    }
    if (lbfgs_) {
      // σI here; the rest, −V M⁻¹ Vᵀ, joins in factor() as the term U·C·Uᵀ with U = [V; 0] and
      // C⁻¹ = −M, built once per iteration for every inertia-correction attempt.
      for (int i = 0; i < n_; ++i) W_.emplace_back(i, i, lbfgs_->sigma());
      low_rank_.setZero(N_ + m_, lbfgs_->low_rank().cols());
      low_rank_.topRows(n_) = lbfgs_->low_rank();
      low_rank_core_inverse_ = -lbfgs_->middle();
      return true;
    }
    Eigen::SparseMatrix<double> H(n_, n_);
    if (!p_.hessian(w_.head(n_), sf_, sg_.cwiseProduct(y_), H) || H.rows() != n_ || H.cols() != n_) return false;
    if (p_.hessian_low_rank) {
      Eigen::MatrixXd U;
      if (!p_.hessian_low_rank(w_.head(n_), sf_, sg_.cwiseProduct(y_), U, low_rank_core_inverse_) || U.rows() != n_ ||
          low_rank_core_inverse_.rows() != U.cols() || low_rank_core_inverse_.cols() != U.cols() || !U.allFinite() ||
          !low_rank_core_inverse_.allFinite())
        return false;
      low_rank_.setZero(N_ + m_, U.cols());
      low_rank_.topRows(n_) = U;
    }
    for (int k = 0; k < H.outerSize(); ++k)
      for (Eigen::SparseMatrix<double>::InnerIterator it(H, k); it; ++it) {
        if (!std::isfinite(it.value())) return false;
        if (it.row() >= it.col()) W_.emplace_back(static_cast<int>(it.row()), static_cast<int>(it.col()), it.value());
      }
    return true;
  }

  Eigen::VectorXd residual(const Eigen::VectorXd& w, const Eigen::VectorXd& g) const {
    Eigen::VectorXd c(m_);
    for (int i = 0; i < m_; ++i) c[i] = slack_of_row_[i] < 0 ? g[i] - gl_[i] : g[i] - w[n_ + slack_of_row_[i]];
    return c;
  }
  double theta(const Eigen::VectorXd& w, const Eigen::VectorXd& g) const {
    return m_ > 0 ? residual(w, g).lpNorm<1>() : 0.0;
  }

  // J_wᵀ v for the full Jacobian [J, −(slack columns)].
  Eigen::VectorXd jacobian_transpose_times(const Eigen::VectorXd& v) const {
    Eigen::VectorXd r = Eigen::VectorXd::Zero(N_);
    if (m_ == 0) return r;
    r.head(n_) = J_.transpose() * v;
    for (int j = 0; j < ns_; ++j) r[n_ + j] = -v[slack_rows_[j]];
    return r;
  }
  Eigen::VectorXd jacobian_times(const Eigen::VectorXd& d) const {
    Eigen::VectorXd r = Eigen::VectorXd::Zero(m_);
    if (m_ == 0) return r;
    r = J_ * d.head(n_);
    for (int j = 0; j < ns_; ++j) r[slack_rows_[j]] -= d[n_ + j];
    return r;
  }

  Eigen::VectorXd lagrangian_gradient_x(const Eigen::VectorXd& y) const {
    Eigen::VectorXd r = grad_;
    if (m_ > 0) r += J_.transpose() * y;
    return r;
  }

  // ∇ₓL − z_L + z_U over w.
  Eigen::VectorXd dual_residual() const {
    Eigen::VectorXd r = jacobian_transpose_times(y_);
    r.head(n_) += grad_;
    return r - zl_ + zu_;
  }

  double slack_lower(int i) const { return w_[i] - lw_[i]; }
  double slack_upper(int i) const { return uw_[i] - w_[i]; }

  double optimality_error(double mu) const {
    const double s_max = 100;
    const double zsum = zl_.lpNorm<1>() + zu_.lpNorm<1>();
    int nz = 0;
    for (int i = 0; i < N_; ++i) nz += has_l_[i] + has_u_[i];
    const double sd = std::max(s_max, (y_.lpNorm<1>() + zsum) / std::max(1, m_ + nz)) / s_max;
    const double sc = std::max(s_max, zsum / std::max(1, nz)) / s_max;
    double compl_err = 0;
    for (int i = 0; i < N_; ++i) {
      if (has_l_[i]) compl_err = std::max(compl_err, std::abs(slack_lower(i) * zl_[i] - mu));
      if (has_u_[i]) compl_err = std::max(compl_err, std::abs(slack_upper(i) * zu_[i] - mu));
    }
    const double primal = m_ > 0 ? residual(w_, g_).lpNorm<Eigen::Infinity>() : 0.0;
    return std::max({dual_residual().lpNorm<Eigen::Infinity>() / sd, primal, compl_err / sc});
  }

  // Violation of the original (unrelaxed) bounds, relative to max(1, |bound|) like the relaxation.
  double unscaled_violation() const {
    auto below = [](double v, double l) { return std::isfinite(l) ? (l - v) / std::max(1.0, std::abs(l)) : 0.0; };
    auto above = [](double v, double u) { return std::isfinite(u) ? (v - u) / std::max(1.0, std::abs(u)) : 0.0; };
    double v = 0;
    for (int i = 0; i < m_; ++i) {
      const double gi = g_[i] / sg_[i];
      v = std::max({v, below(gi, p_.g_lower[i]), above(gi, p_.g_upper[i])});
    }
    for (int i = 0; i < n_; ++i) {
      if (p_.x_lower.size()) v = std::max(v, below(w_[i], p_.x_lower[i]));
      if (p_.x_upper.size()) v = std::max(v, above(w_[i], p_.x_upper[i]));
    }
    return v;
  }

  void update_barrier() {
    const double mu_min = o_.tolerance / 10;
    if (o_.barrier_update == BarrierUpdate::Adaptive) {
      double sum = 0, smallest = INFINITY;
      int count = 0;
      for (int i = 0; i < N_; ++i) {
        if (has_l_[i]) { sum += slack_lower(i) * zl_[i]; smallest = std::min(smallest, slack_lower(i) * zl_[i]); ++count; }
        if (has_u_[i]) { sum += slack_upper(i) * zu_[i]; smallest = std::min(smallest, slack_upper(i) * zu_[i]); ++count; }
      }
      const double average = count > 0 ? sum / count : 0.0;
      const double xi = average > 0 ? smallest / average : 1.0;
      const double sigma = 0.1 * std::pow(std::min(0.05 * (1 - xi) / std::max(xi, 1e-300), 2.0), 3);
      const double mu_new = std::min(mu_, std::max({sigma * average, 1e-2 * optimality_error(0.0), mu_min}));
      if (mu_new < mu_ || force_mu_decrease_) {
        mu_ = force_mu_decrease_ ? std::max(mu_min, std::min(mu_new, o_.mu_linear_factor * mu_)) : mu_new;
        force_mu_decrease_ = false;
        tau_ = std::max(o_.tau_min, 1.0 - mu_);
        filter_.clear();
      }
      return;
    }
    while (force_mu_decrease_ || optimality_error(mu_) <= o_.barrier_tolerance_factor * mu_) {
      force_mu_decrease_ = false;
      const double mu_new = std::max(mu_min, std::min(o_.mu_linear_factor * mu_, std::pow(mu_, o_.mu_superlinear_power)));
      if (mu_new >= mu_) break;
      mu_ = mu_new;
      tau_ = std::max(o_.tau_min, 1.0 - mu_);
      filter_.clear();
    }
  }

  // ---- barrier function φ_μ and its gradient. Variables with only one bound get IPOPT's small
  // linear damping term so the barrier cannot push them to infinity.
  double barrier_value(const Eigen::VectorXd& w, double f) const {
    const double kd = 1e-4;
    double phi = f;
    for (int i = 0; i < N_; ++i) {
      if (has_l_[i]) {
        phi -= mu_ * std::log(w[i] - lw_[i]);
        if (!has_u_[i]) phi += kd * mu_ * (w[i] - lw_[i]);
      }
      if (has_u_[i]) {
        phi -= mu_ * std::log(uw_[i] - w[i]);
        if (!has_l_[i]) phi += kd * mu_ * (uw_[i] - w[i]);
      }
    }
    return phi;
  }
  Eigen::VectorXd barrier_gradient() const {
    const double kd = 1e-4;
    Eigen::VectorXd r = Eigen::VectorXd::Zero(N_);
    r.head(n_) = grad_;
    for (int i = 0; i < N_; ++i) {
      if (has_l_[i]) r[i] += -mu_ / slack_lower(i) + (has_u_[i] ? 0.0 : kd * mu_);
      if (has_u_[i]) r[i] += mu_ / slack_upper(i) - (has_l_[i] ? 0.0 : kd * mu_);
    }
    return r;
  }

  // ---- KKT system  [W + Σ + δ_w I, J_wᵀ; J_w, −δ_c I]
  enum class Factored { Correct, WrongInertia, Singular };

  Factored factor(const Eigen::VectorXd& diagonal_w, double delta_w, double delta_c, bool with_hessian) {
    std::vector<Eigen::Triplet<double>> t;
    t.reserve((with_hessian ? W_.size() : 0) + N_ + m_ + J_.nonZeros() + ns_);
    if (with_hessian) t.insert(t.end(), W_.begin(), W_.end());
    for (int i = 0; i < N_; ++i) t.emplace_back(i, i, diagonal_w[i] + delta_w);
    for (int k = 0; k < J_.outerSize(); ++k)
      for (Eigen::SparseMatrix<double>::InnerIterator it(J_, k); it; ++it)
        t.emplace_back(N_ + static_cast<int>(it.row()), static_cast<int>(it.col()), it.value());
    for (int j = 0; j < ns_; ++j) t.emplace_back(N_ + slack_rows_[j], n_ + j, -1.0);
    for (int i = 0; i < m_; ++i) t.emplace_back(N_ + i, N_ + i, -delta_c);
    Eigen::SparseMatrix<double> K(N_ + m_, N_ + m_);
    K.setFromTriplets(t.begin(), t.end());
    bool factored;
    if (with_hessian && low_rank_.cols() > 0) {
      factored = kkt_->factor(K, low_rank_, low_rank_core_inverse_);
    } else {
      factored = kkt_->factor(K);
    }
    if (!factored) return Factored::Singular;
    const Inertia& in = kkt_->inertia();
    if (in.zero > 0) return Factored::Singular;
    return in.positive == N_ && in.negative == m_ ? Factored::Correct : Factored::WrongInertia;
  }

  Eigen::VectorXd sigma() const {
    Eigen::VectorXd s = Eigen::VectorXd::Zero(N_);
    for (int i = 0; i < N_; ++i) {
      if (has_l_[i]) s[i] += zl_[i] / slack_lower(i);
      if (has_u_[i]) s[i] += zu_[i] / slack_upper(i);
    }
    return s;
  }

  // IPOPT's inertia correction (Wächter & Biegler 2006, Algorithm IC): a singular or wrong-inertia
  // matrix first gets the constraint regularization δ_c (rank-deficient Jacobian, or a zero pivot
  // forced by the sparse ordering), then a growing δ_w until W + Σ is positive on the null space of J.
  bool factor_with_inertia_correction() {
    const Eigen::VectorXd s = sigma();
    const double delta_c_bar = 1e-8 * std::pow(mu_, 0.25);
    double delta_c = jacobian_regularized_ ? delta_c_bar : 0.0;
    Factored f = factor(s, 0.0, delta_c, true);
    if (f == Factored::Correct) return true;
    if (delta_c == 0 && m_ > 0) {
      delta_c = delta_c_bar;
      const Factored g = factor(s, 0.0, delta_c, true);
      if (g == Factored::Correct) {
        jacobian_regularized_ = true;
        return true;
      }
      if (f == Factored::Singular) jacobian_regularized_ = true;
      else delta_c = 0.0;
    }
    double delta_w = last_delta_w_ == 0 ? 1e-4 : std::max(1e-20, last_delta_w_ / 3);
    for (;;) {
      f = factor(s, delta_w, delta_c, true);
      if (f == Factored::Correct) {
        last_delta_w_ = delta_w;
        return true;
      }
      if (f == Factored::Singular && delta_c == 0 && m_ > 0) delta_c = delta_c_bar;
      delta_w *= last_delta_w_ == 0 ? 100 : 8;
      if (delta_w > 1e40) return false;
    }
  }

  void compute_search_direction() {
    Eigen::VectorXd rhs(N_ + m_);
    rhs.head(N_) = -(barrier_gradient() + jacobian_transpose_times(y_));
    rhs.tail(m_) = -residual(w_, g_);
    const Eigen::VectorXd sol = kkt_->solve(rhs);
    d_ = sol.head(N_);
    dy_ = sol.tail(m_);
    dual_direction(d_, dzl_, dzu_);
  }

  void dual_direction(const Eigen::VectorXd& d, Eigen::VectorXd& dzl, Eigen::VectorXd& dzu) const {
    dzl = Eigen::VectorXd::Zero(N_);
    dzu = Eigen::VectorXd::Zero(N_);
    for (int i = 0; i < N_; ++i) {
      if (has_l_[i]) dzl[i] = (mu_ - zl_[i] * d[i]) / slack_lower(i) - zl_[i];
      if (has_u_[i]) dzu[i] = (mu_ + zu_[i] * d[i]) / slack_upper(i) - zu_[i];
    }
  }

  double max_primal_step(const Eigen::VectorXd& d) const {
    double a = 1.0;
    for (int i = 0; i < N_; ++i) {
      if (has_l_[i] && d[i] < 0) a = std::min(a, -tau_ * slack_lower(i) / d[i]);
      if (has_u_[i] && d[i] > 0) a = std::min(a, tau_ * slack_upper(i) / d[i]);
    }
    return a;
  }
  double max_dual_step(const Eigen::VectorXd& dzl, const Eigen::VectorXd& dzu) const {
    double a = 1.0;
    for (int i = 0; i < N_; ++i) {
      if (has_l_[i] && dzl[i] < 0) a = std::min(a, -tau_ * zl_[i] / dzl[i]);
      if (has_u_[i] && dzu[i] < 0) a = std::min(a, -tau_ * zu_[i] / dzu[i]);
    }
    return a;
  }

  bool filter_acceptable(double th, double phi) const {
    for (const auto& e : filter_)
      if (th >= e.first && phi >= e.second) return false;
    return true;
  }

  // ---- filter line search (Wächter & Biegler 2006, Algorithm A, steps)
  struct Trial {
    Eigen::VectorXd w, g;
    double f = 0, theta = 0, phi = 0;
  };

  bool evaluate_trial(const Eigen::VectorXd& w, Trial& t) {
    t.w = w;
    for (int i = 0; i < N_; ++i)
      if ((has_l_[i] && !(w[i] > lw_[i])) || (has_u_[i] && !(w[i] < uw_[i]))) return false;
    if (!evaluate_functions(w.head(n_), t.f, t.g)) return false;
    t.theta = theta(w, t.g);
    t.phi = barrier_value(w, t.f);
    return std::isfinite(t.phi);
  }

  // Whether trial t is acceptable from the current point for step length alpha; sets `switching`.
  bool acceptable(const Trial& t, double th, double phi, double slope, double alpha, bool& armijo_step) const {
    const double gamma_theta = 1e-5, gamma_phi = 1e-8, delta = 1.0, s_theta = 1.1, s_phi = 2.3, eta = 1e-4;
    armijo_step = false;
    if (t.theta > theta_max_) return false;
    if (!filter_acceptable(t.theta, t.phi)) return false;
    const bool switching = slope < 0 && alpha * std::pow(-slope, s_phi) > delta * std::pow(th, s_theta);
    if (th <= theta_min_ && switching) {
      armijo_step = true;
      return t.phi <= phi + eta * alpha * slope + 10 * std::numeric_limits<double>::epsilon() * std::abs(phi);
    }
    return t.theta <= (1 - gamma_theta) * th || t.phi <= phi - gamma_phi * th;
  }

  void accept(const Trial& t, const Eigen::VectorXd& dy, const Eigen::VectorXd& dzl, const Eigen::VectorXd& dzu,
              double alpha, double alpha_z, double th, double phi, bool armijo_step) {
    if (!armijo_step) filter_.emplace_back((1 - 1e-5) * th, phi - 1e-8 * th);
    w_ = t.w;
    f_ = t.f;
    g_ = t.g;
    y_ += alpha * dy;
    zl_ += alpha_z * dzl;
    zu_ += alpha_z * dzu;
    // Keep each bound multiplier within a factor κ_Σ = 1e10 of its primal-dual central value.
    for (int i = 0; i < N_; ++i) {
      if (has_l_[i]) zl_[i] = std::max(std::min(zl_[i], 1e10 * mu_ / slack_lower(i)), mu_ / (1e10 * slack_lower(i)));
      if (has_u_[i]) zu_[i] = std::max(std::min(zu_[i], 1e10 * mu_ / slack_upper(i)), mu_ / (1e10 * slack_upper(i)));
    }
  }

  bool line_search() {
    const double th = theta(w_, g_), phi = barrier_value(w_, f_);
    const double slope = barrier_gradient().dot(d_);
    const double alpha_z = max_dual_step(dzl_, dzu_);
    double alpha = max_primal_step(d_);
    // A step below rounding of the iterate: take it and move on to the next barrier problem.
    double rel = 0;
    for (int i = 0; i < N_; ++i) rel = std::max(rel, std::abs(d_[i]) / (1 + std::abs(w_[i])));
    tiny_steps_ = rel < 10 * std::numeric_limits<double>::epsilon() ? tiny_steps_ + 1 : 0;
    if (tiny_steps_ > 0) {
      Trial t;
      if (evaluate_trial(w_ + alpha * d_, t)) {
        accept(t, dy_, dzl_, dzu_, alpha, alpha_z, th, phi, true);
        force_mu_decrease_ = true;
        return true;
      }
    }
    const double gamma_alpha = 0.05, gamma_theta = 1e-5, gamma_phi = 1e-8, delta = 1.0, s_theta = 1.1, s_phi = 2.3;
    double alpha_min = gamma_theta;
    if (slope < 0) {
      alpha_min = std::min(gamma_theta, gamma_phi * th / -slope);
      if (th <= theta_min_) alpha_min = std::min(alpha_min, delta * std::pow(th, s_theta) / std::pow(-slope, s_phi));
    }
    alpha_min *= gamma_alpha;
    Trial t;
    for (int k = 0; alpha >= alpha_min; ++k, alpha *= 0.5) {
      bool armijo_step = false;
      const bool evaluated = evaluate_trial(w_ + alpha * d_, t);
      if (evaluated && acceptable(t, th, phi, slope, alpha, armijo_step)) {
        accept(t, dy_, dzl_, dzu_, alpha, alpha_z, th, phi, armijo_step);
        return true;
      }
      if (k == 0 && evaluated && t.theta >= th && m_ > 0 && second_order_correction(alpha, t, th, phi, slope)) return true;
    }
    return false;
  }

  // Second-order correction against the Maratos effect (Wächter & Biegler 2006, A-5.5 to ):
  // re-solve with the constraint residual of the rejected trial point, while infeasibility drops.
  bool second_order_correction(double alpha, const Trial& first, double th, double phi, double slope) {
    Eigen::VectorXd c_soc = alpha * residual(w_, g_) + residual(first.w, first.g);
    double theta_old = first.theta;
    Trial t;
    for (int p = 0; p < o_.max_second_order_corrections; ++p) {
      Eigen::VectorXd rhs(N_ + m_);
      rhs.head(N_) = -(barrier_gradient() + jacobian_transpose_times(y_));
      rhs.tail(m_) = -c_soc;
      const Eigen::VectorXd sol = kkt_->solve(rhs);
      const Eigen::VectorXd d = sol.head(N_), dy = sol.tail(m_);
      const double a = max_primal_step(d);
      if (!evaluate_trial(w_ + a * d, t)) return false;
      bool armijo_step = false;
      if (acceptable(t, th, phi, slope, alpha, armijo_step)) {
        Eigen::VectorXd dzl, dzu;
        dual_direction(d, dzl, dzu);
        accept(t, dy, dzl, dzu, a, max_dual_step(dzl, dzu), th, phi, armijo_step);
        return true;
      }
      if (t.theta > 0.99 * theta_old) return false;
      theta_old = t.theta;
      c_soc = a * c_soc + residual(t.w, t.g);
    }
    return false;
  }

  // Multipliers minimizing ‖∇f + J_wᵀy − z_L + z_U‖ (kept at 0 when large, as IPOPT does).
  void least_squares_multipliers() {
    if (m_ == 0) return;
    Eigen::VectorXd rhs = Eigen::VectorXd::Zero(N_ + m_);
    rhs.head(n_) = -grad_;
    rhs.head(N_) += zl_ - zu_;
    std::vector<Eigen::Triplet<double>> keep;
    keep.swap(W_);
    const bool ok = factor(Eigen::VectorXd::Ones(N_), 0.0, 0.0, false) == Factored::Correct ||
                    factor(Eigen::VectorXd::Ones(N_), 0.0, 1e-8, false) == Factored::Correct;
    keep.swap(W_);
    if (!ok) return;
    const Eigen::VectorXd y = kkt_->solve(rhs).tail(m_);
    if (y.allFinite() && y.lpNorm<Eigen::Infinity>() <= 1e3) y_ = y;
  }

  // ---- restoration: reduce ½‖c(w)‖² (Gauss–Newton with a log barrier on the bounds and a small
  // proximal term) until the filter accepts the point.
  // Returns false with the reason in `failure` and message_ when it cannot find such a point.
  bool restoration(SolverStatus& failure) {
    const double th0 = theta(w_, g_), phi0 = barrier_value(w_, f_);
    failure = SolverStatus::NumericalTrouble;
    if (th0 <= 1e-2 * o_.constraint_tolerance) {
      message_ = "line search failed at a feasible point (search direction not descent)";
      return false;
    }
    filter_.emplace_back((1 - 1e-5) * th0, phi0 - 1e-8 * th0);
    const Eigen::VectorXd w_ref = w_;
    double mu_r = std::max(mu_, residual(w_, g_).lpNorm<Eigen::Infinity>());
    double best = th0;
    int stall = 0;
    for (int k = 0; k < o_.max_restoration_iterations; ++k) {
      if (!evaluate_derivatives()) break;
      const Eigen::VectorXd c = residual(w_, g_);
      Eigen::VectorXd diag(N_), grad_psi(N_);
      const double zeta = std::sqrt(mu_r);
      for (int i = 0; i < N_; ++i) {
        const double dr = std::min(1.0, 1.0 / std::max(1e-300, std::abs(w_ref[i])));
        diag[i] = zeta * dr * dr;
        grad_psi[i] = zeta * dr * dr * (w_[i] - w_ref[i]);
        if (has_l_[i]) {
          diag[i] += mu_r / (slack_lower(i) * slack_lower(i));
          grad_psi[i] -= mu_r / slack_lower(i);
        }
        if (has_u_[i]) {
          diag[i] += mu_r / (slack_upper(i) * slack_upper(i));
          grad_psi[i] += mu_r / slack_upper(i);
        }
      }
      if (factor(diag, 0.0, 1.0, false) != Factored::Correct) break;
      Eigen::VectorXd rhs(N_ + m_);
      rhs.head(N_) = -grad_psi;
      rhs.tail(m_) = -c;
      const Eigen::VectorXd d = kkt_->solve(rhs).head(N_);
      const double tau_keep = tau_;
      tau_ = 0.99;
      double alpha = max_primal_step(d);
      tau_ = tau_keep;
      auto psi = [&](const Eigen::VectorXd& w, const Eigen::VectorXd& g) {
        double v = 0.5 * residual(w, g).squaredNorm();
        for (int i = 0; i < N_; ++i) {
          const double dr = std::min(1.0, 1.0 / std::max(1e-300, std::abs(w_ref[i])));
          v += 0.5 * zeta * dr * dr * (w[i] - w_ref[i]) * (w[i] - w_ref[i]);
          if (has_l_[i]) v -= mu_r * std::log(w[i] - lw_[i]);
          if (has_u_[i]) v -= mu_r * std::log(uw_[i] - w[i]);
        }
        return v;
      };
      const double psi0 = psi(w_, g_), slope = grad_psi.dot(d) + (jacobian_transpose_times(c)).dot(d);
      Trial t;
      bool moved = false;
      for (; alpha > 1e-12; alpha *= 0.5)
        if (evaluate_trial(w_ + alpha * d, t) && psi(t.w, t.g) <= psi0 + 1e-4 * alpha * std::min(0.0, slope)) {
          moved = true;
          break;
        }
      if (!moved) break;
      w_ = t.w;
      f_ = t.f;
      g_ = t.g;
      if (t.theta <= 0.9 * th0 && filter_acceptable(t.theta, t.phi)) {
        if (!evaluate_derivatives()) break;
        for (int i = 0; i < N_; ++i) {
          if (has_l_[i]) zl_[i] = std::min(1e3, mu_ / slack_lower(i));
          if (has_u_[i]) zu_[i] = std::min(1e3, mu_ / slack_upper(i));
        }
        y_.setZero();
        least_squares_multipliers();
        return true;
      }
      if (t.theta < (1 - 1e-6) * best) {
        best = t.theta;
        stall = 0;
      } else if (++stall >= 20 && mu_r <= 1e-9) {
        break;
      }
      mu_r = std::max(1e-10, 0.2 * mu_r);
    }
    if (theta(w_, g_) > o_.constraint_tolerance) {
      failure = SolverStatus::Infeasible;
      message_ = "restoration phase converged to a point of nonzero infeasibility";
      return false;
    }
    message_ = "restoration phase failed";
    return false;
  }

  NlpResult finish(SolverStatus status, const std::string& message) {
    NlpResult r;
    r.status = status;
    r.message = message;
    r.x = w_.head(n_);
    r.iterations = iter_;
    r.objective_evaluations = evaluations_;
    double f = 0;
    r.objective = p_.objective(r.x, f) ? f : std::numeric_limits<double>::quiet_NaN();
    r.lambda = m_ > 0 ? Eigen::VectorXd(sg_.cwiseProduct(y_) / sf_) : Eigen::VectorXd();
    r.z_lower = zl_.head(n_) / sf_;
    r.z_upper = zu_.head(n_) / sf_;
    if (g_.size() == m_) {
      r.constraint_violation = unscaled_violation();
      if (grad_.size() == n_) r.kkt_error = optimality_error(0.0);
    }
    return r;
  }

  const NlpProblem& p_;
  const InteriorPointOptions& o_;
  int n_ = 0, m_ = 0, ns_ = 0, N_ = 0, iter_ = 0, evaluations_ = 0;
  std::vector<int> slack_of_row_, slack_rows_;
  std::vector<bool> has_l_, has_u_;
  Eigen::VectorXd lw_, uw_, gl_, gu_, sg_;
  double sf_ = 1;
  Eigen::VectorXd w_, y_, zl_, zu_, g_, grad_;
  double f_ = 0;
  Eigen::SparseMatrix<double> J_;
  std::vector<Eigen::Triplet<double>> W_;
  std::unique_ptr<DampedBfgs> bfgs_;
  std::unique_ptr<LimitedMemoryBfgs> lbfgs_;
  // U = [V; 0] of a low-rank term U·C·Uᵀ of the KKT matrix (lbfgs_'s, or the problem's
  // hessian_low_rank), and C⁻¹ (evaluate_hessian).
  Eigen::MatrixXd low_rank_, low_rank_core_inverse_;
  std::unique_ptr<KktFactorization> kkt_;
  Eigen::VectorXd d_, dy_, dzl_, dzu_;
  int tiny_steps_ = 0;
  double mu_ = 0.1, tau_ = 0.99, theta_max_ = 0, theta_min_ = 0, last_delta_w_ = 0;
  bool jacobian_regularized_ = false, force_mu_decrease_ = false;
  std::vector<std::pair<double, double>> filter_;
  std::string message_;
};

}  // namespace interior_point_detail

// Solves the NLP from x0 (num_variables; moved inside the bounds first). Errors only for an invalid
// problem; every solver outcome (optimal or not) is a result with its status and message.
inline Expected<NlpResult> solve_interior_point(const NlpProblem& problem, const Eigen::VectorXd& x0,
                                                const InteriorPointOptions& options = {}) {
  ICOMP_TRY(validate_nlp(problem));
  if (x0.size() != problem.num_variables)
    return make_error(ErrorCode::InvalidArgument, "nlp: x0 has " + std::to_string(x0.size()) + " entries, expected " +
                                                      std::to_string(problem.num_variables));
  if (!x0.allFinite()) return make_error(ErrorCode::InvalidArgument, "nlp: x0 is not finite");
  interior_point_detail::Solver solver(problem, options);
  return solver.run(x0);
}

}  // namespace icomp
