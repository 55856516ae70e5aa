// Reading a collection from disk (the input edge of §3): a manifest (collection.json) or a plain
// folder of mesh + label files, read into labelled Meshes, then build_collection. The only
// collection header touching files; the wasm bindings call build_collection on meshes from bytes.
#pragma once

#include <dirent.h>
#include <sys/stat.h>

#include <algorithm>
#include <cstdint>
#include <map>
#include <string>
#include <vector>

#include "icomp/collection/build_collection.hpp"
#include "icomp/collection/manifest.hpp"
#include "icomp/collection/vertex_weights.hpp"
#include "icomp/io/mesh_io.hpp"

namespace icomp {

// What the files say, before any geometry: meshes read with their labels, options from the
// manifest (or defaults for a folder), and every file problem found.
struct CollectionInput {
  std::vector<Mesh> meshes;
  std::vector<std::string> sources;  // per mesh, the path it was read from
  CollectionOptions options;
  std::vector<Problem> problems;
};

// What a reader may do beyond the defaults (docs/reliability.md): the user's say, never the files'.
struct CollectionReadOptions {
  bool allow_outside = false;                         // manifest paths and glTF buffer uris may leave their folder
  std::uint64_t max_file_bytes = kMaxInputFileBytes;  // the size limit of every file read
};

namespace load_detail {

inline bool is_directory(const std::string& path) {
  struct stat st;
  return ::stat(path.c_str(), &st) == 0 && S_ISDIR(st.st_mode);
}
inline bool is_file(const std::string& path) {
  struct stat st;
  return ::stat(path.c_str(), &st) == 0 && S_ISREG(st.st_mode);
}

inline std::string join_path(const std::string& dir, const std::string& name) {
  if (dir.empty() || (!name.empty() && name[0] == '/')) return name;
  return dir.back() == '/' ? dir + name : dir + "/" + name;
}

inline std::string directory_of(const std::string& path) {
  const size_t slash = path.find_last_of('/');
  return slash == std::string::npos ? std::string(".") : path.substr(0, slash);
}

inline std::string stem_of(const std::string& name) {
  const size_t dot = name.find_last_of('.');
  return dot == std::string::npos ? name : name.substr(0, dot);
}

inline bool is_mesh_extension(const std::string& ext) {
  return ext == ".obj" || ext == ".off" || ext == ".ply" || ext == ".stl" || ext == ".gltf" || ext == ".glb";
}
// Formats whose files can carry face labels themselves (OBJ groups, glTF primitives).
inline bool carries_labels(const std::string& ext) { return ext == ".obj" || ext == ".gltf" || ext == ".glb"; }

// Sorted file names in a folder.
inline Expected<std::vector<std::string>> list_files(const std::string& dir) {
  DIR* d = ::opendir(dir.c_str());
  if (!d) return make_error(ErrorCode::Io, dir + ": cannot open the folder");
  std::vector<std::string> names;
  while (const dirent* e = ::readdir(d)) {
    const std::string n = e->d_name;
    if (n == "." || n == "..") continue;
    if (is_file(join_path(dir, n))) names.push_back(n);
  }
  ::closedir(d);
  std::sort(names.begin(), names.end());
  return names;
}

// The sibling label file of a mesh: "<stem>_labels.txt" or "<stem>.seg", or "".
inline std::string sibling_labels(const std::string& mesh_path) {
  const std::string base = stem_of(mesh_path);
  if (is_file(base + "_labels.txt")) return base + "_labels.txt";
  if (is_file(base + ".seg")) return base + ".seg";
  return "";
}

// Reads one mesh and its labels; a problem (Error) on failure.
inline bool read_labelled(const std::string& mesh_path, std::string labels_path, Mesh& out, std::vector<Problem>& problems,
                          const CollectionReadOptions& read) {
  Expected<Mesh> mesh = read_mesh(mesh_path, read.max_file_bytes, read.allow_outside);
  if (!mesh) {
    problems.push_back(collection_problem("mesh_unreadable", Severity::Error, mesh.error().message, file_name_of(mesh_path)));
    return false;
  }
  if (labels_path.empty() && !mesh->has_labels()) labels_path = sibling_labels(mesh_path);
  if (!labels_path.empty()) {
    const Status s = read_labels(labels_path, *mesh, read.max_file_bytes);
    if (!s) {
      problems.push_back(collection_problem("labels_unreadable", Severity::Error, s.error().message, mesh->name));
      return false;
    }
  }
  if (!mesh->has_labels()) {
    const std::string stem = stem_of(mesh_path);
    problems.push_back(collection_problem("no_labels", Severity::Error,
                        mesh_path + ": no face labels: expected " + file_name_of(stem) + "_labels.txt or " +
                            file_name_of(stem) + ".seg next to it" +
                            (carries_labels(extension_of(mesh_path)) ? ", or groups in the file itself" : ""),
                        mesh->name));
    return false;
  }
  out = std::move(*mesh);
  return true;
}

// A manifest names its files relative to its folder; one that leads out of it (an absolute path,
// "..", a link to elsewhere) is refused unless the user allows it, before anything is read, so a
// collection someone sent cannot make icomp read (and quote in errors) other files on the machine.
// A path that does not exist is left to the reader to report.
inline Status check_inside_folder(const std::string& manifest_path, const std::string& dir, const std::string& key,
                                  const std::string& rel) {
  bool inside = !rel.empty() && rel.front() != '/';
  for (size_t start = 0; inside && start <= rel.size();) {
    const size_t end = std::min(rel.find('/', start), rel.size());
    inside = rel.compare(start, end - start, "..") != 0;
    start = end + 1;
  }
  struct stat st;
  if (inside && ::stat(join_path(dir, rel).c_str(), &st) == 0) inside = resolves_inside(join_path(dir, rel), dir);
  if (inside) return {};
  const std::string shown = rel.size() > 80 ? rel.substr(0, 80) + "…" : rel;
  return make_error(ErrorCode::Io, manifest_path + ": \"" + key + "\": \"" + shown + "\" is not a path inside the manifest's folder " +
                                       dir + " (icomp reads files outside it only with --allow-outside)");
}

}  // namespace load_detail

// Reads a manifest file, a folder holding collection.json, or a plain folder of labelled meshes.
inline CollectionInput read_collection_input(const std::string& path, const CollectionReadOptions& read = {}) {
  using namespace load_detail;
  CollectionInput in;
  std::string manifest_path;
  if (is_directory(path)) {
    if (is_file(join_path(path, "collection.json"))) manifest_path = join_path(path, "collection.json");
  } else if (is_file(path)) {
    manifest_path = path;
  } else {
    in.problems.push_back(collection_problem("no_such_path", Severity::Error, path + ": no such file or folder"));
    return in;
  }
  std::string folder = path;
  while (folder.size() > 1 && folder.back() == '/') folder.pop_back();
  if (manifest_path.empty()) {  // a plain folder: every mesh file with its sibling labels
    in.options.name = file_name_of(folder);
    Expected<std::vector<std::string>> names = list_files(folder);
    if (!names) {
      in.problems.push_back(collection_problem("folder_unreadable", Severity::Error, names.error().message));
      return in;
    }
    for (const auto& n : *names) {
      if (!is_mesh_extension(extension_of(n))) continue;
      Mesh mesh;
      if (read_labelled(join_path(folder, n), "", mesh, in.problems, read)) {
        in.meshes.push_back(std::move(mesh));
        in.sources.push_back(join_path(folder, n));
      }
    }
    if (in.meshes.empty() && in.problems.empty())
      in.problems.push_back(collection_problem("no_mesh_files", Severity::Error, folder + ": no mesh files (.obj .off .ply .stl .gltf .glb) in this folder"));
    return in;
  }
  Expected<std::string> text = read_file(manifest_path, read.max_file_bytes);
  if (!text) {
    in.problems.push_back(collection_problem("manifest_unreadable", Severity::Error, text.error().message));
    return in;
  }
  Expected<Manifest> manifest = parse_manifest(*text, manifest_path);
  if (!manifest) {
    in.problems.push_back(collection_problem("manifest_invalid", Severity::Error, manifest.error().message));
    return in;
  }
  const std::string dir = directory_of(manifest_path);
  in.options = manifest->options;
  if (in.options.name == "collection" || in.options.name.empty()) in.options.name = file_name_of(is_directory(path) ? folder : dir);
  bool any_transform = false;
  for (const auto& e : manifest->meshes) any_transform |= e.transform.has_value();
  std::vector<std::string> given;  // per read mesh, its path as the manifest gives it
  for (const auto& e : manifest->meshes) {
    if (!read.allow_outside) {
      Status inside = check_inside_folder(manifest_path, dir, "mesh", e.mesh);
      if (inside && !e.labels.empty()) inside = check_inside_folder(manifest_path, dir, "labels", e.labels);
      if (inside && !e.vertex_weights.empty()) inside = check_inside_folder(manifest_path, dir, "vertex_weights", e.vertex_weights);
      if (!inside) {
        in.problems.push_back(collection_problem("path_outside", Severity::Error, inside.error().message, file_name_of(e.mesh)));
        continue;
      }
    }
    Mesh mesh;
    const std::string labels = e.labels.empty() ? std::string() : join_path(dir, e.labels);
    if (!read_labelled(join_path(dir, e.mesh), labels, mesh, in.problems, read)) continue;
    if (!manifest->reference.empty() && (e.mesh == manifest->reference || mesh.name == manifest->reference))
      in.options.reference_mesh = static_cast<int>(in.meshes.size());
    in.options.vertex_weights.emplace_back();
    if (!e.vertex_weights.empty()) {
      Expected<Eigen::VectorXd> weights =
          read_vertex_weights(join_path(dir, e.vertex_weights), mesh.name, mesh.num_vertices(), read.max_file_bytes);
      if (weights) in.options.vertex_weights.back() = std::move(*weights);
      else in.problems.push_back(collection_problem("vertex_weights_unreadable", Severity::Error, weights.error().message, mesh.name));
    }
    in.options.mesh_region_weights.push_back(e.region_weights);
    in.meshes.push_back(std::move(mesh));
    in.sources.push_back(join_path(dir, e.mesh));
    given.push_back(e.mesh);
    in.options.weights.push_back(e.weight);
    if (any_transform) in.options.transforms.push_back(e.transform);
  }
  // Meshes of one file name in different folders are named by their manifest path, so messages
  // and their kit ids (mesh_ids) tell them apart.
  std::map<std::string, int> same_name;
  for (const Mesh& mesh : in.meshes) ++same_name[mesh.name];
  for (size_t m = 0; m < in.meshes.size(); ++m)
    if (same_name[in.meshes[m].name] > 1) in.meshes[m].name = given[m];
  if (!manifest->reference.empty() && in.options.reference_mesh < 0)
    in.problems.push_back(collection_problem("reference_invalid", Severity::Error, manifest_path + ": options.reference names " + manifest->reference +
                                                ", which is not one of the manifest's readable meshes"));
  return in;
}

// Reads and builds. File problems come first in Collection::problems; meshes that could not be
// read are left out (and make the collection unbuildable).
inline Expected<Collection> load_collection(const std::string& path, const Progress& progress = {},
                                           const CollectionReadOptions& read = {}) {
  if (!load_detail::is_directory(path) && !load_detail::is_file(path))
    return make_error(ErrorCode::Io, path + ": no such file or folder");
  CollectionInput in = read_collection_input(path, read);
  const std::vector<std::string> sources = in.sources;
  ICOMP_TRY_ASSIGN(Collection c, build_collection(std::move(in.meshes), in.options, progress));
  for (size_t m = 0; m < c.info.size() && m < sources.size(); ++m) c.info[m].source = sources[m];
  in.problems.insert(in.problems.end(), c.problems.begin(), c.problems.end());
  c.problems = std::move(in.problems);
  if (c.meshes.empty()) {  // build_collection said "no meshes"; the file problems say why
    bool file_errors = false;
    for (const auto& p : c.problems) file_errors |= p.severity == Severity::Error && p.kind != "no_meshes";
    if (file_errors)
      c.problems.erase(std::remove_if(c.problems.begin(), c.problems.end(),
                                      [](const Problem& p) { return p.kind == "no_meshes"; }),
                       c.problems.end());
  }
  return c;
}

}  // namespace icomp
