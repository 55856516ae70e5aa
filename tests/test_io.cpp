// Mesh and label readers and writers: round trips through every format, every malformed-input case
// reports the file and the line or element, and the Labeled-PSB meshes load as closed manifolds.
#include <doctest/doctest.h>
#include <nlohmann/json.hpp>

#include <dirent.h>
#include <sys/stat.h>
#include <unistd.h>

#include <algorithm>
#include <chrono>
#include <cstdlib>
#include <cstring>
#include <sstream>
#include <string>
#include <vector>

#include "icomp/core/creased_normals.hpp"
#include "icomp/core/topology.hpp"
#include "icomp/io/label_name.hpp"
#include "icomp/io/mesh_io.hpp"
#include "icomp/io/safe_file_name.hpp"
#include "test_support.hpp"

// A namespace per suite: the suites compile together (tests/CMakeLists.txt), and each has its own helpers.
namespace icomp_tests_io {
using namespace icomp;
using icomp_test::error_text;

namespace {

// A closed octahedron with two labels (upper and lower half), coordinates that are not exact in
// float or short decimal.
Mesh labelled_octahedron() {
  Mesh m;
  m.name = "octa";
  m.V.resize(6, 3);
  m.V << 1.1, 0, 0, -1.0 / 3.0, 0, 0.2, 0, 1e-7, 0, 0, -2.5e10, 0, 0.3, 0.1, std::sqrt(2.0), 0, 0, -1;
  m.F.resize(8, 3);
  m.F << 0, 2, 4, 2, 1, 4, 1, 3, 4, 3, 0, 4, 2, 0, 5, 1, 2, 5, 3, 1, 5, 0, 3, 5;
  m.labels.resize(8);
  m.labels << 0, 0, 0, 0, 1, 1, 1, 1;
  m.label_names = {"top", "bottom"};
  return m;
}

bool contains(const std::string& haystack, const std::string& needle) {
  return haystack.find(needle) != std::string::npos;
}

// Per-face label names, the labelling a format must keep even where it renumbers label ids.
std::vector<std::string> face_label_names(const Mesh& m) {
  std::vector<std::string> names;
  for (Eigen::Index f = 0; f < m.labels.size(); ++f) names.push_back(m.label_names[static_cast<size_t>(m.labels(f))]);
  return names;
}

// A labelled torus grid (genus 1, 2·n·m triangles) whose labels interleave in face order.
Mesh labelled_torus(int n, int m) {
  Mesh t;
  t.name = "torus";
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
      t.labels(2 * (i * m + j)) = t.labels(2 * (i * m + j) + 1) = (j < m / 2 ? 0 : 1) + (i < n / 2 ? 0 : 2);
    }
  t.label_names = {"inner left", "outer left", "inner right", "outer right"};
  return t;
}

// Largest distance between corresponding face corners, relative to the vertex's magnitude.
double max_relative_corner_error(const Mesh& a, const Mesh& b) {
  double worst = 0;
  for (Eigen::Index f = 0; f < a.F.rows(); ++f)
    for (int k = 0; k < 3; ++k) {
      const Eigen::RowVector3d p = a.V.row(a.F(f, k)), q = b.V.row(b.F(f, k));
      worst = std::max(worst, (p - q).norm() / std::max(1.0, p.norm()));
    }
  return worst;
}

void check_errors(const std::vector<std::pair<std::string, std::string>>& cases, const std::string& filename) {
  for (const auto& c : cases) {
    auto m = read_mesh_bytes(c.first, filename);
    CHECK_MESSAGE(!m, c.second);
    if (!m) CHECK_MESSAGE(contains(m.error().message, c.second), m.error().message, " lacks ", c.second);
  }
}

}  // namespace

TEST_CASE("OFF round trip keeps positions bit-exact and faces in order") {
  const Mesh m = labelled_octahedron();
  auto bytes = write_mesh_bytes(m, "octa.off");
  REQUIRE(bytes);
  auto back = read_mesh_bytes(*bytes, "octa.off");
  REQUIRE_MESSAGE(back, error_text(back));
  CHECK(back->name == "octa.off");
  CHECK(back->V == m.V);
  CHECK(back->F == m.F);
}

TEST_CASE("OFF reader fans convex polygons, skips comments, accepts a BOM and CRLF") {
  const std::string text =
      "\xEF\xBB\xBFOFF\r\n# a unit cube\r\n8 6 12\r\n"
      "0 0 0\r\n1 0 0\r\n1 1 0\r\n0 1 0\r\n0 0 1\r\n1 0 1\r\n1 1 1\r\n0 1 1\r\n"
      "4 0 3 2 1\r\n4 4 5 6 7\r\n4 0 1 5 4\r\n4 1 2 6 5\r\n4 2 3 7 6\r\n4 3 0 4 7 255 0 0\r\n";
  auto m = read_mesh_bytes(text, "cube.off");
  REQUIRE_MESSAGE(m, error_text(m));
  CHECK(m->num_vertices() == 8);
  CHECK(m->num_faces() == 12);
  CHECK(m->F.row(0) == Eigen::RowVector3i(0, 3, 2));
  CHECK(m->F.row(1) == Eigen::RowVector3i(0, 2, 1));
  const ManifoldReport r = check_manifold(*m, build_topology(*m));
  CHECK(r.is_closed_manifold());
  CHECK(std::abs(signed_volume(m->V, m->F) - 1.0) < 1e-12);
}

