// Collections (§3): the built-in example creatures, label instances, alignment, slots, semantic
// borders as individual edge loops, manifests and folders, and the problems bad input reports.
#include <doctest/doctest.h>

#include <sys/stat.h>

#include <algorithm>
#include <cmath>
#include <cstdlib>
#include <map>
#include <random>
#include <set>
#include <string>
#include <vector>

#include "icomp/assembly/kit.hpp"
#include "icomp/collection/build_collection.hpp"
#include "icomp/collection/collection_report.hpp"
#include "icomp/collection/example_creatures.hpp"
#include "icomp/collection/example_defects.hpp"
#include "icomp/collection/example_files.hpp"
#include "icomp/collection/isosurface.hpp"
#include "icomp/collection/kit_prediction.hpp"
#include "icomp/collection/load_collection.hpp"
#include "icomp/collection/manifest.hpp"
#include "icomp/collection/pinch_repair.hpp"
#include "icomp/collection/vertex_weights.hpp"
#include "icomp/io/mesh_io.hpp"
#include "icomp/spatial/self_intersection.hpp"
#include "test_support.hpp"

// A namespace per suite: the suites compile together (tests/CMakeLists.txt), and each has its own helpers.
namespace icomp_tests_collection {
using namespace icomp;
using icomp_test::have_shared_data;
using icomp_test::output_dir;
using icomp_test::shared_data_dir;

namespace {

const std::vector<Mesh>& creatures() {
  static const std::vector<Mesh> meshes = *example_creatures({});
  return meshes;
}

bool mentions(const Collection& c, Severity s, const std::vector<std::string>& words) {
  for (const auto& p : c.problems) {
    if (p.severity != s) continue;
    bool all = true;
    for (const auto& w : words) all = all && p.message.find(w) != std::string::npos;
    if (all) return true;
  }
  return false;
}

std::string problems_text(const Collection& c) {
  std::string out;
  for (const auto& p : c.problems) out += std::string(to_string(p.severity)) + ": " + p.message + "\n";
  return out;
}

std::vector<std::string> slot_names(const Collection& c) {
  std::vector<std::string> n;
  for (const auto& s : c.slots) n.push_back(s.name);
  return n;
}

// Area-weighted centroid of the faces with labels(f) == label, in coordinates V.
Eigen::Vector3d centroid_of(const Eigen::MatrixXd& V, const Eigen::MatrixXi& F, const Eigen::VectorXi& labels, int label,
                            bool& found) {
  Eigen::Vector3d sum = Eigen::Vector3d::Zero();
  double area = 0;
  for (int f = 0; f < F.rows(); ++f) {
    if (labels(f) != label) continue;
    const Eigen::Vector3d a = V.row(F(f, 0)), b = V.row(F(f, 1)), c = V.row(F(f, 2));
    const double A = 0.5 * (b - a).cross(c - a).norm();
    sum += A * (a + b + c) / 3.0;
    area += A;
  }
  found = area > 0;
  return found ? Eigen::Vector3d(sum / area) : sum;
}

int label_id(const Mesh& m, const std::string& name) {
  for (size_t i = 0; i < m.label_names.size(); ++i)
    if (m.label_names[i] == name) return static_cast<int>(i);
  return -1;
}

double angle_degrees(const Eigen::Vector3d& a, const Eigen::Vector3d& b) {
  return std::acos(std::clamp(a.normalized().dot(b.normalized()), -1.0, 1.0)) * 180.0 / M_PI;
}

// Checks every loop of every border against the mesh itself: consecutive vertices share an edge,
// no vertex repeats, and the face left of each directed edge (the face listing u then v
// counter-clockwise) is in slot_a while the face on the right is in slot_b.
void check_loops(const Collection& c) {
  for (const auto& b : c.borders)
    for (size_t m = 0; m < c.meshes.size(); ++m) {
      const std::vector<int>& loop = b.loops[m];
      if (loop.empty()) continue;
      const Mesh& mesh = c.meshes[m];
      std::map<std::pair<int, int>, int> half_edge_face;
      for (int f = 0; f < mesh.num_faces(); ++f)
        for (int k = 0; k < 3; ++k) half_edge_face[{mesh.F(f, k), mesh.F(f, (k + 1) % 3)}] = f;
      CHECK(std::set<int>(loop.begin(), loop.end()).size() == loop.size());
      for (size_t i = 0; i < loop.size(); ++i) {
        const int u = loop[i], v = loop[(i + 1) % loop.size()];
        const auto left = half_edge_face.find({u, v}), right = half_edge_face.find({v, u});
        REQUIRE(left != half_edge_face.end());
        REQUIRE(right != half_edge_face.end());
        CHECK(c.face_slot[m](left->second) == b.slot_a);
        CHECK(c.face_slot[m](right->second) == b.slot_b);
      }
    }
}

std::vector<Mesh> read_category(const std::string& folder, const std::vector<std::string>& ids) {
  std::vector<Mesh> meshes;
  for (const auto& id : ids) {
    Expected<Mesh> m = read_mesh(shared_data_dir() + "/lpsb/" + folder + "/" + id + ".off");
    REQUIRE(m.has_value());
    REQUIRE(read_labels(shared_data_dir() + "/lpsb/" + folder + "/" + id + "_labels.txt", *m).has_value());
    meshes.push_back(std::move(*m));
  }
  return meshes;
}

std::vector<std::string> ids(int first, int last) {
  std::vector<std::string> out;
  for (int i = first; i <= last; ++i) out.push_back(std::to_string(i));
  return out;
}

// A torus (n rings of m vertices) whose first quarter of rings is labelled "band", the rest "tube":
// the two regions share two separate border loops.
Mesh banded_torus(int n, int m) {
  Mesh t;
  t.name = "torus.off";
  t.V.resize(n * m, 3);
  for (int i = 0; i < n; ++i)
    for (int j = 0; j < m; ++j) {
      const double u = 2 * M_PI * i / n, v = 2 * M_PI * j / m;
      t.V.row(i * m + j) << (2 + std::cos(v)) * std::cos(u), (2 + std::cos(v)) * std::sin(u), std::sin(v);
    }
  t.F.resize(2 * n * m, 3);
  t.labels.resize(2 * n * m);
  for (int i = 0; i < n; ++i)
    for (int j = 0; j < m; ++j) {
      const int a = i * m + j, b = ((i + 1) % n) * m + j, c = ((i + 1) % n) * m + (j + 1) % m, d = i * m + (j + 1) % m;
      t.F.row(2 * (i * m + j)) << a, b, c;
      t.F.row(2 * (i * m + j) + 1) << a, c, d;
      t.labels(2 * (i * m + j)) = t.labels(2 * (i * m + j) + 1) = i < n / 4 ? 0 : 1;
    }
  t.label_names = {"band", "tube"};
  return t;
}

void write_example(const std::string& dir, bool with_manifest) {
  ::mkdir(dir.c_str(), 0755);
  Manifest manifest;
  for (const auto& m : creatures()) {
    REQUIRE(write_mesh(dir + "/" + m.name + ".off", m).has_value());
    REQUIRE(write_labels(dir + "/" + m.name + "_labels.txt", m).has_value());
    manifest.meshes.push_back({m.name + ".off", m.name + "_labels.txt", 1.0, std::nullopt, {}, {}});
  }
  if (with_manifest) REQUIRE(write_file(dir + "/collection.json", manifest_json(manifest)).has_value());
}

}  // namespace

TEST_CASE("example creatures are closed genus-0 manifolds with consistent labels and one simple loop per border") {
  const auto& meshes = creatures();
  REQUIRE(meshes.size() == 6);
  for (const auto& m : meshes) {
    CAPTURE(m.name);
    const Topology t = build_topology(m);
    const ManifoldReport r = check_manifold(m, t);
    CHECK(r.is_closed_manifold());
    CHECK(r.components == 1);
    CHECK(r.genus() == 0);
    CHECK(signed_volume(m.V, m.F) > 0);  // outward orientation
    CHECK(m.num_faces() >= 3000);
    CHECK(m.num_faces() <= 9000);
    CHECK(m.label_names == creature_label_names());
    // Nowhere does the surface pass through itself (the relaxation once folded thin tail tips).
    CHECK(edge_face_crossings(m.V, m.F).empty());
    // Patches per label: one each, four legs, two ears.
    Eigen::VectorXi patch;
    const std::vector<int> patch_label = region_patches(t, m.labels, patch);
    std::map<std::string, int> count;
    for (int l : patch_label) ++count[m.label_names[l]];
    const std::map<std::string, int> expected = {{"torso", 1}, {"head", 1}, {"neck", 1}, {"leg", 4}, {"tail", 1}, {"ear", 2}};
    CHECK(count == expected);
    // Borders between patches: every one a single closed simple loop.
    const auto borders = mesh_borders(m, t, patch);
    CHECK(borders.size() == 9);
    for (const auto& b : borders) CHECK(b.is_simple_loop());
  }
  // Deterministic from the seed; another seed gives other proportions.
  const Mesh again = *make_creature(random_creature(1, 2), "again");
  CHECK(again.V == meshes[2].V);
  CHECK(again.F == meshes[2].F);
  ExampleOptions other;
  other.seed = 7;
  other.count = 1;
  CHECK((*example_creatures(other))[0].V.rows() != meshes[0].V.rows());
}

TEST_CASE("example collection: ten slots named in the creatures' own frame, a tree of nine borders") {
  const Collection c = *build_collection(creatures(), {});
  INFO(problems_text(c));
  CHECK(c.buildable());
  const std::vector<std::string> expected = {"ear.left", "ear.right", "head", "leg.back_left", "leg.back_right",
                                             "leg.front_left", "leg.front_right", "neck", "tail", "torso"};
  CHECK(slot_names(c) == expected);
  CHECK(c.borders.size() == 9);
  for (const auto& b : c.borders) CHECK(b.num_loops() == 6);
  CHECK(c.graph.is_tree());
  check_loops(c);
  // The generator builds in the canonical frame already (+X left, +Y up, +Z front): alignment
  // may only scale and shift, and names must match the generator's coordinates.
  for (size_t m = 0; m < c.meshes.size(); ++m) {
    const Eigen::Matrix3d L = c.transforms[m].topLeftCorner<3, 3>();
    const double s = std::cbrt(L.determinant());
    const Eigen::Matrix3d R = L / s;
    CHECK(std::acos(std::clamp((R.trace() - 1) / 2, -1.0, 1.0)) * 180 / M_PI < 10.0);
    const Mesh& input = creatures()[m];
    for (const std::string slot : {"leg.front_left", "leg.back_right", "ear.left"}) {
      bool found = false;
      const Eigen::Vector3d g = centroid_of(input.V, input.F, c.face_slot[m], c.slot_index(slot), found);
      REQUIRE(found);
      CHECK((slot == "leg.back_right" ? -g(0) : g(0)) > 0);          // left is +x
      if (slot != "ear.left") CHECK((slot == "leg.front_left" ? g(2) : -g(2)) > 0);  // front is +z
    }
  }
  // The reference has bounding-box diagonal common_size.
  for (size_t m = 0; m < c.meshes.size(); ++m)
    if (c.info[m].reference) CHECK(bounding_box_diagonal(c.meshes[m].V) == doctest::Approx(1.0).epsilon(1e-9));
}

namespace {

// Every label renamed to a word no hint knows, the same renaming in every mesh.
std::vector<Mesh> with_unknown_names(std::vector<Mesh> meshes) {
  for (Mesh& m : meshes)
    for (std::string& name : m.label_names) name = "x" + std::string(name.rbegin(), name.rend());
  return meshes;
}

// Each mesh turned, scaled and moved by its own seeded similarity; the rotations of each are returned.
std::vector<Eigen::Matrix3d> turn(std::vector<Mesh>& meshes, uint64_t seed) {
  std::vector<Eigen::Matrix3d> rotations;
  std::mt19937_64 random(seed);
  std::uniform_real_distribution<double> u(-1, 1);
  for (Mesh& m : meshes) {
    const Eigen::Vector3d axis = Eigen::Vector3d(u(random), u(random), u(random)).normalized();
    const Eigen::Matrix3d R = Eigen::AngleAxisd(M_PI * (1 + u(random)), axis).toRotationMatrix();
    const double scale = std::exp(0.6 * u(random));
    m.V = ((m.V * R.transpose()) * scale).rowwise() + Eigen::RowVector3d(u(random), u(random), u(random)) * 3;
    rotations.push_back(R);
  }
  return rotations;
}

const Problem* frame_note(const Collection& c) {
  for (const auto& p : c.problems)
    if (p.kind == "frame") return &p;
  return nullptr;
}

double largest_gap(const Collection& a, const Collection& b) {
  double gap = 0;
  for (size_t m = 0; m < a.meshes.size(); ++m) gap = std::max(gap, (a.meshes[m].V - b.meshes[m].V).cwiseAbs().maxCoeff());
  return gap;
}

}  // namespace

TEST_CASE("a frame from the geometry alone: unknown label names and turned meshes give the frame of the unturned ones") {
  const std::vector<Mesh> plain = with_unknown_names(creatures());
  const Collection a = *build_collection(plain, {});
  INFO(problems_text(a));
  REQUIRE(a.buildable());
  const Problem* note = frame_note(a);
  REQUIRE(note != nullptr);
  // No hint knows these names: the axes come from the geometry, and the note says which part of it.
  CHECK(note->message.find("labels") == std::string::npos);
  for (uint64_t seed : {1u, 2u, 3u}) {
    std::vector<Mesh> turned = plain;
    turn(turned, seed);
    const Collection b = *build_collection(turned, {});
    INFO("seed " << seed << "\n" << problems_text(b));
    REQUIRE(b.buildable());
    CHECK(slot_names(a) == slot_names(b));
    REQUIRE(frame_note(b) != nullptr);
    CHECK(frame_note(b)->message == note->message);
    // Canonical coordinates of every mesh agree to 1e-6 of the reference's size (1).
    CHECK(largest_gap(a, b) < 1e-6);
  }
}

namespace {

// A bust: a head on a neck on a block wider and deeper than the head, standing on +Y; faces
// labelled by height with the three names given (bottom to top).
Mesh bust(double head_radius, double base_width, const std::vector<std::string>& names, const std::string& name) {
  const double base_top = 0.5, neck_top = 0.9;
  const Eigen::Vector3d head(0, neck_top + 0.8 * head_radius, 0), half(base_width / 2, base_top / 2, 0.5);
  const auto sdf = [&](const Eigen::Vector3d& p) {
    const Eigen::Vector3d q = (p - Eigen::Vector3d(0, base_top / 2, 0)).cwiseAbs() - half;
    const double block = q.cwiseMax(0.0).norm() + std::min(q.maxCoeff(), 0.0);
    const double neck = std::max(Eigen::Vector2d(p.x(), p.z()).norm() - 0.2, std::abs(p.y() - 0.7) - 0.35);
    return std::min({block, neck, (p - head).norm() - head_radius});
  };
  IsosurfaceOptions iso;
  iso.cell_size = 0.06;
  Mesh m = *isosurface(sdf, Eigen::Vector3d(-base_width, -0.3, -1), Eigen::Vector3d(base_width, 3, 1), iso);
  m.name = name;
  m.label_names = names;
  m.labels.resize(m.F.rows());
  for (Eigen::Index f = 0; f < m.F.rows(); ++f) {
    const double y = (m.V(m.F(f, 0), 1) + m.V(m.F(f, 1), 1) + m.V(m.F(f, 2), 1)) / 3;
    m.labels(f) = y < base_top ? 0 : y < neck_top ? 1 : 2;
  }
  return m;
}

std::vector<Mesh> busts(const std::vector<std::string>& names) {
  return {bust(0.55, 1.8, names, "bust_a"), bust(0.6, 2.0, names, "bust_b"), bust(0.5, 1.7, names, "bust_c")};
}

// The angle between the generator's +Y and the canonical up (+Y) of mesh m, in degrees.
double up_error(const Collection& c, int m) {
  const Eigen::Matrix3d L = c.transforms[m].topLeftCorner<3, 3>();
  const Eigen::Vector3d up = (L / std::cbrt(L.determinant())) * Eigen::Vector3d::UnitY();
  return std::acos(std::clamp(up.y(), -1.0, 1.0)) * 180 / M_PI;
}

}  // namespace

TEST_CASE("busts whose labels no hint knows stand on their base, however they are turned; hints that disagree lose") {
  const std::vector<Mesh> plain = busts({"xplinth", "xstalk", "xknob"});
  const Collection a = *build_collection(plain, {});
  INFO(problems_text(a));
  REQUIRE(a.buildable());
  REQUIRE(frame_note(a) != nullptr);
  CHECK(frame_note(a)->message.find("up from the side the reference rests on") != std::string::npos);
  for (int m = 0; m < 3; ++m) CHECK(up_error(a, m) < 2.0);
  std::vector<Mesh> turned = plain;
  turn(turned, 5);
  const Collection b = *build_collection(turned, {});
  REQUIRE(b.buildable());
  CHECK(largest_gap(a, b) < 1e-6);

  // "hair" is a hint for up; here it names the base, which the busts clearly stand on.
  const Collection c = *build_collection(busts({"hair", "neck", "knob"}), {});
  INFO(problems_text(c));
  REQUIRE(c.buildable());
  CHECK(mentions(c, Severity::Warning, {"label hints point up", "bust_a clearly rests on", "\"up\""}));
  for (int m = 0; m < 3; ++m) CHECK(up_error(c, m) < 2.0);
}

TEST_CASE("the manifest's up and front fix the frame, in the reference mesh's own coordinates") {
  std::vector<Mesh> turned = creatures();
  const std::vector<Eigen::Matrix3d> R = turn(turned, 11);
  const int ref = 0;  // the first creature has every label, so it is the reference
  CollectionOptions given;
  given.frame.up = R[ref] * Eigen::Vector3d::UnitY();
  given.frame.front = R[ref] * Eigen::Vector3d(0, 0.3, 1);  // not perpendicular to up: made so
  const Collection b = *build_collection(turned, given);
  INFO(problems_text(b));
  REQUIRE(b.buildable());
  REQUIRE(b.info[ref].reference);
  REQUIRE(frame_note(b) != nullptr);
  CHECK(frame_note(b)->message.find("up from manifest, front from manifest") != std::string::npos);
  // The generator draws in the canonical frame, so the turn is exactly undone: rotation part identity.
  const Eigen::Matrix3d L = b.transforms[ref].topLeftCorner<3, 3>();
  const Eigen::Matrix3d back = L / std::cbrt(L.determinant()) * R[ref];
  CHECK((back - Eigen::Matrix3d::Identity()).norm() < 1e-9);
  CHECK(slot_names(b) == slot_names(*build_collection(creatures(), {})));

  SUBCASE("parsed from JSON: an axis or a vector; bad values named") {
    const Expected<Manifest> m = parse_manifest(R"({"meshes": ["a.off"], "up": "-z", "front": [1, 0, 0.5]})", "m.json");
    REQUIRE(m.has_value());
    CHECK(*m->options.frame.up == Eigen::Vector3d(0, 0, -1));
    CHECK(*m->options.frame.front == Eigen::Vector3d(1, 0, 0.5));
    const Expected<Manifest> back_again = parse_manifest(manifest_json(*m), "back.json");
    REQUIRE(back_again.has_value());
    CHECK(*back_again->options.frame.up == Eigen::Vector3d(0, 0, -1));
    CHECK(*back_again->options.frame.front == Eigen::Vector3d(1, 0, 0.5));
    for (const auto& [text, words] : std::vector<std::pair<std::string, std::string>>{
             {R"("up": "W")", "\"up\" must be an axis"},
             {R"("up": [0, 0, 0])", "\"up\" must not be the zero vector"},
             {R"("front": [1, "x", 0])", "\"front\" must be an axis"},
             {R"("up": "+Y", "front": [0, -2, 0])", "must not be parallel"}}) {
      const Expected<Manifest> bad = parse_manifest(R"({"meshes": ["a.off"], )" + text + "}", "bad.json");
      REQUIRE(!bad.has_value());
      CHECK(bad.error().message.find("bad.json") != std::string::npos);
      CHECK(bad.error().message.find(words) != std::string::npos);
    }
  }
  SUBCASE("with given transforms the input's frame is kept, so up and front are an error") {
    CollectionOptions fixed = given;
    fixed.transforms.assign(turned.size(), Eigen::Matrix4d::Identity());
    const Collection c = *build_collection(turned, fixed);
    CHECK(!c.buildable());
    CHECK(mentions(c, Severity::Error, {"\"up\" and \"front\"", "given mesh transforms"}));
  }
}

TEST_CASE("FourLeg: ten slots with left/right and front/back legs, a neck and a tail some animals lack, a tree of nine borders" * doctest::test_suite("data")) {
  if (!have_shared_data()) return;
  const std::vector<Mesh> input = read_category("FourLeg", ids(381, 393));
  const Collection c = *build_collection(input, {});
  INFO(problems_text(c));
  CHECK(c.buildable());
  const std::vector<std::string> expected = {"earhorn.left", "earhorn.right", "head", "leg.back_left", "leg.back_right",
                                             "leg.front_left", "leg.front_right", "neck", "tail", "torso"};
  CHECK(slot_names(c) == expected);
  CHECK(c.borders.size() == 9);
  // Ears and legs in every animal, the neck in 10, the tail in 9 (the labels' own counts).
  for (const auto& b : c.borders)
    CHECK(b.num_loops() == (b.name.find("neck") != std::string::npos ? 10 : b.name.find("tail") != std::string::npos ? 9 : 13));
  CHECK(c.graph.is_tree());
  CHECK(c.slots[c.slot_index("tail")].optional);
  check_loops(c);
  // The policy's decisions are reported: neck and tail kept, 381's extra earhorn patches merged;
  // the three animals without a neck give no head and no torso (their head sits on the torso).
  CHECK(mentions(c, Severity::Note, {"'tail'", "kept"}));
  CHECK(mentions(c, Severity::Note, {"'neck'", "kept"}));
  CHECK(mentions(c, Severity::Warning, {"head|torso", "383.off", "no head and no torso"}));
  CHECK(mentions(c, Severity::Note, {"'earhorn'", "381.off has 4"}));

  SUBCASE("alignment makes head, tail and leg directions agree across all 13 animals") {
    // Directions from the original labels (independent of the slot machinery), mapped by each
    // mesh's transform; compared with the reference animal's.
    std::vector<Eigen::Vector3d> head_dir, leg_dir, up_dir, tail_dir;
    for (size_t m = 0; m < input.size(); ++m) {
      const Mesh& in = input[m];
      const Eigen::MatrixXd& V = c.meshes[m].V;  // aligned, same faces as the input
      bool ok_t = false, ok_h = false, ok_l = false, ok_tail = false;
      const Eigen::Vector3d torso = centroid_of(V, in.F, in.labels, label_id(in, "torso"), ok_t);
      const Eigen::Vector3d head = centroid_of(V, in.F, in.labels, label_id(in, "head"), ok_h);
      const Eigen::Vector3d legs = centroid_of(V, in.F, in.labels, label_id(in, "leg"), ok_l);
      REQUIRE((ok_t && ok_h && ok_l));
      head_dir.push_back(head - torso);
      leg_dir.push_back(legs - torso);
      // Up: away from the legs, made perpendicular to the head direction.
      const Eigen::Vector3d h = (head - torso).normalized();
      const Eigen::Vector3d up = torso - legs;
      up_dir.push_back(up - up.dot(h) * h);
      const int tail = label_id(in, "tail");
      if (tail >= 0) {
        const Eigen::Vector3d t = centroid_of(V, in.F, in.labels, tail, ok_tail);
        if (ok_tail) tail_dir.push_back(t - torso);
      }
      CHECK(c.transforms[m].topLeftCorner<3, 3>().determinant() > 0);  // never a reflection
      CHECK(c.info[m].residual < 0.15);
    }
    for (size_t m = 0; m < input.size(); ++m) {
      CAPTURE(input[m].name);
      CHECK(angle_degrees(head_dir[m], head_dir[0]) < 30.0);
      CHECK(angle_degrees(up_dir[m], up_dir[0]) < 30.0);  // with the head: left/right agree too
      // The canonical frame: head toward +Z (front), legs toward -Y (down). Since the neck and
      // tail are kept, the reference is an animal with every label (384), whose frame puts three
      // raised heads 60-69° above +Z (within 45° while the first animal was the reference): the
      // frame's independence from the reference is #32's open item 6.
      CHECK(head_dir[m].normalized()(2) > 0.3);
      CHECK(leg_dir[m].normalized()(1) < -0.5);
    }
    REQUIRE(tail_dir.size() == 9);
    for (const auto& t : tail_dir) CHECK(t(2) < 0);  // tails sit behind the torso
  }
}

TEST_CASE("Ant: six legs named front/middle/back per side, eleven slots, ten borders in all 10 insects" * doctest::test_suite("data")) {
  if (!have_shared_data()) return;
  const Collection c = *build_collection(read_category("Ant", ids(81, 90)), {});
  INFO(problems_text(c));
  CHECK(c.buildable());
  const std::vector<std::string> expected = {"antenna.left", "antenna.right", "back", "head", "leg.back_left",
                                             "leg.back_right", "leg.front_left", "leg.front_right", "leg.middle_left",
                                             "leg.middle_right", "torso"};
  CHECK(slot_names(c) == expected);
  CHECK(c.borders.size() == 10);
  for (const auto& b : c.borders) CHECK(b.num_loops() == 10);
  CHECK(c.graph.is_tree());
  check_loops(c);
  // Real ants walk: single legs may cross below the body, but per mesh the left legs lie left of
  // the right legs, and each side's legs are ordered front to back along +Z.
  for (size_t m = 0; m < c.meshes.size(); ++m) {
    CAPTURE(c.meshes[m].name);
    auto centroid = [&](const std::string& slot) {
      bool found = false;
      const Eigen::Vector3d g = centroid_of(c.meshes[m].V, c.meshes[m].F, c.face_slot[m], c.slot_index(slot), found);
      REQUIRE(found);
      return g;
    };
    double x_left = 0, x_right = 0;
    for (const char* side : {"left", "right"}) {
      const Eigen::Vector3d a = centroid(std::string("leg.front_") + side);
      const Eigen::Vector3d b = centroid(std::string("leg.middle_") + side);
      const Eigen::Vector3d d = centroid(std::string("leg.back_") + side);
      (std::string(side) == "left" ? x_left : x_right) = (a(0) + b(0) + d(0)) / 3;
      CHECK(a(2) > b(2));
      CHECK(b(2) > d(2));
    }
    CHECK(x_left > x_right + 0.05);  // the collection is about 1 across
  }
}

TEST_CASE("Human: fused upper legs leave that mesh out of the upperleg slots; crossed legs keep consistent names" * doctest::test_suite("data")) {
  if (!have_shared_data()) return;
  const Collection c = *build_collection(read_category("Human", ids(1, 10)), {});
  INFO(problems_text(c));
  CHECK(c.buildable());
  CHECK(c.slots.size() == 14);
  CHECK(mentions(c, Severity::Warning, {"'upperleg'", "5.off has 1", "left out"}));
  CHECK(c.slots[c.slot_index("upperleg.left")].meshes.size() == 9);
  // Feet follow their lower legs even in the striding figures (8, 9): never a crossed border.
  CHECK(c.border_index("foot.left|lowerleg.right") < 0);
  CHECK(c.border_index("foot.right|lowerleg.left") < 0);
  CHECK(c.borders[c.border_index("foot.left|lowerleg.left")].num_loops() == 10);
  // 6.off's right upper arm touches the head, which no other figure's does: 6.off gives neither
  // (the rest of it stays), and the slot graph stays a tree.
  CHECK(c.graph.is_tree());
  CHECK(mentions(c, Severity::Warning, {"6.off", "open arc"}));
  CHECK(mentions(c, Severity::Warning, {"exists only in 6.off", "no head and no upperarm.right"}));
  check_loops(c);
}

TEST_CASE("Chair and Bust: surplus arm patches and three-way junctions are resolved the way a user would, and said" * doctest::test_suite("data")) {
  if (!have_shared_data()) return;
  const Collection chair = *build_collection(read_category("Chair", ids(101, 110)), {});
  INFO(problems_text(chair));
  CHECK(chair.buildable());
  CHECK(chair.slot_index("leg.front_left") >= 0);
  CHECK(chair.slot_index("arm.left") >= 0);
  // Chairs whose arms come in four patches bridging seat and back are left out of the arm slots.
  CHECK(mentions(chair, Severity::Warning, {"'arm'", "102.off has 4", "left out"}));
  CHECK(chair.slots[chair.slot_index("arm.left")].meshes.size() == 5);
  // An arm touching back and seat: a cycle, kept for cyclic connectivity.
  CHECK(!chair.graph.cycles.empty());
  check_loops(chair);

  const Collection bust = *build_collection(read_category("Bust", {"301", "302", "304", "308", "310"}), {});
  INFO(problems_text(bust));
  CHECK(bust.buildable());
  // face, hair and neck meet along arcs: one merge (hair into face) leaves loops everywhere.
  CHECK(mentions(bust, Severity::Warning, {"no closed loop in any mesh", "'hair' was merged into 'face'"}));
  CHECK(bust.graph.is_tree());
  // Loops in all but one bust, whose face meets its neck or nose along an arc a third part ends.
  CHECK(bust.borders[bust.border_index("face|neck")].num_loops() >= 4);
  CHECK(bust.borders[bust.border_index("face|nose")].num_loops() >= 4);
  CHECK(bust.slot_index("mouth") >= 0);  // 301 lacks a mouth; the other four keep theirs
}

TEST_CASE("tiny spurious patches are absorbed into the surrounding label and reported") {
  std::vector<Mesh> meshes = creatures();
  Mesh& m = meshes[0];
  // Three torso faces around one vertex relabelled "head": an island far from the head.
  const int torso = 0, head = 1;
  const Topology t = build_topology(m);
  int v = -1;
  for (int f = 0; f < m.num_faces() && v < 0; ++f)
    if (m.labels(f) == torso) {
      bool all = true;
      const int cand = m.F(f, 0);
      for (int i = t.vf_start[cand]; i < t.vf_start[cand + 1]; ++i) all = all && m.labels(t.vf[i]) == torso;
      if (all && m.V(cand, 1) < m.V.col(1).mean()) v = cand;
    }
  REQUIRE(v >= 0);
  std::vector<int> changed;
  for (int i = t.vf_start[v]; i < t.vf_start[v] + 3; ++i) {
    m.labels(t.vf[i]) = head;
    changed.push_back(t.vf[i]);
  }
  const Collection c = *build_collection(meshes, {});
  CHECK(c.buildable());
  CHECK(mentions(c, Severity::Note, {"creature_00", "tiny patches absorbed", "head (3 faces"}));
  for (int f : changed) CHECK(c.meshes[0].labels(f) == label_id(c.meshes[0], "torso"));
  CHECK(c.slots.size() == 10);
}

TEST_CASE("a head painted across its neck onto the torso at one vertex is repaired there, reported with kind, mesh and vertex") {
  std::vector<Mesh> meshes = creatures();
  Mesh& m = meshes[3];
  const int neck = label_id(m, "neck"), head = label_id(m, "head"), torso = label_id(m, "torso");
  const Eigen::VectorXi before = m.labels;
  const int v = pinch_across(m, "head", "neck", "torso");
  REQUIRE(v >= 0);
  // The generator made a pinch: around v the neck shows in two separate sectors, head and torso
  // both touch v, and no head face shares an edge with a torso face.
  const Topology t = build_topology(m);
  bool head_at_v = false, torso_at_v = false;
  for (int i = t.vf_start[v]; i < t.vf_start[v + 1]; ++i) {
    head_at_v = head_at_v || m.labels(t.vf[i]) == head;
    torso_at_v = torso_at_v || m.labels(t.vf[i]) == torso;
  }
  CHECK(head_at_v);
  CHECK(torso_at_v);
  for (int f = 0; f < m.num_faces(); ++f)
    for (int k = 0; k < 3; ++k) {
      const int g = t.opposite_face(t.FE(f, k), f);
      if (g >= 0 && m.labels(f) == head) CHECK(m.labels(g) != torso);
    }
  int painted = 0;
  for (int f = 0; f < m.num_faces(); ++f) painted += before(f) == neck && m.labels(f) == head;
  CHECK(painted >= 1);
  const Collection c = *build_collection(meshes, {});
  REQUIRE(c.buildable());
  int repairs_at_v = 0;
  for (const Problem& p : c.problems) {
    CHECK_MESSAGE(!p.kind.empty(), "a problem without a kind: " << p.message);
    if (p.kind == "pinch_repaired" && p.vertex == v && p.mesh == m.name) ++repairs_at_v;
  }
  CHECK(repairs_at_v == 1);
  // After the repair the creature still gives every slot, the neck among them.
  for (const Slot& slot : c.slots) CHECK(std::find(slot.meshes.begin(), slot.meshes.end(), 3) != slot.meshes.end());
  CHECK(c.slots.size() == 10);
}

TEST_CASE("a mesh that passes through itself is reported by name with an edge and face, and still builds") {
  std::vector<Mesh> meshes = creatures();
  Mesh& m = meshes[1];
  // The tip of the tail pushed back through the tail: a fold.
  push_tip_through(m, "tail", Eigen::Vector3d::UnitZ(), 0.12, 0.3);
  const auto crossings = edge_face_crossings(m.V, m.F);
  REQUIRE(!crossings.empty());
  const Collection c = *build_collection(meshes, {});
  CHECK(c.info[1].self_crossings == static_cast<int>(crossings.size()));
  CHECK(c.info[0].self_crossings == 0);
  CHECK(mentions(c, Severity::Warning, {"creature_01 passes through itself", std::to_string(crossings.size()) + " edges cross a face",
                                        "through face " + std::to_string(crossings[0].face)}));
  CHECK(c.buildable());
  CHECK(collection_report_json(c)["meshes"][1]["self_crossings"] == crossings.size());
}

TEST_CASE("fused instances: a creature whose front legs are one patch gives its back legs and a torso carrying the front ones") {
  std::vector<Mesh> meshes = creatures();
  Mesh& m = meshes[2];
  const int leg = label_id(m, "leg"), torso = label_id(m, "torso");
  // The hips of its front legs (z > 0): the highest point of each. The torso's underside between
  // them (below the hips, across their band of z) takes label leg: both legs and that strip are
  // one patch.
  Eigen::Vector3d hip[2] = {Eigen::Vector3d::Constant(-1e9), Eigen::Vector3d::Constant(-1e9)};
  for (Eigen::Index f = 0; f < m.F.rows(); ++f)
    if (m.labels(f) == leg)
      for (int k = 0; k < 3; ++k) {
        const Eigen::Vector3d p = m.V.row(m.F(f, k)).transpose();
        if (p.z() > 0 && p.y() > hip[p.x() > 0 ? 1 : 0].y()) hip[p.x() > 0 ? 1 : 0] = p;
      }
  REQUIRE(hip[0].y() > -1e9);
  REQUIRE(hip[1].y() > -1e9);
  const double band = 0.5 * (hip[1] - hip[0]).norm();
  int painted = 0;
  for (Eigen::Index f = 0; f < m.F.rows(); ++f) {
    if (m.labels(f) != torso) continue;
    const Eigen::Vector3d g = (m.V.row(m.F(f, 0)) + m.V.row(m.F(f, 1)) + m.V.row(m.F(f, 2))).transpose() / 3;
    if (g.y() < std::max(hip[0].y(), hip[1].y()) && std::abs(g.z() - 0.5 * (hip[0].z() + hip[1].z())) < 0.5 * band &&
        g.x() > hip[0].x() && g.x() < hip[1].x())
      m.labels(f) = leg, ++painted;
  }
  REQUIRE(painted > 0);
  const Collection c = *build_collection(meshes, {});
  INFO(problems_text(c));
  REQUIRE(c.buildable());
  CHECK(mentions(c, Severity::Warning, {"label 'leg' usually forms 4 patches", "creature_02 has 3", "joined its neighbour",
                                        "gives no leg.front_", "leg.front_left", "leg.front_right"}));
  CHECK(mentions(c, Severity::Note, {"fewer patches of a label than most", "they give the instances they have"}));
  // The fused patch (both front legs and the strip) joined the torso; the back legs are matched.
  for (const Slot& slot : c.slots) {
    const bool gives = std::binary_search(slot.meshes.begin(), slot.meshes.end(), 2);
    const bool front = slot.name == "leg.front_left" || slot.name == "leg.front_right";
    CHECK_MESSAGE(gives == !front, slot.name);
    CHECK_MESSAGE(slot.optional == front, slot.name);
  }
  // The kit it predicts assembles: the others give all 10 parts, creature 2 all but its front legs
  // (a pick with its torso leaves the front leg slots empty: the torso carries its own).
  const KitPrediction p = predict_kit(c);
  CHECK(p.kit.components.size() == 5 * 10 + 8);
  CHECK(kit_invariant_problem(p.kit).empty());
  // Without keep_matched_instances the creature is left out of every leg slot and so of its torso,
  // which has no loop on the borders to the leg slots every pick fills: 3 components fewer.
  CollectionOptions leave_out;
  leave_out.keep_matched_instances = false;
  const Collection without = *build_collection(meshes, leave_out);
  REQUIRE(without.buildable());
  CHECK(mentions(without, Severity::Warning, {"creature_02 has 3", "fused", "left out of the 'leg' slots"}));
  const KitPrediction q = predict_kit(without);
  CHECK(q.kit.components.size() == 5 * 10 + 5);
  bool torso_said = false;
  for (const std::string& why : q.left_out) torso_said |= why.rfind("creature_02/torso: no loop on border", 0) == 0;
  CHECK(torso_said);
  CHECK(p.combinations > q.combinations);
}

TEST_CASE("an absent instance: a creature drawn with three legs gives them, and that leg's slot is optional") {
  std::vector<Mesh> meshes = creatures();
  Mesh& m = meshes[4];
  const int leg = label_id(m, "leg"), torso = label_id(m, "torso");
  // Its leg patch nearest +x +z (one of the four) is painted torso.
  const Topology t = build_topology(m);
  Eigen::VectorXi patch;
  const std::vector<int> patch_label = region_patches(t, m.labels, patch);
  int chosen = -1;
  double best = -1e9;
  for (int f = 0; f < m.num_faces(); ++f)
    if (m.labels(f) == leg) {
      const double score = m.V(m.F(f, 0), 0) + m.V(m.F(f, 0), 2);
      if (score > best) best = score, chosen = patch(f);
    }
  REQUIRE(chosen >= 0);
  for (int f = 0; f < m.num_faces(); ++f)
    if (patch(f) == chosen) m.labels(f) = torso;
  const Collection c = *build_collection(meshes, {});
  INFO(problems_text(c));
  REQUIRE(c.buildable());
  int absent = 0;
  for (const Slot& slot : c.slots) {
    const bool gives = std::binary_search(slot.meshes.begin(), slot.meshes.end(), 4);
    if (!gives) {
      ++absent;
      CHECK(slot.label == "leg");
      CHECK(slot.optional);
    }
  }
  CHECK(absent == 1);
  const KitPrediction p = predict_kit(c);
  CHECK(p.kit.components.size() == 5 * 10 + 9);
  CHECK(kit_invariant_problem(p.kit).empty());
}

TEST_CASE("bad collections give clear errors naming the file, mesh, label or border") {
  const std::string dir = output_dir() + "/collection_bad";
  write_example(dir, false);
  auto load_manifest = [&](const std::string& name, const std::string& json) {
    REQUIRE(write_file(dir + "/" + name, json).has_value());
    return *load_collection(dir + "/" + name);
  };
  SUBCASE("a missing mesh file") {
    const Collection c = load_manifest("missing.json", R"({"meshes": ["creature_00.off", "nope.off"]})");
    CHECK(!c.buildable());
    CHECK(mentions(c, Severity::Error, {"nope.off"}));
  }
  SUBCASE("a label file that belongs to another mesh") {
    const Collection c = load_manifest("wrong_labels.json", R"({"meshes": [
      {"mesh": "creature_00.off", "labels": "creature_00_labels.txt"},
      {"mesh": "creature_01.off", "labels": "creature_02_labels.txt"}]})");
    CHECK(!c.buildable());
    CHECK(mentions(c, Severity::Error, {"creature_02_labels.txt"}));
  }
  SUBCASE("a merge naming an unknown label") {
    const Collection c = load_manifest("merge.json", R"({"meshes": ["creature_00.off", "creature_01.off"],
      "merge": {"wing": "torso"}})");
    CHECK(!c.buildable());
    CHECK(mentions(c, Severity::Error, {"unknown label 'wing'", "torso"}));
  }
  SUBCASE("an unknown manifest key") {
    const Collection c = load_manifest("key.json", R"({"meshes": ["creature_00.off"], "colour": "red"})");
    CHECK(!c.buildable());
    CHECK(mentions(c, Severity::Error, {"key.json", "unknown key \"colour\""}));
    const Expected<Manifest> nested = parse_manifest(R"({"meshes": [{"mesh": "a.off", "wieght": 1}]})", "m.json");
    REQUIRE(!nested.has_value());
    CHECK(nested.error().message.find("\"wieght\" in meshes[0]") != std::string::npos);
    CHECK(!parse_manifest("{not json", "m.json").has_value());
    const Expected<Manifest> kept = parse_manifest(R"({"meshes": ["a.off"], "options": {"keep_matched_instances": false}})", "m.json");
    REQUIRE(kept.has_value());
    CHECK(kept->options.keep_matched_instances == std::optional<bool>(false));
    const Expected<Manifest> word = parse_manifest(R"({"meshes": ["a.off"], "options": {"keep_matched_instances": "yes"}})", "m.json");
    REQUIRE(!word.has_value());
    CHECK(word.error().message.find("options.keep_matched_instances must be true or false") != std::string::npos);
  }
  SUBCASE("a border that forms two loops") {
    const Collection c = *build_collection({banded_torus(32, 12)}, {});
    CHECK(!c.buildable());
    CHECK(mentions(c, Severity::Error, {"border band|tube of torus.off", "2 separate loops", "vertex"}));
    REQUIRE(c.borders.size() == 1);
    CHECK(c.borders[0].num_loops() == 0);
  }
  SUBCASE("a mesh with nothing in common with the others") {
    std::vector<Mesh> meshes = {creatures()[0], creatures()[1], banded_torus(32, 12)};
    const Collection c = *build_collection(meshes, {});
    CHECK(!c.buildable());
    CHECK(mentions(c, Severity::Error, {"torus.off has no label in common", "band"}));
  }
  SUBCASE("a folder with a mesh but no labels") {
    const std::string lonely = output_dir() + "/collection_nolabels";
    ::mkdir(lonely.c_str(), 0755);
    REQUIRE(write_off(lonely + "/blob.off", creatures()[0]).has_value());
    const Collection c = *load_collection(lonely);
    CHECK(!c.buildable());
    CHECK(mentions(c, Severity::Error, {"blob.off", "blob_labels.txt"}));
  }
}

