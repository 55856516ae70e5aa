// PLY meshes, ASCII and binary (either byte order): vertex x y z, face vertex_indices lists (convex
// polygons fanned) and an optional per-face integer "label" property carrying the segmentation
// (§3); label names travel in "comment label <id> <name>" lines. Other elements and properties
// are skipped (the input/output edge).
#pragma once

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <cstdio>
#include <cstring>
#include <map>
#include <string>
#include <string_view>
#include <vector>

#include "icomp/core/mesh.hpp"
#include "icomp/io/file.hpp"
#include "icomp/io/mesh_builder.hpp"
#include "icomp/io/polygon.hpp"
#include "icomp/io/text_scanner.hpp"

namespace icomp {
namespace io_detail {

enum class PlyType { Int8, UInt8, Int16, UInt16, Int32, UInt32, Float32, Float64, Invalid };

inline PlyType ply_type(std::string_view name) {
  if (name == "char" || name == "int8") return PlyType::Int8;
  if (name == "uchar" || name == "uint8") return PlyType::UInt8;
  if (name == "short" || name == "int16") return PlyType::Int16;
  if (name == "ushort" || name == "uint16") return PlyType::UInt16;
  if (name == "int" || name == "int32") return PlyType::Int32;
  if (name == "uint" || name == "uint32") return PlyType::UInt32;
  if (name == "float" || name == "float32") return PlyType::Float32;
  if (name == "double" || name == "float64") return PlyType::Float64;
  return PlyType::Invalid;
}

inline size_t ply_size(PlyType t) {
  switch (t) {
    case PlyType::Int8: case PlyType::UInt8: return 1;
    case PlyType::Int16: case PlyType::UInt16: return 2;
    case PlyType::Int32: case PlyType::UInt32: case PlyType::Float32: return 4;
    case PlyType::Float64: return 8;
    case PlyType::Invalid: return 0;
  }
  return 0;
}

struct PlyProperty {
  std::string name;
  PlyType type = PlyType::Invalid;        // the item type of a list
  PlyType count_type = PlyType::Invalid;  // Invalid for a scalar property
  bool is_list() const { return count_type != PlyType::Invalid; }
};

struct PlyElement {
  std::string name;
  int64_t count = 0;
  std::vector<PlyProperty> properties;
  int line = 0;  // of its header line, for messages
};

// The body after end_header: values read one at a time, as text tokens or binary scalars.
class PlyBody {
 public:
  PlyBody(TextScanner& header, std::string_view bytes, bool binary, bool big_endian)
      : text_(header), bytes_(bytes), offset_(header.position()), binary_(binary), big_endian_(big_endian) {}

  bool binary() const { return binary_; }
  size_t remaining() const { return binary_ ? bytes_.size() - offset_ : text_.remaining(); }

  bool read(PlyType t, double& value) {
    if (!binary_) return text_.skip_to_token(false) && text_.read_double(value);
    const size_t n = ply_size(t);
    if (bytes_.size() - offset_ < n) return false;
    unsigned char b[8];
    std::memcpy(b, bytes_.data() + offset_, n);
    offset_ += n;
    if (big_endian_) std::reverse(b, b + n);
    switch (t) {
      case PlyType::Int8: value = static_cast<int8_t>(b[0]); break;
      case PlyType::UInt8: value = b[0]; break;
      case PlyType::Int16: { int16_t v; std::memcpy(&v, b, 2); value = v; break; }
      case PlyType::UInt16: { uint16_t v; std::memcpy(&v, b, 2); value = v; break; }
      case PlyType::Int32: { int32_t v; std::memcpy(&v, b, 4); value = v; break; }
      case PlyType::UInt32: { uint32_t v; std::memcpy(&v, b, 4); value = v; break; }
      case PlyType::Float32: { float v; std::memcpy(&v, b, 4); value = v; break; }
      case PlyType::Float64: { std::memcpy(&value, b, 8); break; }
      case PlyType::Invalid: return false;
    }
    return true;
  }

