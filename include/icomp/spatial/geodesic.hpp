// Geodesic distance on a triangle mesh from source vertices or from points on edges (a contour
// lying on the surface); grows the intermediate zones of §4 (the faces within geodesic distance d
// of the original border).
//
// Method: fast marching (Kimmel & Sethian 1998) with an unfolding update: the triangle (w, a, b) is
// laid flat and the front through its accepted corners a, b is taken as a circle around a virtual
// source S; w gets its distance from S when the straight segment S→w crosses ab, otherwise the
// better of the two edge paths (Dijkstra). Each vertex carries the radius of its front (its distance
// from S), so a point source gives circles (exact on a flat mesh) and a contour gives straight fronts
// (S "at infinity"): assuming circles around a contour would underestimate by ~3%. Chosen over the
// heat method (Crane et al. 2013; one factorisation reused per query) because it needs no
// factorisation (a query is O(#V log #V): ~5 ms at 10k vertices), is exactly 0 on the sources and
// most accurate right at the border the §4 zones grow from (the heat method smooths there), and
// gives +inf on components the sources do not reach. Obtuse corners are split by unfolding
// (Kimmel & Sethian; see build_updates): without it, flat meshes of 136–175° triangles came out
// 21–400% too long, with it within 0.02% on average (max 1.4%).
// Measured against the analytic distance on a 10k-vertex icosphere (tests/test_spatial.cpp): mean
// relative error 0.10–0.15% from a vertex (max 0.74%), 0.12–0.25% from a latitude circle of edge
// points (max 2.1%, at the pole where the fronts focus); ≤ 0.25% mean on a UV sphere and on a
// jittered icosphere.
#pragma once

#include <Eigen/Core>
#include <algorithm>
#include <cmath>
#include <functional>
#include <iterator>
#include <limits>
#include <numeric>
#include <queue>
#include <string>
#include <utility>
#include <vector>

#include "icomp/core/error.hpp"
#include "icomp/core/topology.hpp"

namespace icomp {

struct EdgePoint {
  int a, b;
  double t;  // the point (1-t)·V_a + t·V_b, t ∈ [0, 1]
};

// Precomputed mesh data (vertex→face incidence, edge lengths) reused by every query.
class GeodesicSolver {
 public:
  // V: #V by 3, F: #F by 3. Fails when the shapes, coordinates or indices are invalid.
  static Expected<GeodesicSolver> build(const Eigen::MatrixXd& V, const Eigen::MatrixXi& F) {
    if (V.rows() > 0 && V.cols() != 3)
      return make_error(ErrorCode::InvalidArgument, "geodesic: V must be #V by 3");
    if (F.rows() > 0 && F.cols() != 3)
      return make_error(ErrorCode::InvalidArgument, "geodesic: F must be #F by 3");
    if (!V.allFinite())
      return make_error(ErrorCode::InvalidArgument, "geodesic: V has a non-finite coordinate");
    for (Eigen::Index f = 0; f < F.rows(); ++f)
      for (int c = 0; c < 3; ++c)
        if (F(f, c) < 0 || F(f, c) >= V.rows())
          return make_error(ErrorCode::InvalidArgument, "geodesic: face " + std::to_string(f) +
                                                            " references vertex " + std::to_string(F(f, c)) +
                                                            " of " + std::to_string(V.rows()));
    GeodesicSolver s;
    s.V_ = V;
    s.F_ = F;
    const Topology topology = build_topology(F, static_cast<int>(V.rows()));
    s.vf_start_ = topology.vf_start;
    s.vf_ = topology.vf;
    if (V.rows() > 0) s.planar_radius_ = 1e4 * std::max((V.colwise().maxCoeff() - V.colwise().minCoeff()).norm(), 1e-300);
    s.length_.resize(F.rows(), 3);
    for (Eigen::Index f = 0; f < F.rows(); ++f)
      for (int k = 0; k < 3; ++k)
        s.length_(f, k) = (V.row(F(f, (k + 1) % 3)) - V.row(F(f, (k + 2) % 3))).norm();
    s.build_updates(topology);
    return s;
  }

  int num_vertices() const { return static_cast<int>(V_.rows()); }

  // #V distances from the nearest source vertex; +inf where no source is reachable.
  Expected<Eigen::VectorXd> from_vertices(const std::vector<int>& sources) const {
    if (sources.empty()) return make_error(ErrorCode::InvalidArgument, "geodesic: no source vertex");
    std::vector<double> d(V_.rows(), kInfinity);
    for (size_t i = 0; i < sources.size(); ++i) {
      if (sources[i] < 0 || sources[i] >= V_.rows())
        return make_error(ErrorCode::InvalidArgument, "geodesic: source " + std::to_string(i) + " is vertex " +
                                                          std::to_string(sources[i]) + " of " +
                                                          std::to_string(V_.rows()));
      d[sources[i]] = 0.0;
    }
    return march(std::move(d), std::vector<double>(V_.rows(), 0.0));
  }

