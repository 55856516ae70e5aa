// Axis-aligned bounding-box trees over triangles and polyline segments: closest point (with the
// primitive and its barycentrics) and ray casts (first hit, all hits). Serves the distance and
// clearance checks of §4 (zones, snapping), §6 (connector clearance) and the ray-cast bounds of §7.
#pragma once

#include <Eigen/Core>
#include <algorithm>
#include <array>
#include <cmath>
#include <cstdint>
#include <limits>
#include <optional>
#include <vector>

namespace icomp {

struct ClosestPoint {
  Eigen::Vector3d point = Eigen::Vector3d::Constant(std::numeric_limits<double>::infinity());
  int primitive = -1;                                   // face or segment id, -1 for an empty tree
  Eigen::Vector3d barycentric = Eigen::Vector3d::Zero();  // weights of the primitive's corners
  double squared_distance = std::numeric_limits<double>::infinity();
};

struct RayHit {
  double t;                     // hit = origin + t·dir (t in units of |dir|)
  int face;
  Eigen::Vector3d barycentric;  // weights of F(face, 0..2), each in [0, 1], summing to 1
};

// Closest point on segment ab; s ∈ [0,1] is the parameter of the point (1-s)·a + s·b. A zero-length
// segment returns s = 0.
inline Eigen::Vector3d closest_point_on_segment(const Eigen::Vector3d& p, const Eigen::Vector3d& a,
                                                const Eigen::Vector3d& b, double& s) {
  const Eigen::Vector3d ab = b - a;
  const double len2 = ab.squaredNorm();
  s = len2 > 0.0 ? std::clamp((p - a).dot(ab) / len2, 0.0, 1.0) : 0.0;
  return a + s * ab;
}

// Closest point on triangle abc with its barycentrics. The projection onto the plane is tried
// first; when it falls outside, the closest point lies on an edge whose opposite barycentric is
// negative (the edge's line separates the point from the triangle), so only those edges are tried.
// Zero-area triangles (|ab × ac| below rounding noise) have no plane: all three edges are tried.
inline Eigen::Vector3d closest_point_on_triangle(const Eigen::Vector3d& p, const Eigen::Vector3d& a,
                                                 const Eigen::Vector3d& b, const Eigen::Vector3d& c,
                                                 Eigen::Vector3d& barycentric) {
  const Eigen::Vector3d ab = b - a, ac = c - a;
  const Eigen::Vector3d n = ab.cross(ac);
  const double nn = n.squaredNorm();
  bool outside[3] = {true, true, true};
  if (nn > 1e-24 * ab.squaredNorm() * ac.squaredNorm()) {
    const Eigen::Vector3d pa = a - p, pb = b - p, pc = c - p;
    const double wa = n.dot(pb.cross(pc)) / nn, wb = n.dot(pc.cross(pa)) / nn;
    const double wc = 1.0 - wa - wb;
    if (wa >= 0.0 && wb >= 0.0 && wc >= 0.0) {
      barycentric = Eigen::Vector3d(wa, wb, wc);
      return wa * a + wb * b + wc * c;
    }
    outside[0] = wa < 0.0;
    outside[1] = wb < 0.0;
    outside[2] = wc < 0.0;
  }
  const Eigen::Vector3d* corner[3] = {&a, &b, &c};
  double best = std::numeric_limits<double>::infinity();
  Eigen::Vector3d best_point = a;
  barycentric = Eigen::Vector3d(1.0, 0.0, 0.0);
  for (int k = 0; k < 3; ++k) {
    if (!outside[k]) continue;
    // The edge opposite corner k runs from corner k+1 to corner k+2.
    const int i = (k + 1) % 3, j = (k + 2) % 3;
    double s;
    const Eigen::Vector3d q = closest_point_on_segment(p, *corner[i], *corner[j], s);
    const double d2 = (q - p).squaredNorm();
    if (d2 < best) {
      best = d2;
      best_point = q;
      barycentric.setZero();
      barycentric[i] = 1.0 - s;
      barycentric[j] = s;
    }
  }
  return best_point;
}

// Möller–Trumbore ray/triangle test for t ≥ 0. Rays parallel to the triangle's plane (|det| below
// 1e-13 of its scale, where t and the barycentrics are rounding noise) do not hit it: a crossing
// of a surface in a face's plane is reported by the neighbouring faces. The barycentric tests
// accept kSlack outside each edge so that a ray through a shared edge or vertex cannot slip between
// the adjacent faces by rounding; all_hits merges the resulting duplicates.
inline bool ray_triangle_intersection(const Eigen::Vector3d& origin, const Eigen::Vector3d& dir,
                                      const Eigen::Vector3d& a, const Eigen::Vector3d& b,
                                      const Eigen::Vector3d& c, double& t, double& u, double& v) {
  constexpr double kSlack = 1e-12;
  const Eigen::Vector3d e1 = b - a, e2 = c - a;
  const Eigen::Vector3d pv = dir.cross(e2);
  const double det = e1.dot(pv);
  if (!(std::abs(det) > 1e-13 * dir.norm() * e1.norm() * e2.norm())) return false;
  const double inv = 1.0 / det;
  const Eigen::Vector3d s = origin - a;
  u = s.dot(pv) * inv;
  if (u < -kSlack || u > 1.0 + kSlack) return false;
  const Eigen::Vector3d q = s.cross(e1);
  v = dir.dot(q) * inv;
  if (v < -kSlack || u + v > 1.0 + kSlack) return false;
  t = e2.dot(q) * inv;
  return t >= 0.0;
}

namespace detail {

// Flat, depth-first bounding-volume hierarchy: node i's left child is i+1, its right child is
// `right`; a leaf holds primitives order[start .. start+count). Built top-down by median split on
// the longest axis of the centroids, with ties broken by primitive id so that the tree (and every
// query result) is the same on every platform and standard library.
class Bvh {
 public:
  struct Node {
    double lo[3], hi[3];
    int32_t start = 0, count = 0;  // count > 0: leaf
    int32_t right = -1;
  };
  static constexpr int kLeafSize = 4;
  // A median split halves the primitive count per level, so depth ≤ 1 + log2(2^31) for int ids.
  static constexpr int kMaxDepth = 64;

