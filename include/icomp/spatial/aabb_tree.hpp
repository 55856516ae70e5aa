// Axis-aligned bounding-box trees over triangles and polyline segments: closest point (with the
// primitive and its barycentrics) and ray casts (first hit, all hits). Serves the contour
// dissimilarity D of §4 (closest point on the other contour), and in §6 the cap's ray-cast height
// bounds and the connectors' minimum-distance check.
#pragma once

#include <Eigen/Core>
#include <Eigen/Geometry>
#include <algorithm>
#include <array>
#include <cmath>
#include <cstdint>
#include <cstring>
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

// Per-triangle data for repeated closest-point queries: corner a, edges e1 = b − a, e2 = c − a, and
// the dual vectors du, dv (du·e1 = dv·e2 = 1, du·e2 = dv·e1 = 0, both in the plane) that give the
// barycentrics of p's projection onto the plane as two dot products. A zero-area triangle (|e1 × e2|
// below rounding noise) has no plane and is treated as its three edges.
struct TriangleQueryData {
  Eigen::Vector3d a, e1, e2, du, dv;
  bool degenerate = true;
};

inline TriangleQueryData triangle_query_data(const Eigen::Vector3d& a, const Eigen::Vector3d& b,
                                             const Eigen::Vector3d& c) {
  TriangleQueryData t;
  t.a = a;
  t.e1 = b - a;
  t.e2 = c - a;
  const Eigen::Vector3d n = t.e1.cross(t.e2);
  const double nn = n.squaredNorm();
  t.degenerate = !(nn > 1e-24 * t.e1.squaredNorm() * t.e2.squaredNorm());
  t.du = t.degenerate ? Eigen::Vector3d::Zero() : Eigen::Vector3d(t.e2.cross(n) / nn);
  t.dv = t.degenerate ? Eigen::Vector3d::Zero() : Eigen::Vector3d(n.cross(t.e1) / nn);
  return t;
}

// Closest point on a triangle with its barycentrics (weights of a, b, c). When the projection falls
// outside, the closest point lies on an edge whose opposite barycentric is negative (that edge's
// line separates the projection from the triangle), so only those edges are tried.
inline Eigen::Vector3d closest_point_on_triangle(const Eigen::Vector3d& p, const TriangleQueryData& t,
                                                 Eigen::Vector3d& barycentric) {
  const Eigen::Vector3d ap = p - t.a;
  bool beyond_ab = true, beyond_ac = true, beyond_bc = true;
  if (!t.degenerate) {
    const double u = t.du.dot(ap), v = t.dv.dot(ap);  // weights of b and c
    if (u >= 0.0 && v >= 0.0 && u + v <= 1.0) {
      barycentric = Eigen::Vector3d(1.0 - u - v, u, v);
      return t.a + u * t.e1 + v * t.e2;
    }
    beyond_ab = v < 0.0;
    beyond_ac = u < 0.0;
    beyond_bc = u + v > 1.0;
  }
  double best = std::numeric_limits<double>::infinity();
  Eigen::Vector3d best_point = t.a;
  barycentric = Eigen::Vector3d(1.0, 0.0, 0.0);
  auto try_edge = [&](const Eigen::Vector3d& from, const Eigen::Vector3d& edge, int i, int j) {
    const double len2 = edge.squaredNorm();
    const Eigen::Vector3d fp = p - from;
    const double s = len2 > 0.0 ? std::clamp(fp.dot(edge) / len2, 0.0, 1.0) : 0.0;
    const double d2 = (fp - s * edge).squaredNorm();
    if (d2 < best) {
      best = d2;
      best_point = from + s * edge;
      barycentric.setZero();
      barycentric[i] = 1.0 - s;
      barycentric[j] = s;
    }
  };
  if (beyond_ab) try_edge(t.a, t.e1, 0, 1);
  if (beyond_ac) try_edge(t.a, t.e2, 0, 2);
  if (beyond_bc) try_edge(t.a + t.e1, t.e2 - t.e1, 1, 2);
  return best_point;
}

inline Eigen::Vector3d closest_point_on_triangle(const Eigen::Vector3d& p, const Eigen::Vector3d& a,
                                                 const Eigen::Vector3d& b, const Eigen::Vector3d& c,
                                                 Eigen::Vector3d& barycentric) {
  return closest_point_on_triangle(p, triangle_query_data(a, b, c), barycentric);
}

