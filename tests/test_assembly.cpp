// Kit manifest round trip, combination counting, picks, rigid placement through connection frames,
// the seam gaps of the placed chimera, and whether it stands and its parts pass through each other.
#include <doctest/doctest.h>

#include <Eigen/Geometry>

#include <cmath>
#include <set>
#include <sstream>

#include "icomp/assembly/assemble.hpp"
#include "icomp/assembly/interference.hpp"
#include "icomp/assembly/kit.hpp"
#include "icomp/assembly/print_plate.hpp"
#include "icomp/assembly/seam_gap.hpp"
#include "icomp/assembly/sibling_interference.hpp"
#include "icomp/assembly/stability.hpp"
#include "icomp/components/connector.hpp"
#include "icomp/core/splitmix.hpp"
#include "icomp/spatial/aabb_tree.hpp"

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
  kit.borders = {{"head|torso", "head", "torso", "torso", Eigen::MatrixXd::Random(5, 3), {}},
                 {"tail|torso", "tail", "torso", "torso", Eigen::MatrixXd::Random(4, 3), {}}};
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
      kit.borders.push_back({kit.slots[parent].name + "|" + kit.slots[s].name, kit.slots[parent].name, kit.slots[s].name, "", {}, {}});
    }
    if (trial % 3 == 0) kit.borders.push_back({"s0|s" + std::to_string(ns - 1) + "c", "s0", kit.slots[ns - 1].name, "", {}, {}});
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

namespace {

Eigen::Matrix4d translation(const Eigen::Vector3d& t) { return rigid(0, Eigen::Vector3d::UnitZ(), t); }

// Three slots a, b, c, each bordering the other two (a cycle: an arm touching seat and back), two
// meshes. Every border b has one pose G_b in a shared assembly frame, the same for both meshes (the
// consistency §7.2 asks for); every component is stored in its own coordinates, P_c⁻¹ · assembly,
// so its frame is F_c,b = P_c⁻¹ · G_b and any pick closes every border. Common loop: a 10 mm square.
Kit cycle_kit() {
  Kit kit;
  kit.name = "cycle";
  kit.slots = {{"a", "a", "", false}, {"b", "b", "", false}, {"c", "c", "", false}};
  Eigen::MatrixXd square(4, 3);
  square << -5, -5, 0, 5, -5, 0, 5, 5, 0, -5, 5, 0;
  kit.borders = {{"a|b", "a", "b", "b", square, {}}, {"a|c", "a", "c", "c", square, {}}, {"b|c", "b", "c", "c", square, {}}};
  const std::map<std::string, Eigen::Matrix4d> pose{
      {"a|b", rigid(0.4, Eigen::Vector3d(1, 0, 0), Eigen::Vector3d(0, 20, 0))},
      {"a|c", rigid(-0.7, Eigen::Vector3d(0, 1, 1), Eigen::Vector3d(15, 5, 3))},
      {"b|c", rigid(1.1, Eigen::Vector3d(1, 1, 0), Eigen::Vector3d(12, 25, -4))}};
  kit.meshes = {"m0", "m1"};
  int n = 0;
  for (const std::string mesh : {"m0", "m1"})
    for (const KitSlot& s : kit.slots) {
      KitComponent c;
      c.mesh = mesh;
      c.slot = s.name;
      c.id = mesh + "/" + s.name;
      c.geometry = triangle_at(Eigen::Vector3d(n, 0, 0));
      const Eigen::Matrix4d P = rigid(0.3 + 0.5 * n, Eigen::Vector3d(n, 1, 2), Eigen::Vector3d(-n, 2 * n, 7));
      ++n;
      for (const KitBorder& b : kit.borders)
        if (b.slot_a == s.name || b.slot_b == s.name) c.connections.push_back({b.name, "male", P.inverse() * pose.at(b.name)});
      kit.components.push_back(c);
    }
  return kit;
}

std::vector<Pick> every_pick(const Kit& kit) {
  std::vector<Pick> picks{{}};
  for (const KitSlot& s : kit.slots) {
    std::vector<Pick> grown;
    for (const Pick& p : picks)
      for (const std::string& m : kit.meshes) {
        if (kit.component_index(m, s.name) < 0) continue;
        Pick q = p;
        q[s.name] = m;
        grown.push_back(q);
      }
    picks = grown;
  }
  return picks;
}

std::vector<SeamGap> gaps_of(const Kit& kit, const Pick& pick) {
  auto placed = place_components(kit, pick);
  REQUIRE(placed);
  return seam_gaps(kit, *placed);
}

KitConnection& connection_of(Kit& kit, const std::string& id, const std::string& border) {
  for (KitComponent& c : kit.components)
    if (c.id == id)
      for (KitConnection& k : c.connections)
        if (k.border == border) return k;
  FAIL("no connection " << id << " " << border);
  return kit.components[0].connections[0];
}

}  // namespace

