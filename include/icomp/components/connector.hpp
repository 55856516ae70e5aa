// Connectors (§6), every kind in millimetres, each an outline in the border's common frame:
// - prism: the paper's male bevelled triangular prism on one side and its socket (the prism offset
//   by the fit clearance, with a chamfered mouth) on the other. The triangle is isosceles and not
//   equilateral, so the only rotation about the insertion axis mapping it to itself is the
//   identity: a part goes on one way only;
// - peg: a round peg with a flat (a D, its corners rounded) and a chamfered tip, keyed like the
//   prism (a D maps to itself under no rotation but the identity) in a cap about half the size:
//   a triangle needs a circle twice its inscribed radius;
// - pin: a blind hole in both caps for a separate pin (default 1.75 mm filament), for caps too
//   small for a keyed shape;
// - magnet: a pocket in both caps for a disc magnet, the poles facing the seam recorded per side.
// Candidate positions are sampled over the cap; the most central one keeping min_wall to every
// component is chosen.
#pragma once

#include <Eigen/Core>
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <numeric>
#include <optional>
#include <string>
#include <vector>

#include "icomp/components/rbf_cap.hpp"
#include "icomp/components/triangulate.hpp"
#include "icomp/core/error.hpp"
#include "icomp/spatial/aabb_tree.hpp"

