// Contour optimization (§4) on every border of the 13 FourLeg animals (Labeled PSB): per border the
// meshes, E_dis before → after (and of the snapped loops), iterations, vertex flips and seconds,
// plus the total (target: ≤ 10 s single thread, native). Borders and aligned meshes come from
// build_collection; each border runs once (the flow is deterministic; a rerun measures the same work).
#include <cstdio>
#include <ctime>
#include <string>
#include <vector>

#include "bench_support.hpp"
#include "icomp/collection/build_collection.hpp"
#include "icomp/contour/contour_flow.hpp"
#include "icomp/io/labels.hpp"
#include "icomp/io/off.hpp"

using namespace icomp;

int main() {
  const std::string dir = std::string(ICOMP_SHARED_DATA_DIR) + "/lpsb/FourLeg/";
  std::vector<Mesh> meshes;
  for (int id = 381; id <= 393; ++id) {
    auto m = read_off(dir + std::to_string(id) + ".off");
    if (!m) { std::fprintf(stderr, "%s\n", m.error().message.c_str()); return 1; }
    Status labels = read_labels(dir + std::to_string(id) + "_labels.txt", *m);
    if (!labels) { std::fprintf(stderr, "%s\n", labels.error().message.c_str()); return 1; }
    meshes.push_back(std::move(*m));
  }
  auto collection = build_collection(std::move(meshes), CollectionOptions{});
  if (!collection) { std::fprintf(stderr, "%s\n", collection.error().message.c_str()); return 1; }
  const Collection& c = *collection;
  // Per mesh precomputation shared by all its borders, timed with them.
  const double setup_start = icomp_bench::now_seconds();
  const std::clock_t setup_cpu_start = std::clock();
  std::vector<Topology> topology;
  std::vector<GeodesicSolver> geodesic;
  for (const Mesh& mesh : c.meshes) {
    topology.push_back(build_topology(mesh));
    auto solver = GeodesicSolver::build(mesh.V, mesh.F);
    if (!solver) { std::fprintf(stderr, "%s\n", solver.error().message.c_str()); return 1; }
    geodesic.push_back(std::move(*solver));
  }
  const double setup_seconds = icomp_bench::now_seconds() - setup_start;
  const double setup_cpu = double(std::clock() - setup_cpu_start) / CLOCKS_PER_SEC;

  icomp_bench::Report report;
  double total_seconds = setup_seconds, total_cpu = setup_cpu;
  int borders_run = 0, borders_dropped = 0;
  for (const Border& border : c.borders) {
    std::vector<ContourInput> in;
    for (size_t m = 0; m < c.meshes.size(); ++m) {
      if (border.loops[m].empty()) continue;
      Eigen::VectorXi side(c.meshes[m].num_faces());
      for (int f = 0; f < side.size(); ++f) {
        const int slot = c.face_slot[m](f);
        side(f) = slot == border.slot_a ? 0 : (slot == border.slot_b ? 1 : -1);
      }
      in.emplace_back(c.meshes[m], side, border.loops[m]);
      in.back().topology = &topology[m];
      in.back().geodesic = &geodesic[m];
    }
    if (in.size() < 2) continue;
    ContourOptions options;
    options.border_name = border.name;
    const std::clock_t cpu_start = std::clock();
    auto r = optimize_border_contours(in, options);
    const double cpu = double(std::clock() - cpu_start) / CLOCKS_PER_SEC;
    if (!r) {
      std::fprintf(stderr, "%s\n", r.error().message.c_str());
      report.add("contour " + border.name, std::to_string(in.size()) + " meshes", 0, 0, {{"error", r.error().message}});
      continue;
    }
    ++borders_run;
    borders_dropped += r->energy_after < r->energy_before ? 1 : 0;
    total_seconds += r->seconds;
    total_cpu += cpu;
    report.add("contour " + border.name, std::to_string(in.size()) + " meshes", r->seconds, 1,
               {{"meshes", in.size()},
                {"lambda", r->lambda},
                {"E_dis_before", r->energy_before},
                {"E_dis_after", r->energy_after},
                {"E_dis_snapped", r->energy_snapped},
                {"normal_agreement_before", r->normal_agreement_before},
                {"normal_agreement_after", r->normal_agreement_after},
                {"iterations", r->iterations},
                {"accepted_steps", r->accepted_steps},
                {"vertex_flips", r->vertex_flips},
                {"cpu_seconds", cpu}});
  }
  report.add("contour all FourLeg borders", std::to_string(borders_run) + " borders", total_seconds, 1,
             {{"borders", borders_run}, {"borders_where_E_dis_dropped", borders_dropped}, {"cpu_seconds", total_cpu},
              {"setup_seconds", setup_seconds}, {"target_seconds", 10.0}});
  report.print();
  return 0;
}