TEST_CASE("seam gaps: a tree-shaped kit closes every border of every pick to rounding (1e-12 mm)") {
  const Kit kit = chain_kit();
  for (std::uint64_t seed = 0; seed < 16; ++seed) {
    const Pick pick = random_pick(kit, seed);
    const std::vector<SeamGap> gaps = gaps_of(kit, pick);
    CHECK(gaps.size() == (pick.count("tail") ? 2u : 1u));  // a border per pair of picked slots
    for (const SeamGap& g : gaps) {
      CHECK_FALSE(g.closes_cycle);
      CHECK(g.gap_mm < 1e-12);
      CHECK_FALSE(over_clearance(g, kit));
    }
  }
}

TEST_CASE("seam gaps: a cycle whose frames agree closes for all 8 picks (1e-12 mm); the closing border is named") {
  const Kit kit = cycle_kit();
  const std::vector<Pick> picks = every_pick(kit);
  REQUIRE(picks.size() == 8);
  for (const Pick& pick : picks) {
    const std::vector<SeamGap> gaps = gaps_of(kit, pick);
    REQUIRE(gaps.size() == 3);
    // Root a (ties: slot order); b and c are placed across a|b and a|c, so b|c closes the cycle.
    CHECK_FALSE(gaps[0].closes_cycle);
    CHECK_FALSE(gaps[1].closes_cycle);
    CHECK(gaps[2].closes_cycle);
    CHECK(kit.borders[gaps[2].border].name == "b|c");
    for (const SeamGap& g : gaps) CHECK(g.gap_mm < 1e-12);
  }
}

TEST_CASE("seam gaps: a frame moved on the closing border opens that seam by exactly the move") {
  // kit.json is in millimetres (kit units = mm), so the gap is the offset's norm × 1.
  Kit kit = cycle_kit();
  const Eigen::Vector3d offset(0.3, -0.4, 1.2);  // norm 1.3, in the border frame
  KitConnection& moved = connection_of(kit, "m1/c", "b|c");
  moved.frame = moved.frame * translation(offset);
  for (const Pick& pick : every_pick(kit)) {
    INFO(pick.at("b") << " " << pick.at("c"));
    const std::vector<SeamGap> gaps = gaps_of(kit, pick);
    REQUIRE(gaps.size() == 3);
    CHECK(gaps[0].gap_mm < 1e-12);
    CHECK(gaps[1].gap_mm < 1e-12);
    const double expected = pick.at("c") == "m1" ? offset.norm() : 0.0;
    CHECK(std::abs(gaps[2].gap_mm - expected) < 1e-12);
    CHECK(over_clearance(gaps[2], kit) == (expected > 0));
  }
}

TEST_CASE("seam gaps: a frame turned about the border's axis opens the seam at the loop's corners") {
  // Turning the frame by θ about its z axis moves a loop vertex at distance r from the axis by
  // 2 r sin(θ/2); the square's corners are at r = 5√2.
  Kit kit = cycle_kit();
  const double theta = 0.05;
  KitConnection& turned = connection_of(kit, "m0/b", "b|c");
  turned.frame = turned.frame * rigid(theta, Eigen::Vector3d::UnitZ(), Eigen::Vector3d::Zero());
  const std::vector<SeamGap> gaps = gaps_of(kit, {{"a", "m1"}, {"b", "m0"}, {"c", "m1"}});
  REQUIRE(gaps.size() == 3);
  CHECK(std::abs(gaps[2].gap_mm - 2 * 5 * std::sqrt(2.0) * std::sin(theta / 2)) < 1e-12);
  // Moved on a tree border instead, the part placed across it moves with it: the tree border still
  // closes, and the cycle's closing border carries the error.
  Kit tree_moved = cycle_kit();
  KitConnection& on_tree = connection_of(tree_moved, "m0/b", "a|b");
  on_tree.frame = on_tree.frame * translation(Eigen::Vector3d(0, 0, 2));
  const std::vector<SeamGap> shifted = gaps_of(tree_moved, {{"a", "m1"}, {"b", "m0"}, {"c", "m1"}});
  CHECK(shifted[0].gap_mm < 1e-12);
  CHECK(std::abs(shifted[2].gap_mm - 2) < 1e-12);
}

TEST_CASE("seam gaps: only borders between two picked slots; the JSON names border, slots, cycle, gap and clearance") {
  Kit kit = chain_kit();
  const Pick no_tail{{"head", "dog"}, {"torso", "cat"}};
  std::vector<SeamGap> gaps = gaps_of(kit, no_tail);
  REQUIRE(gaps.size() == 1);
  CHECK(kit.borders[gaps[0].border].name == "head|torso");
  // The clearance the kit records decides what is over it: |clearance| (a press fit takes up as much).
  gaps[0].gap_mm = 0.2;
  kit.clearance_mm = 0.25;
  CHECK_FALSE(over_clearance(gaps[0], kit));
  kit.clearance_mm = -0.1;
  CHECK(over_clearance(gaps[0], kit));
  const nlohmann::json j = seam_gaps_json(kit, gaps);
  REQUIRE(j.size() == 1);
  CHECK(j[0]["border"] == "head|torso");
  CHECK(j[0]["slots"] == nlohmann::json::array({"head", "torso"}));
  CHECK(j[0]["closes_cycle"] == false);
  CHECK(j[0]["gap_mm"] == 0.2);
  CHECK(j[0]["over_clearance"] == true);
}

