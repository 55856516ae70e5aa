// The built-in example made messy, as real collections are: a creature drawn without its tail
// (its faces labelled torso) and with a strip of its neck painted head, so that its head touches
// its torso at one vertex (a pinch); one without a neck (its head sits on the torso) and with its
// tail tip pushed back through its tail (an input that passes through itself); one whose ears are
// labelled head and whose front legs are one patch with a strip of torso between them (fused
// instances); one with a surplus ear patch on its snout (a horn labelled ear); and every creature
// turned by a random rotation, scaled and moved. `icomp example --messy` writes it,
// `--unknown-names` names the labels by words no frame hint knows; the tests build them and check
// the kit's invariants.
#pragma once

#include <Eigen/Geometry>

#include <algorithm>
#include <cmath>
#include <string>
#include <utility>
#include <vector>

#include "icomp/collection/example_creatures.hpp"
#include "icomp/collection/label_regions.hpp"
#include "icomp/core/error.hpp"
#include "icomp/core/mesh.hpp"
#include "icomp/core/topology.hpp"

namespace icomp {

// The id of label `name` in the mesh, or -1.
inline int label_index(const Mesh& mesh, const std::string& name) {
  const auto it = std::find(mesh.label_names.begin(), mesh.label_names.end(), name);
  return it == mesh.label_names.end() ? -1 : static_cast<int>(it - mesh.label_names.begin());
}

// The faces of label `from` take label `to` (both among the mesh's label names).
inline void relabel_faces(Mesh& mesh, const std::string& from, const std::string& to) {
  const int a = label_index(mesh, from), b = label_index(mesh, to);
  if (a < 0 || b < 0) return;
  for (int f = 0; f < mesh.num_faces(); ++f)
    if (mesh.labels(f) == a) mesh.labels(f) = b;
}

// About `faces` faces of label `from` around its face farthest along `direction`, grown by
// shared edges, take label `to`: a patch of `to` where the mesh has none (a horn labelled ear).
inline void paint_patch(Mesh& mesh, const std::string& from, const std::string& to, const Eigen::Vector3d& direction,
                        int faces) {
  const int a = label_index(mesh, from), b = label_index(mesh, to);
  if (a < 0 || b < 0) return;
  int seed = -1;
  double best = -INFINITY;
  for (int f = 0; f < mesh.num_faces(); ++f) {
    if (mesh.labels(f) != a) continue;
    const double d = (mesh.V.row(mesh.F(f, 0)) + mesh.V.row(mesh.F(f, 1)) + mesh.V.row(mesh.F(f, 2))).dot(direction);
    if (d > best) best = d, seed = f;
  }
  if (seed < 0) return;
  const Topology topo = build_topology(mesh);
  std::vector<int> queue = {seed};
  std::vector<char> taken(static_cast<size_t>(mesh.num_faces()), 0);
  taken[static_cast<size_t>(seed)] = 1;
  for (size_t i = 0; i < queue.size() && static_cast<int>(queue.size()) < faces; ++i)
    for (int k = 0; k < 3; ++k) {
      const int g = topo.opposite_face(topo.FE(queue[i], k), queue[i]);
      if (g >= 0 && !taken[static_cast<size_t>(g)] && mesh.labels(g) == a && static_cast<int>(queue.size()) < faces) {
        taken[static_cast<size_t>(g)] = 1;
        queue.push_back(g);
      }
    }
  for (int f : queue) mesh.labels(f) = b;
}

// The vertices within `radius` of the tip of label `label` (its vertex farthest along -direction)
// move by `push` along direction: the tip folds back through the part.
inline void push_tip_through(Mesh& mesh, const std::string& label, const Eigen::Vector3d& direction, double radius,
                             double push) {
  const int l = label_index(mesh, label);
  Eigen::Index tip = -1;
  for (Eigen::Index f = 0; f < mesh.F.rows(); ++f)
    if (mesh.labels(f) == l)
      for (int k = 0; k < 3; ++k)
        if (tip < 0 || mesh.V.row(mesh.F(f, k)).dot(direction) < mesh.V.row(tip).dot(direction)) tip = mesh.F(f, k);
  if (tip < 0) return;
  const Eigen::RowVector3d start = mesh.V.row(tip);
  for (Eigen::Index v = 0; v < mesh.V.rows(); ++v)
    if ((mesh.V.row(v) - start).norm() < radius) mesh.V.row(v) += push * direction.transpose();
}

// A single-vertex pinch: the shortest strip of `band` faces from `from` towards `to` takes label
// `from`, ending at the first face that touches `to` at a vertex without sharing an edge with it,
// so `from` and `to` meet at that one vertex (a head touching the torso across its neck, as real
// paintings do) and `band` visits it in two sectors. Returns the vertex, or -1 where no such strip
// exists.
inline int pinch_across(Mesh& mesh, const std::string& from, const std::string& band, const std::string& to) {
  const int a = label_index(mesh, from), n = label_index(mesh, band), b = label_index(mesh, to);
  if (a < 0 || n < 0 || b < 0) return -1;
  const Topology topo = build_topology(mesh);
  std::vector<char> on_to(static_cast<size_t>(mesh.num_vertices()), 0);
  for (int f = 0; f < mesh.num_faces(); ++f)
    if (mesh.labels(f) == b)
      for (int k = 0; k < 3; ++k) on_to[static_cast<size_t>(mesh.F(f, k))] = 1;
  auto neighbours = [&](int f, int label) {
    int count = 0;
    for (int k = 0; k < 3; ++k) {
      const int g = topo.opposite_face(topo.FE(f, k), f);
      if (g >= 0 && mesh.labels(g) == label) ++count;
    }
    return count;
  };
  auto touching = [&](int f) {
    int vertex = -1;
    for (int k = 0; k < 3; ++k)
      if (on_to[static_cast<size_t>(mesh.F(f, k))]) vertex = vertex < 0 ? mesh.F(f, k) : -2;
    return vertex;  // the one vertex on `to`, -1 for none, -2 for more than one
  };
  // Breadth first over band faces that touch `to` nowhere, from those sharing an edge with `from`.
  std::vector<int> parent(static_cast<size_t>(mesh.num_faces()), -2), queue;
  for (int f = 0; f < mesh.num_faces(); ++f)
    if (mesh.labels(f) == n && neighbours(f, a) > 0 && touching(f) == -1) {
      parent[static_cast<size_t>(f)] = -1;
      queue.push_back(f);
    }
  for (size_t i = 0; i < queue.size(); ++i)
    for (int k = 0; k < 3; ++k) {
      const int g = topo.opposite_face(topo.FE(queue[i], k), queue[i]);
      if (g < 0 || mesh.labels(g) != n || parent[static_cast<size_t>(g)] != -2) continue;
      const int vertex = touching(g);
      if (vertex == -2 || (vertex >= 0 && neighbours(g, b) > 0)) continue;
      parent[static_cast<size_t>(g)] = queue[i];
      if (vertex >= 0) {
        for (int f = g; f >= 0; f = parent[static_cast<size_t>(f)]) mesh.labels(f) = a;
        return vertex;
      }
      queue.push_back(g);
    }
  return -1;
}

// Touching instances painted as one patch: the two patches of `label` farthest along `direction`
// (a creature's front legs) and the shortest strip of `between` faces joining them by shared edges
// all take label `label`. Returns the number of strip faces, or -1 where no strip joins them.
inline int fuse_instances(Mesh& mesh, const std::string& label, const std::string& between, const Eigen::Vector3d& direction) {
  const int a = label_index(mesh, label), n = label_index(mesh, between);
  if (a < 0 || n < 0) return -1;
  const Topology topo = build_topology(mesh);
  Eigen::VectorXi patch;
  const std::vector<int> patch_label = region_patches(topo, mesh.labels, patch);
  std::vector<double> reach(patch_label.size(), -INFINITY);
  for (int f = 0; f < mesh.num_faces(); ++f)
    if (patch(f) >= 0 && patch_label[static_cast<size_t>(patch(f))] == a)
      reach[static_cast<size_t>(patch(f))] = std::max(reach[static_cast<size_t>(patch(f))], mesh.V.row(mesh.F(f, 0)).dot(direction));
  std::vector<int> order;
  for (size_t p = 0; p < patch_label.size(); ++p)
    if (patch_label[p] == a) order.push_back(static_cast<int>(p));
  if (order.size() < 2) return -1;
  std::sort(order.begin(), order.end(), [&](int x, int y) { return reach[static_cast<size_t>(x)] > reach[static_cast<size_t>(y)]; });
  const int from = order[0], to = order[1];
  auto next_to = [&](int f, int p) {
    for (int k = 0; k < 3; ++k) {
      const int g = topo.opposite_face(topo.FE(f, k), f);
      if (g >= 0 && patch(g) == p) return true;
    }
    return false;
  };
  // Breadth first over `between` faces from those next to one patch, to one next to the other.
  std::vector<int> parent(static_cast<size_t>(mesh.num_faces()), -2), queue;
  for (int f = 0; f < mesh.num_faces(); ++f)
    if (mesh.labels(f) == n && next_to(f, from)) {
      parent[static_cast<size_t>(f)] = -1;
      queue.push_back(f);
    }
  for (size_t i = 0; i < queue.size(); ++i) {
    const int f = queue[i];
    if (next_to(f, to)) {
      int strip = 0;
      for (int g = f; g >= 0; g = parent[static_cast<size_t>(g)], ++strip) mesh.labels(g) = a;
      return strip;
    }
    for (int k = 0; k < 3; ++k) {
      const int g = topo.opposite_face(topo.FE(f, k), f);
      if (g < 0 || mesh.labels(g) != n || parent[static_cast<size_t>(g)] != -2) continue;
      parent[static_cast<size_t>(g)] = f;
      queue.push_back(g);
    }
  }
  return -1;
}

// Every label named by a Latin word for the part, which no frame hint knows: the frame then comes
// from the shape alone (canonical_frame.hpp).
inline void give_unknown_names(std::vector<Mesh>& meshes) {
  const std::vector<std::pair<std::string, std::string>> words = {{"torso", "corpus"}, {"head", "caput"}, {"neck", "collum"},
                                                                  {"leg", "crus"},     {"tail", "cauda"}, {"ear", "auris"}};
  for (Mesh& m : meshes)
    for (std::string& name : m.label_names)
      for (const auto& [from, to] : words)
        if (name == from) name = to;
}

// The defects, applied in place; needs at least four creatures (the first keeps every part; the
// fifth, when there is one, gets the surplus ear).
inline Status make_creatures_messy(std::vector<Mesh>& meshes, uint64_t seed) {
  if (meshes.size() < 4) return make_error(ErrorCode::InvalidArgument, "example: --messy needs at least 4 creatures");
  relabel_faces(meshes[1], "tail", "torso");
  if (pinch_across(meshes[1], "head", "neck", "torso") < 0)
    return make_error(ErrorCode::Numerical, "example: --messy found no strip of neck to pinch the head to the torso");
  relabel_faces(meshes[2], "neck", "torso");
  push_tip_through(meshes[2], "tail", Eigen::Vector3d::UnitZ(), 0.12, 0.3);
  relabel_faces(meshes[3], "ear", "head");
  if (fuse_instances(meshes[3], "leg", "torso", Eigen::Vector3d::UnitZ()) < 0)
    return make_error(ErrorCode::Numerical, "example: --messy found no strip of torso joining two legs");
  if (meshes.size() > 4) paint_patch(meshes[4], "head", "ear", Eigen::Vector3d::UnitZ(), 24);
  creature_detail::Random random{seed * 0x2545F4914F6CDD1Dull + 17};
  for (Mesh& m : meshes) {
    const Eigen::Vector3d axis = Eigen::Vector3d(random.uniform(-1, 1), random.uniform(-1, 1), random.uniform(-1, 1)).normalized();
    const Eigen::Matrix3d R = Eigen::AngleAxisd(random.uniform(0, 6.283185307179586), axis).toRotationMatrix();
    const double scale = std::exp(random.uniform(std::log(0.5), std::log(2.0)));
    const Eigen::RowVector3d shift(random.uniform(-3, 3), random.uniform(-3, 3), random.uniform(-3, 3));
    m.V = ((m.V * R.transpose()) * scale).rowwise() + shift;
  }
  return {};
}

}  // namespace icomp
