// The data build_kit's stages share: the build options, what every stage measured (the report),
// and the build's result. One header, so each stage (a function in its stage folder) can take and
// fill them without including the whole pipeline.
#pragma once

#include <Eigen/Core>

#include <algorithm>
#include <cmath>
#include <array>
#include <map>
#include <string>
#include <vector>

#include "icomp/assembly/kit.hpp"
#include "icomp/collection/collection.hpp"
#include "icomp/components/print_scale.hpp"
#include "icomp/components/seal.hpp"
#include "icomp/contour/contour_flow.hpp"
#include "icomp/core/mesh.hpp"
#include "icomp/deform/c1_continuity.hpp"
#include "icomp/deform/joint_refinement.hpp"
#include "icomp/loops/common_loop.hpp"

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
  bool close_cycles = true;           // §7.2: every cycle of the slot graph closes for any pick (deform/joint_refinement.hpp)
  C1Options c1;
  ComponentsOptions components;       // §6 caps and connectors (millimetres)
  PrintScaleOptions print;            // assembled print height in millimetres (default 80)
  std::map<std::string, Eigen::VectorXd> vertex_weights;  // §7.3 painted weights per mesh name (#V)
  int loop_frame_samples = 64;        // uniform samples a loop's local frame is fitted to
  bool build_components = true;       // false: stop after §5.2 (evaluation needs only the deformation)
  // Random picks whose stability (assembly/stability.hpp) estimates the share of the kit's
  // combinations that stand (BuildReport::stability_*); 0: not estimated.
  int stability_samples = 10000;
  // Every pair of sibling slots measured for every (neighbour, sibling, sibling) component triple
  // (assembly/sibling_interference.hpp), and the exact share of combinations where siblings pass
  // through each other (BuildReport::sibling).
  bool sibling_interference = true;
  // Past this many triples the share is estimated from sibling_samples random picks, each pick's
  // triples measured (sampled_sibling_table): the triples grow with the cube of the collection
  // (meshes per slot, times two siblings), the random picks do not.
  int sibling_exact_up_to = 100000;
  int sibling_samples = 2000;
  int threads = 1;                    // borders in §4 and meshes in §5.2 concurrently; results do not depend on it
  // Per border the connector: auto (the first of prism, peg, pin that fits with its walls), prism,
  // peg, pin, magnet or none; border_connectors overrides it for the borders it names.
  std::string connector_kind = "auto";
  std::map<std::string, std::string> border_connectors;
  bool fit_connectors = true;         // shrink a connector that does not fit its cap (false: that is an error)
  bool connector_print_heights = true;  // per border and kind, the smallest print height it fits at (BorderReport)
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
  // Which §4 objective ran: every pair of the border's contours, or each against its nearest
  // (ContourOptions::neighbours, for borders of more than all_pairs_up_to meshes), and how many pairs.
  std::string contour_objective = "all pairs";
  int contour_pairs = 0;
  int common_loop_vertices = 0;
  int loop_vertices_inserted = 0;             // mesh vertices added so every loop passes every common-loop vertex
  double max_loop_mismatch_rel = 0;           // §5.2 interchangeability, relative to the bbox diagonal
  double seam_normal_angle_deg_before = 0;    // §7.1: mean angle between the two sides' normals across
  double seam_normal_angle_deg_after = 0;     //   the seam, over all pairs of meshes (after = before without C1)
  bool has_connector = false;
  std::string connector_kind;        // connector_kind_name of the connector it got, "" for none
  std::vector<std::string> connector_misses;  // per kind tried before (or instead of) it, by how much it missed
  // Per kind, the smallest print height (mm) at which it would fit, estimated (+∞: not even 16 times taller).
  std::map<std::string, double> fits_from_print_height_mm;
  double connector_size_mm = 0;      // its connector_size (the prism's base, a diameter); 0 when the border has none
  double connector_depth_mm = 0;     // a keyed connector's height above its cap (the socket is that and the clearance deep); else 0
  int cap_crossings = 0;             // places a component's cap crosses its own surface (0 = none)
  double cap_crossing_from_rim_mm = 0;  // the farthest of them from its rim
  int folded_components = 0;         // components passing through themselves before sealing: they do not bound the cap
  int unfolded_vertices = 0;         // part vertices smoothed where a part crossed its cap or itself near the rim
  double unfold_max_move_mm = 0;     // the farthest of those moves
  std::vector<Problem> warnings;     // e.g. a connector shrunk or dropped to fit a small cap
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

