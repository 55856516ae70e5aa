// The run on the built-in example through §4 → §5.1 → §5.2: every stage's promise checked on
// the deformed meshes. (The §6 components stage is tested on its own in test_components.cpp.)
#include <doctest/doctest.h>

#include <chrono>
#include <cmath>
#include <cstdio>

#include "icomp/assembly/assemble.hpp"
#include "icomp/collection/build_collection.hpp"
#include "icomp/collection/example_creatures.hpp"
#include "icomp/pipeline.hpp"
#include "test_support.hpp"

using namespace icomp;

namespace {

const Collection& example_collection() {
  static const Collection collection = [] {
    ExampleOptions eo;
    eo.count = 4;
    auto meshes = example_creatures(eo);
    REQUIRE(meshes);
    CollectionOptions co;
    co.name = "creatures";
    auto c = build_collection(*meshes, co);
    REQUIRE(c);
    return *c;
  }();
  return collection;
}

const KitBuild& example_kit() {
  static const KitBuild kit = [] {
    std::vector<std::string> stages;
    auto start = std::chrono::steady_clock::now();
    BuildOptions options;
    options.build_components = false;
    auto built = build_kit(example_collection(), options, Progress([&](const std::string& s, double) {
                             if (stages.empty() || stages.back() != s) stages.push_back(s);
                             return true;
                           }));
    if (!built) MESSAGE(built.error().message);
    REQUIRE(built);
    MESSAGE("build_kit on 4 creatures: " << std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count() << " s");
    // The pipeline's own stages appear in order (stages below them may report too).
    size_t next = 0;
    const std::vector<std::string> expected{"contours", "common loops", "refinement"};
    for (const std::string& s : stages)
      if (next < expected.size() && s == expected[next]) ++next;
    CHECK(next == expected.size());
    return *built;
  }();
  return kit;
}

}  // namespace

TEST_CASE("example kit: every border's loops are its common loop up to a rigid motion (1e-6)") {
  const KitBuild& kit = example_kit();
  REQUIRE(!kit.report.borders.empty());
  for (const BorderReport& b : kit.report.borders) {
    INFO(b.name);
    CHECK(b.meshes == 4);
    CHECK(b.max_loop_mismatch_rel <= 1e-6);
    CHECK(b.E_dis_final <= b.E_dis_initial + 1e-9 * std::abs(b.E_dis_initial));  // E_dis may be negative
  }
}

TEST_CASE("example kit: every mesh is deformed, close to its rest shape, with finite energy") {
  const KitBuild& kit = example_kit();
  REQUIRE(kit.deformed.size() == 4);
  REQUIRE(kit.report.meshes.size() == 4);
  for (size_t m = 0; m < kit.deformed.size(); ++m) {
    const MeshReport& r = kit.report.meshes[m];
    INFO(r.name);
    CHECK(validate_mesh(kit.deformed[m]));
    CHECK(std::isfinite(r.arap_energy));
    CHECK(r.arap_energy >= 0);
    CHECK(r.max_displacement_rel < 0.25);  // interchangeability needs deformation, not a different shape
    CHECK(kit.distortion[m].size() == kit.deformed[m].num_vertices());
    CHECK(kit.distortion[m].minCoeff() >= 0);
  }
}

TEST_CASE("cancelling from the progress callback stops the run with a Cancelled error") {
  auto built = build_kit(example_collection(), BuildOptions{},
                         Progress([](const std::string& stage, double) { return stage != "common loops"; }));
  REQUIRE_FALSE(built);
  CHECK(built.error().code == ErrorCode::Cancelled);
}
