// Contour optimization for compatibility (§4): per border, every mesh's loop becomes a surface
// contour that flows (explicit Euler on the analytic gradient of E_dis, inside the intermediate
// zone) until all loops are as alike as possible; the mesh is then cut along it, and the cut is the
// new edge loop (or, where the cut fails its checks, the contour snaps to mesh vertices).
#pragma once

#include <Eigen/Core>
#include <algorithm>
#include <chrono>
#include <cmath>
#include <limits>
#include <string>
#include <set>
#include <vector>

#include "icomp/contour/contour_cut.hpp"
#include "icomp/contour/dissimilarity.hpp"
#include "icomp/contour/intermediate_zone.hpp"
#include "icomp/contour/local_frame.hpp"
#include "icomp/contour/snap.hpp"
#include "icomp/contour/surface_contour.hpp"
#include "icomp/core/error.hpp"
#include "icomp/core/mesh.hpp"
#include "icomp/core/progress.hpp"
#include "icomp/core/topology.hpp"
#include "icomp/spatial/geodesic.hpp"

namespace icomp {

// One mesh's share of a border (plain data, independent of the collection's types).
struct ContourInput {
  const Mesh* mesh = nullptr;
  Eigen::VectorXi side;           // #F: 0 = region of slot_a, 1 = region of slot_b, -1 = elsewhere
  std::vector<int> loop;          // the original border, ordered vertex ids, side-0 faces on its left
  std::vector<int> zone_faces;    // optional explicit intermediate zone (the user's edit, §4)
  // Optional per-mesh precomputation shared by all borders of a mesh (built here when null).
  const Topology* topology = nullptr;
  const GeodesicSolver* geodesic = nullptr;

