// The §7.1 stage of build_kit: the surface near every seam turned to the meshes' mean normal there
// (c1_continuity.hpp), the fold guard again on what that folds, §7.1 blended back near what still
// folds, and what then still passes through itself within a part relaxed (fold_guard.hpp).
#pragma once

#include <Eigen/Core>

#include <algorithm>
#include <cmath>
#include <vector>

#include "icomp/build_types.hpp"
#include "icomp/collection/collection.hpp"
#include "icomp/core/parallel.hpp"
#include "icomp/core/progress.hpp"
#include "icomp/deform/c1_continuity.hpp"
#include "icomp/deform/fold_guard.hpp"
#include "icomp/deform/refinement_stage.hpp"
#include "icomp/loops/common_loop_stage.hpp"
#include "icomp/spatial/self_intersection.hpp"

namespace icomp {

// What §7.1 hands on: the refinement with the final shapes (refined.V, its loop mismatch measured
// on them), each mesh's crossings as counted at the end (empty when not counted), how much of §7.1
// each mesh kept near its folds and on which slots, and what the relaxation moved.
struct SeamStage {
  RefinementStage refinement;
  std::vector<FoldedParts> final_parts;
  std::vector<double> c1_blend;             // per mesh, 1: §7.1 in full
  std::vector<std::vector<char>> c1_blended;  // per mesh and slot
  std::vector<int> relaxed_vertices;
  std::vector<double> relax_max_move;       // relative to the mesh's diagonal
};

// Without options.c1_continuity only the relaxation and the seam angles. Fills each border's seam
// angles and fold_guard_c1_crossings in `report`.
inline Expected<SeamStage> seam_stage(const Collection& collection, const CommonLoopStage& loops, RefinementStage refinement,
                                      const BuildOptions& options, BuildReport& report, const Progress& progress = {}) {
  const int num_meshes = static_cast<int>(collection.meshes.size());
  const int num_borders = static_cast<int>(loops.staged.borders.size());
  const int num_slots = static_cast<int>(collection.slots.size());
  const std::vector<Mesh>& meshes = loops.staged.meshes;
  const std::vector<Eigen::VectorXi>& face_slot = loops.staged.face_slot;
  const std::vector<LoopBinding>& bindings = loops.bindings;
  std::vector<JointMesh>& joint = refinement.joint;
  JointRefinementResult& refined = refinement.refined;
  FoldCounter& counter = refinement.counter;
  std::vector<TriangleTree>& crossing_trees = counter.trees;
  std::vector<FoldGuardState>& guarded = refinement.guarded;
  const std::vector<FoldedParts>& folds = refinement.folds;
  const std::vector<std::vector<int>>& held = refinement.held;
  auto mesh_crossings = [&](int m, const Eigen::MatrixXd& Vm) { return counter.count(m, Vm, face_slot[m]); };
  auto new_crossings = [&](const std::vector<FoldedParts>& parts) { return counter.new_crossings(parts); };
  auto any_folded = [](const FoldedParts& parts) { return std::find(parts.folded.begin(), parts.folded.end(), 1) != parts.folded.end(); };
  const FoldGuardOptions guard_options = fold_guard_options(options);
  auto keep_pose = [&](int m) { joint[m].pose_weights = guarded[m].pose; };
  SeamStage out;
  out.c1_blend.assign(num_meshes, 1.0);
  out.c1_blended.assign(num_meshes, std::vector<char>(num_slots, 0));
  std::vector<double>& c1_blend = out.c1_blend;
  std::vector<std::vector<char>>& c1_blended = out.c1_blended;
  // §7.1: turn the surface near every seam to the meshes' mean normal there.
  std::vector<FoldedParts>& final_parts = out.final_parts;
  final_parts = folds;  // per mesh its crossings as deformed at the end, when the guard counted them
  // What the guard leaves passing through itself within a part is relaxed near those crossings,
  // loops held (relax_part_folds). parts: the meshes' crossings in V, when counted (updated); true
  // when a mesh changed.
  std::vector<int>& relaxed_vertices = out.relaxed_vertices;
  relaxed_vertices.assign(num_meshes, 0);
  std::vector<double>& relax_max_move = out.relax_max_move;
  relax_max_move.assign(num_meshes, 0.0);  // relative to the mesh's diagonal
  auto relax_folds = [&](std::vector<Eigen::MatrixXd>& V, std::vector<FoldedParts>& parts) {
    const bool counted = parts.size() == static_cast<size_t>(num_meshes);
    std::vector<char> changed(num_meshes, 0);
    if (options.relax_rounds <= 0) return false;
    parallel_for(num_meshes, options.threads, [&](int m) {
      if (counted && parts[m].crossings == 0) return;
      const double diagonal = bounding_box_diagonal(meshes[m].V);
      FoldRelaxation r = relax_part_folds(meshes[m].V, V[m], meshes[m].F, face_slot[m], held[m],
                                          options.relax_radius * diagonal, options.relax_rounds, &crossing_trees[m]);
      if (r.vertices == 0) return;
      V[m] = std::move(r.V);
      relaxed_vertices[m] = r.vertices;
      relax_max_move[m] = r.max_move / diagonal;
      if (counted) parts[m] = mesh_crossings(m, V[m]);
      changed[m] = 1;
    });
    return std::find(changed.begin(), changed.end(), 1) != changed.end();
  };
  if (options.c1_continuity) {
    ICOMP_TRY(progress.report("seams", 0.0));
    ICOMP_TRY_ASSIGN(C1Result c1, c1_continuity(joint, bindings, refined, options.c1));
    // The band §7.1 turns with its rims' normals can fold a part too: a part thinner than the band
    // (an ear, a tail) turns whole with its rim and may pass through its neighbour. The same guard,
    // on §7.1, for the meshes it added crossings to, and where that does not undo them, those parts
    // take §7.1 only in part.
    std::vector<FoldedParts> c1_parts;
    if (options.fold_rounds > 0) {
      std::vector<int> allowed(num_meshes);  // §7.1 is retried only where it added crossings to §5.2's
      for (int m = 0; m < num_meshes; ++m) allowed[m] = folds[m].crossings;
      C1Result again;
      auto solve = [&](const std::vector<int>& redo, const std::vector<Eigen::VectorXd>& poses) -> Expected<std::vector<Eigen::MatrixXd>> {
        std::vector<Eigen::VectorXd> kept_pose(redo.size());
        for (size_t i = 0; i < redo.size(); ++i) {  // what c1_continuity solves with, for this trial only
          kept_pose[i] = std::move(joint[redo[i]].pose_weights);
          joint[redo[i]].pose_weights = poses[i];
        }
        Expected<C1Result> solved = c1_continuity(joint, bindings, refined, options.c1, &c1, redo);
        for (size_t i = 0; i < redo.size(); ++i) joint[redo[i]].pose_weights = std::move(kept_pose[i]);
        if (!solved) return solved.error();
        again = std::move(*solved);
        std::vector<Eigen::MatrixXd> V;
        for (const int m : redo) V.push_back(again.V[m]);
        return V;
      };
      auto keep = [&](int m, int, Eigen::MatrixXd V) {
        c1.V[m] = std::move(V);
        c1.max_change[m] = again.max_change[m];
        keep_pose(m);
      };
      ICOMP_TRY_ASSIGN(const FoldGuardRun run, run_fold_guard(counter.faces, face_slot, counter.num_vertices, counter.input_crossings, allowed, c1.V,
                                                              guard_options, solve, mesh_crossings, keep, c1_parts, guarded));
      report.fold_guard_c1_crossings = run.totals;
      auto added = [&](int m) { return c1_parts[m].crossings > folds[m].crossings; };
      // Where that still leaves a fold, the surface near its crossings goes only part of the way
      // from its §5.2 shape to its §7.1 shape (within §7.1's band width of them), the largest
      // fraction (1/2, 1/4, 1/8, 0) that crosses no more than §5.2 left; the loops are the same in
      // both shapes, so the kit stays interchangeable, with the normals there matched less.
      std::vector<int> blend;
      for (int m = 0; m < num_meshes; ++m)
        if (added(m) && any_folded(c1_parts[m])) blend.push_back(m);
      parallel_for(static_cast<int>(blend.size()), options.threads, [&](int i) {
        const int m = blend[i];
        const std::vector<char> slots = c1_parts[m].folded;
        const std::vector<EdgeFaceCrossing> crossings = edge_face_crossings(c1.V[m], meshes[m].F);
        Eigen::MatrixXd near(static_cast<Eigen::Index>(crossings.size()), 3);
        for (size_t c = 0; c < crossings.size(); ++c) near.row(static_cast<Eigen::Index>(c)) = crossings[c].point.transpose();
        const double radius = options.c1.band_width * bounding_box_diagonal(meshes[m].V);
        for (const double t : {0.5, 0.25, 0.125, 0.0}) {
          Eigen::MatrixXd V = blend_near(refined.V[m], c1.V[m], near, radius, t);
          FoldedParts parts = mesh_crossings(m, V);
          if (parts.crossings >= c1_parts[m].crossings) continue;
          c1.V[m] = std::move(V);
          c1_parts[m] = std::move(parts);
          c1_blend[m] = t;
          c1_blended[m] = slots;
          if (c1_parts[m].crossings <= folds[m].crossings) break;
        }
      });
      if (!blend.empty()) report.fold_guard_c1_crossings.push_back(new_crossings(c1_parts));
    }
    const bool relaxed = relax_folds(c1.V, c1_parts);
    if (relaxed && !c1_parts.empty()) report.fold_guard_c1_crossings.push_back(new_crossings(c1_parts));
    // Meshes mixed from several solves and blends, or relaxed: measured again.
    if (options.fold_rounds > 0 || relaxed) measure_c1(c1, joint, bindings, refined, options.c1.samples);
    final_parts = std::move(c1_parts);  // empty when the guard is off: counted below
    for (int b = 0; b < num_borders; ++b) {
      report.borders[b].seam_normal_angle_deg_before = c1.seam_angle_before[b] * 180 / M_PI;
      report.borders[b].seam_normal_angle_deg_after = c1.seam_angle_after[b] * 180 / M_PI;
      refined.max_loop_mismatch[b] = c1.max_loop_mismatch[b];
    }
    refined.V = std::move(c1.V);
  } else {
    relax_folds(refined.V, final_parts);
    const std::vector<double> angles =
        seam_angles(joint, refined.V, refined.common_loops, bindings, refined.motions, options.c1.samples);
    for (int b = 0; b < num_borders; ++b)
      report.borders[b].seam_normal_angle_deg_before = report.borders[b].seam_normal_angle_deg_after = angles[b] * 180 / M_PI;
  }
  crossing_trees = std::vector<TriangleTree>(num_meshes);  // counted no more: their memory back
  crossing_trees = std::vector<TriangleTree>(num_meshes);  // counted no more: their memory back
  out.refinement = std::move(refinement);
  return out;
}

}  // namespace icomp
