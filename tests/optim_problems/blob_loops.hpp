// Closed loops of one border for the §5.1 solve (loops/common_loop.hpp), each its own shape,
// vertex count and spacing: tests/test_loops.cpp and bench/bench_common_loop.cpp.
#pragma once

#include <Eigen/Core>
#include <cmath>

namespace icomp_problems {

// A closed blob r(θ) = 1 + a·cos 3θ + b·sin 2θ with a z bump, n vertices at uneven angles.
inline Eigen::MatrixXd blob(int n, double a, double b, double z, double jitter) {
  Eigen::MatrixXd L(n, 3);
  for (int i = 0; i < n; ++i) {
    const double u = 2 * M_PI * i / n, th = u + jitter * (2 * M_PI / n) * std::sin(3 * u);
    const double r = 1 + a * std::cos(3 * th) + b * std::sin(2 * th);
    L.row(i) << r * std::cos(th), r * std::sin(th), z * std::sin(2 * th);
  }
  return L;
}

}  // namespace icomp_problems
