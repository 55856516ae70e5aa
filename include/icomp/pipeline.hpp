// build_kit: the whole run from a Collection to a printable Kit, as a sequence of stages, each a
// function in its stage folder taking the previous stage's data and handing on its own:
//   staged_meshes.hpp                  the collection as the stages take it
//   contour/contour_stage.hpp          §4 contours made alike
//   loops/common_loop_stage.hpp        §5.1 common loops, every loop through their vertices
//   deform/refinement_stage.hpp        §5.2 joint refinement and the fold guard
//   deform/seam_stage.hpp              §7.1 seams, the guard again, blend and relaxation
//   components/components_stage.hpp    §6 print scale, partition, caps and connectors
//   assembly/kit_invariants.hpp        every component counted assembles
// with progress, cancellation and a report of what each measured (build_types.hpp).
#pragma once

#include <Eigen/Core>

#include <algorithm>
#include <chrono>
#include <optional>
#include <string>
#include <vector>

#include "icomp/assembly/kit.hpp"
#include "icomp/assembly/kit_invariants.hpp"
#include "icomp/assembly/seam_gap.hpp"
#include "icomp/assembly/sibling_interference.hpp"
#include "icomp/assembly/stability.hpp"
#include "icomp/build_option_table.hpp"
#include "icomp/build_types.hpp"
#include "icomp/collection/collection.hpp"
#include "icomp/collection/kit_prediction.hpp"
#include "icomp/components/components_stage.hpp"
#include "icomp/contour/contour_stage.hpp"
#include "icomp/core/error.hpp"
#include "icomp/core/progress.hpp"
#include "icomp/deform/refinement_stage.hpp"
#include "icomp/deform/seam_stage.hpp"
#include "icomp/deform/vertex_distortion.hpp"
#include "icomp/io/label_name.hpp"
#include "icomp/loops/common_loop_stage.hpp"
#include "icomp/spatial/self_intersection.hpp"
#include "icomp/staged_meshes.hpp"

