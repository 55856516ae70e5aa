// Fan triangulation of the polygons OBJ, OFF and PLY files may hold: accepted only when the polygon
// is planar and convex, where a fan is a faithful triangulation; anything else is reported (the
// input/output edge, no § of the paper).
#pragma once

#include <algorithm>
#include <cmath>
#include <string>
#include <vector>

namespace icomp {
namespace io_detail {

// Largest distance of a polygon vertex from the polygon's mean plane, relative to the polygon's
// size, still taken as planar: exported quads carry float round-off of about 1e-7.
constexpr double kPolygonPlanarityTolerance = 1e-5;

// Appends the fan (v0, vi, vi+1) of polygon `corners` (indices into xyz, 3 doubles per vertex) to
// triangles. Returns an empty string, or why the polygon cannot be fanned.
inline std::string fan_triangulate(const std::vector<double>& xyz, const std::vector<int>& corners,
                                   std::vector<int>& triangles) {
  const size_t n = corners.size();
  if (n < 3) return "has " + std::to_string(n) + " vertices (a face needs at least 3)";
  if (n > 3) {
    auto p = [&](size_t i, int c) { return xyz[3 * static_cast<size_t>(corners[i % n]) + c]; };
    double normal[3] = {0, 0, 0}, size = 0;
    for (size_t i = 0; i < n; ++i) {  // Newell's normal: robust for slightly warped polygons
      for (int c = 0; c < 3; ++c) {
        const int a = (c + 1) % 3, b = (c + 2) % 3;
        normal[c] += (p(i, a) - p(i + 1, a)) * (p(i, b) + p(i + 1, b));
      }
      double d2 = 0;
      for (int c = 0; c < 3; ++c) d2 += (p(i, c) - p(0, c)) * (p(i, c) - p(0, c));
      size = std::max(size, std::sqrt(d2));
    }
    const double length = std::sqrt(normal[0] * normal[0] + normal[1] * normal[1] + normal[2] * normal[2]);
    if (!(length > 0)) return "is a polygon with zero area";
    for (double& c : normal) c /= length;
    double offset = 0;
    for (size_t i = 0; i < n; ++i)
      for (int c = 0; c < 3; ++c) offset += p(i, c) * normal[c];
    offset /= static_cast<double>(n);
    double total_turn = 0;
    for (size_t i = 0; i < n; ++i) {
      double height = -offset;
      for (int c = 0; c < 3; ++c) height += p(i, c) * normal[c];
      if (std::abs(height) > kPolygonPlanarityTolerance * size)
        return "is a non-planar polygon of " + std::to_string(n) + " vertices";
      double e0[3], e1[3];
      for (int c = 0; c < 3; ++c) {
        e0[c] = p(i + 1, c) - p(i, c);
        e1[c] = p(i + 2, c) - p(i + 1, c);
      }
      const double cross_dot = normal[0] * (e0[1] * e1[2] - e0[2] * e1[1]) +
                               normal[1] * (e0[2] * e1[0] - e0[0] * e1[2]) +
                               normal[2] * (e0[0] * e1[1] - e0[1] * e1[0]);
      const double turn = std::atan2(cross_dot, e0[0] * e1[0] + e0[1] * e1[1] + e0[2] * e1[2]);
      if (turn < -1e-9) return "is a non-convex polygon of " + std::to_string(n) + " vertices";
      total_turn += turn;
    }
    // A convex simple polygon turns once; a star polygon turns twice or more.
    if (std::abs(total_turn - 6.283185307179586) > 1e-6)
      return "is a self-intersecting polygon of " + std::to_string(n) + " vertices";
  }
  for (size_t i = 1; i + 1 < n; ++i) {
    triangles.push_back(corners[0]);
    triangles.push_back(corners[i]);
    triangles.push_back(corners[i + 1]);
  }
  return "";
}

}  // namespace io_detail
}  // namespace icomp