TEST_CASE("a folder and its manifest load the same collection; manifests round-trip") {
  const std::string plain = output_dir() + "/collection_folder", with = output_dir() + "/collection_manifest";
  write_example(plain, false);
  write_example(with, true);
  const Collection a = *load_collection(plain), b = *load_collection(with);
  INFO(problems_text(a));
  CHECK(a.buildable());
  CHECK(b.buildable());
  CHECK(slot_names(a) == slot_names(b));
  CHECK(a.meshes.size() == 6);
  CHECK(a.info[0].source == plain + "/creature_00.off");
  const nlohmann::json report = collection_report_json(a);
  for (const char* key : {"meshes", "slots", "borders", "problems"}) CHECK(report.contains(key));
  CHECK(report["borders"][0]["meshes"].size() == 6);

  Manifest m;
  m.options.name = "zoo";
  Eigen::Matrix4d T = Eigen::Matrix4d::Identity();
  T(0, 3) = 2.5;
  m.meshes.push_back({"a.off", "a_labels.txt", 0.5, T, {}, {}});
  m.meshes.push_back({"b.obj", "", 1.0, std::nullopt, {}, {}});
  m.options.label_merges = {{"neck", "torso"}};
  m.options.optional_slots = {"tail"};
  const Expected<Manifest> back = parse_manifest(manifest_json(m), "round.json");
  REQUIRE(back.has_value());
  CHECK(back->options.name == "zoo");
  REQUIRE(back->meshes.size() == 2);
  CHECK(back->meshes[0].weight == 0.5);
  REQUIRE(back->meshes[0].transform.has_value());
  CHECK(*back->meshes[0].transform == T);
  CHECK(back->meshes[1].labels.empty());
  CHECK(back->options.label_merges == m.options.label_merges);
  CHECK(back->options.optional_slots == m.options.optional_slots);
}

