// Surface contours (§4, after Bischoff, Weyand & Kobbelt 2005, "Snakes on triangle meshes"): a
// closed curve with one vertex on every mesh edge whose endpoints lie on different sides, a vertex
// being an edge id and a parameter t along it.
//
// Representation (a choice between METHODS.md's explicit and implicit forms): the curve's topology
// is a side bit per mesh vertex — the implicit level set's sign pattern — while each contour vertex
// keeps its own free parameter t, as in the explicit snake. Why: (1) the curve is by construction
// the boundary of the side-0 vertex set, so it is always closed, separates the mesh, and passing
// over a mesh vertex v is just flipping v's bit — which removes the contour vertices on v's edges to
// the far side and creates new ones on v's other outgoing edges, exactly Bischoff et al.'s
// replacement, with no list surgery; (2) unlike a level set φ, neighbouring contour vertices do not
// share unknowns, so each moves along its edge independently (the explicit snake's freedom);
// (3) the snap to an edge loop reads directly off the side bits. There is exactly one contour
// vertex per crossing edge, so vertices cannot pile up on one edge; runs squeezed into a mesh
// vertex collapse onto it (t = 0 or 1 is allowed) and leave when that vertex's bit flips — the
// merge of the explicit method is not needed.
// A flip is allowed only when every face around v is in the intermediate zone (the wall) and v's
// one-ring sees exactly two side changes, which keeps the curve one simple closed loop.
#pragma once

#include <Eigen/Core>
#include <algorithm>
#include <cmath>
#include <string>
#include <vector>

#include "icomp/core/error.hpp"
#include "icomp/core/mesh.hpp"
#include "icomp/core/topology.hpp"

namespace icomp {

struct SurfaceContour {
  std::vector<signed char> side;  // #V: 0, 1, or -1 (in neither region; never on the contour)
  std::vector<double> t;          // #E: contour vertex on edge e at (1-t)·V[E(e,0)] + t·V[E(e,1)] where e crosses
  std::vector<int> edges;         // contour vertices in order (edge ids), side 0 on the left seen from outside
  std::vector<int> faces;         // faces[i]: the face the segment from edges[i] to edges[i+1] crosses

