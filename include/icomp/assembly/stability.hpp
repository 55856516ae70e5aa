// Whether an assembled chimera stands (issue #35): its centre of mass from the closed solids'
// volume integrals (uniform density, connectors included as they are part of the components), the
// ground contact (the points within a tolerance of the lowest, gravity along the kit's up axis),
// the support polygon (their convex hull) and the margin from the centre of mass's projection to
// the polygon's edge: positive inside (it stands), negative outside (it tips, towards that side).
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
};

struct Stability {
  bool stands = false;
  double margin_mm = 0;  // centre of mass projection to the support polygon's edge; < 0 outside
  int contacts = 0;      // vertices touching the ground
  double volume_mm3 = 0;
  Eigen::Vector3d centre_of_mass = Eigen::Vector3d::Zero();
  std::vector<Eigen::Vector3d> support_polygon;  // on the ground plane, counter-clockwise seen from above
  Eigen::Vector3d tips_towards = Eigen::Vector3d::Zero();  // unit, horizontal; zero when it stands
  std::string tips_side;  // "front", "back", "left" or "right" (the kit's), "" when it stands
};

namespace stability_detail {

using Point2 = Eigen::Vector2d;

inline double cross2(const Point2& o, const Point2& a, const Point2& b) {
  return (a - o).x() * (b - o).y() - (a - o).y() * (b - o).x();
}

// Andrew's monotone chain: the hull counter-clockwise, collinear points dropped.
inline std::vector<Point2> convex_hull(std::vector<Point2> p) {
  std::sort(p.begin(), p.end(), [](const Point2& a, const Point2& b) { return a.x() < b.x() || (a.x() == b.x() && a.y() < b.y()); });
  p.erase(std::unique(p.begin(), p.end()), p.end());
  if (p.size() < 3) return p;
  std::vector<Point2> h(2 * p.size());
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

inline Point2 closest_on_segment(const Point2& p, const Point2& a, const Point2& b) {
  const Point2 d = b - a;
  const double len2 = d.squaredNorm();
  const double t = len2 > 0 ? std::clamp((p - a).dot(d) / len2, 0.0, 1.0) : 0.0;
  return a + t * d;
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
  if (!(options.up.norm() > 0) || !(options.contact_tolerance_mm >= 0))
    return make_error(ErrorCode::InvalidArgument, "stability: up must be a direction and the contact tolerance ≥ 0");
  const Eigen::Vector3d up = options.up.normalized();
  Eigen::Vector3d front = options.front - options.front.dot(up) * up;
  if (front.norm() < 1e-9) front = up.unitOrthogonal();
  front.normalize();
  const Eigen::Vector3d left = up.cross(front);  // +X for +Y up, +Z front
  Stability out;
  Eigen::Vector3d moment = Eigen::Vector3d::Zero();
  double lowest = std::numeric_limits<double>::infinity();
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
  }
  if (!(out.volume_mm3 > 0)) return make_error(ErrorCode::InvalidArgument, "stability: nothing to stand");
  out.centre_of_mass = moment / out.volume_mm3;
  std::vector<Point2> contacts;
  for (size_t i = 0; i < solids.size(); ++i) {
    const Eigen::Matrix3d R = transforms[i].topLeftCorner<3, 3>();
    const Eigen::Vector3d t = transforms[i].topRightCorner<3, 1>();
    for (Eigen::Index v = 0; v < height[i].size(); ++v)
      if (height[i](v) <= lowest + options.contact_tolerance_mm) {
        const Eigen::Vector3d p = R * solids[i]->V.row(v).transpose() + t;
        contacts.push_back({p.dot(front), p.dot(left)});
      }
  }
  out.contacts = static_cast<int>(contacts.size());
  const std::vector<Point2> hull = convex_hull(contacts);
  const Point2 c{out.centre_of_mass.dot(front), out.centre_of_mass.dot(left)};
  for (const Point2& h : hull) out.support_polygon.push_back(h.x() * front + h.y() * left + lowest * up);
  // Distance to the boundary (nearest point on an edge, or the point itself), and whether inside.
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
  out.stands = inside && distance > 0;
  out.margin_mm = out.stands ? distance : -distance;
  if (!out.stands) {
    const Point2 d = (c - nearest).norm() > 0 ? Point2((c - nearest).normalized()) : Point2(1, 0);
    out.tips_towards = (d.x() * front + d.y() * left).normalized();
    out.tips_side = std::abs(d.x()) >= std::abs(d.y()) ? (d.x() > 0 ? "front" : "back") : (d.y() > 0 ? "left" : "right");
  }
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
