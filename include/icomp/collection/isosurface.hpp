// Watertight isosurface of a signed distance function sampled on a regular grid, by marching
// tetrahedra (each cube split into six tetrahedra around its main diagonal, so neighbouring cubes
// agree), then tangential relaxation onto the surface. Meshes the built-in example (§8 creatures).
#pragma once

#include <Eigen/Core>
#include <algorithm>
#include <array>
#include <cmath>
#include <cstdint>
#include <functional>
#include <map>
#include <vector>

#include "icomp/core/error.hpp"
#include "icomp/core/mesh.hpp"
#include "icomp/core/topology.hpp"

namespace icomp {

struct IsosurfaceOptions {
  double cell_size = 0.05;       // grid spacing in model units
  int relax_iterations = 8;      // tangential smoothing + projection steps that even out slivers
  double relax_step = 0.5;       // fraction of the way to the neighbour average per step
  int64_t max_samples = 8000000; // refuses grids larger than this (memory guard)
};

// f < 0 inside. The zero level set inside [lo, hi] (the function must be positive on the box's
// faces) as a closed, consistently oriented (outward normals) triangle mesh.
inline Expected<Mesh> isosurface(const std::function<double(const Eigen::Vector3d&)>& f, const Eigen::Vector3d& lo,
                                 const Eigen::Vector3d& hi, const IsosurfaceOptions& options = {}) {
  const double h = options.cell_size;
  if (!(h > 0)) return make_error(ErrorCode::InvalidArgument, "isosurface: cell_size must be positive");
  std::array<int, 3> n;
  int64_t samples = 1;
  for (int c = 0; c < 3; ++c) {
    const double cells = std::ceil((hi(c) - lo(c)) / h);
    if (!(cells >= 1) || cells > 4096) return make_error(ErrorCode::InvalidArgument, "isosurface: bad box");
    n[c] = static_cast<int>(cells) + 1;
    samples *= n[c];
  }
  if (samples > options.max_samples)
    return make_error(ErrorCode::InvalidArgument, "isosurface: grid of " + std::to_string(samples) +
                                                      " samples exceeds max_samples");
  auto index = [&](int i, int j, int k) { return (static_cast<int64_t>(k) * n[1] + j) * n[0] + i; };
  auto position = [&](int64_t id) {
    const int i = static_cast<int>(id % n[0]), j = static_cast<int>((id / n[0]) % n[1]),
              k = static_cast<int>(id / (static_cast<int64_t>(n[0]) * n[1]));
    return Eigen::Vector3d(lo(0) + i * h, lo(1) + j * h, lo(2) + k * h);
  };
  std::vector<double> value(static_cast<size_t>(samples));
  for (int64_t id = 0; id < samples; ++id) {
    const double s = f(position(id));
    value[static_cast<size_t>(id)] = s == 0.0 ? 1e-12 : s;  // no sample exactly on the surface
  }

  // One surface vertex per grid edge that changes sign, shared by every tetrahedron using it.
  std::map<std::pair<int64_t, int64_t>, int> edge_vertex;
  std::vector<Eigen::Vector3d> points;
  auto vertex_on = [&](int64_t a, int64_t b) {
    const auto key = std::make_pair(std::min(a, b), std::max(a, b));
    const auto it = edge_vertex.find(key);
    if (it != edge_vertex.end()) return it->second;
    const double sa = value[static_cast<size_t>(a)], sb = value[static_cast<size_t>(b)];
    // Clamped so a crossing next to a sample does not make a zero-length edge.
    const double t = std::clamp(sa / (sa - sb), 0.05, 0.95);
    points.push_back((1 - t) * position(a) + t * position(b));
    const int id = static_cast<int>(points.size()) - 1;
    edge_vertex.emplace(key, id);
    return id;
  };
  std::vector<std::array<int, 3>> tris;
  // Orients a triangle on edges (p_i q_i) so its normal points from the inside samples to the
  // outside ones. Judged on the edge midpoints, which never degenerate, so the rule is purely
  // combinatorial and neighbouring tetrahedra agree.
  auto emit = [&](std::array<std::pair<int64_t, int64_t>, 3> e, const Eigen::Vector3d& inside_to_outside) {
    Eigen::Vector3d m[3];
    for (int c = 0; c < 3; ++c) m[c] = 0.5 * (position(e[c].first) + position(e[c].second));
    if ((m[1] - m[0]).cross(m[2] - m[0]).dot(inside_to_outside) < 0) std::swap(e[1], e[2]);
    tris.push_back({vertex_on(e[0].first, e[0].second), vertex_on(e[1].first, e[1].second),
                    vertex_on(e[2].first, e[2].second)});
  };
  static const int axis_order[6][3] = {{0, 1, 2}, {0, 2, 1}, {1, 0, 2}, {1, 2, 0}, {2, 0, 1}, {2, 1, 0}};
  for (int k = 0; k + 1 < n[2]; ++k)
    for (int j = 0; j + 1 < n[1]; ++j)
      for (int i = 0; i + 1 < n[0]; ++i) {
        bool any_in = false, any_out = false;
        for (int c = 0; c < 8; ++c) {
          const bool in = value[static_cast<size_t>(index(i + (c & 1), j + ((c >> 1) & 1), k + ((c >> 2) & 1)))] < 0;
          any_in |= in;
          any_out |= !in;
        }
        if (!any_in || !any_out) continue;
        for (const auto& order : axis_order) {
          std::array<int, 3> corner{i, j, k};
          std::array<int64_t, 4> tet;
          tet[0] = index(corner[0], corner[1], corner[2]);
          for (int s = 0; s < 3; ++s) {
            ++corner[order[s]];
            tet[s + 1] = index(corner[0], corner[1], corner[2]);
          }
          std::vector<int64_t> in, out;
          for (int64_t v : tet) (value[static_cast<size_t>(v)] < 0 ? in : out).push_back(v);
          if (in.empty() || out.empty()) continue;
          Eigen::Vector3d ci = Eigen::Vector3d::Zero(), co = Eigen::Vector3d::Zero();
          for (int64_t v : in) ci += position(v) / static_cast<double>(in.size());
          for (int64_t v : out) co += position(v) / static_cast<double>(out.size());
          const Eigen::Vector3d dir = co - ci;
          if (in.size() == 1 || out.size() == 1) {
            const int64_t apex = in.size() == 1 ? in[0] : out[0];
            const std::vector<int64_t>& rest = in.size() == 1 ? out : in;
            emit({{{apex, rest[0]}, {apex, rest[1]}, {apex, rest[2]}}}, dir);
          } else {
            // Quad on edges (in0 out0) (in0 out1) (in1 out1) (in1 out0), split along one diagonal.
            emit({{{in[0], out[0]}, {in[0], out[1]}, {in[1], out[1]}}}, dir);
            emit({{{in[0], out[0]}, {in[1], out[1]}, {in[1], out[0]}}}, dir);
          }
        }
      }

  Mesh mesh;
  mesh.V.resize(static_cast<Eigen::Index>(points.size()), 3);
  for (size_t v = 0; v < points.size(); ++v) mesh.V.row(static_cast<Eigen::Index>(v)) = points[v].transpose();
  mesh.F.resize(static_cast<Eigen::Index>(tris.size()), 3);
  for (size_t t = 0; t < tris.size(); ++t)
    for (int c = 0; c < 3; ++c) mesh.F(static_cast<Eigen::Index>(t), c) = tris[t][c];

  // Relaxation: move each vertex toward its neighbours' average, then back onto f = 0 by Newton
  // steps along the gradient; the connectivity (hence watertightness) is untouched.
  const Topology topology = build_topology(mesh);
  const double eps = 1e-3 * h;
  auto project = [&](Eigen::Vector3d p) {
    for (int it = 0; it < 3; ++it) {
      const double s = f(p);
      Eigen::Vector3d g;
      for (int c = 0; c < 3; ++c) {
        Eigen::Vector3d d = Eigen::Vector3d::Zero();
        d(c) = eps;
        g(c) = (f(p + d) - f(p - d)) / (2 * eps);
      }
      const double g2 = g.squaredNorm();
      if (g2 < 1e-12) break;
      Eigen::Vector3d step = s * g / g2;
      if (step.norm() > h) step *= h / step.norm();  // never jump across a thin part
      p -= step;
    }
    return p;
  };
  for (int it = 0; it < options.relax_iterations; ++it) {
    Eigen::MatrixXd next = mesh.V;
    for (int v = 0; v < topology.num_vertices; ++v) {
      const int first = topology.vv_start[v], last = topology.vv_start[v + 1];
      if (first == last) continue;
      Eigen::Vector3d avg = Eigen::Vector3d::Zero();
      for (int k = first; k < last; ++k) avg += mesh.V.row(topology.vv[k]).transpose();
      avg /= static_cast<double>(last - first);
      const Eigen::Vector3d p = mesh.V.row(v).transpose();
      const Eigen::Vector3d moved = project(p + options.relax_step * (avg - p));
      // Where a part is thinner than a cell (a tail's tip) the average can pull a vertex across
      // its neighbours, and the surface would fold through itself: a move that turns any face
      // around the vertex by more than 60° (its neighbours where they were) is not made.
      bool folds = false;
      for (int k = topology.vf_start[v]; k < topology.vf_start[v + 1]; ++k) {
        const int t = topology.vf[k];
        Eigen::Vector3d before[3], after[3];
        for (int c = 0; c < 3; ++c) {
          before[c] = mesh.V.row(mesh.F(t, c)).transpose();
          after[c] = mesh.F(t, c) == v ? moved : before[c];
        }
        const Eigen::Vector3d n0 = (before[1] - before[0]).cross(before[2] - before[0]),
                              n1 = (after[1] - after[0]).cross(after[2] - after[0]);
        folds |= !(n0.dot(n1) > 0.5 * n0.norm() * n1.norm());
      }
      if (!folds) next.row(v) = moved.transpose();
    }
    mesh.V = next;
  }
  return mesh;
}

}  // namespace icomp
