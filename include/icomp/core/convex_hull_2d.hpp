// The plane's convex hull, its area and how far a point lies inside it: the footprints a shape
// rests on (resting_side.hpp, stability.hpp, print_plate.hpp).
#pragma once

#include <Eigen/Core>

#include <algorithm>
#include <cmath>
#include <vector>

namespace icomp {

// > 0 when o → a → b turns counter-clockwise.
inline double cross2(const Eigen::Vector2d& o, const Eigen::Vector2d& a, const Eigen::Vector2d& b) {
  return (a - o).x() * (b - o).y() - (a - o).y() * (b - o).x();
}

// Counter-clockwise convex hull (Andrew's monotone chain); collinear and repeated points dropped.
inline std::vector<Eigen::Vector2d> convex_hull_2d(std::vector<Eigen::Vector2d> p) {
  std::sort(p.begin(), p.end(), [](const Eigen::Vector2d& a, const Eigen::Vector2d& b) {
    return a.x() < b.x() || (a.x() == b.x() && a.y() < b.y());
  });
  p.erase(std::unique(p.begin(), p.end()), p.end());
  if (p.size() < 3) return p;
  std::vector<Eigen::Vector2d> h(2 * p.size());
  size_t k = 0;
  for (size_t i = 0; i < p.size(); ++i) {
    while (k >= 2 && cross2(h[k - 2], h[k - 1], p[i]) <= 0) --k;
    h[k++] = p[i];
  }
  for (size_t i = p.size() - 1, t = k + 1; i > 0; --i) {
    while (k >= t && cross2(h[k - 2], h[k - 1], p[i - 1]) <= 0) --k;
    h[k++] = p[i - 1];
  }
  h.resize(k - 1);
  return h;
}

// Signed area (> 0 counter-clockwise).
inline double polygon_area(const std::vector<Eigen::Vector2d>& h) {
  double a = 0;
  for (size_t i = 0; i < h.size(); ++i) a += cross2(Eigen::Vector2d::Zero(), h[i], h[(i + 1) % h.size()]);
  return 0.5 * a;
}

// Signed distance from q to the boundary of the convex CCW polygon h (> 0 inside).
inline double inside_margin(const std::vector<Eigen::Vector2d>& h, const Eigen::Vector2d& q) {
  if (h.size() < 3) return -1;
  double m = INFINITY;
  for (size_t i = 0; i < h.size(); ++i) {
    const Eigen::Vector2d e = h[(i + 1) % h.size()] - h[i];
    const double len = e.norm();
    if (len > 0) m = std::min(m, cross2(h[i], h[(i + 1) % h.size()], q) / len);
  }
  return m;
}

}  // namespace icomp
