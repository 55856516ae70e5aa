// Cutting the mesh along a surface contour (§4's last step, the alternative to snap.hpp): every
// edge the contour crosses is split at the contour's point on it and every face it crosses is split
// along the contour, so the new edge loop *is* the contour. The surface does not move — the new
// vertices lie on the old edges — but the loop no longer zigzags between the two sides of the band
// of faces the contour crosses, which snapping does (measured on FourLeg: snapped loops are 20–25 %
// longer than their smoothed selves, the contours 5 %), and which §5.2 pays for in ARAP energy when
// it bends every loop onto one common curve.
//
// A contour point within `snap` (edge fraction) of an edge end is put on that end instead, and then
// every contour point on that vertex's edges is: such a vertex lies *on* the cut, which leaves no
// sliver triangles and no cut running along an edge. A face is then split as its corners say
// (corner on the cut = 0, else its side): one lone corner → a triangle and a quad (split by its
// shorter diagonal); a corner on the cut with the other two on different sides → two triangles;
// otherwise the face stays whole on the side of its corners off the cut.
//
// The cut is a description relative to the input mesh (vertex ids ≥ #V name the new vertices in
// order) so several borders' cuts, computed concurrently on the same input, can be applied one
// after another; apply_contour_cut does that. The result is checked: the side-0/side-1 boundary of
// the cut mesh must be exactly the loop, one simple closed curve.
#pragma once

#include <Eigen/Core>
#include <algorithm>
#include <array>
#include <set>
#include <string>
#include <vector>

#include "icomp/contour/snap.hpp"
#include "icomp/contour/surface_contour.hpp"
#include "icomp/core/error.hpp"
#include "icomp/core/mesh.hpp"
#include "icomp/core/topology.hpp"

