// Fold guard: the parts of a deformed mesh that pass through themselves or another part, the pose
// weights (arap.hpp) that keep those parts where they pointed when the deformation is solved again,
// and a local relaxation for what that leaves within a part. The plain ARAP energy of §5.2 cannot
// see where a part points: with only its rim pinned to another shape, a leg turns about the rim at
// almost no cost (FourLeg: up to 38°, into the next leg). A uniform pose term stops that everywhere,
// but it also bends every rim; the guard spends it only on the parts that crossed, and only as much
// as they need. The loops stay exactly where §5.2 put them (hard constraints), so the kit stays
// interchangeable; only the folded meshes are solved again.
#pragma once

#include <Eigen/Core>
#include <algorithm>
#include <cmath>
#include <functional>
#include <set>
#include <tuple>
#include <utility>
#include <vector>

#include "icomp/core/error.hpp"
#include "icomp/core/parallel.hpp"
#include "icomp/core/topology.hpp"
#include "icomp/deform/arap.hpp"
#include "icomp/deform/relax_near.hpp"
#include "icomp/spatial/self_intersection.hpp"

namespace icomp {

struct FoldedParts {
  int crossings = 0;          // edges of the mesh passing through a face (edge_face_crossings)
  std::vector<char> folded;   // per slot: one of its faces or edges takes part in a crossing
};

// V: #V by 3 (deformed), F: #F by 3, face_slot: #F slot per face in [0, num_slots) (or < 0: none).
// A crossing involves the slot of the face it passes through and the slots of the faces on its edge.
// `tree`: a tree of F at any positions, refitted to V here (cheaper than building one, for a mesh
// counted again and again); without it one is built.
inline FoldedParts folded_parts(const Eigen::MatrixXd& V, const Eigen::MatrixXi& F, const Eigen::VectorXi& face_slot,
                                int num_slots, TriangleTree* tree = nullptr) {
  FoldedParts out;
  out.folded.assign(static_cast<size_t>(std::max(num_slots, 0)), 0);
  TriangleTree own;
  TriangleTree& faces = tree ? *tree : own;
  faces.refit(V, F);  // an empty tree is built
  const std::vector<EdgeFaceCrossing> crossings = edge_face_crossings(V, F, faces);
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

// What relax_part_folds did to one mesh.
struct FoldRelaxation {
  Eigen::MatrixXd V;          // the shape it ends with (the one given when nothing helped)
  int crossings_before = 0;   // crossings within a part that the rest shape does not have
  int crossings_after = 0;
  int vertices = 0;           // vertices moved
  double max_move = 0;        // the farthest move (model units)
};

// A deformed mesh V may still pass through itself within one part after the guard: an edge and the
// face it crosses both of one slot (face_slot; an edge takes the slots of its faces), which no cut
// takes apart, unlike a part through another part (two components once cut). Seen on FourLeg's 383
// torso: single vertices pushed through their neighbours' faces, 1.2 mm at print scale. Where it
// has such crossings that the rest shape (#V by 3, same F) has not, the vertices within `radius` of
// them, never one of `held` (the loops, so every part still mates), are relaxed (relax_near): a
// quarter, half or all the way, the least that leaves fewer of them and no more of any other
// crossing; up to `rounds` rounds, the radius doubled after a round that found nothing. `tree`: as
// in folded_parts (left refitted to some shape tried).
inline FoldRelaxation relax_part_folds(const Eigen::MatrixXd& rest, const Eigen::MatrixXd& V, const Eigen::MatrixXi& F,
                                       const Eigen::VectorXi& face_slot, const std::vector<int>& held, double radius,
                                       int rounds, TriangleTree* tree = nullptr) {
  FoldRelaxation out;
  out.V = V;
  const Topology topology = build_topology(F, static_cast<int>(rest.rows()));
  auto within_part = [&](const EdgeFaceCrossing& c) {
    const int e = topology.edge_between(c.a, c.b);
    for (int side = 0; side < 2 && e >= 0; ++side) {
      const int f = topology.EF(e, side);
      if (f >= 0 && face_slot(f) == face_slot(c.face)) return true;
    }
    return false;
  };
  // The rest shape's own are counted only when V has some within a part at all (most meshes the
  // guard leaves crossing, cross between parts: FourLeg's 391, leg against torso).
  // One tree, refitted to each shape tried: a rebuild would cost more than the crossing test.
  TriangleTree own;
  TriangleTree& faces = tree ? *tree : own;
  faces.refit(V, F);
  const std::vector<EdgeFaceCrossing> given = edge_face_crossings(V, F, faces);
  if (std::none_of(given.begin(), given.end(), within_part)) return out;
  using Key = std::tuple<int, int, int>;
  std::set<Key> rest_crossings;
  faces.refit(rest, F);
  for (const EdgeFaceCrossing& c : edge_face_crossings(rest, F, faces))
    if (within_part(c)) rest_crossings.insert({c.a, c.b, c.face});
  // The crossings within a part the rest shape has not (their points in `points`), and all others.
  auto count = [&](const std::vector<EdgeFaceCrossing>& crossings, std::vector<Eigen::Vector3d>& points) {
    std::pair<int, int> n{0, 0};
    for (const EdgeFaceCrossing& c : crossings) {
      if (within_part(c) && !rest_crossings.count({c.a, c.b, c.face})) {
        ++n.first;
        points.push_back(c.point);
      } else {
        ++n.second;
      }
    }
    return n;
  };
  std::vector<Eigen::Vector3d> points;
  std::pair<int, int> now = count(given, points);
  out.crossings_before = out.crossings_after = now.first;
  std::vector<char> fixed(static_cast<size_t>(V.rows()), 0);
  for (int v : held)
    if (v >= 0 && v < V.rows()) fixed[static_cast<size_t>(v)] = 1;
  for (int round = 0; round < rounds && now.first > 0; ++round) {
    const Eigen::MatrixXd relaxed = relax_near(out.V, topology, points, fixed, radius);
    bool kept = false;
    for (const double t : {0.25, 0.5, 1.0}) {
      Eigen::MatrixXd X = out.V + t * (relaxed - out.V);
      std::vector<Eigen::Vector3d> left;
      faces.refit(X, F);
      const std::pair<int, int> n = count(edge_face_crossings(X, F, faces), left);
      if (n.first >= now.first || n.second > now.second) continue;
      out.V = std::move(X);
      now = n;
      points = std::move(left);
      kept = true;
      break;
    }
    if (!kept) radius *= 2;
  }
  out.crossings_after = now.first;
  const Eigen::VectorXd moved = (out.V - V).rowwise().norm();
  out.vertices = static_cast<int>((moved.array() > 0).count());
  out.max_move = moved.size() ? moved.maxCoeff() : 0.0;
  return out;
}

// What the fold guard has given one mesh so far: the pose weights its kept shape was solved with
// (empty: the solve's uniform pose weight everywhere), the slots given weight, the weight last
// kept. Carried from the guard after §5.2 to the guard after §7.1.
struct FoldGuardState {
  Eigen::VectorXd pose;
  std::vector<char> slots;
  double weight = 0;
};

struct FoldGuardOptions {
  int rounds = 5;             // 0: off
  double pose_weight = 0.03;  // the first weight a mesh's folded slots get
  double base_pose_weight = 0;  // the uniform pose weight of the solve, where a mesh has no pose weights yet
  int threads = 1;
};

// One guard: the crossings summed over the meshes (each less its input's) of the shapes given and
// after every round (`totals`), and the round whose shapes crossed least (`best_round`, 0: the given).
struct FoldGuardRun {
  std::vector<int> totals;
  int best_round = 0;
};

// The shapes of the meshes `redo`, solved again, each with the pose weights given for it (one per
// entry of redo, #V each). Keeps what else it computed until `keep` asks for an entry.
using FoldGuardSolve =
    std::function<Expected<std::vector<Eigen::MatrixXd>>(const std::vector<int>& redo, const std::vector<Eigen::VectorXd>& poses)>;
// Mesh m's crossings in the shape V (folded_parts, the slots cleared when no worse than its input).
using FoldGuardCount = std::function<FoldedParts(int m, const Eigen::MatrixXd& V)>;
// Entry `entry` of the last solve is mesh m's new shape V: the caller takes it, and whatever else it kept.
using FoldGuardKeep = std::function<void(int m, int entry, Eigen::MatrixXd V)>;

// The fold guard, the one rule after §5.2 and after §7.1. Counts every mesh's crossings in `V`
// (into `parts`); then, round by round, a mesh whose shape crosses more than `allowed[m]` with a
// slot taking part, and whose last trial folded a slot, is solved again (`solve`) with pose weight
// raised on the slots its last trial folded: to max(pose_weight, 3 × its weight so far) on its first
// trial, then 3 × its trial before (trials add up within one guard). A trial is kept (`keep`, the
// state in `kept`) only when it crosses less than the shape it would replace. Stops after `rounds`
// rounds, or when no mesh is solved again.
inline Expected<FoldGuardRun> run_fold_guard(const std::vector<Eigen::MatrixXi>& F, const std::vector<Eigen::VectorXi>& face_slot,
                                             const std::vector<int>& num_vertices, const std::vector<int>& input_crossings,
                                             const std::vector<int>& allowed, const std::vector<Eigen::MatrixXd>& V,
                                             const FoldGuardOptions& options, const FoldGuardSolve& solve,
                                             const FoldGuardCount& count, const FoldGuardKeep& keep,
                                             std::vector<FoldedParts>& parts, std::vector<FoldGuardState>& kept) {
  const int num_meshes = static_cast<int>(V.size());
  auto count_meshes = [&](const std::vector<Eigen::MatrixXd>& shapes, const std::vector<int>& which, std::vector<FoldedParts>& into) {
    parallel_for(static_cast<int>(which.size()), options.threads, [&](int i) { into[which[i]] = count(which[i], shapes[i]); });
  };
  auto total = [&] {
    int n = 0;
    for (int m = 0; m < num_meshes; ++m) n += std::max(parts[m].crossings - input_crossings[m], 0);
    return n;
  };
  auto any = [](const std::vector<char>& slots) { return std::find(slots.begin(), slots.end(), 1) != slots.end(); };
  std::vector<int> all(num_meshes);
  for (int m = 0; m < num_meshes; ++m) all[m] = m;
  parts.assign(num_meshes, {});
  count_meshes(V, all, parts);
  FoldGuardRun run;
  run.totals.push_back(total());
  if (options.rounds <= 0) return run;
  std::vector<FoldGuardState> trials(num_meshes);
  std::vector<FoldedParts> last = parts;  // per mesh, what its last trial folded
  for (int round = 1; round <= options.rounds; ++round) {
    std::vector<int> redo;
    std::vector<Eigen::VectorXd> poses;
    for (int m = 0; m < num_meshes; ++m) {
      if (parts[m].crossings <= allowed[m] || !any(parts[m].folded) || !any(last[m].folded)) continue;
      FoldGuardState& trial = trials[m];
      const double weight = trial.weight > 0 ? 3 * trial.weight : std::max(options.pose_weight, 3 * kept[m].weight);
      if (trial.pose.size() == 0)
        trial.pose = kept[m].pose.size() ? kept[m].pose : Eigen::VectorXd::Constant(num_vertices[m], options.base_pose_weight);
      if (trial.slots.empty()) trial.slots = kept[m].slots;
      trial.slots.resize(last[m].folded.size(), 0);
      raise_pose_weights(F[m], face_slot[m], last[m].folded, weight, trial.pose);
      for (size_t s = 0; s < trial.slots.size(); ++s) trial.slots[s] |= last[m].folded[s];
      trial.weight = weight;
      redo.push_back(m);
      poses.push_back(trial.pose);
    }
    if (redo.empty()) break;
    ICOMP_TRY_ASSIGN(std::vector<Eigen::MatrixXd> shapes, solve(redo, poses));
    std::vector<FoldedParts> tried(num_meshes);
    count_meshes(shapes, redo, tried);
    for (size_t i = 0; i < redo.size(); ++i) {
      const int m = redo[i];
      last[m] = tried[m];
      if (last[m].crossings >= parts[m].crossings) continue;
      parts[m] = last[m];
      kept[m] = trials[m];
      keep(m, static_cast<int>(i), std::move(shapes[i]));
    }
    run.totals.push_back(total());
    if (run.totals.back() < run.totals[run.best_round]) run.best_round = round;
  }
  return run;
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
