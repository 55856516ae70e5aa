// The built-in example collection: a family of smooth four-legged creatures (head, neck, torso,
// four legs, tail, two ears) in the spirit of the paper's animal kit (§8), each a smooth union of
// capsules and ellipsoids meshed by marching tetrahedra and labelled by its nearest primitive.
// The chairs of example_chairs.hpp (capsules and rounded boxes) are made by the same primitive_union_mesh.
#pragma once

#include <Eigen/Core>
#include <algorithm>
#include <cmath>
#include <cstdint>
#include <string>
#include <vector>

#include "icomp/collection/isosurface.hpp"
#include "icomp/collection/label_regions.hpp"
#include "icomp/core/topology.hpp"
#include "icomp/core/error.hpp"
#include "icomp/core/mesh.hpp"
#include "icomp/core/splitmix.hpp"

namespace icomp {

// Proportions of one creature, model units. Frame: +Y up, +Z front (the head), +X the
// creature's left (the glTF convention), feet on y = 0.
struct CreatureParams {
  double body_length = 1.0;     // torso semi-axis along z
  double body_width = 0.38;     // torso semi-axis along x
  double body_height = 0.36;    // torso semi-axis along y
  double leg_length = 0.8;      // from the torso's underside to the ground
  double leg_radius = 0.11;     // at the hip; the leg tapers to 75% at the foot
  double neck_length = 0.5;
  double neck_radius = 0.15;
  double neck_angle = 0.8;      // radians above horizontal
  double head_radius = 0.27;
  double head_elongation = 1.4; // snout: head semi-axis along z over head_radius
  double tail_length = 0.6;
  double tail_radius = 0.075;
  double tail_angle = 0.3;      // radians above horizontal, pointing backwards
  double ear_length = 0.18;
  double blend = 0.08;          // smooth-union radius
};

// Which family the built-in example draws: these creatures, or the armchairs of example_chairs.hpp.
enum class ExampleKind { Creatures, Chairs };

inline const char* to_string(ExampleKind k) { return k == ExampleKind::Chairs ? "chairs" : "creatures"; }

struct ExampleOptions {
  ExampleKind kind = ExampleKind::Creatures;  // example_meshes (example_files.hpp) draws this family
  int count = 6;                 // shapes in the family
  uint64_t seed = 1;             // same seed, same shapes
  double cell_size = 0.095;      // marching-tetrahedra grid spacing (sets ~6k-8k faces each)
  int relax_iterations = 8;
  int min_patch_faces = 10;      // label islands smaller than this join their neighbour
  bool messy = false;            // with the defects of example_defects.hpp (example_collection_files; creatures only)
  bool unknown_names = false;    // every label named by a word no frame hint knows (example_defects.hpp; creatures only)
};

// The part labels every creature carries, in label-id order.
inline const std::vector<std::string>& creature_label_names() {
  static const std::vector<std::string> names = {"torso", "head", "neck", "leg", "tail", "ear"};
  return names;
}

namespace creature_detail {

using Random = SplitMix64;

inline double smooth_min(double a, double b, double k) {
  const double h = std::max(k - std::abs(a - b), 0.0) / k;
  return std::min(a, b) - h * h * k * 0.25;
}

// A capsule whose radius varies linearly from ra (at a) to rb (at b).
struct Capsule {
  Eigen::Vector3d a = Eigen::Vector3d::Zero(), b = Eigen::Vector3d::UnitY();
  double ra = 0, rb = 0;
  double distance(const Eigen::Vector3d& p) const {
    const Eigen::Vector3d ab = b - a;
    const double t = std::clamp((p - a).dot(ab) / ab.squaredNorm(), 0.0, 1.0);
    return (p - (a + t * ab)).norm() - ((1 - t) * ra + t * rb);
  }
};

struct Ellipsoid {
  Eigen::Vector3d centre = Eigen::Vector3d::Zero(), radii = Eigen::Vector3d::Ones();
  double distance(const Eigen::Vector3d& p) const {
    const Eigen::Vector3d q = (p - centre).cwiseQuotient(radii);
    const double k0 = q.norm(), k1 = (p - centre).cwiseQuotient(radii.cwiseProduct(radii)).norm();
    return k1 > 0 ? k0 * (k0 - 1.0) / k1 : -radii.minCoeff();
  }
};

// A box of half-sizes `half` along the orthonormal columns of `axes`, grown by `rounding` all
// round (rounded edges and corners). Its distance is exact, so even a thin slab meshes cleanly.
struct RoundedBox {
  Eigen::Vector3d centre = Eigen::Vector3d::Zero(), half = Eigen::Vector3d::Ones();
  Eigen::Matrix3d axes = Eigen::Matrix3d::Identity();
  double rounding = 0;
  double distance(const Eigen::Vector3d& p) const {
    const Eigen::Vector3d q = (axes.transpose() * (p - centre)).cwiseAbs() - half;
    return q.cwiseMax(0.0).norm() + std::min(q.maxCoeff(), 0.0) - rounding;
  }
};

struct Primitive {
  enum class Shape { Ellipsoid, Capsule, RoundedBox };
  int label = 0;
  Shape shape = Shape::Ellipsoid;
  Capsule capsule;
  Ellipsoid ellipsoid;
  RoundedBox box;
  double distance(const Eigen::Vector3d& p) const {
    if (shape == Shape::Capsule) return capsule.distance(p);
    return shape == Shape::RoundedBox ? box.distance(p) : ellipsoid.distance(p);
  }
  // Grows the axis-aligned box [lo, hi] to hold the primitive.
  void extend_bounds(Eigen::Vector3d& lo, Eigen::Vector3d& hi) const {
    if (shape == Shape::Capsule) {
      const double r = std::max(capsule.ra, capsule.rb);
      lo = lo.cwiseMin(capsule.a.cwiseMin(capsule.b) - Eigen::Vector3d::Constant(r));
      hi = hi.cwiseMax(capsule.a.cwiseMax(capsule.b) + Eigen::Vector3d::Constant(r));
    } else if (shape == Shape::RoundedBox) {
      const Eigen::Vector3d extent = box.axes.cwiseAbs() * box.half + Eigen::Vector3d::Constant(box.rounding);
      lo = lo.cwiseMin(box.centre - extent);
      hi = hi.cwiseMax(box.centre + extent);
    } else {
      lo = lo.cwiseMin(ellipsoid.centre - ellipsoid.radii);
      hi = hi.cwiseMax(ellipsoid.centre + ellipsoid.radii);
    }
  }
};

inline std::vector<Primitive> creature_primitives(const CreatureParams& c) {
  std::vector<Primitive> prims;
  auto capsule = [&](int label, Eigen::Vector3d a, Eigen::Vector3d b, double ra, double rb) {
    prims.push_back({label, Primitive::Shape::Capsule, {a, b, ra, rb}, {}, {}});
  };
  auto ellipsoid = [&](int label, Eigen::Vector3d centre, Eigen::Vector3d radii) {
    prims.push_back({label, Primitive::Shape::Ellipsoid, {}, {centre, radii}, {}});
  };
  const double torso_y = c.leg_length + c.body_height;
  const Eigen::Vector3d torso(0, torso_y, 0);
  ellipsoid(0, torso, {c.body_width, c.body_height, c.body_length});
  // Neck from inside the torso's front-top, then the head at its end.
  const Eigen::Vector3d neck_dir(0, std::sin(c.neck_angle), std::cos(c.neck_angle));
  const Eigen::Vector3d neck_a = torso + Eigen::Vector3d(0, 0.45 * c.body_height, 0.75 * c.body_length);
  const Eigen::Vector3d neck_b = neck_a + (c.neck_length + 0.3 * c.body_length) * neck_dir;
  capsule(2, neck_a, neck_b, c.neck_radius, 0.85 * c.neck_radius);
  const Eigen::Vector3d head = neck_b + Eigen::Vector3d(0, 0.35 * c.head_radius, 0.45 * c.head_radius * c.head_elongation);
  ellipsoid(1, head, {0.85 * c.head_radius, c.head_radius, c.head_radius * c.head_elongation});
  // Legs: hips inside the torso, feet slightly splayed.
  for (int side = -1; side <= 1; side += 2)
    for (int end = -1; end <= 1; end += 2) {
      const Eigen::Vector3d hip(side * 0.55 * c.body_width, torso_y - 0.4 * c.body_height, end * 0.62 * c.body_length);
      const Eigen::Vector3d foot(side * (0.55 * c.body_width + 0.06), 0.75 * c.leg_radius, end * 0.66 * c.body_length);
      capsule(3, hip, foot, c.leg_radius, 0.75 * c.leg_radius);
    }
  const Eigen::Vector3d tail_dir(0, std::sin(c.tail_angle), -std::cos(c.tail_angle));
  const Eigen::Vector3d tail_a = torso + Eigen::Vector3d(0, 0.3 * c.body_height, -0.85 * c.body_length);
  capsule(4, tail_a, tail_a + (c.tail_length + 0.15 * c.body_length) * tail_dir, c.tail_radius, 0.8 * c.tail_radius);
  if (c.ear_length > 0)
    for (int side = -1; side <= 1; side += 2) {
      // Bases far enough apart that the two ears never fuse, even on a small head.
      const double x = std::max(0.45 * c.head_radius, 0.1 + c.blend);
      const Eigen::Vector3d base = head + Eigen::Vector3d(side * x, 0.7 * c.head_radius, -0.2 * c.head_radius);
      const Eigen::Vector3d tip = base + Eigen::Vector3d(side * 0.5, 1.0, -0.35).normalized() * (c.ear_length + 0.2 * c.head_radius);
      capsule(5, base, tip, 0.1, 0.075);
    }
  return prims;
}

}  // namespace creature_detail

// Proportions of creature `index` of the family drawn from `seed`; index 0..5 of seed 1 span
// short-necked to giraffe-like, thin to stocky.
inline CreatureParams random_creature(uint64_t seed, int index) {
  creature_detail::Random r{seed * 0x100000001B3ull + static_cast<uint64_t>(index) * 0x9E3779B97F4A7C15ull};
  CreatureParams c;
  c.body_length = r.uniform(0.8, 1.25);
  c.body_width = r.uniform(0.32, 0.45);
  c.body_height = r.uniform(0.3, 0.42);
  c.leg_length = r.uniform(0.55, 1.1);
  c.leg_radius = r.uniform(0.09, 0.14);
  c.neck_length = r.uniform(0.25, 0.9);
  c.neck_radius = r.uniform(0.12, 0.18);
  c.neck_angle = r.uniform(0.5, 1.1);
  c.head_radius = r.uniform(0.22, 0.32);
  c.head_elongation = r.uniform(1.1, 1.6);
  c.tail_length = r.uniform(0.35, 0.9);
  c.tail_radius = r.uniform(0.075, 0.1);
  c.tail_angle = r.uniform(-0.4, 0.6);
  c.ear_length = r.uniform(0.1, 0.25);
  return c;
}

// The smooth union's signed distance function (negative inside).
inline double primitive_union_distance(const std::vector<creature_detail::Primitive>& prims, double blend,
                                const Eigen::Vector3d& p) {
  double d = prims[0].distance(p);
  for (size_t i = 1; i < prims.size(); ++i) d = creature_detail::smooth_min(d, prims[i].distance(p), blend);
  return d;
}

// The smooth union of `prims` meshed by marching tetrahedra, each face labelled by its nearest
// primitive (label ids index `label_names`), small label islands absorbed: every example shape.
inline Expected<Mesh> primitive_union_mesh(const std::vector<creature_detail::Primitive>& prims, double blend,
                                           const std::vector<std::string>& label_names, const std::string& name,
                                           const ExampleOptions& options) {
  Eigen::Vector3d lo = Eigen::Vector3d::Constant(1e30), hi = Eigen::Vector3d::Constant(-1e30);
  for (const auto& p : prims) p.extend_bounds(lo, hi);
  const Eigen::Vector3d margin = Eigen::Vector3d::Constant(blend + 2 * options.cell_size);
  IsosurfaceOptions iso;
  iso.cell_size = options.cell_size;
  iso.relax_iterations = options.relax_iterations;
  const auto sdf = [&](const Eigen::Vector3d& p) { return primitive_union_distance(prims, blend, p); };
  ICOMP_TRY_ASSIGN(Mesh mesh, isosurface(sdf, lo - margin, hi + margin, iso));
  mesh.name = name;
  mesh.label_names = label_names;
  mesh.labels.resize(mesh.F.rows());
  for (Eigen::Index f = 0; f < mesh.F.rows(); ++f) {
    const Eigen::Vector3d g = (mesh.V.row(mesh.F(f, 0)) + mesh.V.row(mesh.F(f, 1)) + mesh.V.row(mesh.F(f, 2))) / 3.0;
    int best = 0;
    double best_d = prims[0].distance(g);
    for (size_t i = 1; i < prims.size(); ++i) {
      const double d = prims[i].distance(g);
      if (d < best_d) { best_d = d; best = static_cast<int>(i); }
    }
    mesh.labels(f) = prims[best].label;
  }
  // Nearest-primitive regions leave the odd one- or two-face island where three parts blend.
  absorb_small_patches(mesh, build_topology(mesh), mesh.labels, options.min_patch_faces);
  return mesh;
}

// One creature: closed, manifold, genus 0, labelled per face by its nearest primitive.
inline Expected<Mesh> make_creature(const CreatureParams& params, const std::string& name,
                                    const ExampleOptions& options = {}) {
  return primitive_union_mesh(creature_detail::creature_primitives(params), params.blend, creature_label_names(), name,
                              options);
}

// The family: `count` creatures named creature_00, creature_01, ...
inline Expected<std::vector<Mesh>> example_creatures(const ExampleOptions& options = {}) {
  if (options.count < 1 || options.count > 1000)
    return make_error(ErrorCode::InvalidArgument, "example: count must be in 1..1000");
  std::vector<Mesh> meshes;
  for (int i = 0; i < options.count; ++i) {
    const std::string name = std::string("creature_") + (i < 10 ? "0" : "") + std::to_string(i);
    ICOMP_TRY_ASSIGN(Mesh m, make_creature(random_creature(options.seed, i), name, options));
    meshes.push_back(std::move(m));
  }
  return meshes;
}

}  // namespace icomp