TEST_CASE("kit.json records the connectors' clearance; a kit without it reads as ConnectorOptions' default") {
  CHECK(Kit{}.clearance_mm == ConnectorOptions{}.clearance);
  Kit kit = chain_kit();
  kit.clearance_mm = 0.3;
  nlohmann::json j = kit_manifest_json(kit);
  auto parsed = parse_kit_manifest(j.dump(), "kit.json");
  REQUIRE(parsed);
  CHECK(parsed->clearance_mm == 0.3);
  j.erase("clearance_mm");
  parsed = parse_kit_manifest(j.dump(), "kit.json");
  REQUIRE(parsed);
  CHECK(parsed->clearance_mm == ConnectorOptions{}.clearance);
  j["clearance_mm"] = "loose";
  parsed = parse_kit_manifest(j.dump(), "k.json");
  REQUIRE_FALSE(parsed);
  CHECK(parsed.error().message.find("k.json: \"clearance_mm\"") != std::string::npos);
}


namespace {

// An axis-aligned box [lo, hi] as a closed, outward-facing mesh of 12 triangles.
Mesh box_mesh(const Eigen::Vector3d& lo, const Eigen::Vector3d& hi, const std::string& name = "box") {
  Mesh m;
  m.name = name;
  m.V.resize(8, 3);
  for (int i = 0; i < 8; ++i) m.V.row(i) << (i & 1 ? hi.x() : lo.x()), (i & 2 ? hi.y() : lo.y()), (i & 4 ? hi.z() : lo.z());
  m.F.resize(12, 3);
  m.F << 0, 2, 1, 1, 2, 3,  4, 5, 6, 5, 7, 6,  0, 1, 4, 1, 5, 4,  2, 6, 3, 3, 6, 7,  0, 4, 2, 2, 4, 6,  1, 3, 5, 3, 7, 5;
  return m;
}

Overlap overlap_of(const Mesh& a, const Mesh& b, const Eigen::Matrix4d& ta = Eigen::Matrix4d::Identity(),
                   const Eigen::Matrix4d& tb = Eigen::Matrix4d::Identity()) {
  const TriangleTree tree_a(a.V, a.F), tree_b(b.V, b.F);
  return solid_overlap({&a, &tree_a, ta, {}}, {&b, &tree_b, tb, {}});
}

}  // namespace

TEST_CASE("solid properties: a box's volume and centroid, outward faces positive, far from the origin too") {
  const Mesh box = box_mesh({1, 2, 3}, {3, 6, 11});
  const SolidProperties p = solid_properties(box.V, box.F);
  CHECK(p.volume == doctest::Approx(2 * 4 * 8).epsilon(1e-12));
  CHECK((p.centroid - Eigen::Vector3d(2, 4, 7)).norm() < 1e-12);
  const Mesh far = box_mesh({1e6 + 1, 2, 3}, {1e6 + 3, 6, 11});
  const SolidProperties q = solid_properties(far.V, far.F);
  CHECK(q.volume == doctest::Approx(64).epsilon(1e-9));
  CHECK(std::abs(q.centroid.x() - (1e6 + 2)) < 1e-6);
}

