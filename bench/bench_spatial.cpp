// Spatial queries on real meshes: AABB tree build time, closest-point and ray-cast throughput, and
// geodesic (fast marching) precompute and per-query time, on the largest Labeled-PSB mesh and on
// one of about 20k faces (the size a §4 zone computation handles per border per mesh).
#include <ctime>
#include <filesystem>
#include <fstream>
#include <random>

#include "bench_support.hpp"
#include "icomp/core/topology.hpp"
#include "icomp/io/off.hpp"
#include "icomp/spatial/aabb_tree.hpp"
#include "icomp/spatial/geodesic.hpp"

using namespace icomp;
using Eigen::Vector3d;

namespace {

// Face count from an OFF header ("OFF" then "#V #F #E"), to pick meshes without parsing them all.
long off_face_count(const std::string& path) {
  std::ifstream in(path);
  std::string magic;
  long nv = 0, nf = 0;
  if (!(in >> magic) || magic != "OFF" || !(in >> nv >> nf)) return -1;
  return nf;
}

Vector3d surface_point(const Mesh& m, std::mt19937& rng) {
  std::uniform_int_distribution<int> pick(0, m.num_faces() - 1);
  std::uniform_real_distribution<double> u01(0.0, 1.0);
  const int f = pick(rng);
  double s = u01(rng), t = u01(rng);
  if (s + t > 1) s = 1 - s, t = 1 - t;
  return (1 - s - t) * m.V.row(m.F(f, 0)).transpose() + s * m.V.row(m.F(f, 1)).transpose() +
         t * m.V.row(m.F(f, 2)).transpose();
}

// A closed contour of edge points: the mesh's crossings with the plane through its centroid normal
// to its longest box axis, ordered by angle around the centroid.
std::vector<EdgePoint> plane_contour(const Mesh& m) {
  const Topology topo = build_topology(m);
  const Eigen::RowVector3d lo = m.V.colwise().minCoeff(), hi = m.V.colwise().maxCoeff();
  int axis;
  (hi - lo).maxCoeff(&axis);
  const Eigen::RowVector3d centre = m.V.colwise().mean();
  const int u = (axis + 1) % 3, w = (axis + 2) % 3;
  std::vector<std::pair<double, EdgePoint>> crossings;
  for (int e = 0; e < topo.num_edges(); ++e) {
    const int a = topo.E(e, 0), b = topo.E(e, 1);
    const double za = m.V(a, axis) - centre[axis], zb = m.V(b, axis) - centre[axis];
    if (za * zb >= 0) continue;
    const double t = za / (za - zb);
    const Eigen::RowVector3d p = (1 - t) * m.V.row(a) + t * m.V.row(b);
    crossings.push_back({std::atan2(p[w] - centre[w], p[u] - centre[u]), {a, b, t}});
  }
  std::sort(crossings.begin(), crossings.end(), [](auto& x, auto& y) { return x.first < y.first; });
  std::vector<EdgePoint> contour;
  for (const auto& c : crossings) contour.push_back(c.second);
  return contour;
}

// Wall-clock median (bench_support) and the median CPU time of this thread over the same runs: the
// machine is shared, so per-core throughput targets are judged on CPU time.
struct Timing {
  double wall, cpu;
};
double thread_cpu_seconds() {
  timespec ts;
  clock_gettime(CLOCK_THREAD_CPUTIME_ID, &ts);
  return ts.tv_sec + 1e-9 * ts.tv_nsec;
}
Timing measure(const std::function<void()>& f, int repeats) {
  std::vector<double> cpu;
  const double wall = icomp_bench::median_seconds([&] {
    const double start = thread_cpu_seconds();
    f();
    cpu.push_back(thread_cpu_seconds() - start);
  }, repeats);
  cpu.erase(cpu.begin());  // the warm-up run
  std::sort(cpu.begin(), cpu.end());
  return {wall, cpu[cpu.size() / 2]};
}
void add(icomp_bench::Report& report, const std::string& name, const std::string& size, const Timing& t,
         int repeats, nlohmann::json extra = nlohmann::json::object()) {
  extra["cpu_seconds"] = t.cpu;
  report.add(name, size, t.wall, repeats, extra);
}

void bench_mesh(icomp_bench::Report& report, const Mesh& mesh, const std::string& role) {
  const std::string size = mesh.name + " (" + std::to_string(mesh.num_faces()) + " faces, " +
                           std::to_string(mesh.num_vertices()) + " vertices)";
  const double diagonal = bounding_box_diagonal(mesh.V);
  std::mt19937 rng(2016);

  TriangleTree tree;
  add(report, "aabb_build/" + role, size, measure([&] { tree = TriangleTree(mesh.V, mesh.F); }, 5), 5);

  // Queries near the surface: surface points displaced (per axis, Gaussian) by 0.1% and by 1% of
  // the diagonal (about a tenth of and about one mean edge length on these meshes).
  const int nq = 200000;
  double checksum = 0.0;
  for (const double offset_fraction : {0.001, 0.01}) {
    std::normal_distribution<double> offset(0.0, offset_fraction * diagonal);
    std::vector<Vector3d> near(nq);
    for (auto& p : near) p = surface_point(mesh, rng) + Vector3d(offset(rng), offset(rng), offset(rng));
    const Timing t = measure([&] {
      for (const auto& p : near) checksum += tree.closest_point(p).squared_distance;
    }, 5);
    add(report, "aabb_closest_point_near/" + role, size, t, 5,
        {{"offset_sigma_over_diagonal", offset_fraction}, {"queries", nq},
         {"queries_per_second", nq / t.wall}, {"queries_per_cpu_second", nq / t.cpu},
         {"target_queries_per_cpu_second", 1e6}, {"meets_target", nq / t.cpu >= 1e6}});
  }

  // Queries anywhere in the bounding box grown by half its diagonal.
  const Eigen::RowVector3d lo = mesh.V.colwise().minCoeff(), hi = mesh.V.colwise().maxCoeff();
  std::uniform_real_distribution<double> u01(0.0, 1.0);
  std::vector<Vector3d> box(nq);
  for (auto& p : box)
    for (int k = 0; k < 3; ++k) p[k] = lo[k] - 0.5 * diagonal + u01(rng) * (hi[k] - lo[k] + diagonal);
  const Timing t_box = measure([&] {
    for (const auto& p : box) checksum += tree.closest_point(p).squared_distance;
  }, 3);
  add(report, "aabb_closest_point_box/" + role, size, t_box, 3,
      {{"queries", nq}, {"queries_per_cpu_second", nq / t_box.cpu}});

  // Rays from points in the box towards random surface points (all hit).
  const int nr = 100000;
  std::vector<std::pair<Vector3d, Vector3d>> rays(nr);
  for (int i = 0; i < nr; ++i) rays[i] = {box[i], surface_point(mesh, rng) - box[i]};
  int hits = 0;
  const Timing t_first = measure([&] {
    hits = 0;
    for (const auto& r : rays) hits += tree.first_hit(r.first, r.second).has_value();
  }, 3);
  add(report, "aabb_first_hit/" + role, size, t_first, 3,
      {{"rays", nr}, {"rays_per_cpu_second", nr / t_first.cpu}, {"hit_fraction", double(hits) / nr}});
  size_t crossings = 0;
  const Timing t_all = measure([&] {
    crossings = 0;
    for (const auto& r : rays) crossings += tree.all_hits(r.first, r.second).size();
  }, 3);
  add(report, "aabb_all_hits/" + role, size, t_all, 3,
      {{"rays", nr}, {"rays_per_cpu_second", nr / t_all.cpu}, {"mean_crossings", double(crossings) / nr}});

  // Geodesic distance: precompute once, then one query per border (from vertices, from a contour).
  std::optional<GeodesicSolver> solver;
  add(report, "geodesic_precompute/" + role, size,
      measure([&] { solver.emplace(*GeodesicSolver::build(mesh.V, mesh.F)); }, 5), 5);
  std::uniform_int_distribution<int> pick(0, mesh.num_vertices() - 1);
  const Timing t_vertex = measure([&] { checksum += (*solver->from_vertices({pick(rng)}))[0]; }, 9);
  add(report, "geodesic_from_vertex/" + role, size, t_vertex, 9,
      {{"target_cpu_seconds_per_query", 0.05}, {"meets_target", t_vertex.cpu < 0.05}});
  const std::vector<EdgePoint> contour = plane_contour(mesh);
  const Timing t_contour = measure([&] { checksum += (*solver->from_edge_points(contour))[0]; }, 9);
  add(report, "geodesic_from_edge_points/" + role, size, t_contour, 9,
      {{"edge_points", contour.size()}, {"target_cpu_seconds_per_query", 0.05},
       {"meets_target", t_contour.cpu < 0.05}, {"checksum", checksum}});
}

}  // namespace