TEST_CASE("mesh ids are unique: a repeated file name takes its folder, then an index") {
  auto named = [](std::vector<std::string> names) {
    std::vector<Mesh> meshes(names.size());
    for (size_t i = 0; i < names.size(); ++i) meshes[i].name = names[i];
    return mesh_ids(meshes);
  };
  CHECK(named({"381.off", "382.obj"}) == std::vector<std::string>{"381", "382"});
  CHECK(named({"a/m.off", "b/m.off", "c.off"}) == std::vector<std::string>{"a_m", "b_m", "c"});
  CHECK(named({"m.off", "m.obj"}) == std::vector<std::string>{"m", "m-2"});
  CHECK(named({"m.off", "m.off", "m.off"}) == std::vector<std::string>{"m", "m-2", "m-3"});
  CHECK(named({"M.off", "m.off"}) == std::vector<std::string>{"M", "m-2"});  // one file on some file systems
  CHECK(named({".off", "x.y.off"}) == std::vector<std::string>{".off", "x.y"});

  // Loaded from a manifest naming a/m.off and b/m.off: two meshes, told apart in messages and ids.
  const std::string dir = output_dir() + "/collection_same_names";
  std::system(("rm -rf '" + dir + "' && mkdir -p '" + dir + "/a' '" + dir + "/b'").c_str());
  Manifest manifest;
  for (int k = 0; k < 2; ++k) {
    const Mesh& m = creatures()[static_cast<size_t>(k)];
    const std::string folder = k == 0 ? "a" : "b";
    REQUIRE(write_mesh(dir + "/" + folder + "/m.off", m).has_value());
    REQUIRE(write_labels(dir + "/" + folder + "/m_labels.txt", m).has_value());
    manifest.meshes.push_back({folder + "/m.off", "", 1.0, std::nullopt, {}, {}});
  }
  REQUIRE(write_file(dir + "/collection.json", manifest_json(manifest)).has_value());
  const Collection c = *load_collection(dir);
  INFO(problems_text(c));
  CHECK(c.buildable());
  REQUIRE(c.meshes.size() == 2);
  CHECK(c.meshes[0].name == "a/m.off");
  CHECK(c.mesh_id(0) == "a_m");
  CHECK(c.mesh_id(1) == "b_m");
  CHECK(problems_text(c).find("a/m.off is mesh a_m in the kit: another mesh has the same file name") != std::string::npos);
}