  ContourInput() = default;
  ContourInput(const Mesh& m, Eigen::VectorXi s, std::vector<int> l) : mesh(&m), side(std::move(s)), loop(std::move(l)) {}
};

struct ContourOptions {
  bool optimize = true;         // false: the original borders pass through unchanged (evaluation baseline)
  double alpha = 0.1;           // §4: λ = α·l, l = median bounding-box diagonal of the initial loops
  int sample_count = 64;        // uniform arclength samples per contour for D (§4 "uniformly spaced")
  ZoneOptions zone;             // §4 intermediate zone (50% of each region's area)
  LocalFrameOptions frame;      // §4 alignment: shared up axis (+y, falling back to +z)
  double stop_improvement = 0.05;  // §4: stop when E_dis improved by less than 5% (relative) ...
  int stop_window = 100;           // ... over the last 100 iterations
  int max_iterations = 1500;       // hard cap on iterations (attempted steps)
  double initial_step = 0.2;    // largest move of a contour vertex per step, in edge-parameter units
  double max_step = 0.5;
  double min_step = 1e-3;       // the flow has converged when accepted steps would be smaller
  double step_growth = 1.25;    // after an accepted step
  double step_shrink = 0.5;     // after a rejected one (E_dis rose)
  // Internal energy of the snake (Bischoff et al.): the flow minimizes E_dis + β·λ·(n−1)·Σ_p L_p/L⁰_p,
  // L_p the contour's length and L⁰_p its initial length. E_dis alone is blind to zigzags (its
  // sampled gradient moves neighbouring contour vertices independently), so without it the contours
  // roughen — and §5.2 pays for every zigzag when it bends the loop onto the common shape.
  double smoothness = 0.5;      // β; 0 is the paper's flow
  // The new loop: the mesh cut along the final contour (contour_cut.hpp), or, when false or when
  // the cut fails its checks, the contour snapped to mesh vertices (snap.hpp).
  bool cut_mesh = true;
  double cut_snap = 0.25;       // contour points this close to an edge end (edge fraction) go to that end
  // §7.4 compares many pairs of one border, so their D must share one λ (> 0: this λ, not α·l), and
  // it needs only the energies: measure_only skips the cut (the loops stay the original borders).
  double fixed_lambda = 0;
  bool measure_only = false;
  // E_dis compares every pair of contours (the paper), O(n²) per step. A border of more than
  // all_pairs_up_to meshes compares each contour with its `neighbours` most alike ones instead
  // (by the initial D(c_p,c_q) + D(c_q,c_p); plus a spanning tree, so they stay one family:
  // contour_detail::nearest_pairs), so a step costs O(n·neighbours); 0 keeps all pairs.
  int neighbours = 8;
  int all_pairs_up_to = 24;
  std::string border_name = "border";  // names the border in errors
};

// One mesh's result.
struct IndividualLoop {
  std::vector<int> loop;       // new individual edge loop: ordered vertex ids, side-0 faces on the left
                               // (ids ≥ #V name cut.vertices: apply_contour_cut gives the mesh's ids)
  Eigen::VectorXi side;        // #F new sides (0 / 1 / -1)
  ContourCut cut;              // the mesh cut along the contour; empty when the loop was snapped
  std::string snapped_because; // why the cut was not used (empty when it was, or when cut_mesh is off)
  Eigen::MatrixXd contour;     // #C by 3 final contour (before snapping), for display
  std::vector<int> zone_faces; // the intermediate zone used
};

struct BorderContours {
  std::vector<IndividualLoop> meshes;
  double lambda = 0;
  double energy_before = 0;     // E_dis of the original loops (polylines through their vertices)
  int compared_pairs = 0;       // the pairs of contours E_dis sums over (n(n−1)/2 for all pairs)
  bool nearest_pairs = false;   // true: each contour against its ContourOptions::neighbours most alike
  double energy_after = 0;      // E_dis of the final contours
  double energy_snapped = 0;    // E_dis of the new edge loops (cut along the contours, or snapped)
  double normal_agreement_before = 1, normal_agreement_after = 1;  // see normal_agreement()
  int iterations = 0, accepted_steps = 0, vertex_flips = 0;
  double seconds = 0;
  // The flow's objective (E_dis + the length term) after each accepted step, starting with the
  // initial contour (the original loop traced on its vertices).
  std::vector<double> energy_history;
};

// dE/dt per contour vertex (#C) from the gradient on its world positions and normals: the vertex is
// (1-t)·V_a + t·V_b, so dE/dt = (∂E/∂x)·(V_b − V_a) plus the interpolated normal's share.
inline Eigen::VectorXd contour_parameter_gradient(const Mesh& mesh, const Topology& topo, const Eigen::MatrixXd& vertex_normals,
                                                  const SurfaceContour& c, const ContourGradient& g) {
  Eigen::VectorXd gt(c.size());
  for (int i = 0; i < c.size(); ++i) {
    const int e = c.edges[i], a = topo.E(e, 0), b = topo.E(e, 1);
    const double t = c.t[e];
    const Eigen::Vector3d na = vertex_normals.row(a).transpose(), nb = vertex_normals.row(b).transpose();
    const Eigen::Vector3d w = (1 - t) * na + t * nb;
    gt(i) = g.points.row(i).dot(mesh.V.row(b) - mesh.V.row(a)) +
            contour_detail::normalize_backward(w, g.normals.row(i).transpose()).dot(nb - na);
  }
  return gt;
}

// Mean over samples and ordered pairs of n_p · n_q(closest) in the local frames: how well the
// contours' surface normals agree (1 = perfectly).
inline double normal_agreement(const std::vector<FramedContour>& contours) {
  double sum = 0;
  int count = 0;
  for (size_t p = 0; p < contours.size(); ++p)
    for (size_t q = 0; q < contours.size(); ++q) {
      if (p == q) continue;
      const FramedContour& cq = contours[q];
      const int nq = static_cast<int>(cq.local_points.rows());
      for (Eigen::Index k = 0; k < contours[p].local_sample_points.rows(); ++k) {
        const ClosestPoint cp = cq.tree.closest_point(contours[p].local_sample_points.row(k).transpose());
        const double s = cp.barycentric(1);
        const Eigen::Vector3d nu = contour_detail::normalized_or_zero(
            (1 - s) * cq.local_normals.row(cp.primitive).transpose() + s * cq.local_normals.row((cp.primitive + 1) % nq).transpose());
        sum += contours[p].local_sample_normals.row(k).dot(nu);
        ++count;
      }
    }
  return count ? sum / count : 1.0;
}

namespace contour_detail {

// What stays fixed for one mesh during the flow.
struct MeshContour {
  const Mesh* mesh = nullptr;
  Topology topo;
  Eigen::MatrixXd vertex_normals;
  std::vector<char> zone;
  std::string who;
};

inline std::vector<FramedContour> frame_all(const std::vector<MeshContour>& m, const std::vector<SurfaceContour>& c,
                                            int samples, const Eigen::Vector3d& up, const LocalFrameOptions& frame) {
  std::vector<FramedContour> out;
  out.reserve(m.size());
  for (size_t i = 0; i < m.size(); ++i)
    out.push_back(frame_contour(contour_points(*m[i].mesh, m[i].topo, c[i]),
                                contour_normals(m[i].vertex_normals, m[i].topo, c[i]), samples, up, frame));
  return out;
}

inline double closed_length(const Eigen::MatrixXd& P) {
  double length = 0;
  for (Eigen::Index i = 0; i < P.rows(); ++i) length += (P.row((i + 1) % P.rows()) - P.row(i)).norm();
  return length;
}

// The flow's objective: E_dis plus the length term (ContourOptions::smoothness); length_weight[p]
// is β·λ·(n−1)/L⁰_p. Adds the term's gradient to each contour's point gradient.
inline double energy_and_gradient(const std::vector<MeshContour>& m, const std::vector<SurfaceContour>& c,
                                  const std::vector<FramedContour>& framed, double lambda, const std::vector<double>& length_weight,
                                  std::vector<Eigen::VectorXd>& gt, const ContourPairs* pairs = nullptr) {
  std::vector<ContourGradient> g;
  double e = dissimilarity_energy(framed, lambda, &g, pairs);
  gt.resize(m.size());
  for (size_t i = 0; i < m.size(); ++i) {
    const Eigen::MatrixXd& P = framed[i].points;
    const Eigen::Index n = P.rows();
    if (length_weight[i] > 0) {
      e += length_weight[i] * closed_length(P);
      for (Eigen::Index k = 0; k < n; ++k) {
        const Eigen::RowVector3d d = P.row((k + 1) % n) - P.row(k);
        const double len = d.norm();
        if (len <= 0) continue;
        g[i].points.row((k + 1) % n) += length_weight[i] / len * d;
        g[i].points.row(k) -= length_weight[i] / len * d;
      }
    }
    gt[i] = contour_parameter_gradient(*m[i].mesh, m[i].topo, m[i].vertex_normals, c[i], g[i]);
  }
  return e;
}

// One explicit Euler step of a contour: each vertex moves against its gradient, the largest move
// being `step`; a vertex pushed past an edge end flips that mesh vertex when allowed, else stops there.
inline Status euler_step(const MeshContour& mc, SurfaceContour& c, const Eigen::VectorXd& gt, double step, bool allow_flips,
                         int& flips) {
  const double largest = gt.cwiseAbs().maxCoeff();
  if (!(largest > 0)) return {};
  const double h = step / largest;
  struct Passed { int edge, vertex; double overshoot; };
  std::vector<Passed> passed;
  for (int i = 0; i < c.size(); ++i) {
    const int e = c.edges[i];
    const double t = c.t[e] - h * gt(i);
    if (t < 0) { passed.push_back({e, mc.topo.E(e, 0), -t}); c.t[e] = 0; }
    else if (t > 1) { passed.push_back({e, mc.topo.E(e, 1), t - 1}); c.t[e] = 1; }
    else c.t[e] = t;
  }
  int created = -1;
  if (!allow_flips) passed.clear();
  for (const auto& [e, v, overshoot] : passed) {
    // An earlier flip may have moved v already (several contour vertices pass it) or removed e.
    if (!contour_edge_crosses(mc.topo, c, e) || !can_flip_vertex(*mc.mesh, mc.topo, c, mc.zone, v)) continue;
    created = flip_vertex(mc.topo, c, v, std::min(overshoot, 0.5));
    ++flips;
  }
  if (created < 0) return {};  // no flip: the order is unchanged
  // Restart the walk at the first old vertex that survived, so the sampling start barely moves.
  int seed = created;
  for (int e : c.edges)
    if (contour_edge_crosses(mc.topo, c, e)) { seed = e; break; }
  Status ordered = order_contour(*mc.mesh, mc.topo, c, seed);
  if (!ordered) return ordered.error().with_context(mc.who);
  return {};
}

// E_dis of edge loops themselves (vertex positions and vertex normals), as the later stages see them.
// A loop id ≥ #V is a vertex of the mesh's cut (cuts[i], may be null): on its edge, normal interpolated.
inline double loop_energy(const std::vector<MeshContour>& m, const std::vector<const std::vector<int>*>& loops,
                          const std::vector<const ContourCut*>& cuts, int samples, const Eigen::Vector3d& up,
                          const LocalFrameOptions& frame, double lambda) {
  std::vector<FramedContour> framed;
  for (size_t i = 0; i < m.size(); ++i) {
    const std::vector<int>& loop = *loops[i];
    const Eigen::MatrixXd& V = m[i].mesh->V;
    const Eigen::MatrixXd& VN = m[i].vertex_normals;
    Eigen::MatrixXd P(loop.size(), 3), N(loop.size(), 3);
    for (size_t k = 0; k < loop.size(); ++k) {
      const int v = loop[k];
      if (v < V.rows()) {
        P.row(k) = V.row(v);
        N.row(k) = VN.row(v);
      } else {
        const CutVertex& c = cuts[i]->vertices[v - V.rows()];
        P.row(k) = (1 - c.t) * V.row(c.a) + c.t * V.row(c.b);
        N.row(k) = normalized_or_zero(((1 - c.t) * VN.row(c.a) + c.t * VN.row(c.b)).transpose()).transpose();
      }
    }
    framed.push_back(frame_contour(P, N, samples, up, frame));
  }
  return dissimilarity_energy(framed, lambda);
}

// Each contour with its k most alike others (by D(c_p,c_q) + D(c_q,c_p), ties to the lower index),
// and the pairs of the minimum spanning tree of those values: nearest neighbours alone can split
// the contours into families that each converge to a shape of their own, while the kit needs one.
// The union of those pairs, p < q, sorted. O(n²) comparisons once; the flow's steps cost O(n·k).
inline ContourPairs nearest_pairs(const std::vector<FramedContour>& framed, double lambda, int k) {
  const int n = static_cast<int>(framed.size());
  Eigen::MatrixXd d = Eigen::MatrixXd::Zero(n, n);
  for (int p = 0; p < n; ++p)
    for (int q = p + 1; q < n; ++q)
      d(p, q) = d(q, p) = directed_dissimilarity(framed[p], framed[q], lambda) + directed_dissimilarity(framed[q], framed[p], lambda);
  std::set<std::pair<int, int>> chosen;
  std::vector<int> others;
  for (int p = 0; p < n; ++p) {
    others.clear();
    for (int q = 0; q < n; ++q)
      if (q != p) others.push_back(q);
    const int take = std::min(k, static_cast<int>(others.size()));
    std::partial_sort(others.begin(), others.begin() + take, others.end(),
                      [&](int a, int b) { return d(p, a) < d(p, b) || (d(p, a) == d(p, b) && a < b); });
    for (int i = 0; i < take; ++i) chosen.insert({std::min(p, others[i]), std::max(p, others[i])});
  }
  // Prim's tree over the complete graph (O(n²), as the comparisons).
  std::vector<char> in_tree(n, 0);
  std::vector<double> best(n, std::numeric_limits<double>::infinity());
  std::vector<int> parent(n, -1);
  if (n > 0) best[0] = 0;
  for (int added = 0; added < n; ++added) {
    int next = -1;
    for (int q = 0; q < n; ++q)
      if (!in_tree[q] && (next < 0 || best[q] < best[next])) next = q;
    in_tree[next] = 1;
    if (parent[next] >= 0) chosen.insert({std::min(next, parent[next]), std::max(next, parent[next])});
    for (int q = 0; q < n; ++q)
      if (!in_tree[q] && d(next, q) < best[q]) { best[q] = d(next, q); parent[q] = next; }
  }
  return ContourPairs(chosen.begin(), chosen.end());
}

inline double median(std::vector<double> v) {
  if (v.empty()) return 0;
  std::sort(v.begin(), v.end());
  const size_t n = v.size();
  return n % 2 ? v[n / 2] : 0.5 * (v[n / 2 - 1] + v[n / 2]);
}

}  // namespace contour_detail

// The §4 stage for one border: meshes[i] is one mesh's region sides and original loop.
inline Expected<BorderContours> optimize_border_contours(const std::vector<ContourInput>& meshes, const ContourOptions& options,
                                                         const Progress& progress = {}) {
  using clock = std::chrono::steady_clock;
  const auto start_time = clock::now();
  const std::string& border = options.border_name;
  if (options.sample_count < 3 || options.stop_window < 1 || !(options.initial_step > 0) || !(options.min_step > 0) ||
      !(options.step_shrink > 0 && options.step_shrink < 1) || !(options.step_growth >= 1) || options.max_iterations < 0 ||
      !(options.alpha >= 0) || !(options.smoothness >= 0) || !(options.cut_snap >= 0 && options.cut_snap < 0.5) || !(options.fixed_lambda >= 0 && std::isfinite(options.fixed_lambda)) || options.neighbours < 0 || options.all_pairs_up_to < 1 || !(options.zone.area_fraction > 0 && options.zone.area_fraction <= 1))
    return make_error(ErrorCode::InvalidArgument, border + ": contour options out of range");
  BorderContours result;
  const size_t n = meshes.size();
  std::vector<contour_detail::MeshContour> m(n);
  std::vector<SurfaceContour> contours(n);
  std::vector<double> diagonals;
  for (size_t i = 0; i < n; ++i) {
    const ContourInput& in = meshes[i];
    if (in.mesh == nullptr) return make_error(ErrorCode::InvalidArgument, border + ": input " + std::to_string(i) + " has no mesh");
    contour_detail::MeshContour& mc = m[i];
    mc.mesh = in.mesh;
    mc.who = border + " on " + (in.mesh->name.empty() ? "mesh " + std::to_string(i) : in.mesh->name);
    mc.topo = in.topology ? *in.topology : build_topology(*in.mesh);
    mc.vertex_normals = vertex_normals(in.mesh->V, in.mesh->F);
    ICOMP_TRY_ASSIGN(contours[i], contour_from_loop(*in.mesh, mc.topo, in.side, in.loop, mc.who));
    Eigen::MatrixXd loop_points(in.loop.size(), 3);
    for (size_t k = 0; k < in.loop.size(); ++k) loop_points.row(k) = in.mesh->V.row(in.loop[k]);
    diagonals.push_back(bounding_box_diagonal(loop_points));
  }
  result.lambda = options.fixed_lambda > 0 ? options.fixed_lambda : options.alpha * contour_detail::median(diagonals);
  // One up axis for the whole border, from the mean side-0 → side-1 direction of its loops.
  Eigen::Vector3d mean_direction = Eigen::Vector3d::Zero();
  for (size_t i = 0; i < n; ++i)
    mean_direction += side0_to_side1_direction(contour_points(*m[i].mesh, m[i].topo, contours[i])).normalized();
  const Eigen::Vector3d up = frame_up_axis(mean_direction, options.frame);

  std::vector<Eigen::VectorXd> gt;
  std::vector<FramedContour> framed = contour_detail::frame_all(m, contours, options.sample_count, up, options.frame);
  // The pairs E_dis compares (null: all), and per contour how many it is in: the length term
  // weighs as many pairs as the contour's dissimilarity has.
  ContourPairs pair_list;
  const bool nearest = options.neighbours > 0 && static_cast<int>(n) > options.all_pairs_up_to;
  if (nearest) pair_list = contour_detail::nearest_pairs(framed, result.lambda, options.neighbours);
  const ContourPairs* pairs = nearest ? &pair_list : nullptr;
  result.nearest_pairs = nearest;
  result.compared_pairs = nearest ? static_cast<int>(pair_list.size()) : static_cast<int>(n * (n - 1) / 2);
  std::vector<double> partners(n, nearest ? 0.0 : double(n - 1));
  for (const auto& [p, q] : pair_list) {
    partners[p] += 1;
    partners[q] += 1;
  }
  std::vector<double> length_weight(n, 0.0);
  for (size_t i = 0; i < n; ++i) {
    const double initial_length = contour_detail::closed_length(framed[i].points);
    if (initial_length > 0) length_weight[i] = options.smoothness * result.lambda * partners[i] / initial_length;
  }
  double energy = contour_detail::energy_and_gradient(m, contours, framed, result.lambda, length_weight, gt, pairs);
  result.normal_agreement_before = normal_agreement(framed);
  result.energy_history.push_back(energy);
  std::vector<const std::vector<int>*> loops;
  for (const ContourInput& in : meshes) loops.push_back(&in.loop);
  result.energy_before = contour_detail::loop_energy(m, loops, std::vector<const ContourCut*>(n, nullptr), options.sample_count, up,
                                                     options.frame, result.lambda);

  if (options.optimize && n >= 2) {
    for (size_t i = 0; i < n; ++i) {
      contour_detail::MeshContour& mc = m[i];
      if (!meshes[i].zone_faces.empty()) {
        ICOMP_TRY_ASSIGN(mc.zone, zone_from_faces(*mc.mesh, meshes[i].side, meshes[i].zone_faces, mc.who));
      } else {
        GeodesicSolver built;
        if (!meshes[i].geodesic) {
          Expected<GeodesicSolver> solver = GeodesicSolver::build(mc.mesh->V, mc.mesh->F);
          if (!solver) return solver.error().with_context(mc.who);
          built = std::move(*solver);
        }
        const GeodesicSolver& geodesic = meshes[i].geodesic ? *meshes[i].geodesic : built;
        auto zone = intermediate_zone(*mc.mesh, geodesic, meshes[i].side, meshes[i].loop, options.zone);
        if (!zone) return zone.error().with_context(mc.who);
        mc.zone = std::move(*zone);
      }
      for (int f : contours[i].faces) mc.zone[f] = 1;  // the contour starts there, whatever the zone says
    }
    // E_dis + λ·(#ordered pairs) ≥ 0 (n_p·n_q ≤ 1): the relative stopping test uses this shift
    // because E_dis itself is often negative once the normal term dominates.
    const double shift = result.lambda * 2.0 * result.compared_pairs;
    std::vector<double> per_iteration{energy + shift};
    double step = options.initial_step;
    for (int iteration = 1; iteration <= options.max_iterations; ++iteration) {
      result.iterations = iteration;
      std::vector<SurfaceContour> trial;
      std::vector<Eigen::VectorXd> trial_gt;
      double trial_energy = 0;
      int flips = 0;
      // A step whose vertex flips raise E_dis is retried once with every vertex stopped at its edge end:
      // the flips' jump, not the direction, is then what failed.
      for (bool allow_flips : {true, false}) {
        trial = contours;
        flips = 0;
        for (size_t i = 0; i < n; ++i) ICOMP_TRY(contour_detail::euler_step(m[i], trial[i], gt[i], step, allow_flips, flips));
        trial_energy = contour_detail::energy_and_gradient(
            m, trial, contour_detail::frame_all(m, trial, options.sample_count, up, options.frame), result.lambda, length_weight,
            trial_gt, pairs);
        if (trial_energy <= energy || flips == 0) break;
      }
      if (trial_energy <= energy) {
        contours.swap(trial);
        gt.swap(trial_gt);
        energy = trial_energy;
        ++result.accepted_steps;
        result.vertex_flips += flips;
        result.energy_history.push_back(energy);
        step = std::min(options.max_step, step * options.step_growth);
      } else {
        step *= options.step_shrink;
      }
      per_iteration.push_back(energy + shift);
      if (step < options.min_step) break;
      if (iteration >= options.stop_window) {
        const double old = per_iteration[iteration - options.stop_window];
        if (old - (energy + shift) < options.stop_improvement * old) break;
      }
      if (iteration % 25 == 0) ICOMP_TRY(progress.report("contour flow: " + border, double(iteration) / options.max_iterations));
    }
  }
  const std::vector<FramedContour> final_framed = contour_detail::frame_all(m, contours, options.sample_count, up, options.frame);
  result.energy_after = dissimilarity_energy(final_framed, result.lambda);
  result.normal_agreement_after = normal_agreement(final_framed);

  for (size_t i = 0; i < n; ++i) {
    const contour_detail::MeshContour& mc = m[i];
    IndividualLoop out;
    out.contour = contour_points(*mc.mesh, mc.topo, contours[i]);
    for (int f = 0; f < static_cast<int>(mc.zone.size()); ++f)
      if (mc.zone[f]) out.zone_faces.push_back(f);
    if (options.optimize && !options.measure_only) {
      Expected<ContourCut> cut = make_error(ErrorCode::InvalidArgument, "not cut");
      if (options.cut_mesh) {
        cut = cut_along_contour(*mc.mesh, mc.topo, contours[i], meshes[i].side, options.cut_snap, mc.who);
        if (!cut) out.snapped_because = cut.error().message;
      }
      if (cut) {
        out.loop = cut->loop;
        out.side = cut->side;
        out.cut = std::move(*cut);
      } else {
        ICOMP_TRY_ASSIGN(SnappedLoop s, snap_contour(*mc.mesh, mc.topo, contours[i], meshes[i].side, mc.who));
        out.loop = std::move(s.loop);
        out.side = std::move(s.side);
      }
    } else {
      out.loop = meshes[i].loop;
      out.side = meshes[i].side;
    }
    result.meshes.push_back(std::move(out));
  }
  loops.clear();
  std::vector<const ContourCut*> cuts;
  for (const IndividualLoop& out : result.meshes) {
    loops.push_back(&out.loop);
    cuts.push_back(&out.cut);
  }
  result.energy_snapped = contour_detail::loop_energy(m, loops, cuts, options.sample_count, up, options.frame, result.lambda);
  result.seconds = std::chrono::duration<double>(clock::now() - start_time).count();
  return result;
}

}  // namespace icomp