  // lo, hi: #primitives by 3 boxes; centroid: #primitives by 3.
  void build(const std::vector<std::array<double, 3>>& lo, const std::vector<std::array<double, 3>>& hi,
             const std::vector<std::array<double, 3>>& centroid) {
    const int n = static_cast<int>(lo.size());
    nodes_.clear();
    order_.resize(n);
    for (int i = 0; i < n; ++i) order_[i] = i;
    if (n == 0) return;
    nodes_.reserve(2 * (n / kLeafSize + 1));
    struct Task {
      int begin, end, parent;  // parent ≥ 0: this task is the parent's right child
    };
    std::vector<Task> stack{{0, n, -1}};
    while (!stack.empty()) {
      const Task task = stack.back();
      stack.pop_back();
      const int id = static_cast<int>(nodes_.size());
      if (task.parent >= 0) nodes_[task.parent].right = id;
      Node node;
      double clo[3], chi[3];
      for (int k = 0; k < 3; ++k) {
        node.lo[k] = clo[k] = std::numeric_limits<double>::infinity();
        node.hi[k] = chi[k] = -std::numeric_limits<double>::infinity();
      }
      for (int i = task.begin; i < task.end; ++i) {
        const int p = order_[i];
        for (int k = 0; k < 3; ++k) {
          node.lo[k] = std::min(node.lo[k], lo[p][k]);
          node.hi[k] = std::max(node.hi[k], hi[p][k]);
          clo[k] = std::min(clo[k], centroid[p][k]);
          chi[k] = std::max(chi[k], centroid[p][k]);
        }
      }
      pad(node);
      const int count = task.end - task.begin;
      if (count <= kLeafSize) {
        node.start = task.begin;
        node.count = count;
        // Leaf contents in id order: nth_element leaves the order inside each half unspecified.
        std::sort(order_.begin() + task.begin, order_.begin() + task.end);
        nodes_.push_back(node);
        continue;
      }
      int axis = 0;
      for (int k = 1; k < 3; ++k)
        if (chi[k] - clo[k] > chi[axis] - clo[axis]) axis = k;
      const int mid = task.begin + count / 2;
      std::nth_element(order_.begin() + task.begin, order_.begin() + mid, order_.begin() + task.end,
                       [&](int x, int y) {
                         return centroid[x][axis] < centroid[y][axis] ||
                                (centroid[x][axis] == centroid[y][axis] && x < y);
                       });
      nodes_.push_back(node);
      // Right pushed first so the left child is popped next and lands at id + 1.
      stack.push_back({mid, task.end, id});
      stack.push_back({task.begin, mid, -1});
    }
  }