TEST_CASE("a manifest transform replaces the fit, and an explicit merge and slot list are honoured") {
  std::vector<Mesh> meshes(creatures().begin(), creatures().begin() + 3);
  CollectionOptions o;
  o.label_merges = {{"neck", "torso"}};
  o.transforms.assign(3, std::nullopt);
  Eigen::Matrix4d T = Eigen::Matrix4d::Identity();
  T.topLeftCorner<3, 3>() *= 2.0;
  o.transforms[0] = T;
  o.slots = {"torso", "head", "tail", "leg.front_left", "leg.front_right", "leg.back_left", "leg.back_right",
             "ear.left", "ear.right"};
  const Collection c = *build_collection(meshes, o);
  INFO(problems_text(c));
  CHECK(c.buildable());
  CHECK(slot_names(c) == o.slots);
  CHECK(c.info[0].transform_given);
  CHECK(c.transforms[0] == T);
  CHECK(c.meshes[0].V.isApprox(2.0 * meshes[0].V));
  // The fitted meshes land in the given frame: their torsos sit where mesh 0's does.
  bool f0, f1;
  const Eigen::Vector3d t0 = centroid_of(c.meshes[0].V, c.meshes[0].F, c.face_slot[0], c.slot_index("torso"), f0);
  const Eigen::Vector3d t1 = centroid_of(c.meshes[1].V, c.meshes[1].F, c.face_slot[1], c.slot_index("torso"), f1);
  CHECK((t0 - t1).norm() < 0.2 * bounding_box_diagonal(c.meshes[0].V));
  o.slots.pop_back();
  const Collection bad = *build_collection(meshes, o);
  CHECK(mentions(bad, Severity::Error, {"leaves out", "ear.right"}));
}

