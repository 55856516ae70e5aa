// The triangle mesh every stage passes around (§3): positions, faces and optional per-face
// semantic labels. Plain Eigen matrices, so stages and bindings can read it without adapters.
#pragma once

#include <Eigen/Core>
#include <Eigen/Geometry>
#include <cmath>
#include <string>
#include <vector>

#include "icomp/core/error.hpp"

namespace icomp {

struct Mesh {
  std::string name;                     // what errors call the mesh (usually its file name)
  Eigen::MatrixXd V;                    // #V by 3 vertex positions
  Eigen::MatrixXi F;                    // #F by 3 vertex indices, counter-clockwise seen from outside
  Eigen::VectorXi labels;               // #F label ids into label_names, or empty when unlabelled
  std::vector<std::string> label_names;

  int num_vertices() const { return static_cast<int>(V.rows()); }
  int num_faces() const { return static_cast<int>(F.rows()); }
  bool has_labels() const { return labels.size() == F.rows() && F.rows() > 0; }
};

// Checks the invariants every stage relies on: V is #V×3 and finite, F is #F×3 with indices in
// range, labels (when present) cover every face with a valid id. The message names the mesh and
// the first offending vertex or face.
inline Status validate_mesh(const Mesh& mesh) {
  const std::string who = mesh.name.empty() ? std::string("mesh") : mesh.name;
  if (mesh.V.cols() != 3 && mesh.V.rows() > 0)
    return make_error(ErrorCode::InvalidArgument, who + ": V must have 3 columns");
  if (mesh.F.cols() != 3 && mesh.F.rows() > 0)
    return make_error(ErrorCode::InvalidArgument, who + ": F must have 3 columns");
  for (Eigen::Index i = 0; i < mesh.V.rows(); ++i)
    for (int c = 0; c < 3; ++c)
      if (!std::isfinite(mesh.V(i, c)))
        return make_error(ErrorCode::InvalidArgument,
                          who + ": vertex " + std::to_string(i) + " has a non-finite coordinate");
  for (Eigen::Index f = 0; f < mesh.F.rows(); ++f)
    for (int c = 0; c < 3; ++c)
      if (mesh.F(f, c) < 0 || mesh.F(f, c) >= mesh.V.rows())
        return make_error(ErrorCode::InvalidArgument,
                          who + ": face " + std::to_string(f) + " references vertex " +
                              std::to_string(mesh.F(f, c)) + " of " + std::to_string(mesh.V.rows()));
  if (mesh.labels.size() != 0) {
    if (mesh.labels.size() != mesh.F.rows())
      return make_error(ErrorCode::InvalidArgument,
                        who + ": " + std::to_string(mesh.labels.size()) + " labels for " +
                            std::to_string(mesh.F.rows()) + " faces");
    for (Eigen::Index f = 0; f < mesh.labels.size(); ++f)
      if (mesh.labels(f) < 0 || mesh.labels(f) >= static_cast<int>(mesh.label_names.size()))
        return make_error(ErrorCode::InvalidArgument,
                          who + ": face " + std::to_string(f) + " has label id " +
                              std::to_string(mesh.labels(f)) + " without a name");
  }
  return {};
}

// Length of the bounding-box diagonal; the scale most relative tolerances are stated in.
inline double bounding_box_diagonal(const Eigen::MatrixXd& V) {
  if (V.rows() == 0) return 0.0;
  return (V.colwise().maxCoeff() - V.colwise().minCoeff()).norm();
}

// Per-face unit normals (#F by 3); a degenerate face gets a zero normal.
inline Eigen::MatrixXd face_normals(const Eigen::MatrixXd& V, const Eigen::MatrixXi& F) {
  Eigen::MatrixXd N(F.rows(), 3);
  for (Eigen::Index f = 0; f < F.rows(); ++f) {
    const Eigen::Vector3d a = V.row(F(f, 0)), b = V.row(F(f, 1)), c = V.row(F(f, 2));
    Eigen::Vector3d n = (b - a).cross(c - a);
    const double len = n.norm();
    N.row(f) = len > 0 ? Eigen::Vector3d(n / len) : Eigen::Vector3d::Zero();
  }
  return N;
}

// Per-face areas (#F).
inline Eigen::VectorXd face_areas(const Eigen::MatrixXd& V, const Eigen::MatrixXi& F) {
  Eigen::VectorXd A(F.rows());
  for (Eigen::Index f = 0; f < F.rows(); ++f) {
    const Eigen::Vector3d a = V.row(F(f, 0)), b = V.row(F(f, 1)), c = V.row(F(f, 2));
    A(f) = 0.5 * (b - a).cross(c - a).norm();
  }
  return A;
}

// Area-weighted vertex normals (#V by 3), the normals contours interpolate (§4).
inline Eigen::MatrixXd vertex_normals(const Eigen::MatrixXd& V, const Eigen::MatrixXi& F) {
  Eigen::MatrixXd N = Eigen::MatrixXd::Zero(V.rows(), 3);
  for (Eigen::Index f = 0; f < F.rows(); ++f) {
    const Eigen::Vector3d a = V.row(F(f, 0)), b = V.row(F(f, 1)), c = V.row(F(f, 2));
    const Eigen::Vector3d n = (b - a).cross(c - a);  // length = 2·area: area weighting for free
    for (int k = 0; k < 3; ++k) N.row(F(f, k)) += n.transpose();
  }
  for (Eigen::Index i = 0; i < N.rows(); ++i) {
    const double len = N.row(i).norm();
    if (len > 0) N.row(i) /= len;
  }
  return N;
}

// Signed volume enclosed by a closed, outward-oriented mesh.
inline double signed_volume(const Eigen::MatrixXd& V, const Eigen::MatrixXi& F) {
  double vol = 0;
  for (Eigen::Index f = 0; f < F.rows(); ++f) {
    const Eigen::Vector3d a = V.row(F(f, 0)), b = V.row(F(f, 1)), c = V.row(F(f, 2));
    vol += a.dot(b.cross(c));
  }
  return vol / 6.0;
}

}  // namespace icomp