  bool empty() const { return nodes_.empty(); }
  const std::vector<Node>& nodes() const { return nodes_; }
  const std::vector<int>& order() const { return order_; }

  static double box_squared_distance(const Node& node, const Eigen::Vector3d& p) {
    double d2 = 0.0;
    for (int k = 0; k < 3; ++k) {
      const double e = std::max({node.lo[k] - p[k], 0.0, p[k] - node.hi[k]});
      d2 += e * e;
    }
    return d2;
  }

  // Visits leaves nearest-first while their box is within `bound()` (squared distance) of p;
  // leaf(start, count) tests the primitives order[start .. start+count) and may lower the bound.
  // Boxes at exactly the bound are visited so that ties can be broken by primitive id.
  template <class Bound, class Leaf>
  void nearest(const Eigen::Vector3d& p, Bound&& bound, Leaf&& leaf) const {
    if (nodes_.empty()) return;
    std::array<std::pair<int, double>, kMaxDepth> stack;
    int top = 0;
    int node = 0;
    if (box_squared_distance(nodes_[0], p) > bound()) return;
    for (;;) {
      const Node& nd = nodes_[node];
      if (nd.count > 0) {
        leaf(nd.start, nd.count);
      } else {
        int near = node + 1, far = nd.right;
        double dn = box_squared_distance(nodes_[near], p), df = box_squared_distance(nodes_[far], p);
        if (df < dn) {
          std::swap(near, far);
          std::swap(dn, df);
        }
        const double b = bound();
        if (dn <= b) {
          if (df <= b) stack[top++] = {far, df};
          node = near;
          continue;
        }
      }
      for (;;) {
        if (top == 0) return;
        const auto entry = stack[--top];
        if (entry.second <= bound()) {
          node = entry.first;
          break;
        }
      }
    }
  }

  // Entry parameter of the ray into the node's box within [0, t_max], or false when it misses.
  // Axes the ray does not move along are tested by position (their slab parameters would be 0·∞).
  static bool ray_box(const Node& node, const Eigen::Vector3d& origin, const Eigen::Vector3d& inv_dir,
                      const bool* flat, double t_max, double& t_enter) {
    double t0 = 0.0, t1 = t_max;
    for (int k = 0; k < 3; ++k) {
      if (flat[k]) {
        if (origin[k] < node.lo[k] || origin[k] > node.hi[k]) return false;
        continue;
      }
      double a = (node.lo[k] - origin[k]) * inv_dir[k], b = (node.hi[k] - origin[k]) * inv_dir[k];
      if (a > b) std::swap(a, b);
      t0 = std::max(t0, a);
      t1 = std::min(t1, b);
      if (t0 > t1) return false;
    }
    t_enter = t0;
    return true;
  }

  // Visits every leaf whose box the ray enters before `bound()` (front to back along the ray).
  template <class Bound, class Leaf>
  void along_ray(const Eigen::Vector3d& origin, const Eigen::Vector3d& dir, Bound&& bound, Leaf&& leaf) const {
    if (nodes_.empty()) return;
    Eigen::Vector3d inv_dir;
    bool flat[3];
    for (int k = 0; k < 3; ++k) {
      flat[k] = dir[k] == 0.0;
      inv_dir[k] = flat[k] ? 0.0 : 1.0 / dir[k];
    }
    std::array<std::pair<int, double>, kMaxDepth> stack;
    int top = 0;
    double t_enter;
    if (!ray_box(nodes_[0], origin, inv_dir, flat, bound(), t_enter)) return;
    int node = 0;
    for (;;) {
      const Node& nd = nodes_[node];
      if (nd.count > 0) {
        leaf(nd.start, nd.count);
      } else {
        int near = node + 1, far = nd.right;
        double tn, tf;
        const double b = bound();
        const bool hn = ray_box(nodes_[near], origin, inv_dir, flat, b, tn);
        const bool hf = ray_box(nodes_[far], origin, inv_dir, flat, b, tf);
        if (hn && hf) {
          if (tf < tn) {
            std::swap(near, far);
            std::swap(tn, tf);
          }
          stack[top++] = {far, tf};
          node = near;
          continue;
        }
        if (hn || hf) {
          node = hn ? near : far;
          continue;
        }
      }
      for (;;) {
        if (top == 0) return;
        const auto entry = stack[--top];
        if (entry.second <= bound()) {
          node = entry.first;
          break;
        }
      }
    }
  }

