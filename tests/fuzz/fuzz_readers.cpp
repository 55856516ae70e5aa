// libFuzzer target for every reader of hostile input: the mesh readers (OFF, OBJ, PLY, STL, GLB,
// glTF), the label readers (Labeled-PSB _labels.txt, .seg), the collection manifest
// (collection.json) and kit.json. Any input must give a result that passes the reader's own
// invariants (validate_mesh, the manifest's and kit's documented rules, a JSON round trip) or an
// error, never a crash, a hang, undefined behaviour or an allocation the input does not pay for.
//
// One binary; the reader is chosen by -reader=NAME (or ICOMP_FUZZ_READER=NAME), NAME one of
//   off obj ply stl glb gltf labels_txt seg manifest kit_json
// or "all" (the default), which feeds every input to every reader. -write_seeds=DIR writes a
// seed corpus (DIR/<reader>/..., small valid files of each format made with the project's own
// writers and by hand) and exits; nothing binary is committed.
//
// Build (bench/fuzz_campaign.sh does this; the sanitizer build's ctest runs fuzz.<reader>):
//   clang++ -std=c++17 -g -O2 -fsanitize=fuzzer,address,undefined -fno-sanitize-recover=undefined \
//     -fno-exceptions -DJSON_NOEXCEPTION -DTINYGLTF_NOEXCEPTION -I include -I /usr/include/eigen3 \
//     tests/fuzz/fuzz_readers.cpp -o fuzz_readers
//   ./fuzz_readers -write_seeds=/tmp/seeds
//   ./fuzz_readers -reader=ply -max_len=65536 -rss_limit_mb=2048 /tmp/seeds/ply
// A finding reproduces with ./fuzz_readers -reader=NAME crash-<sha1>.
#define ICOMP_GLTF_IMPLEMENTATION
#include "icomp/assembly/kit.hpp"
#include "icomp/collection/example_files.hpp"
#include "icomp/collection/manifest.hpp"
#include "icomp/io/labels.hpp"
#include "icomp/io/mesh_io.hpp"
#include "icomp/io/safe_file_name.hpp"

#include <nlohmann/json.hpp>

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <string>
#include <string_view>
#include <vector>

