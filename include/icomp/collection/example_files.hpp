// The built-in example collection as files: each creature (or chair) as <name>.off +
// <name>_labels.txt (or <name>.obj with one group per label) and a collection.json manifest naming
// them. `icomp example` writes these to a folder; the wasm module hands them to the page.
#pragma once

#include <string>

#include "icomp/collection/example_chairs.hpp"
#include "icomp/collection/example_creatures.hpp"
#include "icomp/collection/example_defects.hpp"
#include "icomp/collection/manifest.hpp"
#include "icomp/io/file_set.hpp"
#include "icomp/io/labels.hpp"
#include "icomp/io/mesh_io.hpp"

namespace icomp {

// The family options.kind names: example_creatures or example_chairs.
inline Expected<std::vector<Mesh>> example_meshes(const ExampleOptions& options) {
  return options.kind == ExampleKind::Chairs ? example_chairs(options) : example_creatures(options);
}

// format: "off" or "obj". options.messy, options.unknown_names: with the defects of example_defects.hpp.
inline Expected<FileSet> example_collection_files(const ExampleOptions& options, const std::string& format = "off") {
  if (format != "off" && format != "obj")
    return make_error(ErrorCode::InvalidArgument, "example: format must be off or obj, not '" + format + "'");
  if (options.kind != ExampleKind::Creatures && (options.messy || options.unknown_names))
    return make_error(ErrorCode::InvalidArgument, "example: messy and unknown names are for the creatures only");
  ICOMP_TRY_ASSIGN(std::vector<Mesh> meshes, example_meshes(options));
  if (options.messy) ICOMP_TRY(make_creatures_messy(meshes, options.seed));
  if (options.unknown_names) give_unknown_names(meshes);
  Manifest manifest;
  manifest.options.name = to_string(options.kind);
  FileSet files;
  for (const Mesh& m : meshes) {
    ManifestMesh entry;
    entry.mesh = m.name + "." + format;
    ICOMP_TRY_ASSIGN(std::string bytes, write_mesh_bytes(m, entry.mesh));
    files.push_back({entry.mesh, std::move(bytes)});
    if (format == "off") {
      entry.labels = m.name + "_labels.txt";
      files.push_back({entry.labels, write_psb_labels_bytes(m)});
    }
    manifest.meshes.push_back(entry);
  }
  files.push_back({"collection.json", manifest_json(manifest)});
  return files;
}

}  // namespace icomp
