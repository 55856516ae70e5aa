// §7.4's pair dissimilarity of two meshes: D_shape(m, n) = mean over the borders both have of the
// smallest D(c_p, c_q) + D(c_q, c_p) over contours in their §4 zones, found by the §4 flow run on
// the pair alone (contour_flow.hpp). The pair list can be split into shards (shard_pairs) that
// any machine computes on its own: a pair's value depends on the two meshes and the collection's
// per-border λ only, never on which other pairs ran, so shards merge to the same numbers.
#pragma once

#include <Eigen/Core>

#include <algorithm>
#include <atomic>
#include <cstdint>
#include <cstdio>
#include <limits>
#include <mutex>
#include <string>
#include <utility>
#include <vector>

#include "icomp/build_types.hpp"
#include "icomp/collection/collection.hpp"
#include "icomp/contour/contour_flow.hpp"
#include "icomp/contour/contour_stage.hpp"
#include "icomp/core/parallel.hpp"
#include "icomp/core/progress.hpp"
#include "icomp/staged_meshes.hpp"

namespace icomp {

// What every pair shares: the staged meshes, every border's sides and §4 zone per mesh, and one
// λ per border for the whole collection (α times the median loop diagonal over all its meshes), so
// values of different pairs are comparable.
struct DissimilaritySetup {
  StagedMeshes staged;
  contour_stage_detail::BorderZones zones;
  std::vector<double> lambda;  // per staged border
};

struct BorderDissimilarity {
  int border = -1;       // index into DissimilaritySetup::staged.borders
  double value = 0;      // min over the zones' contours of D(c_p,c_q) + D(c_q,c_p) + 2λ (≥ 0; 0 for equal loops)
  bool flow_failed = false;  // §4 could not run on this pair; value is the original borders'
};

struct PairDissimilarity {
  int a = -1, b = -1;
  // Mean of `borders`' values; +infinity when the two meshes share no border (they cannot form a kit).
  double d_shape = std::numeric_limits<double>::infinity();
  std::vector<BorderDissimilarity> borders;
};

// D's normal term is −λ·n_p·n_q, so D(c, c) = −λ: adding 2λ per border makes D_shape zero for a mesh
// against itself and never negative, which the subset's maximum needs to mean "least alike".
inline Expected<DissimilaritySetup> prepare_shape_dissimilarity(const Collection& collection, BuildOptions options,
                                                                std::vector<Problem>& warnings, const Progress& progress = {}) {
  if (!collection.buildable()) return make_error(ErrorCode::InvalidArgument, "the collection cannot be built (icomp inspect says why)");
  options.contour.optimize = true;
  DissimilaritySetup setup;
  ICOMP_TRY_ASSIGN(setup.staged, staged_meshes(collection, options, warnings));
  ICOMP_TRY_ASSIGN(setup.zones, contour_stage_detail::border_zones(collection, setup.staged, options, progress));
  for (const Border& border : setup.staged.borders) {
    std::vector<double> diagonals;
    for (size_t m = 0; m < border.loops.size(); ++m) {
      const std::vector<int>& loop = border.loops[m];
      if (loop.empty()) continue;
      Eigen::MatrixXd points(loop.size(), 3);
      for (size_t k = 0; k < loop.size(); ++k) points.row(k) = collection.meshes[m].V.row(loop[k]);
      diagonals.push_back(bounding_box_diagonal(points));
    }
    setup.lambda.push_back(options.contour.alpha * contour_detail::median(diagonals));
  }
  return setup;
}

// D_shape of meshes a and b (in that order; the flow is symmetric in its contours).
inline Expected<PairDissimilarity> pair_shape_dissimilarity(const Collection& collection, const DissimilaritySetup& setup,
                                                            const BuildOptions& options, int a, int b) {
  const int num_meshes = static_cast<int>(collection.meshes.size());
  if (a < 0 || b < 0 || a >= num_meshes || b >= num_meshes)
    return make_error(ErrorCode::InvalidArgument, "pair (" + std::to_string(a) + ", " + std::to_string(b) + ") is out of range");
  PairDissimilarity out;
  out.a = a;
  out.b = b;
  double sum = 0;
  const std::vector<Border>& borders = setup.staged.borders;
  for (size_t bi = 0; bi < borders.size(); ++bi) {
    const Border& border = borders[bi];
    if (border.loops[a].empty() || border.loops[b].empty()) continue;
    std::vector<ContourInput> inputs;
    for (int m : {a, b}) {
      inputs.emplace_back(collection.meshes[m], setup.zones.sides[bi][m], border.loops[m]);
      inputs.back().zone_faces = setup.zones.zones[bi][m];
      inputs.back().topology = &setup.staged.topology[m];
    }
    ContourOptions contour = options.contour;
    contour.optimize = true;
    contour.border_name = "border '" + border.name + "' of " + collection.mesh_id(a) + " and " + collection.mesh_id(b);
    contour.fixed_lambda = setup.lambda[bi];
    contour.measure_only = true;
    BorderDissimilarity d;
    d.border = static_cast<int>(bi);
    Expected<BorderContours> flow = optimize_border_contours(inputs, contour);
    if (!flow) {
      if (flow.error().code == ErrorCode::Cancelled) return flow.error();
      // A zone the flow cannot start in (as in a build, which then keeps the borders): the
      // original borders are still contours of the zones, so their value bounds the minimum.
      contour.optimize = false;
      d.flow_failed = true;
      ICOMP_TRY_ASSIGN(flow, optimize_border_contours(inputs, contour));
    }
    // The original loops are contours of the zones too; the flow descends E_dis plus a length
    // term, so its end may be the worse of the two in E_dis alone.
    d.value = std::max(0.0, std::min(flow->energy_before, flow->energy_after) + 2 * setup.lambda[bi]);
    sum += d.value;
    out.borders.push_back(d);
  }
  if (!out.borders.empty()) out.d_shape = sum / static_cast<double>(out.borders.size());
  return out;
}

// The pairs (a < b) of num_meshes meshes in row order, and of them shard `shard` of `shards`: every
// shards-th pair from the shard-th, so every shard gets near the same share of rows long and short.
inline std::vector<std::pair<int, int>> shard_pairs(int num_meshes, int shard = 0, int shards = 1) {
  std::vector<std::pair<int, int>> out;
  long long k = 0;
  for (int a = 0; a < num_meshes; ++a)
    for (int b = a + 1; b < num_meshes; ++b, ++k)
      if (k % shards == shard) out.emplace_back(a, b);
  return out;
}

// D_shape of each pair, on up to `threads` threads (results in the pairs' order whatever the count).
// Progress: stage "pairs", the fraction of pairs done.
inline Expected<std::vector<PairDissimilarity>> shape_dissimilarities(const Collection& collection, const DissimilaritySetup& setup,
                                                                      const BuildOptions& options,
                                                                      const std::vector<std::pair<int, int>>& pairs,
                                                                      const Progress& progress = {}) {
  std::vector<Expected<PairDissimilarity>> results(pairs.size(), make_error(ErrorCode::Cancelled, "not run"));
  std::atomic<int> done{0};
  std::atomic<bool> cancelled{false};
  ICOMP_TRY(progress.report("pairs", 0.0));
  // The callback is called from one thread at a time: the worker that finished the pair reports.
  std::mutex report_mutex;
  parallel_for(static_cast<int>(pairs.size()), std::max(1, options.threads), [&](int i) {
    if (cancelled) return;
    results[i] = pair_shape_dissimilarity(collection, setup, options, pairs[i].first, pairs[i].second);
    const int finished = ++done;
    std::lock_guard<std::mutex> lock(report_mutex);
    if (!progress.report("pairs", double(finished) / double(pairs.size()))) cancelled = true;
  });
  if (cancelled) return make_error(ErrorCode::Cancelled, "cancelled during pairs");
  std::vector<PairDissimilarity> out;
  for (auto& r : results) {
    if (!r) return r.error();
    out.push_back(std::move(*r));
  }
  return out;
}

// Identifies what a shard was computed from: the aligned meshes, their slots and border loops and
// the §4 options that change D. Shards of different inputs must not be merged.
inline std::string dissimilarity_fingerprint(const Collection& collection, const ContourOptions& contour) {
  uint64_t h = 1469598103934665603ull;  // FNV-1a, 64 bits
  auto bytes = [&h](const void* data, size_t n) {
    const unsigned char* p = static_cast<const unsigned char*>(data);
    for (size_t i = 0; i < n; ++i) h = (h ^ p[i]) * 1099511628211ull;
  };
  auto number = [&](double v) { bytes(&v, sizeof v); };
  auto integer = [&](long long v) { bytes(&v, sizeof v); };
  auto text = [&](const std::string& s) {
    integer(static_cast<long long>(s.size()));
    bytes(s.data(), s.size());
  };
  for (int m = 0; m < static_cast<int>(collection.meshes.size()); ++m) {
    const Mesh& mesh = collection.meshes[m];
    text(collection.mesh_id(m));
    for (Eigen::Index i = 0; i < mesh.V.size(); ++i) number(mesh.V.data()[i]);
    for (Eigen::Index i = 0; i < mesh.F.size(); ++i) integer(mesh.F.data()[i]);
    for (Eigen::Index i = 0; i < collection.face_slot[m].size(); ++i) integer(collection.face_slot[m](i));
  }
  for (const Border& b : collection.borders) {
    text(b.name);
    for (const std::vector<int>& loop : b.loops) {
      integer(static_cast<long long>(loop.size()));
      for (int v : loop) integer(v);
    }
  }
  for (int k = 0; k < 3; ++k) {
    number(contour.frame.up(k));
    number(contour.frame.fallback_up(k));
  }
  for (double v : {contour.alpha, contour.zone.area_fraction, contour.zone.distance, contour.frame.parallel_threshold, contour.stop_improvement, contour.initial_step, contour.max_step,
                   contour.min_step, contour.step_growth, contour.step_shrink, contour.smoothness})
    number(v);
  for (long long v : {contour.sample_count, contour.stop_window, contour.max_iterations}) integer(v);
  char hex[17];
  std::snprintf(hex, sizeof hex, "%016llx", static_cast<unsigned long long>(h));
  return hex;
}

}  // namespace icomp
