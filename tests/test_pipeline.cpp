// The whole run on the built-in example, §4 → §5.1 → §5.2 → §6: every stage's promise checked on
// its output (loops, deformed meshes, closed components, assembled pairs).
#include <doctest/doctest.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <limits>
#include <map>
#include <memory>
#include <set>
#include <utility>

#include "icomp/assembly/assemble.hpp"
#include "icomp/assembly/seam_gap.hpp"
#include "icomp/collection/build_collection.hpp"
#include "icomp/collection/example_creatures.hpp"
#include "icomp/collection/example_files.hpp"
#include "icomp/collection/example_defects.hpp"
#include "icomp/collection/kit_prediction.hpp"
#include "icomp/collection/manifest.hpp"
#include "icomp/components/watertight.hpp"
#include "icomp/core/topology.hpp"
#include "icomp/build_options_json.hpp"
#include "icomp/pipeline.hpp"
#include "icomp/spatial/aabb_tree.hpp"
#include "icomp/spatial/self_intersection.hpp"
#include "test_support.hpp"

// A namespace per suite: the suites compile together (tests/CMakeLists.txt), and each has its own helpers.
namespace icomp_tests_pipeline {
using namespace icomp;
using icomp_test::error_text;

namespace {
bool contains(const std::string& haystack, const std::string& needle) { return haystack.find(needle) != std::string::npos; }
}  // namespace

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
    auto built = build_kit(example_collection(), options, Progress([&](const std::string& s, double) {
                             if (stages.empty() || stages.back() != s) stages.push_back(s);
                             return true;
                           }));
    if (!built) MESSAGE(built.error().message);
    REQUIRE(built);
    MESSAGE("build_kit on 4 creatures: " << std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count() << " s");
    // The pipeline's own stages appear in order (stages below them may report too).
    size_t next = 0;
    const std::vector<std::string> expected{"contours", "common loops", "refinement", "components"};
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
    // No face is flattened: a loop turning around a face once pinned all three corners to one
    // common-loop segment (quality 1e-16). Quality 2√3·2A / Σ|e|², 1 for an equilateral triangle.
    const Mesh& d = kit.deformed[m];
    double worst = 1;
    for (int f = 0; f < d.num_faces(); ++f) {
      const Eigen::Vector3d a = d.V.row(d.F(f, 0)), b = d.V.row(d.F(f, 1)), c = d.V.row(d.F(f, 2));
      worst = std::min(worst, 2 * std::sqrt(3.0) * (b - a).cross(c - a).norm() /
                                  ((b - a).squaredNorm() + (c - b).squaredNorm() + (a - c).squaredNorm()));
    }
    MESSAGE(r.name << ": worst deformed face quality " << worst);
    CHECK(worst > 0.02);  // measured 0.045–0.098 on these 4 creatures
    // The deformation folds no surface through another.
    CHECK(edge_face_crossings(d.V, d.F).empty());
    CHECK(r.self_crossings == 0);
  }
}

TEST_CASE("example kit: every component is one closed oriented genus-0 solid with positive volume") {
  const Kit& kit = example_kit().kit;
  REQUIRE(kit.components.size() == 4 * kit.slots.size());  // every creature has every slot
  for (const KitComponent& c : kit.components) {
    INFO(c.id);
    const WatertightReport w = check_watertight(c.geometry);
    CHECK(w.ok());
    CHECK(w.components == 1);
    CHECK(w.genus == 0);
    CHECK(w.volume > 0);
    CHECK(std::abs(c.volume_mm3 - w.volume) <= 1e-9 * w.volume);
    // A closed 2-manifold can still pass through itself (a cap through its own part, a fold).
    CHECK(edge_face_crossings(c.geometry.V, c.geometry.F).empty());
  }
  for (const ComponentReport& r : example_kit().report.components) CHECK(r.self_crossings == 0);
  // Every border with a connector has one male side and one female side, the same in every mesh.
  for (const KitBorder& b : kit.borders)
    for (const KitComponent& c : kit.components)
      for (const KitConnection& k : c.connections) {
        if (k.border != b.name || k.role == "none") continue;
        INFO(c.id << " on " << b.name);
        if (b.connector.kind == "prism" || b.connector.kind == "peg") CHECK(k.role == (c.slot == b.male_slot ? "male" : "female"));
        else if (b.connector.kind == "pin") CHECK(k.role == "pin_hole");
        else CHECK(k.role == (c.slot == b.slot_a ? "magnet_north" : "magnet_south"));
      }
}

