// The diversity term of §7.4 (after Chaudhuri & Koltun 2010: among compatible subsets prefer
// varied ones): G(m, n), how different two whole shapes are, as the distance between their D2
// shape distributions (Osada et al. 2002: the histogram of distances between random surface point
// pairs, over the mean distance, so scale does not count). G is half the L1 distance of the
// histograms: 0 for equal distributions, 1 for disjoint ones.
#pragma once

#include <Eigen/Core>

#include <algorithm>
#include <cstdint>
#include <vector>

#include "icomp/core/mesh.hpp"
#include "icomp/core/splitmix.hpp"

namespace icomp {

struct ShapeDistributionOptions {
  int points = 1024;     // surface samples (area-weighted)
  int pairs = 65536;     // point pairs
  int bins = 64;         // over [0, max_ratio] of the mean distance
  double max_ratio = 3.0;
  uint64_t seed = 1;     // same seed, same histogram: the sampling is platform-independent
};

// The D2 histogram of a mesh (sums to 1); empty for a mesh without area.
inline Eigen::VectorXd shape_distribution(const Mesh& mesh, const ShapeDistributionOptions& options = {}) {
  const int nf = mesh.num_faces();
  std::vector<double> cumulative(nf);
  double total = 0;
  for (int f = 0; f < nf; ++f) {
    const Eigen::Vector3d a = mesh.V.row(mesh.F(f, 0)), b = mesh.V.row(mesh.F(f, 1)), c = mesh.V.row(mesh.F(f, 2));
    total += 0.5 * (b - a).cross(c - a).norm();
    cumulative[f] = total;
  }
  if (!(total > 0) || options.points < 2 || options.pairs < 1 || options.bins < 1) return {};
  SplitMix64 random{options.seed};
  Eigen::MatrixXd points(options.points, 3);
  for (int i = 0; i < options.points; ++i) {
    const double pick = random.uniform(0, 1) * total;
    const int f = std::min(nf - 1, static_cast<int>(std::upper_bound(cumulative.begin(), cumulative.end(), pick) - cumulative.begin()));
    double u = random.uniform(0, 1), v = random.uniform(0, 1);
    if (u + v > 1) { u = 1 - u; v = 1 - v; }
    points.row(i) = (1 - u - v) * mesh.V.row(mesh.F(f, 0)) + u * mesh.V.row(mesh.F(f, 1)) + v * mesh.V.row(mesh.F(f, 2));
  }
  std::vector<double> distances(options.pairs);
  double mean = 0;
  for (double& d : distances) {
    const int i = static_cast<int>(random.next() % static_cast<uint64_t>(options.points));
    const int j = static_cast<int>(random.next() % static_cast<uint64_t>(options.points));
    d = (points.row(i) - points.row(j)).norm();
    mean += d;
  }
  mean /= options.pairs;
  Eigen::VectorXd histogram = Eigen::VectorXd::Zero(options.bins);
  if (!(mean > 0)) return {};
  for (double d : distances) {
    const int bin = std::min(options.bins - 1, static_cast<int>(d / mean / options.max_ratio * options.bins));
    histogram(bin) += 1.0 / options.pairs;
  }
  return histogram;
}

// G for every pair of meshes (#meshes square, symmetric, zero diagonal).
inline Eigen::MatrixXd shape_diversity_matrix(const std::vector<Mesh>& meshes, const ShapeDistributionOptions& options = {}) {
  const int n = static_cast<int>(meshes.size());
  std::vector<Eigen::VectorXd> histograms;
  for (const Mesh& m : meshes) histograms.push_back(shape_distribution(m, options));
  Eigen::MatrixXd G = Eigen::MatrixXd::Zero(n, n);
  for (int a = 0; a < n; ++a)
    for (int b = a + 1; b < n; ++b) {
      const bool both = histograms[a].size() && histograms[b].size();
      G(a, b) = G(b, a) = both ? 0.5 * (histograms[a] - histograms[b]).cwiseAbs().sum() : 0.0;
    }
  return G;
}

}  // namespace icomp
