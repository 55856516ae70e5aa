// build_kit: the whole run from a Collection to a printable Kit — §4 contour optimization, §5.1
// initial common loops, §5.2 joint refinement, §6 partition, caps and connectors — each stage
// plain data in, plain data out, with progress, cancellation and a report of what it measured.
#pragma once

#include <Eigen/Core>
#include <Eigen/Geometry>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <map>
#include <numeric>
#include <set>
#include <string>
#include <vector>

#include "icomp/assembly/kit.hpp"
#include "icomp/collection/collection.hpp"
#include "icomp/components/partition.hpp"
#include "icomp/components/print_scale.hpp"
#include "icomp/components/seal.hpp"
#include "icomp/components/watertight.hpp"
#include "icomp/contour/contour_flow.hpp"
#include "icomp/contour/intermediate_zone.hpp"
#include "icomp/contour/local_frame.hpp"
#include "icomp/core/error.hpp"
#include "icomp/core/parallel.hpp"
#include "icomp/core/progress.hpp"
#include "icomp/core/rotation_between.hpp"
#include "icomp/core/topology.hpp"
#include "icomp/deform/c1_continuity.hpp"
#include "icomp/deform/fold_guard.hpp"
#include "icomp/deform/joint_refinement.hpp"
#include "icomp/deform/vertex_distortion.hpp"
#include "icomp/loops/common_loop.hpp"
#include "icomp/loops/loop_correspondence.hpp"
#include "icomp/loops/loop_ears.hpp"
#include "icomp/loops/loop_refinement.hpp"
#include "icomp/spatial/geodesic.hpp"
#include "icomp/spatial/self_intersection.hpp"

