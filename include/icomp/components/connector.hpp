// Connectors (§6): a male bevelled triangular prism on one side of each border and the matching
// female socket (the prism offset by the fit clearance, with a chamfered mouth) on the other. The
// prism is an isosceles, non-equilateral triangle, so the only rotation about the insertion axis
// mapping it to itself is the identity: a part goes on one way only. Candidate positions are
// sampled over the cap; the most central one keeping min_wall to every component is chosen.
#pragma once

#include <Eigen/Core>
#include <algorithm>
#include <cmath>
#include <numeric>
#include <string>
#include <vector>

#include "icomp/components/rbf_cap.hpp"
#include "icomp/components/triangulate.hpp"
#include "icomp/core/error.hpp"
#include "icomp/spatial/aabb_tree.hpp"

namespace icomp {

// Millimetres. Defaults suit FDM and resin printers.
struct ConnectorOptions {
  double size = 6.0;              // base of the triangle
  double aspect = 1.25;           // triangle height / base; √3/2 (equilateral) is refused: 3 ways on
  double depth = 4.0;             // prism height above the cap
  double bevel = 0.5;             // 45° bevel around the prism's top
  double clearance = 0.15;        // socket wall offset: > 0 slip fit, < 0 press fit (typical 0.1–0.2)
  double mouth_chamfer = 0.4;     // 45° chamfer at the socket's mouth
  double min_wall = 1.2;          // material kept between a connector and every component's surface
  double candidate_spacing = 0.5; // step of the candidate position grid over the cap
};

// A placed connector, in the border's common frame. The male sits on slot_b and points along −z
// (into slot_a); the socket descends from slot_a's cap along −z into slot_a's part.
struct Connector {
  Eigen::Vector2d position = Eigen::Vector2d::Zero();  // the triangle's incentre
  Eigen::Vector2d axis = Eigen::Vector2d::UnitX();     // unit direction incentre → apex
  double inradius = 0;
  std::vector<Eigen::Vector2d> outline;  // male outline, subdivided, relative to the incentre (CCW)
  double z_top = 0;    // plane of the prism's top (the prism spans cap → z_top)
  double z_floor = 0;  // plane of the socket's floor
  double clearance = 0, bevel = 0, mouth_chamfer = 0;

