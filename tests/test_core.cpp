// Mesh core: errors as values, mesh validation, topology, manifold checks.
#include <doctest/doctest.h>

#include <algorithm>
#include <cmath>
#include <utility>
#include <vector>

#include "icomp/core/cyclic_tridiagonal.hpp"
#include "icomp/core/error.hpp"
#include "icomp/core/mesh.hpp"
#include "icomp/core/rotation_between.hpp"
#include "icomp/core/topology.hpp"

// A namespace per suite: the suites compile together (tests/CMakeLists.txt), and each has its own helpers.
namespace icomp_tests_core {
using namespace icomp;

namespace {

Mesh tetrahedron() {
  Mesh m;
  m.name = "tet";
  m.V.resize(4, 3);
  m.V << 0, 0, 0, 1, 0, 0, 0, 1, 0, 0, 0, 1;
  m.F.resize(4, 3);
  m.F << 0, 2, 1, 0, 1, 3, 0, 3, 2, 1, 2, 3;
  return m;
}

// A torus grid: n×m quads split in two, genus 1.
Mesh torus(int n, int m) {
  Mesh t;
  t.V.resize(n * m, 3);
  for (int i = 0; i < n; ++i)
    for (int j = 0; j < m; ++j) {
      const double u = 2 * M_PI * i / n, v = 2 * M_PI * j / m;
      t.V.row(i * m + j) << (2 + std::cos(v)) * std::cos(u), (2 + std::cos(v)) * std::sin(u), std::sin(v);
    }
  t.F.resize(2 * n * m, 3);
  for (int i = 0; i < n; ++i)
    for (int j = 0; j < m; ++j) {
      const int a = i * m + j, b = ((i + 1) % n) * m + j, c = ((i + 1) % n) * m + (j + 1) % m,
                d = i * m + (j + 1) % m;
      t.F.row(2 * (i * m + j)) << a, b, c;
      t.F.row(2 * (i * m + j) + 1) << a, c, d;
    }
  return t;
}

Expected<int> parse_positive(int x) {
  if (x <= 0) return make_error(ErrorCode::InvalidArgument, "not positive: " + std::to_string(x));
  return x;
}

Expected<int> doubled(int x) {
  ICOMP_TRY_ASSIGN(int v, parse_positive(x));
  return 2 * v;
}

}  // namespace

TEST_CASE("Expected carries a value or an error and ICOMP_TRY_ASSIGN propagates the error") {
  auto ok = doubled(4);
  REQUIRE(ok);
  CHECK(*ok == 8);
  auto bad = doubled(-1);
  REQUIRE_FALSE(bad);
  CHECK(bad.error().code == ErrorCode::InvalidArgument);
  CHECK(bad.error().message == "not positive: -1");
  CHECK(bad.error().with_context("a.off").message == "a.off: not positive: -1");
}

#ifdef NDEBUG  // with assert on, reading the error of a value stops the program
TEST_CASE("the error of a value is a fixed placeholder, not the value's storage read as an Error") {
  // A test expecting a failure checks the message; when the call succeeds instead, the check
  // must fail on a readable message, not crash on garbage.
  const Expected<std::string> value = std::string(64, 'x');
  CHECK(value.error().message == "(no error: the result holds a value)");
  CHECK(value.error().message.find("not positive") == std::string::npos);
  const Status success;
  CHECK(success.error().message == "(no error: the result holds a value)");
}
#endif

TEST_CASE("validate_mesh names the mesh and the offending face or vertex") {
  Mesh m = tetrahedron();
  CHECK(validate_mesh(m));
  m.F(2, 1) = 7;
  auto s = validate_mesh(m);
  REQUIRE_FALSE(s);
  CHECK(s.error().message.find("tet: face 2 references vertex 7") != std::string::npos);
  m = tetrahedron();
  m.V(1, 2) = std::nan("");
  s = validate_mesh(m);
  REQUIRE_FALSE(s);
  CHECK(s.error().message.find("vertex 1") != std::string::npos);
}

TEST_CASE("topology of a closed tetrahedron: 6 edges, every edge two faces, genus 0") {
  const Mesh m = tetrahedron();
  const Topology t = build_topology(m);
  CHECK(t.num_edges() == 6);
  for (int e = 0; e < t.num_edges(); ++e) {
    CHECK(t.edge_face_count[e] == 2);
    CHECK(t.E(e, 0) < t.E(e, 1));
  }
  for (int f = 0; f < 4; ++f)
    for (int k = 0; k < 3; ++k) {
      const int e = t.FE(f, k);
      const int a = m.F(f, (k + 1) % 3), b = m.F(f, (k + 2) % 3);
      CHECK(t.edge_between(a, b) == e);
      CHECK(t.edge_between(b, a) == e);
    }
  CHECK(t.edge_between(0, 0) == -1);
  const ManifoldReport r = check_manifold(m, t);
  CHECK(r.is_closed_manifold());
  CHECK(r.euler_characteristic == 2);
  CHECK(r.genus() == 0);
  CHECK(r.components == 1);
  CHECK(signed_volume(m.V, m.F) == doctest::Approx(1.0 / 6.0));
}

TEST_CASE("a torus has genus 1 and a removed face leaves one boundary loop of 3 vertices") {
  Mesh m = torus(12, 8);
  const ManifoldReport r = check_manifold(m, build_topology(m));
  CHECK(r.is_closed_manifold());
  CHECK(r.genus() == 1);
  Mesh open = m;
  open.F = m.F.topRows(m.F.rows() - 1);
  const Topology t = build_topology(open);
  const auto loops = boundary_loops(open.F, t);
  REQUIRE(loops.size() == 1);
  CHECK(loops[0].size() == 3);
  const ManifoldReport ro = check_manifold(open, t);
  CHECK_FALSE(ro.is_closed_manifold());
  CHECK(ro.boundary_edges.size() == 3);
  CHECK(ro.describe("torus").find("3 boundary edges") != std::string::npos);
}

TEST_CASE("manifold check reports non-manifold edges, bow-tie vertices, flips, duplicates, degenerates") {
  Mesh m = tetrahedron();
  // A fin: a third face on edge (0,1).
  m.V.conservativeResize(5, 3);
  m.V.row(4) << 0.5, -1, 0;
  m.F.conservativeResize(5, 3);
  m.F.row(4) << 0, 1, 4;
  ManifoldReport r = check_manifold(m, build_topology(m));
  CHECK(r.non_manifold_edges.size() == 1);

  // Two tetrahedra sharing one vertex: a bow-tie (non-manifold) vertex.
  Mesh a = tetrahedron();
  Mesh bow;
  bow.V.resize(7, 3);
  bow.V.topRows(4) = a.V;
  bow.V.bottomRows(3) << -1, 0, 0, 0, -1, 0, 0, 0, -1;
  bow.F.resize(8, 3);
  bow.F.topRows(4) = a.F;
  bow.F.bottomRows(4) << 0, 4, 5, 0, 6, 4, 0, 5, 6, 4, 6, 5;
  r = check_manifold(bow, build_topology(bow));
  REQUIRE(r.non_manifold_vertices.size() == 1);
  CHECK(r.non_manifold_vertices[0] == 0);
  CHECK(r.components == 2);

  Mesh flipped = tetrahedron();
  std::swap(flipped.F(0, 1), flipped.F(0, 2));
  r = check_manifold(flipped, build_topology(flipped));
  CHECK(r.inconsistent_edges.size() == 3);

  Mesh dup = tetrahedron();
  dup.F.conservativeResize(5, 3);
  dup.F.row(4) << 1, 3, 0;
  dup.V.row(3) = dup.V.row(3);
  r = check_manifold(dup, build_topology(dup));
  REQUIRE(r.duplicate_faces.size() == 1);
  CHECK(r.duplicate_faces[0] == 4);

  Mesh degenerate = tetrahedron();
  degenerate.V.row(3) << 0.5, 0.5, 0;  // face (1,2,3) becomes collinear? no: coplanar, check a repeated index
  degenerate.F(1, 2) = 1;
  r = check_manifold(degenerate, build_topology(degenerate));
  CHECK(r.degenerate_faces.size() >= 1);
}

TEST_CASE("rotation_between takes one direction to the other by the smallest rotation") {
  std::vector<std::pair<Eigen::Vector3d, Eigen::Vector3d>> cases = {
      {{1, 0, 0}, {0, 1, 0}},  {{0, 0, 2}, {0, 0, 5}},       {{1, 2, 3}, {-1, -2, -3}},
      {{0, 0, 1}, {0, 0, -1}}, {{1, 1e-9, 0}, {-1, 0, 1e-9}}, {{0.3, -0.2, 0.9}, {-0.5, 0.7, 0.1}}};
  for (int i = 0; i < 200; ++i) cases.push_back({Eigen::Vector3d::Random(), Eigen::Vector3d::Random()});
  for (const auto& pair : cases) {
    // Plain variables: clang (C++17) does not let CAPTURE's lambda see structured bindings.
    const Eigen::Vector3d from = pair.first, to = pair.second;
    CAPTURE(from.transpose());
    CAPTURE(to.transpose());
    const Eigen::Matrix3d R = rotation_between(from, to);
    const Eigen::Vector3d a = from.normalized(), b = to.normalized();
    CHECK((R.transpose() * R - Eigen::Matrix3d::Identity()).norm() < 1e-12);
    CHECK(R.determinant() == doctest::Approx(1).epsilon(1e-12));
    CHECK((R * a - b).norm() < 1e-9);
    // Smallest: the turn angle (from the trace) is the angle between the directions.
    const double turn = std::acos(std::clamp((R.trace() - 1) / 2, -1.0, 1.0));
    CHECK(turn == doctest::Approx(std::acos(std::clamp(a.dot(b), -1.0, 1.0))).epsilon(1e-6));
  }
  CHECK(rotation_between(Eigen::Vector3d::Zero(), Eigen::Vector3d::UnitX()).isIdentity());
}

TEST_CASE("SymmetricCyclicTridiagonal::solve matches a dense solve of the same cyclic matrix") {
  // Two families: diagonally dominant, and a loop Hessian's form (second differences of random
  // tangents plus a weak cyclic Laplacian: definite but not dominant; for n = 1 it is zero).
  for (const int n : {1, 2, 3, 4, 5, 17, 64, 128}) {
    for (const bool dominant : {true, false}) {
      if (n == 1 && !dominant) continue;
      CAPTURE(n);
      CAPTURE(dominant);
      SymmetricCyclicTridiagonal A(n);
      Eigen::MatrixXd reference = Eigen::MatrixXd::Zero(n, n);  // built entry by entry, not by dense()
      const Eigen::MatrixXd tangents = Eigen::MatrixXd::Random(n, 3);
      for (int i = 0; i < n; ++i) {
        const int j = (i + 1) % n;
        const double r = Eigen::VectorXd::Random(1)[0];
        A.diagonal[i] = dominant ? 3 + r : 2 * tangents.row(i).squaredNorm() + 4e-2;
        A.off[i] = dominant ? r : -tangents.row(i).dot(tangents.row(j)) - 2e-2;
      }
      for (int i = 0; i < n; ++i) {
        reference(i, i) += A.diagonal[i];
        reference(i, (i + 1) % n) += A.off[i];
        reference((i + 1) % n, i) += A.off[i];
      }
      CHECK((A.dense() - reference).norm() == 0);
      const Eigen::VectorXd b = Eigen::VectorXd::Random(n);
      const Eigen::VectorXd x = A.solve(b), expected = reference.ldlt().solve(b);
      REQUIRE(x.allFinite());
      CHECK((reference * x - b).norm() < 1e-12 * (reference.norm() * x.norm() + b.norm()));
      CHECK((x - expected).norm() < 1e-8 * expected.norm());
    }
  }
  // Not definite: a negative pivot gives NaN, never a silently wrong step.
  SymmetricCyclicTridiagonal indefinite(5);
  indefinite.diagonal << 1, -2, 1, 1, 1;
  indefinite.off.setConstant(0.1);
  CHECK_FALSE(indefinite.solve(Eigen::VectorXd::Ones(5)).allFinite());
}

}  // namespace icomp_tests_core