TEST_CASE("OFF errors name the file and the line") {
  struct Case { std::string text, expected; };
  const std::vector<Case> cases = {
      {"", "a.off:1: empty file"},
      {"PLY\n", "a.off:1: expected 'OFF' header"},
      {"OFF\n3 1 0\n0 0 0\n1 0 0\n", "a.off:2: header claims 3 vertices and 1 faces but only"},
      {"OFF\n3 1 0\n0.000 0.000 0.000\n1.000 0.000 0.000\n0.000 1.000 0.000\n", "a.off:6: file ends after 0 of 1 faces"},
      {"OFF\n3 1 0\n0.000 0.000 0.000\n1.000 0.000 0.000\n", "a.off:5: file ends after 2 of 3 vertices"},
      {"OFF\n4 2 0\n0 0 0\n1 0 0\n0 1 0\n0 0 1\n3 0 1 2\n3 0 1 99\n",
       "a.off:8: face 1 has index 99 but the mesh has 4 vertices"},
      {"OFF\n3 1 0\n0 0 0\n1 nan 0\n0 1 0\n3 0 1 2\n", "a.off:4: vertex 1 has a non-finite coordinate"},
      {"OFF\n3 1 0\n0 0 0\n1 inf 0\n0 1 0\n3 0 1 2\n", "a.off:4: vertex 1 has a non-finite coordinate"},
      {"OFF\n3 1 0\n0 0 0\n1 1e999 0\n0 1 0\n3 0 1 2\n", "a.off:4: vertex 1 has a non-finite coordinate"},
      {"OFF\n3 1 0\n0 0 0\n1 0\n0 1 0\n3 0 1 2\n", "a.off:4: vertex 1: expected coordinate 3 of 3"},
      {"OFF\n3 1 0\n0 0 0\n1 0 x\n0 1 0\n3 0 1 2\n", "a.off:4: vertex 1: expected coordinate 3 of 3, found 'x'"},
      {"OFF\n3 1 0\n0 0 0\n1 0 0\n0 1 0\n2 0 1\n", "a.off:6: face 0 has 2 vertices"},
      {"OFF\n5 1 0\n0 0 0\n2 0 0\n1 1 0\n2 2 0\n0 2 0\n5 0 1 2 3 4\n", "a.off:8: face 0 is a non-convex polygon"},
      {"OFF\n4 1 0\n0 0 0\n1 0 0\n1 1 1\n0 1 0\n4 0 1 2 3\n", "a.off:7: face 0 is a non-planar polygon"},
      {"OFF\n99999999999 1 0\n", "a.off:2: header claims 99999999999 vertices"},
      {"OFF\n3 -1 0\n", "a.off:2: expected the face count"},
  };
  for (const Case& c : cases) {
    auto m = read_mesh_bytes(c.text, "a.off");
    CHECK_MESSAGE(!m, c.expected);
    if (!m) CHECK_MESSAGE(contains(m.error().message, c.expected), m.error().message, " lacks ", c.expected);
  }
}

TEST_CASE("Labeled-PSB labels round trip and name labels in order of appearance") {
  Mesh m = labelled_octahedron();
  const std::string text = write_psb_labels_bytes(m);
  CHECK(text == "top\n1 2 3 4\nbottom\n5 6 7 8\n");
  Mesh n = labelled_octahedron();
  n.labels.resize(0);
  n.label_names.clear();
  // Pairs may repeat a label, lines may end in CRLF and carry trailing blanks.
  REQUIRE(read_labels_bytes("bottom\r\n5 6 \r\ntop\r\n1 2 3 4\r\n\r\nbottom\r\n7 8\r\n", "o_labels.txt", n));
  CHECK(n.label_names == std::vector<std::string>{"bottom", "top"});
  CHECK(n.labels == (Eigen::VectorXi(8) << 1, 1, 1, 1, 0, 0, 0, 0).finished());
}

TEST_CASE("label file errors name the file, the line and the face") {
  struct Case { std::string text, expected; };
  const std::vector<Case> cases = {
      {"", "o_labels.txt: empty label file"},
      {"top\n1 2 3 4\nbottom\n5 6 7 9\n", "o_labels.txt:4: label 'bottom': face 9 is out of range (octa has 8 faces"},
      {"top\n1 2 3 4\nbottom\n4 5 6 7 8\n", "o_labels.txt:4: face 4 is labelled twice, 'top' and 'bottom'"},
      {"top\n1 2 3 4\nbottom\n5 6 8\n", "o_labels.txt: face 7 (1-based) has no label (1 of 8 faces of octa"},
      {"top\n1 2 x 4\n", "o_labels.txt:2: label 'top': expected a face index, found 'x'"},
      {"top\n1 2 3 4\nbottom", "o_labels.txt:3: label 'bottom' has no line of face indices"},
  };
  for (const Case& c : cases) {
    Mesh m = labelled_octahedron();
    Status s = read_labels_bytes(c.text, "o_labels.txt", m);
    CHECK_MESSAGE(contains(error_text(s), c.expected), error_text(s), " lacks ", c.expected);
    CHECK(m.label_names == std::vector<std::string>{"top", "bottom"});  // unchanged on error
  }
}

TEST_CASE("label names that are not text are refused where they are read, naming the file and line") {
  struct Case { std::string text, expected; };
  const std::vector<Case> cases = {
      {"top\n1 2 3 4\nbot\x1btom\n5 6 7 8\n", "o_labels.txt:3: label name \"bot\\x1btom\" holds a control character"},
      {"top\n1 2 3 4\nbot" + std::string(1, '\0') + "tom\n5 6 7 8\n", "o_labels.txt:3: label name \"bot\\x00tom\" holds a control character"},
      {"top\n1 2 3 4\nbot\xfftom\n5 6 7 8\n", "o_labels.txt:3: label name \"bot\\xfftom\" is not UTF-8 text"},
      {"top\n1 2 3 4\n\xc3\n5 6 7 8\n", "is not UTF-8 text"},                 // a sequence cut short
      {"top\n1 2 3 4\n\xc0\xafx\n5 6 7 8\n", "is not UTF-8 text"},           // an overlong '/'
      {"top\n1 2 3 4\n" + std::string(300, 'b') + "\n5 6 7 8\n", "is longer than 256 bytes"},
  };
  for (const Case& c : cases) {
    Mesh m = labelled_octahedron();
    Status s = read_labels_bytes(c.text, "o_labels.txt", m);
    CHECK_MESSAGE(contains(error_text(s), c.expected), error_text(s), " lacks ", c.expected);
    CHECK(error_text(s).size() < 300);  // a long name is cut in the message
  }
  // Labels are text: UTF-8 letters, dots, slashes and spaces are kept as they are (file names are
  // made safe where they are written, not here).
  Mesh m = labelled_octahedron();
  REQUIRE(read_labels_bytes("t\xc3\xaate\n1 2 3 4\nleg/../x y\n5 6 7 8\n", "o_labels.txt", m));
  CHECK(m.label_names == std::vector<std::string>{"t\xc3\xaate", "leg/../x y"});
  // OBJ groups go through the same check.
  const std::string obj = "v 0 0 0\nv 1 0 0\nv 0 1 0\ng ok\nf 1 2 3\ng b\x07" "d\nf 1 3 2\n";
  CHECK(contains(error_text(read_mesh_bytes(obj, "g.obj")), "g.obj:6: label name \"b\\x07d\" holds a control character"));
}

