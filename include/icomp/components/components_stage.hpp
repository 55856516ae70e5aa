// The §6 stage of build_kit: the print scale, every deformed mesh partitioned into one open
// component per slot (partition.hpp), every border sealed with one shared RBF cap carrying the
// largest connector that fits (seal.hpp), and each component closed and checked.
#pragma once

#include <Eigen/Core>
#include <Eigen/Geometry>

#include <algorithm>

#include <string>
#include <utility>
#include <vector>

#include "icomp/assembly/kit.hpp"
#include "icomp/build_types.hpp"
#include "icomp/collection/collection.hpp"
#include "icomp/components/partition.hpp"
#include "icomp/components/print_scale.hpp"
#include "icomp/components/seal.hpp"
#include "icomp/components/watertight.hpp"
#include "icomp/core/progress.hpp"
#include "icomp/core/rotation_between.hpp"
#include "icomp/deform/joint_refinement.hpp"
#include "icomp/loops/common_loop_stage.hpp"
#include "icomp/spatial/self_intersection.hpp"

namespace icomp {
namespace components_stage_detail {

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
    r.warnings.push_back(build_warning("unfolded_over_cap", "border '" + in.name + "': a part's surface crossed its cap or itself near the rim; " +
                         std::to_string(r.unfolded_vertices) + " of its vertices were smoothed off the cap (moved at most " +
                         std::to_string(r.unfold_max_move_mm) + " mm)", {}, in.name));
}

// The shortest pin a border gets, in pin diameters; a hole of half that depth still holds it.
constexpr double kMinPinLengthDiameters = 2.5;

// The kinds a border's connector choice (BuildOptions::connector_kind or its per-border entry)
// tries, in order: auto takes the first of prism, peg, pin that fits with its walls.
inline std::vector<ConnectorKind> connector_kinds_to_try(const std::string& choice) {
  if (choice == "auto") return {ConnectorKind::Prism, ConnectorKind::Peg, ConnectorKind::Pin};
  if (const std::optional<ConnectorKind> kind = connector_kind_from_name(choice)) return {*kind};
  return {};  // "none"
}

inline const std::string& border_connector_choice(const BuildOptions& options, const std::string& border) {
  const auto it = options.border_connectors.find(border);
  return it != options.border_connectors.end() ? it->second : options.connector_kind;
}

// The shallow keyed variant's depth, as a share of the full one.
constexpr double kShallowKeyDepth = 0.5;

// A pin's or magnet's hole first with the mouth chamfer, then without: a hand-inserted pin needs
// no lead-in, and without it the hole fits a cap holding a circle of its radius, the clearance and
// min_wall. A keyed kind at its depth, then half as deep: its socket then reaches half as far into
// the part, for parts that are thin a little below their cap (a leg leaving the cap aslant).
inline std::vector<ConnectorOptions> connector_variants(const ConnectorOptions& o) {
  if (is_keyed(o.kind)) {
    ConnectorOptions shallow = o;
    (o.kind == ConnectorKind::Prism ? shallow.depth : shallow.peg_depth) *= kShallowKeyDepth;
    return {o, shallow};
  }
  if (o.mouth_chamfer == 0) return {o};
  ConnectorOptions plain = o;
  plain.mouth_chamfer = 0;
  return {o, plain};
}

// How deep a keyed connector rises above its cap (0 for the other kinds).
inline double keyed_depth(const ConnectorOptions& o) {
  return o.kind == ConnectorKind::Prism ? o.depth : o.kind == ConnectorKind::Peg ? o.peg_depth : 0.0;
}

// Seals one border with the first connector kind of its choice that fits (connector_kinds_to_try).
// A keyed kind is tried both ways round: the paper's male on slot_b, and the male on slot_a (the
// socket then goes into slot_b's parts, the better side when slot_a's parts are thin, e.g. a leg
// against a torso), and shrunk by connector_shrink while it does not fit: down to
// min_connector_size_mm, or under auto, while it stays as thick as the next kind at its full size
// (its inscribed radius; a smaller prism is a weaker key than the peg). A border no kind fits is
// sealed without one, and the warning says what each kind missed by. The report says what was done.
inline Expected<SealedBorder> seal_with_largest_connector(const BorderInput& in, const Expected<BorderSealing>& prepared,
                                                          const BuildOptions& options, BorderReport& report) {
  struct Attempt {
    Expected<SealedBorder> sealed = make_error(ErrorCode::Cancelled, "not tried");
    double size = 0, depth = 0;  // connector_size and keyed_depth of the options it was sealed with
  };
  const std::string& choice = border_connector_choice(options, in.name);
  const std::vector<ConnectorKind> kinds = options.components.add_connectors ? connector_kinds_to_try(choice) : std::vector<ConnectorKind>{};
  auto inscribed = [](const ConnectorOptions& o) { return make_connector(o, Eigen::Vector2d::Zero(), Eigen::Vector2d::UnitX(), 1e9).inradius; };
  // The cap and the components' trees are the same for every connector: prepared once per side.
  auto search = [&](const BorderInput& input, const BorderSealing& sealing, ConnectorOptions c, double floor_inradius) {
    Attempt a;
    ComponentsOptions o = options.components;
    o.connector = c;
    a.sealed = seal_border(input, sealing, o);
    while (!a.sealed && c.kind != ConnectorKind::Magnet && options.fit_connectors) {
      const ConnectorOptions next = shrunk(o.connector, options.connector_shrink);
      // Too small to be worth it (a pin shorter than kMinPinLengthDiameters diameters holds
      // nothing), or its clearance no longer makes sense at that size.
      if (is_keyed(c.kind) && (connector_size(next) < options.min_connector_size_mm || inscribed(next) < floor_inradius)) break;
      if (c.kind == ConnectorKind::Pin && next.pin_length < kMinPinLengthDiameters * next.pin_diameter) break;
      if (!validate_connector_options(next, input.name)) break;
      o.connector = next;
      a.sealed = seal_border(input, sealing, o);
    }
    if (a.sealed) a.size = connector_size(o.connector), a.depth = keyed_depth(o.connector);
    return a;
  };
  Attempt best;
  std::vector<std::string> misses;  // per kind tried, why it did not fit
  std::string dropped_reason;       // set when no kind fits
  std::optional<BorderInput> exchanged;
  std::optional<Expected<BorderSealing>> exchanged_prepared;
  for (size_t t = 0; t < kinds.size() && !best.sealed; ++t) {
    ConnectorOptions c = options.components.connector;
    c.kind = kinds[t];
    double floor_inradius = 0;
    if (choice == "auto" && t + 1 < kinds.size() && is_keyed(kinds[t + 1])) {
      ConnectorOptions next = c;
      next.kind = kinds[t + 1];
      floor_inradius = inscribed(next);
    }
    if (!prepared) {
      best.sealed = prepared.error();
      break;
    }
    Attempt a;
    const std::vector<ConnectorOptions> variants = connector_variants(c);
    for (const ConnectorOptions& variant : variants) {
      if (a.sealed) break;
      a = search(in, *prepared, variant, floor_inradius);
      if (is_keyed(c.kind) && !(a.sealed && a.size == connector_size(c))) {
        if (!exchanged) {
          exchanged = with_sides_exchanged(in);
          exchanged_prepared = Expected<BorderSealing>(with_sides_exchanged(*prepared));
        }
        if (*exchanged_prepared) {
          Attempt other = search(*exchanged, **exchanged_prepared, variant, floor_inradius);
          if (other.sealed && (!a.sealed || other.size > a.size)) a = std::move(other);
          else if (!a.sealed) {
            // Both ways round missed: say how each did (the first with the paper's male on slot_b).
            const std::string& m = other.sealed.error().message;
            misses.push_back(a.sealed.error().message);
            a.sealed = make_error(other.sealed.error().code, "border '" + in.name + "': the male on slot_a's side: " + m.substr(m.find(": ") + 2));
          }
        }
      }
      // A pin's variants differ in the chamfer alone: the last one's miss says it all.
      if (!a.sealed && (is_keyed(c.kind) || &variant == &variants.back())) misses.push_back(a.sealed.error().message);
    }
    best = std::move(a);
  }
  if (!best.sealed && !kinds.empty() && options.fit_connectors && prepared) {
    ComponentsOptions o = options.components;
    o.add_connectors = false;
    best.sealed = seal_border(in, *prepared, o);
    best.size = 0;
    dropped_reason = "border '" + in.name + "': no connector fits (tried " + choice + "):";
    for (const std::string& m : misses) dropped_reason += "\n  " + m.substr(m.find(": ") + 2);
  } else if (kinds.empty() && prepared) {
    ComponentsOptions o = options.components;
    o.add_connectors = false;
    best.sealed = seal_border(in, *prepared, o);
  }
  if (!best.sealed && !prepared) best.sealed = prepared.error();
  if (!best.sealed) return best.sealed.error();
  report.cap_crossings = best.sealed->cap_crossings;
  report.cap_crossing_from_rim_mm = best.sealed->cap_crossing_from_rim;
  report.folded_components = best.sealed->folded_components;
  if (report.folded_components > 0)
    report.warnings.push_back(build_warning("folded_components", "border '" + in.name + "': " + std::to_string(report.folded_components) +
                              " of its components pass through themselves before sealing (the deformation folded them); "
                              "the cap is fitted to the others", {}, in.name));
  if (best.sealed->cap_crossings > 0)
    report.warnings.push_back(build_warning("cap_crossing", "border '" + in.name + "': a cap still crosses its component's surface at " +
                              std::to_string(best.sealed->cap_crossings) + " places, at most " +
                              std::to_string(best.sealed->cap_crossing_from_rim) + " mm from the rim", {}, in.name));
  if (best.sealed->cap.margin < options.components.cap.margin)
    report.warnings.push_back(build_warning("cap_margin_reduced", "border '" + in.name + "': the meshes leave no room for the cap's " +
                              std::to_string(options.components.cap.margin) + " mm margin; kept " +
                              std::to_string(best.sealed->cap.margin) + " mm", {}, in.name));
  const SealedBorder& sealed = *best.sealed;
  report.connector_misses.clear();
  for (const std::string& m : misses) report.connector_misses.push_back(m.substr(m.find(": ") + 2));
  // Per kind, the smallest print height at which it would fit (either way round for a keyed kind).
  if (options.components.add_connectors && options.connector_print_heights && prepared) {
    for (ConnectorKind kind : {ConnectorKind::Prism, ConnectorKind::Peg, ConnectorKind::Pin, ConnectorKind::Magnet}) {
      ConnectorOptions c = options.components.connector;
      c.kind = kind;
      c.max_positions = 24;  // an estimate: the most central positions decide it, and no message is read
      c.explain = false;
      // A keyed kind as designed (at its depth): the shallow variant is a fallback, not a size.
      auto fits = [&](const ConnectorOptions& scaled) {
        std::vector<ConnectorOptions> variants = connector_variants(scaled);
        if (is_keyed(kind)) variants.resize(1);
        for (const ConnectorOptions& variant : variants) {
          if (place_border_connector(in, *prepared, options.components.cap, variant)) return true;
          if (is_keyed(kind) && exchanged && *exchanged_prepared &&
              place_border_connector(*exchanged, **exchanged_prepared, options.components.cap, variant))
            return true;
        }
        return false;
      };
      if (is_keyed(kind) && !exchanged) {
        exchanged = with_sides_exchanged(in);
        exchanged_prepared = Expected<BorderSealing>(with_sides_exchanged(*prepared));
      }
      report.fits_from_print_height_mm[connector_kind_name(kind)] =
          smallest_fitting_print_height(c, options.print.print_height_mm, fits);
    }
  }
  if (sealed.has_connector) {
    ConnectorOptions full = options.components.connector;
    full.kind = sealed.connector.kind;
    report.connector_kind = connector_kind_name(sealed.connector.kind);
    if (sealed.connector.kind == ConnectorKind::Pin && sealed.connector.length != full.pin_length)
      report.warnings.push_back(build_warning("connector_reduced", "border '" + in.name + "': pin shortened to " +
                                mm_text(sealed.connector.length) + " so its holes keep their walls", {}, in.name));
    const double full_depth = keyed_depth(full) * best.size / connector_size(full);  // the depth shrinking alone gives
    const bool shallow = is_keyed(full.kind) && best.depth < full_depth * (1 - 1e-9);
    if (best.size != connector_size(full) || shallow)
      report.warnings.push_back(build_warning("connector_reduced", "border '" + in.name + "': " + report.connector_kind + " reduced to " +
                                mm_text(best.size) + (shallow ? ", " + mm_text(best.depth) + " tall (half as tall: a part is thin below its cap)" : "") +
                                " to fit the cap" + (sealed.male_slot == in.slot_b ? "" : " (male on slot_a's side)"), {}, in.name));
  }
  report.connector_depth_mm = sealed.has_connector ? best.depth : 0.0;
  if (!dropped_reason.empty()) {
    std::string heights;
    for (const auto& [kind, mm] : report.fits_from_print_height_mm)
      if (std::isfinite(mm)) heights += (heights.empty() ? "" : ", ") + kind + " from " + mm_text(mm);
    report.warnings.push_back(build_warning("connector_dropped", dropped_reason + "\n  sealed without a connector" +
                                            (heights.empty() ? std::string() : "; at a larger print height it would fit: " + heights),
                                            {}, in.name));
  }
  report.connector_size_mm = sealed.has_connector ? best.size : 0.0;
  return std::move(*best.sealed);
}

// Every deformed mesh's open components, and per mesh and border that border's index among the
// mesh's partition borders (-1: the border has no loop in the mesh).
struct PartitionedMeshes {
  std::vector<std::vector<Component>> parts;
  std::vector<std::vector<int>> partition_index;
};

// §6: partition every deformed mesh (scaled by mm) into one open component per slot.
inline Expected<PartitionedMeshes> partition_meshes(const Collection& collection, const StagedMeshes& staged,
                                                    const std::vector<Mesh>& deformed, double mm, std::vector<Problem>& warnings) {
  const int num_meshes = static_cast<int>(collection.meshes.size());
  const int num_borders = static_cast<int>(staged.borders.size());
  const std::vector<Border>& borders = staged.borders;
  std::vector<std::string> slot_names;
  for (const Slot& slot : collection.slots) slot_names.push_back(slot.name);
  PartitionedMeshes out;
  std::vector<std::vector<Component>>& parts = out.parts;
  parts.resize(num_meshes);
  out.partition_index.assign(num_meshes, std::vector<int>(num_borders, -1));
  for (int m = 0; m < num_meshes; ++m) {
    Mesh scaled = deformed[m];
    scaled.V *= mm;
    std::vector<PartitionBorder> pb;
    for (int b = 0; b < num_borders; ++b)
      if (!borders[b].loops[m].empty()) {
        out.partition_index[m][b] = static_cast<int>(pb.size());
        pb.push_back({borders[b].name, borders[b].slot_a, borders[b].slot_b, borders[b].loops[m]});
      }
    std::vector<SkippedPart> skipped;
    Expected<std::vector<Component>> partitioned = partition_mesh(scaled, staged.face_slot[m], pb, &skipped, slot_names);
    if (!partitioned) return partitioned.error().about_mesh(m);
    parts[m] = std::move(*partitioned);
    // A mesh the collection left out of a slot (it said why) still cuts its neighbours there.
    auto gives = [&](int slot) {
      const std::vector<int>& givers = collection.slots[slot].meshes;
      return std::binary_search(givers.begin(), givers.end(), m);
    };
    parts[m].erase(std::remove_if(parts[m].begin(), parts[m].end(), [&](const Component& part) { return !gives(part.slot); }),
                   parts[m].end());
    for (const SkippedPart& part : skipped)
      if (gives(part.slot))
        warnings.push_back(build_warning("component_left_out", collection.mesh_id(m) + "/" + collection.slots[part.slot].name +
                           " is left out of the kit: its part has an edge of " + std::to_string(part.loop_vertices) +
                           " vertices (through vertex " + std::to_string(part.vertex) + ") where it meets no slot "
                           "of the kit in a single loop", collection.mesh_id(m), {}, collection.slots[part.slot].name));
  }
  return out;
}

// Per component (mesh, then its component): the patches that close it and its connection frames.
struct ComponentSealing {
  std::vector<std::vector<std::vector<CapPatch>>> patches;
  std::vector<std::vector<std::vector<int>>> patch_border;  // index into kit.borders per patch
  std::vector<std::vector<std::vector<KitConnection>>> connections;
  // Per component, its part with the caps of the borders sealed so far: a later border's cap and
  // connector keep clear of them as of the part's own surface (two leg caps of one torso crossed).
  std::vector<std::vector<Mesh>> sealed_so_far;
};

// Every component open, no border sealed yet.
inline ComponentSealing start_sealing(const std::vector<std::vector<Component>>& parts) {
  const size_t num_meshes = parts.size();
  ComponentSealing s;
  s.patches.resize(num_meshes);
  s.patch_border.resize(num_meshes);
  s.connections.resize(num_meshes);
  s.sealed_so_far.resize(num_meshes);
  for (size_t m = 0; m < num_meshes; ++m) {
    for (const Component& part : parts[m]) s.sealed_so_far[m].push_back(part.mesh);
    s.patches[m].resize(parts[m].size());
    s.patch_border[m].resize(parts[m].size());
    s.connections[m].resize(parts[m].size());
  }
  return s;
}

// The index of a mesh's component in `slot`, or -1.
inline int component_of(const std::vector<Component>& parts, int slot) {
  for (size_t i = 0; i < parts.size(); ++i)
    if (parts[i].slot == slot) return static_cast<int>(i);
  return -1;
}

// The refined rigid motion of mesh m's loop on border b, or null.
inline const RigidMotion* motion_of(const std::vector<LoopBinding>& bindings, const JointRefinementResult& refined, int m, int b) {
  for (size_t i = 0; i < bindings.size(); ++i)
    if (bindings[i].mesh == m && bindings[i].border == b) return &refined.motions[i];
  return nullptr;
}

// Border b's sealing input in millimetres: its common loop and every component on either side
// (its part sealed so far) with a motion; owners gets (mesh, component) per BorderInput component.
inline BorderInput border_input(const CommonLoopStage& loops, const JointRefinementResult& refined, int b, double mm,
                                const PartitionedMeshes& partition, ComponentSealing& sealing,
                                std::vector<std::pair<int, int>>& owners) {
  const Border& border = loops.staged.borders[b];
  BorderInput in;
  in.name = border.name;
  in.slot_a = border.slot_a;
  in.slot_b = border.slot_b;
  in.common_loop = refined.common_loops[b] * mm;
  for (int m = 0; m < static_cast<int>(partition.parts.size()); ++m) {
    if (border.loops[m].empty()) continue;
    const RigidMotion* motion = motion_of(loops.bindings, refined, m, b);
    for (int slot : {border.slot_a, border.slot_b}) {
      const int c = component_of(partition.parts[m], slot);
      if (c < 0 || !motion) continue;
      const Component& part = partition.parts[m][c];
      for (const ComponentLoop& cl : part.loops) {
        if (cl.border != partition.partition_index[m][b]) continue;
        in.components.push_back({&sealing.sealed_so_far[m][c], cl.loop, to_matrix(*motion, mm), slot});
        owners.push_back({m, c});
      }
    }
  }
  return in;
}

// Seals border b, adds its patches to its components (sealing) and the border to the kit.
inline Status seal_kit_border(const Collection& collection, const CommonLoopStage& loops, const JointRefinementResult& refined, int b,
                              double mm, const PartitionedMeshes& partition, const BuildOptions& options, ComponentSealing& sealing,
                              Kit& kit, BuildReport& report) {
  const Border& border = loops.staged.borders[b];
  std::vector<std::pair<int, int>> owners;  // (mesh, component) per BorderInput component
  BorderInput in = border_input(loops, refined, b, mm, partition, sealing, owners);
  if (in.components.empty()) {
    report.warnings.push_back(build_warning("border_left_out", "border '" + in.name + "': every component on it was left out; the kit has no such border", {}, in.name));
    return {};
  }
  face_cap_plane_to_vector_area(in);
  Expected<BorderSealing> prepared = prepare_border_sealing(in, options.components);
  unfold_over_caps(in, owners, partition.parts, sealing.sealed_so_far, prepared, options, report.borders[b]);
  ICOMP_TRY_ASSIGN(const SealedBorder sealed, seal_with_largest_connector(in, prepared, options, report.borders[b]));
  for (size_t i = 0; i < owners.size(); ++i) {
    const auto [m, c] = owners[i];
    ICOMP_TRY_ASSIGN(sealing.sealed_so_far[m][c], add_patches(sealing.sealed_so_far[m][c], {&sealed.patches[i]}));
    sealing.patches[m][c].push_back(sealed.patches[i]);
    sealing.patch_border[m][c].push_back(static_cast<int>(kit.borders.size()));
    sealing.connections[m][c].push_back({border.name, sealed.patches[i].role.empty() ? "none" : sealed.patches[i].role,
                                         in.components[i].frame});
  }
  KitBorder kb;
  kb.name = border.name;
  kb.slot_a = collection.slots[border.slot_a].name;
  kb.slot_b = collection.slots[border.slot_b].name;
  kb.male_slot = sealed.has_connector && is_keyed(sealed.connector.kind) ? collection.slots[sealed.male_slot].name : "";
  if (sealed.has_connector) {
    kb.connector.kind = connector_kind_name(sealed.connector.kind);
    kb.connector.size_mm = sealed.connector.size;
    kb.connector.length_mm = sealed.connector.length;
  }
  kb.common_loop = in.common_loop;
  kit.borders.push_back(kb);
  report.borders[b].has_connector = sealed.has_connector;
  return {};
}

// Component c of mesh m as the kit holds it: its part with every patch, checked closed.
inline Expected<KitComponent> kit_component(const Collection& collection, int m, size_t c, const PartitionedMeshes& partition,
                                            const ComponentSealing& sealing) {
  const Component& part = partition.parts[m][c];
  // sealed_so_far holds the part with every patch added, in order: only the check is left.
  Expected<Mesh> closed = close_component(sealing.sealed_so_far[m][c], {});
  const std::string slot = collection.slots[part.slot].name;
  const std::string mesh_name = collection.mesh_id(m);
  if (!closed) return closed.error().with_context(mesh_name + "/" + slot).about_mesh(m).about_slot(slot);
  KitComponent kc;
  kc.id = mesh_name + "/" + slot;
  kc.mesh = mesh_name;
  kc.slot = slot;
  kc.geometry = std::move(*closed);
  kc.geometry.name = kc.id;
  kc.volume_mm3 = signed_volume(kc.geometry.V, kc.geometry.F);
  kc.connections = sealing.connections[m][c];
  // add_patches appended each patch's faces, in order, after the part's own.
  kc.face_border = Eigen::VectorXi::Constant(kc.geometry.num_faces(), -1);
  Eigen::Index face = part.mesh.num_faces();
  for (size_t p = 0; p < sealing.patches[m][c].size(); ++p) {
    kc.face_border.segment(face, sealing.patches[m][c][p].F.rows()).setConstant(sealing.patch_border[m][c][p]);
    face += sealing.patches[m][c][p].F.rows();
  }
  return kc;
}

// Every component closed and added to the kit, with its report (and a warning where it passes
// through itself).
inline Status close_components(const Collection& collection, const PartitionedMeshes& partition, const ComponentSealing& sealing,
                               const std::vector<int>& input_crossings, Kit& kit, BuildReport& report) {
  for (int m = 0; m < static_cast<int>(partition.parts.size()); ++m) {
    for (size_t c = 0; c < partition.parts[m].size(); ++c) {
      ICOMP_TRY_ASSIGN(KitComponent kc, kit_component(collection, m, c, partition, sealing));
      const WatertightReport w = check_watertight(kc.geometry);
      const int self_crossings = static_cast<int>(edge_face_crossings(kc.geometry.V, kc.geometry.F).size());
      if (self_crossings > 0)
        report.warnings.push_back(build_warning("component_self_crossing", kc.id + ": the closed component passes through itself (" + std::to_string(self_crossings) +
                                  " edges cross a face); it may not print as one solid" +
                                  (input_crossings[m] > 0 ? " (the input mesh passes through itself at " +
                                                                std::to_string(input_crossings[m]) + " edges)"
                                                          : std::string()), kc.mesh, {}, kc.slot));
      report.components.push_back({kc.id, kc.mesh, kc.slot, w.ok(), w.genus, kc.volume_mm3, self_crossings});
      kit.components.push_back(std::move(kc));
    }
  }
  return {};
}

}  // namespace components_stage_detail

