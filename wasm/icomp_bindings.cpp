// embind bindings: icomp's public API for JavaScript, names mirroring the C++ functions
// (read_mesh_bytes → readMeshBytes, build_kit → buildKit). Bytes cross as Uint8Array; a "file set"
// is an array of {name, bytes}. An icomp::Error becomes a thrown JavaScript Error with the same
// message. Collections arrive as file sets and are laid out in the module's in-memory file system,
// so the exact loader the CLI uses reads them.
#include <emscripten/bind.h>
#include <emscripten/val.h>

#include <nlohmann/json.hpp>

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <cstdio>
#include <map>
#include <string>
#include <sys/stat.h>
#include <vector>

#define ICOMP_GLTF_IMPLEMENTATION
#include "icomp/io/gltf.hpp"

#include "icomp/assembly/assemble.hpp"
#include "icomp/assembly/chimera_report.hpp"
#include "icomp/assembly/print_plate.hpp"
#include "icomp/build_options_json.hpp"
#include "icomp/collection/collection_report.hpp"
#include "icomp/collection/example_files.hpp"
#include "icomp/collection/load_collection.hpp"
#include "icomp/icomp.hpp"
#include "icomp/io/kit_io.hpp"
#include "icomp/io/mesh_io.hpp"
#include "icomp/pipeline.hpp"

using emscripten::val;

