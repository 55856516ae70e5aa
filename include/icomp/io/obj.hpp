// Wavefront OBJ meshes: "v x y z" and "f a b c ..." (1-based or negative relative indices, with or
// without /vt/vn); groups become the face labels a segmented mesh carries (§3). Convex polygons
// are fanned into triangles (the input/output edge).
#pragma once

#include <algorithm>
#include <array>
#include <cstdint>
#include <string>
#include <string_view>
#include <vector>

#include "icomp/core/mesh.hpp"
#include "icomp/io/file.hpp"
#include "icomp/io/label_name.hpp"
#include "icomp/io/mesh_builder.hpp"
#include "icomp/io/polygon.hpp"
#include "icomp/io/text_scanner.hpp"

namespace icomp {

// Labels come from `g` groups when the file has any, else from `o` objects, else from `usemtl`
// materials: exporters often write all three, and `g` is the one segmentation tools use. Faces
// before the first statement of that kind get the label "default".
inline Expected<Mesh> read_obj_bytes(std::string_view bytes, const std::string& filename) {
  io_detail::TextScanner in(bytes, filename);
  std::vector<double> xyz;
  std::vector<int> triangles, corners;
  // Per kind (g, o, usemtl): the names seen, the current one, and each triangle's.
  std::array<std::vector<std::string>, 3> names;
  std::array<int, 3> current = {-1, -1, -1};
  std::array<std::vector<int>, 3> triangle_names;
  int64_t face = 0;
  if (bytes.empty()) return in.error("empty file");
  while (in.skip_to_token()) {
    const std::string_view keyword = in.token();
    if (keyword == "v") {
      for (int c = 0; c < 3; ++c) {
        double x;
        if (!in.skip_blanks() || !in.read_double(x))
          return in.error("vertex " + std::to_string(xyz.size() / 3 + 1) + ": expected coordinate " +
                          std::to_string(c + 1) + " of 3, found " + in.what_is_here());
        if (!std::isfinite(x))
          return in.error("vertex " + std::to_string(xyz.size() / 3 + 1) + " has a non-finite coordinate");
        xyz.push_back(x);
      }
    } else if (keyword == "f") {
      const int64_t nv = static_cast<int64_t>(xyz.size() / 3);
      auto name = [face] { return "face " + std::to_string(face + 1); };
      corners.clear();
      while (in.skip_blanks()) {
        int64_t index;
        if (!in.read_int(index))
          return in.error(name() + ": expected a vertex index, found " + in.what_is_here());
        in.token();  // the /vt/vn part, which positions do not need
        const int64_t resolved = index < 0 ? nv + index : index - 1;
        if (index == 0 || resolved < 0 || resolved >= nv)
          return in.error(name() + " has index " + std::to_string(index) + " but the mesh has " + std::to_string(nv) +
                          " vertices");
        corners.push_back(static_cast<int>(resolved));
      }
      const size_t before = triangles.size();
      const std::string why = io_detail::fan_triangulate(xyz, corners, triangles);
      if (!why.empty()) return in.error(name() + " " + why);
      for (size_t t = before; t < triangles.size(); t += 3)
        for (int k = 0; k < 3; ++k) triangle_names[k].push_back(current[k]);
      ++face;
    } else if (keyword == "g" || keyword == "o" || keyword == "usemtl") {
      const int kind = keyword == "g" ? 0 : keyword == "o" ? 1 : 2;
      in.skip_blanks();
      std::string name(in.rest_of_line());
      if (name.empty()) name = "default";
      if (const std::string why = label_name_problem(name); !why.empty()) return in.error(why);
      auto& list = names[kind];
      current[kind] = static_cast<int>(std::find(list.begin(), list.end(), name) - list.begin());
      if (current[kind] == static_cast<int>(list.size())) list.push_back(name);
    }
    in.skip_line();
  }
  if (xyz.empty()) return make_error(ErrorCode::Parse, filename + ": no vertices");
  std::vector<int> labels;
  std::vector<std::string> label_names;
  for (int kind = 0; kind < 3 && label_names.empty(); ++kind) {
    if (names[kind].empty() || triangles.empty()) continue;
    // Renumber by first use so label ids follow the face order and unused names vanish.
    std::vector<int> id_of(names[kind].size() + 1, -1);
    for (int n : triangle_names[kind]) {
      int& id = id_of[static_cast<size_t>(n + 1)];
      if (id < 0) {
        id = static_cast<int>(label_names.size());
        label_names.push_back(n < 0 ? std::string("default") : names[kind][static_cast<size_t>(n)]);
      }
      labels.push_back(id);
    }
  }
  return io_detail::build_mesh(file_name_of(filename), xyz, triangles, labels, std::move(label_names));
}

inline Expected<Mesh> read_obj(const std::string& path) {
  ICOMP_TRY_ASSIGN(const std::string bytes, read_file(path));
  return read_obj_bytes(bytes, path);
}

// Labels become `g` groups, opened whenever the label changes, so faces keep their order.
// The mesh must pass validate_mesh (write_obj checks it).
inline std::string write_obj_bytes(const Mesh& mesh) {
  std::string out;
  out.reserve(static_cast<size_t>(mesh.V.rows()) * 40 + static_cast<size_t>(mesh.F.rows()) * 24);
  for (Eigen::Index i = 0; i < mesh.V.rows(); ++i) {
    out += 'v';
    for (int c = 0; c < 3; ++c) {
      out += ' ';
      io_detail::append_double(out, mesh.V(i, c));
    }
    out += '\n';
  }
  int open_label = -1;
  for (Eigen::Index f = 0; f < mesh.F.rows(); ++f) {
    if (mesh.has_labels() && mesh.labels(f) != open_label) {
      open_label = mesh.labels(f);
      out += "g " + mesh.label_names[static_cast<size_t>(open_label)] + "\n";
    }
    out += 'f';
    for (int c = 0; c < 3; ++c) {
      out += ' ';
      io_detail::append_int(out, mesh.F(f, c) + 1);
    }
    out += '\n';
  }
  return out;
}

inline Status write_obj(const std::string& path, const Mesh& mesh) {
  ICOMP_TRY(io_detail::validate_for_writing(path, mesh));
  return write_file(path, write_obj_bytes(mesh));
}

}  // namespace icomp
