// Per-face semantic label files, the segmentations a collection is built from (§3): Labeled-PSB
// "<id>_labels.txt" (a label name line, then a line of 1-based face indices, pairs repeating) and
// ".seg" (one integer per face per line; labels named by their value). Every face must get exactly
// one label; errors name the file, the line and the face.
#pragma once

#include <algorithm>
#include <cstdint>
#include <string>
#include <string_view>
#include <vector>

#include "icomp/core/mesh.hpp"
#include "icomp/io/file.hpp"
#include "icomp/io/label_name.hpp"
#include "icomp/io/mesh_builder.hpp"
#include "icomp/io/text_scanner.hpp"

namespace icomp {

inline Status read_psb_labels_bytes(std::string_view bytes, const std::string& filename, Mesh& mesh) {
  io_detail::TextScanner in(bytes, filename);
  const int64_t nf = mesh.F.rows();
  Eigen::VectorXi labels = Eigen::VectorXi::Constant(mesh.F.rows(), -1);
  std::vector<std::string> names;
  while (in.skip_to_token(false)) {
    const std::string name(in.rest_of_line());
    if (const std::string why = label_name_problem(name); !why.empty()) return in.error(why);
    int id = static_cast<int>(std::find(names.begin(), names.end(), name) - names.begin());
    if (id == static_cast<int>(names.size())) names.push_back(name);
    in.skip_line();
    if (in.at_end()) return in.error("label '" + name + "' has no line of face indices");
    while (in.skip_blanks(false)) {
      int64_t index;
      if (!in.read_int(index) || in.peek() == '/')
        return in.error("label '" + shown_name(name) + "': expected a face index, found " + in.what_is_here());
      if (index < 1 || index > nf)
        return in.error("label '" + name + "': face " + std::to_string(index) + " is out of range (" +
                        io_detail::display_name(mesh) + " has " + std::to_string(nf) + " faces, numbered from 1)");
      int& slot = labels(static_cast<Eigen::Index>(index - 1));
      if (slot >= 0)
        return in.error("face " + std::to_string(index) + " is labelled twice, '" + names[slot] + "' and '" +
                        name + "'");
      slot = id;
    }
    in.skip_line();
  }
  if (names.empty()) return make_error(ErrorCode::Parse, filename + ": empty label file");
  for (Eigen::Index f = 0; f < labels.size(); ++f)
    if (labels(f) < 0) {
      const auto missing = (labels.array() < 0).count();
      return make_error(ErrorCode::Parse, filename + ": face " + std::to_string(f + 1) + " (1-based) has no label (" +
                                              std::to_string(missing) + " of " + std::to_string(nf) +
                                              " faces of " + io_detail::display_name(mesh) + " are unlabelled)");
    }
  mesh.labels = std::move(labels);
  mesh.label_names = std::move(names);
  return {};
}

inline Status read_seg_bytes(std::string_view bytes, const std::string& filename, Mesh& mesh) {
  io_detail::TextScanner in(bytes, filename);
  const int64_t nf = mesh.F.rows();
  std::vector<int> values;
  values.reserve(static_cast<size_t>(nf));
  while (in.skip_to_token(false)) {
    int64_t value;
    if (!in.read_int(value) || in.peek() == '/' || value < INT32_MIN || value > INT32_MAX)
      return in.error("face " + std::to_string(values.size()) + ": expected an integer label, found " +
                      in.what_is_here());
    if (static_cast<int64_t>(values.size()) == nf)
      return in.error("more labels than the " + std::to_string(nf) + " faces of " + io_detail::display_name(mesh));
    if (in.skip_blanks(false))
      return in.error("face " + std::to_string(values.size()) + ": expected one label per line, found " +
                      in.what_is_here());
    values.push_back(static_cast<int>(value));
  }
  if (static_cast<int64_t>(values.size()) != nf)
    return make_error(ErrorCode::Parse, filename + ": " + std::to_string(values.size()) + " labels for the " +
                                            std::to_string(nf) + " faces of " + io_detail::display_name(mesh) + " (face " +
                                            std::to_string(values.size()) + " onwards have none)");
  std::vector<int> distinct = values;
  std::sort(distinct.begin(), distinct.end());
  distinct.erase(std::unique(distinct.begin(), distinct.end()), distinct.end());
  Eigen::VectorXi labels(mesh.F.rows());
  for (Eigen::Index f = 0; f < labels.size(); ++f)
    labels(f) = static_cast<int>(std::lower_bound(distinct.begin(), distinct.end(), values[f]) - distinct.begin());
  mesh.labels = std::move(labels);
  mesh.label_names.clear();
  for (int v : distinct) mesh.label_names.push_back(std::to_string(v));
  return {};
}

// By the file name: ".seg" files, otherwise Labeled-PSB. The mesh is unchanged on error.
inline Status read_labels_bytes(std::string_view bytes, const std::string& filename, Mesh& mesh) {
  if (extension_of(filename) == ".seg") return read_seg_bytes(bytes, filename, mesh);
  return read_psb_labels_bytes(bytes, filename, mesh);
}

inline Status read_labels(const std::string& path, Mesh& mesh, std::uint64_t max_bytes = kMaxInputFileBytes) {
  ICOMP_TRY_ASSIGN(const std::string bytes, read_file(path, max_bytes));
  return read_labels_bytes(bytes, path, mesh);
}

// Labeled-PSB text: each label with faces, in label id order. The mesh must have labels.
inline std::string write_psb_labels_bytes(const Mesh& mesh) {
  std::vector<std::string> lines(mesh.label_names.size());
  for (Eigen::Index f = 0; f < mesh.labels.size(); ++f) {
    std::string& line = lines[static_cast<size_t>(mesh.labels(f))];
    if (!line.empty()) line += ' ';
    io_detail::append_int(line, f + 1);
  }
  std::string out;
  for (size_t id = 0; id < lines.size(); ++id)
    if (!lines[id].empty()) out += mesh.label_names[id] + "\n" + lines[id] + "\n";
  return out;
}

// One label id per line; names are lost (a .seg file reads back with names "0", "1", ...).
inline std::string write_seg_bytes(const Mesh& mesh) {
  std::string out;
  out.reserve(static_cast<size_t>(mesh.labels.size()) * 3);
  for (Eigen::Index f = 0; f < mesh.labels.size(); ++f) {
    io_detail::append_int(out, mesh.labels(f));
    out += '\n';
  }
  return out;
}

inline Status write_labels(const std::string& path, const Mesh& mesh) {
  if (!mesh.has_labels()) return make_error(ErrorCode::InvalidArgument, path + ": " + io_detail::display_name(mesh) + " has no labels");
  ICOMP_TRY(io_detail::validate_for_writing(path, mesh));
  return write_file(path, extension_of(path) == ".seg" ? write_seg_bytes(mesh) : write_psb_labels_bytes(mesh));
}

}  // namespace icomp
