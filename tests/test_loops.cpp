// §5.1 initial common edge loop: exact recovery of a shared shape, strict order, invariance to each
// loop's starting vertex, local optimality against a direct search, and input errors.
#include <doctest/doctest.h>

#include <array>
#include <cmath>
#include <random>
#include <vector>

#include "icomp/core/topology.hpp"
#include "icomp/loops/common_loop.hpp"
#include "icomp/loops/loop_correspondence.hpp"
#include "icomp/loops/loop_ears.hpp"
#include "icomp/loops/loop_refinement.hpp"
#include "optim_problems/blob_loops.hpp"
#include "test_support.hpp"

// A namespace per suite: the suites compile together (tests/CMakeLists.txt), and each has its own helpers.
namespace icomp_tests_loops {
using namespace icomp;

namespace {

using icomp_problems::blob;

Eigen::MatrixXd rotate_rows(const Eigen::MatrixXd& L, int s) {
  Eigen::MatrixXd R(L.rows(), 3);
  for (Eigen::Index i = 0; i < L.rows(); ++i) R.row(i) = L.row((i + s) % L.rows());
  return R;
}

// Splits edge i of the closed polyline into 1 + (i·seed mod 3) pieces: the same curve, resampled.
Eigen::MatrixXd subdivide(const Eigen::MatrixXd& B, int seed) {
  std::vector<Eigen::RowVector3d> v;
  for (Eigen::Index i = 0; i < B.rows(); ++i) {
    const int pieces = 1 + static_cast<int>((i * seed) % 3);
    for (int j = 0; j < pieces; ++j)
      v.push_back(B.row(i) + (B.row((i + 1) % B.rows()) - B.row(i)) * (static_cast<double>(j) / pieces));
  }
  Eigen::MatrixXd L(static_cast<Eigen::Index>(v.size()), 3);
  for (size_t i = 0; i < v.size(); ++i) L.row(static_cast<Eigen::Index>(i)) = v[i];
  return L;
}

double point_segment_distance(const Eigen::Vector3d& p, const Eigen::Vector3d& a, const Eigen::Vector3d& b) {
  const Eigen::Vector3d ab = b - a;
  const double s = std::min(1.0, std::max(0.0, (p - a).dot(ab) / ab.squaredNorm()));
  return (p - (a + s * ab)).norm();
}
double distance_to_polyline(const Eigen::Vector3d& p, const Eigen::MatrixXd& L) {
  double d = INFINITY;
  for (Eigen::Index i = 0; i < L.rows(); ++i)
    d = std::min(d, point_segment_distance(p, L.row(i), L.row((i + 1) % L.rows())));
  return d;
}

// Independent evaluation of the paper's objective: arclength interpolation from scratch, V_c given.
Eigen::Vector3d at_arclength(const Eigen::MatrixXd& L, double t) {
  const Eigen::Index n = L.rows();
  std::vector<double> s(n + 1, 0.0);
  for (Eigen::Index i = 0; i < n; ++i) s[i + 1] = s[i] + (L.row((i + 1) % n) - L.row(i)).norm();
  double target = (t - std::floor(t)) * s[n];
  for (Eigen::Index i = 0; i < n; ++i)
    if (target <= s[i + 1] || i == n - 1) {
      const double f = s[i + 1] > s[i] ? (target - s[i]) / (s[i + 1] - s[i]) : 0.0;
      return L.row(i).transpose() + f * (L.row((i + 1) % n) - L.row(i)).transpose();
    }
  return L.row(0).transpose();
}
double loop_length(const Eigen::MatrixXd& L) {
  double l = 0;
  for (Eigen::Index i = 0; i < L.rows(); ++i) l += (L.row((i + 1) % L.rows()) - L.row(i)).norm();
  return l;
}
double cyclic_increment(const Eigen::VectorXd& t, int k) {
  const int K = static_cast<int>(t.size());
  const double d = t[(k + 1) % K] - t[k];
  return d - std::floor(d);  // in [0, 1): the increment along the loop direction
}
struct Energies {
  double def = 0, reg = 0;
};
Energies paper_energies(const std::vector<Eigen::MatrixXd>& loops, const std::vector<Eigen::VectorXd>& t,
                        const Eigen::MatrixXd& V) {
  double P = 0;
  for (const auto& L : loops) P = std::max(P, std::pow(loop_length(L), 2));
  const int K = static_cast<int>(V.rows());
  Energies e;
  for (size_t m = 0; m < loops.size(); ++m)
    for (int k = 0; k < K; ++k) {
      const int k1 = (k + 1) % K;
      const Eigen::Vector3d d = at_arclength(loops[m], t[m][k1]) - at_arclength(loops[m], t[m][k]);
      e.def += (d - (V.row(k1) - V.row(k)).transpose()).squaredNorm() / P;
      e.reg += std::pow(cyclic_increment(t[m], k) - 1.0 / K, 2);
    }
  return e;
}
Eigen::MatrixXd mean_points(const std::vector<Eigen::MatrixXd>& loops, const std::vector<Eigen::VectorXd>& t) {
  Eigen::MatrixXd V = Eigen::MatrixXd::Zero(t[0].size(), 3);
  for (size_t m = 0; m < loops.size(); ++m)
    for (Eigen::Index k = 0; k < V.rows(); ++k) V.row(k) += at_arclength(loops[m], t[m][k]).transpose();
  return V / static_cast<double>(loops.size());
}

void check_strict_order(const CommonLoop& c, double epsilon) {
  for (const auto& t : c.t) {
    double total = 0;
    for (Eigen::Index k = 0; k < t.size(); ++k) {
      CHECK(t[k] >= 0.0);
      CHECK(t[k] < 1.0);
      const double d = cyclic_increment(t, static_cast<int>(k));
      CHECK(d >= epsilon * (1 - 1e-6));
      total += d;
    }
    CHECK(total == doctest::Approx(1.0).epsilon(1e-12));  // exactly one turn around the loop
  }
}

std::vector<Eigen::MatrixXd> three_blobs() {
  return {blob(40, 0.15, 0.05, 0.1, 0.3), blob(52, 0.12, 0.08, 0.05, -0.2), blob(47, 0.18, 0.02, 0.12, 0.25)};
}

}  // namespace

TEST_CASE("loops of one shape, resampled with other start vertices, give that shape with E_def ~ 0") {
  const Eigen::MatrixXd B = blob(24, 0.2, 0.1, 0.15, 0.3);
  const std::vector<Eigen::MatrixXd> loops = {rotate_rows(subdivide(B, 1), 5), rotate_rows(subdivide(B, 2), 17),
                                              rotate_rows(subdivide(B, 5), 30)};
  CommonLoopOptions options;
  options.K = 30;
  const auto c = initial_common_loop(loops, options);
  REQUIRE(c);
  CHECK(c->status == SolverStatus::Optimal);
  REQUIRE(c->V_c.rows() == 30);
  // Every common vertex lies on the shape (tolerance 1e-6 of its size ~2) and E_def vanishes.
  for (Eigen::Index k = 0; k < c->V_c.rows(); ++k) CHECK(distance_to_polyline(c->V_c.row(k), B) < 1e-6);
  // Exactly zero up to rounding: each round's barrier solution is polished to its QP's optimum (the
  // barrier alone stopped at E_reg ~ 1e-10 here).
  CHECK(c->E_def < 1e-16);
  CHECK(c->E_reg < 1e-16);
  check_strict_order(*c, options.min_increment_fraction / options.K);
  // The reported x* are on their loops and the energies agree with an independent evaluation.
  const Energies e = paper_energies(loops, c->t, c->V_c);
  CHECK(e.def == doctest::Approx(c->E_def).epsilon(1e-9).scale(1e-12));
  CHECK(e.reg == doctest::Approx(c->E_reg).epsilon(1e-9).scale(1e-12));
}

TEST_CASE("common loop of three different blobs: order holds strictly and energies match the paper's formula") {
  const auto loops = three_blobs();
  const auto c = initial_common_loop(loops);
  REQUIRE(c);
  CHECK(c->status == SolverStatus::Optimal);
  CHECK(c->V_c.rows() == 47);  // auto K: the median vertex count
  check_strict_order(*c, 0.01 / 47);
  for (size_t m = 0; m < loops.size(); ++m)
    for (Eigen::Index k = 0; k < c->V_c.rows(); ++k) {
      CHECK((c->x[m].row(k).transpose() - at_arclength(loops[m], c->t[m][k])).norm() < 1e-9);
    }
  const Energies e = paper_energies(loops, c->t, c->V_c);
  CHECK(e.def == doctest::Approx(c->E_def).epsilon(1e-9));
  CHECK(e.reg == doctest::Approx(c->E_reg).epsilon(1e-9));
  CHECK(c->energy == doctest::Approx(0.9 * e.def + 0.1 * e.reg).epsilon(1e-9));
  // The translation gauge: centroid of V_c = mean centroid of the x*.
  Eigen::RowVector3d mean_x = Eigen::RowVector3d::Zero();
  for (const auto& x : c->x) mean_x += x.colwise().mean() / 3.0;
  CHECK((c->V_c.colwise().mean() - mean_x).norm() < 1e-12);
}

TEST_CASE("rotating a loop's vertex order leaves the common loop unchanged up to a cyclic shift") {
  const auto loops = three_blobs();
  CommonLoopOptions options;
  options.K = 32;
  const auto base = initial_common_loop(loops, options);
  REQUIRE(base);
  for (int which : {0, 1, 2}) {
    CAPTURE(which);
    auto rotated = loops;
    rotated[which] = rotate_rows(loops[which], 7 + 5 * which);
    const auto c = initial_common_loop(rotated, options);
    REQUIRE(c);
    CHECK(c->energy == doctest::Approx(base->energy).epsilon(1e-8));
    double best = INFINITY;
    for (int shift = 0; shift < options.K; ++shift) {
      double worst = 0;
      for (int k = 0; k < options.K; ++k)
        worst = std::max(worst, (c->V_c.row((k + shift) % options.K) - base->V_c.row(k)).norm());
      best = std::min(best, worst);
    }
    CHECK(best < 1e-6);  // loops have size ~2
  }
}

TEST_CASE("two-loop common loop is a local minimum: a fine direct search finds no lower energy") {
  const std::vector<Eigen::MatrixXd> loops = {blob(36, 0.2, 0.05, 0.0, 0.3), rotate_rows(blob(29, 0.1, 0.12, 0.1, -0.3), 9)};
  CommonLoopOptions options;
  options.K = 10;
  const auto c = initial_common_loop(loops, options);
  REQUIRE(c);
  CHECK(c->status == SolverStatus::Optimal);
  const double eps = options.min_increment_fraction / options.K;
  auto total = [&](const std::vector<Eigen::VectorXd>& t) {
    const Energies e = paper_energies(loops, t, mean_points(loops, t));
    return 0.9 * e.def + 0.1 * e.reg;
  };
  auto feasible = [&](const std::vector<Eigen::VectorXd>& t) {
    for (const auto& tm : t) {
      double sum = 0;
      for (int k = 0; k < options.K; ++k) {
        const double d = cyclic_increment(tm, k);
        if (d < eps) return false;
        sum += d;
      }
      if (std::abs(sum - 1) > 1e-9) return false;
    }
    return true;
  };
  // V_c is the least-squares optimum for the solver's T: the mean of the corresponding points.
  CHECK((c->V_c - mean_points(loops, c->t)).lpNorm<Eigen::Infinity>() < 1e-12);
  const double solver_energy = total(c->t);
  CHECK(solver_energy == doctest::Approx(c->energy).epsilon(1e-9));
  // Coordinate search with steps 1e-2 … 1e-7 (in units of the period), crossing segment ends freely.
  std::vector<Eigen::VectorXd> t = c->t;
  double best = solver_energy;
  for (double h = 1e-2; h >= 1e-7; h /= 10)
    for (bool improved = true; improved;) {
      improved = false;
      for (size_t m = 0; m < t.size(); ++m)
        for (int k = 0; k < options.K; ++k)
          for (double sign : {-1.0, 1.0}) {
            auto trial = t;
            trial[m][k] += sign * h;
            trial[m][k] -= std::floor(trial[m][k]);
            if (!feasible(trial)) continue;
            const double v = total(trial);
            if (v < best - 1e-15) {
              best = v;
              t = trial;
              improved = true;
            }
          }
    }
  CHECK(best >= solver_energy - 1e-9 * solver_energy);
}

TEST_CASE("the fixed-segment Hessian is the gradient's derivative, and a loop's block is its block") {
  const std::vector<Eigen::MatrixXd> loops = {blob(9, 0.2, 0.1, 0.1, 0.3), blob(14, 0.1, 0.2, 0.0, -0.2),
                                              rotate_rows(blob(11, 0.3, 0.0, 0.2, 0.1), 4), blob(7, 0.0, 0.1, 0.3, 0.2)};
  CommonLoopOptions options;
  options.K = 12;
  auto s = common_loop_detail::setup(loops, options);
  REQUIRE(s);
  common_loop_detail::Energy& e = *s->energy;
  e.assign_segments(s->t0);  // K = 12 parameters on 7–14 segments: neighbours on one or on different segments
  const Eigen::MatrixXd H(e.hessian());
  // The energy is quadratic while the segments stay fixed, so central differences of the gradient
  // are exact up to rounding (steps small enough to stay inside every segment).
  const double h = 1e-6;
  for (int i = 0; i < H.cols(); ++i) {
    Eigen::VectorXd plus = s->t0, minus = s->t0;
    plus[i] += h;
    minus[i] -= h;
    const Eigen::VectorXd column = (e.gradient(plus) - e.gradient(minus)) / (2 * h);
    CAPTURE(i);
    CHECK((H.col(i) - column).norm() < 1e-6 * H.norm());
  }
  for (int m = 0; m < e.M(); ++m) {
    CAPTURE(m);
    CHECK((e.loop_hessian(m).dense() - H.block(m * e.K(), m * e.K(), e.K(), e.K())).norm() < 1e-12 * H.norm());
  }
}

TEST_CASE("the mean coupling as a low-rank term: the same Hessian and derivatives, the same common loop") {
  // Twelve blobs, each its own shape, size of sampling and start.
  std::vector<Eigen::MatrixXd> loops;
  for (int i = 0; i < 12; ++i)
    loops.push_back(rotate_rows(blob(7 + (5 * i) % 11, 0.05 * (i % 5), 0.04 * (i % 4), 0.1 * (i % 3), 0.3 - 0.05 * i), i % 5));
  CommonLoopOptions options;
  options.K = 10;
  auto s = common_loop_detail::setup(loops, options);
  REQUIRE(s);
  common_loop_detail::Energy& e = *s->energy;
  e.assign_segments(s->t0);
  // hessian() = its blocks alone + U·C·Uᵀ, entry by entry.
  Eigen::MatrixXd U;
  const Eigen::MatrixXd C_inverse = e.mean_coupling_low_rank(1.0, U);
  CHECK(U.cols() == 3 * options.K);
  const Eigen::MatrixXd full(e.hessian()), blocks(e.hessian(false));
  CHECK((full - (blocks + U * C_inverse.inverse() * U.transpose())).cwiseAbs().maxCoeff() < 1e-12 * full.cwiseAbs().maxCoeff());
  // The NLP with the low-rank term passes the derivative check (fixed segments: the energy is then
  // smooth; following them, a step across a segment end changes the tangents).
  {
    const NlpProblem nlp = common_loop_detail::common_loop_problem(s->energy, s->epsilon, true, true);
    auto check = check_derivatives(nlp, s->t0, Eigen::VectorXd::Zero(nlp.num_constraints()));
    REQUIRE_MESSAGE(check, icomp_test::error_text(check));
    CHECK(check->gradient < 1e-6);
    CHECK(check->hessian < 1e-5);
    MESSAGE("derivative check, low-rank Hessian: " << check->hessian);
  }
  // The whole §5.1 solve either way: the same loop and energy (the KKT solves differ by rounding).
  CommonLoopOptions sparse = options, low_rank = options;
  sparse.mean_coupling = CommonLoopOptions::MeanCoupling::Sparse;
  low_rank.mean_coupling = CommonLoopOptions::MeanCoupling::LowRank;
  auto a = initial_common_loop(loops, sparse);
  auto b = initial_common_loop(loops, low_rank);
  REQUIRE(a);
  REQUIRE(b);
  CHECK(a->status == SolverStatus::Optimal);
  CHECK(b->status == SolverStatus::Optimal);
  CHECK(b->energy == doctest::Approx(a->energy).epsilon(1e-8));
  CHECK((b->V_c - a->V_c).cwiseAbs().maxCoeff() < 1e-6);
  MESSAGE("12 loops, K = 10: energy " << a->energy << " sparse, " << b->energy << " low rank; " << a->iterations << " and "
                                      << b->iterations << " iterations");
}

TEST_CASE("a round's polished solution is its QP's KKT point") {
  // Fixed segments make the energy a convex quadratic over boxes and order constraints, so the KKT
  // conditions, checked here from the gradient alone, certify the optimum. The barrier's point is
  // no better: it lies up to ~1e-8 outside its (relaxed) bounds, which buys it ~1e-8 relative.
  const std::vector<Eigen::MatrixXd> loops = {blob(9, 0.2, 0.1, 0.1, 0.3), blob(14, 0.1, 0.2, 0.0, -0.2),
                                              rotate_rows(blob(11, 0.3, 0.0, 0.2, 0.1), 4), blob(7, 0.0, 0.1, 0.3, 0.2)};
  int polished = 0;
  for (const int K : {8, 12, 20}) {
    CAPTURE(K);
    CommonLoopOptions options;
    options.K = K;
    auto s = common_loop_detail::setup(loops, options);
    REQUIRE(s);
    common_loop_detail::Energy& e = *s->energy;
    e.assign_segments(s->t0);
    const NlpProblem nlp = common_loop_detail::common_loop_problem(s->energy, s->epsilon, true);
    const auto r = solve_interior_point(nlp, s->t0, options.solver);
    REQUIRE(r);
    REQUIRE(r->status == SolverStatus::Optimal);
    Eigen::VectorXd t = r->x;
    if (!common_loop_detail::polish_round_solution(e, nlp, *r, s->epsilon, t)) continue;
    ++polished;
    CHECK(e.value(t) <= e.value(r->x) * (1 + 1e-7));
    const Eigen::VectorXd g = e.gradient(t);
    const double tolerance = 1e-9 * e.gradient(s->t0).cwiseAbs().maxCoeff();  // of the start's gradient
    int on_bounds = 0;
    for (Eigen::Index i = 0; i < t.size(); ++i) {
      CAPTURE(i);
      REQUIRE(t[i] >= nlp.x_lower[i]);
      REQUIRE(t[i] <= nlp.x_upper[i]);
      if (t[i] == nlp.x_lower[i]) {
        CHECK(g[i] >= -tolerance);
        ++on_bounds;
      } else if (t[i] == nlp.x_upper[i]) {
        CHECK(g[i] <= tolerance);
        ++on_bounds;
      } else {
        CHECK(std::abs(g[i]) < tolerance);
      }
    }
    MESSAGE("K = " << K << ": " << on_bounds << " parameters on segment ends; energy " << e.value(t)
                   << " against the barrier's " << e.value(r->x));
    CHECK(common_loop_detail::parameters_ordered(e, t));
  }
  CHECK(polished == 3);
}

TEST_CASE("segment-switch moves never raise the energy and lower it on coarse loops, keeping the order") {
  // Coarse loops (6–20 vertices) against a finer common loop, where parameters sit on vertices
  // and one-parameter slides stop short (FourLeg's ear borders are like this).
  std::mt19937 rng(51);
  std::uniform_real_distribution<double> u(-1.0, 1.0);
  int lowered = 0;
  for (int trial = 0; trial < 8; ++trial) {
    CAPTURE(trial);
    std::vector<Eigen::MatrixXd> loops;
    for (int m = 0; m < 6 + trial; ++m) {
      const int n = 6 + static_cast<int>(std::abs(u(rng)) * 14);
      loops.push_back(rotate_rows(blob(n, 0.25 * u(rng), 0.2 * u(rng), 0.3 * u(rng), 0.4 * u(rng)), m % n));
    }
    CommonLoopOptions plain;
    plain.K = 14;
    plain.switch_band = 0;
    CommonLoopOptions moves = plain;
    moves.switch_band = 0.25;
    const auto a = initial_common_loop(loops, plain), b = initial_common_loop(loops, moves);
    REQUIRE(a);
    REQUIRE(b);
    CHECK(a->switch_moves == 0);
    CHECK(b->status == SolverStatus::Optimal);
    CHECK(b->energy <= a->energy * (1 + 1e-12));
    if (b->energy < a->energy * (1 - 1e-4)) ++lowered;
    check_strict_order(*b, plain.min_increment_fraction / plain.K);
    // The reported energy is the paper's, evaluated independently at the reported parameters.
    const Energies p = paper_energies(loops, b->t, b->V_c);
    CHECK(b->energy == doctest::Approx(0.9 * p.def + 0.1 * p.reg).epsilon(1e-9));
  }
  CHECK(lowered >= 6);  // 8 of 8 here
}

TEST_CASE("common loop input errors name the offending loop") {
  CHECK_FALSE(initial_common_loop({}));
  const Eigen::MatrixXd good = blob(20, 0.1, 0.1, 0, 0);
  Eigen::MatrixXd two(2, 3);
  two << 0, 0, 0, 1, 0, 0;
  const auto few = initial_common_loop({good, two});
  REQUIRE_FALSE(few);
  CHECK(few.error().message.find("loop 1") != std::string::npos);
  const auto degenerate = initial_common_loop({good, good, Eigen::MatrixXd::Ones(5, 3)});
  REQUIRE_FALSE(degenerate);
  CHECK(degenerate.error().message.find("loop 2") != std::string::npos);
  CHECK(degenerate.error().message.find("degenerate") != std::string::npos);
  CommonLoopOptions options;
  options.K = 2;
  const auto small = initial_common_loop({good, good}, options);
  REQUIRE_FALSE(small);
  CHECK(small.error().message.find("too small") != std::string::npos);
}

TEST_CASE("loop correspondence: a vertex on a common-loop parameter, off by rounding, still finds its pair") {
  // Unit square loop (arclength parameters 0, 0.25, 0.5, 0.75) and K = 4 parameters exactly on
  // the vertices but one ulp off either way, as a clamp to a segment end leaves them.
  Eigen::MatrixXd square(4, 3);
  square << 0, 0, 0, 1, 0, 0, 1, 1, 0, 0, 1, 0;
  for (const double nudge : {-1.0, 0.0, 1.0}) {
    Eigen::VectorXd t(4);
    for (int k = 0; k < 4; ++k) t[k] = std::nextafter(0.25 * k, 0.25 * k + nudge);
    if (t[0] < 0) t[0] += 1;  // parameters live in [0, 1)
    const auto c = correspond_by_arclength(square, t, "square");
    REQUIRE(c);
    for (int i = 0; i < 4; ++i) {
      // Vertex i is common vertex i (weight 1 on k = i) or the end of gap i - 1 (weight 0 on k = i - 1).
      const bool own = c->segment[i] == i && std::abs(c->alpha[i] - 1) < 1e-12;
      const bool previous_end = c->segment[i] == (i + 3) % 4 && std::abs(c->alpha[i]) < 1e-12;
      CHECK_MESSAGE((own || previous_end), "vertex " << i << " nudge " << nudge << ": k " << c->segment[i] << " alpha " << c->alpha[i]);
    }
  }
  // A midpoint: halfway along the first gap.
  Eigen::MatrixXd octagon(8, 3);
  for (int j = 0; j < 4; ++j) {
    octagon.row(2 * j) = square.row(j);
    octagon.row(2 * j + 1) = (square.row(j) + square.row((j + 1) % 4)) / 2;
  }
  Eigen::VectorXd t(4);
  t << 0, 0.25, 0.5, 0.75;
  const auto mid = correspond_by_arclength(octagon, t, "octagon");
  REQUIRE(mid);
  CHECK(mid->segment[1] == 0);
  CHECK(mid->alpha[1] == doctest::Approx(0.5));
  // Parameters out of cyclic order (two turns) are refused, naming the loop.
  t << 0, 0.75, 0.5, 0.25;
  const auto bad = correspond_by_arclength(square, t, "mesh a, border b");
  REQUIRE_FALSE(bad);
  CHECK(bad.error().message.find("mesh a, border b") != std::string::npos);
  CHECK(bad.error().message.find("not increasing") != std::string::npos);
}

// A closed tube (rings of `ring` vertices at z = 0..rings-1, capped by two poles); faces below z = 1
// are slot 0. The loop is ring 1, counter-clockwise seen from +z.
static Mesh ring_tube(int ring, int rings, Eigen::VectorXi& face_slot, std::vector<int>& loop) {
  Mesh m;
  m.name = "tube";
  m.V.resize(ring * rings + 2, 3);
  for (int k = 0; k < rings; ++k)
    for (int j = 0; j < ring; ++j)
      m.V.row(k * ring + j) << std::cos(2 * M_PI * j / ring), std::sin(2 * M_PI * j / ring), k;
  const int bottom = ring * rings, top = bottom + 1;
  m.V.row(bottom) << 0, 0, -1;
  m.V.row(top) << 0, 0, rings;
  std::vector<std::array<int, 4>> faces;
  for (int j = 0; j < ring; ++j) {
    const int j1 = (j + 1) % ring;
    faces.push_back({bottom, j1, j, 0});
    for (int k = 0; k + 1 < rings; ++k) {
      const int a = k * ring + j, b = k * ring + j1, c = (k + 1) * ring + j1, d = (k + 1) * ring + j;
      faces.push_back({a, b, c, k < 1 ? 0 : 1});
      faces.push_back({a, c, d, k < 1 ? 0 : 1});
    }
    faces.push_back({top, (rings - 1) * ring + j, (rings - 1) * ring + j1, 1});
  }
  m.F.resize(static_cast<Eigen::Index>(faces.size()), 3);
  face_slot.resize(static_cast<Eigen::Index>(faces.size()));
  for (size_t f = 0; f < faces.size(); ++f) {
    m.F.row(f) << faces[f][0], faces[f][1], faces[f][2];
    face_slot(f) = faces[f][3];
  }
  for (int j = 0; j < ring; ++j) loop.push_back(ring + j);
  return m;
}

TEST_CASE("loop refinement puts every common-loop vertex on the loop and keeps the mesh a closed manifold") {
  Eigen::VectorXi face_slot;
  std::vector<int> loop;
  Mesh mesh = ring_tube(8, 3, face_slot, loop);
  const int nv = mesh.num_vertices(), nf = mesh.num_faces();
  // K = 20 common-loop vertices; loop vertex i sits at u = 2.5 i (+0.3 at vertex 0's successor's
  // side), so between consecutive loop vertices lie 2 or 3 common-loop vertices.
  const int K = 20;
  LoopBinding binding;
  binding.vertices = loop;
  for (int i = 0; i < 8; ++i) {
    const double u = 2.5 * i + 0.25;
    binding.segment.push_back(static_cast<int>(std::floor(u)));
    binding.alpha.push_back(1.0 - (u - std::floor(u)));
  }
  Eigen::VectorXd weights = Eigen::VectorXd::LinSpaced(nv, 1.0, 2.0);
  auto added = refine_loop_at_common_vertices(mesh, face_slot, weights, binding, K);
  REQUIRE_MESSAGE(added, icomp_test::error_text(added));
  // Per two loop edges (5 common-loop vertices at t = 0.3, 0.7 | 0.1, 0.5, 0.9 along the edges)
  // three are inserted and two, within a quarter edge of an end, move that end onto themselves.
  const int moved = 8;
  CHECK(*added == K - moved);
  CHECK(mesh.num_vertices() == nv + K - moved);
  CHECK(mesh.num_faces() == nf + 2 * (K - moved));
  CHECK(face_slot.size() == mesh.num_faces());
  CHECK(weights.size() == mesh.num_vertices());
  REQUIRE(binding.vertices.size() == 8 + static_cast<size_t>(K - moved));
  // Each common-loop vertex appears once, bound exactly (α = 1), in increasing cyclic order, and
  // no loop edge is shorter than a quarter of an original one (no slivers).
  std::vector<int> exact;
  for (size_t i = 0; i < binding.vertices.size(); ++i)
    if (binding.alpha[i] == 1.0) exact.push_back(binding.segment[i]);
  REQUIRE(exact.size() == static_cast<size_t>(K));
  for (int k = 0; k < K; ++k) CHECK(exact[k] == (exact[0] + k) % K);
  const double edge = 2 * std::sin(M_PI / 8);
  for (size_t i = 0; i < binding.vertices.size(); ++i)
    CHECK((mesh.V.row(binding.vertices[i]) - mesh.V.row(binding.vertices[(i + 1) % binding.vertices.size()])).norm() >=
          0.25 * edge - 1e-12);
  // New vertices lie on the ring (the loop edges' chords), the mesh is still closed and manifold,
  // and the loop still separates slot 0 from slot 1 with every loop edge a mesh edge.
  const ManifoldReport r = check_manifold(mesh, build_topology(mesh));
  CHECK(r.non_manifold_edges.empty());
  CHECK(r.boundary_edges.empty());
  CHECK(r.non_manifold_vertices.empty());
  CHECK(r.inconsistent_edges.empty());
  CHECK(r.degenerate_faces.empty());
  CHECK(r.euler_characteristic == 2);
  for (size_t i = 0; i < binding.vertices.size(); ++i) {
    const int a = binding.vertices[i], b = binding.vertices[(i + 1) % binding.vertices.size()];
    CHECK(std::abs(mesh.V(a, 2) - 1.0) < 1e-12);
    int slots_seen = 0;
    for (int f = 0; f < mesh.num_faces(); ++f)
      for (int k = 0; k < 3; ++k)
        if ((mesh.F(f, k) == a && mesh.F(f, (k + 1) % 3) == b) || (mesh.F(f, k) == b && mesh.F(f, (k + 1) % 3) == a))
          slots_seen |= 1 << face_slot(f);
    CHECK(slots_seen == 3);
  }
}

TEST_CASE("a loop that turns around one face loses that ear: the face changes side, the loop takes its third edge") {
  Eigen::VectorXi face_slot;
  std::vector<int> loop;
  const Mesh mesh = ring_tube(8, 3, face_slot, loop);
  const Topology topology = build_topology(mesh);
  const Eigen::VectorXi original_slot = face_slot;
  // Face (ring1 j, ring1 j+1, ring2 j+1) joins slot 0: the loop detours ring1 2 → ring2 3 → ring1 3.
  const int j = 2, a = 8 + j, b = 8 + j + 1, c = 16 + j + 1;
  int ear = -1;
  for (int f = 0; f < mesh.num_faces(); ++f) {
    int hits = 0;
    for (int k = 0; k < 3; ++k) hits += mesh.F(f, k) == a || mesh.F(f, k) == b || mesh.F(f, k) == c;
    if (hits == 3) ear = f;
  }
  REQUIRE(ear >= 0);
  face_slot(ear) = 0;
  std::vector<int> detour = loop;
  detour.insert(detour.begin() + j + 1, c);
  const int moved = cut_loop_ears(mesh.F, topology, face_slot, 0, 1, detour);
  CHECK(moved == 1);
  CHECK(detour == loop);
  CHECK(face_slot == original_slot);
  // A loop without ears is left alone.
  std::vector<int> plain = loop;
  CHECK(cut_loop_ears(mesh.F, topology, face_slot, 0, 1, plain) == 0);
  CHECK(plain == loop);
}

TEST_CASE("loop refinement leaves a binding that does not go once around the common loop untouched") {
  Eigen::VectorXi face_slot;
  std::vector<int> loop;
  Mesh mesh = ring_tube(8, 3, face_slot, loop);
  LoopBinding binding;
  binding.vertices = loop;
  for (int i = 0; i < 8; ++i) binding.segment.push_back(i % 4), binding.alpha.push_back(1.0);  // twice around K = 8
  Eigen::VectorXd none;
  auto added = refine_loop_at_common_vertices(mesh, face_slot, none, binding, 8);
  REQUIRE(added);
  CHECK(*added == 0);
  CHECK(binding.vertices == loop);
}

}  // namespace icomp_tests_loops
