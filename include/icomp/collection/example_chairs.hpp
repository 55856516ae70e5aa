// A second built-in example: armchairs (seat, back, two arms, four legs) whose arms touch both the
// seat and the back, so the slot graph has cycles (arm.left–seat–back, arm.right–seat–back): the
// cyclic connectivity of §7.2. Made like the creatures: capsules and rounded boxes blended and
// meshed by example_creatures.hpp's primitive_union_mesh, each face labelled by its nearest primitive.
#pragma once

#include <Eigen/Core>
#include <cmath>
#include <cstdint>
#include <string>
#include <vector>

#include "icomp/collection/example_creatures.hpp"
#include "icomp/core/error.hpp"
#include "icomp/core/mesh.hpp"

namespace icomp {

// Proportions of one chair, model units, in the creatures' frame: +Y up, +Z front (where one
// sits down), +X the chair's left, feet on y = 0.
struct ChairParams {
  double seat_width = 0.6;       // seat half-size along x
  double seat_depth = 0.44;      // seat half-size along z
  double seat_thickness = 0.13;  // seat half-size along y
  double leg_length = 0.7;       // from the seat's underside to the ground
  double leg_radius = 0.095;     // at the seat; the leg tapers to 80% at the foot
  double back_height = 0.52;     // back half-size along the back's own up
  double back_thickness = 0.115; // back half-size from its front to its rear
  double back_tilt = 0.25;       // radians the back leans backwards from vertical
  double arm_height = 0.4;       // the armrest's axis above the seat's top
  double arm_radius = 0.095;     // the post's; the armrest tapers to 75% where it enters the back
  double blend = 0.12;           // smooth-union radius
};

// The part labels every chair carries, in label-id order.
inline const std::vector<std::string>& chair_label_names() {
  static const std::vector<std::string> names = {"seat", "back", "arm", "leg"};
  return names;
}

namespace chair_detail {

using creature_detail::Primitive;

inline std::vector<Primitive> chair_primitives(const ChairParams& c) {
  std::vector<Primitive> prims;
  auto capsule = [&](int label, Eigen::Vector3d a, Eigen::Vector3d b, double ra, double rb) {
    prims.push_back({label, Primitive::Shape::Capsule, {a, b, ra, rb}, {}, {}});
  };
  // Half-sizes `half` along `axes`, the edges rounded by 60% of the thinnest.
  auto slab = [&](int label, Eigen::Vector3d centre, Eigen::Vector3d half, Eigen::Matrix3d axes) {
    const double rounding = 0.6 * half.minCoeff();
    prims.push_back({label, Primitive::Shape::RoundedBox, {}, {}, {centre, half - Eigen::Vector3d::Constant(rounding), axes, rounding}});
  };
  const double seat_y = c.leg_length + c.seat_thickness;
  slab(0, {0, seat_y, 0}, {c.seat_width, c.seat_thickness, c.seat_depth}, Eigen::Matrix3d::Identity());
  // Back: its foot sunk in the seat, just in front of the seat's rear edge (a rear face flush with
  // the seat's would make their border wander), leaning back about its foot.
  const Eigen::Vector3d up(0, std::cos(c.back_tilt), -std::sin(c.back_tilt));
  const Eigen::Vector3d front(0, std::sin(c.back_tilt), std::cos(c.back_tilt));
  const Eigen::Vector3d foot(0, seat_y + 0.3 * c.seat_thickness, -c.seat_depth + 0.08 + c.back_thickness);
  Eigen::Matrix3d axes;
  axes << Eigen::Vector3d::UnitX(), up, front;
  slab(1, foot + c.back_height * up, {0.95 * c.seat_width, c.back_height, c.back_thickness}, axes);
  // Arms: a post from inside the seat's front half up to the armrest, and the armrest back into
  // the back's middle, well clear of the seat, so each arm meets seat and back in one loop each.
  for (int side = -1; side <= 1; side += 2) {
    const Eigen::Vector3d post_foot(side * 0.65 * c.seat_width, seat_y, 0.55 * c.seat_depth);
    const Eigen::Vector3d elbow = post_foot + Eigen::Vector3d(0, c.seat_thickness + c.arm_height, 0);
    Eigen::Vector3d in_back = foot + (elbow.y() - foot.y()) / up.y() * up;  // the back's mid-plane at elbow height
    in_back.x() = side * 0.6 * c.seat_width;
    capsule(2, post_foot, elbow, c.arm_radius, c.arm_radius);
    capsule(2, elbow, in_back, c.arm_radius, 0.75 * c.arm_radius);
  }
  // Legs: hips inside the seat, feet slightly splayed.
  for (int side = -1; side <= 1; side += 2)
    for (int end = -1; end <= 1; end += 2) {
      const Eigen::Vector3d hip(side * (c.seat_width - 2.2 * c.leg_radius), seat_y, end * (c.seat_depth - 2.2 * c.leg_radius));
      const Eigen::Vector3d foot_point = hip + Eigen::Vector3d(side * 0.08, 0.8 * c.leg_radius - seat_y, end * 0.08);
      capsule(3, hip, foot_point, c.leg_radius, 0.8 * c.leg_radius);
    }
  return prims;
}

}  // namespace chair_detail

// Proportions of chair `index` of the family drawn from `seed`: wide to narrow seats, low to tall
// and upright to leaning backs, thin to thick arms, low to high armrests, short to long legs.
inline ChairParams random_chair(uint64_t seed, int index) {
  creature_detail::Random r{seed * 0x100000001B3ull + static_cast<uint64_t>(index) * 0x9E3779B97F4A7C15ull + 0xC3A5C85C97CB3127ull};
  ChairParams c;
  c.seat_width = r.uniform(0.55, 0.65);
  c.seat_depth = r.uniform(0.4, 0.48);
  c.seat_thickness = r.uniform(0.11, 0.15);
  c.leg_length = r.uniform(0.55, 0.9);
  c.leg_radius = r.uniform(0.08, 0.11);
  c.back_height = r.uniform(0.4, 0.65);
  c.back_thickness = r.uniform(0.1, 0.13);
  c.back_tilt = r.uniform(0.15, 0.35);
  c.arm_height = r.uniform(0.3, 0.5);
  c.arm_radius = r.uniform(0.08, 0.11);
  return c;
}

// One chair: closed, manifold, genus 2 (each arm a handle), labelled per face by its nearest primitive.
inline Expected<Mesh> make_chair(const ChairParams& params, const std::string& name, const ExampleOptions& options = {}) {
  return primitive_union_mesh(chair_detail::chair_primitives(params), params.blend, chair_label_names(), name, options);
}

// The family: `count` chairs named chair_00, chair_01, ...
inline Expected<std::vector<Mesh>> example_chairs(const ExampleOptions& options = {}) {
  if (options.count < 1 || options.count > 1000)
    return make_error(ErrorCode::InvalidArgument, "example: count must be in 1..1000");
  std::vector<Mesh> meshes;
  for (int i = 0; i < options.count; ++i) {
    const std::string name = std::string("chair_") + (i < 10 ? "0" : "") + std::to_string(i);
    ICOMP_TRY_ASSIGN(Mesh m, make_chair(random_chair(options.seed, i), name, options));
    meshes.push_back(std::move(m));
  }
  return meshes;
}

}  // namespace icomp