TEST_CASE("example kit: connectors of every kind auto chose; the print heights reported agree with what fits") {
  const KitBuild& build = example_kit();
  const Kit& kit = build.kit;
  const double height = build.report.print_height_mm;
  int connected = 0;
  for (size_t b = 0; b < kit.borders.size(); ++b) {
    const KitBorder& kb = kit.borders[b];
    const BorderReport* r = nullptr;
    for (const BorderReport& one : build.report.borders)
      if (one.name == kb.name) r = &one;
    REQUIRE(r != nullptr);
    INFO(kb.name);
    CHECK(r->connector_kind == kb.connector.kind);
    CHECK(r->has_connector == !kb.connector.kind.empty());
    connected += r->has_connector;
    REQUIRE(r->fits_from_print_height_mm.size() == 4);
    // auto's order: a kind clearly fitting at this height (10% inside the estimate's precision) is
    // taken unless one before it was; the kind taken at its full size fits by the estimate too.
    const std::vector<std::string> order{"prism", "peg", "pin"};
    const auto chosen = std::find(order.begin(), order.end(), kb.connector.kind);
    for (auto it = order.begin(); it != order.end(); ++it)
      if (r->fits_from_print_height_mm.at(*it) < height / 1.1) CHECK(chosen <= it);
    ConnectorOptions full;
    if (kb.connector.kind == "prism" || kb.connector.kind == "peg") {
      full.kind = *connector_kind_from_name(kb.connector.kind);
      if (kb.connector.size_mm == connector_size(full)) CHECK(r->fits_from_print_height_mm.at(kb.connector.kind) <= height * 1.1);
    }
    // A border left without says what every kind missed by and where it would fit.
    if (!r->has_connector) {
      // Per kind (the keyed ones per way round and depth), a line starting with its name.
      for (const std::string kind : {"prism", "peg", "pin"}) {
        int lines = 0;
        for (const std::string& m : r->connector_misses) lines += m.rfind(kind + " ", 0) == 0 || m.rfind("the male on slot_a's side: " + kind + " ", 0) == 0;
        CHECK_MESSAGE(lines == (kind == "pin" ? 1 : 4), kind);
      }
      bool warned = false;
      for (const Problem& w : r->warnings) warned |= w.message.find("no connector fits") != std::string::npos &&
                                                     w.message.find("would fit") != std::string::npos;
      CHECK(warned);
    }
  }
  // The built-in example had 6 of its 9 borders with a (prism) connector before the peg and the
  // pin, 8 before a shrunk peg kept its key four clearances deep; now every border has one.
  CHECK(connected == static_cast<int>(kit.borders.size()));
  const KitPrintHeights heights = kit_print_heights(build.report.borders);
  CHECK(std::isfinite(heights.any_mm));
  CHECK(heights.keyed_mm >= heights.any_mm);
}

TEST_CASE("example kit built at the print height reported for a connector on every border: every border gets one" * doctest::test_suite("heavy")) {
  const double at = kit_print_heights(example_kit().report.borders).any_mm;
  REQUIRE(std::isfinite(at));
  BuildOptions options;
  options.print.print_height_mm = at * 1.1;  // the estimate's precision
  auto built = build_kit(example_collection(), options);
  REQUIRE_MESSAGE(built, error_text(built));
  for (const BorderReport& r : built->report.borders) {
    INFO(r.name);
    CHECK(r.has_connector);
  }
}

// Whether p is inside the closed mesh of `tree` (ray parity; p away from the surface).
bool inside(const TriangleTree& tree, const Eigen::Vector3d& p) {
  return tree.all_hits(p, Eigen::Vector3d(0.31, 0.57, 0.76).normalized()).size() % 2 == 1;
}

TEST_CASE("example kit: mating components of different creatures meet on the common loop and do not overlap") {
  const Kit& kit = example_kit().kit;
  auto frame_of = [&](int component, const std::string& border) -> const KitConnection* {
    for (const KitConnection& k : kit.components[component].connections)
      if (k.border == border) return &k;
    return nullptr;
  };
  auto place = [](const Eigen::Matrix4d& T, const Eigen::MatrixXd& V) {
    return ((V * T.topLeftCorner<3, 3>().transpose()).rowwise() + T.topRightCorner<3, 1>().transpose()).eval();
  };
  double worst_touch = 0, worst_overlap = 0;
  int pairs = 0;
  for (std::uint64_t seed = 1; seed <= 3; ++seed) {
    const Pick pick = random_pick(kit, seed);
    auto placed = place_components(kit, pick);
    REQUIRE_MESSAGE(placed.has_value(), icomp_test::error_text(placed));
    std::map<std::string, Placement> by_slot;
    for (const Placement& p : *placed) by_slot[kit.components[p.component].slot] = p;
    for (const KitBorder& b : kit.borders) {
      const Placement& pa = by_slot.at(b.slot_a);
      const Placement& pb = by_slot.at(b.slot_b);
      const KitConnection* ca = frame_of(pa.component, b.name);
      const KitConnection* cb = frame_of(pb.component, b.name);
      REQUIRE(ca);
      REQUIRE(cb);
      const KitComponent& A = kit.components[pa.component];
      const KitComponent& B = kit.components[pb.component];
      INFO(b.name << ": " << A.id << " against " << B.id);
      const Eigen::MatrixXd Va = place(pa.transform, A.geometry.V), Vb = place(pb.transform, B.geometry.V);
      const TriangleTree ta(Va, A.geometry.F), tb(Vb, B.geometry.F);
      // The common loop, carried into the assembly by A's frame, lies on both parts' surfaces.
      const Eigen::MatrixXd loop = place(pa.transform * ca->frame, b.common_loop);
      const Eigen::MatrixXd loop_b = place(pb.transform * cb->frame, b.common_loop);
      CHECK((loop - loop_b).cwiseAbs().maxCoeff() < 1e-9 * (1 + loop.cwiseAbs().maxCoeff()));
      double touch = 0;
      for (Eigen::Index i = 0; i < loop.rows(); ++i) {
        const Eigen::Vector3d q = loop.row(i).transpose();
        touch = std::max({touch, std::sqrt(ta.closest_point(q).squared_distance), std::sqrt(tb.closest_point(q).squared_distance)});
      }
      // Neither part's vertices sit inside the other (the prism in its socket keeps the clearance).
      double overlap = 0;
      for (const auto& [V, other] : {std::pair<const Eigen::MatrixXd*, const TriangleTree*>{&Va, &tb}, {&Vb, &ta}})
        for (Eigen::Index v = 0; v < V->rows(); ++v) {
          const Eigen::Vector3d q = V->row(v).transpose();
          const double d = std::sqrt(other->closest_point(q).squared_distance);
          if (d > 1e-3 && inside(*other, q)) overlap = std::max(overlap, d);
        }
      worst_touch = std::max(worst_touch, touch);
      worst_overlap = std::max(worst_overlap, overlap);
      // Every part's rim passes through every common-loop vertex (loop_refinement.hpp: inserted,
      // or a loop vertex moved onto it), so the common loop lies on both parts (measured 2e-14 mm).
      const Eigen::Vector3d extent = (loop.colwise().maxCoeff() - loop.colwise().minCoeff()).transpose();
      CHECK(touch < 1e-6 * extent.norm());
      // No vertex of one part lies inside the other by more than 1 µm. (Until both sides cut the
      // cap at the socket's mouth, the female's mouth vertices sat up to 0.17 mm inside the male.)
      CHECK(overlap == 0);
      ++pairs;
    }
  }
  MESSAGE(pairs << " mating pairs: common loop within " << worst_touch << " mm of both parts, deepest overlap "
                << worst_overlap << " mm");
  CHECK(pairs == 3 * static_cast<int>(kit.borders.size()));
}

