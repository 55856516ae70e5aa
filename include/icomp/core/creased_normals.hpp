// Vertex normals for display: smooth across an edge whose two faces meet at less than a crease
// angle and belong to the same smoothing group (a cap and the surface it seals are two groups),
// split elsewhere. A vertex keeps its index for the faces of its first fan and gets a copy, appended
// after all originals, for each further fan: welding coincident positions (as every reader of
// ours does) gives the original mesh back.
#pragma once

#include <Eigen/Core>
#include <Eigen/Geometry>

#include <cmath>
#include <numeric>
#include <vector>

#include "icomp/core/topology.hpp"

namespace icomp {

struct CreasedNormals {
  Eigen::MatrixXd V;       // the original vertices, then one copy per extra fan
  Eigen::MatrixXi F;       // the faces, in their order, on those vertices
  Eigen::MatrixXd N;       // #V by 3 unit normals
  Eigen::VectorXi source;  // the original vertex of each vertex
};

// groups: one smoothing group per face, or empty for one group. Normals weight each face by its
// corner angle, so that how a fan is triangulated does not tilt them; a corner of a degenerate face
// (no direction at all) is a fan of its own and gets the mean normal of the faces around its
// vertex or, failing that, +Y, since a normal must be of unit length.
inline CreasedNormals creased_normals(const Eigen::MatrixXd& V, const Eigen::MatrixXi& F, double crease_deg,
                                      const Eigen::VectorXi& groups = {}) {
  const int nv = static_cast<int>(V.rows()), nf = static_cast<int>(F.rows());
  Eigen::MatrixXd face_normal(nf, 3);
  for (int f = 0; f < nf; ++f) {
    const Eigen::Vector3d a = (V.row(F(f, 1)) - V.row(F(f, 0))).transpose(), b = (V.row(F(f, 2)) - V.row(F(f, 0))).transpose();
    const Eigen::Vector3d n = a.cross(b);
    const double length = n.norm();
    face_normal.row(f) = length > 0 ? Eigen::RowVector3d(n.transpose() / length) : Eigen::RowVector3d::Zero();
  }
  // Corners (3f + k) joined across every smooth edge: a union-find whose classes are the fans.
  std::vector<int> parent(3 * static_cast<size_t>(nf));
  std::iota(parent.begin(), parent.end(), 0);
  auto find = [&](int c) {
    while (parent[c] != c) c = parent[c] = parent[parent[c]];
    return c;
  };
  auto join = [&](int a, int b) {
    a = find(a);
    b = find(b);
    if (a != b) parent[std::max(a, b)] = std::min(a, b);
  };
  const double cos_crease = std::cos(crease_deg * M_PI / 180.0);
  const Topology t = build_topology(F, nv);
  for (int e = 0; e < t.num_edges(); ++e) {
    if (t.edge_face_count[e] != 2) continue;  // a rim or a non-manifold edge splits
    const int f = t.EF(e, 0), g = t.EF(e, 1);
    if (groups.size() && groups(f) != groups(g)) continue;
    // A face without a direction joins no fan: through it, corners either side of a crease would meet.
    if (face_normal.row(f).isZero() || face_normal.row(g).isZero()) continue;
    if (face_normal.row(f).dot(face_normal.row(g)) < cos_crease) continue;
    for (int end = 0; end < 2; ++end) {
      const int v = t.E(e, end);
      int cf = -1, cg = -1;
      for (int k = 0; k < 3; ++k) {
        if (F(f, k) == v) cf = 3 * f + k;
        if (F(g, k) == v) cg = 3 * g + k;
      }
      join(cf, cg);
    }
  }
  CreasedNormals out;
  out.F.resize(nf, 3);
  std::vector<int> fan_vertex(parent.size(), -1);
  std::vector<bool> vertex_used(static_cast<size_t>(nv), false);
  std::vector<int> extra;  // the source of each appended copy
  for (int f = 0; f < nf; ++f)
    for (int k = 0; k < 3; ++k) {
      const int root = find(3 * f + k), v = F(f, k);
      if (fan_vertex[root] < 0) {
        if (!vertex_used[v]) {
          vertex_used[v] = true;
          fan_vertex[root] = v;
        } else {
          fan_vertex[root] = nv + static_cast<int>(extra.size());
          extra.push_back(v);
        }
      }
      out.F(f, k) = fan_vertex[root];
    }
  const int total = nv + static_cast<int>(extra.size());
  out.V.resize(total, 3);
  out.source.resize(total);
  out.V.topRows(nv) = V;
  for (int v = 0; v < nv; ++v) out.source(v) = v;
  for (size_t i = 0; i < extra.size(); ++i) {
    out.V.row(nv + static_cast<Eigen::Index>(i)) = V.row(extra[i]);
    out.source(nv + static_cast<Eigen::Index>(i)) = extra[i];
  }
  out.N = Eigen::MatrixXd::Zero(total, 3);
  for (int f = 0; f < nf; ++f)
    for (int k = 0; k < 3; ++k) {
      const Eigen::RowVector3d a = V.row(F(f, (k + 1) % 3)) - V.row(F(f, k)), b = V.row(F(f, (k + 2) % 3)) - V.row(F(f, k));
      const double la = a.norm(), lb = b.norm();
      if (la == 0 || lb == 0) continue;
      const double angle = std::acos(std::max(-1.0, std::min(1.0, a.dot(b) / (la * lb))));
      out.N.row(out.F(f, k)) += angle * face_normal.row(f);
    }
  for (int v = 0; v < total; ++v) {
    const double length = out.N.row(v).norm();
    if (length > 1e-300) {
      out.N.row(v) /= length;
      continue;
    }
    Eigen::RowVector3d mean = Eigen::RowVector3d::Zero();
    for (int i = t.vf_start[out.source(v)]; i < t.vf_start[out.source(v) + 1]; ++i) mean += face_normal.row(t.vf[i]);
    out.N.row(v) = mean.norm() > 1e-300 ? Eigen::RowVector3d(mean / mean.norm()) : Eigen::RowVector3d(0, 1, 0);
  }
  return out;
}

}  // namespace icomp
