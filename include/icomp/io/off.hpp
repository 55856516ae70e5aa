// OFF meshes (the Princeton Segmentation Benchmark's format, §8's data): "OFF", then "nV nF nE",
// nV lines "x y z", nF lines "n i1 .. in" with 0-based indices; convex polygons are fanned into
// triangles, trailing colours are ignored (the input/output edge).
#pragma once

#include <cstdint>
#include <string>
#include <string_view>
#include <vector>

#include "icomp/core/mesh.hpp"
#include "icomp/io/file.hpp"
#include "icomp/io/mesh_builder.hpp"
#include "icomp/io/polygon.hpp"
#include "icomp/io/text_scanner.hpp"

namespace icomp {

inline Expected<Mesh> read_off_bytes(std::string_view bytes, const std::string& filename) {
  io_detail::TextScanner in(bytes, filename);
  if (!in.skip_to_token()) return in.error("empty file (expected an OFF header)");
  const std::string_view magic = in.token();
  if (magic != "OFF" && magic != "COFF" && magic != "NOFF" && magic != "CNOFF")
    return in.error("expected 'OFF' header, found '" + std::string(magic.substr(0, 24)) + "'");
  int64_t counts[2];
  const char* count_names[2] = {"vertex count", "face count"};
  for (int k = 0; k < 2; ++k) {
    if (!in.skip_to_token() || !in.read_int(counts[k]) || counts[k] < 0)
      return in.error(std::string("expected the ") + count_names[k] + ", found " + in.what_is_here());
  }
  const int64_t nv = counts[0], nf = counts[1];
  // A vertex takes at least 6 bytes ("0 0 0\n"), a face at least 8: a larger claim is a lie.
  if (nv > static_cast<int64_t>(in.remaining() / 6 + 1) || nf > static_cast<int64_t>(in.remaining() / 8 + 1) ||
      6 * nv + 8 * nf > static_cast<int64_t>(in.remaining()) + 2)
    return in.error("header claims " + std::to_string(nv) + " vertices and " + std::to_string(nf) +
                    " faces but only " + std::to_string(in.remaining()) + " bytes follow");
  in.skip_line();  // the edge count, which nobody keeps consistent
  std::vector<double> xyz;
  xyz.reserve(static_cast<size_t>(3 * nv));
  for (int64_t i = 0; i < nv; ++i) {
    if (!in.skip_to_token())
      return in.error("file ends after " + std::to_string(i) + " of " + std::to_string(nv) + " vertices");
    for (int c = 0; c < 3; ++c) {
      double x;
      if (!in.skip_blanks() || !in.read_double(x))
        return in.error("vertex " + std::to_string(i) + ": expected coordinate " + std::to_string(c + 1) +
                        " of 3, found " + in.what_is_here());
      if (!std::isfinite(x)) return in.error("vertex " + std::to_string(i) + " has a non-finite coordinate");
      xyz.push_back(x);
    }
    in.skip_line();
  }
  std::vector<int> triangles, corners;
  triangles.reserve(static_cast<size_t>(3 * nf));
  for (int64_t f = 0; f < nf; ++f) {
    auto face = [f] { return "face " + std::to_string(f); };
    if (!in.skip_to_token())
      return in.error("file ends after " + std::to_string(f) + " of " + std::to_string(nf) + " faces");
    int64_t n;
    if (!in.read_int(n) || n < 0) return in.error(face() + ": expected a vertex count, found " + in.what_is_here());
    if (n > static_cast<int64_t>(in.remaining() / 2 + 1))
      return in.error(face() + " claims " + std::to_string(n) + " vertices, more than the file holds");
    corners.clear();
    for (int64_t k = 0; k < n; ++k) {
      int64_t index;
      if (!in.skip_blanks() || !in.read_int(index))
        return in.error(face() + ": expected vertex index " + std::to_string(k + 1) + " of " + std::to_string(n) +
                        ", found " + in.what_is_here());
      if (index < 0 || index >= nv)
        return in.error(face() + " has index " + std::to_string(index) + " but the mesh has " + std::to_string(nv) +
                        " vertices");
      corners.push_back(static_cast<int>(index));
    }
    const std::string why = io_detail::fan_triangulate(xyz, corners, triangles);
    if (!why.empty()) return in.error(face() + " " + why);
    in.skip_line();
  }
  return io_detail::build_mesh(file_name_of(filename), xyz, triangles);
}

inline Expected<Mesh> read_off(const std::string& path) {
  ICOMP_TRY_ASSIGN(const std::string bytes, read_file(path));
  return read_off_bytes(bytes, path);
}

// The mesh must pass validate_mesh (write_off checks it).
inline std::string write_off_bytes(const Mesh& mesh) {
  std::string out = "OFF\n" + std::to_string(mesh.V.rows()) + " " + std::to_string(mesh.F.rows()) + " 0\n";
  out.reserve(out.size() + static_cast<size_t>(mesh.V.rows()) * 40 + static_cast<size_t>(mesh.F.rows()) * 20);
  for (Eigen::Index i = 0; i < mesh.V.rows(); ++i) {
    for (int c = 0; c < 3; ++c) {
      if (c) out += ' ';
      io_detail::append_double(out, mesh.V(i, c));
    }
    out += '\n';
  }
  for (Eigen::Index f = 0; f < mesh.F.rows(); ++f) {
    out += '3';
    for (int c = 0; c < 3; ++c) {
      out += ' ';
      io_detail::append_int(out, mesh.F(f, c));
    }
    out += '\n';
  }
  return out;
}

inline Status write_off(const std::string& path, const Mesh& mesh) {
  ICOMP_TRY(io_detail::validate_for_writing(path, mesh));
  return write_file(path, write_off_bytes(mesh));
}

}  // namespace icomp