// Möller–Trumbore ray/triangle test for t ≥ 0 against the triangle (a, a + e1, a + e2). Rays
// parallel to the triangle's plane (|det| below 1e-13 of its scale, where t and the barycentrics
// are rounding noise) do not hit it: a crossing of a surface in a face's plane is reported by the
// neighbouring faces. The barycentric tests accept kSlack outside each edge so that a ray through a
// shared edge or vertex cannot slip between the adjacent faces by rounding; all_hits merges the
// resulting duplicates. (u, v) are the weights of a + e1 and a + e2.
inline bool ray_triangle_intersection(const Eigen::Vector3d& origin, const Eigen::Vector3d& dir,
                                      const Eigen::Vector3d& a, const Eigen::Vector3d& e1,
                                      const Eigen::Vector3d& e2, double& t, double& u, double& v) {
  constexpr double kSlack = 1e-12;
  const Eigen::Vector3d pv = dir.cross(e2);
  const double det = e1.dot(pv);
  if (!(std::abs(det) > 1e-13 * std::sqrt(dir.squaredNorm() * e1.squaredNorm() * e2.squaredNorm())))
    return false;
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

// Barycentrics (weights of a, b, c) from the Möller–Trumbore (u, v), clamped back into the
// triangle after the slack.
inline Eigen::Vector3d ray_hit_barycentric(double u, double v) {
  Eigen::Vector3d w(std::max(0.0, 1.0 - u - v), std::max(0.0, u), std::max(0.0, v));
  return w / w.sum();
}

namespace detail {

// Flat 4-wide bounding-volume hierarchy with one primitive per leaf. A node stores the boxes of its
// up to four children side by side in float (rounded outwards), which lets one visit test four
// boxes in one vectorisable loop; the float distances are turned into certain lower bounds (see
// nearest), so pruning never changes a result. A child code ≥ 0 is a node,
// < 0 the leaf slot ~code (primitive order[slot]). Built top-down: a node's range is cut by median
// splits on the longest centroid axis (ties broken by primitive id) into up to four parts, so the
// tree, and every query result, is the same on every platform and standard library. Traversals use
// an explicit stack: no recursion.
class Bvh {
 public:
  static constexpr int kWidth = 4;
  // Aligned to cache lines (116 bytes padded to 128, two lines): a node never spans three lines.
  // bench_spatial, closest points near the surface: 2.5 % more a second.
  struct alignas(64) Node {
    float lo[3][kWidth], hi[3][kWidth];  // [axis][child]
    int32_t child[kWidth];
    int32_t count;
  };
  // A split leaves at most 3/4 of a part on either side and a node splits at least once, so the
  // depth is at most log_{4/3}(2^31) < 75; a visit pushes at most three entries (the nearest
  // child goes on without the stack), and nearest pushes none for leaves.
  static constexpr int kMaxStack = 3 * 75 + 1;

  // lo, hi: the primitives' boxes; centroid: their centres.
  void build(const std::vector<std::array<double, 3>>& lo, const std::vector<std::array<double, 3>>& hi,
             const std::vector<std::array<double, 3>>& centroid) {
    const int n = static_cast<int>(lo.size());
    nodes_.clear();
    order_.resize(n);
    for (int i = 0; i < n; ++i) order_[i] = i;
    root_ = kNone;
    extent_ = 0.0;
    if (n == 0) return;
    nodes_.reserve(n / 2 + 1);
    auto bounds = [&](int begin, int end, float* box_lo, float* box_hi, int stride) {
      for (int k = 0; k < 3; ++k) {
        double l = std::numeric_limits<double>::infinity(), h = -l;
        for (int i = begin; i < end; ++i) {
          l = std::min(l, lo[order_[i]][k]);
          h = std::max(h, hi[order_[i]][k]);
        }
        store_bounds(l, h, box_lo[k * stride], box_hi[k * stride]);
      }
    };
    // Binary split of order[begin, end): the binned surface-area heuristic over the three axes,
    // restricted to cuts leaving at least a quarter on each side (so the depth stays below
    // log_{4/3} #primitives and the traversal stack bounded); the median of the longest centroid
    // axis when no bin boundary qualifies.
    std::vector<int> scratch;
    auto split = [&](int begin, int end) {
      constexpr int kBins = 16;
      const int count = end - begin;
      double clo[3], chi[3];
      for (int k = 0; k < 3; ++k) {
        clo[k] = std::numeric_limits<double>::infinity();
        chi[k] = -clo[k];
        for (int i = begin; i < end; ++i) {
          clo[k] = std::min(clo[k], centroid[order_[i]][k]);
          chi[k] = std::max(chi[k], centroid[order_[i]][k]);
        }
      }
      auto bin_of = [&](int prim, int k) {
        const int b = static_cast<int>((centroid[prim][k] - clo[k]) / (chi[k] - clo[k]) * kBins);
        return std::clamp(b, 0, kBins - 1);
      };
      double best_cost = std::numeric_limits<double>::infinity();
      int best_axis = -1, best_bin = -1;
      for (int k = 0; k < 3; ++k) {
        if (!(chi[k] > clo[k])) continue;
        int bin_count[kBins] = {};
        double bin_lo[kBins][3], bin_hi[kBins][3];
        for (int b = 0; b < kBins; ++b)
          for (int j = 0; j < 3; ++j) {
            bin_lo[b][j] = std::numeric_limits<double>::infinity();
            bin_hi[b][j] = -bin_lo[b][j];
          }
        for (int i = begin; i < end; ++i) {
          const int prim = order_[i], b = bin_of(prim, k);
          ++bin_count[b];
          for (int j = 0; j < 3; ++j) {
            bin_lo[b][j] = std::min(bin_lo[b][j], lo[prim][j]);
            bin_hi[b][j] = std::max(bin_hi[b][j], hi[prim][j]);
          }
        }
        auto area = [](const double* l, const double* h) {
          const double x = h[0] - l[0], y = h[1] - l[1], z = h[2] - l[2];
          return x * y + y * z + z * x;
        };
        // Right-side areas for cuts after bin b (b = 0 .. kBins-2).
        double right_area[kBins];
        double rlo[3], rhi[3];
        for (int j = 0; j < 3; ++j) rlo[j] = std::numeric_limits<double>::infinity(), rhi[j] = -rlo[j];
        for (int b = kBins - 1; b > 0; --b) {
          for (int j = 0; j < 3; ++j) rlo[j] = std::min(rlo[j], bin_lo[b][j]), rhi[j] = std::max(rhi[j], bin_hi[b][j]);
          right_area[b - 1] = area(rlo, rhi);
        }
        double llo[3], lhi[3];
        for (int j = 0; j < 3; ++j) llo[j] = std::numeric_limits<double>::infinity(), lhi[j] = -llo[j];
        int left = 0;
        for (int b = 0; b + 1 < kBins; ++b) {
          left += bin_count[b];
          for (int j = 0; j < 3; ++j) llo[j] = std::min(llo[j], bin_lo[b][j]), lhi[j] = std::max(lhi[j], bin_hi[b][j]);
          if (4 * left < count || 4 * (count - left) < count) continue;
          const double cost = area(llo, lhi) * left + right_area[b] * (count - left);
          if (cost < best_cost) best_cost = cost, best_axis = k, best_bin = b;
        }
      }
      if (best_axis >= 0) {
        scratch.clear();
        int mid = begin;
        for (int i = begin; i < end; ++i) {
          if (bin_of(order_[i], best_axis) <= best_bin) order_[mid++] = order_[i];
          else scratch.push_back(order_[i]);
        }
        std::copy(scratch.begin(), scratch.end(), order_.begin() + mid);
        return mid;
      }
      int axis = 0;
      for (int k = 1; k < 3; ++k)
        if (chi[k] - clo[k] > chi[axis] - clo[axis]) axis = k;
      const int mid = begin + count / 2;
      std::nth_element(order_.begin() + begin, order_.begin() + mid, order_.begin() + end, [&](int x, int y) {
        return centroid[x][axis] < centroid[y][axis] || (centroid[x][axis] == centroid[y][axis] && x < y);
      });
      return mid;
    };
    bounds(0, n, root_lo_, root_hi_, 1);
    struct Task {
      int begin, end, parent, slot;
    };
    std::vector<Task> stack{{0, n, -1, 0}};
    while (!stack.empty()) {
      const Task task = stack.back();
      stack.pop_back();
      const int code = task.end - task.begin == 1 ? ~task.begin : static_cast<int>(nodes_.size());
      if (task.parent < 0) root_ = code;
      else nodes_[task.parent].child[task.slot] = code;
      if (code < 0) continue;
      // Cut the largest part until there are four parts or only single primitives.
      std::array<std::pair<int, int>, kWidth> parts;
      int count = 1;
      parts[0] = {task.begin, task.end};
      while (count < kWidth) {
        int largest = 0;
        for (int i = 1; i < count; ++i)
          if (parts[i].second - parts[i].first > parts[largest].second - parts[largest].first) largest = i;
        const auto [begin, end] = parts[largest];
        if (end - begin < 2) break;
        const int mid = split(begin, end);
        for (int i = count; i > largest + 1; --i) parts[i] = parts[i - 1];
        parts[largest] = {begin, mid};
        parts[largest + 1] = {mid, end};
        ++count;
      }
      Node node;
      node.count = count;
      for (int i = 0; i < kWidth; ++i) {
        node.child[i] = kNone;
        for (int k = 0; k < 3; ++k) node.lo[k][i] = node.hi[k][i] = 0.0f;
      }
      for (int i = 0; i < count; ++i) bounds(parts[i].first, parts[i].second, &node.lo[0][i], &node.hi[0][i], kWidth);
      nodes_.push_back(node);
      for (int i = count - 1; i >= 0; --i) stack.push_back({parts[i].first, parts[i].second, code, i});
    }
  }

  const std::vector<int>& order() const { return order_; }

  // The same hierarchy over the primitives' new boxes (lo, hi, by primitive id, as many as built
  // with): every box grown to hold what it holds now, rounded outwards as build does. A refitted
  // tree may prune less than a rebuilt one, never wrongly, so every query answers the same. It costs
  // about a sixth of a build (FourLeg's 383, 27k faces: 5.9 against 36 ms), which is mostly the
  // split search.
  void refit(const std::vector<std::array<double, 3>>& lo, const std::vector<std::array<double, 3>>& hi) {
    extent_ = 0.0;
    auto leaf_box = [&](int prim, float* box_lo, float* box_hi, int stride) {
      for (int k = 0; k < 3; ++k) store_bounds(lo[prim][k], hi[prim][k], box_lo[k * stride], box_hi[k * stride]);
    };
    if (root_ == kNone) return;
    if (root_ < 0) return leaf_box(order_[~root_], root_lo_, root_hi_, 1);
    // A node's children come after it (build pushes a node before splitting its parts), so from the
    // last node back every child's box is known when its parent is refitted.
    std::vector<std::array<float, 6>> whole(nodes_.size());  // per node: the union of its children's boxes
    for (size_t n = nodes_.size(); n-- > 0;) {
      Node& node = nodes_[n];
      std::array<float, 6>& w = whole[n];
      for (int k = 0; k < 3; ++k) w[k] = std::numeric_limits<float>::infinity(), w[3 + k] = -w[k];
      for (int i = 0; i < node.count; ++i) {
        const int code = node.child[i];
        if (code < 0) {
          leaf_box(order_[~code], &node.lo[0][i], &node.hi[0][i], kWidth);
        } else {
          for (int k = 0; k < 3; ++k) node.lo[k][i] = whole[code][k], node.hi[k][i] = whole[code][3 + k];
        }
        for (int k = 0; k < 3; ++k) w[k] = std::min(w[k], node.lo[k][i]), w[3 + k] = std::max(w[3 + k], node.hi[k][i]);
      }
    }
    for (int k = 0; k < 3; ++k) root_lo_[k] = whole[root_][k], root_hi_[k] = whole[root_][3 + k];
  }

  // The tree of the primitives turned half a turn about x, (x, y, z) → (x, −y, −z): the y and z
  // extents of every box change sign and swap ends, exactly (floats negate without rounding).
  void turn_half_about_x() {
    for (Node& node : nodes_)
      for (int k = 1; k < 3; ++k)
        for (int i = 0; i < kWidth; ++i) {
          const float lo = node.lo[k][i];
          node.lo[k][i] = -node.hi[k][i];
          node.hi[k][i] = -lo;
        }
    for (int k = 1; k < 3; ++k) {
      const float lo = root_lo_[k];
      root_lo_[k] = -root_hi_[k];
      root_hi_[k] = -lo;
    }
  }

  // Visits leaves nearest-first while their box is within `bound()` (a squared distance) of p;
  // leaf(slot) tests primitive order[slot] and may lower the bound. Boxes at exactly the bound are
  // visited so that ties can be broken by primitive id.
  template <class Bound, class Leaf>
  void nearest(const Eigen::Vector3d& p, Bound&& bound, Leaf&& leaf) const {
    if (root_ == kNone) return;
    // Per axis the float distance is off by at most 2^-23 (|p| + extent) (rounding p, then the
    // subtraction), so shrinking it by twice that gives a lower bound; the float sums and squares
    // are at most 6·2^-24 too large, which the final factor 1 − 2^-20 absorbs. Beyond 1e18 the
    // squares could overflow float: such queries take the double path.
    const double scale = p.cwiseAbs().maxCoeff() + extent_;
    const bool in_float_range = scale < 1e18;
    float pf[3];
    for (int k = 0; k < 3; ++k) pf[k] = static_cast<float>(p[k]);
    const float slack = static_cast<float>(0x1p-22 * scale);
    Entry stack[kMaxStack];
    int top = 0;
    double d2 = 0.0;
    for (int k = 0; k < 3; ++k) {
      const double e = std::max(std::max(double(root_lo_[k]) - p[k], p[k] - double(root_hi_[k])), 0.0);
      d2 += e * e;
    }
    // The entry being visited: the nearest child of the last node goes on directly, not through the
    // stack (bench_spatial, closest points near the surface: 9-13 % more a second; rays 12 %).
    Entry current{d2, root_};
    while (true) {
      const bool within = !(current.key > bound());
      if (within && current.code < 0) leaf(~current.code);
      if (within && current.code >= 0) {
        const Node& node = nodes_[current.code];
        double box[kWidth] = {0.0, 0.0, 0.0, 0.0};
        if (in_float_range) {
          float sum[kWidth];
          float_box_distances(node, pf, slack, sum);
          for (int i = 0; i < kWidth; ++i) box[i] = double(sum[i]) * (1.0 - 0x1p-20);
        } else {
          for (int k = 0; k < 3; ++k)
            for (int i = 0; i < kWidth; ++i) {
              const double e = std::max(std::max(double(node.lo[k][i]) - p[k], p[k] - double(node.hi[k][i])), 0.0);
              box[i] += e * e;
            }
        }
        // One pass over the children: a leaf is tested at once instead of through the stack, a node
        // within the bound is fetched ahead and pushed, the nearest node held back to be visited next.
        // bench_spatial, closest points near the surface: leaves at once 5 %, then the one pass 5 %
        // and the fetch 5 % more a second.
        Entry nearest_node{0.0, kNone};
        for (int i = 0; i < node.count; ++i) {
          const double key = box[i];
          if (!(key <= bound())) continue;
          const int child = node.child[i];
          if (child < 0) {
            leaf(~child);
            continue;
          }
          prefetch(&nodes_[child]);
          hold_nearer(nearest_node, {key, child}, stack, top);
        }
        if (nearest_node.code != kNone) {
          current = nearest_node;
          continue;
        }
      }
      if (top == 0) return;
      current = stack[--top];
    }
  }

  // Visits, front to back, every leaf whose box the ray (t ≥ 0) enters at or before `bound()`.
  template <class Bound, class Leaf>
  void along_ray(const Eigen::Vector3d& origin, const Eigen::Vector3d& dir, Bound&& bound, Leaf&& leaf) const {
    if (root_ == kNone) return;
    bool flat[3];  // the ray does not move along this axis: its slab parameters would be 0·∞
    Eigen::Vector3d inv_dir;
    for (int k = 0; k < 3; ++k) {
      flat[k] = dir[k] == 0.0;
      inv_dir[k] = flat[k] ? 0.0 : 1.0 / dir[k];
    }
    // Entry parameter of the ray into a box within [0, t_max], or NaN when it misses (a NaN key is
    // never pushed, even when the bound is +inf).
    auto enter = [&](const float* lo, const float* hi, int stride, double t_max) {
      double t0 = 0.0, t1 = t_max;
      for (int k = 0; k < 3; ++k) {
        const double l = lo[k * stride], h = hi[k * stride];
        if (flat[k]) {
          if (origin[k] < l || origin[k] > h) return std::numeric_limits<double>::quiet_NaN();
          continue;
        }
        double a = (l - origin[k]) * inv_dir[k], b = (h - origin[k]) * inv_dir[k];
        if (a > b) std::swap(a, b);
        t0 = std::max(t0, a);
        t1 = std::min(t1, b);
      }
      return t0 <= t1 ? t0 : std::numeric_limits<double>::quiet_NaN();
    };
    Entry stack[kMaxStack];
    int top = 0;
    const double t_root = enter(root_lo_, root_hi_, 1, bound());
    if (!(t_root <= bound())) return;
    Entry current{t_root, root_};  // visited next: as in nearest, not through the stack
    while (true) {
      const bool within = !(current.key > bound());
      if (within && current.code < 0) leaf(~current.code);
      if (within && current.code >= 0) {
        const Node& node = nodes_[current.code];
        const double b = bound();
        double box[kWidth];
        for (int i = 0; i < kWidth; ++i)
          box[i] = i < node.count ? enter(&node.lo[0][i], &node.hi[0][i], kWidth, b) : std::numeric_limits<double>::quiet_NaN();
        const Entry next = push_all_but_nearest(node, box, b, stack, top);
        if (next.code != kNone) {
          current = next;
          continue;
        }
      }
      if (top == 0) return;
      current = stack[--top];
    }
  }

  // Visits every unordered pair of distinct leaves whose boxes overlap (closed boxes), as
  // visit(slot_a, slot_b), in no particular order; with `region_lo`/`region_hi`, only pairs of which
  // at least one box meets the region. One descent of the tree against itself: a self-intersection
  // test costs about the overlapping pairs, where a query per primitive starts at the root each time.
  template <class Visit>
  void overlapping_leaf_pairs(Visit&& visit, const float* region_lo = nullptr, const float* region_hi = nullptr) const {
    if (root_ == kNone || root_ < 0) return;
    struct Box {
      float lo[3], hi[3];
    };
    auto child_box = [&](const Node& node, int i) {
      Box b;
      for (int k = 0; k < 3; ++k) b.lo[k] = node.lo[k][i], b.hi[k] = node.hi[k][i];
      return b;
    };
    auto overlap = [](const float* alo, const float* ahi, const float* blo, const float* bhi) {
      for (int k = 0; k < 3; ++k)
        if (alo[k] > bhi[k] || blo[k] > ahi[k]) return false;
      return true;
    };
    auto in_region = [&](const Box& b) { return !region_lo || overlap(b.lo, b.hi, region_lo, region_hi); };
    auto size = [](const Box& b) { return (b.hi[0] - b.lo[0]) + (b.hi[1] - b.lo[1]) + (b.hi[2] - b.lo[2]); };
    struct Pair {
      int a, b;  // a == b: the pairs within one node
      Box box_a, box_b;
    };
    Box root_box;
    for (int k = 0; k < 3; ++k) root_box.lo[k] = root_lo_[k], root_box.hi[k] = root_hi_[k];
    if (!in_region(root_box)) return;
    std::vector<Pair> stack{{root_, root_, root_box, root_box}};
    while (!stack.empty()) {
      const Pair pair = stack.back();
      stack.pop_back();
      if (pair.a == pair.b) {
        const Node& node = nodes_[pair.a];
        for (int i = 0; i < node.count; ++i) {
          const Box bi = child_box(node, i);
          const bool ri = in_region(bi);
          if (ri && node.child[i] >= 0) stack.push_back({node.child[i], node.child[i], bi, bi});
          for (int j = i + 1; j < node.count; ++j) {
            const Box bj = child_box(node, j);
            if ((ri || in_region(bj)) && overlap(bi.lo, bi.hi, bj.lo, bj.hi))
              stack.push_back({node.child[i], node.child[j], bi, bj});
          }
        }
        continue;
      }
      if (pair.a < 0 && pair.b < 0) {
        visit(~pair.a, ~pair.b);
        continue;
      }
      // Open the inner node (the larger, when both are): its children against the other box.
      const bool open_a = pair.a >= 0 && (pair.b < 0 || size(pair.box_a) >= size(pair.box_b));
      const int inner = open_a ? pair.a : pair.b, other = open_a ? pair.b : pair.a;
      const Box& other_box = open_a ? pair.box_b : pair.box_a;
      const bool other_in = in_region(other_box);
      const Node& node = nodes_[inner];
      for (int i = 0; i < node.count; ++i) {
        const Box bi = child_box(node, i);
        if ((other_in || in_region(bi)) && overlap(bi.lo, bi.hi, other_box.lo, other_box.hi))
          stack.push_back({node.child[i], other, bi, other_box});
      }
    }
  }

 private:
  static constexpr int kNone = std::numeric_limits<int32_t>::max();
  struct Entry {  // a stack entry: a child's key (squared distance or ray entry) and its code
    double key;
    int code;
  };

  // Per child, Σ_k max(max(lo_k − p_k, p_k − hi_k) − slack, 0)² in float: the box test of nearest.
#if defined(__GNUC__) || defined(__clang__)
  // The four children as the lanes of one vector (GCC and Clang vector extensions): one SSE register
  // natively, where g++ leaves the plain loops below scalar (measured: a third of a closest-point
  // query's time); WebAssembly without SIMD lowers it to the same scalar operations. Lane by lane
  // the same float operations in the same order as the plain loops, so results are bit-identical.
  using Lanes = float __attribute__((vector_size(4 * sizeof(float))));
  static void float_box_distances(const Node& node, const float* pf, float slack, float* sum_out) {
    const Lanes zero = {0.0f, 0.0f, 0.0f, 0.0f}, shrink = {slack, slack, slack, slack};
    Lanes sum = zero;
    for (int k = 0; k < 3; ++k) {
      Lanes lo, hi;
      std::memcpy(&lo, node.lo[k], sizeof lo);
      std::memcpy(&hi, node.hi[k], sizeof hi);
      const Lanes p = {pf[k], pf[k], pf[k], pf[k]};
      const Lanes below = lo - p, above = p - hi;
      Lanes e = below < above ? above : below;  // std::max(below, above)
      e -= shrink;
      e = e < zero ? zero : e;                  // std::max(e, 0)
      sum += e * e;
    }
    std::memcpy(sum_out, &sum, sizeof sum);
  }
#else
  static void float_box_distances(const Node& node, const float* pf, float slack, float* sum) {
    for (int i = 0; i < kWidth; ++i) sum[i] = 0.0f;
    for (int k = 0; k < 3; ++k)
      for (int i = 0; i < kWidth; ++i) {
        const float e = std::max(std::max(node.lo[k][i] - pf[k], pf[k] - node.hi[k][i]) - slack, 0.0f);
        sum[i] += e * e;
      }
  }
#endif

  // Pushes the children whose key is within bound but the nearest, which it returns to be visited
  // next (code kNone: none is within bound); the others are pruned again when popped, and fully
  // sorting them costs more than it saves.
  static Entry push_all_but_nearest(const Node& node, const double* key, double bound, Entry* stack, int& top) {
    Entry nearest{0.0, kNone};
    for (int i = 0; i < node.count; ++i)
      if (key[i] <= bound) hold_nearer(nearest, {key[i], node.child[i]}, stack, top);
    return nearest;
  }

  // Keeps the nearer of `held` and `entry` in `held` (the first of equals) and pushes the other; an
  // empty `held` (code kNone) takes `entry`. Over a node's children in order: the nearest is held,
  // the others pushed in their order.
  static void hold_nearer(Entry& held, const Entry& entry, Entry* stack, int& top) {
    if (held.code == kNone) {
      held = entry;
    } else if (entry.key < held.key) {
      stack[top++] = held;
      held = entry;
    } else {
      stack[top++] = entry;
    }
  }

  // Asks for both cache lines of a node that is about to be visited (a hint; nothing elsewhere).
  static void prefetch(const Node* node) {
#if defined(__GNUC__) || defined(__clang__)
    __builtin_prefetch(node);
    __builtin_prefetch(reinterpret_cast<const char*>(node) + 64);
#endif
  }

  // One axis of a box, [l, h], as floats: grown by a relative 1e-12 before the outward rounding
  // (the ray test's slack may put a hit that far outside a face's exact box); extent_ follows it.
  void store_bounds(double l, double h, float& box_lo, float& box_hi) {
    const double pad = 1e-12 * (std::abs(l) + std::abs(h) + (h - l));
    box_lo = round_down(l - pad);
    box_hi = round_up(h + pad);
    extent_ = std::max({extent_, std::abs(double(box_lo)), std::abs(double(box_hi))});
  }

  static float round_down(double x) {
    const float f = static_cast<float>(x);
    return static_cast<double>(f) <= x ? f : std::nextafter(f, -std::numeric_limits<float>::infinity());
  }
  static float round_up(double x) {
    const float f = static_cast<float>(x);
    return static_cast<double>(f) >= x ? f : std::nextafter(f, std::numeric_limits<float>::infinity());
  }

  std::vector<Node> nodes_;
  std::vector<int> order_;  // leaf slot → primitive id
  double extent_ = 0.0;     // largest |coordinate| of any box
  int root_ = kNone;
  float root_lo_[3] = {0, 0, 0}, root_hi_[3] = {0, 0, 0};
};

}  // namespace detail

// Tree over the faces of a triangle mesh. V: #V by 3 (finite), F: #F by 3 (indices assumed valid:
// validate_mesh upstream). Keeps each face's query data (about 130 bytes a face) in leaf order, so V
// and F may be dropped after construction.
class TriangleTree {
 public:
  TriangleTree() = default;
  TriangleTree(const Eigen::MatrixXd& V, const Eigen::MatrixXi& F) {
    std::vector<std::array<double, 3>> lo, hi, centroid;
    face_boxes(V, F, lo, hi, &centroid);
    bvh_.build(lo, hi, centroid);
    set_faces(V, F);
  }

  int num_faces() const { return static_cast<int>(triangles_.size()); }
  bool empty() const { return triangles_.empty(); }

  // The tree of the same faces F (as built with) at new vertex positions V, without a rebuild
  // (Bvh::refit): every query answers as a tree built on V would. Other faces: built anew.
  void refit(const Eigen::MatrixXd& V, const Eigen::MatrixXi& F) {
    if (F.rows() != num_faces()) {
      *this = TriangleTree(V, F);
      return;
    }
    std::vector<std::array<double, 3>> lo, hi;
    face_boxes(V, F, lo, hi, nullptr);
    bvh_.refit(lo, hi);
    set_faces(V, F);
  }

  // Every unordered pair of distinct faces whose (float, outward-rounded) boxes overlap, as
  // visit(f, data_f, g, data_g) with each face's query data; with `region`, only pairs of which one
  // box meets it. No particular order.
  template <class Visit>
  void overlapping_face_pairs(Visit&& visit, const Eigen::AlignedBox3d* region = nullptr) const {
    const auto& order = bvh_.order();
    auto each = [&](int a, int b) { visit(order[a], triangles_[a], order[b], triangles_[b]); };
    if (!region) return bvh_.overlapping_leaf_pairs(each);
    float lo[3], hi[3];
    for (int k = 0; k < 3; ++k) {
      lo[k] = std::nextafter(static_cast<float>(region->min()[k]), -std::numeric_limits<float>::infinity());
      hi[k] = std::nextafter(static_cast<float>(region->max()[k]), std::numeric_limits<float>::infinity());
    }
    bvh_.overlapping_leaf_pairs(each, lo, hi);
  }

  // Turns the tree half a turn about x, (x, y, z) → (x, −y, −z), in place and without a rebuild:
  // the same as TriangleTree of the turned vertices (a proper rotation keeps each face's
  // orientation, and the negations are exact).
  void turn_half_about_x() {
    bvh_.turn_half_about_x();
    for (TriangleQueryData& t : triangles_)
      for (Eigen::Vector3d* v : {&t.a, &t.e1, &t.e2, &t.du, &t.dv}) v->tail<2>() *= -1;
  }

  // The point of the surface nearest to p (ties: lowest face id). Empty tree: primitive = -1 and
  // infinite squared_distance.
  ClosestPoint closest_point(const Eigen::Vector3d& p) const {
    ClosestPoint best;
    const auto& order = bvh_.order();
    bvh_.nearest(
        p, [&] { return best.squared_distance; },
        [&](int slot) {
          Eigen::Vector3d bary;
          const Eigen::Vector3d q = closest_point_on_triangle(p, triangles_[slot], bary);
          const double d2 = (q - p).squaredNorm();
          const int f = order[slot];
          if (d2 < best.squared_distance || (d2 == best.squared_distance && f < best.primitive)) {
            best.squared_distance = d2;
            best.point = q;
            best.primitive = f;
            best.barycentric = bary;
          }
        });
    return best;
  }

  // Whether some point of the surface is closer to p than `distance` (strictly): the same answer
  // as closest_point(p).squared_distance < distance², found without the nearest point — the search
  // starts bounded by distance² and stops at the first face inside it.
  bool any_within(const Eigen::Vector3d& p, double distance) const {
    double bound = distance * distance;
    bool found = false;
    bvh_.nearest(
        p, [&] { return bound; },
        [&](int slot) {
          Eigen::Vector3d bary;
          if ((closest_point_on_triangle(p, triangles_[slot], bary) - p).squaredNorm() < bound) {
            found = true;
            bound = -1.0;  // prunes everything left on the stack
          }
        });
    return found;
  }

  // Nearest hit with 0 ≤ t ≤ t_max (ties: lowest face id).
  std::optional<RayHit> first_hit(const Eigen::Vector3d& origin, const Eigen::Vector3d& dir,
                                  double t_max = std::numeric_limits<double>::infinity()) const {
    RayHit best{t_max, -1, Eigen::Vector3d::Zero()};
    const auto& order = bvh_.order();
    bvh_.along_ray(
        origin, dir, [&] { return best.t; },
        [&](int slot) {
          const TriangleQueryData& tri = triangles_[slot];
          double t, u, v;
          if (!ray_triangle_intersection(origin, dir, tri.a, tri.e1, tri.e2, t, u, v)) return;
          const int f = order[slot];
          if (t < best.t || (t == best.t && (best.face < 0 || f < best.face))) best = {t, f, ray_hit_barycentric(u, v)};
        });
    if (best.face < 0) return std::nullopt;
    return best;
  }

  // Every crossing of the surface by the ray (0 ≤ t ≤ t_max; t_max = 1 for the segment origin →
  // origin + dir), sorted by t then face id. A ray through a
  // shared edge or vertex hits each face there (the tests include the boundary, with slack): hits
  // whose t differ by less than 1e-10 of the mesh's coordinate scale and which both lie on their
  // face's boundary are on adjacent faces at one point and are reported once (the first of them in
  // this order).
  std::vector<RayHit> all_hits(const Eigen::Vector3d& origin, const Eigen::Vector3d& dir,
                               double t_max = std::numeric_limits<double>::infinity()) const {
    std::vector<RayHit> hits;
    const auto& order = bvh_.order();
    bvh_.along_ray(
        origin, dir, [t_max] { return t_max; },
        [&](int slot) {
          const TriangleQueryData& tri = triangles_[slot];
          double t, u, v;
          if (ray_triangle_intersection(origin, dir, tri.a, tri.e1, tri.e2, t, u, v) && t <= t_max)
            hits.push_back({t, order[slot], ray_hit_barycentric(u, v)});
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
  // Per face its box and (when asked) its centroid, by face id.
  static void face_boxes(const Eigen::MatrixXd& V, const Eigen::MatrixXi& F, std::vector<std::array<double, 3>>& lo,
                         std::vector<std::array<double, 3>>& hi, std::vector<std::array<double, 3>>* centroid) {
    const int n = static_cast<int>(F.rows());
    lo.resize(n);
    hi.resize(n);
    if (centroid) centroid->resize(n);
    for (int f = 0; f < n; ++f)
      for (int k = 0; k < 3; ++k) {
        const double x0 = V(F(f, 0), k), x1 = V(F(f, 1), k), x2 = V(F(f, 2), k);
        lo[f][k] = std::min({x0, x1, x2});
        hi[f][k] = std::max({x0, x1, x2});
        if (centroid) (*centroid)[f][k] = (x0 + x1 + x2) / 3.0;
      }
  }
  // Each leaf slot's query data and the ray merge distance, from V and F in the tree's leaf order.
  void set_faces(const Eigen::MatrixXd& V, const Eigen::MatrixXi& F) {
    const int n = static_cast<int>(F.rows());
    triangles_.resize(n);
    double extent = 0.0;
    for (int slot = 0; slot < n; ++slot) {
      const int f = bvh_.order()[slot];
      triangles_[slot] = triangle_query_data(V.row(F(f, 0)).transpose(), V.row(F(f, 1)).transpose(),
                                             V.row(F(f, 2)).transpose());
      for (int c = 0; c < 3; ++c) extent = std::max(extent, V.row(F(f, c)).cwiseAbs().maxCoeff());
    }
    // Hits closer than this along the ray (in length units) are one surface crossing; see all_hits.
    merge_distance_ = 1e-10 * std::max(extent, 1e-300);
  }

  detail::Bvh bvh_;
  std::vector<TriangleQueryData> triangles_;  // leaf slot → the face's query data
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
  // Distances within a relative kTie count as ties: where polyline vertices coincide (a contour
  // through mesh vertices) several segments reach the same point and their distances differ only
  // in the last bits, so without it the winner — and the §4 gradient, which goes to that segment's
  // vertices — depended on the build (native and wasm flows diverged from the first step).
  ClosestPoint closest_point(const Eigen::Vector3d& p) const {
    constexpr double kTie = 1e-13;
    ClosestPoint best;
    const auto& order = bvh_.order();
    bvh_.nearest(
        p, [&] { return best.squared_distance * (1 + 2 * kTie); },
        [&](int slot) {
          double s;
          const Eigen::Vector3d q = closest_point_on_segment(p, ends_[slot][0], ends_[slot][1], s);
          const double d2 = (q - p).squaredNorm();
          const int i = order[slot];
          const double tie = kTie * (d2 + best.squared_distance);
          if (best.primitive < 0 || d2 < best.squared_distance - tie ||
              (d2 <= best.squared_distance + tie && i < best.primitive)) {
            best.squared_distance = d2;
            best.point = q;
            best.primitive = i;
            best.barycentric = Eigen::Vector3d(1.0 - s, s, 0.0);
          }
        });
    return best;
  }

 private:
  detail::Bvh bvh_;
  std::vector<std::array<Eigen::Vector3d, 2>> ends_;  // leaf slot → the segment's two ends
};

}  // namespace icomp
