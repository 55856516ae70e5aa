// glTF 2.0 / GLB meshes through tinygltf, the format the kit's components reach the browser in
// (§6 output): primitives become face labels (a primitive's extras {"label": name} names it);
// writing emits float32 positions, uint32 indices and one primitive per label.
//
// tiny_gltf.h is included here as declarations only. Exactly one translation unit of an executable
// must `#define ICOMP_GLTF_IMPLEMENTATION` before including this header (or io/mesh_io.hpp), which
// also compiles tinygltf's implementation there.
#pragma once

#ifndef TINYGLTF_NO_STB_IMAGE
#define TINYGLTF_NO_STB_IMAGE
#endif
#ifndef TINYGLTF_NO_STB_IMAGE_WRITE
#define TINYGLTF_NO_STB_IMAGE_WRITE
#endif
#ifndef TINYGLTF_NO_EXTERNAL_IMAGE
#define TINYGLTF_NO_EXTERNAL_IMAGE
#endif
#if !defined(__cpp_exceptions) && !defined(__EXCEPTIONS)
#ifndef TINYGLTF_NOEXCEPTION
#define TINYGLTF_NOEXCEPTION
#endif
#ifndef JSON_NOEXCEPTION
#define JSON_NOEXCEPTION
#endif
#endif

#include <tiny_gltf.h>

#ifdef ICOMP_GLTF_IMPLEMENTATION
// Debian's tiny_gltf.h includes <nlohmann/json.hpp> itself; the implementation section sits
// outside the header's include guard, so this second inclusion emits only it.
#define TINYGLTF_IMPLEMENTATION
#include <tiny_gltf.h>
#endif

#include <array>
#include <cstdint>
#include <algorithm>
#include <cstdlib>
#include <cstring>
#include <limits>
#include <map>
#include <numeric>
#include <sstream>
#include <string>
#include <string_view>
#include <utility>
#include <vector>

#include <glm/glm.hpp>
#include <glm/gtc/matrix_transform.hpp>
#include <glm/gtc/quaternion.hpp>
#include <glm/gtc/type_ptr.hpp>

#include "icomp/core/creased_normals.hpp"
#include "icomp/core/mesh.hpp"
#include "icomp/io/file.hpp"
#include "icomp/io/label_name.hpp"
#include "icomp/io/mesh_builder.hpp"
#include "icomp/io/safe_file_name.hpp"