namespace {

// A closed UV sphere: a pole, rings - 1 rings of `segments` vertices, the other pole; face row r
// (0 at the first pole, rings - 1 at the other) carries row_labels[r]. Vertex ring k touches
// face rows k - 1 and k only, which gives the region rules an answer independent of the code.
Mesh banded_sphere(const std::string& name, int segments, double radius, const std::vector<std::string>& row_labels) {
  const int rings = static_cast<int>(row_labels.size());
  Mesh s;
  s.name = name;
  s.V.resize(2 + (rings - 1) * segments, 3);
  s.V.row(0) << 0, radius, 0;
  for (int k = 1; k < rings; ++k)
    for (int j = 0; j < segments; ++j) {
      const double theta = M_PI * k / rings, phi = 2 * M_PI * j / segments;
      s.V.row(1 + (k - 1) * segments + j) << radius * std::sin(theta) * std::cos(phi), radius * std::cos(theta),
          -radius * std::sin(theta) * std::sin(phi);
    }
  const int last = static_cast<int>(s.V.rows()) - 1;
  s.V.row(last) << 0, -radius, 0;
  s.label_names.clear();
  for (const auto& l : row_labels)
    if (std::find(s.label_names.begin(), s.label_names.end(), l) == s.label_names.end()) s.label_names.push_back(l);
  auto label_of_row = [&](int r) {
    return static_cast<int>(std::find(s.label_names.begin(), s.label_names.end(), row_labels[r]) - s.label_names.begin());
  };
  auto ring = [&](int k, int j) { return 1 + (k - 1) * segments + (j % segments); };
  std::vector<Eigen::Vector3i> faces;
  std::vector<int> labels;
  for (int j = 0; j < segments; ++j) {
    faces.emplace_back(0, ring(1, j), ring(1, j + 1));
    labels.push_back(label_of_row(0));
  }
  for (int k = 1; k + 1 < rings; ++k)
    for (int j = 0; j < segments; ++j) {
      faces.emplace_back(ring(k, j), ring(k + 1, j), ring(k + 1, j + 1));
      faces.emplace_back(ring(k, j), ring(k + 1, j + 1), ring(k, j + 1));
      labels.push_back(label_of_row(k));
      labels.push_back(label_of_row(k));
    }
  for (int j = 0; j < segments; ++j) {
    faces.emplace_back(last, ring(rings - 1, j + 1), ring(rings - 1, j));
    labels.push_back(label_of_row(rings - 1));
  }
  s.F.resize(static_cast<Eigen::Index>(faces.size()), 3);
  s.labels.resize(static_cast<Eigen::Index>(faces.size()));
  for (size_t f = 0; f < faces.size(); ++f) {
    s.F.row(static_cast<Eigen::Index>(f)) = faces[f].transpose();
    s.labels(static_cast<Eigen::Index>(f)) = labels[f];
  }
  return s;
}

// Which ring (0 = first pole, rings = other pole) vertex v of banded_sphere lies on.
int sphere_ring(int v, int segments, int rings) {
  return v == 0 ? 0 : std::min(1 + (v - 1) / segments, rings);
}

// The expected weight of a vertex on ring k: the largest rule among face rows k - 1 and k (1 without a rule).
double expected_ring_weight(int k, const std::vector<std::string>& row_labels, const std::map<std::string, double>& rules) {
  double w = -1;
  for (int r : {k - 1, k}) {
    if (r < 0 || r >= static_cast<int>(row_labels.size())) continue;
    const auto rule = rules.find(row_labels[r]);
    w = std::max(w, rule == rules.end() ? 1.0 : rule->second);
  }
  return w;
}

const std::vector<std::string> kSphereRows = {"cap", "cap", "torso", "torso", "tail", "tail"};

}  // namespace

