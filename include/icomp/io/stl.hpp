// STL meshes, binary and ASCII, the format components are printed from (§6): a triangle soup whose
// exactly coincident corners are welded on read; the solids of a multi-solid ASCII file become
// labels. Writers emit float32 binary (or ASCII) with face normals (the input/output edge).
#pragma once

#include <algorithm>
#include <cstdint>
#include <string>
#include <string_view>
#include <vector>

#include "icomp/core/mesh.hpp"
#include "icomp/io/file.hpp"
#include "icomp/io/mesh_builder.hpp"
#include "icomp/io/text_scanner.hpp"

namespace icomp {
namespace io_detail {

inline Expected<Mesh> read_stl_binary_bytes(std::string_view bytes, const std::string& filename) {
  if (bytes.size() < 84)
    return make_error(ErrorCode::Parse, filename + ": truncated binary STL (" + std::to_string(bytes.size()) +
                                            " bytes, the header alone takes 84)");
  const uint64_t count = load_le32(bytes.data() + 80);
  // Fewer triangles than whole records would drop the rest unseen; a few trailing bytes are tolerated.
  if (84 + 50 * count > bytes.size() || (bytes.size() - 84) / 50 > count)
    return make_error(ErrorCode::Parse, filename + ": header claims " + std::to_string(count) +
                                            " triangles but the file holds " +
                                            std::to_string((bytes.size() - 84) / 50));
  std::vector<double> xyz(static_cast<size_t>(9 * count));
  std::vector<int> triangles(static_cast<size_t>(3 * count));
  for (size_t t = 0; t < count; ++t) {
    const char* record = bytes.data() + 84 + 50 * t + 12;  // after the stored normal
    for (int k = 0; k < 9; ++k) {
      const double x = load_le_float(record + 4 * k);
      if (!std::isfinite(x))
        return make_error(ErrorCode::Parse, filename + ": triangle " + std::to_string(t) +
                                                " has a non-finite coordinate");
      xyz[9 * t + k] = x;
    }
    for (int k = 0; k < 3; ++k) triangles[3 * t + k] = static_cast<int>(3 * t + k);
  }
  weld_coincident_vertices(xyz, triangles);
  return build_mesh(file_name_of(filename), xyz, triangles);
}

inline Expected<Mesh> read_stl_ascii_bytes(std::string_view bytes, const std::string& filename) {
  TextScanner in(bytes, filename);
  std::vector<double> xyz;
  std::vector<int> triangles, labels;
  std::vector<std::string> solids;  // distinct names; solids sharing a name share a label
  int corners = -1;                 // corners of the open facet; -1 outside a facet
  int solid = -1;
  bool in_solid = false;
  while (in.skip_to_token(false)) {
    const std::string_view keyword = in.token();
    auto triangle = [&triangles] { return "triangle " + std::to_string(triangles.size() / 3); };
    if (keyword == "solid") {
      if (in_solid) return in.error("'solid' inside an open solid");
      in_solid = true;
      in.skip_blanks(false);
      std::string name(in.rest_of_line());
      if (name.empty()) name = "solid";
      solid = static_cast<int>(std::find(solids.begin(), solids.end(), name) - solids.begin());
      if (solid == static_cast<int>(solids.size())) solids.push_back(name);
    } else if (!in_solid) {
      return in.error("expected 'solid', found '" + std::string(keyword.substr(0, 24)) + "'");
    } else if (keyword == "facet") {
      if (corners >= 0) return in.error(triangle() + ": 'facet' inside an open facet");
      corners = 0;
    } else if (keyword == "vertex") {
      if (corners < 0) return in.error("'vertex' outside a facet");
      if (corners == 3) return in.error(triangle() + " has more than 3 vertices");
      for (int c = 0; c < 3; ++c) {
        double x;
        if (!in.skip_blanks(false) || !in.read_double(x))
          return in.error(triangle() + ": expected coordinate " + std::to_string(c + 1) + " of 3, found " +
                          in.what_is_here());
        if (!std::isfinite(x)) return in.error(triangle() + " has a non-finite coordinate");
        xyz.push_back(x);
      }
      ++corners;
    } else if (keyword == "endfacet") {
      if (corners != 3) return in.error(triangle() + " has " + std::to_string(std::max(corners, 0)) + " vertices, not 3");
      for (int k = 0; k < 3; ++k) triangles.push_back(static_cast<int>(xyz.size() / 3) - 3 + k);
      labels.push_back(solid);
      corners = -1;
    } else if (keyword == "endsolid") {
      if (corners >= 0) return in.error(triangle() + ": 'endsolid' inside an open facet");
      in_solid = false;
    } else if (keyword != "outer" && keyword != "endloop") {
      return in.error("unexpected '" + std::string(keyword.substr(0, 24)) + "'");
    }
    in.skip_line();
  }
  if (solids.empty()) return in.error("empty file (expected 'solid')");
  if (in_solid) return in.error("file ends inside solid '" + solids[static_cast<size_t>(solid)] + "' (no 'endsolid')");
  weld_coincident_vertices(xyz, triangles);
  if (solids.size() < 2) return build_mesh(file_name_of(filename), xyz, triangles);
  return build_mesh(file_name_of(filename), xyz, triangles, labels, solids);
}

}  // namespace io_detail

// Binary when the size matches the triangle count in the header (some binary files start with
// "solid" too), ASCII when the text starts with "solid", binary otherwise.
inline Expected<Mesh> read_stl_bytes(std::string_view bytes, const std::string& filename) {
  if (bytes.size() >= 84 && 84 + 50 * uint64_t(io_detail::load_le32(bytes.data() + 80)) == bytes.size())
    return io_detail::read_stl_binary_bytes(bytes, filename);
  std::string_view text = bytes;
  if (text.substr(0, 3) == "\xEF\xBB\xBF") text.remove_prefix(3);
  while (!text.empty() && io_detail::is_delimiter(text.front())) text.remove_prefix(1);
  if (text.substr(0, 5) == "solid") return io_detail::read_stl_ascii_bytes(bytes, filename);
  return io_detail::read_stl_binary_bytes(bytes, filename);
}

inline Expected<Mesh> read_stl(const std::string& path) {
  ICOMP_TRY_ASSIGN(const std::string bytes, read_file(path));
  return read_stl_bytes(bytes, path);
}

// Float32 binary STL; labels are not stored. The mesh must pass validate_mesh.
inline std::string write_stl_binary(const Mesh& mesh) {
  std::string out = "binary STL written by icomp";
  out.resize(80, ' ');
  io_detail::store_le32(out, static_cast<uint32_t>(mesh.F.rows()));
  out.reserve(84 + 50 * static_cast<size_t>(mesh.F.rows()));
  const Eigen::MatrixXd N = face_normals(mesh.V, mesh.F);
  for (Eigen::Index f = 0; f < mesh.F.rows(); ++f) {
    for (int c = 0; c < 3; ++c) io_detail::store_le_float(out, static_cast<float>(N(f, c)));
    for (int k = 0; k < 3; ++k)
      for (int c = 0; c < 3; ++c) io_detail::store_le_float(out, static_cast<float>(mesh.V(mesh.F(f, k), c)));
    out += std::string(2, '\0');
  }
  return out;
}

// ASCII STL at float precision; with labels, one solid per label (read_stl_bytes turns them back).
inline std::string write_stl_ascii(const Mesh& mesh) {
  std::string out;
  const Eigen::MatrixXd N = face_normals(mesh.V, mesh.F);
  const int solids = mesh.has_labels() ? static_cast<int>(mesh.label_names.size()) : 1;
  char buffer[160];
  for (int s = 0; s < solids; ++s) {
    const std::string name = mesh.has_labels() ? mesh.label_names[static_cast<size_t>(s)] : mesh.name;
    out += "solid " + name + "\n";
    for (Eigen::Index f = 0; f < mesh.F.rows(); ++f) {
      if (mesh.has_labels() && mesh.labels(f) != s) continue;
      std::snprintf(buffer, sizeof buffer, "facet normal %.9g %.9g %.9g\nouter loop\n", N(f, 0), N(f, 1), N(f, 2));
      out += buffer;
      for (int k = 0; k < 3; ++k) {
        const auto p = mesh.V.row(mesh.F(f, k)).cast<float>();
        std::snprintf(buffer, sizeof buffer, "vertex %.9g %.9g %.9g\n", double(p(0)), double(p(1)), double(p(2)));
        out += buffer;
      }
      out += "endloop\nendfacet\n";
    }
    out += "endsolid " + name + "\n";
  }
  return out;
}

inline Status write_stl(const std::string& path, const Mesh& mesh) {
  ICOMP_TRY(io_detail::validate_for_writing(path, mesh));
  return write_file(path, write_stl_binary(mesh));
}

}  // namespace icomp