TEST_CASE("example kit: its slot graph is a tree, and every seam of 40 random picks closes to rounding (1e-11 mm)") {
  const Kit& kit = example_kit().kit;
  CHECK(kit.clearance_mm == BuildOptions{}.components.connector.clearance);  // recorded in kit.json
  double worst = 0;
  for (std::uint64_t seed = 0; seed < 40; ++seed) {
    const Pick pick = random_pick(kit, seed);
    auto placed = place_components(kit, pick);
    REQUIRE_MESSAGE(placed.has_value(), icomp_test::error_text(placed));
    const std::vector<SeamGap> gaps = seam_gaps(kit, *placed);
    CHECK(gaps.size() == kit.borders.size());  // every slot is filled: every border is a seam
    for (const SeamGap& g : gaps) {
      INFO(kit.borders[g.border].name);
      CHECK_FALSE(g.closes_cycle);
      CHECK_FALSE(over_clearance(g, kit));
      worst = std::max(worst, g.gap_mm);
    }
  }
  MESSAGE("largest seam gap over 40 random picks: " << worst << " mm");  // measured 2.2e-14 mm
  CHECK(worst < 1e-11);  // 1e-13 of the 80 mm print height
}

namespace {

// The generated armchairs (example_chairs.hpp): arms touching seat and back, so the slot graph has
// cycles that §7.2 closes; `close` false builds them as if the graph were a tree.
const KitBuild& chair_kit(bool close) {
  static std::map<bool, KitBuild> built;
  if (!built.count(close)) {
    ExampleOptions eo;
    eo.kind = ExampleKind::Chairs;
    eo.count = 3;
    auto meshes = example_meshes(eo);
    REQUIRE(meshes);
    CollectionOptions co;
    co.name = "chairs";
    auto c = build_collection(*meshes, co);
    REQUIRE(c);
    BuildOptions options;
    options.close_cycles = close;
    auto kit = build_kit(*c, options);
    REQUIRE_MESSAGE(kit.has_value(), error_text(kit));
    built.emplace(close, std::move(*kit));
  }
  return built.at(close);
}

// The largest seam gap (mm) of a pick, every border of it, cycle-closing ones included.
double largest_seam_gap(const Kit& kit, const Pick& pick, int* closing = nullptr) {
  auto placed = place_components(kit, pick);
  REQUIRE_MESSAGE(placed.has_value(), error_text(placed));
  double worst = 0;
  for (const SeamGap& g : seam_gaps(kit, *placed)) {
    worst = std::max(worst, g.gap_mm);
    if (closing) *closing += g.closes_cycle;
  }
  return worst;
}

}  // namespace