TEST_CASE("stability: an L that tips onto its arm's side by a known distance, and blocks that stand with a known margin") {
  // +Y up, +Z front, +X left. A column 10 wide with an arm on top reaching 60 along +X: the centre
  // of mass is at x = (4000·5 + 6000·30) / 10000 = 20, 10 beyond the column's foot.
  const Mesh column = box_mesh({0, 0, 0}, {10, 40, 10}, "column"), arm = box_mesh({0, 40, 0}, {60, 50, 10}, "arm");
  const Eigen::Matrix4d I = Eigen::Matrix4d::Identity();
  auto l = stability({&column, &arm}, {I, I});
  REQUIRE(l);
  CHECK_FALSE(l->stands);
  CHECK(l->margin_mm == doctest::Approx(-10).epsilon(1e-9));
  CHECK(l->tips_side == "left");
  CHECK((l->tips_towards - Eigen::Vector3d::UnitX()).norm() < 1e-9);
  CHECK((l->centre_of_mass - Eigen::Vector3d(20, 35, 5)).norm() < 1e-9);  // y = (4000·20 + 6000·45) / 10000
  CHECK(l->contacts == 4);  // the column's foot corners
  CHECK(l->support_polygon.size() == 4);
  // Turned 90° about up, the same L tips to the back... (its arm then reaches along −Z).
  const Eigen::Matrix4d turn = [] {
    Eigen::Matrix4d M = Eigen::Matrix4d::Identity();
    M.topLeftCorner<3, 3>() = Eigen::AngleAxisd(M_PI / 2, Eigen::Vector3d::UnitY()).toRotationMatrix();
    return M;
  }();
  auto turned = stability({&column, &arm}, {turn, turn});
  REQUIRE(turned);
  CHECK(turned->tips_side == "back");
  CHECK(turned->margin_mm == doctest::Approx(-10).epsilon(1e-9));
  // A 20 × 10 × 30 block with a second one on top shifted by 10 along x: centre of mass at x = 15,
  // z = 15 over the 20 × 30 foot: 5 mm from its +x edge.
  const Mesh base = box_mesh({0, 0, 0}, {20, 10, 30}), top = box_mesh({10, 10, 0}, {30, 20, 30});
  auto blocks = stability({&base, &top}, {I, I});
  REQUIRE(blocks);
  CHECK(blocks->stands);
  CHECK(std::abs(blocks->margin_mm - 5) < 0.1);
  CHECK(blocks->tips_side.empty());
  auto alone = stability({&base}, {I});
  REQUIRE(alone);
  CHECK(std::abs(alone->margin_mm - 10) < 0.1);
  // Legs of unequal length: the short one is 3 mm off the ground (beyond the tolerance), and a
  // weight over it puts the centre of mass beyond the other three feet's triangle (x + z = 42):
  // it leans onto the short leg, about the b–c feet's edge, until that leg's far corner touches,
  // atan2(3, (80 − 42)/√2) = 6.37°, and rests there.
  struct Part { Eigen::Vector3d lo, hi; };
  const std::vector<Part> parts = {{{0, 10, 0}, {40, 14, 40}},  {{30, 14, 30}, {40, 24, 40}}, {{0, 0, 0}, {2, 10, 2}},
                                   {{38, 0, 0}, {40, 10, 2}},   {{0, 0, 38}, {2, 10, 40}},    {{38, 3, 38}, {40, 10, 40}}};
  std::vector<Mesh> boxes;
  Eigen::Vector3d moment = Eigen::Vector3d::Zero();
  double mass = 0;
  for (const Part& p : parts) {
    boxes.push_back(box_mesh(p.lo, p.hi));
    const double v = (p.hi - p.lo).prod();
    mass += v;
    moment += v * (p.lo + p.hi) / 2;
  }
  const Eigen::Vector3d com = moment / mass;
  std::vector<const Mesh*> table;
  for (const Mesh& m : boxes) table.push_back(&m);
  const std::vector<Eigen::Matrix4d> still(boxes.size(), I);
  auto leaning = stability(table, still);
  REQUIRE(leaning);
  CHECK((leaning->centre_of_mass - com).norm() < 1e-9);
  CHECK(leaning->stands);
  CHECK(leaning->tilt_deg == doctest::Approx(std::atan2(3.0, 38.0 / std::sqrt(2.0)) * 180 / M_PI).epsilon(1e-6));
  // It rests on the plane through the b–c edge's ends and the short leg's far corner: the centre
  // of mass projects inside, at least as far from the edge of what touches (whole feet, within
  // the tolerance) as from that triangle's pivot edge, computed here.
  const Eigen::Vector3d pa(40, 0, 2), pb(2, 0, 40), pc(40, 3, 40);
  Eigen::Vector3d plane = (pb - pa).cross(pc - pa).normalized();
  if (plane.y() < 0) plane = -plane;
  CHECK(std::acos(plane.y()) * 180 / M_PI == doctest::Approx(leaning->tilt_deg).epsilon(1e-6));
  const Eigen::Vector3d q = com - (com - pa).dot(plane) * plane, edge = (pb - pa).normalized();
  const double to_pivot = ((q - pa) - (q - pa).dot(edge) * edge).norm();
  CHECK(to_pivot > 2);
  CHECK(leaning->margin_mm >= to_pivot - 1e-9);
  CHECK(leaning->margin_mm < 40 - std::max(com.x(), com.z()));
  // Allowed to lean 5° at most, it falls over towards the short leg.
  StabilityOptions stiff;
  stiff.max_tilt_deg = 5;
  auto wobbly = stability(table, still, stiff);
  REQUIRE(wobbly);
  CHECK_FALSE(wobbly->stands);
  CHECK(wobbly->contacts == 12);  // 4 foot corners of each of the three touching legs
  CHECK(wobbly->margin_mm == doctest::Approx(-(com.x() + com.z() - 42) / std::sqrt(2.0)).epsilon(1e-9));
  CHECK(wobbly->tips_towards.dot(Eigen::Vector3d(1, 0, 1).normalized()) == doctest::Approx(1).epsilon(1e-9));
  StabilityOptions lenient;
  lenient.contact_tolerance_mm = 8;  // the short leg counts as touching: the foot is the 40 × 40 square
  auto lenient_result = stability(table, still, lenient);
  REQUIRE(lenient_result);
  CHECK(lenient_result->stands);
  CHECK(lenient_result->tilt_deg == 0);
  CHECK(lenient_result->contacts == 16);
  CHECK(std::abs(lenient_result->margin_mm - (40 - std::max(com.x(), com.z()))) < 0.1);
  // Not a solid: refused, naming it.
  const Mesh flipped = [&] { Mesh m = column; m.F.col(0).swap(m.F.col(1)); m.name = "inside_out"; return m; }();
  auto refused = stability({&flipped}, {I});
  REQUIRE_FALSE(refused);
  CHECK(refused.error().message.find("inside_out") != std::string::npos);
}