  // The outline offset outward by d (the triangle scaled about its incentre), #R by 2 absolute.
  Eigen::MatrixXd ring(double d) const {
    const double k = (inradius + d) / inradius;
    Eigen::MatrixXd R(static_cast<Eigen::Index>(outline.size()), 2);
    for (size_t i = 0; i < outline.size(); ++i) R.row(i) = (position + k * outline[i]).transpose();
    return R;
  }
  double mouth_offset() const { return clearance + mouth_chamfer; }
  // Where both sides cut the cap: the wider of the prism (offset 0) and the socket's mouth.
  double cap_hole_offset() const { return std::max(0.0, mouth_offset()); }
};

inline Status validate_connector_options(const ConnectorOptions& o, const std::string& border) {
  const std::string who = "border '" + border + "': connector ";
  auto bad = [&](const std::string& what) { return make_error(ErrorCode::InvalidArgument, who + what); };
  if (!(o.size > 0) || !(o.aspect > 0) || !(o.depth > 0) || !(o.min_wall > 0) || !(o.candidate_spacing > 0))
    return bad("size, aspect, depth, min_wall and candidate_spacing must be positive");
  if (!(o.bevel >= 0) || !(o.mouth_chamfer >= 0) || !std::isfinite(o.clearance))
    return bad("bevel and mouth_chamfer must be non-negative and clearance finite");
  if (std::abs(o.aspect - std::sqrt(3.0) / 2) < 0.05)
    return bad("aspect " + std::to_string(o.aspect) + " is (nearly) equilateral: the part would fit three ways");
  const double half = 0.5 * o.size, height = o.aspect * o.size, leg = std::hypot(half, height);
  const double inradius = (o.size * height) / (o.size + 2 * leg);
  if (o.bevel >= 0.5 * inradius)
    return bad("bevel " + std::to_string(o.bevel) + " mm is too large for size " + std::to_string(o.size) +
               " mm (must stay below half the inradius, " + std::to_string(0.5 * inradius) + " mm)");
  if (std::abs(o.clearance) > 0.2 * inradius)
    return bad("clearance " + std::to_string(o.clearance) + " mm is absurd for size " + std::to_string(o.size) +
               " mm (|clearance| must stay below " + std::to_string(0.2 * inradius) + " mm; typical 0.1–0.2)");
  if (o.depth <= o.bevel + o.mouth_chamfer + std::abs(o.clearance))
    return bad("depth " + std::to_string(o.depth) + " mm must exceed bevel + mouth_chamfer + |clearance|");
  return {};
}

// The connector at `position` (incentre) with the apex along `axis`; the outline is subdivided into
// segments no longer than `segment` so the cap's heights follow it.
inline Connector make_connector(const ConnectorOptions& o, const Eigen::Vector2d& position, const Eigen::Vector2d& axis,
                                double segment) {
  Connector c;
  c.position = position;
  c.axis = axis.normalized();
  c.clearance = o.clearance;
  c.bevel = o.bevel;
  c.mouth_chamfer = o.mouth_chamfer;
  const Eigen::Vector2d side(-c.axis.y(), c.axis.x());
  const double half = 0.5 * o.size, height = o.aspect * o.size, leg = std::hypot(half, height);
  c.inradius = (o.size * height) / (o.size + 2 * leg);
  // Base on the line at distance inradius behind the incentre; apex ahead.
  const Eigen::Vector2d apex = (height - c.inradius) * c.axis, left = -c.inradius * c.axis + half * side,
                        right = -c.inradius * c.axis - half * side;
  const Eigen::Vector2d corners[3] = {apex, left, right};  // counter-clockwise
  const double grow = (c.inradius + std::max(0.0, o.clearance) + o.mouth_chamfer) / c.inradius;
  for (int e = 0; e < 3; ++e) {
    const Eigen::Vector2d a = corners[e], b = corners[(e + 1) % 3];
    const int n = std::max(1, static_cast<int>(std::ceil(grow * (b - a).norm() / segment)));
    for (int i = 0; i < n; ++i) c.outline.push_back(a + (b - a) * (static_cast<double>(i) / n));
  }
  return c;
}

// Sets z_top / z_floor from the cap: the prism rises depth beyond the cap's lowest point under the
// socket mouth, the floor lies |clearance| beyond the prism's top.
inline void set_connector_depths(Connector& c, const RbfCap& cap, const ConnectorOptions& o) {
  double lowest = INFINITY;
  for (const double k : {1.0, 0.5, 0.0}) {
    const Eigen::MatrixXd R = c.ring(k * (c.inradius + c.mouth_offset()) - c.inradius);
    for (Eigen::Index i = 0; i < R.rows(); ++i) lowest = std::min(lowest, cap.height(R(i, 0), R(i, 1)));
  }
  c.z_top = lowest - o.depth;
  c.z_floor = c.z_top - std::abs(o.clearance);
}

struct ConnectorSearch {
  Connector connector;
  int candidates = 0;       // positions tried in the cap
  int rejected_2d = 0;      // mouth not inside the cap with min_wall to the loop
  int rejected_3d = 0;      // too close to a component's surface, for the first of these reasons:
  int rejected_socket_wall = 0;   // a socket wall within min_wall of a female (slot_a) part's surface
  int rejected_socket_floor = 0;  // the socket floor within min_wall of a female part's surface
  int rejected_male_base = 0;     // a male (slot_b) part thinner than min_wall under the prism's base
  int rejected_prism = 0;         // the prism within min_wall of a male part's surface (it would poke out)
};

// Chooses the most central valid position (closest to the loop's area centroid) for the border.
// loop2d: #L by 2 common loop; female / male: the components of slot_a / slot_b in the common frame.
inline Expected<ConnectorSearch> place_connector(const Eigen::MatrixXd& loop2d, const RbfCap& cap,
                                                 const std::vector<const TriangleTree*>& female,
                                                 const std::vector<const TriangleTree*>& male,
                                                 const ConnectorOptions& o, double segment, const std::string& border) {
  ICOMP_TRY(validate_connector_options(o, border));
  const std::string who = "border '" + border + "'";
  std::vector<int> idx(loop2d.rows());
  std::iota(idx.begin(), idx.end(), 0);
  // Apex along the loop's principal axis (sign fixed by +x, then +y), so the key is reproducible.
  const Eigen::Vector2d mean = loop2d.colwise().mean().transpose();
  const Eigen::MatrixXd centred = loop2d.rowwise() - mean.transpose();
  Eigen::Matrix2d cov = centred.transpose() * centred;
  const double angle = 0.5 * std::atan2(2 * cov(0, 1), cov(0, 0) - cov(1, 1));
  Eigen::Vector2d axis(std::cos(angle), std::sin(angle));
  if (axis.x() < -1e-12 || (std::abs(axis.x()) <= 1e-12 && axis.y() < 0)) axis = -axis;

  const Eigen::Vector2d centroid = planar::area_centroid(loop2d, idx);
  std::vector<Eigen::Vector2d> candidates;
  const Eigen::Vector2d lo = loop2d.colwise().minCoeff().transpose(), hi = loop2d.colwise().maxCoeff().transpose();
  const int nx = static_cast<int>(std::ceil((hi.x() - lo.x()) / o.candidate_spacing)),
            ny = static_cast<int>(std::ceil((hi.y() - lo.y()) / o.candidate_spacing));
  if (static_cast<double>(nx) * ny > 4e6)
    return make_error(ErrorCode::InvalidArgument, who + ": candidate_spacing is too fine for the cap's size");
  for (int j = -ny; j <= ny; ++j)
    for (int i = -nx; i <= nx; ++i) {
      const Eigen::Vector2d p = centroid + o.candidate_spacing * Eigen::Vector2d(i, j);
      if (planar::inside_polygon(p, loop2d, idx)) candidates.push_back(p);
    }
  std::stable_sort(candidates.begin(), candidates.end(), [&](const Eigen::Vector2d& a, const Eigen::Vector2d& b) {
    return (a - centroid).squaredNorm() < (b - centroid).squaredNorm();
  });

  ConnectorSearch search;
  double best_room = 0;  // largest inscribed distance seen, for the error message
  for (const Eigen::Vector2d& p : candidates) {
    ++search.candidates;
    Connector c = make_connector(o, p, axis, segment);
    best_room = std::max(best_room, planar::distance_to_polygon(p, loop2d, idx));
    // 2D: the socket mouth inside the cap, min_wall from its rim.
    const Eigen::MatrixXd mouth = c.ring(c.mouth_offset());
    bool fits = true;
    for (Eigen::Index i = 0; i < mouth.rows() && fits; ++i) {
      const Eigen::Vector2d q = mouth.row(i).transpose();
      fits = planar::inside_polygon(q, loop2d, idx) && planar::distance_to_polygon(q, loop2d, idx) >= o.min_wall;
    }
    std::vector<int> midx(mouth.rows());
    std::iota(midx.begin(), midx.end(), 0);
    for (Eigen::Index i = 0; i < loop2d.rows() && fits; ++i) {
      const Eigen::Vector2d q = loop2d.row(i).transpose();
      fits = !planar::inside_polygon(q, mouth, midx) && planar::distance_to_polygon(q, mouth, midx) >= o.min_wall;
    }
    if (!fits) {
      ++search.rejected_2d;
      continue;
    }
    set_connector_depths(c, cap, o);
    // 3D: socket walls and floor inside every female part with min_wall of material around them;
    // the prism away from every male part, which has min_wall of material under its base.
    auto far_from = [&](const std::vector<const TriangleTree*>& trees, const Eigen::Vector3d& q) {
      for (const TriangleTree* t : trees)
        if (t->any_within(q, o.min_wall)) return false;
      return true;
    };
    auto depth_ok = [&](const std::vector<const TriangleTree*>& trees, const Eigen::Vector3d& q, const Eigen::Vector3d& d,
                        double need) {
      for (const TriangleTree* t : trees) {
        const auto hit = t->first_hit(q, d, need);
        if (hit && hit->t < need) return false;
      }
      return true;
    };
    const Eigen::MatrixXd socket = c.ring(c.clearance), base = c.ring(0), top = c.ring(-c.bevel);
    bool wall = true, floor = true, under = true, prism = true;
    for (Eigen::Index i = 0; i < socket.rows() && wall && floor && under && prism; ++i) {
      const double hm = cap.height(mouth(i, 0), mouth(i, 1));
      const double hs = cap.height(socket(i, 0), socket(i, 1));
      const double zs = hm - c.mouth_chamfer;
      for (int l = 0; l <= 3 && wall; ++l) {
        const double z = zs + (c.z_floor - zs) * l / 3.0;
        wall = far_from(female, Eigen::Vector3d(socket(i, 0), socket(i, 1), z));
      }
      floor = far_from(female, Eigen::Vector3d(0.5 * (socket(i, 0) + c.position.x()), 0.5 * (socket(i, 1) + c.position.y()), c.z_floor)) &&
              depth_ok(female, Eigen::Vector3d(socket(i, 0), socket(i, 1), hs), -Eigen::Vector3d::UnitZ(),
                       hs - c.z_floor + o.min_wall);
      const double hb = cap.height(base(i, 0), base(i, 1));
      under = depth_ok(male, Eigen::Vector3d(base(i, 0), base(i, 1), hb), Eigen::Vector3d::UnitZ(), o.min_wall);
      prism = far_from(male, Eigen::Vector3d(base(i, 0), base(i, 1), c.z_top + c.bevel)) &&
              far_from(male, Eigen::Vector3d(top(i, 0), top(i, 1), c.z_top));
    }
    const double hc = cap.height(c.position.x(), c.position.y());
    floor = floor && far_from(female, Eigen::Vector3d(c.position.x(), c.position.y(), c.z_floor)) &&
            depth_ok(female, Eigen::Vector3d(c.position.x(), c.position.y(), hc), -Eigen::Vector3d::UnitZ(),
                     hc - c.z_floor + o.min_wall);
    under = under && depth_ok(male, Eigen::Vector3d(c.position.x(), c.position.y(), hc), Eigen::Vector3d::UnitZ(), o.min_wall);
    if (!(wall && floor && under && prism)) {
      ++search.rejected_3d;
      search.rejected_socket_wall += !wall;
      search.rejected_socket_floor += wall && !floor;
      search.rejected_male_base += wall && floor && !under;
      search.rejected_prism += wall && floor && under && !prism;
      continue;
    }
    search.connector = c;
    return search;
  }
  if (search.rejected_3d == 0)
    return make_error(ErrorCode::InvalidArgument,
                      who + ": the connector (size " + std::to_string(o.size) + " mm, socket mouth plus min_wall " +
                          std::to_string(o.min_wall) + " mm) is larger than the cap (at most " +
                          std::to_string(best_room) + " mm from its centre to its rim); use a smaller connector");
  return make_error(ErrorCode::Collection,
                    who + ": no valid connector position: " + std::to_string(search.rejected_3d) + " of " +
                        std::to_string(search.candidates) + " candidate positions fit the cap but leave less than min_wall " +
                        std::to_string(o.min_wall) + " mm of material to a component's surface (socket wall " +
                        std::to_string(search.rejected_socket_wall) + ", socket floor " +
                        std::to_string(search.rejected_socket_floor) + ", under the prism " +
                        std::to_string(search.rejected_male_base) + ", prism " + std::to_string(search.rejected_prism) +
                        "; connector size " + std::to_string(o.size) + " mm, depth " + std::to_string(o.depth) + " mm)");
}

}  // namespace icomp
