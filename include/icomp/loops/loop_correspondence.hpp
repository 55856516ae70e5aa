// Loop correspondence (§5.1 → §5.2): each individual loop vertex written as a fixed combination
// α v_k + (1 − α) v_{k+1} of two consecutive common-loop vertices, read off the §5.1 parameters:
// the vertex's own arclength parameter on its loop falls between t[m,k] and t[m,k+1]. Going by
// parameter (not by nearest point) keeps the combinations in loop order, so a loop can never fold
// back on the common curve.
#pragma once

#include <Eigen/Core>
#include <cmath>
#include <string>
#include <vector>

#include "icomp/core/error.hpp"

namespace icomp {

struct LoopCorrespondence {
  std::vector<int> segment;   // per loop vertex: k
  std::vector<double> alpha;  // per loop vertex: weight of v_k (1 at t[m,k], 0 at t[m,k+1])
};

// loop: #L by 3 loop vertex positions in order (any frame: only lengths matter);
// t: the K §5.1 parameters of this loop (normalized arclength from vertex 0, cyclically increasing).
inline Expected<LoopCorrespondence> correspond_by_arclength(const Eigen::MatrixXd& loop, const Eigen::VectorXd& t,
                                                            const std::string& who) {
  const Eigen::Index L = loop.rows(), K = t.size();
  if (L < 3 || K < 3)
    return make_error(ErrorCode::InvalidArgument, who + ": a loop and its common loop need at least 3 vertices each");
  auto frac = [](double x) { return x - std::floor(x); };
  std::vector<double> s(L, 0.0);
  double total = 0;
  for (Eigen::Index i = 1; i <= L; ++i) {
    total += (loop.row(i % L) - loop.row(i - 1)).norm();
    if (i < L) s[i] = total;
  }
  if (!(total > 0)) return make_error(ErrorCode::InvalidArgument, who + ": the loop has zero length");
  // Cyclically increasing parameters split the period into gaps that sum to exactly one turn.
  std::vector<double> gap(K);
  double turns = 0;
  for (Eigen::Index k = 0; k < K; ++k) turns += gap[k] = frac(t((k + 1) % K) - t(k));
  if (!t.allFinite() || std::abs(turns - 1.0) > 1e-9)
    return make_error(ErrorCode::Numerical, who + ": the common loop parameters are not increasing");
  LoopCorrespondence out;
  for (Eigen::Index i = 0; i < L; ++i) {
    const double si = s[i] / total;
    // A vertex on a parameter (t often sits exactly on a loop vertex) can round into no gap at
    // all; it then belongs to the gap it overshoots least, at that gap's end.
    int best = -1;
    double best_alpha = 0, least_excess = 1e-9;
    for (Eigen::Index k = 0; k < K; ++k) {
      const double along = frac(si - t(k));
      if (gap[k] > 0 && along < gap[k]) { best = static_cast<int>(k); best_alpha = 1.0 - along / gap[k]; break; }
      if (along - gap[k] < least_excess) { least_excess = along - gap[k]; best = static_cast<int>(k); best_alpha = 0.0; }
    }
    if (best < 0) return make_error(ErrorCode::Numerical, who + ": the common loop parameters are not increasing");
    out.segment.push_back(best);
    out.alpha.push_back(best_alpha);
  }
  return out;
}

}  // namespace icomp