namespace icomp {

enum class ConnectorKind { Prism, Peg, Pin, Magnet };

inline const char* connector_kind_name(ConnectorKind kind) {
  switch (kind) {
    case ConnectorKind::Prism: return "prism";
    case ConnectorKind::Peg: return "peg";
    case ConnectorKind::Pin: return "pin";
    case ConnectorKind::Magnet: return "magnet";
  }
  return "";
}

inline std::optional<ConnectorKind> connector_kind_from_name(const std::string& name) {
  for (ConnectorKind k : {ConnectorKind::Prism, ConnectorKind::Peg, ConnectorKind::Pin, ConnectorKind::Magnet})
    if (name == connector_kind_name(k)) return k;
  return std::nullopt;
}

// A keyed kind is a male on one side in a socket on the other; the others are a hole (a pocket)
// in both caps, holding a separate pin or magnet.
inline bool is_keyed(ConnectorKind kind) { return kind == ConnectorKind::Prism || kind == ConnectorKind::Peg; }

// What a component's side of a border holds, as kit.json's connection role: "male" and "female"
// for a keyed kind; "pin_hole" on both sides for a pin; for a magnet the pole its magnet turns
// towards the seam, north on slot_a's side and south on slot_b's, so any part on one side
// attracts any part on the other.
inline std::string connection_role(ConnectorKind kind, bool slot_b_side) {
  if (is_keyed(kind)) return slot_b_side ? "male" : "female";
  if (kind == ConnectorKind::Pin) return "pin_hole";
  return slot_b_side ? "magnet_south" : "magnet_north";
}

// Millimetres. Defaults suit FDM and resin printers.
struct ConnectorOptions {
  ConnectorKind kind = ConnectorKind::Prism;
  double size = 6.0;              // prism: base of the triangle
  double aspect = 1.25;           // prism: triangle height / base; √3/2 (equilateral) is refused: 3 ways on
  double depth = 4.0;             // prism: height above the cap
  double bevel = 0.5;             // prism and peg: 45° bevel around the top
  double peg_diameter = 4.0;      // peg: the round peg's diameter
  double peg_flat = 0.8;          // peg: how deep the key's flat cuts into the circle
  double peg_depth = 3.0;         // peg: height above the cap
  double pin_diameter = 1.75;     // pin: 1.75 mm filament
  double pin_length = 8.0;        // pin: whole length; each cap holds half of it
  double magnet_diameter = 5.0;   // magnet: disc diameter
  double magnet_thickness = 2.0;  // magnet: disc thickness
  double clearance = 0.15;        // hole wall offset: > 0 slip fit, < 0 press fit (typical 0.1–0.2)
  double mouth_chamfer = 0.4;     // 45° chamfer at a hole's mouth
  double min_wall = 1.2;          // material kept between a connector and every component's surface
  double candidate_spacing = 0.5; // step of the candidate position grid over the cap
  int max_positions = 0;          // positions given the 3D checks, the most central first (0: all); estimates use few
  bool explain = true;            // measure the thinnest wall for the error message (closest-point queries)
};

// The size a kind is named by in reports: the prism's base, the peg's, pin's or magnet's diameter.
inline double connector_size(const ConnectorOptions& o) {
  switch (o.kind) {
    case ConnectorKind::Prism: return o.size;
    case ConnectorKind::Peg: return o.peg_diameter;
    case ConnectorKind::Pin: return o.pin_diameter;
    case ConnectorKind::Magnet: return o.magnet_diameter;
  }
  return 0;
}

// A peg's flat cuts at least this many clearances deep. In its socket (the D offset by c) a peg
// moves by c each way, so turned half a turn its round side meets the socket's flat with an
// overlap of flat − 2c: four clearances leave it 2c, as much as the play it fits with.
constexpr double kPegKeyClearances = 4.0;

// A connector shrunk by f: a keyed one keeps its shape, a pin keeps its diameter (it is stock) and
// gets shorter, a magnet is stock and stays as it is.
inline ConnectorOptions shrunk(ConnectorOptions o, double f) {
  if (o.kind == ConnectorKind::Prism) o.size *= f, o.depth *= f;
  if (o.kind == ConnectorKind::Peg) {
    // The clearance is the printer's and does not shrink: the key (the flat) stays at least
    // kPegKeyClearances clearances deep, so a small peg still goes in one way only.
    o.peg_diameter *= f, o.peg_depth *= f;
    o.peg_flat = std::max(o.peg_flat * f, kPegKeyClearances * std::abs(o.clearance));
  }
  if (o.kind == ConnectorKind::Pin) o.pin_length *= f;  // a shorter pin: its holes reach less deep into thin parts
  if (is_keyed(o.kind)) o.bevel *= f, o.mouth_chamfer *= f;
  return o;
}

// The peg's corners between its circle and its flat are rounded with this radius, so the outline
// is smooth and every offset of it (socket, mouth, bevelled top) is exact.
inline double peg_fillet(const ConnectorOptions& o) { return 0.25 * o.peg_diameter; }

// A placed connector, in the border's common frame. A keyed male sits on slot_b and points along
// −z (into slot_a); its socket descends from slot_a's cap along −z into slot_a's part. A pin's or
// magnet's holes descend from slot_a's cap to z_floor and rise from slot_b's cap to z_top.
struct Connector {
  ConnectorKind kind = ConnectorKind::Prism;
  Eigen::Vector2d position = Eigen::Vector2d::Zero();  // the prism's incentre, the peg's, pin's or magnet's axis
  Eigen::Vector2d axis = Eigen::Vector2d::UnitX();     // unit: incentre → apex; centre → away from the peg's flat
  double inradius = 0;                                 // of the outline about `position`
  double size = 0;                                     // connector_size of the options it was made with
  double length = 0;                                   // the pin's length, the magnet's thickness (0: keyed)
  // The inserted shape's outline (the male, the pin, the magnet), subdivided, relative to
  // `position` (CCW), and per point the direction its offsets move it: ring(d) is the outline
  // offset outward by d, on every side at once.
  std::vector<Eigen::Vector2d> outline, offset_direction;
  double z_top = 0;    // keyed: plane of the male's top (it spans cap → z_top); else slot_b's hole end
  double z_floor = 0;  // plane of slot_a's hole floor
  double clearance = 0, bevel = 0, mouth_chamfer = 0;

