// The §4 stage of build_kit: every border's loops moved until they are as alike as possible
// (contour_flow.hpp), applied to the meshes (cut along the new contours, or snapped to their
// vertices), each border only within the faces it owns.
#pragma once

#include <Eigen/Core>

#include <algorithm>
#include <set>
#include <vector>

#include "icomp/build_types.hpp"
#include "icomp/collection/collection.hpp"
#include "icomp/contour/contour_cut.hpp"
#include "icomp/contour/contour_flow.hpp"
#include "icomp/contour/intermediate_zone.hpp"
#include "icomp/core/parallel.hpp"
#include "icomp/core/progress.hpp"
#include "icomp/loops/loop_ears.hpp"
#include "icomp/spatial/geodesic.hpp"
#include "icomp/staged_meshes.hpp"

namespace icomp {
namespace contour_stage_detail {

// Per face, the border of its own slot it is nearest to (in face hops; -1 when none). The §4 zone
// of a border is cut to the faces it owns, so two borders of one region (torso|head, torso|leg)
// never move into the same faces and their new loops cannot cross.
inline std::vector<int> nearest_border(const Topology& topology, const Eigen::VectorXi& face_slot,
                                       const std::vector<Border>& borders, int mesh) {
  const int nf = static_cast<int>(face_slot.size());
  std::vector<int> owner(nf, -1), queue;
  queue.reserve(nf);
  for (size_t b = 0; b < borders.size(); ++b) {
    const std::vector<int>& loop = borders[b].loops[mesh];
    for (size_t i = 0; i < loop.size(); ++i) {
      const int e = topology.edge_between(loop[i], loop[(i + 1) % loop.size()]);
      if (e < 0) continue;
      for (int k = 0; k < 2; ++k) {
        const int f = topology.EF(e, k);
        if (f >= 0 && owner[f] < 0) { owner[f] = static_cast<int>(b); queue.push_back(f); }
      }
    }
  }
  for (size_t head = 0; head < queue.size(); ++head) {
    const int f = queue[head];
    for (int k = 0; k < 3; ++k) {
      const int g = topology.opposite_face(topology.FE(f, k), f);
      if (g >= 0 && owner[g] < 0 && face_slot(g) == face_slot(f)) { owner[g] = owner[f]; queue.push_back(g); }
    }
  }
  return owner;
}

// #F sides of a border: 0 = slot_a, 1 = slot_b, -1 = elsewhere.
inline Eigen::VectorXi border_sides(const Eigen::VectorXi& face_slot, const Border& border) {
  Eigen::VectorXi side = Eigen::VectorXi::Constant(face_slot.size(), -1);
  for (Eigen::Index f = 0; f < face_slot.size(); ++f)
    side(f) = face_slot(f) == border.slot_a ? 0 : face_slot(f) == border.slot_b ? 1 : -1;
  return side;
}

// Per border and mesh its sides (border_sides) and its §4 zone: 50% of each region's area by
// geodesic distance (intermediate_zone.hpp), cut to the faces the border owns (nearest_border).
struct BorderZones {
  std::vector<std::vector<Eigen::VectorXi>> sides;
  std::vector<std::vector<std::vector<int>>> zones;
};

inline Expected<BorderZones> border_zones(const Collection& collection, const StagedMeshes& staged, const BuildOptions& options,
                                          const Progress& progress) {
  const int num_meshes = static_cast<int>(collection.meshes.size());
  const int num_borders = static_cast<int>(staged.borders.size());
  const std::vector<Border>& borders = staged.borders;
  const std::vector<Eigen::VectorXi>& face_slot = staged.face_slot;
  const std::vector<Topology>& topology = staged.topology;
  BorderZones out;
  std::vector<std::vector<Eigen::VectorXi>>& sides = out.sides;
  std::vector<std::vector<std::vector<int>>>& zones = out.zones;
  sides.assign(num_borders, std::vector<Eigen::VectorXi>(num_meshes));
  zones.assign(num_borders, std::vector<std::vector<int>>(num_meshes));
  for (int m = 0; m < num_meshes && options.contour.optimize; ++m) {
    ICOMP_TRY(progress.report("contours", 0.0));
    const std::vector<int> owner = nearest_border(topology[m], face_slot[m], borders, m);
    Expected<GeodesicSolver> built = GeodesicSolver::build(collection.meshes[m].V, collection.meshes[m].F);
    if (!built) return built.error().with_context(collection.meshes[m].name);
    const GeodesicSolver& geodesic = *built;
    // A vertex touching faces of two different borders' cells is a wall for both, so two
    // borders of a narrow region (a short neck) keep at least one face between their loops.
    const Mesh& mesh = collection.meshes[m];
    std::vector<int> vertex_owner(mesh.num_vertices(), -1);
    std::vector<char> contested(mesh.num_vertices(), 0);
    for (int f = 0; f < mesh.num_faces(); ++f)
      for (int c = 0; c < 3; ++c) {
        const int v = mesh.F(f, c);
        if (owner[f] < 0) continue;
        if (vertex_owner[v] < 0) vertex_owner[v] = owner[f];
        else if (vertex_owner[v] != owner[f]) contested[v] = 1;
      }
    for (int b = 0; b < num_borders; ++b) {
      if (borders[b].loops[m].empty()) continue;
      sides[b][m] = border_sides(face_slot[m], borders[b]);
      ICOMP_TRY_ASSIGN(const std::vector<char> zone,
                       intermediate_zone(mesh, geodesic, sides[b][m], borders[b].loops[m], options.contour.zone));
      for (int f = 0; f < mesh.num_faces(); ++f)
        if (zone[f] && owner[f] == b && !contested[mesh.F(f, 0)] && !contested[mesh.F(f, 1)] && !contested[mesh.F(f, 2)])
          zones[b][m].push_back(f);
    }
  }
  for (int b = 0; b < num_borders; ++b)
    for (int m = 0; m < num_meshes; ++m)
      if (!borders[b].loops[m].empty() && sides[b][m].size() == 0) sides[b][m] = border_sides(face_slot[m], borders[b]);
  return out;
}

}  // namespace contour_stage_detail

// §4 on the staged meshes (and then the loop ears cut, see loop_ears.hpp). All zones are
// restricted from the original borders first, so each border's result only touches its own faces.
// Fills each border's E_dis, iterations and warnings in `border_reports` (one per staged border).
inline Expected<StagedMeshes> contour_stage(const Collection& collection, StagedMeshes staged, const BuildOptions& options,
                                            std::vector<BorderReport>& border_reports, const Progress& progress = {}) {
  using namespace contour_stage_detail;
  const int num_meshes = static_cast<int>(collection.meshes.size());
  const int num_borders = static_cast<int>(staged.borders.size());
  std::vector<Border>& borders = staged.borders;
  std::vector<Mesh>& meshes = staged.meshes;
  std::vector<Eigen::VectorXi>& face_slot = staged.face_slot;
  std::vector<Topology>& topology = staged.topology;
  std::vector<Eigen::VectorXd>& painted = staged.painted;
  // §4: move every border's loops until they are as alike as possible. All zones are restricted
  // from the original borders first, so each border's result only touches its own faces.
  {
    ICOMP_TRY_ASSIGN(const BorderZones restricted, border_zones(collection, staged, options, progress));
    const std::vector<std::vector<Eigen::VectorXi>>& sides = restricted.sides;
    const std::vector<std::vector<std::vector<int>>>& zones = restricted.zones;
    // Borders are independent here (disjoint restricted zones), so they may run concurrently;
    // results are applied in border order, so the kit does not depend on the thread count.
    std::vector<Expected<BorderContours>> results(num_borders, make_error(ErrorCode::Cancelled, "not run"));
    std::vector<std::vector<int>> which(num_borders);
    auto optimize = [&](int b) {
      std::vector<ContourInput> inputs;
      for (int m = 0; m < num_meshes; ++m) {
        if (borders[b].loops[m].empty()) continue;
        inputs.emplace_back(collection.meshes[m], sides[b][m], borders[b].loops[m]);
        inputs.back().zone_faces = zones[b][m];
        which[b].push_back(m);
      }
      if (inputs.size() < 2) return;  // nothing to make alike
      ContourOptions contour_options = options.contour;
      contour_options.border_name = borders[b].name;
      results[b] = optimize_border_contours(inputs, contour_options);
    };
    const int threads = std::max(1, std::min(options.threads, num_borders));
    if (threads == 1) {
      for (int b = 0; b < num_borders; ++b) {
        ICOMP_TRY(progress.report("contours", double(b) / num_borders));
        optimize(b);
      }
    } else {
      ICOMP_TRY(progress.report("contours", 0.0));
      parallel_for(num_borders, threads, optimize);
    }
    std::vector<Border> moved = borders;
    // Per mesh, the input vertices of faces an applied border changed (split or moved to the other
    // side): a later border whose changes reach them keeps its original loop there, so no face is
    // cut twice and no loop loses an edge to another border's cut.
    std::vector<std::vector<char>> changed(num_meshes);
    for (int m = 0; m < num_meshes; ++m) changed[m].assign(collection.meshes[m].num_vertices(), 0);
    for (int b = 0; b < num_borders; ++b) {
      if (which[b].size() < 2) {
        border_reports[b].name = borders[b].name;
        border_reports[b].meshes = static_cast<int>(which[b].size());
        continue;
      }
      BorderReport& br = border_reports[b];
      br.name = borders[b].name;
      br.meshes = static_cast<int>(which[b].size());
      if (!results[b]) {
        // §4 only makes the loops more alike; the semantic borders are loops already. A failure
        // here (a zone the flow cannot close in one mesh) keeps them rather than losing the kit.
        if (results[b].error().code == ErrorCode::Cancelled) return results[b].error();
        br.warnings.push_back(build_warning("contour_failed", "border '" + borders[b].name + "': §4 could not move its loops (" +
                                            results[b].error().message + "); kept the original borders", {}, borders[b].name));
        continue;
      }
      const BorderContours& result = *results[b];
      br.E_dis_initial = result.energy_before;
      br.contour_iterations = result.iterations;
      br.contour_objective = result.nearest_pairs ? std::to_string(options.contour.neighbours) + " nearest" : "all pairs";
      br.contour_pairs = result.compared_pairs;
      // The new edge loops (the cut's vertex snapping, or a snapped fallback) can give back more
      // than the flow gained; then the semantic borders are the better loops and stay.
      if (!options.contour.optimize || result.energy_snapped > result.energy_before) {
        br.E_dis_final = result.energy_before;
        if (options.contour.optimize)
          br.warnings.push_back(build_warning("contour_kept_original", "border '" + borders[b].name +
                                "': the new loops were less alike than the original borders; kept the originals", {}, borders[b].name));
        continue;
      }
      br.E_dis_final = result.energy_snapped;
      for (size_t i = 0; i < which[b].size(); ++i) {
        const int m = which[b][i];
        // Loops of different borders must stay apart (each vertex on one loop at most); a flow that
        // reached another border's loop is not applied on that mesh.
        std::set<int> others;
        for (int o = 0; o < num_borders; ++o)
          if (o != b) others.insert(moved[o].loops[m].begin(), moved[o].loops[m].end());
        const IndividualLoop& individual = result.meshes[i];
        const std::vector<int>& loop = individual.loop;
        const int input_vertices = collection.meshes[m].num_vertices();  // ids above name the cut's new vertices
        std::vector<int> faces_changed;
        if (!individual.cut.loop.empty()) {
          for (const CutFace& c : individual.cut.faces) faces_changed.push_back(c.face);
          faces_changed.insert(faces_changed.end(), individual.cut.moved_faces.begin(), individual.cut.moved_faces.end());
        } else {
          for (Eigen::Index f = 0; f < individual.side.size(); ++f)
            if (individual.side(f) >= 0 && individual.side(f) != sides[b][m](f)) faces_changed.push_back(static_cast<int>(f));
        }
        std::vector<int> reached;
        for (int f : faces_changed)
          for (int k = 0; k < 3; ++k) reached.push_back(collection.meshes[m].F(f, k));
        if (std::any_of(loop.begin(), loop.end(), [&](int v) { return v < input_vertices && others.count(v) > 0; }) ||
            std::any_of(reached.begin(), reached.end(), [&](int v) { return others.count(v) > 0 || changed[m][v]; })) {
          br.warnings.push_back(build_warning("contour_kept_original", "border '" + borders[b].name + "', mesh '" + collection.mesh_id(m) + "'" +
                                ": the optimized loop reached another border's loop or changes; kept the original there", collection.mesh_id(m), borders[b].name));
          continue;
        }
        for (int v : reached) changed[m][v] = 1;
        if (!individual.snapped_because.empty())
          br.warnings.push_back(build_warning("contour_snapped", individual.snapped_because + "; the contour was snapped to mesh vertices instead", collection.mesh_id(m), borders[b].name));
        if (!individual.cut.loop.empty()) {
          ICOMP_TRY_ASSIGN(moved[b].loops[m], apply_contour_cut(meshes[m], individual.cut, input_vertices, {&meshes[m].labels}, face_slot[m],
                                                                {borders[b].slot_a, borders[b].slot_b}, painted[m]));
          continue;
        }
        moved[b].loops[m] = loop;
        // Only faces this border's contour moved change slot (the zone, plus islands the snap
        // gave back to their surrounding side); other borders' faces stay as they are.
        for (int f : faces_changed) face_slot[m](f) = individual.side(f) == 0 ? borders[b].slot_a : borders[b].slot_b;
      }
    }
    borders = std::move(moved);
    for (int m = 0; m < num_meshes; ++m)
      if (meshes[m].num_faces() != collection.meshes[m].num_faces()) topology[m] = build_topology(meshes[m]);
  }
  // A loop edge pair around one face would flatten that face onto the common loop.
  for (int b = 0; b < num_borders; ++b)
    for (int m = 0; m < num_meshes; ++m)
      if (!borders[b].loops[m].empty())
        cut_loop_ears(meshes[m].F, topology[m], face_slot[m], borders[b].slot_a, borders[b].slot_b, borders[b].loops[m]);
  return staged;
}

}  // namespace icomp
