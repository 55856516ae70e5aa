// Deformation: rotation fits, clamped cotangent weights, ARAP (§5.2 E_def, §7.3 weights), joint
// shape-preserving refinement of common loops (§5.2) and C1 continuity at the seams (§7.1).
#include <doctest/doctest.h>

#include <cmath>
#include <algorithm>
#include <functional>
#include <limits>
#include <random>
#include <vector>

#include "icomp/core/mesh.hpp"
#include "icomp/deform/arap.hpp"
#include "icomp/deform/c1_continuity.hpp"
#include "icomp/deform/cotangent_weights.hpp"
#include "icomp/deform/fold_guard.hpp"
#include "icomp/deform/joint_refinement.hpp"
#include "icomp/deform/rotation_fit.hpp"
#include "icomp/deform/vertex_distortion.hpp"

// A namespace per suite: the suites compile together (tests/CMakeLists.txt), and each has its own helpers.
namespace icomp_tests_deform {
using namespace icomp;

namespace {

using Section = std::function<Eigen::Vector2d(double theta)>;

Eigen::Vector2d circle(double theta) { return {std::cos(theta), std::sin(theta)}; }

// A closed tube along z: `rings` rings of `segments` vertices from z = 0 to z = length, cross
// section radius·section(θ), closed by an apex below the first and above the last ring. Vertex
// ring·segments + s is segment s of ring `ring`; the apexes come last. Outward oriented.
Mesh tube(int rings, int segments, double length, double radius, const Section& section = circle) {
  Mesh m;
  m.name = "tube";
  m.V.resize(rings * segments + 2, 3);
  for (int r = 0; r < rings; ++r)
    for (int s = 0; s < segments; ++s) {
      const Eigen::Vector2d xy = radius * section(2 * M_PI * s / segments);
      m.V.row(r * segments + s) << xy.x(), xy.y(), length * r / (rings - 1);
    }
  const int bottom = rings * segments, top = bottom + 1;
  m.V.row(bottom) << 0, 0, -0.5 * radius;
  m.V.row(top) << 0, 0, length + 0.5 * radius;
  std::vector<Eigen::Vector3i> faces;
  for (int r = 0; r + 1 < rings; ++r)
    for (int s = 0; s < segments; ++s) {
      const int a = r * segments + s, b = r * segments + (s + 1) % segments;
      const int c = b + segments, d = a + segments;
      faces.emplace_back(a, b, c);
      faces.emplace_back(a, c, d);
    }
  for (int s = 0; s < segments; ++s) {
    faces.emplace_back(bottom, (s + 1) % segments, s);
    faces.emplace_back(top, (rings - 1) * segments + s, (rings - 1) * segments + (s + 1) % segments);
  }
  m.F.resize(static_cast<Eigen::Index>(faces.size()), 3);
  for (size_t f = 0; f < faces.size(); ++f) m.F.row(static_cast<Eigen::Index>(f)) = faces[f].transpose();
  return m;
}

std::vector<int> ring_vertices(int ring, int segments) {
  std::vector<int> ids(segments);
  for (int s = 0; s < segments; ++s) ids[s] = ring * segments + s;
  return ids;
}

Eigen::MatrixXd rows(const Eigen::MatrixXd& V, const std::vector<int>& ids) {
  Eigen::MatrixXd out(static_cast<Eigen::Index>(ids.size()), 3);
  for (size_t k = 0; k < ids.size(); ++k) out.row(static_cast<Eigen::Index>(k)) = V.row(ids[k]);
  return out;
}

Eigen::MatrixXd transformed(const Eigen::MatrixXd& P, const Eigen::Matrix3d& R, const Eigen::Vector3d& s) {
  return ((P * R.transpose()).rowwise() + s.transpose()).eval();
}

// Mean and max of |l' − l| / l over the edges of F.
std::pair<double, double> edge_length_change(const Eigen::MatrixXd& rest, const Eigen::MatrixXd& V,
                                             const Eigen::MatrixXi& F, const std::vector<char>* only = nullptr) {
  double sum = 0, max = 0;
  int count = 0;
  for (Eigen::Index f = 0; f < F.rows(); ++f)
    for (int k = 0; k < 3; ++k) {
      const int a = F(f, k), b = F(f, (k + 1) % 3);
      if (only && (!(*only)[a] || !(*only)[b])) continue;
      const double l0 = (rest.row(a) - rest.row(b)).norm(), l1 = (V.row(a) - V.row(b)).norm();
      const double change = std::abs(l1 - l0) / l0;
      sum += change;
      max = std::max(max, change);
      ++count;
    }
  return {sum / count, max};
}

// The bar of the bending tests: 31 rings of 16, length 6, radius 0.3; the two end rings on each
// side are hard constraints, and the top pair is moved by the rigid motion that ends a quarter
// circle of arc length 6 (so the bar should bend into roughly that arc).
struct BentBar {
  Mesh mesh = tube(31, 16, 6.0, 0.3);
  std::vector<int> hard;
  Eigen::MatrixXd hard_positions;
  double bend_radius = 6.0 / (M_PI / 2);