namespace icomp {
namespace io_detail {

// The GLB container's own lengths, checked before tinygltf reads them.
inline Status check_glb_container(std::string_view bytes, const std::string& filename) {
  auto fail = [&](const std::string& why) { return make_error(ErrorCode::Parse, filename + ": " + why); };
  if (bytes.size() < 20) return fail("truncated GLB (" + std::to_string(bytes.size()) + " bytes)");
  if (bytes.substr(0, 4) != "glTF") return fail("not a GLB file (no 'glTF' magic)");
  if (load_le32(bytes.data() + 4) != 2) return fail("GLB version " + std::to_string(load_le32(bytes.data() + 4)) + ", expected 2");
  const uint64_t length = load_le32(bytes.data() + 8), json_length = load_le32(bytes.data() + 12);
  if (length > bytes.size())
    return fail("GLB header claims " + std::to_string(length) + " bytes but the file has " + std::to_string(bytes.size()));
  if (20 + json_length > length) return fail("GLB JSON chunk of " + std::to_string(json_length) + " bytes overruns the file");
  if (load_le32(bytes.data() + 16) != 0x4E4F534A) return fail("GLB's first chunk is not JSON");
  return {};
}

// tinygltf turns extras and extensions into Values recursively, a stack frame per level, so deeply
// nested JSON (20,000 arrays) would overflow the stack: it is refused before tinygltf reads it.
inline constexpr int kMaxGltfJsonDepth = 64;
inline Status check_json_depth(std::string_view json, const std::string& filename) {
  int depth = 0;
  bool in_string = false;
  for (size_t i = 0; i < json.size(); ++i) {
    const char c = json[i];
    if (in_string) {
      if (c == '\\') ++i;
      else if (c == '"') in_string = false;
    } else if (c == '"') {
      in_string = true;
    } else if (c == '[' || c == '{') {
      if (++depth > kMaxGltfJsonDepth)
        return make_error(ErrorCode::Parse, filename + ": JSON nested deeper than " + std::to_string(kMaxGltfJsonDepth) + " levels");
    } else if (c == ']' || c == '}') {
      --depth;
    }
  }
  return {};
}

// The bytes an accessor covers, after checking they lie inside its buffer view and buffer.
struct AccessorData {
  const unsigned char* data = nullptr;
  size_t stride = 0, count = 0;
};

inline Expected<AccessorData> accessor_data(const tinygltf::Model& model, int index, int type,
                                            const std::string& what) {
  auto fail = [&](const std::string& why) { return make_error(ErrorCode::Parse, what + ": " + why); };
  if (index < 0 || index >= static_cast<int>(model.accessors.size()))
    return fail("accessor " + std::to_string(index) + " does not exist");
  const tinygltf::Accessor& a = model.accessors[static_cast<size_t>(index)];
  if (a.sparse.isSparse) return fail("sparse accessors are not supported");
  if (a.type != type) return fail("accessor " + std::to_string(index) + " has the wrong type");
  if (a.bufferView < 0 || a.bufferView >= static_cast<int>(model.bufferViews.size()))
    return fail("accessor " + std::to_string(index) + " has no buffer view");
  const tinygltf::BufferView& view = model.bufferViews[static_cast<size_t>(a.bufferView)];
  if (view.buffer < 0 || view.buffer >= static_cast<int>(model.buffers.size()))
    return fail("buffer view " + std::to_string(a.bufferView) + " has no buffer");
  const std::vector<unsigned char>& buffer = model.buffers[static_cast<size_t>(view.buffer)].data;
  const int stride = a.ByteStride(view);
  const int element = tinygltf::GetComponentSizeInBytes(static_cast<uint32_t>(a.componentType)) *
                      tinygltf::GetNumComponentsInType(static_cast<uint32_t>(a.type));
  if (stride <= 0 || stride > 256 || element <= 0)
    return fail("accessor " + std::to_string(index) + " has a bad component type or stride");
  // Every term is bounded before it is summed, so hostile sizes cannot wrap around.
  const bool fits = view.byteOffset <= buffer.size() && view.byteLength <= buffer.size() - view.byteOffset &&
                    a.byteOffset <= view.byteLength && a.count <= view.byteLength &&
                    (a.count == 0 || uint64_t(a.byteOffset) + uint64_t(stride) * (a.count - 1) + uint64_t(element) <=
                                         view.byteLength);
  if (!fits)
    return fail("accessor " + std::to_string(index) + " of " + std::to_string(a.count) +
                " elements overruns its buffer (" + std::to_string(buffer.size()) + " bytes)");
  return AccessorData{buffer.data() + view.byteOffset + a.byteOffset, static_cast<size_t>(stride), a.count};
}

inline glm::dmat4 node_matrix(const tinygltf::Node& node) {
  if (node.matrix.size() == 16) return glm::make_mat4(node.matrix.data());
  glm::dmat4 m(1.0);
  if (node.translation.size() == 3) m = glm::translate(m, glm::make_vec3(node.translation.data()));
  if (node.rotation.size() == 4)
    m *= glm::mat4_cast(glm::dquat(node.rotation[3], node.rotation[0], node.rotation[1], node.rotation[2]));
  if (node.scale.size() == 3) m = glm::scale(m, glm::make_vec3(node.scale.data()));
  return m;
}

// Nodes may list one child many times, so a small file can instance a mesh 2^60 times: the scene
// is refused once it visits more nodes, or makes more vertices or triangles, than these.
inline constexpr int kMaxGltfNodeVisits = 1000000;
inline constexpr size_t kMaxGltfElements = 10000000;

class GltfMeshBuilder {
 public:
  GltfMeshBuilder(const tinygltf::Model& model, std::string filename) : model_(model), filename_(std::move(filename)) {}

  Status add_node(int index, const glm::dmat4& parent, int depth) {
    if (index < 0 || index >= static_cast<int>(model_.nodes.size()))
      return make_error(ErrorCode::Parse, filename_ + ": node " + std::to_string(index) + " does not exist");
    if (depth > 64) return make_error(ErrorCode::Parse, filename_ + ": node hierarchy deeper than 64 (a cycle?)");
    if (++node_visits_ > kMaxGltfNodeVisits)
      return make_error(ErrorCode::Parse, filename_ + ": the scene instances more than " + std::to_string(kMaxGltfNodeVisits) +
                                              " nodes (nodes listing the same child many times?)");
    const tinygltf::Node& node = model_.nodes[static_cast<size_t>(index)];
    const glm::dmat4 transform = parent * node_matrix(node);
    if (node.mesh >= 0) ICOMP_TRY(add_mesh(node.mesh, transform));
    for (int child : node.children) ICOMP_TRY(add_node(child, transform, depth + 1));
    return {};
  }