TEST_CASE("chair kit (§7.2): arms touching seat and back fit every seat and back; every seam of every pick closes" * doctest::test_suite("heavy")) {
  const KitBuild& closed = chair_kit(true);
  const Kit& kit = closed.kit;
  // Every slot, the arms included, with every chair's component.
  for (const char* slot : {"arm.left", "arm.right", "seat", "back"}) {
    INFO(slot);
    REQUIRE(kit.slot_index(slot) >= 0);
    CHECK(std::count_if(kit.components.begin(), kit.components.end(), [&](const KitComponent& c) { return c.slot == slot; }) == 3);
  }
  REQUIRE(closed.report.cycles.size() == 1);  // the two cycles share the seat|back border: one group
  CHECK(closed.report.cycles[0].cycles.size() == 2);
  CHECK(closed.report.cycles[0].borders.size() == 5);
  for (const BorderReport& b : closed.report.borders) CHECK(b.max_loop_mismatch_rel <= 1e-6);
  for (const KitComponent& c : kit.components) {
    INFO(c.id);
    const WatertightReport w = check_watertight(c.geometry);
    CHECK(w.ok());
    CHECK(w.genus == 0);
  }
  // Every all-from-one-chair pick and 100 random picks: every seam within 0.05 mm.
  double worst = 0;
  int closing = 0;
  for (const std::string& mesh : kit.meshes) {
    Pick pick;
    for (const KitSlot& slot : kit.slots) pick[slot.name] = mesh;
    worst = std::max(worst, largest_seam_gap(kit, pick, &closing));
  }
  for (std::uint64_t seed = 0; seed < 100; ++seed) worst = std::max(worst, largest_seam_gap(kit, random_pick(kit, seed), &closing));
  CHECK(closing > 0);  // the placements leave cycle-closing borders to measure
  MESSAGE("chairs, §7.2: largest seam gap over 103 picks " << worst << " mm; ARAP energy " << closed.report.total_arap_energy
                                                           << " (as a tree: " << chair_kit(false).report.total_arap_energy << ")");
  CHECK(worst <= 0.05);
  CHECK(cycle_closure_problem(kit, 0.01).empty());
  // Built as a tree, the same chairs gape: what §7.2 is for.
  const Kit& open = chair_kit(false).kit;
  double open_worst = 0;
  for (std::uint64_t seed = 0; seed < 100; ++seed) open_worst = std::max(open_worst, largest_seam_gap(open, random_pick(open, seed)));
  MESSAGE("as a tree: largest seam gap " << open_worst << " mm");
  CHECK(open_worst > 0.5);
  CHECK_FALSE(cycle_closure_problem(open, 0.01).empty());
  CHECK(std::any_of(chair_kit(false).report.warnings.begin(), chair_kit(false).report.warnings.end(),
                    [](const Problem& p) { return p.kind == "cycle_open"; }));
}

TEST_CASE("example kit: a tree-shaped collection builds the same kit, bit for bit, with §7.2 off" * doctest::test_suite("heavy")) {
  BuildOptions options;
  options.close_cycles = false;
  auto open = build_kit(example_collection(), options);
  REQUIRE(open);
  const Kit& a = example_kit().kit;
  const Kit& b = open->kit;
  CHECK(kit_manifest_json(a) == kit_manifest_json(b));
  REQUIRE(a.components.size() == b.components.size());
  for (size_t i = 0; i < a.components.size(); ++i) {
    CHECK(a.components[i].geometry.V == b.components[i].geometry.V);
    CHECK(a.components[i].geometry.F == b.components[i].geometry.F);
  }
}

TEST_CASE("example kit: no cap crosses the surface of any component on its border") {
  // In the border frame every component of a border (both sides, every creature) shares one cap;
  // each cap edge must miss every such component's own surface, except where it leaves the rim.
  const KitBuild& build = example_kit();
  const Kit& kit = build.kit;
  for (const BorderReport& r : build.report.borders) CHECK(r.cap_crossings == 0);
  int tested = 0, crossings = 0, seam_contacts = 0;
  std::string first;
  for (size_t b = 0; b < kit.borders.size(); ++b) {
    struct Side {
      Eigen::MatrixXd V;  // border frame
      const KitComponent* component;
      std::unique_ptr<TriangleTree> surface;           // the part's own faces (face_border −1)
      std::vector<std::pair<int, int>> rim;            // boundary edges of those faces
    };
    std::vector<Side> sides;
    for (const KitComponent& c : kit.components)
      for (const KitConnection& k : c.connections) {
        if (k.border != kit.borders[b].name) continue;
        REQUIRE(c.face_border.size() == c.geometry.num_faces());
        const Eigen::Matrix4d T = k.frame.inverse();
        Side s{((c.geometry.V * T.topLeftCorner<3, 3>().transpose()).rowwise() + T.topRightCorner<3, 1>().transpose()).eval(), &c, nullptr, {}};
        std::vector<int> own;
        for (int f = 0; f < c.geometry.num_faces(); ++f)
          if (c.face_border(f) == -1) own.push_back(f);
        Eigen::MatrixXi F(static_cast<Eigen::Index>(own.size()), 3);
        for (size_t r = 0; r < own.size(); ++r) F.row(r) = c.geometry.F.row(own[r]);
        const Topology own_topology = build_topology(F, c.geometry.num_vertices());
        for (int e = 0; e < own_topology.num_edges(); ++e)
          if (own_topology.is_boundary_edge(e)) s.rim.push_back({own_topology.E(e, 0), own_topology.E(e, 1)});
        s.surface = std::make_unique<TriangleTree>(s.V, F);
        sides.push_back(std::move(s));
      }
    REQUIRE(sides.size() >= 2);
    for (const Side& a : sides) {
      const Mesh& g = a.component->geometry;
      for (int f = 0; f < g.num_faces(); ++f) {
        if (a.component->face_border(f) != static_cast<int>(b)) continue;
        for (int e = 0; e < 3; ++e) {
          const Eigen::Vector3d p = a.V.row(g.F(f, e)).transpose(), q = a.V.row(g.F(f, (e + 1) % 3)).transpose();
          ++tested;
          for (const Side& other : sides)
            for (const RayHit& h : other.surface->all_hits(p, q - p)) {
              if (!(h.t > 1e-9 && h.t < 1 - 1e-9)) continue;
              const Eigen::Vector3d x = p + h.t * (q - p);
              double rim = INFINITY, unused;
              for (const auto& [u, w] : other.rim)
                rim = std::min(rim, (closest_point_on_segment(x, other.V.row(u).transpose(), other.V.row(w).transpose(), unused) - x).norm());
              // Every rim passes through the common loop's vertices, so caps meet other rims there.
              if (rim < 1e-4) {
                ++seam_contacts;
              } else if (crossings++ == 0) {
                first = kit.borders[b].name + ": a cap edge of " + a.component->id + " crosses " + other.component->id +
                        " " + std::to_string(rim) + " mm from its rim";
              }
            }
        }
      }
    }
  }
  MESSAGE(tested << " cap edges, " << crossings << " crossings, " << seam_contacts << " contacts on the rims");
  CHECK(tested > 10000);
  INFO(first);
  CHECK(crossings == 0);
}