  BentBar() {
    const Eigen::Matrix3d R = Eigen::AngleAxisd(-M_PI / 2, Eigen::Vector3d::UnitX()).toRotationMatrix();
    const Eigen::Vector3d top_centre(0, 0, 6.0), arc_end(0, bend_radius, bend_radius);
    for (int ring : {0, 1, 29, 30})
      for (int v : ring_vertices(ring, 16)) hard.push_back(v);
    hard_positions = rows(mesh.V, hard);
    for (Eigen::Index k = 32; k < hard_positions.rows(); ++k)
      hard_positions.row(k) = (arc_end + R * (hard_positions.row(k).transpose() - top_centre)).transpose();
  }
};

// Joint refinement scenes: tubes of different cross sections, sizes and resolutions, each placed
// by its own rigid motion; border b is one ring of each tube that has it. A border's local frame
// has the (unmoved) ring centred at the origin in the xy-plane.
struct TubeSpec {
  int rings, segments;
  double length, radius;
  Section section;
  std::vector<int> border_ring;  // per border: the ring index, or -1 when the tube lacks the border
  Eigen::Vector3d axis;          // placement rotation axis (angle = |axis|) and translation
  Eigen::Vector3d shift;
};

struct Scene {
  std::vector<JointMesh> meshes;
  std::vector<Eigen::MatrixXd> common_loops;
  std::vector<LoopBinding> bindings;
  std::vector<int> binding_ring;
};

Eigen::Vector2d ellipse(double theta) { return {1.3 * std::cos(theta), 0.8 * std::sin(theta)}; }
Eigen::Vector2d rounded_square(double theta) { return (1 + 0.12 * std::cos(4 * theta)) * circle(theta); }

std::vector<TubeSpec> three_tubes() {
  return {{25, 24, 4.0, 1.0, circle, {8, 16}, {0.3, -0.2, 0.1}, {0, 0, 0}},
          {21, 32, 3.5, 0.9, ellipse, {7, 14}, {-0.5, 0.4, 0.2}, {3, 1, 0}},
          {25, 28, 4.0, 1.1, rounded_square, {8, -1}, {0.1, 0.6, -0.4}, {-3, 0.5, 1}}};
}

// K points on the closed ring polygon `ring` (#S by 3) at uniform parameter k·S/K (the §5.1 x*).
Eigen::MatrixXd resample_ring(const Eigen::MatrixXd& ring, int K) {
  const Eigen::Index S = ring.rows();
  Eigen::MatrixXd out(K, 3);
  for (int k = 0; k < K; ++k) {
    const double t = static_cast<double>(k) * S / K;
    const Eigen::Index i = static_cast<Eigen::Index>(std::floor(t));
    const double f = t - i;
    out.row(k) = (1 - f) * ring.row(i % S) + f * ring.row((i + 1) % S);
  }
  return out;
}

Scene make_scene(const std::vector<TubeSpec>& specs, const std::vector<int>& K) {
  Scene scene;
  const int num_borders = static_cast<int>(K.size());
  std::vector<std::vector<Eigen::MatrixXd>> correspondence(specs.size());
  std::vector<std::vector<Eigen::MatrixXd>> local(specs.size());
  scene.common_loops.assign(num_borders, Eigen::MatrixXd::Zero(0, 3));
  for (int b = 0; b < num_borders; ++b) scene.common_loops[b] = Eigen::MatrixXd::Zero(K[b], 3);
  std::vector<int> count(num_borders, 0);
  for (size_t m = 0; m < specs.size(); ++m) {
    const TubeSpec& spec = specs[m];
    const Mesh rest = tube(spec.rings, spec.segments, spec.length, spec.radius, spec.section);
    const Eigen::Matrix3d R = Eigen::AngleAxisd(spec.axis.norm(), spec.axis.normalized()).toRotationMatrix();
    JointMesh mesh;
    mesh.name = "tube " + std::to_string(m);
    mesh.V = transformed(rest.V, R, spec.shift);
    mesh.F = rest.F;
    scene.meshes.push_back(mesh);
    correspondence[m].resize(num_borders);
    local[m].resize(num_borders);
    for (int b = 0; b < num_borders; ++b) {
      if (spec.border_ring[b] < 0) continue;
      Eigen::MatrixXd ring = rows(rest.V, ring_vertices(spec.border_ring[b], spec.segments));
      ring.col(2).array() -= rest.V(spec.border_ring[b] * spec.segments, 2);
      local[m][b] = ring;
      correspondence[m][b] = resample_ring(ring, K[b]);
      scene.common_loops[b] += correspondence[m][b];
      ++count[b];
    }
  }
  for (int b = 0; b < num_borders; ++b) scene.common_loops[b] /= count[b];
  for (size_t m = 0; m < specs.size(); ++m)
    for (int b = 0; b < num_borders; ++b) {
      if (specs[m].border_ring[b] < 0) continue;
      auto binding = make_loop_binding(static_cast<int>(m), b, ring_vertices(specs[m].border_ring[b], specs[m].segments),
                                       scene.meshes[m].V, local[m][b], correspondence[m][b], scene.common_loops[b]);
      REQUIRE(binding);
      scene.bindings.push_back(*binding);
      scene.binding_ring.push_back(specs[m].border_ring[b]);
    }
  return scene;
}

// Independent of loop_mismatch: distance of each final loop vertex from R(combination) + s with the
// returned motion, relative to the mesh's rest diagonal.
double worst_loop_gap(const Scene& scene, const JointRefinementResult& result) {
  double worst = 0;
  for (size_t q = 0; q < scene.bindings.size(); ++q) {
    const LoopBinding& binding = scene.bindings[q];
    const Eigen::MatrixXd& loop = result.common_loops[binding.border];
    const double diagonal = bounding_box_diagonal(scene.meshes[binding.mesh].V);
    for (size_t i = 0; i < binding.vertices.size(); ++i) {
      const int k = binding.segment[i], k1 = (k + 1) % static_cast<int>(loop.rows());
      const Eigen::Vector3d point = binding.alpha[i] * loop.row(k).transpose() + (1 - binding.alpha[i]) * loop.row(k1).transpose();
      const Eigen::Vector3d x = result.V[binding.mesh].row(binding.vertices[i]).transpose();
      worst = std::max(worst, (result.motions[q].apply(point) - x).norm() / diagonal);
    }
  }
  return worst;
}

}  // namespace

TEST_CASE("closest_rotation matches the SVD reference on random, planar, rank-deficient and reflected covariances") {
  std::mt19937 rng(7);
  std::normal_distribution<double> normal(0, 1);
  const double spectra[][3] = {{1, 1, 1}, {1, 1, 0}, {1, 0.5, 0.4999999}, {1, 1e-2, 1e-3}, {1, 2e-3, 0},
                               {1, 1e-5, 0}, {1, 0, 0}, {1, 0.3, -0.2}, {1, 1, -1e-3}};
  double worst = 0;
  for (const auto& sigma : spectra)
    for (int t = 0; t < 500; ++t) {
      const Eigen::Vector3d a(normal(rng), normal(rng), normal(rng)), b(normal(rng), normal(rng), normal(rng));
      const Eigen::Matrix3d Q1 = Eigen::AngleAxisd(normal(rng), a.normalized()).toRotationMatrix();
      const Eigen::Matrix3d Q2 = Eigen::AngleAxisd(normal(rng), b.normalized()).toRotationMatrix();
      const Eigen::Matrix3d S = Q1 * Eigen::Vector3d(sigma[0], sigma[1], sigma[2]).asDiagonal() * Q2;
      const Eigen::Matrix3d R = closest_rotation(S);
      CHECK(R.determinant() == doctest::Approx(1.0).epsilon(1e-12));
      worst = std::max(worst, (R - closest_rotation_svd(S)).norm());
    }
  CHECK(worst < 1e-10);  // measured 5e-13
}

TEST_CASE("closest_rotation_near matches the SVD reference from near, far and reflected-side guesses") {
  std::mt19937 rng(11);
  std::normal_distribution<double> normal(0, 1);
  const double spectra[][3] = {{1, 1, 1}, {1, 0.5, 0.2}, {1, 1e-2, 1e-3}, {1, 1e-5, 0}, {1, 0.3, -0.2}, {1, 1, -1e-3}};
  const double guess_angles[] = {1e-6, 1e-3, 0.05, 0.3, 1.5, 3.1};
  double worst = 0;
  for (const auto& sigma : spectra)
    for (double angle : guess_angles)
      for (int t = 0; t < 200; ++t) {
        const Eigen::Vector3d a(normal(rng), normal(rng), normal(rng)), b(normal(rng), normal(rng), normal(rng)),
            d(normal(rng), normal(rng), normal(rng));
        const Eigen::Matrix3d Q1 = Eigen::AngleAxisd(normal(rng), a.normalized()).toRotationMatrix();
        const Eigen::Matrix3d Q2 = Eigen::AngleAxisd(normal(rng), b.normalized()).toRotationMatrix();
        const Eigen::Matrix3d S = Q1 * Eigen::Vector3d(sigma[0], sigma[1], sigma[2]).asDiagonal() * Q2;
        const Eigen::Matrix3d reference = closest_rotation_svd(S);
        const Eigen::Matrix3d guess = reference * Eigen::AngleAxisd(angle, d.normalized()).toRotationMatrix();
        const Eigen::Matrix3d R = closest_rotation_near(S, guess);
        CHECK(R.determinant() == doctest::Approx(1.0).epsilon(1e-12));
        // Where σ2 ≈ σ3 ≈ 0 the best rotation is not unique: compare the objective there.
        const double gap = reference.cwiseProduct(S).sum() - R.cwiseProduct(S).sum();
        CHECK(gap < 1e-12);
        if (sigma[1] > 1e-4) worst = std::max(worst, (R - reference).norm());
      }
  MESSAGE("closest_rotation_near: worst distance to the SVD rotation " << worst);
  CHECK(worst < 1e-10);
}

TEST_CASE("fit_rigid_motion recovers a known rotation and translation, never a reflection") {
  std::mt19937 rng(3);
  std::uniform_real_distribution<double> uniform(-1, 1);
  Eigen::MatrixXd P(40, 3);
  for (Eigen::Index i = 0; i < P.rows(); ++i) P.row(i) << uniform(rng), uniform(rng), uniform(rng);
  const Eigen::Matrix3d R = Eigen::AngleAxisd(2.0, Eigen::Vector3d(1, -2, 0.5).normalized()).toRotationMatrix();
  const Eigen::Vector3d s(0.3, -4, 2);
  const RigidMotion motion = fit_rigid_motion(P, transformed(P, R, s));
  CHECK((motion.R - R).norm() < 1e-12);
  CHECK((motion.s - s).norm() < 1e-12);
  // A mirrored copy: the best proper rotation has det +1.
  Eigen::MatrixXd mirrored = P;
  mirrored.col(2) *= -1;
  CHECK(fit_rigid_motion(P, mirrored).R.determinant() == doctest::Approx(1.0));
}

TEST_CASE("clamped cotangent weights are 1/sqrt(3) on an equilateral fan and stay positive and bounded on slivers") {
  // Hexagon of six equilateral triangles: spokes are interior (two 60° opposite corners), rims boundary.
  Eigen::MatrixXd V(7, 3);
  V.row(0) << 0, 0, 0;
  for (int k = 0; k < 6; ++k) V.row(k + 1) << std::cos(k * M_PI / 3), std::sin(k * M_PI / 3), 0;
  Eigen::MatrixXi F(6, 3);
  for (int k = 0; k < 6; ++k) F.row(k) << 0, k + 1, (k + 1) % 6 + 1;
  const auto w = cotangent_weights(V, F);
  REQUIRE(w);
  for (Eigen::Index e = 0; e < w->E.rows(); ++e) {
    const double expected = w->E(e, 0) == 0 ? 1 / std::sqrt(3.0) : 0.5 / std::sqrt(3.0);
    CHECK(w->w(e) == doctest::Approx(expected).epsilon(1e-12));
  }
  // A sliver pair: opposite angles near 180° give a hugely negative cotangent sum without clamping.
  Eigen::MatrixXd S(4, 3);
  S << 0, 0, 0, 1, 0, 0, 0.5, 1e-9, 0, 0.5, -1e-9, 0;
  Eigen::MatrixXi G(2, 3);
  G << 0, 1, 2, 0, 3, 1;
  const auto ws = cotangent_weights(S, G);
  REQUIRE(ws);
  const double cot_min = 1 / std::tan(M_PI / 180.0);
  for (Eigen::Index e = 0; e < ws->w.size(); ++e) {
    CHECK(ws->w(e) > 0);
    CHECK(ws->w(e) <= cot_min + 1e-9);
  }
}

TEST_CASE("arap leaves the rest pose in place with zero energy when the constraints agree with it") {
  const Mesh bar = tube(11, 12, 3.0, 0.5);
  std::vector<int> hard = ring_vertices(0, 12);
  for (int v : ring_vertices(10, 12)) hard.push_back(v);
  const auto result = arap_deform(bar.V, bar.F, hard, rows(bar.V, hard));
  REQUIRE(result);
  CHECK(result->energy_history.front() < 1e-24);
  CHECK(result->converged);
  CHECK(result->iterations <= 1);
  CHECK((result->V - bar.V).cwiseAbs().maxCoeff() < 1e-12 * bounding_box_diagonal(bar.V));
}

TEST_CASE("arap moves the whole mesh rigidly (to 1e-6 of the diagonal) when the constraints move rigidly") {
  const Mesh bar = tube(11, 12, 3.0, 0.5);
  std::vector<int> hard = ring_vertices(0, 12);
  for (int v : ring_vertices(10, 12)) hard.push_back(v);
  const Eigen::Matrix3d R = Eigen::AngleAxisd(0.7, Eigen::Vector3d(1, 1, 0.2).normalized()).toRotationMatrix();
  const Eigen::Vector3d s(2, -1, 0.5);
  ArapOptions options;
  options.stopping.max_iterations = 2000;
  options.stopping.relative_energy_tolerance = 1e-14;
  const auto result = arap_deform(bar.V, bar.F, hard, transformed(rows(bar.V, hard), R, s), {}, options);
  REQUIRE(result);
  const double error = (result->V - transformed(bar.V, R, s)).rowwise().norm().maxCoeff();
  MESSAGE("rigid: " << result->iterations << " iterations, energy " << result->energy << ", error " << error);
  CHECK(error <= 1e-6 * bounding_box_diagonal(bar.V));
  for (const Eigen::Matrix3d& Ri : result->rotations) CHECK((Ri - R).norm() < 1e-5);
}

TEST_CASE("Anderson-accelerated arap reaches the plain local/global energy in fewer iterations") {
  const BentBar bar;
  ArapOptions accelerated, plain;
  accelerated.stopping.relative_energy_tolerance = plain.stopping.relative_energy_tolerance = 1e-9;
  accelerated.stopping.max_iterations = plain.stopping.max_iterations = 2000;
  plain.stopping.anderson_window = 0;
  const auto a = arap_deform(bar.mesh.V, bar.mesh.F, bar.hard, bar.hard_positions, {}, accelerated);
  const auto p = arap_deform(bar.mesh.V, bar.mesh.F, bar.hard, bar.hard_positions, {}, plain);
  REQUIRE(a);
  REQUIRE(p);
  MESSAGE("bent bar to 1e-9: accelerated " << a->iterations << " iterations, energy " << a->energy << "; plain "
                                           << p->iterations << " iterations, energy " << p->energy);
  CHECK(a->converged);
  CHECK(a->iterations < p->iterations / 2);
  CHECK(a->energy <= p->energy * (1 + 1e-6));
  for (size_t k = 1; k < a->energy_history.size(); ++k) CHECK(a->energy_history[k] <= a->energy_history[k - 1]);
  for (size_t c = 0; c < bar.hard.size(); ++c) CHECK(a->V.row(bar.hard[c]) == bar.hard_positions.row(c));
}

TEST_CASE("arap bends a bar whose end is moved, keeping edge lengths, with non-increasing energy") {
  const BentBar bar;
  ArapOptions options;
  options.stopping.relative_energy_tolerance = 1e-7;
  options.stopping.max_iterations = 500;
  const auto result = arap_deform(bar.mesh.V, bar.mesh.F, bar.hard, bar.hard_positions, {}, options);
  REQUIRE(result);
  const auto& history = result->energy_history;
  for (size_t k = 1; k < history.size(); ++k) CHECK(history[k] <= history[k - 1] * (1 + 1e-12));
  CHECK(history.back() < 0.2 * history[1]);
  // The middle ring should sit near the 45° point of the quarter arc (0, ρ(1 − cos 45°), ρ sin 45°).
  const Eigen::Vector3d middle = rows(result->V, ring_vertices(15, 16)).colwise().mean();
  const Eigen::Vector3d arc_middle(0, bar.bend_radius * (1 - std::sqrt(0.5)), bar.bend_radius * std::sqrt(0.5));
  MESSAGE("bar: " << result->iterations << " iterations (converged " << result->converged << "), middle ring at " << middle.transpose() << ", arc "
                  << arc_middle.transpose());
  CHECK((middle - arc_middle).norm() < 0.1 * 6.0);
  // Edge lengths: ARAP keeps them within a few per cent (the tube's outer side must stretch by about
  // radius/ρ = 8% in pure bending); the linear first step (rotations fixed at identity) is far worse.
  const auto [mean_change, max_change] = edge_length_change(bar.mesh.V, result->V, bar.mesh.F);
  ArapStopping one_step;
  one_step.max_iterations = 1;
  const auto linear = ArapSolver::precompute(bar.mesh.V, bar.mesh.F, {bar.hard, {}, {}})
                          ->solve(bar.hard_positions, bar.mesh.V, {}, one_step);
  REQUIRE(linear);
  const auto [linear_mean, linear_max] = edge_length_change(bar.mesh.V, linear->V, bar.mesh.F);
  MESSAGE("edge length change: arap mean " << mean_change << " max " << max_change << "; linear mean "
                                           << linear_mean << " max " << linear_max);
  CHECK(mean_change < 0.03);
  CHECK(max_change < 0.12);
  CHECK(mean_change < 0.5 * linear_mean);
}

// The direction of the tube's axis near its far end: the mean of ring `rings − 1` minus ring `rings − 3`.
Eigen::Vector3d far_axis(const Eigen::MatrixXd& V, int rings, int segments) {
  return (rows(V, ring_vertices(rings - 1, segments)).colwise().mean() -
          rows(V, ring_vertices(rings - 3, segments)).colwise().mean()).transpose().normalized();
}

// A tube pinned only at its first ring, that ring turned by 30° about x; ARAP options run to convergence.
struct TurnedLimb {
  static constexpr int rings = 30, segments = 16;
  Mesh limb = tube(rings, segments, 6.0, 0.5);
  std::vector<int> rim = ring_vertices(0, segments);
  Eigen::MatrixXd pinned = transformed(rows(limb.V, rim), Eigen::AngleAxisd(30 * M_PI / 180, Eigen::Vector3d::UnitX()).toRotationMatrix(),
                                       Eigen::Vector3d::Zero());
};

ArapOptions converged_arap(double pose_weight) {
  ArapOptions options;
  options.stopping.max_iterations = 300;
  options.stopping.relative_energy_tolerance = 1e-9;
  options.pose_weight = pose_weight;
  return options;
}

TEST_CASE("the pose term keeps a limb pointing where it did when its rim is turned, for a little more strain") {
  // A tube pinned only at its first ring, that ring turned by 30° about x: plain ARAP turns the
  // whole tube with it at no cost. The pose term makes turning cost, so the tube bends back toward
  // its rest direction; the plain ARAP energy of that shape is what the pose costs.
  const TurnedLimb scene;
  const int rings = scene.rings, segments = scene.segments;
  const Mesh& limb = scene.limb;
  const std::vector<int>& rim = scene.rim;
  const Eigen::MatrixXd& pinned = scene.pinned;
  const ArapOptions plain = converged_arap(0), posed = converged_arap(0.03);
  const auto plain_solver = ArapSolver::precompute(limb.V, limb.F, {rim, {}, {}}, {}, plain);
  const auto posed_solver = ArapSolver::precompute(limb.V, limb.F, {rim, {}, {}}, {}, posed);
  REQUIRE(plain_solver);
  REQUIRE(posed_solver);
  const auto free_turn = plain_solver->solve(pinned, limb.V);
  const auto kept = posed_solver->solve(pinned, limb.V);
  REQUIRE(free_turn);
  REQUIRE(kept);
  const Eigen::Vector3d z = Eigen::Vector3d::UnitZ();
  const double plain_angle = std::acos(std::clamp(far_axis(free_turn->V, rings, segments).dot(z), -1.0, 1.0)) * 180 / M_PI;
  const double posed_angle = std::acos(std::clamp(far_axis(kept->V, rings, segments).dot(z), -1.0, 1.0)) * 180 / M_PI;
  const double plain_energy = plain_solver->deformation_energy(free_turn->V);
  const double posed_energy = plain_solver->deformation_energy(kept->V);
  MESSAGE("far end turned " << plain_angle << " deg plain, " << posed_angle << " deg with the pose term; ARAP energy "
                            << plain_energy << " -> " << posed_energy << ", pose term " << kept->pose_energy);
  CHECK(plain_angle == doctest::Approx(30).epsilon(1e-3));  // a rigid turn
  CHECK(plain_energy < 1e-8);
  CHECK(posed_angle < 0.5 * plain_angle);
  CHECK(posed_energy > plain_energy);
  CHECK(posed_energy < 0.02);
  // The objective never rises and holds the pose term, which is ≥ 0 and zero for the plain energy.
  for (size_t k = 1; k < kept->energy_history.size(); ++k)
    CHECK(kept->energy_history[k] <= kept->energy_history[k - 1] * (1 + 1e-12));
  CHECK(kept->pose_energy > 0);
  CHECK(kept->pose_energy < kept->energy);
  CHECK(free_turn->pose_energy == 0);
  // The objective's part without the pose term is an ARAP energy at some rotations: not below the best.
  CHECK(kept->energy - kept->pose_energy >= posed_energy * (1 - 1e-9));
  // The weight must be finite and non-negative.
  ArapOptions bad;
  bad.pose_weight = -0.1;
  CHECK_FALSE(ArapSolver::precompute(limb.V, limb.F, {rim, {}, {}}, {}, bad));
  bad.pose_weight = std::numeric_limits<double>::quiet_NaN();
  CHECK_FALSE(ArapSolver::precompute(limb.V, limb.F, {rim, {}, {}}, {}, bad));
}

TEST_CASE("per-vertex pose weights: uniform ones are the uniform weight, zero is plain ARAP, and only weighted cells keep their pose") {
  const TurnedLimb t;
  const auto uniform = ArapSolver::precompute(t.limb.V, t.limb.F, {t.rim, {}, {}}, {}, converged_arap(0.03));
  auto per_vertex = ArapSolver::precompute(t.limb.V, t.limb.F, {t.rim, {}, {}}, {}, converged_arap(0));
  REQUIRE(uniform);
  REQUIRE(per_vertex);
  const int n = static_cast<int>(t.limb.V.rows());
  CHECK_FALSE(per_vertex->has_pose());
  REQUIRE(per_vertex->set_pose_weights(Eigen::VectorXd::Constant(n, 0.03)));
  CHECK(per_vertex->has_pose());
  const auto a = uniform->solve(t.pinned, t.limb.V);
  const auto b = per_vertex->solve(t.pinned, t.limb.V);
  REQUIRE(a);
  REQUIRE(b);
  CHECK((a->V - b->V).cwiseAbs().maxCoeff() == 0.0);  // the same operations, cell by cell
  CHECK(b->pose_energy == doctest::Approx(a->pose_energy).epsilon(1e-12));
  // All zero: the plain energy, whose rigid turn costs nothing.
  REQUIRE(per_vertex->set_pose_weights(Eigen::VectorXd::Zero(n)));
  CHECK_FALSE(per_vertex->has_pose());
  const auto c = per_vertex->solve(t.pinned, t.limb.V);
  REQUIRE(c);
  CHECK(c->pose_energy == 0);
  CHECK(c->energy < 1e-8);
  // Weight on the far half only: that half keeps pointing along z, and the whole limb turns less than rigidly.
  Eigen::VectorXd far_half = Eigen::VectorXd::Zero(n);
  for (int i = 0; i < n; ++i)
    if (t.limb.V(i, 2) > 3.0) far_half(i) = 0.3;
  REQUIRE(per_vertex->set_pose_weights(far_half));
  const auto d = per_vertex->solve(t.pinned, t.limb.V);
  REQUIRE(d);
  const double angle = std::acos(std::clamp(far_axis(d->V, t.rings, t.segments).dot(Eigen::Vector3d::UnitZ()), -1.0, 1.0)) * 180 / M_PI;
  MESSAGE("far end with pose weight on the far half: " << angle << " deg (30 plain)");
  CHECK(angle < 5.0);
  CHECK(d->pose_energy > 0);
  // Bad weights are errors and leave the solver as it was.
  CHECK_FALSE(per_vertex->set_pose_weights(Eigen::VectorXd::Constant(n - 1, 0.1)));
  Eigen::VectorXd negative = far_half;
  negative(5) = -1;
  CHECK_FALSE(per_vertex->set_pose_weights(negative));
  negative(5) = std::numeric_limits<double>::infinity();
  CHECK_FALSE(per_vertex->set_pose_weights(negative));
  REQUIRE(per_vertex->set_pose_weights(Eigen::VectorXd()));  // back to the uniform option: 0
  CHECK_FALSE(per_vertex->has_pose());
}

TEST_CASE("folded_parts finds the slots whose faces or edges cross, raise_pose_weights weights exactly their vertices") {
  // Slot 0: a square in z = 0; slot 1: a triangle standing through it; slot 2: a square far away
  // touching nothing; slot 3: a triangle sharing a vertex with slot 0 and crossing nothing.
  Eigen::MatrixXd V(12, 3);
  V << 0, 0, 0, 2, 0, 0, 2, 2, 0, 0, 2, 0,        // 0-3 square
      1, 1, -1, 1.2, 1, 1, 0.8, 1.1, 1,           // 4-6 standing triangle: edges 4-5 and 4-6 pierce the square
      10, 0, 0, 12, 0, 0, 12, 2, 0, 10, 2, 0,     // 7-10 far square
      -1, -1, 0;                                  // 11
  Eigen::MatrixXi F(7, 3);
  F << 0, 1, 2, 0, 2, 3, 4, 5, 6, 7, 8, 9, 7, 9, 10, 0, 11, 1, 9, 8, 7;
  F.row(6) << 0, 3, 11;
  Eigen::VectorXi slot(7);
  slot << 0, 0, 1, 2, 2, 3, 3;
  const FoldedParts parts = folded_parts(V, F, slot, 5);
  MESSAGE(parts.crossings << " edge-face crossings");
  CHECK(parts.crossings == static_cast<int>(edge_face_crossings(V, F).size()));
  CHECK(parts.crossings >= 2);
  CHECK(parts.folded == std::vector<char>{1, 1, 0, 0, 0});
  Eigen::VectorXd pose = Eigen::VectorXd::Constant(12, 0.01);
  pose(7) = 0.5;  // a weight already higher stays
  raise_pose_weights(F, slot, parts.folded, 0.1, pose);
  for (int v = 0; v < 12; ++v) {
    CAPTURE(v);
    if (v <= 6) CHECK(pose(v) == 0.1);
    else if (v == 7) CHECK(pose(v) == 0.5);
    else CHECK(pose(v) == 0.01);
  }
  // Apart, nothing is folded.
  Eigen::MatrixXd apart = V;
  for (int v = 4; v <= 6; ++v) apart(v, 2) += 5;
  const FoldedParts none = folded_parts(apart, F, slot, 5);
  CHECK(none.crossings == 0);
  CHECK(none.folded == std::vector<char>(5, 0));
  // One tree refitted from shape to shape counts as a tree built on each.
  TriangleTree tree(apart, F);
  const FoldedParts refitted = folded_parts(V, F, slot, 5, &tree);
  CHECK(refitted.crossings == parts.crossings);
  CHECK(refitted.folded == parts.folded);
  CHECK(folded_parts(apart, F, slot, 5, &tree).crossings == 0);
}

TEST_CASE("blend_near takes the fraction t at the crossings, all of `to` from the radius on, and keeps shared vertices") {
  // Twenty vertices along x; `to` lifts each by 1 in z except vertex 3, which both shapes share.
  Eigen::MatrixXd from(20, 3), to(20, 3);
  for (int v = 0; v < 20; ++v) {
    from.row(v) << v, 0.1 * v, 0;
    to.row(v) << v, 0.1 * v, v == 3 ? 0.0 : 1.0;
  }
  Eigen::MatrixXd near(1, 3);
  near << 5, 0.5, 1;  // at vertex 5 of `to`
  const double radius = 4;
  for (const double t : {0.0, 0.25, 0.5}) {
    CAPTURE(t);
    const Eigen::MatrixXd out = blend_near(from, to, near, radius, t);
    CHECK(out(5, 2) == doctest::Approx(t).epsilon(1e-14));  // at the crossing: the fraction t
    CHECK(out.row(3) == from.row(3));                         // shared: exactly where both have it
    for (int v = 0; v < 20; ++v) {
      CAPTURE(v);
      CHECK(out.row(v).head<2>() == to.row(v).head<2>());     // x, y agree in both shapes: untouched
      const double d = (to.row(v) - near.row(0)).norm();
      if (d >= radius) CHECK(out.row(v) == to.row(v));        // beyond the radius: `to` exactly
      else if (v != 3) CHECK(out(v, 2) == doctest::Approx(1 - (1 - t) * std::pow(1 - d * d / (radius * radius), 2)));
    }
    // Nearer the crossing, farther from `to`.
    for (int v = 5; v < 9; ++v) CHECK(out(v, 2) <= out(v + 1, 2));
  }
  // No points or no radius: `to` as it is.
  CHECK(blend_near(from, to, Eigen::MatrixXd(0, 3), radius, 0.0) == to);
  CHECK(blend_near(from, to, near, 0.0, 0.0) == to);
}

TEST_CASE("relax_part_folds smooths a vertex pushed through its own part back out, never a held vertex, and leaves other folds be") {
  // A closed tube (radius 1, 9 rings of 24); one vertex of ring 4 pushed 2.3 across it, so its
  // faces pass through the opposite wall: a fold within one part (one slot), the deformation's.
  const int rings = 9, segments = 24;
  const Mesh rest = tube(rings, segments, 8.0, 1.0);
  const int pushed = 4 * segments;  // at (1, 0, 4)
  Eigen::MatrixXd V = rest.V;
  V(pushed, 0) -= 2.3;
  const Eigen::VectorXi one_slot = Eigen::VectorXi::Zero(rest.num_faces());
  const size_t crossings = edge_face_crossings(V, rest.F).size();
  REQUIRE(crossings > 0);
  const std::vector<int> held = ring_vertices(0, segments);  // as a loop would be
  const double radius = 0.5;
  const FoldRelaxation r = relax_part_folds(rest.V, V, rest.F, one_slot, held, radius, 3);
  CHECK(r.crossings_before == static_cast<int>(crossings));
  CHECK(r.crossings_after == 0);
  CHECK(edge_face_crossings(r.V, rest.F).empty());
  CHECK(r.vertices > 0);
  CHECK(r.max_move == doctest::Approx((r.V - V).rowwise().norm().maxCoeff()));
  CHECK(r.V.row(pushed).x() > V(pushed, 0) + 0.5);  // back out of the opposite wall
  for (int v : held) CHECK(r.V.row(v) == V.row(v));
  // Only vertices near the crossings (within the radius, at most doubled twice) move.
  std::vector<EdgeFaceCrossing> found = edge_face_crossings(V, rest.F);
  for (int v = 0; v < rest.num_vertices(); ++v) {
    double nearest = std::numeric_limits<double>::infinity();
    for (const EdgeFaceCrossing& c : found) nearest = std::min(nearest, (V.row(v).transpose() - c.point).norm());
    if (nearest > 4 * radius) CHECK(r.V.row(v) == V.row(v));
  }
  // Nothing to do: the rest shape crosses there already (the user's own), the pushed vertex's
  // faces are another part (two components once cut), or the one vertex that would fix it is held.
  CHECK(relax_part_folds(V, V, rest.F, one_slot, held, radius, 3).vertices == 0);
  Eigen::VectorXi two_slots = one_slot;
  for (int f = 0; f < rest.num_faces(); ++f)
    for (int k = 0; k < 3; ++k)
      if (rest.F(f, k) == pushed) two_slots(f) = 1;
  const FoldRelaxation other_part = relax_part_folds(rest.V, V, rest.F, two_slots, held, radius, 3);
  CHECK(other_part.crossings_before == 0);
  CHECK(other_part.V == V);
  std::vector<int> also_pushed = held;
  also_pushed.push_back(pushed);
  const FoldRelaxation stuck = relax_part_folds(rest.V, V, rest.F, one_slot, also_pushed, radius, 3);
  CHECK(stuck.V.row(pushed) == V.row(pushed));
  CHECK(stuck.crossings_after <= stuck.crossings_before);
  CHECK((stuck.vertices == 0) == (stuck.crossings_after == stuck.crossings_before));
}

TEST_CASE("arap counts the cells it fits once (hard vertex, hard neighbours) in every energy it reports") {
  // Rings 0–11 and 19–30 of a bar hard, the top ones bent a quarter turn and widened by 20 %: most
  // cells lie wholly inside the hard rings, and the widened ones hold energy of their own.
  Mesh bar = tube(31, 16, 6.0, 0.3);
  std::vector<int> hard;
  for (int ring = 0; ring < 31; ++ring)
    if (ring < 12 || ring > 18)
      for (int v : ring_vertices(ring, 16)) hard.push_back(v);
  // The hard vertices above the middle turned a quarter turn about the middle, widened by `widen`.
  auto bent_top = [&](double widen) {
    const Eigen::Matrix3d R = Eigen::AngleAxisd(-M_PI / 2, Eigen::Vector3d::UnitX()).toRotationMatrix();
    const Eigen::Vector3d middle(0, 0, 3.0);
    Eigen::MatrixXd P = rows(bar.V, hard);
    for (Eigen::Index k = 0; k < P.rows(); ++k)
      if (P(k, 2) > middle.z()) {
        Eigen::Vector3d p = P.row(k).transpose() - middle;
        p.head<2>() *= widen;
        P.row(k) = (middle + R * p).transpose();
      }
    return P;
  };
  const Eigen::MatrixXd positions = bent_top(1.2);
  auto solver = ArapSolver::precompute(bar.V, bar.F, {hard, {}, {}});
  REQUIRE(solver);
  const auto result = solver->solve(positions, bar.V);
  REQUIRE(result);
  const auto& history = result->energy_history;
  for (size_t k = 1; k < history.size(); ++k) CHECK(history[k] <= history[k - 1] * (1 + 1e-12));
  // Every cell fitted afresh from the identity: the same energy as the solve reported.
  const double fresh = solver->deformation_energy(result->V);
  CHECK(std::abs(result->energy - fresh) <= 1e-9 * fresh);
  // Much of it sits in the widened rings' cells, which no solve can relax: bent alone, the bar's
  // energy is about half (0.0075 against 0.0158).
  const auto bent_only = solver->solve(bent_top(1.0), bar.V);
  REQUIRE(bent_only);
  CHECK(std::abs(bent_only->energy - solver->deformation_energy(bent_only->V)) <= 1e-9 * bent_only->energy);
  CHECK(result->energy > 1.5 * bent_only->energy);
}

TEST_CASE("stiff soft constraints reproduce the hard-constrained result and weak ones deform less") {
  const BentBar bar;
  ArapOptions options;
  options.stopping.relative_energy_tolerance = 1e-9;
  options.stopping.max_iterations = 1000;
  const auto hard = arap_deform(bar.mesh.V, bar.mesh.F, bar.hard, bar.hard_positions, {}, options);
  REQUIRE(hard);
  auto soft_result = [&](double weight) {
    ArapConstraints constraints;
    constraints.soft = bar.hard;
    constraints.soft_weight = Eigen::VectorXd::Constant(static_cast<Eigen::Index>(bar.hard.size()), weight);
    auto solver = ArapSolver::precompute(bar.mesh.V, bar.mesh.F, constraints, {}, options);
    REQUIRE(solver);
    auto r = solver->solve(Eigen::MatrixXd(0, 3), bar.mesh.V, bar.hard_positions);
    REQUIRE(r);
    return r.value();
  };
  const ArapResult stiff = soft_result(1e7), weak = soft_result(1e-2);
  const double diagonal = bounding_box_diagonal(bar.mesh.V);
  CHECK((stiff.V - hard->V).rowwise().norm().maxCoeff() < 1e-3 * diagonal);
  const double stiff_miss = (rows(stiff.V, bar.hard) - bar.hard_positions).rowwise().norm().maxCoeff();
  const double weak_miss = (rows(weak.V, bar.hard) - bar.hard_positions).rowwise().norm().maxCoeff();
  CHECK(stiff_miss < 1e-4 * diagonal);
  CHECK(weak_miss > 100 * stiff_miss);
  for (size_t k = 1; k < weak.energy_history.size(); ++k)
    CHECK(weak.energy_history[k] <= weak.energy_history[k - 1] * (1 + 1e-12));
}

TEST_CASE("raising the painted vertex weights of a region lowers that region's distortion") {
  const BentBar bar;
  const int n = bar.mesh.num_vertices();
  std::vector<char> middle(n, 0);
  Eigen::VectorXd weights = Eigen::VectorXd::Ones(n);
  for (int ring = 10; ring <= 20; ++ring)
    for (int v : ring_vertices(ring, 16)) {
      middle[v] = 1;
      weights(v) = 20;
    }
  ArapOptions options;
  options.stopping.relative_energy_tolerance = 1e-8;
  options.stopping.max_iterations = 1000;
  const auto uniform = arap_deform(bar.mesh.V, bar.mesh.F, bar.hard, bar.hard_positions, {}, options);
  const auto painted = arap_deform(bar.mesh.V, bar.mesh.F, bar.hard, bar.hard_positions, weights, options);
  REQUIRE(uniform);
  REQUIRE(painted);
  const double before = edge_length_change(bar.mesh.V, uniform->V, bar.mesh.F, &middle).first;
  const double after = edge_length_change(bar.mesh.V, painted->V, bar.mesh.F, &middle).first;
  MESSAGE("middle-region mean edge length change: uniform " << before << ", painted " << after);
  CHECK(after < 0.7 * before);
}

TEST_CASE("vertex_distortion is zero under rigid motion, (s - 1)^2 under scaling by s, and sums to the ARAP energy") {
  const Mesh bar = tube(31, 16, 30.0, 1.0);
  const Eigen::Matrix3d R = Eigen::AngleAxisd(0.7, Eigen::Vector3d(1, -2, 0.5).normalized()).toRotationMatrix();
  const Eigen::Vector3d shift(3, -1, 4);
  // A rotation far from symmetric: a rotation fitted the wrong way round (Rᵀ) shows as distortion.
  const Eigen::VectorXd rigid = vertex_distortion(bar.V, transformed(bar.V, R, shift), bar.F);
  CHECK(rigid.maxCoeff() < 1e-12);
  const double s = 1.3;
  const Eigen::VectorXd scaled = vertex_distortion(bar.V, transformed(bar.V, s * R, shift), bar.F);
  CHECK(scaled.minCoeff() == doctest::Approx((s - 1) * (s - 1)).epsilon(1e-9));
  CHECK(scaled.maxCoeff() == doctest::Approx((s - 1) * (s - 1)).epsilon(1e-9));
  // A bend: the per-vertex figures, each times its cell's rest energy, add up to the solver's
  // normalized energy of the same positions (its own rotation fit, its own sum).
  const BentBar bent;
  ArapOptions options;
  options.stopping.max_iterations = 50;
  const auto deformed = arap_deform(bent.mesh.V, bent.mesh.F, bent.hard, bent.hard_positions, {}, options);
  REQUIRE(deformed);
  const Eigen::MatrixXd moved = transformed(deformed->V, R, shift);
  const Eigen::VectorXd d = vertex_distortion(bent.mesh.V, moved, bent.mesh.F);
  const EdgeWeights w = *cotangent_weights(bent.mesh.V, bent.mesh.F);
  Eigen::VectorXd rest_energy = Eigen::VectorXd::Zero(bent.mesh.num_vertices());
  double normalization = 0;
  for (Eigen::Index e = 0; e < w.E.rows(); ++e) {
    const double l = w.w(e) * (bent.mesh.V.row(w.E(e, 0)) - bent.mesh.V.row(w.E(e, 1))).squaredNorm();
    rest_energy(w.E(e, 0)) += l;
    rest_energy(w.E(e, 1)) += l;
    normalization += 2 * l;
  }
  const double summed = d.dot(rest_energy) / normalization;
  const double solver_energy = ArapSolver::precompute(bent.mesh.V, bent.mesh.F, {bent.hard, {}, {}})->deformation_energy(moved);
  MESSAGE("bent bar: distortion summed " << summed << ", solver energy " << solver_energy << ", max " << d.maxCoeff());
  CHECK(summed > 0);
  CHECK(summed == doctest::Approx(solver_energy).epsilon(1e-9));
}

TEST_CASE("arap reports unanchored components, bad weights and bad constraint ids as errors") {
  const Mesh bar = tube(5, 8, 1.0, 0.5);
  CHECK_FALSE(ArapSolver::precompute(bar.V, bar.F, {}));  // nothing anchors the mesh
  CHECK_FALSE(ArapSolver::precompute(bar.V, bar.F, {{-1}, {}, {}}));
  CHECK_FALSE(ArapSolver::precompute(bar.V, bar.F, {{3, 3}, {}, {}}));
  CHECK_FALSE(ArapSolver::precompute(bar.V, bar.F, {{3}, {3}, {}}));
  CHECK_FALSE(ArapSolver::precompute(bar.V, bar.F, {{3}, {}, {}}, Eigen::VectorXd::Zero(bar.num_vertices())));
  // Two disjoint copies, only one constrained.
  Mesh two;
  two.V.resize(2 * bar.V.rows(), 3);
  two.V << bar.V, bar.V.rowwise() + Eigen::RowVector3d(5, 0, 0);
  two.F.resize(2 * bar.F.rows(), 3);
  two.F << bar.F, bar.F.array() + static_cast<int>(bar.V.rows());
  const auto error = ArapSolver::precompute(two.V, two.F, {{0}, {}, {}});
  REQUIRE_FALSE(error);
  CHECK(error.error().message.find("no constraint") != std::string::npos);
  auto solver = ArapSolver::precompute(bar.V, bar.F, {{0, 1}, {}, {}});
  REQUIRE(solver);
  CHECK_FALSE(solver->solve(Eigen::MatrixXd::Zero(3, 3), bar.V));  // wrong row count
}

TEST_CASE("loop projection recovers known segment/alpha combinations and the binding recovers the placement") {
  Eigen::MatrixXd polyline(6, 3);
  for (int k = 0; k < 6; ++k) polyline.row(k) << 2 * std::cos(k * M_PI / 3), std::sin(k * M_PI / 3), 0.1 * k;
  const std::vector<int> segment = {0, 2, 5, 3};
  const std::vector<double> alpha = {0.25, 1.0, 0.6, 0.5};
  const Eigen::MatrixXd points = combination_points(segment, alpha, polyline);
  const auto combination = project_onto_correspondence(points, polyline);
  REQUIRE(combination);
  for (size_t i = 0; i < segment.size(); ++i) {
    const Eigen::RowVector3d again = combination_points({combination->segment[i]}, {combination->alpha[i]}, polyline).row(0);
    CHECK((again - points.row(static_cast<Eigen::Index>(i))).norm() < 1e-12);
  }
  CHECK(combination->segment[0] == 0);
  CHECK(combination->alpha[0] == doctest::Approx(0.25));
  CHECK(combination->segment[2] == 5);
  CHECK(combination->alpha[2] == doctest::Approx(0.6));
  // A loop placed by a known rigid motion: the binding's Procrustes recovers it.
  const Eigen::Matrix3d R = Eigen::AngleAxisd(1.1, Eigen::Vector3d(0, 1, 1).normalized()).toRotationMatrix();
  const Eigen::Vector3d s(1, 2, 3);
  const Eigen::MatrixXd mesh_V = transformed(points, R, s);
  const auto binding = make_loop_binding(0, 0, {0, 1, 2, 3}, mesh_V, points, polyline, polyline);
  REQUIRE(binding);
  CHECK((binding->motion.R - R).norm() < 1e-12);
  CHECK((binding->motion.s - s).norm() < 1e-12);
}

TEST_CASE("joint refinement keeps every loop on its common loop up to rigid motion and beats fixed initial loops") {
  const Scene scene = make_scene(three_tubes(), {40, 36});
  JointRefinementOptions options;
  const auto joint = joint_refinement(scene.meshes, scene.common_loops, scene.bindings, options);
  REQUIRE(joint);
  JointRefinementOptions fixed_options;
  fixed_options.refine_common_loops = false;
  const auto fixed = joint_refinement(scene.meshes, scene.common_loops, scene.bindings, fixed_options);
  REQUIRE(fixed);
  MESSAGE("joint: " << joint->iterations << " iterations (converged " << joint->converged << "), energy "
                    << joint->energy << "; fixed loops: " << fixed->iterations << " iterations, energy " << fixed->energy
                    << "; ratio " << joint->energy / fixed->energy);
  for (size_t b = 0; b < joint->max_loop_mismatch.size(); ++b) {
    MESSAGE("border " << b << " mismatch " << joint->max_loop_mismatch[b]);
    CHECK(joint->max_loop_mismatch[b] <= 1e-6);
  }
  CHECK(worst_loop_gap(scene, *joint) <= 1e-6);
  CHECK(worst_loop_gap(scene, *fixed) <= 1e-6);
  // Fig. 10: refining the common loops preserves shape better than fixing them. These initial loops
  // are already the plain average of the three rings, so the gain is modest (measured 5%).
  CHECK(joint->energy < 0.97 * fixed->energy);
  for (size_t k = 1; k < joint->energy_history.size(); ++k)
    CHECK(joint->energy_history[k] <= joint->energy_history[k - 1] * (1 + 1e-9));
  // The energies reported per mesh are the ARAP energies of the returned shapes.
  double total = 0;
  for (size_t m = 0; m < scene.meshes.size(); ++m) {
    const auto solver = ArapSolver::precompute(scene.meshes[m].V, scene.meshes[m].F, {{0}, {}, {}});
    REQUIRE(solver);
    CHECK(solver->deformation_energy(joint->V[m]) == doctest::Approx(joint->mesh_energy[m]).epsilon(1e-9));
    total += scene.meshes[m].weight * joint->mesh_energy[m];
    CHECK(joint->max_displacement[m] >= joint->mean_displacement[m]);
    CHECK(joint->max_displacement[m] < 0.2);
  }
  CHECK(total == doctest::Approx(joint->deformation_energy).epsilon(1e-12));
  // What is minimized adds the pose term, and takes rotations fitted with it: never below E_def.
  CHECK(joint->energy >= joint->deformation_energy);
  // Gauge: each refined common loop keeps the centroid of its initial version.
  for (size_t b = 0; b < scene.common_loops.size(); ++b)
    CHECK((joint->common_loops[b].colwise().mean() - scene.common_loops[b].colwise().mean()).norm() < 1e-9);
}

TEST_CASE("Anderson-accelerated joint refinement reaches a lower energy in fewer outer steps than plain alternation") {
  const Scene scene = make_scene(three_tubes(), {40, 36});
  JointRefinementOptions accelerated, plain;
  accelerated.relative_energy_tolerance = plain.relative_energy_tolerance = 1e-7;
  accelerated.max_iterations = plain.max_iterations = 60;
  plain.anderson_window = 0;
  const auto a = joint_refinement(scene.meshes, scene.common_loops, scene.bindings, accelerated);
  const auto p = joint_refinement(scene.meshes, scene.common_loops, scene.bindings, plain);
  REQUIRE(a);
  REQUIRE(p);
  MESSAGE("accelerated: " << a->iterations << " steps, energy " << a->energy << "; plain: " << p->iterations
                          << " steps, energy " << p->energy);
  CHECK(a->energy <= p->energy);
  CHECK(a->iterations <= p->iterations);
  // The plain step is the fallback whenever a combination is worse: the energy still never rises.
  for (size_t k = 1; k < a->energy_history.size(); ++k) CHECK(a->energy_history[k] <= a->energy_history[k - 1]);
  for (double mismatch : a->max_loop_mismatch) CHECK(mismatch <= 1e-6);
}

TEST_CASE("joint refinement: raising a region's painted weight lowers that region's displacement") {
  Scene scene = make_scene(three_tubes(), {40, 36});
  const auto plain = joint_refinement(scene.meshes, scene.common_loops, scene.bindings);
  REQUIRE(plain);
  // The ellipse tube's rings within three rings of its first border.
  const int segments = 32, border_ring = 7;
  const int n = static_cast<int>(scene.meshes[1].V.rows());
  Eigen::VectorXd weights = Eigen::VectorXd::Ones(n);
  std::vector<int> region;
  for (int ring = border_ring - 3; ring <= border_ring + 3; ++ring)
    for (int v : ring_vertices(ring, segments)) {
      weights(v) = 10;
      region.push_back(v);
    }
  scene.meshes[1].vertex_weights = weights;
  const auto painted = joint_refinement(scene.meshes, scene.common_loops, scene.bindings);
  REQUIRE(painted);
  auto region_displacement = [&](const JointRefinementResult& r) {
    double sum = 0;
    for (int v : region) sum += (r.V[1].row(v) - scene.meshes[1].V.row(v)).norm();
    return sum / region.size();
  };
  const double before = region_displacement(*plain), after = region_displacement(*painted);
  MESSAGE("region mean displacement: plain " << before << ", painted " << after);
  CHECK(after < 0.8 * before);
  for (double mismatch : painted->max_loop_mismatch) CHECK(mismatch <= 1e-6);
}

TEST_CASE("joint refinement on two threads gives exactly the one-thread result") {
  const Scene scene = make_scene(three_tubes(), {40, 36});
  JointRefinementOptions two;
  two.threads = 2;
  const auto a = joint_refinement(scene.meshes, scene.common_loops, scene.bindings);
  const auto b = joint_refinement(scene.meshes, scene.common_loops, scene.bindings, two);
  REQUIRE(a);
  REQUIRE(b);
  CHECK(a->iterations == b->iterations);
  CHECK(a->energy == b->energy);
  for (size_t m = 0; m < a->V.size(); ++m) CHECK(a->V[m] == b->V[m]);
  for (size_t l = 0; l < a->common_loops.size(); ++l) CHECK(a->common_loops[l] == b->common_loops[l]);
}

// E(X, R) of arap.hpp for positions X (#V by 3) and cell rotations R (#V) as given, not refitted:
// what every block step of the joint refinement minimizes (pose and soft terms left out).
double energy_with_rotations(const ArapSolver& solver, const Eigen::MatrixXd& X, const std::vector<Eigen::Matrix3d>& R) {
  const auto& start = solver.spoke_start();
  const auto& neighbor = solver.spoke_neighbor();
  double sum = 0;
  for (int i = 0; i < solver.num_vertices(); ++i)
    for (int k = start[i]; k < start[i + 1]; ++k) {
      const Eigen::Vector3d d = (X.row(i) - X.row(neighbor[k])).transpose() - R[i] * solver.rest_edge(k);
      sum += solver.vertex_weights()(i) * solver.spoke_weight()[k] * d.squaredNorm();
    }
  return sum / solver.normalization();
}

// Every output of two joint refinements compared with ==.
void check_same_refinement(const JointRefinementResult& a, const JointRefinementResult& b) {
  CHECK(a.energy == b.energy);
  CHECK(a.deformation_energy == b.deformation_energy);
  CHECK(a.mesh_energy == b.mesh_energy);
  CHECK(a.max_displacement == b.max_displacement);
  CHECK(a.mean_displacement == b.mean_displacement);
  CHECK(a.max_loop_mismatch == b.max_loop_mismatch);
  REQUIRE(a.V.size() == b.V.size());
  for (size_t m = 0; m < a.V.size(); ++m) CHECK(a.V[m] == b.V[m]);
  REQUIRE(a.common_loops.size() == b.common_loops.size());
  for (size_t l = 0; l < a.common_loops.size(); ++l) CHECK(a.common_loops[l] == b.common_loops[l]);
  REQUIRE(a.motions.size() == b.motions.size());
  for (size_t q = 0; q < a.motions.size(); ++q) {
    CHECK(a.motions[q].R == b.motions[q].R);
    CHECK(a.motions[q].s == b.motions[q].s);
  }
}

TEST_CASE("the joint refinement solver's steps each lower the energy, and stepping it is the one-call result bit for bit") {
  const Scene scene = make_scene(three_tubes(), {40, 36});
  // The plain alternation for exactly three outer steps (tolerance 0): the steps below are solve()'s.
  JointRefinementOptions options;
  options.anderson_window = 0;
  options.max_iterations = 3;
  options.relative_energy_tolerance = 0;
  auto stepped = JointRefinementSolver::precompute(scene.meshes, scene.common_loops, scene.bindings, options);
  REQUIRE(stepped);
  std::vector<ArapSolver> arap;  // only their cells and weights are read; the constraint is a placeholder
  for (const JointMesh& mesh : scene.meshes) {
    auto solver = ArapSolver::precompute(mesh.V, mesh.F, {{0}, {}, {}}, Eigen::VectorXd(), options.arap);
    REQUIRE(solver);
    arap.push_back(std::move(*solver));
  }
  auto energy = [&] {  // Σ_m w_m E(U_m, R_m) of the solver's state, its cell rotations as they stand
    double total = 0;
    for (size_t m = 0; m < arap.size(); ++m)
      total += scene.meshes[m].weight * energy_with_rotations(arap[m], stepped->V()[m], stepped->rotations()[m]);
    return total;
  };
  const auto deformed = stepped->deform_meshes(options.arap.stopping);
  REQUIRE(deformed);
  CHECK(*deformed == doctest::Approx(energy()).epsilon(1e-12));
  stepped->remove_rigid_drift();
  // Each step minimizes exactly in its block; the slack is for rounding only.
  const double slack = 1 + 1e-12;
  for (int iteration = 0; iteration < options.max_iterations; ++iteration) {
    CAPTURE(iteration);
    const double start = energy();
    REQUIRE(stepped->solve_common_loops());
    const double loops_solved = energy();
    stepped->fit_loop_motions();
    const double motions_fitted = energy();
    stepped->fix_gauge();
    // The gauge moves the common loops and the motions together: no vertex moves, no loop vertex
    // leaves its placement.
    CHECK(energy() == motions_fitted);
    CHECK(worst_loop_gap(scene, stepped->result()) <= 1e-9);
    const auto step = stepped->deform_meshes(options.arap.stopping);
    REQUIRE(step);
    const double after = energy();
    CHECK(*step == doctest::Approx(after).epsilon(1e-12));  // what step (a) reports is the state's energy
    stepped->remove_rigid_drift();
    CHECK(energy() == doctest::Approx(after).epsilon(1e-12));  // a rigid motion of mesh and rotations together
    MESSAGE("outer step " << iteration << " from " << start << ", relative decrease: loops " << 1 - loops_solved / start
                          << ", motions " << 1 - motions_fitted / loops_solved << ", ARAP " << 1 - after / motions_fitted);
    CHECK(loops_solved <= start * slack);
    CHECK(motions_fitted <= loops_solved * slack);
    CHECK(after <= motions_fitted * slack);
    CHECK(after < start);
  }
  const auto one_call = joint_refinement(scene.meshes, scene.common_loops, scene.bindings, options);
  REQUIRE(one_call);
  CHECK(one_call->iterations == options.max_iterations);
  CHECK_FALSE(one_call->converged);
  check_same_refinement(stepped->result(), *one_call);
  // With the default options (Anderson acceleration on), a fresh solver's solve() is joint_refinement.
  auto fresh = JointRefinementSolver::precompute(scene.meshes, scene.common_loops, scene.bindings);
  REQUIRE(fresh);
  const auto solved = fresh->solve();
  const auto direct = joint_refinement(scene.meshes, scene.common_loops, scene.bindings);
  REQUIRE(solved);
  REQUIRE(direct);
  CHECK(solved->iterations == direct->iterations);
  CHECK(solved->converged == direct->converged);
  CHECK(solved->energy_history == direct->energy_history);
  check_same_refinement(*solved, *direct);
}

// Three tubes, each with three rings as borders 0, 1, 2 at heights that differ from tube to tube,
// taken as the cycle of slots P (borders 2 and 0), Q (0 and 1), R (1 and 2) that §7.2 closes.
std::vector<TubeSpec> cycle_tubes() {
  return {{25, 24, 4.0, 1.0, circle, {5, 12, 19}, {0.3, -0.2, 0.1}, {0, 0, 0}},
          {21, 32, 3.5, 0.9, ellipse, {4, 11, 16}, {-0.5, 0.4, 0.2}, {3, 1, 0}},
          {25, 28, 4.4, 1.1, rounded_square, {6, 12, 20}, {0.1, 0.6, -0.4}, {-3, 0.5, 1}}};
}

// Independent of the solver's grouping: pick a mesh for each of P, Q, R, place P's part where it
// is, Q's through border 0 (T_Q = F_P,0 F_Q,0⁻¹), R's through border 1, and measure how far apart
// border 2's common loop lands through R and through P. The worst over all 27 picks, relative to
// the largest rest diagonal.
double worst_cycle_gap(const Scene& scene, const JointRefinementResult& result) {
  auto frame = [&](int m, int b) {
    for (size_t q = 0; q < scene.bindings.size(); ++q)
      if (scene.bindings[q].mesh == m && scene.bindings[q].border == b) {
        Eigen::Isometry3d T = Eigen::Isometry3d::Identity();
        T.linear() = result.motions[q].R;
        T.translation() = result.motions[q].s;
        return T;
      }
    FAIL("no binding");
    return Eigen::Isometry3d::Identity();
  };
  double diagonal = 0, worst = 0;
  const int n = static_cast<int>(scene.meshes.size());
  for (const JointMesh& mesh : scene.meshes) diagonal = std::max(diagonal, bounding_box_diagonal(mesh.V));
  for (int p = 0; p < n; ++p)
    for (int q = 0; q < n; ++q)
      for (int r = 0; r < n; ++r) {
        const Eigen::Isometry3d TQ = frame(p, 0) * frame(q, 0).inverse();
        const Eigen::Isometry3d TR = TQ * frame(q, 1) * frame(r, 1).inverse();
        const Eigen::MatrixXd& loop = result.common_loops[2];
        for (Eigen::Index k = 0; k < loop.rows(); ++k) {
          const Eigen::Vector3d x = loop.row(k).transpose();
          worst = std::max(worst, ((TR * frame(r, 2)) * x - frame(p, 2) * x).norm() / diagonal);
        }
      }
  return worst;
}

TEST_CASE("closing a cycle (§7.2): every pick of three parts closes, loops stay exact, for a little more energy") {
  const Scene scene = make_scene(cycle_tubes(), {40, 40, 40});
  const auto tree = joint_refinement(scene.meshes, scene.common_loops, scene.bindings);
  REQUIRE(tree);
  JointRefinementOptions options;
  options.cycles = {{2, 0, 1}};
  const auto closed = joint_refinement(scene.meshes, scene.common_loops, scene.bindings, options);
  REQUIRE(closed);
  const double open_gap = worst_cycle_gap(scene, *tree), closed_gap = worst_cycle_gap(scene, *closed);
  MESSAGE("worst gap over 27 picks, relative to the diagonal: tree-shaped " << open_gap << ", closed " << closed_gap
                                                                            << "; energy " << tree->deformation_energy << " -> "
                                                                            << closed->deformation_energy);
  CHECK(open_gap > 1e-2);  // the rings sit at other heights in each tube: without §7.2 picks do not close
  CHECK(closed_gap <= 1e-7);
  // Each mesh's loops are still its common loops up to one rigid motion per loop.
  CHECK(worst_loop_gap(scene, *closed) <= 1e-9);
  for (double mismatch : closed->max_loop_mismatch) CHECK(mismatch <= 1e-6);
  // The relative motion between two loops of the cycle is the same in every mesh.
  auto relative = [&](int m, int a, int b) {
    const RigidMotion *A = nullptr, *B = nullptr;
    for (size_t q = 0; q < scene.bindings.size(); ++q) {
      if (scene.bindings[q].mesh == m && scene.bindings[q].border == a) A = &closed->motions[q];
      if (scene.bindings[q].mesh == m && scene.bindings[q].border == b) B = &closed->motions[q];
    }
    REQUIRE((A && B));
    return RigidMotion{A->R.transpose() * B->R, A->R.transpose() * (B->s - A->s)};
  };
  for (int m = 1; m < 3; ++m)
    for (auto [a, b] : {std::pair{0, 1}, std::pair{1, 2}}) {
      CHECK((relative(m, a, b).R - relative(0, a, b).R).norm() <= 1e-9);
      CHECK((relative(m, a, b).s - relative(0, a, b).s).norm() <= 1e-9 * bounding_box_diagonal(scene.meshes[0].V));
    }
  // One group closed; it costs energy: the rings must now sit at the same heights in every tube.
  REQUIRE(closed->cycles.size() == 1);
  CHECK(closed->cycles[0].borders == std::vector<int>{0, 1, 2});
  CHECK(closed->deformation_energy > tree->deformation_energy);
  for (size_t k = 1; k < closed->energy_history.size(); ++k)
    CHECK(closed->energy_history[k] <= closed->energy_history[k - 1] * (1 + 1e-9));
  // Each common loop is handed back near the pose it had (its own frame), not in the cycle's.
  for (int b = 0; b < 3; ++b)
    CHECK((closed->common_loops[b].colwise().mean() - scene.common_loops[b].colwise().mean()).norm() <
          0.05 * bounding_box_diagonal(scene.meshes[0].V));
}

TEST_CASE("with a cycle closed, every step of the alternation still lowers the energy") {
  const Scene scene = make_scene(cycle_tubes(), {40, 40, 40});
  JointRefinementOptions options;
  options.cycles = {{0, 1}, {1, 2}};  // two cycles sharing border 1: closed together
  CHECK(cycle_groups(options.cycles, 3) == std::vector<std::vector<int>>{{0, 1, 2}});
  CHECK(cycle_groups({{0, 2}, {3, 4}}, 5) == std::vector<std::vector<int>>{{0, 2}, {3, 4}});
  options.anderson_window = 0;
  auto solver = JointRefinementSolver::precompute(scene.meshes, scene.common_loops, scene.bindings, options);
  REQUIRE(solver);
  REQUIRE(solver->solve());
  std::vector<ArapSolver> arap;
  for (const JointMesh& mesh : scene.meshes) {
    auto s = ArapSolver::precompute(mesh.V, mesh.F, {{0}, {}, {}}, Eigen::VectorXd(), options.arap);
    REQUIRE(s);
    arap.push_back(std::move(*s));
  }
  auto energy = [&] {
    double total = 0;
    for (size_t m = 0; m < arap.size(); ++m) total += energy_with_rotations(arap[m], solver->V()[m], solver->rotations()[m]);
    return total;
  };
  REQUIRE(solver->close_cycle({0, 1, 2}));
  // Closing keeps the loops on their common loops, with one motion per mesh for all three.
  CHECK(worst_loop_gap(scene, solver->result()) <= 1e-9);
  REQUIRE(solver->deform_meshes(options.arap.stopping));
  const double slack = 1 + 1e-12;
  for (int iteration = 0; iteration < 4; ++iteration) {
    CAPTURE(iteration);
    const double start = energy();
    REQUIRE(solver->solve_common_loops());
    const double loops_solved = energy();
    solver->fit_loop_motions();
    const double motions_fitted = energy();
    solver->fix_gauge();
    CHECK(energy() == doctest::Approx(motions_fitted).epsilon(1e-12));
    REQUIRE(solver->deform_meshes(options.arap.stopping));
    const double after = energy();
    CHECK(loops_solved <= start * slack);
    CHECK(motions_fitted <= loops_solved * slack);
    CHECK(after <= motions_fitted * slack);
    for (int m = 0; m < 3; ++m) {
      const auto& motions = solver->motions();
      std::vector<const RigidMotion*> own;
      for (size_t q = 0; q < scene.bindings.size(); ++q)
        if (scene.bindings[q].mesh == m) own.push_back(&motions[q]);
      for (const RigidMotion* other : own) {
        CHECK(other->R == own.front()->R);
        CHECK(other->s == own.front()->s);
      }
    }
  }
  CHECK(worst_cycle_gap(scene, solver->result()) <= 1e-7);
}

TEST_CASE("joint refinement leaves no rigid drift, so a 1e-14 change of the input changes the result by rounding") {
  // Moving a mesh and its loop placements rigidly changes no energy; unpinned, that drift soaked up
  // rounding differences (5e-6 of the diagonal on the built-in example for a 1e-14 input change).
  const Scene scene = make_scene(three_tubes(), {40, 36});
  Scene nudged = scene;
  std::mt19937 rng(7);
  std::uniform_real_distribution<double> u(-1.0, 1.0);
  for (JointMesh& mesh : nudged.meshes)
    for (Eigen::Index i = 0; i < mesh.V.size(); ++i) mesh.V.data()[i] *= 1 + 1e-14 * u(rng);
  // With the pose term rotations cost energy and only the translation drifts; with the plain
  // energy (pose_weight 0, the default) the rotation does too.
  for (const double pose_weight : {0.03, 0.0}) {
    CAPTURE(pose_weight);
    JointRefinementOptions options;
    options.arap.pose_weight = pose_weight;
    const auto a = joint_refinement(scene.meshes, scene.common_loops, scene.bindings, options);
    const auto b = joint_refinement(nudged.meshes, nudged.common_loops, nudged.bindings, options);
    REQUIRE(a);
    REQUIRE(b);
    for (size_t m = 0; m < scene.meshes.size(); ++m) {
      CAPTURE(m);
      const Eigen::MatrixXd& rest = scene.meshes[m].V;
      const double diagonal = (rest.colwise().maxCoeff() - rest.colwise().minCoeff()).norm();
      CHECK((a->V[m].colwise().mean() - rest.colwise().mean()).norm() < 1e-9 * diagonal);
      if (pose_weight == 0) {
        // Each result sits on its rest pose: the best rigid motion back is the identity.
        const RigidMotion back = fit_rigid_motion(a->V[m], rest);
        CHECK((back.R - Eigen::Matrix3d::Identity()).norm() < 1e-9);
        CHECK(back.s.norm() < 1e-9 * diagonal);
      }
      const double moved = (a->V[m] - b->V[m]).rowwise().norm().maxCoeff() / diagonal;
      MESSAGE("mesh " << m << ": a 1e-14 input change moves the result by " << moved << " of the diagonal");
      CHECK(moved < 1e-9);
    }
  }
}

// The angle (degrees) between the best rigid motions of the vertices `a` and of the vertices `b`
// from rest to V: how far two ends of a part turned against each other.
double relative_turn_degrees(const Eigen::MatrixXd& rest, const Eigen::MatrixXd& V, const std::vector<int>& a,
                             const std::vector<int>& b) {
  const RigidMotion ma = fit_rigid_motion(rows(rest, a), rows(V, a)), mb = fit_rigid_motion(rows(rest, b), rows(V, b));
  return std::acos(std::clamp(((ma.R.transpose() * mb.R).trace() - 1) / 2, -1.0, 1.0)) * 180 / M_PI;
}

// An egg-shaped section: pulled toward the others' symmetric common loop, its ring shifts more on
// one side than on the other.
Eigen::Vector2d egg(double theta) { return (1 + 0.35 * std::cos(theta)) * circle(theta); }

TEST_CASE("joint refinement with the pose term: loops stay exact, the objective never rises, the limbs turn less") {
  // Three limbs with one border each near their base: beyond it each limb is free, as a leg is
  // beyond its rim. Plain ARAP turns the long side against the short one when the rim changes shape.
  std::vector<TubeSpec> specs = three_tubes();
  specs[2].section = egg;
  for (TubeSpec& spec : specs) spec.border_ring = {3};
  const Scene scene = make_scene(specs, {40});
  JointRefinementOptions plain, posed;
  posed.arap.pose_weight = 0.03;
  const auto a = joint_refinement(scene.meshes, scene.common_loops, scene.bindings, plain);
  const auto b = joint_refinement(scene.meshes, scene.common_loops, scene.bindings, posed);
  REQUIRE(a);
  REQUIRE(b);
  for (double mismatch : b->max_loop_mismatch) CHECK(mismatch <= 1e-6);
  CHECK(worst_loop_gap(scene, *b) <= 1e-6);
  for (size_t k = 1; k < b->energy_history.size(); ++k)
    CHECK(b->energy_history[k] <= b->energy_history[k - 1] * (1 + 1e-9));
  CHECK(b->energy > b->deformation_energy);
  double plain_turn = 0, posed_turn = 0;
  for (size_t m = 0; m < specs.size(); ++m) {
    std::vector<int> base, tip;
    for (int r : {0, 1}) for (int v : ring_vertices(r, specs[m].segments)) base.push_back(v);
    for (int r : {specs[m].rings - 2, specs[m].rings - 1}) for (int v : ring_vertices(r, specs[m].segments)) tip.push_back(v);
    const double pa = relative_turn_degrees(scene.meshes[m].V, a->V[m], base, tip);
    const double pb = relative_turn_degrees(scene.meshes[m].V, b->V[m], base, tip);
    MESSAGE("limb " << m << ": tip turned against base " << pa << " deg plain, " << pb << " deg with the pose term; ARAP energy "
                    << a->mesh_energy[m] << " -> " << b->mesh_energy[m]);
    plain_turn += pa;
    posed_turn += pb;
    if (m == 2) {  // the egg: its rim changes most, and plain ARAP turns its tip by more than a degree
      CHECK(pa > 1.0);
      CHECK(pb < 0.5 * pa);
    }
  }
  CHECK(posed_turn < plain_turn);
  // The pose costs ARAP energy: the plain run's shape is not beaten on E_def.
  CHECK(b->deformation_energy >= a->deformation_energy * (1 - 1e-3));
}

TEST_CASE("joint refinement honours per-mesh pose weights, and the fold guard holds a limb's pose with its loop in place") {
  std::vector<TubeSpec> specs = three_tubes();
  specs[2].section = egg;
  for (TubeSpec& spec : specs) spec.border_ring = {3};
  const Scene scene = make_scene(specs, {40});
  const auto plain = joint_refinement(scene.meshes, scene.common_loops, scene.bindings);
  REQUIRE(plain);
  std::vector<int> base, tip;
  for (int r : {0, 1}) for (int v : ring_vertices(r, specs[2].segments)) base.push_back(v);
  for (int r : {specs[2].rings - 2, specs[2].rings - 1}) for (int v : ring_vertices(r, specs[2].segments)) tip.push_back(v);
  const double plain_turn = relative_turn_degrees(scene.meshes[2].V, plain->V[2], base, tip);
  // Pose weight on the egg limb only, in the joint refinement.
  std::vector<JointMesh> guarded = scene.meshes;
  guarded[2].pose_weights = Eigen::VectorXd::Constant(guarded[2].V.rows(), 0.03);
  const auto posed = joint_refinement(guarded, scene.common_loops, scene.bindings);
  REQUIRE(posed);
  for (double mismatch : posed->max_loop_mismatch) CHECK(mismatch <= 1e-6);
  CHECK(posed->energy > posed->deformation_energy);  // the pose term is in the objective
  const double posed_turn = relative_turn_degrees(scene.meshes[2].V, posed->V[2], base, tip);
  // The fold guard's way: the plain result's loop held, the limb solved again with the pose weights.
  const LoopBinding& binding = scene.bindings[2];
  REQUIRE(binding.mesh == 2);
  const auto held = hold_pose(guarded[2].V, guarded[2].F, binding.vertices, plain->V[2], {}, guarded[2].pose_weights, ArapOptions{});
  REQUIRE(held);
  const double held_turn = relative_turn_degrees(scene.meshes[2].V, held->V, base, tip);
  MESSAGE("egg limb tip: " << plain_turn << " deg plain, " << posed_turn << " deg with pose weights in §5.2, " << held_turn
                           << " deg held by the fold guard; ARAP energy " << plain->mesh_energy[2] << ", " << posed->mesh_energy[2]
                           << ", " << held->energy);
  CHECK(posed_turn < 0.5 * plain_turn);
  // With the loop held, part of the turn is the loop's own tilt, which no pose weight undoes; what
  // the weight does undo falls as it rises (the guard's rounds: ×3 each).
  const auto heavier = hold_pose(guarded[2].V, guarded[2].F, binding.vertices, plain->V[2], {},
                                 Eigen::VectorXd::Constant(guarded[2].V.rows(), 0.27), ArapOptions{});
  REQUIRE(heavier);
  const double heavier_turn = relative_turn_degrees(scene.meshes[2].V, heavier->V, base, tip);
  MESSAGE("held with pose weight 0.27: " << heavier_turn << " deg, ARAP energy " << heavier->energy);
  CHECK(held_turn < 0.8 * plain_turn);
  CHECK(heavier_turn < held_turn);
  CHECK(heavier->energy > held->energy);
  double moved = 0;  // the loop vertices stay exactly where §5.2 put them
  for (int v : binding.vertices) moved = std::max(moved, (held->V.row(v) - plain->V[2].row(v)).norm());
  CHECK(moved == 0.0);
  CHECK(held->energy >= plain->mesh_energy[2] * (1 - 1e-3));  // holding the pose costs ARAP energy
  for (size_t k = 1; k < held->energy_history.size(); ++k) CHECK(held->energy_history[k] <= held->energy_history[k - 1] * (1 + 1e-12));
  // Bad pose weights name the mesh.
  guarded[1].pose_weights = Eigen::VectorXd::Constant(3, 0.1);
  const auto bad = joint_refinement(guarded, scene.common_loops, scene.bindings);
  REQUIRE_FALSE(bad);
  CHECK(bad.error().message.find("pose weights") != std::string::npos);
  CHECK_FALSE(hold_pose(guarded[1].V, guarded[1].F, scene.bindings[1].vertices, plain->V[1], {}, guarded[1].pose_weights, ArapOptions{}));
}

TEST_CASE("joint refinement rejects bindings that reuse a vertex, leave the mesh, have alpha outside [0, 1] or bind a border twice") {
  const Scene scene = make_scene(three_tubes(), {40, 36});
  std::vector<LoopBinding> bad = scene.bindings;
  bad.push_back(scene.bindings[0]);
  CHECK_FALSE(joint_refinement(scene.meshes, scene.common_loops, bad));
  bad = scene.bindings;
  bad[0].alpha[3] = 1.5;
  CHECK_FALSE(joint_refinement(scene.meshes, scene.common_loops, bad));
  bad = scene.bindings;
  bad[1].vertices[0] = 1 << 20;
  CHECK_FALSE(joint_refinement(scene.meshes, scene.common_loops, bad));
  bad = scene.bindings;
  bad[0].border = 7;
  CHECK_FALSE(joint_refinement(scene.meshes, scene.common_loops, bad));
  // Two loops of one mesh on one border: the translation elimination assumes one per (mesh, border).
  bool found = false;
  for (size_t q = 0; q < scene.bindings.size() && !found; ++q)
    for (size_t q2 = q + 1; q2 < scene.bindings.size() && !found; ++q2)
      if (scene.bindings[q].mesh == scene.bindings[q2].mesh && scene.bindings[q].border != scene.bindings[q2].border) {
        bad = scene.bindings;
        bad[q2].border = bad[q].border;
        const auto twice = joint_refinement(scene.meshes, scene.common_loops, bad);
        REQUIRE_FALSE(twice);
        CHECK(twice.error().message.find("second loop on this border") != std::string::npos);
        found = true;
      }
  CHECK(found);
}

TEST_CASE("c1 continuity lowers the normal angle across every seam and keeps the loops exact") {
  const Scene scene = make_scene(three_tubes(), {40, 36});
  const auto refined = joint_refinement(scene.meshes, scene.common_loops, scene.bindings);
  REQUIRE(refined);
  const auto c1 = c1_continuity(scene.meshes, scene.bindings, *refined);
  REQUIRE(c1);
  for (size_t b = 0; b < c1->seam_angle_before.size(); ++b) {
    MESSAGE("border " << b << ": seam angle " << c1->seam_angle_before[b] * 180 / M_PI << " deg -> "
                      << c1->seam_angle_after[b] * 180 / M_PI << " deg, mismatch " << c1->max_loop_mismatch[b]);
    CHECK(c1->seam_angle_after[b] < 0.4 * c1->seam_angle_before[b]);  // measured 0.28 and 0.25
    CHECK(c1->max_loop_mismatch[b] <= 1e-6);
  }
  for (size_t m = 0; m < c1->max_change.size(); ++m) {
    MESSAGE("mesh " << m << " max change " << c1->max_change[m]);
    CHECK(c1->max_change[m] < 0.1);
  }
  // Loop vertices did not move at all.
  for (const LoopBinding& binding : scene.bindings)
    for (int v : binding.vertices)
      CHECK((c1->V[binding.mesh].row(v) - refined->V[binding.mesh].row(v)).norm() == 0.0);
}

// The guard's rule on its own, with a stand-in solve: a "shape" is the pose weight it was solved
// with, and the crossings a function of it. Mesh 0 needs 0.25 (0.03 × 3 × 3 = 0.27: three trials,
// each kept), mesh 1 crosses only as much as its input (left be), mesh 2 gets worse with weight
// (tried every round, never kept).
TEST_CASE("fold guard: folded meshes are solved again with 3x the pose weight per trial, and keep only what crosses less") {
  // Three meshes of two faces: face 0 in slot 0, face 1 in slot 1, four vertices.
  const int n = 3;
  std::vector<Eigen::MatrixXi> F(n, (Eigen::MatrixXi(2, 3) << 0, 1, 2, 1, 3, 2).finished());
  std::vector<Eigen::VectorXi> face_slot(n, (Eigen::VectorXi(2) << 0, 1).finished());
  const std::vector<int> num_vertices(n, 4), input = {0, 2, 0};
  auto crossings_of = [](int m, double w) {
    if (m == 0) return w >= 0.25 ? 0 : w >= 0.08 ? 7 : w >= 0.02 ? 9 : 10;
    if (m == 1) return 2;
    return 5 + static_cast<int>(std::round(w / 0.03));
  };
  std::vector<Eigen::MatrixXd> V(n, Eigen::MatrixXd::Zero(4, 3));  // column 0: the weight solved with
  std::vector<std::vector<double>> tried(n);
  auto count = [&](int m, const Eigen::MatrixXd& Vm) {
    FoldedParts p;
    p.crossings = crossings_of(m, Vm(0, 0));
    p.folded = {static_cast<char>(p.crossings > input[m]), 0};  // slot 0 folds; cleared when no worse than the input
    return p;
  };
  auto solve = [&](const std::vector<int>& redo, const std::vector<Eigen::VectorXd>& poses) -> Expected<std::vector<Eigen::MatrixXd>> {
    std::vector<Eigen::MatrixXd> out;
    for (size_t i = 0; i < redo.size(); ++i) {
      REQUIRE(poses[i].size() == 4);
      CHECK(poses[i](3) == 0.0);  // vertex 3 is on slot 1's face only: never raised
      tried[redo[i]].push_back(poses[i](0));
      out.push_back(Eigen::MatrixXd::Constant(4, 3, poses[i](0)));
    }
    return out;
  };
  std::vector<int> kept_meshes;
  auto keep = [&](int m, int, Eigen::MatrixXd shape) {
    kept_meshes.push_back(m);
    V[m] = std::move(shape);
  };
  FoldGuardOptions options;
  options.rounds = 5;
  std::vector<FoldedParts> parts;
  std::vector<FoldGuardState> state(n);
  const Expected<FoldGuardRun> run = run_fold_guard(F, face_slot, num_vertices, input, input, V, options, solve, count, keep, parts, state);
  REQUIRE(run);
  // Mesh 0: 0.03, 0.09, 0.27 (kept each time: 9, 7, 0 crossings), then nothing left to fold.
  REQUIRE(tried[0].size() == 3);
  CHECK(tried[0][0] == doctest::Approx(0.03));
  CHECK(tried[0][1] == doctest::Approx(0.09));
  CHECK(tried[0][2] == doctest::Approx(0.27));
  CHECK(parts[0].crossings == 0);
  CHECK(state[0].weight == doctest::Approx(0.27));
  CHECK(state[0].slots == std::vector<char>{1, 0});
  CHECK(V[0](0, 0) == doctest::Approx(0.27));
  // Mesh 1 crosses only where its input did: never solved. Mesh 2 worsens: its trials go on
  // (each from the one before, 3x) to the last round, none kept.
  CHECK(tried[1].empty());
  REQUIRE(tried[2].size() == 5);
  for (int k = 0; k < 5; ++k) CHECK(tried[2][k] == doctest::Approx(0.03 * std::pow(3.0, k)));
  CHECK(state[2].weight == 0);
  CHECK(parts[2].crossings == 5);
  CHECK(V[2](0, 0) == 0);
  CHECK(kept_meshes == std::vector<int>{0, 0, 0});
  // Totals less the inputs' own: 10 + 0 + 5, then 9 + 5 (mesh 2 keeps its shape), 7 + 5, 0 + 5 twice.
  CHECK(run->totals == std::vector<int>{15, 14, 12, 5, 5, 5});
  CHECK(run->best_round == 3);

  // The guard after §7.1 starts from what the first one gave: mesh 0's first trial there is 3 × 0.27.
  std::fill(tried.begin(), tried.end(), std::vector<double>{});
  std::vector<Eigen::MatrixXd> again(n, Eigen::MatrixXd::Zero(4, 3));  // §7.1 undid it: 10 crossings again
  std::vector<int> allowed = {0, 2, 5};  // what the first guard left
  const Expected<FoldGuardRun> second = run_fold_guard(F, face_slot, num_vertices, input, allowed, again, options, solve, count, keep, parts, state);
  REQUIRE(second);
  REQUIRE(tried[0].size() == 1);
  CHECK(tried[0][0] == doctest::Approx(0.81));
  CHECK(tried[2].empty());  // crosses no more than allowed
  CHECK(second->totals == std::vector<int>{15, 5});

  // rounds = 0: counted, never solved.
  options.rounds = 0;
  std::fill(tried.begin(), tried.end(), std::vector<double>{});
  const Expected<FoldGuardRun> off = run_fold_guard(F, face_slot, num_vertices, input, input, again, options, solve, count, keep, parts, state);
  REQUIRE(off);
  CHECK(off->totals == std::vector<int>{15});
  CHECK(tried[0].empty());
}

}  // namespace icomp_tests_deform
