// Loop refinement (§5.1 → §5.2): a mesh loop coarser than the common loop would cut the common
// loop's corners (the rim of its component a chord short of the common curve, by the sag, so
// two mating parts would leave a gap). Every common-loop vertex that falls between two
// consecutive loop vertices is therefore inserted into the mesh, by splitting that loop edge, and
// bound to the common-loop vertex exactly (or, within a quarter edge of an end, that end is bound
// to it instead: no slivers). After this every loop passes through every vertex of
// its common loop, and the rims of all components of a border trace the same polyline.
#pragma once

#include <Eigen/Core>
#include <cmath>
#include <string>
#include <vector>

#include "icomp/core/error.hpp"
#include "icomp/core/mesh.hpp"
#include "icomp/deform/joint_refinement.hpp"

namespace icomp {

namespace loop_refinement_detail {

// Splits edge a–b of F at new vertex q: the face with a→b becomes (a, q, c) plus (q, b, c), the
// face with b→a becomes (b, q, d) plus (q, a, d). New faces copy their parent's entries of every
// per-face vector. False when a–b is not an interior edge with one face on each side.
inline bool split_edge(Eigen::MatrixXi& F, std::vector<Eigen::VectorXi*> per_face, int a, int b, int q) {
  int f1 = -1, f2 = -1, c1 = -1, c2 = -1;
  for (Eigen::Index f = 0; f < F.rows(); ++f)
    for (int k = 0; k < 3; ++k) {
      const int u = F(f, k), w = F(f, (k + 1) % 3);
      if (u == a && w == b) f1 = static_cast<int>(f), c1 = k;
      if (u == b && w == a) f2 = static_cast<int>(f), c2 = k;
    }
  if (f1 < 0 || f2 < 0 || f1 == f2) return false;
  const int c = F(f1, (c1 + 2) % 3), d = F(f2, (c2 + 2) % 3);
  const Eigen::Index n = F.rows();
  F.conservativeResize(n + 2, 3);
  F.row(f1) << a, q, c;
  F.row(n) << q, b, c;
  F.row(f2) << b, q, d;
  F.row(n + 1) << q, a, d;
  for (Eigen::VectorXi* v : per_face) {
    if (v->size() != n) continue;
    v->conservativeResize(n + 2);
    (*v)(n) = (*v)(f1);
    (*v)(n + 1) = (*v)(f2);
  }
  return true;
}

}  // namespace loop_refinement_detail

// mesh (V, F, labels) and face_slot grow by the inserted vertices and faces; vertex_weights (when
// not empty, #V) gets each new vertex's weight interpolated along its edge. binding: its vertices,
// segment and alpha gain the inserted vertices in loop order. K: the common loop's vertex count.
// Returns how many vertices were inserted. A loop whose parameters do not run forward around the
// common loop once is left as it is (0 inserted).
inline Expected<int> refine_loop_at_common_vertices(Mesh& mesh, Eigen::VectorXi& face_slot, Eigen::VectorXd& vertex_weights,
                                                    LoopBinding& binding, int K) {
  const size_t n = binding.vertices.size();
  if (n < 3 || binding.segment.size() != n || binding.alpha.size() != n || K < 3)
    return make_error(ErrorCode::InvalidArgument, mesh.name + ": loop refinement needs a binding of at least 3 vertices");
  // Position along the common loop in segment units: vertex k sits at u = k.
  std::vector<double> u(n);
  for (size_t i = 0; i < n; ++i) u[i] = binding.segment[i] + (1.0 - binding.alpha[i]);
  std::vector<double> gap(n);
  double turns = 0;
  for (size_t i = 0; i < n; ++i) {
    double d = u[(i + 1) % n] - u[i];
    if (d < 0) d += K;
    gap[i] = d;
    turns += d;
  }
  if (std::abs(turns - K) > 1e-6 * K) return 0;

  // A common-loop vertex close to an end of its loop edge moves that end onto it instead of
  // splitting the edge there: a split near an end leaves a sliver whose cotangent weights and
  // normal are noise, and they made the seam stage amplify roundings into millimetres. An end is
  // moved at most once and never when it already sits on a common-loop vertex.
  const double snap = 0.25;
  auto exact = [&](size_t i) { return binding.alpha[i] == 1.0 || binding.alpha[i] == 0.0; };
  std::vector<char> moved(n, 0);
  std::vector<long> move_to(n, -1);  // a later end moved back onto common vertex move_to[i]
  std::vector<int> vertices;
  std::vector<int> segment;
  std::vector<double> alpha;
  int inserted = 0;
  for (size_t i = 0; i < n; ++i) {
    const int a = binding.vertices[i], b = binding.vertices[(i + 1) % n];
    vertices.push_back(a);
    segment.push_back(move_to[i] >= 0 ? static_cast<int>(move_to[i] % K) : binding.segment[i]);
    alpha.push_back(move_to[i] >= 0 ? 1.0 : binding.alpha[i]);
    // Common-loop vertices strictly between u_i and u_i + gap_i.
    int previous = a;
    const long first = static_cast<long>(std::floor(u[i])) + 1;
    for (long j = first; j < u[i] + gap[i]; ++j) {
      const double t = (j - u[i]) / gap[i];
      const size_t next = (i + 1) % n;
      if (t < snap && j == first && !exact(i) && !moved[i]) {
        moved[i] = 1;
        segment.back() = static_cast<int>(j % K);
        alpha.back() = 1.0;
        continue;
      }
      if (t > 1 - snap && j + 1 >= u[i] + gap[i] && !exact(next) && !moved[next]) {
        moved[next] = 1;
        if (next == 0) {  // the loop's first entry is already written
          segment[0] = static_cast<int>(j % K);
          alpha[0] = 1.0;
        } else {
          move_to[next] = j;
        }
        continue;
      }
      if (t < 1e-3 || t > 1 - 1e-3) continue;
      const int q = static_cast<int>(mesh.V.rows());
      mesh.V.conservativeResize(q + 1, 3);
      mesh.V.row(q) = (1 - t) * mesh.V.row(a) + t * mesh.V.row(b);
      if (vertex_weights.size() == q) {
        vertex_weights.conservativeResize(q + 1);
        vertex_weights(q) = (1 - t) * vertex_weights(a) + t * vertex_weights(b);
      }
      // The remaining piece of a–b runs from the last inserted vertex to b.
      if (!loop_refinement_detail::split_edge(mesh.F, {&mesh.labels, &face_slot}, previous, b, q))
        return make_error(ErrorCode::Topology, mesh.name + ": loop edge " + std::to_string(a) + "–" + std::to_string(b) +
                                                   " does not have one face on each side");
      vertices.push_back(q);
      segment.push_back(static_cast<int>(j % K));
      alpha.push_back(1.0);
      previous = q;
      ++inserted;
    }
  }
  binding.vertices = std::move(vertices);
  binding.segment = std::move(segment);
  binding.alpha = std::move(alpha);
  return inserted;
}

}  // namespace icomp
