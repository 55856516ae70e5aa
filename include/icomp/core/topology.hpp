// Explicit mesh connectivity: undirected edges, edge↔face and vertex↔face incidence, boundary
// loops, connected components, Euler characteristic and a report of every manifold violation.
// Built once per mesh (O(#F log #F)) and passed to the stages that walk the surface.
#pragma once

#include <Eigen/Core>
#include <algorithm>
#include <array>
#include <numeric>
#include <string>
#include <vector>

#include "icomp/core/mesh.hpp"

namespace icomp {

struct Topology {
  int num_vertices = 0;
  Eigen::MatrixXi E;            // #E by 2 undirected edges, E(e,0) < E(e,1)
  Eigen::MatrixXi FE;           // #F by 3: FE(f,k) is the edge opposite corner k, i.e. (F(f,k+1), F(f,k+2))
  Eigen::MatrixXi EF;           // #E by 2 the (first) two faces of an edge, -1 when missing
  std::vector<int> edge_face_count;   // #E faces on each edge (>2 means non-manifold)
  std::vector<int> vf_start, vf;      // CSR: faces around vertex v are vf[vf_start[v] .. vf_start[v+1])
  std::vector<int> vv_start, vv;      // CSR: neighbours of vertex v (sorted)
  std::vector<int> ve;                // parallel to vv: the edge to that neighbour

  int num_edges() const { return static_cast<int>(E.rows()); }
  int num_faces() const { return static_cast<int>(FE.rows()); }
  bool is_boundary_edge(int e) const { return edge_face_count[e] == 1; }