// `out.deformed` holds the deformed meshes (model units); adds the kit's borders and components
// (millimetres) to `out.kit` and what sealing measured to `out.report`.
inline Status components_stage(const Collection& collection, const CommonLoopStage& loops, const JointRefinementResult& refined,
                               const std::vector<int>& input_crossings, const BuildOptions& options, KitBuild& out,
                               const Progress& progress = {}) {
  using namespace components_stage_detail;
  const int num_meshes = static_cast<int>(collection.meshes.size());
  const int num_borders = static_cast<int>(loops.staged.borders.size());
  BuildReport& report = out.report;
  // Print scale: the reference mesh's deformed height becomes print_height_mm; everything after
  // this point (caps, connectors, exports) is in millimetres.
  ICOMP_TRY(progress.report("components", 0.0));
  int reference = 0;
  for (int m = 0; m < num_meshes; ++m)
    if (m < static_cast<int>(collection.info.size()) && collection.info[m].reference) reference = m;
  ICOMP_TRY_ASSIGN(const double mm, print_scale_factor(refined.V[reference], options.print));
  report.mm_per_unit = mm;

  // §6: partition every deformed mesh into one open component per slot.
  ICOMP_TRY_ASSIGN(const PartitionedMeshes partition, partition_meshes(collection, loops.staged, out.deformed, mm, report.warnings));
  ComponentSealing sealing = start_sealing(partition.parts);
  for (int b = 0; b < num_borders; ++b) {
    ICOMP_TRY(progress.report("components", 0.8 * b / num_borders));
    ICOMP_TRY(seal_kit_border(collection, loops, refined, b, mm, partition, options, sealing, out.kit, report));
  }
  return close_components(collection, partition, sealing, input_crossings, out.kit, report);
}

}  // namespace icomp
