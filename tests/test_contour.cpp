// Contour optimization (§4): local frames, surface contours and vertex flips, intermediate zones,
// the dissimilarity D / E_dis and its gradient, the flow on tubes with a known answer, snapping,
// and the flow on FourLeg borders.
#include <doctest/doctest.h>

#include <algorithm>
#include <cmath>
#include <functional>
#include <random>
#include <set>

#include "icomp/collection/build_collection.hpp"
#include "icomp/contour/contour_cut.hpp"
#include "icomp/contour/contour_flow.hpp"
#include "icomp/contour/dissimilarity.hpp"
#include "icomp/contour/intermediate_zone.hpp"
#include "icomp/contour/local_frame.hpp"
#include "icomp/contour/snap.hpp"
#include "icomp/contour/surface_contour.hpp"
#include "icomp/core/topology.hpp"
#include "icomp/io/labels.hpp"
#include "icomp/io/off.hpp"
#include "test_support.hpp"

// A namespace per suite: the suites compile together (tests/CMakeLists.txt), and each has its own helpers.
namespace icomp_tests_contour {
using namespace icomp;

namespace {

// A closed tube along z (surface of revolution): rings at z ∈ [-1, 1] with radius r(z), closed by a
// pole vertex at each end. Region 0 = faces below z = 0, region 1 = above; the border is the z = 0 ring.
struct Tube {
  Mesh mesh;
  Eigen::VectorXi side;
  std::vector<int> loop;
  int rings = 0, around = 0;
};

Tube make_tube(const std::function<double(double)>& radius, int rings, int around, const std::string& name) {
  Tube tube;
  tube.rings = rings;
  tube.around = around;
  Mesh& m = tube.mesh;
  m.name = name;
  const int nv = rings * around + 2;
  m.V.resize(nv, 3);
  for (int i = 0; i < rings; ++i) {
    const double z = -1.0 + 2.0 * i / (rings - 1);
    for (int j = 0; j < around; ++j) {
      const double a = 2 * M_PI * (j + 0.5 * (i % 2)) / around;  // staggered rings: no symmetric diagonals
      m.V.row(i * around + j) << radius(z) * std::cos(a), radius(z) * std::sin(a), z;
    }
  }
  const int bottom = rings * around, top = bottom + 1;
  m.V.row(bottom) << 0, 0, -1.0 - 0.5 * radius(-1.0);
  m.V.row(top) << 0, 0, 1.0 + 0.5 * radius(1.0);
  std::vector<Eigen::Vector3i> faces;
  for (int i = 0; i + 1 < rings; ++i)
    for (int j = 0; j < around; ++j) {
      const int a = i * around + j, b = i * around + (j + 1) % around;
      const int c = (i + 1) * around + (j + 1) % around, d = (i + 1) * around + j;
      if (i % 2 == 0) {  // ring i+1 is shifted by half a step: split along the shorter diagonal
        faces.push_back({a, b, d});
        faces.push_back({b, c, d});
      } else {
        faces.push_back({a, b, c});
        faces.push_back({a, c, d});
      }
    }
  for (int j = 0; j < around; ++j) {
    faces.push_back({bottom, (j + 1) % around, j});
    faces.push_back({top, (rings - 1) * around + j, (rings - 1) * around + (j + 1) % around});
  }
  m.F.resize(static_cast<Eigen::Index>(faces.size()), 3);
  for (size_t f = 0; f < faces.size(); ++f) m.F.row(f) = faces[f].transpose();
  tube.side.resize(m.F.rows());
  for (int f = 0; f < m.F.rows(); ++f) {
    const double z = (m.V(m.F(f, 0), 2) + m.V(m.F(f, 1), 2) + m.V(m.F(f, 2), 2)) / 3;
    tube.side(f) = z < 0 ? 0 : 1;
  }
  // Middle ring, ordered so region 0 (below) is on the left seen from outside: clockwise from +z.
  const int mid = (rings - 1) / 2;
  for (int j = around - 1; j >= 0; --j) tube.loop.push_back(mid * around + j);
  return tube;
}

// Closest point on a closed polyline by checking every segment (independent of SegmentTree).
ClosestPoint brute_closest(const Eigen::MatrixXd& P, const Eigen::Vector3d& x) {
  ClosestPoint best;
  best.squared_distance = std::numeric_limits<double>::infinity();
  const int n = static_cast<int>(P.rows());
  for (int i = 0; i < n; ++i) {
    const Eigen::Vector3d a = P.row(i).transpose(), b = P.row((i + 1) % n).transpose();
    const Eigen::Vector3d d = b - a;
    const double s = d.squaredNorm() > 0 ? std::clamp((x - a).dot(d) / d.squaredNorm(), 0.0, 1.0) : 0.0;
    const Eigen::Vector3d c = a + s * d;
    if ((x - c).squaredNorm() < best.squared_distance) {
      best.squared_distance = (x - c).squaredNorm();
      best.point = c;
      best.primitive = i;
      best.barycentric = Eigen::Vector3d(1 - s, s, 0);
    }
  }
  return best;
}

// D(c_p, c_q) from the framed samples with brute-force closest points.
double brute_dissimilarity(const FramedContour& p, const FramedContour& q, double lambda) {
  double sum = 0;
  const int n = static_cast<int>(q.local_points.rows());
  for (Eigen::Index k = 0; k < p.local_sample_points.rows(); ++k) {
    const ClosestPoint c = brute_closest(q.local_points, p.local_sample_points.row(k).transpose());
    const double s = c.barycentric(1);
    const Eigen::Vector3d nu =
        ((1 - s) * q.local_normals.row(c.primitive) + s * q.local_normals.row((c.primitive + 1) % n)).normalized().transpose();
    sum += c.squared_distance - lambda * p.local_sample_normals.row(k).dot(nu);
  }
  return sum / p.local_sample_points.rows();
}

// A planar circle of radius r about `center` in the plane with unit normal n (normals point outward in-plane).
void circle(double r, const Eigen::Vector3d& center, const Eigen::Vector3d& n, int count, Eigen::MatrixXd& P, Eigen::MatrixXd& N) {
  const Eigen::Vector3d u = n.unitOrthogonal(), v = n.cross(u);
  P.resize(count, 3);
  N.resize(count, 3);
  for (int i = 0; i < count; ++i) {
    const double a = 2 * M_PI * i / count;
    const Eigen::Vector3d radial = std::cos(a) * u + std::sin(a) * v;
    P.row(i) = (center + r * radial).transpose();
    N.row(i) = radial.transpose();
  }
}

// Checks a new individual loop: closed, simple, made of mesh edges with side-0 faces on the left
// and side-1 faces on the right, and the sides each one connected piece.
void check_individual_loop(const Mesh& mesh, const std::vector<int>& loop, const Eigen::VectorXi& side) {
  const Topology topo = build_topology(mesh);
  REQUIRE(loop.size() >= 3);
  std::vector<int> seen(mesh.num_vertices(), 0);
  for (int v : loop) ++seen[v];
  for (int v : loop) CHECK(seen[v] == 1);
  for (size_t i = 0; i < loop.size(); ++i) {
    const int u = loop[i], v = loop[(i + 1) % loop.size()];
    const int e = topo.edge_between(u, v);
    REQUIRE(e >= 0);
    int left = -1, right = -1;
    for (int j = 0; j < 2; ++j) {
      const int f = topo.EF(e, j);
      for (int k = 0; k < 3; ++k)
        if (mesh.F(f, k) == u && mesh.F(f, (k + 1) % 3) == v) left = f;
        else if (mesh.F(f, k) == v && mesh.F(f, (k + 1) % 3) == u) right = f;
    }
    REQUIRE(left >= 0);
    REQUIRE(right >= 0);
    CHECK(side(left) == 0);
    CHECK(side(right) == 1);
  }
  // Count 0|1 border edges: all of them are on the loop.
  int border_edges = 0;
  for (int e = 0; e < topo.num_edges(); ++e)
    if (side(topo.EF(e, 0)) >= 0 && side(topo.EF(e, 1)) >= 0 && side(topo.EF(e, 0)) != side(topo.EF(e, 1))) ++border_edges;
  CHECK(border_edges == static_cast<int>(loop.size()));
  for (int s = 0; s < 2; ++s) {
    Eigen::VectorXi only = side;
    for (int f = 0; f < only.size(); ++f) only(f) = side(f) == s ? 0 : -1;
    Mesh part;
    std::vector<int> keep;
    for (int f = 0; f < only.size(); ++f) if (only(f) == 0) keep.push_back(f);
    part.V = mesh.V;
    part.F.resize(static_cast<Eigen::Index>(keep.size()), 3);
    for (size_t i = 0; i < keep.size(); ++i) part.F.row(i) = mesh.F.row(keep[i]);
    Eigen::VectorXi comp;
    CHECK(face_components(build_topology(part), comp) == 1);
  }
}

std::vector<char> all_zone(const Mesh& m) { return std::vector<char>(m.num_faces(), 1); }

// An individual loop checked on the mesh it belongs to: the input cut along the contour (when the
// result is a cut) or the input itself (a snapped loop).
void check_individual_loop(const Mesh& input, const IndividualLoop& result) {
  if (result.cut.loop.empty()) {
    check_individual_loop(input, result.loop, result.side);
    return;
  }
  Mesh cut = input;
  Eigen::VectorXi side = result.side;
  Eigen::VectorXd no_weights;
  auto loop = apply_contour_cut(cut, result.cut, input.num_vertices(), {}, side, {0, 1}, no_weights);
  REQUIRE(loop);
  check_individual_loop(cut, *loop, side);
}

double closed_polyline_length(const Eigen::MatrixXd& P) {
  double length = 0;
  for (Eigen::Index i = 0; i < P.rows(); ++i) length += (P.row((i + 1) % P.rows()) - P.row(i)).norm();
  return length;
}

Eigen::MatrixXd positions_of(const Eigen::MatrixXd& V, const std::vector<int>& loop) {
  Eigen::MatrixXd P(static_cast<Eigen::Index>(loop.size()), 3);
  for (size_t i = 0; i < loop.size(); ++i) P.row(static_cast<Eigen::Index>(i)) = V.row(loop[i]);
  return P;
}

double surface_area(const Mesh& m) {
  double area = 0;
  for (int f = 0; f < m.num_faces(); ++f)
  {
    const Eigen::Vector3d a = m.V.row(m.F(f, 0)).transpose(), b = m.V.row(m.F(f, 1)).transpose(), c = m.V.row(m.F(f, 2)).transpose();
    area += 0.5 * (b - a).cross(c - a).norm();
  }
  return area;
}

}  // namespace

TEST_CASE("local frame puts a tilted circle's centroid at the origin, its plane on xy, side 1 up and the up axis on +y") {
  const Eigen::Vector3d n = Eigen::Vector3d(0.3, -0.2, 1.0).normalized(), center(1, 2, 3);
  Eigen::MatrixXd P, N;
  circle(0.7, center, n, 200, P, N);
  const LocalFrame frame = fit_local_frame(P, n, Eigen::Vector3d::UnitY());
  CHECK((frame.origin - center).norm() < 1e-12);
  CHECK((frame.normal() - n).norm() < 1e-9);
  const Eigen::MatrixXd L = frame.points_to_local(P);
  CHECK(L.col(2).cwiseAbs().maxCoeff() < 1e-9);
  // +y of the frame is the projection of world +y onto the plane (analytic).
  const Eigen::Vector3d y = (Eigen::Vector3d::UnitY() - n.y() * n).normalized();
  CHECK((frame.rotation.row(1).transpose() - y).norm() < 1e-9);
  CHECK(std::abs(frame.rotation.determinant() - 1) < 1e-12);
  // The normal flips with the side direction; an up axis parallel to the normal falls back to +z.
  CHECK((fit_local_frame(P, -n, Eigen::Vector3d::UnitY()).normal() + n).norm() < 1e-9);
  CHECK(frame_up_axis(Eigen::Vector3d(0, 1, 0.05), LocalFrameOptions{}).isApprox(Eigen::Vector3d::UnitZ()));
  CHECK(frame_up_axis(Eigen::Vector3d(1, 0.2, 0), LocalFrameOptions{}).isApprox(Eigen::Vector3d::UnitY()));
  // A loop with side 0 on its left seen from outside a tube: side0_to_side1_direction points to side 1 (+z).
  Tube tube = make_tube([](double) { return 0.5; }, 21, 24, "tube");
  Eigen::MatrixXd ring(tube.loop.size(), 3);
  for (size_t i = 0; i < tube.loop.size(); ++i) ring.row(i) = tube.mesh.V.row(tube.loop[i]);
  CHECK(side0_to_side1_direction(ring).normalized().z() > 0.999);
}

TEST_CASE("contour from a tube's border loop traces the loop and stays one loop through 400 random vertex flips") {
  Tube tube = make_tube([](double z) { return 0.5 + 0.1 * z; }, 41, 32, "tube");
  const Topology topo = build_topology(tube.mesh);
  auto c = contour_from_loop(tube.mesh, topo, tube.side, tube.loop, "tube");
  REQUIRE(c);
  const std::vector<char> zone = all_zone(tube.mesh);
  REQUIRE(check_contour(tube.mesh, topo, *c, zone));
  // Every contour vertex sits on a loop vertex.
  const Eigen::MatrixXd P = contour_points(tube.mesh, topo, *c);
  for (Eigen::Index i = 0; i < P.rows(); ++i) CHECK(std::abs(P(i, 2)) < 1e-12);
  std::mt19937 rng(7);
  int flipped = 0;
  for (int round = 0; round < 4000 && flipped < 400; ++round) {
    const int e = c->edges[rng() % c->edges.size()];
    const int v = topo.E(e, rng() % 2);
    // Keep away from the poles so the curve wanders but does not collapse.
    if (std::abs(tube.mesh.V(v, 2)) > 0.8 || !can_flip_vertex(tube.mesh, topo, *c, zone, v)) continue;
    const int created = flip_vertex(topo, *c, v, 0.3);
    REQUIRE(created >= 0);
    REQUIRE(order_contour(tube.mesh, topo, *c, created));
    REQUIRE(check_contour(tube.mesh, topo, *c, zone));
    ++flipped;
  }
  CHECK(flipped == 400);
  // The snapped loop of the wandering curve is a valid simple loop splitting the tube in two.
  for (int e : c->edges) c->t[e] = std::uniform_real_distribution<double>(0, 1)(rng);
  auto snapped = snap_contour(tube.mesh, topo, *c, tube.side, "tube");
  REQUIRE(snapped);
  check_individual_loop(tube.mesh, snapped->loop, snapped->side);
}

TEST_CASE("cutting a tube along a wandering contour: the loop is the contour, the surface closed and unchanged") {
  Tube tube = make_tube([](double z) { return 0.5 + 0.1 * z; }, 41, 32, "tube");
  const Topology topo = build_topology(tube.mesh);
  int tried = 0, succeeded = 0;
  for (unsigned seed = 11; seed < 19; ++seed) {
  CAPTURE(seed);
  auto c = contour_from_loop(tube.mesh, topo, tube.side, tube.loop, "tube");
  REQUIRE(c);
  const std::vector<char> zone = all_zone(tube.mesh);
  std::mt19937 rng(seed);
  for (int flipped = 0, round = 0; round < 4000 && flipped < 200; ++round) {
    const int e = c->edges[rng() % c->edges.size()];  // two statements: the same draws with any compiler
    const int v = topo.E(e, rng() % 2);
    if (std::abs(tube.mesh.V(v, 2)) > 0.8 || !can_flip_vertex(tube.mesh, topo, *c, zone, v)) continue;
    REQUIRE(order_contour(tube.mesh, topo, *c, flip_vertex(topo, *c, v, 0.3)));
    ++flipped;
  }
  for (int e : c->edges) c->t[e] = std::uniform_real_distribution<double>(0.02, 0.98)(rng);
  const Eigen::MatrixXd contour = contour_points(tube.mesh, topo, *c);
  const double area = surface_area(tube.mesh);
  auto snapped = snap_contour(tube.mesh, topo, *c, tube.side, "tube");
  REQUIRE(snapped);
  double snapped_length = 0;
  for (size_t i = 0; i < snapped->loop.size(); ++i)
    snapped_length += (tube.mesh.V.row(snapped->loop[i]) - tube.mesh.V.row(snapped->loop[(i + 1) % snapped->loop.size()])).norm();
  for (double snap : {0.0, 0.15, 0.25}) {  // 0.25: the pipeline's default
    CAPTURE(snap);
    auto cut = cut_along_contour(tube.mesh, topo, *c, tube.side, snap, "tube");
    ++tried;
    // A cut may refuse (the pipeline then snaps, with a warning) but never returns a bad mesh.
    if (!cut) {
      MESSAGE("seed " << seed << ", snap " << snap << ": " << cut.error().message);
      continue;
    }
    ++succeeded;
    Mesh mesh = tube.mesh;
    Eigen::VectorXi side = cut->side;
    Eigen::VectorXd weights = tube.mesh.V.col(2);  // a weight that is the height interpolates to the height
    auto loop = apply_contour_cut(mesh, *cut, tube.mesh.num_vertices(), {}, side, {0, 1}, weights);
    REQUIRE(loop);
    CHECK(mesh.num_vertices() == tube.mesh.num_vertices() + static_cast<int>(cut->vertices.size()));
    CHECK((weights - mesh.V.col(2)).cwiseAbs().maxCoeff() < 1e-12);
    // Closed, the same surface, and the loop splits it as the contour does.
    const Topology after = build_topology(mesh);
    for (int e = 0; e < after.num_edges(); ++e) REQUIRE(after.edge_face_count[e] == 2);
    CHECK(surface_area(mesh) == doctest::Approx(area).epsilon(1e-12));
    check_individual_loop(mesh, *loop, side);
    // Every loop vertex is a contour point, or an edge end within `snap` of one.
    double worst = 0;
    for (int v : *loop) {
      double nearest = 1e300;
      for (Eigen::Index i = 0; i < contour.rows(); ++i) nearest = std::min(nearest, (mesh.V.row(v) - contour.row(i)).norm());
      worst = std::max(worst, nearest);
      if (v >= tube.mesh.num_vertices()) CHECK(nearest < 1e-12);
    }
    const double length = closed_polyline_length(positions_of(mesh.V, *loop));
    MESSAGE("snap " << snap << ": " << cut->vertices.size() << " new vertices, loop " << loop->size() << " vertices, length "
                    << length << " (contour " << closed_polyline_length(contour) << ", snapped loop " << snapped_length
                    << "), farthest loop vertex from the contour " << worst);
    if (snap == 0.0) {
      CHECK(loop->size() == contour.rows());
      CHECK(length == doctest::Approx(closed_polyline_length(contour)).epsilon(1e-12));
    }
    CHECK(worst <= snap * 0.2);  // edges here are shorter than 0.2
  }
  }
  MESSAGE(succeeded << " of " << tried << " random contours cut");
  CHECK(succeeded >= tried * 2 / 3);  // measured 20 of 24; the rest refuse (pinch) and the pipeline snaps
}

TEST_CASE("cut along a tilted plane section: the loop is as long as the section, the snapped loop zigzags") {
  // The contour is the zero set of φ = z − 0.3·x − 0.013 (a tilted section of a cylinder: an
  // ellipse), built directly as a level set: side by the sign of φ, t where φ crosses zero.
  Tube tube = make_tube([](double) { return 0.5; }, 41, 32, "tube");
  const Topology topo = build_topology(tube.mesh);
  auto phi = [&](int v) { return tube.mesh.V(v, 2) - 0.3 * tube.mesh.V(v, 0) - 0.013; };
  SurfaceContour c;
  c.side.assign(tube.mesh.num_vertices(), 0);
  for (int v = 0; v < tube.mesh.num_vertices(); ++v) c.side[v] = phi(v) < 0 ? 0 : 1;
  c.t.assign(topo.num_edges(), 0.0);
  int seed = -1;
  for (int e = 0; e < topo.num_edges(); ++e)
    if (contour_edge_crosses(topo, c, e)) {
      const double a = phi(topo.E(e, 0)), b = phi(topo.E(e, 1));
      c.t[e] = a / (a - b);
      seed = e;
    }
  REQUIRE(order_contour(tube.mesh, topo, c, seed));
  const double section = closed_polyline_length(contour_points(tube.mesh, topo, c));
  // The ellipse with semi-axes 0.5 and 0.5·√(1 + 0.09) (Ramanujan's perimeter), the polyline a little shorter.
  const double a = 0.5 * std::sqrt(1.09), b = 0.5, h = (a - b) * (a - b) / ((a + b) * (a + b));
  const double ellipse = M_PI * (a + b) * (1 + 3 * h / (10 + std::sqrt(4 - 3 * h)));
  CHECK(section == doctest::Approx(ellipse).epsilon(0.01));
  auto snapped = snap_contour(tube.mesh, topo, c, tube.side, "tube");
  REQUIRE(snapped);
  const double snapped_length = closed_polyline_length(positions_of(tube.mesh.V, snapped->loop));
  auto cut = cut_along_contour(tube.mesh, topo, c, tube.side, 0.15, "tube");
  REQUIRE_MESSAGE(cut, icomp_test::error_text(cut));
  Mesh mesh = tube.mesh;
  Eigen::VectorXi side = cut->side;
  Eigen::VectorXd no_weights;
  auto loop = apply_contour_cut(mesh, *cut, tube.mesh.num_vertices(), {}, side, {0, 1}, no_weights);
  REQUIRE(loop);
  check_individual_loop(mesh, *loop, side);
  const double cut_length = closed_polyline_length(positions_of(mesh.V, *loop));
  MESSAGE("tilted section " << section << " (ellipse " << ellipse << "): cut loop " << cut_length << ", snapped loop "
                            << snapped_length);
  CHECK(std::abs(cut_length - section) < 0.01 * section);  // measured 0.2 %
  CHECK(snapped_length > 1.04 * section);                  // measured 5.7 % longer
}

TEST_CASE("a vertex flip is allowed exactly when the curve stays one loop inside the zone") {
  Tube tube = make_tube([](double) { return 0.5; }, 31, 24, "tube");
  const Topology topo = build_topology(tube.mesh);
  auto c = contour_from_loop(tube.mesh, topo, tube.side, tube.loop, "tube");
  REQUIRE(c);
  const std::vector<char> everywhere = all_zone(tube.mesh);
  // Zone = faces touching the border ring: ring vertices may flip, their neighbours may not.
  std::vector<char> zone(tube.mesh.num_faces(), 0);
  const int mid = (tube.rings - 1) / 2;
  for (int f = 0; f < tube.mesh.num_faces(); ++f)
    for (int k = 0; k < 3; ++k)
      if (tube.mesh.F(f, k) < tube.rings * tube.around && tube.mesh.F(f, k) / tube.around == mid) zone[f] = 1;
  CHECK(can_flip_vertex(tube.mesh, topo, *c, zone, tube.loop[0]));
  CHECK_FALSE(can_flip_vertex(tube.mesh, topo, *c, zone, (mid + 1) * tube.around));
  CHECK(can_flip_vertex(tube.mesh, topo, *c, everywhere, (mid + 1) * tube.around));
  // Make the curve wiggle, then try every vertex near it: an allowed flip keeps one valid loop,
  // a refused one (with the whole mesh as zone) would break it.
  std::mt19937 rng(5);
  for (int round = 0; round < 300; ++round) {
    const int v = topo.E(c->edges[rng() % c->edges.size()], rng() % 2);
    if (std::abs(tube.mesh.V(v, 2)) > 0.7 || !can_flip_vertex(tube.mesh, topo, *c, everywhere, v)) continue;
    REQUIRE(order_contour(tube.mesh, topo, *c, flip_vertex(topo, *c, v, 0.5)));
  }
  int allowed = 0, refused = 0;
  for (int v = 0; v < tube.rings * tube.around; ++v) {
    bool near = false;
    for (int i = topo.vv_start[v]; i < topo.vv_start[v + 1]; ++i) near |= c->side[topo.vv[i]] != c->side[v];
    if (!near) continue;
    SurfaceContour d = *c;
    const bool ok = can_flip_vertex(tube.mesh, topo, d, everywhere, v);
    const int created = flip_vertex(topo, d, v, 0.5);
    const bool valid = created >= 0 && order_contour(tube.mesh, topo, d, created) && check_contour(tube.mesh, topo, d, everywhere);
    CHECK(ok == valid);
    (ok ? allowed : refused) += 1;
  }
  CHECK(allowed > 10);
  CHECK(refused > 0);
}

TEST_CASE("intermediate zone holds just over half of each region's area, nearest faces first") {
  Tube tube = make_tube([](double z) { return 0.5 + 0.2 * z; }, 41, 32, "tube");
  Eigen::VectorXd distance(tube.mesh.num_vertices());
  for (int v = 0; v < tube.mesh.num_vertices(); ++v) distance(v) = std::abs(tube.mesh.V(v, 2));  // distance-like
  const std::vector<char> zone = intermediate_zone(tube.mesh, tube.side, distance, ZoneOptions{});
  const Eigen::VectorXd area = face_areas(tube.mesh.V, tube.mesh.F);
  for (int s = 0; s < 2; ++s) {
    double total = 0, inside = 0, farthest_in = 0, nearest_out = 1e9;
    for (int f = 0; f < tube.mesh.num_faces(); ++f) {
      if (tube.side(f) != s) continue;
      const double d = std::max({distance(tube.mesh.F(f, 0)), distance(tube.mesh.F(f, 1)), distance(tube.mesh.F(f, 2))});
      total += area(f);
      if (zone[f]) { inside += area(f); farthest_in = std::max(farthest_in, d); }
      else nearest_out = std::min(nearest_out, d);
    }
    CHECK(inside > 0.5 * total);
    CHECK(inside < 0.6 * total);  // one ring of faces holds < 5% of a region
    CHECK(farthest_in < nearest_out);
  }
  ZoneOptions fixed;
  fixed.distance = 0.2;
  const std::vector<char> narrow = intermediate_zone(tube.mesh, tube.side, distance, fixed);
  for (int f = 0; f < tube.mesh.num_faces(); ++f) {
    const double d = std::max({distance(tube.mesh.F(f, 0)), distance(tube.mesh.F(f, 1)), distance(tube.mesh.F(f, 2))});
    CHECK(static_cast<bool>(narrow[f]) == (d <= 0.2));
  }
}

TEST_CASE("D matches brute-force closest points and the analytic (r1 - r2)^2 of concentric circles") {
  Eigen::MatrixXd P1, N1, P2, N2;
  circle(0.5, Eigen::Vector3d(0, 0, 0), Eigen::Vector3d::UnitZ(), 400, P1, N1);
  circle(0.8, Eigen::Vector3d(3, 1, 2), Eigen::Vector3d(0.2, 0.1, 1).normalized(), 300, P2, N2);
  const Eigen::Vector3d up = Eigen::Vector3d::UnitY();
  const FramedContour a = frame_contour(P1, N1, 128, up), b = frame_contour(P2, N2, 128, up);
  // Concentric and coplanar in their frames: every closest distance is 0.3 (polygon error < 1e-4).
  CHECK(directed_dissimilarity(a, b, 0.0) == doctest::Approx(0.09).epsilon(1e-3));
  CHECK(directed_dissimilarity(b, a, 0.0) == doctest::Approx(0.09).epsilon(1e-3));
  // Normals agree everywhere: the λ term subtracts λ.
  CHECK(directed_dissimilarity(a, b, 0.2) == doctest::Approx(0.09 - 0.2).epsilon(1e-3));
  // Irregular contours: tree and brute force agree to rounding.
  std::mt19937 rng(3);
  std::uniform_real_distribution<double> jitter(-0.1, 0.1);
  for (Eigen::Index i = 0; i < P1.rows(); i += 3) P1.row(i) += Eigen::RowVector3d(jitter(rng), jitter(rng), jitter(rng));
  for (Eigen::Index i = 0; i < P2.rows(); i += 2) N2.row(i) = (N2.row(i) + Eigen::RowVector3d(0, 0, 0.5)).normalized();
  const FramedContour c = frame_contour(P1, N1, 64, up), d = frame_contour(P2, N2, 64, up);
  CHECK(directed_dissimilarity(c, d, 0.13) == doctest::Approx(brute_dissimilarity(c, d, 0.13)).epsilon(1e-12));
  CHECK(directed_dissimilarity(d, c, 0.13) == doctest::Approx(brute_dissimilarity(d, c, 0.13)).epsilon(1e-12));
  CHECK(symmetric_dissimilarity(P1, N1, P2, N2, 0.13, 64, up) ==
        doctest::Approx(brute_dissimilarity(c, d, 0.13) + brute_dissimilarity(d, c, 0.13)).epsilon(1e-12));
  // Samples are uniformly spaced in arclength: (k + 1/2)/N of the length, checked by walking the polyline.
  const ContourSamples& s = c.samples;
  for (int k = 0; k < 64; ++k) {
    double walked = 0;
    for (int j = 0; j < s.segment[k]; ++j) walked += (P1.row(j + 1) - P1.row(j)).norm();
    walked += s.u[k] * (P1.row((s.segment[k] + 1) % P1.rows()) - P1.row(s.segment[k])).norm();
    CHECK(walked == doctest::Approx((k + 0.5) / 64 * s.length).epsilon(1e-9));
  }
}

TEST_CASE("analytic gradient of E_dis (and of the flow's length term) with respect to edge parameters matches central differences, frames fixed or refitted") {
  Tube t1 = make_tube([](double z) { return 0.5 + 0.2 * z; }, 21, 16, "a");
  Tube t2 = make_tube([](double z) { return 0.4 + 0.1 * z * z; }, 21, 20, "b");
  std::vector<Tube*> tubes{&t1, &t2};
  std::vector<Topology> topo;
  std::vector<SurfaceContour> c;
  std::vector<Eigen::MatrixXd> normals;
  std::mt19937 rng(11);
  for (Tube* t : tubes) {
    topo.push_back(build_topology(t->mesh));
    auto s = contour_from_loop(t->mesh, topo.back(), t->side, t->loop, t->mesh.name);
    REQUIRE(s);
    for (int e : s->edges) s->t[e] = std::uniform_real_distribution<double>(0.2, 0.8)(rng);
    c.push_back(*s);
    normals.push_back(vertex_normals(t->mesh.V, t->mesh.F));
  }
  const double lambda = 0.07;
  const int samples = 48;
  const Eigen::Vector3d up = Eigen::Vector3d::UnitY();
  std::vector<LocalFrame> frames;
  auto framed_with = [&](const std::vector<SurfaceContour>& cs, bool fit) {
    std::vector<FramedContour> out;
    for (size_t i = 0; i < cs.size(); ++i) {
      const Eigen::MatrixXd P = contour_points(tubes[i]->mesh, topo[i], cs[i]);
      const Eigen::MatrixXd N = contour_normals(normals[i], topo[i], cs[i]);
      out.push_back(fit ? frame_contour(P, N, samples, up) : frame_contour(P, N, samples, frames[i]));
    }
    return out;
  };
  const std::vector<FramedContour> base = framed_with(c, true);
  for (const auto& f : base) frames.push_back(f.frame);
  // Tilt the frames so the check does not rely on them being exact fits.
  for (auto& f : frames) f.rotation = f.rotation * Eigen::AngleAxisd(0.2, Eigen::Vector3d(1, 1, 0).normalized()).toRotationMatrix();
  // d energy / d t at contour vertex v of contour i, by central differences of step h.
  auto central_difference = [&](int i, int v, const auto& energy_of) {
    const int e = c[i].edges[v];
    const double h = 1e-6;
    std::vector<SurfaceContour> plus = c, minus = c;
    plus[i].t[e] += h;
    minus[i].t[e] -= h;
    return (energy_of(plus) - energy_of(minus)) / (2 * h);
  };
  // Both with the frames held fixed (tilted) and with the frames refitted to the contours (the flow's E_dis).
  for (bool refit : {false, true}) {
    std::vector<ContourGradient> g;
    dissimilarity_energy(framed_with(c, refit), lambda, &g);
    int checked = 0;
    double largest = 0;
    for (int i = 0; i < 2; ++i) {
      const Eigen::VectorXd gt = contour_parameter_gradient(tubes[i]->mesh, topo[i], normals[i], c[i], g[i]);
      largest = std::max(largest, gt.cwiseAbs().maxCoeff());
      for (int v = 0; v < c[i].size(); v += 3) {
        const double fd = central_difference(i, v, [&](const std::vector<SurfaceContour>& x) {
          return dissimilarity_energy(framed_with(x, refit), lambda);
        });
        CHECK(gt(v) == doctest::Approx(fd).epsilon(1e-4).scale(1e-3 * largest));
        ++checked;
      }
    }
    CHECK(checked > 10);
    CHECK(largest > 1e-5);
  }
  // The flow's objective with the length term (ContourOptions::smoothness), frames refitted.
  std::vector<contour_detail::MeshContour> mc(2);
  for (int i = 0; i < 2; ++i) {
    mc[i].mesh = &tubes[i]->mesh;
    mc[i].topo = topo[i];
    mc[i].vertex_normals = normals[i];
  }
  const std::vector<double> length_weight{0.3, 0.2};
  std::vector<Eigen::VectorXd> gt, unused;
  contour_detail::energy_and_gradient(mc, c, framed_with(c, true), lambda, length_weight, gt);
  int checked = 0;
  for (int i = 0; i < 2; ++i)
    for (int v = 0; v < c[i].size(); v += 3) {
      const double fd = central_difference(i, v, [&](const std::vector<SurfaceContour>& x) {
        return contour_detail::energy_and_gradient(mc, x, framed_with(x, true), lambda, length_weight, unused);
      });
      CHECK(gt[i](v) == doctest::Approx(fd).epsilon(1e-4).scale(1e-3 * gt[i].cwiseAbs().maxCoeff()));
      ++checked;
    }
  CHECK(checked > 10);
}

namespace {

// Arclength-weighted mean distance from the tube axis.
double mean_radius(const Eigen::MatrixXd& P) {
  const ContourSamples s = sample_closed_polyline(P, Eigen::MatrixXd::Zero(P.rows(), 3), 512);
  double r = 0;
  for (Eigen::Index i = 0; i < s.points.rows(); ++i) r += s.points.row(i).head<2>().norm();
  return r / s.points.rows();
}

void check_border_result(const std::vector<Tube*>& tubes, const BorderContours& r) {
  REQUIRE(r.meshes.size() == tubes.size());
  for (size_t i = 1; i < r.energy_history.size(); ++i) CHECK(r.energy_history[i] <= r.energy_history[i - 1]);
  CHECK(r.energy_after <= r.energy_before);
  for (size_t i = 0; i < tubes.size(); ++i) check_individual_loop(tubes[i]->mesh, r.meshes[i]);
}

}  // namespace

TEST_CASE("flow moves two tubes' loops to cross-sections of matching radius, E_dis never rising, snapped loops valid") {
  // r_a(z) = 0.55 + 0.2 z and r_b(z) = 0.45 + 0.2 z: the radii match when z_a - z_b = -0.5.
  Tube a = make_tube([](double z) { return 0.55 + 0.2 * z; }, 41, 32, "a");
  Tube b = make_tube([](double z) { return 0.45 + 0.2 * z; }, 41, 36, "b");
  std::vector<ContourInput> in{{a.mesh, a.side, a.loop}, {b.mesh, b.side, b.loop}};
  ContourOptions options;
  options.border_name = "a|b";
  options.alpha = 0;  // the walls have equal slopes, so normals carry no information here; pure geometry
  auto r = optimize_border_contours(in, options);
  REQUIRE(r);
  MESSAGE("tubes: E_dis " << r->energy_before << " -> " << r->energy_after << " (snapped " << r->energy_snapped << "), "
          << r->iterations << " iterations, " << r->accepted_steps << " accepted, " << r->vertex_flips << " flips");
  check_border_result({&a, &b}, *r);
  const double ra = mean_radius(r->meshes[0].contour), rb = mean_radius(r->meshes[1].contour);
  CHECK(std::abs(ra - rb) < 0.01);  // was 0.1
  CHECK(r->energy_after < 0.01 * r->energy_before);
  CHECK(r->energy_snapped < 0.1 * r->energy_before);  // the cut's vertex snapping costs some of the gain
  for (const auto& m : r->meshes) {
    // A plane section of the tube (E_dis cannot tell a slightly tilted section from a straight one):
    // within one ring spacing (0.05) of its least-squares plane, centred within half of one on the
    // axis. The flow's path depends on the last bits of its arithmetic (a 1e-14 change of the input
    // moves its contours by up to 6e-6 of an edge on the built-in example): this tube's contours came out
    // wavy by ±0.012 with Eigen's SIMD and by ±0.026 (954 iterations instead of 377) without it.
    const FramedContour f = frame_contour(m.contour, Eigen::MatrixXd::Zero(m.contour.rows(), 3), 256, Eigen::Vector3d::UnitY());
    CHECK(f.local_points.col(2).cwiseAbs().maxCoeff() < 0.05);
    CHECK(f.frame.origin.head<2>().norm() < 0.025);
  }
  CHECK(r->vertex_flips > 50);
  // The skip option passes the borders through.
  ContourOptions skip = options;
  skip.optimize = false;
  auto s = optimize_border_contours(in, skip);
  REQUIRE(s);
  CHECK(s->meshes[0].loop == a.loop);
  CHECK(s->meshes[1].side == b.side);
  CHECK(s->energy_after == s->energy_before);
}

TEST_CASE("the nearest-pairs objective of large borders: each contour's most alike others, and a flow over those pairs that descends") {
  // Circles of radii 0.30, 0.31, 0.50, 0.51, 0.70, 0.71: each one's most alike is its twin.
  std::vector<FramedContour> circles;
  for (double r : {0.30, 0.50, 0.70, 0.31, 0.51, 0.71}) {
    Eigen::MatrixXd P(48, 3);
    for (int i = 0; i < 48; ++i) P.row(i) << r * std::cos(2 * M_PI * i / 48), r * std::sin(2 * M_PI * i / 48), 0;
    circles.push_back(frame_contour(P, Eigen::MatrixXd::Zero(48, 3), 64, Eigen::Vector3d::UnitY()));
  }
  // Each one's nearest is its twin; the spanning tree joins the twins 0.31-0.50 and 0.51-0.70.
  CHECK(contour_detail::nearest_pairs(circles, 0.0, 1) == ContourPairs{{0, 3}, {1, 3}, {1, 4}, {2, 4}, {2, 5}});
  const ContourPairs two = contour_detail::nearest_pairs(circles, 0.0, 2);
  CHECK(two.size() < 15);
  CHECK(std::count(two.begin(), two.end(), std::pair<int, int>{0, 5}) == 0);  // 0.30 and 0.71: nobody's nearest
  // The same sum over all pairs or over the list, for the list of every pair.
  ContourPairs every;
  for (int p = 0; p < 6; ++p)
    for (int q = p + 1; q < 6; ++q) every.push_back({p, q});
  CHECK(dissimilarity_energy(circles, 0.05, nullptr, &every) == doctest::Approx(dissimilarity_energy(circles, 0.05)).epsilon(1e-12));

  // Six tubes in two families of radius: with all_pairs_up_to 3 the flow compares each with its 2
  // most alike (within its family) and the spanning tree's pair between the families; its
  // objective never rises, and E_dis over every pair falls too.
  std::vector<Tube> tubes;
  for (int i = 0; i < 6; ++i) {
    const double r0 = (i % 2 ? 0.45 : 0.55) + 0.01 * i;
    tubes.push_back(make_tube([r0](double z) { return r0 + 0.2 * z; }, 41, 32 + 2 * i, "t" + std::to_string(i)));
  }
  std::vector<ContourInput> in;
  for (const Tube& t : tubes) in.emplace_back(t.mesh, t.side, t.loop);
  ContourOptions options;
  options.border_name = "tubes";
  options.alpha = 0;
  options.all_pairs_up_to = 3;
  options.neighbours = 2;
  auto r = optimize_border_contours(in, options);
  REQUIRE(r);
  CHECK(r->nearest_pairs);
  CHECK(r->compared_pairs <= 6 * 2);
  CHECK(r->compared_pairs < 15);
  for (size_t i = 1; i < r->energy_history.size(); ++i) CHECK(r->energy_history[i] <= r->energy_history[i - 1]);
  CHECK(r->energy_after < 0.5 * r->energy_before);  // E_dis over all 15 pairs (energy_before/after always are)
  MESSAGE("6 tubes, " << r->compared_pairs << " pairs: E_dis (all pairs) " << r->energy_before << " -> " << r->energy_after);
  // Up to all_pairs_up_to meshes the paper's objective runs.
  options.all_pairs_up_to = 6;
  auto all = optimize_border_contours(in, options);
  REQUIRE(all);
  CHECK_FALSE(all->nearest_pairs);
  CHECK(all->compared_pairs == 15);
}

TEST_CASE("the normal term (alpha > 0) improves normal agreement over alpha = 0") {
  // a: a cylinder of radius 0.5; b: r = 0.45 + 0.5 (z - 0.3)^2 matches radius 0.5 only where its
  // wall is tilted (z ≈ -0.02), and is parallel to a's wall at z = 0.3 (radius 0.45).
  Tube a = make_tube([](double) { return 0.5; }, 41, 32, "a");
  Tube b = make_tube([](double z) { return 0.45 + 0.5 * (z - 0.3) * (z - 0.3); }, 41, 32, "b");
  std::vector<ContourInput> in{{a.mesh, a.side, a.loop}, {b.mesh, b.side, b.loop}};
  ContourOptions with_normals, without;
  with_normals.alpha = 0.1;
  without.alpha = 0.0;
  auto r1 = optimize_border_contours(in, with_normals);
  auto r0 = optimize_border_contours(in, without);
  REQUIRE(r1);
  REQUIRE(r0);
  MESSAGE("normal agreement: alpha=0 " << r0->normal_agreement_after << ", alpha=0.1 " << r1->normal_agreement_after
          << " (start " << r0->normal_agreement_before << ")");
  CHECK(r1->normal_agreement_after > r0->normal_agreement_after + 0.005);
  check_border_result({&a, &b}, *r1);
  check_border_result({&a, &b}, *r0);
}

namespace {

// The border between two single-patch PSB labels as a side map and a loop (side 0 = label a on its
// left); false when the mesh lacks a label or the border is not one simple loop. A stand-in for
// the collection's borders, so this test does not depend on alignment and slot matching.
bool label_border(const Mesh& mesh, const std::string& a, const std::string& b, Eigen::VectorXi& side, std::vector<int>& loop) {
  int ia = -1, ib = -1;
  for (size_t i = 0; i < mesh.label_names.size(); ++i) {
    if (mesh.label_names[i] == a) ia = static_cast<int>(i);
    if (mesh.label_names[i] == b) ib = static_cast<int>(i);
  }
  if (ia < 0 || ib < 0) return false;
  const Topology topo = build_topology(mesh);
  side.resize(mesh.num_faces());
  for (int f = 0; f < mesh.num_faces(); ++f) side(f) = mesh.labels(f) == ia ? 0 : (mesh.labels(f) == ib ? 1 : -1);
  std::vector<int> next(mesh.num_vertices(), -1);
  int count = 0, start = -1;
  for (int f = 0; f < mesh.num_faces(); ++f) {
    if (side(f) != 0) continue;
    for (int k = 0; k < 3; ++k) {
      const int g = topo.opposite_face(topo.FE(f, k), f);
      if (g < 0 || side(g) != 1) continue;
      const int u = mesh.F(f, (k + 1) % 3), v = mesh.F(f, (k + 2) % 3);
      if (next[u] >= 0) return false;  // pinch
      next[u] = v;
      ++count;
      if (start < 0) start = u;
    }
  }
  if (count < 3) return false;
  loop.clear();
  for (int u = start;;) {
    loop.push_back(u);
    u = next[u];
    if (u < 0 || static_cast<int>(loop.size()) > count) return false;
    if (u == start) break;
  }
  return static_cast<int>(loop.size()) == count;
}

}  // namespace

TEST_CASE("on Bust, a border loop that runs around pockets of the other side gives one contour" * doctest::test_suite("data")) {
  // 302.off's face|neck loop passes through every neighbour of some neck vertices (a neck fan
  // joined to the rest of the neck only through a face whose corners are all loop vertices): with
  // the loop taken to side 0 those vertices were cut off and made contours of their own (18 and 5
  // crossing edges besides the loop's 350), and the build failed.
  if (!icomp_test::have_shared_data()) return;
  std::vector<Mesh> meshes;
  const std::string dir = icomp_test::shared_data_dir() + "/lpsb/Bust/";
  for (const int id : {301, 302, 304, 308, 310}) {
    auto m = read_off(dir + std::to_string(id) + ".off");
    REQUIRE(m);
    REQUIRE(read_labels(dir + std::to_string(id) + "_labels.txt", *m));
    meshes.push_back(std::move(*m));
  }
  auto collection = build_collection(meshes, CollectionOptions{});
  REQUIRE(collection);
  int checked = 0;
  for (const Border& border : collection->borders)
    for (size_t m = 0; m < collection->meshes.size(); ++m) {
      // (308's eye.left|face traced open until the collection repaired its pinch: the face met
      // one vertex on both sides of the eye.)
      if (border.loops[m].empty()) continue;
      const Mesh& mesh = collection->meshes[m];
      const Topology topo = build_topology(mesh);
      Eigen::VectorXi side(mesh.num_faces());
      for (int f = 0; f < mesh.num_faces(); ++f) {
        const int slot = collection->face_slot[m](f);
        side(f) = slot == border.slot_a ? 0 : slot == border.slot_b ? 1 : -1;
      }
      auto c = contour_from_loop(mesh, topo, side, border.loops[m], mesh.name);
      REQUIRE_MESSAGE(c, border.name << " on " << mesh.name << ": " << icomp_test::error_text(c));
      CHECK(check_contour(mesh, topo, *c, all_zone(mesh)));
      // It still traces the loop: every contour point is a loop vertex.
      const std::set<int> on_loop(border.loops[m].begin(), border.loops[m].end());
      for (int e : c->edges) {
        const int v = c->t[e] == 0.0 ? topo.E(e, 0) : topo.E(e, 1);
        CHECK(on_loop.count(v) == 1);
      }
      ++checked;
    }
  int loops = 0;
  for (const Border& border : collection->borders) loops += border.num_loops();
  CHECK(checked == loops);
  CHECK(checked >= 10);
}

TEST_CASE("on FourLeg, E_dis of the head|torso and tail|torso borders drops and every new loop is simple" * doctest::test_suite("data")) {
  if (!icomp_test::have_shared_data()) return;
  std::vector<Mesh> meshes;
  const std::string dir = icomp_test::shared_data_dir() + "/lpsb/FourLeg/";
  for (int id = 381; id <= 393; ++id) {
    auto m = read_off(dir + std::to_string(id) + ".off");
    REQUIRE(m);
    REQUIRE(read_labels(dir + std::to_string(id) + "_labels.txt", *m));
    meshes.push_back(std::move(*m));
  }
  for (const auto& [a, b] : std::vector<std::pair<std::string, std::string>>{{"head", "torso"}, {"tail", "torso"}}) {
    std::vector<ContourInput> in;
    std::vector<const Mesh*> used;
    for (const Mesh& m : meshes) {
      Eigen::VectorXi side;
      std::vector<int> loop;
      if (!label_border(m, a, b, side, loop)) continue;
      in.emplace_back(m, side, loop);
      used.push_back(&m);
    }
    REQUIRE(in.size() >= 3);
    ContourOptions options;
    options.border_name = a + "|" + b;
    auto r = optimize_border_contours(in, options);
    REQUIRE(r);
    MESSAGE(options.border_name << ": " << in.size() << " meshes, E_dis " << r->energy_before << " -> " << r->energy_after
            << " (snapped " << r->energy_snapped << "), " << r->iterations << " iterations, " << r->seconds << " s");
    // Relative to the bound E_dis >= -λ·#pairs, both the contours and the snapped loops improve by > 10%.
    const double floor = -r->lambda * in.size() * (in.size() - 1);
    CHECK(r->energy_after - floor < 0.9 * (r->energy_before - floor));
    CHECK(r->energy_snapped - floor < 0.9 * (r->energy_before - floor));
    CHECK(r->normal_agreement_after > r->normal_agreement_before);
    for (size_t i = 1; i < r->energy_history.size(); ++i) CHECK(r->energy_history[i] <= r->energy_history[i - 1]);
    int cut = 0;
    for (size_t i = 0; i < in.size(); ++i) {
      check_individual_loop(*used[i], r->meshes[i]);
      cut += !r->meshes[i].cut.loop.empty();
    }
    MESSAGE(options.border_name << ": " << cut << " of " << in.size() << " meshes cut along their contour");
    CHECK(cut == static_cast<int>(in.size()));
  }
}

}  // namespace icomp_tests_contour
