// Components (§6): partition, RBF caps, connectors, watertightness, print scale, 3MF export.
#include <doctest/doctest.h>

#include <Eigen/Geometry>
#include <algorithm>
#include <array>
#include <cmath>
#include <map>
#include <numeric>
#include <set>
#include <cstdio>
#include <fstream>
#include <sstream>
#include <sys/stat.h>

#include "icomp/components/components_stage.hpp"
#include "icomp/components/partition.hpp"
#include "icomp/components/print_scale.hpp"
#include "icomp/components/printed_pin.hpp"
#include "icomp/components/rbf_cap.hpp"
#include "icomp/components/seal.hpp"
#include "icomp/components/triangulate.hpp"
#include "icomp/components/watertight.hpp"
#include "icomp/core/topology.hpp"
#include "icomp/io/mesh_io.hpp"
#include "icomp/io/threemf.hpp"
#include "icomp/spatial/self_intersection.hpp"
#include "test_support.hpp"

// A namespace per suite: the suites compile together (tests/CMakeLists.txt), and each has its own helpers.
namespace icomp_tests_components {
using namespace icomp;

namespace {

constexpr int kRing = 48;  // vertices per ring of the test tubes
constexpr double kRadius = 12.0;

// Shape of the border ring (mm): a lopsided, non-planar closed curve, the same in every tube.
Eigen::Vector3d ring_point(double theta, double scale, double z, double wave = 0.8) {
  const double r = kRadius * scale * (1 + 0.1 * std::cos(theta) + 0.05 * std::sin(2 * theta));
  return {r * std::cos(theta), r * std::sin(theta), z + wave * std::sin(2 * theta)};
}

// A closed tube (capsule): rings at heights z[k] scaled by s[k], closed by a pole at each end.
// Faces below ring `border_ring` are slot 0, the rest slot 1; the border loop runs clockwise seen
// from +z, so slot 0 is on its left seen from outside.
struct Tube {
  Mesh mesh;
  Eigen::VectorXi face_slot;
  std::vector<int> loop;
};

Tube make_tube(const std::vector<double>& z, const std::vector<double>& s, int border_ring, const std::string& name, double wave = 0.8) {
  Tube t;
  const int K = static_cast<int>(z.size());
  t.mesh.name = name;
  t.mesh.V.resize(K * kRing + 2, 3);
  for (int k = 0; k < K; ++k)
    for (int j = 0; j < kRing; ++j) t.mesh.V.row(k * kRing + j) = ring_point(2 * M_PI * j / kRing, s[k], z[k], wave).transpose();
  const int bottom = K * kRing, top = bottom + 1;
  t.mesh.V.row(bottom) << 0, 0, z.front() - 4;
  t.mesh.V.row(top) << 0, 0, z.back() + 4;
  std::vector<std::array<int, 4>> faces;  // a, b, c, slot
  for (int j = 0; j < kRing; ++j) {
    const int j1 = (j + 1) % kRing;
    faces.push_back({bottom, j1, j, 0});
    for (int k = 0; k + 1 < K; ++k) {
      const int a = k * kRing + j, b = k * kRing + j1, c = (k + 1) * kRing + j1, d = (k + 1) * kRing + j;
      const int slot = k < border_ring ? 0 : 1;
      faces.push_back({a, b, c, slot});
      faces.push_back({a, c, d, slot});
    }
    faces.push_back({top, (K - 1) * kRing + j, (K - 1) * kRing + j1, 1});
  }
  t.mesh.F.resize(static_cast<Eigen::Index>(faces.size()), 3);
  t.face_slot.resize(static_cast<Eigen::Index>(faces.size()));
  for (size_t f = 0; f < faces.size(); ++f) {
    t.mesh.F.row(f) << faces[f][0], faces[f][1], faces[f][2];
    t.face_slot(f) = faces[f][3];
  }
  for (int j = kRing - 1; j >= 0; --j) t.loop.push_back(border_ring * kRing + j);
  return t;
}

Eigen::Matrix4d rigid(const Eigen::Vector3d& axis, double angle, const Eigen::Vector3d& shift) {
  Eigen::Matrix4d M = Eigen::Matrix4d::Identity();
  M.topLeftCorner<3, 3>() = Eigen::AngleAxisd(angle, axis.normalized()).toRotationMatrix();
  M.topRightCorner<3, 1>() = shift;
  return M;
}

Eigen::MatrixXd apply(const Eigen::Matrix4d& T, const Eigen::MatrixXd& V) {
  return ((V * T.topLeftCorner<3, 3>().transpose()).rowwise() + T.topRightCorner<3, 1>().transpose()).eval();
}

// Two differently shaped tubes sharing the border ring; the second is moved by a rigid motion.
// Returns the border input for the ring border (components keep their own coordinates).
struct Kit2 {
  std::vector<Component> parts;  // tube 0 slot 0, tube 0 slot 1, tube 1 slot 0, tube 1 slot 1
  Eigen::MatrixXd common_loop;
  std::vector<Eigen::Matrix4d> frames;
};

// A tube's rings: heights, scales, which one is the border (its scale 1, at height 0), and how
// far every ring waves up and down (ring_point).
struct TubeRings {
  std::vector<double> z, s;
  int border_ring = 0;
  double wave = 0.8;
};

Kit2 make_kit(const TubeRings& r0 = {{-24, -18, -12, -6, -2, 0, 2, 6, 12, 18}, {0.6, 0.9, 1.1, 1.15, 1.05, 1.0, 1.0, 1.1, 0.95, 0.6}, 5},
              const TubeRings& r1 = {{-14, -9, -4, -1.5, 0, 1.5, 4, 9, 22}, {0.5, 0.95, 1.25, 1.05, 1.0, 0.95, 0.8, 1.2, 0.5}, 4}) {
  Kit2 kit;
  Tube t0 = make_tube(r0.z, r0.s, r0.border_ring, "tube0", r0.wave);
  Tube t1 = make_tube(r1.z, r1.s, r1.border_ring, "tube1", r1.wave);
  // The common frame: the ring's centroid at the origin (rings are identical before the motion).
  Eigen::Vector3d centroid = Eigen::Vector3d::Zero();
  for (int v : t0.loop) centroid += t0.mesh.V.row(v).transpose();
  centroid /= static_cast<double>(t0.loop.size());
  kit.common_loop.resize(static_cast<Eigen::Index>(t0.loop.size()), 3);
  for (size_t i = 0; i < t0.loop.size(); ++i) kit.common_loop.row(i) = t0.mesh.V.row(t0.loop[i]) - centroid.transpose();
  const Eigen::Matrix4d to_ring = rigid(Eigen::Vector3d::UnitZ(), 0, centroid);
  const Eigen::Matrix4d motion = rigid(Eigen::Vector3d(1, 2, 0.5), 0.7, Eigen::Vector3d(40, -5, 3));
  t1.mesh.V = apply(motion, t1.mesh.V);
  for (Tube* t : {&t0, &t1}) {
    auto parts = partition_mesh(t->mesh, t->face_slot, {{"torso|head", 0, 1, t->loop}});
    REQUIRE_MESSAGE(parts.has_value(), icomp_test::error_text(parts));
    for (Component& c : *parts) kit.parts.push_back(std::move(c));
  }
  kit.frames = {to_ring, to_ring, motion * to_ring, motion * to_ring};
  return kit;
}

BorderInput border_input(const Kit2& kit) {
  BorderInput in;
  in.name = "torso|head";
  in.slot_a = 0;
  in.slot_b = 1;
  in.common_loop = kit.common_loop;
  for (size_t k = 0; k < kit.parts.size(); ++k)
    in.components.push_back({&kit.parts[k].mesh, kit.parts[k].loops[0].loop, kit.frames[k], kit.parts[k].slot});
  return in;
}

// The part closed by its cap patch must be a closed oriented genus-0 solid of positive volume.
void check_closed_solid(const Mesh& open, const CapPatch& patch) {
  auto m = close_component(open, {&patch});
  REQUIRE_MESSAGE(m.has_value(), icomp_test::error_text(m));
  if (!m) return;
  const WatertightReport r = check_watertight(*m);
  CHECK(r.ok());
  CHECK(r.genus == 0);
  CHECK(r.volume > 0);
}

bool point_inside(const TriangleTree& tree, const Eigen::Vector3d& p) {
  return tree.all_hits(p, Eigen::Vector3d(0.31, 0.57, 0.76)).size() % 2 == 1;
}

}  // namespace

TEST_CASE("partition splits a tube along its ring into two components bounded by exactly that loop") {
  Tube t = make_tube({-10, -5, 0, 5, 10}, {0.8, 1, 1, 1, 0.8}, 2, "tube");
  auto parts = partition_mesh(t.mesh, t.face_slot, {{"a|b", 0, 1, t.loop}});
  REQUIRE_MESSAGE(parts.has_value(), icomp_test::error_text(parts));
  REQUIRE(parts->size() == 2);
  int faces = 0;
  for (const Component& c : *parts) {
    faces += c.mesh.num_faces();
    REQUIRE(c.loops.size() == 1);
    const std::vector<int>& loop = c.loops[0].loop;
    REQUIRE(loop.size() == t.loop.size());
    for (size_t i = 0; i < loop.size(); ++i) {
      CHECK(c.mesh_vertex(loop[i]) == t.loop[i]);
      CHECK((c.mesh.V.row(loop[i]) - t.mesh.V.row(t.loop[i])).norm() == 0.0);
    }
    const Topology topo = build_topology(c.mesh);
    const auto boundary = boundary_loops(c.mesh.F, topo);
    REQUIRE(boundary.size() == 1);
    CHECK(boundary[0].size() == t.loop.size());
    // Vertex and face counts: one ring of loop vertices each, faces split as labelled.
    for (Eigen::Index v = 0; v < c.mesh_vertex.size(); ++v)
      CHECK((c.mesh.V.row(v) - t.mesh.V.row(c.mesh_vertex(v))).norm() == 0.0);
  }
  CHECK(faces == t.mesh.num_faces());
  CHECK((*parts)[0].mesh.num_vertices() + (*parts)[1].mesh.num_vertices() == t.mesh.num_vertices() + kRing);

  std::vector<int> reversed(t.loop.rbegin(), t.loop.rend());
  auto wrong_way = partition_mesh(t.mesh, t.face_slot, {{"a|b", 0, 1, reversed}});
  REQUIRE_FALSE(wrong_way.has_value());
  CHECK(wrong_way.error().message.find("'a|b'") != std::string::npos);
  CHECK(wrong_way.error().border == "a|b");  // so a build leaves the mesh out of that border's slots only
  std::vector<int> off_ring = t.loop;
  off_ring[3] += kRing;  // a vertex of the next ring: no longer the slots' boundary
  auto wrong_loop = partition_mesh(t.mesh, t.face_slot, {{"a|b", 0, 1, off_ring}});
  REQUIRE_FALSE(wrong_loop.has_value());
  CHECK(wrong_loop.error().message.find("'a|b'") != std::string::npos);
  CHECK(wrong_loop.error().border == "a|b");
}

TEST_CASE("triangulated domain with a hole and interior points covers exactly the polygon area") {
  // A wobbly 40-gon with a triangular hole and grid Steiner points; the triangle areas must sum to
  // the polygon area minus the hole (1e-9 relative) and every boundary edge must be used once.
  const int n = 40;
  Eigen::MatrixXd loop(n, 2);
  for (int i = 0; i < n; ++i) {
    const double a = 2 * M_PI * i / n, r = 10 * (1 + 0.15 * std::cos(3 * a));
    loop.row(i) << r * std::cos(a), r * std::sin(a);
  }
  std::vector<Eigen::Vector2d> hole = {{1, 0}, {-1.5, 2}, {-1.5, -2}};
  const Eigen::MatrixXd grid = grid_inside(loop, 1.0, 0.6);
  std::vector<Eigen::Vector2d> pts;
  for (int i = 0; i < n; ++i) pts.push_back(loop.row(i).transpose());
  for (const auto& h : hole) pts.push_back(h);
  std::vector<int> steiner;
  for (Eigen::Index i = 0; i < grid.rows(); ++i) {
    const Eigen::Vector2d p = grid.row(i).transpose();
    if (p.norm() < 3.5) continue;
    steiner.push_back(static_cast<int>(pts.size()));
    pts.push_back(p);
  }
  Eigen::MatrixXd P(static_cast<Eigen::Index>(pts.size()), 2);
  for (size_t i = 0; i < pts.size(); ++i) P.row(i) = pts[i].transpose();
  std::vector<int> outer(n), h{n, n + 1, n + 2};
  for (int i = 0; i < n; ++i) outer[i] = i;
  auto T = triangulate_domain(P, outer, {h}, steiner, "test domain");
  REQUIRE_MESSAGE(T.has_value(), icomp_test::error_text(T));
  double area = 0;
  double min_area = INFINITY;
  std::map<std::pair<int, int>, int> directed;
  for (Eigen::Index t = 0; t < T->rows(); ++t) {
    const double a = 0.5 * planar::orient(P.row((*T)(t, 0)).transpose(), P.row((*T)(t, 1)).transpose(), P.row((*T)(t, 2)).transpose());
    area += a;
    min_area = std::min(min_area, a);
    for (int k = 0; k < 3; ++k) ++directed[{(*T)(t, k), (*T)(t, (k + 1) % 3)}];
  }
  const double expected = planar::signed_area(P, outer) - std::abs(planar::signed_area(P, h));
  CHECK(std::abs(area - expected) < 1e-9 * expected);
  CHECK(min_area > 0);
  // Euler: boundary vertices + 2·interior points + 2·holes − 2 triangles.
  CHECK(T->rows() == static_cast<Eigen::Index>(n + 3 + 2 * steiner.size() + 2 - 2));
  for (const auto& [edge, count] : directed) CHECK(count == 1);
  int used_outer = 0;
  for (int i = 0; i < n; ++i) used_outer += directed.count({i, (i + 1) % n});
  CHECK(used_outer == n);
}

TEST_CASE("a loop that folds over itself in the frame's plane is refused, naming the border") {
  Eigen::MatrixXd loop(4, 3);
  loop << 0, 0, 0, 1, 1, 0, 1, 0, 0, 0, 1, 0;  // a bow tie
  auto cap = fit_cap(loop, {}, {}, Eigen::MatrixXd(0, 2), CapOptions{}, "arm|hand");
  REQUIRE_FALSE(cap.has_value());
  CHECK(cap.error().message.find("'arm|hand'") != std::string::npos);
  CHECK(cap.error().message.find("simple polygon") != std::string::npos);
}

namespace {

// A saddle loop, z = 1.5 cos 2θ mm at radius 12 mm, running clockwise seen from +z.
Eigen::MatrixXd saddle_loop(int n) {
  Eigen::MatrixXd loop(n, 3);
  for (int i = 0; i < n; ++i) {
    const double a = -2 * M_PI * i / n;
    loop.row(i) << 12 * std::cos(a), 12 * std::sin(a), 1.5 * std::cos(2 * a);
  }
  return loop;
}

// The rectangle |x| ≤ x_half, |y| ≤ y_half at height z, two triangles facing +z.
Mesh flat_plate(double x_half, double y_half, double z) {
  Mesh plate;
  plate.V.resize(4, 3);
  plate.V << -x_half, -y_half, z, x_half, -y_half, z, x_half, y_half, z, -x_half, y_half, z;
  plate.F.resize(2, 3);
  plate.F << 0, 1, 2, 0, 2, 3;
  return plate;
}

}  // namespace

TEST_CASE("rbf cap fits the loop and is pushed below an obstacle by the interior-point solve") {
  // A saddle loop (z = 1.5 cos 2θ mm, radius 12 mm) and a flat plate 0.15 mm above the middle: the
  // unconstrained cap rises above it there, the constrained cap keeps margin below it at every
  // sample, and costs no more than the unconstrained cap lowered until feasible (a feasible point).
  const int n = 64;
  const Eigen::MatrixXd loop = saddle_loop(n);
  const Mesh plate = flat_plate(7, 2, 0.15);
  const TriangleTree tree(plate.V, plate.F);
  CapOptions options;
  options.margin = 0.1;
  const Eigen::MatrixXd samples = cap_interior_points(loop, options);
  auto free_cap = fit_cap(loop, {}, {}, samples, options, "saddle");
  REQUIRE(free_cap.has_value());
  CHECK_FALSE(free_cap->constrained);
  double fit_error = 0;
  for (int i = 0; i < n; ++i) fit_error = std::max(fit_error, std::abs(free_cap->height(loop(i, 0), loop(i, 1)) - loop(i, 2)));
  CHECK(fit_error < 0.02);  // mm: the loop is fitted closely (smoothness trades a little)
  double rise = -INFINITY;
  for (Eigen::Index s = 0; s < samples.rows(); ++s)
    if (std::abs(samples(s, 0)) < 7 && std::abs(samples(s, 1)) < 2) rise = std::max(rise, free_cap->height(samples(s, 0), samples(s, 1)));
  REQUIRE(rise > 0.15 - 0.1);  // the obstacle matters

  auto cap = fit_cap(loop, {}, {&tree}, samples, options, "saddle");
  REQUIRE_MESSAGE(cap.has_value(), icomp_test::error_text(cap));
  CHECK(cap->constrained);
  CHECK(cap->active_bounds > 0);
  double worst = -INFINITY;
  for (Eigen::Index s = 0; s < samples.rows(); ++s)
    if (std::abs(samples(s, 0)) < 7 && std::abs(samples(s, 1)) < 2)
      worst = std::max(worst, cap->height(samples(s, 0), samples(s, 1)) - (0.15 - options.margin));
  CHECK(worst < 1e-6);
  CHECK(worst > -1e-3);  // the optimum touches the bound it was pushed by (within 1 µm)
  // Objective comparison in normalised units.
  auto objective = [&](const RbfCap& c, double shift) {
    double f = 0;
    for (int i = 0; i < n; ++i) f += std::pow((c.height(loop(i, 0), loop(i, 1)) - shift - loop(i, 2)) / c.scale, 2);
    return f + options.smoothness * c.weights.squaredNorm();
  };
  CHECK(objective(*cap, 0) <= objective(*free_cap, rise - (0.15 - options.margin)) + 1e-12);
  CHECK(objective(*cap, 0) >= objective(*free_cap, 0) - 1e-12);
}

TEST_CASE("a surface of slot_a's side that rises above the frame's plane pushes the cap up, not down") {
  // A rim that is not planar can lift slot_a's surface above z = 0 inside the loop. The cap must
  // pass above it (slot_a's part lies below the cap); a bound taken from the nearest surface
  // whatever its side would press the cap below it, through the part.
  const int n = 96;
  const Eigen::MatrixXd loop = saddle_loop(n);
  const Mesh plate = flat_plate(2, 7, 0.15);  // along y, where the free cap dips
  const TriangleTree tree(plate.V, plate.F);
  CapOptions options;
  options.margin = 0.1;
  const Eigen::MatrixXd samples = cap_interior_points(loop, options);
  auto over = [&](const RbfCap& cap) {  // lowest cap height over the plate, above the plate's top + margin
    double low = INFINITY;
    for (Eigen::Index s = 0; s < samples.rows(); ++s)
      if (std::abs(samples(s, 0)) < 2 && std::abs(samples(s, 1)) < 7) low = std::min(low, cap.height(samples(s, 0), samples(s, 1)));
    return low - (0.15 + options.margin);
  };
  auto free_cap = fit_cap(loop, {}, {}, samples, options, "saddle");
  REQUIRE(free_cap.has_value());
  REQUIRE(over(*free_cap) < -0.1);  // unconstrained, the cap passes through the plate
  auto cap = fit_cap(loop, {&tree}, {}, samples, options, "saddle");
  REQUIRE_MESSAGE(cap.has_value(), icomp_test::error_text(cap));
  CHECK(cap->constrained);
  CHECK(over(*cap) > -1e-6);  // above the plate by the margin at every sample over it
  CHECK(over(*cap) < 1e-3);   // and touching that bound (the optimum is pushed, not free)
  // The same plate on slot_b's side bounds the cap from above instead.
  auto under = fit_cap(loop, {}, {&tree}, samples, options, "saddle");
  REQUIRE(under.has_value());
  for (Eigen::Index s = 0; s < samples.rows(); ++s)
    if (std::abs(samples(s, 0)) < 2 && std::abs(samples(s, 1)) < 7) CHECK(under->height(samples(s, 0), samples(s, 1)) < 0.15 - options.margin + 1e-6);
}

TEST_CASE("sealed tube components are closed oriented genus-0 solids with matching caps and connector") {
  Kit2 kit = make_kit();
  const BorderInput in = border_input(kit);
  ComponentsOptions options;
  auto sealed = seal_border(in, options);
  REQUIRE_MESSAGE(sealed.has_value(), icomp_test::error_text(sealed));
  REQUIRE(sealed->has_connector);
  CHECK(sealed->male_slot == 1);
  const Connector& c = sealed->connector;
  // The most central position: within one candidate step of the loop's area centroid.
  std::vector<int> idx(kit.common_loop.rows());
  for (size_t i = 0; i < idx.size(); ++i) idx[i] = static_cast<int>(i);
  CHECK((c.position - planar::area_centroid(kit.common_loop.leftCols(2), idx)).norm() <= options.connector.candidate_spacing);

  std::vector<Mesh> closed;
  for (size_t k = 0; k < kit.parts.size(); ++k) {
    CHECK(sealed->patches[k].role == (kit.parts[k].slot == 1 ? "male" : "female"));
    auto m = close_component(kit.parts[k].mesh, {&sealed->patches[k]});
    REQUIRE_MESSAGE(m.has_value(), icomp_test::error_text(m));
    const WatertightReport r = check_watertight(*m);
    CHECK(r.ok());
    CHECK(r.genus == 0);
    CHECK(r.components == 1);
    CHECK(r.volume > 0);
    closed.push_back(std::move(*m));
  }
  const double size = bounding_box_diagonal(closed[0].V);

  // Mating caps coincide: every shared interior point and loop vertex of a male, placed by frames
  // onto each female, lands on the female's (1e-6 of the kit size).
  for (size_t m = 0; m < kit.parts.size(); ++m)
    for (size_t f = 0; f < kit.parts.size(); ++f) {
      if (kit.parts[m].slot != 1 || kit.parts[f].slot != 0) continue;
      const Eigen::Matrix4d place = kit.frames[m] * kit.frames[f].inverse();  // female → male coordinates
      const CapPatch& pm = sealed->patches[m];
      const CapPatch& pf = sealed->patches[f];
      REQUIRE(pm.num_interior == pf.num_interior);
      const Eigen::MatrixXd a = pm.V.middleRows(pm.first_interior, pm.num_interior);
      const Eigen::MatrixXd b = apply(place, pf.V.middleRows(pf.first_interior, pf.num_interior));
      CHECK((a - b).cwiseAbs().maxCoeff() < 1e-6 * size);
      double loop_gap = 0;
      for (size_t i = 0; i < pm.boundary.size(); ++i) {
        const Eigen::Vector3d pa = kit.parts[m].mesh.V.row(pm.boundary[i]).transpose();
        const Eigen::Vector3d pb = apply(place, kit.parts[f].mesh.V.row(pf.boundary[i])).row(0).transpose();
        loop_gap = std::max(loop_gap, (pa - pb).norm());
      }
      CHECK(loop_gap < 1e-6 * size);

      // Male and female interpenetrate by exactly the clearance: prism wall points (border frame,
      // mid-depth) lie at distance |clearance| from the placed socket and outside its material.
      const TriangleTree female_placed(apply(place, closed[f].V), closed[f].F);
      double zlow = INFINITY;
      const Eigen::MatrixXd mouth = c.ring(c.mouth_offset());
      for (Eigen::Index i = 0; i < mouth.rows(); ++i) zlow = std::min(zlow, sealed->cap.height(mouth(i, 0), mouth(i, 1)) - c.mouth_chamfer);
      const double z = 0.5 * (zlow + c.z_top + c.bevel);
      const Eigen::MatrixXd wall = c.ring(0);
      double dmin = INFINITY, dmax = 0;
      int outside = 0;
      for (Eigen::Index i = 0; i < wall.rows(); ++i) {
        const Eigen::Vector3d p = apply(kit.frames[m], Eigen::RowVector3d(wall(i, 0), wall(i, 1), z)).row(0).transpose();
        const double d = std::sqrt(female_placed.closest_point(p).squared_distance);
        dmin = std::min(dmin, d);
        dmax = std::max(dmax, d);
        outside += point_inside(female_placed, p) ? 0 : 1;
      }
      CHECK(std::abs(dmin - options.connector.clearance) < 0.01);
      CHECK(std::abs(dmax - options.connector.clearance) < 0.01);
      CHECK(outside == wall.rows());
      // The prism's top sits |clearance| above the socket floor.
      const Eigen::Vector3d tip = apply(kit.frames[m], Eigen::RowVector3d(c.position.x(), c.position.y(), c.z_top)).row(0).transpose();
      CHECK(std::abs(std::sqrt(female_placed.closest_point(tip).squared_distance) - std::abs(options.connector.clearance)) < 0.01);
    }

  // No cap crosses a mesh surface: every edge of every cap triangle, in the border frame, misses
  // every open component's surface (away from its own loop endpoints).
  std::vector<TriangleTree> opens;
  for (size_t k = 0; k < kit.parts.size(); ++k) opens.emplace_back(apply(kit.frames[k].inverse(), kit.parts[k].mesh.V), kit.parts[k].mesh.F);
  int crossings = 0, tested = 0;
  for (size_t k = 0; k < kit.parts.size(); ++k) {
    const CapPatch& p = sealed->patches[k];
    const int nb = static_cast<int>(p.boundary.size());
    const int cap_vertices = nb + p.first_interior + p.num_interior;  // boundary, hole ring, interior
    Eigen::MatrixXd local(nb + p.V.rows(), 3);
    for (int i = 0; i < nb; ++i) local.row(i) = kit.parts[k].mesh.V.row(p.boundary[i]);
    local.bottomRows(p.V.rows()) = p.V;
    local = apply(kit.frames[k].inverse(), local);
    for (Eigen::Index t = 0; t < p.F.rows(); ++t) {
      if (p.F.row(t).maxCoeff() >= cap_vertices) continue;  // a connector wall
      for (int e = 0; e < 3; ++e) {
        const Eigen::Vector3d a = local.row(p.F(t, e)).transpose(), b = local.row(p.F(t, (e + 1) % 3)).transpose();
        ++tested;
        for (const TriangleTree& tree : opens)
          for (const RayHit& h : tree.all_hits(a, b - a))
            if (h.t > 1e-6 && h.t < 1 - 1e-6) ++crossings;
      }
    }
  }
  CHECK(tested > 1000);
  CHECK(crossings == 0);

  // Export every component: binary STL, GLB (io) and 3MF, for tests/node/check_components.mjs.
  const std::string dir = icomp_test::output_dir() + "/components";
  ::mkdir(dir.c_str(), 0755);
  for (size_t k = 0; k < closed.size(); ++k) {
    const std::string stem = dir + "/tube" + std::to_string(k / 2) + "_slot" + std::to_string(kit.parts[k].slot);
    CHECK(write_mesh(stem + ".stl", closed[k]).has_value());
    CHECK(write_mesh(stem + ".glb", closed[k]).has_value());
    CHECK(write_3mf(stem + ".3mf", closed[k]).has_value());
  }
}

TEST_CASE("a prepared border turned to its other side seals as if prepared there: male on slot_a, closed parts") {
  Kit2 kit = make_kit();
  const BorderInput in = border_input(kit), exchanged = with_sides_exchanged(in);
  ComponentsOptions options;
  auto prepared = prepare_border_sealing(in, options);
  REQUIRE_MESSAGE(prepared.has_value(), icomp_test::error_text(prepared));
  const BorderSealing turned = with_sides_exchanged(*prepared);
  auto fresh = prepare_border_sealing(exchanged, options);
  REQUIRE_MESSAGE(fresh.has_value(), icomp_test::error_text(fresh));
  // The turned preparation is the exchanged border's own in everything but the fit: the same loops
  // and surfaces (distances from the fresh trees' loops to the turned trees are zero), and a cap
  // that is the same surface seen from below, h'(x, y) = −h(x, −y).
  REQUIRE(turned.loops.size() == fresh->loops.size());
  double loop_gap = 0, tree_gap = 0, mirror_gap = 0, cap_gap = 0;
  for (size_t k = 0; k < turned.loops.size(); ++k) {
    loop_gap = std::max(loop_gap, (turned.loops[k] - fresh->loops[k]).cwiseAbs().maxCoeff());
    for (Eigen::Index i = 0; i < fresh->loops[k].rows(); ++i)
      tree_gap = std::max(tree_gap, turned.trees[k].closest_point(fresh->loops[k].row(i).transpose()).squared_distance);
    CHECK(turned.forward[k] == fresh->forward[k]);
  }
  for (Eigen::Index s = 0; s < prepared->samples.rows(); ++s) {
    const double x = prepared->samples(s, 0), y = prepared->samples(s, 1);
    mirror_gap = std::max(mirror_gap, std::abs(turned.cap.height(x, -y) + prepared->cap.height(x, y)));
    cap_gap = std::max(cap_gap, std::abs(turned.cap.height(x, -y) - fresh->cap.height(x, -y)));
  }
  CHECK(loop_gap < 1e-12);
  CHECK(tree_gap < 1e-24);
  CHECK(mirror_gap < 1e-12);
  MESSAGE("turned cap against the exchanged border's own fit: ", cap_gap, " mm");
  CHECK(cap_gap < 1e-6);  // mm: two fits of the same loop under the same bounds, to the solver's tolerance
  CHECK(turned.cap_crossings == fresh->cap_crossings);

  auto sealed = seal_border(exchanged, turned, options);
  REQUIRE_MESSAGE(sealed.has_value(), icomp_test::error_text(sealed));
  REQUIRE(sealed->has_connector);
  CHECK(sealed->male_slot == in.slot_a);
  for (size_t k = 0; k < kit.parts.size(); ++k) {
    CHECK(sealed->patches[k].role == (kit.parts[k].slot == in.slot_a ? "male" : "female"));
    check_closed_solid(kit.parts[k].mesh, sealed->patches[k]);
  }
}

TEST_CASE("a loop that turns around a single face still seals into closed manifold components") {
  // Tube 0's loop is bent around one face of slot 0 (that face goes to slot 1), so slot 1's part
  // has an edge joining two loop vertices that are not neighbours on the loop. A cap using that
  // edge as a diagonal would give it four faces; the seal must avoid it.
  Kit2 kit = make_kit();
  Tube t0 = make_tube({-24, -18, -12, -6, -2, 0, 2, 6, 12, 18}, {0.6, 0.9, 1.1, 1.15, 1.05, 1.0, 1.0, 1.1, 0.95, 0.6}, 5, "tube0");
  const int r = 5, j = 7, j1 = j + 1;
  const int a = (r - 1) * kRing + j, c = r * kRing + j1, d = r * kRing + j;
  int tooth = -1;
  for (int f = 0; f < t0.mesh.num_faces(); ++f)
    if (t0.mesh.F(f, 0) == a && t0.mesh.F(f, 1) == c && t0.mesh.F(f, 2) == d) tooth = f;
  REQUIRE(tooth >= 0);
  t0.face_slot(tooth) = 1;
  const auto at = std::find(t0.loop.begin(), t0.loop.end(), d);
  REQUIRE(at != t0.loop.end());
  t0.loop.insert(at, a);
  auto parts = partition_mesh(t0.mesh, t0.face_slot, {{"torso|head", 0, 1, t0.loop}});
  REQUIRE_MESSAGE(parts.has_value(), icomp_test::error_text(parts));
  // The chord c–d is an edge of slot 1's part.
  const Component& upper = (*parts)[1];
  bool chord = false;
  const auto local = [&](int v) {
    for (Eigen::Index i = 0; i < upper.mesh_vertex.size(); ++i)
      if (upper.mesh_vertex(i) == v) return static_cast<int>(i);
    return -1;
  };
  for (int f = 0; f < upper.mesh.num_faces(); ++f)
    for (int k = 0; k < 3; ++k) {
      const int u = upper.mesh.F(f, k), w = upper.mesh.F(f, (k + 1) % 3);
      chord |= (u == local(c) && w == local(d)) || (u == local(d) && w == local(c));
    }
  REQUIRE(chord);
  kit.parts[0] = (*parts)[0];
  kit.parts[1] = (*parts)[1];
  const BorderInput in = border_input(kit);
  for (const bool connectors : {true, false}) {
    ComponentsOptions options;
    options.add_connectors = connectors;
    auto sealed = seal_border(in, options);
    REQUIRE_MESSAGE(sealed.has_value(), icomp_test::error_text(sealed));
    for (size_t k = 0; k < kit.parts.size(); ++k) {
      INFO("component " << k << (connectors ? " with" : " without") << " connector");
      check_closed_solid(kit.parts[k].mesh, sealed->patches[k]);
    }
  }
}

TEST_CASE("a component passing through itself before sealing does not bound the shared cap, and is counted") {
  // Tube 1's slot-0 part gets a lip: the ring below its rim pulled in to 40 % and 3 mm above the
  // frame's plane, over the opening, where it holds the cap up. Alone that is a sound (if odd)
  // part and the cap passes over the lip; with a fold lower down (a vertex pushed out through the
  // opposite wall) the part is broken anyway, and the cap is the one fitted without it.
  Kit2 kit = make_kit();
  const int part = 2;  // tube 1, slot 0
  REQUIRE(kit.parts[part].slot == 0);
  Mesh& m = kit.parts[part].mesh;
  const std::vector<int>& loop = kit.parts[part].loops[0].loop;
  const Eigen::MatrixXd local = apply(kit.frames[part].inverse(), m.V);
  auto place = [&](int v, const Eigen::Vector3d& p) { m.V.row(v) = apply(kit.frames[part], p.transpose()).row(0); };
  // The ring below the rim: the loop's neighbours off the loop.
  const Topology topology = build_topology(m);
  std::set<int> ring;
  for (int b : loop)
    for (int k = topology.vv_start[b]; k < topology.vv_start[b + 1]; ++k)
      if (std::find(loop.begin(), loop.end(), topology.vv[k]) == loop.end()) ring.insert(topology.vv[k]);
  int lip = 0, fold = -1, opposite = -1;
  for (int v : ring) place(v, Eigen::Vector3d(0.4 * local(v, 0), 0.4 * local(v, 1), 3)), ++lip;
  for (Eigen::Index v = 0; v < local.rows(); ++v) {
    const Eigen::Vector3d p = local.row(v).transpose();
    if (p.z() < -6 && p.z() > -12 && std::abs(p.y()) < 1 && p.x() > 0 && fold < 0) fold = static_cast<int>(v);
  }
  REQUIRE(lip == kRing);
  REQUIRE(fold >= 0);
  for (Eigen::Index v = 0; v < local.rows(); ++v)
    if (std::abs(local(v, 2) - local(fold, 2)) < 0.5 && local(v, 0) < 0 && std::abs(local(v, 1)) < 2) opposite = static_cast<int>(v);
  REQUIRE(opposite >= 0);
  REQUIRE(edge_face_crossings(m.V, m.F).empty());

  ComponentsOptions options;
  options.add_connectors = false;
  BorderInput without = border_input(kit);
  without.components.erase(without.components.begin() + part);
  auto others = prepare_border_sealing(without, options);
  REQUIRE_MESSAGE(others.has_value(), icomp_test::error_text(others));
  auto difference = [&](const RbfCap& cap) {  // largest height difference to the others' cap over the samples
    double d = 0;
    for (Eigen::Index s = 0; s < others->samples.rows(); ++s)
      d = std::max(d, std::abs(cap.height(others->samples(s, 0), others->samples(s, 1)) -
                               others->cap.height(others->samples(s, 0), others->samples(s, 1))));
    return d;
  };
  auto sound = prepare_border_sealing(border_input(kit), options);
  REQUIRE_MESSAGE(sound.has_value(), icomp_test::error_text(sound));
  CHECK(std::count(sound->folded.begin(), sound->folded.end(), 1) == 0);
  CHECK(difference(sound->cap) > 1.0);  // the lip holds the cap up

  place(fold, Eigen::Vector3d(local(opposite, 0) - 2, local(opposite, 1), local(opposite, 2)));
  REQUIRE(!edge_face_crossings(m.V, m.F).empty());
  auto prepared = prepare_border_sealing(border_input(kit), options);
  REQUIRE_MESSAGE(prepared.has_value(), icomp_test::error_text(prepared));
  CHECK(prepared->folded == std::vector<char>{0, 0, 1, 0});
  for (int k = 0; k < 4; ++k) CHECK(prepared->fold_points[k].empty() == (k != part));  // where it folds, for unfolding_moves
  CHECK(difference(prepared->cap) < 1e-9);  // the cap of the sound parts alone
  CHECK(prepared->cap_crossings == 0);
  auto sealed = seal_border(border_input(kit), *prepared, options);
  REQUIRE_MESSAGE(sealed.has_value(), icomp_test::error_text(sealed));
  CHECK(sealed->folded_components == 1);
}

TEST_CASE("unfolding moves relax a part near where the cap crosses it, never its loop or anything farther") {
  // Tube 0's slot-0 part with a spike one ring below its rim (a vertex pushed 3 mm out and up), as a
  // crease the deformation left; a cap crossing reported at the spike.
  Kit2 kit = make_kit();
  const int part = 0;
  Mesh& m = kit.parts[part].mesh;
  const std::vector<int>& loop = kit.parts[part].loops[0].loop;
  const Topology topology = build_topology(m);
  int spike = -1;
  for (int k = topology.vv_start[loop[0]]; k < topology.vv_start[loop[0] + 1] && spike < 0; ++k)
    if (std::find(loop.begin(), loop.end(), topology.vv[k]) == loop.end()) spike = topology.vv[k];
  REQUIRE(spike >= 0);
  const Eigen::Vector3d original = m.V.row(spike).transpose();
  const Eigen::Vector3d out = Eigen::Vector3d(original.x(), original.y(), 0).normalized();
  m.V.row(spike) = (original + 3 * out + Eigen::Vector3d(0, 0, 1)).transpose();
  const BorderInput in = border_input(kit);
  BorderSealing prepared;
  for (const BorderComponent& component : in.components) prepared.topology.push_back(build_topology(*component.mesh));
  const Eigen::Vector3d at = m.V.row(spike).transpose();
  prepared.crossings.push_back({(kit.frames[part].inverse() * at.homogeneous()).head<3>(), 0.1, part});
  std::vector<std::vector<int>> fixed(in.components.size());
  fixed[part] = loop;
  const double radius = 5;
  const std::vector<VertexMove> moves = unfolding_moves(in, prepared, fixed, radius, 10);
  REQUIRE(!moves.empty());
  bool spike_moved = false;
  for (const VertexMove& mv : moves) {
    CHECK(mv.component == part);
    CHECK(std::find(loop.begin(), loop.end(), mv.vertex) == loop.end());
    CHECK((m.V.row(mv.vertex).transpose() - at).norm() <= radius);
    CHECK(mv.distance == doctest::Approx((mv.position - m.V.row(mv.vertex).transpose()).norm()));
    if (mv.vertex == spike) {
      spike_moved = true;
      // Smoothing takes the spike most of the way back to where its neighbours put it.
      CHECK((mv.position - original).norm() < 0.5 * (at - original).norm());
    }
  }
  CHECK(spike_moved);
  // A fold of the part's own surface near the border (BorderSealing::fold_points) is relaxed alike.
  BorderSealing folded;
  folded.topology = prepared.topology;
  folded.fold_points.resize(in.components.size());
  folded.fold_points[part].push_back(prepared.crossings[0].point);
  const std::vector<VertexMove> fold_moves = unfolding_moves(in, folded, fixed, radius, 10);
  REQUIRE(fold_moves.size() == moves.size());
  for (size_t i = 0; i < moves.size(); ++i) CHECK((fold_moves[i].position - moves[i].position).norm() == 0.0);
  // No crossing, or every vertex near it fixed: nothing moves.
  BorderSealing none;
  none.topology = prepared.topology;
  CHECK(unfolding_moves(in, none, fixed, radius, 10).empty());
  std::vector<std::vector<int>> all_fixed = fixed;
  all_fixed[part].resize(m.num_vertices());
  std::iota(all_fixed[part].begin(), all_fixed[part].end(), 0);
  CHECK(unfolding_moves(in, prepared, all_fixed, radius, 10).empty());
}

TEST_CASE("press fit: a negative clearance makes the prism wall sink into the socket wall by |clearance|") {
  Kit2 kit = make_kit();
  ComponentsOptions options;
  options.connector.clearance = -0.1;
  auto sealed = seal_border(border_input(kit), options);
  REQUIRE_MESSAGE(sealed.has_value(), icomp_test::error_text(sealed));
  auto female = close_component(kit.parts[0].mesh, {&sealed->patches[0]});
  REQUIRE_MESSAGE(female.has_value(), icomp_test::error_text(female));
  auto male = close_component(kit.parts[1].mesh, {&sealed->patches[1]});
  REQUIRE_MESSAGE(male.has_value(), icomp_test::error_text(male));
  const Connector& c = sealed->connector;
  const TriangleTree tree(apply(kit.frames[0].inverse(), female->V), female->F);  // border frame
  const double z = c.z_top + c.bevel + 0.5;
  const Eigen::MatrixXd wall = c.ring(0);
  const Eigen::Index n = wall.rows();
  int edge_points = 0;
  for (Eigen::Index i = 0; i < n; ++i) {
    const Eigen::Vector3d p(wall(i, 0), wall(i, 1), z);
    CHECK(point_inside(tree, p));
    // At a corner of the prism the socket's (smaller) corner is farther: 0.1 / sin(angle / 2).
    const Eigen::Vector2d a = wall.row((i + n - 1) % n).transpose(), b = wall.row(i).transpose(),
                          d = wall.row((i + 1) % n).transpose();
    if (std::abs(planar::orient(a, b, d)) > 1e-9) continue;
    ++edge_points;
    CHECK(std::abs(std::sqrt(tree.closest_point(p).squared_distance) - 0.1) < 0.01);
  }
  CHECK(edge_points >= 6);
}

// Distance from p to the closed polygon P (#P by 2), negative inside.
double signed_polygon_distance(const Eigen::Vector2d& p, const Eigen::MatrixXd& P) {
  std::vector<int> idx(static_cast<size_t>(P.rows()));
  for (size_t i = 0; i < idx.size(); ++i) idx[i] = static_cast<int>(i);
  const double d = planar::distance_to_polygon(p, P, idx);
  return planar::inside_polygon(p, P, idx) ? -d : d;
}

TEST_CASE("every connector kind seals closed solids; sockets and holes are the connector plus the clearance; walls keep min_wall") {
  Kit2 kit = make_kit();
  const BorderInput in = border_input(kit);
  // Each kind as given, and the peg as the build shrinks it for a small cap (4 mm to 2.05 mm: its
  // flat kept four clearances deep) and as it makes it for a part thin below its cap (half as tall).
  struct Case {
    std::string name;
    ConnectorOptions connector;
    int min_turn_degrees = 20;  // turned by at least this much, a keyed male pokes through its socket's wall
  };
  std::vector<Case> cases;
  for (ConnectorKind kind : {ConnectorKind::Prism, ConnectorKind::Peg, ConnectorKind::Pin, ConnectorKind::Magnet}) {
    ConnectorOptions o;
    o.kind = kind;
    cases.push_back({connector_kind_name(kind), o});
  }
  ConnectorOptions small_peg;
  small_peg.kind = ConnectorKind::Peg;
  small_peg = shrunk(small_peg, 0.8 * 0.8 * 0.8);
  REQUIRE(small_peg.peg_flat == doctest::Approx(kPegKeyClearances * small_peg.clearance));  // raised from 0.41 mm
  cases.push_back({"small peg", small_peg, 30});
  ConnectorOptions shallow_peg;
  shallow_peg.kind = ConnectorKind::Peg;
  shallow_peg.peg_depth *= 0.5;
  cases.push_back({"shallow peg", shallow_peg});
  for (const Case& test : cases) {
    const ConnectorKind kind = test.connector.kind;
    CAPTURE(test.name);
    ComponentsOptions options;
    options.connector = test.connector;
    auto sealed = seal_border(in, options);
    REQUIRE_MESSAGE(sealed.has_value(), icomp_test::error_text(sealed));
    REQUIRE(sealed->has_connector);
    const Connector& c = sealed->connector;
    CHECK(c.kind == kind);
    const double clearance = options.connector.clearance, min_wall = options.connector.min_wall;
    std::vector<Mesh> closed;
    for (size_t k = 0; k < kit.parts.size(); ++k) {
      CHECK(sealed->patches[k].role == connection_role(kind, kit.parts[k].slot == 1));
      auto m = close_component(kit.parts[k].mesh, {&sealed->patches[k]});
      REQUIRE_MESSAGE(m.has_value(), icomp_test::error_text(m));
      const WatertightReport r = check_watertight(*m);
      CHECK(r.ok());
      CHECK(r.genus == 0);  // blind holes, never through
      CHECK(r.components == 1);
      closed.push_back(std::move(*m));
    }
    // Every wall face of the hole lies at the clearance outside the matching face of the inserted
    // shape (the male, the pin, the magnet): both ends of each hole edge, from the line of the
    // inserted shape's edge of the same index.
    const Eigen::MatrixXd inserted = c.ring(0), hole = c.ring(clearance);
    const Eigen::Index nr = inserted.rows();
    double worst = 0;
    for (Eigen::Index i = 0; i < nr; ++i) {
      const Eigen::Vector2d a = inserted.row(i).transpose(), b = inserted.row((i + 1) % nr).transpose();
      const Eigen::Vector2d outward = Eigen::Vector2d(b.y() - a.y(), a.x() - b.x()).normalized();  // CCW outline
      for (const Eigen::Index j : {i, (i + 1) % nr})
        worst = std::max(worst, std::abs(outward.dot(hole.row(j).transpose() - a) - clearance));
    }
    CHECK(worst < 0.01);
    // The closed solids themselves: from the connector's axis at mid-depth, a ray towards each
    // hole wall vertex meets the part's surface first at that vertex.
    double lowest = INFINITY, highest = -INFINITY;
    for (const Eigen::Vector2d& q : c.mouth_area_points()) {
      lowest = std::min(lowest, sealed->cap.height(q.x(), q.y()));
      highest = std::max(highest, sealed->cap.height(q.x(), q.y()));
    }
    for (size_t k = 0; k < kit.parts.size(); ++k) {
      const bool slot_b = kit.parts[k].slot == 1;
      if (slot_b && is_keyed(kind)) continue;  // the male: checked against the socket below
      const TriangleTree tree(apply(kit.frames[k].inverse(), closed[k].V), closed[k].F);
      const double end = slot_b ? c.z_top : c.z_floor, mouth = slot_b ? highest : lowest;
      const Eigen::Vector3d axis_point(c.position.x(), c.position.y(), 0.5 * (mouth + end));
      double ray_error = 0;
      for (Eigen::Index i = 0; i < nr; ++i) {
        const Eigen::Vector3d to(hole(i, 0) - c.position.x(), hole(i, 1) - c.position.y(), 0);
        const auto hit = tree.first_hit(axis_point, to.normalized(), 10 * to.norm());
        REQUIRE(hit.has_value());
        ray_error = std::max(ray_error, std::abs(hit->t - to.norm()));
      }
      CHECK(ray_error < 0.01);
      const double expected = kind == ConnectorKind::Pin ? 0.5 * options.connector.pin_length + std::abs(clearance)
                              : kind == ConnectorKind::Magnet ? options.connector.magnet_thickness + std::abs(clearance)
                                                              : (kind == ConnectorKind::Prism ? options.connector.depth : options.connector.peg_depth) +
                                                                    std::abs(clearance);
      CHECK(std::abs(end - mouth) == doctest::Approx(expected).epsilon(1e-9));
      // Walls: every point of the hole's surface (walls and end, sampled densely) keeps min_wall
      // of material to the part's own outer surface.
      const TriangleTree outer(apply(kit.frames[k].inverse(), kit.parts[k].mesh.V), kit.parts[k].mesh.F);
      double thinnest = INFINITY;
      for (Eigen::Index i = 0; i < hole.rows(); ++i)
        for (int l = 0; l <= 10; ++l) {
          const double z = mouth + (end - mouth) * (0.05 + 0.95 * l / 10.0);
          thinnest = std::min(thinnest, std::sqrt(outer.closest_point(Eigen::Vector3d(hole(i, 0), hole(i, 1), z)).squared_distance));
          const Eigen::Vector2d floor = c.position + (l / 10.0) * (hole.row(i).transpose() - c.position);
          thinnest = std::min(thinnest, std::sqrt(outer.closest_point(Eigen::Vector3d(floor.x(), floor.y(), end)).squared_distance));
        }
      CHECK_MESSAGE(thinnest >= min_wall - 0.05, "thinnest wall " << thinnest << " mm");
    }
    // Assembled: a keyed male sits in every socket |clearance| off its walls and top; a pin's or
    // magnet's two holes are coaxial (the axis found on each part's own surface).
    for (size_t a = 0; a < kit.parts.size(); ++a)
      for (size_t b = 0; b < kit.parts.size(); ++b) {
        if (kit.parts[a].slot != 0 || kit.parts[b].slot != 1) continue;
        const Eigen::Matrix4d a_to_b = kit.frames[b] * kit.frames[a].inverse();
        if (is_keyed(kind)) {
          const TriangleTree socket(apply(a_to_b, closed[a].V), closed[a].F);
          const double z = 0.5 * (lowest - c.mouth_chamfer + c.z_top + c.bevel);
          for (Eigen::Index i = 0; i < inserted.rows(); ++i) {
            const Eigen::Vector3d p = apply(kit.frames[b], Eigen::RowVector3d(inserted(i, 0), inserted(i, 1), z)).row(0).transpose();
            CHECK(std::abs(std::sqrt(socket.closest_point(p).squared_distance) - clearance) < 0.01);
            CHECK_FALSE(point_inside(socket, p));
          }
          const Eigen::Vector3d tip = apply(kit.frames[b], Eigen::RowVector3d(c.position.x(), c.position.y(), c.z_top)).row(0).transpose();
          CHECK(std::abs(std::sqrt(socket.closest_point(tip).squared_distance) - std::abs(clearance)) < 0.01);
        } else {
          // Each hole's axis: the centroid of the part's vertices on its end plane inside the hole.
          auto axis_of = [&](size_t k, double end) {
            const Eigen::MatrixXd local = apply(kit.frames[k].inverse(), closed[k].V);
            Eigen::Vector2d sum = Eigen::Vector2d::Zero();
            int n = 0;
            for (Eigen::Index v = 0; v < local.rows(); ++v)
              if (std::abs(local(v, 2) - end) < 1e-9 && signed_polygon_distance(local.row(v).head<2>().transpose(), hole) < 1e-6)
                sum += local.row(v).head<2>().transpose(), ++n;
            REQUIRE(n >= 12);
            return Eigen::Vector2d(sum / n);
          };
          CHECK((axis_of(a, c.z_floor) - axis_of(b, c.z_top)).norm() < 0.01);
        }
      }
    if (is_keyed(kind)) {
      // Keyed: turned about its axis by more than the clearance's play (a few degrees), the male
      // no longer fits its socket: it pokes through the socket's wall somewhere, by over 0.1 mm.
      for (int degrees = test.min_turn_degrees; degrees <= 360 - test.min_turn_degrees; degrees += 2) {
        const double t = degrees * M_PI / 180;
        const Eigen::Matrix2d turn = (Eigen::Matrix2d() << std::cos(t), -std::sin(t), std::sin(t), std::cos(t)).finished();
        double poke = -INFINITY;
        for (Eigen::Index i = 0; i < inserted.rows(); ++i)
          poke = std::max(poke, signed_polygon_distance(c.position + turn * (inserted.row(i).transpose() - c.position), hole));
        CHECK_MESSAGE(poke > 0.1, "turned by " << degrees << "°");
      }
    }
  }
}

TEST_CASE("parts thin a little below their cap on both sides get a peg half as tall, its walls kept, where no full-depth one fits") {
  // Both tubes stay wide for 3.2 mm on either side of the (flat) border and then narrow to an
  // eighth of their radius, a shelf: a 4 mm peg's socket (3.15 mm deep, min_wall beyond) reaches
  // past the shelf on either side, one half as tall does not.
  const TubeRings r0 = {{-14, -6, -4.0, -3.2, -1.5, 0, 1.5, 3.2, 4.0, 6, 14}, {0.5, 0.125, 0.125, 1.0, 1.0, 1.0, 1.0, 1.0, 0.125, 0.125, 0.5}, 5, 0.0};
  const TubeRings r1 = {{-12, -5, -4.0, -3.2, -1, 0, 1, 3.2, 4.0, 5, 12}, {0.6, 0.125, 0.125, 1.05, 1.0, 1.0, 1.0, 1.05, 0.125, 0.125, 0.6}, 5, 0.0};
  Kit2 kit = make_kit(r0, r1);
  const BorderInput in = border_input(kit);
  BuildOptions options;
  options.connector_kind = "peg";
  options.min_connector_size_mm = 3.5;  // a smaller, shallower peg is not what this tests
  options.connector_print_heights = false;
  auto prepared = prepare_border_sealing(in, options.components);
  REQUIRE_MESSAGE(prepared.has_value(), icomp_test::error_text(prepared));
  // Independently of the stage: the full-depth peg fits neither way round.
  ConnectorOptions full = options.components.connector;
  full.kind = ConnectorKind::Peg;
  const BorderInput exchanged = with_sides_exchanged(in);
  const BorderSealing turned = with_sides_exchanged(*prepared);
  CHECK_FALSE(place_border_connector(in, *prepared, options.components.cap, full).has_value());
  CHECK_FALSE(place_border_connector(exchanged, turned, options.components.cap, full).has_value());
  const Expected<BorderSealing> ready(*prepared);
  BorderReport report;
  auto sealed = components_stage_detail::seal_with_largest_connector(in, ready, options, report);
  REQUIRE_MESSAGE(sealed.has_value(), icomp_test::error_text(sealed));
  REQUIRE(sealed->has_connector);
  CHECK(report.connector_kind == "peg");
  CHECK(report.connector_size_mm == doctest::Approx(full.peg_diameter));
  CHECK(report.connector_depth_mm == doctest::Approx(components_stage_detail::kShallowKeyDepth * full.peg_depth));
  bool told = false;
  for (const Problem& w : report.warnings) told = told || w.message.find("half as tall") != std::string::npos;
  CHECK(told);
  // The socket: its depth the male's and the clearance; every point of its walls and floor keeps
  // min_wall to its part's outer surface; every part a closed solid.
  const Connector& c = sealed->connector;
  const Eigen::MatrixXd hole = c.ring(c.clearance);
  double lowest = INFINITY;
  for (const Eigen::Vector2d& q : c.mouth_area_points()) lowest = std::min(lowest, sealed->cap.height(q.x(), q.y()));
  CHECK(lowest - c.z_floor == doctest::Approx(components_stage_detail::kShallowKeyDepth * full.peg_depth + full.clearance).epsilon(1e-9));
  const int female_slot = sealed->male_slot == in.slot_b ? in.slot_a : in.slot_b;
  for (size_t k = 0; k < kit.parts.size(); ++k) {
    check_closed_solid(kit.parts[k].mesh, sealed->patches[k]);
    if (kit.parts[k].slot != female_slot) continue;
    // The socket in the border frame turned for slot_b's side (with_sides_exchanged) is measured in its own frame.
    const Eigen::Matrix4d frame = female_slot == in.slot_a ? kit.frames[k] : exchanged.components[k].frame;
    const TriangleTree outer(apply(frame.inverse(), kit.parts[k].mesh.V), kit.parts[k].mesh.F);
    double thinnest = INFINITY;
    for (Eigen::Index i = 0; i < hole.rows(); ++i)
      for (int l = 0; l <= 10; ++l) {
        const double z = lowest + (c.z_floor - lowest) * (0.05 + 0.95 * l / 10.0);
        thinnest = std::min(thinnest, std::sqrt(outer.closest_point(Eigen::Vector3d(hole(i, 0), hole(i, 1), z)).squared_distance));
        const Eigen::Vector2d floor = c.position + (l / 10.0) * (hole.row(i).transpose() - c.position);
        thinnest = std::min(thinnest, std::sqrt(outer.closest_point(Eigen::Vector3d(floor.x(), floor.y(), c.z_floor)).squared_distance));
      }
    CHECK_MESSAGE(thinnest >= full.min_wall - 0.05, "thinnest wall " << thinnest << " mm");
  }
}

TEST_CASE("a peg's key stays four clearances deep however small it is shrunk, and a shallower key is refused by name") {
  ConnectorOptions o;
  o.kind = ConnectorKind::Peg;
  for (double f = 1; f > 0.3; f *= 0.8) {
    const ConnectorOptions s = shrunk(o, f);
    CAPTURE(f);
    CHECK(s.peg_diameter == doctest::Approx(f * o.peg_diameter));
    CHECK(s.peg_flat >= kPegKeyClearances * o.clearance - 1e-12);
    CHECK(s.peg_flat >= f * o.peg_flat - 1e-12);
    // Turned half a turn, centred in its socket, the peg's round side overlaps the socket's flat by
    // the flat's depth less the clearance: at least three clearances.
    if (validate_connector_options(s, "b")) {
      const Connector c = make_connector(s, Eigen::Vector2d::Zero(), Eigen::Vector2d::UnitX(), 0.05);
      const Eigen::MatrixXd inserted = c.ring(0), hole = c.ring(s.clearance);
      double poke = -INFINITY;
      for (Eigen::Index i = 0; i < inserted.rows(); ++i) poke = std::max(poke, signed_polygon_distance(-inserted.row(i).transpose(), hole));
      CHECK(poke >= (kPegKeyClearances - 1) * s.clearance - 0.01);
    }
  }
  o.peg_flat = 0.5;  // under four clearances of 0.15 mm
  const Status bad = validate_connector_options(o, "tail|torso");
  REQUIRE_FALSE(bad);
  CHECK(bad.error().message.find("tail|torso") != std::string::npos);
  CHECK(bad.error().message.find("too shallow a key") != std::string::npos);
}

TEST_CASE("bad connector parameters and a connector larger than the cap give errors naming the border") {
  Kit2 kit = make_kit();
  const BorderInput in = border_input(kit);
  auto fails_with = [&](ComponentsOptions o, const char* phrase) {
    auto sealed = seal_border(in, o);
    REQUIRE_FALSE(sealed.has_value());
    const std::string message = icomp_test::error_text(sealed);
    CHECK(message.find("'torso|head'") != std::string::npos);
    CHECK_MESSAGE(message.find(phrase) != std::string::npos, message);
  };
  ComponentsOptions o;
  o.connector.size = 40;
  o.connector.depth = 6;
  fails_with(o, "short by");
  o = {};
  o.connector.clearance = 1.5;
  fails_with(o, "absurd");
  o = {};
  o.connector.aspect = std::sqrt(3.0) / 2;
  fails_with(o, "equilateral");
  o = {};
  o.connector.depth = 0.5;
  fails_with(o, "depth");
  o = {};
  o.connector.min_wall = 30;  // fits nowhere in the parts
  auto sealed = seal_border(in, o);
  REQUIRE_FALSE(sealed.has_value());
  CHECK(sealed.error().message.find("'torso|head'") != std::string::npos);
}

TEST_CASE("a frame whose +z points the wrong way, or that sees the loop edge-on, is reported") {
  Kit2 kit = make_kit();
  BorderInput in = border_input(kit);
  std::swap(in.slot_a, in.slot_b);
  auto sealed = seal_border(in, ComponentsOptions{});
  REQUIRE_FALSE(sealed.has_value());
  CHECK(sealed.error().message.find("wrong side") != std::string::npos);
  in = border_input(kit);
  in.components[2].frame = in.components[2].frame * rigid(Eigen::Vector3d::UnitX(), M_PI / 2, Eigen::Vector3d::Zero());
  sealed = seal_border(in, ComponentsOptions{});
  REQUIRE_FALSE(sealed.has_value());
  CHECK(sealed.error().message.find("'torso|head'") != std::string::npos);
  CHECK(sealed.error().message.find("simple polygon") != std::string::npos);
}

TEST_CASE("watertight check reports an open and an inside-out mesh") {
  Mesh tet;
  tet.name = "tet";
  tet.V.resize(4, 3);
  tet.V << 0, 0, 0, 1, 0, 0, 0, 1, 0, 0, 0, 1;
  tet.F.resize(4, 3);
  tet.F << 0, 2, 1, 0, 1, 3, 0, 3, 2, 1, 2, 3;
  WatertightReport r = check_watertight(tet);
  CHECK(r.ok());
  CHECK(r.genus == 0);
  CHECK(std::abs(r.volume - 1.0 / 6) < 1e-15);
  Mesh flipped = tet;
  for (int f = 0; f < 4; ++f) std::swap(flipped.F(f, 1), flipped.F(f, 2));
  r = check_watertight(flipped);
  CHECK_FALSE(r.ok());
  CHECK(r.problems.find("inside out") != std::string::npos);
  Mesh open = tet;
  open.F.conservativeResize(3, 3);
  r = check_watertight(open);
  CHECK_FALSE(r.closed);
  CHECK(r.problems.find("boundary edges") != std::string::npos);
}

TEST_CASE("print scale maps the assembled height to print_height_mm") {
  Eigen::MatrixXd V(2, 3);
  V << 0, -1, 0, 3, 1.5, 2;
  auto s = print_scale_factor(V);
  REQUIRE(s.has_value());
  CHECK(*s == doctest::Approx(80.0 / 2.5).epsilon(1e-15));
  PrintScaleOptions o;
  o.print_height_mm = 120;
  o.up_axis = 2;
  CHECK(*print_scale_factor(V, o) == doctest::Approx(60.0).epsilon(1e-15));
  o.print_height_mm = -1;
  CHECK_FALSE(print_scale_factor(V, o).has_value());
  CHECK_FALSE(print_scale_factor(Eigen::Vector3d(1, 0, 1)).has_value());
}

TEST_CASE("3mf container: stored zip entries with correct CRC-32 and a millimetre model") {
  CHECK(crc32("123456789") == 0xCBF43926u);  // the standard check value
  Mesh tet;
  tet.name = "tet <1>";
  tet.V.resize(4, 3);
  tet.V << 0, 0, 0, 1, 0, 0, 0, 1, 0, 0, 0, 1;
  tet.F.resize(4, 3);
  tet.F << 0, 2, 1, 0, 1, 3, 0, 3, 2, 1, 2, 3;
  auto bytes = threemf_bytes(tet);
  REQUIRE(bytes.has_value());
  const std::string& z = *bytes;
  auto u16 = [&](size_t at) { return static_cast<uint32_t>(static_cast<unsigned char>(z[at])) | static_cast<uint32_t>(static_cast<unsigned char>(z[at + 1])) << 8; };
  auto u32 = [&](size_t at) { return u16(at) | u16(at + 2) << 16; };
  // Walk the local headers independently of the writer.
  size_t at = 0;
  std::vector<std::string> names;
  while (u32(at) == 0x04034b50u) {
    CHECK(u16(at + 8) == 0);  // STORED
    const uint32_t crc = u32(at + 14), size = u32(at + 18), name_len = u16(at + 26), extra = u16(at + 28);
    CHECK(u32(at + 22) == size);
    const std::string name = z.substr(at + 30, name_len), data = z.substr(at + 30 + name_len + extra, size);
    CHECK(crc32(data) == crc);
    names.push_back(name);
    if (name == "3D/3dmodel.model") {
      CHECK(data.find("unit=\"millimeter\"") != std::string::npos);
      CHECK(data.find("name=\"tet &lt;1&gt;\"") != std::string::npos);
      CHECK(data.find("<triangle v1=\"1\" v2=\"2\" v3=\"3\"/>") != std::string::npos);
    }
    at += 30 + name_len + extra + size;
  }
  CHECK(names == std::vector<std::string>{"[Content_Types].xml", "_rels/.rels", "3D/3dmodel.model"});
  CHECK(u32(at) == 0x02014b50u);  // central directory follows
  CHECK(u32(z.size() - 22) == 0x06054b50u);
  CHECK(u16(z.size() - 22 + 10) == 3);
  Mesh bad = tet;
  bad.F(0, 1) = bad.F(0, 0);
  CHECK_FALSE(threemf_bytes(bad).has_value());
}

TEST_CASE("printed pin: a closed genus-0 solid of the pin's diameter and length, its volume the polygonal frustums' and prism's") {
  const int n = 32;
  const double d = 1.75, L = 6.4;
  const Expected<Mesh> pin = printed_pin(d, L, n);
  REQUIRE_MESSAGE(pin, pin.error().message);
  const WatertightReport r = check_watertight(*pin);
  CHECK(r.problems == "");
  CHECK(r.closed);
  CHECK(r.manifold);
  CHECK(r.oriented);
  CHECK(r.genus == 0);
  CHECK(r.components == 1);
  // Regular n-gons of circumradius ρ have area n/2 ρ² sin(2π/n); a frustum between two similar
  // ones, h/3 (A1 + A2 + √(A1 A2)).
  const double c = 0.3, R = d / 2, area = 0.5 * n * std::sin(2 * M_PI / n);
  const double big = area * R * R, small = area * (R - c) * (R - c);
  const double expected = big * (L - 2 * c) + 2 * c / 3 * (big + small + std::sqrt(big * small));
  CHECK(r.volume == doctest::Approx(expected).epsilon(1e-12));
  CHECK(pin->V.col(2).minCoeff() == 0);
  CHECK(pin->V.col(2).maxCoeff() == doctest::Approx(L));
  CHECK(pin->V.leftCols(2).rowwise().norm().maxCoeff() == doctest::Approx(R));
  CHECK_FALSE(printed_pin(0, 5).has_value());
  CHECK_FALSE(printed_pin(1.75, -1).has_value());
}

}  // namespace icomp_tests_components