  Status add_mesh(int index, const glm::dmat4& transform) {
    if (index >= static_cast<int>(model_.meshes.size()))
      return make_error(ErrorCode::Parse, filename_ + ": mesh " + std::to_string(index) + " does not exist");
    ++instance_;
    const tinygltf::Mesh& mesh = model_.meshes[static_cast<size_t>(index)];
    for (size_t p = 0; p < mesh.primitives.size(); ++p)
      ICOMP_TRY(add_primitive(mesh, index, static_cast<int>(p), transform));
    return {};
  }

  Expected<Mesh> finish() {
    if (triangles_.empty()) return make_error(ErrorCode::Parse, filename_ + ": no triangles in any mesh primitive");
    weld_coincident_vertices(xyz_, triangles_);
    if (names_.size() == 1 && !named_by_extras_)
      return build_mesh(file_name_of(filename_), xyz_, triangles_);
    return build_mesh(file_name_of(filename_), xyz_, triangles_, labels_, names_);
  }

 private:
  std::string label_name(const tinygltf::Mesh& mesh, int mesh_index, int p) {
    const tinygltf::Primitive& primitive = mesh.primitives[static_cast<size_t>(p)];
    if (primitive.extras.IsObject() && primitive.extras.Has("label") && primitive.extras.Get("label").IsString()) {
      named_by_extras_ = true;
      return primitive.extras.Get("label").Get<std::string>();
    }
    const std::string mesh_name = mesh.name.empty() ? "mesh" + std::to_string(mesh_index) : mesh.name;
    if (mesh.primitives.size() == 1) return mesh_name;
    if (primitive.material >= 0 && primitive.material < static_cast<int>(model_.materials.size()) &&
        !model_.materials[static_cast<size_t>(primitive.material)].name.empty())
      return model_.materials[static_cast<size_t>(primitive.material)].name;
    return mesh_name + "/" + std::to_string(p);
  }

