// A scalable sparse NLP for validating and benchmarking optim/interior_point.hpp at sizes where a
// dense Hessian approximation is out of the question: a soap film of prescribed volume over an
// obstacle. The graph u of the unit square, zero on its boundary, piecewise linear on the grid's
// right triangles (side h = 1/(N+1), N² interior unknowns), minimizes its area (discretized as in
// MINPACK-2's minimal surface problems, Averick et al. 1992, which have other boundary data) s.t.
//   h² Σ u = volume   and   u ≥ φ,  φ(x, y) = 0.2 − 2((x − ½)² + (y − ½)²)   (a paraboloid cap).
// The area is convex in u and the constraints are linear, so the optimum is unique: a solve with
// exact second derivatives and one with a quasi-Newton approximation must agree.
#pragma once

#include <Eigen/Core>
#include <Eigen/SparseCore>

#include <cmath>
#include <memory>
#include <vector>

#include "icomp/optim/nlp.hpp"

namespace icomp {

struct ScalableProblem {
  NlpProblem nlp;
  Eigen::VectorXd x0;
};

namespace minimal_surface_detail {

// The grid's 2(N+1)² right triangles, each as (right-angle vertex, its two legs' other ends) in
// interior-variable indices, −1 for a boundary vertex (u = 0 there).
struct Triangle {
  int a, b, c;
};

inline std::vector<Triangle> triangles(int N) {
  // Vertex (i, j), 0 <= i, j <= N + 1; interior when 1 <= i, j <= N.
  auto id = [N](int i, int j) { return i < 1 || j < 1 || i > N || j > N ? -1 : (j - 1) * N + (i - 1); };
  std::vector<Triangle> t;
  t.reserve(2 * (N + 1) * (N + 1));
  for (int j = 0; j <= N; ++j)
    for (int i = 0; i <= N; ++i) {
      t.push_back({id(i, j), id(i + 1, j), id(i, j + 1)});
      t.push_back({id(i + 1, j + 1), id(i, j + 1), id(i + 1, j)});
    }
  return t;
}

}  // namespace minimal_surface_detail

// N >= 1: N² variables, one equality constraint.
inline ScalableProblem minimal_surface_problem(int N, double volume = 0.05) {
  using Vec = Eigen::VectorXd;
  using Triplet = Eigen::Triplet<double>;
  using minimal_surface_detail::Triangle;
  const int n = N * N;
  const double h = 1.0 / (N + 1), area = 0.5 * h * h;
  const auto tris = std::make_shared<const std::vector<Triangle>>(minimal_surface_detail::triangles(N));
  ScalableProblem out;
  NlpProblem& p = out.nlp;
  p.num_variables = n;
  p.x_lower.resize(n);
  out.x0.resize(n);
  for (int j = 1; j <= N; ++j)
    for (int i = 1; i <= N; ++i) {
      const double x = i * h - 0.5, y = j * h - 0.5;
      p.x_lower[(j - 1) * N + (i - 1)] = 0.2 - 2 * (x * x + y * y);
      out.x0[(j - 1) * N + (i - 1)] = 0.1;
    }
  p.x_upper = Vec::Constant(n, INFINITY);
  p.g_lower = Vec::Constant(1, volume);
  p.g_upper = p.g_lower;

  auto value = [](const Vec& u, int k) { return k < 0 ? 0.0 : u[k]; };
  // The triangle's gradient of u, (u_b − u_a, u_c − u_a) / h.
  auto slope = [h, value](const Vec& u, const Triangle& t, double& gx, double& gy) {
    gx = (value(u, t.b) - value(u, t.a)) / h;
    gy = (value(u, t.c) - value(u, t.a)) / h;
  };
  p.objective = [tris, area, slope](const Vec& u, double& f) {
    f = 0;
    for (const Triangle& t : *tris) {
      double gx, gy;
      slope(u, t, gx, gy);
      f += area * std::sqrt(1 + gx * gx + gy * gy);
    }
    return true;
  };
  // d(area·s)/du = area/s · Dᵀg with D = [−1 1 0; −1 0 1] / h.
  p.gradient = [tris, area, h, n, slope](const Vec& u, Vec& grad) {
    grad = Vec::Zero(n);
    for (const Triangle& t : *tris) {
      double gx, gy;
      slope(u, t, gx, gy);
      const double w = area / std::sqrt(1 + gx * gx + gy * gy) / h;
      if (t.a >= 0) grad[t.a] -= w * (gx + gy);
      if (t.b >= 0) grad[t.b] += w * gx;
      if (t.c >= 0) grad[t.c] += w * gy;
    }
    return true;
  };
  p.constraints = [h](const Vec& u, Vec& g) {
    g = Vec::Constant(1, h * h * u.sum());
    return true;
  };
  p.jacobian = [h, n](const Vec&, Eigen::SparseMatrix<double>& J) {
    std::vector<Triplet> t;
    t.reserve(n);
    for (int k = 0; k < n; ++k) t.emplace_back(0, k, h * h);
    J.resize(1, n);
    J.setFromTriplets(t.begin(), t.end());
    return true;
  };
  // σ·area·Dᵀ(I/s − ggᵀ/s³)D per triangle (the constraint is linear); every entry, summed.
  p.hessian = [tris, area, h, n, slope](const Vec& u, double sigma, const Vec&, Eigen::SparseMatrix<double>& H) {
    std::vector<Triplet> t;
    t.reserve(9 * tris->size());
    for (const Triangle& tri : *tris) {
      double gx, gy;
      slope(u, tri, gx, gy);
      const double s = std::sqrt(1 + gx * gx + gy * gy);
      const double w = sigma * area / (h * h);
      const double hxx = w * (1 / s - gx * gx / (s * s * s)), hyy = w * (1 / s - gy * gy / (s * s * s)),
                   hxy = w * (-gx * gy / (s * s * s));
      // Rows of D·h: a = (−1, −1), b = (1, 0), c = (0, 1) in (x, y).
      const int v[3] = {tri.a, tri.b, tri.c};
      const double dx[3] = {-1, 1, 0}, dy[3] = {-1, 0, 1};
      for (int r = 0; r < 3; ++r)
        for (int q = 0; q < 3; ++q)
          if (v[r] >= 0 && v[q] >= 0)
            t.emplace_back(v[r], v[q], dx[r] * (hxx * dx[q] + hxy * dy[q]) + dy[r] * (hxy * dx[q] + hyy * dy[q]));
    }
    H.resize(n, n);
    H.setFromTriplets(t.begin(), t.end());
    return true;
  };
  return out;
}

}  // namespace icomp
