// Sealing a border (§6): one RBF cap and one connector per border, then per component a cap patch
// (the cap's 2D domain triangulated with the component's own loop vertices as boundary, the
// connector outline as a hole and the border's shared interior points), lifted by h, given the
// prism walls (male, slot_b) or socket walls and floor (female, slot_a), and mapped by the
// component's connection frame. Watertight by construction; close_component checks it.
#pragma once

#include <Eigen/Core>
#include <Eigen/Geometry>
#include <Eigen/LU>
#include <algorithm>
#include <array>
#include <map>
#include <numeric>
#include <string>
#include <utility>
#include <vector>

#include "icomp/components/connector.hpp"
#include "icomp/components/rbf_cap.hpp"
#include "icomp/components/triangulate.hpp"
#include "icomp/components/watertight.hpp"
#include "icomp/core/error.hpp"
#include "icomp/core/mesh.hpp"
#include "icomp/core/topology.hpp"
#include "icomp/deform/relax_near.hpp"
#include "icomp/spatial/aabb_tree.hpp"
#include "icomp/spatial/self_intersection.hpp"

namespace icomp {

// One component's side of a border.
struct BorderComponent {
  // The component in its own coordinates: open (partition_mesh output), or with other borders'
  // caps already added (add_patches), which this border's cap and connector then keep clear of.
  const Mesh* mesh = nullptr;
  std::vector<int> loop;       // its loop on this border: component vertex ids (ComponentLoop::loop)
  Eigen::Matrix4d frame = Eigen::Matrix4d::Identity();  // rigid: border frame → component coordinates
  int slot = -1;               // the border's slot_a or slot_b
};

struct BorderInput {
  std::string name;             // what errors call the border
  int slot_a = -1, slot_b = -1;
  // #L by 3, border frame: loop near z = 0, +z from slot_a into slot_b. With the collection's loop
  // direction (slot_a on the left seen from outside) it runs clockwise seen from +z.
  Eigen::MatrixXd common_loop;
  std::vector<BorderComponent> components;  // every component on either side, from every mesh
};

struct ComponentsOptions {
  CapOptions cap;
  ConnectorOptions connector;
  bool add_connectors = true;  // one connector per cap (§6: one was stable enough)
};

// Geometry to add to one component to seal one border.
struct CapPatch {
  std::vector<int> boundary;  // the component's loop vertex ids; their positions are kept as they are
  Eigen::MatrixXd V;          // #N by 3 new vertices, component coordinates
  Eigen::MatrixXi F;          // faces; index i < #boundary is boundary[i], otherwise row i − #boundary of V
  std::string role;           // connection_role (connector.hpp), or "" (no connector)
  int first_interior = 0, num_interior = 0;  // rows of V holding the border's shared interior points
};

struct SealedBorder {
  RbfCap cap;
  bool has_connector = false;
  Connector connector;             // border frame
  int male_slot = -1;              // slot_b carries the male (keyed kinds; the slot_b side otherwise)
  Eigen::MatrixXd interior_points; // #S by 3 shared cap points, border frame
  int cap_crossings = 0;           // BorderSealing::cap_crossings: places a cap still crosses its own component
  double cap_crossing_from_rim = 0;
  int folded_components = 0;       // components left out of the cap's bounds (BorderSealing::folded)
  std::vector<CapPatch> patches;   // parallel to BorderInput::components
};

namespace seal_detail {

// A component in messages: by its mesh's name (the pipeline names parts "mesh/slot"), by its
// place in the border's list only when it has none.
inline std::string component_text(const std::string& who, const BorderComponent& bc, size_t k) {
  return who + ", component " +
         (bc.mesh && !bc.mesh->name.empty() ? "'" + bc.mesh->name + "'" : "#" + std::to_string(k + 1) + " (unnamed)");
}

inline Expected<Eigen::Matrix4d> checked_inverse(const Eigen::Matrix4d& F, const std::string& who) {
  const Eigen::Matrix3d R = F.topLeftCorner<3, 3>();
  const double err = (R.transpose() * R - Eigen::Matrix3d::Identity()).cwiseAbs().maxCoeff();
  if (!F.allFinite() || err > 1e-6 || R.determinant() <= 0 ||
      (F.row(3) - Eigen::RowVector4d(0, 0, 0, 1)).cwiseAbs().maxCoeff() > 1e-12)
    return make_error(ErrorCode::InvalidArgument, who + ": the connection frame is not a rigid motion");
  Eigen::Matrix4d inv = Eigen::Matrix4d::Identity();
  inv.topLeftCorner<3, 3>() = R.transpose();
  inv.topRightCorner<3, 1>() = -R.transpose() * F.topRightCorner<3, 1>();
  return inv;
}

inline Eigen::MatrixXd transform_points(const Eigen::Matrix4d& T, const Eigen::MatrixXd& V) {
  return ((V * T.topLeftCorner<3, 3>().transpose()).rowwise() + T.topRightCorner<3, 1>().transpose()).eval();
}

// Orients every face consistently with the seed (flood fill across shared edges).
inline Status orient_from_seed(Eigen::MatrixXi& F, int seed, const std::string& who) {
  std::map<std::pair<int, int>, std::vector<int>> edge_faces;
  for (int f = 0; f < F.rows(); ++f)
    for (int k = 0; k < 3; ++k) {
      const int a = F(f, k), b = F(f, (k + 1) % 3);
      edge_faces[{std::min(a, b), std::max(a, b)}].push_back(f);
    }
  for (const auto& [edge, faces] : edge_faces)
    if (faces.size() > 2) return make_error(ErrorCode::Numerical, who + ": the cap patch has a non-manifold edge");
  auto has = [&](int f, int a, int b) {
    for (int k = 0; k < 3; ++k)
      if (F(f, k) == a && F(f, (k + 1) % 3) == b) return true;
    return false;
  };
  std::vector<char> done(F.rows(), 0);
  std::vector<int> stack{seed};
  done[seed] = 1;
  while (!stack.empty()) {
    const int f = stack.back();
    stack.pop_back();
    for (int k = 0; k < 3; ++k) {
      const int a = F(f, k), b = F(f, (k + 1) % 3);
      for (int g : edge_faces[{std::min(a, b), std::max(a, b)}]) {
        if (g == f) continue;
        if (!done[g]) {
          if (has(g, a, b)) std::swap(F(g, 1), F(g, 2));
          done[g] = 1;
          stack.push_back(g);
        } else if (has(g, a, b)) {
          return make_error(ErrorCode::Numerical, who + ": the cap patch is not orientable");
        }
      }
    }
  }
  if (std::find(done.begin(), done.end(), 0) != done.end())
    return make_error(ErrorCode::Numerical, who + ": the cap patch is not connected");
  return {};
}

}  // namespace seal_detail

// A place where a component's cap (without connector) crosses that component's own surface.
struct CapCrossing {
  Eigen::Vector3d point;  // border frame
  double from_rim = 0;    // distance from the component's loop
  int component = -1;     // index into BorderInput::components
};

// What sealing one border needs whatever its connector: each component's loop in the border frame,
// its surface as a closest-point tree, its topology, which way its faces run along the loop, and
// the cap fitted to all of them. Trying connector sizes reuses it (the trees and the cap are most
// of the cost).
struct BorderSealing {
  std::vector<Eigen::MatrixXd> loops;  // per component, #loop by 3, border frame
  std::vector<std::string> names;      // per component, how messages name it
  std::vector<TriangleTree> trees;     // per component, its surface in the border frame
  std::vector<Topology> topology;      // per component
  std::vector<int> forward;            // per component: 1 when its faces traverse loop[i] → loop[i+1]
  Eigen::MatrixXd samples;             // candidate interior points of the cap's domain
  RbfCap cap;
  int cap_crossings = 0;               // places a component's cap still crosses its own surface (folded ones aside)
  double cap_crossing_from_rim = 0;    // the farthest of them from its rim (model units)
  std::vector<CapCrossing> crossings;  // those places (cap_crossings of them)
  int refinement_rounds = 0;           // refits (adding points where a cap crossed a surface) behind the cap kept
  std::vector<char> folded;            // per component: its open surface passes through itself, so it did not bound the cap
  std::vector<std::vector<Eigen::Vector3d>> fold_points;  // per folded component: where it passes through itself near the border (border frame)
  int grid_samples = -1;               // samples[0, grid_samples) are the regular grid, later ones added where a cap crossed a surface (-1: all grid)
};

// Which of `samples` every component's cap uses as shared interior points: inside every loop and at
// least `clearance` from it (samples from index `first_added` on: `added_clearance`), and (with a
// connector) outside the hole of its mouth by `mouth_clearance`.
inline std::vector<int> shared_cap_points(const Eigen::MatrixXd& samples, const std::vector<Eigen::MatrixXd>& loops,
                                          double clearance, const Eigen::MatrixXd& mouth, double mouth_clearance,
                                          int first_added = -1, double added_clearance = 0) {
  // Shared points must lie inside every component's own boundary polygon: a loop with fewer
  // vertices than the common loop cuts chords across its bends, so a point near the common
  // curve can fall outside that component's polygon.
  std::vector<std::vector<int>> loop_index(loops.size());
  for (size_t k = 0; k < loops.size(); ++k) {
    loop_index[k].resize(static_cast<size_t>(loops[k].rows()));
    std::iota(loop_index[k].begin(), loop_index[k].end(), 0);
  }
  std::vector<int> midx(static_cast<size_t>(mouth.rows()));
  std::iota(midx.begin(), midx.end(), 0);
  std::vector<int> keep;
  for (Eigen::Index s = 0; s < samples.rows(); ++s) {
    const Eigen::Vector2d p = samples.row(s).transpose();
    if (mouth.rows() && (planar::inside_polygon(p, mouth, midx) || planar::distance_to_polygon(p, mouth, midx) < mouth_clearance))
      continue;
    const double needed = first_added >= 0 && s >= first_added ? added_clearance : clearance;
    bool inside_all = true;
    for (size_t k = 0; k < loops.size() && inside_all; ++k)
      inside_all = planar::inside_polygon(p, loops[k], loop_index[k]) && planar::distance_to_polygon(p, loops[k], loop_index[k]) >= needed;
    if (inside_all) keep.push_back(static_cast<int>(s));
  }
  return keep;
}

// The shared points' clearance to every loop, as a fraction of the sample step. Points added where
// a cap crossed a surface may come much closer: a part whose surface turns in just inside its rim
// is crossed by the patch's chords from the rim to the first grid points (FourLeg: 0.013 mm from
// the rim, on chords 1.9 mm long), and only a shared point there splits those chords.
inline constexpr double kSharedPointClearance = 0.15;
inline constexpr double kAddedPointClearance = 0.002;

// Where a component's cap, without connector (its loop triangulated with the shared points
// `keep` of `prepared.samples`, lifted onto the cap), crosses that component's own surface farther
// than `rim_tolerance` from its loop, folded components (BorderSealing::folded) aside: those
// places. The cap's bounds hold at the samples only; between them, and on the chords from the rim
// to the first points, a surface that turns in under the cap can still be crossed.
inline Expected<std::vector<CapCrossing>> cap_self_crossings(const BorderSealing& prepared, const std::vector<int>& keep,
                                                             double rim_tolerance) {
  std::vector<CapCrossing> crossings;
  for (size_t k = 0; k < prepared.loops.size(); ++k) {
    if (k < prepared.folded.size() && prepared.folded[k]) continue;
    const Eigen::MatrixXd& loop = prepared.loops[k];
    const int nb = static_cast<int>(loop.rows()), ns = static_cast<int>(keep.size());
    Eigen::MatrixXd P(nb + ns, 3);
    P.topRows(nb) = loop;
    for (int s = 0; s < ns; ++s) {
      const double x = prepared.samples(keep[s], 0), y = prepared.samples(keep[s], 1);
      P.row(nb + s) << x, y, prepared.cap.height(x, y);
    }
    std::vector<int> outer(nb), steiner(ns);
    std::iota(outer.begin(), outer.end(), 0);
    std::iota(steiner.begin(), steiner.end(), nb);
    ICOMP_TRY_ASSIGN(const Eigen::MatrixXi T, triangulate_domain(P.leftCols(2), outer, {}, steiner,
                                                                 prepared.names[k] + " cap"));
    for (Eigen::Index t = 0; t < T.rows(); ++t)
      for (int c = 0; c < 3; ++c) {
        const int i = T(t, c), j = T(t, (c + 1) % 3);
        if (i > j || (i < nb && j < nb && (j == i + 1 || (i == 0 && j == nb - 1)))) continue;  // each edge once; rim edges lie on the surface
        const Eigen::Vector3d a = P.row(i).transpose(), b = P.row(j).transpose();
        for (const RayHit& h : prepared.trees[k].all_hits(a, b - a, 1.0)) {
          if (!(h.t > 1e-9 && h.t < 1 - 1e-9)) continue;
          const Eigen::Vector3d x = a + h.t * (b - a);
          double rim = INFINITY, unused;
          for (int v = 0; v < nb; ++v)
            rim = std::min(rim, (closest_point_on_segment(x, loop.row(v).transpose(), loop.row((v + 1) % nb).transpose(), unused) - x).norm());
          if (rim > rim_tolerance) crossings.push_back({x, rim, static_cast<int>(k)});
        }
      }
  }
  return crossings;
}

namespace seal_detail {

// Near a border: over its common loop's bounding box widened by a quarter of the loop's diameter,
// within half of it of the plane.
inline Eigen::AlignedBox3d near_border_box(const Eigen::MatrixXd& common_loop) {
  const Eigen::MatrixXd loop2d = common_loop.leftCols(2);
  const Eigen::Vector2d lo = loop2d.colwise().minCoeff().transpose(), hi = loop2d.colwise().maxCoeff().transpose();
  const double d = (hi - lo).norm();
  return Eigen::AlignedBox3d(Eigen::Vector3d(lo.x() - 0.25 * d, lo.y() - 0.25 * d, -0.5 * d),
                             Eigen::Vector3d(hi.x() + 0.25 * d, hi.y() + 0.25 * d, 0.5 * d));
}

// One component's entries of a BorderSealing (names, loops, trees, topology, forward, folded,
// fold_points).
struct SealingComponent {
  std::string name;
  Eigen::MatrixXd loop;
  TriangleTree tree;
  Topology topology;
  int forward = -1;
  char folded = 0;
  std::vector<Eigen::Vector3d> fold_points;
};

// Component k of the border, checked and seen in the border frame.
inline Expected<SealingComponent> prepare_sealing_component(const BorderInput& in, size_t k, const std::string& who,
                                                            const Eigen::AlignedBox3d& near_border) {
  const BorderComponent& bc = in.components[k];
  SealingComponent out;
  out.name = component_text(who, bc, k);
  const std::string& cwho = out.name;
  if (!bc.mesh) return make_error(ErrorCode::InvalidArgument, cwho + ": no mesh");
  if (bc.slot != in.slot_a && bc.slot != in.slot_b)
    return make_error(ErrorCode::InvalidArgument, cwho + ": its slot is neither side of the border");
  if (bc.loop.size() < 3) return make_error(ErrorCode::InvalidArgument, cwho + ": the loop has fewer than 3 vertices");
  for (int v : bc.loop)
    if (v < 0 || v >= bc.mesh->num_vertices())
      return make_error(ErrorCode::InvalidArgument, cwho + ": loop vertex " + std::to_string(v) + " is out of range");
  ICOMP_TRY_ASSIGN(const Eigen::Matrix4d inverse, checked_inverse(bc.frame, cwho));
  const Eigen::MatrixXd Vc = transform_points(inverse, bc.mesh->V);
  out.tree = TriangleTree(Vc, bc.mesh->F);
  out.topology = build_topology(*bc.mesh);
  for (const EdgeFaceCrossing& x : edge_face_crossings(Vc, bc.mesh->F, out.tree, &near_border))
    if (near_border.contains(x.point)) {
      out.folded = 1;
      out.fold_points.push_back(x.point);
    }
  Eigen::MatrixXd& loop = out.loop;
  loop.resize(static_cast<Eigen::Index>(bc.loop.size()), 3);
  for (size_t i = 0; i < bc.loop.size(); ++i) loop.row(i) = Vc.row(bc.loop[i]);
  const int first_edge = out.topology.edge_between(bc.loop[0], bc.loop[1]);
  out.forward = -1;
  for (int side = 0; side < 2 && first_edge >= 0; ++side) {
    const int f = out.topology.EF(first_edge, side);
    for (int c = 0; c < 3 && f >= 0; ++c) {
      const int a = bc.mesh->F(f, c), b = bc.mesh->F(f, (c + 1) % 3);
      if (a == bc.loop[0] && b == bc.loop[1]) out.forward = 1;
      if (a == bc.loop[1] && b == bc.loop[0] && out.forward < 0) out.forward = 0;
    }
  }
  if (out.forward < 0) return make_error(ErrorCode::Topology, cwho + ": the loop's first edge is not an edge of the component");
  // The cap's outward normal is +z exactly when the boundary runs clockwise seen from +z.
  std::vector<int> idx(bc.loop.size());
  std::iota(idx.begin(), idx.end(), 0);
  const double area = planar::signed_area(loop, idx) * (out.forward ? 1 : -1);
  if (const auto crossing = planar::self_crossing(loop, idx))
    return make_error(ErrorCode::Topology, cwho + ": the loop does not project to a simple polygon in the border "
                                                  "frame's plane (edges " + std::to_string(crossing->first) + " and " +
                                                  std::to_string(crossing->second) + " cross)");
  const bool below = area < 0;
  if (below != (bc.slot == in.slot_a))
    return make_error(ErrorCode::InvalidArgument, cwho + ": lies on the wrong side of the border frame (its +z must "
                                                         "point from slot_a's part into slot_b's)");
  return out;
}

// Where the caps crossed their surfaces, the new samples (at most 8): the crossings farthest from
// the rim first, a few per round: many new bounds at once can leave the cap no room, where fewer
// (then one) still fit.
inline std::vector<Eigen::Vector2d> samples_at_crossings(const std::vector<CapCrossing>& crossings, const Eigen::MatrixXd& samples,
                                                         double step) {
  std::vector<CapCrossing> order = crossings;
  std::stable_sort(order.begin(), order.end(), [](const CapCrossing& x, const CapCrossing& y) { return x.from_rim > y.from_rim; });
  std::vector<Eigen::Vector2d> added;
  for (const CapCrossing& crossing : order) {
    const Eigen::Vector2d x = crossing.point.head<2>();
    // One new sample per 0.25 step, none within 0.02 step of an old one: near a rim that turns in
    // under the cap, new crossings lie within 0.1 step of the last points added (thin parts whose
    // rim curls inwards, such as ears).
    bool near = false;
    for (const Eigen::Vector2d& a : added) near |= (a - x).norm() < 0.25 * step;
    for (Eigen::Index r = 0; r < samples.rows() && !near; ++r) near = (samples.row(r).transpose() - x).norm() < 0.02 * step;
    if (!near && added.size() < 8) added.push_back(x);
  }
  return added;
}

// `samples` with the first `count` of `added` after them.
inline Eigen::MatrixXd with_added_samples(const Eigen::MatrixXd& samples, const std::vector<Eigen::Vector2d>& added, size_t count) {
  Eigen::MatrixXd out(samples.rows() + static_cast<Eigen::Index>(count), 2);
  out.topRows(samples.rows()) = samples;
  for (size_t i = 0; i < count; ++i) out.row(samples.rows() + static_cast<Eigen::Index>(i)) = added[i].transpose();
  return out;
}

// Where a component's cap crosses its own surface, that point becomes a bound sample and a
// shared point, and the cap is fitted again; a few rounds, keeping the cap that crossed least.
// `out` holds the components and the first fit; its samples, cap and crossing counts become the best fit's.
inline Status refit_where_caps_cross(const BorderInput& in, const std::vector<const TriangleTree*>& below,
                                     const std::vector<const TriangleTree*>& above, const CapOptions& options, BorderSealing& out) {
  const double step = cap_sample_step(in.common_loop, options);
  const double rim_tolerance = 1e-6 * step / options.sample_spacing;  // 1e-6 of the loop's diameter
  struct Fit {
    Eigen::MatrixXd samples;
    RbfCap cap;
    std::vector<CapCrossing> crossings;
    int round = -1;
  } best;
  for (int round = 0;; ++round) {
    const std::vector<int> keep = shared_cap_points(out.samples, out.loops, kSharedPointClearance * step, Eigen::MatrixXd(), 0,
                                                    out.grid_samples, kAddedPointClearance * step);
    ICOMP_TRY_ASSIGN(const auto crossings, cap_self_crossings(out, keep, rim_tolerance));
    if (best.round < 0 || crossings.size() < best.crossings.size()) best = {out.samples, out.cap, crossings, round};
    // A refit may cross more than the best so far and the next one none (FourLeg with the fold
    // guard, leg.back_left|torso: 1 → 2 → 0), so the rounds go on to the limit, keeping the best.
    if (crossings.empty() || round == options.crossing_rounds) break;
    const std::vector<Eigen::Vector2d> added = samples_at_crossings(crossings, out.samples, step);
    if (added.empty()) break;
    Eigen::MatrixXd samples = with_added_samples(out.samples, added, added.size());
    Expected<RbfCap> refit = fit_cap(in.common_loop, below, above, samples, options, in.name);
    if (!refit && added.size() > 1) {
      samples = with_added_samples(out.samples, added, 1);
      refit = fit_cap(in.common_loop, below, above, samples, options, in.name);
    }
    if (!refit) break;  // the meshes leave no room for the added bounds: keep the best cap that fitted
    out.samples = std::move(samples);
    out.cap = std::move(*refit);
  }
  out.samples = std::move(best.samples);
  out.cap = std::move(best.cap);
  out.cap_crossings = static_cast<int>(best.crossings.size());
  out.cap_crossing_from_rim = 0;
  for (const CapCrossing& c : best.crossings) out.cap_crossing_from_rim = std::max(out.cap_crossing_from_rim, c.from_rim);
  out.crossings = std::move(best.crossings);
  out.refinement_rounds = best.round;
  return {};
}

}  // namespace seal_detail

inline Expected<BorderSealing> prepare_border_sealing(const BorderInput& in, const ComponentsOptions& options) {
  const std::string who = "border '" + in.name + "'";
  if (in.components.empty()) return make_error(ErrorCode::InvalidArgument, who + ": no components");
  if (in.slot_a < 0 || in.slot_b < 0 || in.slot_a == in.slot_b)
    return make_error(ErrorCode::InvalidArgument, who + ": needs two different slots");
  const size_t K = in.components.size();
  BorderSealing out;
  out.loops.resize(K);
  out.trees.resize(K);
  out.forward.resize(K);
  // A component whose own surface already passes through itself near this border (a deformation
  // folded it over the opening) does not bound the cap: it will not print as one solid whatever
  // the cap does, and its folds, hidden among the other meshes, pulled the shared cap through the
  // sound parts (a folded ear once put half its border's crossings into the other meshes' heads).
  const Eigen::AlignedBox3d near_border = seal_detail::near_border_box(in.common_loop);
  out.folded.assign(K, 0);
  out.fold_points.resize(K);
  for (size_t k = 0; k < K; ++k) {
    ICOMP_TRY_ASSIGN(seal_detail::SealingComponent component, seal_detail::prepare_sealing_component(in, k, who, near_border));
    out.names.push_back(std::move(component.name));
    out.loops[k] = std::move(component.loop);
    out.trees[k] = std::move(component.tree);
    out.topology.push_back(std::move(component.topology));
    out.forward[k] = component.forward;
    out.folded[k] = component.folded;
    out.fold_points[k] = std::move(component.fold_points);
  }
  std::vector<const TriangleTree*> below, above;
  for (size_t k = 0; k < K; ++k) {
    if (!out.folded[k]) (in.components[k].slot == in.slot_a ? below : above).push_back(&out.trees[k]);
  }
  if (below.empty() && above.empty())  // every one folded: bound by all rather than by none
    for (size_t k = 0; k < K; ++k) (in.components[k].slot == in.slot_a ? below : above).push_back(&out.trees[k]);
  out.samples = cap_interior_points(in.common_loop, options.cap);
  out.grid_samples = static_cast<int>(out.samples.rows());
  ICOMP_TRY_ASSIGN(out.cap, fit_cap(in.common_loop, below, above, out.samples, options.cap, in.name));
  ICOMP_TRY(seal_detail::refit_where_caps_cross(in, below, above, options.cap, out));
  return out;
}

// A component vertex moved to a new position (component coordinates).
struct VertexMove {
  int component = -1;  // index into BorderInput::components
  int vertex = -1;
  Eigen::Vector3d position;
  double distance = 0;  // how far it moved
};

// Where a component's own surface still crosses the cap (prepared.crossings), the surface turns in
// over the cap right at its rim: a crease the deformation left, seen on the built-in example's thin
// ears, where the faces from a vertex just outside the rim back into the part pass through the
// cap's first triangles. No height field pinned at the rim can pass that crease; relaxing it can.
// The same relaxes a part the deformation left passing through itself near the border (its
// prepared.fold_points; such a part does not bound the cap until it stops folding: Human 6's hip).
// The component's vertices within `radius` of a crossing or fold point (model units), except those in `fixed`
// (its loops), are smoothed `iterations` times (relax_near over prepared.topology). The loops stay
// where they are, so every part still mates; which of the moves to keep is the caller's rule
// (unfold_over_caps in pipeline.hpp).
inline std::vector<VertexMove> unfolding_moves(const BorderInput& in, const BorderSealing& prepared,
                                               const std::vector<std::vector<int>>& fixed, double radius, int iterations = 10) {
  std::vector<VertexMove> moves;
  std::vector<std::vector<Eigen::Vector3d>> points(in.components.size());
  for (const CapCrossing& crossing : prepared.crossings) {
    const Eigen::Matrix4d& frame = in.components[crossing.component].frame;
    points[crossing.component].push_back((frame * crossing.point.homogeneous()).head<3>());
  }
  for (size_t k = 0; k < prepared.fold_points.size() && k < in.components.size(); ++k)
    for (const Eigen::Vector3d& p : prepared.fold_points[k]) points[k].push_back((in.components[k].frame * p.homogeneous()).head<3>());
  for (size_t k = 0; k < in.components.size(); ++k) {
    if (points[k].empty()) continue;
    const Mesh& mesh = *in.components[k].mesh;
    std::vector<char> held(static_cast<size_t>(mesh.num_vertices()), 0);
    for (int v : fixed[k])
      if (v >= 0 && v < mesh.num_vertices()) held[static_cast<size_t>(v)] = 1;
    const Eigen::MatrixXd V = relax_near(mesh.V, prepared.topology[k], points[k], held, radius, iterations);
    for (int v = 0; v < mesh.num_vertices(); ++v) {
      const double distance = (V.row(v) - mesh.V.row(v)).norm();
      if (distance > 0) moves.push_back({static_cast<int>(k), v, V.row(v).transpose(), distance});
    }
  }
  return moves;
}

namespace seal_detail {

// A ring of the connector: its outline (#R by 2, border frame) and z per vertex.
using ConnectorRing = std::pair<Eigen::MatrixXd, Eigen::VectorXd>;

// Rings of the connector: the hole outline on the cap, then rings away from the cap; the last
// one is closed by a flat face (prism top or socket floor). z per ring vertex, border frame.
// Both sides cut the cap at the same outline (the wider of prism and socket mouth), so their
// caps are triangulated alike outside it; a side whose own ring lies inside that outline
// gets a strip on the cap surface down to it. Cut at its own ring, the male's cap triangles
// spanned the socket mouth as chords, and the female's mouth vertices, on the curved cap,
// poked up to 0.17 mm into the male.
inline std::vector<ConnectorRing> connector_rings(const Connector& c, const RbfCap& cap, bool is_male) {
  std::vector<ConnectorRing> rings;
  auto on_cap = [&](const Eigen::MatrixXd& ring) {
    Eigen::VectorXd z(ring.rows());
    for (Eigen::Index i = 0; i < ring.rows(); ++i) z(i) = cap.height(ring(i, 0), ring(i, 1));
    return ConnectorRing{ring, z};
  };
  // A pin's or magnet's side of slot_b (is_male) gets a hole as slot_a's does, rising instead.
  const bool male = is_male && is_keyed(c.kind);
  const double own = male ? 0.0 : c.mouth_offset();
  rings.push_back(on_cap(c.ring(c.cap_hole_offset())));
  if (own != c.cap_hole_offset()) rings.push_back(on_cap(c.ring(own)));
  const Eigen::VectorXd zh = rings.back().second;  // copied: the pushes below move `rings`
  const Eigen::Index nr = zh.size();
  if (male) {
    rings.push_back({c.ring(0), Eigen::VectorXd::Constant(nr, c.z_top + c.bevel)});
    if (c.bevel > 0) rings.push_back({c.ring(-c.bevel), Eigen::VectorXd::Constant(nr, c.z_top)});
  } else {
    const double sign = is_male ? 1.0 : -1.0;
    if (c.mouth_chamfer > 0) rings.push_back({c.ring(c.clearance), (zh.array() + sign * c.mouth_chamfer).matrix()});
    rings.push_back({c.ring(c.clearance), Eigen::VectorXd::Constant(nr, is_male ? c.z_top : c.z_floor)});
  }
  return rings;
}

// A component's cap domain, triangulated: points (#P by 2: its loop, the hole ring, the interior
// points, the diagonals' points `extra`) and triangles T.
struct CapDomain {
  Eigen::MatrixXd P2;
  Eigen::MatrixXi T;
  std::vector<Eigen::Vector2d> extra;
};

// loop: the component's loop in the border frame (#B by 3) and `loop_ids` its component vertex
// ids; hole: the connector's hole ring (#H by 2, none: 0 rows); interior_points: #S by 3.
inline Expected<CapDomain> triangulate_cap_domain(const Eigen::MatrixXd& loop, const std::vector<int>& loop_ids,
                                                  const Eigen::MatrixXd& hole_ring, const Eigen::MatrixXd& interior_points,
                                                  const Topology& component, const std::string& cwho) {
  const int nb = static_cast<int>(loop_ids.size()), nh = static_cast<int>(hole_ring.rows());
  const int ns = static_cast<int>(interior_points.rows());
  std::vector<int> outer(nb), hole(nh);
  std::iota(outer.begin(), outer.end(), 0);
  std::iota(hole.begin(), hole.end(), nb);
  std::vector<std::vector<int>> holes;
  if (nh) holes.push_back(hole);
  // A cap edge between two loop vertices that are already joined by an edge of the component
  // (where the loop turns around a single face) would give that edge four faces. Such a
  // diagonal gets a point of its own at its midpoint, on the cap surface, and the domain is
  // triangulated again; the point splits the edge, and no flip can bring the edge back.
  CapDomain d;
  for (int round = 0;; ++round) {
    const int ne = static_cast<int>(d.extra.size());
    d.P2.resize(nb + nh + ns + ne, 2);
    d.P2.topRows(nb) = loop.leftCols(2);
    if (nh) d.P2.middleRows(nb, nh) = hole_ring;
    for (int s = 0; s < ns; ++s) d.P2.row(nb + nh + s) = interior_points.row(s).head(2);
    for (int e = 0; e < ne; ++e) d.P2.row(nb + nh + ns + e) = d.extra[e].transpose();
    std::vector<int> steiner(ns + ne);
    std::iota(steiner.begin(), steiner.end(), nb + nh);
    ICOMP_TRY_ASSIGN(d.T, triangulate_domain(d.P2, outer, holes, steiner, cwho + " cap"));
    const size_t before = d.extra.size();
    for (Eigen::Index t = 0; t < d.T.rows(); ++t)
      for (int c = 0; c < 3; ++c) {
        const int i = d.T(t, c), j = d.T(t, (c + 1) % 3);
        if (i >= nb || j >= nb || i > j || j == i + 1 || (i == 0 && j == nb - 1)) continue;
        if (component.edge_between(loop_ids[i], loop_ids[j]) >= 0)
          d.extra.push_back(0.5 * (d.P2.row(i) + d.P2.row(j)).transpose());
      }
    if (d.extra.size() == before) break;
    if (round == 8)
      return make_error(ErrorCode::Numerical, cwho + ": the cap keeps joining loop vertices that are already "
                                                     "joined by an edge of the component");
  }
  return d;
}

// A patch's vertices before they are mapped into the component (border frame) and its faces.
struct PatchGeometry {
  Eigen::MatrixXd local;  // boundary, hole ring, interior points, the diagonals' points, further rings
  std::vector<std::array<int, 3>> faces;
};

// The cap domain lifted onto the cap, with the connector's walls between its rings and the last
// ring closed; loop: the component's loop in the border frame, its first nb rows.
inline Expected<PatchGeometry> patch_geometry(const Eigen::MatrixXd& loop, int nb, const std::vector<ConnectorRing>& rings,
                                              const CapDomain& domain, const Eigen::MatrixXd& interior_points, const RbfCap& cap,
                                              const std::string& cwho) {
  const int nh = rings.empty() ? 0 : static_cast<int>(rings[0].first.rows());
  const int ns = static_cast<int>(interior_points.rows()), ne = static_cast<int>(domain.extra.size());
  const std::vector<Eigen::Vector2d>& extra = domain.extra;
  // Local vertices: boundary, hole ring, interior points, the diagonals' points, further rings
  // (border frame).
  int nv = nb + nh + ns + ne;
  for (size_t r = 1; r < rings.size(); ++r) nv += nh;
  PatchGeometry g;
  Eigen::MatrixXd& local = g.local;
  local.resize(nv, 3);
  local.topRows(nb) = loop;
  for (int i = 0; i < nh; ++i) local.row(nb + i) << domain.P2(nb + i, 0), domain.P2(nb + i, 1), rings[0].second(i);
  for (int s = 0; s < ns; ++s) local.row(nb + nh + s) = interior_points.row(s);
  for (int e = 0; e < ne; ++e) local.row(nb + nh + ns + e) << extra[e].x(), extra[e].y(), cap.height(extra[e].x(), extra[e].y());
  std::vector<std::array<int, 3>>& faces = g.faces;
  for (Eigen::Index t = 0; t < domain.T.rows(); ++t) faces.push_back({domain.T(t, 0), domain.T(t, 1), domain.T(t, 2)});
  int ring_start = nb, next = nb + nh + ns + ne;
  for (size_t r = 1; r < rings.size(); ++r) {
    for (int i = 0; i < nh; ++i) local.row(next + i) << rings[r].first(i, 0), rings[r].first(i, 1), rings[r].second(i);
    for (int i = 0; i < nh; ++i) {
      const int a = ring_start + i, b = ring_start + (i + 1) % nh, c = next + (i + 1) % nh, d = next + i;
      faces.push_back({a, b, c});
      faces.push_back({a, c, d});
    }
    ring_start = next;
    next += nh;
  }
  if (nh) {
    std::vector<int> last(nh);
    std::iota(last.begin(), last.end(), 0);
    ICOMP_TRY_ASSIGN(const Eigen::MatrixXi lid, triangulate_domain(rings.back().first, last, {}, {}, cwho + " connector"));
    for (Eigen::Index t = 0; t < lid.rows(); ++t) faces.push_back({ring_start + lid(t, 0), ring_start + lid(t, 1), ring_start + lid(t, 2)});
  }
  return g;
}

// The patch's faces, oriented to run along the component's boundary edge the other way (forward:
// the component's faces traverse loop[0] → loop[1]).
inline Status orient_patch_faces(const std::vector<std::array<int, 3>>& faces, bool forward, const std::string& cwho,
                                 Eigen::MatrixXi& F) {
  F.resize(static_cast<Eigen::Index>(faces.size()), 3);
  int seed = -1;
  for (size_t f = 0; f < faces.size(); ++f)
    for (int c = 0; c < 3; ++c) {
      F(f, c) = faces[f][c];
      const int a = faces[f][c], b = faces[f][(c + 1) % 3];
      if (seed < 0 && ((a == 0 && b == 1) || (a == 1 && b == 0))) seed = static_cast<int>(f);
    }
  if (seed < 0) return make_error(ErrorCode::Numerical, cwho + ": the cap does not use the loop's first edge");
  // The patch runs along the component's boundary edge the other way.
  bool seed_forward = false;
  for (int c = 0; c < 3; ++c) seed_forward |= F(seed, c) == 0 && F(seed, (c + 1) % 3) == 1;
  if (seed_forward == forward) std::swap(F(seed, 1), F(seed, 2));
  return orient_from_seed(F, seed, cwho);
}

// Component k's patch: its cap (with the connector's hole and walls when the border has one),
// mapped into the component's coordinates.
inline Expected<CapPatch> component_patch(const BorderInput& in, const BorderSealing& prepared, const SealedBorder& out, size_t k,
                                          const std::string& who) {
  const BorderComponent& bc = in.components[k];
  const std::string cwho = component_text(who, bc, k);
  const bool is_male = bc.slot == in.slot_b;
  const std::vector<ConnectorRing> rings = out.has_connector ? connector_rings(out.connector, out.cap, is_male) : std::vector<ConnectorRing>();
  ICOMP_TRY_ASSIGN(const CapDomain domain, triangulate_cap_domain(prepared.loops[k], bc.loop,
                                                                  rings.empty() ? Eigen::MatrixXd() : rings[0].first,
                                                                  out.interior_points, prepared.topology[k], cwho));
  const int nb = static_cast<int>(bc.loop.size());
  ICOMP_TRY_ASSIGN(const PatchGeometry geometry, patch_geometry(prepared.loops[k], nb, rings, domain, out.interior_points, out.cap, cwho));
  CapPatch patch;
  patch.boundary = bc.loop;
  patch.role = out.has_connector ? connection_role(out.connector.kind, is_male) : "";
  patch.first_interior = rings.empty() ? 0 : static_cast<int>(rings[0].first.rows());
  patch.num_interior = static_cast<int>(out.interior_points.rows());
  ICOMP_TRY(orient_patch_faces(geometry.faces, static_cast<bool>(prepared.forward[k]), cwho, patch.F));
  patch.V = transform_points(bc.frame, geometry.local.bottomRows(geometry.local.rows() - nb));
  return patch;
}

}  // namespace seal_detail

// The connector `connector` placed on one border as prepared: slot_a's components hold its socket
// (or hole), slot_b's its male (or the other hole).
inline Expected<ConnectorSearch> place_border_connector(const BorderInput& in, const BorderSealing& prepared, const CapOptions& cap,
                                                        const ConnectorOptions& connector) {
  std::vector<const TriangleTree*> female, male;
  std::vector<std::string> female_names, male_names;
  for (size_t k = 0; k < in.components.size(); ++k) {
    const bool a = in.components[k].slot == in.slot_a;
    (a ? female : male).push_back(&prepared.trees[k]);
    const BorderComponent& bc = in.components[k];
    (a ? female_names : male_names).push_back(bc.mesh && !bc.mesh->name.empty() ? bc.mesh->name : "component #" + std::to_string(k + 1));
  }
  return place_connector(in.common_loop.leftCols(2), prepared.cap, female, male, connector, cap_sample_step(in.common_loop, cap), in.name,
                         female_names, male_names);
}

// Builds the connector and every component's patch for one border, on its prepared sealing (from
// prepare_border_sealing with the same input and cap options).
inline Expected<SealedBorder> seal_border(const BorderInput& in, const BorderSealing& prepared, const ComponentsOptions& options) {
  const std::string who = "border '" + in.name + "'";
  if (options.add_connectors) ICOMP_TRY(validate_connector_options(options.connector, in.name));
  const size_t K = in.components.size();
  if (prepared.loops.size() != K)
    return make_error(ErrorCode::InvalidArgument, who + ": the prepared sealing is of another border");
  const Eigen::MatrixXd& samples = prepared.samples;

  SealedBorder out;
  out.male_slot = in.slot_b;
  out.cap = prepared.cap;
  out.cap_crossings = prepared.cap_crossings;
  out.cap_crossing_from_rim = prepared.cap_crossing_from_rim;
  out.folded_components = static_cast<int>(std::count(prepared.folded.begin(), prepared.folded.end(), 1));
  const double step = cap_sample_step(in.common_loop, options.cap);
  if (options.add_connectors) {
    ICOMP_TRY_ASSIGN(const ConnectorSearch search, place_border_connector(in, prepared, options.cap, options.connector));
    out.connector = search.connector;
    out.has_connector = true;
  }
  const std::vector<int> keep = shared_cap_points(samples, prepared.loops, kSharedPointClearance * step,
                                                  out.has_connector ? out.connector.ring(out.connector.cap_hole_offset()) : Eigen::MatrixXd(),
                                                  0.6 * step, prepared.grid_samples, kAddedPointClearance * step);
  const int ns = static_cast<int>(keep.size());
  out.interior_points.resize(ns, 3);
  for (int s = 0; s < ns; ++s) {
    const double x = samples(keep[s], 0), y = samples(keep[s], 1);
    out.interior_points.row(s) << x, y, out.cap.height(x, y);
  }
  for (size_t k = 0; k < K; ++k) {
    ICOMP_TRY_ASSIGN(CapPatch patch, seal_detail::component_patch(in, prepared, out, k, who));
    out.patches.push_back(std::move(patch));
  }
  return out;
}

inline Expected<SealedBorder> seal_border(const BorderInput& in, const ComponentsOptions& options) {
  ICOMP_TRY_ASSIGN(const BorderSealing prepared, prepare_border_sealing(in, options));
  return seal_border(in, prepared, options);
}

// The same border with its sides exchanged, so that seal_border puts the male prism on the old
// slot_a and digs the socket into the old slot_b: the frame turned half a turn about x (z and y
// change sign, no reflection), the common loop reversed so slot_a stays on its left. The patches
// come out in component coordinates either way, so they are used as they are.
inline BorderInput with_sides_exchanged(const BorderInput& in) {
  BorderInput out = in;
  std::swap(out.slot_a, out.slot_b);
  Eigen::Matrix4d half_turn = Eigen::Matrix4d::Identity();
  half_turn(1, 1) = half_turn(2, 2) = -1;
  out.common_loop = in.common_loop.colwise().reverse();
  out.common_loop.col(1) *= -1;
  out.common_loop.col(2) *= -1;
  for (BorderComponent& c : out.components) c.frame = c.frame * half_turn;
  return out;
}

// prepare_border_sealing(with_sides_exchanged(in)) from prepare_border_sealing(in): the same cap,
// samples and surfaces seen from the other side, so the exchange costs neither the trees, the fit
// nor its crossing rounds again.
inline BorderSealing with_sides_exchanged(const BorderSealing& prepared) {
  BorderSealing out = prepared;
  for (size_t k = 0; k < out.loops.size(); ++k) {
    out.loops[k].col(1) *= -1;
    out.loops[k].col(2) *= -1;
    out.trees[k].turn_half_about_x();
  }
  out.samples.col(1) *= -1;
  out.cap = half_turned_about_x(prepared.cap);
  for (CapCrossing& c : out.crossings) c.point.tail<2>() *= -1;
  for (auto& points : out.fold_points)
    for (Eigen::Vector3d& p : points) p.tail<2>() *= -1;
  return out;
}

// The component with the patches added (in order), unchecked: what it is once sealed so far.
inline Expected<Mesh> add_patches(const Mesh& open, const std::vector<const CapPatch*>& patches) {
  Mesh m = open;
  Eigen::Index nv = open.V.rows(), nf = open.F.rows();
  for (const CapPatch* p : patches) nv += p->V.rows(), nf += p->F.rows();
  m.V.conservativeResize(nv, 3);
  m.F.conservativeResize(nf, 3);
  Eigen::Index v = open.V.rows(), f = open.F.rows();
  for (const CapPatch* p : patches) {
    const int nb = static_cast<int>(p->boundary.size());
    for (int b : p->boundary)
      if (b < 0 || b >= open.V.rows())
        return make_error(ErrorCode::InvalidArgument, open.name + ": a cap patch names vertex " + std::to_string(b) + " out of range");
    m.V.middleRows(v, p->V.rows()) = p->V;
    for (Eigen::Index t = 0; t < p->F.rows(); ++t, ++f)
      for (int c = 0; c < 3; ++c) {
        const int i = p->F(t, c);
        m.F(f, c) = i < nb ? p->boundary[i] : static_cast<int>(v) + i - nb;
      }
    v += p->V.rows();
  }
  if (m.has_labels() || open.labels.size() != 0) {
    m.labels.conservativeResize(nf);
    const int fill = open.labels.size() ? open.labels(0) : 0;
    for (Eigen::Index i = open.F.rows(); i < nf; ++i) m.labels(i) = fill;
  }
  return m;
}

// The component with every patch added (in order), checked to be a closed oriented 2-manifold with
// positive volume; the error lists every problem.
inline Expected<Mesh> close_component(const Mesh& open, const std::vector<const CapPatch*>& patches) {
  ICOMP_TRY_ASSIGN(Mesh m, add_patches(open, patches));
  const WatertightReport report = check_watertight(m);
  if (!report.ok())
    return make_error(ErrorCode::Topology, (open.name.empty() ? std::string("component") : open.name) +
                                               ": not watertight after sealing:\n" + report.problems);
  return m;
}

}  // namespace icomp