TEST_CASE("interference: boxes overlapping by a known volume, nested, turned, and touching across a face or within a clearance") {
  const Mesh a = box_mesh({0, 0, 0}, {10, 10, 10}), b = box_mesh({6, 3, -2}, {16, 13, 8});
  const Overlap o = overlap_of(a, b);
  CHECK(o.interferes);
  CHECK(o.volume_mm3 == doctest::Approx(4 * 7 * 8).epsilon(1e-3));
  CHECK(o.thickness_mm == doctest::Approx(8).epsilon(1e-6));  // along the overlap's longest side
  // Both turned together: the same volume, the grid no longer along the boxes' sides.
  Eigen::Matrix4d turn = Eigen::Matrix4d::Identity();
  turn.topLeftCorner<3, 3>() = (Eigen::AngleAxisd(0.7, Eigen::Vector3d(1, 2, 3).normalized())).toRotationMatrix();
  turn.topRightCorner<3, 1>() = Eigen::Vector3d(5, -7, 2);
  CHECK(overlap_of(a, b, turn, turn).volume_mm3 == doctest::Approx(224).epsilon(0.02));
  // One inside the other (no surface crossing at all).
  CHECK(overlap_of(a, box_mesh({2, 2, 2}, {4, 4, 4})).volume_mm3 == doctest::Approx(8).epsilon(1e-3));
  // A face shared (as caps of two components meeting at a border), or 0.1 mm apart: nothing.
  const Overlap touching = overlap_of(a, box_mesh({10, 0, 0}, {20, 10, 10}));
  CHECK_FALSE(touching.interferes);
  CHECK(touching.volume_mm3 < 1e-6);
  CHECK(overlap_of(a, box_mesh({10.1, 0, 0}, {20, 10, 10})).volume_mm3 == 0);
  // Far apart: boxes do not meet, nothing sampled.
  CHECK(overlap_of(a, box_mesh({30, 0, 0}, {40, 10, 10})).volume_mm3 == 0);
  // A thin sliver of 0.5 mm³: found, under the threshold.
  const Overlap sliver = overlap_of(a, box_mesh({9.95, 0, 0}, {20, 10, 1}));
  CHECK(sliver.volume_mm3 == doctest::Approx(0.5).epsilon(0.05));
  CHECK_FALSE(sliver.interferes);
}

namespace {

// A border frame whose +z is `z` (the rest any right-handed completion), at `origin`.
Eigen::Matrix4d frame_along(const Eigen::Vector3d& z, const Eigen::Vector3d& origin) {
  Eigen::Matrix4d F = Eigen::Matrix4d::Identity();
  F.topLeftCorner<3, 3>() = rotation_between(Eigen::Vector3d::UnitZ(), z);
  F.topRightCorner<3, 1>() = origin;
  return F;
}

// Slots a – b – c, borders a|b and b|c; `parts` boxes in slot b, each its own mesh.
Kit plate_kit(const std::vector<Mesh>& parts) {
  Kit kit;
  kit.name = "plates";
  kit.slots = {{"a", "a", "", true}, {"b", "b", "", false}, {"c", "c", "", true}};
  kit.borders = {{"a|b", "a", "b", "", Eigen::MatrixXd::Zero(3, 3), {}}, {"b|c", "b", "c", "b", Eigen::MatrixXd::Zero(3, 3), {}}};
  for (size_t k = 0; k < parts.size(); ++k) {
    KitComponent c;
    c.mesh = "m" + std::to_string(k);
    c.slot = "b";
    c.id = c.mesh + "/b";
    c.geometry = parts[k];
    kit.meshes.push_back(c.mesh);
    kit.components.push_back(c);
  }
  return kit;
}

}  // namespace

TEST_CASE("print pose: a part lies on its pin-hole cap with its male connector up, and never on a male connector") {
  // A 10 x 30 x 20 box in slot b: a pin hole on a|b at its -Y face (b is a|b's slot_b, so the cap
  // faces the frame's -z), a male on b|c at its +Y face. Its two largest faces (30 x 20) would
  // hold it best by area, but print the male connector sideways.
  Kit kit = plate_kit({box_mesh({0, 0, 0}, {10, 30, 20})});
  KitComponent& c = kit.components[0];
  c.connections = {{"a|b", "pin_hole", frame_along({0, 1, 0}, {5, 0, 10})}, {"b|c", "male", frame_along({0, 1, 0}, {5, 30, 10})}};
  PrintPose pose = print_pose(kit, c);
  CHECK(pose.rests_on == "a|b");
  CHECK((pose.rotation * Eigen::Vector3d(0, -1, 0) - Eigen::Vector3d(0, 0, -1)).norm() < 1e-12);  // the cap on the bed
  CHECK((pose.rotation * Eigen::Vector3d(0, 1, 0) - Eigen::Vector3d(0, 0, 1)).norm() < 1e-12);   // the male up
  CHECK(pose.contact_area_mm2 == doctest::Approx(200).epsilon(1e-9));
  CHECK(pose.margin_mm == doctest::Approx(5).epsilon(1e-9));
  CHECK(pose.males_down == 0);
  CHECK(pose.males_sideways == 0);

  // Turned the other way round (the male on -Y, the hole on +Y): still the hole down, the male up.
  c.connections = {{"a|b", "pin_hole", frame_along({0, -1, 0}, {5, 30, 10})}, {"b|c", "male", frame_along({0, -1, 0}, {5, 0, 10})}};
  pose = print_pose(kit, c);
  CHECK(pose.rests_on == "a|b");
  CHECK((pose.rotation * Eigen::Vector3d(0, 1, 0) - Eigen::Vector3d(0, 0, -1)).norm() < 1e-12);

  // A cap facing -Y but sunk 5 mm into the part (something reaches lower than it): turned down it
  // is not what the part rests on.
  c.connections = {{"a|b", "pin_hole", frame_along({0, 1, 0}, {5, 5, 10})}};
  pose = print_pose(kit, c);
  CHECK(pose.rests_on.empty());

  // Only a male connector (on +X): it points up, the part on its opposite face.
  c.connections = {{"b|c", "male", frame_along({1, 0, 0}, {10, 15, 10})}};
  pose = print_pose(kit, c);
  CHECK(pose.rests_on.empty());
  CHECK((pose.rotation * Eigen::Vector3d(1, 0, 0) - Eigen::Vector3d(0, 0, 1)).norm() < 1e-12);
  CHECK(pose.males_down == 0);
}