TEST_CASE("safe file names keep a small character set and never climb out of a folder") {
  CHECK(safe_file_name("leg.front_left") == "leg.front_left");
  CHECK(safe_file_name("a|b c\\d:e") == "a_b_c_d_e");
  CHECK(safe_file_name("/../../ESCAPED") == "_.._.._ESCAPED");
  CHECK(safe_file_name("..") == "_.");
  CHECK(safe_file_name(".hidden") == "_hidden");
  CHECK(safe_file_name(std::string("a\0b", 3)) == "a_b");
  CHECK(safe_file_name("t\xc3\xaate") == "t__te");
  CHECK(safe_file_name("") == "_");
  CHECK(safe_file_name(std::string(500, 'x')).size() == 64);
  for (const std::string& s : {std::string("/../x"), std::string(".."), std::string("a/b"), std::string("\xff/\x01")})
    CHECK(is_contained_relative_path(safe_file_name(s)));

  CHECK(is_contained_relative_path("components/a_b.stl"));
  for (const char* bad : {"", "/etc/passwd", "../x", "a/../../x", "a//b", "a/./b", "a/", "a\\..\\b", "."})
    CHECK_MESSAGE(!is_contained_relative_path(bad), bad);
  CHECK(!is_contained_relative_path(std::string("a\0/b", 4)));

  std::vector<std::string> renamed;
  const std::vector<std::string> names = unique_file_names({"a", "b", "A", "a", "a-2"}, &renamed);
  // "A" and "a" are one file on a case-insensitive file system; "a-2" is taken by a wanted name.
  CHECK(names == std::vector<std::string>{"a", "b", "A-3", "a-4", "a-2"});
  CHECK(renamed == std::vector<std::string>{"A -> A-3", "a -> a-4"});
}

TEST_CASE("read_file refuses folders, FIFOs, devices and files over the limit by name, without blocking") {
  const std::string dir = icomp_test::output_dir() + "/read_file_kinds";
  std::system(("rm -rf '" + dir + "' && mkdir -p '" + dir + "/folder.off'").c_str());
  CHECK(contains(error_text(read_file(dir + "/folder.off")), "folder.off: is a folder, not a file"));
#ifndef __EMSCRIPTEN__  // node's file system has no FIFOs or devices to open
  REQUIRE(::mkfifo((dir + "/pipe.off").c_str(), 0644) == 0);
  CHECK(contains(error_text(read_file(dir + "/pipe.off")), "pipe.off: is not a regular file"));
  CHECK(contains(error_text(read_file("/dev/zero")), "/dev/zero: is not a regular file"));
#endif
  REQUIRE(write_file(dir + "/ten.txt", "0123456789"));
  CHECK(contains(error_text(read_file(dir + "/ten.txt", 9)), "ten.txt: 10 bytes, more than the 9 an input file may have"));
  Expected<std::string> ten = read_file(dir + "/ten.txt", 10);
  REQUIRE(ten);
  CHECK(*ten == "0123456789");
  CHECK(contains(error_text(read_file(dir + "/missing.off")), "missing.off: cannot open for reading"));
}

TEST_CASE(".seg labels round trip and errors name the file and line") {
  Mesh m = labelled_octahedron();
  Mesh n = labelled_octahedron();
  REQUIRE(read_labels_bytes(write_seg_bytes(m), "o.seg", n));
  CHECK(n.labels == m.labels);
  CHECK(n.label_names == std::vector<std::string>{"0", "1"});
  REQUIRE(read_labels_bytes("7\n7\n3\n3\n3\n3\n3\n7\n", "o.seg", n));
  CHECK(n.label_names == std::vector<std::string>{"3", "7"});
  CHECK(n.labels == (Eigen::VectorXi(8) << 1, 1, 0, 0, 0, 0, 0, 1).finished());
  CHECK(contains(error_text(read_labels_bytes("0\n0\n0\n", "o.seg", n)), "o.seg: 3 labels for the 8 faces of octa"));
  CHECK(contains(error_text(read_labels_bytes("0\n0\n0\n0\n0\n0\n0\n0\n1\n", "o.seg", n)),
                 "o.seg:9: more labels than the 8 faces of octa"));
  CHECK(contains(error_text(read_labels_bytes("0\n0 1\n", "o.seg", n)), "o.seg:2: face 1: expected one label per line"));
  CHECK(contains(error_text(read_labels_bytes("0\nleg\n", "o.seg", n)), "o.seg:2: face 1: expected an integer label"));
}

TEST_CASE("all 48 Labeled-PSB meshes load with their labels as closed connected manifolds" * doctest::test_suite("data")) {
  if (!icomp_test::have_shared_data()) return;
  const std::string root = icomp_test::shared_data_dir() + "/lpsb";
  int loaded = 0;
  for (const char* category : {"Ant", "Bust", "Chair", "FourLeg", "Human"}) {
    const std::string dir = root + "/" + category;
    DIR* d = opendir(dir.c_str());
    REQUIRE(d);
    std::vector<std::string> ids;
    while (dirent* e = readdir(d)) {
      const std::string name = e->d_name;
      if (name.size() > 4 && name.substr(name.size() - 4) == ".off") ids.push_back(name.substr(0, name.size() - 4));
    }
    closedir(d);
    std::sort(ids.begin(), ids.end());
    for (const std::string& id : ids) {
      auto mesh = read_mesh(dir + "/" + id + ".off");
      REQUIRE_MESSAGE(mesh, error_text(mesh));
      CHECK(mesh->name == id + ".off");
      const Status labelled = read_labels(dir + "/" + id + "_labels.txt", *mesh);
      REQUIRE_MESSAGE(labelled, error_text(labelled));
      CHECK(validate_mesh(*mesh));
      CHECK(mesh->label_names.size() >= 4);
      const Topology t = build_topology(*mesh);
      const ManifoldReport r = check_manifold(*mesh, t);
      CHECK_MESSAGE(r.is_closed_manifold(), r.describe(mesh->name));
      CHECK(r.components == 1);
      ++loaded;
    }
  }
  CHECK(loaded == 48);
}

