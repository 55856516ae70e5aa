// Whether two placed components pass through each other (issue #35; the paper's Fig. 24c), and by
// how much: the volume both solids enclose, measured along a grid of parallel lines through the
// overlap of their boxes. On each line the parts inside a closed solid are the intervals between
// consecutive surface crossings (AABB tree, aabb_tree.hpp), so a line's share of the common volume
// is exact and only the grid across the lines samples. Components that meet at a border touch
// across their caps (intervals sharing an end, the connector's clearance between peg and hole) and
// enclose no common volume, so every pair of a chimera can be judged alike.
#pragma once

#include <Eigen/Core>
#include <Eigen/Geometry>

#include <algorithm>
#include <cmath>
#include <vector>

#include "icomp/assembly/assemble.hpp"
#include "icomp/assembly/kit.hpp"
#include "icomp/core/error.hpp"
#include "icomp/core/mesh.hpp"
#include "icomp/spatial/aabb_tree.hpp"

namespace icomp {

struct OverlapOptions {
  int coarse_lines = 24;        // per side of the overlap box: the first look
  int fine_lines = 96;          // per side, where the first look found common volume
  double min_volume_mm3 = 1.0;  // a pair interferes above this (smaller: the sampling's noise)
  // Only the verdict is wanted (the sibling table): no fine look where at least 8 of the first
  // look's lines found common volume and together more than twice min_volume_mm3.
  bool verdict_only = false;
};

struct Overlap {
  int a = -1, b = -1;        // the placements (or solids) compared
  double volume_mm3 = 0;     // common volume, estimated
  double thickness_mm = 0;   // the longest common stretch of one line: how deep they pass into each other
  bool interferes = false;   // volume_mm3 > OverlapOptions::min_volume_mm3
};

// A closed solid in its own coordinates with its tree, placed in the chimera by `transform`.
struct PlacedSolid {
  const Mesh* mesh = nullptr;
  const TriangleTree* tree = nullptr;
  Eigen::Matrix4d transform = Eigen::Matrix4d::Identity();
  Eigen::AlignedBox3d local_box;  // the mesh's box in its own coordinates; empty: made from its vertices
};

namespace interference_detail {

inline Eigen::AlignedBox3d local_box(const Mesh& mesh) {
  Eigen::AlignedBox3d box;
  for (Eigen::Index v = 0; v < mesh.V.rows(); ++v) box.extend(Eigen::Vector3d(mesh.V.row(v).transpose()));
  return box;
}

inline Eigen::AlignedBox3d placed_box(const PlacedSolid& s) {
  const Eigen::AlignedBox3d local = s.local_box.isEmpty() ? local_box(*s.mesh) : s.local_box;
  Eigen::AlignedBox3d out;
  if (local.isEmpty()) return out;
  for (int corner = 0; corner < 8; ++corner)
    out.extend(Eigen::Vector3d(s.transform.topLeftCorner<3, 3>() * local.corner(static_cast<Eigen::AlignedBox3d::CornerType>(corner)) +
                               s.transform.topRightCorner<3, 1>()));
  return out;
}

// The intervals (in the line's parameter, 0..1 from origin to origin + dir) inside the solid, or
// false when the crossings are odd (the line grazes an edge: not usable).
inline bool inside_intervals(const PlacedSolid& s, const Eigen::Vector3d& origin, const Eigen::Vector3d& dir,
                             std::vector<std::pair<double, double>>& out) {
  const Eigen::Matrix3d R = s.transform.topLeftCorner<3, 3>();
  const Eigen::Vector3d t = s.transform.topRightCorner<3, 1>();
  const std::vector<RayHit> hits = s.tree->all_hits(R.transpose() * (origin - t), R.transpose() * dir, 1.0);
  out.clear();
  if (hits.size() % 2) return false;
  for (size_t i = 0; i + 1 < hits.size(); i += 2) out.push_back({hits[i].t, hits[i + 1].t});
  return true;
}

// Common volume and longest common stretch of A and B on a lines × lines grid across `box`, the
// lines along its longest side (so the grid is finest across the other two).
inline void sample(const PlacedSolid& A, const PlacedSolid& B, const Eigen::AlignedBox3d& box, const Eigen::AlignedBox3d& reach,
                   int lines, double& volume, double& thickness, int* hits = nullptr) {
  const Eigen::Vector3d size = box.sizes();
  int axis = 0;
  for (int k = 1; k < 3; ++k)
    if (size(k) > size(axis)) axis = k;
  const int u = (axis + 1) % 3, v = (axis + 2) % 3;
  const double du = size(u) / lines, dv = size(v) / lines;
  // The lines run through all of both solids' boxes (`reach`), so each crossing count starts outside.
  const double from = reach.min()(axis) - 1, to = reach.max()(axis) + 1;
  Eigen::Vector3d dir = Eigen::Vector3d::Zero();
  dir(axis) = to - from;
  std::vector<std::pair<double, double>> in_a, in_b;
  volume = 0;
  thickness = 0;
  int usable = 0, tried = 0;
  if (hits) *hits = 0;
  double length_sum = 0;
  for (int i = 0; i < lines; ++i)
    for (int j = 0; j < lines; ++j) {
      // Off the grid's exact centres by irrational fractions, so lines seldom meet mesh edges.
      Eigen::Vector3d origin;
      origin(axis) = from;
      origin(u) = box.min()(u) + (i + 0.5 + 0.0137 * std::sqrt(2.0)) * du;
      origin(v) = box.min()(v) + (j + 0.5 + 0.0113 * std::sqrt(3.0)) * dv;
      ++tried;
      if (!inside_intervals(A, origin, dir, in_a) || !inside_intervals(B, origin, dir, in_b)) continue;
      ++usable;
      double line = 0;
      for (const auto& [a0, a1] : in_a)
        for (const auto& [b0, b1] : in_b) {
          const double common = std::min(a1, b1) - std::max(a0, b0);
          if (common > 0) {
            line += common;
            thickness = std::max(thickness, common * dir(axis));
          }
        }
      length_sum += line * dir(axis);
      if (hits && line > 0) ++*hits;
    }
  // Lines that grazed an edge count as the mean of the others.
  if (usable > 0) volume = length_sum / usable * tried * du * dv;
}

}  // namespace interference_detail

// The common volume of two placed closed solids.
inline Overlap solid_overlap(const PlacedSolid& A, const PlacedSolid& B, const OverlapOptions& options = {}) {
  using namespace interference_detail;
  Overlap out;
  const Eigen::AlignedBox3d box_a = placed_box(A), box_b = placed_box(B);
  const Eigen::AlignedBox3d box = box_a.intersection(box_b);
  if (box.isEmpty() || box.volume() <= 0) return out;
  const Eigen::AlignedBox3d reach = box_a.merged(box_b);
  double volume = 0, thickness = 0;
  int hits = 0;
  sample(A, B, box, reach, options.coarse_lines, volume, thickness, &hits);
  // Caps touching caps give rounding-sized common stretches: no second look for those. Where only
  // the verdict is wanted, none either when many lines found well over the threshold (a few lines
  // through a small blob each stand for a whole grid cell, so they decide nothing).
  const bool decided = options.verdict_only && hits >= 8 && volume > 2 * options.min_volume_mm3;
  if (volume > 1e-3 * options.min_volume_mm3 && !decided) sample(A, B, box, reach, options.fine_lines, volume, thickness);
  out.volume_mm3 = volume;
  out.thickness_mm = thickness;
  out.interferes = volume > options.min_volume_mm3;
  return out;
}

// Every pair of a placed pick's components that encloses common volume (above a thousandth of the
// threshold, listed with their volume; `interferes` says which pass it), in placement order.
inline std::vector<Overlap> chimera_overlaps(const Kit& kit, const std::vector<Placement>& placed, const OverlapOptions& options = {}) {
  std::vector<TriangleTree> trees;
  std::vector<Eigen::AlignedBox3d> boxes;
  trees.reserve(placed.size());
  for (const Placement& p : placed) {
    trees.emplace_back(kit.components[p.component].geometry.V, kit.components[p.component].geometry.F);
    boxes.push_back(interference_detail::local_box(kit.components[p.component].geometry));
  }
  std::vector<Overlap> out;
  for (size_t a = 0; a < placed.size(); ++a)
    for (size_t b = a + 1; b < placed.size(); ++b) {
      const PlacedSolid A{&kit.components[placed[a].component].geometry, &trees[a], placed[a].transform, boxes[a]};
      const PlacedSolid B{&kit.components[placed[b].component].geometry, &trees[b], placed[b].transform, boxes[b]};
      Overlap o = solid_overlap(A, B, options);
      if (o.volume_mm3 <= 1e-3 * options.min_volume_mm3) continue;
      o.a = static_cast<int>(a);
      o.b = static_cast<int>(b);
      out.push_back(o);
    }
  return out;
}

}  // namespace icomp
