// Painted per-vertex preservation weights W_i (§7.3) given with a collection instead of painted on
// the page: a weight file (one number per vertex) or "label → weight" rules evaluated on a mesh's
// final face labels. A higher weight keeps that part's shape truer to its rest shape in §5.2 (the
// part may still move rigidly).
#pragma once

#include <Eigen/Core>
#include <algorithm>
#include <cmath>
#include <map>
#include <string>
#include <string_view>
#include <vector>

#include "icomp/core/error.hpp"
#include "icomp/core/mesh.hpp"
#include "icomp/io/file.hpp"
#include "icomp/io/text_scanner.hpp"

namespace icomp {

// A weight of 0 means "free to deform", but every ARAP cell weight must be positive: this is the
// floor the collection's weights reach the pipeline with (the page's painted 0 gets the same).
constexpr double kMinimumVertexWeight = 1e-3;

inline bool is_vertex_weight(double w) { return std::isfinite(w) && w >= 0; }

// A weight file's text: one non-negative finite number per vertex of the mesh `mesh_name`, in the
// mesh's vertex order, separated by blanks or line ends; '#' starts a comment running to the line
// end. `file` names the file in every error.
inline Expected<Eigen::VectorXd> parse_vertex_weights(std::string_view text, const std::string& file,
                                                      const std::string& mesh_name, int num_vertices) {
  io_detail::TextScanner scanner(text, file);
  std::vector<double> values;
  while (scanner.skip_to_token()) {
    const std::string entry = "weight of vertex " + std::to_string(values.size()) + " of mesh " + mesh_name;
    double w = 0;
    if (!scanner.read_double(w)) return scanner.error(entry + ": expected a number, found " + scanner.what_is_here());
    if (!is_vertex_weight(w)) {
      std::string shown;
      io_detail::append_double(shown, w);
      return scanner.error(entry + " is " + shown + "; weights must be finite and >= 0");
    }
    values.push_back(w);
  }
  if (static_cast<int>(values.size()) != num_vertices)
    return make_error(ErrorCode::Parse, file + ": " + std::to_string(values.size()) + " vertex weights for mesh " + mesh_name +
                                            ", which has " + std::to_string(num_vertices) + " vertices");
  return Eigen::VectorXd(Eigen::Map<const Eigen::VectorXd>(values.data(), static_cast<Eigen::Index>(values.size())));
}

inline Expected<Eigen::VectorXd> read_vertex_weights(const std::string& path, const std::string& mesh_name, int num_vertices,
                                                     std::uint64_t max_bytes = kMaxInputFileBytes) {
  ICOMP_TRY_ASSIGN(const std::string text, read_file(path, max_bytes));
  return parse_vertex_weights(text, path, mesh_name, num_vertices);
}

// "label → weight" rules on a labelled mesh: a face weighs its label's rule (1 without one), and a
// vertex the largest weight among its faces, so a boundary vertex never weakens a preserved
// region. A vertex in no face weighs 1.
inline Eigen::VectorXd region_vertex_weights(const Mesh& mesh, const std::map<std::string, double>& rules) {
  std::vector<double> label_weight(mesh.label_names.size(), 1.0);
  for (size_t l = 0; l < mesh.label_names.size(); ++l) {
    const auto rule = rules.find(mesh.label_names[l]);
    if (rule != rules.end()) label_weight[l] = rule->second;
  }
  Eigen::VectorXd W = Eigen::VectorXd::Constant(mesh.num_vertices(), -1.0);  // -1: in no face yet
  for (int f = 0; f < mesh.num_faces(); ++f) {
    const double w = mesh.has_labels() ? label_weight[mesh.labels(f)] : 1.0;
    for (int k = 0; k < 3; ++k) W(mesh.F(f, k)) = std::max(W(mesh.F(f, k)), w);
  }
  for (Eigen::Index v = 0; v < W.size(); ++v)
    if (W(v) < 0) W(v) = 1.0;
  return W;
}

}  // namespace icomp