TEST_CASE("print plates: boxes packed on as many beds as it takes, inside each, a gap apart, resting on it") {
  std::vector<Mesh> parts;
  SplitMix64 random{7};
  for (int k = 0; k < 40; ++k) {
    const double w = random.uniform(5, 60), d = random.uniform(5, 60), h = random.uniform(5, 35);
    parts.push_back(box_mesh({-3, 1, 2}, {-3 + w, 1 + d, 2 + h}, "box"));
  }
  const Kit kit = plate_kit(parts);
  std::vector<int> all(parts.size());
  for (size_t k = 0; k < parts.size(); ++k) all[k] = static_cast<int>(k);
  PlateOptions o;
  o.bed_x_mm = o.bed_y_mm = 150;
  o.gap_mm = 3;
  const Expected<PlateLayout> layout = lay_out_plates(kit, all, o);
  REQUIRE_MESSAGE(layout, layout.error().message);
  CHECK(layout->plates >= 2);
  CHECK(plate_layout_problem(kit, *layout, o) == "");
  // Independently of the packer: each part's placed box (a box turned by quarter turns stays axis
  // aligned) is on its bed, rests on it, and is at least the gap from every other on its bed.
  std::vector<Eigen::AlignedBox3d> placed;
  for (const PlatedPart& p : layout->parts) {
    Eigen::AlignedBox3d box;
    const Mesh& m = kit.components[static_cast<size_t>(p.component)].geometry;
    for (Eigen::Index i = 0; i < m.V.rows(); ++i) box.extend((p.transform * m.V.row(i).transpose().homogeneous()).head<3>());
    CHECK(std::abs(box.min().z()) < 1e-9);
    CHECK(box.min().x() >= o.gap_mm / 2 - 1e-9);
    CHECK(box.min().y() >= o.gap_mm / 2 - 1e-9);
    CHECK(box.max().x() <= o.bed_x_mm - o.gap_mm / 2 + 1e-9);
    CHECK(box.max().y() <= o.bed_y_mm - o.gap_mm / 2 + 1e-9);
    CHECK(p.plate < layout->plates);
    placed.push_back(box);
  }
  for (size_t i = 0; i < placed.size(); ++i)
    for (size_t j = i + 1; j < placed.size(); ++j) {
      if (layout->parts[i].plate != layout->parts[j].plate) continue;
      const double apart = std::max({placed[j].min().x() - placed[i].max().x(), placed[i].min().x() - placed[j].max().x(),
                                     placed[j].min().y() - placed[i].max().y(), placed[i].min().y() - placed[j].max().y()});
      CHECK(apart >= o.gap_mm - 1e-9);
    }
  // The check itself sees a part moved onto another, or off the bed.
  PlateLayout moved = *layout;
  size_t other = 1;
  while (moved.parts[other].plate != moved.parts[0].plate) ++other;
  moved.parts[0].transform.topRightCorner<2, 1>() = moved.parts[other].transform.topRightCorner<2, 1>();
  CHECK(plate_layout_problem(kit, moved, o).find("under the gap") != std::string::npos);
  moved = *layout;
  moved.parts[0].transform(0, 3) += o.bed_x_mm;
  CHECK(plate_layout_problem(kit, moved, o) == "m0/b lies partly off its bed");

  // A part larger than the bed is named; one that fits only turned a quarter is turned.
  const Kit big = plate_kit({box_mesh({0, 0, 0}, {300, 10, 10}), box_mesh({0, 0, 0}, {140, 90, 5})});
  o.bed_x_mm = 100;
  CHECK(lay_out_plates(big, {0}, o).error().message.find("m0/b needs") != std::string::npos);
  const Expected<PlateLayout> turned = lay_out_plates(big, {1}, o);
  REQUIRE_MESSAGE(turned, turned.error().message);
  CHECK(plate_layout_problem(big, *turned, o) == "");
}

