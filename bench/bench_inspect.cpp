// `icomp inspect` cost (§3 collection building): reading and building lpsb category folders, a
// 23-mesh run (FourLeg's 13 animals + Ant's 10 insects in one collection) and 20 example creatures.
// Target: a 20-mesh folder inspects in under 2 s natively.
#include <string>
#include <sys/stat.h>
#include <vector>

#define ICOMP_GLTF_IMPLEMENTATION
#include "bench_support.hpp"
#include "icomp/collection/build_collection.hpp"
#include "icomp/collection/collection_report.hpp"
#include "icomp/collection/example_creatures.hpp"
#include "icomp/collection/load_collection.hpp"

namespace {

int total_faces(const std::vector<icomp::Mesh>& meshes) {
  int f = 0;
  for (const auto& m : meshes) f += m.num_faces();
  return f;
}

}  // namespace

int main() {
  icomp_bench::Report report;
  const std::string lpsb = std::string(ICOMP_SHARED_DATA_DIR) + "/lpsb";
  struct stat st;
  const bool have_data = ::stat(lpsb.c_str(), &st) == 0;
  if (have_data) {
    for (const char* category : {"FourLeg", "Ant", "Human", "Chair", "Bust"}) {
      const std::string dir = lpsb + "/" + category;
      icomp::Expected<icomp::Collection> c = icomp::load_collection(dir);
      const double t = icomp_bench::median_seconds([&] { (void)icomp::load_collection(dir); }, 3, false);
      report.add(std::string("inspect ") + category, std::to_string(c->meshes.size()) + " meshes", t, 3,
                 {{"faces", total_faces(c->meshes)}, {"buildable", c->buildable()}, {"problems", c->problems.size()}});
    }
    // 23 meshes in one build (their labels partly overlap: head, torso, leg).
    std::vector<icomp::Mesh> meshes;
    for (const char* category : {"FourLeg", "Ant"}) {
      icomp::CollectionInput in = icomp::read_collection_input(lpsb + "/" + category);
      for (auto& m : in.meshes) meshes.push_back(std::move(m));
    }
    const double read = icomp_bench::median_seconds([&] {
      (void)icomp::read_collection_input(lpsb + "/FourLeg");
      (void)icomp::read_collection_input(lpsb + "/Ant");
    }, 3, false);
    const double build = icomp_bench::median_seconds([&] { (void)icomp::build_collection(meshes, {}); }, 3, false);
    report.add("inspect FourLeg+Ant", "23 meshes", read + build, 3,
               {{"faces", total_faces(meshes)}, {"read_seconds", read}, {"build_seconds", build}, {"target_seconds", 2.0}});
  }
  icomp::ExampleOptions options;
  options.count = 20;
  std::vector<icomp::Mesh> creatures;
  const double generate = icomp_bench::median_seconds([&] { creatures = *icomp::example_creatures(options); }, 1, false);
  const double build = icomp_bench::median_seconds([&] { (void)icomp::build_collection(creatures, {}); }, 3, false);
  report.add("example creatures", "20 meshes", build, 3,
             {{"faces", total_faces(creatures)}, {"generate_seconds", generate}, {"target_seconds", 2.0}});
  report.print();
  return 0;
}
