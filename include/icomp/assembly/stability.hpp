// Whether an assembled chimera stands (issue #35): its centre of mass from the closed solids'
// volume integrals (uniform density, connectors included as they are part of the components), the
// ground contact (the points within a tolerance of the lowest, gravity along the kit's up axis),
// the support polygon (their convex hull) and the margin from the centre of mass's projection to
// the polygon's edge: positive inside (it stands), negative outside (it tips, towards that side).
// Real feet are never level to a tolerance (scanned or sculpted legs end at different heights, so
// one or two feet touch first: the unequal-legs test), so an object not standing upright is let settle as on a table (settle): it
// stands when it comes to rest leaning by at most max_tilt_deg; the margin is then measured on the
// plane it rests on.
#pragma once

#include <Eigen/Core>
#include <Eigen/Geometry>

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <limits>
#include <string>
#include <vector>

#include "icomp/assembly/assemble.hpp"
#include "icomp/assembly/kit.hpp"
#include "icomp/core/convex_hull_2d.hpp"
#include "icomp/core/error.hpp"
#include "icomp/core/mesh.hpp"

namespace icomp {

// Volume and centroid of a closed, outward-oriented triangle mesh (divergence theorem: signed
// tetrahedra from a point of the mesh, which keeps the sums small for meshes far from the origin).
struct SolidProperties {
  double volume = 0;
  Eigen::Vector3d centroid = Eigen::Vector3d::Zero();
};

inline SolidProperties solid_properties(const Eigen::MatrixXd& V, const Eigen::MatrixXi& F) {
  SolidProperties out;
  if (V.rows() == 0 || F.rows() == 0) return out;
  const Eigen::Vector3d o = V.row(0).transpose();
  Eigen::Vector3d moment = Eigen::Vector3d::Zero();
  for (Eigen::Index f = 0; f < F.rows(); ++f) {
    const Eigen::Vector3d a = V.row(F(f, 0)).transpose() - o, b = V.row(F(f, 1)).transpose() - o, c = V.row(F(f, 2)).transpose() - o;
    const double v = a.dot(b.cross(c)) / 6.0;
    out.volume += v;
    moment += v * (a + b + c) / 4.0;
  }
  out.centroid = out.volume != 0 ? Eigen::Vector3d(o + moment / out.volume) : o;
  return out;
}

struct StabilityOptions {
  Eigen::Vector3d up = Eigen::Vector3d::UnitY();     // the kit's up (icomp aligns collections to +Y up, +Z front)
  Eigen::Vector3d front = Eigen::Vector3d::UnitZ();  // names the side it tips to
  double contact_tolerance_mm = 0.5;  // points this close to the lowest touch the ground
  double max_tilt_deg = 10;           // resting on its feet tilted by more than this counts as falling over
};

struct Stability {
  bool stands = false;
  double margin_mm = 0;  // centre of mass projection to the support polygon's edge; < 0 outside
  int contacts = 0;      // vertices touching the ground
  double volume_mm3 = 0;
  Eigen::Vector3d centre_of_mass = Eigen::Vector3d::Zero();
  double tilt_deg = 0;   // how far it leans once it rests (uneven feet), from the upright
  std::vector<Eigen::Vector3d> support_polygon;  // on the ground plane it rests on, counter-clockwise seen from above
  Eigen::Vector3d tips_towards = Eigen::Vector3d::Zero();  // unit, horizontal; zero when it stands
  std::string tips_side;  // "front", "back", "left" or "right" (the kit's), "" when it stands
};

namespace stability_detail {

using Point2 = Eigen::Vector2d;

inline Point2 closest_on_segment(const Point2& p, const Point2& a, const Point2& b) {
  const Point2 d = b - a;
  const double len2 = d.squaredNorm();
  const double t = len2 > 0 ? std::clamp((p - a).dot(d) / len2, 0.0, 1.0) : 0.0;
  return a + t * d;
}

// Put on a table with `up` up, the object rests on its lowest points; while the centre of mass
// projects (along the table's normal) outside their convex hull it rolls over the hull's nearest
// edge or corner, in the object's frame the table plane turning about that pivot until the next
// point touches. It stands when it comes to rest with the table tilted by at most max_tilt from
// the upright (uneven feet make it lean on three of them); it tips when it would roll further.
// Fills `out`'s contact, polygon, margin, tilt and tipping fields.
inline void settle(const std::vector<Eigen::Vector3d>& points, const Eigen::Vector3d& com, const Eigen::Vector3d& up,
                   const Eigen::Vector3d& front, const StabilityOptions& options, Stability& out) {
  Eigen::Vector3d n = up;  // the table's normal in the object's frame
  const double max_cos = std::cos(options.max_tilt_deg * M_PI / 180);
  auto frame = [](const Eigen::Vector3d& normal, const Eigen::Vector3d& towards) {
    Eigen::Vector3d a = towards - towards.dot(normal) * normal;
    if (a.norm() < 1e-9) a = normal.unitOrthogonal();
    a.normalize();
    return std::make_pair(a, Eigen::Vector3d(normal.cross(a)));
  };
  bool first = true;
  for (int round = 0; round < 32; ++round) {
    double low = std::numeric_limits<double>::infinity();
    for (const Eigen::Vector3d& p : points) low = std::min(low, p.dot(n));
    const auto [e1, e2] = frame(n, front);
    std::vector<Point2> contacts;
    for (const Eigen::Vector3d& p : points)
      if (p.dot(n) <= low + options.contact_tolerance_mm) contacts.push_back({p.dot(e1), p.dot(e2)});
    const std::vector<Point2> hull = convex_hull_2d(contacts);
    const Point2 c{com.dot(e1), com.dot(e2)};
    Point2 nearest = hull.empty() ? c : hull[0];
    double distance = (c - nearest).norm();
    bool inside = hull.size() >= 3;
    for (size_t i = 0; i < hull.size(); ++i) {
      const Point2& a = hull[i];
      const Point2& b = hull[(i + 1) % hull.size()];
      const Point2 q = closest_on_segment(c, a, b);
      if ((c - q).norm() < distance) { distance = (c - q).norm(); nearest = q; }
      if (hull.size() >= 3 && cross2(a, b, c) <= 0) inside = false;
    }
    if (first || (inside && distance > 0)) {
      out.contacts = static_cast<int>(contacts.size());
      out.support_polygon.clear();
      for (const Point2& h : hull) out.support_polygon.push_back(h.x() * e1 + h.y() * e2 + low * n);
      out.margin_mm = inside && distance > 0 ? distance : -distance;
      out.tilt_deg = std::acos(std::clamp(n.dot(up), -1.0, 1.0)) * 180 / M_PI;
    }
    if (first && !(inside && distance > 0)) {
      // Which way it starts to roll, in the collection's frame, for the report.
      const Point2 d = (c - nearest).norm() > 0 ? Point2((c - nearest).normalized()) : Point2(1, 0);
      const Eigen::Vector3d left = up.cross(front.normalized());
      out.tips_towards = (d.x() * e1 + d.y() * e2).normalized();
      const double f = out.tips_towards.dot(front.normalized()), l = out.tips_towards.dot(left);
      out.tips_side = std::abs(f) >= std::abs(l) ? (f > 0 ? "front" : "back") : (l > 0 ? "left" : "right");
    }
    first = false;
    if (inside && distance > 0) {  // at rest, and (checked after each roll) within max_tilt of upright
      out.stands = true;
      out.tips_towards.setZero();
      out.tips_side.clear();
      return;
    }
    // Roll over the pivot (the nearest point of the hull) towards the centre of mass: the table
    // plane turns about the axis through the pivot perpendicular to the rolling direction, and
    // the first point it meets is the one of smallest angle atan2(height, distance ahead).
    const Point2 roll2 = (c - nearest).norm() > 0 ? Point2((c - nearest).normalized()) : Point2(1, 0);
    const Eigen::Vector3d roll = (roll2.x() * e1 + roll2.y() * e2).normalized();
    const Eigen::Vector3d pivot = nearest.x() * e1 + nearest.y() * e2 + low * n;
    double best = std::numeric_limits<double>::infinity();
    for (const Eigen::Vector3d& p : points) {
      const double ahead = (p - pivot).dot(roll), above = (p - pivot).dot(n);
      if (ahead > 1e-9) best = std::min(best, std::atan2(std::max(0.0, above), ahead));
    }
    if (!std::isfinite(best) || best <= 1e-12) best = std::isfinite(best) ? 1e-6 : M_PI / 2;
    n = (std::cos(best) * n - std::sin(best) * roll).normalized();
    if (n.dot(up) < max_cos - 1e-12) {
      out.stands = false;  // it rolls beyond the upright's reach: it falls over
      return;
    }
  }
  out.stands = false;
}

}  // namespace stability_detail

// The chimera made of `solids` (each closed, in millimetres) placed by `transforms`; `properties`
// are the solids' own (solid_properties in their coordinates), so a caller judging many placements
// of the same solids computes them once.
inline Expected<Stability> stability(const std::vector<const Mesh*>& solids, const std::vector<SolidProperties>& properties,
                                     const std::vector<Eigen::Matrix4d>& transforms, const StabilityOptions& options = {}) {
  using namespace stability_detail;
  if (solids.size() != transforms.size() || solids.size() != properties.size())
    return make_error(ErrorCode::InvalidArgument, "stability: one transform and one set of properties per solid");
  if (!(options.up.norm() > 0) || !(options.contact_tolerance_mm >= 0) || !(options.max_tilt_deg >= 0 && options.max_tilt_deg < 90))
    return make_error(ErrorCode::InvalidArgument, "stability: up must be a direction, the contact tolerance ≥ 0 and the tilt in [0, 90)");
  const Eigen::Vector3d up = options.up.normalized();
  Eigen::Vector3d front = options.front - options.front.dot(up) * up;
  if (front.norm() < 1e-9) front = up.unitOrthogonal();
  front.normalize();
  Stability out;
  Eigen::Vector3d moment = Eigen::Vector3d::Zero();
  double lowest = std::numeric_limits<double>::infinity();
  Eigen::AlignedBox3d box;
  // Height of every vertex: up · (R v + t) = (Rᵀ up) · v + up · t, without placing the vertices.
  std::vector<Eigen::VectorXd> height(solids.size());
  for (size_t i = 0; i < solids.size(); ++i) {
    const Eigen::Matrix3d R = transforms[i].topLeftCorner<3, 3>();
    const Eigen::Vector3d t = transforms[i].topRightCorner<3, 1>();
    if (!(properties[i].volume > 0))
      return make_error(ErrorCode::InvalidArgument, "stability: '" + solids[i]->name + "' encloses no volume (not a closed, outward-facing solid)");
    out.volume_mm3 += properties[i].volume;
    moment += properties[i].volume * (R * properties[i].centroid + t);
    height[i] = (solids[i]->V * (R.transpose() * up)).array() + up.dot(t);
    if (height[i].size()) lowest = std::min(lowest, height[i].minCoeff());
    if (solids[i]->V.rows()) {
      const Eigen::Vector3d lo = solids[i]->V.colwise().minCoeff().transpose(), hi = solids[i]->V.colwise().maxCoeff().transpose();
      for (int c = 0; c < 8; ++c) box.extend(R * Eigen::AlignedBox3d(lo, hi).corner(static_cast<Eigen::AlignedBox3d::CornerType>(c)) + t);
    }
  }
  if (!(out.volume_mm3 > 0)) return make_error(ErrorCode::InvalidArgument, "stability: nothing to stand");
  out.centre_of_mass = moment / out.volume_mm3;
  // The points that can touch the table while it leans by at most max_tilt: no higher above the
  // lowest than the object is wide times tan(max_tilt) (plus the tolerance).
  const double reach = box.sizes().norm() * std::tan(options.max_tilt_deg * M_PI / 180) + options.contact_tolerance_mm;
  std::vector<Eigen::Vector3d> candidates;
  for (size_t i = 0; i < solids.size(); ++i) {
    const Eigen::Matrix3d R = transforms[i].topLeftCorner<3, 3>();
    const Eigen::Vector3d t = transforms[i].topRightCorner<3, 1>();
    for (Eigen::Index v = 0; v < height[i].size(); ++v)
      if (height[i](v) <= lowest + reach) candidates.push_back(R * solids[i]->V.row(v).transpose() + t);
  }
  settle(candidates, out.centre_of_mass, up, front, options, out);
  return out;
}

inline Expected<Stability> stability(const std::vector<const Mesh*>& solids, const std::vector<Eigen::Matrix4d>& transforms,
                                     const StabilityOptions& options = {}) {
  std::vector<SolidProperties> properties;
  for (const Mesh* m : solids) properties.push_back(solid_properties(m->V, m->F));
  return stability(solids, properties, transforms, options);
}

// The same for a placed pick of a kit (place_components).
inline Expected<Stability> chimera_stability(const Kit& kit, const std::vector<Placement>& placed, const StabilityOptions& options = {}) {
  std::vector<const Mesh*> solids;
  std::vector<Eigen::Matrix4d> transforms;
  for (const Placement& p : placed) {
    const KitComponent& c = kit.components[p.component];
    if (c.geometry.V.rows() == 0) return make_error(ErrorCode::InvalidArgument, "component \"" + c.id + "\" has no geometry loaded");
    solids.push_back(&c.geometry);
    transforms.push_back(p.transform);
  }
  return stability(solids, transforms, options);
}

// The share of a kit's combinations that stand, estimated from `samples` random picks
// (random_pick with seeds seed, seed + 1, …), with the sample size it rests on.
struct StandingShare {
  int samples = 0, standing = 0;
  double share() const { return samples ? double(standing) / samples : 0.0; }
};

inline Expected<StandingShare> standing_share(const Kit& kit, int samples, std::uint64_t seed = 1, const StabilityOptions& options = {}) {
  std::vector<SolidProperties> per_component;
  for (const KitComponent& c : kit.components) per_component.push_back(solid_properties(c.geometry.V, c.geometry.F));
  StandingShare out;
  for (int i = 0; i < samples; ++i) {
    ICOMP_TRY_ASSIGN(const std::vector<Placement> placed, place_components(kit, random_pick(kit, seed + static_cast<std::uint64_t>(i))));
    std::vector<const Mesh*> solids;
    std::vector<SolidProperties> properties;
    std::vector<Eigen::Matrix4d> transforms;
    for (const Placement& p : placed) {
      solids.push_back(&kit.components[p.component].geometry);
      properties.push_back(per_component[p.component]);
      transforms.push_back(p.transform);
    }
    ICOMP_TRY_ASSIGN(const Stability s, stability(solids, properties, transforms, options));
    ++out.samples;
    out.standing += s.stands ? 1 : 0;
  }
  return out;
}

}  // namespace icomp