TEST_CASE("exact formats (OBJ, OFF, PLY binary and ASCII) round-trip positions bit-exact, faces and labels") {
  const Mesh m = labelled_torus(12, 8);
  const std::vector<std::pair<std::string, std::string>> formats = {
      {"t.obj", write_obj_bytes(m)}, {"t.off", write_off_bytes(m)}, {"t.ply", write_ply_binary(m)},
      {"t.ply", write_ply_ascii(m)}};
  for (const auto& format : formats) {
    const std::string& name = format.first;
    const std::string& bytes = format.second;
    CAPTURE(name);
    auto back = read_mesh_bytes(bytes, name);
    REQUIRE_MESSAGE(back, error_text(back));
    CHECK(back->V == m.V);
    CHECK(back->F == m.F);
    if (name != "t.off") CHECK(face_label_names(*back) == face_label_names(m));
  }
}

TEST_CASE("STL round trip welds corners back into the closed mesh within float precision") {
  const Mesh m = labelled_torus(12, 8);
  for (const std::string& bytes : {write_stl_binary(m), write_stl_ascii(m)}) {
    auto back = read_mesh_bytes(bytes, "t.stl");
    REQUIRE_MESSAGE(back, error_text(back));
    CHECK(back->num_vertices() == m.num_vertices());  // 3·#F corners welded to #V
    CHECK(back->num_faces() == m.num_faces());
    const ManifoldReport r = check_manifold(*back, build_topology(*back));
    CHECK(r.is_closed_manifold());
    CHECK(r.genus() == 1);
    if (back->has_labels()) {  // ASCII: one solid per label, faces grouped by label
      CHECK(back->label_names == m.label_names);
    } else {
      CHECK(max_relative_corner_error(m, *back) < 1e-7);  // float32 keeps 24 bits: 6e-8 relative
    }
  }
}

TEST_CASE("binary STL whose header starts with 'solid' is still read as binary") {
  std::string bytes = write_stl_binary(labelled_octahedron());
  bytes.replace(0, 5, "solid");
  auto back = read_mesh_bytes(bytes, "s.stl");
  REQUIRE_MESSAGE(back, error_text(back));
  CHECK(back->num_faces() == 8);
  CHECK(back->num_vertices() == 6);
}

TEST_CASE("GLB round trip keeps positions to float precision, labels from primitive extras, colours optional") {
  const Mesh m = labelled_torus(12, 8);
  GlbWriteOptions options;
  options.vertex_colors = Eigen::MatrixXd::Constant(m.num_vertices(), 3, 0.5);
  auto bytes = write_glb_bytes(m, options);
  REQUIRE_MESSAGE(bytes, error_text(bytes));
  CHECK(bytes->substr(0, 4) == "glTF");
  auto back = read_mesh_bytes(*bytes, "t.glb");
  REQUIRE_MESSAGE(back, error_text(back));
  REQUIRE(back->num_faces() == m.num_faces());
  CHECK(back->num_vertices() == m.num_vertices());
  CHECK(back->label_names == m.label_names);
  // Faces come back grouped by label, in their original order within each label.
  std::vector<int> order(static_cast<size_t>(m.num_faces()));
  for (size_t f = 0; f < order.size(); ++f) order[f] = static_cast<int>(f);
  std::stable_sort(order.begin(), order.end(), [&](int a, int b) { return m.labels(a) < m.labels(b); });
  Mesh grouped = m;
  for (size_t f = 0; f < order.size(); ++f) {
    grouped.F.row(static_cast<Eigen::Index>(f)) = m.F.row(order[f]);
    grouped.labels(static_cast<Eigen::Index>(f)) = m.labels(order[f]);
  }
  CHECK(back->F == grouped.F);
  CHECK(back->labels == grouped.labels);
  CHECK((back->V - m.V).cwiseAbs().maxCoeff() < 3 * 1.2e-7);  // |x| <= 3, float32 rounding
  options.vertex_colors.resize(5, 3);
  CHECK(contains(error_text(write_glb_bytes(m, options)), "torus: vertex colours must be #V by 3 or 4"));
}

// The JSON chunk of a GLB: its length at byte 12, its text from byte 20.
nlohmann::json glb_json(const std::string& bytes) {
  uint32_t length = 0;
  std::memcpy(&length, bytes.data() + 12, 4);
  return nlohmann::json::parse(bytes.substr(20, length));
}

TEST_CASE("GLB with a node per label: one named node each, the same triangles and labels") {
  const Mesh m = labelled_torus(12, 8);
  GlbWriteOptions options;
  options.node_per_label = true;
  auto bytes = write_glb_bytes(m, options);
  REQUIRE_MESSAGE(bytes, error_text(bytes));
  const nlohmann::json gltf = glb_json(*bytes);
  REQUIRE(gltf["nodes"].size() == m.label_names.size());
  REQUIRE(gltf["scenes"][0]["nodes"].size() == m.label_names.size());
  for (size_t n = 0; n < m.label_names.size(); ++n) CHECK(gltf["nodes"][n]["name"] == m.label_names[n]);
  auto back = read_mesh_bytes(*bytes, "t.glb");
  REQUIRE_MESSAGE(back, error_text(back));
  REQUIRE(back->num_faces() == m.num_faces());
  CHECK(back->label_names == m.label_names);
  // Per label, the same triangles (by corner positions) in the same order.
  int f_back = 0;
  for (int g = 0; g < static_cast<int>(m.label_names.size()); ++g)
    for (int f = 0; f < m.num_faces(); ++f) {
      if (m.labels(f) != g) continue;
      CHECK(back->labels(f_back) == g);
      for (int k = 0; k < 3; ++k)
        CHECK((back->V.row(back->F(f_back, k)) - m.V.row(m.F(f, k))).cwiseAbs().maxCoeff() < 3 * 1.2e-7);
      ++f_back;
    }
}

