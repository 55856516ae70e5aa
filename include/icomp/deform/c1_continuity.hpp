// C1 continuity deformation (§7.1): after the joint refinement, the surface normals of every mesh
// at a border are averaged (in the common loop's frame, sampled uniformly along the common loop),
// and a band around each loop is re-deformed by ARAP with the loop cells' rotations prescribed to
// turn each loop vertex's normal to that target, so any two interchanged parts meet with matching
// normals. Loop vertex positions stay exactly where the refinement put them.
#pragma once

#include <Eigen/Core>
#include <Eigen/Geometry>
#include <algorithm>
#include <cmath>
#include <limits>
#include <string>
#include <vector>

#include "icomp/core/error.hpp"
#include "icomp/core/mesh.hpp"
#include "icomp/core/rotation_between.hpp"
#include "icomp/core/topology.hpp"
#include "icomp/deform/arap.hpp"
#include "icomp/deform/joint_refinement.hpp"

namespace icomp {

struct C1Options {
  int samples = 64;           // uniformly spaced samples along each common loop (§7.1)
  double band_width = 0.15;   // vertices nearer than this fraction of the bbox diagonal to a loop vertex move;
                              // the paper propagates frames over the whole part, we keep far regions fixed
  double ring_weight = 10.0;  // multiplies the painted weight of the loop cells whose rotation is prescribed
  int passes = 3;             // prescribe-and-solve rounds toward the same target normals
  ArapOptions arap;           // the band deformation
};

struct C1Result {
  std::vector<Eigen::MatrixXd> V;          // per mesh: #V by 3
  std::vector<double> seam_angle_before;   // per border: mean angle (radians) between side-0 and side-1
  std::vector<double> seam_angle_after;    //   normals of different meshes across the seam
  std::vector<double> max_loop_mismatch;   // per border, as in JointRefinementResult
  std::vector<double> max_change;          // per mesh: max ‖V_after − V_before‖ / rest bbox diagonal
};

namespace c1_detail {

// Per loop vertex of a binding: its arclength parameter τ ∈ [0, 1) on the closed common loop.
inline std::vector<double> loop_parameters(const LoopBinding& binding, const Eigen::MatrixXd& loop) {
  const Eigen::Index K = loop.rows();
  std::vector<double> cumulative(K + 1, 0.0);
  for (Eigen::Index k = 0; k < K; ++k) cumulative[k + 1] = cumulative[k] + (loop.row((k + 1) % K) - loop.row(k)).norm();
  std::vector<double> tau;
  for (size_t i = 0; i < binding.vertices.size(); ++i) {
    const int k = binding.segment[i];
    const double t = cumulative[k] + (1 - binding.alpha[i]) * (cumulative[k + 1] - cumulative[k]);
    tau.push_back(std::fmod(t / cumulative[K], 1.0));
  }
  return tau;
}

// Linear interpolation, cyclic in τ, of unit vectors given at parameters tau (any order).
struct CyclicInterpolant {
  std::vector<double> tau;
  std::vector<Eigen::Vector3d> value;

