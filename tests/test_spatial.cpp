// Spatial queries: AABB trees (closest point, ray casts) against brute force, geodesic distance
// against analytic great-circle and latitude distances on an icosphere.
#include <doctest/doctest.h>

#include <map>
#include <random>
#include <set>
#include <tuple>

#include "icomp/core/topology.hpp"
#include "icomp/spatial/aabb_tree.hpp"
#include "icomp/spatial/geodesic.hpp"
#include "icomp/spatial/self_intersection.hpp"

// A namespace per suite: the suites compile together (tests/CMakeLists.txt), and each has its own helpers.
namespace icomp_tests_spatial {
using namespace icomp;
using Eigen::Vector3d;

namespace {

constexpr double kInf = std::numeric_limits<double>::infinity();

// Icosahedron subdivided `level` times, projected on the sphere of radius r (10·4^level + 2 vertices).
void icosphere(int level, double r, Eigen::MatrixXd& V, Eigen::MatrixXi& F) {
  const double g = (1.0 + std::sqrt(5.0)) / 2.0;
  std::vector<Vector3d> v = {{-1, g, 0}, {1, g, 0}, {-1, -g, 0}, {1, -g, 0}, {0, -1, g}, {0, 1, g},
                             {0, -1, -g}, {0, 1, -g}, {g, 0, -1}, {g, 0, 1}, {-g, 0, -1}, {-g, 0, 1}};
  std::vector<std::array<int, 3>> f = {{0, 11, 5}, {0, 5, 1},  {0, 1, 7},   {0, 7, 10}, {0, 10, 11},
                                       {1, 5, 9},  {5, 11, 4}, {11, 10, 2}, {10, 7, 6}, {7, 1, 8},
                                       {3, 9, 4},  {3, 4, 2},  {3, 2, 6},   {3, 6, 8},  {3, 8, 9},
                                       {4, 9, 5},  {2, 4, 11}, {6, 2, 10},  {8, 6, 7},  {9, 8, 1}};
  for (auto& p : v) p.normalize();
  for (int l = 0; l < level; ++l) {
    std::map<std::pair<int, int>, int> mid;
    auto midpoint = [&](int a, int b) {
      const auto key = std::minmax(a, b);
      const auto it = mid.find(key);
      if (it != mid.end()) return it->second;
      v.push_back((v[a] + v[b]).normalized());
      return mid[key] = static_cast<int>(v.size()) - 1;
    };
    std::vector<std::array<int, 3>> next;
    for (const auto& t : f) {
      const int ab = midpoint(t[0], t[1]), bc = midpoint(t[1], t[2]), ca = midpoint(t[2], t[0]);
      next.push_back({t[0], ab, ca});
      next.push_back({t[1], bc, ab});
      next.push_back({t[2], ca, bc});
      next.push_back({ab, bc, ca});
    }
    f = next;
  }
  V.resize(static_cast<Eigen::Index>(v.size()), 3);
  for (size_t i = 0; i < v.size(); ++i) V.row(i) = r * v[i].transpose();
  F.resize(static_cast<Eigen::Index>(f.size()), 3);
  for (size_t i = 0; i < f.size(); ++i) F.row(i) << f[i][0], f[i][1], f[i][2];
}

// A noisy torus (n·m·2 faces) followed by `soup` random triangles in its bounding box, some of them
// zero-area: overlapping, intersecting and degenerate faces the trees must handle.
void test_mesh(int n, int m, int soup, std::mt19937& rng, Eigen::MatrixXd& V, Eigen::MatrixXi& F) {
  std::uniform_real_distribution<double> noise(-0.02, 0.02), box(-3.0, 3.0);
  V.resize(n * m + 3 * soup, 3);
  F.resize(2 * n * m + soup, 3);
  for (int i = 0; i < n; ++i)
    for (int j = 0; j < m; ++j) {
      const double u = 2 * M_PI * i / n, w = 2 * M_PI * j / m;
      V.row(i * m + j) << (2 + std::cos(w)) * std::cos(u) + noise(rng), (2 + std::cos(w)) * std::sin(u) + noise(rng),
          std::sin(w) + noise(rng);
      const int a = i * m + j, b = ((i + 1) % n) * m + j, c = ((i + 1) % n) * m + (j + 1) % m, d = i * m + (j + 1) % m;
      F.row(2 * (i * m + j)) << a, b, c;
      F.row(2 * (i * m + j) + 1) << a, c, d;
    }
  for (int s = 0; s < soup; ++s) {
    const int base = n * m + 3 * s;
    for (int k = 0; k < 3; ++k) V.row(base + k) << box(rng), box(rng), box(rng) * 0.4;
    if (s % 5 == 0) V.row(base + 2) = 0.3 * V.row(base) + 0.7 * V.row(base + 1);  // collinear
    if (s % 5 == 1) V.row(base + 1) = V.row(base);                                 // repeated corner
    if (s % 10 == 2) V.row(base + 2) = V.row(base + 1) = V.row(base);              // a point
    F.row(2 * n * m + s) << base, base + 1, base + 2;
  }
}

// Independent reference: Ericson's Voronoi-region closest point (Real-Time Collision Detection §5.1.5),
// with zero-area triangles reduced to their three edges.
double reference_segment_distance(const Vector3d& p, const Vector3d& a, const Vector3d& b) {
  const Vector3d ab = b - a;
  const double l2 = ab.dot(ab);
  if (l2 == 0.0) return (p - a).norm();
  const double s = std::min(1.0, std::max(0.0, (p - a).dot(ab) / l2));
  return (a + s * ab - p).norm();
}

double reference_triangle_distance(const Vector3d& p, const Vector3d& a, const Vector3d& b, const Vector3d& c) {
  const Vector3d ab = b - a, ac = c - a, ap = p - a;
  if (ab.cross(ac).squaredNorm() <= 1e-24 * ab.squaredNorm() * ac.squaredNorm())
    return std::min({reference_segment_distance(p, a, b), reference_segment_distance(p, b, c),
                     reference_segment_distance(p, c, a)});
  const double d1 = ab.dot(ap), d2 = ac.dot(ap);
  if (d1 <= 0 && d2 <= 0) return (p - a).norm();
  const Vector3d bp = p - b;
  const double d3 = ab.dot(bp), d4 = ac.dot(bp);
  if (d3 >= 0 && d4 <= d3) return (p - b).norm();
  const double vc = d1 * d4 - d3 * d2;
  if (vc <= 0 && d1 >= 0 && d3 <= 0) return (a + d1 / (d1 - d3) * ab - p).norm();
  const Vector3d cp = p - c;
  const double d5 = ab.dot(cp), d6 = ac.dot(cp);
  if (d6 >= 0 && d5 <= d6) return (p - c).norm();
  const double vb = d5 * d2 - d1 * d6;
  if (vb <= 0 && d2 >= 0 && d6 <= 0) return (a + d2 / (d2 - d6) * ac - p).norm();
  const double va = d3 * d6 - d5 * d4;
  if (va <= 0 && (d4 - d3) >= 0 && (d5 - d6) >= 0)
    return (b + (d4 - d3) / ((d4 - d3) + (d5 - d6)) * (c - b) - p).norm();
  const double denom = 1.0 / (va + vb + vc);
  return (a + ab * vb * denom + ac * vc * denom - p).norm();
}

Vector3d corner(const Eigen::MatrixXd& V, const Eigen::MatrixXi& F, int f, int k) { return V.row(F(f, k)).transpose(); }

double brute_force_distance(const Eigen::MatrixXd& V, const Eigen::MatrixXi& F, const Vector3d& p) {
  double best = kInf;
  for (int f = 0; f < F.rows(); ++f)
    best = std::min(best, reference_triangle_distance(p, corner(V, F, f, 0), corner(V, F, f, 1), corner(V, F, f, 2)));
  return best;
}

// Independent Möller–Trumbore (same acceptance rule as the tree: parallel threshold, 1e-12 slack).
struct ReferenceHit {
  double t;
  int face;
};
std::vector<ReferenceHit> brute_force_hits(const Eigen::MatrixXd& V, const Eigen::MatrixXi& F, const Vector3d& o,
                                           const Vector3d& d) {
  std::vector<ReferenceHit> hits;
  for (int f = 0; f < F.rows(); ++f) {
    const Vector3d a = corner(V, F, f, 0), e1 = corner(V, F, f, 1) - a, e2 = corner(V, F, f, 2) - a;
    const Vector3d h = d.cross(e2);
    const double det = e1.dot(h);
    if (!(std::abs(det) > 1e-13 * d.norm() * e1.norm() * e2.norm())) continue;
    const Vector3d s = o - a;
    const double u = s.dot(h) / det;
    const Vector3d q = s.cross(e1);
    const double v = d.dot(q) / det, t = e2.dot(q) / det;
    if (u >= -1e-12 && u <= 1 + 1e-12 && v >= -1e-12 && u + v <= 1 + 1e-12 && t >= 0) hits.push_back({t, f});
  }
  std::sort(hits.begin(), hits.end(), [](auto& x, auto& y) { return x.t < y.t || (x.t == y.t && x.face < y.face); });
  return hits;
}

Vector3d random_surface_point(const Eigen::MatrixXd& V, const Eigen::MatrixXi& F, std::mt19937& rng, int* face = nullptr) {
  std::uniform_int_distribution<int> pick(0, static_cast<int>(F.rows()) - 1);
  std::uniform_real_distribution<double> u01(0.0, 1.0);
  const int f = pick(rng);
  double s = u01(rng), t = u01(rng);
  if (s + t > 1) s = 1 - s, t = 1 - t;
  if (face) *face = f;
  return (1 - s - t) * corner(V, F, f, 0) + s * corner(V, F, f, 1) + t * corner(V, F, f, 2);
}

// A query result must be self-consistent: the point is the barycentric combination of its face's
// corners and lies at the reported distance.
void check_consistent(const Eigen::MatrixXd& V, const Eigen::MatrixXi& F, const Vector3d& p, const ClosestPoint& cp,
                      double scale) {
  REQUIRE(cp.primitive >= 0);
  const Vector3d w = cp.barycentric;
  CHECK(w.minCoeff() >= 0.0);
  CHECK(std::abs(w.sum() - 1.0) <= 1e-12);
  const Vector3d q = w[0] * corner(V, F, cp.primitive, 0) + w[1] * corner(V, F, cp.primitive, 1) +
                     w[2] * corner(V, F, cp.primitive, 2);
  CHECK((q - cp.point).norm() <= 1e-12 * scale);
  CHECK(std::abs((cp.point - p).squaredNorm() - cp.squared_distance) <= 1e-12 * scale * scale);
}

}  // namespace

TEST_CASE("aabb closest point matches brute force on 6000 random queries (near, inside the box, 1e4 and 1e20 away)") {
  std::mt19937 rng(12345);
  Eigen::MatrixXd V;
  Eigen::MatrixXi F;
  test_mesh(40, 20, 200, rng, V, F);  // 1600 torus faces + 200 soup faces (80 of them zero-area)
  const TriangleTree tree(V, F);
  const double scale = 8.0;  // bounding-box diagonal is about 7.5
  std::normal_distribution<double> offset(0.0, 0.05);
  std::uniform_real_distribution<double> box(-4.0, 4.0);
  int checked = 0;
  double worst = 0.0;
  for (int i = 0; i < 6000; ++i) {
    Vector3d p;
    if (i % 3 == 0) p = random_surface_point(V, F, rng) + Vector3d(offset(rng), offset(rng), offset(rng));
    else if (i % 3 == 1) p = Vector3d(box(rng), box(rng), box(rng));
    else p = Vector3d(box(rng), box(rng), box(rng)).normalized() * (i % 6 == 2 ? 1e4 : 1e20);
    const ClosestPoint cp = tree.closest_point(p);
    const double expected = brute_force_distance(V, F, p);
    const double error = std::abs(std::sqrt(cp.squared_distance) - expected) / std::max(expected, 1e-3 * scale);
    worst = std::max(worst, error);
    CHECK(error <= 1e-12);
    check_consistent(V, F, p, cp, std::max(scale, expected));
    ++checked;
  }
  MESSAGE("closest-point relative error vs brute force, worst of " << checked << ": " << worst);
}

TEST_CASE("aabb any_within answers as the closest point's distance does, at radii around it and exactly at it") {
  std::mt19937 rng(321);
  Eigen::MatrixXd V;
  Eigen::MatrixXi F;
  test_mesh(40, 20, 200, rng, V, F);
  const TriangleTree tree(V, F);
  std::normal_distribution<double> offset(0.0, 0.2);
  std::uniform_real_distribution<double> box(-4.0, 4.0), factor(0.0, 2.0);
  int inside = 0, outside = 0;
  for (int i = 0; i < 4000; ++i) {
    const Vector3d p = i % 2 ? Vector3d(box(rng), box(rng), box(rng))
                             : Vector3d(random_surface_point(V, F, rng) + Vector3d(offset(rng), offset(rng), offset(rng)));
    const double d2 = tree.closest_point(p).squared_distance;
    const double brute = brute_force_distance(V, F, p);
    for (const double r : {factor(rng) * brute, 0.999 * brute, 1.001 * brute, std::sqrt(d2), 0.0}) {
      const bool expected = d2 < r * r;
      CHECK(tree.any_within(p, r) == expected);
      (expected ? inside : outside) += 1;
    }
  }
  MESSAGE(inside << " queries within their radius, " << outside << " not");
  CHECK(inside > 3000);
  CHECK(outside > 3000);
  CHECK(!TriangleTree().any_within(Vector3d::Zero(), 1e300));
}

TEST_CASE("aabb closest point of a point on the surface is itself, at zero distance") {
  std::mt19937 rng(7);
  Eigen::MatrixXd V;
  Eigen::MatrixXi F;
  test_mesh(30, 15, 0, rng, V, F);
  const TriangleTree tree(V, F);
  for (int i = 0; i < 2000; ++i) {
    const Vector3d p = random_surface_point(V, F, rng);
    const ClosestPoint cp = tree.closest_point(p);
    CHECK(std::sqrt(cp.squared_distance) <= 1e-14 * 8.0);
    CHECK((cp.point - p).norm() <= 1e-14 * 8.0);
  }
  // A vertex is its own closest point, found on one of its faces with that corner's weight ≈ 1.
  const Topology topo = build_topology(F, static_cast<int>(V.rows()));
  for (int v = 0; v < V.rows(); v += 37) {
    const ClosestPoint cp = tree.closest_point(V.row(v).transpose());
    CHECK(cp.squared_distance <= 1e-28);
    const auto first = topo.vf.begin() + topo.vf_start[v], last = topo.vf.begin() + topo.vf_start[v + 1];
    REQUIRE(std::find(first, last, cp.primitive) != last);
    int k = 0;
    while (F(cp.primitive, k) != v) ++k;
    CHECK(cp.barycentric[k] == doctest::Approx(1.0).epsilon(1e-14));
  }
}

TEST_CASE("aabb trees on empty and fully degenerate input") {
  const TriangleTree empty(Eigen::MatrixXd(0, 3), Eigen::MatrixXi(0, 3));
  const ClosestPoint none = empty.closest_point(Vector3d(1, 2, 3));
  CHECK(none.primitive == -1);
  CHECK(none.squared_distance == kInf);
  CHECK(!empty.first_hit(Vector3d::Zero(), Vector3d::UnitX()).has_value());
  CHECK(empty.all_hits(Vector3d::Zero(), Vector3d::UnitX()).empty());
  CHECK(TriangleTree().closest_point(Vector3d::Zero()).primitive == -1);

  CHECK(SegmentTree(Eigen::MatrixXd(0, 3)).closest_point(Vector3d::Zero()).primitive == -1);
  CHECK(SegmentTree(Eigen::MatrixXd::Zero(1, 3), false).closest_point(Vector3d::Zero()).primitive == -1);
  // A closed polyline of one point is one zero-length segment: the point itself.
  const ClosestPoint single = SegmentTree(Eigen::RowVector3d(1, 0, 0), true).closest_point(Vector3d(1, 2, 0));
  CHECK(single.primitive == 0);
  CHECK(single.squared_distance == doctest::Approx(4.0));

  // Every face zero-area: collinear corners and repeated vertices. Closest points are on the segments.
  Eigen::MatrixXd V(5, 3);
  V << 0, 0, 0, 1, 0, 0, 2, 0, 0, 0, 1, 0, 0, 1, 0;
  Eigen::MatrixXi F(3, 3);
  F << 0, 1, 2, 3, 4, 3, 0, 0, 0;
  const TriangleTree tree(V, F);
  ClosestPoint cp = tree.closest_point(Vector3d(1.5, 0.0, 2.0));
  CHECK(cp.primitive == 0);
  CHECK(cp.squared_distance == doctest::Approx(4.0));
  CHECK((cp.point - Vector3d(1.5, 0, 0)).norm() < 1e-15);
  cp = tree.closest_point(Vector3d(0.0, 1.0, 0.0));
  CHECK(cp.primitive == 1);
  CHECK(cp.squared_distance == 0.0);
  cp = tree.closest_point(Vector3d(-1.0, 0.0, 0.0));
  CHECK(cp.squared_distance == doctest::Approx(1.0));
  CHECK(cp.primitive == 0);  // tie between face 0's corner and the point face 2: lowest id
  // Rays do not hit zero-area faces.
  CHECK(tree.all_hits(Vector3d(0.5, 0, -1), Vector3d::UnitZ()).empty());
}

TEST_CASE("aabb first hit and all hits match brute-force Moller-Trumbore on 3000 random rays") {
  std::mt19937 rng(99);
  Eigen::MatrixXd V;
  Eigen::MatrixXi F;
  test_mesh(40, 20, 200, rng, V, F);
  const TriangleTree tree(V, F);
  std::uniform_real_distribution<double> box(-4.0, 4.0);
  std::normal_distribution<double> gauss(0.0, 1.0);
  int total_hits = 0, rays_with_hits = 0;
  for (int i = 0; i < 3000; ++i) {
    const Vector3d o(box(rng), box(rng), box(rng));
    Vector3d d(gauss(rng), gauss(rng), gauss(rng));
    if (i % 4 == 0) d = random_surface_point(V, F, rng) - o;  // aimed at the surface
    if (i % 7 == 0) d[i % 3] = 0.0;                           // a zero direction component
    const std::vector<ReferenceHit> expected = brute_force_hits(V, F, o, d);
    const std::vector<RayHit> hits = tree.all_hits(o, d);
    REQUIRE(hits.size() == expected.size());
    for (size_t k = 0; k < hits.size(); ++k) {
      CHECK(hits[k].face == expected[k].face);
      CHECK(std::abs(hits[k].t - expected[k].t) <= 1e-12 * std::max(1.0, expected[k].t));
    }
    const auto first = tree.first_hit(o, d);
    CHECK(first.has_value() == !expected.empty());
    if (first && !expected.empty()) {
      CHECK(first->face == expected.front().face);
      CHECK(first->t == doctest::Approx(expected.front().t).epsilon(1e-12));
      const Vector3d on_face = first->barycentric[0] * corner(V, F, first->face, 0) +
                               first->barycentric[1] * corner(V, F, first->face, 1) +
                               first->barycentric[2] * corner(V, F, first->face, 2);
      CHECK((on_face - (o + first->t * d)).norm() <= 1e-10);
      // t_max cuts the ray just before its first hit.
      CHECK(!tree.first_hit(o, d, 0.999 * first->t).has_value());
    }
    total_hits += static_cast<int>(hits.size());
    rays_with_hits += !hits.empty();
  }
  MESSAGE(rays_with_hits << " of 3000 rays hit, " << total_hits << " hits in all");
  CHECK(rays_with_hits > 1000);
}

TEST_CASE("aabb all hits reports one crossing for rays through shared edges and vertices") {
  Eigen::MatrixXd V;
  Eigen::MatrixXi F;
  icosphere(3, 1.0, V, F);
  const TriangleTree tree(V, F);
  const Topology topo = build_topology(F, static_cast<int>(V.rows()));
  // The icosphere is centrally symmetric, so a ray through the centre and an edge midpoint (or a
  // vertex) leaves through the antipodal edge midpoint (vertex): two crossings each.
  for (int e = 0; e < topo.num_edges(); e += 11) {
    const Vector3d mid = 0.5 * (V.row(topo.E(e, 0)) + V.row(topo.E(e, 1))).transpose();
    const std::vector<RayHit> hits = tree.all_hits(3.0 * mid, -mid);
    REQUIRE(hits.size() == 2);
    CHECK(hits[0].t == doctest::Approx(2.0));
    CHECK(hits[1].t == doctest::Approx(4.0));
  }
  for (int v = 0; v < V.rows(); v += 13) {
    const Vector3d p = V.row(v).transpose();
    const std::vector<RayHit> hits = tree.all_hits(2.0 * p, -p);
    REQUIRE(hits.size() == 2);
    CHECK(hits[0].t == doctest::Approx(1.0));
    CHECK(hits[1].t == doctest::Approx(3.0));
    const auto first = tree.first_hit(2.0 * p, -p);
    REQUIRE(first.has_value());
    CHECK(first->t == doctest::Approx(1.0));
  }
}

TEST_CASE("aabb rays parallel to and inside a flat grid's plane, and axis-aligned rays through its vertices") {
  // 10×10 unit squares in z = 0, each split along a diagonal.
  const int n = 10;
  Eigen::MatrixXd V((n + 1) * (n + 1), 3);
  Eigen::MatrixXi F(2 * n * n, 3);
  for (int i = 0; i <= n; ++i)
    for (int j = 0; j <= n; ++j) V.row(i * (n + 1) + j) << i, j, 0;
  for (int i = 0; i < n; ++i)
    for (int j = 0; j < n; ++j) {
      const int a = i * (n + 1) + j, b = a + n + 1;
      F.row(2 * (i * n + j)) << a, b, b + 1;
      F.row(2 * (i * n + j) + 1) << a, b + 1, a + 1;
    }
  const TriangleTree tree(V, F);
  CHECK(tree.all_hits(Vector3d(-1, 0.5, 0), Vector3d(1, 0, 0)).empty());     // in the plane
  CHECK(tree.all_hits(Vector3d(-1, 0.5, 0.5), Vector3d(1, 0.3, 0)).empty()); // parallel above it
  CHECK(!tree.first_hit(Vector3d(-1, 3, 0), Vector3d(1, 0, 0)).has_value());
  for (int i = 0; i <= n; ++i)
    for (int j = 0; j <= n; ++j) {
      // Through a vertex (up to 6 faces), an edge midpoint (2 faces) and a face interior.
      for (const Vector3d& p : {Vector3d(i, j, 0), Vector3d(i + 0.5, j, 0), Vector3d(i + 0.25, j + 0.5, 0)}) {
        if (p.x() > n || p.y() > n) continue;
        const std::vector<RayHit> down = tree.all_hits(p + Vector3d(0, 0, 2), Vector3d(0, 0, -1));
        REQUIRE(down.size() == 1);
        CHECK(down[0].t == 2.0);
        const auto first = tree.first_hit(p + Vector3d(0, 0, 2), Vector3d(0, 0, -1));
        REQUIRE(first.has_value());
        CHECK(first->t == 2.0);
        CHECK(tree.all_hits(p + Vector3d(0.3, 0.1, 1), Vector3d(-0.3, -0.1, -1)).size() == 1);
      }
    }
  // A ray starting on the surface hits it at t = 0; the closest point below the grid is straight up.
  CHECK(tree.first_hit(Vector3d(2.5, 2.25, 0), Vector3d(0, 0, 1))->t == 0.0);
  const ClosestPoint cp = tree.closest_point(Vector3d(3.3, 4.6, -2));
  CHECK(cp.squared_distance == doctest::Approx(4.0));
  CHECK((cp.point - Vector3d(3.3, 4.6, 0)).norm() < 1e-14);
}

TEST_CASE("segment tree closest point matches brute force on open and closed polylines with repeated points") {
  std::mt19937 rng(4242);
  std::uniform_real_distribution<double> u(-1.0, 1.0);
  Eigen::MatrixXd P(500, 3);
  for (int i = 0; i < P.rows(); ++i) {
    const double a = 2 * M_PI * i / P.rows();
    P.row(i) << std::cos(a) + 0.1 * u(rng), std::sin(a) + 0.1 * u(rng), 0.2 * u(rng);
    if (i % 9 == 4) P.row(i) = P.row(i - 1);  // zero-length segments
  }
  for (const bool closed : {true, false}) {
    const SegmentTree tree(P, closed);
    const int n = closed ? static_cast<int>(P.rows()) : static_cast<int>(P.rows()) - 1;
    CHECK(tree.num_segments() == n);
    for (int q = 0; q < 3000; ++q) {
      const Vector3d p = q % 2 ? Vector3d(1.5 * u(rng), 1.5 * u(rng), 0.5 * u(rng)) : Vector3d(50 * u(rng), 50 * u(rng), 50 * u(rng));
      double expected = kInf;
      for (int i = 0; i < n; ++i)
        expected = std::min(expected, reference_segment_distance(p, P.row(i).transpose(), P.row((i + 1) % P.rows()).transpose()));
      const ClosestPoint cp = tree.closest_point(p);
      REQUIRE(cp.primitive >= 0);
      REQUIRE(cp.primitive < n);
      CHECK(std::abs(std::sqrt(cp.squared_distance) - expected) <= 1e-12 * std::max(expected, 1e-3));
      const Vector3d on = cp.barycentric[0] * P.row(cp.primitive).transpose() +
                          cp.barycentric[1] * P.row((cp.primitive + 1) % P.rows()).transpose();
      CHECK((on - cp.point).norm() <= 1e-14);
      CHECK(cp.barycentric[2] == 0.0);
    }
  }
  // The closing segment exists only when closed.
  Eigen::MatrixXd square(4, 3);
  square << 0, 0, 0, 1, 0, 0, 1, 1, 0, 0, 1, 0;
  const ClosestPoint closed_cp = SegmentTree(square, true).closest_point(Vector3d(-0.5, 0.5, 0));
  CHECK(closed_cp.primitive == 3);
  CHECK(closed_cp.squared_distance == doctest::Approx(0.25));
  CHECK(closed_cp.barycentric[1] == doctest::Approx(0.5));
  CHECK(SegmentTree(square, false).closest_point(Vector3d(-0.5, 0.5, 0)).squared_distance == doctest::Approx(0.5));
}

namespace {

// Checks that two trees of the same surface give p the same closest face and squared distance and
// the ray (p, dir) the same hits, face and t; returns the number of hits.
int check_same_answers(const TriangleTree& a, const TriangleTree& b, const Vector3d& p, const Vector3d& dir) {
  const ClosestPoint x = a.closest_point(p), y = b.closest_point(p);
  CHECK(x.primitive == y.primitive);
  CHECK(x.squared_distance == y.squared_distance);
  const auto hx = a.all_hits(p, dir), hy = b.all_hits(p, dir);
  REQUIRE(hx.size() == hy.size());
  for (size_t k = 0; k < hx.size(); ++k) CHECK((hx[k].face == hy[k].face && hx[k].t == hy[k].t));
  return static_cast<int>(hx.size());
}

}  // namespace

TEST_CASE("aabb queries are deterministic: rebuilt trees give identical answers") {
  std::mt19937 rng(5);
  Eigen::MatrixXd V;
  Eigen::MatrixXi F;
  test_mesh(20, 10, 50, rng, V, F);
  const TriangleTree a(V, F), b(V, F);
  std::uniform_real_distribution<double> box(-4.0, 4.0);
  for (int i = 0; i < 500; ++i) {
    const Vector3d p(box(rng), box(rng), box(rng));
    check_same_answers(a, b, p, -p);
  }
}

TEST_CASE("a tree turned half a turn about x answers exactly as the tree of the turned vertices") {
  std::mt19937 rng(17);
  Eigen::MatrixXd V;
  Eigen::MatrixXi F;
  test_mesh(20, 10, 50, rng, V, F);
  Eigen::MatrixXd turned = V;
  turned.col(1) *= -1;
  turned.col(2) *= -1;
  const TriangleTree original(V, F), built(turned, F);
  TriangleTree half_turned = original;
  half_turned.turn_half_about_x();
  auto turn = [](const Vector3d& p) { return Vector3d(p.x(), -p.y(), -p.z()); };
  std::uniform_real_distribution<double> box(-4.0, 4.0);
  int hits = 0;
  for (int i = 0; i < 2000; ++i) {
    const Vector3d p(box(rng), box(rng), box(rng)), q(box(rng), box(rng), box(rng));
    const int n = check_same_answers(built, half_turned, p, q - p);
    hits += n;
    const ClosestPoint x = built.closest_point(p), y = half_turned.closest_point(p);
    CHECK(std::abs(std::sqrt(x.squared_distance) - brute_force_distance(turned, F, p)) < 1e-12);
    CHECK((x.point - y.point).norm() == 0.0);
    // And the original tree sees the same hits along the ray turned back.
    CHECK(original.all_hits(turn(p), turn(q) - turn(p)).size() == static_cast<size_t>(n));
  }
  CHECK(hits > 1000);
}

TEST_CASE("a tree refitted to moved vertices answers exactly as the tree built on them") {
  std::mt19937 rng(23);
  Eigen::MatrixXd V;
  Eigen::MatrixXi F;
  test_mesh(20, 10, 50, rng, V, F);
  // A smooth bend of everything and a few vertices pushed far, so faces cross.
  std::normal_distribution<double> jolt(0.0, 0.8);
  Eigen::MatrixXd moved = V;
  for (Eigen::Index v = 0; v < moved.rows(); ++v) moved(v, 2) += 0.3 * std::sin(moved(v, 0));
  for (int k = 0; k < 12; ++k) moved.row(static_cast<Eigen::Index>(rng() % V.rows())) += Eigen::RowVector3d(jolt(rng), jolt(rng), jolt(rng));
  const TriangleTree built(moved, F);
  TriangleTree refitted(V, F);
  refitted.refit(moved, F);
  std::uniform_real_distribution<double> box(-4.0, 4.0);
  int hits = 0;
  for (int i = 0; i < 2000; ++i) {
    const Vector3d p(box(rng), box(rng), box(rng)), q(box(rng), box(rng), box(rng));
    hits += check_same_answers(built, refitted, p, q - p);
    CHECK(std::abs(std::sqrt(refitted.closest_point(p).squared_distance) - brute_force_distance(moved, F, p)) < 1e-12);
  }
  CHECK(hits > 1000);
  const std::vector<EdgeFaceCrossing> a = edge_face_crossings(moved, F, built), b = edge_face_crossings(moved, F, refitted);
  CHECK(!a.empty());
  REQUIRE(a.size() == b.size());
  for (size_t k = 0; k < a.size(); ++k) CHECK((a[k].a == b[k].a && a[k].b == b[k].b && a[k].face == b[k].face));
  // Refitted back, it is the tree of the first shape again; a tree of other faces (here none) is
  // built anew.
  refitted.refit(V, F);
  const TriangleTree first(V, F);
  TriangleTree other;
  other.refit(moved, F);
  for (int i = 0; i < 200; ++i) {
    const Vector3d p(box(rng), box(rng), box(rng));
    CHECK(refitted.closest_point(p).squared_distance == first.closest_point(p).squared_distance);
    CHECK(other.closest_point(p).primitive == built.closest_point(p).primitive);
  }
}

namespace {

struct GeodesicError {
  double mean_relative = 0, max_relative = 0, max_absolute = 0;
};

// Errors over the vertices farther than `near` from the source (relative error is meaningless at 0).
GeodesicError compare(const Eigen::VectorXd& d, const Eigen::VectorXd& truth, double near) {
  GeodesicError e;
  int count = 0;
  for (int v = 0; v < d.size(); ++v) {
    e.max_absolute = std::max(e.max_absolute, std::abs(d[v] - truth[v]));
    if (truth[v] < near) continue;
    const double r = std::abs(d[v] - truth[v]) / truth[v];
    e.mean_relative += r;
    e.max_relative = std::max(e.max_relative, r);
    ++count;
  }
  e.mean_relative /= std::max(count, 1);
  return e;
}

double mean_edge_length(const Eigen::MatrixXd& V, const Eigen::MatrixXi& F) {
  double sum = 0;
  for (int f = 0; f < F.rows(); ++f)
    for (int k = 0; k < 3; ++k) sum += (V.row(F(f, k)) - V.row(F(f, (k + 1) % 3))).norm();
  return sum / (3.0 * F.rows());
}

}  // namespace

TEST_CASE("edge-face crossings: none on a sphere, exactly brute force on interpenetrating and folded spheres and a triangle soup, with and without a region") {
  // Brute force: every edge (once) against every face sharing no vertex with it, crossing inside both.
  auto brute = [](const Eigen::MatrixXd& V, const Eigen::MatrixXi& F) {
    std::vector<std::tuple<int, int, int>> out;
    std::set<std::pair<int, int>> edges;
    for (Eigen::Index f = 0; f < F.rows(); ++f)
      for (int c = 0; c < 3; ++c) edges.insert(std::minmax(F(f, c), F(f, (c + 1) % 3)));
    for (const auto& [a, b] : edges)
      for (Eigen::Index f = 0; f < F.rows(); ++f) {
        if ((F.row(f).array() == a).any() || (F.row(f).array() == b).any()) continue;
        const Eigen::Vector3d p = V.row(a).transpose(), o = V.row(F(f, 0)).transpose();
        double t, u, v;
        if (ray_triangle_intersection(p, V.row(b).transpose() - p, o, V.row(F(f, 1)).transpose() - o,
                                      V.row(F(f, 2)).transpose() - o, t, u, v) &&
            t > 1e-9 && t < 1 - 1e-9 && std::min({u, v, 1 - u - v}) > 1e-9)
          out.emplace_back(a, b, static_cast<int>(f));
      }
    return out;
  };
  auto listed = [](const std::vector<EdgeFaceCrossing>& c) {
    std::vector<std::tuple<int, int, int>> out;
    for (const EdgeFaceCrossing& x : c) out.emplace_back(x.a, x.b, x.face);
    return out;
  };
  Eigen::MatrixXd V;
  Eigen::MatrixXi F;
  icosphere(3, 1.0, V, F);
  CHECK(edge_face_crossings(V, F).empty());

  // Two spheres overlapping as one soup: their surfaces cross along a circle.
  Eigen::MatrixXd V2(2 * V.rows(), 3);
  V2 << V, (V.rowwise() + Eigen::RowVector3d(1.1, 0.2, 0.1));
  Eigen::MatrixXi F2(2 * F.rows(), 3);
  F2 << F, (F.array() + static_cast<int>(V.rows())).matrix();
  const auto overlap = edge_face_crossings(V2, F2);
  CHECK(overlap.size() > 20);
  CHECK(listed(overlap) == brute(V2, F2));
  for (const EdgeFaceCrossing& x : overlap)  // on both spheres: the circle where they meet
    CHECK(std::abs(x.point.norm() - 1) < 0.05);

  // One sphere with a cap pushed through the opposite side (a fold, as a bad deformation makes),
  // a little sideways too: straight down, the icosphere's mirror symmetry in z = 0 would make every
  // crossing pass exactly through an edge of the other sheet.
  Eigen::MatrixXd Vf = V;
  for (Eigen::Index v = 0; v < Vf.rows(); ++v)
    if (Vf(v, 2) > 0.6) Vf(v, 2) -= 1.9, Vf(v, 0) += 0.05;
  const auto folded = edge_face_crossings(Vf, F);
  CHECK(folded.size() > 0);
  CHECK(listed(folded) == brute(Vf, F));

  // A noisy torus crossed by random, collinear and point triangles: hundreds of crossings, found by
  // the tree's descent against itself exactly as by trying every edge against every face.
  std::mt19937 rng(2024);
  Eigen::MatrixXd Vs;
  Eigen::MatrixXi Fs;
  test_mesh(24, 12, 300, rng, Vs, Fs);
  const auto soup = edge_face_crossings(Vs, Fs);
  CHECK(soup.size() > 200);
  CHECK(listed(soup) == brute(Vs, Fs));
  for (const EdgeFaceCrossing& x : soup) {  // the point lies on its edge
    const Eigen::Vector3d p = Vs.row(x.a).transpose(), q = Vs.row(x.b).transpose();
    CHECK((x.point - p).norm() + (q - x.point).norm() == doctest::Approx((q - p).norm()).epsilon(1e-9));
  }
  // With a region: exactly the crossings of the edges whose box meets it, on a prebuilt tree.
  const Eigen::AlignedBox3d region(Eigen::Vector3d(-1, -1, -1), Eigen::Vector3d(1.5, 2, 0.5));
  std::vector<std::tuple<int, int, int>> inside;
  for (const auto& [a, b, f] : brute(Vs, Fs)) {
    const Eigen::Vector3d p = Vs.row(a).transpose(), q = Vs.row(b).transpose();
    if (region.intersects(Eigen::AlignedBox3d(p.cwiseMin(q), p.cwiseMax(q)))) inside.emplace_back(a, b, f);
  }
  CHECK(inside.size() > 20);
  CHECK(inside.size() < soup.size());
  CHECK(listed(edge_face_crossings(Vs, Fs, TriangleTree(Vs, Fs), &region)) == inside);
  const Eigen::AlignedBox3d far(Eigen::Vector3d(10, 10, 10), Eigen::Vector3d(11, 11, 11));
  CHECK(edge_face_crossings(Vs, Fs, TriangleTree(Vs, Fs), &far).empty());
  // A single face and an empty mesh have nothing to cross.
  CHECK(edge_face_crossings(Vs, Fs.topRows(1)).empty());
  CHECK(edge_face_crossings(Vs, Eigen::MatrixXi(0, 3)).empty());
}

TEST_CASE("geodesic distance from a vertex on a 10k-vertex icosphere is within 1% of the great-circle distance") {
  const double r = 2.0;
  Eigen::MatrixXd V;
  Eigen::MatrixXi F;
  icosphere(5, r, V, F);  // 10242 vertices, 20480 faces
  auto solver = GeodesicSolver::build(V, F);
  REQUIRE(solver);
  const double h = mean_edge_length(V, F);
  for (const int source : {0, 5000, 10241}) {
    const auto d = solver->from_vertices({source});
    REQUIRE(d);
    CHECK((*d)[source] == 0.0);
    Eigen::VectorXd truth(V.rows());
    const Vector3d s = V.row(source).transpose() / r;
    for (int v = 0; v < V.rows(); ++v)
      truth[v] = r * std::acos(std::clamp(s.dot(V.row(v).transpose() / r), -1.0, 1.0));
    const GeodesicError e = compare(*d, truth, h);
    MESSAGE("from vertex " << source << ": mean relative " << e.mean_relative << ", max relative "
                           << e.max_relative << ", max absolute " << e.max_absolute << " (edge " << h << ")");
    // Measured: mean 0.10–0.15%, max 0.6–0.74% relative, max 0.61 h absolute (near the antipode,
    // where the fronts focus).
    CHECK(e.mean_relative < 0.01);
    CHECK(e.max_relative < 0.015);
    CHECK(e.max_absolute < 0.75 * h);
  }
}

TEST_CASE("geodesic distance from a latitude circle of edge points is |latitude difference|·R within 1%") {
  const double r = 1.5;
  Eigen::MatrixXd V;
  Eigen::MatrixXi F;
  icosphere(5, r, V, F);
  auto solver = GeodesicSolver::build(V, F);
  REQUIRE(solver);
  const Topology topo = build_topology(F, static_cast<int>(V.rows()));
  const double h = mean_edge_length(V, F);
  for (const double latitude : {0.3517, -0.9031, 0.0123}) {
    const double z0 = r * std::sin(latitude);
    // The plane z = z0 cuts the convex icosphere in a convex polygon, so its crossings of the
    // edges, ordered by longitude, form the closed contour.
    std::vector<std::pair<double, EdgePoint>> crossings;
    for (int e = 0; e < topo.num_edges(); ++e) {
      const int a = topo.E(e, 0), b = topo.E(e, 1);
      const double za = V(a, 2), zb = V(b, 2);
      if ((za - z0) * (zb - z0) >= 0) continue;
      const double t = (z0 - za) / (zb - za);
      const Vector3d p = (1 - t) * V.row(a) + t * V.row(b);
      crossings.push_back({std::atan2(p.y(), p.x()), {a, b, t}});
    }
    std::sort(crossings.begin(), crossings.end(), [](auto& x, auto& y) { return x.first < y.first; });
    std::vector<EdgePoint> contour;
    for (const auto& c : crossings) contour.push_back(c.second);
    const auto d = solver->from_edge_points(contour);
    REQUIRE(d);
    Eigen::VectorXd truth(V.rows());
    for (int v = 0; v < V.rows(); ++v) truth[v] = r * std::abs(std::asin(V(v, 2) / r) - latitude);
    const GeodesicError e = compare(*d, truth, h);
    MESSAGE("from latitude " << latitude << " (" << contour.size() << " edge points): mean relative "
                             << e.mean_relative << ", max relative " << e.max_relative << ", max absolute "
                             << e.max_absolute << " (edge " << h << ")");
    // Measured: mean 0.12–0.25%, max 1–2.1% relative, max 0.4 h absolute (at the pole, a focus).
    CHECK(e.mean_relative < 0.01);
    CHECK(e.max_relative < 0.04);
    CHECK(e.max_absolute < 0.5 * h);
  }
}

TEST_CASE("geodesic distance stays within 1% on irregular spheres: a UV sphere and a jittered icosphere") {
  const double r = 1.0;
  // UV sphere: 128 longitudes × 64 latitudes, thin triangles near the poles.
  const int nu = 128, nv = 64;
  Eigen::MatrixXd U((nv - 1) * nu + 2, 3);
  std::vector<std::array<int, 3>> faces;
  for (int i = 1; i < nv; ++i)
    for (int j = 0; j < nu; ++j) {
      const double th = M_PI * i / nv, ph = 2 * M_PI * j / nu;
      U.row((i - 1) * nu + j) << std::sin(th) * std::cos(ph), std::sin(th) * std::sin(ph), std::cos(th);
    }
  const int north = (nv - 1) * nu, south = north + 1;
  U.row(north) << 0, 0, 1;
  U.row(south) << 0, 0, -1;
  for (int j = 0; j < nu; ++j) {
    const int j1 = (j + 1) % nu;
    faces.push_back({north, j, j1});
    faces.push_back({south, (nv - 2) * nu + j1, (nv - 2) * nu + j});
    for (int i = 0; i + 1 < nv - 1; ++i) {
      const int a = i * nu + j, b = i * nu + j1, c = (i + 1) * nu + j1, d = (i + 1) * nu + j;
      faces.push_back({a, d, c});
      faces.push_back({a, c, b});
    }
  }
  Eigen::MatrixXi UF(static_cast<Eigen::Index>(faces.size()), 3);
  for (size_t f = 0; f < faces.size(); ++f) UF.row(f) << faces[f][0], faces[f][1], faces[f][2];
  // Jittered icosphere: every vertex moved up to 0.35 edge lengths along the sphere.
  Eigen::MatrixXd J;
  Eigen::MatrixXi JF;
  icosphere(5, r, J, JF);
  const double hj = mean_edge_length(J, JF);
  std::mt19937 rng(17);
  std::uniform_real_distribution<double> jitter(-0.2 * hj, 0.2 * hj);
  for (int v = 0; v < J.rows(); ++v) {
    const Vector3d p = J.row(v).transpose() + Vector3d(jitter(rng), jitter(rng), jitter(rng));
    J.row(v) = r * p.normalized().transpose();
  }
  auto check_sphere = [&](const Eigen::MatrixXd& V, const Eigen::MatrixXi& F, const char* name) {
    const double h = mean_edge_length(V, F);
    for (const int source : {0, static_cast<int>(V.rows() / 3)}) {
      const auto d = geodesic_distance(V, F, {source});
      REQUIRE(d);
      Eigen::VectorXd truth(V.rows());
      const Vector3d s = V.row(source).transpose();
      for (int v = 0; v < V.rows(); ++v) truth[v] = r * std::acos(std::clamp(s.dot(V.row(v).transpose()), -1.0, 1.0));
      const GeodesicError e = compare(*d, truth, h);
      MESSAGE(std::string(name) << ", " << F.rows() << " faces, from vertex " << source << ": mean relative " << e.mean_relative
                   << ", max relative " << e.max_relative << ", max absolute " << e.max_absolute << " (edge " << h << ")");
      CHECK(e.mean_relative < 0.01);
    }
  };
  check_sphere(U, UF, "uv sphere");
  check_sphere(J, JF, "jittered icosphere");
}

namespace {

// Rows of unit-spaced vertices `h` apart, every other row shifted by half a unit: isosceles
// triangles whose apex angle 2·atan(1 / 2h) is obtuse for h < 1/2.
void staggered_grid(int columns, int rows, double h, Eigen::MatrixXd& V, Eigen::MatrixXi& F) {
  auto id = [&](int i, int j) { return i * (columns + 1) + j; };
  V.resize((rows + 1) * (columns + 1), 3);
  for (int i = 0; i <= rows; ++i)
    for (int j = 0; j <= columns; ++j) V.row(id(i, j)) << j + 0.5 * (i % 2), i * h, 0;
  std::vector<std::array<int, 3>> faces;
  for (int i = 0; i < rows; ++i)
    for (int j = 0; j < columns; ++j) {
      if (i % 2 == 0) {
        faces.push_back({id(i, j), id(i, j + 1), id(i + 1, j)});
        if (j + 1 < columns) faces.push_back({id(i, j + 1), id(i + 1, j + 1), id(i + 1, j)});
      } else {
        faces.push_back({id(i, j), id(i + 1, j + 1), id(i + 1, j)});
        faces.push_back({id(i, j), id(i, j + 1), id(i + 1, j + 1)});
      }
    }
  F.resize(static_cast<Eigen::Index>(faces.size()), 3);
  for (size_t f = 0; f < faces.size(); ++f) F.row(f) << faces[f][0], faces[f][1], faces[f][2];
}

}  // namespace

TEST_CASE("geodesic distance stays exact on flat meshes of obtuse triangles, up to 175 degrees") {
  // Without unfolding the obtuse corners the front crossed these rows along zigzag edges: distances
  // 21% (136°) to 400% (175°) too long on average.
  for (const double h : {0.2, 0.05, 0.02}) {
    Eigen::MatrixXd V;
    Eigen::MatrixXi F;
    const int rows = static_cast<int>(std::lround(30 / h));
    staggered_grid(30, rows, h, V, F);
    const int source = (rows / 2) * 31 + 15;
    const auto d = geodesic_distance(V, F, {source});
    REQUIRE(d);
    double sum = 0.0, worst = 0.0;
    int count = 0;
    for (int v = 0; v < V.rows(); ++v) {
      const double truth = (V.row(v) - V.row(source)).norm();
      if (truth < 2.0) continue;  // within two triangles the front is still a polygon
      const double e = std::abs((*d)[v] - truth) / truth;
      sum += e, worst = std::max(worst, e), ++count;
    }
    MESSAGE("apex angle " << 2 * std::atan(0.5 / h) * 180 / M_PI << " degrees: mean relative " << sum / count
                          << ", max relative " << worst);
    CHECK(sum / count < 1e-3);
    CHECK(worst < 0.02);
  }
  // Faces repeating a corner next to obtuse ones stop the unfolding there; nothing else changes.
  Eigen::MatrixXd V;
  Eigen::MatrixXi F;
  staggered_grid(10, 50, 0.2, V, F);
  const auto clean = geodesic_distance(V, F, {0});
  Eigen::MatrixXi G(F.rows() + 2, 3);
  G << F, F(0, 0), F(0, 1), F(0, 1), F(1, 2), F(1, 2), F(1, 2);
  const auto with_degenerate = geodesic_distance(V, G, {0});
  REQUIRE(clean);
  REQUIRE(with_degenerate);
  CHECK(with_degenerate->allFinite());
  CHECK(((*with_degenerate) - (*clean)).cwiseAbs().maxCoeff() < 1e-9 * clean->maxCoeff());
}

TEST_CASE("geodesic distance stays within 1% on a sphere of 150-degree triangles") {
  // UV sphere with every other latitude ring turned by half a segment: 32 segments, 128 rings,
  // apex angles up to 152°. (More rings per segment would corrugate the surface itself: its
  // geodesics would no longer follow the sphere's.)
  const int segments = 32, rings = 128;
  auto id = [&](int i, int j) { return 1 + (i - 1) * segments + ((j % segments) + segments) % segments; };
  const int nv = 2 + (rings - 1) * segments;
  Eigen::MatrixXd V(nv, 3);
  V.row(0) << 0, 0, 1;
  V.row(nv - 1) << 0, 0, -1;
  for (int i = 1; i < rings; ++i)
    for (int j = 0; j < segments; ++j) {
      const double th = M_PI * i / rings, ph = 2 * M_PI * (j + 0.5 * (i % 2)) / segments;
      V.row(id(i, j)) << std::sin(th) * std::cos(ph), std::sin(th) * std::sin(ph), std::cos(th);
    }
  std::vector<std::array<int, 3>> faces;
  for (int j = 0; j < segments; ++j) {
    faces.push_back({0, id(1, j), id(1, j + 1)});
    faces.push_back({nv - 1, id(rings - 1, j + 1), id(rings - 1, j)});
  }
  for (int i = 1; i + 1 < rings; ++i)
    for (int j = 0; j < segments; ++j) {
      if (i % 2 == 1) {
        faces.push_back({id(i, j), id(i + 1, j), id(i + 1, j + 1)});
        faces.push_back({id(i, j), id(i + 1, j + 1), id(i, j + 1)});
      } else {
        faces.push_back({id(i, j), id(i + 1, j), id(i, j + 1)});
        faces.push_back({id(i, j + 1), id(i + 1, j), id(i + 1, j + 1)});
      }
    }
  Eigen::MatrixXi F(static_cast<Eigen::Index>(faces.size()), 3);
  for (size_t f = 0; f < faces.size(); ++f) F.row(f) << faces[f][0], faces[f][1], faces[f][2];
  const int source = id(rings / 2, 0);
  const auto d = geodesic_distance(V, F, {source});
  REQUIRE(d);
  const Vector3d s = V.row(source).transpose();
  double sum = 0.0;
  int count = 0;
  for (int v = 0; v < nv; ++v) {
    const double truth = std::acos(std::clamp(s.dot(V.row(v).transpose()), -1.0, 1.0));
    if (truth < 0.2 || truth > M_PI - 0.2) continue;  // near the source, and where fronts focus
    sum += std::abs((*d)[v] - truth) / truth, ++count;
  }
  MESSAGE("obtuse sphere: mean relative " << sum / count << " (22% without the unfolding)");
  CHECK(sum / count < 0.01);
}

TEST_CASE("geodesic distance is +inf on components the sources do not reach, exact along a flat grid") {
  Eigen::MatrixXd V1;
  Eigen::MatrixXi F1;
  icosphere(2, 1.0, V1, F1);
  Eigen::MatrixXd V(2 * V1.rows(), 3);
  V << V1, V1.rowwise() + Eigen::RowVector3d(5, 0, 0);
  Eigen::MatrixXi F(2 * F1.rows(), 3);
  F << F1, F1.array() + static_cast<int>(V1.rows());
  const auto d = geodesic_distance(V, F, {3});
  REQUIRE(d);
  for (int v = 0; v < V1.rows(); ++v) CHECK(std::isfinite((*d)[v]));
  for (int v = static_cast<int>(V1.rows()); v < V.rows(); ++v) CHECK((*d)[v] == kInf);

  // On a flat mesh the unfolding update is exact for a point source wherever the straight path
  // crosses triangles; distances along grid lines follow edges exactly.
  const int n = 30;
  Eigen::MatrixXd G((n + 1) * (n + 1), 3);
  Eigen::MatrixXi T(2 * n * n, 3);
  for (int i = 0; i <= n; ++i)
    for (int j = 0; j <= n; ++j) G.row(i * (n + 1) + j) << i, j, 0;
  for (int i = 0; i < n; ++i)
    for (int j = 0; j < n; ++j) {
      const int a = i * (n + 1) + j, b = a + n + 1;
      T.row(2 * (i * n + j)) << a, b, b + 1;
      T.row(2 * (i * n + j) + 1) << a, b + 1, a + 1;
    }
  const int centre = (n / 2) * (n + 1) + n / 2;
  const auto g = geodesic_distance(G, T, {centre});
  REQUIRE(g);
  double worst = 0;
  for (int v = 0; v < G.rows(); ++v) {
    const double exact = (G.row(v) - G.row(centre)).norm();
    worst = std::max(worst, std::abs((*g)[v] - exact) / std::max(exact, 1.0));
  }
  MESSAGE("flat grid: worst relative error " << worst);
  CHECK(worst < 0.02);
}

TEST_CASE("geodesic edge points at vertices match vertex sources; invalid sources are errors") {
  Eigen::MatrixXd V;
  Eigen::MatrixXi F;
  icosphere(3, 1.0, V, F);
  auto solver = GeodesicSolver::build(V, F);
  REQUIRE(solver);
  const auto from_vertex = solver->from_vertices({F(0, 1)});
  const auto from_point = solver->from_edge_points({{F(0, 0), F(0, 1), 1.0}});
  REQUIRE(from_vertex);
  REQUIRE(from_point);
  CHECK(((*from_vertex) - (*from_point)).cwiseAbs().maxCoeff() < 1e-14);
  // A single point inside an edge: its edge's ends start at their exact distance.
  const auto mid = solver->from_edge_points({{F(0, 0), F(0, 1), 0.25}});
  REQUIRE(mid);
  const double len = (V.row(F(0, 0)) - V.row(F(0, 1))).norm();
  CHECK((*mid)[F(0, 0)] == doctest::Approx(0.25 * len));
  CHECK((*mid)[F(0, 1)] == doctest::Approx(0.75 * len));

  CHECK(!solver->from_vertices({}));
  CHECK(!solver->from_vertices({static_cast<int>(V.rows())}));
  CHECK(!solver->from_edge_points({{0, 1, 1.5}}));
  CHECK(!solver->from_edge_points({{0, -1, 0.5}}));
  int antipode = 0;
  (V * V.row(0).transpose()).minCoeff(&antipode);
  const auto far = solver->from_edge_points({{0, antipode, 0.5}});
  REQUIRE(!far);
  CHECK(far.error().message.find("share no face") != std::string::npos);
  Eigen::MatrixXi bad = F;
  bad(3, 1) = -2;
  const auto broken = GeodesicSolver::build(V, bad);
  REQUIRE(!broken);
  CHECK(broken.error().message.find("face 3") != std::string::npos);
}

}  // namespace icomp_tests_spatial