TEST_CASE("creased normals: smooth and analytic over a fine torus, split at every octahedron edge and between smoothing groups") {
  const Mesh torus = labelled_torus(48, 24);
  const CreasedNormals smooth = creased_normals(torus.V, torus.F, 40);
  REQUIRE(smooth.V.rows() == torus.V.rows());  // adjacent faces meet at 15° at most: no crease
  CHECK(smooth.F == torus.F);
  double worst = 1;
  for (int i = 0; i < 48; ++i)
    for (int j = 0; j < 24; ++j) {
      const double u = 2 * M_PI * i / 48, v = 2 * M_PI * j / 24;
      const Eigen::RowVector3d analytic(std::cos(v) * std::cos(u), std::cos(v) * std::sin(u), std::sin(v));
      CHECK(std::abs(smooth.N.row(i * 24 + j).norm() - 1) < 1e-12);
      worst = std::min(worst, smooth.N.row(i * 24 + j).dot(analytic));
    }
  CHECK(worst > 0.995);  // within 5.7° of the surface's own normal

  // A regular octahedron: faces meet at 109.5°, so every corner is a fan of its own, with its face's normal.
  Eigen::MatrixXd V(6, 3);
  V << 1, 0, 0, -1, 0, 0, 0, 1, 0, 0, -1, 0, 0, 0, 1, 0, 0, -1;
  Eigen::MatrixXi F(8, 3);
  F << 0, 2, 4, 2, 1, 4, 1, 3, 4, 3, 0, 4, 2, 0, 5, 1, 2, 5, 3, 1, 5, 0, 3, 5;
  const CreasedNormals sharp = creased_normals(V, F, 40);
  REQUIRE(sharp.V.rows() == 24);
  for (int f = 0; f < 8; ++f) {
    const Eigen::RowVector3d centre = (V.row(F(f, 0)) + V.row(F(f, 1)) + V.row(F(f, 2))) / 3;
    for (int k = 0; k < 3; ++k) {
      CHECK((sharp.N.row(sharp.F(f, k)) - centre.normalized()).norm() < 1e-12);
      CHECK(sharp.V.row(sharp.F(f, k)) == V.row(F(f, k)));
      CHECK(sharp.source(sharp.F(f, k)) == F(f, k));
    }
  }
  // With a crease angle past 109.5° the octahedron is one fan per vertex again.
  CHECK(creased_normals(V, F, 120).V.rows() == 6);

  // Smoothing groups (here the torus's four labels): no vertex is shared by faces of two groups,
  // the copies sit where the originals do, and only the vertices on group borders are copied.
  const CreasedNormals grouped = creased_normals(torus.V, torus.F, 40, torus.labels);
  std::vector<int> group_of(static_cast<size_t>(grouped.V.rows()), -1);
  bool shared_across = false;
  for (int f = 0; f < torus.num_faces(); ++f)
    for (int k = 0; k < 3; ++k) {
      int& g = group_of[static_cast<size_t>(grouped.F(f, k))];
      if (g >= 0 && g != torus.labels(f)) shared_across = true;
      g = torus.labels(f);
      CHECK(grouped.V.row(grouped.F(f, k)) == torus.V.row(torus.F(f, k)));
    }
  CHECK_FALSE(shared_across);
  // Four border rings of 24 or 48 vertices crossing at 4: a ring vertex between two groups gets one
  // copy, a crossing among four three.
  CHECK(grouped.V.rows() == torus.V.rows() + 2 * (24 - 2) + 2 * (48 - 2) + 4 * 3);

  // A degenerate face (three collinear corners) still gets unit normals.
  Eigen::MatrixXd flat(3, 3);
  flat << 0, 0, 0, 1, 0, 0, 2, 0, 0;
  const CreasedNormals degenerate = creased_normals(flat, Eigen::MatrixXi(Eigen::RowVector3i(0, 1, 2)), 40);
  for (int v = 0; v < 3; ++v) CHECK(std::abs(degenerate.N.row(v).norm() - 1) < 1e-12);
}

TEST_CASE("GLB carries NORMAL on every primitive and a non-metallic material, and reads back welded to the same mesh") {
  Mesh m = labelled_torus(12, 8);  // coarse: adjacent faces meet at 45°, creased at 40°
  auto bytes = write_glb_bytes(m);
  REQUIRE_MESSAGE(bytes, error_text(bytes));
  const nlohmann::json gltf = glb_json(*bytes);
  REQUIRE(gltf["materials"].size() == 1);
  CHECK(gltf["materials"][0]["pbrMetallicRoughness"]["metallicFactor"] == 0.0);
  for (const nlohmann::json& p : gltf["meshes"][0]["primitives"]) {
    REQUIRE(p["attributes"].contains("NORMAL"));
    CHECK(p["material"] == 0);
    const nlohmann::json& normal = gltf["accessors"][p["attributes"]["NORMAL"].get<int>()];
    CHECK(normal["count"] == gltf["accessors"][p["attributes"]["POSITION"].get<int>()]["count"]);
    CHECK(normal["count"].get<int>() > m.num_vertices());  // split along the creases
  }
  auto back = read_mesh_bytes(*bytes, "t.glb");
  REQUIRE_MESSAGE(back, error_text(back));
  CHECK(back->num_vertices() == m.num_vertices());
  CHECK((back->V - m.V).cwiseAbs().maxCoeff() < 3 * 1.2e-7);

  // One material per label in the colours given; without normals the vertices stay as they are.
  GlbWriteOptions options;
  options.normals = false;
  options.node_per_label = true;
  options.label_colors = {{1, 0, 0}, {0, 1, 0}, {0, 0, 1}, {0.5, 0.5, 0.5}};
  bytes = write_glb_bytes(m, options);
  REQUIRE_MESSAGE(bytes, error_text(bytes));
  const nlohmann::json coloured = glb_json(*bytes);
  REQUIRE(coloured["materials"].size() == 4);
  for (size_t g = 0; g < 4; ++g) {
    const nlohmann::json& material = coloured["materials"][g];
    CHECK(material["name"] == m.label_names[g]);
    CHECK(material["pbrMetallicRoughness"]["baseColorFactor"][1] == options.label_colors[g].y());
    CHECK(coloured["meshes"][g]["primitives"][0]["material"] == static_cast<int>(g));
    CHECK_FALSE(coloured["meshes"][g]["primitives"][0]["attributes"].contains("NORMAL"));
  }
  options.label_colors.pop_back();
  CHECK(contains(error_text(write_glb_bytes(m, options)), "torus: label colours must be one per label"));
  options.label_colors.clear();
  options.smooth_groups = Eigen::VectorXi::Zero(3);
  CHECK(contains(error_text(write_glb_bytes(m, options)), "torus: smoothing groups must be one per face"));
}

TEST_CASE("an unlabelled mesh round-trips through GLB without inventing labels") {
  Mesh m = labelled_octahedron();
  m.labels.resize(0);
  m.label_names.clear();
  auto bytes = write_mesh_bytes(m, "o.glb");
  REQUIRE(bytes);
  auto back = read_mesh_bytes(*bytes, "o.glb");
  REQUIRE_MESSAGE(back, error_text(back));
  CHECK_FALSE(back->has_labels());
  CHECK(back->F == m.F);
}

