// embind bindings: icomp's public API for JavaScript, names mirroring the C++ functions
// (read_mesh_bytes → readMeshBytes). Bytes cross as Uint8Array; a "file set" is an array of
// {name, bytes}. An icomp::Error becomes a thrown JavaScript Error carrying the same message.
#include <emscripten/bind.h>
#include <emscripten/val.h>

#include <nlohmann/json.hpp>

#include <string>
#include <vector>

#include "icomp/icomp.hpp"
#include "icomp/io/mesh_io.hpp"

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

std::string version() { return "icomp 0.1.0"; }

// {name, vertices, faces, labels: [...], closed_manifold, genus, problems}
std::string read_mesh_info(const val& bytes, const std::string& filename) {
  const icomp::Mesh mesh = value_or_throw(icomp::read_mesh_bytes(bytes_from_js(bytes), filename));
  const icomp::ManifoldReport report = icomp::check_manifold(mesh, icomp::build_topology(mesh));
  nlohmann::json j = {{"name", mesh.name},
                      {"vertices", mesh.num_vertices()},
                      {"faces", mesh.num_faces()},
                      {"labels", mesh.label_names},
                      {"closed_manifold", report.is_closed_manifold()},
                      {"genus", report.is_closed_manifold() ? report.genus() : -1},
                      {"problems", report.describe(mesh.name)}};
  return j.dump();
}

// Round trip through the C++ writers: the mesh in `bytes` re-encoded in the format of `to_filename`.
val convert_mesh(const val& bytes, const std::string& filename, const std::string& to_filename) {
  const icomp::Mesh mesh = value_or_throw(icomp::read_mesh_bytes(bytes_from_js(bytes), filename));
  return bytes_to_js(value_or_throw(icomp::write_mesh_bytes(mesh, to_filename)));
}

}  // namespace

EMSCRIPTEN_BINDINGS(icomp) {
  emscripten::function("version", &version);
  emscripten::function("readMeshInfo", &read_mesh_info);
  emscripten::function("convertMesh", &convert_mesh);
}