TEST_CASE("manifest vertex weights: a weight file or region rules per mesh, top-level rules, and they round-trip") {
  const Expected<Manifest> m = parse_manifest(R"({"meshes": [
      "a.off",
      {"mesh": "b.off", "vertex_weights": "b_weights.txt"},
      {"mesh": "c.off", "region_weights": {"head": 2, "tail": 0}}],
    "region_weights": {"head": 20, "ear": 1.5}})", "w.json");
  REQUIRE_MESSAGE(m.has_value(), icomp_test::error_text(m));
  REQUIRE(m->meshes.size() == 3);
  CHECK(m->meshes[0].vertex_weights.empty());
  CHECK(m->meshes[0].region_weights.empty());
  CHECK(m->meshes[1].vertex_weights == "b_weights.txt");
  CHECK(m->meshes[2].region_weights == std::map<std::string, double>{{"head", 2.0}, {"tail", 0.0}});
  CHECK(m->options.region_weights == std::map<std::string, double>{{"head", 20.0}, {"ear", 1.5}});
  const Expected<Manifest> back = parse_manifest(manifest_json(*m), "back.json");
  REQUIRE(back.has_value());
  CHECK(back->meshes[1].vertex_weights == "b_weights.txt");
  CHECK(back->meshes[2].region_weights == m->meshes[2].region_weights);
  CHECK(back->options.region_weights == m->options.region_weights);
}

TEST_CASE("region rules: every vertex takes the largest weight of its faces, 1 without a rule, a mesh's own rules override") {
  SUBCASE("on one mesh, with a vertex in no face") {
    Mesh s = banded_sphere("s.off", 8, 1.0, {"head", "head", "torso", "torso", "tail", "tail"});
    s.V.conservativeResize(s.V.rows() + 1, 3);
    s.V.row(s.V.rows() - 1) << 5, 5, 5;
    const std::map<std::string, double> rules = {{"head", 4.0}, {"tail", 0.25}};
    const Eigen::VectorXd W = region_vertex_weights(s, rules);
    REQUIRE(W.size() == s.num_vertices());
    for (int v = 0; v + 1 < s.num_vertices(); ++v) {
      CAPTURE(v);
      CHECK(W(v) == expected_ring_weight(sphere_ring(v, 8, 6), {"head", "head", "torso", "torso", "tail", "tail"}, rules));
    }
    CHECK(W(s.num_vertices() - 1) == 1.0);
    // The rings by hand: head to the torso's first ring, 1 in the torso, tail from the torso's last ring on.
    CHECK(W(0) == 4.0);                // pole, head only
    CHECK(W(1 + 1 * 8) == 4.0);        // ring 2: head and torso faces
    CHECK(W(1 + 2 * 8) == 1.0);        // ring 3: torso only
    CHECK(W(1 + 3 * 8) == 1.0);        // ring 4: torso and tail
    CHECK(W(s.num_vertices() - 2) == 0.25);  // the other pole, tail only
  }
  SUBCASE("in a collection, on the final labels, top-level rules and a mesh's own") {
    // "cap" becomes "head" by a rename: rules name the final label.
    std::vector<Mesh> meshes = {banded_sphere("a.off", 8, 1.0, kSphereRows), banded_sphere("b.off", 10, 1.2, kSphereRows)};
    CollectionOptions o;
    o.align = false;
    o.label_renames = {{"cap", "head"}};
    o.region_weights = {{"head", 4.0}, {"tail", 0.25}};
    o.mesh_region_weights = {{}, {{"head", 2.0}, {"torso", 3.0}}};
    const Collection c = *build_collection(meshes, o);
    INFO(problems_text(c));
    CHECK(c.buildable());
    REQUIRE(c.vertex_weights.size() == 2);
    const std::vector<std::string> rows = {"head", "head", "torso", "torso", "tail", "tail"};
    const std::vector<std::map<std::string, double>> effective = {{{"head", 4.0}, {"tail", 0.25}},
                                                                  {{"head", 2.0}, {"torso", 3.0}, {"tail", 0.25}}};
    for (int m = 0; m < 2; ++m) {
      CAPTURE(m);
      CHECK(c.info[m].vertex_weights == VertexWeightSource::Rules);
      REQUIRE(c.vertex_weights[m].size() == c.meshes[m].num_vertices());
      const int segments = m == 0 ? 8 : 10;
      for (int v = 0; v < c.meshes[m].num_vertices(); ++v)
        CHECK(c.vertex_weights[m](v) == expected_ring_weight(sphere_ring(v, segments, 6), rows, effective[m]));
    }
    CHECK(c.vertex_weights[1].maxCoeff() == 3.0);
    CHECK(c.vertex_weights[1].minCoeff() == 0.25);
    const nlohmann::json report = collection_report_json(c);
    CHECK(report["meshes"][1]["vertex_weights"]["source"] == "rules");
    CHECK(report["meshes"][1]["vertex_weights"]["min"] == 0.25);
    CHECK(report["meshes"][1]["vertex_weights"]["max"] == 3.0);
  }
  SUBCASE("a label only some meshes have, a weight of 0, and no rules at all") {
    std::vector<Mesh> meshes = {banded_sphere("a.off", 8, 1.0, kSphereRows),
                                banded_sphere("b.off", 8, 1.0, {"cap", "cap", "torso", "torso", "torso", "torso"})};
    CollectionOptions o;
    o.align = false;
    o.optional_slots = {"tail"};
    o.region_weights = {{"tail", 0.0}};
    const Collection c = *build_collection(meshes, o);
    INFO(problems_text(c));
    CHECK(c.buildable());
    CHECK(c.vertex_weights[0].minCoeff() == kMinimumVertexWeight);  // 0 reaches ARAP as the floor
    CHECK(c.vertex_weights[1].minCoeff() == 1.0);
    CHECK(c.info[1].vertex_weights == VertexWeightSource::Rules);
    o.region_weights.clear();
    const Collection plain = *build_collection(meshes, o);
    CHECK(plain.vertex_weights.size() == 2);
    CHECK(plain.vertex_weights[0].size() == 0);
    CHECK(plain.info[0].vertex_weights == VertexWeightSource::None);
    CHECK(collection_report_json(plain)["meshes"][0]["vertex_weights"]["source"] == "none");
  }
}

TEST_CASE("a weight file: one number per vertex, blanks, line ends and # comments") {
  const Expected<Eigen::VectorXd> W = parse_vertex_weights("# painted\n1 2.5\n\n0 # the tip\n1e1\r\n", "w.txt", "m.off", 4);
  REQUIRE_MESSAGE(W.has_value(), icomp_test::error_text(W));
  CHECK(*W == Eigen::Vector4d(1, 2.5, 0, 10));
  const std::string path = output_dir() + "/vertex_weights_read.txt";
  REQUIRE(write_file(path, "3\n4\n").has_value());
  const Expected<Eigen::VectorXd> read = read_vertex_weights(path, "m.off", 2);
  REQUIRE(read.has_value());
  CHECK(*read == Eigen::Vector2d(3, 4));
}

