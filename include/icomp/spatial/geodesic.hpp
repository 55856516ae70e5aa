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
// gives +inf on components the sources do not reach.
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
      for (int k = vf_start_[v]; k < vf_start_[v + 1]; ++k) {
        const int f = vf_[k];
        for (int c = 0; c < 3; ++c) {
          const int w = F_(f, c);
          if (accepted[w]) continue;
          const int a = F_(f, (c + 1) % 3), b = F_(f, (c + 2) % 3);
          const double la = length_(f, (c + 2) % 3), lb = length_(f, (c + 1) % 3);
          Arrival arrival;
          if (accepted[a] && accepted[b])
            arrival = triangle_update(d[a], radius[a], d[b], radius[b], la, lb, length_(f, c));
          else if (accepted[a]) arrival = {d[a] + la, radius[a] + la};
          else if (accepted[b]) arrival = {d[b] + lb, radius[b] + lb};
          else continue;
          if (arrival.distance < d[w]) {
            d[w] = arrival.distance;
            radius[w] = arrival.radius;
            front.push({arrival.distance, w});
          }
        }
      }
    }
    return Eigen::Map<const Eigen::VectorXd>(d.data(), nv);
  }

  Eigen::MatrixXd V_;
  Eigen::MatrixXi F_;
  Eigen::MatrixXd length_;  // #F by 3: length(f, k) = |edge opposite corner k|
  std::vector<int> vf_start_, vf_;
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
