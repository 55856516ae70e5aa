// Planar triangulation of a cap's domain (§6): a simple polygon with polygon holes (connector
// outlines) and interior Steiner points, by ear clipping (holes bridged in), point insertion and
// Lawson edge flips to the constrained Delaunay triangulation. Every boundary edge is kept, so the
// lifted cap stitches to the component's own loop vertices without T-junctions.
#pragma once

#include <Eigen/Core>
#include <algorithm>
#include <array>
#include <cmath>
#include <map>
#include <numeric>
#include <optional>
#include <string>
#include <utility>
#include <vector>

#include "icomp/core/error.hpp"

namespace icomp {

namespace planar {

using Vec2 = Eigen::Vector2d;

inline double orient(const Vec2& a, const Vec2& b, const Vec2& c) {
  return (b.x() - a.x()) * (c.y() - a.y()) - (b.y() - a.y()) * (c.x() - a.x());
}

// Closed segments ab and cd share a point (touching and collinear overlap included).
inline bool segments_intersect(const Vec2& a, const Vec2& b, const Vec2& c, const Vec2& d) {
  const double d1 = orient(c, d, a), d2 = orient(c, d, b), d3 = orient(a, b, c), d4 = orient(a, b, d);
  if (((d1 > 0 && d2 < 0) || (d1 < 0 && d2 > 0)) && ((d3 > 0 && d4 < 0) || (d3 < 0 && d4 > 0))) return true;
  auto on = [](const Vec2& p, const Vec2& q, const Vec2& r) {  // r on segment pq, given collinear
    return std::min(p.x(), q.x()) <= r.x() && r.x() <= std::max(p.x(), q.x()) && std::min(p.y(), q.y()) <= r.y() &&
           r.y() <= std::max(p.y(), q.y());
  };
  return (d1 == 0 && on(c, d, a)) || (d2 == 0 && on(c, d, b)) || (d3 == 0 && on(a, b, c)) || (d4 == 0 && on(a, b, d));
}

inline double segment_distance(const Vec2& p, const Vec2& a, const Vec2& b) {
  const Vec2 ab = b - a;
  const double len2 = ab.squaredNorm();
  const double s = len2 > 0 ? std::clamp((p - a).dot(ab) / len2, 0.0, 1.0) : 0.0;
  return (a + s * ab - p).norm();
}

// Rows of P (#P by ≥2, first two columns used) as 2D points.
inline Vec2 point(const Eigen::MatrixXd& P, int i) { return Vec2(P(i, 0), P(i, 1)); }

// Counter-clockwise positive.
inline double signed_area(const Eigen::MatrixXd& P, const std::vector<int>& loop) {
  double a = 0;
  for (size_t i = 0; i < loop.size(); ++i) {
    const Vec2 p = point(P, loop[i]), q = point(P, loop[(i + 1) % loop.size()]);
    a += p.x() * q.y() - q.x() * p.y();
  }
  return 0.5 * a;
}

inline Vec2 area_centroid(const Eigen::MatrixXd& P, const std::vector<int>& loop) {
  double a = 0;
  Vec2 c = Vec2::Zero();
  for (size_t i = 0; i < loop.size(); ++i) {
    const Vec2 p = point(P, loop[i]), q = point(P, loop[(i + 1) % loop.size()]);
    const double w = p.x() * q.y() - q.x() * p.y();
    a += w;
    c += w * (p + q);
  }
  return std::abs(a) > 0 ? Vec2(c / (3 * a)) : Vec2(point(P, loop[0]));
}

// Crossing-number test; points on the boundary may go either way.
inline bool inside_polygon(const Vec2& p, const Eigen::MatrixXd& P, const std::vector<int>& loop) {
  bool in = false;
  for (size_t i = 0, j = loop.size() - 1; i < loop.size(); j = i++) {
    const Vec2 a = point(P, loop[i]), b = point(P, loop[j]);
    if ((a.y() > p.y()) != (b.y() > p.y()) && p.x() < (b.x() - a.x()) * (p.y() - a.y()) / (b.y() - a.y()) + a.x())
      in = !in;
  }
  return in;
}

inline double distance_to_polygon(const Vec2& p, const Eigen::MatrixXd& P, const std::vector<int>& loop) {
  double d = INFINITY;
  for (size_t i = 0; i < loop.size(); ++i)
    d = std::min(d, segment_distance(p, point(P, loop[i]), point(P, loop[(i + 1) % loop.size()])));
  return d;
}

// The first two edges (edge i joins loop[i] and loop[i+1]) that cross or touch without being
// neighbours, or a repeated point (reported as that vertex's two edges); nullopt when simple.
inline std::optional<std::pair<int, int>> self_crossing(const Eigen::MatrixXd& P, const std::vector<int>& loop) {
  const int n = static_cast<int>(loop.size());
  if (n < 3) return std::make_pair(0, 0);
  for (int i = 0; i < n; ++i)
    if (point(P, loop[i]) == point(P, loop[(i + 1) % n])) return std::make_pair(i, (i + 1) % n);
  for (int i = 0; i < n; ++i)
    for (int j = i + 1; j < n; ++j) {
      const bool neighbours = j == i + 1 || (i == 0 && j == n - 1);
      const Vec2 a = point(P, loop[i]), b = point(P, loop[(i + 1) % n]);
      const Vec2 c = point(P, loop[j]), d = point(P, loop[(j + 1) % n]);
      if (neighbours) {
        // Neighbours share one vertex; they fail only by folding back onto each other.
        const Vec2 shared = (j == i + 1) ? b : a, u = (j == i + 1) ? a : b, w = (j == i + 1) ? d : c;
        if (orient(u, shared, w) == 0 && (u - shared).dot(w - shared) > 0) return std::make_pair(i, j);
      } else if (segments_intersect(a, b, c, d)) {
        return std::make_pair(i, j);
      }
    }
  return std::nullopt;
}

// CCW triangles over the points P with directed-edge adjacency, for insertion and flips.
class Triangulation {
 public:
  explicit Triangulation(const Eigen::MatrixXd& P) : P_(P) {}