namespace icomp {
namespace pipeline_detail {

inline double seconds_since(std::chrono::steady_clock::time_point start) {
  return std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
}

// Per mesh its report (energy, displacement, crossings, what the guard, blend and relaxation did),
// its deformed shape and distortion (the heat map), and the kit's slots and meshes.
inline void report_deformed_meshes(const Collection& collection, const CommonLoopStage& loops, const SeamStage& seams,
                                   KitBuild& out) {
  const int num_meshes = static_cast<int>(collection.meshes.size());
  const int num_borders = static_cast<int>(loops.staged.borders.size());
  const int num_slots = static_cast<int>(collection.slots.size());
  const std::vector<Mesh>& meshes = loops.staged.meshes;
  const JointRefinementResult& refined = seams.refinement.refined;
  const std::vector<int>& input_crossings = seams.refinement.counter.input_crossings;
  const std::vector<FoldGuardState>& guarded = seams.refinement.guarded;
  const std::vector<FoldedParts>& final_parts = seams.final_parts;
  const std::vector<double>& c1_blend = seams.c1_blend;
  const std::vector<std::vector<char>>& c1_blended = seams.c1_blended;
  const std::vector<int>& relaxed_vertices = seams.relaxed_vertices;
  const std::vector<double>& relax_max_move = seams.relax_max_move;
  BuildReport& report = out.report;
  for (int m = 0; m < num_meshes; ++m) {
    MeshReport mr;
    mr.name = collection.mesh_id(m);
    mr.vertices = meshes[m].num_vertices();
    mr.faces = meshes[m].num_faces();
    mr.arap_energy = refined.mesh_energy[m];
    // Displacements of the final shape (after §7.1 too), relative to the rest bbox diagonal.
    const Eigen::VectorXd moved = (refined.V[m] - meshes[m].V).rowwise().norm();
    const double diagonal = bounding_box_diagonal(meshes[m].V);
    mr.max_displacement_rel = moved.size() ? moved.maxCoeff() / diagonal : 0.0;
    mr.mean_displacement_rel = moved.size() ? moved.mean() / diagonal : 0.0;
    Mesh deformed = meshes[m];
    deformed.V = refined.V[m];
    mr.self_crossings = final_parts.size() == static_cast<size_t>(num_meshes)
                            ? final_parts[m].crossings
                            : static_cast<int>(edge_face_crossings(deformed.V, deformed.F).size());
    const int before = input_crossings[m];
    mr.input_self_crossings = before;
    if (mr.self_crossings > before)
      report.warnings.push_back(build_warning("deformed_self_crossing", mr.name + ": the deformed mesh passes through itself (" + std::to_string(mr.self_crossings) +
                                " edges cross a face, " + std::to_string(before) + " before the deformation): a part folds, "
                                "or two of its parts overlap when assembled as they were", mr.name));
    mr.fold_pose_weight = guarded[m].weight;
    for (int s = 0; s < num_slots; ++s)
      if (guarded[m].slots[s]) mr.fold_guarded_slots.push_back(collection.slots[s].name);
    mr.c1_blend = c1_blend[m];
    for (int s = 0; s < num_slots; ++s)
      if (c1_blended[m][s]) mr.c1_blended_slots.push_back(collection.slots[s].name);
    mr.relaxed_vertices = relaxed_vertices[m];
    mr.relax_max_move_rel = relax_max_move[m];
    if (mr.relaxed_vertices > 0)
      report.warnings.push_back(build_warning("relaxed", mr.name + ": the deformation passed a part through itself; " + std::to_string(mr.relaxed_vertices) +
                                " vertices there were smoothed (moved at most " + std::to_string(mr.relax_max_move_rel) +
                                " of the mesh's diagonal)", mr.name));
    report.meshes.push_back(mr);
    out.distortion.push_back(vertex_distortion(meshes[m].V, deformed.V, deformed.F));
    out.deformed.push_back(std::move(deformed));
  }
  report.total_arap_energy = refined.deformation_energy;
  out.kit.name = collection.name;
  for (const Slot& s : collection.slots) out.kit.slots.push_back({s.name, s.label, s.instance, s.optional});
  for (int m = 0; m < num_meshes; ++m) out.kit.meshes.push_back(collection.mesh_id(m));
  for (int b = 0; b < num_borders; ++b) report.borders[b].max_loop_mismatch_rel = refined.max_loop_mismatch[b];
}

inline Expected<KitBuild> build_kit_once(const Collection& collection, const BuildOptions& options, const Progress& progress) {
  using clock = std::chrono::steady_clock;
  const auto run_start = clock::now();
  KitBuild out;
  BuildReport& report = out.report;
  ICOMP_TRY_ASSIGN(StagedMeshes staged, staged_meshes(collection, options, report.warnings));
  report.borders.resize(staged.borders.size());
  auto stage_start = clock::now();
  auto stage_done = [&](const char* name) {
    report.stages.push_back({name, seconds_since(stage_start)});
    stage_start = clock::now();
  };
  ICOMP_TRY_ASSIGN(staged, contour_stage(collection, std::move(staged), options, report.borders, progress));
  stage_done("contours");
  ICOMP_TRY_ASSIGN(const CommonLoopStage loops, common_loop_stage(collection, std::move(staged), options, report.borders, progress));
  stage_done("common loops");
  ICOMP_TRY_ASSIGN(RefinementStage refinement, refinement_stage(collection, loops, options, report, progress));
  stage_done("refinement");
  ICOMP_TRY_ASSIGN(const SeamStage seams, seam_stage(collection, loops, std::move(refinement), options, report, progress));
  if (options.c1_continuity) stage_done("seams");
  report_deformed_meshes(collection, loops, seams, out);
  out.kit.clearance_mm = options.components.connector.clearance;
  report.print_height_mm = options.print.print_height_mm;
  if (!options.build_components) {
    report.total_seconds = seconds_since(run_start);
    return out;
  }
  stage_start = clock::now();
  ICOMP_TRY(components_stage(collection, loops, seams.refinement.refined, seams.refinement.counter.input_crossings, options, out,
                             progress));
  ICOMP_TRY(keep_assembling_components(out.kit, report));
  if (options.stability_samples > 0) {
    ICOMP_TRY_ASSIGN(const StandingShare standing, standing_share(out.kit, options.stability_samples));
    report.stability_samples = standing.samples;
    report.stability_standing = standing.standing;
  }
  if (options.sibling_interference) {
    const auto sibling_start = clock::now();
    SiblingShare share;
    SiblingTable table;
    if (sibling_triple_count(out.kit) <= options.sibling_exact_up_to) {
      table = sibling_table(out.kit, {}, options.threads);
      share = sibling_share(out.kit, table);
    } else {
      table = sampled_sibling_table(out.kit, options.sibling_samples, 1, share);
    }
    BuildReport::Sibling& s = report.sibling;
    s.measured = true;
    s.exact = share.exact;
    s.samples = share.samples;
    s.standard_error = share.standard_error;
    s.pairs = static_cast<long long>(table.pairs.size());
    s.triples = table.triples;
    s.boxes_overlapping = table.boxes_overlapping;
    for (const auto& entries : table.interfering) {
      s.interfering += static_cast<long long>(entries.size());
      for (const std::array<int, 3>& e : entries)
        s.interfering_triples.push_back({out.kit.components[static_cast<size_t>(e[0])].id, out.kit.components[static_cast<size_t>(e[1])].id,
                                         out.kit.components[static_cast<size_t>(e[2])].id});
    }
    s.combinations = share.combinations;
    s.clear = share.clear;
    s.seconds = seconds_since(sibling_start);
  }
  // 0.01 mm: far below any printer's clearance, far above the rounding of frames solved to 1e-9.
  if (const std::string open = cycle_closure_problem(out.kit, 0.01); !open.empty()) {
    if (options.close_cycles) return make_error(ErrorCode::Numerical, "the kit does not close its cycles of parts: " + open);
    report.warnings.push_back(build_warning("cycle_open", "--no-close-cycles: " + open));
  }
  ICOMP_TRY(progress.report("components", 1.0));
  stage_done("components");
  report.total_seconds = seconds_since(run_start);
  return out;
}

// An error about one border or one slot of a mesh: that mesh no longer gives the slot (a closing
// that failed), or the border's two slots, and its loop there is dropped (a loop the stages could
// not use); its other parts stay. No when that would leave a slot without any mesh giving it, or
// change nothing (the mesh is then left out as a whole).
inline std::optional<Problem> leave_out_part(Collection& c, const Error& e) {
  const int m = e.mesh;
  const std::string& file = c.meshes[static_cast<size_t>(m)].name;
  auto gives = [&](int s) { return std::binary_search(c.slots[s].meshes.begin(), c.slots[s].meshes.end(), m); };
  auto others_give = [&](int s) { return c.slots[s].meshes.size() > (gives(s) ? 1u : 0u); };
  if (!e.slot.empty()) {
    const int s = c.slot_index(e.slot);
    if (s < 0 || !gives(s) || !others_give(s)) return std::nullopt;
    leave_out_of_slot(c, m, s);
    return build_warning("mesh_left_out_of_slots", file + " gives no " + e.slot + ": " + e.message, c.mesh_id(m), {}, e.slot);
  }
  if (e.border.empty()) return std::nullopt;
  const auto b = std::find_if(c.borders.begin(), c.borders.end(), [&](const Border& x) { return x.name == e.border; });
  if (b == c.borders.end() || m >= static_cast<int>(b->loops.size()) || b->loops[m].empty()) return std::nullopt;
  if (!others_give(b->slot_a) || !others_give(b->slot_b)) return std::nullopt;
  b->loops[m].clear();
  leave_out_of_slot(c, m, b->slot_a);
  leave_out_of_slot(c, m, b->slot_b);
  return build_warning("mesh_left_out_of_slots",
                       file + " gives neither " + c.slots[b->slot_a].name + " nor " + c.slots[b->slot_b].name +
                           " (its loop on border " + e.border + " is left out; its other parts stay): " + e.message,
                       c.mesh_id(m), e.border);
}

}  // namespace pipeline_detail

// The whole run. Stage names reported to `progress`: "contours", "common loops", "refinement",
// "seams" (§7.1, unless switched off), "components". Fails (with every reason) when the collection
// is not buildable. A stage failing on one border or slot of one mesh leaves that mesh out of just
// those slots; failing on a mesh as a whole leaves the mesh out, as long as two meshes remain.
// Either is a warning giving the cause, and the run starts again.
inline Expected<KitBuild> build_kit(const Collection& collection, const BuildOptions& options,
                                    const Progress& progress = {}) {
  using namespace pipeline_detail;
  ICOMP_TRY(validate(options));
  ICOMP_TRY(collection_status(collection));
  // Painted weights for a mesh id the collection lacks would be dropped unseen.
  for (const auto& [id, weights] : options.vertex_weights) {
    std::string ids;
    bool found = false;
    for (int m = 0; m < static_cast<int>(collection.meshes.size()); ++m) {
      found |= collection.mesh_id(m) == id;
      ids += (m ? ", " : "") + collection.mesh_id(m);
    }
    if (!found)
      return make_error(ErrorCode::InvalidArgument, "weights of mesh \"" + shown_name(id) +
                                                        "\": the collection has no mesh of that id (its meshes: " + ids + ")");
  }
  // A connector choice for a border the collection lacks would be dropped unseen too.
  for (const auto& [border, kind] : options.border_connectors)
    if (collection.border_index(border) < 0) {
      std::string names;
      for (const Border& b : collection.borders) names += (names.empty() ? "" : ", ") + b.name;
      return make_error(ErrorCode::InvalidArgument, "connector.borders: the collection has no border \"" + shown_name(border) +
                                                        "\" (its borders: " + names + ")");
    }
  Collection working = collection;
  std::vector<Problem> left_out;
  // A mesh giving no slot (the label policy left every part of it out) has nothing for the stages
  // to build, and they would fail on it: it leaves the kit at once, as inspect's prediction has it.
  for (int m = static_cast<int>(working.meshes.size()) - 1; m >= 0 && working.meshes.size() > 1; --m) {
    const bool gives = std::any_of(working.slots.begin(), working.slots.end(), [m](const Slot& s) {
      return std::binary_search(s.meshes.begin(), s.meshes.end(), m);
    });
    if (gives) continue;
    left_out.insert(left_out.begin(), build_warning("mesh_left_out", working.meshes[m].name + " is left out of the kit: it gives no slot",
                                                    working.mesh_id(m)));
    working = without_mesh(working, m);
  }
  for (;;) {
    Expected<KitBuild> built = build_kit_once(working, options, progress);
    if (!built) {
      const Error& first = built.error();
      if (first.mesh < 0 || first.mesh >= static_cast<int>(working.meshes.size()) || first.code == ErrorCode::Cancelled) return first;
      // The stage's failures, one per mesh: parts left out first (mesh indices stay), then whole
      // meshes from the last, so the earlier indices still name their meshes.
      std::vector<Error> failures{first};
      for (const Error& e : first.more)
        if (e.mesh >= 0 && e.mesh < static_cast<int>(working.meshes.size()) && e.mesh != first.mesh) failures.push_back(e);
      std::vector<int> whole;
      for (const Error& e : failures) {
        if (std::optional<Problem> w = leave_out_part(working, e)) left_out.push_back(std::move(*w));
        else if (std::find(whole.begin(), whole.end(), e.mesh) == whole.end()) whole.push_back(e.mesh);
      }
      std::sort(whole.begin(), whole.end());
      if (!whole.empty() && working.meshes.size() - whole.size() < 2) return failures[0];
      for (int m : whole) {
        const Error& e = *std::find_if(failures.begin(), failures.end(), [m](const Error& x) { return x.mesh == m; });
        left_out.push_back(build_warning("mesh_left_out", working.meshes[m].name + " is left out of the kit: " + e.message,
                                         working.mesh_id(m)));
      }
      for (auto m = whole.rbegin(); m != whole.rend(); ++m) working = without_mesh(working, *m);
      continue;
    }
    built->report.warnings.insert(built->report.warnings.begin(), left_out.begin(), left_out.end());
    built->report.coverage_possible = predict_kit(collection).possible;
    built->report.collection = collection.problems;
    return built;
  }
}

}  // namespace icomp
