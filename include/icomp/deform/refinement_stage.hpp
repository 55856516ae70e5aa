// The §5.2 stage of build_kit, with the fold guard: every mesh deformed jointly (ARAP, §7.3
// weights) so that its loops are the common loops up to rigid motion (joint_refinement.hpp); where
// that folds a mesh through itself, the guard (fold_guard.hpp) solves it again with pose weight on
// the parts that crossed.
#pragma once

#include <Eigen/Core>

#include <algorithm>
#include <vector>

#include "icomp/build_types.hpp"
#include "icomp/collection/collection.hpp"
#include "icomp/core/parallel.hpp"
#include "icomp/core/progress.hpp"
#include "icomp/deform/fold_guard.hpp"
#include "icomp/deform/joint_refinement.hpp"
#include "icomp/loops/common_loop_stage.hpp"
#include "icomp/spatial/aabb_tree.hpp"

namespace icomp {

// The fold guard's count of a staged mesh's crossings (folded_parts), the slots taking part
// cleared when the mesh crosses no more than its input did (it is left be). Each mesh keeps one
// tree, refitted to every shape counted (a mesh is counted once per guard round and blend, and
// relaxed; building a tree costs more than the count); the first count builds it.
struct FoldCounter {
  int num_slots = 0;
  std::vector<int> input_crossings;      // per mesh, its input's (MeshInfo::self_crossings)
  std::vector<Eigen::MatrixXi> faces;    // per staged mesh, F
  std::vector<int> num_vertices;
  std::vector<TriangleTree> trees;