TEST_CASE("print plates 3MF: an object per part named by its component, its transform and plate in the build items") {
  const Kit kit = plate_kit({box_mesh({0, 0, 0}, {100, 100, 10}), box_mesh({0, 0, 0}, {100, 100, 10}), box_mesh({0, 0, 0}, {20, 30, 40})});
  PlateOptions o;
  o.bed_x_mm = o.bed_y_mm = 110;
  const Expected<PlateLayout> layout = lay_out_plates(kit, {0, 1, 2}, o);
  REQUIRE_MESSAGE(layout, layout.error().message);
  CHECK(layout->plates == 3);  // two 103 mm squares and a part beside neither
  const Expected<std::string> bytes = plates_3mf(kit, *layout, o);
  REQUIRE_MESSAGE(bytes, bytes.error().message);
  // STORED entries: the model document is in the bytes as it is.
  const size_t begin = bytes->find("<model "), end = bytes->find("</model>");
  REQUIRE(begin != std::string::npos);
  const std::string xml = bytes->substr(begin, end - begin);
  CHECK(xml.find("xmlns:icomp=\"urn:icomp:3mf:2026\"") != std::string::npos);
  for (size_t k = 0; k < 3; ++k) {
    const PlatedPart& p = layout->parts[k];
    CHECK(xml.find("name=\"m" + std::to_string(k) + "/b\"") != std::string::npos);
    const std::string item = "<item objectid=\"" + std::to_string(k + 1) + "\" transform=\"";
    const size_t at = xml.find(item);
    REQUIRE(at != std::string::npos);
    std::istringstream numbers(xml.substr(at + item.size(), xml.find('"', at + item.size()) - at - item.size()));
    Eigen::Matrix4d T = Eigen::Matrix4d::Identity();
    for (int c = 0; c < 4; ++c)
      for (int r = 0; r < 3; ++r) numbers >> T(r, c);
    Eigen::Matrix4d expected = p.transform;
    expected(0, 3) += p.plate * (o.bed_x_mm + o.plate_spacing_mm);
    CHECK((T - expected).cwiseAbs().maxCoeff() < 1e-12);
    const size_t plate = xml.find("<metadata name=\"icomp:plate\">", at);
    REQUIRE(plate != std::string::npos);
    CHECK(std::stoi(xml.substr(plate + 29)) == p.plate + 1);
  }
}

namespace {

Eigen::Matrix4d shifted(double x) {
  Eigen::Matrix4d T = Eigen::Matrix4d::Identity();
  T(0, 3) = x;
  return T;
}

// Slots h (the hub), a and b on h, c on a: siblings a and b through h, h and c through a. Per
// mesh m: a box each; the hub's frame on a|h moves a along +x by hub_shift[m], so whether a and b
// pass through each other depends on the hub too.
Kit sibling_kit() {
  Kit kit;
  kit.name = "siblings";
  kit.slots = {{"a", "a", "", false}, {"b", "b", "", false}, {"c", "c", "", true}, {"h", "h", "", false}};
  kit.borders = {{"a|c", "a", "c", "", Eigen::MatrixXd::Zero(3, 3), {}},
                 {"a|h", "a", "h", "", Eigen::MatrixXd::Zero(3, 3), {}},
                 {"b|h", "b", "h", "", Eigen::MatrixXd::Zero(3, 3), {}}};
  const double hub_shift[] = {0, 3, 8}, a_length[] = {4, 9, 14}, b_start[] = {12, 16, 22}, c_back[] = {1, 6, 12};
  for (int m = 0; m < 3; ++m) {
    const std::string mesh = "m" + std::to_string(m);
    kit.meshes.push_back(mesh);
    auto add = [&](const std::string& slot, const Mesh& geometry, std::vector<KitConnection> connections) {
      KitComponent c;
      c.id = mesh + "/" + slot;
      c.mesh = mesh;
      c.slot = slot;
      c.geometry = geometry;
      c.connections = std::move(connections);
      kit.components.push_back(c);
    };
    add("h", box_mesh({0, 0, 0}, {10, 10, 10}), {{"a|h", "none", shifted(10 + hub_shift[m])}, {"b|h", "none", Eigen::Matrix4d::Identity()}});
    // a from x = 0 in its own frame, so on the hub it spans [10 + shift, 10 + shift + length].
    add("a", box_mesh({0, 0, 0}, {a_length[m], 10, 10}), {{"a|h", "none", Eigen::Matrix4d::Identity()}, {"a|c", "none", shifted(a_length[m])}});
    add("b", box_mesh({b_start[m], 0, 0}, {40, 10, 10}), {{"b|h", "none", Eigen::Matrix4d::Identity()}});
    // c reaches back over a by c_back[m] from a's far end (and past it: a touches h there).
    if (m != 1) add("c", box_mesh({-c_back[m], 2, 2}, {5, 8, 8}), {{"a|c", "none", Eigen::Matrix4d::Identity()}});
  }
  // m1's a has no frame towards c: with it, c stays empty (the kit's optional-slot rule).
  for (KitComponent& c : kit.components)
    if (c.id == "m1/a") c.connections.pop_back();
  return kit;
}

}  // namespace