// A group of cycles of the slot graph closed by §7.2 (cycles sharing a border are closed together):
// the slots of each cycle, and the borders whose loops move as one in every mesh. What closing
// cost: total_arap_energy against a build with close_cycles off.
struct CycleReport {
  std::vector<std::vector<std::string>> cycles;  // per cycle, its slots in order
  std::vector<std::string> borders;
};

struct BuildReport {
  std::vector<CycleReport> cycles;
  std::vector<MeshReport> meshes;
  std::vector<BorderReport> borders;
  std::vector<ComponentReport> components;
  std::vector<StageReport> stages;
  double total_seconds = 0;
  double mm_per_unit = 1;       // print scale applied to the aligned collection
  double print_height_mm = 0;   // the assembled height it was built for (BuildOptions::print)
  double total_arap_energy = 0; // Σ_m w_m E_def^m
  std::vector<int> fold_guard_crossings;  // new self-crossings summed over the meshes after §5.2 and after each fold-guard round
  int fold_guard_kept = 0;                // which of them is the kept result
  std::vector<int> fold_guard_c1_crossings;  // the same after §7.1 and after each guard round on it (the last kept is the least)
  std::vector<Problem> warnings;  // the collection's parts the kit leaves out, and why
  std::vector<Problem> collection;  // what reading the collection found and repaired (inspect's list)
  // Coverage: the kit's components out of (usable meshes × the slots the input offers before any
  // label is merged away).
  int coverage_possible = 0;
  double coverage() const;
  // Of stability_samples random picks, how many stand on their own (gravity along +Y).
  int stability_samples = 0, stability_standing = 0;
  // The sibling table (BuildOptions::sibling_interference): pairs of sibling slots, component
  // triples, those whose placed boxes overlap (measured), those that interfere; of the kit's
  // combinations, those free of sibling interference (exact; false: the count gave up, or past
  // BuildOptions::sibling_exact_up_to triples it is estimated from `samples` random picks).
  struct Sibling {
    bool measured = false, exact = false;
    long long pairs = 0, triples = 0, boxes_overlapping = 0, interfering = 0;
    double combinations = 0, clear = 0;
    int samples = 0;            // > 0: clear estimated from that many random picks (triples: those met)
    double standard_error = 0;  // of the estimated share
    double seconds = 0;  // measuring and counting (part of the components stage)
    std::vector<std::array<std::string, 3>> interfering_triples;  // component ids: neighbour, sibling, sibling
  } sibling;
};

// The smallest print heights (mm, estimated) at which every border of the kit gets a keyed connector
// (prism or peg) and at which every border gets at least a pin; +∞ when some border gets none even
// 16 times taller, or when the build fitted no connectors.
struct KitPrintHeights {
  double keyed_mm = INFINITY, any_mm = INFINITY;
};

inline KitPrintHeights kit_print_heights(const std::vector<BorderReport>& borders) {
  KitPrintHeights out{0, 0};
  bool any = false;
  for (const BorderReport& b : borders) {
    if (b.fits_from_print_height_mm.empty()) continue;  // left out of the kit, or no connectors asked for
    any = true;
    auto at = [&](const char* kind) {
      const auto it = b.fits_from_print_height_mm.find(kind);
      return it == b.fits_from_print_height_mm.end() ? INFINITY : it->second;
    };
    const double keyed = std::min(at("prism"), at("peg"));
    out.keyed_mm = std::max(out.keyed_mm, keyed);
    out.any_mm = std::max(out.any_mm, std::min(keyed, at("pin")));
  }
  return any ? out : KitPrintHeights{};
}

struct KitBuild {
  Kit kit;                              // components carry their geometry (millimetres)
  BuildReport report;
  std::vector<Mesh> deformed;           // per mesh, the deformed mesh in the collection frame (model units)
  std::vector<Eigen::VectorXd> distortion;  // per mesh, per-vertex ARAP cell energy (the Fig. 23 heat map)
};

inline double BuildReport::coverage() const {
  return coverage_possible > 0 ? static_cast<double>(components.size()) / coverage_possible : 0.0;
}

}  // namespace icomp