 private:
  // Boxes grow by a relative 1e-12 so the slab test never rejects a hit that the exact
  // primitive test accepts on the box boundary (flat triangles in axis planes, grazing rays).
  static void pad(Node& node) {
    for (int k = 0; k < 3; ++k) {
      const double e = 1e-12 * (std::abs(node.lo[k]) + std::abs(node.hi[k]) + (node.hi[k] - node.lo[k]));
      node.lo[k] -= e;
      node.hi[k] += e;
    }
  }

  std::vector<Node> nodes_;
  std::vector<int> order_;  // leaf slot → primitive id
};

}  // namespace detail

// Tree over the faces of a triangle mesh. V: #V by 3, F: #F by 3 (indices assumed valid, checked by
// validate_mesh upstream). Copies the triangle corners in leaf order, so V and F may be dropped.
class TriangleTree {
 public:
  TriangleTree() = default;
  TriangleTree(const Eigen::MatrixXd& V, const Eigen::MatrixXi& F) {
    const int n = static_cast<int>(F.rows());
    std::vector<std::array<double, 3>> lo(n), hi(n), centroid(n);
    double extent = 0.0;
    for (int f = 0; f < n; ++f)
      for (int k = 0; k < 3; ++k) {
        const double x0 = V(F(f, 0), k), x1 = V(F(f, 1), k), x2 = V(F(f, 2), k);
        lo[f][k] = std::min({x0, x1, x2});
        hi[f][k] = std::max({x0, x1, x2});
        centroid[f][k] = (x0 + x1 + x2) / 3.0;
        extent = std::max({extent, std::abs(x0), std::abs(x1), std::abs(x2)});
      }
    bvh_.build(lo, hi, centroid);
    corners_.resize(n);
    for (int slot = 0; slot < n; ++slot) {
      const int f = bvh_.order()[slot];
      for (int c = 0; c < 3; ++c) corners_[slot][c] = V.row(F(f, c)).transpose();
    }
    // Hits closer than this along the ray (in length units) are one surface crossing; see all_hits.
    merge_distance_ = 1e-10 * std::max(extent, 1e-300);
  }

  int num_faces() const { return static_cast<int>(corners_.size()); }
  bool empty() const { return corners_.empty(); }

  // The point of the surface nearest to p (ties: lowest face id). Empty tree: primitive = -1 and
  // infinite squared_distance.
  ClosestPoint closest_point(const Eigen::Vector3d& p) const {
    ClosestPoint best;
    const auto& order = bvh_.order();
    bvh_.nearest(
        p, [&] { return best.squared_distance; },
        [&](int start, int count) {
          for (int slot = start; slot < start + count; ++slot) {
            const auto& t = corners_[slot];
            Eigen::Vector3d bary;
            const Eigen::Vector3d q = closest_point_on_triangle(p, t[0], t[1], t[2], bary);
            const double d2 = (q - p).squaredNorm();
            const int f = order[slot];
            if (d2 < best.squared_distance || (d2 == best.squared_distance && f < best.primitive)) {
              best.squared_distance = d2;
              best.point = q;
              best.primitive = f;
              best.barycentric = bary;
            }
          }
        });
    return best;
  }

  // Nearest hit with 0 ≤ t ≤ t_max (ties: lowest face id).
  std::optional<RayHit> first_hit(const Eigen::Vector3d& origin, const Eigen::Vector3d& dir,
                                  double t_max = std::numeric_limits<double>::infinity()) const {
    RayHit best{t_max, -1, Eigen::Vector3d::Zero()};
    const auto& order = bvh_.order();
    bvh_.along_ray(
        origin, dir, [&] { return best.t; },
        [&](int start, int count) {
          for (int slot = start; slot < start + count; ++slot) {
            const auto& c = corners_[slot];
            double t, u, v;
            if (!ray_triangle_intersection(origin, dir, c[0], c[1], c[2], t, u, v)) continue;
            const int f = order[slot];
            if (t < best.t || (t == best.t && (best.face < 0 || f < best.face))) best = {t, f, barycentric(u, v)};
          }
        });
    if (best.face < 0) return std::nullopt;
    return best;
  }

