// Partition (§6): cut a deformed mesh along its individual loops into one component per slot. Each
// component is the submesh of its slot's faces, whose boundary loops must be exactly the loops of
// the borders that slot touches; loop vertices are duplicated, one copy per component.
#pragma once

#include <Eigen/Core>
#include <algorithm>
#include <map>
#include <string>
#include <vector>

#include "icomp/core/error.hpp"
#include "icomp/core/mesh.hpp"
#include "icomp/core/topology.hpp"

namespace icomp {

// One border of the mesh: an individual loop as ordered mesh vertex ids, slot_a's faces on its left
// seen from outside (the collection convention).
struct PartitionBorder {
  std::string name;  // "head|torso": what errors call the border
  int slot_a = -1, slot_b = -1;
  std::vector<int> loop;
};

struct ComponentLoop {
  int border = -1;        // index into the borders given to partition_mesh
  std::vector<int> loop;  // component vertex ids, in the border loop's order (same start vertex)
};

struct Component {
  Mesh mesh;                   // the slot's faces; open, its boundary is exactly its loops
  int slot = -1;
  Eigen::VectorXi mesh_vertex; // #component vertices: the mesh vertex each one copies
  std::vector<ComponentLoop> loops;
};

namespace partition_detail {

// Whether cyclic sequence b equals a (same direction) → +1, a reversed → -1, or neither → 0.
inline int cyclic_match(const std::vector<int>& a, const std::vector<int>& b) {
  if (a.size() != b.size() || a.empty()) return 0;
  const size_t n = a.size();
  const auto start = std::find(b.begin(), b.end(), a[0]);
  if (start == b.end()) return 0;
  const size_t s = static_cast<size_t>(start - b.begin());
  bool forward = true, backward = true;
  for (size_t i = 0; i < n && (forward || backward); ++i) {
    if (b[(s + i) % n] != a[i]) forward = false;
    if (b[(s + n - i) % n] != a[i]) backward = false;
  }
  return forward ? 1 : backward ? -1 : 0;
}

}  // namespace partition_detail

// face_slot: #F slot per face (-1 = in no slot, such faces are dropped). One component per slot
// present, in increasing slot order. Fails, naming the mesh, slot and border, when a loop is not a
// boundary of its slots' faces, runs the wrong way (slot_a must be on its left), or a component
// has a boundary loop that is no border's.
// A slot's part left out because it has a boundary loop that is no border's.
struct SkippedPart {
  int slot = -1;
  int loop_vertices = 0;  // that boundary loop's size
  int vertex = -1;        // one of its vertices (mesh index)
};

// skipped: when given, a slot whose part has a boundary loop that is no border's (it meets faces
// of no slot, or a border there is not a single loop) is left out and recorded here instead of
// failing the whole mesh. slot_names, when given (one per slot id), name the slots in messages and
// in the parts' mesh names.
inline Expected<std::vector<Component>> partition_mesh(const Mesh& mesh, const Eigen::VectorXi& face_slot,
                                                       const std::vector<PartitionBorder>& borders,
                                                       std::vector<SkippedPart>* skipped = nullptr,
                                                       const std::vector<std::string>& slot_names = {}) {
  ICOMP_TRY(validate_mesh(mesh));
  const std::string who = mesh.name.empty() ? std::string("mesh") : mesh.name;
  auto slot_name = [&](int slot) {
    return slot >= 0 && slot < static_cast<int>(slot_names.size()) ? slot_names[static_cast<size_t>(slot)]
                                                                    : "#" + std::to_string(slot);
  };
  if (face_slot.size() != mesh.F.rows())
    return make_error(ErrorCode::InvalidArgument, who + ": " + std::to_string(face_slot.size()) +
                                                      " face slots for " + std::to_string(mesh.F.rows()) + " faces");
  for (size_t b = 0; b < borders.size(); ++b) {
    const PartitionBorder& border = borders[b];
    if (border.loop.size() < 3)
      return make_error(ErrorCode::InvalidArgument, who + ": border '" + border.name + "' loop has fewer than 3 vertices")
          .about_border(border.name);
    if (border.slot_a < 0 || border.slot_b < 0 || border.slot_a == border.slot_b)
      return make_error(ErrorCode::InvalidArgument, who + ": border '" + border.name + "' needs two different slots");
    for (int v : border.loop)
      if (v < 0 || v >= mesh.num_vertices())
        return make_error(ErrorCode::InvalidArgument, who + ": border '" + border.name + "' loop vertex " +
                                                          std::to_string(v) + " is out of range");
  }
  std::map<int, std::vector<int>> slot_faces;
  for (int f = 0; f < mesh.num_faces(); ++f)
    if (face_slot(f) >= 0) slot_faces[face_slot(f)].push_back(f);

  std::vector<Component> out;
  for (const auto& [slot, faces] : slot_faces) {
    Component c;
    c.slot = slot;
    c.mesh.name = who + "/" + slot_name(slot);
    std::vector<int> local(mesh.num_vertices(), -1);
    for (int f : faces)
      for (int k = 0; k < 3; ++k) local[mesh.F(f, k)] = 0;
    int n = 0;
    for (int v = 0; v < mesh.num_vertices(); ++v)
      if (local[v] == 0) local[v] = n++;
    c.mesh_vertex.resize(n);
    c.mesh.V.resize(n, 3);
    for (int v = 0; v < mesh.num_vertices(); ++v)
      if (local[v] >= 0) {
        c.mesh_vertex(local[v]) = v;
        c.mesh.V.row(local[v]) = mesh.V.row(v);
      }
    c.mesh.F.resize(static_cast<Eigen::Index>(faces.size()), 3);
    for (size_t i = 0; i < faces.size(); ++i)
      for (int k = 0; k < 3; ++k) c.mesh.F(i, k) = local[mesh.F(faces[i], k)];
    if (mesh.has_labels()) {
      c.mesh.label_names = mesh.label_names;
      c.mesh.labels.resize(static_cast<Eigen::Index>(faces.size()));
      for (size_t i = 0; i < faces.size(); ++i) c.mesh.labels(i) = mesh.labels(faces[i]);
    }

    // Boundary loops (surface on their left) in mesh vertex ids, to compare with the borders.
    const Topology topo = build_topology(c.mesh);
    std::vector<std::vector<int>> boundary = boundary_loops(c.mesh.F, topo);
    for (auto& loop : boundary)
      for (int& v : loop) v = c.mesh_vertex(v);
    std::vector<char> matched(boundary.size(), 0);
    for (size_t b = 0; b < borders.size(); ++b) {
      const PartitionBorder& border = borders[b];
      if (border.slot_a != slot && border.slot_b != slot) continue;
      int found = -1, direction = 0;
      for (size_t i = 0; i < boundary.size() && found < 0; ++i)
        if ((direction = partition_detail::cyclic_match(border.loop, boundary[i])) != 0) found = static_cast<int>(i);
      const std::string where = who + ": border '" + border.name + "' around slot " + slot_name(slot);
      // Only this border's loop is wrong for the part: said so, so that the build can leave the
      // mesh out of just that border's slots.
      if (found < 0)
        return make_error(ErrorCode::Topology, where + ": the loop is not a boundary of the slot's faces "
                                                       "(its edges must separate slot_a's faces from slot_b's)")
            .about_border(border.name);
      // Around slot_a the boundary runs with the loop; around slot_b against it.
      if (direction != (border.slot_a == slot ? 1 : -1))
        return make_error(ErrorCode::Topology, where + ": the loop runs with slot_a's faces on its right; "
                                                       "reverse it")
            .about_border(border.name);
      matched[found] = 1;
      ComponentLoop cl;
      cl.border = static_cast<int>(b);
      for (int v : border.loop) cl.loop.push_back(local[v]);
      c.loops.push_back(std::move(cl));
    }
    const auto unmatched = std::find(matched.begin(), matched.end(), 0);
    if (unmatched != matched.end()) {
      const std::vector<int>& loop = boundary[unmatched - matched.begin()];
      if (!skipped)
        return make_error(ErrorCode::Topology, who + ": the part of slot " + slot_name(slot) + " has a boundary loop of " +
                                                   std::to_string(loop.size()) + " vertices (e.g. vertex " + std::to_string(loop[0]) +
                                                   ") that is no border's loop");
      skipped->push_back({slot, static_cast<int>(loop.size()), loop[0]});
      continue;
    }
    out.push_back(std::move(c));
  }
  return out;
}

}  // namespace icomp
