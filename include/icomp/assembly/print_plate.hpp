// Print plates: the components of a chimera (or of a whole kit) each turned to print well and
// packed on as many beds as it takes, at least a gap apart (#35). A part is laid on a cap that
// can lie flat — never on a male connector, which is turned up so it prints without support — or,
// where no cap holds it, on the flattest side of its own; then turned about the vertical so its
// footprint's bounding rectangle is smallest, and the rectangles are packed in shelves.
#pragma once

#include <Eigen/Core>
#include <Eigen/Eigenvalues>

#include <algorithm>
#include <cmath>
#include <numeric>
#include <string>
#include <vector>

#include "icomp/assembly/kit.hpp"
#include "icomp/assembly/stability.hpp"
#include "icomp/core/convex_hull_2d.hpp"
#include "icomp/core/error.hpp"
#include "icomp/core/rotation_between.hpp"
#include "icomp/io/threemf.hpp"

namespace icomp {

struct PlateOptions {
  double bed_x_mm = 220, bed_y_mm = 220;
  double gap_mm = 3;                  // between two parts' footprints; half of it to the bed's edge
  double contact_tolerance_mm = 0.3;  // points this close to the bed touch it
  double plate_spacing_mm = 20;       // between the beds laid side by side in the 3MF's build
};

// How a part lies on the bed.
struct PrintPose {
  Eigen::Matrix3d rotation = Eigen::Matrix3d::Identity();  // component coordinates → bed (+Z up), before yaw and offset
  std::string rests_on;       // the border whose cap lies on the bed, "" for a side of its own
  double contact_area_mm2 = 0;  // of the hull of the points touching the bed
  double margin_mm = 0;         // centre of mass inside that hull (< 0: it would topple)
  double footprint_area_mm2 = 0;  // of the hull of the whole part seen from above
  int males_down = 0;           // male connectors pointing at the bed (it would stand on them)
  int males_sideways = 0;       // pointing sideways (printed as overhangs)
  // It stands, touching the bed over at least a fifth of its footprint (a domed cap touches at a
  // point; a torso set on its neck's cap over a sliver of its outline).
  bool lies_flat() const { return margin_mm > 0 && contact_area_mm2 >= 0.2 * footprint_area_mm2; }
};

struct PlatedPart {
  int component = -1;
  int plate = 0;  // 0-based
  Eigen::Matrix4d transform = Eigen::Matrix4d::Identity();  // component coordinates → its plate's (the bed's corner at the origin)
  PrintPose pose;
  Eigen::Vector2d footprint_min = Eigen::Vector2d::Zero(), footprint_max = Eigen::Vector2d::Zero();  // on its plate
};

struct PlateLayout {
  int plates = 0;
  std::vector<PlatedPart> parts;  // in the order the components were given
};

namespace plate_detail {

// The cap's outward normal (from the component into its neighbour) in component coordinates: the
// border frame's +z points from slot_a into slot_b.
inline Eigen::Vector3d outward_normal(const Kit& kit, const KitComponent& c, const KitConnection& connection) {
  Eigen::Vector3d z = connection.frame.topLeftCorner<3, 3>().col(2).normalized();
  for (const KitBorder& b : kit.borders)
    if (b.name == connection.border) return b.slot_a == c.slot ? z : Eigen::Vector3d(-z);
  return z;
}

// cap: the border whose cap faces `down`, with its centre (the border frame's origin), or "".
inline PrintPose evaluate_pose(const Kit& kit, const KitComponent& c, const Eigen::Vector3d& down, const std::string& cap,
                               const Eigen::Vector3d& cap_centre, const Eigen::Vector3d& centroid, const PlateOptions& o) {
  PrintPose pose;
  pose.rotation = rotation_between(down, -Eigen::Vector3d::UnitZ());
  const Eigen::MatrixXd P = c.geometry.V * pose.rotation.transpose();
  const double bottom = P.col(2).minCoeff();
  // A cap turned to face down rests on the bed only if nothing of the part reaches lower.
  if (!cap.empty() && (pose.rotation * cap_centre).z() <= bottom + o.contact_tolerance_mm) pose.rests_on = cap;
  std::vector<Eigen::Vector2d> contacts, all(static_cast<size_t>(P.rows()));
  for (Eigen::Index i = 0; i < P.rows(); ++i) {
    all[static_cast<size_t>(i)] = P.row(i).head<2>().transpose();
    if (P(i, 2) <= bottom + o.contact_tolerance_mm) contacts.emplace_back(P(i, 0), P(i, 1));
  }
  pose.footprint_area_mm2 = polygon_area(convex_hull_2d(all));
  const std::vector<Eigen::Vector2d> hull = convex_hull_2d(contacts);
  pose.contact_area_mm2 = hull.size() >= 3 ? polygon_area(hull) : 0;
  pose.margin_mm = inside_margin(hull, (pose.rotation * centroid).head<2>());
  for (const KitConnection& connection : c.connections) {
    if (connection.role != "male") continue;
    const double z = (pose.rotation * outward_normal(kit, c, connection)).z();
    if (z < -0.5) ++pose.males_down;
    else if (z < 0.5) ++pose.males_sideways;
  }
  return pose;
}

// True when a prints better than b: never on a male connector; then lying flat; then fewer male
// connectors printed sideways (as overhangs); then on a cap (its plane is the flattest face a part
// has); then the larger contact.
inline bool better_pose(const PrintPose& a, const PrintPose& b) {
  if (a.males_down != b.males_down) return a.males_down < b.males_down;
  if (a.lies_flat() != b.lies_flat()) return a.lies_flat();
  if (a.males_sideways != b.males_sideways) return a.males_sideways < b.males_sideways;
  if (a.rests_on.empty() != b.rests_on.empty()) return !a.rests_on.empty();
  return a.contact_area_mm2 > b.contact_area_mm2 * (1 + 1e-9);
}

// The turn about +Z that makes the axis-aligned box of the points smallest: one of the hull's edges
// lies along a side of the smallest enclosing rectangle.
inline Eigen::Matrix3d smallest_box_yaw(const std::vector<Eigen::Vector2d>& points) {
  const std::vector<Eigen::Vector2d> hull = convex_hull_2d(points);
  double best_area = INFINITY, best_angle = 0;
  for (size_t i = 0; i < hull.size(); ++i) {
    const Eigen::Vector2d e = hull[(i + 1) % hull.size()] - hull[i];
    if (e.norm() == 0) continue;
    const double angle = -std::atan2(e.y(), e.x());
    const double cs = std::cos(angle), sn = std::sin(angle);
    Eigen::Vector2d lo = Eigen::Vector2d::Constant(INFINITY), hi = -lo;
    for (const Eigen::Vector2d& p : hull) {
      const Eigen::Vector2d q(cs * p.x() - sn * p.y(), sn * p.x() + cs * p.y());
      lo = lo.cwiseMin(q);
      hi = hi.cwiseMax(q);
    }
    const double area = (hi - lo).prod();
    if (area < best_area * (1 - 1e-9)) {
      best_area = area;
      best_angle = angle;
    }
  }
  Eigen::Matrix3d R = Eigen::Matrix3d::Identity();
  R.topLeftCorner<2, 2>() << std::cos(best_angle), -std::sin(best_angle), std::sin(best_angle), std::cos(best_angle);
  return R;
}

}  // namespace plate_detail

// The way `c` prints best. Candidates: each cap that is not male on the bed, each male connector
// pointing up, and the six directions of the part's principal axes.
inline PrintPose print_pose(const Kit& kit, const KitComponent& c, const PlateOptions& options = {}) {
  using namespace plate_detail;
  const Eigen::Vector3d centroid = solid_properties(c.geometry.V, c.geometry.F).centroid;
  struct Candidate {
    Eigen::Vector3d down;
    std::string cap;
    Eigen::Vector3d cap_centre = Eigen::Vector3d::Zero();
  };
  std::vector<Candidate> candidates;
  for (const KitConnection& connection : c.connections) {
    const Eigen::Vector3d n = outward_normal(kit, c, connection);
    if (connection.role == "male") candidates.push_back({-n, "", Eigen::Vector3d::Zero()});
    else candidates.push_back({n, connection.border, connection.frame.topRightCorner<3, 1>()});
  }
  const Eigen::RowVector3d mean = c.geometry.V.colwise().mean();
  const Eigen::MatrixXd centred = c.geometry.V.rowwise() - mean;
  const Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d> axes(centred.transpose() * centred);
  for (int k = 2; k >= 0; --k)
    for (double sign : {-1.0, 1.0}) candidates.push_back({sign * axes.eigenvectors().col(k), "", Eigen::Vector3d::Zero()});
  PrintPose best;
  bool have = false;
  for (const Candidate& candidate : candidates) {
    const PrintPose pose = evaluate_pose(kit, c, candidate.down, candidate.cap, candidate.cap_centre, centroid, options);
    if (!have || better_pose(pose, best)) best = pose;
    have = true;
  }
  return best;
}

// Every listed component (indices into kit.components; one may repeat) posed and packed: each
// footprint's bounding rectangle grown by half the gap on every side, in shelves filled first fit
// by decreasing height, a rectangle turned a quarter when only then it fits the bed.
inline Expected<PlateLayout> lay_out_plates(const Kit& kit, const std::vector<int>& components, const PlateOptions& o = {}) {
  using namespace plate_detail;
  if (!(o.bed_x_mm > 0) || !(o.bed_y_mm > 0) || !std::isfinite(o.bed_x_mm * o.bed_y_mm) || !(o.gap_mm >= 0) || !std::isfinite(o.gap_mm))
    return make_error(ErrorCode::InvalidArgument, "print plates: the bed must have positive sides and the gap be ≥ 0");
  if (components.empty()) return make_error(ErrorCode::InvalidArgument, "print plates: no components to lay out");
  PlateLayout layout;
  struct Box {
    double w = 0, h = 0;  // with the gap
  };
  std::vector<Box> boxes;
  for (int k : components) {
    if (k < 0 || k >= static_cast<int>(kit.components.size()))
      return make_error(ErrorCode::InvalidArgument, "print plates: no component " + std::to_string(k) + " in the kit");
    const KitComponent& c = kit.components[static_cast<size_t>(k)];
    if (c.geometry.V.rows() < 4 || c.geometry.F.rows() < 4)
      return make_error(ErrorCode::InvalidArgument, "print plates: component " + c.id + " has no geometry");
    PlatedPart part;
    part.component = k;
    part.pose = print_pose(kit, c, o);
    const Eigen::MatrixXd P = c.geometry.V * part.pose.rotation.transpose();
    std::vector<Eigen::Vector2d> xy(static_cast<size_t>(P.rows()));
    for (Eigen::Index i = 0; i < P.rows(); ++i) xy[static_cast<size_t>(i)] = P.row(i).head<2>().transpose();
    const Eigen::Matrix3d yaw = smallest_box_yaw(xy);
    const Eigen::Matrix3d R = yaw * part.pose.rotation;
    const Eigen::MatrixXd Q = c.geometry.V * R.transpose();
    part.transform.topLeftCorner<3, 3>() = R;
    part.transform.block<3, 1>(0, 3) = -Eigen::Vector3d(Q.col(0).minCoeff(), Q.col(1).minCoeff(), Q.col(2).minCoeff());
    const Eigen::Vector2d size(Q.col(0).maxCoeff() - Q.col(0).minCoeff(), Q.col(1).maxCoeff() - Q.col(1).minCoeff());
    part.footprint_max = size;
    boxes.push_back({size.x() + o.gap_mm, size.y() + o.gap_mm});
    layout.parts.push_back(part);
  }
  // A quarter turn about +Z, about the footprint's corner, then moved back onto the first quadrant.
  auto turn_quarter = [](PlatedPart& part, Box& box) {
    Eigen::Matrix4d q = Eigen::Matrix4d::Identity();
    q.topLeftCorner<2, 2>() << 0, -1, 1, 0;
    q(0, 3) = part.footprint_max.y();
    part.transform = q * part.transform;
    part.footprint_max = Eigen::Vector2d(part.footprint_max.y(), part.footprint_max.x());
    std::swap(box.w, box.h);
  };
  for (size_t i = 0; i < boxes.size(); ++i) {
    const bool fits = boxes[i].w <= o.bed_x_mm && boxes[i].h <= o.bed_y_mm;
    const bool fits_turned = boxes[i].h <= o.bed_x_mm && boxes[i].w <= o.bed_y_mm;
    if (!fits && fits_turned) turn_quarter(layout.parts[i], boxes[i]);
    else if (!fits) {
      char buf[160];
      std::snprintf(buf, sizeof buf, " needs %.1f x %.1f mm of bed (with the gap), more than the %.1f x %.1f mm bed", boxes[i].w,
                    boxes[i].h, o.bed_x_mm, o.bed_y_mm);
      return make_error(ErrorCode::InvalidArgument,
                        "print plates: " + kit.components[static_cast<size_t>(layout.parts[i].component)].id + buf);
    }
  }
  std::vector<size_t> order(boxes.size());
  std::iota(order.begin(), order.end(), 0);
  std::stable_sort(order.begin(), order.end(), [&](size_t a, size_t b) { return boxes[a].h > boxes[b].h; });
  struct Shelf {
    int plate;
    double y, height, used;
  };
  std::vector<Shelf> shelves;
  std::vector<double> plate_top;  // the height each plate's shelves take
  for (size_t i : order) {
    const Box& box = boxes[i];
    Shelf* shelf = nullptr;
    for (Shelf& s : shelves)
      if (box.h <= s.height && s.used + box.w <= o.bed_x_mm) {
        shelf = &s;
        break;
      }
    if (!shelf) {
      int plate = -1;
      for (size_t p = 0; p < plate_top.size() && plate < 0; ++p)
        if (plate_top[p] + box.h <= o.bed_y_mm) plate = static_cast<int>(p);
      if (plate < 0) {
        plate = static_cast<int>(plate_top.size());
        plate_top.push_back(0);
      }
      shelves.push_back({plate, plate_top[static_cast<size_t>(plate)], box.h, 0});
      plate_top[static_cast<size_t>(plate)] += box.h;
      shelf = &shelves.back();
    }
    PlatedPart& part = layout.parts[i];
    part.plate = shelf->plate;
    const Eigen::Vector2d corner(shelf->used + o.gap_mm / 2, shelf->y + o.gap_mm / 2);
    part.transform.block<2, 1>(0, 3) += corner;
    part.footprint_min = corner;
    part.footprint_max += corner;
    shelf->used += box.w;
  }
  layout.plates = static_cast<int>(plate_top.size());
  return layout;
}

namespace plate_detail {

inline double segment_distance(const Eigen::Vector2d& p, const Eigen::Vector2d& a, const Eigen::Vector2d& b) {
  const Eigen::Vector2d e = b - a;
  const double t = e.squaredNorm() > 0 ? std::clamp((p - a).dot(e) / e.squaredNorm(), 0.0, 1.0) : 0.0;
  return (a + t * e - p).norm();
}

// The distance between two convex polygons (CCW), 0 where they overlap (no edge normal of either
// separates them).
inline double convex_distance(const std::vector<Eigen::Vector2d>& a, const std::vector<Eigen::Vector2d>& b) {
  auto separated_by_edge_of = [](const std::vector<Eigen::Vector2d>& p, const std::vector<Eigen::Vector2d>& q) {
    for (size_t i = 0; i < p.size(); ++i) {
      const Eigen::Vector2d &s = p[i], &t = p[(i + 1) % p.size()];
      bool all_outside = true;
      for (const Eigen::Vector2d& x : q) all_outside = all_outside && cross2(s, t, x) < 0;
      if (all_outside) return true;
    }
    return false;
  };
  if (!separated_by_edge_of(a, b) && !separated_by_edge_of(b, a)) return 0;
  double d = INFINITY;
  for (size_t i = 0; i < a.size(); ++i)
    for (size_t j = 0; j < b.size(); ++j) {
      d = std::min(d, segment_distance(a[i], b[j], b[(j + 1) % b.size()]));
      d = std::min(d, segment_distance(b[j], a[i], a[(i + 1) % a.size()]));
    }
  return d;
}

}  // namespace plate_detail

// What is wrong with a layout, from the placed parts themselves (not the packer's rectangles):
// a part off its bed or not resting on it, or two parts on one bed whose footprints (the convex
// hulls of their vertices seen from above) come closer than the gap. "" when nothing is.
inline std::string plate_layout_problem(const Kit& kit, const PlateLayout& layout, const PlateOptions& o = {}) {
  using namespace plate_detail;
  const double eps = 1e-6;
  std::vector<std::vector<Eigen::Vector2d>> hulls;
  for (const PlatedPart& part : layout.parts) {
    const KitComponent& c = kit.components[static_cast<size_t>(part.component)];
    const Eigen::MatrixXd P = (c.geometry.V * part.transform.topLeftCorner<3, 3>().transpose()).rowwise() +
                              part.transform.block<3, 1>(0, 3).transpose();
    if (std::abs(P.col(2).minCoeff()) > eps) return c.id + " does not rest on the bed";
    if (P.col(0).minCoeff() < -eps || P.col(1).minCoeff() < -eps || P.col(0).maxCoeff() > o.bed_x_mm + eps ||
        P.col(1).maxCoeff() > o.bed_y_mm + eps)
      return c.id + " lies partly off its bed";
    std::vector<Eigen::Vector2d> xy(static_cast<size_t>(P.rows()));
    for (Eigen::Index i = 0; i < P.rows(); ++i) xy[static_cast<size_t>(i)] = P.row(i).head<2>().transpose();
    hulls.push_back(convex_hull_2d(xy));
  }
  for (size_t i = 0; i < hulls.size(); ++i)
    for (size_t j = i + 1; j < hulls.size(); ++j) {
      if (layout.parts[i].plate != layout.parts[j].plate) continue;
      const double d = convex_distance(hulls[i], hulls[j]);
      if (d < o.gap_mm - eps)
        return kit.components[static_cast<size_t>(layout.parts[i].component)].id + " and " +
               kit.components[static_cast<size_t>(layout.parts[j].component)].id + " lie " + std::to_string(d) +
               " mm apart on plate " + std::to_string(layout.parts[i].plate + 1) + ", under the gap";
    }
  return "";
}

// The plates as one 3MF: an object per part named by its component ("<mesh>/<slot>", in component
// coordinates), a build item per part placing it on its bed; the beds lie side by side along +X,
// plate_spacing_mm apart, and each item's metadata names its plate (icomp:plate, from 1) and what
// it rests on (icomp:rests_on, a border or "surface").
inline Expected<std::string> plates_3mf(const Kit& kit, const PlateLayout& layout, const PlateOptions& o = {}) {
  std::vector<Mesh> objects;
  std::vector<ThreemfItem> items;
  for (const PlatedPart& part : layout.parts) {
    Mesh m = kit.components[static_cast<size_t>(part.component)].geometry;
    m.name = kit.components[static_cast<size_t>(part.component)].id;
    objects.push_back(std::move(m));
    ThreemfItem item;
    item.object = static_cast<int>(objects.size()) - 1;
    item.transform = part.transform;
    item.transform(0, 3) += part.plate * (o.bed_x_mm + o.plate_spacing_mm);
    item.metadata = {{"plate", std::to_string(part.plate + 1)}, {"rests_on", part.pose.rests_on.empty() ? "surface" : part.pose.rests_on}};
    items.push_back(std::move(item));
  }
  return threemf_bytes(objects, items);
}

}  // namespace icomp
