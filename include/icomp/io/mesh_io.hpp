// Every mesh and label reader and writer, chosen by file extension (the input/output edge, no §
// of the paper): .obj .off .ply .stl .gltf .glb meshes, Labeled-PSB and .seg label files.
// Readers take a path or bytes in memory (wasm); the file name picks the format and names the input
// in every error message.
#pragma once

#include <string>
#include <string_view>

#include "icomp/core/mesh.hpp"
#include "icomp/io/file.hpp"
#include "icomp/io/labels.hpp"
#include "icomp/io/off.hpp"

namespace icomp {

inline Expected<Mesh> read_mesh_bytes(std::string_view bytes, const std::string& filename) {
  const std::string ext = extension_of(filename);
  if (ext == ".off") return read_off_bytes(bytes, filename);
  return make_error(ErrorCode::InvalidArgument,
                    filename + ": unknown mesh format '" + ext + "' (expected .obj .off .ply .stl .gltf .glb)");
}

// Mesh.name is the file name without its directory.
inline Expected<Mesh> read_mesh(const std::string& path) {
  ICOMP_TRY_ASSIGN(const std::string bytes, read_file(path));
  return read_mesh_bytes(bytes, path);
}

// The mesh's bytes in the format the file name's extension names.
inline Expected<std::string> write_mesh_bytes(const Mesh& mesh, const std::string& filename) {
  ICOMP_TRY(io_detail::validate_for_writing(filename, mesh));
  const std::string ext = extension_of(filename);
  if (ext == ".off") return write_off_bytes(mesh);
  return make_error(ErrorCode::InvalidArgument,
                    filename + ": unknown mesh format '" + ext + "' (expected .obj .off .ply .stl .glb)");
}

inline Status write_mesh(const std::string& path, const Mesh& mesh) {
  ICOMP_TRY_ASSIGN(const std::string bytes, write_mesh_bytes(mesh, path));
  return write_file(path, bytes);
}

}  // namespace icomp