TEST_CASE("each stage runs on its own from the stage before it, checks its own result, and the sequence is build_kit") {
  const Collection& c = example_collection();
  const BuildOptions options;
  BuildReport report;
  Expected<StagedMeshes> staged = staged_meshes(c, options, report.warnings);
  REQUIRE(staged);
  const int num_borders = static_cast<int>(staged->borders.size());
  report.borders.resize(num_borders);

  // §4: every loop is a closed loop of mesh edges through distinct vertices; E_dis does not rise.
  Expected<StagedMeshes> contours = contour_stage(c, *staged, options, report.borders);
  REQUIRE(contours);
  for (int b = 0; b < num_borders; ++b) {
    CHECK(report.borders[b].E_dis_final <= report.borders[b].E_dis_initial + 1e-12);
    for (size_t m = 0; m < c.meshes.size(); ++m) {
      const std::vector<int>& loop = contours->borders[b].loops[m];
      if (loop.empty()) continue;
      std::set<int> distinct(loop.begin(), loop.end());
      CHECK(distinct.size() == loop.size());
      for (size_t i = 0; i < loop.size(); ++i)
        CHECK(contours->topology[m].edge_between(loop[i], loop[(i + 1) % loop.size()]) >= 0);
    }
  }
  CHECK(std::any_of(report.borders.begin(), report.borders.end(),
                    [](const BorderReport& r) { return r.E_dis_final < r.E_dis_initial; }));  // §4 moved something

  // §5.1: one binding per loop, every loop through every common-loop vertex.
  Expected<CommonLoopStage> loops = common_loop_stage(c, *contours, options, report.borders);
  REQUIRE(loops);
  size_t num_loops = 0;
  for (const Border& b : loops->staged.borders) num_loops += static_cast<size_t>(b.num_loops());
  CHECK(loops->bindings.size() == num_loops);
  for (int b = 0; b < num_borders; ++b) CHECK(loops->common_loops[b].rows() == report.borders[b].common_loop_vertices);

  // §5.2 and the guard: every loop is its common loop up to a rigid motion; the kept round crosses least.
  Expected<RefinementStage> refinement = refinement_stage(c, *loops, options, report);
  REQUIRE(refinement);
  for (double mismatch : refinement->refined.max_loop_mismatch) CHECK(mismatch <= 1e-6);
  REQUIRE(!report.fold_guard_crossings.empty());
  for (int n : report.fold_guard_crossings) CHECK(n >= report.fold_guard_crossings[report.fold_guard_kept]);

  // §7.1: the seams' normals meet better, the loops still common.
  Expected<SeamStage> seams = seam_stage(c, *loops, *refinement, options, report);
  REQUIRE(seams);
  for (int b = 0; b < num_borders; ++b) CHECK(report.borders[b].seam_normal_angle_deg_after < report.borders[b].seam_normal_angle_deg_before);
  for (double mismatch : seams->refinement.refined.max_loop_mismatch) CHECK(mismatch <= 1e-6);

  // §6 from those: the same components as the whole run gives, to the bit.
  KitBuild staged_kit;
  staged_kit.report = report;
  for (size_t m = 0; m < c.meshes.size(); ++m) {
    Mesh deformed = loops->staged.meshes[m];
    deformed.V = seams->refinement.refined.V[m];
    staged_kit.deformed.push_back(deformed);
  }
  REQUIRE(components_stage(c, *loops, seams->refinement.refined, seams->refinement.counter.input_crossings, options, staged_kit));
  const KitBuild& whole = example_kit();
  REQUIRE(staged_kit.kit.components.size() == whole.kit.components.size());
  for (size_t k = 0; k < whole.kit.components.size(); ++k) {
    CHECK(staged_kit.kit.components[k].id == whole.kit.components[k].id);
    CHECK(staged_kit.kit.components[k].geometry.V == whole.kit.components[k].geometry.V);
    CHECK(staged_kit.kit.components[k].geometry.F == whole.kit.components[k].geometry.F);
  }
  for (size_t m = 0; m < c.meshes.size(); ++m) CHECK(staged_kit.deformed[m].V == whole.deformed[m].V);
}

