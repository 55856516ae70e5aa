// Fold guard: the parts of a deformed mesh that pass through themselves or another part, and the
// pose weights (arap.hpp) that keep those parts where they pointed when the deformation is solved
// again. The plain ARAP energy of §5.2 cannot see where a part points: with only its rim pinned to
// another shape, a leg turns about the rim at almost no cost (FourLeg: up to 38°, into the next leg).
// A uniform pose term stops that everywhere, but it also bends every rim; the guard spends it only
// on the parts that crossed, and only as much as they need. The loops stay exactly where §5.2 put
// them (hard constraints), so the kit stays interchangeable; only the folded meshes are solved again.
#pragma once

#include <Eigen/Core>
#include <algorithm>
#include <cmath>
#include <utility>
#include <vector>

#include "icomp/core/error.hpp"
#include "icomp/deform/arap.hpp"
#include "icomp/spatial/self_intersection.hpp"

namespace icomp {

struct FoldedParts {
  int crossings = 0;          // edges of the mesh passing through a face (edge_face_crossings)
  std::vector<char> folded;   // per slot: one of its faces or edges takes part in a crossing
};

// V: #V by 3 (deformed), F: #F by 3, face_slot: #F slot per face in [0, num_slots) (or < 0: none).
// A crossing involves the slot of the face it passes through and the slots of the faces on its edge.
inline FoldedParts folded_parts(const Eigen::MatrixXd& V, const Eigen::MatrixXi& F, const Eigen::VectorXi& face_slot,
                                int num_slots) {
  FoldedParts out;
  out.folded.assign(static_cast<size_t>(std::max(num_slots, 0)), 0);
  const std::vector<EdgeFaceCrossing> crossings = edge_face_crossings(V, F);
  out.crossings = static_cast<int>(crossings.size());
  if (crossings.empty()) return out;
  auto mark = [&](int slot) {
    if (slot >= 0 && slot < num_slots) out.folded[static_cast<size_t>(slot)] = 1;
  };
  std::vector<std::pair<int, int>> edges;  // the crossing edges, a < b
  for (const EdgeFaceCrossing& c : crossings) {
    mark(face_slot(c.face));
    edges.push_back({c.a, c.b});
  }
  std::sort(edges.begin(), edges.end());
  for (Eigen::Index f = 0; f < F.rows(); ++f)
    for (int k = 0; k < 3; ++k) {
      const int a = F(f, k), b = F(f, (k + 1) % 3);
      if (std::binary_search(edges.begin(), edges.end(), std::make_pair(std::min(a, b), std::max(a, b)))) mark(face_slot(f));
    }
  return out;
}

// Raises `pose` (#V, the current λ_i) to at least `weight` on every vertex of a face of a folded slot.
inline void raise_pose_weights(const Eigen::MatrixXi& F, const Eigen::VectorXi& face_slot, const std::vector<char>& folded,
                               double weight, Eigen::VectorXd& pose) {
  for (Eigen::Index f = 0; f < F.rows(); ++f) {
    const int slot = face_slot(f);
    if (slot < 0 || slot >= static_cast<int>(folded.size()) || !folded[static_cast<size_t>(slot)]) continue;
    for (int k = 0; k < 3; ++k) pose(F(f, k)) = std::max(pose(F(f, k)), weight);
  }
}

// `to` (#V by 3) taken only part of the way from `from` near the points `near` (#P by 3, where
// `to` crosses itself): a vertex at distance d from the nearest of them takes the fraction
// 1 − (1 − t) (1 − (d/radius)²)² of the way from `from` to `to`, t at the points and all of it
// from `radius` on. A vertex both shapes agree on (a loop vertex both hold) stays exactly there.
inline Eigen::MatrixXd blend_near(const Eigen::MatrixXd& from, const Eigen::MatrixXd& to, const Eigen::MatrixXd& near,
                                  double radius, double t) {
  Eigen::MatrixXd out = to;
  if (near.rows() == 0 || !(radius > 0)) return out;
  for (Eigen::Index v = 0; v < out.rows(); ++v) {
    const double d2 = (near.rowwise() - to.row(v)).rowwise().squaredNorm().minCoeff();
    if (!(d2 < radius * radius)) continue;
    const double falloff = std::pow(1 - d2 / (radius * radius), 2);
    out.row(v) = from.row(v) + (1 - (1 - t) * falloff) * (to.row(v) - from.row(v));
  }
  return out;
}

// Mesh (V rest, F) deformed again from `current` (#V by 3) with the vertices `held` kept where
// `current` has them, painted weights `vertex_weights` (empty = 1) and pose weights `pose` (#V).
// options: the ARAP options (its pose_weight is replaced by `pose`; its stopping rule applies).
inline Expected<ArapResult> hold_pose(const Eigen::MatrixXd& V, const Eigen::MatrixXi& F, const std::vector<int>& held,
                                      const Eigen::MatrixXd& current, const Eigen::VectorXd& vertex_weights,
                                      const Eigen::VectorXd& pose, const ArapOptions& options) {
  ICOMP_TRY_ASSIGN(ArapSolver solver, ArapSolver::precompute(V, F, {held, {}, {}}, vertex_weights, options));
  ICOMP_TRY(solver.set_pose_weights(pose));
  Eigen::MatrixXd positions(static_cast<Eigen::Index>(held.size()), 3);
  for (size_t i = 0; i < held.size(); ++i) positions.row(static_cast<Eigen::Index>(i)) = current.row(held[i]);
  ICOMP_TRY_ASSIGN(ArapResult result, solver.solve(positions, current));
  result.energy = solver.deformation_energy(result.V);  // the plain ARAP energy, as §5.2 reports it
  return result;
}

}  // namespace icomp
