// Mesh and label readers and writers: round trips through every format, every malformed-input case
// reports the file and the line or element, and the Labeled-PSB meshes load as closed manifolds.
#include <doctest/doctest.h>

#include <dirent.h>

#include <algorithm>
#include <chrono>
#include <string>
#include <vector>

#include "icomp/core/topology.hpp"
#define ICOMP_GLTF_IMPLEMENTATION  // this test is the one TU compiling tinygltf
#include "icomp/io/mesh_io.hpp"
#include "test_support.hpp"

using namespace icomp;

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

std::string error_of(const Status& s) { return s ? std::string("<no error>") : s.error().message; }
template <class T>
std::string error_of(const Expected<T>& e) {
  return e ? std::string("<no error>") : e.error().message;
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
  REQUIRE_MESSAGE(back, error_of(back));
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
  REQUIRE_MESSAGE(m, error_of(m));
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
    CHECK_MESSAGE(contains(error_of(s), c.expected), error_of(s), " lacks ", c.expected);
    CHECK(m.label_names == std::vector<std::string>{"top", "bottom"});  // unchanged on error
  }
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
  CHECK(contains(error_of(read_labels_bytes("0\n0\n0\n", "o.seg", n)), "o.seg: 3 labels for the 8 faces of octa"));
  CHECK(contains(error_of(read_labels_bytes("0\n0\n0\n0\n0\n0\n0\n0\n1\n", "o.seg", n)),
                 "o.seg:9: more labels than the 8 faces of octa"));
  CHECK(contains(error_of(read_labels_bytes("0\n0 1\n", "o.seg", n)), "o.seg:2: face 1: expected one label per line"));
  CHECK(contains(error_of(read_labels_bytes("0\nleg\n", "o.seg", n)), "o.seg:2: face 1: expected an integer label"));
}

TEST_CASE("all 48 Labeled-PSB meshes load with their labels as closed connected manifolds") {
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
      REQUIRE_MESSAGE(mesh, error_of(mesh));
      CHECK(mesh->name == id + ".off");
      const Status labelled = read_labels(dir + "/" + id + "_labels.txt", *mesh);
      REQUIRE_MESSAGE(labelled, error_of(labelled));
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
  for (const auto& [name, bytes] : formats) {
    CAPTURE(name);
    auto back = read_mesh_bytes(bytes, name);
    REQUIRE_MESSAGE(back, error_of(back));
    CHECK(back->V == m.V);
    CHECK(back->F == m.F);
    if (name != "t.off") CHECK(face_label_names(*back) == face_label_names(m));
  }
}

TEST_CASE("STL round trip welds corners back into the closed mesh within float precision") {
  const Mesh m = labelled_torus(12, 8);
  for (const std::string& bytes : {write_stl_binary(m), write_stl_ascii(m)}) {
    auto back = read_mesh_bytes(bytes, "t.stl");
    REQUIRE_MESSAGE(back, error_of(back));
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
  REQUIRE_MESSAGE(back, error_of(back));
  CHECK(back->num_faces() == 8);
  CHECK(back->num_vertices() == 6);
}

TEST_CASE("GLB round trip keeps positions to float precision, labels from primitive extras, colours optional") {
  const Mesh m = labelled_torus(12, 8);
  GlbWriteOptions options;
  options.vertex_colors = Eigen::MatrixXd::Constant(m.num_vertices(), 3, 0.5);
  auto bytes = write_glb_bytes(m, options);
  REQUIRE_MESSAGE(bytes, error_of(bytes));
  CHECK(bytes->substr(0, 4) == "glTF");
  auto back = read_mesh_bytes(*bytes, "t.glb");
  REQUIRE_MESSAGE(back, error_of(back));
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
}

TEST_CASE("an unlabelled mesh round-trips through GLB without inventing labels") {
  Mesh m = labelled_octahedron();
  m.labels.resize(0);
  m.label_names.clear();
  auto bytes = write_mesh_bytes(m, "o.glb");
  REQUIRE(bytes);
  auto back = read_mesh_bytes(*bytes, "o.glb");
  REQUIRE_MESSAGE(back, error_of(back));
  CHECK_FALSE(back->has_labels());
  CHECK(back->F == m.F);
}