TEST_CASE("OBJ reader takes g groups over o and usemtl, relative and slashed indices, BOM and CRLF") {
  const std::string text =
      "\xEF\xBB\xBF# square pyramid\r\nmtllib x.mtl\r\no pyramid\r\nv 0 0 0\r\nv 1 0 0\r\nv 1 1 0\r\nv 0 1 0\r\n"
      "v 0.5 0.5 1\r\nvt 0 0\r\nvn 0 0 1\r\nusemtl stone\r\nf 1/1/1 4/1/1 3/1/1 2/1/1\r\ng side\r\n"
      "f 1//1 2//1 5//1\r\nf -4 -3 -1\r\ns off\r\nf 3 4 5\r\nusemtl moss\r\nf 4 1 5\r\n";
  auto m = read_mesh_bytes(text, "p.obj");
  REQUIRE_MESSAGE(m, error_text(m));
  CHECK(m->num_vertices() == 5);
  CHECK(m->num_faces() == 6);
  CHECK(m->label_names == std::vector<std::string>{"default", "side"});
  CHECK(m->labels == (Eigen::VectorXi(6) << 0, 0, 1, 1, 1, 1).finished());
  CHECK(m->F.row(3) == Eigen::RowVector3i(1, 2, 4));
  const ManifoldReport r = check_manifold(*m, build_topology(*m));
  CHECK(r.is_closed_manifold());
  CHECK(signed_volume(m->V, m->F) == doctest::Approx(1.0 / 3.0).epsilon(1e-12));
  // Without g, materials label the faces.
  auto by_material = read_mesh_bytes("v 0 0 0\nv 1 0 0\nv 0 1 0\nusemtl a\nf 1 2 3\nusemtl b\nf 1 3 2\n", "q.obj");
  REQUIRE(by_material);
  CHECK(by_material->label_names == std::vector<std::string>{"a", "b"});
}

TEST_CASE("OBJ errors name the file and the line") {
  check_errors({{"", "a.obj:1: empty file"},
                {"# nothing\n", "a.obj: no vertices"},
                {"v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 3\nf 1 2 9\n", "a.obj:5: face 2 has index 9 but the mesh has 3 vertices"},
                {"v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 0\n", "a.obj:4: face 1 has index 0 but the mesh has 3 vertices"},
                {"v 0 0 0\nv 1 0 0\nv 0 1 0\nf -4 2 3\n", "a.obj:4: face 1 has index -4 but the mesh has 3 vertices"},
                {"v 0 0 0\nv 1 nan 0\n", "a.obj:2: vertex 2 has a non-finite coordinate"},
                {"v 0 0\n", "a.obj:1: vertex 1: expected coordinate 3 of 3, found end of line"},
                {"v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 x\n", "a.obj:4: face 1: expected a vertex index, found 'x'"},
                {"v 0 0 0\nv 1 0 0\nf 1 2\n", "a.obj:3: face 1 has 2 vertices"},
                {"v 0 0 0\nv 2 0 0\nv 1 1 0\nv 2 2 0\nv 0 2 0\nf 1 2 3 4 5\n", "a.obj:6: face 1 is a non-convex polygon"},
                {"v 0 0 0\nv 1 0 0\nv 1 1 0.5\nv 0 1 0\nf 1 2 3 4\n", "a.obj:5: face 1 is a non-planar polygon"},
                {"v 0 1 0\nv 0.951 0.309 0\nv 0.588 -0.809 0\nv -0.588 -0.809 0\nv -0.951 0.309 0\nf 1 3 5 2 4\n",
                 "a.obj:6: face 1 is a self-intersecting polygon"}},
               "a.obj");
}

TEST_CASE("PLY reader skips unknown elements and properties, fans quads, names labels from comments") {
  const std::string text =
      "ply\r\nformat ascii 1.0\r\ncomment label 5 lid\r\nobj_info test\r\nelement vertex 8\r\nproperty float x\r\n"
      "property float y\r\nproperty float z\r\nproperty uchar red\r\nelement face 6\r\n"
      "property list uchar int vertex_indices\r\nproperty int label\r\nelement edge 1\r\nproperty int vertex1\r\n"
      "property int vertex2\r\nend_header\r\n"
      "0 0 0 1\r\n1 0 0 1\r\n1 1 0 1\r\n0 1 0 1\r\n0 0 1 1\r\n1 0 1 1\r\n1 1 1 1\r\n0 1 1 1\r\n"
      "4 0 3 2 1 2\r\n4 4 5 6 7 5\r\n4 0 1 5 4 2\r\n4 1 2 6 5 2\r\n4 2 3 7 6 2\r\n4 3 0 4 7 2\r\n0 1\r\n";
  auto m = read_mesh_bytes(text, "c.ply");
  REQUIRE_MESSAGE(m, error_text(m));
  CHECK(m->num_faces() == 12);
  CHECK(m->label_names == std::vector<std::string>{"2", "lid"});
  CHECK((m->labels.array() == 1).count() == 2);
  CHECK(signed_volume(m->V, m->F) == doctest::Approx(1.0).epsilon(1e-12));
}

TEST_CASE("PLY reads big-endian binary") {
  std::string header =
      "ply\nformat binary_big_endian 1.0\nelement vertex 3\nproperty double x\nproperty double y\nproperty double z\n"
      "element face 1\nproperty list uchar ushort vertex_indices\nend_header\n";
  std::string body;
  for (double v : {0.0, 0.0, 0.0, 1.5, 0.0, 0.0, 0.0, 2.5, 0.0}) {
    uint64_t bits;
    std::memcpy(&bits, &v, 8);
    for (int k = 7; k >= 0; --k) body += static_cast<char>((bits >> (8 * k)) & 0xff);
  }
  body += std::string("\3\0\0\0\1\0\2", 7);
  auto m = read_mesh_bytes(header + body, "be.ply");
  REQUIRE_MESSAGE(m, error_text(m));
  CHECK(m->V(1, 0) == 1.5);
  CHECK(m->V(2, 1) == 2.5);
  CHECK(m->F.row(0) == Eigen::RowVector3i(0, 1, 2));
}

