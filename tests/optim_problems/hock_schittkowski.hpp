// Problems from W. Hock, K. Schittkowski, "Test Examples for Nonlinear Programming Codes", Lecture
// Notes in Economics and Mathematical Systems 187, Springer 1981 — definitions, starting points and
// exact Hessians of the Lagrangian, for validating and benchmarking optim/interior_point.hpp.
#pragma once

#include <Eigen/Core>
#include <Eigen/SparseCore>

#include <cmath>
#include <functional>
#include <initializer_list>
#include <string>
#include <utility>
#include <vector>

#include "icomp/optim/nlp.hpp"

namespace icomp {

struct TestProblem {
  int number = 0;      // Hock–Schittkowski problem number
  NlpProblem nlp;      // with the exact Hessian callback
  Eigen::VectorXd x0;  // the book's starting point
};

namespace hock_schittkowski_detail {

using Vec = Eigen::VectorXd;
using Mat = Eigen::MatrixXd;

inline Vec vec(std::initializer_list<double> v) {
  Vec r(static_cast<Eigen::Index>(v.size()));
  Eigen::Index i = 0;
  for (double d : v) r[i++] = d;
  return r;
}
// Row-major rows × cols matrix.
inline Mat mat(int rows, int cols, std::initializer_list<double> v) {
  Mat r(rows, cols);
  auto it = v.begin();
  for (int i = 0; i < rows; ++i)
    for (int j = 0; j < cols; ++j) r(i, j) = *it++;
  return r;
}

// Dense derivatives: the Jacobian (#g by n) and the full symmetric Hessian of the Lagrangian.
struct Dense {
  int number;
  Vec x0, x_lower, x_upper, g_lower, g_upper;
  std::function<double(const Vec&)> f;
  std::function<Vec(const Vec&)> gradient;
  std::function<Vec(const Vec&)> g;
  std::function<Mat(const Vec&)> jacobian;
  std::function<Mat(const Vec&, double, const Vec&)> hessian;
};

// Sparse callbacks that store every entry (dense pattern, constant across x).
inline TestProblem to_test_problem(Dense d) {
  TestProblem t;
  t.number = d.number;
  t.x0 = d.x0;
  NlpProblem& p = t.nlp;
  const int n = static_cast<int>(d.x0.size());
  p.num_variables = n;
  p.x_lower = d.x_lower.size() ? d.x_lower : Vec::Constant(n, -INFINITY);
  p.x_upper = d.x_upper.size() ? d.x_upper : Vec::Constant(n, INFINITY);
  p.g_lower = d.g_lower;
  p.g_upper = d.g_upper;
  auto f = d.f;
  auto grad = d.gradient;
  auto g = d.g;
  auto jac = d.jacobian;
  auto hess = d.hessian;
  p.objective = [f](const Vec& x, double& v) { v = f(x); return std::isfinite(v); };
  p.gradient = [grad](const Vec& x, Vec& v) { v = grad(x); return true; };
  if (d.g_lower.size() > 0) {
    p.constraints = [g](const Vec& x, Vec& v) { v = g(x); return true; };
    p.jacobian = [jac](const Vec& x, Eigen::SparseMatrix<double>& J) {
      const Mat D = jac(x);
      std::vector<Eigen::Triplet<double>> t;
      for (int i = 0; i < D.rows(); ++i)
        for (int j = 0; j < D.cols(); ++j) t.emplace_back(i, j, D(i, j));
      J.resize(D.rows(), D.cols());
      J.setFromTriplets(t.begin(), t.end());
      return true;
    };
  }
  p.hessian = [hess, n](const Vec& x, double sigma, const Vec& lambda, Eigen::SparseMatrix<double>& H) {
    const Mat D = hess(x, sigma, lambda);
    std::vector<Eigen::Triplet<double>> t;
    for (int j = 0; j < n; ++j)
      for (int i = j; i < n; ++i) t.emplace_back(i, j, D(i, j));
    H.resize(n, n);
    H.setFromTriplets(t.begin(), t.end());
    return true;
  };
  return t;
}

constexpr double inf = INFINITY;

// Rosenbrock's function 100(x₂ − x₁²)² + (1 − x₁)² (HS1, HS2, HS15).
inline double rosenbrock(const Vec& x) { return 100 * std::pow(x[1] - x[0] * x[0], 2) + std::pow(1 - x[0], 2); }
inline Vec rosenbrock_gradient(const Vec& x) {
  return vec({-400 * x[0] * (x[1] - x[0] * x[0]) - 2 * (1 - x[0]), 200 * (x[1] - x[0] * x[0])});
}
inline Mat rosenbrock_hessian(const Vec& x) {
  return mat(2, 2, {1200 * x[0] * x[0] - 400 * x[1] + 2, -400 * x[0], -400 * x[0], 200});
}

inline std::vector<Dense> definitions() {
  std::vector<Dense> p;
  const double s3 = std::sqrt(3.0), pi = 3.14159265358979323846;

  p.push_back({1, vec({-2, 1}), vec({-inf, -1.5}), vec({inf, inf}), Vec(), Vec(), rosenbrock, rosenbrock_gradient,
               nullptr, nullptr, [](const Vec& x, double s, const Vec&) -> Mat { return s * rosenbrock_hessian(x); }});
  p.push_back({2, vec({-2, 1}), vec({-inf, 1.5}), vec({inf, inf}), Vec(), Vec(), rosenbrock, rosenbrock_gradient,
               nullptr, nullptr, [](const Vec& x, double s, const Vec&) -> Mat { return s * rosenbrock_hessian(x); }});
  p.push_back({3, vec({10, 1}), vec({-inf, 0}), vec({inf, inf}), Vec(), Vec(),
               [](const Vec& x) { return x[1] + 1e-5 * std::pow(x[1] - x[0], 2); },
               [](const Vec& x) { return vec({-2e-5 * (x[1] - x[0]), 1 + 2e-5 * (x[1] - x[0])}); }, nullptr, nullptr,
               [](const Vec&, double s, const Vec&) -> Mat { return s * mat(2, 2, {2e-5, -2e-5, -2e-5, 2e-5}); }});
  p.push_back({4, vec({1.125, 0.125}), vec({1, 0}), vec({inf, inf}), Vec(), Vec(),
               [](const Vec& x) { return std::pow(x[0] + 1, 3) / 3 + x[1]; },
               [](const Vec& x) { return vec({std::pow(x[0] + 1, 2), 1}); }, nullptr, nullptr,
               [](const Vec& x, double s, const Vec&) -> Mat { return s * mat(2, 2, {2 * (x[0] + 1), 0, 0, 0}); }});
  p.push_back({5, vec({0, 0}), vec({-1.5, -3}), vec({4, 3}), Vec(), Vec(),
               [](const Vec& x) { return std::sin(x[0] + x[1]) + std::pow(x[0] - x[1], 2) - 1.5 * x[0] + 2.5 * x[1] + 1; },
               [](const Vec& x) {
                 const double c = std::cos(x[0] + x[1]);
                 return vec({c + 2 * (x[0] - x[1]) - 1.5, c - 2 * (x[0] - x[1]) + 2.5});
               },
               nullptr, nullptr,
               [](const Vec& x, double s, const Vec&) -> Mat {
                 const double sn = std::sin(x[0] + x[1]);
                 return s * mat(2, 2, {-sn + 2, -sn - 2, -sn - 2, -sn + 2});
               }});
  p.push_back({6, vec({-1.2, 1}), Vec(), Vec(), vec({0}), vec({0}), [](const Vec& x) { return std::pow(1 - x[0], 2); },
               [](const Vec& x) { return vec({-2 * (1 - x[0]), 0}); },
               [](const Vec& x) { return vec({10 * (x[1] - x[0] * x[0])}); },
               [](const Vec& x) { return mat(1, 2, {-20 * x[0], 10}); },
               [](const Vec&, double s, const Vec& l) -> Mat { return mat(2, 2, {2 * s - 20 * l[0], 0, 0, 0}); }});
  p.push_back({7, vec({2, 2}), Vec(), Vec(), vec({0}), vec({0}),
               [](const Vec& x) { return std::log(1 + x[0] * x[0]) - x[1]; },
               [](const Vec& x) { return vec({2 * x[0] / (1 + x[0] * x[0]), -1}); },
               [](const Vec& x) { return vec({std::pow(1 + x[0] * x[0], 2) + x[1] * x[1] - 4}); },
               [](const Vec& x) { return mat(1, 2, {4 * x[0] * (1 + x[0] * x[0]), 2 * x[1]}); },
               [](const Vec& x, double s, const Vec& l) -> Mat {
                 const double q = 1 + x[0] * x[0];
                 return mat(2, 2, {s * (2 - 2 * x[0] * x[0]) / (q * q) + l[0] * (4 + 12 * x[0] * x[0]), 0, 0, 2 * l[0]});
               }});
  p.push_back({9, vec({0, 0}), Vec(), Vec(), vec({0}), vec({0}),
               [pi](const Vec& x) { return std::sin(pi * x[0] / 12) * std::cos(pi * x[1] / 16); },
               [pi](const Vec& x) {
                 const double a = pi * x[0] / 12, b = pi * x[1] / 16;
                 return vec({pi / 12 * std::cos(a) * std::cos(b), -pi / 16 * std::sin(a) * std::sin(b)});
               },
               [](const Vec& x) { return vec({4 * x[0] - 3 * x[1]}); }, [](const Vec&) { return mat(1, 2, {4, -3}); },
               [pi](const Vec& x, double s, const Vec&) -> Mat {
                 const double a = pi * x[0] / 12, b = pi * x[1] / 16, ka = pi / 12, kb = pi / 16;
                 const double h01 = -ka * kb * std::cos(a) * std::sin(b);
                 return s * mat(2, 2, {-ka * ka * std::sin(a) * std::cos(b), h01, h01, -kb * kb * std::sin(a) * std::cos(b)});
               }});
  p.push_back({10, vec({-10, 10}), Vec(), Vec(), vec({0}), vec({inf}), [](const Vec& x) { return x[0] - x[1]; },
               [](const Vec&) { return vec({1, -1}); },
               [](const Vec& x) { return vec({-3 * x[0] * x[0] + 2 * x[0] * x[1] - x[1] * x[1] + 1}); },
               [](const Vec& x) { return mat(1, 2, {-6 * x[0] + 2 * x[1], 2 * x[0] - 2 * x[1]}); },
               [](const Vec&, double, const Vec& l) -> Mat { return l[0] * mat(2, 2, {-6, 2, 2, -2}); }});
  p.push_back({11, vec({4.9, 0.1}), Vec(), Vec(), vec({0}), vec({inf}),
               [](const Vec& x) { return std::pow(x[0] - 5, 2) + x[1] * x[1] - 25; },
               [](const Vec& x) { return vec({2 * (x[0] - 5), 2 * x[1]}); },
               [](const Vec& x) { return vec({-x[0] * x[0] + x[1]}); },
               [](const Vec& x) { return mat(1, 2, {-2 * x[0], 1}); },
               [](const Vec&, double s, const Vec& l) -> Mat { return mat(2, 2, {2 * s - 2 * l[0], 0, 0, 2 * s}); }});
  p.push_back({12, vec({0, 0}), Vec(), Vec(), vec({0}), vec({inf}),
               [](const Vec& x) { return 0.5 * x[0] * x[0] + x[1] * x[1] - x[0] * x[1] - 7 * x[0] - 7 * x[1]; },
               [](const Vec& x) { return vec({x[0] - x[1] - 7, 2 * x[1] - x[0] - 7}); },
               [](const Vec& x) { return vec({25 - 4 * x[0] * x[0] - x[1] * x[1]}); },
               [](const Vec& x) { return mat(1, 2, {-8 * x[0], -2 * x[1]}); },
               [](const Vec&, double s, const Vec& l) -> Mat { return mat(2, 2, {s - 8 * l[0], -s, -s, 2 * s - 2 * l[0]}); }});
  p.push_back({14, vec({2, 2}), Vec(), Vec(), vec({0, 0}), vec({0, inf}),
               [](const Vec& x) { return std::pow(x[0] - 2, 2) + std::pow(x[1] - 1, 2); },
               [](const Vec& x) { return vec({2 * (x[0] - 2), 2 * (x[1] - 1)}); },
               [](const Vec& x) { return vec({x[0] - 2 * x[1] + 1, -x[0] * x[0] / 4 - x[1] * x[1] + 1}); },
               [](const Vec& x) { return mat(2, 2, {1, -2, -x[0] / 2, -2 * x[1]}); },
               [](const Vec&, double s, const Vec& l) -> Mat { return mat(2, 2, {2 * s - 0.5 * l[1], 0, 0, 2 * s - 2 * l[1]}); }});
  p.push_back({15, vec({-2, 1}), vec({-inf, -inf}), vec({0.5, inf}), vec({0, 0}), vec({inf, inf}), rosenbrock,
               rosenbrock_gradient, [](const Vec& x) { return vec({x[0] * x[1] - 1, x[0] + x[1] * x[1]}); },
               [](const Vec& x) { return mat(2, 2, {x[1], x[0], 1, 2 * x[1]}); },
               [](const Vec& x, double s, const Vec& l) -> Mat {
                 return s * rosenbrock_hessian(x) + mat(2, 2, {0, l[0], l[0], 2 * l[1]});
               }});
  p.push_back({21, vec({-1, -1}), vec({2, -50}), vec({50, 50}), vec({0}), vec({inf}),
               [](const Vec& x) { return 0.01 * x[0] * x[0] + x[1] * x[1] - 100; },
               [](const Vec& x) { return vec({0.02 * x[0], 2 * x[1]}); },
               [](const Vec& x) { return vec({10 * x[0] - x[1] - 10}); }, [](const Vec&) { return mat(1, 2, {10, -1}); },
               [](const Vec&, double s, const Vec&) -> Mat { return s * mat(2, 2, {0.02, 0, 0, 2}); }});
  p.push_back({22, vec({2, 2}), Vec(), Vec(), vec({0, 0}), vec({inf, inf}),
               [](const Vec& x) { return std::pow(x[0] - 2, 2) + std::pow(x[1] - 1, 2); },
               [](const Vec& x) { return vec({2 * (x[0] - 2), 2 * (x[1] - 1)}); },
               [](const Vec& x) { return vec({-x[0] - x[1] + 2, -x[0] * x[0] + x[1]}); },
               [](const Vec& x) { return mat(2, 2, {-1, -1, -2 * x[0], 1}); },
               [](const Vec&, double s, const Vec& l) -> Mat { return mat(2, 2, {2 * s - 2 * l[1], 0, 0, 2 * s}); }});
  p.push_back({23, vec({3, 1}), vec({-50, -50}), vec({50, 50}), Vec::Zero(5), Vec::Constant(5, inf),
               [](const Vec& x) { return x[0] * x[0] + x[1] * x[1]; },
               [](const Vec& x) { return vec({2 * x[0], 2 * x[1]}); },
               [](const Vec& x) {
                 return vec({x[0] + x[1] - 1, x[0] * x[0] + x[1] * x[1] - 1, 9 * x[0] * x[0] + x[1] * x[1] - 9,
                             x[0] * x[0] - x[1], x[1] * x[1] - x[0]});
               },
               [](const Vec& x) {
                 return mat(5, 2, {1, 1, 2 * x[0], 2 * x[1], 18 * x[0], 2 * x[1], 2 * x[0], -1, -1, 2 * x[1]});
               },
               [](const Vec&, double s, const Vec& l) -> Mat {
                 return mat(2, 2, {2 * s + 2 * l[1] + 18 * l[2] + 2 * l[3], 0, 0, 2 * s + 2 * l[1] + 2 * l[2] + 2 * l[4]});
               }});
  const double c24 = 1 / (27 * s3);
  p.push_back({24, vec({1, 0.5}), vec({0, 0}), vec({inf, inf}), vec({0, 0, 0}), vec({inf, inf, inf}),
               [c24](const Vec& x) { return (std::pow(x[0] - 3, 2) - 9) * std::pow(x[1], 3) * c24; },
               [c24](const Vec& x) {
                 return vec({2 * (x[0] - 3) * std::pow(x[1], 3) * c24, 3 * (std::pow(x[0] - 3, 2) - 9) * x[1] * x[1] * c24});
               },
               [s3](const Vec& x) { return vec({x[0] / s3 - x[1], x[0] + s3 * x[1], -x[0] - s3 * x[1] + 6}); },
               [s3](const Vec&) { return mat(3, 2, {1 / s3, -1, 1, s3, -1, -s3}); },
               [c24](const Vec& x, double s, const Vec&) -> Mat {
                 const double h01 = 6 * (x[0] - 3) * x[1] * x[1] * c24;
                 return s * mat(2, 2, {2 * std::pow(x[1], 3) * c24, h01, h01, 6 * (std::pow(x[0] - 3, 2) - 9) * x[1] * c24});
               }});
  p.push_back({27, vec({2, 2, 2}), Vec(), Vec(), vec({0}), vec({0}),
               [](const Vec& x) { return 0.01 * std::pow(x[0] - 1, 2) + std::pow(x[1] - x[0] * x[0], 2); },
               [](const Vec& x) {
                 return vec({0.02 * (x[0] - 1) - 4 * x[0] * (x[1] - x[0] * x[0]), 2 * (x[1] - x[0] * x[0]), 0});
               },
               [](const Vec& x) { return vec({x[0] + x[2] * x[2] + 1}); },
               [](const Vec& x) { return mat(1, 3, {1, 0, 2 * x[2]}); },
               [](const Vec& x, double s, const Vec& l) -> Mat {
                 return mat(3, 3, {s * (0.02 - 4 * x[1] + 12 * x[0] * x[0]), -4 * s * x[0], 0, -4 * s * x[0], 2 * s, 0, 0, 0,
                                   2 * l[0]});
               }});
  p.push_back({28, vec({-4, 1, 1}), Vec(), Vec(), vec({0}), vec({0}),
               [](const Vec& x) { return std::pow(x[0] + x[1], 2) + std::pow(x[1] + x[2], 2); },
               [](const Vec& x) { return vec({2 * (x[0] + x[1]), 2 * (x[0] + x[1]) + 2 * (x[1] + x[2]), 2 * (x[1] + x[2])}); },
               [](const Vec& x) { return vec({x[0] + 2 * x[1] + 3 * x[2] - 1}); },
               [](const Vec&) { return mat(1, 3, {1, 2, 3}); },
               [](const Vec&, double s, const Vec&) -> Mat { return s * mat(3, 3, {2, 2, 0, 2, 4, 2, 0, 2, 2}); }});
  p.push_back({29, vec({1, 1, 1}), Vec(), Vec(), vec({0}), vec({inf}), [](const Vec& x) { return -x[0] * x[1] * x[2]; },
               [](const Vec& x) { return vec({-x[1] * x[2], -x[0] * x[2], -x[0] * x[1]}); },
               [](const Vec& x) { return vec({-x[0] * x[0] - 2 * x[1] * x[1] - 4 * x[2] * x[2] + 48}); },
               [](const Vec& x) { return mat(1, 3, {-2 * x[0], -4 * x[1], -8 * x[2]}); },
               [](const Vec& x, double s, const Vec& l) -> Mat {
                 return mat(3, 3, {-2 * l[0], -s * x[2], -s * x[1], -s * x[2], -4 * l[0], -s * x[0], -s * x[1], -s * x[0],
                                   -8 * l[0]});
               }});
  p.push_back({30, vec({1, 1, 1}), vec({1, -10, -10}), vec({10, 10, 10}), vec({0}), vec({inf}),
               [](const Vec& x) { return x.squaredNorm(); }, [](const Vec& x) -> Vec { return 2 * x; },
               [](const Vec& x) { return vec({x[0] * x[0] + x[1] * x[1] - 1}); },
               [](const Vec& x) { return mat(1, 3, {2 * x[0], 2 * x[1], 0}); },
               [](const Vec&, double s, const Vec& l) -> Mat {
                 return mat(3, 3, {2 * s + 2 * l[0], 0, 0, 0, 2 * s + 2 * l[0], 0, 0, 0, 2 * s});
               }});
  p.push_back({32, vec({0.1, 0.7, 0.2}), vec({0, 0, 0}), vec({inf, inf, inf}), vec({0, 0}), vec({inf, 0}),
               [](const Vec& x) { return std::pow(x[0] + 3 * x[1] + x[2], 2) + 4 * std::pow(x[0] - x[1], 2); },
               [](const Vec& x) {
                 const double u = 2 * (x[0] + 3 * x[1] + x[2]), v = 8 * (x[0] - x[1]);
                 return vec({u + v, 3 * u - v, u});
               },
               [](const Vec& x) { return vec({6 * x[1] + 4 * x[2] - std::pow(x[0], 3) - 3, 1 - x[0] - x[1] - x[2]}); },
               [](const Vec& x) { return mat(2, 3, {-3 * x[0] * x[0], 6, 4, -1, -1, -1}); },
               [](const Vec& x, double s, const Vec& l) -> Mat {
                 return s * mat(3, 3, {10, -2, 2, -2, 26, 6, 2, 6, 2}) + mat(3, 3, {-6 * x[0] * l[0], 0, 0, 0, 0, 0, 0, 0, 0});
               }});
  p.push_back({35, vec({0.5, 0.5, 0.5}), vec({0, 0, 0}), vec({inf, inf, inf}), vec({0}), vec({inf}),
               [](const Vec& x) {
                 return 9 - 8 * x[0] - 6 * x[1] - 4 * x[2] + 2 * x[0] * x[0] + 2 * x[1] * x[1] + x[2] * x[2] +
                        2 * x[0] * x[1] + 2 * x[0] * x[2];
               },
               [](const Vec& x) {
                 return vec({-8 + 4 * x[0] + 2 * x[1] + 2 * x[2], -6 + 4 * x[1] + 2 * x[0], -4 + 2 * x[2] + 2 * x[0]});
               },
               [](const Vec& x) { return vec({3 - x[0] - x[1] - 2 * x[2]}); },
               [](const Vec&) { return mat(1, 3, {-1, -1, -2}); },
               [](const Vec&, double s, const Vec&) -> Mat { return s * mat(3, 3, {4, 2, 2, 2, 4, 0, 2, 0, 2}); }});
  p.push_back({38, vec({-3, -1, -3, -1}), Vec::Constant(4, -10), Vec::Constant(4, 10), Vec(), Vec(),
               [](const Vec& x) {
                 return 100 * std::pow(x[1] - x[0] * x[0], 2) + std::pow(1 - x[0], 2) + 90 * std::pow(x[3] - x[2] * x[2], 2) +
                        std::pow(1 - x[2], 2) + 10.1 * (std::pow(x[1] - 1, 2) + std::pow(x[3] - 1, 2)) +
                        19.8 * (x[1] - 1) * (x[3] - 1);
               },
               [](const Vec& x) {
                 return vec({-400 * x[0] * (x[1] - x[0] * x[0]) - 2 * (1 - x[0]),
                             200 * (x[1] - x[0] * x[0]) + 20.2 * (x[1] - 1) + 19.8 * (x[3] - 1),
                             -360 * x[2] * (x[3] - x[2] * x[2]) - 2 * (1 - x[2]),
                             180 * (x[3] - x[2] * x[2]) + 20.2 * (x[3] - 1) + 19.8 * (x[1] - 1)});
               },
               nullptr, nullptr,
               [](const Vec& x, double s, const Vec&) -> Mat {
                 return s * mat(4, 4, {1200 * x[0] * x[0] - 400 * x[1] + 2, -400 * x[0], 0, 0,  //
                                       -400 * x[0], 220.2, 0, 19.8,                              //
                                       0, 0, 1080 * x[2] * x[2] - 360 * x[3] + 2, -360 * x[2],   //
                                       0, 19.8, -360 * x[2], 200.2});
               }});
  p.push_back({39, vec({2, 2, 2, 2}), Vec(), Vec(), vec({0, 0}), vec({0, 0}), [](const Vec& x) { return -x[0]; },
               [](const Vec&) { return vec({-1, 0, 0, 0}); },
               [](const Vec& x) {
                 return vec({x[1] - std::pow(x[0], 3) - x[2] * x[2], x[0] * x[0] - x[1] - x[3] * x[3]});
               },
               [](const Vec& x) { return mat(2, 4, {-3 * x[0] * x[0], 1, -2 * x[2], 0, 2 * x[0], -1, 0, -2 * x[3]}); },
               [](const Vec& x, double, const Vec& l) -> Mat {
                 Mat H = Mat::Zero(4, 4);
                 H(0, 0) = -6 * x[0] * l[0] + 2 * l[1];
                 H(2, 2) = -2 * l[0];
                 H(3, 3) = -2 * l[1];
                 return H;
               }});
  p.push_back({40, vec({0.8, 0.8, 0.8, 0.8}), Vec(), Vec(), vec({0, 0, 0}), vec({0, 0, 0}),
               [](const Vec& x) { return -x[0] * x[1] * x[2] * x[3]; },
               [](const Vec& x) {
                 return vec({-x[1] * x[2] * x[3], -x[0] * x[2] * x[3], -x[0] * x[1] * x[3], -x[0] * x[1] * x[2]});
               },
               [](const Vec& x) {
                 return vec({std::pow(x[0], 3) + x[1] * x[1] - 1, x[0] * x[0] * x[3] - x[2], x[3] * x[3] - x[1]});
               },
               [](const Vec& x) {
                 return mat(3, 4, {3 * x[0] * x[0], 2 * x[1], 0, 0, 2 * x[0] * x[3], 0, -1, x[0] * x[0], 0, -1, 0, 2 * x[3]});
               },
               [](const Vec& x, double s, const Vec& l) -> Mat {
                 Mat H(4, 4);
                 H << 0, -x[2] * x[3], -x[1] * x[3], -x[1] * x[2],  //
                     -x[2] * x[3], 0, -x[0] * x[3], -x[0] * x[2],   //
                     -x[1] * x[3], -x[0] * x[3], 0, -x[0] * x[1],   //
                     -x[1] * x[2], -x[0] * x[2], -x[0] * x[1], 0;
                 H *= s;
                 H(0, 0) += 6 * x[0] * l[0] + 2 * x[3] * l[1];
                 H(1, 1) += 2 * l[0];
                 H(0, 3) += 2 * x[0] * l[1];
                 H(3, 0) += 2 * x[0] * l[1];
                 H(3, 3) += 2 * l[2];
                 return H;
               }});
  p.push_back({42, vec({1, 1, 1, 1}), Vec(), Vec(), vec({0, 0}), vec({0, 0}),
               [](const Vec& x) {
                 return std::pow(x[0] - 1, 2) + std::pow(x[1] - 2, 2) + std::pow(x[2] - 3, 2) + std::pow(x[3] - 4, 2);
               },
               [](const Vec& x) { return vec({2 * (x[0] - 1), 2 * (x[1] - 2), 2 * (x[2] - 3), 2 * (x[3] - 4)}); },
               [](const Vec& x) { return vec({x[0] - 2, x[2] * x[2] + x[3] * x[3] - 2}); },
               [](const Vec& x) { return mat(2, 4, {1, 0, 0, 0, 0, 0, 2 * x[2], 2 * x[3]}); },
               [](const Vec&, double s, const Vec& l) -> Mat {
                 return Vec(vec({2 * s, 2 * s, 2 * s + 2 * l[1], 2 * s + 2 * l[1]})).asDiagonal();
               }});
  p.push_back({43, vec({0, 0, 0, 0}), Vec(), Vec(), vec({0, 0, 0}), vec({inf, inf, inf}),
               [](const Vec& x) {
                 return x[0] * x[0] + x[1] * x[1] + 2 * x[2] * x[2] + x[3] * x[3] - 5 * x[0] - 5 * x[1] - 21 * x[2] + 7 * x[3];
               },
               [](const Vec& x) { return vec({2 * x[0] - 5, 2 * x[1] - 5, 4 * x[2] - 21, 2 * x[3] + 7}); },
               [](const Vec& x) {
                 return vec({8 - x.squaredNorm() - x[0] + x[1] - x[2] + x[3],
                             10 - x[0] * x[0] - 2 * x[1] * x[1] - x[2] * x[2] - 2 * x[3] * x[3] + x[0] + x[3],
                             5 - 2 * x[0] * x[0] - x[1] * x[1] - x[2] * x[2] - 2 * x[0] + x[1] + x[3]});
               },
               [](const Vec& x) {
                 return mat(3, 4, {-2 * x[0] - 1, -2 * x[1] + 1, -2 * x[2] - 1, -2 * x[3] + 1,  //
                                   -2 * x[0] + 1, -4 * x[1], -2 * x[2], -4 * x[3] + 1,           //
                                   -4 * x[0] - 2, -2 * x[1] + 1, -2 * x[2], 1});
               },
               [](const Vec&, double s, const Vec& l) -> Mat {
                 return Vec(vec({2 * s - 2 * l[0] - 2 * l[1] - 4 * l[2], 2 * s - 2 * l[0] - 4 * l[1] - 2 * l[2],
                                 4 * s - 2 * l[0] - 2 * l[1] - 2 * l[2], 2 * s - 2 * l[0] - 4 * l[1]}))
                     .asDiagonal();
               }});
  p.push_back({48, vec({3, 5, -3, 2, -2}), Vec(), Vec(), vec({0, 0}), vec({0, 0}),
               [](const Vec& x) { return std::pow(x[0] - 1, 2) + std::pow(x[1] - x[2], 2) + std::pow(x[3] - x[4], 2); },
               [](const Vec& x) {
                 return vec({2 * (x[0] - 1), 2 * (x[1] - x[2]), -2 * (x[1] - x[2]), 2 * (x[3] - x[4]), -2 * (x[3] - x[4])});
               },
               [](const Vec& x) { return vec({x.sum() - 5, x[2] - 2 * (x[3] + x[4]) + 3}); },
               [](const Vec&) { return mat(2, 5, {1, 1, 1, 1, 1, 0, 0, 1, -2, -2}); },
               [](const Vec&, double s, const Vec&) -> Mat {
                 return s * mat(5, 5, {2, 0, 0, 0, 0, 0, 2, -2, 0, 0, 0, -2, 2, 0, 0, 0, 0, 0, 2, -2, 0, 0, 0, -2, 2});
               }});
  // HS51, HS52, HS53: (a·x₁ − x₂)² + (x₂ + x₃ − 2)² + (x₄ − 1)² + (x₅ − 1)² under three linear equalities.
  auto hs51_family = [](int number, double a, Vec x0, Vec lower, Vec upper, double rhs) {
    return Dense{number, std::move(x0), std::move(lower), std::move(upper), vec({0, 0, 0}), vec({0, 0, 0}),
                 [a](const Vec& x) {
                   return std::pow(a * x[0] - x[1], 2) + std::pow(x[1] + x[2] - 2, 2) + std::pow(x[3] - 1, 2) +
                          std::pow(x[4] - 1, 2);
                 },
                 [a](const Vec& x) {
                   const double u = 2 * (a * x[0] - x[1]), v = 2 * (x[1] + x[2] - 2);
                   return vec({a * u, -u + v, v, 2 * (x[3] - 1), 2 * (x[4] - 1)});
                 },
                 [rhs](const Vec& x) { return vec({x[0] + 3 * x[1] - rhs, x[2] + x[3] - 2 * x[4], x[1] - x[4]}); },
                 [](const Vec&) { return mat(3, 5, {1, 3, 0, 0, 0, 0, 0, 1, 1, -2, 0, 1, 0, 0, -1}); },
                 [a](const Vec&, double s, const Vec&) -> Mat {
                   Mat H = Mat::Zero(5, 5);
                   H(0, 0) = 2 * a * a;
                   H(0, 1) = H(1, 0) = -2 * a;
                   H(1, 1) = 4;
                   H(1, 2) = H(2, 1) = 2;
                   H(2, 2) = 2;
                   H(3, 3) = 2;
                   H(4, 4) = 2;
                   return s * H;
                 }};
  };
  p.push_back(hs51_family(51, 1, vec({2.5, 0.5, 2, -1, 0.5}), Vec(), Vec(), 4));
  p.push_back(hs51_family(52, 4, Vec::Constant(5, 2), Vec(), Vec(), 0));
  p.push_back(hs51_family(53, 1, Vec::Constant(5, 2), Vec::Constant(5, -10), Vec::Constant(5, 10), 0));
  p.push_back({65, vec({-5, 5, 0}), vec({-4.5, -4.5, -5}), vec({4.5, 4.5, 5}), vec({0}), vec({inf}),
               [](const Vec& x) {
                 return std::pow(x[0] - x[1], 2) + std::pow(x[0] + x[1] - 10, 2) / 9 + std::pow(x[2] - 5, 2);
               },
               [](const Vec& x) {
                 const double u = 2 * (x[0] - x[1]), v = 2 * (x[0] + x[1] - 10) / 9;
                 return vec({u + v, -u + v, 2 * (x[2] - 5)});
               },
               [](const Vec& x) { return vec({48 - x.squaredNorm()}); },
               [](const Vec& x) -> Mat { return -2 * x.transpose(); },
               [](const Vec&, double s, const Vec& l) -> Mat {
                 const double a = 2 + 2.0 / 9, b = -2 + 2.0 / 9;
                 return s * mat(3, 3, {a, b, 0, b, a, 0, 0, 0, 2}) - 2 * l[0] * Mat::Identity(3, 3);
               }});
  p.push_back({71, vec({1, 5, 5, 1}), Vec::Constant(4, 1), Vec::Constant(4, 5), vec({25, 40}), vec({inf, 40}),
               [](const Vec& x) { return x[0] * x[3] * (x[0] + x[1] + x[2]) + x[2]; },
               [](const Vec& x) {
                 return vec({x[3] * (2 * x[0] + x[1] + x[2]), x[0] * x[3], x[0] * x[3] + 1, x[0] * (x[0] + x[1] + x[2])});
               },
               [](const Vec& x) { return vec({x.prod(), x.squaredNorm()}); },
               [](const Vec& x) {
                 return mat(2, 4, {x[1] * x[2] * x[3], x[0] * x[2] * x[3], x[0] * x[1] * x[3], x[0] * x[1] * x[2],  //
                                   2 * x[0], 2 * x[1], 2 * x[2], 2 * x[3]});
               },
               [](const Vec& x, double s, const Vec& l) -> Mat {
                 Mat Hf(4, 4), Hg(4, 4);
                 Hf << 2 * x[3], x[3], x[3], 2 * x[0] + x[1] + x[2],  //
                     x[3], 0, 0, x[0],                              //
                     x[3], 0, 0, x[0],                              //
                     2 * x[0] + x[1] + x[2], x[0], x[0], 0;
                 Hg << 0, x[2] * x[3], x[1] * x[3], x[1] * x[2],  //
                     x[2] * x[3], 0, x[0] * x[3], x[0] * x[2],    //
                     x[1] * x[3], x[0] * x[3], 0, x[0] * x[1],    //
                     x[1] * x[2], x[0] * x[2], x[0] * x[1], 0;
                 return s * Hf + l[0] * Hg + 2 * l[1] * Mat::Identity(4, 4);
               }});
  p.push_back({76, vec({0.5, 0.5, 0.5, 0.5}), Vec::Zero(4), Vec::Constant(4, inf), vec({0, 0, 0}), vec({inf, inf, inf}),
               [](const Vec& x) {
                 return x[0] * x[0] + 0.5 * x[1] * x[1] + x[2] * x[2] + 0.5 * x[3] * x[3] - x[0] * x[2] + x[2] * x[3] - x[0] -
                        3 * x[1] + x[2] - x[3];
               },
               [](const Vec& x) {
                 return vec({2 * x[0] - x[2] - 1, x[1] - 3, 2 * x[2] - x[0] + x[3] + 1, x[3] + x[2] - 1});
               },
               [](const Vec& x) {
                 return vec({5 - x[0] - 2 * x[1] - x[2] - x[3], 4 - 3 * x[0] - x[1] - 2 * x[2] + x[3], x[1] + 4 * x[2] - 1.5});
               },
               [](const Vec&) { return mat(3, 4, {-1, -2, -1, -1, -3, -1, -2, 1, 0, 1, 4, 0}); },
               [](const Vec&, double s, const Vec&) -> Mat {
                 return s * mat(4, 4, {2, 0, -1, 0, 0, 1, 0, 0, -1, 0, 2, 1, 0, 0, 1, 1});
               }});
  return p;
}

}  // namespace hock_schittkowski_detail

// Every problem above, in order of problem number.
inline std::vector<TestProblem> hock_schittkowski_problems() {
  std::vector<TestProblem> out;
  for (auto& d : hock_schittkowski_detail::definitions()) out.push_back(hock_schittkowski_detail::to_test_problem(std::move(d)));
  return out;
}

}  // namespace icomp
