// Interior-point solver: Hock–Schittkowski problems to their published optima, exact and
// quasi-Newton Hessians, dense and sparse KKT factorizations, inertia, termination reasons.
#include <doctest/doctest.h>

#include <Eigen/Eigenvalues>
#include <Eigen/LU>
#include <Eigen/QR>

#include <algorithm>
#include <cmath>
#include <map>
#include <string>
#include <utility>
#include <vector>

#include "icomp/optim/anderson.hpp"
#include "optim_problems/minimal_surface.hpp"
#include "optim_problems/hock_schittkowski.hpp"
#include "icomp/optim/interior_point.hpp"
#include "icomp/optim/kkt_factorization.hpp"
#include "icomp/optim/quasi_newton.hpp"

// A namespace per suite: the suites compile together (tests/CMakeLists.txt), and each has its own helpers.
namespace icomp_tests_optim {
using namespace icomp;

namespace {

// Published optima, from W. Hock, K. Schittkowski, "Test Examples for Nonlinear Programming Codes",
// Lecture Notes in Economics and Mathematical Systems 187, Springer 1981 (problem number → f*, x*).
// Closed forms where the optimum has one; x* is listed where we know it to the digits shown.
struct Optimum {
  double f;
  std::vector<double> x;
  std::vector<double> start = {};  // when not the book's x0 (see HS2)
};
const std::map<int, Optimum>& published_optima() {
  static const std::map<int, Optimum> optima = {
      {1, {0.0, {1, 1}}},
      // HS2 from the book's x0 = (−2, 1) ends, for IPOPT 3.11 as for this solver, at the other KKT
      // point (−1.2210262, 1.5), f = 4.9412293 (checked below); from (2, 2) it reaches the optimum.
      {2, {0.0504261879, {1.224370749, 1.5}, {2, 2}}},
      {3, {0.0, {0, 0}}},
      {4, {8.0 / 3.0, {1, 0}}},
      {5, {-std::sqrt(3.0) / 2 - M_PI / 3, {0.5 - M_PI / 3, -0.5 - M_PI / 3}}},
      {6, {0.0, {1, 1}}},
      {7, {-std::sqrt(3.0), {0, std::sqrt(3.0)}}},
      {9, {-0.5, {-3, -4}}},
      {10, {-1.0, {0, 1}}},
      {11, {-8.498464223, {}}},
      {12, {-30.0, {2, 3}}},
      {14, {9 - 2.875 * std::sqrt(7.0), {0.5 * (std::sqrt(7.0) - 1), 0.25 * (std::sqrt(7.0) + 1)}}},
      {15, {306.5, {0.5, 2}}},
      {21, {-99.96, {2, 0}}},
      {22, {1.0, {1, 1}}},
      {23, {2.0, {1, 1}}},
      {24, {-1.0, {3, std::sqrt(3.0)}}},
      {27, {0.04, {-1, 1, 0}}},
      {28, {0.0, {0.5, -0.5, 0.5}}},
      {29, {-16 * std::sqrt(2.0), {4, 2 * std::sqrt(2.0), 2}}},
      {30, {1.0, {1, 0, 0}}},
      {32, {1.0, {0, 0, 1}}},
      {35, {1.0 / 9.0, {4.0 / 3, 7.0 / 9, 4.0 / 9}}},
      {38, {0.0, {1, 1, 1, 1}}},
      {39, {-1.0, {1, 1, 0, 0}}},
      {40, {-0.25, {std::pow(2.0, -1.0 / 3), std::pow(2.0, -0.5), std::pow(2.0, -11.0 / 12), std::pow(2.0, -0.25)}}},
      {42, {28 - 10 * std::sqrt(2.0), {2, 2, 0.6 * std::sqrt(2.0), 0.8 * std::sqrt(2.0)}}},
      {43, {-44.0, {0, 1, 2, -1}}},
      {48, {0.0, {1, 1, 1, 1, 1}}},
      {51, {0.0, {1, 1, 1, 1, 1}}},
      {52, {1859.0 / 349.0, {-33.0 / 349, 11.0 / 349, 180.0 / 349, -158.0 / 349, 11.0 / 349}}},
      {53, {176.0 / 43.0, {-33.0 / 43, 11.0 / 43, 27.0 / 43, -5.0 / 43, 11.0 / 43}}},
      {65, {0.9535288567, {}}},
      {71, {17.0140173, {1, 4.7429994, 3.8211503, 1.3794082}}},
      {76, {-4.681818181, {3.0 / 11, 23.0 / 11, 0, 6.0 / 11}}},
  };
  return optima;
}

// |f − f*| relative to max(1, |f*|): the brief's 1e-6 criterion (absolute near f* = 0).
double relative_gap(double f, double f_star) { return std::abs(f - f_star) / std::max(1.0, std::abs(f_star)); }

Eigen::VectorXd to_vector(const std::vector<double>& v) {
  return Eigen::Map<const Eigen::VectorXd>(v.data(), static_cast<Eigen::Index>(v.size()));
}

}  // namespace

TEST_CASE("the Hock-Schittkowski set holds 35 problems, each with a published optimum") {
  const auto problems = hock_schittkowski_problems();
  CHECK(problems.size() == 35);
  for (const auto& p : problems) {
    CAPTURE(p.number);
    CHECK(published_optima().count(p.number) == 1);
    CHECK(validate_nlp(p.nlp));
  }
}

TEST_CASE("hand-written HS derivatives match central differences to 1e-6") {
  for (const auto& p : hock_schittkowski_problems()) {
    CAPTURE(p.number);
    // A generic point near x0 (x0 itself is often special, e.g. zero) and generic multipliers.
    Eigen::VectorXd x = p.x0;
    for (Eigen::Index i = 0; i < x.size(); ++i) x[i] += 0.1 + 0.07 * static_cast<double>(i);
    Eigen::VectorXd lambda(p.nlp.num_constraints());
    for (Eigen::Index i = 0; i < lambda.size(); ++i) lambda[i] = 0.5 - 0.3 * static_cast<double>(i);
    const auto check = check_derivatives(p.nlp, x, lambda);
    REQUIRE(check);
    CHECK(check->gradient < 1e-6);
    CHECK(check->jacobian < 1e-6);
    CHECK(check->hessian < 1e-6);
  }
}

TEST_CASE("each published HS optimum is feasible and has the published objective value") {
  for (const auto& p : hock_schittkowski_problems()) {
    const Optimum& opt = published_optima().at(p.number);
    if (opt.x.empty()) continue;
    CAPTURE(p.number);
    const Eigen::VectorXd x = to_vector(opt.x);
    double f = 0;
    REQUIRE(p.nlp.objective(x, f));
    // x* is printed with 7 to 10 digits, so f(x*) matches f* to about that precision.
    CHECK(relative_gap(f, opt.f) < 1e-7);
    if (p.nlp.num_constraints() > 0) {
      Eigen::VectorXd g;
      REQUIRE(p.nlp.constraints(x, g));
      for (Eigen::Index i = 0; i < g.size(); ++i) {
        CHECK(g[i] >= p.nlp.g_lower[i] - 1e-6);
        CHECK(g[i] <= p.nlp.g_upper[i] + 1e-6);
      }
    }
  }
}

TEST_CASE("interior point reaches every published HS optimum to 1e-6 with exact Hessians") {
  struct Config {
    KktSolver solver;
    BarrierUpdate barrier;
    const char* name;
  };
  for (const Config& config : {Config{KktSolver::Dense, BarrierUpdate::Monotone, "dense KKT, monotone mu"},
                               Config{KktSolver::Sparse, BarrierUpdate::Monotone, "sparse KKT, monotone mu"},
                               Config{KktSolver::Dense, BarrierUpdate::Adaptive, "dense KKT, adaptive mu"}}) {
    InteriorPointOptions options;
    options.kkt_solver = config.solver;
    options.barrier_update = config.barrier;
    int passed = 0;
    for (const auto& p : hock_schittkowski_problems()) {
      CAPTURE(p.number);
      CAPTURE(config.name);
      const Optimum& opt = published_optima().at(p.number);
      const auto r = solve_interior_point(p.nlp, opt.start.empty() ? p.x0 : to_vector(opt.start), options);
      REQUIRE(r);
      CAPTURE(r->message);
      CHECK(r->status == SolverStatus::Optimal);
      CHECK(relative_gap(r->objective, published_optima().at(p.number).f) < 1e-6);
      CHECK(r->constraint_violation <= 1e-8);
      passed += r->status == SolverStatus::Optimal && relative_gap(r->objective, published_optima().at(p.number).f) < 1e-6;
    }
    MESSAGE("HS problems at the published optimum (" << std::string(config.name) << "): " << passed);
  }
}

TEST_CASE("HS2 from the book's start stops at the local minimizer IPOPT also reports") {
  const auto problems = hock_schittkowski_problems();
  const auto& p = *std::find_if(problems.begin(), problems.end(), [](const TestProblem& t) { return t.number == 2; });
  const auto r = solve_interior_point(p.nlp, p.x0);
  REQUIRE(r);
  CHECK(r->status == SolverStatus::Optimal);
  CHECK(r->objective == doctest::Approx(4.9412293).epsilon(1e-7));
  CHECK(r->x[0] == doctest::Approx(-1.2210262).epsilon(1e-7));
  // A KKT point on the active bound x₂ = 1.5: ∂f/∂x₁ = 0 there and ∂f/∂x₂ = z_lower ≥ 0.
  Eigen::VectorXd grad;
  REQUIRE(p.nlp.gradient(r->x, grad));
  CHECK(std::abs(grad[0]) < 1e-6);
  CHECK(grad[1] == doctest::Approx(r->z_lower[1]).epsilon(1e-6));
  CHECK(r->z_lower[1] > 0);
}

TEST_CASE("HS071 multipliers match the KKT conditions and IPOPT's reported values") {
  const auto problems = hock_schittkowski_problems();
  const auto& p = *std::find_if(problems.begin(), problems.end(), [](const TestProblem& t) { return t.number == 71; });
  const auto r = solve_interior_point(p.nlp, p.x0);
  REQUIRE(r);
  REQUIRE(r->status == SolverStatus::Optimal);
  const Optimum& opt = published_optima().at(71);
  CHECK((r->x - to_vector(opt.x)).lpNorm<Eigen::Infinity>() < 1e-6);
  // ∇f + Jᵀλ − z_L + z_U = 0 (IPOPT's sign convention).
  Eigen::VectorXd grad;
  Eigen::SparseMatrix<double> J;
  REQUIRE(p.nlp.gradient(r->x, grad));
  REQUIRE(p.nlp.jacobian(r->x, J));
  const Eigen::VectorXd stationarity = grad + J.transpose() * r->lambda - r->z_lower + r->z_upper;
  CHECK(stationarity.lpNorm<Eigen::Infinity>() < 1e-7);
  // IPOPT's hs071 example prints lambda = (-0.552294, 0.161469), z_L[0] = 1.087871.
  CHECK(r->lambda[0] == doctest::Approx(-0.552294).epsilon(1e-5));
  CHECK(r->lambda[1] == doctest::Approx(0.161469).epsilon(1e-5));
  CHECK(r->z_lower[0] == doctest::Approx(1.087871).epsilon(1e-5));
  CHECK(r->z_lower.tail(3).lpNorm<Eigen::Infinity>() < 1e-7);
}

TEST_CASE("damped BFGS reaches the HS optimum without second derivatives") {
  InteriorPointOptions options;
  options.hessian = HessianApproximation::DampedBfgs;
  // Quasi-Newton converges superlinearly, not quadratically: a looser KKT tolerance, same 1e-6 on f.
  options.tolerance = 1e-7;
  int passed = 0, tried = 0;
  for (const auto& p : hock_schittkowski_problems()) {
    if (p.number != 6 && p.number != 12 && p.number != 14 && p.number != 21 && p.number != 28 && p.number != 35 &&
        p.number != 43 && p.number != 48 && p.number != 65 && p.number != 71 && p.number != 76)
      continue;
    CAPTURE(p.number);
    NlpProblem nlp = p.nlp;
    nlp.hessian = nullptr;
    const auto r = solve_interior_point(nlp, p.x0, options);
    REQUIRE(r);
    CAPTURE(r->message);
    CHECK(r->status == SolverStatus::Optimal);
    CHECK(relative_gap(r->objective, published_optima().at(p.number).f) < 1e-6);
    ++tried;
    passed += r->status == SolverStatus::Optimal && relative_gap(r->objective, published_optima().at(p.number).f) < 1e-6;
  }
  MESSAGE("quasi-Newton HS problems at the published optimum: " << passed << " of " << tried);
}

namespace {

// The BFGS recursion B ← B − BssᵀB / sᵀBs + rrᵀ / sᵀr from σI over the given pairs (oldest first):
// the textbook form the compact representation must equal.
Eigen::MatrixXd bfgs_recursion(double sigma, const std::vector<std::pair<Eigen::VectorXd, Eigen::VectorXd>>& pairs, int n) {
  Eigen::MatrixXd B = sigma * Eigen::MatrixXd::Identity(n, n);
  for (const auto& [s, r] : pairs) {
    const Eigen::VectorXd Bs = B * s;
    B += -(Bs * Bs.transpose()) / s.dot(Bs) + (r * r.transpose()) / s.dot(r);
  }
  return B;
}

}  // namespace

TEST_CASE("limited-memory BFGS in compact form equals the BFGS recursion over its last pairs") {
  // Gradient changes from an indefinite matrix, so some pairs have sᵀy < 0 and must be damped.
  const int n = 9, history = 4;
  Eigen::MatrixXd A = Eigen::MatrixXd::Random(n, n);
  A = 0.5 * (A + A.transpose());
  LimitedMemoryBfgs lbfgs(n, history);
  std::vector<std::pair<Eigen::VectorXd, Eigen::VectorXd>> kept;
  double sigma = 1;
  int damped = 0;
  for (int k = 0; k < 11; ++k) {
    CAPTURE(k);
    const Eigen::VectorXd s = Eigen::VectorXd::Random(n), y = A * s;
    // The damped pair, computed independently from the dense recursion's current matrix.
    if (kept.empty() && s.dot(y) > 0) sigma = y.squaredNorm() / s.dot(y);
    const Eigen::VectorXd Bs = bfgs_recursion(sigma, kept, n) * s;
    const double sBs = s.dot(Bs), theta = s.dot(y) >= 0.2 * sBs ? 1.0 : 0.8 * sBs / (sBs - s.dot(y));
    damped += theta < 1;
    const Eigen::VectorXd r = theta * y + (1 - theta) * Bs;
    kept.emplace_back(s, r);
    if (static_cast<int>(kept.size()) > history) kept.erase(kept.begin());
    sigma = r.squaredNorm() / s.dot(r);
    lbfgs.update(s, y);

    REQUIRE(lbfgs.pairs() == static_cast<int>(kept.size()));
    CHECK(lbfgs.sigma() == doctest::Approx(sigma).epsilon(1e-12));
    const Eigen::MatrixXd B = bfgs_recursion(sigma, kept, n);
    CHECK((lbfgs.dense() - B).norm() < 1e-9 * B.norm());
    const Eigen::VectorXd v = Eigen::VectorXd::Random(n);
    CHECK((lbfgs.times(v) - B * v).norm() < 1e-9 * B.norm() * v.norm());
    // Positive definite although A is not, and the secant equation holds for the newest pair.
    CHECK(Eigen::SelfAdjointEigenSolver<Eigen::MatrixXd>(lbfgs.dense()).eigenvalues().minCoeff() > 0);
    CHECK((lbfgs.times(s) - r).norm() < 1e-9 * r.norm());
  }
  CHECK(damped > 0);
}

TEST_CASE("KKT factorization with a low-rank term solves and counts inertia as the assembled matrix does") {
  // A = K0 + U·C·Uᵀ for a sparse saddle-point K0 and a rank-4 term of either sign; checked against
  // the dense assembled A (its eigenvalues, and a residual of its solve).
  const int N = 14, m = 5, r = 4;
  Eigen::MatrixXd H = Eigen::MatrixXd::Zero(N, N);
  for (int i = 0; i < N; ++i) H(i, i) = 1 + 0.3 * i;
  for (int i = 0; i + 1 < N; ++i) H(i + 1, i) = H(i, i + 1) = 0.2;
  Eigen::MatrixXd J = Eigen::MatrixXd::Random(m, N);
  for (int i = 0; i < m; ++i)
    for (int j = 0; j < N; ++j)
      if ((i + j) % 3 != 0) J(i, j) = 0;
  Eigen::MatrixXd K0 = Eigen::MatrixXd::Zero(N + m, N + m);
  K0.topLeftCorner(N, N) = H;
  K0.bottomLeftCorner(m, N) = J;
  K0.topRightCorner(N, m) = J.transpose();
  Eigen::MatrixXd U = Eigen::MatrixXd::Zero(N + m, r);
  U.topRows(N) = Eigen::MatrixXd::Random(N, r);
  struct Case {
    double scale;
    const char* name;
  };
  for (const Case& c : {Case{1.0, "positive term"}, Case{-5.0, "negative term: wrong inertia"}}) {
    Eigen::MatrixXd C = Eigen::MatrixXd::Random(r, r);
    C = c.scale * (C * C.transpose() + Eigen::MatrixXd::Identity(r, r));
    // M-like cores of mixed sign too: flip one direction.
    C.row(0) *= -1;
    C.col(0) *= -1;
    const Eigen::MatrixXd A = K0 + U * C * U.transpose();
    const Eigen::VectorXd ev = Eigen::SelfAdjointEigenSolver<Eigen::MatrixXd>(A).eigenvalues();
    int pos = 0, neg = 0;
    for (Eigen::Index i = 0; i < ev.size(); ++i) (ev[i] > 0 ? pos : neg)++;
    const Eigen::VectorXd b = Eigen::VectorXd::LinSpaced(N + m, -1, 2);
    for (bool dense : {true, false}) {
      CAPTURE(c.name);
      CAPTURE(dense);
      KktFactorization f(dense);
      Eigen::SparseMatrix<double> lower = Eigen::MatrixXd(K0.triangularView<Eigen::Lower>()).sparseView();
      REQUIRE(f.factor(lower, U, C.inverse()));
      CHECK(f.inertia().positive == pos);
      CHECK(f.inertia().negative == neg);
      CHECK(f.inertia().zero == 0);
      CHECK((A * f.solve(b) - b).norm() < 1e-10 * b.norm());
      // Factoring K0 alone again drops the term.
      REQUIRE(f.factor(lower));
      CHECK((K0 * f.solve(b) - b).norm() < 1e-10 * b.norm());
    }
  }
  // A term that cancels a direction of K0 exactly makes A singular, and is reported so.
  Eigen::MatrixXd D = Eigen::MatrixXd::Identity(3, 3);
  Eigen::MatrixXd u = Eigen::MatrixXd::Zero(3, 1);
  u(1, 0) = 1;
  KktFactorization f(true);
  REQUIRE(f.factor(Eigen::MatrixXd(D).sparseView(), u, -Eigen::MatrixXd::Identity(1, 1)));
  CHECK(f.inertia().zero == 1);
  CHECK(f.inertia().positive == 2);
}

TEST_CASE("limited-memory BFGS reaches the published HS optima without second derivatives") {
  InteriorPointOptions options;
  options.hessian = HessianApproximation::LimitedMemoryBfgs;
  options.tolerance = 1e-7;
  for (KktSolver solver : {KktSolver::Dense, KktSolver::Sparse}) {
    options.kkt_solver = solver;
    int passed = 0, total = 0;
    std::string missed;
    for (const auto& p : hock_schittkowski_problems()) {
      CAPTURE(p.number);
      const Optimum& opt = published_optima().at(p.number);
      NlpProblem nlp = p.nlp;
      nlp.hessian = nullptr;
      // From the book's starting points, HS2's (−2, 1) included: the quasi-Newton path from there
      // reaches the optimum (as IPOPT's limited-memory mode does, bench_optim_ipopt), while exact
      // Newton stops at the other KKT point (test above).
      const auto r = solve_interior_point(nlp, p.x0, options);
      REQUIRE(r);
      const bool ok = r->status == SolverStatus::Optimal && relative_gap(r->objective, opt.f) < 1e-6 &&
                      r->constraint_violation <= 1e-8;
      ++total;
      passed += ok;
      if (!ok) missed += " HS" + std::to_string(p.number) + " (" + r->message + ", f = " + std::to_string(r->objective) + ")";
    }
    MESSAGE("L-BFGS, " << std::string(solver == KktSolver::Dense ? "dense" : "sparse") << " KKT: " << passed << " of " << total
                       << " HS problems at the published optimum;" << missed);
    CHECK(passed == total);
  }
}

TEST_CASE("KKT factorization counts the inertia of a saddle-point matrix") {
  // [H Aᵀ; A 0] with H = diag(2, −1, 3) and A = [1 1 0]: inertia checked against the eigenvalues.
  Eigen::MatrixXd K(4, 4);
  K << 2, 0, 0, 1, 0, -1, 0, 1, 0, 0, 3, 0, 1, 1, 0, 0;
  Eigen::SelfAdjointEigenSolver<Eigen::MatrixXd> eig(K);
  int pos = 0, neg = 0;
  for (int i = 0; i < 4; ++i) (eig.eigenvalues()[i] > 0 ? pos : neg)++;
  for (bool dense : {true, false}) {
    CAPTURE(dense);
    KktFactorization f(dense);
    Eigen::SparseMatrix<double> lower = Eigen::MatrixXd(K.triangularView<Eigen::Lower>()).sparseView();
    REQUIRE(f.factor(lower));
    CHECK(f.inertia().positive == pos);
    CHECK(f.inertia().negative == neg);
    CHECK(f.inertia().zero == 0);
    const Eigen::Vector4d b(1, 2, 3, 4);
    CHECK((K * f.solve(b) - b).norm() < 1e-12);
  }
}

TEST_CASE("a nonconvex problem needs inertia correction and still reaches its minimum") {
  // min −x² − y² + 0.1(x⁴ + y⁴) s.t. x + y = 1: the Hessian is indefinite at the start, and the
  // two (symmetric) minima along the line are found by brute force below.
  NlpProblem p;
  p.num_variables = 2;
  p.g_lower = Eigen::VectorXd::Constant(1, 1.0);
  p.g_upper = p.g_lower;
  p.objective = [](const Eigen::VectorXd& x, double& f) {
    f = -x.squaredNorm() + 0.1 * x.array().pow(4).sum();
    return true;
  };
  p.gradient = [](const Eigen::VectorXd& x, Eigen::VectorXd& g) {
    g = -2 * x + 0.4 * x.array().pow(3).matrix();
    return true;
  };
  p.constraints = [](const Eigen::VectorXd& x, Eigen::VectorXd& g) {
    g = Eigen::VectorXd::Constant(1, x.sum());
    return true;
  };
  p.jacobian = [](const Eigen::VectorXd&, Eigen::SparseMatrix<double>& J) {
    J = Eigen::MatrixXd::Ones(1, 2).sparseView();
    return true;
  };
  p.hessian = [](const Eigen::VectorXd& x, double s, const Eigen::VectorXd&, Eigen::SparseMatrix<double>& H) {
    Eigen::MatrixXd D = (s * (-2 + 1.2 * x.array().square())).matrix().asDiagonal();
    H = D.sparseView();
    return true;
  };
  const auto r = solve_interior_point(p, Eigen::Vector2d(0.6, 0.4));
  REQUIRE(r);
  CHECK(r->status == SolverStatus::Optimal);
  // Brute force over the line x + y = 1 (x = 0.5 + u, y = 0.5 − u), step 1e-5.
  double best = INFINITY;
  for (double u = -5; u <= 5; u += 1e-5) {
    const double a = 0.5 + u, b = 0.5 - u;
    best = std::min(best, -(a * a + b * b) + 0.1 * (a * a * a * a + b * b * b * b));
  }
  CHECK(r->objective == doctest::Approx(best).epsilon(1e-8));
  CHECK(std::abs(r->x.sum() - 1) < 1e-9);
}

TEST_CASE("solver reports local infeasibility, iteration limits and invalid problems") {
  // x² + 1 <= 0 has no solution.
  NlpProblem p;
  p.num_variables = 1;
  p.g_lower = Eigen::VectorXd::Constant(1, -INFINITY);
  p.g_upper = Eigen::VectorXd::Zero(1);
  p.objective = [](const Eigen::VectorXd& x, double& f) { f = x[0]; return true; };
  p.gradient = [](const Eigen::VectorXd&, Eigen::VectorXd& g) { g = Eigen::VectorXd::Ones(1); return true; };
  p.constraints = [](const Eigen::VectorXd& x, Eigen::VectorXd& g) { g = Eigen::VectorXd::Constant(1, x[0] * x[0] + 1); return true; };
  p.jacobian = [](const Eigen::VectorXd& x, Eigen::SparseMatrix<double>& J) {
    J.resize(1, 1);
    J.insert(0, 0) = 2 * x[0];
    return true;
  };
  p.hessian = [](const Eigen::VectorXd&, double, const Eigen::VectorXd& l, Eigen::SparseMatrix<double>& H) {
    H.resize(1, 1);
    H.insert(0, 0) = 2 * l[0];
    return true;
  };
  const auto infeasible = solve_interior_point(p, Eigen::VectorXd::Constant(1, 3.0));
  REQUIRE(infeasible);
  CHECK(infeasible->status == SolverStatus::Infeasible);
  CHECK(std::abs(infeasible->x[0]) < 1e-3);

  const auto problems = hock_schittkowski_problems();
  InteriorPointOptions few;
  few.max_iterations = 2;
  const auto limited = solve_interior_point(problems[0].nlp, problems[0].x0, few);
  REQUIRE(limited);
  CHECK(limited->status == SolverStatus::IterationLimit);
  CHECK(limited->iterations == 2);

  NlpProblem bad = problems[0].nlp;
  bad.x_lower[0] = 3;
  bad.x_upper[0] = 2;
  const auto invalid = solve_interior_point(bad, problems[0].x0);
  REQUIRE_FALSE(invalid);
  CHECK(invalid.error().message.find("variable 0") != std::string::npos);
  const auto wrong_size = solve_interior_point(problems[0].nlp, Eigen::VectorXd::Zero(5));
  REQUIRE_FALSE(wrong_size);
  CHECK(wrong_size.error().code == ErrorCode::InvalidArgument);
}

TEST_CASE("Anderson acceleration solves a slow linear fixed point far sooner than plain iteration") {
  // x → A x + b with A symmetric, eigenvalues spread over [0, 0.99]: plain iteration contracts the
  // slowest mode by 0.99 per step (about 1,800 steps to 1e-8). The fixed point is (I − A)⁻¹ b.
  const int n = 12;
  Eigen::MatrixXd Q = Eigen::MatrixXd::Random(n, n);
  Q = Eigen::HouseholderQR<Eigen::MatrixXd>(Q).householderQ();
  Eigen::VectorXd lambda(n);
  for (int i = 0; i < n; ++i) lambda(i) = 0.99 * i / (n - 1);
  const Eigen::MatrixXd A = Q * lambda.asDiagonal() * Q.transpose();
  const Eigen::VectorXd b = Eigen::VectorXd::LinSpaced(n, -1, 1);
  const Eigen::VectorXd fixed = (Eigen::MatrixXd::Identity(n, n) - A).lu().solve(b);
  auto steps_to = [&](int window) {
    AndersonMixer mixer(window);
    Eigen::VectorXd x = Eigen::VectorXd::Zero(n);
    for (int k = 1; k <= 5000; ++k) {
      const Eigen::VectorXd g = A * x + b;
      const auto mixed = mixer.mix(x, g);
      x = mixed ? *mixed : g;
      if ((x - fixed).norm() < 1e-8 * fixed.norm()) return k;
    }
    return 5001;
  };
  const int plain = steps_to(0), accelerated = steps_to(5), full = steps_to(n);
  MESSAGE("steps to 1e-8: plain " << plain << ", window 5 " << accelerated << ", window " << n << " " << full);
  CHECK(plain > 1000);
  CHECK(accelerated < plain / 10);
  // On a linear map a window as large as the space is GMRES: exact after about n + 1 steps.
  CHECK(full <= n + 3);
}

TEST_CASE("limited-memory BFGS solves a 2,025-variable sparse problem to the exact-Hessian optimum") {
  // A soap film over an obstacle with prescribed volume (convex, so one optimum): a dense
  // quasi-Newton matrix would put 2,025² entries into the KKT factorization; the limited-memory one
  // adds 12 columns to the sparse one. Its result must match the solve with exact second derivatives.
  const ScalableProblem problem = minimal_surface_problem(45);
  const int n = problem.nlp.num_variables;
  REQUIRE(n == 2025);
  const auto check = check_derivatives(problem.nlp, problem.x0 + Eigen::VectorXd::LinSpaced(n, 0, 0.3),
                                       Eigen::VectorXd::Ones(1));
  REQUIRE(check);
  CHECK(check->gradient < 1e-6);
  CHECK(check->jacobian < 1e-6);
  CHECK(check->hessian < 1e-6);

  const auto exact = solve_interior_point(problem.nlp, problem.x0);
  REQUIRE(exact);
  REQUIRE(exact->status == SolverStatus::Optimal);
  NlpProblem without_hessian = problem.nlp;
  without_hessian.hessian = nullptr;
  const auto quasi = solve_interior_point(without_hessian, problem.x0);  // L-BFGS at this size by default
  REQUIRE(quasi);
  CAPTURE(quasi->message);
  MESSAGE("minimal surface, 2025 variables: exact Hessian " << exact->iterations << " iterations, f = "
                                                            << exact->objective << "; L-BFGS " << quasi->iterations
                                                            << " iterations, f = " << quasi->objective);
  CHECK(quasi->status == SolverStatus::Optimal);
  CHECK(relative_gap(quasi->objective, exact->objective) < 1e-6);
  CHECK((quasi->x - exact->x).lpNorm<Eigen::Infinity>() < 1e-4);
  CHECK(quasi->constraint_violation <= 1e-8);
  // Both constraint kinds bind: the film rests on the obstacle over a patch, and the volume
  // constraint carries a multiplier.
  const int on_obstacle = static_cast<int>(((exact->x - problem.nlp.x_lower).array() < 1e-6).count());
  CHECK(on_obstacle > 100);
  CHECK(((quasi->x - problem.nlp.x_lower).array() < 1e-6).count() == on_obstacle);
  CHECK(std::abs(exact->lambda[0]) > 1e-2);
  CHECK(quasi->lambda[0] == doctest::Approx(exact->lambda[0]).epsilon(1e-4));
}

}  // namespace icomp_tests_optim