  int size() const { return static_cast<int>(edges.size()); }
};

inline bool contour_edge_crosses(const Topology& topo, const SurfaceContour& c, int e) {
  const int a = c.side[topo.E(e, 0)], b = c.side[topo.E(e, 1)];
  return a >= 0 && b >= 0 && a != b;
}

namespace contour_detail {

// An edge in messages: by its two vertices (the mesh's own numbering), never by the topology's edge id.
inline std::string edge_text(const Topology& topo, int e) {
  return "between vertices " + std::to_string(topo.E(e, 0)) + " and " + std::to_string(topo.E(e, 1));
}

// In a face with mixed sides, the contour enters through `from` and leaves through `to` so that
// side 0 is on its left: from the edge after the lone side-0 corner (CCW) to the edge before it,
// the other way round for a lone side-1 corner. Returns false when the face is not mixed.
inline bool face_passage(const Mesh& mesh, const Topology& topo, const SurfaceContour& c, int f, int& from,
                         int& to) {
  int s[3];
  for (int k = 0; k < 3; ++k) s[k] = c.side[mesh.F(f, k)];
  if (s[0] < 0 || s[1] < 0 || s[2] < 0) return false;
  for (int k = 0; k < 3; ++k) {
    const int k1 = (k + 1) % 3, k2 = (k + 2) % 3;
    if (s[k] == s[k1] || s[k] == s[k2]) continue;  // corner k is not the lone one
    // FE(f, j) is the edge opposite corner j: the edge after corner k is (k, k1), opposite k2.
    const int after = topo.FE(f, k2), before = topo.FE(f, k1);
    if (s[k] == 0) { from = after; to = before; }
    else { from = before; to = after; }
    return true;
  }
  return false;
}

}  // namespace contour_detail

// Orders the contour by walking from edge `seed` (a crossing edge) through mixed faces; fills
// edges and faces. Fails when the walk does not close.
inline Status order_contour(const Mesh& mesh, const Topology& topo, SurfaceContour& c, int seed) {
  c.edges.clear();
  c.faces.clear();
  if (seed < 0 || !contour_edge_crosses(topo, c, seed))
    return make_error(ErrorCode::Topology, "contour walk starts on an edge that does not cross");
  int e = seed;
  const int limit = topo.num_edges();
  do {
    int next = -1, face = -1;
    for (int j = 0; j < 2 && next < 0; ++j) {
      const int f = topo.EF(e, j);
      int from, to;
      if (f >= 0 && contour_detail::face_passage(mesh, topo, c, f, from, to) && from == e) {
        next = to;
        face = f;
      }
    }
    if (next < 0) return make_error(ErrorCode::Topology, "contour is open at the edge " + contour_detail::edge_text(topo, e));
    c.edges.push_back(e);
    c.faces.push_back(face);
    e = next;
    if (static_cast<int>(c.edges.size()) > limit)
      return make_error(ErrorCode::Topology, "contour walk does not close");
  } while (e != seed);
  return {};
}

// Number of crossing edges in the whole mesh: equals size() exactly when the contour is the only loop.
inline int count_crossing_edges(const Topology& topo, const SurfaceContour& c) {
  int n = 0;
  for (int e = 0; e < topo.num_edges(); ++e) n += contour_edge_crosses(topo, c, e) ? 1 : 0;
  return n;
}

// Full check of the invariants (used at set-up and in tests; the flow keeps them by construction):
// one closed loop covering every crossing edge, parameters in [0, 1], every crossed face in the zone.
inline Status check_contour(const Mesh& mesh, const Topology& topo, const SurfaceContour& c,
                            const std::vector<char>& zone) {
  if (c.edges.empty()) return make_error(ErrorCode::Topology, "contour is empty");
  SurfaceContour walked = c;
  ICOMP_TRY(order_contour(mesh, topo, walked, c.edges[0]));
  if (walked.edges != c.edges) return make_error(ErrorCode::Topology, "contour order is stale");
  const int crossing = count_crossing_edges(topo, c);
  if (crossing != c.size())
    return make_error(ErrorCode::Topology, "sides cross along " + std::to_string(crossing) + " edges but the loop has " +
                                               std::to_string(c.size()) + ": more than one loop");
  std::vector<char> seen(topo.num_edges(), 0);
  for (int i = 0; i < c.size(); ++i) {
    const int e = c.edges[i];
    if (seen[e]) return make_error(ErrorCode::Topology, "contour visits the edge " + contour_detail::edge_text(topo, e) + " twice");
    seen[e] = 1;
    if (!(c.t[e] >= 0.0 && c.t[e] <= 1.0))
      return make_error(ErrorCode::Topology, "contour parameter out of [0, 1] on the edge " + contour_detail::edge_text(topo, e));
    if (!zone.empty() && !zone[c.faces[i]])
      return make_error(ErrorCode::Topology, "contour leaves the zone at face " + std::to_string(c.faces[i]));
  }
  return {};
}

// The contour through a border edge loop: loop vertices join side 0, every other vertex takes the
// side of its faces (`face_side`: #F, 0 / 1 / -1). All contour vertices start at t = 0 or 1 on the
// loop vertex, so the initial contour traces the loop itself. Fails (naming `who`) when the loop is
// not a border between the two sides or the regions also meet elsewhere.
inline Expected<SurfaceContour> contour_from_loop(const Mesh& mesh, const Topology& topo, const Eigen::VectorXi& face_side,
                                                  const std::vector<int>& loop, const std::string& who) {
  const int nv = mesh.num_vertices();
  if (face_side.size() != mesh.num_faces())
    return make_error(ErrorCode::InvalidArgument, who + ": side map has " + std::to_string(face_side.size()) +
                                                      " entries for " + std::to_string(mesh.num_faces()) + " faces");
  if (loop.size() < 3) return make_error(ErrorCode::InvalidArgument, who + ": border loop has fewer than 3 vertices");
  SurfaceContour c;
  c.side.assign(nv, -1);
  for (int f = 0; f < mesh.num_faces(); ++f)
    if (face_side(f) == 0)
      for (int k = 0; k < 3; ++k) c.side[mesh.F(f, k)] = 0;
  for (int f = 0; f < mesh.num_faces(); ++f)
    if (face_side(f) == 1)
      for (int k = 0; k < 3; ++k) c.side[mesh.F(f, k)] = 1;
  for (int v : loop) {
    if (v < 0 || v >= nv) return make_error(ErrorCode::InvalidArgument, who + ": loop vertex " + std::to_string(v) + " out of range");
    c.side[v] = 0;
  }
  // Where the loop runs around a pocket of side 1 (a fan or strip of side-1 faces all of whose
  // outer vertices are loop vertices; Bust 302's face|neck has two), taking the loop vertices to
  // side 0 cuts the pocket's inner vertices off from side 1: each would be a contour loop of its
  // own. They join side 0 too, as the loop vertices around them did: the side-1 vertices keep only
  // their largest connected part.
  {
    std::vector<int> part(nv, -1), size, stack;
    for (int s = 0; s < nv; ++s) {
      if (c.side[s] != 1 || part[s] >= 0) continue;
      const int id = static_cast<int>(size.size());
      size.push_back(0);
      part[s] = id;
      stack.assign(1, s);
      while (!stack.empty()) {
        const int v = stack.back();
        stack.pop_back();
        ++size[id];
        for (int i = topo.vv_start[v]; i < topo.vv_start[v + 1]; ++i)
          if (c.side[topo.vv[i]] == 1 && part[topo.vv[i]] < 0) part[topo.vv[i]] = id, stack.push_back(topo.vv[i]);
      }
    }
    if (size.size() > 1) {
      const int keep = static_cast<int>(std::max_element(size.begin(), size.end()) - size.begin());
      for (int v = 0; v < nv; ++v)
        if (c.side[v] == 1 && part[v] != keep) c.side[v] = 0;
    }
  }
  c.t.assign(topo.num_edges(), 0.0);
  for (int e = 0; e < topo.num_edges(); ++e)
    if (contour_edge_crosses(topo, c, e)) c.t[e] = c.side[topo.E(e, 0)] == 0 ? 0.0 : 1.0;
  // Seed: an edge from the first loop vertex that has one into side 1.
  int seed = -1;
  for (size_t k = 0; k < loop.size() && seed < 0; ++k)
    for (int i = topo.vv_start[loop[k]]; i < topo.vv_start[loop[k] + 1] && seed < 0; ++i)
      if (contour_edge_crosses(topo, c, topo.ve[i])) seed = topo.ve[i];
  if (seed < 0) return make_error(ErrorCode::Topology, who + ": no loop vertex has an edge into side 1");
  Status ordered = order_contour(mesh, topo, c, seed);
  if (!ordered) return ordered.error().with_context(who);
  const int crossing = count_crossing_edges(topo, c);
  if (crossing != c.size())
    return make_error(ErrorCode::Topology, who + ": the two regions meet outside the given border loop (" +
                                               std::to_string(crossing - c.size()) + " more crossing edges)");
  return c;
}

// Contour vertex positions (#C by 3) and interpolated unit mesh normals (#C by 3; §4 normals).
inline Eigen::MatrixXd contour_points(const Mesh& mesh, const Topology& topo, const SurfaceContour& c) {
  Eigen::MatrixXd P(c.size(), 3);
  for (int i = 0; i < c.size(); ++i) {
    const int e = c.edges[i];
    const double t = c.t[e];
    P.row(i) = (1 - t) * mesh.V.row(topo.E(e, 0)) + t * mesh.V.row(topo.E(e, 1));
  }
  return P;
}

inline Eigen::MatrixXd contour_normals(const Eigen::MatrixXd& vertex_normals, const Topology& topo, const SurfaceContour& c) {
  Eigen::MatrixXd N(c.size(), 3);
  for (int i = 0; i < c.size(); ++i) {
    const int e = c.edges[i];
    const double t = c.t[e];
    Eigen::Vector3d n = (1 - t) * vertex_normals.row(topo.E(e, 0)) + t * vertex_normals.row(topo.E(e, 1));
    const double len = n.norm();
    N.row(i) = len > 0 ? Eigen::Vector3d(n / len) : Eigen::Vector3d::Zero();
  }
  return N;
}

// Whether mesh vertex v may change side: all its faces in the zone, no boundary edge, and its
// one-ring changes side exactly twice (so the curve stays one loop passing through v's star once).
inline bool can_flip_vertex(const Mesh& mesh, const Topology& topo, const SurfaceContour& c,
                            const std::vector<char>& zone, int v) {
  if (c.side[v] < 0) return false;
  for (int i = topo.vv_start[v]; i < topo.vv_start[v + 1]; ++i)
    if (topo.edge_face_count[topo.ve[i]] != 2 || c.side[topo.vv[i]] < 0) return false;
  int changes = 0;
  for (int i = topo.vf_start[v]; i < topo.vf_start[v + 1]; ++i) {
    const int f = topo.vf[i];
    if (!zone.empty() && !zone[f]) return false;
    int other[2], n = 0;
    for (int k = 0; k < 3; ++k)
      if (mesh.F(f, k) != v && n < 2) other[n++] = mesh.F(f, k);
    if (n == 2 && c.side[other[0]] != c.side[other[1]]) ++changes;
  }
  return changes == 2;
}

// Moves v to the other side: its edges to the new far side get contour vertices at `offset`
// (edge fraction, from v); its edges to the new own side lose theirs. Caller checks can_flip_vertex
// and re-orders the contour afterwards. Returns an edge of the new contour next to v.
inline int flip_vertex(const Topology& topo, SurfaceContour& c, int v, double offset) {
  c.side[v] = static_cast<signed char>(1 - c.side[v]);
  int created = -1;
  for (int i = topo.vv_start[v]; i < topo.vv_start[v + 1]; ++i) {
    const int e = topo.ve[i];
    if (!contour_edge_crosses(topo, c, e)) continue;
    c.t[e] = topo.E(e, 0) == v ? offset : 1.0 - offset;
    created = e;
  }
  return created;
}

}  // namespace icomp