namespace {

using icomp::Mesh;

// An invariant the reader promised does not hold: a finding.
[[noreturn]] void fail(const char* reader, const std::string& what) {
  std::fprintf(stderr, "fuzz_readers [%s]: %s\n", reader, what.c_str());
  std::fflush(stderr);
  std::abort();
}

#define FUZZ_CHECK(reader, cond, what) \
  do {                                 \
    if (!(cond)) fail(reader, what);   \
  } while (0)

// ---------------------------------------------------------------------------------------------
// Meshes.

void check_mesh(const char* reader, const Mesh& mesh) {
  const icomp::Status valid = icomp::validate_mesh(mesh);
  FUZZ_CHECK(reader, valid, "a mesh read without error fails validate_mesh: " + valid.error().message);
  FUZZ_CHECK(reader, mesh.labels.size() == 0 || mesh.labels.size() == mesh.F.rows(), "labels do not cover the faces");
}

// The mesh, or null; an error must say something.
void fuzz_mesh(const char* reader, std::string_view bytes, const std::string& name) {
  icomp::Expected<Mesh> mesh = icomp::read_mesh_bytes(bytes, name);
  if (!mesh) {
    FUZZ_CHECK(reader, !mesh.error().message.empty(), "an error without a message");
    return;
  }
  check_mesh(reader, *mesh);
}

// ---------------------------------------------------------------------------------------------
// Label files: read against meshes of a few face counts the input can steer (4, its number of
// lines, its number of digit runs), so a well-formed file meets a mesh it fits.

Mesh faces_mesh(int64_t nf) {
  Mesh mesh;
  mesh.name = "fuzz.off";
  mesh.V = Eigen::MatrixXd::Zero(3, 3);
  mesh.V(1, 0) = 1;
  mesh.V(2, 1) = 1;
  mesh.F.resize(static_cast<Eigen::Index>(nf), 3);
  mesh.F.col(0).setZero();
  mesh.F.col(1).setOnes();
  mesh.F.col(2).setConstant(2);
  return mesh;
}

void fuzz_labels(const char* reader, std::string_view bytes, const char* name) {
  int64_t lines = 1, digit_runs = 0;
  for (size_t i = 0; i < bytes.size(); ++i) {
    lines += bytes[i] == '\n';
    const bool digit = bytes[i] >= '0' && bytes[i] <= '9';
    digit_runs += digit && (i == 0 || !(bytes[i - 1] >= '0' && bytes[i - 1] <= '9'));
  }
  int64_t counts[] = {4, lines, digit_runs};
  std::sort(std::begin(counts), std::end(counts));
  const bool seg = std::string_view(name).size() >= 4 && std::string_view(name).substr(std::strlen(name) - 4) == ".seg";
  for (size_t k = 0; k < 3; ++k) {
    if (k > 0 && counts[k] == counts[k - 1]) continue;
    const int64_t nf = std::min<int64_t>(counts[k], 1 << 17);
    Mesh mesh = faces_mesh(nf);
    mesh.labels = Eigen::VectorXi::Constant(static_cast<Eigen::Index>(nf), 0);  // what an error must leave
    mesh.label_names = {"before"};
    const icomp::Status read = icomp::read_labels_bytes(bytes, name, mesh);
    if (!read) {
      FUZZ_CHECK(reader, !read.error().message.empty(), "an error without a message");
      FUZZ_CHECK(reader, mesh.label_names == std::vector<std::string>{"before"} && mesh.labels.size() == nf &&
                             (mesh.labels.array() == 0).all(),
                 "a failed read changed the mesh's labels");
      continue;
    }
    check_mesh(reader, mesh);
    FUZZ_CHECK(reader, mesh.labels.size() == nf, "a label file read without error leaves faces unlabelled");
    for (const std::string& n : mesh.label_names) {
      const std::string why = icomp::label_name_problem(n);
      FUZZ_CHECK(reader, why.empty(), "a label name the reader let through: " + why);
    }
    if (seg)
      for (size_t i = 1; i < mesh.label_names.size(); ++i)
        FUZZ_CHECK(reader, std::stoll(mesh.label_names[i - 1]) < std::stoll(mesh.label_names[i]),
                   ".seg label names are not distinct increasing integers");
  }
}

// ---------------------------------------------------------------------------------------------
// collection.json: what parse_manifest returns holds to its documented rules, and survives
// manifest_json and a second parse unchanged in every field manifest_json writes.

bool finite_direction(const Eigen::Vector3d& d) {
  if (!d.allFinite() || !(d.norm() > 1e-12)) return false;
  const Eigen::Vector3d u = d.normalized();
  return u.allFinite() && std::abs(u.norm() - 1) < 1e-9;
}

void check_weights(const char* reader, const std::map<std::string, double>& weights) {
  for (const auto& [label, w] : weights)
    FUZZ_CHECK(reader, icomp::is_vertex_weight(w), "region weight of '" + icomp::shown_name(label) + "' is not finite >= 0");
}

void check_manifest_fields(const char* reader, const icomp::Manifest& m) {
  FUZZ_CHECK(reader, !m.meshes.empty(), "a manifest without meshes");
  for (const icomp::ManifestMesh& e : m.meshes) {
    FUZZ_CHECK(reader, !e.mesh.empty(), "an empty mesh file name");
    FUZZ_CHECK(reader, e.weight >= 0 && e.weight <= 1, "a weight outside [0, 1]");
    FUZZ_CHECK(reader, e.vertex_weights.empty() || e.region_weights.empty(), "both vertex_weights and region_weights");
    if (e.transform) {
      FUZZ_CHECK(reader, e.transform->allFinite(), "a transform with a non-finite entry");
      FUZZ_CHECK(reader, e.transform->row(3) == Eigen::RowVector4d(0, 0, 0, 1), "a transform that is not affine");
    }
    check_weights(reader, e.region_weights);
  }
  check_weights(reader, m.options.region_weights);
  FUZZ_CHECK(reader, m.options.common_size >= icomp::kMinCommonSize && m.options.common_size <= icomp::kMaxCommonSize,
             "common_size out of range");
  FUZZ_CHECK(reader, m.options.tiny_patch_faces >= 0, "negative tiny_patch_faces");
  const auto& frame = m.options.frame;
  if (frame.up) FUZZ_CHECK(reader, finite_direction(*frame.up), "\"up\" has no direction (zero or not finite once normalized)");
  if (frame.front) FUZZ_CHECK(reader, finite_direction(*frame.front), "\"front\" has no direction (zero or not finite once normalized)");
  if (frame.up && frame.front)
    FUZZ_CHECK(reader, std::abs(frame.up->normalized().dot(frame.front->normalized())) <= 0.99, "\"up\" and \"front\" are parallel");
}

void fuzz_manifest(const char* reader, std::string_view text) {
  icomp::Expected<icomp::Manifest> m = icomp::parse_manifest(text, "collection.json");
  if (!m) {
    FUZZ_CHECK(reader, !m.error().message.empty(), "an error without a message");
    return;
  }
  check_manifest_fields(reader, *m);
  const std::string again_text = icomp::manifest_json(*m);
  icomp::Expected<icomp::Manifest> again = icomp::parse_manifest(again_text, "again.json");
  FUZZ_CHECK(reader, again.has_value(), "manifest_json of a parsed manifest does not parse: " +
                                            (again ? std::string() : again.error().message) + "\n" + again_text);
  const icomp::Manifest& a = *m;
  const icomp::Manifest& b = *again;
  FUZZ_CHECK(reader, a.meshes.size() == b.meshes.size(), "round trip: mesh count");
  for (size_t i = 0; i < a.meshes.size(); ++i) {
    const icomp::ManifestMesh &x = a.meshes[i], &y = b.meshes[i];
    FUZZ_CHECK(reader, x.mesh == y.mesh && x.labels == y.labels && x.weight == y.weight &&
                           x.vertex_weights == y.vertex_weights && x.region_weights == y.region_weights &&
                           x.transform.has_value() == y.transform.has_value() && (!x.transform || *x.transform == *y.transform),
               "round trip: meshes[" + std::to_string(i) + "] differs");
  }
  const icomp::CollectionOptions &o = a.options, &p = b.options;
  FUZZ_CHECK(reader, o.name == p.name && o.label_renames == p.label_renames && o.label_merges == p.label_merges &&
                         o.slots == p.slots && o.optional_slots == p.optional_slots && o.missing_labels == p.missing_labels &&
                         o.region_weights == p.region_weights,
             "round trip: the collection options differ");
  FUZZ_CHECK(reader, o.frame.up.has_value() == p.frame.up.has_value() && (!o.frame.up || *o.frame.up == *p.frame.up) &&
                         o.frame.front.has_value() == p.frame.front.has_value() &&
                         (!o.frame.front || *o.frame.front == *p.frame.front),
             "round trip: up / front differ");
}

// ---------------------------------------------------------------------------------------------
// kit.json: references resolve, connector kinds and numbers are as documented, the kit's own
// queries run on it, and kit_manifest_json gives it back unchanged.

bool same_kit(const icomp::Kit& a, const icomp::Kit& b) {
  if (a.name != b.name || a.clearance_mm != b.clearance_mm || a.meshes != b.meshes || a.slots.size() != b.slots.size() ||
      a.borders.size() != b.borders.size() || a.components.size() != b.components.size())
    return false;
  for (size_t i = 0; i < a.slots.size(); ++i)
    if (a.slots[i].name != b.slots[i].name || a.slots[i].label != b.slots[i].label ||
        a.slots[i].instance != b.slots[i].instance || a.slots[i].optional != b.slots[i].optional)
      return false;
  for (size_t i = 0; i < a.borders.size(); ++i) {
    const icomp::KitBorder &x = a.borders[i], &y = b.borders[i];
    if (x.name != y.name || x.slot_a != y.slot_a || x.slot_b != y.slot_b || x.male_slot != y.male_slot ||
        x.connector.kind != y.connector.kind || x.connector.size_mm != y.connector.size_mm ||
        x.connector.length_mm != y.connector.length_mm || x.common_loop.rows() != y.common_loop.rows() ||
        (x.common_loop.size() && x.common_loop != y.common_loop))
      return false;
  }
  for (size_t i = 0; i < a.components.size(); ++i) {
    const icomp::KitComponent &x = a.components[i], &y = b.components[i];
    if (x.id != y.id || x.mesh != y.mesh || x.slot != y.slot || x.files != y.files || x.volume_mm3 != y.volume_mm3 ||
        x.connections.size() != y.connections.size())
      return false;
    for (size_t k = 0; k < x.connections.size(); ++k)
      if (x.connections[k].border != y.connections[k].border || x.connections[k].role != y.connections[k].role ||
          x.connections[k].frame != y.connections[k].frame)
        return false;
  }
  return true;
}

void fuzz_kit(const char* reader, std::string_view text) {
  icomp::Expected<icomp::Kit> parsed = icomp::parse_kit_manifest(std::string(text), "kit.json");
  if (!parsed) {
    FUZZ_CHECK(reader, !parsed.error().message.empty(), "an error without a message");
    return;
  }
  const icomp::Kit& kit = *parsed;
  FUZZ_CHECK(reader, std::isfinite(kit.clearance_mm), "clearance_mm not finite");
  int optional = 0;
  for (const icomp::KitSlot& s : kit.slots) optional += s.optional;
  FUZZ_CHECK(reader, optional <= icomp::kMaxOptionalSlots, "more optional slots than kMaxOptionalSlots");
  for (const icomp::KitBorder& b : kit.borders) {
    FUZZ_CHECK(reader, kit.slot_index(b.slot_a) >= 0 && kit.slot_index(b.slot_b) >= 0, "a border names an unknown slot");
    const std::string& k = b.connector.kind;
    FUZZ_CHECK(reader, k.empty() || k == "prism" || k == "peg" || k == "pin" || k == "magnet", "an unknown connector kind");
    FUZZ_CHECK(reader, std::isfinite(b.connector.size_mm) && b.connector.size_mm >= 0 && std::isfinite(b.connector.length_mm) &&
                           b.connector.length_mm >= 0,
               "connector size or length not a finite number >= 0");
    FUZZ_CHECK(reader, b.common_loop.size() == 0 || (b.common_loop.cols() == 3 && b.common_loop.allFinite()),
               "a common loop that is not finite K by 3");
  }
  for (const icomp::KitComponent& c : kit.components) {
    FUZZ_CHECK(reader, kit.slot_index(c.slot) >= 0, "a component of an unknown slot");
    FUZZ_CHECK(reader, std::isfinite(c.volume_mm3), "volume_mm3 not finite");
    for (const icomp::KitConnection& k : c.connections) {
      FUZZ_CHECK(reader, kit.border_index(k.border) >= 0, "a connection on an unknown border");
      FUZZ_CHECK(reader, k.frame.allFinite(), "a connection frame that is not finite");
    }
    // What kit_from_files / read_kit do with the file names before opening any.
    for (const auto& [format, path] : c.files) (void)icomp::is_contained_relative_path(path);
  }
  // The queries the CLI and the page run on a kit they read.
  const std::vector<std::string> missing = icomp::missing_required_frames(kit);
  FUZZ_CHECK(reader, missing.size() == kit.components.size(), "missing_required_frames: one entry per component");
  // count_combinations visits 2^optional slot sets: run it where that stays cheap per input.
  const double work = std::ldexp(1.0, optional) * double(kit.slots.size() + kit.borders.size() + kit.components.size() + 1);
  if (work < 2e5) {
    (void)icomp::count_combinations(kit);
    (void)icomp::kit_invariant_problem(kit);
  }
  const std::string again_text = icomp::kit_manifest_json(kit).dump(1);
  icomp::Expected<icomp::Kit> again = icomp::parse_kit_manifest(again_text, "again.json");
  FUZZ_CHECK(reader, again.has_value(), "kit_manifest_json of a parsed kit does not parse: " +
                                            (again ? std::string() : again.error().message));
  FUZZ_CHECK(reader, same_kit(kit, *again), "round trip: kit_manifest_json and parse_kit_manifest change the kit");
}

// ---------------------------------------------------------------------------------------------
// The readers by name.

enum class Reader { All, Off, Obj, Ply, Stl, Glb, Gltf, LabelsTxt, Seg, Manifest, KitJson };

struct ReaderName {
  Reader reader;
  const char* name;
};
constexpr ReaderName kReaders[] = {{Reader::Off, "off"},         {Reader::Obj, "obj"},           {Reader::Ply, "ply"},
                                   {Reader::Stl, "stl"},         {Reader::Glb, "glb"},           {Reader::Gltf, "gltf"},
                                   {Reader::LabelsTxt, "labels_txt"}, {Reader::Seg, "seg"},       {Reader::Manifest, "manifest"},
                                   {Reader::KitJson, "kit_json"}, {Reader::All, "all"}};

Reader g_reader = Reader::All;

void run(Reader r, std::string_view bytes) {
  switch (r) {
    case Reader::Off: return fuzz_mesh("off", bytes, "fuzz.off");
    case Reader::Obj: return fuzz_mesh("obj", bytes, "fuzz.obj");
    case Reader::Ply: return fuzz_mesh("ply", bytes, "fuzz.ply");
    case Reader::Stl: return fuzz_mesh("stl", bytes, "fuzz.stl");
    case Reader::Glb: return fuzz_mesh("glb", bytes, "fuzz.glb");
    case Reader::Gltf: return fuzz_mesh("gltf", bytes, "fuzz.gltf");
    case Reader::LabelsTxt: return fuzz_labels("labels_txt", bytes, "fuzz_labels.txt");
    case Reader::Seg: return fuzz_labels("seg", bytes, "fuzz.seg");
    case Reader::Manifest: return fuzz_manifest("manifest", bytes);
    case Reader::KitJson: return fuzz_kit("kit_json", bytes);
    case Reader::All:
      for (const ReaderName& n : kReaders)
        if (n.reader != Reader::All) run(n.reader, bytes);
      return;
  }
}

// ---------------------------------------------------------------------------------------------
// The seed corpus.

Mesh tetrahedron() {
  Mesh m;
  m.name = "tetra";
  m.V.resize(4, 3);
  m.V << 0, 0, 0, 1, 0, 0, 0, 1, 0, 0, 0, 1;
  m.F.resize(4, 3);
  m.F << 0, 2, 1, 0, 1, 3, 0, 3, 2, 1, 2, 3;
  m.labels.resize(4);
  m.labels << 0, 0, 1, 1;
  m.label_names = {"body", "head"};
  return m;
}

Mesh cube() {
  Mesh m;
  m.name = "cube";
  m.V.resize(8, 3);
  for (int i = 0; i < 8; ++i) m.V.row(i) << (i & 1), (i >> 1) & 1, (i >> 2) & 1;
  m.F.resize(12, 3);
  m.F << 0, 2, 1, 1, 2, 3, 4, 5, 6, 5, 7, 6, 0, 1, 4, 1, 5, 4, 2, 6, 3, 3, 6, 7, 0, 4, 2, 2, 4, 6, 1, 3, 5, 3, 7, 5;
  m.labels.resize(12);
  m.labels << 0, 0, 1, 1, 2, 2, 2, 2, 0, 0, 1, 1;
  m.label_names = {"seat", "leg", "back.left"};
  return m;
}

std::string base64(const std::string& in) {
  static const char* t = "ABCDEFGHIJKLMNOPQRSTUVWXYZabcdefghijklmnopqrstuvwxyz0123456789+/";
  std::string out;
  size_t i = 0;
  for (; i + 2 < in.size(); i += 3) {
    const uint32_t v = uint32_t(uint8_t(in[i])) << 16 | uint32_t(uint8_t(in[i + 1])) << 8 | uint8_t(in[i + 2]);
    for (int k = 3; k >= 0; --k) out += t[(v >> (6 * k)) & 63];
  }
  if (i < in.size()) {
    const uint32_t v = uint32_t(uint8_t(in[i])) << 16 | (i + 1 < in.size() ? uint32_t(uint8_t(in[i + 1])) << 8 : 0);
    out += t[(v >> 18) & 63];
    out += t[(v >> 12) & 63];
    out += i + 1 < in.size() ? t[(v >> 6) & 63] : '=';
    out += '=';
  }
  return out;
}

// A .glb's JSON with its binary chunk as a data: URI: the same model as a self-contained .gltf.
std::string glb_to_gltf(const std::string& glb) {
  auto le32 = [&](size_t at) { return uint32_t(icomp::io_detail::load_le32(glb.data() + at)); };
  const uint32_t json_length = le32(12);
  nlohmann::json j = nlohmann::json::parse(glb.substr(20, json_length), nullptr, false);
  const size_t bin_at = 20 + json_length;
  if (j.is_discarded() || bin_at + 8 > glb.size()) return {};
  const std::string bin = glb.substr(bin_at + 8, le32(bin_at));
  j["buffers"][0]["uri"] = "data:application/octet-stream;base64," + base64(bin);
  return j.dump(1);
}

std::string ply_big_endian_tetra() {
  std::string out =
      "ply\nformat binary_big_endian 1.0\ncomment label 0 body\ncomment label 7 head\nelement vertex 4\n"
      "property float x\nproperty float y\nproperty float z\nelement face 4\n"
      "property list uchar int vertex_indices\nproperty int label\nend_header\n";
  auto be32 = [&](uint32_t v) {
    for (int k = 3; k >= 0; --k) out += char((v >> (8 * k)) & 0xff);
  };
  const float V[4][3] = {{0, 0, 0}, {1, 0, 0}, {0, 1, 0}, {0, 0, 1}};
  for (const auto& v : V)
    for (float x : v) {
      uint32_t u;
      std::memcpy(&u, &x, 4);
      be32(u);
    }
  const int F[4][4] = {{0, 2, 1, 0}, {0, 1, 3, 0}, {0, 3, 2, 7}, {1, 2, 3, 7}};
  for (const auto& f : F) {
    out += char(3);
    for (int k = 0; k < 3; ++k) be32(uint32_t(f[k]));
    be32(uint32_t(f[3]));
  }
  return out;
}

icomp::Kit seed_kit() {
  icomp::Kit kit;
  kit.name = "animals";
  kit.clearance_mm = 0.15;
  kit.slots = {{"torso", "torso", "", false}, {"head", "head", "", false}, {"tail", "tail", "", true},
               {"leg.front_left", "leg", "front_left", false}, {"leg.front_right", "leg", "front_right", true}};
  const char* kinds[] = {"prism", "peg", "pin", "magnet"};
  for (int b = 0; b < 4; ++b) {
    icomp::KitBorder border;
    border.slot_a = kit.slots[static_cast<size_t>(b + 1)].name;
    border.slot_b = "torso";
    border.name = border.slot_a + "|torso";
    border.connector.kind = kinds[b];
    border.connector.size_mm = 4 + b;
    border.connector.length_mm = b >= 2 ? 3.5 : 0;
    border.male_slot = b < 2 ? "torso" : "";
    border.common_loop.resize(4, 3);
    border.common_loop << 1, 0, 0, 0, 1, 0, -1, 0, 0, 0, -1, 0.5;
    kit.borders.push_back(border);
  }
  for (const char* mesh : {"381", "cat"}) {
    kit.meshes.push_back(mesh);
    for (const icomp::KitSlot& s : kit.slots) {
      icomp::KitComponent c;
      c.mesh = mesh;
      c.slot = s.name;
      c.id = std::string(mesh) + "/" + s.name;
      const std::string stem = "components/" + std::string(mesh) + "_" + icomp::safe_file_name(s.name);
      c.files = {{"stl", stem + ".stl"}, {"glb", stem + ".glb"}, {"3mf", stem + ".3mf"}};
      c.volume_mm3 = 1234.5;
      for (const icomp::KitBorder& b : kit.borders) {
        if (b.slot_a != s.name && b.slot_b != s.name) continue;
        if (std::string(mesh) == "cat" && b.slot_a == "tail") continue;  // a torso without a tail cap
        icomp::KitConnection k;
        k.border = b.name;
        k.role = b.connector.kind == "pin" ? "pin_hole"
                 : b.connector.kind == "magnet" ? (b.slot_a == s.name ? "magnet_north" : "magnet_south")
                 : b.male_slot == s.name ? "male" : "female";
        k.frame(0, 3) = 1.5;
        k.frame(2, 3) = -2;
        c.connections.push_back(k);
      }
      kit.components.push_back(c);
    }
  }
  return kit;
}

// Why the reader refuses a seed ("" when it reads it): every seed is a file the reader accepts.
// faces: the mesh a label file belongs to.
std::string seed_problem(std::string_view reader, const std::string& name, const std::string& bytes, int64_t faces) {
  if (reader == "labels_txt" || reader == "seg") {
    Mesh mesh = faces_mesh(faces);
    const icomp::Status s = icomp::read_labels_bytes(bytes, name, mesh);
    return s ? std::string() : s.error().message;
  }
  if (reader == "manifest") {
    const auto m = icomp::parse_manifest(bytes, name);
    return m ? std::string() : m.error().message;
  }
  if (reader == "kit_json") {
    const auto k = icomp::parse_kit_manifest(bytes, name);
    return k ? std::string() : k.error().message;
  }
  const auto mesh = icomp::read_mesh_bytes(bytes, name);
  return mesh ? std::string() : mesh.error().message;
}

struct SeedWriter {
  std::filesystem::path root;
  int failures = 0;
  void put(const char* reader, const std::string& name, const std::string& bytes, int64_t faces = 0) {
    if (const std::string why = seed_problem(reader, name, bytes, faces); !why.empty()) {
      std::fprintf(stderr, "seed %s/%s is refused: %s\n", reader, name.c_str(), why.c_str());
      ++failures;
    }
    const std::filesystem::path dir = root / reader;
    std::filesystem::create_directories(dir);
    std::ofstream out(dir / name, std::ios::binary);
    out.write(bytes.data(), static_cast<std::streamsize>(bytes.size()));
    if (!out) ++failures;
  }
  template <class T>
  void put(const char* reader, const std::string& name, const icomp::Expected<T>& bytes) {
    if (bytes) put(reader, name, *bytes);
    else {
      std::fprintf(stderr, "seed %s/%s: %s\n", reader, name.c_str(), bytes.error().message.c_str());
      ++failures;
    }
  }
};

// Writes DIR/<reader>/<seed> for every reader; returns the process exit code.
int write_seeds(const std::string& dir) {
  std::error_code ec;
  std::filesystem::remove_all(dir, ec);
  SeedWriter w{dir};
  std::vector<Mesh> meshes = {tetrahedron(), cube()};
  // Two creatures of the built-in example on a coarse grid: real labelled meshes of a few hundred faces.
  icomp::ExampleOptions example;
  example.count = 2;
  example.cell_size = 0.3;
  example.relax_iterations = 2;
  example.min_patch_faces = 2;
  if (icomp::Expected<std::vector<Mesh>> creatures = icomp::example_creatures(example))
    for (Mesh& m : *creatures) meshes.push_back(std::move(m));
  else {
    std::fprintf(stderr, "seed creatures: %s\n", creatures.error().message.c_str());
    ++w.failures;
  }
  for (const Mesh& m : meshes) {
    const std::string& n = m.name;
    Mesh unlabelled = m;
    unlabelled.labels.resize(0);
    unlabelled.label_names.clear();
    w.put("off", n + ".off", icomp::write_off_bytes(m));
    w.put("obj", n + ".obj", icomp::write_obj_bytes(m));
    w.put("obj", n + "_plain.obj", icomp::write_obj_bytes(unlabelled));
    w.put("ply", n + ".ply", icomp::write_ply_binary(m));
    w.put("ply", n + "_ascii.ply", icomp::write_ply_ascii(m));
    w.put("stl", n + ".stl", icomp::write_stl_binary(m));
    w.put("stl", n + "_ascii.stl", icomp::write_stl_ascii(m));
    const icomp::Expected<std::string> glb = icomp::write_glb_bytes(m);
    w.put("glb", n + ".glb", glb);
    if (glb) w.put("gltf", n + ".gltf", glb_to_gltf(*glb));
    icomp::GlbWriteOptions nodes;
    nodes.node_per_label = true;
    const icomp::Expected<std::string> glb_nodes = icomp::write_glb_bytes(m, nodes);
    w.put("glb", n + "_nodes.glb", glb_nodes);
    if (glb_nodes) w.put("gltf", n + "_nodes.gltf", glb_to_gltf(*glb_nodes));
    icomp::GlbWriteOptions colours;
    colours.vertex_colors = Eigen::MatrixXd::Constant(m.V.rows(), 4, 0.5);
    w.put("glb", n + "_colours.glb", icomp::write_glb_bytes(m, colours));
    w.put("labels_txt", n + "_labels.txt", icomp::write_psb_labels_bytes(m), m.F.rows());
    w.put("seg", n + ".seg", icomp::write_seg_bytes(m), m.F.rows());
  }
  // By hand: the variants the writers do not make.
  w.put("off", "coff_quads.off",
        "# a comment\nCOFF\n8 6 12\n0 0 0 255 0 0 255\n1 0 0 0 255 0 255\n0 1 0 0 0 255 255\n1 1 0 1 1 1 1\n"
        "0 0 1 9 9 9 9\n1 0 1 9 9 9 9\n0 1 1 9 9 9 9\n1 1 1 9 9 9 9\n4 0 2 3 1\n4 4 5 7 6\n4 0 1 5 4\n"
        "4 2 6 7 3\n4 0 4 6 2\n4 1 3 7 5 0.5 0.5 0.5\n");
  w.put("off", "noff.off", "NOFF\n3 1 0\n0 0 0 0 0 1\n1e0 0 0 0 0 1\n0 -1.5e-3 0 0 0 1\n3 0 1 2\n");
  w.put("obj", "indices.obj",
        "# vt vn and negative indices\nmtllib x.mtl\no thing\nv 0 0 0\nv 1 0 0\nv 0 1 0\nv 0 0 1\nvt 0 0\nvn 0 0 1\n"
        "g body\nusemtl red\nf 1/1/1 3/1/1 2/1/1\nf -4//1 -3//1 -1//1\ng head\nf 1 4 3\ns off\nf 2 3 4\n\n"
        "v 1 1 0\no other\nusemtl blue\nf 1 2 5 3\n");
  w.put("ply", "big_endian.ply", ply_big_endian_tetra());
  w.put("ply", "ascii_extra.ply",
        "ply\nformat ascii 1.0\nobj_info made by hand\ncomment label 1 leg\nelement vertex 4\nproperty double x\n"
        "property double y\nproperty double z\nproperty uchar red\nelement face 2\nproperty list uint8 uint32 vertex_index\n"
        "property short label\nproperty list uchar float texcoord\nelement edge 1\nproperty int vertex1\nproperty int vertex2\n"
        "end_header\n0 0 0 1\n1 0 0 2\n0 1 0 3\n1 1 0 4\n3 0 1 2 1 2 0.5 0.5\n4 0 1 3 2 -1 0\n0 1\n");
  w.put("stl", "solids.stl",
        "solid a\nfacet normal 0 0 1\nouter loop\nvertex 0 0 0\nvertex 1 0 0\nvertex 0 1 0\nendloop\nendfacet\nendsolid a\n"
        "solid b\nfacet normal 0 0 1\nouter loop\nvertex 1 0 0\nvertex 1 1 0\nvertex 0 1 0\nendloop\nendfacet\nendsolid b\n");
  w.put("labels_txt", "grouped_labels.txt", "leg\n1 2\n\nhead\n3\nleg\n4\n", 4);
  w.put("seg", "negative.seg", "-1\n7\n7\n2147483647\n", 4);
  // Manifests: the example's, one of every field through manifest_json, and the other spellings by hand.
  if (icomp::Expected<icomp::FileSet> files = icomp::example_collection_files(example))
    for (const icomp::FileEntry& f : *files)
      if (f.path == "collection.json") w.put("manifest", "example.json", f.bytes);
  icomp::Manifest m;
  m.options.name = "animals";
  for (int i = 0; i < 3; ++i) {
    icomp::ManifestMesh e;
    e.mesh = "m" + std::to_string(i) + (i == 2 ? ".obj" : ".off");
    if (i == 0) e.labels = "m0_labels.txt";
    if (i == 1) {
      e.weight = 0.5;
      e.transform = Eigen::Matrix4d::Identity();
      (*e.transform)(0, 3) = 2.5;
      e.vertex_weights = "m1_weights.txt";
    }
    if (i == 2) e.region_weights = {{"leg", 0.25}};
    m.meshes.push_back(e);
  }
  m.options.label_renames = {{"arm", "leg"}};
  m.options.label_merges = {{"ear", "head"}};
  m.options.slots = {"torso", "head", "leg.front_left", "tail"};
  m.options.optional_slots = {"tail"};
  m.options.missing_labels = {{"tail", icomp::MissingLabel::Optional}, {"ear", icomp::MissingLabel::Merge}};
  m.options.region_weights = {{"head", 2}};
  m.options.frame.up = Eigen::Vector3d(0, 1, 0);
  m.options.frame.front = Eigen::Vector3d(0, 0, 1);
  w.put("manifest", "every_field.json", icomp::manifest_json(m));
  w.put("manifest", "by_hand.json",
        "{\"version\": 1, \"name\": \"chairs\", \"meshes\": [\"a.ply\", {\"mesh\": \"b.stl\", \"labels\": \"b.seg\", "
        "\"transform\": [1,0,0,0, 0,1,0,0, 0,0,1,0, 0,0,0,1]}],\n \"slots\": [\"seat\", {\"name\": \"arm\", \"optional\": true}],"
        " \"missing\": {\"arm\": \"leave_out\"}, \"up\": \"+Z\", \"front\": \"-x\",\n \"options\": {\"align\": false, "
        "\"reference\": \"a.ply\", \"common_size\": 2.5, \"tiny_patch_faces\": 0, \"merge_missing_labels\": false, "
        "\"keep_matched_instances\": true}}\n");
  // Kits: every connector kind and optional slots; one from before connector kinds and clearance.
  const icomp::Kit kit = seed_kit();
  w.put("kit_json", "kit.json", icomp::kit_manifest_json(kit).dump(1) + "\n");
  nlohmann::json old = icomp::kit_manifest_json(kit);
  old.erase("clearance_mm");
  for (auto& b : old["borders"]) b.erase("connector");
  w.put("kit_json", "old_kit.json", old.dump() + "\n");
  w.put("kit_json", "small_kit.json",
        "{\"format\": \"icomp-kit\", \"version\": 1, \"units\": \"mm\", \"name\": \"x\", \"clearance_mm\": -0.1,\n"
        " \"slots\": [{\"name\": \"a\", \"label\": \"a\", \"instance\": \"\"}, {\"name\": \"b\", \"label\": \"b\", "
        "\"instance\": \"\", \"optional\": true}],\n \"borders\": [{\"name\": \"a|b\", \"slot_a\": \"a\", \"slot_b\": \"b\", "
        "\"male_slot\": \"\", \"connector\": null, \"common_loop\": []}],\n \"meshes\": [{\"name\": \"m\"}],\n \"components\": "
        "[{\"id\": \"m/a\", \"mesh\": \"m\", \"slot\": \"a\", \"files\": {\"stl\": \"../a.stl\"}, \"connections\": "
        "[{\"border\": \"a|b\", \"role\": \"none\", \"frame\": [1,0,0,0,0,1,0,0,0,0,1,0,0,0,0,1]}]}]}\n");
  if (w.failures) std::fprintf(stderr, "write_seeds: %d seeds could not be made\n", w.failures);
  size_t count = 0;
  for (const auto& e : std::filesystem::recursive_directory_iterator(dir)) count += e.is_regular_file();
  std::fprintf(stderr, "write_seeds: %zu seeds in %s\n", count, dir.c_str());
  return w.failures ? 1 : 0;
}

}  // namespace