  // The edge between a and b, or -1.
  int edge_between(int a, int b) const {
    const auto first = vv.begin() + vv_start[a], last = vv.begin() + vv_start[a + 1];
    const auto it = std::lower_bound(first, last, b);
    return (it != last && *it == b) ? ve[it - vv.begin()] : -1;
  }
  // The face across edge e from face f, or -1.
  int opposite_face(int e, int f) const { return EF(e, 0) == f ? EF(e, 1) : EF(e, 0); }
};

inline Topology build_topology(const Eigen::MatrixXi& F, int num_vertices) {
  Topology t;
  t.num_vertices = num_vertices;
  const int nf = static_cast<int>(F.rows());
  // Half-edge keys (lo, hi, face, corner) in lexicographic order give the undirected edge ids,
  // deterministically. Bucketed by lo first, then each (small) bucket sorted: the same order as
  // sorting them all, at a fraction of the cost (topologies are rebuilt often, e.g. per border).
  std::vector<std::array<int, 4>> half(3 * static_cast<size_t>(nf));
  {
    std::vector<int> start(num_vertices + 1, 0);
    for (int f = 0; f < nf; ++f)
      for (int k = 0; k < 3; ++k) ++start[std::min(F(f, (k + 1) % 3), F(f, (k + 2) % 3)) + 1];
    std::partial_sum(start.begin(), start.end(), start.begin());
    std::vector<int> fill(start.begin(), start.end() - 1);
    for (int f = 0; f < nf; ++f)
      for (int k = 0; k < 3; ++k) {
        const int a = F(f, (k + 1) % 3), b = F(f, (k + 2) % 3), lo = std::min(a, b);
        half[fill[lo]++] = {lo, std::max(a, b), f, k};
      }
    for (int v = 0; v < num_vertices; ++v)
      if (start[v + 1] - start[v] > 1) std::sort(half.begin() + start[v], half.begin() + start[v + 1]);
  }
  t.FE.resize(nf, 3);
  std::vector<std::array<int, 2>> edges;
  std::vector<std::array<int, 2>> ef;
  for (size_t i = 0; i < half.size(); ++i) {
    if (i == 0 || half[i][0] != half[i - 1][0] || half[i][1] != half[i - 1][1]) {
      edges.push_back({half[i][0], half[i][1]});
      ef.push_back({-1, -1});
      t.edge_face_count.push_back(0);
    }
    const int e = static_cast<int>(edges.size()) - 1;
    t.FE(half[i][2], half[i][3]) = e;
    int& count = t.edge_face_count[e];
    if (count < 2) ef[e][count] = half[i][2];
    ++count;
  }
  t.E.resize(static_cast<Eigen::Index>(edges.size()), 2);
  t.EF.resize(static_cast<Eigen::Index>(edges.size()), 2);
  for (size_t e = 0; e < edges.size(); ++e) {
    t.E(e, 0) = edges[e][0];
    t.E(e, 1) = edges[e][1];
    t.EF(e, 0) = ef[e][0];
    t.EF(e, 1) = ef[e][1];
  }
  // Vertex → faces.
  t.vf_start.assign(num_vertices + 1, 0);
  for (int f = 0; f < nf; ++f)
    for (int k = 0; k < 3; ++k) ++t.vf_start[F(f, k) + 1];
  std::partial_sum(t.vf_start.begin(), t.vf_start.end(), t.vf_start.begin());
  t.vf.resize(3 * static_cast<size_t>(nf));
  std::vector<int> fill(t.vf_start.begin(), t.vf_start.end() - 1);
  for (int f = 0; f < nf; ++f)
    for (int k = 0; k < 3; ++k) t.vf[fill[F(f, k)]++] = f;
  // Vertex → vertices (and edges).
  t.vv_start.assign(num_vertices + 1, 0);
  for (size_t e = 0; e < edges.size(); ++e) {
    ++t.vv_start[edges[e][0] + 1];
    ++t.vv_start[edges[e][1] + 1];
  }
  std::partial_sum(t.vv_start.begin(), t.vv_start.end(), t.vv_start.begin());
  t.vv.resize(2 * edges.size());
  t.ve.resize(2 * edges.size());
  fill.assign(t.vv_start.begin(), t.vv_start.end() - 1);
  for (size_t e = 0; e < edges.size(); ++e) {
    const int a = edges[e][0], b = edges[e][1];
    t.vv[fill[a]] = b; t.ve[fill[a]++] = static_cast<int>(e);
    t.vv[fill[b]] = a; t.ve[fill[b]++] = static_cast<int>(e);
  }
  for (int v = 0; v < num_vertices; ++v) {
    // Sort each neighbour run together with its edge ids.
    const int s = t.vv_start[v], n = t.vv_start[v + 1] - s;
    std::vector<std::pair<int, int>> run(n);
    for (int i = 0; i < n; ++i) run[i] = {t.vv[s + i], t.ve[s + i]};
    std::sort(run.begin(), run.end());
    for (int i = 0; i < n; ++i) { t.vv[s + i] = run[i].first; t.ve[s + i] = run[i].second; }
  }
  return t;
}

inline Topology build_topology(const Mesh& mesh) { return build_topology(mesh.F, mesh.num_vertices()); }

// Face-connected components: a component id per face (#F) and the count.
inline int face_components(const Topology& t, Eigen::VectorXi& component) {
  const int nf = t.num_faces();
  component = Eigen::VectorXi::Constant(nf, -1);
  int count = 0;
  std::vector<int> stack;
  for (int seed = 0; seed < nf; ++seed) {
    if (component(seed) >= 0) continue;
    component(seed) = count;
    stack.push_back(seed);
    while (!stack.empty()) {
      const int f = stack.back();
      stack.pop_back();
      for (int k = 0; k < 3; ++k) {
        const int e = t.FE(f, k);
        if (t.edge_face_count[e] != 2) continue;  // do not walk across boundary or non-manifold edges
        const int g = t.opposite_face(e, f);
        if (g >= 0 && component(g) < 0) { component(g) = count; stack.push_back(g); }
      }
    }
    ++count;
  }
  return count;
}

// Closed loops of boundary edges, each as an ordered list of vertex ids following the boundary
// half-edges' direction (so the surface lies to the loop's left).
inline std::vector<std::vector<int>> boundary_loops(const Eigen::MatrixXi& F, const Topology& t) {
  std::vector<int> next(t.num_vertices, -1);
  for (int f = 0; f < t.num_faces(); ++f)
    for (int k = 0; k < 3; ++k)
      if (t.is_boundary_edge(t.FE(f, k))) next[F(f, (k + 1) % 3)] = F(f, (k + 2) % 3);
  std::vector<std::vector<int>> loops;
  std::vector<char> seen(t.num_vertices, 0);
  for (int v = 0; v < t.num_vertices; ++v) {
    if (next[v] < 0 || seen[v]) continue;
    std::vector<int> loop;
    int u = v;
    while (u >= 0 && !seen[u]) {
      seen[u] = 1;
      loop.push_back(u);
      u = next[u];
    }
    loops.push_back(std::move(loop));
  }
  return loops;
}

// Every problem that keeps a mesh from being a closed oriented 2-manifold, all found at once.
struct ManifoldReport {
  std::vector<int> non_manifold_edges;    // edges with more than two faces
  std::vector<int> boundary_edges;        // edges with one face
  std::vector<int> non_manifold_vertices; // vertices whose faces form more than one fan
  std::vector<int> inconsistent_edges;    // edges whose two faces traverse them the same way
  std::vector<int> degenerate_faces;      // repeated index or zero area
  std::vector<int> duplicate_faces;       // same vertex set as an earlier face
  std::vector<int> isolated_vertices;     // used by no face
  int components = 0;
  int euler_characteristic = 0;           // V - E + F over used vertices