namespace {

[[noreturn]] void throw_js_error(const icomp::Error& error) {
  val::global("Error").new_(val(error.message)).throw_();
}

template <class T>
T value_or_throw(icomp::Expected<T> result) {
  if (!result) throw_js_error(result.error());
  return std::move(*result);
}

void ok_or_throw(const icomp::Status& status) {
  if (!status) throw_js_error(status.error());
}

std::string bytes_from_js(const val& bytes) {
  const size_t n = bytes["length"].as<size_t>();
  std::string out(n, '\0');
  val view(emscripten::typed_memory_view(n, reinterpret_cast<unsigned char*>(out.data())));
  view.call<void>("set", bytes);
  return out;
}

val bytes_to_js(const std::string& bytes) {
  val out = val::global("Uint8Array").new_(bytes.size());
  out.call<void>("set", val(emscripten::typed_memory_view(bytes.size(),
                                                          reinterpret_cast<const unsigned char*>(bytes.data()))));
  return out;
}

std::vector<icomp::FileEntry> files_from_js(const val& file_set) {
  std::vector<icomp::FileEntry> files;
  const unsigned n = file_set["length"].as<unsigned>();
  for (unsigned i = 0; i < n; ++i) {
    const val f = file_set[i];
    files.push_back({f["name"].as<std::string>(), bytes_from_js(f["bytes"])});
  }
  return files;
}

val files_to_js(const std::vector<icomp::FileEntry>& files) {
  val out = val::array();
  for (const icomp::FileEntry& f : files) {
    val entry = val::object();
    entry.set("name", f.path);
    entry.set("bytes", bytes_to_js(f.bytes));
    out.call<void>("push", entry);
  }
  return out;
}

// Lays a file set out in a fresh folder of the in-memory file system; returns the folder.
std::string stage_files(const std::vector<icomp::FileEntry>& files) {
  static int counter = 0;
  const std::string dir = "/input-" + std::to_string(++counter);
  ::mkdir(dir.c_str(), 0755);
  for (const icomp::FileEntry& f : files) {
    const size_t slash = f.path.find_last_of('/');
    const std::string name = slash == std::string::npos ? f.path : f.path.substr(slash + 1);
    if (name.empty() || name == "." || name == "..")
      throw_js_error(icomp::make_error(icomp::ErrorCode::InvalidArgument, "file set: \"" + f.path + "\" is not a file name"));
    ok_or_throw(icomp::write_file(dir + "/" + name, f.bytes));
  }
  return dir;
}

std::string version() { return "icomp 0.1.0"; }

// {name, vertices, faces, labels: [...], closed_manifold, genus, self_crossings, problems}
std::string read_mesh_info(const val& bytes, const std::string& filename) {
  const icomp::Mesh mesh = value_or_throw(icomp::read_mesh_bytes(bytes_from_js(bytes), filename));
  const icomp::ManifoldReport report = icomp::check_manifold(mesh, icomp::build_topology(mesh));
  nlohmann::json j = {{"name", mesh.name},
                      {"vertices", mesh.num_vertices()},
                      {"faces", mesh.num_faces()},
                      {"labels", mesh.label_names},
                      {"closed_manifold", report.is_closed_manifold()},
                      {"genus", report.is_closed_manifold() ? report.genus() : -1},
                      {"self_crossings", icomp::edge_face_crossings(mesh.V, mesh.F).size()},
                      {"problems", report.describe(mesh.name)}};
  return j.dump();
}

// The mesh in `bytes` re-encoded in the format of `to_filename`.
val convert_mesh(const val& bytes, const std::string& filename, const std::string& to_filename) {
  const icomp::Mesh mesh = value_or_throw(icomp::read_mesh_bytes(bytes_from_js(bytes), filename));
  return bytes_to_js(value_or_throw(icomp::write_mesh_bytes(mesh, to_filename)));
}

val example_collection(int count, double seed) {
  icomp::ExampleOptions options;
  options.count = count;
  options.seed = static_cast<uint64_t>(seed);
  return files_to_js(value_or_throw(icomp::example_collection_files(options)));
}

icomp::Collection load_staged(const val& file_set, const icomp::Progress& progress = {}) {
  const std::string dir = stage_files(files_from_js(file_set));
  return value_or_throw(icomp::load_collection(dir, progress));
}

std::string inspect_collection(const val& file_set) {
  return icomp::collection_report_json(load_staged(file_set)).dump();
}

val build_kit(const val& file_set, const std::string& options_json, const val& on_progress) {
  icomp::BuildOptions options;
  ok_or_throw(icomp::apply_build_options_json(options_json, options, "buildKit options"));
  const icomp::Progress progress([&on_progress](const std::string& stage, double fraction) {
    if (on_progress.isUndefined() || on_progress.isNull()) return true;
    const val keep_going = on_progress(stage, fraction);
    return keep_going.isUndefined() || keep_going.as<bool>();
  });
  const icomp::Collection collection = load_staged(file_set, progress);
  ok_or_throw(icomp::collection_status(collection));
  icomp::KitBuild build = value_or_throw(icomp::build_kit(collection, options, progress));
  return files_to_js(value_or_throw(icomp::kit_files(build)));
}

icomp::Kit kit_from_js(const val& kit_file_set) {
  std::map<std::string, std::string> files;
  for (icomp::FileEntry& f : files_from_js(kit_file_set)) files[f.path] = std::move(f.bytes);
  return value_or_throw(icomp::kit_from_files(files, "kit"));
}

icomp::Pick pick_from_json(const std::string& pick_json) {
  const nlohmann::json j = nlohmann::json::parse(pick_json, nullptr, false);
  if (j.is_discarded() || !j.is_object()) throw_js_error(icomp::make_error(icomp::ErrorCode::InvalidArgument, "pick: not a JSON object"));
  icomp::Pick pick;
  for (auto it = j.begin(); it != j.end(); ++it) {
    if (!it.value().is_string())
      throw_js_error(icomp::make_error(icomp::ErrorCode::InvalidArgument, "pick: slot \"" + it.key() + "\" must name a mesh"));
    pick[it.key()] = it.value().get<std::string>();
  }
  return pick;
}

val assemble(const val& kit_file_set, const std::string& pick_json, const std::string& format) {
  const icomp::Kit kit = kit_from_js(kit_file_set);
  const icomp::Mesh chimera = value_or_throw(icomp::assemble(kit, pick_from_json(pick_json)));
  return bytes_to_js(value_or_throw(icomp::write_mesh_bytes(chimera, "chimera." + format)));
}

// A kit read once for the questions the page asks of one chimera after another: its report (the
// same JSON as `icomp assemble --json`, without kit and out), a random pick that stands and whose
// parts do not pass through each other, and its print plates (`icomp plate`).
class KitSession {
 public:
  explicit KitSession(const val& kit_file_set) : kit_(kit_from_js(kit_file_set)) {}