  void add(int a, int b, int c) {
    const int t = static_cast<int>(tris_.size());
    tris_.push_back({a, b, c});
    link(t);
  }
  const std::vector<std::array<int, 3>>& triangles() const { return tris_; }

  // Inserts point q (an index of P) strictly inside the domain; splits the triangle (or, on an
  // interior edge, the two triangles) containing it.
  bool insert(int q, double eps) {
    const Vec2 p = point(P_, q);
    for (int t = 0; t < static_cast<int>(tris_.size()); ++t) {
      const auto [a, b, c] = tris_[t];
      const Vec2 A = point(P_, a), B = point(P_, b), C = point(P_, c);
      const double area = orient(A, B, C);
      const std::array<double, 3> l{orient(B, C, p) / area, orient(C, A, p) / area, orient(A, B, p) / area};
      if (std::min({l[0], l[1], l[2]}) < -eps) continue;
      int low = 0, zeros = 0;
      for (int k = 0; k < 3; ++k) {
        if (l[k] <= eps) ++zeros;
        if (l[k] < l[low]) low = k;
      }
      if (zeros >= 2) return false;  // q coincides with a vertex
      if (zeros == 0) {
        unlink(t);
        tris_[t] = {a, b, q};
        link(t);
        add(b, c, q);
        add(c, a, q);
        return true;
      }
      // q on the edge opposite corner `low`.
      const int u = tris_[t][(low + 1) % 3], v = tris_[t][(low + 2) % 3], w = tris_[t][low];
      const auto other = he_.find({v, u});
      if (other == he_.end()) return false;  // on the domain boundary
      const int s = other->second;
      int x = -1;
      for (int k = 0; k < 3; ++k)
        if (tris_[s][k] != u && tris_[s][k] != v) x = tris_[s][k];
      unlink(t);
      unlink(s);
      tris_[t] = {u, q, w};
      link(t);
      tris_[s] = {q, v, w};
      link(s);
      add(v, q, x);
      add(q, u, x);
      return true;
    }
    return false;
  }