extern "C" int LLVMFuzzerInitialize(int* argc, char*** argv) {
  // Our flags are taken out of argv so libFuzzer does not warn about them; the reader goes into the
  // environment so -fork / -jobs children run the same one.
  const char* chosen = std::getenv("ICOMP_FUZZ_READER");
  std::string seeds;
  int kept = 0;
  for (int i = 0; i < *argc; ++i) {
    const std::string_view arg = (*argv)[i];
    if (i > 0 && arg.substr(0, 8) == "-reader=") chosen = (*argv)[i] + 8;
    else if (i > 0 && arg.substr(0, 13) == "-write_seeds=") seeds = std::string(arg.substr(13));
    else (*argv)[kept++] = (*argv)[i];
  }
  *argc = kept;
  (*argv)[kept] = nullptr;
  if (!seeds.empty()) std::exit(write_seeds(seeds));
  if (chosen && *chosen) {
    bool known = false;
    for (const ReaderName& n : kReaders)
      if (std::string_view(chosen) == n.name) {
        g_reader = n.reader;
        known = true;
      }
    if (!known) {
      std::fprintf(stderr, "fuzz_readers: unknown reader '%s' (off obj ply stl glb gltf labels_txt seg manifest kit_json all)\n",
                   chosen);
      std::exit(2);
    }
    setenv("ICOMP_FUZZ_READER", chosen, 1);
  }
  return 0;
}

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  run(g_reader, std::string_view(reinterpret_cast<const char*>(data), size));
  return 0;
}