  Status add_primitive(const tinygltf::Mesh& mesh, int mesh_index, int p, const glm::dmat4& transform) {
    const tinygltf::Primitive& primitive = mesh.primitives[static_cast<size_t>(p)];
    const std::string what = filename_ + ": mesh " + std::to_string(mesh_index) + " primitive " + std::to_string(p);
    const int mode = primitive.mode < 0 ? TINYGLTF_MODE_TRIANGLES : primitive.mode;
    if (mode != TINYGLTF_MODE_TRIANGLES && mode != TINYGLTF_MODE_TRIANGLE_STRIP && mode != TINYGLTF_MODE_TRIANGLE_FAN)
      return {};  // points and lines bound no surface
    const auto position = primitive.attributes.find("POSITION");
    if (position == primitive.attributes.end()) return make_error(ErrorCode::Parse, what + " has no POSITION");
    ICOMP_TRY_ASSIGN(const AccessorData positions, accessor_data(model_, position->second, TINYGLTF_TYPE_VEC3, what));
    if (model_.accessors[static_cast<size_t>(position->second)].componentType != TINYGLTF_COMPONENT_TYPE_FLOAT)
      return make_error(ErrorCode::Parse, what + ": POSITION is not float (quantized meshes are not supported)");
    // Primitives sharing a POSITION accessor in one mesh instance share its vertices.
    const auto key = std::make_pair(instance_, position->second);
    auto found = first_vertex_.find(key);
    if (found == first_vertex_.end() && xyz_.size() / 3 + positions.count > kMaxGltfElements)
      return too_many("vertices");
    if (found == first_vertex_.end()) {
      found = first_vertex_.emplace(key, static_cast<int>(xyz_.size() / 3)).first;
      for (size_t i = 0; i < positions.count; ++i) {
        float local[3];
        std::memcpy(local, positions.data + i * positions.stride, sizeof local);
        const glm::dvec4 world = transform * glm::dvec4(local[0], local[1], local[2], 1.0);
        for (int c = 0; c < 3; ++c) {
          if (!std::isfinite(world[c]))
            return make_error(ErrorCode::Parse, what + ": vertex " + std::to_string(i) + " has a non-finite coordinate");
          xyz_.push_back(world[c]);
        }
      }
    }
    const int base = found->second;
    std::vector<uint32_t> indices;
    if (primitive.indices < 0) {
      indices.resize(positions.count);
      for (size_t i = 0; i < positions.count; ++i) indices[i] = static_cast<uint32_t>(i);
    } else {
      ICOMP_TRY_ASSIGN(const AccessorData data, accessor_data(model_, primitive.indices, TINYGLTF_TYPE_SCALAR, what));
      const int type = model_.accessors[static_cast<size_t>(primitive.indices)].componentType;
      indices.resize(data.count);
      for (size_t i = 0; i < data.count; ++i) {
        const unsigned char* e = data.data + i * data.stride;
        if (type == TINYGLTF_COMPONENT_TYPE_UNSIGNED_BYTE) indices[i] = e[0];
        else if (type == TINYGLTF_COMPONENT_TYPE_UNSIGNED_SHORT) indices[i] = uint32_t(e[0]) | uint32_t(e[1]) << 8;
        else if (type == TINYGLTF_COMPONENT_TYPE_UNSIGNED_INT) indices[i] = load_le32(reinterpret_cast<const char*>(e));
        else return make_error(ErrorCode::Parse, what + ": indices are not unsigned integers");
        if (indices[i] >= positions.count)
          return make_error(ErrorCode::Parse, what + ": index " + std::to_string(i) + " is " + std::to_string(indices[i]) +
                                                  " but POSITION has " + std::to_string(positions.count) + " vertices");
      }
    }
    const std::string name = label_name(mesh, mesh_index, p);
    int label = static_cast<int>(std::find(names_.begin(), names_.end(), name) - names_.begin());
    if (label == static_cast<int>(names_.size())) names_.push_back(name);
    const bool mirrored = glm::determinant(glm::dmat3(transform)) < 0;  // keeps faces outward
    auto emit = [&](uint32_t a, uint32_t b, uint32_t c) {
      if (mirrored) std::swap(b, c);
      for (uint32_t v : {a, b, c}) triangles_.push_back(base + static_cast<int>(v));
      labels_.push_back(label);
    };
    const size_t n = indices.size();
    if (triangles_.size() / 3 + n > kMaxGltfElements) return too_many("triangles");
    if (mode == TINYGLTF_MODE_TRIANGLES) {
      if (n % 3 != 0) return make_error(ErrorCode::Parse, what + ": " + std::to_string(n) + " indices, not a multiple of 3");
      for (size_t i = 0; i + 2 < n; i += 3) emit(indices[i], indices[i + 1], indices[i + 2]);
    } else if (mode == TINYGLTF_MODE_TRIANGLE_STRIP) {
      for (size_t i = 0; i + 2 < n; ++i)
        i % 2 ? emit(indices[i + 1], indices[i], indices[i + 2]) : emit(indices[i], indices[i + 1], indices[i + 2]);
    } else {
      for (size_t i = 1; i + 1 < n; ++i) emit(indices[0], indices[i], indices[i + 1]);
    }
    return {};
  }

  Status too_many(const char* what) const {
    return make_error(ErrorCode::Parse, filename_ + ": the scene makes more than " + std::to_string(kMaxGltfElements) + " " +
                                            what + " (a mesh instanced by many nodes?)");
  }

