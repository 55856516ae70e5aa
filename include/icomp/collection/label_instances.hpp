// Label instances (§3 slots): a label whose faces form several patches (four legs, two ears)
// becomes several instances, named by where they sit in the canonical frame (+X left, +Y up,
// +Z front) and matched across meshes by position, so leg.front_left means the same leg everywhere.
#pragma once

#include <Eigen/Core>
#include <algorithm>
#include <cmath>
#include <limits>
#include <numeric>
#include <string>
#include <vector>

namespace icomp {

struct InstanceOptions {
  double side_margin = 0.15;      // |x| of a side instance must exceed this fraction of the group's spread
  int exhaustive_limit = 50000;   // assignments tried exhaustively; larger problems are matched greedily
  // A mesh whose label forms more patches than this is fragmented (a triangle soup, a noisy
  // segmentation), not a part layout: matching is quadratic in the patches, so it is left out of
  // that label's slots instead. Real part layouts stay far below (a centipede's legs).
  int max_instances = 64;
};

namespace instance_detail {

inline std::vector<std::string> ordinal_words(int n, bool vertical) {
  if (n == 1) return {""};
  if (n == 2) return vertical ? std::vector<std::string>{"upper", "lower"} : std::vector<std::string>{"front", "back"};
  if (n == 3) return vertical ? std::vector<std::string>{"upper", "middle", "lower"}
                              : std::vector<std::string>{"front", "middle", "back"};
  std::vector<std::string> w;
  for (int i = 0; i < n; ++i) w.push_back((vertical ? "level" : "row") + std::to_string(i + 1));
  return w;
}

// Orders `ids` along whichever of up (y) or front (z) spreads them most, first = highest/frontmost.
inline void order_names(const std::vector<Eigen::Vector3d>& c, const std::vector<int>& ids, std::vector<std::string>& out,
                        const std::string& suffix, bool& vertical) {
  auto spread = [&](int axis) {
    double lo = std::numeric_limits<double>::infinity(), hi = -lo;
    for (int i : ids) { lo = std::min(lo, c[i](axis)); hi = std::max(hi, c[i](axis)); }
    return hi - lo;
  };
  vertical = spread(1) > spread(2);
  const int axis = vertical ? 1 : 2;
  std::vector<int> sorted = ids;
  std::stable_sort(sorted.begin(), sorted.end(), [&](int a, int b) { return c[a](axis) > c[b](axis); });
  const auto words = ordinal_words(static_cast<int>(ids.size()), vertical);
  for (size_t r = 0; r < sorted.size(); ++r) {
    const std::string& w = words[r];
    out[sorted[r]] = w.empty() ? suffix : (suffix.empty() ? w : w + "_" + suffix);
  }
}

}  // namespace instance_detail

// Names for instance centroids given in the canonical frame: "left"/"right" when they split evenly
// across the symmetry plane x = 0, then front/middle/back (or upper/middle/lower, whichever axis
// separates them more) within each side: "front_left", "back_right", "left", "upper".
inline std::vector<std::string> instance_names(const std::vector<Eigen::Vector3d>& centroids,
                                               const InstanceOptions& options = {}) {
  const int n = static_cast<int>(centroids.size());
  std::vector<std::string> names(n);
  if (n <= 1) return names;
  double spread = 0;
  for (const auto& a : centroids)
    for (const auto& b : centroids) spread = std::max(spread, (a - b).norm());
  std::vector<int> left, right, all(n);
  std::iota(all.begin(), all.end(), 0);
  bool sided = n % 2 == 0;
  for (int i = 0; i < n && sided; ++i) {
    if (std::abs(centroids[i](0)) < options.side_margin * spread * 0.5) sided = false;
    (centroids[i](0) > 0 ? left : right).push_back(i);
  }
  bool vertical = false;
  if (sided && left.size() == right.size()) {
    instance_detail::order_names(centroids, left, names, "left", vertical);
    instance_detail::order_names(centroids, right, names, "right", vertical);
  } else {
    instance_detail::order_names(centroids, all, names, "", vertical);
  }
  // Two instances that landed on one name (an ordering tie) get numbered so names stay unique.
  for (int i = 0; i < n; ++i)
    for (int j = i + 1; j < n; ++j)
      if (names[i] == names[j]) names[j] += "_" + std::to_string(j + 1);
  return names;
}

// Assigns patches to instances minimising the summed cost (cost(i, p): instance i, patch p; e.g.
// squared distance of centroids). Returns, per patch, its instance, or -1 when there are more
// patches than instances and this one is left over. Exhaustive for small problems, greedy beyond.
inline std::vector<int> match_instances(const Eigen::MatrixXd& cost, const InstanceOptions& options = {}) {
  const int k = static_cast<int>(cost.rows()), n = static_cast<int>(cost.cols());
  std::vector<int> result(n, -1);
  if (k == 0 || n == 0) return result;
  const int take = std::min(k, n), big = std::max(k, n);
  double count = 1;  // injective maps from the smaller side into the bigger
  for (int i = 0; i < take; ++i) count *= big - i;
  if (take == 1 && count <= options.exhaustive_limit) {  // the search below, same order, without its O(big²)
    int best_j = -1;
    double best = std::numeric_limits<double>::infinity();
    for (int j = 0; j < big; ++j) {
      const double total = n >= k ? cost(0, j) : cost(j, 0);
      if (best_j < 0 || total < best - 1e-12 * (1 + std::abs(best))) { best = total; best_j = j; }
    }
    if (n >= k) result[best_j] = 0;
    else result[0] = best_j;
    return result;
  }
  if (count <= options.exhaustive_limit) {
    std::vector<int> perm(big);
    std::iota(perm.begin(), perm.end(), 0);
    double best = std::numeric_limits<double>::infinity();
    std::vector<int> best_perm;
    // Position i of perm pairs small-side element i with big-side element perm[i].
    do {
      double total = 0;
      for (int i = 0; i < take; ++i) total += n >= k ? cost(i, perm[i]) : cost(perm[i], i);
      if (best_perm.empty() || total < best - 1e-12 * (1 + std::abs(best))) { best = total; best_perm.assign(perm.begin(), perm.begin() + take); }
      std::reverse(perm.begin() + take, perm.end());  // skip orderings of the unused tail
    } while (std::next_permutation(perm.begin(), perm.end()));
    for (int i = 0; i < take; ++i) {
      if (n >= k) result[best_perm[i]] = i;
      else result[i] = best_perm[i];
    }
    return result;
  }
  std::vector<std::pair<double, std::pair<int, int>>> pairs;
  for (int i = 0; i < k; ++i)
    for (int p = 0; p < n; ++p) pairs.push_back({cost(i, p), {i, p}});
  std::sort(pairs.begin(), pairs.end());
  std::vector<char> used_instance(k, 0);
  for (const auto& [d, ip] : pairs) {
    if (used_instance[ip.first] || result[ip.second] >= 0) continue;
    used_instance[ip.first] = 1;
    result[ip.second] = ip.first;
  }
  return result;
}

}  // namespace icomp