  FoldCounter() = default;
  FoldCounter(const Collection& collection, const StagedMeshes& staged)
      : num_slots(static_cast<int>(collection.slots.size())), trees(staged.meshes.size()) {
    for (size_t m = 0; m < staged.meshes.size(); ++m) {
      input_crossings.push_back(m < collection.info.size() ? collection.info[m].self_crossings : 0);
      faces.push_back(staged.meshes[m].F);
      num_vertices.push_back(staged.meshes[m].num_vertices());
    }
  }
  FoldedParts count(int m, const Eigen::MatrixXd& V, const Eigen::VectorXi& face_slot) {
    FoldedParts parts = folded_parts(V, faces[m], face_slot, num_slots, &trees[m]);
    if (parts.crossings <= input_crossings[m]) parts.folded.assign(parts.folded.size(), 0);
    return parts;
  }
  // The crossings summed over the meshes, each less its input's.
  int new_crossings(const std::vector<FoldedParts>& parts) const {
    int total = 0;
    for (size_t m = 0; m < parts.size(); ++m) total += std::max(parts[m].crossings - input_crossings[m], 0);
    return total;
  }
};

// The cycles of the slot graph (§7.2) as borders of the kit: per cycle, the border between each
// slot and the next. A cycle with a border the kit left out (a loop in no mesh) has no seam to
// close there, so it is left as it is. slot_cycles: per cycle its slot ids in order.
inline std::vector<std::vector<int>> cycle_borders(const std::vector<std::vector<int>>& slot_cycles, const std::vector<Border>& borders,
                                                   std::vector<std::vector<int>>* kept_cycles = nullptr) {
  std::vector<std::vector<int>> out;
  for (const std::vector<int>& cycle : slot_cycles) {
    std::vector<int> along;
    for (size_t i = 0; i < cycle.size(); ++i) {
      const int a = cycle[i], b = cycle[(i + 1) % cycle.size()];
      for (size_t k = 0; k < borders.size(); ++k)
        if ((borders[k].slot_a == a && borders[k].slot_b == b) || (borders[k].slot_a == b && borders[k].slot_b == a))
          along.push_back(static_cast<int>(k));
    }
    if (along.size() != cycle.size()) continue;
    out.push_back(std::move(along));
    if (kept_cycles) kept_cycles->push_back(cycle);
  }
  return out;
}

inline FoldGuardOptions fold_guard_options(const BuildOptions& options) {
  FoldGuardOptions guard;
  guard.rounds = options.fold_rounds;
  guard.pose_weight = options.fold_pose_weight;
  guard.base_pose_weight = options.refinement.arap.pose_weight;
  guard.threads = options.threads;
  return guard;
}

// What §5.2 and its guard hand on: the joint meshes (with the pose weights the guard kept), the
// refinement, and for the guard after §7.1 what this one counted and gave.
struct RefinementStage {
  std::vector<JointMesh> joint;
  JointRefinementResult refined;
  FoldCounter counter;
  std::vector<FoldGuardState> guarded;
  std::vector<FoldedParts> folds;         // per mesh, the crossings of its kept shape
  std::vector<std::vector<int>> held;     // per mesh, its loop vertices
};

// Fills fold_guard_crossings and fold_guard_kept in `report`.
inline Expected<RefinementStage> refinement_stage(const Collection& collection, const CommonLoopStage& loops,
                                                  const BuildOptions& options, BuildReport& report, const Progress& progress = {}) {
  const int num_meshes = static_cast<int>(collection.meshes.size());
  const std::vector<Mesh>& meshes = loops.staged.meshes;
  const std::vector<Eigen::VectorXi>& face_slot = loops.staged.face_slot;
  const std::vector<Eigen::VectorXd>& painted = loops.staged.painted;
  const std::vector<Eigen::MatrixXd>& common_loops = loops.common_loops;
  const std::vector<LoopBinding>& bindings = loops.bindings;
  RefinementStage out;
  // §5.2 (+ §7.3 weights): refine all common loops and deform every mesh jointly.
  std::vector<JointMesh>& joint = out.joint;
  joint.resize(num_meshes);
  for (int m = 0; m < num_meshes; ++m) {
    joint[m].name = meshes[m].name;
    joint[m].V = meshes[m].V;
    joint[m].F = meshes[m].F;
    joint[m].weight = m < static_cast<int>(collection.weights.size()) ? collection.weights[m] : 1.0;
    joint[m].vertex_weights = painted[m];
  }
  ICOMP_TRY(progress.report("refinement", 0.0));
  JointRefinementOptions refinement_options = options.refinement;
  refinement_options.threads = options.threads;
  for (const Border& b : loops.staged.borders) refinement_options.border_names.push_back(b.name);
  std::vector<std::vector<int>> slot_cycles;
  if (options.close_cycles) refinement_options.cycles = cycle_borders(collection.graph.cycles, loops.staged.borders, &slot_cycles);
  ICOMP_TRY_ASSIGN(out.refined, joint_refinement(joint, common_loops, bindings, refinement_options, progress));
  JointRefinementResult& refined = out.refined;
  for (const CycleClosure& closed : refined.cycles) {
    CycleReport r;
    for (int b : closed.borders) r.borders.push_back(loops.staged.borders[b].name);
    for (size_t c = 0; c < slot_cycles.size(); ++c)
      if (std::find(closed.borders.begin(), closed.borders.end(), refinement_options.cycles[c].front()) != closed.borders.end()) {
        r.cycles.emplace_back();
        for (int slot : slot_cycles[c]) r.cycles.back().push_back(collection.slots[slot].name);
      }
    report.cycles.push_back(std::move(r));
  }
  // The fold guard: parts §5.2 folded through themselves or each other keep their pose instead.
  FoldCounter& counter = out.counter;
  counter = FoldCounter(collection, loops.staged);
  std::vector<FoldGuardState>& guarded = out.guarded;  // per mesh the pose weights the guard kept
  guarded.resize(num_meshes);
  for (FoldGuardState& g : guarded) g.slots.assign(counter.num_slots, 0);
  auto mesh_crossings = [&](int m, const Eigen::MatrixXd& Vm) { return counter.count(m, Vm, face_slot[m]); };
  const FoldGuardOptions guard_options = fold_guard_options(options);
  auto keep_pose = [&](int m) { joint[m].pose_weights = guarded[m].pose; };
  std::vector<FoldedParts>& folds = out.folds;
  std::vector<std::vector<int>>& held = out.held;
  held.resize(num_meshes);
  for (const LoopBinding& binding : bindings) held[binding.mesh].insert(held[binding.mesh].end(), binding.vertices.begin(), binding.vertices.end());
  {
    ArapOptions guard_arap = refinement_options.arap;
    guard_arap.stopping = ArapStopping{};  // to convergence: §5.2's one step per outer step has no outer loop here
    std::vector<double> energy(num_meshes, 0.0);  // of the last trial's shapes
    auto solve = [&](const std::vector<int>& redo, const std::vector<Eigen::VectorXd>& poses) -> Expected<std::vector<Eigen::MatrixXd>> {
      ICOMP_TRY(progress.report("refinement", 0.0));
      std::vector<Eigen::MatrixXd> V(redo.size());
      std::vector<Status> status(redo.size());
      parallel_for(static_cast<int>(redo.size()), options.threads, [&](int i) {
        const int m = redo[i];
        auto again = hold_pose(meshes[m].V, meshes[m].F, held[m], refined.V[m], joint[m].vertex_weights, poses[i], guard_arap);
        if (!again) status[i] = again.error().with_context(collection.mesh_id(m) + ", fold guard");
        else V[i] = std::move(again->V), energy[m] = again->energy;
      });
      for (const Status& st : status) ICOMP_TRY(st);
      return V;
    };
    auto keep = [&](int m, int, Eigen::MatrixXd V) {
      refined.V[m] = std::move(V);
      refined.mesh_energy[m] = energy[m];
      keep_pose(m);
    };
    ICOMP_TRY_ASSIGN(const FoldGuardRun run, run_fold_guard(counter.faces, face_slot, counter.num_vertices, counter.input_crossings, counter.input_crossings,
                                                            refined.V, guard_options, solve, mesh_crossings, keep, folds, guarded));
    report.fold_guard_crossings = run.totals;
    report.fold_guard_kept = run.best_round;
    if (report.fold_guard_kept > 0) {
      refined.deformation_energy = 0;
      for (int m = 0; m < num_meshes; ++m) refined.deformation_energy += joint[m].weight * refined.mesh_energy[m];
    }
  }
  return out;
}

}  // namespace icomp
