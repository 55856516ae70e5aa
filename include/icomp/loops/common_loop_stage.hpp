// The §5.1 stage of build_kit: per border, every loop in the border's local frame, the constrained
// solve for the common loop (common_loop.hpp), each loop's correspondence with it and the rigid
// motion that places it; then every loop made to pass through every common-loop vertex
// (loop_refinement.hpp), so all rims of a border trace the same polyline.
#pragma once

#include <Eigen/Core>

#include <string>
#include <vector>

#include "icomp/build_types.hpp"
#include "icomp/collection/collection.hpp"
#include "icomp/contour/local_frame.hpp"
#include "icomp/core/progress.hpp"
#include "icomp/core/rotation_between.hpp"
#include "icomp/deform/joint_refinement.hpp"
#include "icomp/loops/common_loop.hpp"
#include "icomp/loops/loop_correspondence.hpp"
#include "icomp/loops/loop_refinement.hpp"
#include "icomp/staged_meshes.hpp"

namespace icomp {
namespace common_loop_stage_detail {

// #n by 3 points at uniform arclength along the closed polyline P.
inline Eigen::MatrixXd resample_closed(const Eigen::MatrixXd& P, int n) {
  const Eigen::Index m = P.rows();
  std::vector<double> cumulative(m + 1, 0.0);
  for (Eigen::Index i = 0; i < m; ++i) cumulative[i + 1] = cumulative[i] + (P.row((i + 1) % m) - P.row(i)).norm();
  Eigen::MatrixXd out(n, 3);
  const double total = cumulative[m];
  Eigen::Index seg = 0;
  for (int k = 0; k < n; ++k) {
    const double s = total * k / n;
    while (seg + 1 < m && cumulative[seg + 1] <= s) ++seg;
    const double len = cumulative[seg + 1] - cumulative[seg];
    const double t = len > 0 ? (s - cumulative[seg]) / len : 0.0;
    out.row(k) = (1 - t) * P.row(seg) + t * P.row((seg + 1) % m);
  }
  return out;
}

inline Eigen::MatrixXd loop_positions(const Eigen::MatrixXd& V, const std::vector<int>& loop) {
  Eigen::MatrixXd P(static_cast<Eigen::Index>(loop.size()), 3);
  for (size_t i = 0; i < loop.size(); ++i) P.row(static_cast<Eigen::Index>(i)) = V.row(loop[i]);
  return P;
}

}  // namespace common_loop_stage_detail

// One border's loops as §5.1 takes them: per mesh having the loop, its vertex positions (mesh
// frame) and the same points in the border's local frame (fitted per loop, one shared up axis).
struct BorderLoops {
  std::vector<int> meshes;
  std::vector<Eigen::MatrixXd> world, local;
};
inline BorderLoops border_local_loops(const std::vector<Mesh>& meshes, const Border& border, const BuildOptions& options) {
  using namespace common_loop_stage_detail;
  BorderLoops out;
  std::vector<Eigen::MatrixXd> samples;
  Eigen::Vector3d mean_direction = Eigen::Vector3d::Zero();
  for (int m = 0; m < static_cast<int>(meshes.size()); ++m) {
    if (border.loops[m].empty()) continue;
    out.meshes.push_back(m);
    out.world.push_back(loop_positions(meshes[m].V, border.loops[m]));
    samples.push_back(resample_closed(out.world.back(), options.loop_frame_samples));
    const Eigen::Vector3d d = side0_to_side1_direction(samples.back());
    if (d.norm() > 0) mean_direction += d.normalized();
  }
  const Eigen::Vector3d up = frame_up_axis(mean_direction, options.contour.frame);
  for (size_t i = 0; i < out.meshes.size(); ++i) {
    const LocalFrame frame = fit_local_frame(samples[i], side0_to_side1_direction(samples[i]), up, options.contour.frame);
    out.local.push_back(frame.points_to_local(out.world[i]));
  }
  return out;
}

// What §5.1 hands on: the staged meshes (the loops now through every common-loop vertex), per
// border its common loop (local frame) and per (mesh, border) loop its binding to it.
struct CommonLoopStage {
  StagedMeshes staged;
  std::vector<Eigen::MatrixXd> common_loops;
  std::vector<LoopBinding> bindings;
};

// Fills each border's common_loop_vertices, loop_vertices_inserted and warnings in `border_reports`.
inline Expected<CommonLoopStage> common_loop_stage(const Collection& collection, StagedMeshes staged, const BuildOptions& options,
                                                   std::vector<BorderReport>& border_reports, const Progress& progress = {}) {
  const int num_borders = static_cast<int>(staged.borders.size());
  CommonLoopStage out;
  std::vector<Eigen::MatrixXd>& common_loops = out.common_loops;
  std::vector<LoopBinding>& bindings = out.bindings;
  common_loops.resize(num_borders);
  std::vector<Border>& borders = staged.borders;
  std::vector<Mesh>& meshes = staged.meshes;
  std::vector<Eigen::VectorXi>& face_slot = staged.face_slot;
  std::vector<Eigen::VectorXd>& painted = staged.painted;
  // §5.1: per border, every loop in its local frame, then the constrained solve for the common loop.
  for (int b = 0; b < num_borders; ++b) {
    ICOMP_TRY(progress.report("common loops", double(b) / num_borders));
    const BorderLoops border_loops = border_local_loops(meshes, borders[b], options);
    const std::vector<int>& which = border_loops.meshes;
    const std::vector<Eigen::MatrixXd>& world = border_loops.world;
    const std::vector<Eigen::MatrixXd>& local = border_loops.local;
    auto solved = initial_common_loop(local, options.common_loop);
    if (!solved) return solved.error().with_context("border " + borders[b].name);
    const CommonLoop common = std::move(*solved);
    if (common.status != SolverStatus::Optimal)
      border_reports[b].warnings.push_back(build_warning("common_loop_not_optimal", "border '" + borders[b].name + "': the common loop solve ended with " + to_string(common.status) +
                            " after " + std::to_string(common.iterations) + " iterations; the kit uses its last ordered point", {}, borders[b].name));
    common_loops[b] = common.V_c;
    for (size_t i = 0; i < which.size(); ++i) {
      const int m = which[i];
      const std::string who = collection.meshes[m].name + ", border " + borders[b].name;
      Expected<LoopCorrespondence> corresponding = correspond_by_arclength(local[i], common.t[i], who);
      if (!corresponding) return corresponding.error().about_mesh(m).about_border(borders[b].name);
      LoopCorrespondence& correspondence = *corresponding;
      LoopBinding binding;
      binding.mesh = m;
      binding.border = b;
      binding.vertices = borders[b].loops[m];
      binding.segment = std::move(correspondence.segment);
      binding.alpha = std::move(correspondence.alpha);
      binding.motion = fit_rigid_motion(combination_points(binding.segment, binding.alpha, common.V_c), world[i]);
      bindings.push_back(std::move(binding));
    }
    border_reports[b].common_loop_vertices = static_cast<int>(common.V_c.rows());
  }

  // Every loop through every vertex of its common loop, so all rims of a border trace the same
  // polyline (loop_refinement.hpp); the meshes gain those vertices.
  if (options.refine_loops)
    for (LoopBinding& binding : bindings) {
      const Expected<int> refined = refine_loop_at_common_vertices(meshes[binding.mesh], face_slot[binding.mesh], painted[binding.mesh],
                                                                   binding, static_cast<int>(common_loops[binding.border].rows()));
      if (!refined) return refined.error().about_mesh(binding.mesh).about_border(borders[binding.border].name);
      const int added = *refined;
      borders[binding.border].loops[binding.mesh] = binding.vertices;
      border_reports[binding.border].loop_vertices_inserted += added;
    }
  out.staged = std::move(staged);
  return out;
}

}  // namespace icomp