  // #V distances from a polyline of points on mesh edges. Each point is a source, and so is the
  // straight segment joining consecutive points that lie on edges of a common face (a contour
  // crossing a face leaves a point on two of its edges); `closed` also joins the last point to the
  // first. The vertices of the faces holding a point or segment start at their Euclidean distance to
  // it (exact: a face is flat), then the front marches on.
  Expected<Eigen::VectorXd> from_edge_points(const std::vector<EdgePoint>& sources, bool closed = true) const {
    if (sources.empty()) return make_error(ErrorCode::InvalidArgument, "geodesic: no source edge point");
    const int n = static_cast<int>(sources.size());
    std::vector<Eigen::Vector3d> point(n);
    std::vector<std::vector<int>> faces(n);  // faces holding each point, ascending
    for (int i = 0; i < n; ++i) {
      const EdgePoint& e = sources[i];
      const std::string who = "geodesic: edge point " + std::to_string(i);
      if (e.a < 0 || e.a >= V_.rows() || e.b < 0 || e.b >= V_.rows())
        return make_error(ErrorCode::InvalidArgument, who + " references a vertex outside 0.." +
                                                          std::to_string(V_.rows() - 1));
      if (!(e.t >= 0.0 && e.t <= 1.0))
        return make_error(ErrorCode::InvalidArgument, who + " has t outside [0, 1]");
      point[i] = (1.0 - e.t) * V_.row(e.a).transpose() + e.t * V_.row(e.b).transpose();
      const int at_vertex = e.t == 0.0 ? e.a : (e.t == 1.0 ? e.b : -1);
      const int v = at_vertex >= 0 ? at_vertex : e.a;
      for (int k = vf_start_[v]; k < vf_start_[v + 1]; ++k) {
        const int f = vf_[k];
        if (at_vertex >= 0 || F_(f, 0) == e.b || F_(f, 1) == e.b || F_(f, 2) == e.b) faces[i].push_back(f);
      }
      if (faces[i].empty())
        return make_error(ErrorCode::InvalidArgument, who + ": vertices " + std::to_string(e.a) + " and " +
                                                          std::to_string(e.b) + " share no face");
      std::sort(faces[i].begin(), faces[i].end());
    }
    // Next to a segment the front is straight: a virtual source "at infinity", planar_radius_ away
    // (also beyond a segment's ends, where the neighbouring segment's straight front takes over).
    // Next to a point alone (no segment joins it) the front is a circle around it.
    std::vector<double> d(V_.rows(), kInfinity), radius(V_.rows(), 0.0);
    auto seed = [&](int f, const Eigen::Vector3d& p, const Eigen::Vector3d& q, bool straight) {
      const Eigen::Vector3d pq = q - p;
      const double len2 = pq.squaredNorm();
      for (int c = 0; c < 3; ++c) {
        const Eigen::Vector3d x = V_.row(F_(f, c)).transpose();
        const double s = len2 > 0.0 ? std::clamp((x - p).dot(pq) / len2, 0.0, 1.0) : 0.0;
        const double dist = (p + s * pq - x).norm();
        if (dist < d[F_(f, c)]) {
          d[F_(f, c)] = dist;
          radius[F_(f, c)] = straight ? planar_radius_ : dist;
        }
      }
    };
    const int segments = closed && n > 2 ? n : n - 1;
    std::vector<int> shared;
    for (int i = 0; i < segments; ++i) {
      const int j = (i + 1) % n;
      shared.clear();
      std::set_intersection(faces[i].begin(), faces[i].end(), faces[j].begin(), faces[j].end(),
                            std::back_inserter(shared));
      for (int f : shared) seed(f, point[i], point[j], true);
    }
    for (int i = 0; i < n; ++i)
      for (int f : faces[i]) seed(f, point[i], point[i], false);
    return march(std::move(d), std::move(radius));
  }

 private:
  static constexpr double kInfinity = std::numeric_limits<double>::infinity();

