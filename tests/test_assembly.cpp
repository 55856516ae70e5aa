// Kit manifest round trip, combination counting, picks and rigid placement through connection frames.
#include <doctest/doctest.h>

#include <Eigen/Geometry>

#include <set>

#include "icomp/assembly/assemble.hpp"
#include "icomp/assembly/kit.hpp"

// A namespace per suite: the suites compile together (tests/CMakeLists.txt), and each has its own helpers.
namespace icomp_tests_assembly {
using namespace icomp;

namespace {

Eigen::Matrix4d rigid(double angle, const Eigen::Vector3d& axis, const Eigen::Vector3d& t) {
  Eigen::Matrix4d M = Eigen::Matrix4d::Identity();
  M.topLeftCorner<3, 3>() = Eigen::AngleAxisd(angle, axis.normalized()).toRotationMatrix();
  M.topRightCorner<3, 1>() = t;
  return M;
}

Mesh triangle_at(const Eigen::Vector3d& p) {
  Mesh m;
  m.V.resize(3, 3);
  m.V.row(0) = p.transpose();
  m.V.row(1) = (p + Eigen::Vector3d(1, 0, 0)).transpose();
  m.V.row(2) = (p + Eigen::Vector3d(0, 1, 0)).transpose();
  m.F.resize(1, 3);
  m.F << 0, 1, 2;
  return m;
}

// Three slots in a chain head|neck|torso... here: head – torso – tail, two meshes each.
Kit chain_kit() {
  Kit kit;
  kit.name = "chain";
  kit.slots = {{"head", "head", "", false}, {"tail", "tail", "", true}, {"torso", "torso", "", false}};
  kit.borders = {{"head|torso", "head", "torso", "torso", Eigen::MatrixXd::Random(5, 3)},
                 {"tail|torso", "tail", "torso", "torso", Eigen::MatrixXd::Random(4, 3)}};
  kit.meshes = {"cat", "dog"};
  int n = 0;
  for (const std::string mesh : {"cat", "dog"}) {
    for (const std::string slot : {"head", "tail", "torso"}) {
      KitComponent c;
      c.id = mesh + "/" + slot;
      c.mesh = mesh;
      c.slot = slot;
      c.files["stl"] = "components/" + mesh + "_" + slot + ".stl";
      c.volume_mm3 = 10 + n;
      c.geometry = triangle_at(Eigen::Vector3d(n, 0, 0));
      ++n;
      if (slot != "tail")
        c.connections.push_back({"head|torso", slot == "torso" ? "male" : "female",
                                 rigid(0.3 * n, Eigen::Vector3d(1, 2, 3), Eigen::Vector3d(n, -n, 2))});
      if (slot != "head")
        c.connections.push_back({"tail|torso", slot == "torso" ? "male" : "female",
                                 rigid(-0.2 * n, Eigen::Vector3d(0, 1, 1), Eigen::Vector3d(1, n, 0))});
      kit.components.push_back(c);
    }
  }
  return kit;
}

const KitConnection& connection(const Kit& kit, int component, const std::string& border) {
  for (const KitConnection& k : kit.components[component].connections)
    if (k.border == border) return k;
  FAIL("no connection");
  return kit.components[0].connections[0];
}

}  // namespace

TEST_CASE("kit.json round trip keeps slots, borders, loops, components and frames exactly") {
  const Kit kit = chain_kit();
  const std::string text = kit_manifest_json(kit).dump();
  auto parsed = parse_kit_manifest(text, "kit.json");
  REQUIRE(parsed);
  CHECK(parsed->slots.size() == 3);
  CHECK(parsed->slots[1].optional);
  REQUIRE(parsed->borders.size() == 2);
  CHECK(parsed->borders[0].common_loop.isApprox(kit.borders[0].common_loop, 0));
  REQUIRE(parsed->components.size() == kit.components.size());
  for (size_t i = 0; i < kit.components.size(); ++i) {
    CHECK(parsed->components[i].id == kit.components[i].id);
    CHECK(parsed->components[i].files == kit.components[i].files);
    REQUIRE(parsed->components[i].connections.size() == kit.components[i].connections.size());
    for (size_t k = 0; k < kit.components[i].connections.size(); ++k)
      CHECK((parsed->components[i].connections[k].frame - kit.components[i].connections[k].frame).norm() == 0.0);
  }
}

TEST_CASE("bad kit manifests name the file and the element") {
  auto bad = parse_kit_manifest("{", "k.json");
  REQUIRE_FALSE(bad);
  CHECK(bad.error().message.find("k.json") != std::string::npos);
  nlohmann::json j = kit_manifest_json(chain_kit());
  j["components"][2]["slot"] = "wing";
  bad = parse_kit_manifest(j.dump(), "k.json");
  REQUIRE_FALSE(bad);
  CHECK(bad.error().message.find("components[2]") != std::string::npos);
  CHECK(bad.error().message.find("wing") != std::string::npos);
  j = kit_manifest_json(chain_kit());
  j["components"][0]["connections"][0]["frame"].erase(0);
  bad = parse_kit_manifest(j.dump(), "k.json");
  REQUIRE_FALSE(bad);
  CHECK(bad.error().message.find("16 numbers") != std::string::npos);
}

TEST_CASE("combination count is the product of choices per slot, optional slots may stay empty") {
  const Kit kit = chain_kit();
  CHECK(count_combinations(kit) == 2 * 3 * 2);  // head 2, tail 2 + empty, torso 2
  Kit none = kit;
  none.components.erase(none.components.begin());  // cat/head
  none.components.erase(none.components.begin() + 2);  // dog/head
  CHECK(count_combinations(none) == 0);
}

TEST_CASE("placement makes the border frames of every mating pair coincide") {
  const Kit kit = chain_kit();
  const Pick pick{{"head", "dog"}, {"torso", "cat"}, {"tail", "dog"}};
  auto placed = place_components(kit, pick);
  REQUIRE(placed);
  REQUIRE(placed->size() == 3);
  CHECK(kit.components[(*placed)[0].component].slot == "torso");  // most borders → root
  CHECK((*placed)[0].transform.isIdentity(0));
  std::map<std::string, Placement> by_slot;
  for (const Placement& p : *placed) by_slot[kit.components[p.component].slot] = p;
  for (const KitBorder& b : kit.borders) {
    const Placement& pa = by_slot[b.slot_a];
    const Placement& pb = by_slot[b.slot_b];
    const Eigen::Matrix4d Fa = pa.transform * connection(kit, pa.component, b.name).frame;
    const Eigen::Matrix4d Fb = pb.transform * connection(kit, pb.component, b.name).frame;
    CHECK((Fa - Fb).norm() < 1e-12);
    // Rigid: the rotation block stays orthonormal.
    const Eigen::Matrix3d R = pa.transform.topLeftCorner<3, 3>();
    CHECK((R.transpose() * R - Eigen::Matrix3d::Identity()).norm() < 1e-12);
  }
  auto mesh = assemble(kit, pick);
  REQUIRE(mesh);
  CHECK(mesh->num_faces() == 3);
  CHECK(mesh->num_vertices() == 9);
  CHECK(validate_mesh(*mesh));
}

TEST_CASE("picks naming unknown slots or meshes are clear errors; random picks are deterministic") {
  const Kit kit = chain_kit();
  auto bad = place_components(kit, {{"head", "dog"}, {"torso", "cat"}, {"wing", "cat"}});
  REQUIRE_FALSE(bad);
  CHECK(bad.error().message.find("unknown slot \"wing\"") != std::string::npos);
  bad = place_components(kit, {{"head", "cow"}, {"torso", "cat"}});
  REQUIRE_FALSE(bad);
  CHECK(bad.error().message.find("\"cow\"") != std::string::npos);
  CHECK(bad.error().message.find("cat, dog") != std::string::npos);
  bad = place_components(kit, {{"head", "dog"}});
  REQUIRE_FALSE(bad);
  CHECK(bad.error().message.find("\"torso\" is not picked") != std::string::npos);
  CHECK(place_components(kit, {{"head", "dog"}, {"torso", "cat"}}));  // the optional tail may stay empty
  const Pick p1 = random_pick(kit, 7), p2 = random_pick(kit, 7);
  CHECK(p1 == p2);
  CHECK(validate_pick(kit, p1));
  std::set<std::string> heads;
  for (std::uint64_t s = 0; s < 64; ++s) heads.insert(random_pick(kit, s).at("head"));
  CHECK(heads.size() == 2);  // both choices occur
}

TEST_CASE("a component without a frame towards an optional slot is picked with that slot empty") {
  Kit kit = chain_kit();
  kit.components.erase(kit.components.begin() + 4);  // dog/tail: the dog has no tail
  auto& dog_torso = kit.components[4].connections;   // and its torso no tail cap
  dog_torso.erase(dog_torso.begin() + 1);
  REQUIRE(kit.components[4].id == "dog/torso");
  // Tail empty: head 2 × torso 2; cat's tail: head 2 × cat's torso.
  CHECK(count_combinations(kit) == 4 + 2);
  auto bad = place_components(kit, {{"head", "cat"}, {"torso", "dog"}, {"tail", "cat"}});
  REQUIRE_FALSE(bad);
  CHECK(bad.error().message.find("\"dog/torso\" has no cap on border \"tail|torso\"") != std::string::npos);
  CHECK(place_components(kit, {{"head", "cat"}, {"torso", "dog"}}));
  for (std::uint64_t seed = 0; seed < 64; ++seed) CHECK(validate_pick(kit, random_pick(kit, seed)));
}

TEST_CASE("the combination count equals the picks assemble accepts, counted by brute force") {
  // Random kits: a chain of slots plus a cycle-closing border, some optional, components lacking
  // frames towards optional neighbours.
  std::uint64_t state = 12345;
  auto next = [&state](int n) { state = state * 6364136223846793005ull + 1442695040888963407ull; return static_cast<int>((state >> 33) % n); };
  for (int trial = 0; trial < 40; ++trial) {
    Kit kit;
    const int ns = 3 + next(3);
    for (int s = 0; s < ns; ++s) kit.slots.push_back({"s" + std::to_string(s), "s" + std::to_string(s), "", next(2) == 1});
    for (int s = 1; s < ns; ++s) {
      const int parent = next(s);
      kit.borders.push_back({kit.slots[parent].name + "|" + kit.slots[s].name, kit.slots[parent].name, kit.slots[s].name, "", {}});
    }
    if (trial % 3 == 0) kit.borders.push_back({"s0|s" + std::to_string(ns - 1) + "c", "s0", kit.slots[ns - 1].name, "", {}});
    for (int m = 0; m < 3; ++m) kit.meshes.push_back("m" + std::to_string(m));
    for (int s = 0; s < ns; ++s)
      for (int m = 0; m < 3; ++m) {
        if (kit.slots[s].optional && next(3) == 0) continue;  // that mesh has no such part
        KitComponent c;
        c.mesh = kit.meshes[m];
        c.slot = kit.slots[s].name;
        c.id = c.mesh + "/" + c.slot;
        c.geometry = triangle_at(Eigen::Vector3d(m, s, 0));
        for (const KitBorder& b : kit.borders) {
          if (b.slot_a != c.slot && b.slot_b != c.slot) continue;
          const std::string& other = b.slot_a == c.slot ? b.slot_b : b.slot_a;
          if (kit.slots[kit.slot_index(other)].optional && next(3) == 0) continue;  // no cap there
          c.connections.push_back({b.name, "male", rigid(0.1 * (m + s), Eigen::Vector3d(1, 0, 1), Eigen::Vector3d(m, s, 1))});
        }
        kit.components.push_back(c);
      }
    // Every pick: per slot one of its components or (optional slots) none.
    std::uint64_t accepted = 0;
    std::vector<int> choice(ns, 0);
    for (;;) {
      Pick pick;
      for (int s = 0; s < ns; ++s)
        if (choice[s] > 0) pick[kit.slots[s].name] = kit.meshes[choice[s] - 1];
      bool exists = true;
      for (const auto& [slot, mesh] : pick) exists = exists && kit.component_index(mesh, slot) >= 0;
      if (exists && validate_pick(kit, pick)) {
        ++accepted;
        auto placed = place_components(kit, pick);
        REQUIRE(placed);
        CHECK(placed->size() == pick.size());  // every picked part reached
      }
      int s = 0;
      while (s < ns && ++choice[s] > 3) choice[s++] = 0;
      if (s == ns) break;
    }
    CHECK(count_combinations(kit) == accepted);
    if (accepted > 0)
      for (std::uint64_t seed = 0; seed < 20; ++seed) {
        const Status valid = validate_pick(kit, random_pick(kit, seed));
        CHECK_MESSAGE(valid, (valid ? std::string() : valid.error().message));
      }
  }
}

}  // namespace icomp_tests_assembly