TEST_CASE("PLY errors name the file and the line or element") {
  const std::string head = "ply\nformat ascii 1.0\nelement vertex 3\nproperty float x\nproperty float y\nproperty float z\n"
                           "element face 1\nproperty list uchar int vertex_indices\nend_header\n";
  const Mesh octa = labelled_octahedron();
  const std::string binary = write_ply_binary(octa);
  check_errors({{"", "a.ply:1: empty file"},
                {"off\n", "a.ply:1: expected 'ply' header"},
                {"ply\nformat ascii 1.0\nelement vertex 3\n", "a.ply:4: file ends inside the header"},
                {"ply\nformat ascii 1.0\nelement vertex 3\nproperty quad x\nend_header\n", "a.ply:4: unknown property type 'quad'"},
                {"ply\nformat ascii 1.0\nelement vertex 99999999\nproperty float x\nproperty float y\nproperty float z\nend_header\n0 0 0\n",
                 "a.ply:3: element vertex claims 99999999 entries but only 6 bytes follow"},
                {head + "0 0 0\n1 0 0\n0 1 0\n3 0 1 7\n", "a.ply:13: face 0 has index 7 but the mesh has 3 vertices"},
                {head + "0 0 0\n1 inf 0\n0 1 0\n3 0 1 2\n", "a.ply:11: vertex 1 has a non-finite coordinate"},
                {head + "0 0 0\n1 0 0\n0 1 0\n3 0 1\n", "a.ply:14: face 0: expected item 3 of vertex_indices"},
                {head + "0 0 0\n1 0 0\n0 1 0\n", "a.ply:13: face 0: expected the length of list vertex_indices"},
                {head + "0 0 0\n1 0 0\n0 1 0\n2 0 1\n", "a.ply:13: face 0 has 2 vertices"},
                {binary.substr(0, binary.size() - 10), "a.ply: face 7: list vertex_indices claims 3 items, more than the file holds (at byte"},
                {binary.substr(0, binary.find("end_header") + 11 + 24 * 6 + 3), "a.ply:10: element face claims 8 entries but only 3 bytes"},
                {binary.substr(0, binary.size() - 2), "a.ply: face 7: expected property label"}},
               "a.ply");
}

TEST_CASE("STL reader turns the solids of an ASCII file into labels") {
  const std::string text =
      "solid top\n facet normal 0 0 1\n  outer loop\n   vertex 0 0 0\n   vertex 1 0 0\n   vertex 0 1 0\n  endloop\n"
      " endfacet\nendsolid top\nsolid bottom\n facet normal 0 0 -1\n  outer loop\n   vertex 0 0 0\n   vertex 0 1 0\n"
      "   vertex 1 0 0\n  endloop\n endfacet\nendsolid bottom\n";
  auto m = read_mesh_bytes(text, "two.stl");
  REQUIRE_MESSAGE(m, error_text(m));
  CHECK(m->num_vertices() == 3);
  CHECK(m->label_names == std::vector<std::string>{"top", "bottom"});
  CHECK(m->labels == Eigen::Vector2i(0, 1));
  // Solids sharing a name share a label; a single name means no segmentation.
  std::string same = text;
  same.replace(same.find("solid bottom"), 12, "solid top");
  auto merged = read_mesh_bytes(same, "one.stl");
  REQUIRE_MESSAGE(merged, error_text(merged));
  CHECK_FALSE(merged->has_labels());
}

TEST_CASE("STL errors name the file and the line or triangle") {
  std::string binary = write_stl_binary(labelled_octahedron());
  std::string nan_binary = binary;
  const float nan = std::nanf("");
  std::memcpy(&nan_binary[84 + 50 * 2 + 12 + 4], &nan, 4);
  const std::string facet = "facet normal 0 0 1\nouter loop\nvertex 0 0 0\nvertex 1 0 0\nvertex 0 1 0\n";
  check_errors({{"", "a.stl: truncated binary STL (0 bytes"},
                {binary.substr(0, 60), "a.stl: truncated binary STL (60 bytes"},
                {binary.substr(0, 84 + 50 * 3 + 7), "a.stl: header claims 8 triangles but the file holds 3"},
                {nan_binary, "a.stl: triangle 2 has a non-finite coordinate"},
                {"solid x\n" + facet + "vertex 1 1 1\n", "a.stl:7: triangle 0 has more than 3 vertices"},
                {"solid x\n" + facet + "endloop\nendfacet\n", "a.stl:9: file ends inside solid 'x'"},
                {"solid x\nfacet normal 0 0 1\nouter loop\nvertex 0 0 0\nendloop\nendfacet\nendsolid\n",
                 "a.stl:6: triangle 0 has 1 vertices, not 3"},
                {"solid x\nfacet normal 0 0 1\nouter loop\nvertex 0 nan 0\n", "a.stl:4: triangle 0 has a non-finite coordinate"},
                {"solid x\nfacet normal 0 0 1\nouter loop\nvertex 0 0\n", "a.stl:4: triangle 0: expected coordinate 3 of 3"},
                {"solid x\nbanana\n", "a.stl:2: unexpected 'banana'"}},
               "a.stl");
}

namespace {

// A glTF model built by hand: one triangle per primitive, to test what our writer never emits.
tinygltf::Model triangle_model(const std::vector<uint32_t>& indices) {
  tinygltf::Model model;
  tinygltf::Buffer buffer;
  std::string data;
  for (float v : {0.f, 0.f, 0.f, 1.f, 0.f, 0.f, 0.f, 1.f, 0.f}) io_detail::store_le_float(data, v);
  for (uint32_t i : indices) io_detail::store_le32(data, i);
  buffer.data.assign(data.begin(), data.end());
  model.buffers.push_back(buffer);
  tinygltf::BufferView positions, index_view;
  positions.buffer = index_view.buffer = 0;
  positions.byteLength = 36;
  index_view.byteOffset = 36;
  index_view.byteLength = 4 * indices.size();
  model.bufferViews = {positions, index_view};
  tinygltf::Accessor p, i;
  p.bufferView = 0;
  p.componentType = TINYGLTF_COMPONENT_TYPE_FLOAT;
  p.type = TINYGLTF_TYPE_VEC3;
  p.count = 3;
  p.minValues = {0, 0, 0};
  p.maxValues = {1, 1, 0};
  i.bufferView = 1;
  i.componentType = TINYGLTF_COMPONENT_TYPE_UNSIGNED_INT;
  i.type = TINYGLTF_TYPE_SCALAR;
  i.count = indices.size();
  model.accessors = {p, i};
  tinygltf::Primitive primitive;
  primitive.attributes["POSITION"] = 0;
  primitive.indices = 1;
  primitive.mode = TINYGLTF_MODE_TRIANGLES;
  tinygltf::Mesh mesh;
  mesh.name = "tri";
  mesh.primitives = {primitive};
  model.meshes = {mesh};
  tinygltf::Node node;
  node.mesh = 0;
  model.nodes = {node};
  tinygltf::Scene scene;
  scene.nodes = {0};
  model.scenes = {scene};
  model.defaultScene = 0;
  return model;
}

std::string serialize(const tinygltf::Model& model, bool binary) {
  std::ostringstream stream;
  tinygltf::TinyGLTF writer;
  REQUIRE(writer.WriteGltfSceneToStream(&model, stream, false, binary));
  return stream.str();
}

}  // namespace

