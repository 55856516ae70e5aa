// Turns the flat arrays a reader fills (3 doubles per vertex, 3 indices per triangle, one label id
// per triangle) into a Mesh, and checks a Mesh before a writer flattens it (the input/output edge).
#pragma once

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

// Writers refuse meshes that would produce unreadable files (indices out of range, NaN).
inline Status validate_for_writing(const std::string& path, const Mesh& mesh) {
  Status valid = validate_mesh(mesh);
  if (!valid) return make_error(ErrorCode::InvalidArgument, path + ": cannot write: " + valid.error().message);
  return {};
}

}  // namespace io_detail
}  // namespace icomp