  const tinygltf::Model& model_;
  std::string filename_;
  int node_visits_ = 0;
  int instance_ = 0;
  std::map<std::pair<int, int>, int> first_vertex_;
  std::vector<double> xyz_;
  std::vector<int> triangles_, labels_;
  std::vector<std::string> names_;
  bool named_by_extras_ = false;
};

inline std::string directory_of(const std::string& path) {
  const size_t slash = path.find_last_of("/\\");
  return slash == std::string::npos ? std::string() : path.substr(0, slash);
}

// Parsing bytes from memory must not reach the file system through a buffer's uri.
inline tinygltf::FsCallbacks no_file_access() {
  tinygltf::FsCallbacks fs;
  fs.FileExists = [](const std::string&, void*) { return false; };
  fs.ExpandFilePath = [](const std::string& path, void*) { return path; };
  fs.ReadWholeFile = [](std::vector<unsigned char>*, std::string* err, const std::string& path, void*) {
    if (err) *err = "external buffer " + path + " cannot be read from memory";
    return false;
  };
  fs.WriteWholeFile = [](std::string* err, const std::string&, const std::vector<unsigned char>&, void*) {
    if (err) *err = "no file access";
    return false;
  };
  fs.user_data = nullptr;
  return fs;
}

// Reading a .gltf from a file: a buffer's uri may name a file, but only a relative path inside
// the glTF file's folder (no '..', not absolute, no link leading out of it), read as every input
// file is (regular files of at most kMaxInputFileBytes). tinygltf also looks a uri up in the
// current folder; that is not followed.
struct GltfFolder {
  std::string prefix;   // the glTF file's folder with a trailing '/' ("./" for the current one)
  std::string refused;  // the first uri refused
  std::uint64_t max_bytes = kMaxInputFileBytes;  // a buffer file's size limit
  bool allow_outside = false;  // the user's --allow-outside: buffer uris may leave the folder
};

inline tinygltf::FsCallbacks files_inside(GltfFolder& folder) {
  tinygltf::FsCallbacks fs;
  fs.FileExists = [](const std::string& path, void* user) {
    GltfFolder& f = *static_cast<GltfFolder*>(user);
    if (path.compare(0, f.prefix.size(), f.prefix) != 0) return false;  // the current folder's lookup
    const std::string uri = path.substr(f.prefix.size());
    struct stat st;
    if (::lstat(path.c_str(), &st) != 0 && (f.allow_outside || is_contained_relative_path(uri))) return false;  // not found
    if (f.allow_outside) return true;
    // The uri as written, and the file it resolves to through links, must both lie inside.
    const bool inside = is_contained_relative_path(uri) && resolves_inside(path, f.prefix);
    if (!inside && f.refused.empty()) f.refused = uri;
    return inside;  // read_file then refuses what is not a regular file
  };
  fs.ExpandFilePath = [](const std::string& path, void*) { return path; };
  fs.ReadWholeFile = [](std::vector<unsigned char>* out, std::string* err, const std::string& path, void* user) {
    Expected<std::string> bytes = read_file(path, static_cast<GltfFolder*>(user)->max_bytes);
    if (!bytes) {
      if (err) *err = bytes.error().message;
      return false;
    }
    out->assign(bytes->begin(), bytes->end());
    return true;
  };
  fs.WriteWholeFile = [](std::string* err, const std::string&, const std::vector<unsigned char>&, void*) {
    if (err) *err = "no file access";
    return false;
  };
  fs.user_data = &folder;
  return fs;
}

inline Expected<Mesh> read_gltf(std::string_view bytes, const std::string& filename, bool allow_files,
                               std::uint64_t max_bytes = kMaxInputFileBytes, bool allow_outside = false) {
  tinygltf::Model model;
  tinygltf::TinyGLTF loader;
  GltfFolder folder;
  folder.max_bytes = max_bytes;
  folder.allow_outside = allow_outside;
  folder.prefix = directory_of(filename).empty() ? std::string(".") : directory_of(filename);
  if (folder.prefix.back() != '/') folder.prefix += '/';
  loader.SetFsCallbacks(allow_files ? files_inside(folder) : no_file_access());
  std::string err, warn;
  bool loaded;
  if (extension_of(filename) == ".glb") {
    ICOMP_TRY(check_glb_container(bytes, filename));
    ICOMP_TRY(check_json_depth(bytes.substr(20, load_le32(bytes.data() + 12)), filename));
    loaded = loader.LoadBinaryFromMemory(&model, &err, &warn, reinterpret_cast<const unsigned char*>(bytes.data()),
                                         static_cast<unsigned int>(bytes.size()), folder.prefix);
  } else {
    if (bytes.empty()) return make_error(ErrorCode::Parse, filename + ": empty file");
    ICOMP_TRY(check_json_depth(bytes, filename));
    loaded = loader.LoadASCIIFromString(&model, &err, &warn, bytes.data(), static_cast<unsigned int>(bytes.size()),
                                        folder.prefix);
  }
  if (!folder.refused.empty())
    return make_error(ErrorCode::Parse, filename + ": buffer uri \"" + shown_name(folder.refused) +
                                            "\" is not a path inside the glTF file's folder");
  if (!loaded) {
    while (!err.empty() && (err.back() == '\n' || err.back() == ' ')) err.pop_back();
    return make_error(ErrorCode::Parse, filename + ": " + (err.empty() ? std::string("not a valid glTF") : err));
  }
  for (const std::string& ext : model.extensionsRequired)
    if (ext != "KHR_materials_unlit" && ext != "KHR_texture_transform")
      return make_error(ErrorCode::Parse, filename + ": requires unsupported extension " + ext);
  GltfMeshBuilder builder(model, filename);
  const int scene = model.defaultScene >= 0 ? model.defaultScene : model.scenes.empty() ? -1 : 0;
  if (scene >= static_cast<int>(model.scenes.size()))
    return make_error(ErrorCode::Parse, filename + ": default scene " + std::to_string(scene) + " does not exist");
  if (scene < 0) {
    for (int m = 0; m < static_cast<int>(model.meshes.size()); ++m) ICOMP_TRY(builder.add_mesh(m, glm::dmat4(1.0)));
  } else {
    for (int node : model.scenes[static_cast<size_t>(scene)].nodes) ICOMP_TRY(builder.add_node(node, glm::dmat4(1.0), 0));
  }
  return builder.finish();
}

}  // namespace io_detail

// .glb (binary) or .gltf (JSON) by the file name; buffers must be embedded (data: URIs or the GLB
// chunk), since bytes in memory have no directory. The default scene's node transforms are
// applied; exactly coincident vertices are welded, since exporters split vertices along
// primitive, UV and normal seams.
inline Expected<Mesh> read_gltf_bytes(std::string_view bytes, const std::string& filename) {
  return io_detail::read_gltf(bytes, filename, false);
}

// From a file: a .gltf may also reference .bin buffers next to it.
// `max_bytes` limits the file and each buffer file (kMaxInputFileBytes by default); buffer uris
// leaving the file's folder are refused unless `allow_outside` (the user's --allow-outside).
inline Expected<Mesh> read_gltf(const std::string& path, std::uint64_t max_bytes = kMaxInputFileBytes,
                                bool allow_outside = false) {
  ICOMP_TRY_ASSIGN(const std::string bytes, read_file(path, max_bytes));
  return io_detail::read_gltf(bytes, path, true, max_bytes, allow_outside);
}

struct GlbWriteOptions {
  Eigen::MatrixXd vertex_colors;  // #V by 3 (RGB) or 4 (RGBA) in [0, 1], written as COLOR_0; empty for none
  bool node_per_label = false;    // each label its own node and mesh (e.g. one per assembled component)
  // NORMAL per vertex (creased_normals.hpp): without normals a viewer shades flat or computes its
  // own, and glTF's default material is fully metallic, which renders faces turned from the lights
  // black. Vertices are split where normals are, so a reader welding coincident positions gets the
  // mesh back.
  bool normals = true;
  double crease_deg = 40;
  Eigen::VectorXi smooth_groups;  // per face; faces of two groups never share a normal (empty: one group)
  // One non-metallic material per label in these linear RGB colours; empty: one neutral grey (white
  // under vertex colours, which glTF multiplies by it).
  std::vector<Eigen::Vector3d> label_colors;
};

// The neutral grey of a component without a colour of its own (the page's, linear RGB).
inline const Eigen::Vector3d kNeutralPartColor{0.552, 0.578, 0.631};

// A GLB holding one mesh: float32 positions (and normals) shared by one uint32-indexed primitive
// per label (extras {"label": name}); faces come back grouped by label, each label's in their
// order. With node_per_label every label is a node of its own (named by the label) with only its
// vertices.
inline Expected<std::string> write_glb_bytes(const Mesh& input, const GlbWriteOptions& options = {}) {
  ICOMP_TRY(validate_mesh(input));
  if (options.vertex_colors.size() && (options.vertex_colors.rows() != input.V.rows() ||
                                       (options.vertex_colors.cols() != 3 && options.vertex_colors.cols() != 4)))
    return make_error(ErrorCode::InvalidArgument, io_detail::display_name(input) + ": vertex colours must be #V by 3 or 4");
  if (input.F.rows() == 0) return make_error(ErrorCode::InvalidArgument, io_detail::display_name(input) + ": no faces to write");
  if (options.smooth_groups.size() && options.smooth_groups.size() != input.F.rows())
    return make_error(ErrorCode::InvalidArgument, io_detail::display_name(input) + ": smoothing groups must be one per face");
  if (!options.label_colors.empty() && options.label_colors.size() != (input.has_labels() ? input.label_names.size() : 1))
    return make_error(ErrorCode::InvalidArgument, io_detail::display_name(input) + ": label colours must be one per label");
  Mesh split;
  Eigen::MatrixXd split_colors, normals;
  if (options.normals) {
    CreasedNormals creased = creased_normals(input.V, input.F, options.crease_deg, options.smooth_groups);
    split = input;
    split.V = std::move(creased.V);
    split.F = std::move(creased.F);
    normals = std::move(creased.N);
    if (options.vertex_colors.size()) {
      split_colors.resize(split.V.rows(), options.vertex_colors.cols());
      for (Eigen::Index v = 0; v < split.V.rows(); ++v) split_colors.row(v) = options.vertex_colors.row(creased.source(v));
    }
  }
  const Mesh& mesh = options.normals ? split : input;
  const Eigen::MatrixXd& colors = options.normals ? split_colors : options.vertex_colors;
  tinygltf::Model model;
  model.asset.version = "2.0";
  model.asset.generator = "icomp";
  std::string data;
  auto add_view = [&](size_t begin, int target) {
    tinygltf::BufferView view;
    view.buffer = 0;
    view.byteOffset = begin;
    view.byteLength = data.size() - begin;
    view.target = target;
    model.bufferViews.push_back(view);
    return static_cast<int>(model.bufferViews.size()) - 1;
  };
  auto add_accessor = [&](int view, int component, int type, size_t count) {
    tinygltf::Accessor a;
    a.bufferView = view;
    a.byteOffset = 0;
    a.componentType = component;
    a.type = type;
    a.count = count;
    model.accessors.push_back(a);
    return static_cast<int>(model.accessors.size()) - 1;
  };
  // Positions (and colours) of the given vertices; returns the POSITION and COLOR_0 accessors.
  auto add_vertices = [&](const std::vector<int>& vertices) {
    std::vector<double> lo(3, std::numeric_limits<double>::infinity()), hi(3, -std::numeric_limits<double>::infinity());
    const size_t begin = data.size();
    for (int v : vertices)
      for (int c = 0; c < 3; ++c) {
        const float x = static_cast<float>(mesh.V(v, c));
        io_detail::store_le_float(data, x);
        lo[c] = std::min(lo[c], double(x));
        hi[c] = std::max(hi[c], double(x));
      }
    const int position = add_accessor(add_view(begin, TINYGLTF_TARGET_ARRAY_BUFFER), TINYGLTF_COMPONENT_TYPE_FLOAT,
                                      TINYGLTF_TYPE_VEC3, vertices.size());
    model.accessors[static_cast<size_t>(position)].minValues = lo;
    model.accessors[static_cast<size_t>(position)].maxValues = hi;
    int normal = -1;
    if (normals.size()) {
      const size_t nbegin = data.size();
      for (int v : vertices)
        for (int c = 0; c < 3; ++c) io_detail::store_le_float(data, static_cast<float>(normals(v, c)));
      normal = add_accessor(add_view(nbegin, TINYGLTF_TARGET_ARRAY_BUFFER), TINYGLTF_COMPONENT_TYPE_FLOAT,
                            TINYGLTF_TYPE_VEC3, vertices.size());
    }
    int color = -1;
    if (colors.size()) {
      const size_t cbegin = data.size();
      for (int v : vertices)
        for (int c = 0; c < colors.cols(); ++c)
          io_detail::store_le_float(data, static_cast<float>(std::min(1.0, std::max(0.0, colors(v, c)))));
      color = add_accessor(add_view(cbegin, TINYGLTF_TARGET_ARRAY_BUFFER), TINYGLTF_COMPONENT_TYPE_FLOAT,
                           colors.cols() == 3 ? TINYGLTF_TYPE_VEC3 : TINYGLTF_TYPE_VEC4, vertices.size());
    }
    return std::array<int, 3>{position, normal, color};
  };
  auto add_material = [&](const std::string& name, const Eigen::Vector3d& color) {
    tinygltf::Material material;
    material.name = name;
    material.pbrMetallicRoughness.baseColorFactor = {color.x(), color.y(), color.z(), 1.0};
    material.pbrMetallicRoughness.metallicFactor = 0.0;
    material.pbrMetallicRoughness.roughnessFactor = 0.6;
    model.materials.push_back(std::move(material));
    return static_cast<int>(model.materials.size()) - 1;
  };
  int shared_material = -1;
  if (options.label_colors.empty())
    shared_material = add_material("part", colors.size() ? Eigen::Vector3d(1, 1, 1) : kNeutralPartColor);
  auto add_node = [&](tinygltf::Mesh m) {
    tinygltf::Node node;
    node.mesh = static_cast<int>(model.meshes.size());
    node.name = m.name;
    model.meshes.push_back(std::move(m));
    model.nodes.push_back(std::move(node));
  };
  const int groups = mesh.has_labels() ? static_cast<int>(mesh.label_names.size()) : 1;
  std::vector<int> all(static_cast<size_t>(mesh.V.rows()));
  std::iota(all.begin(), all.end(), 0);
  std::array<int, 3> shared{-1, -1, -1};
  if (!options.node_per_label || !mesh.has_labels()) shared = add_vertices(all);
  tinygltf::Mesh out;
  out.name = mesh.name;
  std::vector<int> local(static_cast<size_t>(mesh.V.rows()), -1);
  for (int g = 0; g < groups; ++g) {
    std::array<int, 3> attributes = shared;
    std::vector<int> used;
    if (shared[0] < 0) {  // this label's own vertices, in first-use order
      std::fill(local.begin(), local.end(), -1);
      for (Eigen::Index f = 0; f < mesh.F.rows(); ++f)
        if (mesh.labels(f) == g)
          for (int k = 0; k < 3; ++k)
            if (local[mesh.F(f, k)] < 0) {
              local[mesh.F(f, k)] = static_cast<int>(used.size());
              used.push_back(mesh.F(f, k));
            }
      if (used.empty()) continue;
      attributes = add_vertices(used);
    }
    const size_t begin = data.size();
    for (Eigen::Index f = 0; f < mesh.F.rows(); ++f)
      if (!mesh.has_labels() || mesh.labels(f) == g)
        for (int k = 0; k < 3; ++k)
          io_detail::store_le32(data, static_cast<uint32_t>(shared[0] < 0 ? local[mesh.F(f, k)] : mesh.F(f, k)));
    if (data.size() == begin) continue;  // glTF forbids empty accessors
    tinygltf::Primitive primitive;
    primitive.mode = TINYGLTF_MODE_TRIANGLES;
    primitive.attributes["POSITION"] = attributes[0];
    if (attributes[1] >= 0) primitive.attributes["NORMAL"] = attributes[1];
    if (attributes[2] >= 0) primitive.attributes["COLOR_0"] = attributes[2];
    primitive.material = shared_material >= 0
                             ? shared_material
                             : add_material(mesh.has_labels() ? mesh.label_names[static_cast<size_t>(g)] : mesh.name,
                                            options.label_colors[static_cast<size_t>(g)]);
    primitive.indices = add_accessor(add_view(begin, TINYGLTF_TARGET_ELEMENT_ARRAY_BUFFER),
                                     TINYGLTF_COMPONENT_TYPE_UNSIGNED_INT, TINYGLTF_TYPE_SCALAR, (data.size() - begin) / 4);
    if (mesh.has_labels()) {
      tinygltf::Value::Object extras;
      extras["label"] = tinygltf::Value(mesh.label_names[static_cast<size_t>(g)]);
      primitive.extras = tinygltf::Value(std::move(extras));
    }
    if (shared[0] < 0) {
      tinygltf::Mesh part;
      part.name = mesh.label_names[static_cast<size_t>(g)];
      part.primitives.push_back(std::move(primitive));
      add_node(std::move(part));
    } else {
      out.primitives.push_back(std::move(primitive));
    }
  }
  if (shared[0] >= 0) add_node(std::move(out));
  tinygltf::Buffer buffer;
  buffer.data.assign(data.begin(), data.end());
  model.buffers.push_back(std::move(buffer));
  tinygltf::Scene scene;
  for (size_t n = 0; n < model.nodes.size(); ++n) scene.nodes.push_back(static_cast<int>(n));
  model.scenes.push_back(std::move(scene));
  model.defaultScene = 0;
  std::ostringstream stream;
  tinygltf::TinyGLTF writer;
  if (!writer.WriteGltfSceneToStream(&model, stream, false, true))
    return make_error(ErrorCode::Io, io_detail::display_name(mesh) + ": tinygltf could not write the GLB");
  return stream.str();
}

inline Status write_glb(const std::string& path, const Mesh& mesh, const GlbWriteOptions& options = {}) {
  auto bytes = write_glb_bytes(mesh, options);
  if (!bytes) return bytes.error().with_context(path);
  return write_file(path, *bytes);
}

}  // namespace icomp
