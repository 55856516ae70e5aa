// Every mesh and label reader and writer, chosen by file extension (the input/output edge, no §
// of the paper): .obj .off .ply .stl .gltf .glb meshes, Labeled-PSB and .seg label files.
// Readers take a path or bytes in memory (wasm); the file name picks the format and names the input
// in every error message.
//
// This header includes io/gltf.hpp: exactly one translation unit of each executable must
// `#define ICOMP_GLTF_IMPLEMENTATION` before including it (that TU compiles tinygltf, ~25 s).
// Code that needs only some formats can include io/off.hpp, io/labels.hpp, ... alone, which need
// no tinygltf.
#pragma once

#include <string>
#include <string_view>

#include "icomp/core/mesh.hpp"
#include "icomp/io/file.hpp"
#include "icomp/io/gltf.hpp"
#include "icomp/io/labels.hpp"
#include "icomp/io/obj.hpp"
#include "icomp/io/off.hpp"
#include "icomp/io/ply.hpp"
#include "icomp/io/stl.hpp"

namespace icomp {

inline Expected<Mesh> read_mesh_bytes(std::string_view bytes, const std::string& filename) {
  const std::string ext = extension_of(filename);
  if (ext == ".off") return read_off_bytes(bytes, filename);
  if (ext == ".obj") return read_obj_bytes(bytes, filename);
  if (ext == ".ply") return read_ply_bytes(bytes, filename);
  if (ext == ".stl") return read_stl_bytes(bytes, filename);
  if (ext == ".glb" || ext == ".gltf") return read_gltf_bytes(bytes, filename);
  return make_error(ErrorCode::InvalidArgument,
                    filename + ": unknown mesh format '" + ext + "' (expected .obj .off .ply .stl .gltf .glb)");
}

// Mesh.name is the file name without its directory. A file (or glTF buffer) over `max_bytes` is
// refused, and so is a glTF buffer outside the file's folder unless `allow_outside`.
inline Expected<Mesh> read_mesh(const std::string& path, std::uint64_t max_bytes = kMaxInputFileBytes,
                                bool allow_outside = false) {
  if (extension_of(path) == ".gltf") return read_gltf(path, max_bytes, allow_outside);  // may reference .bin files beside it
  ICOMP_TRY_ASSIGN(const std::string bytes, read_file(path, max_bytes));
  return read_mesh_bytes(bytes, path);
}

// The bytes write_mesh would store at a path named `filename`: .obj (labels as g groups), .off,
// .ply (binary little-endian, per-face label), .stl (binary), .glb (one primitive per label).
inline Expected<std::string> write_mesh_bytes(const Mesh& mesh, const std::string& filename) {
  ICOMP_TRY(io_detail::validate_for_writing(filename, mesh));
  const std::string ext = extension_of(filename);
  if (ext == ".off") return write_off_bytes(mesh);
  if (ext == ".obj") return write_obj_bytes(mesh);
  if (ext == ".ply") return write_ply_binary(mesh);
  if (ext == ".stl") return write_stl_binary(mesh);
  if (ext == ".glb") {
    auto glb = write_glb_bytes(mesh);
    if (!glb) return glb.error().with_context(filename);
    return glb;
  }
  return make_error(ErrorCode::InvalidArgument,
                    filename + ": unknown mesh format '" + ext + "' (expected .obj .off .ply .stl .glb)");
}

// Overwrites an existing file: whether that is allowed is the caller's policy.
inline Status write_mesh(const std::string& path, const Mesh& mesh) {
  ICOMP_TRY_ASSIGN(const std::string bytes, write_mesh_bytes(mesh, path));
  return write_file(path, bytes);
}

}  // namespace icomp