  // The front reaching w across the triangle (w, a, b): a circle around a virtual source S, at
  // distance r_x from the accepted corners x ∈ {a, b}, whose values are d_x = offset + r_x. Unfolds
  // the triangle with a = (0,0), b = (c,0) (c = |ab|), w above the axis (la = |wa|, lb = |wb|) and S
  // below it; w gets offset + |w − S| when the segment S→w crosses ab, else the better edge path.
  struct Arrival {
    double distance, radius;
  };
  static Arrival triangle_update(double da, double ra, double db, double rb, double la, double lb, double c) {
    const Arrival edge_path = da + la <= db + lb ? Arrival{da + la, ra + la} : Arrival{db + lb, rb + lb};
    if (!(c > 0.0)) return edge_path;
    // One offset for both corners: their fronts may come from different seeds.
    const double offset = 0.5 * ((da - ra) + (db - rb));
    const double sa = da - offset, sb = db - offset;
    if (!(sa >= 0.0 && sb >= 0.0)) return edge_path;
    const double wx = ((la - lb) * (la + lb) + c * c) / (2.0 * c);
    const double wy2 = (la - wx) * (la + wx);
    const double sx = ((sa - sb) * (sa + sb) + c * c) / (2.0 * c);
    const double sy2 = (sa - sx) * (sa + sx);
    if (!(wy2 > 0.0) || sy2 < 0.0) return edge_path;
    const double wy = std::sqrt(wy2), sy = -std::sqrt(sy2);
    const double cross_x = sx + (wx - sx) * (-sy) / (wy - sy);
    if (cross_x < 0.0 || cross_x > c) return edge_path;
    const double radius = std::hypot(wx - sx, wy - sy);
    if (offset + radius >= edge_path.distance) return edge_path;
    return {offset + radius, radius};
  }

  // Dijkstra-ordered front propagation from the finite entries of d; radius[v] is the distance
  // from v to the virtual source of its front (see triangle_update).
  Eigen::VectorXd march(std::vector<double> d, std::vector<double> radius) const {
    const int nv = static_cast<int>(V_.rows());
    std::vector<char> accepted(nv, 0);
    using Entry = std::pair<double, int>;
    std::priority_queue<Entry, std::vector<Entry>, std::greater<Entry>> front;
    for (int v = 0; v < nv; ++v)
      if (d[v] < kInfinity) front.push({d[v], v});
    while (!front.empty()) {
      const auto [dv, v] = front.top();
      front.pop();
      if (accepted[v] || dv > d[v]) continue;
      accepted[v] = 1;
      for (int k = trigger_start_[v]; k < trigger_start_[v + 1]; ++k) {
        const Update& u = updates_[trigger_[k]];
        if (accepted[u.w]) continue;
        Arrival arrival;
        if (accepted[u.a] && accepted[u.b])
          arrival = triangle_update(d[u.a], radius[u.a], d[u.b], radius[u.b], u.la, u.lb, u.ab);
        else if (accepted[u.a]) arrival = {d[u.a] + u.la, radius[u.a] + u.la};
        else arrival = {d[u.b] + u.lb, radius[u.b] + u.lb};
        if (arrival.distance < d[u.w]) {
          d[u.w] = arrival.distance;
          radius[u.w] = arrival.radius;
          front.push({arrival.distance, u.w});
        }
      }
    }
    return Eigen::Map<const Eigen::VectorXd>(d.data(), nv);
  }

  // A flat triangle (w, a, b) through which the front reaches w from a and b: |wa| = la, |wb| = lb,
  // |ab| = ab. Every face corner is one; an obtuse corner adds two more (see build_updates).
  struct Update {
    int w, a, b;
    double la, lb, ab;
  };

  // The updates of every face corner, in face then corner order, then the split triangles of the
  // obtuse corners; trigger_ lists, per vertex, the updates it is a or b of (ascending).
  //
  // At an obtuse corner w the front from a and b rarely passes between them (the straight path from
  // the virtual source to w misses edge ab), and the edge paths that remain zigzag: on a sphere of
  // 150° triangles the distances came out 22% too long on average, 53% at worst. Kimmel & Sethian's
  // remedy: unfold the faces beyond ab into w's plane until a vertex x lands in w's acute section
  // (the directions at most 90° from both wa and wb), then also update w through the two acute
  // triangles (w, a, x) and (w, x, b). The unfolded lengths are surface distances while the straight
  // path w→x stays inside the unfolded strip, which the search along the section makes the usual case.
  void build_updates(const Topology& topology) {
    const int nf = static_cast<int>(F_.rows());
    updates_.clear();
    updates_.reserve(3 * static_cast<size_t>(nf));
    for (int f = 0; f < nf; ++f)
      for (int c = 0; c < 3; ++c)
        updates_.push_back({F_(f, c), F_(f, (c + 1) % 3), F_(f, (c + 2) % 3), length_(f, (c + 2) % 3),
                            length_(f, (c + 1) % 3), length_(f, c)});
    for (int f = 0; f < nf; ++f)
      for (int c = 0; c < 3; ++c) split_obtuse_corner(topology, f, c);
    const int nv = static_cast<int>(V_.rows());
    trigger_start_.assign(nv + 1, 0);
    for (const Update& u : updates_) ++trigger_start_[u.a + 1], ++trigger_start_[u.b + 1];
    std::partial_sum(trigger_start_.begin(), trigger_start_.end(), trigger_start_.begin());
    trigger_.resize(trigger_start_[nv]);
    std::vector<int> fill(trigger_start_.begin(), trigger_start_.end() - 1);
    for (size_t i = 0; i < updates_.size(); ++i) {
      trigger_[fill[updates_[i].a]++] = static_cast<int>(i);
      trigger_[fill[updates_[i].b]++] = static_cast<int>(i);
    }
  }