TEST_CASE("glTF reader applies node transforms, keeps mirrored faces outward, reads embedded .gltf") {
  tinygltf::Model model = triangle_model({0, 1, 2});
  model.nodes[0].translation = {10, 0, 0};
  model.nodes[0].scale = {2, 2, -1};  // a mirror: winding must flip to keep the normal's side
  auto m = read_mesh_bytes(serialize(model, false), "t.gltf");
  REQUIRE_MESSAGE(m, error_text(m));
  CHECK(m->V.row(1) == Eigen::RowVector3d(12, 0, 0));
  CHECK(m->F.row(0) == Eigen::RowVector3i(0, 2, 1));
  CHECK_FALSE(m->has_labels());
  model.nodes[0].scale.clear();
  model.nodes[0].rotation = {0, 0, std::sqrt(0.5), std::sqrt(0.5)};  // 90° about z
  auto r = read_mesh_bytes(serialize(model, true), "t.glb");
  REQUIRE_MESSAGE(r, error_text(r));
  CHECK((r->V.row(1) - Eigen::RowVector3d(10, 1, 0)).norm() < 1e-12);
}

TEST_CASE("glTF errors name the file and the mesh, primitive and element") {
  const std::string good = serialize(triangle_model({0, 1, 2}), true);
  std::string bad_version = good;
  bad_version[4] = 3;
  check_errors({{"", "a.glb: truncated GLB (0 bytes)"},
                {"glTF", "a.glb: truncated GLB (4 bytes)"},
                {std::string(24, 'x'), "a.glb: not a GLB file"},
                {bad_version, "a.glb: GLB version 3, expected 2"},
                {good.substr(0, good.size() - 8), "a.glb: GLB header claims"},
                {serialize(triangle_model({0, 1, 99}), true), "a.glb: mesh 0 primitive 0: index 2 is 99 but POSITION has 3 vertices"},
                {serialize(triangle_model({0, 1}), true), "a.glb: mesh 0 primitive 0: 2 indices, not a multiple of 3"}},
               "a.glb");
  check_errors({{"", "a.gltf: empty file"}, {"{ not json", "a.gltf: "}}, "a.gltf");
  tinygltf::Model overrun = triangle_model({0, 1, 2});
  overrun.accessors[0].count = 4;
  check_errors({{serialize(overrun, true), "a.glb: mesh 0 primitive 0: accessor 0 of 4 elements overruns its buffer"}}, "a.glb");
}

TEST_CASE("read_mesh and write_mesh go through files by extension; errors name the path") {
  const Mesh m = labelled_octahedron();
  for (const char* ext : {".obj", ".off", ".ply", ".stl", ".glb"}) {
    const std::string path = icomp_test::output_dir() + "/io_octa" + ext;
    REQUIRE_MESSAGE(write_mesh(path, m), ext);
    auto back = read_mesh(path);
    REQUIRE_MESSAGE(back, error_text(back));
    CHECK(back->name == std::string("io_octa") + ext);
    if (std::string(ext) != ".stl") CHECK(back->F == m.F);  // STL numbers vertices by first corner
    CHECK(max_relative_corner_error(m, *back) < 1e-7);
  }
  const std::string labels = icomp_test::output_dir() + "/io_octa_labels.txt";
  REQUIRE(write_labels(labels, m));
  Mesh n = m;
  n.labels.setZero();
  REQUIRE(read_labels(labels, n));
  CHECK(n.labels == m.labels);
  const std::string nowhere = icomp_test::output_dir() + "/no/such/dir/x.off";
  CHECK(contains(error_text(write_mesh(nowhere, m)), nowhere + ": cannot open for writing"));
  CHECK(contains(error_text(read_mesh(nowhere)), nowhere + ": cannot open for reading"));
  CHECK(contains(error_text(write_mesh("x.fbx", m)), "x.fbx: unknown mesh format '.fbx'"));
  Mesh broken = m;
  broken.F(3, 1) = 17;
  CHECK(contains(error_text(write_mesh(icomp_test::output_dir() + "/broken.off", broken)), "broken.off: cannot write: octa: face 3"));
}

TEST_CASE("a .gltf file may reference a .bin beside it, but bytes in memory never reach the file system") {
  const Mesh m = labelled_octahedron();
  std::string bin;
  for (Eigen::Index i = 0; i < m.V.rows(); ++i)
    for (int c = 0; c < 3; ++c) io_detail::store_le_float(bin, static_cast<float>(m.V(i, c)));
  for (Eigen::Index f = 0; f < m.F.rows(); ++f)
    for (int c = 0; c < 3; ++c) io_detail::store_le32(bin, static_cast<uint32_t>(m.F(f, c)));
  const std::string json = R"({"asset":{"version":"2.0"},"buffers":[{"uri":"io_ext.bin","byteLength":168}],
    "bufferViews":[{"buffer":0,"byteLength":72},{"buffer":0,"byteOffset":72,"byteLength":96}],
    "accessors":[{"bufferView":0,"componentType":5126,"count":6,"type":"VEC3","min":[-1,-25000000000,-1],"max":[1.1,1,1.5]},
                 {"bufferView":1,"componentType":5125,"count":24,"type":"SCALAR"}],
    "meshes":[{"name":"octa","primitives":[{"attributes":{"POSITION":0},"indices":1}]}],
    "nodes":[{"mesh":0}],"scenes":[{"nodes":[0]}],"scene":0})";
  REQUIRE(write_file(icomp_test::output_dir() + "/io_ext.bin", bin));
  const std::string path = icomp_test::output_dir() + "/io_ext.gltf";
  REQUIRE(write_file(path, json));
  auto from_file = read_mesh(path);
  REQUIRE_MESSAGE(from_file, error_text(from_file));
  CHECK(from_file->F == m.F);
  CHECK(max_relative_corner_error(m, *from_file) < 1e-7);
  auto from_bytes = read_mesh_bytes(json, path);
  CHECK(contains(error_text(from_bytes), path + ": "));
  CHECK(contains(error_text(from_bytes), "io_ext.bin"));
}

}  // namespace icomp_tests_io
