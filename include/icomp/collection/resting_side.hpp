// The side a shape rests on, from its geometry alone: the up direction of a collection whose label
// names say nothing (unknown words, or hints that disagree with the shape). A shape set down on a
// table touches it with a support polygon; it stands there when its centre lies over that polygon.
// Among the directions of its symmetry plane (up is never left or right), the side it rests on is
// the one that holds it best: the largest support polygon area times the distance from the
// centre's foot to the polygon's edge (a wide base, the centre well inside it: four feet, a bust's
// base), so that a tilt onto an edge and a bump, which barely holds the centre, loses. The search runs in the shape's own principal frame, so a turned copy of the
// shape gets the turned result.
#pragma once

#include <Eigen/Core>
#include <algorithm>
#include <cmath>
#include <vector>

#include "icomp/core/convex_hull_2d.hpp"

namespace icomp {

struct RestingSideOptions {
  int directions = 720;          // candidate down directions around the symmetry plane
  double contact_band = 0.01;    // points within this fraction of the shape's size touch the table
  double min_contact_area = 0.02;  // support polygon area / size², below which a side is a point or a line
};

struct RestingSide {
  bool found = false;
  Eigen::Vector3d up = Eigen::Vector3d::Zero();  // unit, away from the table
  double contact_area = 0;  // support polygon area / size²
  double margin = 0;        // distance of the centre's foot to the polygon's edge / size (> 0: it stands)
  double hold = 0;          // contact_area · margin
  double runner_up = 0;     // hold of the best standing side more than 30° from this one
};

// V: the shape's points; centre: its centre of mass; normal: its symmetry plane's normal; axis: a
// direction in that plane fixed by the shape itself (the start of the search, so that the result
// does not depend on how the shape is turned); size: its length scale.
inline RestingSide resting_side(const Eigen::MatrixXd& V, const Eigen::Vector3d& centre, const Eigen::Vector3d& normal,
                                const Eigen::Vector3d& axis, double size, const RestingSideOptions& options = {}) {
  RestingSide best;
  if (V.rows() < 3 || !(size > 0)) return best;
  const Eigen::Vector3d n = normal.normalized();
  const Eigen::Vector3d a = (axis - axis.dot(n) * n).normalized();
  const Eigen::Vector3d b = n.cross(a);
  struct Side {
    Eigen::Vector3d down;
    double area, margin;
    double hold() const { return area * margin; }
  };
  std::vector<Side> standing;
  const double band = options.contact_band * size;
  std::vector<Eigen::Vector2d> contact;
  for (int k = 0; k < options.directions; ++k) {
    const double t = 2.0 * M_PI * k / options.directions;
    const Eigen::Vector3d down = std::cos(t) * a + std::sin(t) * b;
    const Eigen::Vector3d side = down.cross(n);  // with n, spans the table's plane
    double support = -INFINITY;
    for (Eigen::Index v = 0; v < V.rows(); ++v) support = std::max(support, V.row(v).dot(down));
    contact.clear();
    for (Eigen::Index v = 0; v < V.rows(); ++v) {
      const Eigen::Vector3d p = V.row(v).transpose();
      if (p.dot(down) >= support - band) contact.emplace_back(p.dot(n), p.dot(side));
    }
    const std::vector<Eigen::Vector2d> hull = convex_hull_2d(contact);
    const double area = polygon_area(hull) / (size * size);
    const double margin = inside_margin(hull, Eigen::Vector2d(centre.dot(n), centre.dot(side))) / size;
    if (margin > 0 && area >= options.min_contact_area) standing.push_back({down, area, margin});
  }
  if (standing.empty()) return best;
  const auto top = std::max_element(standing.begin(), standing.end(),
                                    [](const Side& x, const Side& y) { return x.hold() < y.hold(); });
  best.found = true;
  best.up = -top->down;
  best.contact_area = top->area;
  best.margin = top->margin;
  best.hold = top->hold();
  for (const Side& s : standing)
    if (s.down.dot(top->down) < std::cos(M_PI / 6)) best.runner_up = std::max(best.runner_up, s.hold());
  return best;
}

}  // namespace icomp