  std::string report(const std::string& pick_json) const {
    const icomp::Pick pick = pick_from_json(pick_json);
    const std::vector<icomp::Placement> placed = value_or_throw(icomp::place_components(kit_, pick));
    return value_or_throw(icomp::chimera_report_json(kit_, pick, placed)).dump();
  }

  // {"pick", "tries", "report"} of the first of up to max_tries random picks (seeds seed, seed+1,
  // …, as icomp assemble --random) that stands and has no interfering pair; "pick" is null when
  // none of them does.
  std::string random_fitting_pick(double seed, int max_tries) const {
    if (!(seed >= 0 && seed <= 9e15) || seed != std::floor(seed))
      throw_js_error(icomp::make_error(icomp::ErrorCode::InvalidArgument, "randomFittingPick: the seed must be a whole number from 0 to 9e15"));
    nlohmann::json out = {{"pick", nullptr}, {"tries", 0}, {"report", nullptr}};
    for (int t = 0; t < std::max(1, max_tries); ++t) {
      const icomp::Pick pick = icomp::random_pick(kit_, static_cast<std::uint64_t>(seed) + static_cast<std::uint64_t>(t));
      out["tries"] = t + 1;
      const icomp::Expected<std::vector<icomp::Placement>> placed = icomp::place_components(kit_, pick);
      if (!placed) continue;
      const icomp::Expected<nlohmann::json> reported = icomp::chimera_report_json(kit_, pick, *placed);
      if (!reported) continue;  // a pick whose stability cannot be told is not one that fits
      const nlohmann::json& report = *reported;
      bool fits = report["stability"]["stands"].get<bool>();
      for (const nlohmann::json& o : report["interference"]) fits = fits && !o["interferes"].get<bool>();
      if (!fits) continue;
      out["pick"] = report["pick"];
      out["report"] = report;
      break;
    }
    return out.dump();
  }

  // The 3MF of `icomp plate`: pick_json a pick, or "" for every component of the kit.
  val plates(const std::string& pick_json, double bed_x_mm, double bed_y_mm, double gap_mm) const {
    std::vector<int> components;
    if (pick_json.empty()) {
      for (size_t k = 0; k < kit_.components.size(); ++k) components.push_back(static_cast<int>(k));
    } else {
      for (const icomp::Placement& p : value_or_throw(icomp::place_components(kit_, pick_from_json(pick_json))))
        components.push_back(p.component);
    }
    icomp::PlateOptions options;
    options.bed_x_mm = bed_x_mm;
    options.bed_y_mm = bed_y_mm;
    options.gap_mm = gap_mm;
    const icomp::PlateLayout layout = value_or_throw(icomp::lay_out_plates(kit_, components, options));
    const std::string problem = icomp::plate_layout_problem(kit_, layout, options);
    if (!problem.empty()) throw_js_error(icomp::make_error(icomp::ErrorCode::Numerical, "print plates: the layout is wrong: " + problem));
    return bytes_to_js(value_or_throw(icomp::plates_3mf(kit_, layout, options)));
  }

 private:
  icomp::Kit kit_;
};

}  // namespace

EMSCRIPTEN_BINDINGS(icomp) {
  emscripten::function("version", &version);
  emscripten::function("readMeshInfo", &read_mesh_info);
  emscripten::function("convertMesh", &convert_mesh);
  emscripten::function("exampleCollection", &example_collection);
  emscripten::function("inspectCollection", &inspect_collection);
  emscripten::function("buildKit", &build_kit);
  emscripten::function("assemble", &assemble);
  emscripten::class_<KitSession>("KitSession")
      .constructor<const val&>()
      .function("report", &KitSession::report)
      .function("randomFittingPick", &KitSession::random_fitting_pick)
      .function("plates", &KitSession::plates);
}