TEST_CASE("bad vertex weights give errors naming the weight file, the mesh, the line or the label") {
  auto error_of = [](const std::string& text, int vertices) {
    const Expected<Eigen::VectorXd> W = parse_vertex_weights(text, "w.txt", "m.off", vertices);
    REQUIRE(!W.has_value());
    return W.error().message;
  };
  auto says = [](const std::string& message, const std::vector<std::string>& words) {
    INFO(message);
    for (const auto& w : words) CHECK(message.find(w) != std::string::npos);
  };
  says(error_of("1 2 3", 4), {"w.txt", "3 vertex weights", "m.off", "4 vertices"});
  says(error_of("1 2 3 4 5", 4), {"w.txt", "5 vertex weights", "m.off", "4 vertices"});
  says(error_of("1\n2\nheavy\n4", 4), {"w.txt:3", "weight of vertex 2 of mesh m.off", "'heavy'"});
  says(error_of("1\n-2\n", 2), {"w.txt:2", "weight of vertex 1 of mesh m.off", "-2", ">= 0"});
  says(error_of("1 nan", 2), {"w.txt:1", "weight of vertex 1", "nan"});
  says(error_of("inf 1", 2), {"w.txt:1", "weight of vertex 0", "inf"});
  says(read_vertex_weights(output_dir() + "/no_such_weights.txt", "m.off", 2).error().message, {"no_such_weights.txt"});

  const Expected<Manifest> both = parse_manifest(R"({"meshes": [
      {"mesh": "a.off", "vertex_weights": "a.txt", "region_weights": {"head": 2}}]})", "m.json");
  REQUIRE(!both.has_value());
  says(both.error().message, {"m.json", "meshes[0] (a.off)", "not both"});
  const Expected<Manifest> negative = parse_manifest(R"({"meshes": [{"mesh": "a.off", "region_weights": {"head": -1}}]})", "m.json");
  REQUIRE(!negative.has_value());
  says(negative.error().message, {"m.json", "a.off", "\"head\"", ">= 0"});
  const Expected<Manifest> not_number = parse_manifest(R"({"meshes": ["a.off"], "region_weights": {"head": "high"}})", "m.json");
  REQUIRE(!not_number.has_value());
  says(not_number.error().message, {"m.json", "\"head\""});
  const Expected<Manifest> typo = parse_manifest(R"({"meshes": [{"mesh": "a.off", "vertex_weight": "a.txt"}]})", "m.json");
  REQUIRE(!typo.has_value());
  says(typo.error().message, {"unknown key \"vertex_weight\""});

  std::vector<Mesh> meshes = {banded_sphere("a.off", 8, 1.0, kSphereRows), banded_sphere("b.off", 8, 1.0, kSphereRows)};
  CollectionOptions o;
  o.align = false;
  SUBCASE("a rule naming a label no mesh has, or a label before its rename") {
    o.region_weights = {{"wing", 2.0}, {"cap", 3.0}};
    const Collection c = *build_collection(meshes, o);
    CHECK(!c.buildable());
    CHECK(mentions(c, Severity::Error, {"region_weights names label 'wing'", "no mesh has", "cap"}));
    o.label_renames = {{"cap", "head"}};
    o.region_weights = {{"cap", 3.0}};
    const Collection renamed = *build_collection(meshes, o);
    CHECK(mentions(renamed, Severity::Error, {"names label 'cap'", "head"}));
  }
  SUBCASE("a mesh's own rule naming a label no mesh has") {
    o.mesh_region_weights = {{}, {{"wing", 2.0}}};
    const Collection c = *build_collection(meshes, o);
    CHECK(!c.buildable());
    CHECK(mentions(c, Severity::Error, {"region_weights of b.off", "'wing'"}));
  }
  SUBCASE("given weights of the wrong count, or with own rules") {
    o.vertex_weights = {Eigen::VectorXd::Ones(3), Eigen::VectorXd::Ones(meshes[1].num_vertices())};
    o.mesh_region_weights = {{}, {{"torso", 2.0}}};
    const Collection c = *build_collection(meshes, o);
    CHECK(!c.buildable());
    CHECK(mentions(c, Severity::Error, {"a.off", "3 vertex weights for " + std::to_string(meshes[0].num_vertices()) + " vertices"}));
    CHECK(mentions(c, Severity::Error, {"b.off", "both per-vertex weights and region_weights"}));
  }
}

TEST_CASE("vertex weights from a manifest survive load_collection: a weight file, rules, and the report says which") {
  const std::string dir = output_dir() + "/collection_vertex_weights";
  ::mkdir(dir.c_str(), 0755);
  const std::vector<Mesh> meshes = {banded_sphere("a", 8, 1.0, kSphereRows), banded_sphere("b", 10, 1.2, kSphereRows),
                                    banded_sphere("c", 12, 0.9, kSphereRows)};
  for (const Mesh& m : meshes) {
    REQUIRE(write_mesh(dir + "/" + m.name + ".off", m).has_value());
    REQUIRE(write_labels(dir + "/" + m.name + "_labels.txt", m).has_value());
  }
  std::string file = "# one weight per vertex of a.off\n";
  for (int v = 0; v < meshes[0].num_vertices(); ++v) file += std::to_string(0.5 * (v % 7)) + (v % 5 == 4 ? "\n" : " ");
  REQUIRE(write_file(dir + "/a_weights.txt", file).has_value());
  REQUIRE(write_file(dir + "/collection.json", R"({"meshes": [
      {"mesh": "a.off", "labels": "a_labels.txt", "vertex_weights": "a_weights.txt"},
      {"mesh": "b.off", "labels": "b_labels.txt", "region_weights": {"torso": 6}},
      {"mesh": "c.off", "labels": "c_labels.txt"}],
    "rename": {"cap": "head"},
    "region_weights": {"head": 20},
    "options": {"align": false}})").has_value());
  const Collection c = *load_collection(dir);
  INFO(problems_text(c));
  CHECK(c.buildable());
  REQUIRE(c.vertex_weights.size() == 3);
  CHECK(c.info[0].vertex_weights == VertexWeightSource::File);  // the file replaces the top-level rule
  REQUIRE(c.vertex_weights[0].size() == meshes[0].num_vertices());
  for (int v = 0; v < meshes[0].num_vertices(); ++v) CHECK(c.vertex_weights[0](v) == std::max(0.5 * (v % 7), kMinimumVertexWeight));
  const std::vector<std::string> rows = {"head", "head", "torso", "torso", "tail", "tail"};
  const std::map<std::string, double> b_rules = {{"head", 20.0}, {"torso", 6.0}}, c_rules = {{"head", 20.0}};
  for (int m : {1, 2}) {
    CAPTURE(m);
    CHECK(c.info[m].vertex_weights == VertexWeightSource::Rules);
    REQUIRE(c.vertex_weights[m].size() == meshes[m].num_vertices());
    for (int v = 0; v < meshes[m].num_vertices(); ++v)
      CHECK(c.vertex_weights[m](v) == expected_ring_weight(sphere_ring(v, m == 1 ? 10 : 12, 6), rows, m == 1 ? b_rules : c_rules));
  }
  const nlohmann::json report = collection_report_json(c);
  CHECK(report["meshes"][0]["vertex_weights"]["source"] == "file");
  CHECK(report["meshes"][0]["vertex_weights"]["min"] == kMinimumVertexWeight);
  CHECK(report["meshes"][0]["vertex_weights"]["max"] == 3.0);
  CHECK(report["meshes"][2]["vertex_weights"]["max"] == 20.0);
  CHECK(collection_report_text(c).find("vertex weights (file)") != std::string::npos);

  SUBCASE("a bad weight file is an error naming the file, its line and the mesh") {
    REQUIRE(write_file(dir + "/bad_weights.txt", "1 1\n1 x\n").has_value());
    REQUIRE(write_file(dir + "/bad.json", R"({"meshes": [{"mesh": "a.off", "labels": "a_labels.txt", "vertex_weights": "bad_weights.txt"},
                                                         {"mesh": "b.off", "labels": "b_labels.txt"}]})").has_value());
    const Collection bad = *load_collection(dir + "/bad.json");
    CHECK(!bad.buildable());
    CHECK(mentions(bad, Severity::Error, {"bad_weights.txt:2", "weight of vertex 3 of mesh a.off", "'x'"}));
  }
}

namespace {
const std::vector<Mesh>& chairs() {
  static const std::vector<Mesh> meshes = [] {
    ExampleOptions eo;
    eo.kind = ExampleKind::Chairs;
    return *example_meshes(eo);
  }();
  return meshes;
}
}  // namespace

TEST_CASE("example chairs are closed genus-2 manifolds: one seat, one back, two arms, four legs") {
  const auto& meshes = chairs();
  REQUIRE(meshes.size() == 6);
  for (const auto& m : meshes) {
    CAPTURE(m.name);
    const Topology t = build_topology(m);
    const ManifoldReport r = check_manifold(m, t);
    CHECK(r.is_closed_manifold());
    CHECK(r.components == 1);
    CHECK(r.genus() == 2);  // each arm, from seat to back, is a handle
    CHECK(signed_volume(m.V, m.F) > 0);
    CHECK(m.num_faces() >= 3000);  // as small as the creatures
    CHECK(m.num_faces() <= 9000);
    CHECK(m.label_names == chair_label_names());
    CHECK(edge_face_crossings(m.V, m.F).empty());
    Eigen::VectorXi patch;
    std::map<std::string, int> count;
    for (int l : region_patches(t, m.labels, patch)) ++count[m.label_names[l]];
    const std::map<std::string, int> expected = {{"seat", 1}, {"back", 1}, {"arm", 2}, {"leg", 4}};
    CHECK(count == expected);
    // Patch borders: four legs and two arms on the seat, two arms and the seat on the back.
    const auto borders = mesh_borders(m, t, patch);
    CHECK(borders.size() == 9);
    for (const auto& b : borders) CHECK(b.is_simple_loop());
  }
  // Deterministic from the seed; the chairs of a family differ, and another seed gives others.
  const Mesh again = *make_chair(random_chair(1, 2), "again");
  CHECK(again.V == meshes[2].V);
  CHECK(again.F == meshes[2].F);
  CHECK(meshes[0].V.rows() != meshes[1].V.rows());
  ExampleOptions other;
  other.kind = ExampleKind::Chairs;
  other.seed = 7;
  other.count = 1;
  CHECK((*example_meshes(other))[0].V.rows() != meshes[0].V.rows());
}

TEST_CASE("example chairs: eight slots, every arm border a closed loop in every mesh, and two cycles through seat and back") {
  const Collection c = *build_collection(chairs(), {});
  INFO(problems_text(c));
  CHECK(c.buildable());
  const std::vector<std::string> expected = {"arm.left", "arm.right", "back", "leg.back_left", "leg.back_right",
                                             "leg.front_left", "leg.front_right", "seat"};
  CHECK(slot_names(c) == expected);
  for (const Slot& s : c.slots) {  // no mesh left out of any slot
    CAPTURE(s.name);
    CHECK_FALSE(s.optional);
    CHECK(s.meshes.size() == chairs().size());
  }
  CHECK(c.borders.size() == 9);
  for (const std::string name : {"arm.left|back", "arm.left|seat", "arm.right|back", "arm.right|seat", "back|seat"})
    CHECK(c.border_index(name) >= 0);
  for (const auto& b : c.borders) {
    CAPTURE(b.name);
    CHECK(b.num_loops() == 6);  // Border::loops non-empty in every mesh: a closed loop, no open arc
    CHECK(b.arc_meshes == 0);
  }
  check_loops(c);
  // 9 borders between 8 slots: two independent cycles, each through the seat and the back, and
  // between them through both arms (the basis may pair them as arm–seat–back and
  // arm–seat–arm–back); no leg is on a cycle, and each cycle is reported.
  CHECK(c.graph.components == 1);
  REQUIRE(c.graph.cycles.size() == 2);
  std::set<std::string> on_cycles;
  for (const auto& cycle : c.graph.cycles) {
    std::set<std::string> names;
    for (int s : cycle) names.insert(c.slots[s].name);
    CHECK(names.count("seat") == 1);
    CHECK(names.count("back") == 1);
    on_cycles.insert(names.begin(), names.end());
  }
  CHECK(on_cycles == std::set<std::string>{"arm.left", "arm.right", "back", "seat"});
  int cycle_warnings = 0;
  for (const Problem& p : c.problems) cycle_warnings += p.kind == "slot_cycle";
  CHECK(cycle_warnings == 2);
  CHECK(predict_kit(c).kit.components.size() == 8 * 6);
  // Built in the canonical frame (+X left, +Z front): names match the generator's coordinates.
  for (size_t m = 0; m < c.meshes.size(); ++m) {
    CAPTURE(m);
    bool found = false;
    const Mesh& input = chairs()[m];
    const Eigen::Vector3d arm = centroid_of(input.V, input.F, c.face_slot[m], c.slot_index("arm.left"), found);
    CHECK((found && arm.x() > 0));
    const Eigen::Vector3d leg = centroid_of(input.V, input.F, c.face_slot[m], c.slot_index("leg.front_right"), found);
    CHECK((found && leg.x() < 0 && leg.z() > 0));
  }
}