int main() {
  const std::string root = std::string(ICOMP_SHARED_DATA_DIR) + "/lpsb";
  if (!std::filesystem::exists(root)) {
    std::printf("{\"benchmarks\": [], \"skipped\": \"no ../shared/data\"}\n");
    return 0;
  }
  // The largest mesh, and the one closest to 20k faces (ties: the first path in sorted order).
  std::vector<std::string> paths;
  for (const auto& dir : std::filesystem::directory_iterator(root))
    if (dir.is_directory())
      for (const auto& file : std::filesystem::directory_iterator(dir.path()))
        if (file.path().extension() == ".off") paths.push_back(file.path().string());
  std::sort(paths.begin(), paths.end());
  std::string largest, mid;
  long largest_faces = -1, mid_gap = -1;
  for (const auto& p : paths) {
    const long nf = off_face_count(p);
    if (nf > largest_faces) largest_faces = nf, largest = p;
    if (nf > 0 && (mid_gap < 0 || std::abs(nf - 20000) < mid_gap)) mid_gap = std::abs(nf - 20000), mid = p;
  }
  icomp_bench::Report report;
  for (const auto& [path, role] : {std::pair{largest, "largest"}, std::pair{mid, "20k"}}) {
    auto mesh = read_off(path);
    if (!mesh) {
      std::fprintf(stderr, "%s\n", mesh.error().message.c_str());
      return 1;
    }
    mesh->name = std::filesystem::path(path).parent_path().filename().string() + "/" + mesh->name;
    bench_mesh(report, *mesh, role);
  }
  report.print();
  return 0;
}