  CyclicInterpolant(const std::vector<double>& t, const std::vector<Eigen::Vector3d>& v) {
    std::vector<size_t> order(t.size());
    for (size_t i = 0; i < order.size(); ++i) order[i] = i;
    std::stable_sort(order.begin(), order.end(), [&](size_t a, size_t b) { return t[a] < t[b]; });
    for (size_t i : order) {
      tau.push_back(t[i]);
      value.push_back(v[i]);
    }
  }
  Eigen::Vector3d operator()(double x) const {
    const size_t n = tau.size();
    const size_t hi = static_cast<size_t>(std::upper_bound(tau.begin(), tau.end(), x) - tau.begin());
    const size_t a = (hi + n - 1) % n, b = hi % n;
    double span = tau[b] - tau[a], offset = x - tau[a];
    if (span <= 0) span += 1;
    if (offset < 0) offset += 1;
    const double f = span > 0 ? std::clamp(offset / span, 0.0, 1.0) : 0.0;
    return ((1 - f) * value[a] + f * value[b]).normalized();
  }
};

// Per loop vertex, the surface normal on side 0 (left of the loop direction, seen from outside) and
// side 1: the area-weighted normal of the faces on that side of its two loop edges. Using only the
// faces sharing a loop edge makes the two sides agree on a smooth surface, whatever the
// triangulation; weighting by area keeps a thin face's unsteady normal from dominating.
inline void side_normals(const Eigen::MatrixXd& V, const Eigen::MatrixXi& F, const Topology& topology,
                         const std::vector<int>& loop, std::vector<Eigen::Vector3d>& side0,
                         std::vector<Eigen::Vector3d>& side1) {
  const int L = static_cast<int>(loop.size());
  std::vector<Eigen::Vector3d> left(L, Eigen::Vector3d::Zero()), right(L, Eigen::Vector3d::Zero());
  for (int i = 0; i < L; ++i) {
    const int a = loop[i], b = loop[(i + 1) % L];
    const int e = topology.edge_between(a, b);
    if (e < 0) continue;
    for (int side = 0; side < 2; ++side) {
      const int f = topology.EF(e, side);
      if (f < 0) continue;
      const Eigen::Vector3d p = V.row(F(f, 0)), q = V.row(F(f, 1)), r = V.row(F(f, 2));
      const Eigen::Vector3d normal = (q - p).cross(r - p);
      bool forward = false;  // the face runs a → b: it lies on the left
      for (int c = 0; c < 3; ++c) forward = forward || (F(f, c) == a && F(f, (c + 1) % 3) == b);
      (forward ? left[i] : right[i]) = normal;
    }
  }
  side0.resize(L);
  side1.resize(L);
  for (int i = 0; i < L; ++i) {
    side0[i] = (left[i] + left[(i + L - 1) % L]).normalized();
    side1[i] = (right[i] + right[(i + L - 1) % L]).normalized();
  }
}

}  // namespace c1_detail

// Per border: the mean, over `samples` uniform samples of the common loop and over all ordered pairs
// (m, n) of different meshes having the border, of the angle between mesh m's side-0 normal and
// mesh n's side-1 normal, compared in the common loop frame (a border with one mesh compares its
// own two sides). V: per mesh #V by 3; motions: per binding (local frame → mesh).
inline std::vector<double> seam_angles(const std::vector<JointMesh>& meshes, const std::vector<Topology>& topology,
                                       const std::vector<Eigen::MatrixXd>& V,
                                       const std::vector<Eigen::MatrixXd>& common_loops,
                                       const std::vector<LoopBinding>& bindings,
                                       const std::vector<RigidMotion>& motions, int samples) {
  std::vector<double> angle(common_loops.size(), 0.0);
  for (size_t b = 0; b < common_loops.size(); ++b) {
    std::vector<c1_detail::CyclicInterpolant> side0, side1;
    for (size_t q = 0; q < bindings.size(); ++q) {
      if (bindings[q].border != static_cast<int>(b)) continue;
      const int m = bindings[q].mesh;
      std::vector<Eigen::Vector3d> n0, n1;
      c1_detail::side_normals(V[m], meshes[m].F, topology[m], bindings[q].vertices, n0, n1);
      for (auto& n : n0) n = motions[q].R.transpose() * n;
      for (auto& n : n1) n = motions[q].R.transpose() * n;
      const std::vector<double> tau = c1_detail::loop_parameters(bindings[q], common_loops[b]);
      side0.emplace_back(tau, n0);
      side1.emplace_back(tau, n1);
    }
    const size_t count = side0.size();
    if (count == 0) continue;
    double sum = 0;
    int terms = 0;
    for (int s = 0; s < samples; ++s) {
      const double tau = (s + 0.5) / samples;
      for (size_t p = 0; p < count; ++p)
        for (size_t r = 0; r < count; ++r) {
          if (p == r && count > 1) continue;
          const double c = std::clamp(side0[p](tau).dot(side1[r](tau)), -1.0, 1.0);
          sum += std::acos(c);
          ++terms;
        }
    }
    angle[b] = sum / terms;
  }
  return angle;
}

inline std::vector<Topology> mesh_topologies(const std::vector<JointMesh>& meshes) {
  std::vector<Topology> topology;
  for (const JointMesh& mesh : meshes) topology.push_back(build_topology(mesh.F, static_cast<int>(mesh.V.rows())));
  return topology;
}

inline std::vector<double> seam_angles(const std::vector<JointMesh>& meshes, const std::vector<Eigen::MatrixXd>& V,
                                       const std::vector<Eigen::MatrixXd>& common_loops,
                                       const std::vector<LoopBinding>& bindings,
                                       const std::vector<RigidMotion>& motions, int samples) {
  return seam_angles(meshes, mesh_topologies(meshes), V, common_loops, bindings, motions, samples);
}

namespace c1_detail {

inline void measure(C1Result& result, const std::vector<JointMesh>& meshes, const std::vector<Topology>& topology,
                    const std::vector<LoopBinding>& bindings, const JointRefinementResult& refined, int samples) {
  const std::vector<Eigen::MatrixXd>& loops = refined.common_loops;
  result.seam_angle_after = seam_angles(meshes, topology, result.V, loops, bindings, refined.motions, samples);
  result.max_loop_mismatch.assign(loops.size(), 0.0);
  for (size_t q = 0; q < bindings.size(); ++q) {
    const int m = bindings[q].mesh, b = bindings[q].border;
    result.max_loop_mismatch[b] = std::max(result.max_loop_mismatch[b],
                                           loop_mismatch(bindings[q], loops[b], result.V[m], bounding_box_diagonal(meshes[m].V)));
  }
}

}  // namespace c1_detail

// meshes and bindings as given to joint_refinement; refined: its result.
// `earlier`: a result of this call on the same meshes, bindings and refinement in which only the
// meshes `again` have since changed (their pose weights); every other mesh takes its band from
// `earlier` instead of being solved again, with the same result (each mesh's band is solved alone).
inline Expected<C1Result> c1_continuity(const std::vector<JointMesh>& meshes, const std::vector<LoopBinding>& bindings,
                                        const JointRefinementResult& refined, const C1Options& options = {},
                                        const C1Result* earlier = nullptr, const std::vector<int>& again = {}) {
  if (options.samples < 1 || options.passes < 1 || !(options.band_width > 0) || !(options.ring_weight > 0))
    return make_error(ErrorCode::InvalidArgument, "c1 continuity: samples, passes, band_width and ring_weight must be positive");
  if (refined.V.size() != meshes.size() || refined.motions.size() != bindings.size())
    return make_error(ErrorCode::InvalidArgument, "c1 continuity: the refinement result does not match the meshes and bindings");
  if (earlier && (earlier->V.size() != meshes.size() || earlier->max_change.size() != meshes.size()))
    return make_error(ErrorCode::InvalidArgument, "c1 continuity: the earlier result does not match the meshes");
  const std::vector<Eigen::MatrixXd>& loops = refined.common_loops;
  const int num_meshes = static_cast<int>(meshes.size());
  C1Result result;
  const std::vector<Topology> topology = mesh_topologies(meshes);
  result.seam_angle_before = seam_angles(meshes, topology, refined.V, loops, bindings, refined.motions, options.samples);

  // Target normals per border, in the common frame, as a function of the loop parameter τ.
  std::vector<std::vector<Eigen::Vector3d>> target_samples(loops.size(), std::vector<Eigen::Vector3d>(options.samples, Eigen::Vector3d::Zero()));
  std::vector<std::vector<double>> tau(bindings.size());
  for (size_t q = 0; q < bindings.size(); ++q) {
    const int m = bindings[q].mesh, b = bindings[q].border;
    std::vector<Eigen::Vector3d> n0, n1;
    c1_detail::side_normals(refined.V[m], meshes[m].F, topology[m], bindings[q].vertices, n0, n1);
    std::vector<Eigen::Vector3d> local;
    for (size_t i = 0; i < n0.size(); ++i) local.push_back(refined.motions[q].R.transpose() * (n0[i] + n1[i]).normalized());
    tau[q] = c1_detail::loop_parameters(bindings[q], loops[b]);
    const c1_detail::CyclicInterpolant normal(tau[q], local);
    for (int s = 0; s < options.samples; ++s) target_samples[b][s] += normal((s + 0.5) / options.samples);
  }
  std::vector<double> sample_tau(options.samples);
  for (int s = 0; s < options.samples; ++s) sample_tau[s] = (s + 0.5) / options.samples;

  result.V = refined.V;
  for (int m = 0; m < num_meshes; ++m) {
    std::vector<int> mesh_bindings;
    for (size_t q = 0; q < bindings.size(); ++q)
      if (bindings[q].mesh == m) mesh_bindings.push_back(static_cast<int>(q));
    if (mesh_bindings.empty()) {
      result.max_change.push_back(0);
      continue;
    }
    if (earlier && std::find(again.begin(), again.end(), m) == again.end()) {
      result.max_change.push_back(earlier->max_change[m]);
      result.V[m] = earlier->V[m];
      continue;
    }
    const Eigen::MatrixXd& U = refined.V[m];
    const int n = static_cast<int>(U.rows());
    const double diagonal = bounding_box_diagonal(meshes[m].V);
    // Hard: every loop vertex, and everything farther than the band from all loop vertices.
    std::vector<char> on_loop(n, 0);
    std::vector<int> loop_vertices;
    for (int q : mesh_bindings)
      for (int u : bindings[q].vertices) {
        on_loop[u] = 1;
        loop_vertices.push_back(u);
      }
    ArapConstraints constraints;
    constraints.hard = loop_vertices;
    const double band2 = std::pow(options.band_width * diagonal, 2);
    for (int i = 0; i < n; ++i) {
      if (on_loop[i]) continue;
      double nearest = std::numeric_limits<double>::infinity();
      for (int u : loop_vertices) nearest = std::min(nearest, (meshes[m].V.row(i) - meshes[m].V.row(u)).squaredNorm());
      if (nearest > band2) constraints.hard.push_back(i);
    }
    Eigen::VectorXd weights = meshes[m].vertex_weights.size() == n ? meshes[m].vertex_weights : Eigen::VectorXd::Ones(n);
    for (int u : loop_vertices) weights(u) *= options.ring_weight;
    auto solver = ArapSolver::precompute(meshes[m].V, meshes[m].F, constraints, weights, options.arap);
    if (!solver) return solver.error().with_context(display_name(meshes[m], m));
    // The pose weights §5.2 used (the fold guard's): without them the band's cells turn back to
    // where the plain energy wants them, and folds the refinement avoided come back.
    if (meshes[m].pose_weights.size()) ICOMP_TRY(solver->set_pose_weights(meshes[m].pose_weights));
    Eigen::MatrixXd hard_positions(static_cast<Eigen::Index>(constraints.hard.size()), 3);
    for (size_t c = 0; c < constraints.hard.size(); ++c) hard_positions.row(static_cast<Eigen::Index>(c)) = U.row(constraints.hard[c]);
    ArapStopping fit_only;
    fit_only.max_iterations = 0;
    Eigen::MatrixXd V = U;
    // The normals reached after one pass miss the targets by the band's own resistance, so the
    // prescription is repeated from the new shape toward the same targets.
    for (int pass = 0; pass < options.passes; ++pass) {
      ICOMP_TRY_ASSIGN(const ArapResult current, solver->solve(hard_positions, V, Eigen::MatrixXd(), fit_only));
      // Each loop cell keeps its fitted frame, turned by the smallest rotation taking its normal to the target.
      PrescribedRotations prescribed;
      for (int q : mesh_bindings) {
        const c1_detail::CyclicInterpolant target(sample_tau, target_samples[bindings[q].border]);
        std::vector<Eigen::Vector3d> n0, n1;
        c1_detail::side_normals(V, meshes[m].F, topology[m], bindings[q].vertices, n0, n1);
        for (size_t i = 0; i < bindings[q].vertices.size(); ++i) {
          const int u = bindings[q].vertices[i];
          const Eigen::Vector3d goal = refined.motions[q].R * target(tau[q][i]);
          const Eigen::Matrix3d turn = rotation_between(n0[i] + n1[i], goal);
          prescribed.vertices.push_back(u);
          prescribed.rotations.push_back(turn * current.rotations[u]);
        }
      }
      ICOMP_TRY_ASSIGN(ArapResult deformed, solver->solve(hard_positions, V, Eigen::MatrixXd(), options.arap.stopping, prescribed));
      V = std::move(deformed.V);
    }
    result.max_change.push_back((V - U).rowwise().norm().maxCoeff() / diagonal);
    result.V[m] = std::move(V);
  }

  c1_detail::measure(result, meshes, topology, bindings, refined, options.samples);
  return result;
}

// result.seam_angle_after and max_loop_mismatch again, for result.V changed after c1_continuity
// (meshes taken from several runs, or blended back toward the refinement).
inline void measure_c1(C1Result& result, const std::vector<JointMesh>& meshes, const std::vector<LoopBinding>& bindings,
                       const JointRefinementResult& refined, int samples) {
  c1_detail::measure(result, meshes, mesh_topologies(meshes), bindings, refined, samples);
}

}  // namespace icomp