TEST_CASE("one option table: JSON, validate() and build_kit give one message for a value out of range") {
  for (const BuildOptionSpec& spec : build_option_table()) {
    INFO(spec.key);
    const std::string key = spec.key;
    const bool nested = key.rfind("connector.", 0) == 0;
    auto json_of = [&](const std::string& value) {
      const std::string inner = "\"" + (nested ? key.substr(10) : key) + "\": " + value;
      return nested ? "{\"connector\": {" + inner + "}}" : "{" + inner + "}";
    };
    BuildOptions options;
    if (spec.kind == OptionKind::Switch) {
      REQUIRE(apply_build_options_json(json_of(spec.flag_sets ? "true" : "false"), options, "o.json"));
      CHECK(*spec.boolean(options) == spec.flag_sets);
      CHECK(contains(error_text(apply_build_options_json(json_of("1"), options, "o.json")), "must be true or false"));
      continue;
    }
    if (spec.kind == OptionKind::Choice) {
      // Every word taken, from JSON and in code; any other word, or a number, refused with the words.
      for (const std::string& word : option_choices(spec)) {
        REQUIRE(apply_build_options_json(json_of("\"" + word + "\""), options, "o.json"));
        CHECK(option_value_text(spec, options) == word);
        CHECK(validate(options));
      }
      const std::string from_json = error_text(apply_build_options_json(json_of("\"wedge\""), options, "o.json"));
      CHECK(contains(from_json, "o.json: " + option_name(spec) + " must be one of " + spec.choices + "; got \"wedge\""));
      BuildOptions in_code;
      *spec.text(in_code) = "wedge";
      CHECK(from_json == "o.json: " + error_text(validate(in_code)));
      CHECK(contains(error_text(apply_build_options_json(json_of("3"), options, "o.json")), "must be one of"));
      continue;
    }
    // In range: set. Below, above, not finite (a number JSON cannot hold, set in code): refused.
    REQUIRE(apply_build_options_json(json_of(format_option_number(spec.max)), options, "o.json"));
    CHECK(option_value_text(spec, options) == format_option_number(spec.max));
    const double below = spec.min - 1, above = spec.max * 2 + 1;
    for (const double bad : {below, above}) {
      BuildOptions fresh;
      const std::string from_json = error_text(apply_build_options_json(json_of(format_option_number(bad)), fresh, "o.json"));
      CHECK(contains(from_json, "o.json: " + option_name(spec) + " must be"));
      BuildOptions in_code;
      if (spec.kind == OptionKind::Number) *spec.number(in_code) = bad;
      else *spec.integer(in_code) = static_cast<int>(bad);
      const std::string from_code = error_text(validate(in_code));
      CHECK(from_json == "o.json: " + from_code);  // the same words from both
    }
    if (spec.kind == OptionKind::Integer)
      CHECK(contains(error_text(apply_build_options_json(json_of("1.5"), options, "o.json")), "must be a whole number"));
    if (spec.kind == OptionKind::Number) {
      BuildOptions in_code;
      *spec.number(in_code) = std::numeric_limits<double>::infinity();
      CHECK(contains(error_text(validate(in_code)), option_name(spec) + " must be"));
    }
  }
  CHECK(contains(error_text(apply_build_options_json("{\"alphaa\": 1}", *std::make_unique<BuildOptions>(), "o.json")),
                 "o.json: unknown option \"alphaa\""));
  CHECK(validate(BuildOptions{}));  // the defaults are in range
  // The help lines and the markdown table hold every option.
  const std::string help = option_help_lines(), markdown = option_table_markdown();
  for (const BuildOptionSpec& spec : build_option_table()) {
    if (spec.flag) CHECK(contains(help, spec.flag));
    CHECK(contains(markdown, std::string("`") + spec.key + "`"));
  }
  // build_kit checks them before any work.
  BuildOptions bad;
  bad.components.connector.size = 0;
  const Expected<KitBuild> refused = build_kit(example_collection(), bad);
  REQUIRE(!refused);
  CHECK(contains(refused.error().message, "connector.size (--connector-size) must be a number from 0.001 to 10000; got 0"));
}

TEST_CASE("cancelling from the progress callback stops the run with a Cancelled error") {
  auto built = build_kit(example_collection(), BuildOptions{},
                         Progress([](const std::string& stage, double) { return stage != "common loops"; }));
  REQUIRE_FALSE(built);
  CHECK(built.error().code == ErrorCode::Cancelled);
}