namespace icomp {

struct CutVertex {
  int a = -1, b = -1;  // input vertex ids of the split edge
  double t = 0;        // the new vertex is (1 − t)·V_a + t·V_b
};

struct CutFace {
  int face = -1;                                // input face id; the first piece keeps it
  int count = 0;                                // 2 or 3 pieces
  std::array<std::array<int, 3>, 3> pieces{};   // corners (ids ≥ #V: new vertices), the face's orientation
  std::array<int, 3> side{};                    // 0 or 1 per piece
};

struct ContourCut {
  std::vector<CutVertex> vertices;  // new vertex #V + i
  std::vector<CutFace> faces;       // split input faces
  std::vector<int> loop;            // the new edge loop, side 0 on its left; ids ≥ #V name `vertices`
  Eigen::VectorXi side;             // #F of the input: each face's side (a split face: its first piece's)
  std::vector<int> moved_faces;     // whole input faces whose side the cut changed
};

namespace contour_detail {

// A corner on the cut reads as `kOnCut` among the sides 0 and 1.
inline constexpr int kOnCut = 2;

// Vertices on the cut: an edge end within `snap` of the contour point on that edge.
inline std::vector<char> ends_within_snap(const Topology& topo, const SurfaceContour& contour, double snap, int nv) {
  std::vector<char> on_cut(nv, 0);
  for (int e : contour.edges) {
    const double t = contour.t[e];
    if (t <= snap) on_cut[topo.E(e, 0)] = 1;
    if (t >= 1 - snap) on_cut[topo.E(e, 1)] = 1;
  }
  return on_cut;
}

// Each contour point, in point_of[its edge]: a vertex on the cut, else nv (a new vertex on its edge).
inline void place_contour_points(const Topology& topo, const SurfaceContour& contour, const std::vector<char>& on_cut, int nv,
                                 std::vector<int>& point_of) {
  const int num_points = contour.size();
  for (int e : contour.edges) {
    const int a = topo.E(e, 0), b = topo.E(e, 1);
    point_of[e] = on_cut[a] && on_cut[b] ? -1 : on_cut[a] ? a : on_cut[b] ? b : nv;  // nv: a new vertex
  }
  // Both ends on the cut (each from another edge): the point joins the end its neighbour along
  // the contour went to — one always did, since the faces beside the edge are crossed through
  // an edge of a or b — so the loop does not run along this edge.
  for (int i = 0; i < num_points; ++i) {
    const int e = contour.edges[i];
    if (point_of[e] != -1) continue;
    const int a = topo.E(e, 0), b = topo.E(e, 1);
    const int previous = point_of[contour.edges[(i + num_points - 1) % num_points]];
    const int next = point_of[contour.edges[(i + 1) % num_points]];
    point_of[e] = previous == a || previous == b ? previous : next == a || next == b ? next : contour.t[e] < 0.5 ? a : b;
  }
}

// The contour points (#E, -1 off the contour) once every vertex the contour passes near twice is
// taken off the cut: such a vertex would pinch the loop there.
inline std::vector<int> contour_point_ids(const Topology& topo, const SurfaceContour& contour, int nv, std::vector<char>& on_cut) {
  const int num_points = contour.size();
  std::vector<int> point_of(topo.num_edges(), -1);
  for (int round = 0; round < num_points; ++round) {
    place_contour_points(topo, contour, on_cut, nv, point_of);
    std::vector<int> runs(nv, 0);
    for (int i = 0; i < num_points; ++i) {
      const int p = point_of[contour.edges[i]], previous = point_of[contour.edges[(i + num_points - 1) % num_points]];
      if (p < nv && p != previous) ++runs[p];
    }
    bool changed = false;
    for (int v = 0; v < nv; ++v)
      if (runs[v] > 1) on_cut[v] = 0, changed = true;
    if (!changed) break;
  }
  return point_of;
}

// A contour point left off the cut this close to an edge end would make a sliver (or worse).
inline Status check_no_slivers(const Topology& topo, const SurfaceContour& contour, const std::vector<char>& on_cut, double snap,
                               const std::string& who) {
  const double sliver = std::min(0.02, snap);
  for (int e : contour.edges) {
    const double t = contour.t[e];
    if (((t <= 0 || t < sliver) && !on_cut[topo.E(e, 0)]) || ((t >= 1 || t > 1 - sliver) && !on_cut[topo.E(e, 1)]))
      return make_error(ErrorCode::Topology, who + ": the contour passes twice through vertex " +
                                                 std::to_string(t < 0.5 ? topo.E(e, 0) : topo.E(e, 1)));
  }
  return {};
}

// The new vertices in contour order; their points (nv in point_of) take their ids #V + i.
inline std::vector<CutVertex> new_cut_vertices(const Topology& topo, const SurfaceContour& contour, int nv, std::vector<int>& point_of) {
  std::vector<CutVertex> vertices;
  for (int e : contour.edges)
    if (point_of[e] == nv) {
      point_of[e] = nv + static_cast<int>(vertices.size());
      vertices.push_back({topo.E(e, 0), topo.E(e, 1), contour.t[e]});
    }
  return vertices;
}

// The loop: contour points in order, a vertex on the cut once per run.
inline std::vector<int> cut_loop(const SurfaceContour& contour, const std::vector<int>& point_of) {
  std::vector<int> loop;
  for (int e : contour.edges) {
    const int p = point_of[e];
    if (loop.empty() || loop.back() != p) loop.push_back(p);
  }
  while (loop.size() > 1 && loop.front() == loop.back()) loop.pop_back();
  return loop;
}

// A face with corners on both sides, split along the cut (s: its corners' sides, kOnCut on the
// cut); the new vertices' ids are ≥ #V.
inline Expected<CutFace> split_face(const Mesh& mesh, const Topology& topo, const std::vector<int>& point_of,
                                    const std::vector<CutVertex>& vertices, int f, const std::array<int, 3>& corner,
                                    const std::array<int, 3>& s, const std::string& who) {
  const int nv = mesh.num_vertices();
  // The edge opposite corner k is FE(f, k); its contour point:
  auto point_opposite = [&](int k) { return point_of[topo.FE(f, k)]; };
  CutFace piece;
  piece.face = f;
  for (int k = 0; k < 3; ++k) {
    const int k1 = (k + 1) % 3, k2 = (k + 2) % 3;
    if (s[k] == kOnCut) {  // corner k on the cut, the other two on different sides: split the opposite edge
      const int p = point_opposite(k);
      if (p < nv) return make_error(ErrorCode::Topology, who + ": face " + std::to_string(f) + " is cut through two corners");
      piece.count = 2;
      piece.pieces[0] = {corner[k], corner[k1], p};
      piece.pieces[1] = {corner[k], p, corner[k2]};
      piece.side[0] = s[k1];
      piece.side[1] = s[k2];
      break;
    }
  }
  for (int k = 0; k < 3 && piece.count == 0; ++k) {
    const int k1 = (k + 1) % 3, k2 = (k + 2) % 3;
    if (s[k] != s[k1] && s[k] != s[k2]) {  // lone corner k: its two edges are cut
      const int p = point_opposite(k2), q = point_opposite(k1);  // on edges (k, k1) and (k, k2)
      if (p < nv || q < nv) return make_error(ErrorCode::Topology, who + ": face " + std::to_string(f) + " has an inconsistent cut");
      auto position = [&](int id) -> Eigen::RowVector3d {
        const CutVertex& c = vertices[id - nv];
        return (1 - c.t) * mesh.V.row(c.a) + c.t * mesh.V.row(c.b);
      };
      piece.count = 3;
      piece.pieces[0] = {corner[k], p, q};
      if ((position(p) - mesh.V.row(corner[k2])).squaredNorm() <= (position(q) - mesh.V.row(corner[k1])).squaredNorm()) {
        piece.pieces[1] = {p, corner[k1], corner[k2]};
        piece.pieces[2] = {p, corner[k2], q};
      } else {
        piece.pieces[1] = {p, corner[k1], q};
        piece.pieces[2] = {q, corner[k1], corner[k2]};
      }
      piece.side = {s[k], s[k1], s[k1]};
      break;
    }
  }
  if (piece.count == 0) return make_error(ErrorCode::Topology, who + ": face " + std::to_string(f) + " has no consistent cut");
  return piece;
}

// Sides of the faces (cut.side, cut.moved_faces); split faces (cut.faces). Needs cut.vertices and
// cut.loop.
inline Status split_faces(const Mesh& mesh, const Topology& topo, const SurfaceContour& contour, const Eigen::VectorXi& region_side,
                          const std::vector<char>& on_cut, const std::vector<int>& point_of, const std::string& who, ContourCut& cut) {
  // The contour runs with side 0 on its left, so does the loop: a face with all corners on the cut
  // that holds a loop edge in its own orientation is on side 0, one holding it reversed on side 1.
  std::set<std::pair<int, int>> loop_edges;
  for (size_t i = 0; i < cut.loop.size(); ++i) loop_edges.insert({cut.loop[i], cut.loop[(i + 1) % cut.loop.size()]});
  cut.side = region_side;
  for (int f = 0; f < mesh.num_faces(); ++f) {
    std::array<int, 3> s, corner;
    bool outside = region_side(f) < 0;
    for (int k = 0; k < 3; ++k) {
      corner[k] = mesh.F(f, k);
      s[k] = on_cut[corner[k]] ? kOnCut : contour.side[corner[k]];
      if (s[k] < 0) outside = true;
    }
    if (outside) {
      // It may touch the cut at a corner, but no edge of it may be cut.
      bool reached = false;
      for (int k = 0; k < 3; ++k) {
        const int u = s[k], w = s[(k + 1) % 3];
        if (u >= 0 && w >= 0 && u != kOnCut && w != kOnCut && u != w) reached = true;
      }
      if (reached) return make_error(ErrorCode::Topology, who + ": the cut reaches face " + std::to_string(f) + " outside the border's two regions");
      continue;
    }
    bool mixed = false;
    int off_side = -1;
    for (int k = 0; k < 3; ++k)
      if (s[k] != kOnCut) {
        if (off_side >= 0 && s[k] != off_side) mixed = true;
        off_side = s[k];
      }
    if (!mixed) {
      // Whole: its corners off the cut say the side, or (all on the cut) the loop's edges along it.
      for (int k = 0; k < 3 && off_side < 0; ++k) {
        if (loop_edges.count({corner[k], corner[(k + 1) % 3]})) off_side = 0;
        if (loop_edges.count({corner[(k + 1) % 3], corner[k]})) off_side = 1;
      }
      if (off_side >= 0 && off_side != region_side(f)) {
        cut.side(f) = off_side;
        cut.moved_faces.push_back(f);
      }
      continue;
    }
    ICOMP_TRY_ASSIGN(const CutFace piece, split_face(mesh, topo, point_of, cut.vertices, f, corner, s, who));
    cut.side(f) = piece.side[0];
    cut.faces.push_back(piece);
  }
  return {};
}

// The input's faces with the cut's pieces (the new vertices' rows are left unset: only the faces
// are read) and every face's side.
inline void cut_faces_with_sides(const Mesh& mesh, const ContourCut& cut, Mesh& cut_mesh, Eigen::VectorXi& side) {
  const int nv = mesh.num_vertices(), nf = mesh.num_faces();
  cut_mesh.V.resize(nv + static_cast<int>(cut.vertices.size()), 3);
  cut_mesh.V.topRows(nv) = mesh.V;
  cut_mesh.F = mesh.F;
  side = cut.side;
  int extra = 0;
  for (const CutFace& c : cut.faces) extra += c.count - 1;
  cut_mesh.F.conservativeResize(nf + extra, 3);
  side.conservativeResize(nf + extra);
  int next = nf;
  for (const CutFace& c : cut.faces)
    for (int i = 0; i < c.count; ++i) {
      const int row = i == 0 ? c.face : next++;
      for (int k = 0; k < 3; ++k) cut_mesh.F(row, k) = c.pieces[i][k];
      side(row) = c.side[i];
    }
}

inline int open_edge_count(const Topology& t) {
  int count = 0;
  for (int e = 0; e < t.num_edges(); ++e) count += t.edge_face_count[e] != 2;
  return count;
}

// Check on the cut mesh: the side boundary is exactly the loop, in the loop's direction (true) or
// against it (false).
inline Expected<bool> loop_runs_forward(const Mesh& mesh, const Topology& topo, const ContourCut& cut, const std::string& who) {
  Mesh cut_mesh;
  Eigen::VectorXi side;
  cut_faces_with_sides(mesh, cut, cut_mesh, side);
  const Topology cut_topo = build_topology(cut_mesh);
  if (open_edge_count(cut_topo) != open_edge_count(topo))
    return make_error(ErrorCode::Topology, who + ": cutting along the contour would open the surface (" +
                                               std::to_string(open_edge_count(cut_topo) - open_edge_count(topo)) + " edges without two faces)");
  std::vector<std::pair<int, int>> half;
  std::vector<int> degree;
  border_half_edges(cut_mesh, cut_topo, side, half, degree);
  std::vector<int> next(cut_mesh.num_vertices(), -1);
  for (const auto& h : half) {
    if (degree[h.first] != 2 || degree[h.second] != 2)
      return make_error(ErrorCode::Topology, who + ": the cut pinches at vertex " + std::to_string(degree[h.first] != 2 ? h.first : h.second));
    next[h.first] = h.second;
  }
  const size_t n = cut.loop.size();
  bool forward = half.size() == n, backward = half.size() == n;
  for (size_t i = 0; i < n && (forward || backward); ++i) {
    const int u = cut.loop[i], w = cut.loop[(i + 1) % n];
    forward = forward && next[u] == w;
    backward = backward && next[w] == u;
  }
  if (!forward && !backward)
    return make_error(ErrorCode::Topology, who + ": the cut's side boundary (" + std::to_string(half.size()) +
                                               " edges) is not the contour's loop (" + std::to_string(n) + " vertices)");
  return forward;
}

}  // namespace contour_detail

// snap: edge fraction within which a contour point goes to the edge's end (0 ≤ snap < 0.5).
// region_side: the #F sides the contour was built from (faces at −1 must not be touched).
inline Expected<ContourCut> cut_along_contour(const Mesh& mesh, const Topology& topo, const SurfaceContour& contour,
                                              const Eigen::VectorXi& region_side, double snap, const std::string& who) {
  using namespace contour_detail;
  const int nv = mesh.num_vertices();
  if (!(snap >= 0 && snap < 0.5)) return make_error(ErrorCode::InvalidArgument, who + ": cut snap fraction must lie in [0, 0.5)");
  if (contour.size() < 3) return make_error(ErrorCode::Topology, who + ": contour has fewer than 3 vertices");
  std::vector<char> on_cut = ends_within_snap(topo, contour, snap, nv);
  std::vector<int> point_of = contour_point_ids(topo, contour, nv, on_cut);
  ICOMP_TRY(check_no_slivers(topo, contour, on_cut, snap, who));
  ContourCut cut;
  cut.vertices = new_cut_vertices(topo, contour, nv, point_of);
  cut.loop = cut_loop(contour, point_of);
  if (cut.loop.size() < 3) return make_error(ErrorCode::Topology, who + ": the cut loop has fewer than 3 vertices");
  ICOMP_TRY(split_faces(mesh, topo, contour, region_side, on_cut, point_of, who, cut));
  ICOMP_TRY_ASSIGN(const bool forward, loop_runs_forward(mesh, topo, cut, who));
  if (!forward) std::reverse(cut.loop.begin(), cut.loop.end());
  return cut;
}

// Applies a cut computed on the input mesh to `mesh`, which may since have grown by other borders'
// cuts (those never touch this cut's faces: zones are disjoint). New vertices are appended; each
// split face keeps its id for its first piece and the others are appended, copying the parent's
// entries of every per-face vector in `per_face`; face_slot gets side_slot[side] on every piece
// and every face the cut moved to the other side. vertex_weights (when #V) are interpolated along the split edge.
// Returns the loop in the grown mesh's vertex ids.
inline Expected<std::vector<int>> apply_contour_cut(Mesh& mesh, const ContourCut& cut, int input_vertices,
                                                    const std::vector<Eigen::VectorXi*>& per_face, Eigen::VectorXi& face_slot,
                                                    const std::array<int, 2>& side_slot, Eigen::VectorXd& vertex_weights) {
  const int base = mesh.num_vertices();
  for (const CutFace& c : cut.faces)
    if (c.face < 0 || c.face >= mesh.num_faces())
      return make_error(ErrorCode::InvalidArgument, mesh.name + ": cut face " + std::to_string(c.face) + " out of range");
  auto id = [&](int v) { return v < input_vertices ? v : base + (v - input_vertices); };
  const int added = static_cast<int>(cut.vertices.size());
  mesh.V.conservativeResize(base + added, 3);
  const bool weighted = vertex_weights.size() == base;
  if (weighted) vertex_weights.conservativeResize(base + added);
  for (int i = 0; i < added; ++i) {
    const CutVertex& c = cut.vertices[i];
    mesh.V.row(base + i) = (1 - c.t) * mesh.V.row(c.a) + c.t * mesh.V.row(c.b);
    if (weighted) vertex_weights(base + i) = (1 - c.t) * vertex_weights(c.a) + c.t * vertex_weights(c.b);
  }
  const Eigen::Index nf = mesh.F.rows();
  for (int f : cut.moved_faces) {
    if (f < 0 || f >= nf) return make_error(ErrorCode::InvalidArgument, mesh.name + ": cut face " + std::to_string(f) + " out of range");
    face_slot(f) = side_slot[cut.side(f)];
  }
  int extra = 0;
  for (const CutFace& c : cut.faces) extra += c.count - 1;
  mesh.F.conservativeResize(nf + extra, 3);
  std::vector<Eigen::VectorXi*> grown = per_face;
  grown.push_back(&face_slot);
  for (Eigen::VectorXi* v : grown)
    if (v->size() == nf) v->conservativeResize(nf + extra);
  Eigen::Index next = nf;
  for (const CutFace& c : cut.faces)
    for (int i = 0; i < c.count; ++i) {
      const Eigen::Index row = i == 0 ? c.face : next++;
      for (int k = 0; k < 3; ++k) mesh.F(row, k) = id(c.pieces[i][k]);
      for (Eigen::VectorXi* v : per_face)
        if (v->size() == nf + extra) (*v)(row) = (*v)(c.face);
      face_slot(row) = side_slot[c.side[i]];
    }
  std::vector<int> loop;
  loop.reserve(cut.loop.size());
  for (int v : cut.loop) loop.push_back(id(v));
  return loop;
}

}  // namespace icomp