  // Text errors name the line; binary ones the element (the caller's message) and the byte offset.
  Error error(const std::string& message) const {
    if (!binary_) return text_.error(message);
    return make_error(ErrorCode::Parse, text_.filename() + ": " + message + " (at byte " + std::to_string(offset_) + ")");
  }

 private:
  TextScanner& text_;
  std::string_view bytes_;
  size_t offset_;
  bool binary_, big_endian_;
};

// What the header says: the body's format, its elements, and the label names of its comments.
struct PlyHeader {
  std::string format;
  std::vector<PlyElement> elements;
  std::map<int64_t, std::string> comment_names;  // "comment label <id> <name>"
};

// A "property" line's type and name, after the keyword.
inline Expected<PlyProperty> read_ply_property(TextScanner& in) {
  PlyProperty p;
  std::string_view type = in.token();
  if (type == "list") {
    in.skip_blanks(false);
    p.count_type = ply_type(in.token());
    in.skip_blanks(false);
    type = in.token();
    if (p.count_type == PlyType::Invalid || p.count_type == PlyType::Float32 || p.count_type == PlyType::Float64)
      return in.error("property list: bad count type");
  }
  p.type = ply_type(type);
  if (p.type == PlyType::Invalid) return in.error("unknown property type '" + std::string(type.substr(0, 24)) + "'");
  in.skip_blanks(false);
  p.name = std::string(in.token());
  return p;
}

// The header from "ply" to "end_header"; leaves `in` at the body.
inline Expected<PlyHeader> read_ply_header(TextScanner& in) {
  if (!in.skip_to_token(false)) return in.error("empty file (expected 'ply')");
  if (in.token() != "ply") return in.error("expected 'ply' header");
  in.skip_line();
  PlyHeader h;
  for (;;) {
    if (!in.skip_to_token(false)) return in.error("file ends inside the header (no 'end_header')");
    const std::string_view keyword = in.token();
    in.skip_blanks(false);
    if (keyword == "end_header") {
      in.rest_of_line();
      if (in.peek() == '\n') in.advance();
      break;
    }
    if (keyword == "format") {
      h.format = std::string(in.token());
      if (h.format != "ascii" && h.format != "binary_little_endian" && h.format != "binary_big_endian")
        return in.error("unknown format '" + h.format.substr(0, 24) + "'");
    } else if (keyword == "comment") {
      if (in.token() == "label") {
        int64_t id;
        if (in.skip_blanks(false) && in.read_int(id) && in.skip_blanks(false))
          h.comment_names[id] = std::string(in.rest_of_line());
      }
    } else if (keyword == "element") {
      PlyElement e;
      e.name = std::string(in.token());
      e.line = in.line();
      if (!in.skip_blanks(false) || !in.read_int(e.count) || e.count < 0)
        return in.error("element " + e.name + ": expected a count, found " + in.what_is_here());
      h.elements.push_back(std::move(e));
    } else if (keyword == "property") {
      if (h.elements.empty()) return in.error("property before any element");
      ICOMP_TRY_ASSIGN(PlyProperty p, read_ply_property(in));
      h.elements.back().properties.push_back(std::move(p));
    } else if (keyword != "obj_info") {
      return in.error("unexpected '" + std::string(keyword.substr(0, 24)) + "' in the header");
    }
    in.skip_line();
  }
  if (h.format.empty()) return in.error("the header has no 'format' line");
  return h;
}

// The mesh as the body's elements give it: positions, triangles (polygons fanned) and the label
// property per triangle.
struct PlyMeshData {
  std::vector<double> xyz;
  std::vector<int> triangles;
  std::vector<int> triangle_values;  // the label property per triangle
  bool have_vertices = false, have_labels = false;
};

// Which of an element's properties the mesh reads (-1: none): a vertex's x, y, z, a face's
// vertex_indices list and label.
struct PlyColumns {
  int axis[3] = {-1, -1, -1};
  int indices = -1, label = -1;
};

inline PlyColumns ply_columns(const PlyElement& e) {
  const bool is_vertex = e.name == "vertex", is_face = e.name == "face";
  PlyColumns c;
  for (int k = 0; k < static_cast<int>(e.properties.size()); ++k) {
    const PlyProperty& p = e.properties[static_cast<size_t>(k)];
    if (is_vertex && !p.is_list() && (p.name == "x" || p.name == "y" || p.name == "z")) c.axis[p.name[0] - 'x'] = k;
    if (is_face && p.is_list() && (p.name == "vertex_indices" || p.name == "vertex_index")) c.indices = k;
    if (is_face && !p.is_list() && p.name == "label") c.label = k;
  }
  return c;
}

// Checks an element before its entries are read: that the bytes left can hold it, and that a
// vertex element has x, y and z, a face element its list, after the vertices.
inline Status check_ply_element(const PlyElement& e, const PlyColumns& c, const PlyBody& body, bool have_vertices,
                                const std::string& filename) {
  // Each element takes at least its scalar bytes (binary) or 2 characters per value (text).
  size_t least = 0;
  for (const PlyProperty& p : e.properties)
    least += body.binary() ? ply_size(p.is_list() ? p.count_type : p.type) : 2;
  if (e.count > 0 && (least == 0 || uint64_t(e.count) > body.remaining() / least + 1))
    return make_error(ErrorCode::Parse, filename + ":" + std::to_string(e.line) + ": element " + e.name +
                                            " claims " + std::to_string(e.count) + " entries but only " +
                                            std::to_string(body.remaining()) + " bytes follow");
  const std::string where = filename + ":" + std::to_string(e.line);
  if (e.name == "vertex" && (c.axis[0] < 0 || c.axis[1] < 0 || c.axis[2] < 0))
    return make_error(ErrorCode::Parse, where + ": vertex element lacks x, y or z");
  if (e.name == "face") {
    if (c.indices < 0) return make_error(ErrorCode::Parse, where + ": face element has no vertex_indices list");
    if (!have_vertices) return make_error(ErrorCode::Parse, where + ": face element before the vertex element");
  }
  return {};
}

// One entry's values the mesh reads: its position (a vertex), its corners and label (a face).
struct PlyEntry {
  double position[3] = {0, 0, 0};
  double label_value = 0;
  std::vector<int> corners;
};

inline std::string ply_entry_name(const PlyElement& e, int64_t i) { return e.name + " " + std::to_string(i); }

// A number read from the file, for a message: whole ones as integers, others (1e300, 2.5, nan) as
// %g, never through a conversion to int64 that is undefined out of its range.
inline std::string number_text(double v) {
  if (std::abs(v) < 1e18 && v == std::floor(v)) return std::to_string(static_cast<int64_t>(v));
  char text[32];
  std::snprintf(text, sizeof text, "%g", v);
  return text;
}

// Reads entry i of element e (nv: the vertices read so far), every property of it, into `entry`.
inline Status read_ply_entry(const PlyElement& e, int64_t i, const PlyColumns& c, int64_t nv, PlyBody& body, PlyEntry& entry) {
  auto what = [&e, i] { return ply_entry_name(e, i); };
  for (int k = 0; k < static_cast<int>(e.properties.size()); ++k) {
    const PlyProperty& p = e.properties[static_cast<size_t>(k)];
    double value;
    if (!p.is_list()) {
      if (!body.read(p.type, value)) return body.error(what() + ": expected property " + p.name);
      if (k == c.axis[0] || k == c.axis[1] || k == c.axis[2]) {
        if (!std::isfinite(value)) return body.error(what() + " has a non-finite coordinate");
        entry.position[p.name[0] - 'x'] = value;
      }
      if (k == c.label) entry.label_value = value;
      continue;
    }
    double n;
    if (!body.read(p.count_type, n) || n < 0 || n != std::floor(n))
      return body.error(what() + ": expected the length of list " + p.name);
    if (n * double(body.binary() ? ply_size(p.type) : 2) > double(body.remaining()) + 1)
      return body.error(what() + ": list " + p.name + " claims " + number_text(n) +
                        " items, more than the file holds");
    for (int64_t j = 0; j < int64_t(n); ++j) {
      if (!body.read(p.type, value)) return body.error(what() + ": expected item " + std::to_string(j + 1) + " of " + p.name);
      if (k != c.indices) continue;
      if (value < 0 || value >= double(nv) || value != std::floor(value))
        return body.error(what() + " has index " + number_text(value) + " but the mesh has " +
                          std::to_string(nv) + " vertices");
      entry.corners.push_back(static_cast<int>(value));
    }
  }
  return {};
}

// Reads every entry of element e into the mesh data (a vertex element's positions, a face
// element's triangles and labels; other elements are read past).
inline Status read_ply_element(const PlyElement& e, PlyBody& body, const std::string& filename, PlyMeshData& data) {
  const PlyColumns c = ply_columns(e);
  ICOMP_TRY(check_ply_element(e, c, body, data.have_vertices, filename));
  const bool is_vertex = e.name == "vertex", is_face = e.name == "face";
  if (is_vertex) {
    data.xyz.reserve(static_cast<size_t>(3 * e.count));
    data.have_vertices = true;
  }
  if (is_face) {
    data.triangles.reserve(static_cast<size_t>(3 * e.count));
    data.have_labels = c.label >= 0;
  }
  const int64_t nv = static_cast<int64_t>(data.xyz.size() / 3);
  PlyEntry entry;
  for (int64_t i = 0; i < e.count; ++i) {
    entry.position[0] = entry.position[1] = entry.position[2] = 0;
    entry.label_value = 0;
    entry.corners.clear();
    ICOMP_TRY(read_ply_entry(e, i, c, nv, body, entry));
    if (is_vertex) data.xyz.insert(data.xyz.end(), entry.position, entry.position + 3);
    if (is_face) {
      const size_t before = data.triangles.size();
      const std::string why = fan_triangulate(data.xyz, entry.corners, data.triangles);
      if (!why.empty()) return body.error(ply_entry_name(e, i) + " " + why);
      const double label_value = entry.label_value;
      if (label_value < INT32_MIN || label_value > INT32_MAX || label_value != std::floor(label_value))
        return body.error(ply_entry_name(e, i) + " has label " + std::to_string(label_value) + ", not an integer");
      data.triangle_values.insert(data.triangle_values.end(), (data.triangles.size() - before) / 3, static_cast<int>(label_value));
    }
  }
  return {};
}

// The label property's distinct values, in increasing order, become labels 0, 1, ...; each is
// named by its "comment label" line, or else by its value.
inline void ply_labels(const std::vector<int>& triangle_values, const std::map<int64_t, std::string>& comment_names,
                       std::vector<int>& labels, std::vector<std::string>& names) {
  std::vector<int> distinct = triangle_values;
  std::sort(distinct.begin(), distinct.end());
  distinct.erase(std::unique(distinct.begin(), distinct.end()), distinct.end());
  for (int v : distinct) {
    auto it = comment_names.find(v);
    names.push_back(it == comment_names.end() ? std::to_string(v) : it->second);
  }
  for (int v : triangle_values)
    labels.push_back(static_cast<int>(std::lower_bound(distinct.begin(), distinct.end(), v) - distinct.begin()));
}

}  // namespace io_detail

inline Expected<Mesh> read_ply_bytes(std::string_view bytes, const std::string& filename) {
  using namespace io_detail;
  TextScanner in(bytes, filename);
  ICOMP_TRY_ASSIGN(const PlyHeader header, read_ply_header(in));
  PlyBody body(in, bytes, header.format != "ascii", header.format == "binary_big_endian");
  PlyMeshData data;
  for (const PlyElement& e : header.elements) ICOMP_TRY(read_ply_element(e, body, filename, data));
  if (!data.have_vertices) return make_error(ErrorCode::Parse, filename + ": no vertex element");
  std::vector<int> labels;
  std::vector<std::string> names;
  if (data.have_labels && !data.triangle_values.empty()) ply_labels(data.triangle_values, header.comment_names, labels, names);
  return build_mesh(file_name_of(filename), data.xyz, data.triangles, labels, std::move(names));
}

inline Expected<Mesh> read_ply(const std::string& path) {
  ICOMP_TRY_ASSIGN(const std::string bytes, read_file(path));
  return read_ply_bytes(bytes, path);
}

namespace io_detail {

inline std::string ply_header(const Mesh& mesh, const char* format) {
  std::string h = std::string("ply\nformat ") + format + " 1.0\ncomment written by icomp\n";
  if (mesh.has_labels())
    for (size_t id = 0; id < mesh.label_names.size(); ++id)
      h += "comment label " + std::to_string(id) + " " + mesh.label_names[id] + "\n";
  h += "element vertex " + std::to_string(mesh.V.rows()) + "\nproperty double x\nproperty double y\nproperty double z\n";
  h += "element face " + std::to_string(mesh.F.rows()) + "\nproperty list uchar int vertex_indices\n";
  if (mesh.has_labels()) h += "property int label\n";
  return h + "end_header\n";
}

}  // namespace io_detail

// Binary little-endian PLY with double positions (exact) and the per-face label property.
// The mesh must pass validate_mesh (write_ply checks it).
inline std::string write_ply_binary(const Mesh& mesh) {
  std::string out = io_detail::ply_header(mesh, "binary_little_endian");
  out.reserve(out.size() + 24 * static_cast<size_t>(mesh.V.rows()) + 17 * static_cast<size_t>(mesh.F.rows()));
  auto store_double = [&](double v) {
    uint64_t bits;
    std::memcpy(&bits, &v, 8);
    io_detail::store_le32(out, static_cast<uint32_t>(bits));
    io_detail::store_le32(out, static_cast<uint32_t>(bits >> 32));
  };
  for (Eigen::Index i = 0; i < mesh.V.rows(); ++i)
    for (int c = 0; c < 3; ++c) store_double(mesh.V(i, c));
  for (Eigen::Index f = 0; f < mesh.F.rows(); ++f) {
    out += '\3';
    for (int c = 0; c < 3; ++c) io_detail::store_le32(out, static_cast<uint32_t>(mesh.F(f, c)));
    if (mesh.has_labels()) io_detail::store_le32(out, static_cast<uint32_t>(mesh.labels(f)));
  }
  return out;
}

inline std::string write_ply_ascii(const Mesh& mesh) {
  std::string out = io_detail::ply_header(mesh, "ascii");
  for (Eigen::Index i = 0; i < mesh.V.rows(); ++i) {
    for (int c = 0; c < 3; ++c) {
      if (c) out += ' ';
      io_detail::append_double(out, mesh.V(i, c));
    }
    out += '\n';
  }
  for (Eigen::Index f = 0; f < mesh.F.rows(); ++f) {
    out += "3 " + std::to_string(mesh.F(f, 0)) + " " + std::to_string(mesh.F(f, 1)) + " " + std::to_string(mesh.F(f, 2));
    if (mesh.has_labels()) out += " " + std::to_string(mesh.labels(f));
    out += '\n';
  }
  return out;
}

inline Status write_ply(const std::string& path, const Mesh& mesh) {
  ICOMP_TRY(io_detail::validate_for_writing(path, mesh));
  return write_file(path, write_ply_binary(mesh));
}

}  // namespace icomp