  bool is_closed_manifold() const {
    return non_manifold_edges.empty() && boundary_edges.empty() && non_manifold_vertices.empty() &&
           inconsistent_edges.empty() && degenerate_faces.empty() && duplicate_faces.empty();
  }
  // Genus of a closed orientable surface (per component sum); meaningful when is_closed_manifold().
  int genus() const { return (2 * components - euler_characteristic) / 2; }

  // One line per kind of problem, naming the first few elements; empty when the mesh is clean.
  std::string describe(const std::string& mesh_name) const {
    std::string out;
    auto add = [&](const std::vector<int>& ids, const char* what) {
      if (ids.empty()) return;
      out += mesh_name + ": " + std::to_string(ids.size()) + " " + what + " (e.g. ";
      for (size_t i = 0; i < std::min<size_t>(ids.size(), 5); ++i)
        out += (i ? ", " : "") + std::to_string(ids[i]);
      out += ")\n";
    };
    add(non_manifold_edges, "non-manifold edges");
    add(boundary_edges, "boundary edges");
    add(non_manifold_vertices, "non-manifold vertices");
    add(inconsistent_edges, "edges with inconsistently oriented faces");
    add(degenerate_faces, "degenerate faces");
    add(duplicate_faces, "duplicate faces");
    return out;
  }
};

inline ManifoldReport check_manifold(const Mesh& mesh, const Topology& t) {
  ManifoldReport r;
  const Eigen::MatrixXi& F = mesh.F;
  for (int e = 0; e < t.num_edges(); ++e) {
    if (t.edge_face_count[e] > 2) r.non_manifold_edges.push_back(e);
    else if (t.edge_face_count[e] == 1) r.boundary_edges.push_back(e);
    else {
      // Consistent orientation: the two faces traverse the edge in opposite directions.
      auto direction = [&](int f) {
        for (int k = 0; k < 3; ++k)
          if (F(f, k) == t.E(e, 0)) return F(f, (k + 1) % 3) == t.E(e, 1) ? 1 : -1;
        return 0;
      };
      if (direction(t.EF(e, 0)) == direction(t.EF(e, 1))) r.inconsistent_edges.push_back(e);
    }
  }
  std::vector<std::array<int, 4>> keys;
  keys.reserve(F.rows());
  for (int f = 0; f < F.rows(); ++f) {
    const int a = F(f, 0), b = F(f, 1), c = F(f, 2);
    const Eigen::Vector3d pa = mesh.V.row(a), pb = mesh.V.row(b), pc = mesh.V.row(c);
    if (a == b || b == c || a == c || (pb - pa).cross(pc - pa).squaredNorm() == 0.0)
      r.degenerate_faces.push_back(f);
    std::array<int, 3> s{a, b, c};
    std::sort(s.begin(), s.end());
    keys.push_back({s[0], s[1], s[2], f});
  }
  std::sort(keys.begin(), keys.end());
  for (size_t i = 1; i < keys.size(); ++i)
    if (keys[i][0] == keys[i - 1][0] && keys[i][1] == keys[i - 1][1] && keys[i][2] == keys[i - 1][2])
      r.duplicate_faces.push_back(keys[i][3]);
  std::sort(r.duplicate_faces.begin(), r.duplicate_faces.end());
  // A manifold vertex's faces form one fan: count fans by walking faces that share an edge at v.
  int used_vertices = 0;
  for (int v = 0; v < t.num_vertices; ++v) {
    const int s = t.vf_start[v], n = t.vf_start[v + 1] - s;
    if (n == 0) { r.isolated_vertices.push_back(v); continue; }
    ++used_vertices;
    std::vector<int> fan(n, -1);
    int fans = 0;
    for (int i = 0; i < n; ++i) {
      if (fan[i] >= 0) continue;
      std::vector<int> stack{i};
      fan[i] = fans;
      while (!stack.empty()) {
        const int j = stack.back();
        stack.pop_back();
        const int f = t.vf[s + j];
        for (int k = 0; k < 3; ++k) {
          const int e = t.FE(f, k);
          if (t.E(e, 0) != v && t.E(e, 1) != v) continue;
          if (t.edge_face_count[e] != 2) continue;
          const int g = t.opposite_face(e, f);
          for (int m = 0; m < n; ++m)
            if (t.vf[s + m] == g && fan[m] < 0) { fan[m] = fans; stack.push_back(m); }
        }
      }
      ++fans;
    }
    if (fans > 1) r.non_manifold_vertices.push_back(v);
  }
  Eigen::VectorXi component;
  r.components = face_components(t, component);
  r.euler_characteristic = used_vertices - t.num_edges() + t.num_faces();
  return r;
}

}  // namespace icomp
