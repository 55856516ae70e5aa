// The whole run on the built-in example: every stage's promise checked on the finished kit.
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
    auto built = build_kit(example_collection(), BuildOptions{}, Progress([&](const std::string& s, double) {
                             if (stages.empty() || stages.back() != s) stages.push_back(s);
                             return true;
                           }));
    if (!built) MESSAGE(built.error().message);
    REQUIRE(built);
    MESSAGE("build_kit on 4 creatures: " << std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count() << " s");
    CHECK(stages == std::vector<std::string>{"contours", "common loops", "refinement", "components"});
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
    CHECK(b.E_dis_final <= b.E_dis_initial * (1 + 1e-9));
  }
}

TEST_CASE("example kit: every component is watertight with positive volume and genus 0") {
  const KitBuild& kit = example_kit();
  CHECK(kit.kit.components.size() == kit.kit.slots.size() * 4);
  for (const ComponentReport& c : kit.report.components) {
    INFO(c.id);
    CHECK(c.watertight);
    CHECK(c.genus == 0);
    CHECK(c.volume_mm3 > 0);
  }
}

TEST_CASE("example kit: any pick assembles with mating border frames coinciding") {
  const KitBuild& kit = example_kit();
  CHECK(count_combinations(kit.kit) == static_cast<std::uint64_t>(std::pow(4.0, kit.kit.slots.size())));
  for (std::uint64_t seed = 0; seed < 5; ++seed) {
    const Pick pick = random_pick(kit.kit, seed);
    auto mesh = assemble(kit.kit, pick);
    REQUIRE(mesh);
    CHECK(validate_mesh(*mesh));
  }
}

TEST_CASE("cancelling from the progress callback stops the run with a Cancelled error") {
  auto built = build_kit(example_collection(), BuildOptions{},
                         Progress([](const std::string& stage, double) { return stage != "common loops"; }));
  REQUIRE_FALSE(built);
  CHECK(built.error().code == ErrorCode::Cancelled);
}