  // Every crossing of the surface by the ray (t ≥ 0), sorted by t then face id. A ray through a
  // shared edge or vertex hits each face there (the tests include the boundary, with slack): hits
  // whose t differ by less than 1e-10 of the mesh's coordinate scale and which both lie on their
  // face's boundary are on adjacent faces at one point and are reported once (the first of them in
  // this order).
  std::vector<RayHit> all_hits(const Eigen::Vector3d& origin, const Eigen::Vector3d& dir) const {
    std::vector<RayHit> hits;
    const auto& order = bvh_.order();
    bvh_.along_ray(
        origin, dir, [] { return std::numeric_limits<double>::infinity(); },
        [&](int start, int count) {
          for (int slot = start; slot < start + count; ++slot) {
            const auto& c = corners_[slot];
            double t, u, v;
            if (ray_triangle_intersection(origin, dir, c[0], c[1], c[2], t, u, v))
              hits.push_back({t, order[slot], barycentric(u, v)});
          }
        });
    std::sort(hits.begin(), hits.end(),
              [](const RayHit& x, const RayHit& y) { return x.t < y.t || (x.t == y.t && x.face < y.face); });
    const double dir_norm = dir.norm();
    const double merge_t = dir_norm > 0.0 ? merge_distance_ / dir_norm : 0.0;
    auto on_boundary = [](const RayHit& h) { return h.barycentric.minCoeff() <= 1e-9; };
    std::vector<RayHit> merged;
    for (const RayHit& h : hits) {
      bool duplicate = false;
      if (on_boundary(h))
        for (auto k = merged.rbegin(); k != merged.rend() && h.t - k->t <= merge_t; ++k)
          if (on_boundary(*k)) {
            duplicate = true;
            break;
          }
      if (!duplicate) merged.push_back(h);
    }
    return merged;
  }

 private:
  // Barycentrics from the Möller–Trumbore (u, v), clamped back into the triangle after the slack.
  static Eigen::Vector3d barycentric(double u, double v) {
    Eigen::Vector3d w(std::max(0.0, 1.0 - u - v), std::max(0.0, u), std::max(0.0, v));
    return w / w.sum();
  }

  detail::Bvh bvh_;
  std::vector<std::array<Eigen::Vector3d, 3>> corners_;  // leaf slot → the face's three corners
  double merge_distance_ = 0.0;
};

// Tree over the segments of a polyline P (#P by 3): segment i joins P_i and P_{i+1}; when closed,
// the last segment joins P_{#P-1} and P_0. Zero-length segments are allowed.
class SegmentTree {
 public:
  SegmentTree() = default;
  explicit SegmentTree(const Eigen::MatrixXd& P, bool closed = true) {
    const int np = static_cast<int>(P.rows());
    const int n = np == 0 ? 0 : (closed ? np : np - 1);
    std::vector<std::array<double, 3>> lo(n), hi(n), centroid(n);
    for (int i = 0; i < n; ++i) {
      const int j = (i + 1) % np;
      for (int k = 0; k < 3; ++k) {
        lo[i][k] = std::min(P(i, k), P(j, k));
        hi[i][k] = std::max(P(i, k), P(j, k));
        centroid[i][k] = 0.5 * (P(i, k) + P(j, k));
      }
    }
    bvh_.build(lo, hi, centroid);
    ends_.resize(n);
    for (int slot = 0; slot < n; ++slot) {
      const int i = bvh_.order()[slot];
      ends_[slot][0] = P.row(i).transpose();
      ends_[slot][1] = P.row((i + 1) % np).transpose();
    }
  }

  int num_segments() const { return static_cast<int>(ends_.size()); }
  bool empty() const { return ends_.empty(); }

  // primitive = segment i, point = (1-s)·P_i + s·P_{i+1}, barycentric = (1-s, s, 0); ties: lowest i.
  ClosestPoint closest_point(const Eigen::Vector3d& p) const {
    ClosestPoint best;
    const auto& order = bvh_.order();
    bvh_.nearest(
        p, [&] { return best.squared_distance; },
        [&](int start, int count) {
          for (int slot = start; slot < start + count; ++slot) {
            double s;
            const Eigen::Vector3d q = closest_point_on_segment(p, ends_[slot][0], ends_[slot][1], s);
            const double d2 = (q - p).squaredNorm();
            const int i = order[slot];
            if (d2 < best.squared_distance || (d2 == best.squared_distance && i < best.primitive)) {
              best.squared_distance = d2;
              best.point = q;
              best.primitive = i;
              best.barycentric = Eigen::Vector3d(1.0 - s, s, 0.0);
            }
          }
        });
    return best;
  }

 private:
  detail::Bvh bvh_;
  std::vector<std::array<Eigen::Vector3d, 2>> ends_;  // leaf slot → the segment's two ends
};

}  // namespace icomp