  // The outline offset outward by d, #R by 2 absolute.
  Eigen::MatrixXd ring(double d) const {
    Eigen::MatrixXd R(static_cast<Eigen::Index>(outline.size()), 2);
    for (size_t i = 0; i < outline.size(); ++i) R.row(i) = (position + outline[i] + d * offset_direction[i]).transpose();
    return R;
  }
  double mouth_offset() const { return clearance + mouth_chamfer; }
  // Where both sides cut the cap: the wider of the male (offset 0) and the hole's mouth.
  double cap_hole_offset() const { return std::max(0.0, mouth_offset()); }
  // Points covering the area inside the mouth (its ring, halfway in, the centre): where the cap's
  // heights under the connector are read.
  std::vector<Eigen::Vector2d> mouth_area_points() const {
    std::vector<Eigen::Vector2d> points;
    const Eigen::MatrixXd mouth = ring(mouth_offset());
    for (Eigen::Index i = 0; i < mouth.rows(); ++i) {
      const Eigen::Vector2d q = mouth.row(i).transpose();
      points.push_back(q);
      points.push_back(0.5 * (q + position));
    }
    points.push_back(position);
    return points;
  }
};

inline std::string mm_text(double v) {
  char text[32];
  std::snprintf(text, sizeof text, "%.2f mm", v);
  return text;
}

inline Status validate_connector_options(const ConnectorOptions& o, const std::string& border) {
  const std::string who = "border '" + border + "': " + connector_kind_name(o.kind) + " connector ";
  auto bad = [&](const std::string& what) { return make_error(ErrorCode::InvalidArgument, who + what); };
  auto mm = [](double v) { return std::to_string(v) + " mm"; };
  if (!(o.min_wall > 0) || !(o.candidate_spacing > 0)) return bad("min_wall and candidate_spacing must be positive");
  if (!(o.bevel >= 0) || !(o.mouth_chamfer >= 0) || !std::isfinite(o.clearance))
    return bad("bevel and mouth_chamfer must be non-negative and clearance finite");
  switch (o.kind) {
    case ConnectorKind::Prism: {
      if (!(o.size > 0) || !(o.aspect > 0) || !(o.depth > 0)) return bad("size, aspect and depth must be positive");
      if (std::abs(o.aspect - std::sqrt(3.0) / 2) < 0.05)
        return bad("aspect " + std::to_string(o.aspect) + " is (nearly) equilateral: the part would fit three ways");
      const double half = 0.5 * o.size, height = o.aspect * o.size, leg = std::hypot(half, height);
      const double inradius = (o.size * height) / (o.size + 2 * leg);
      if (o.bevel >= 0.5 * inradius)
        return bad("bevel " + mm(o.bevel) + " is too large for size " + mm(o.size) + " (must stay below half the inradius, " +
                   mm(0.5 * inradius) + ")");
      if (std::abs(o.clearance) > 0.2 * inradius)
        return bad("clearance " + mm(o.clearance) + " is absurd for size " + mm(o.size) + " (|clearance| must stay below " +
                   mm(0.2 * inradius) + "; typical 0.1–0.2)");
      if (o.depth <= o.bevel + o.mouth_chamfer + std::abs(o.clearance))
        return bad("depth " + mm(o.depth) + " must exceed bevel + mouth_chamfer + |clearance|");
      return {};
    }
    case ConnectorKind::Peg: {
      const double r = 0.5 * o.peg_diameter;
      if (!(r > 0) || !(o.peg_depth > 0)) return bad("peg_diameter and peg_depth must be positive");
      if (!(o.peg_flat > 0.05 * r) || !(o.peg_flat < 0.8 * r))
        return bad("peg_flat " + mm(o.peg_flat) + " must be between 5% and 80% of the radius " + mm(r) +
                   ": a flat that small would not key, one that large leaves no peg");
      // The fillets keep the offsets exact only while the bevel's inset stays inside them.
      if (o.bevel >= 0.75 * peg_fillet(o))
        return bad("bevel " + mm(o.bevel) + " is too large for peg_diameter " + mm(o.peg_diameter) + " (must stay below " +
                   mm(0.75 * peg_fillet(o)) + ")");
      if (std::abs(o.clearance) > 0.2 * r)
        return bad("clearance " + mm(o.clearance) + " is absurd for peg_diameter " + mm(o.peg_diameter) +
                   " (|clearance| must stay below " + mm(0.2 * r) + ")");
      if (std::abs(o.clearance) * kPegKeyClearances > o.peg_flat * (1 + 1e-9))
        return bad("peg_flat " + mm(o.peg_flat) + " is too shallow a key for clearance " + mm(o.clearance) +
                   " (it must cut at least " + mm(kPegKeyClearances * std::abs(o.clearance)) +
                   " deep, four clearances, or the peg turned half a turn would still go in its socket)");
      if (o.peg_depth <= o.bevel + o.mouth_chamfer + std::abs(o.clearance))
        return bad("peg_depth " + mm(o.peg_depth) + " must exceed bevel + mouth_chamfer + |clearance|");
      return {};
    }
    case ConnectorKind::Pin:
      if (!(o.pin_diameter > 0) || !(o.pin_length > 0)) return bad("pin_diameter and pin_length must be positive");
      if (o.clearance <= -0.5 * o.pin_diameter || std::abs(o.clearance) > 0.25 * o.pin_diameter)
        return bad("clearance " + mm(o.clearance) + " is absurd for pin_diameter " + mm(o.pin_diameter));
      return {};
    case ConnectorKind::Magnet:
      if (!(o.magnet_diameter > 0) || !(o.magnet_thickness > 0)) return bad("magnet_diameter and magnet_thickness must be positive");
      if (o.clearance <= -0.5 * o.magnet_diameter || std::abs(o.clearance) > 0.25 * o.magnet_diameter)
        return bad("clearance " + mm(o.clearance) + " is absurd for magnet_diameter " + mm(o.magnet_diameter));
      return {};
  }
  return {};
}

namespace connector_detail {

// Appends n points of the arc of radius `radius` about `centre` from angle a0 towards a1 (a1 not
// included), in (u, v) coordinates, with their outward normals (as offset directions).
inline void append_arc(std::vector<Eigen::Vector2d>& points, std::vector<Eigen::Vector2d>& normals, const Eigen::Vector2d& centre,
                       double radius, double a0, double a1, int n) {
  for (int i = 0; i < n; ++i) {
    const double a = a0 + (a1 - a0) * i / n;
    const Eigen::Vector2d normal(std::cos(a), std::sin(a));
    points.push_back(centre + radius * normal);
    normals.push_back(normal);
  }
}

inline int pieces(double length, double segment) { return std::max(1, static_cast<int>(std::ceil(length / segment))); }

}  // namespace connector_detail

// The connector at `position` with its key along `axis`; the outline is subdivided into segments
// no longer than `segment` (at the widest ring, the mouth) so the cap's heights follow it.
inline Connector make_connector(const ConnectorOptions& o, const Eigen::Vector2d& position, const Eigen::Vector2d& axis,
                                double segment) {
  using connector_detail::append_arc;
  using connector_detail::pieces;
  Connector c;
  c.kind = o.kind;
  c.position = position;
  c.axis = axis.normalized();
  c.size = connector_size(o);
  c.length = o.kind == ConnectorKind::Pin ? o.pin_length : o.kind == ConnectorKind::Magnet ? o.magnet_thickness : 0.0;
  c.clearance = o.clearance;
  c.bevel = is_keyed(o.kind) ? o.bevel : 0.0;
  c.mouth_chamfer = o.mouth_chamfer;
  const Eigen::Vector2d side(-c.axis.y(), c.axis.x());
  const double grow = std::max(0.0, o.clearance) + o.mouth_chamfer;
  std::vector<Eigen::Vector2d> uv, normal_uv;  // in (axis, side) coordinates
  if (o.kind == ConnectorKind::Prism) {
    const double half = 0.5 * o.size, height = o.aspect * o.size, leg = std::hypot(half, height);
    c.inradius = (o.size * height) / (o.size + 2 * leg);
    // Base on the line at distance inradius behind the incentre; apex ahead. Every edge is at the
    // inradius from the incentre, so scaling about it by (r + d) / r offsets every edge by d.
    const Eigen::Vector2d corners[3] = {{height - c.inradius, 0}, {-c.inradius, half}, {-c.inradius, -half}};  // CCW
    const double k = (c.inradius + grow) / c.inradius;
    for (int e = 0; e < 3; ++e) {
      const Eigen::Vector2d a = corners[e], b = corners[(e + 1) % 3];
      const int n = pieces(k * (b - a).norm(), segment);
      for (int i = 0; i < n; ++i) {
        uv.push_back(a + (b - a) * (static_cast<double>(i) / n));
        normal_uv.push_back(uv.back() / c.inradius);
      }
    }
  } else if (o.kind == ConnectorKind::Peg) {
    // A D: the circle of radius r, the flat at r − peg_flat behind the centre, fillets of radius ρ
    // tangent to both; CCW from the lower fillet's end over the front to the flat.
    const double r = 0.5 * o.peg_diameter, rho = peg_fillet(o), flat_u = -(r - o.peg_flat);
    const double uc = flat_u + rho, vc = std::sqrt(std::max(0.0, (r - rho) * (r - rho) - uc * uc));
    const double phi = std::atan2(vc, uc);  // where the fillets meet the circle
    c.inradius = r - o.peg_flat;
    const double pi = 3.14159265358979323846;
    // At most 15° an arc piece, so the offset rings stay within 0.01 mm of exact on a small peg too.
    auto arc_pieces = [&](double radius, double angle) { return std::max(pieces((radius + grow) * angle, segment), pieces(angle, pi / 12)); };
    append_arc(uv, normal_uv, Eigen::Vector2d::Zero(), r, -phi, phi, arc_pieces(r, 2 * phi));
    append_arc(uv, normal_uv, Eigen::Vector2d(uc, vc), rho, phi, pi, arc_pieces(rho, pi - phi));
    const int nf = pieces(2 * vc, segment);
    for (int i = 0; i < nf; ++i) {
      uv.emplace_back(flat_u, vc - 2 * vc * i / nf);
      normal_uv.emplace_back(-1, 0);
    }
    append_arc(uv, normal_uv, Eigen::Vector2d(uc, -vc), rho, pi, 2 * pi - phi, arc_pieces(rho, pi - phi));
  } else {
    const double r = 0.5 * (o.kind == ConnectorKind::Pin ? o.pin_diameter : o.magnet_diameter);
    c.inradius = r;
    const double pi = 3.14159265358979323846;
    append_arc(uv, normal_uv, Eigen::Vector2d::Zero(), r, 0, 2 * pi, std::max(12, pieces((r + grow) * 2 * pi, segment)));
  }
  for (size_t i = 0; i < uv.size(); ++i) {
    c.outline.push_back(uv[i].x() * c.axis + uv[i].y() * side);
    c.offset_direction.push_back(normal_uv[i].x() * c.axis + normal_uv[i].y() * side);
  }
  return c;
}

// Sets z_top / z_floor from the cap. Keyed: the male rises its depth beyond the cap's lowest point
// under the mouth, the socket floor lies |clearance| beyond its top. Pin: each cap holds half the
// pin and |clearance| more below its lowest (slot_a) or above its highest (slot_b) point; magnet:
// each pocket is the magnet's thickness and |clearance| deep, so the magnet sits below the cap.
inline void set_connector_depths(Connector& c, const RbfCap& cap, const ConnectorOptions& o) {
  double lowest = INFINITY, highest = -INFINITY;
  for (const Eigen::Vector2d& q : c.mouth_area_points()) {
    const double h = cap.height(q.x(), q.y());
    lowest = std::min(lowest, h);
    highest = std::max(highest, h);
  }
  switch (o.kind) {
    case ConnectorKind::Prism:
    case ConnectorKind::Peg:
      c.z_top = lowest - (o.kind == ConnectorKind::Prism ? o.depth : o.peg_depth);
      c.z_floor = c.z_top - std::abs(o.clearance);
      return;
    case ConnectorKind::Pin:
      c.z_floor = lowest - 0.5 * o.pin_length - std::abs(o.clearance);
      c.z_top = highest + 0.5 * o.pin_length + std::abs(o.clearance);
      return;
    case ConnectorKind::Magnet:
      c.z_floor = lowest - o.magnet_thickness - std::abs(o.clearance);
      c.z_top = highest + o.magnet_thickness + std::abs(o.clearance);
      return;
  }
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
// female_names / male_names (optional, one per tree) name the part with the thinnest wall in the
// error message.
inline Expected<ConnectorSearch> place_connector(const Eigen::MatrixXd& loop2d, const RbfCap& cap,
                                                 const std::vector<const TriangleTree*>& female,
                                                 const std::vector<const TriangleTree*>& male,
                                                 const ConnectorOptions& o, double segment, const std::string& border,
                                                 const std::vector<std::string>& female_names = {},
                                                 const std::vector<std::string>& male_names = {}) {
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
  double thinnest_wall = 0;  // over positions the walls failed at, the best of their thinnest walls
  std::string thinnest_at;   // where that position's wall is thinnest: the part and the depth below its cap
  // One shape, moved to each candidate. Its mouth lies between two circles about its centre: the
  // inscribed one (radius inradius + mouth offset) and the one through its farthest point.
  const Connector shape = make_connector(o, Eigen::Vector2d::Zero(), axis, segment);
  const double inner = shape.inradius + shape.mouth_offset();
  double outer = 0;
  for (const Eigen::Vector2d& q : shape.mouth_area_points()) outer = std::max(outer, q.norm());
  for (const Eigen::Vector2d& p : candidates) {
    ++search.candidates;
    Connector c = shape;
    c.position = p;
    const double room = planar::distance_to_polygon(p, loop2d, idx);
    best_room = std::max(best_room, room);
    // 2D: the socket mouth inside the cap, min_wall from its rim. The distance between the mouth's
    // and the loop's outlines is at a vertex of one of them, so the vertex tests below are exact;
    // the circles decide most candidates at once: the inscribed one too close to the rim, or the
    // outer one far enough from it.
    if (room < inner + o.min_wall) {
      ++search.rejected_2d;
      continue;
    }
    const Eigen::MatrixXd mouth = c.ring(c.mouth_offset());
    bool fits = true;
    for (Eigen::Index i = 0; i < mouth.rows() && fits && room < outer + o.min_wall; ++i) {
      const Eigen::Vector2d q = mouth.row(i).transpose();
      fits = planar::inside_polygon(q, loop2d, idx) && planar::distance_to_polygon(q, loop2d, idx) >= o.min_wall;
    }
    std::vector<int> midx(mouth.rows());
    std::iota(midx.begin(), midx.end(), 0);
    for (Eigen::Index i = 0; i < loop2d.rows() && fits && room < outer + o.min_wall; ++i) {
      const Eigen::Vector2d q = loop2d.row(i).transpose();
      fits = !planar::inside_polygon(q, mouth, midx) && planar::distance_to_polygon(q, mouth, midx) >= o.min_wall;
    }
    if (!fits) {
      ++search.rejected_2d;
      continue;
    }
    if (o.max_positions > 0 && search.rejected_3d >= o.max_positions) break;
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
    // A hole from the cap at `mouth_z`, its chamfer, down (sign −1, slot_a) or up (+1, slot_b) to
    // `end`: its walls and its end inside the parts with min_wall of material around them.
    const Eigen::MatrixXd socket = c.ring(c.clearance), base = c.ring(0), top = c.ring(-c.bevel);
    auto hole_walls = [&](const std::vector<const TriangleTree*>& parts, double sign, double end) {
      for (Eigen::Index i = 0; i < socket.rows(); ++i) {
        const double zs = cap.height(mouth(i, 0), mouth(i, 1)) + sign * c.mouth_chamfer;
        for (int l = 0; l <= 3; ++l)
          if (!far_from(parts, Eigen::Vector3d(socket(i, 0), socket(i, 1), zs + (end - zs) * l / 3.0))) return false;
      }
      return true;
    };
    auto hole_end = [&](const std::vector<const TriangleTree*>& parts, double sign, double end) {
      const Eigen::Vector3d d = sign * Eigen::Vector3d::UnitZ();
      for (Eigen::Index i = 0; i <= socket.rows(); ++i) {
        const Eigen::Vector2d q = i < socket.rows() ? Eigen::Vector2d(0.5 * (socket.row(i).transpose() + c.position)) : c.position;
        const Eigen::Vector2d rim = i < socket.rows() ? Eigen::Vector2d(socket.row(i).transpose()) : c.position;
        const double h = cap.height(rim.x(), rim.y());
        if (!far_from(parts, Eigen::Vector3d(q.x(), q.y(), end)) ||
            !depth_ok(parts, Eigen::Vector3d(rim.x(), rim.y(), h), d, std::abs(h - end) + o.min_wall))
          return false;
      }
      return true;
    };
    bool wall = hole_walls(female, -1, c.z_floor), floor = wall && hole_end(female, -1, c.z_floor), under = true, prism = true;
    if (!is_keyed(c.kind)) {
      // The other cap's hole, into slot_b's parts: its walls and end count as the male's checks.
      under = wall && floor && hole_walls(male, +1, c.z_top);
      prism = under && hole_end(male, +1, c.z_top);
    }
    for (Eigen::Index i = 0; is_keyed(c.kind) && i < base.rows() && wall && floor && under && prism; ++i) {
      const double hb = cap.height(base(i, 0), base(i, 1));
      under = depth_ok(male, Eigen::Vector3d(base(i, 0), base(i, 1), hb), Eigen::Vector3d::UnitZ(), o.min_wall);
      prism = far_from(male, Eigen::Vector3d(base(i, 0), base(i, 1), c.z_top + c.bevel)) &&
              far_from(male, Eigen::Vector3d(top(i, 0), top(i, 1), c.z_top));
    }
    const double hc = cap.height(c.position.x(), c.position.y());
    if (is_keyed(c.kind))
      under = under && depth_ok(male, Eigen::Vector3d(c.position.x(), c.position.y(), hc), Eigen::Vector3d::UnitZ(), o.min_wall);
    if (!(wall && floor && under && prism)) {
      // How thin the walls get (for the message): the closest surface to the points checked, and
      // whose surface it is, how deep below the cap.
      struct Wall {
        double d = INFINITY, depth = 0;
        const std::string* part = nullptr;
      };
      auto nearest = [&](const std::vector<const TriangleTree*>& parts, const std::vector<std::string>& names, double sign,
                         double end, const Eigen::MatrixXd& ring) {
        Wall w;
        for (Eigen::Index i = 0; i < ring.rows(); ++i)
          for (int l = 0; l <= 3; ++l) {
            const double h = cap.height(ring(i, 0), ring(i, 1)), zs = h + sign * c.mouth_chamfer;
            const Eigen::Vector3d q(ring(i, 0), ring(i, 1), zs + (end - zs) * l / 3.0);
            for (size_t k = 0; k < parts.size(); ++k) {
              const double d = std::sqrt(parts[k]->closest_point(q).squared_distance);
              if (d < w.d) w = {d, std::abs(q.z() - h), k < names.size() ? &names[k] : nullptr};
            }
          }
        return w;
      };
      // Measured at the most central few only: it is for the message and costs closest-point queries.
      if (o.explain && search.rejected_3d < 3) {
        const Wall a = nearest(female, female_names, -1, c.z_floor, socket);
        const Wall b = is_keyed(c.kind) ? nearest(male, male_names, 0, c.z_top, base) : nearest(male, male_names, +1, c.z_top, socket);
        const Wall& w = a.d <= b.d ? a : b;
        if (w.d >= thinnest_wall) {
          thinnest_wall = w.d;
          thinnest_at = w.part ? " (in " + *w.part + ", " + mm_text(w.depth) + " below its cap)" : "";
        }
      }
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
  const std::string what = std::string(connector_kind_name(o.kind)) + " " + mm_text(connector_size(o));
  if (search.rejected_3d == 0) {
    // The room a centred connector needs: its mouth's farthest point plus min_wall.
    const Connector c = make_connector(o, centroid, axis, segment);
    const Eigen::MatrixXd mouth = c.ring(c.mouth_offset());
    double needed = 0;
    for (Eigen::Index i = 0; i < mouth.rows(); ++i) needed = std::max(needed, (mouth.row(i).transpose() - c.position).norm());
    needed += o.min_wall;
    return make_error(ErrorCode::InvalidArgument, who + ": " + what + " needs " + mm_text(needed) +
                                                      " of room from its centre (its mouth plus min_wall), the cap has at most " +
                                                      mm_text(best_room) + " (short by " + mm_text(needed - best_room) + ")");
  }
  return make_error(ErrorCode::Collection,
                    who + ": " + what + " fits the cap at " + std::to_string(search.rejected_3d) + " of " +
                        std::to_string(search.candidates) + " positions, but its thinnest wall at the most central of them is " +
                        mm_text(thinnest_wall) + thinnest_at + " where min_wall is " + mm_text(o.min_wall) + " (short by " +
                        mm_text(o.min_wall - thinnest_wall) + "; too thin at: hole wall " +
                        std::to_string(search.rejected_socket_wall) + ", hole end " + std::to_string(search.rejected_socket_floor) +
                        (is_keyed(o.kind) ? ", under the male " : ", the other cap's hole wall ") +
                        std::to_string(search.rejected_male_base) + (is_keyed(o.kind) ? ", the male " : ", its end ") +
                        std::to_string(search.rejected_prism) + ")");
}

// Every length of the connector (its shape, clearance, chamfers, min_wall) divided by f: what a
// kit built f times taller asks of the caps it has now. The candidate grid stays as it is.
inline ConnectorOptions lengths_divided(ConnectorOptions o, double f) {
  for (double* v : {&o.size, &o.depth, &o.bevel, &o.peg_diameter, &o.peg_flat, &o.peg_depth, &o.pin_diameter, &o.pin_length,
                    &o.magnet_diameter, &o.magnet_thickness, &o.clearance, &o.mouth_chamfer, &o.min_wall})
    *v /= f;
  return o;
}

// The smallest print height at which the connector `o` fits, estimated on the kit at hand built at
// `print_height_mm`: every length of the kit grows with the print height, so the kit f times taller
// holds the connector iff this one holds it with its lengths divided by f (lengths_divided). The
// cap's fit does not quite scale (its margin is in mm): the figure is an estimate, bisected to
// within `precision` (relative) in [print_height / 16, print_height · 16]. fits(o) tells whether o
// has a valid position. Returns +∞ when it does not fit even 16 times taller.
template <class Fits>
double smallest_fitting_print_height(const ConnectorOptions& o, double print_height_mm, const Fits& fits, double precision = 0.1) {
  // Bracket from the height at hand outwards by doubling (most connectors fit within a factor of
  // two of it), then bisect: factors lo (does not fit, or the floor) and hi (fits).
  double lo = 1, hi = 1;
  if (fits(o)) {
    for (lo = 0.5; lo > 1.0 / 16 && fits(lengths_divided(o, lo)); lo *= 0.5) hi = lo;
    if (lo <= 1.0 / 16) return hi * print_height_mm;
  } else {
    for (hi = 2; !fits(lengths_divided(o, hi)); hi *= 2) {
      lo = hi;
      if (hi >= 16) return INFINITY;
    }
  }
  while (hi / lo > 1 + precision) {
    const double mid = std::sqrt(lo * hi);
    (fits(lengths_divided(o, mid)) ? hi : lo) = mid;
  }
  return hi * print_height_mm;
}

}  // namespace icomp