// The heat map's distortion once fitted each cell's rotation transposed, so a tail that turned more
// as a whole read as more distorted; test_deform now checks vertex_distortion on its own.
// Weighting one mesh's tail makes the common tail loop follow that tail: its distortion falls and
// the other meshes' tails take it over.
TEST_CASE("a manifest region rule giving one mesh's tail the weight 20 (§7.3) keeps that tail's shape" * doctest::test_suite("heavy")) {
  ExampleOptions eo;
  eo.count = 3;
  const std::vector<Mesh> meshes = *example_creatures(eo);
  const int painted = 1;
  std::string entries;
  for (size_t m = 0; m < meshes.size(); ++m)
    entries += std::string(entries.empty() ? "" : ", ") + "{\"mesh\": \"" + meshes[m].name + ".off\"" +
               (static_cast<int>(m) == painted ? ", \"region_weights\": {\"tail\": 20}" : "") + "}";
  const Expected<Manifest> manifest = parse_manifest("{\"meshes\": [" + entries + "]}", "collection.json");
  REQUIRE_MESSAGE(manifest.has_value(), icomp_test::error_text(manifest));
  BuildOptions options;
  options.build_components = false;  // the deformation is all this compares
  // Per mesh, the mean ARAP distortion (the heat map's per-vertex cell energy) of its tail's
  // vertices (input vertices only: §4's cut and the loop refinement append theirs).
  auto tail_distortion = [&](const CollectionOptions& co) {
    const Collection c = *build_collection(meshes, co);
    REQUIRE(c.buildable());
    const Expected<KitBuild> built = build_kit(c, options);
    REQUIRE_MESSAGE(built.has_value(), icomp_test::error_text(built));
    std::vector<double> mean(c.meshes.size(), 0.0);
    for (size_t m = 0; m < c.meshes.size(); ++m) {
      const Mesh& rest = c.meshes[m];
      const int tail = static_cast<int>(std::find(rest.label_names.begin(), rest.label_names.end(), "tail") - rest.label_names.begin());
      std::vector<char> in_tail(rest.num_vertices(), 0);
      for (int f = 0; f < rest.num_faces(); ++f)
        if (rest.labels(f) == tail)
          for (int k = 0; k < 3; ++k) in_tail[rest.F(f, k)] = 1;
      int count = 0;
      for (int v = 0; v < rest.num_vertices(); ++v)
        if (in_tail[v]) {
          mean[m] += built->distortion[m](v);
          ++count;
        }
      REQUIRE(count > 0);
      mean[m] /= count;
    }
    return mean;
  };
  const std::vector<double> plain = tail_distortion(CollectionOptions{});
  CollectionOptions rules = manifest->options;
  for (const ManifestMesh& entry : manifest->meshes) rules.mesh_region_weights.push_back(entry.region_weights);  // as load_collection does
  REQUIRE(rules.mesh_region_weights[painted].count("tail"));
  const std::vector<double> weighted = tail_distortion(rules);
  double others_plain = 0, others_weighted = 0;
  for (size_t m = 0; m < plain.size(); ++m) {
    MESSAGE("mesh " << m << " tail distortion " << plain[m] << " plain, " << weighted[m] << " with mesh " << painted << "'s tail at 20");
    if (static_cast<int>(m) == painted) continue;
    others_plain += plain[m];
    others_weighted += weighted[m];
  }
  CHECK(weighted[painted] < 0.5 * plain[painted]);  // measured 0.0052 against 0.0298
  CHECK(others_weighted > others_plain);
}

TEST_CASE("a collection with parts missing in some meshes: the kit keeps them, and every counted pick assembles" * doctest::test_suite("heavy")) {
  ExampleOptions eo;
  eo.count = 4;
  std::vector<Mesh> meshes = *example_creatures(eo);
  relabel_faces(meshes[1], "tail", "torso");  // no tail
  relabel_faces(meshes[2], "neck", "torso");  // no neck: its head sits on the torso
  const Collection c = *build_collection(meshes, {});
  REQUIRE(c.buildable());
  const KitPrediction predicted = predict_kit(c);
  const Expected<KitBuild> built = build_kit(c, BuildOptions{});
  REQUIRE_MESSAGE(built.has_value(), error_text(built));
  const Kit& kit = built->kit;
  REQUIRE(kit.slot_index("tail") >= 0);
  REQUIRE(kit.slot_index("neck") >= 0);
  CHECK(kit.components.size() == predicted.kit.components.size());
  CHECK(built->report.coverage_possible == 40);
  // Every component has a frame on every border of its slot but those towards optional slots.
  for (const KitComponent& k : kit.components)
    for (const KitBorder& b : kit.borders)
      if (b.slot_a == k.slot || b.slot_b == k.slot) {
        const std::string& other = b.slot_a == k.slot ? b.slot_b : b.slot_a;
        if (!kit.slots[kit.slot_index(other)].optional) CHECK_MESSAGE(has_connection(k, b.name), k.id << " on " << b.name);
      }
  // The count, independently: the tail is empty, or goes with a torso that has a tail cap.
  std::uint64_t others = 1, torsos = 0, tailed = 0, tails = 0;
  for (const KitSlot& s : kit.slots) {
    std::uint64_t n = 0;
    for (const KitComponent& k : kit.components)
      if (k.slot == s.name) {
        ++n;
        if (s.name == "torso" && has_connection(k, "tail|torso")) ++tailed;
      }
    if (s.name == "torso") torsos = n;
    else if (s.name == "tail") tails = n;
    else others *= n;
  }
  CHECK(tails == 3);
  CHECK(tailed == 2);  // the tailless torso has no tail cap; the neckless creature gives no torso
  CHECK(count_combinations(kit) == others * (torsos + tailed * tails));
  // Every all-from-one-mesh pick of a mesh giving every slot, and 100 random picks, assemble.
  for (const std::string& mesh : kit.meshes) {
    Pick own;
    for (const KitSlot& s : kit.slots)
      if (kit.component_index(mesh, s.name) >= 0) own[s.name] = mesh;
    if (own.size() == kit.slots.size()) CHECK_MESSAGE(assemble(kit, own).has_value(), mesh);
  }
  for (std::uint64_t seed = 0; seed < 100; ++seed) {
    const Expected<Mesh> chimera = assemble(kit, random_pick(kit, seed));
    CHECK_MESSAGE(chimera.has_value(), error_text(chimera));
  }
}