  // Lawson flips until every interior edge is locally Delaunay (boundary edges have one triangle,
  // so they are never flipped). tol is relative to the domain size; the flip count is capped.
  void make_delaunay(double scale) {
    std::vector<std::pair<int, int>> stack;
    for (const auto& [edge, t] : he_)
      if (edge.first < edge.second && he_.count({edge.second, edge.first})) stack.push_back(edge);
    const double tol = 1e-12 * std::pow(scale, 4);
    long budget = 50 * static_cast<long>(tris_.size()) + 100;
    while (!stack.empty() && budget-- > 0) {
      const auto [a, b] = stack.back();
      stack.pop_back();
      const auto i = he_.find({a, b}), j = he_.find({b, a});
      if (i == he_.end() || j == he_.end()) continue;
      const int t = i->second, s = j->second;
      const int c = third(t, a, b), d = third(s, a, b);
      const Vec2 A = point(P_, a), B = point(P_, b), C = point(P_, c), D = point(P_, d);
      if (!(incircle(A, B, C, D) > tol)) continue;
      if (!(orient(C, D, A) * orient(C, D, B) < 0)) continue;  // quad not convex: the flip would fold
      if (!(orient(A, D, C) > 0 && orient(D, B, C) > 0)) continue;
      unlink(t);
      unlink(s);
      tris_[t] = {a, d, c};
      tris_[s] = {d, b, c};
      link(t);
      link(s);
      stack.push_back({a, d});
      stack.push_back({d, b});
      stack.push_back({b, c});
      stack.push_back({c, a});
    }
  }

 private:
  static double incircle(const Vec2& a, const Vec2& b, const Vec2& c, const Vec2& d) {
    const double adx = a.x() - d.x(), ady = a.y() - d.y(), bdx = b.x() - d.x(), bdy = b.y() - d.y(),
                 cdx = c.x() - d.x(), cdy = c.y() - d.y();
    return (adx * adx + ady * ady) * (bdx * cdy - cdx * bdy) - (bdx * bdx + bdy * bdy) * (adx * cdy - cdx * ady) +
           (cdx * cdx + cdy * cdy) * (adx * bdy - bdx * ady);
  }
  int third(int t, int a, int b) const {
    for (int k = 0; k < 3; ++k)
      if (tris_[t][k] != a && tris_[t][k] != b) return tris_[t][k];
    return -1;
  }
  void link(int t) {
    for (int k = 0; k < 3; ++k) he_[{tris_[t][k], tris_[t][(k + 1) % 3]}] = t;
  }
  void unlink(int t) {
    for (int k = 0; k < 3; ++k) he_.erase({tris_[t][k], tris_[t][(k + 1) % 3]});
  }