TEST_CASE("sibling interference: the table and its exact share against every pick assembled and measured") {
  const Kit kit = sibling_kit();
  const SiblingTable table_value = sibling_table(kit);
  const SiblingTable* table = &table_value;
  REQUIRE(table->pairs.size() == 2);  // (a, b) through h; (c, h) through a
  CHECK(table->triples == 3 * 3 * 3 + 2 * 2 * 3);  // hubs a with a frame towards c: m0 and m2
  // Every pick the kit allows, assembled (assemble.hpp) and its sibling pairs measured on the
  // chimera itself (chimera_overlaps), against the table's lookup and its count.
  const PickRules rules(kit);
  double picks = 0, clear = 0;
  int lookups_checked = 0;
  for_each_filled_set(kit, rules, [&](const std::vector<char>& filled) {
    std::vector<std::vector<int>> choices(kit.slots.size());
    for (size_t s = 0; s < kit.slots.size(); ++s) choices[s] = filled[s] ? rules.fitting(static_cast<int>(s), filled) : std::vector<int>{-1};
    std::vector<size_t> at(kit.slots.size(), 0);
    for (bool more = true; more;) {
      Pick pick;
      std::vector<int> component_of_slot(kit.slots.size(), -1);
      for (size_t s = 0; s < kit.slots.size(); ++s)
        if (choices[s][at[s]] >= 0) {
          component_of_slot[s] = choices[s][at[s]];
          pick[kit.slots[s].name] = kit.components[static_cast<size_t>(choices[s][at[s]])].mesh;
        }
      const Expected<std::vector<Placement>> placed = place_components(kit, pick);
      REQUIRE_MESSAGE(placed, placed.error().message);
      bool siblings_interfere = false;
      for (const Overlap& o : chimera_overlaps(kit, *placed)) {
        const std::string sa = kit.components[(*placed)[o.a].component].slot, sb = kit.components[(*placed)[o.b].component].slot;
        const bool siblings = (sa == "a" && sb == "b") || (sa == "b" && sb == "a") || (sa == "c" && sb == "h") || (sa == "h" && sb == "c");
        siblings_interfere = siblings_interfere || (siblings && o.interferes);
      }
      CHECK(has_sibling_interference(*table, component_of_slot) == siblings_interfere);
      ++lookups_checked;
      picks += 1;
      clear += siblings_interfere ? 0 : 1;
      more = false;
      for (size_t s = 0; s < kit.slots.size() && !more; ++s) {
        if (++at[s] < choices[s].size()) more = true;
        else at[s] = 0;
      }
    }
  });
  const SiblingShare share = sibling_share(kit, *table);
  CHECK(share.exact);
  CHECK(share.combinations == picks);
  CHECK(share.clear == clear);
  CHECK(picks == static_cast<double>(count_combinations(kit)));
  // The constructed sizes make some picks interfere and others not, through both hubs.
  CHECK(clear > 0);
  CHECK(clear < picks);
  int interfering_pairs = 0;
  for (const auto& entries : table->interfering) interfering_pairs += !entries.empty();
  CHECK(interfering_pairs == 2);
  MESSAGE(lookups_checked << " picks assembled: " << clear << " free of sibling interference");
  // The pick-by-pick count (what a slot graph with cycles gets) agrees with the tree's programme.
  double one_by_one = 0;
  std::int64_t budget = 1000000;
  for_each_filled_set(kit, rules, [&](const std::vector<char>& filled) {
    one_by_one += sibling_detail::count_picks_one_by_one(kit, *table, rules, filled, budget);
  });
  CHECK(one_by_one == clear);
  // A visit budget too small gives up rather than miscounting.
  CHECK_FALSE(sibling_share(kit, *table, 3).exact);
  CHECK(sibling_share(kit, *table, 3).clear == 0);
  // The estimate from random picks (what a kit of millions of triples gets) lies within four
  // standard errors of the exact share, and finds only triples of the full table.
  SiblingShare estimate;
  const SiblingTable sampled = sampled_sibling_table(kit, 4000, 1, estimate);
  REQUIRE(estimate.samples == 4000);
  CHECK_FALSE(estimate.exact);
  CHECK(estimate.combinations == picks);
  CHECK(estimate.standard_error > 0);
  MESSAGE("estimated share free " << estimate.clear / picks << " ± " << estimate.standard_error << ", exact " << clear / picks);
  CHECK(std::abs(estimate.clear / picks - clear / picks) <= 4 * estimate.standard_error);
  REQUIRE(sampled.pairs.size() == table->pairs.size());
  CHECK(sampled.triples <= table->triples);
  for (size_t p = 0; p < sampled.pairs.size(); ++p)
    for (const std::array<int, 3>& key : sampled.interfering[p])
      CHECK(std::binary_search(table->interfering[p].begin(), table->interfering[p].end(), key));
  CHECK(sibling_triple_count(kit) >= table->triples);  // it counts components without a frame there too
}

}  // namespace icomp_tests_assembly