TEST_CASE("a stage failing on one border of one mesh leaves that mesh out of that border's slots only; the rest builds") {
  Collection broken = example_collection();
  const int bad = 1;
  // Mesh 1's loop on the second border is given its first border's loop, which does not separate
  // that border's slots (the loop refinement of §5.1 finds it first).
  broken.borders[1].loops[bad] = broken.borders[0].loops[bad];
  const std::string slot_a = broken.slots[broken.borders[1].slot_a].name, slot_b = broken.slots[broken.borders[1].slot_b].name;
  const Expected<KitBuild> built = build_kit(broken, BuildOptions{});
  REQUIRE_MESSAGE(built.has_value(), error_text(built));
  const std::string id = broken.mesh_id(bad);
  bool warned = false;
  for (const Problem& w : built->report.warnings)
    warned |= w.kind == "mesh_left_out_of_slots" && w.mesh == id && w.border == broken.borders[1].name &&
              contains(w.message, broken.meshes[bad].name + " gives neither " + slot_a + " nor " + slot_b) &&
              contains(w.message, "does not have one face on each side");
  CHECK(warned);
  // Every other mesh gives every slot; the broken one every slot but those two.
  std::set<std::string> given;
  for (const KitComponent& k : built->kit.components)
    if (k.mesh == id) given.insert(k.slot);
  CHECK(given.size() == broken.slots.size() - 2);
  CHECK(given.count(slot_a) == 0);
  CHECK(given.count(slot_b) == 0);
  CHECK(built->kit.components.size() == broken.meshes.size() * broken.slots.size() - 2);
  CHECK(kit_invariant_problem(built->kit).empty());
  for (uint64_t seed = 1; seed <= 20; ++seed) {
    const Expected<Mesh> chimera = assemble(built->kit, random_pick(built->kit, seed));
    CHECK_MESSAGE(chimera.has_value(), error_text(chimera));
  }
  // With two meshes the same holds: the other still gives those slots.
  Collection two = without_mesh(without_mesh(broken, 3), 2);
  REQUIRE(two.meshes.size() == 2);
  const Expected<KitBuild> small = build_kit(two, BuildOptions{});
  REQUIRE_MESSAGE(small.has_value(), error_text(small));
  CHECK(small->kit.components.size() == 2 * two.slots.size() - 2);
}

TEST_CASE("two meshes failing on one border: each gives its other parts while another mesh gives that border's slots; else the error stands" * doctest::test_suite("heavy")) {
  Collection broken = example_collection();
  const int bad = 1;
  // Meshes 0 and 1 broken on the same border. With only these two, once mesh 0 is out of that
  // border's slots, leaving mesh 1 out too would leave them empty, and one mesh is no kit.
  for (int m : {0, 1}) broken.borders[1].loops[m] = broken.borders[0].loops[m];
  Collection two = without_mesh(without_mesh(broken, 3), 2);
  REQUIRE(two.meshes.size() == 2);
  const Expected<KitBuild> failed = build_kit(two, BuildOptions{});
  REQUIRE_FALSE(failed.has_value());
  CHECK(failed.error().mesh == bad);
  CHECK_MESSAGE(contains(failed.error().message, broken.meshes[bad].name), failed.error().message);
  // With a third mesh giving those slots, both broken meshes give all their other parts.
  Collection three = without_mesh(broken, 3);
  const Expected<KitBuild> built = build_kit(three, BuildOptions{});
  REQUIRE_MESSAGE(built.has_value(), error_text(built));
  int parts_left_out = 0;
  for (const Problem& w : built->report.warnings) {
    CHECK(w.kind != "mesh_left_out");
    parts_left_out += w.kind == "mesh_left_out_of_slots";
  }
  CHECK(parts_left_out == 2);
  CHECK(built->kit.components.size() == 3 * three.slots.size() - 4);
  CHECK(kit_invariant_problem(built->kit).empty());
}

}  // namespace icomp_tests_pipeline
