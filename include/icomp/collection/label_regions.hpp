// Labelled regions of one mesh (§3): the connected patches of each label, the length of the
// border every pair of regions shares, and merging a region into a neighbour. The label policy
// (absorbing tiny patches, merging labels some meshes lack) is built from these.
#pragma once

#include <Eigen/Core>
#include <algorithm>
#include <map>
#include <utility>
#include <vector>

#include "icomp/core/mesh.hpp"
#include "icomp/core/topology.hpp"

namespace icomp {

// Edge-connected patches of equal region id. `region` is #F (ids >= 0; faces with id < 0 belong to
// no patch and get patch -1). Fills patch (#F) and returns, per patch, its region id.
inline std::vector<int> region_patches(const Topology& t, const Eigen::VectorXi& region, Eigen::VectorXi& patch) {
  const int nf = t.num_faces();
  patch = Eigen::VectorXi::Constant(nf, -1);
  std::vector<int> patch_region;
  std::vector<int> stack;
  for (int seed = 0; seed < nf; ++seed) {
    if (patch(seed) >= 0 || region(seed) < 0) continue;
    const int id = static_cast<int>(patch_region.size());
    patch_region.push_back(region(seed));
    patch(seed) = id;
    stack.push_back(seed);
    while (!stack.empty()) {
      const int f = stack.back();
      stack.pop_back();
      for (int k = 0; k < 3; ++k) {
        const int e = t.FE(f, k);
        if (t.edge_face_count[e] != 2) continue;
        const int g = t.opposite_face(e, f);
        if (g >= 0 && patch(g) < 0 && region(g) == region(f)) {
          patch(g) = id;
          stack.push_back(g);
        }
      }
    }
  }
  return patch_region;
}

// Total length of the border between every pair of ids (key (lo, hi)) over manifold edges whose
// two faces carry different ids >= 0. `id` is #F (labels, patches or slots).
inline std::map<std::pair<int, int>, double> shared_border_lengths(const Mesh& mesh, const Topology& t,
                                                                   const Eigen::VectorXi& id) {
  std::map<std::pair<int, int>, double> length;
  for (int e = 0; e < t.num_edges(); ++e) {
    if (t.edge_face_count[e] != 2) continue;
    const int a = id(t.EF(e, 0)), b = id(t.EF(e, 1));
    if (a == b || a < 0 || b < 0) continue;
    length[{std::min(a, b), std::max(a, b)}] += (mesh.V.row(t.E(e, 0)) - mesh.V.row(t.E(e, 1))).norm();
  }
  return length;
}

// The id (other than `id_of`) sharing the longest border with `id_of`, or -1 when it touches none.
inline int longest_border_neighbour(const std::map<std::pair<int, int>, double>& lengths, int id_of) {
  int best = -1;
  double best_length = 0;
  for (const auto& [key, len] : lengths) {
    if (key.first != id_of && key.second != id_of) continue;
    const int other = key.first == id_of ? key.second : key.first;
    if (len > best_length) { best_length = len; best = other; }
  }
  return best;
}

// A patch that absorb_small_patches merged into a neighbour.
struct AbsorbedPatch {
  int label = -1;        // its label before
  int into_label = -1;   // the neighbouring label that took it
  int faces = 0;
  int first_face = -1;
};

// Relabels every patch of fewer than min_faces faces that is not its label's largest patch with
// the neighbouring label it shares the longest border with (spurious islands of a segmentation or
// of a nearest-primitive labelling). Repeats until no such patch is left. labels is #F.
inline std::vector<AbsorbedPatch> absorb_small_patches(const Mesh& mesh, const Topology& t, Eigen::VectorXi& labels,
                                                       int min_faces) {
  std::vector<AbsorbedPatch> absorbed;
  for (int round = 0; round < 8; ++round) {
    Eigen::VectorXi patch;
    const std::vector<int> patch_label = region_patches(t, labels, patch);
    const int np = static_cast<int>(patch_label.size());
    std::vector<int> size(np, 0), first(np, -1);
    for (int f = 0; f < t.num_faces(); ++f) {
      if (patch(f) < 0) continue;
      if (size[patch(f)]++ == 0) first[patch(f)] = f;
    }
    std::map<int, int> largest;  // label -> its largest patch (lowest id on ties)
    for (int p = 0; p < np; ++p) {
      auto it = largest.find(patch_label[p]);
      if (it == largest.end() || size[p] > size[it->second]) largest[patch_label[p]] = p;
    }
    const auto lengths = shared_border_lengths(mesh, t, patch);
    bool changed = false;
    std::vector<int> new_label(np, -1);
    for (int p = 0; p < np; ++p) {
      if (size[p] >= min_faces || largest[patch_label[p]] == p) continue;
      const int q = longest_border_neighbour(lengths, p);
      if (q < 0 || new_label[q] >= 0) continue;  // never chain two merges in one round
      new_label[p] = patch_label[q];
      absorbed.push_back({patch_label[p], patch_label[q], size[p], first[p]});
      changed = true;
    }
    if (!changed) break;
    for (int f = 0; f < t.num_faces(); ++f)
      if (patch(f) >= 0 && new_label[patch(f)] >= 0) labels(f) = new_label[patch(f)];
  }
  return absorbed;
}

// Area-weighted centroid and second-moment (covariance) of the faces with region id r.
struct RegionMoments {
  double area = 0;
  Eigen::Vector3d centroid = Eigen::Vector3d::Zero();
  Eigen::Matrix3d covariance = Eigen::Matrix3d::Zero();
};

// Moments of every region id in [0, count): triangle centroids weighted by area, plus the
// triangles' own spread so coarse and fine tessellations of one shape agree.
inline std::vector<RegionMoments> region_moments(const Eigen::MatrixXd& V, const Eigen::MatrixXi& F,
                                                 const Eigen::VectorXi& region, int count) {
  std::vector<RegionMoments> m(std::max(count, 0));
  std::vector<Eigen::Matrix3d> second(m.size(), Eigen::Matrix3d::Zero());
  for (Eigen::Index f = 0; f < F.rows(); ++f) {
    const int r = region(f);
    if (r < 0 || r >= count) continue;
    const Eigen::Vector3d a = V.row(F(f, 0)), b = V.row(F(f, 1)), c = V.row(F(f, 2));
    const double area = 0.5 * (b - a).cross(c - a).norm();
    const Eigen::Vector3d g = (a + b + c) / 3.0;
    m[r].area += area;
    m[r].centroid += area * g;
    // Exact second moment of a triangle about the origin: (aa'+bb'+cc'+9gg')/12 per unit area.
    second[r] += area * (a * a.transpose() + b * b.transpose() + c * c.transpose() + 9.0 * g * g.transpose()) / 12.0;
  }
  for (size_t r = 0; r < m.size(); ++r) {
    if (m[r].area <= 0) continue;
    m[r].centroid /= m[r].area;
    m[r].covariance = second[r] / m[r].area - m[r].centroid * m[r].centroid.transpose();
  }
  return m;
}

}  // namespace icomp