TEST_CASE("example files: chairs as the creatures are written, the defects only for creatures") {
  ExampleOptions eo;
  eo.kind = ExampleKind::Chairs;
  eo.count = 2;
  const FileSet files = *example_collection_files(eo);
  std::set<std::string> paths;
  for (const auto& f : files) paths.insert(f.path);
  CHECK(paths == std::set<std::string>{"chair_00.off", "chair_00_labels.txt", "chair_01.off", "chair_01_labels.txt",
                                       "collection.json"});
  for (const auto& f : files)
    if (f.path == "collection.json") CHECK(f.bytes.find("\"chairs\"") != std::string::npos);
  eo.messy = true;
  CHECK_FALSE(example_collection_files(eo).has_value());
  eo.messy = false;
  eo.unknown_names = true;
  CHECK_FALSE(example_collection_files(eo).has_value());
}

namespace {
// Five creatures: two without a tail (its faces are torso), one without a neck (its head sits
// on the torso).
std::vector<Mesh> creatures_missing_parts() {
  ExampleOptions eo;
  eo.count = 5;
  std::vector<Mesh> meshes = *example_creatures(eo);
  relabel_faces(meshes[1], "tail", "torso");
  relabel_faces(meshes[3], "tail", "torso");
  relabel_faces(meshes[2], "neck", "torso");
  return meshes;
}

bool gives(const Collection& c, const std::string& slot, int m) {
  const std::vector<int>& meshes = c.slots[c.slot_index(slot)].meshes;
  return std::find(meshes.begin(), meshes.end(), m) != meshes.end();
}
}  // namespace

TEST_CASE("labels some meshes lack keep their slots when that keeps more: a tail optional, a neck kept, the neckless head left out") {
  const std::vector<Mesh> meshes = creatures_missing_parts();
  const Collection c = *build_collection(meshes, {});
  REQUIRE(c.buildable());
  REQUIRE(c.slot_index("tail") >= 0);
  REQUIRE(c.slot_index("neck") >= 0);
  CHECK(c.slots[c.slot_index("tail")].optional);
  CHECK_FALSE(c.slots[c.slot_index("neck")].optional);  // torso and head join only through it
  CHECK(c.graph.is_tree());
  CHECK(c.border_index("head|torso") < 0);  // the neckless creature's contact is no kit border
  // The neckless creature gives neither head nor torso, but its legs, ears and tail.
  CHECK_FALSE(gives(c, "head", 2));
  CHECK_FALSE(gives(c, "torso", 2));
  CHECK(gives(c, "tail", 2));
  CHECK(gives(c, "leg.front_left", 2));
  CHECK(gives(c, "ear.left", 2));
  // The tailless creatures give their torso (the tail then stays empty with it).
  CHECK(gives(c, "torso", 1));
  CHECK(gives(c, "torso", 3));
  bool minority = false;
  for (const Problem& p : c.problems) minority |= p.kind == "minority_border" && p.message.find(meshes[2].name) != std::string::npos;
  CHECK(minority);
  // Predicted: 10 slots × 5 meshes, less 2 tails, 1 neck, and the neckless head and torso.
  const KitPrediction predicted = predict_kit(c);
  CHECK(predicted.kit.components.size() == 50 - 2 - 1 - 2);
  CHECK(predicted.possible == 50);
  // Independently: every slot but torso and tail multiplies; the tail is empty, or goes with the
  // two torsos that have a tail border.
  std::uint64_t others = 1;
  for (const Slot& s : c.slots)
    if (s.name != "torso" && s.name != "tail") others *= s.meshes.size();
  CHECK(predicted.combinations == others * (4 + 2 * 3));
}

TEST_CASE("the manifest's \"missing\" chooses per label: merge, leave_out, optional; bad values are named") {
  const std::vector<Mesh> meshes = creatures_missing_parts();
  CollectionOptions merge;
  merge.missing_labels["tail"] = MissingLabel::Merge;
  const Collection merged = *build_collection(meshes, merge);
  CHECK(merged.slot_index("tail") < 0);
  bool warned = false;
  for (const Problem& p : merged.problems) warned |= p.kind == "label_merged" && p.severity == Severity::Warning && p.label == "tail";
  CHECK(warned);  // a slot that disappears is a warning
  CollectionOptions leave;
  leave.missing_labels["tail"] = MissingLabel::LeaveOut;
  const Collection left = *build_collection(meshes, leave);
  REQUIRE(left.slot_index("tail") >= 0);
  CHECK_FALSE(gives(left, "torso", 1));
  CHECK_FALSE(gives(left, "torso", 3));
  CHECK(gives(left, "torso", 0));
  auto parsed = parse_manifest(R"({"meshes": ["a.off"], "missing": {"tail": "drop"}})", "collection.json");
  REQUIRE_FALSE(parsed);
  CHECK(parsed.error().message.find("missing.tail") != std::string::npos);
  auto ok = parse_manifest(R"({"meshes": ["a.off"], "missing": {"tail": "leave_out", "neck": "merge"}})", "collection.json");
  REQUIRE(ok);
  CHECK(ok->options.missing_labels.at("tail") == MissingLabel::LeaveOut);
  CHECK(ok->options.missing_labels.at("neck") == MissingLabel::Merge);
  CollectionOptions unknown;
  unknown.missing_labels["wing"] = MissingLabel::Merge;
  const Collection bad = *build_collection(meshes, unknown);
  CHECK_FALSE(bad.buildable());
}

namespace {
// An n×n grid of cells, two triangles each (diagonals alternating, so a vertex can have 4 or 8
// faces around it); face_slot per cell from `slot_of(i, j)`.
struct Grid {
  Eigen::MatrixXi F;
  Topology topology;
  Eigen::VectorXi face_slot;
  int n = 0;
  int vertex(int i, int j) const { return j * (n + 1) + i; }
};
template <class SlotOf>
Grid slotted_grid(int n, SlotOf slot_of) {
  Grid g;
  g.n = n;
  g.F.resize(2 * n * n, 3);
  g.face_slot.resize(2 * n * n);
  int f = 0;
  for (int j = 0; j < n; ++j)
    for (int i = 0; i < n; ++i) {
      const int a = g.vertex(i, j), b = g.vertex(i + 1, j), c = g.vertex(i + 1, j + 1), d = g.vertex(i, j + 1);
      if ((i + j) % 2 == 0) { g.F.row(f++) << a, b, c; g.F.row(f++) << a, c, d; }
      else { g.F.row(f++) << a, b, d; g.F.row(f++) << b, c, d; }
      g.face_slot(f - 2) = g.face_slot(f - 1) = slot_of(i, j);
    }
  g.topology = build_topology(g.F, (n + 1) * (n + 1));
  return g;
}
// Sectors of one slot around v (cyclic runs), counted per slot.
std::map<int, int> sectors_around(const Grid& g, int v) {
  const std::vector<int> fan = pinch_detail::ordered_fan(g.F, g.topology, v);
  std::map<int, int> count;
  for (size_t i = 0; i < fan.size(); ++i)
    if (g.face_slot(fan[i]) != g.face_slot(fan[(i + fan.size() - 1) % fan.size()])) ++count[g.face_slot(fan[i])];
  return count;
}
}  // namespace

TEST_CASE("pinches: two regions touching at one vertex, and a border through itself, are repaired with the fewest faces") {
  // Slot 1 in the lower-left 4×4 cells, slot 2 in the upper-right: they touch at vertex (4, 4) only.
  Grid g = slotted_grid(8, [](int i, int j) { return i < 4 && j < 4 ? 1 : i >= 4 && j >= 4 ? 2 : 0; });
  const int v = g.vertex(4, 4);
  REQUIRE(sectors_around(g, v)[0] == 2);  // the background visits v twice: the pinch
  const Eigen::VectorXi before = g.face_slot;
  const std::vector<PinchRepair> repairs = repair_pinches(g.F, g.topology, g.face_slot);
  REQUIRE(repairs.size() == 1);
  CHECK(repairs[0].vertex == v);
  CHECK(repairs[0].faces.size() <= 2);  // one cell corner at most
  for (const auto& [slot, n] : sectors_around(g, v)) CHECK(n == 1);
  int changed = 0;
  for (Eigen::Index f = 0; f < before.size(); ++f) changed += before(f) != g.face_slot(f);
  CHECK(changed == static_cast<int>(repairs[0].faces.size()));
  for (int slot : {0, 1, 2}) CHECK(pinch_detail::regions(g.topology, g.face_slot, slot) == 1);
  // Every vertex now sees each slot in one sector at most.
  for (int u = 0; u < g.topology.num_vertices; ++u)
    for (const auto& [slot, n] : sectors_around(g, u)) CHECK(n <= 1);

  // One slot in both blocks: its border with the background passes (4, 4) twice. The slot stays
  // two regions (they only touched there); the vertex is then on one sector of each slot.
  Grid self = slotted_grid(8, [](int i, int j) { return (i < 4) == (j < 4) ? 1 : 0; });
  REQUIRE(sectors_around(self, v)[1] == 2);
  const std::vector<PinchRepair> fixed = repair_pinches(self.F, self.topology, self.face_slot);
  REQUIRE(fixed.size() == 1);
  for (const auto& [slot, n] : sectors_around(self, v)) CHECK(n == 1);
  CHECK(pinch_detail::regions(self.topology, self.face_slot, 0) <= 2);
  // A plain border vertex and a three-slot junction are left alone.
  Grid plain = slotted_grid(6, [](int i, int j) { return i < 3 ? 0 : j < 3 ? 1 : 2; });
  CHECK(repair_pinches(plain.F, plain.topology, plain.face_slot).empty());
}

}  // namespace icomp_tests_collection
