// ARAP (§5.2 E_def): precompute (cotangent weights + factorization) and per-iteration time on
// subdivided icospheres of 10k and 40k vertices with 20% of the vertices hard-constrained (the
// bottom 10% fixed, the top 10% turned by 45° and lifted), plus the local step's 3×3 rotation fit
// (fast closed form vs Eigen::JacobiSVD). Single thread.
#include <Eigen/Core>
#include <algorithm>
#include <cmath>
#include <map>
#include <random>
#include <utility>
#include <vector>

#include "bench_support.hpp"
#include "icomp/deform/arap.hpp"

namespace {

struct Sphere {
  Eigen::MatrixXd V;
  Eigen::MatrixXi F;
};

// Loop-free midpoint subdivision of the icosahedron, projected to the unit sphere: 10·4^k + 2 vertices.
Sphere icosphere(int levels) {
  const double t = (1 + std::sqrt(5.0)) / 2;
  std::vector<Eigen::Vector3d> V = {{-1, t, 0}, {1, t, 0}, {-1, -t, 0}, {1, -t, 0}, {0, -1, t}, {0, 1, t},
                                    {0, -1, -t}, {0, 1, -t}, {t, 0, -1}, {t, 0, 1}, {-t, 0, -1}, {-t, 0, 1}};
  std::vector<Eigen::Vector3i> F = {{0, 11, 5}, {0, 5, 1}, {0, 1, 7}, {0, 7, 10}, {0, 10, 11}, {1, 5, 9}, {5, 11, 4},
                                    {11, 10, 2}, {10, 7, 6}, {7, 1, 8}, {3, 9, 4}, {3, 4, 2}, {3, 2, 6}, {3, 6, 8},
                                    {3, 8, 9}, {4, 9, 5}, {2, 4, 11}, {6, 2, 10}, {8, 6, 7}, {9, 8, 1}};
  for (auto& v : V) v.normalize();
  for (int level = 0; level < levels; ++level) {
    std::map<std::pair<int, int>, int> midpoint;
    auto mid = [&](int a, int b) {
      const auto key = std::minmax(a, b);
      const auto it = midpoint.find(key);
      if (it != midpoint.end()) return it->second;
      V.push_back((V[a] + V[b]).normalized());
      return midpoint[key] = static_cast<int>(V.size()) - 1;
    };
    std::vector<Eigen::Vector3i> next;
    for (const auto& f : F) {
      const int ab = mid(f[0], f[1]), bc = mid(f[1], f[2]), ca = mid(f[2], f[0]);
      next.insert(next.end(), {{f[0], ab, ca}, {f[1], bc, ab}, {f[2], ca, bc}, {ab, bc, ca}});
    }
    F = std::move(next);
  }
  Sphere s;
  s.V.resize(static_cast<Eigen::Index>(V.size()), 3);
  for (size_t i = 0; i < V.size(); ++i) s.V.row(static_cast<Eigen::Index>(i)) = V[i].transpose();
  s.F.resize(static_cast<Eigen::Index>(F.size()), 3);
  for (size_t f = 0; f < F.size(); ++f) s.F.row(static_cast<Eigen::Index>(f)) = F[f].transpose();
  return s;
}

void bench_sphere(icomp_bench::Report& report, int levels, double precompute_target, double iteration_target) {
  const Sphere sphere = icosphere(levels);
  const int n = static_cast<int>(sphere.V.rows());
  // Bottom and top 10% by height.
  std::vector<int> order(n);
  for (int i = 0; i < n; ++i) order[i] = i;
  std::sort(order.begin(), order.end(), [&](int a, int b) { return sphere.V(a, 2) < sphere.V(b, 2); });
  const int band = n / 10;
  icomp::ArapConstraints constraints;
  constraints.hard.assign(order.begin(), order.begin() + band);
  constraints.hard.insert(constraints.hard.end(), order.end() - band, order.end());
  Eigen::MatrixXd hard_positions(2 * band, 3);
  const Eigen::Matrix3d R = Eigen::AngleAxisd(M_PI / 4, Eigen::Vector3d::UnitX()).toRotationMatrix();
  for (int k = 0; k < 2 * band; ++k) {
    const Eigen::Vector3d p = sphere.V.row(constraints.hard[k]).transpose();
    hard_positions.row(k) = (k < band ? p : Eigen::Vector3d(R * p + Eigen::Vector3d(0, 0, 0.3))).transpose();
  }
  icomp::ArapOptions options;
  options.stopping.max_iterations = 20;
  options.stopping.relative_energy_tolerance = 1e-12;
  const double precompute = icomp_bench::median_seconds(
      [&] { (void)icomp::ArapSolver::precompute(sphere.V, sphere.F, constraints, {}, options); }, 3);
  const icomp::ArapSolver solver = icomp::ArapSolver::precompute(sphere.V, sphere.F, constraints, {}, options).value();
  int iterations = 0;
  double energy = 0, first_energy = 0;
  const double solve = icomp_bench::median_seconds(
      [&] {
        const auto result = solver.solve(hard_positions, sphere.V).value();
        iterations = result.iterations;
        energy = result.energy;
        first_energy = result.energy_history.front();
      },
      3);
  const double per_iteration = solve / std::max(iterations, 1);
  const std::string size = std::to_string(n) + " vertices, " + std::to_string(2 * band) + " hard";
  report.add("arap_precompute", size, precompute, 3,
             {{"target_seconds", precompute_target}, {"meets_target", precompute <= precompute_target}});
  report.add("arap_iteration", size, per_iteration, 3,
             {{"target_seconds", iteration_target}, {"meets_target", per_iteration <= iteration_target},
              {"iterations_per_solve", iterations}, {"solve_seconds", solve},
              {"initial_energy", first_energy}, {"final_energy", energy}});
}

void bench_rotation_fit(icomp_bench::Report& report) {
  std::mt19937 rng(11);
  std::normal_distribution<double> normal(0, 1);
  const int count = 200000;
  std::vector<Eigen::Matrix3d> S(count);
  for (auto& s : S) {
    const Eigen::Matrix3d Q = Eigen::AngleAxisd(normal(rng), Eigen::Vector3d(normal(rng), normal(rng), normal(rng)).normalized())
                                  .toRotationMatrix();
    Eigen::Matrix3d noise;
    for (int i = 0; i < 9; ++i) noise(i) = normal(rng);
    s = Q * Eigen::Vector3d(1.0, 0.9, 1e-3).asDiagonal() + 0.05 * noise;  // a nearly planar one-ring
  }
  double sink = 0;
  const double fast = icomp_bench::median_seconds([&] { for (const auto& s : S) sink += icomp::closest_rotation(s)(0, 1); }, 3);
  const double svd = icomp_bench::median_seconds([&] { for (const auto& s : S) sink += icomp::closest_rotation_svd(s)(0, 1); }, 3);
  report.add("rotation_fit_closed_form", std::to_string(count) + " covariances", fast, 3,
             {{"microseconds_each", 1e6 * fast / count}, {"checksum", sink}});
  report.add("rotation_fit_jacobi_svd", std::to_string(count) + " covariances", svd, 3,
             {{"microseconds_each", 1e6 * svd / count}});
}

}  // namespace

int main() {
  icomp_bench::Report report;
  bench_rotation_fit(report);
  bench_sphere(report, 5, 0.30, 0.010);
  bench_sphere(report, 6, 1.6, 0.052);
  report.print();
  return 0;
}