  // Adds the split triangles of corner c of face f when its angle is obtuse and the unfolding finds
  // a vertex in its acute section within kMaxUnfold faces (not across a boundary or non-manifold
  // edge).
  void split_obtuse_corner(const Topology& topology, int f, int c) {
    constexpr int kMaxUnfold = 32;
    const int w = F_(f, c), a = F_(f, (c + 1) % 3), b = F_(f, (c + 2) % 3);
    const double la = length_(f, (c + 2) % 3), lb = length_(f, (c + 1) % 3), ab = length_(f, c);
    if (!(la > 0.0 && lb > 0.0 && ab > 0.0) || !(la * la + lb * lb < ab * ab)) return;
    // w at the origin, a on the +x axis, b above it; the section is the directions φ with
    // θ − 90° ≤ φ ≤ 90° (θ = the angle at w), i.e. d·(b − w) ≥ 0 and d·(a − w) ≥ 0.
    using P2 = Eigen::Vector2d;
    const double bx = (la * la + lb * lb - ab * ab) / (2.0 * la);
    const P2 A(la, 0.0), B(bx, std::sqrt(std::max(lb * lb - bx * bx, 0.0)));
    // The strip edge (p, q) with p on a's side, and the unfolded third vertex r of the face behind it.
    int p = a, q = b, face = f;
    P2 P = A, Q = B, R(0.0, 0.0);
    for (int step = 0; step < kMaxUnfold; ++step) {
      const int e = topology.edge_between(p, q);
      if (e < 0 || topology.edge_face_count[e] != 2) return;
      const int g = topology.opposite_face(e, face);
      if (g < 0) return;
      int k = 0;
      while (k < 3 && (F_(g, k) == p || F_(g, k) == q)) ++k;
      if (k == 3) return;  // g repeats a corner: nothing to unfold
      const int x = F_(g, k);
      if (x == w) return;
      // |px| and |qx| are g's edges opposite q and p.
      double lpx = 0.0, lqx = 0.0;
      for (int j = 0; j < 3; ++j) {
        if (F_(g, j) == q) lpx = length_(g, j);
        if (F_(g, j) == p) lqx = length_(g, j);
      }
      const P2 pq = Q - P;
      const double len = pq.norm();
      if (!(len > 0.0)) return;
      const P2 along = pq / len;
      P2 normal(-along.y(), along.x());
      if (normal.dot(R - P) > 0.0) normal = -normal;  // away from the face behind
      const double t = (lpx * lpx - lqx * lqx + len * len) / (2.0 * len);
      const P2 X = P + t * along + std::sqrt(std::max(lpx * lpx - t * t, 0.0)) * normal;
      const bool past_a = X.dot(B) < 0.0, past_b = X.dot(A) < 0.0;
      if (!past_a && !past_b) {
        const double lx = X.norm();
        if (!(lx > 0.0)) return;
        updates_.push_back({w, a, x, la, lx, (X - A).norm()});
        updates_.push_back({w, x, b, lx, lb, (B - X).norm()});
        return;
      }
      R = past_a ? P : Q;  // the dropped corner of g
      if (past_a) p = x, P = X;
      else q = x, Q = X;
      face = g;
    }
  }

  Eigen::MatrixXd V_;
  Eigen::MatrixXi F_;
  Eigen::MatrixXd length_;  // #F by 3: length(f, k) = |edge opposite corner k|
  std::vector<int> vf_start_, vf_;
  std::vector<Update> updates_;
  std::vector<int> trigger_start_, trigger_;
  // 1e4 mesh diameters: a straight front's curvature is below 1e-4 per diameter, while the
  // cancellation in offset + |w − S| stays near 1e-12 of the diameter.
  double planar_radius_ = 1.0;
};

// One-off geodesic distance from source vertices (builds a GeodesicSolver).
inline Expected<Eigen::VectorXd> geodesic_distance(const Eigen::MatrixXd& V, const Eigen::MatrixXi& F,
                                                   const std::vector<int>& sources) {
  ICOMP_TRY_ASSIGN(const GeodesicSolver solver, GeodesicSolver::build(V, F));
  return solver.from_vertices(sources);
}

}  // namespace icomp
