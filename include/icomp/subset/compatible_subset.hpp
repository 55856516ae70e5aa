// §7.4's most compatible subset: of N meshes, the k whose largest pairwise D_shape is smallest,
// by branch and bound (../shared/METHODS.md "Subset selection"), with the optional diversity term:
// score(S) = max_{i<j∈S} D(i,j) − μ·min_{i<j∈S} G(i,j), G a geometric difference of the meshes
// (shape_diversity.hpp), so that among equally compatible subsets the more varied one wins.
// Both parts only grow as S grows (the maximum rises, the minimum falls), which is what makes a
// partial subset's score a lower bound of every subset containing it.
#pragma once

#include <Eigen/Core>

#include <algorithm>
#include <cmath>
#include <limits>
#include <string>
#include <vector>

#include "icomp/core/error.hpp"

namespace icomp {

struct SubsetOptions {
  double diversity_weight = 0;        // μ (0: D_shape alone, as the paper's search)
  long long max_nodes = 200'000'000;  // search nodes before giving up the proof (best so far kept)
};

struct SubsetResult {
  std::vector<int> members;  // ascending mesh indices
  double score = 0;          // max D − μ·min G (max D alone when μ = 0)
  double max_dissimilarity = 0;
  double min_diversity = 0;  // over the members' pairs (0 without G)
  long long nodes = 0;       // branch-and-bound nodes visited
  long long complete = 0;    // complete subsets scored (brute force: all of them)
  bool optimal = true;       // false when max_nodes ran out first
};

namespace subset_detail {

// The two parts of a subset's score. For fewer than two members the maximum is 0 and the minimum
// the largest G of all (no pair yet: every later pair can only lower it).
inline void score_parts(const Eigen::MatrixXd& D, const Eigen::MatrixXd* G, const std::vector<int>& s, double g_max,
                        double& max_d, double& min_g) {
  max_d = 0;
  min_g = g_max;
  for (size_t i = 0; i < s.size(); ++i)
    for (size_t j = i + 1; j < s.size(); ++j) {
      max_d = std::max(max_d, D(s[i], s[j]));
      if (G) min_g = std::min(min_g, (*G)(s[i], s[j]));
    }
}

inline Status check_inputs(const Eigen::MatrixXd& D, int k, const Eigen::MatrixXd* G, const SubsetOptions& options) {
  const Eigen::Index n = D.rows();
  if (D.cols() != n) return make_error(ErrorCode::InvalidArgument, "the dissimilarity matrix is not square");
  if (k < 1 || k > n)
    return make_error(ErrorCode::InvalidArgument, "subset size " + std::to_string(k) + " is not in 1.." + std::to_string(n));
  for (Eigen::Index i = 0; i < n; ++i)
    for (Eigen::Index j = 0; j < n; ++j)
      if (std::isnan(D(i, j)) || D(i, j) < 0 || D(i, j) != D(j, i))
        return make_error(ErrorCode::InvalidArgument, "the dissimilarity matrix must be symmetric and ≥ 0 (entry " +
                                                          std::to_string(i) + ", " + std::to_string(j) + ")");
  if (G && (G->rows() != n || G->cols() != n || !G->allFinite()))
    return make_error(ErrorCode::InvalidArgument, "the diversity matrix must be finite and as large as the dissimilarity matrix");
  if (!(options.diversity_weight >= 0) || !std::isfinite(options.diversity_weight))
    return make_error(ErrorCode::InvalidArgument, "the diversity weight must be finite and ≥ 0");
  return {};
}

inline double largest_entry(const Eigen::MatrixXd* G) { return G && G->size() ? G->maxCoeff() : 0.0; }

}  // namespace subset_detail

// Branch and bound over meshes in index order (take i, then leave it). A partial subset S with r
// members still to choose from the meshes after i is pruned when
//   max(max D(S), the r-th smallest over candidates c of max_{x∈S} D(x, c)) − μ·min G(S)
// is worse than the best complete subset so far (seeded by a greedy pick from every start). Ties
// go to the lexicographically smallest member list, so the answer is unique.
inline Expected<SubsetResult> most_compatible_subset(const Eigen::MatrixXd& D, int k, const SubsetOptions& options = {},
                                                     const Eigen::MatrixXd* G = nullptr) {
  using namespace subset_detail;
  ICOMP_TRY(check_inputs(D, k, G, options));
  const int n = static_cast<int>(D.rows());
  const double mu = G ? options.diversity_weight : 0.0, g_max = largest_entry(G);
  auto score_of = [&](const std::vector<int>& s, double& max_d, double& min_g) {
    score_parts(D, G, s, g_max, max_d, min_g);
    return max_d - mu * min_g;
  };
  SubsetResult best;
  best.score = std::numeric_limits<double>::infinity();
  bool found_by_search = false;
  auto offer = [&](std::vector<int> s, bool from_search) {
    std::sort(s.begin(), s.end());
    double max_d, min_g;
    const double score = score_of(s, max_d, min_g);
    if (score < best.score || (score == best.score && (best.members.empty() || s < best.members))) {
      best.members = s;
      best.score = score;
      best.max_dissimilarity = max_d;
      best.min_diversity = G ? min_g : 0.0;
      found_by_search = from_search;
    }
  };
  // Greedy seed: from each start, add the mesh that keeps the score lowest.
  for (int start = 0; start < n; ++start) {
    std::vector<int> s{start};
    std::vector<char> in(n, 0);
    in[start] = 1;
    while (static_cast<int>(s.size()) < k) {
      int pick = -1;
      double pick_score = 0;
      for (int c = 0; c < n; ++c) {
        if (in[c]) continue;
        s.push_back(c);
        double max_d, min_g;
        const double score = score_of(s, max_d, min_g);
        s.pop_back();
        if (pick < 0 || score < pick_score) { pick = c; pick_score = score; }
      }
      s.push_back(pick);
      in[pick] = 1;
    }
    offer(s, false);
  }

  std::vector<int> chosen;
  std::vector<double> costs;
  long long nodes = 0;
  bool out_of_nodes = false;
  // chosen: the partial subset; next: the first mesh still to decide; max_d, min_g: its parts.
  auto search = [&](auto&& self, int next, double max_d, double min_g) -> void {
    if (out_of_nodes) return;
    if (++nodes > options.max_nodes) { out_of_nodes = true; return; }
    const int need = k - static_cast<int>(chosen.size());
    if (need == 0) {
      ++best.complete;
      offer(chosen, true);
      return;
    }
    if (n - next < need) return;
    double bound = max_d;
    if (!chosen.empty()) {
      costs.clear();
      for (int c = next; c < n; ++c) {
        double cost = 0;
        for (int x : chosen) cost = std::max(cost, D(x, c));
        costs.push_back(cost);
      }
      std::nth_element(costs.begin(), costs.begin() + (need - 1), costs.end());
      bound = std::max(bound, costs[need - 1]);
    }
    const double lower = bound - mu * min_g;
    // Equal to the best is still worth a look while that best came from the greedy seed: the
    // search meets subsets in lexicographic order, so a later equal one can only be larger.
    if (lower > best.score || (lower == best.score && found_by_search)) return;
    double take_max = max_d, take_min = min_g;
    for (int x : chosen) {
      take_max = std::max(take_max, D(x, next));
      if (G) take_min = std::min(take_min, (*G)(x, next));
    }
    chosen.push_back(next);
    self(self, next + 1, take_max, take_min);
    chosen.pop_back();
    self(self, next + 1, max_d, min_g);
  };
  search(search, 0, 0.0, g_max);
  best.nodes = nodes;
  best.optimal = !out_of_nodes;
  return best;
}

// Every k-subset, scored as above: the test's independent answer (n ≤ 25).
inline Expected<SubsetResult> brute_force_subset(const Eigen::MatrixXd& D, int k, const SubsetOptions& options = {},
                                                 const Eigen::MatrixXd* G = nullptr) {
  using namespace subset_detail;
  ICOMP_TRY(check_inputs(D, k, G, options));
  const int n = static_cast<int>(D.rows());
  if (n > 25) return make_error(ErrorCode::InvalidArgument, "brute force is for at most 25 meshes");
  const double mu = G ? options.diversity_weight : 0.0, g_max = largest_entry(G);
  SubsetResult best;
  best.score = std::numeric_limits<double>::infinity();
  // Masks with k bits in increasing member-list order: the first k indices, then std::prev_permutation
  // of a "k ones then zeros" pattern walks the subsets lexicographically.
  std::vector<char> pattern(n, 0);
  std::fill(pattern.begin(), pattern.begin() + k, 1);
  do {
    std::vector<int> s;
    for (int i = 0; i < n; ++i)
      if (pattern[i]) s.push_back(i);
    double max_d, min_g;
    score_parts(D, G, s, g_max, max_d, min_g);
    const double score = max_d - mu * min_g;
    ++best.nodes;
    ++best.complete;
    if (score < best.score || best.members.empty()) {
      best.members = s;
      best.score = score;
      best.max_dissimilarity = max_d;
      best.min_diversity = G ? min_g : 0.0;
    }
  } while (std::prev_permutation(pattern.begin(), pattern.end()));
  return best;
}

}  // namespace icomp