  const Eigen::MatrixXd& P_;
  std::vector<std::array<int, 3>> tris_;
  std::map<std::pair<int, int>, int> he_;  // directed edge → its triangle
};

// O'Rourke's in-cone test: is the diagonal a→b inside the polygon at vertex a (neighbours a0
// before, a1 after), the domain being on the left of the traversal.
inline bool in_cone(const Vec2& a0, const Vec2& a, const Vec2& a1, const Vec2& b) {
  if (orient(a, a1, a0) >= 0) return orient(a, b, a0) > 0 && orient(b, a, a1) > 0;
  return !(orient(a, b, a1) >= 0 && orient(b, a, a0) >= 0);
}

}  // namespace planar

// P: #P by 2 points. outer: the domain's boundary (either orientation); holes: loops strictly
// inside it (either orientation); steiner: interior points, away from every boundary. All loops
// must be simple and disjoint. Returns #T by 3 counter-clockwise triangles (indices into P) that
// use every boundary edge as given. `who` names the domain in errors.
inline Expected<Eigen::MatrixXi> triangulate_domain(const Eigen::MatrixXd& P, std::vector<int> outer,
                                                    std::vector<std::vector<int>> holes, const std::vector<int>& steiner,
                                                    const std::string& who) {
  using namespace planar;
  if (outer.size() < 3) return make_error(ErrorCode::InvalidArgument, who + ": the domain has fewer than 3 vertices");
  Eigen::Vector2d lo = point(P, outer[0]), hi = lo;
  for (int i : outer) {
    lo = lo.cwiseMin(point(P, i));
    hi = hi.cwiseMax(point(P, i));
  }
  const double scale = std::max((hi - lo).norm(), 1e-300);
  if (signed_area(P, outer) < 0) std::reverse(outer.begin(), outer.end());
  for (auto& h : holes)
    if (signed_area(P, h) > 0) std::reverse(h.begin(), h.end());

  // Bridge each hole (rightmost first) to a visible ring vertex, making one weakly simple ring.
  std::vector<int> ring = outer;
  std::sort(holes.begin(), holes.end(), [&](const std::vector<int>& x, const std::vector<int>& y) {
    double mx = -INFINITY, my = -INFINITY;
    for (int i : x) mx = std::max(mx, P(i, 0));
    for (int i : y) my = std::max(my, P(i, 0));
    return mx > my;
  });
  for (size_t h = 0; h < holes.size(); ++h) {
    const std::vector<int>& hole = holes[h];
    const int nh = static_cast<int>(hole.size());
    int m = 0;
    for (int i = 1; i < nh; ++i)
      if (P(hole[i], 0) > P(hole[m], 0)) m = i;
    const Vec2 M = point(P, hole[m]);
    std::vector<int> order(ring.size());
    std::iota(order.begin(), order.end(), 0);
    std::sort(order.begin(), order.end(), [&](int x, int y) {
      const double dx = (point(P, ring[x]) - M).squaredNorm(), dy = (point(P, ring[y]) - M).squaredNorm();
      return dx < dy || (dx == dy && x < y);
    });
    auto blocked = [&](const Vec2& a, const Vec2& b, int ia, int ib, const std::vector<int>& loop) {
      for (size_t e = 0; e < loop.size(); ++e) {
        const int u = loop[e], v = loop[(e + 1) % loop.size()];
        if (u == ia || v == ia || u == ib || v == ib) continue;
        if (segments_intersect(a, b, point(P, u), point(P, v))) return true;
      }
      return false;
    };
    int bridge = -1;
    const int r = static_cast<int>(ring.size());
    for (int k : order) {
      const Vec2 V = point(P, ring[k]);
      if (!in_cone(point(P, ring[(k + r - 1) % r]), V, point(P, ring[(k + 1) % r]), M)) continue;
      if (!in_cone(point(P, hole[(m + nh - 1) % nh]), M, point(P, hole[(m + 1) % nh]), V)) continue;
      if (blocked(V, M, ring[k], hole[m], ring)) continue;
      bool hit = false;
      for (size_t g = h; g < holes.size() && !hit; ++g) hit = blocked(V, M, ring[k], hole[m], holes[g]);
      if (hit) continue;
      bridge = k;
      break;
    }
    if (bridge < 0) return make_error(ErrorCode::Numerical, who + ": cannot bridge hole " + std::to_string(h) + " to the boundary");
    std::vector<int> merged(ring.begin(), ring.begin() + bridge + 1);
    for (int i = 0; i <= nh; ++i) merged.push_back(hole[(m + i) % nh]);
    merged.insert(merged.end(), ring.begin() + bridge, ring.end());
    ring = std::move(merged);
  }

  // Ear clipping: a strictly convex corner whose triangle holds no other ring vertex.
  Triangulation tri(P);
  const double area_eps = 1e-14 * scale * scale;
  std::vector<int> poly = ring;
  size_t cursor = 0;
  while (poly.size() > 3) {
    const size_t n = poly.size();
    bool clipped = false;
    for (size_t step = 0; step < n && !clipped; ++step) {
      const size_t i = (cursor + step) % n;
      const int a = poly[(i + n - 1) % n], b = poly[i], c = poly[(i + 1) % n];
      const Vec2 A = point(P, a), B = point(P, b), C = point(P, c);
      if (!(orient(A, B, C) > area_eps)) continue;
      bool empty = true;
      for (size_t j = 0; j < n && empty; ++j) {
        const int q = poly[j];
        if (q == a || q == b || q == c) continue;
        const Vec2 Q = point(P, q);
        if (orient(A, B, Q) >= -area_eps && orient(B, C, Q) >= -area_eps && orient(C, A, Q) >= -area_eps) empty = false;
      }
      if (!empty) continue;
      tri.add(a, b, c);
      poly.erase(poly.begin() + static_cast<std::ptrdiff_t>(i));
      cursor = i % poly.size();
      clipped = true;
    }
    if (!clipped) return make_error(ErrorCode::Numerical, who + ": ear clipping found no ear (is the domain simple?)");
  }
  if (!(orient(point(P, poly[0]), point(P, poly[1]), point(P, poly[2])) > area_eps))
    return make_error(ErrorCode::Numerical, who + ": ear clipping left a degenerate triangle");
  tri.add(poly[0], poly[1], poly[2]);

  for (int s : steiner)
    if (!tri.insert(s, 1e-12))
      return make_error(ErrorCode::InvalidArgument,
                        who + ": interior point " + std::to_string(s) + " lies on the boundary, on a vertex or outside");
  tri.make_delaunay(scale);
  Eigen::MatrixXi T(static_cast<Eigen::Index>(tri.triangles().size()), 3);
  for (size_t t = 0; t < tri.triangles().size(); ++t)
    for (int k = 0; k < 3; ++k) T(t, k) = tri.triangles()[t][k];
  return T;
}

}  // namespace icomp