namespace icomp {

struct BuildOptions {
  ContourOptions contour;             // §4; contour.optimize = false keeps the semantic borders
  CommonLoopOptions common_loop;      // §5.1
  JointRefinementOptions refinement;  // §5.2
  // Fold guard (deform/fold_guard.hpp): when §5.2 makes a mesh pass through itself, the parts taking
  // part get pose weight fold_pose_weight (then ×3 per further round) and that mesh is solved again
  // with its loops held, up to fold_rounds times, while the new crossings fall; then the same on
  // §7.1 (its band solved again with the raised weights). 0: off.
  int fold_rounds = 5;
  double fold_pose_weight = 0.03;
  bool refine_loops = true;           // insert every common-loop vertex into every loop (loop_refinement.hpp)
  bool c1_continuity = true;          // §7.1: matching normals across every seam after §5.2
  C1Options c1;
  ComponentsOptions components;       // §6 caps and connectors (millimetres)
  PrintScaleOptions print;            // assembled print height in millimetres (default 80)
  std::map<std::string, Eigen::VectorXd> vertex_weights;  // §7.3 painted weights per mesh name (#V)
  int loop_frame_samples = 64;        // uniform samples a loop's local frame is fitted to
  bool build_components = true;       // false: stop after §5.2 (evaluation needs only the deformation)
  int threads = 1;                    // borders in §4 and meshes in §5.2 concurrently; results do not depend on it
  bool fit_connectors = true;         // shrink a connector that does not fit its cap (false: that is an error)
  double connector_shrink = 0.8;      // factor per attempt
  double min_connector_size_mm = 2.0; // below this a border is sealed without a connector (and reported)
  // Where a part's surface turns in over its cap at the rim, or passes through itself near a border,
  // up to unfold_rounds rounds smooth the part within unfold_radius (of the loop's diameter) of the
  // crossings (unfolding_moves in seal.hpp). 0: off.
  int unfold_rounds = 3;
  double unfold_radius = 0.3;
  // Where a deformed mesh still passes through itself within one part after the fold guard, up to
  // relax_rounds rounds smooth it within relax_radius (of its diagonal, doubled after a round that
  // did not help) of those crossings (relax_part_folds in deform/fold_guard.hpp). 0: off.
  int relax_rounds = 3;
  double relax_radius = 0.01;
};

struct MeshReport {
  std::string name;
  int vertices = 0, faces = 0;
  double arap_energy = 0;           // normalized E_def^m after §5.2
  double max_displacement_rel = 0;  // max ‖V' − V‖ / bbox diagonal
  double mean_displacement_rel = 0;
  int self_crossings = 0;           // of the deformed mesh (spatial/self_intersection.hpp)
  int input_self_crossings = 0;     // of the input mesh, as the collection counted them
  double fold_pose_weight = 0;      // the largest pose weight the fold guard gave its parts (0: none)
  std::vector<std::string> fold_guarded_slots;  // the slots it gave pose weight
  double c1_blend = 1;              // the fraction of §7.1's shape kept where §7.1 folded it even with pose weight (1: §7.1 in full)
  std::vector<std::string> c1_blended_slots;    // the slots of those folds, blended toward §5.2 near them
  int relaxed_vertices = 0;         // vertices smoothed where the mesh still passed through itself within a part
  double relax_max_move_rel = 0;    // the farthest of those moves / bbox diagonal
};

struct BorderReport {
  std::string name;
  int meshes = 0;
  double E_dis_initial = 0, E_dis_final = 0;  // §4 objective before and after (snapped loops)
  int contour_iterations = 0;
  int common_loop_vertices = 0;
  int loop_vertices_inserted = 0;             // mesh vertices added so every loop passes every common-loop vertex
  double max_loop_mismatch_rel = 0;           // §5.2 interchangeability, relative to the bbox diagonal
  double seam_normal_angle_deg_before = 0;    // §7.1: mean angle between the two sides' normals across
  double seam_normal_angle_deg_after = 0;     //   the seam, over all pairs of meshes (after = before without C1)
  bool has_connector = false;
  double connector_size_mm = 0;      // 0 when the border has none
  int cap_crossings = 0;             // places a component's cap crosses its own surface (0 = none)
  double cap_crossing_from_rim_mm = 0;  // the farthest of them from its rim
  int folded_components = 0;         // components passing through themselves before sealing: they do not bound the cap
  int unfolded_vertices = 0;         // part vertices smoothed where a part crossed its cap or itself near the rim
  double unfold_max_move_mm = 0;     // the farthest of those moves
  std::vector<std::string> warnings; // e.g. a connector shrunk or dropped to fit a small cap
};

struct ComponentReport {
  std::string id, mesh, slot;
  bool watertight = false;
  int genus = -1;
  double volume_mm3 = 0;
  int self_crossings = 0;  // the closed component passing through itself (0: none)
};

struct StageReport {
  std::string name;
  double seconds = 0;
};

struct BuildReport {
  std::vector<MeshReport> meshes;
  std::vector<BorderReport> borders;
  std::vector<ComponentReport> components;
  std::vector<StageReport> stages;
  double total_seconds = 0;
  double mm_per_unit = 1;       // print scale applied to the aligned collection
  double total_arap_energy = 0; // Σ_m w_m E_def^m
  std::vector<int> fold_guard_crossings;  // new self-crossings summed over the meshes after §5.2 and after each fold-guard round
  int fold_guard_kept = 0;                // which of them is the kept result
  std::vector<int> fold_guard_c1_crossings;  // the same after §7.1 and after each guard round on it (the last kept is the least)
  std::vector<std::string> warnings;  // the collection's parts the kit leaves out, and why
};

struct KitBuild {
  Kit kit;                              // components carry their geometry (millimetres)
  BuildReport report;
  std::vector<Mesh> deformed;           // per mesh, the deformed mesh in the collection frame (model units)
  std::vector<Eigen::VectorXd> distortion;  // per mesh, per-vertex ARAP cell energy (the Fig. 23 heat map)
};

namespace pipeline_detail {

inline double seconds_since(std::chrono::steady_clock::time_point start) {
  return std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
}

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

inline Eigen::Matrix4d to_matrix(const RigidMotion& motion, double scale = 1.0) {
  Eigen::Matrix4d T = Eigen::Matrix4d::Identity();
  T.topLeftCorner<3, 3>() = motion.R;
  T.topRightCorner<3, 1>() = scale * motion.s;
  return T;
}

// A height-field cap needs the common loop to project to a simple polygon on the border frame's
// xy-plane. The §5.1 frame's least-squares plane can fold a saddle-shaped loop; the plane of the
// loop's vector area (½ Σ p_i × p_i+1) keeps the largest projected area and rarely does. When
// the projection folds, the border frame is turned (minimal rotation, +z kept on slot_b's side)
// to that plane; the frames and the loop change together, so the kit stays consistent.
inline void face_cap_plane_to_vector_area(BorderInput& in) {
  const Eigen::MatrixXd& L = in.common_loop;
  std::vector<int> idx(static_cast<size_t>(L.rows()));
  std::iota(idx.begin(), idx.end(), 0);
  if (!planar::self_crossing(L, idx)) return;
  const Eigen::Vector3d centroid = L.colwise().mean().transpose();
  Eigen::Vector3d area = Eigen::Vector3d::Zero();
  for (Eigen::Index i = 0; i < L.rows(); ++i) {
    const Eigen::Vector3d p = L.row(i).transpose() - centroid, q = L.row((i + 1) % L.rows()).transpose() - centroid;
    area += p.cross(q);
  }
  if (!(area.norm() > 0)) return;
  // The collection's loops run clockwise seen from +z, so their vector area points along −z.
  const Eigen::Vector3d normal = -area.normalized();
  if (normal.z() <= 0) return;
  const Eigen::Matrix3d R = rotation_between(normal, Eigen::Vector3d::UnitZ());
  in.common_loop = (L * R.transpose()).eval();
  Eigen::Matrix4d back = Eigen::Matrix4d::Identity();
  back.topLeftCorner<3, 3>() = R.transpose();
  for (BorderComponent& c : in.components) c.frame = c.frame * back;
}

// Where a part's surface turns in over its cap at the rim, or passes through itself near the border
// (prepared: the border's sealing, with cap crossings or folded parts), relaxes that crease
// (unfolding_moves) in the parts (sealed_so_far, through owners: (mesh, component) per
// in.components entry) and prepares the border again; a round is kept only if neither the cap's
// crossings, the folded parts nor any touched part's own crossings grow, and one of them falls.
inline void unfold_over_caps(const BorderInput& in, const std::vector<std::pair<int, int>>& owners,
                             const std::vector<std::vector<Component>>& parts, std::vector<std::vector<Mesh>>& sealed_so_far,
                             Expected<BorderSealing>& prepared, const BuildOptions& options, BorderReport& r) {
  auto folded = [](const BorderSealing& s) { return std::count(s.folded.begin(), s.folded.end(), 1); };
  if (!prepared || (prepared->cap_crossings == 0 && folded(*prepared) == 0) || options.unfold_rounds <= 0) return;
  std::set<std::pair<int, int>> unfolded;  // (component, vertex) moved
  std::vector<std::vector<int>> fixed(in.components.size());  // per component: its loops' vertices
  for (size_t i = 0; i < owners.size(); ++i) {
    const auto [m, c] = owners[i];
    for (const ComponentLoop& cl : parts[m][c].loops) fixed[i].insert(fixed[i].end(), cl.loop.begin(), cl.loop.end());
  }
  const Eigen::MatrixXd loop2d = in.common_loop.leftCols(2);
  const double radius = options.unfold_radius * (loop2d.colwise().maxCoeff() - loop2d.colwise().minCoeff()).norm();
  for (int round = 0; round < options.unfold_rounds && (prepared->cap_crossings > 0 || folded(*prepared) > 0); ++round) {
    std::vector<VertexMove> moves;
    for (const VertexMove& mv : unfolding_moves(in, *prepared, fixed, radius)) {
      const auto [m, c] = owners[mv.component];
      if (mv.vertex < parts[m][c].mesh.num_vertices()) moves.push_back(mv);  // earlier borders' caps stay as they are
    }
    if (moves.empty()) break;
    std::vector<int> touched;  // components the moves change
    std::vector<Eigen::Vector3d> before;
    for (const VertexMove& mv : moves) {
      const auto [m, c] = owners[mv.component];
      before.push_back(sealed_so_far[m][c].V.row(mv.vertex).transpose());
      if (std::find(touched.begin(), touched.end(), mv.component) == touched.end()) touched.push_back(mv.component);
    }
    auto self_crossings = [&](int k) {
      const Mesh& part = sealed_so_far[owners[k].first][owners[k].second];
      return edge_face_crossings(part.V, part.F).size();
    };
    std::vector<size_t> crossings_before;
    for (int k : touched) crossings_before.push_back(self_crossings(k));
    auto place = [&](double t) {  // t of the way from before to the moves' positions
      for (size_t i = 0; i < moves.size(); ++i) {
        const auto [m, c] = owners[moves[i].component];
        sealed_so_far[m][c].V.row(moves[i].vertex) = (before[i] + t * (moves[i].position - before[i])).transpose();
      }
    };
    // The least of the relaxation that helps: a quarter, half, or all of each move.
    bool kept = false;
    for (const double t : {0.25, 0.5, 1.0}) {
      place(t);
      bool no_new_crossings = true, fewer_crossings = false;
      for (size_t i = 0; i < touched.size() && no_new_crossings; ++i) {
        const size_t now = self_crossings(touched[i]);
        no_new_crossings = now <= crossings_before[i];
        fewer_crossings |= now < crossings_before[i];
      }
      if (!no_new_crossings) continue;
      Expected<BorderSealing> again = prepare_border_sealing(in, options.components);
      if (again && again->cap_crossings <= prepared->cap_crossings && folded(*again) <= folded(*prepared) &&
          (again->cap_crossings < prepared->cap_crossings || folded(*again) < folded(*prepared) || fewer_crossings)) {
        prepared = std::move(again);
        for (const VertexMove& mv : moves) {
          unfolded.insert({mv.component, mv.vertex});
          r.unfold_max_move_mm = std::max(r.unfold_max_move_mm, t * mv.distance);
        }
        r.unfolded_vertices = static_cast<int>(unfolded.size());
        kept = true;
        break;
      }
    }
    if (!kept) {
      place(0.0);
      break;
    }
  }
  if (r.unfolded_vertices > 0)
    r.warnings.push_back("border '" + in.name + "': a part's surface crossed its cap or itself near the rim; " +
                         std::to_string(r.unfolded_vertices) + " of its vertices were smoothed off the cap (moved at most " +
                         std::to_string(r.unfold_max_move_mm) + " mm)");
}

// Seals one border with the largest connector that fits, trying both ways round: the paper's
// male on slot_b, and the male on slot_a (the socket then goes into slot_b's parts, which is the
// better side when slot_a's parts are thin, e.g. a leg against a torso). A connector that does not
// fit is shrunk by connector_shrink down to min_connector_size_mm; below that the border is sealed
// without one. The report says what was done.
inline Expected<SealedBorder> seal_with_largest_connector(const BorderInput& in, const Expected<BorderSealing>& prepared,
                                                          const BuildOptions& options, BorderReport& report) {
  struct Attempt {
    Expected<SealedBorder> sealed = make_error(ErrorCode::Cancelled, "not tried");
    double size = 0;
  };
  // The cap and the components' trees are the same for every connector size: prepared once per side.
  auto search = [&](const BorderInput& input, const BorderSealing& sealing) {
    Attempt a;
    ComponentsOptions o = options.components;
    a.sealed = seal_border(input, sealing, o);
    while (!a.sealed && options.fit_connectors && o.add_connectors &&
           o.connector.size * options.connector_shrink >= options.min_connector_size_mm) {
      ConnectorOptions& c = o.connector;
      c.size *= options.connector_shrink;
      c.depth *= options.connector_shrink;
      c.bevel *= options.connector_shrink;
      c.mouth_chamfer *= options.connector_shrink;
      a.sealed = seal_border(input, sealing, o);
    }
    if (a.sealed) a.size = o.add_connectors ? o.connector.size : 0.0;
    return a;
  };
  Attempt best;
  if (prepared) best = search(in, *prepared);
  else best.sealed = prepared.error();
  const bool full_size = best.sealed && best.size == options.components.connector.size;
  if (options.components.add_connectors && !full_size) {
    const BorderInput exchanged = with_sides_exchanged(in);
    const Expected<BorderSealing> exchanged_prepared =
        prepared ? Expected<BorderSealing>(with_sides_exchanged(*prepared)) : prepare_border_sealing(exchanged, options.components);
    if (exchanged_prepared) {
      Attempt other = search(exchanged, *exchanged_prepared);
      if (other.sealed && other.size > best.size) best = std::move(other);
    }
  }
  if (!best.sealed && options.components.add_connectors && options.fit_connectors) {
    const std::string reason = best.sealed.error().message;
    ComponentsOptions o = options.components;
    o.add_connectors = false;
    best.sealed = prepared ? seal_border(in, *prepared, o) : Expected<SealedBorder>(prepared.error());
    best.size = 0;
    if (best.sealed) report.warnings.push_back(reason + "; sealed without a connector");
  }
  if (!best.sealed) return best.sealed.error();
  report.cap_crossings = best.sealed->cap_crossings;
  report.cap_crossing_from_rim_mm = best.sealed->cap_crossing_from_rim;
  report.folded_components = best.sealed->folded_components;
  if (report.folded_components > 0)
    report.warnings.push_back("border '" + in.name + "': " + std::to_string(report.folded_components) +
                              " of its components pass through themselves before sealing (the deformation folded them); "
                              "the cap is fitted to the others");
  if (best.sealed->cap_crossings > 0)
    report.warnings.push_back("border '" + in.name + "': a cap still crosses its component's surface at " +
                              std::to_string(best.sealed->cap_crossings) + " places, at most " +
                              std::to_string(best.sealed->cap_crossing_from_rim) + " mm from the rim");
  if (best.sealed->cap.margin < options.components.cap.margin)
    report.warnings.push_back("border '" + in.name + "': the meshes leave no room for the cap's " +
                              std::to_string(options.components.cap.margin) + " mm margin; kept " +
                              std::to_string(best.sealed->cap.margin) + " mm");
  if (best.size > 0 && best.size != options.components.connector.size)
    report.warnings.push_back("border '" + in.name + "': connector reduced to " + std::to_string(best.size) +
                              " mm to fit the cap" + (best.sealed->male_slot == in.slot_b ? "" : " (male on slot_a's side)"));
  report.connector_size_mm = best.size;
  return std::move(*best.sealed);
}

}  // namespace pipeline_detail

// One border's loops as §5.1 takes them: per mesh having the loop, its vertex positions (mesh
// frame) and the same points in the border's local frame (fitted per loop, one shared up axis).
struct BorderLoops {
  std::vector<int> meshes;
  std::vector<Eigen::MatrixXd> world, local;
};
inline BorderLoops border_local_loops(const std::vector<Mesh>& meshes, const Border& border, const BuildOptions& options) {
  using namespace pipeline_detail;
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

// The whole run. Stage names reported to `progress`: "contours", "common loops", "refinement",
// "seams" (§7.1, unless switched off), "components". Fails (with every reason) when the collection is not buildable.
inline Expected<KitBuild> build_kit(const Collection& collection, const BuildOptions& options,
                                    const Progress& progress = {}) {
  using namespace pipeline_detail;
  using clock = std::chrono::steady_clock;
  ICOMP_TRY(collection_status(collection));
  const auto run_start = clock::now();
  KitBuild out;
  const int num_meshes = static_cast<int>(collection.meshes.size());
  // A border without a single loop in any mesh (slots that touch in one mesh only, along an arc)
  // has nothing to make common; it is left out, and the parts that meet there with it.
  std::vector<Border> borders;
  for (const Border& b : collection.borders)
    if (b.num_loops() > 0) borders.push_back(b);
    else out.report.warnings.push_back("border '" + b.name + "' is a loop in no mesh; left out (the parts meeting there are too)");
  const int num_borders = static_cast<int>(borders.size());
  BuildReport& report = out.report;
  std::vector<Eigen::VectorXi> face_slot = collection.face_slot;
  std::vector<Topology> topology;
  for (const Mesh& m : collection.meshes) topology.push_back(build_topology(m));
  report.borders.resize(num_borders);
  // The meshes as the stages after §4 see them: §4's cuts and the loop refinement add vertices and faces.
  std::vector<Mesh> meshes = collection.meshes;
  // Painted §7.3 weights, one per vertex of the input mesh: those painted on the page (the build
  // options) replace the collection's (from its manifest) for their mesh.
  std::vector<Eigen::VectorXd> painted(num_meshes);
  for (int m = 0; m < num_meshes; ++m) {
    const auto weights = options.vertex_weights.find(collection.mesh_id(m));
    const bool from_options = weights != options.vertex_weights.end();
    if (from_options) painted[m] = weights->second;
    else if (m < static_cast<int>(collection.vertex_weights.size())) painted[m] = collection.vertex_weights[m];
    if ((from_options || painted[m].size() != 0) && painted[m].size() != meshes[m].V.rows())
      return make_error(ErrorCode::InvalidArgument, meshes[m].name + ": " + std::to_string(painted[m].size()) +
                                                        " painted weights for " + std::to_string(meshes[m].V.rows()) + " vertices");
  }

  // §4: move every border's loops until they are as alike as possible. All zones are restricted
  // from the original borders first, so each border's result only touches its own faces.
  auto stage_start = clock::now();
  {
    // The §4 zone (50% of each region's area by geodesic distance), cut to the faces each border owns.
    std::vector<std::vector<Eigen::VectorXi>> sides(num_borders, std::vector<Eigen::VectorXi>(num_meshes));
    std::vector<std::vector<std::vector<int>>> zones(num_borders, std::vector<std::vector<int>>(num_meshes));
    for (int m = 0; m < num_meshes && options.contour.optimize; ++m) {
      ICOMP_TRY(progress.report("contours", 0.0));
      const std::vector<int> owner = nearest_border(topology[m], face_slot[m], borders, m);
      ICOMP_TRY_ASSIGN(const GeodesicSolver geodesic, GeodesicSolver::build(collection.meshes[m].V, collection.meshes[m].F));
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
        report.borders[b].name = borders[b].name;
        report.borders[b].meshes = static_cast<int>(which[b].size());
        continue;
      }
      if (!results[b]) return results[b].error();
      const BorderContours& result = *results[b];
      BorderReport& br = report.borders[b];
      br.name = borders[b].name;
      br.meshes = static_cast<int>(which[b].size());
      br.E_dis_initial = result.energy_before;
      br.contour_iterations = result.iterations;
      // The new edge loops (the cut's vertex snapping, or a snapped fallback) can give back more
      // than the flow gained; then the semantic borders are the better loops and stay.
      if (!options.contour.optimize || result.energy_snapped > result.energy_before) {
        br.E_dis_final = result.energy_before;
        if (options.contour.optimize)
          br.warnings.push_back("border '" + borders[b].name +
                                "': the new loops were less alike than the original borders; kept the originals");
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
          br.warnings.push_back("border '" + borders[b].name + "', mesh " + collection.mesh_id(m) +
                                ": the optimized loop reached another border's loop or changes; kept the original there");
          continue;
        }
        for (int v : reached) changed[m][v] = 1;
        if (!individual.snapped_because.empty())
          br.warnings.push_back(individual.snapped_because + "; the contour was snapped to mesh vertices instead");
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
  report.stages.push_back({"contours", seconds_since(stage_start)});

  // §5.1: per border, every loop in its local frame, then the constrained solve for the common loop.
  stage_start = clock::now();
  std::vector<Eigen::MatrixXd> common_loops(num_borders);
  std::vector<LoopBinding> bindings;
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
      report.borders[b].warnings.push_back("border '" + borders[b].name + "': the common loop solve ended with " + to_string(common.status) +
                            " after " + std::to_string(common.iterations) + " iterations; the kit uses its last ordered point");
    common_loops[b] = common.V_c;
    for (size_t i = 0; i < which.size(); ++i) {
      const int m = which[i];
      const std::string who = collection.meshes[m].name + ", border " + borders[b].name;
      ICOMP_TRY_ASSIGN(LoopCorrespondence correspondence, correspond_by_arclength(local[i], common.t[i], who));
      LoopBinding binding;
      binding.mesh = m;
      binding.border = b;
      binding.vertices = borders[b].loops[m];
      binding.segment = std::move(correspondence.segment);
      binding.alpha = std::move(correspondence.alpha);
      binding.motion = fit_rigid_motion(combination_points(binding.segment, binding.alpha, common.V_c), world[i]);
      bindings.push_back(std::move(binding));
    }
    report.borders[b].common_loop_vertices = static_cast<int>(common.V_c.rows());
  }
  report.stages.push_back({"common loops", seconds_since(stage_start)});

  // Every loop through every vertex of its common loop, so all rims of a border trace the same
  // polyline (loop_refinement.hpp); the meshes gain those vertices.
  if (options.refine_loops)
    for (LoopBinding& binding : bindings) {
      ICOMP_TRY_ASSIGN(const int added,
                       refine_loop_at_common_vertices(meshes[binding.mesh], face_slot[binding.mesh], painted[binding.mesh],
                                                      binding, static_cast<int>(common_loops[binding.border].rows())));
      borders[binding.border].loops[binding.mesh] = binding.vertices;
      report.borders[binding.border].loop_vertices_inserted += added;
    }

  // §5.2 (+ §7.3 weights): refine all common loops and deform every mesh jointly.
  stage_start = clock::now();
  std::vector<JointMesh> joint(num_meshes);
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
  ICOMP_TRY_ASSIGN(JointRefinementResult refined,
                   joint_refinement(joint, common_loops, bindings, refinement_options, progress));
  // The fold guard: parts §5.2 folded through themselves or each other keep their pose instead.
  const int num_slots = static_cast<int>(collection.slots.size());
  std::vector<int> input_crossings(num_meshes, 0);
  for (int m = 0; m < num_meshes && m < static_cast<int>(collection.info.size()); ++m) input_crossings[m] = collection.info[m].self_crossings;
  std::vector<double> c1_blend(num_meshes, 1.0);  // per mesh the fraction of §7.1 kept near the folds it blended back
  std::vector<std::vector<char>> c1_blended(num_meshes, std::vector<char>(num_slots, 0));
  std::vector<FoldGuardState> guarded(num_meshes);  // per mesh the pose weights the guard kept
  for (FoldGuardState& g : guarded) g.slots.assign(num_slots, 0);
  // Mesh m's crossings as Vm has them and the slots taking part; a mesh no worse than its input
  // gets no slot (it is left be). Each mesh keeps one tree for it, refitted to every shape counted
  // (a mesh is counted once per guard round and blend, and relaxed; building a tree costs more than
  // the count); the first count builds it (TriangleTree::refit of an empty tree).
  std::vector<TriangleTree> crossing_trees(num_meshes);
  auto mesh_crossings = [&](int m, const Eigen::MatrixXd& Vm) {
    FoldedParts parts = folded_parts(Vm, meshes[m].F, face_slot[m], num_slots, &crossing_trees[m]);
    if (parts.crossings <= input_crossings[m]) parts.folded.assign(parts.folded.size(), 0);
    return parts;
  };
  auto new_crossings = [&](const std::vector<FoldedParts>& parts) {
    int total = 0;
    for (int m = 0; m < num_meshes; ++m) total += std::max(parts[m].crossings - input_crossings[m], 0);
    return total;
  };
  auto any_folded = [](const FoldedParts& parts) { return std::find(parts.folded.begin(), parts.folded.end(), 1) != parts.folded.end(); };
  std::vector<Eigen::MatrixXi> faces(num_meshes);
  std::vector<int> num_vertices(num_meshes);
  for (int m = 0; m < num_meshes; ++m) faces[m] = meshes[m].F, num_vertices[m] = meshes[m].num_vertices();
  FoldGuardOptions guard_options;
  guard_options.rounds = options.fold_rounds;
  guard_options.pose_weight = options.fold_pose_weight;
  guard_options.base_pose_weight = refinement_options.arap.pose_weight;
  guard_options.threads = options.threads;
  auto keep_pose = [&](int m) { joint[m].pose_weights = guarded[m].pose; };
  std::vector<FoldedParts> folds;  // per mesh, of its kept shape after §5.2 and the guard
  std::vector<std::vector<int>> held(num_meshes);  // per mesh its loop vertices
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
    ICOMP_TRY_ASSIGN(const FoldGuardRun run, run_fold_guard(faces, face_slot, num_vertices, input_crossings, input_crossings,
                                                            refined.V, guard_options, solve, mesh_crossings, keep, folds, guarded));
    report.fold_guard_crossings = run.totals;
    report.fold_guard_kept = run.best_round;
    if (report.fold_guard_kept > 0) {
      refined.deformation_energy = 0;
      for (int m = 0; m < num_meshes; ++m) refined.deformation_energy += joint[m].weight * refined.mesh_energy[m];
    }
  }
  report.stages.push_back({"refinement", seconds_since(stage_start)});

  // §7.1: turn the surface near every seam to the meshes' mean normal there.
  stage_start = clock::now();
  std::vector<FoldedParts> final_parts = folds;  // per mesh its crossings as deformed at the end, when the guard counted them
  // What the guard leaves passing through itself within a part is relaxed near those crossings,
  // loops held (relax_part_folds). parts: the meshes' crossings in V, when counted (updated); true
  // when a mesh changed.
  std::vector<int> relaxed_vertices(num_meshes, 0);
  std::vector<double> relax_max_move(num_meshes, 0.0);  // relative to the mesh's diagonal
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
    // The band §7.1 turns with its rims' normals can fold a part too (FourLeg: 388's ear, 390's
    // head; the example's thin ears and tails): the same guard, on §7.1, for the meshes it added
    // crossings to, and where that does not undo them, those parts take §7.1 only in part.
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
      ICOMP_TRY_ASSIGN(const FoldGuardRun run, run_fold_guard(faces, face_slot, num_vertices, input_crossings, allowed, c1.V,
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
    report.stages.push_back({"seams", seconds_since(stage_start)});
  } else {
    relax_folds(refined.V, final_parts);
    const std::vector<double> angles =
        seam_angles(joint, refined.V, refined.common_loops, bindings, refined.motions, options.c1.samples);
    for (int b = 0; b < num_borders; ++b)
      report.borders[b].seam_normal_angle_deg_before = report.borders[b].seam_normal_angle_deg_after = angles[b] * 180 / M_PI;
  }
  crossing_trees = std::vector<TriangleTree>(num_meshes);  // counted no more: their memory back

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
      report.warnings.push_back(mr.name + ": the deformed mesh passes through itself (" + std::to_string(mr.self_crossings) +
                                " edges cross a face, " + std::to_string(before) + " before the deformation): a part folds, "
                                "or two of its parts overlap when assembled as they were");
    mr.fold_pose_weight = guarded[m].weight;
    for (int s = 0; s < num_slots; ++s)
      if (guarded[m].slots[s]) mr.fold_guarded_slots.push_back(collection.slots[s].name);
    mr.c1_blend = c1_blend[m];
    for (int s = 0; s < num_slots; ++s)
      if (c1_blended[m][s]) mr.c1_blended_slots.push_back(collection.slots[s].name);
    mr.relaxed_vertices = relaxed_vertices[m];
    mr.relax_max_move_rel = relax_max_move[m];
    if (mr.relaxed_vertices > 0)
      report.warnings.push_back(mr.name + ": the deformation passed a part through itself; " + std::to_string(mr.relaxed_vertices) +
                                " vertices there were smoothed (moved at most " + std::to_string(mr.relax_max_move_rel) +
                                " of the mesh's diagonal)");
    report.meshes.push_back(mr);
    out.distortion.push_back(vertex_distortion(meshes[m].V, deformed.V, deformed.F));
    out.deformed.push_back(std::move(deformed));
  }
  report.total_arap_energy = refined.deformation_energy;
  out.kit.name = collection.name;
  for (const Slot& s : collection.slots) out.kit.slots.push_back({s.name, s.label, s.instance, s.optional});
  for (int m = 0; m < num_meshes; ++m) out.kit.meshes.push_back(collection.mesh_id(m));
  for (int b = 0; b < num_borders; ++b) report.borders[b].max_loop_mismatch_rel = refined.max_loop_mismatch[b];
  if (!options.build_components) {
    report.total_seconds = seconds_since(run_start);
    return out;
  }

  // Print scale: the reference mesh's deformed height becomes print_height_mm; everything after
  // this point (caps, connectors, exports) is in millimetres.
  stage_start = clock::now();
  ICOMP_TRY(progress.report("components", 0.0));
  int reference = 0;
  for (int m = 0; m < num_meshes; ++m)
    if (m < static_cast<int>(collection.info.size()) && collection.info[m].reference) reference = m;
  ICOMP_TRY_ASSIGN(const double mm, print_scale_factor(refined.V[reference], options.print));
  report.mm_per_unit = mm;

  // §6: partition every deformed mesh into one open component per slot.
  std::vector<std::vector<Component>> parts(num_meshes);
  std::vector<std::vector<int>> partition_index(num_meshes, std::vector<int>(num_borders, -1));
  for (int m = 0; m < num_meshes; ++m) {
    Mesh scaled = out.deformed[m];
    scaled.V *= mm;
    std::vector<PartitionBorder> pb;
    for (int b = 0; b < num_borders; ++b)
      if (!borders[b].loops[m].empty()) {
        partition_index[m][b] = static_cast<int>(pb.size());
        pb.push_back({borders[b].name, borders[b].slot_a, borders[b].slot_b, borders[b].loops[m]});
      }
    std::vector<std::string> skipped;
    ICOMP_TRY_ASSIGN(parts[m], partition_mesh(scaled, face_slot[m], pb, &skipped));
    for (const std::string& why : skipped) report.warnings.push_back(why + "; that component is left out of the kit");
  }
  auto component_of = [&](int m, int slot) -> int {
    for (size_t i = 0; i < parts[m].size(); ++i)
      if (parts[m][i].slot == slot) return static_cast<int>(i);
    return -1;
  };
  auto motion_of = [&](int m, int b) -> const RigidMotion* {
    for (size_t i = 0; i < bindings.size(); ++i)
      if (bindings[i].mesh == m && bindings[i].border == b) return &refined.motions[i];
    return nullptr;
  };
  // Per component: the patches that close it and its connection frames.
  std::vector<std::vector<std::vector<CapPatch>>> patches(num_meshes);
  std::vector<std::vector<std::vector<int>>> patch_border(num_meshes);  // index into kit.borders per patch
  std::vector<std::vector<std::vector<KitConnection>>> connections(num_meshes);
  // Per component, its part with the caps of the borders sealed so far: a later border's cap and
  // connector keep clear of them as of the part's own surface (two leg caps of one torso crossed).
  std::vector<std::vector<Mesh>> sealed_so_far(num_meshes);
  for (int m = 0; m < num_meshes; ++m) {
    for (const Component& part : parts[m]) sealed_so_far[m].push_back(part.mesh);
    patches[m].resize(parts[m].size());
    patch_border[m].resize(parts[m].size());
    connections[m].resize(parts[m].size());
  }
  Kit& kit = out.kit;
  for (int b = 0; b < num_borders; ++b) {
    ICOMP_TRY(progress.report("components", 0.8 * b / num_borders));
    BorderInput in;
    in.name = borders[b].name;
    in.slot_a = borders[b].slot_a;
    in.slot_b = borders[b].slot_b;
    in.common_loop = refined.common_loops[b] * mm;
    std::vector<std::pair<int, int>> owners;  // (mesh, component) per BorderInput component
    for (int m = 0; m < num_meshes; ++m) {
      if (borders[b].loops[m].empty()) continue;
      const RigidMotion* motion = motion_of(m, b);
      for (int slot : {borders[b].slot_a, borders[b].slot_b}) {
        const int c = component_of(m, slot);
        if (c < 0 || !motion) continue;
        const Component& part = parts[m][c];
        for (const ComponentLoop& cl : part.loops) {
          if (cl.border != partition_index[m][b]) continue;
          in.components.push_back({&sealed_so_far[m][c], cl.loop, to_matrix(*motion, mm), slot});
          owners.push_back({m, c});
        }
      }
    }
    if (in.components.empty()) {
      report.warnings.push_back("border '" + in.name + "': every component on it was left out; the kit has no such border");
      continue;
    }
    face_cap_plane_to_vector_area(in);
    Expected<BorderSealing> prepared = prepare_border_sealing(in, options.components);
    unfold_over_caps(in, owners, parts, sealed_so_far, prepared, options, report.borders[b]);
    ICOMP_TRY_ASSIGN(const SealedBorder sealed, seal_with_largest_connector(in, prepared, options, report.borders[b]));
    for (size_t i = 0; i < owners.size(); ++i) {
      const auto [m, c] = owners[i];
      ICOMP_TRY_ASSIGN(sealed_so_far[m][c], add_patches(sealed_so_far[m][c], {&sealed.patches[i]}));
      patches[m][c].push_back(sealed.patches[i]);
      patch_border[m][c].push_back(static_cast<int>(kit.borders.size()));
      connections[m][c].push_back({borders[b].name, sealed.patches[i].role.empty() ? "none" : sealed.patches[i].role,
                                   in.components[i].frame});
    }
    KitBorder kb;
    kb.name = borders[b].name;
    kb.slot_a = collection.slots[borders[b].slot_a].name;
    kb.slot_b = collection.slots[borders[b].slot_b].name;
    kb.male_slot = sealed.male_slot >= 0 ? collection.slots[sealed.male_slot].name : "";
    kb.common_loop = in.common_loop;
    kit.borders.push_back(kb);
    report.borders[b].has_connector = sealed.has_connector;
  }
  for (int m = 0; m < num_meshes; ++m) {
    for (size_t c = 0; c < parts[m].size(); ++c) {
      // sealed_so_far holds the part with every patch added, in order: only the check is left.
      Expected<Mesh> closed = close_component(sealed_so_far[m][c], {});
      const std::string slot = collection.slots[parts[m][c].slot].name;
      const std::string mesh_name = collection.mesh_id(m);
      if (!closed) return closed.error().with_context(mesh_name + "/" + slot);
      KitComponent kc;
      kc.id = mesh_name + "/" + slot;
      kc.mesh = mesh_name;
      kc.slot = slot;
      kc.geometry = std::move(*closed);
      kc.geometry.name = kc.id;
      kc.volume_mm3 = signed_volume(kc.geometry.V, kc.geometry.F);
      kc.connections = connections[m][c];
      // add_patches appended each patch's faces, in order, after the part's own.
      kc.face_border = Eigen::VectorXi::Constant(kc.geometry.num_faces(), -1);
      Eigen::Index face = parts[m][c].mesh.num_faces();
      for (size_t p = 0; p < patches[m][c].size(); ++p) {
        kc.face_border.segment(face, patches[m][c][p].F.rows()).setConstant(patch_border[m][c][p]);
        face += patches[m][c][p].F.rows();
      }
      const WatertightReport w = check_watertight(kc.geometry);
      const int self_crossings = static_cast<int>(edge_face_crossings(kc.geometry.V, kc.geometry.F).size());
      if (self_crossings > 0)
        report.warnings.push_back(kc.id + ": the closed component passes through itself (" + std::to_string(self_crossings) +
                                  " edges cross a face); it may not print as one solid" +
                                  (input_crossings[m] > 0 ? " (the input mesh passes through itself at " +
                                                                std::to_string(input_crossings[m]) + " edges)"
                                                          : std::string()));
      report.components.push_back({kc.id, kc.mesh, kc.slot, w.ok(), w.genus, kc.volume_mm3, self_crossings});
      kit.components.push_back(std::move(kc));
    }
  }
  ICOMP_TRY(progress.report("components", 1.0));
  report.stages.push_back({"components", seconds_since(stage_start)});
  report.total_seconds = seconds_since(run_start);
  return out;
}

}  // namespace icomp
