// Turns the flat arrays a reader fills (3 doubles per vertex, 3 indices per triangle, one label id
// per triangle) into a Mesh, and checks a Mesh before a writer flattens it (the input/output edge).
#pragma once

#include <algorithm>
#include <cstdint>
#include <cstring>
#include <string>
#include <vector>

#include "icomp/core/mesh.hpp"

namespace icomp {
namespace io_detail {

inline Mesh build_mesh(std::string name, const std::vector<double>& xyz, const std::vector<int>& triangles,
                       const std::vector<int>& labels = {}, std::vector<std::string> label_names = {}) {
  Mesh mesh;
  mesh.name = std::move(name);
  const Eigen::Index nv = static_cast<Eigen::Index>(xyz.size() / 3);
  const Eigen::Index nf = static_cast<Eigen::Index>(triangles.size() / 3);
  mesh.V = Eigen::Map<const Eigen::Matrix<double, Eigen::Dynamic, 3, Eigen::RowMajor>>(xyz.data(), nv, 3);
  mesh.F = Eigen::Map<const Eigen::Matrix<int, Eigen::Dynamic, 3, Eigen::RowMajor>>(triangles.data(), nf, 3);
  if (!labels.empty()) {
    mesh.labels = Eigen::Map<const Eigen::VectorXi>(labels.data(), static_cast<Eigen::Index>(labels.size()));
    mesh.label_names = std::move(label_names);
  }
  return mesh;
}

inline std::string display_name(const Mesh& mesh) { return mesh.name.empty() ? std::string("the mesh") : mesh.name; }

// Merges vertices with exactly equal positions (formats like STL store every corner on its own).
// Survivors keep their first occurrence's order, so input without duplicates is unchanged.
inline void weld_coincident_vertices(std::vector<double>& xyz, std::vector<int>& triangles) {
  const size_t n = xyz.size() / 3;
  std::vector<int> order(n);
  for (size_t i = 0; i < n; ++i) order[i] = static_cast<int>(i);
  auto less = [&](int a, int b) {
    for (int c = 0; c < 3; ++c)
      if (xyz[3 * a + c] != xyz[3 * b + c]) return xyz[3 * a + c] < xyz[3 * b + c];
    return a < b;
  };
  std::sort(order.begin(), order.end(), less);
  std::vector<int> representative(n);
  for (size_t k = 0; k < n; ++k) {
    const int v = order[k];
    const bool same = k > 0 && std::equal(&xyz[3 * v], &xyz[3 * v] + 3, &xyz[3 * order[k - 1]]);
    representative[v] = same ? representative[order[k - 1]] : v;
  }
  std::vector<int> new_index(n, -1);
  std::vector<double> welded;
  welded.reserve(xyz.size());
  for (size_t v = 0; v < n; ++v) {
    if (representative[v] != static_cast<int>(v)) continue;
    new_index[v] = static_cast<int>(welded.size() / 3);
    welded.insert(welded.end(), &xyz[3 * v], &xyz[3 * v] + 3);
  }
  for (int& t : triangles) t = new_index[representative[t]];
  xyz = std::move(welded);
}

// Little-endian scalars at an unaligned position, independent of the host's byte order.
inline uint32_t load_le32(const char* p) {
  const auto* b = reinterpret_cast<const unsigned char*>(p);
  return uint32_t(b[0]) | uint32_t(b[1]) << 8 | uint32_t(b[2]) << 16 | uint32_t(b[3]) << 24;
}
inline float load_le_float(const char* p) {
  const uint32_t bits = load_le32(p);
  float f;
  std::memcpy(&f, &bits, 4);
  return f;
}
inline void store_le32(std::string& out, uint32_t v) {
  for (int k = 0; k < 4; ++k) out += static_cast<char>((v >> (8 * k)) & 0xff);
}
inline void store_le_float(std::string& out, float f) {
  uint32_t bits;
  std::memcpy(&bits, &f, 4);
  store_le32(out, bits);
}

// Writers refuse meshes that would produce unreadable files (indices out of range, NaN).
inline Status validate_for_writing(const std::string& path, const Mesh& mesh) {
  Status valid = validate_mesh(mesh);
  if (!valid) return make_error(ErrorCode::InvalidArgument, path + ": cannot write: " + valid.error().message);
  return {};
}

}  // namespace io_detail
}  // namespace icomp
