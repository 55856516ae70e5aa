// Joint shape-preserving refinement (§5.2): minimizes Σ_m w_m E_def^m over all common loop vertices
// V_c of every border and all interior vertices, where each individual loop vertex is pinned to
// u = R_{m,b}(α v_k + (1 − α) v_{k+1}) + s_{m,b}. Alternates (a) ARAP per mesh with the loops fixed and
// (b) a linear least-squares update of all V_c and s, the interiors eliminated through a Schur
// complement computed once (so the loops move as if the interiors followed), then one Procrustes
// fit of (R, s) per (mesh, border). Every step minimizes exactly in its block: the energy never rises.
// The alternation is Anderson-accelerated (optim/anderson.hpp), with the plain step as fallback.
#pragma once

#include <Eigen/Cholesky>
#include <Eigen/Core>
#include <algorithm>
#include <cmath>
#include <limits>
#include <optional>
#include <string>
#include <vector>

#include "icomp/core/error.hpp"
#include "icomp/core/mesh.hpp"
#include "icomp/core/parallel.hpp"
#include "icomp/core/progress.hpp"
#include "icomp/deform/arap.hpp"
#include "icomp/deform/rotation_fit.hpp"
#include "icomp/optim/anderson.hpp"

namespace icomp {

struct JointMesh {
  std::string name;                // names the mesh in errors
  Eigen::MatrixXd V;               // #V by 3 rest positions
  Eigen::MatrixXi F;               // #F by 3
  double weight = 1.0;             // w_m ∈ [0, 1] (§5.2, default 1)
  Eigen::VectorXd vertex_weights;  // #V painted preservation weights (§7.3), empty = all 1
  Eigen::VectorXd pose_weights;    // #V pose weights λ_i (arap.hpp), empty = options.arap.pose_weight everywhere
};

// What errors call mesh m: its name, or "mesh m" when it has none.
inline std::string display_name(const JointMesh& mesh, int m) {
  return mesh.name.empty() ? "mesh " + std::to_string(m) : mesh.name;
}

// One individual loop (mesh m, border b) bound to border b's common loop (K_b vertices).
struct LoopBinding {
  int mesh = -1;
  int border = -1;
  std::vector<int> vertices;  // the ordered loop vertex ids in the mesh
  std::vector<int> segment;   // per loop vertex: k; it combines v_k and v_{(k+1) mod K}
  std::vector<double> alpha;  // per loop vertex: u = R (α v_k + (1 − α) v_{k+1}) + s, α ∈ [0, 1]
  RigidMotion motion;         // (R, s): the border's local frame → mesh m
};

struct LoopCombination {
  std::vector<int> segment;
  std::vector<double> alpha;
};

// Writes each loop vertex as a fixed combination of two consecutive common loop vertices (§5.2):
// loop_local (#L by 3, the loop vertices in the border's local frame) is projected onto the closed
// §5.1 correspondence polyline x*[m, ·] (K by 3, x*_k corresponds to v_k); the nearest segment
// (x*_k, x*_{k+1}) and the parameter along it give (k, α), reused for (v_k, v_{k+1}).
inline Expected<LoopCombination> project_onto_correspondence(const Eigen::MatrixXd& loop_local,
                                                             const Eigen::MatrixXd& correspondence) {
  const Eigen::Index K = correspondence.rows();
  if (K < 3 || correspondence.cols() != 3 || loop_local.cols() != 3)
    return make_error(ErrorCode::InvalidArgument,
                      "loop projection: the correspondence needs at least 3 points and both inputs 3 columns");
  LoopCombination out;
  for (Eigen::Index i = 0; i < loop_local.rows(); ++i) {
    const Eigen::Vector3d q = loop_local.row(i).transpose();
    double best = std::numeric_limits<double>::infinity(), best_t = 0;
    int best_k = 0;
    for (Eigen::Index k = 0; k < K; ++k) {
      const Eigen::Vector3d a = correspondence.row(k).transpose(), b = correspondence.row((k + 1) % K).transpose();
      const double length2 = (b - a).squaredNorm();
      const double t = length2 > 0 ? std::clamp((q - a).dot(b - a) / length2, 0.0, 1.0) : 0.0;
      const double d2 = (a + t * (b - a) - q).squaredNorm();
      if (d2 < best) {
        best = d2;
        best_t = t;
        best_k = static_cast<int>(k);
      }
    }
    out.segment.push_back(best_k);
    out.alpha.push_back(1.0 - best_t);
  }
  return out;
}

// α v_k + (1 − α) v_{k+1} per loop vertex: #L by 3, in the border's local frame.
inline Eigen::MatrixXd combination_points(const std::vector<int>& segment, const std::vector<double>& alpha,
                                          const Eigen::MatrixXd& common_loop) {
  const Eigen::Index K = common_loop.rows();
  Eigen::MatrixXd P(static_cast<Eigen::Index>(segment.size()), 3);
  for (size_t i = 0; i < segment.size(); ++i)
    P.row(static_cast<Eigen::Index>(i)) =
        alpha[i] * common_loop.row(segment[i]) + (1 - alpha[i]) * common_loop.row((segment[i] + 1) % K);
  return P;
}

// A binding with (k, α) from project_onto_correspondence and the initial (R, s) from the Procrustes
// fit of the combination points onto the loop's mesh positions. mesh_V: #V by 3 (mesh frame);
// loop_local: the same loop vertices in the border's local frame; common_loop: K by 3 (§5.1 v*).
inline Expected<LoopBinding> make_loop_binding(int mesh, int border, const std::vector<int>& vertices,
                                               const Eigen::MatrixXd& mesh_V, const Eigen::MatrixXd& loop_local,
                                               const Eigen::MatrixXd& correspondence,
                                               const Eigen::MatrixXd& common_loop) {
  // The caller knows the mesh and border by name and adds them (Error::with_context).
  const std::string who = "loop binding";
  if (loop_local.rows() != static_cast<Eigen::Index>(vertices.size()) || vertices.size() < 3)
    return make_error(ErrorCode::InvalidArgument, who + ": the loop needs at least 3 vertices, one local position each");
  if (common_loop.rows() != correspondence.rows())
    return make_error(ErrorCode::InvalidArgument, who + ": the correspondence and the common loop differ in length");
  for (int v : vertices)
    if (v < 0 || v >= mesh_V.rows())
      return make_error(ErrorCode::InvalidArgument, who + ": loop vertex " + std::to_string(v) + " is not in the mesh");
  auto combination = project_onto_correspondence(loop_local, correspondence);
  if (!combination) return combination.error().with_context(who);
  LoopBinding binding;
  binding.mesh = mesh;
  binding.border = border;
  binding.vertices = vertices;
  binding.segment = std::move(combination->segment);
  binding.alpha = std::move(combination->alpha);
  Eigen::MatrixXd positions(static_cast<Eigen::Index>(vertices.size()), 3);
  for (size_t i = 0; i < vertices.size(); ++i) positions.row(static_cast<Eigen::Index>(i)) = mesh_V.row(vertices[i]);
  binding.motion = fit_rigid_motion(combination_points(binding.segment, binding.alpha, common_loop), positions);
  return binding;
}

// After the best rigid alignment of the binding's combination points (on common_loop) onto the
// loop vertices' positions in V, the largest distance between the two, divided by scale.
inline double loop_mismatch(const LoopBinding& binding, const Eigen::MatrixXd& common_loop, const Eigen::MatrixXd& V,
                            double scale) {
  const Eigen::MatrixXd points = combination_points(binding.segment, binding.alpha, common_loop);
  Eigen::MatrixXd positions(points.rows(), 3);
  for (size_t i = 0; i < binding.vertices.size(); ++i)
    positions.row(static_cast<Eigen::Index>(i)) = V.row(binding.vertices[i]);
  const RigidMotion fit = fit_rigid_motion(points, positions);
  double worst = 0;
  for (Eigen::Index i = 0; i < points.rows(); ++i)
    worst = std::max(worst, (fit.apply(points.row(i).transpose()) - positions.row(i).transpose()).norm());
  return worst / scale;
}

inline ArapOptions joint_refinement_arap_defaults() {
  ArapOptions options;
  // One local/global step per outer step (a): with the outer loop accelerated, more inner steps
  // cost more time than they save outer ones (FourLeg: 1 inner step 11 s, 5 inner steps 21 s, to
  // within 0.01% of the same energy).
  options.stopping.max_iterations = 1;
  options.stopping.relative_energy_tolerance = 1e-6;
  // The pose term (arap.hpp) stays off by default: the paper's plain energy. FourLeg with it at
  // 0.03: the legs turn by at most 9° instead of 38° and leg-through-leg crossings fall from 1,603
  // (6 of 13 animals) to 3, for 10% more ARAP energy; but the rims bend more, and caps then cross
  // parts up to 0.17 mm inside a rim (ears), where the plain energy leaves none past 0.013 mm.
  return options;
}

struct JointRefinementOptions {
  int max_iterations = 100;                 // outer alternations (a)+(b)
  double relative_energy_tolerance = 1e-5;  // stop when E_prev − E ≤ tol · E_prev
  bool refine_common_loops = true;          // false: only ARAP with loops fixed at the initial R(combination)+s
                                            // (the Fig. 10 baseline the refinement must beat)
  ArapOptions arap = joint_refinement_arap_defaults();  // per mesh; arap.stopping bounds each step (a)
  int threads = 1;                          // meshes factored and deformed concurrently; same result
  int anderson_window = 5;                  // outer steps Anderson acceleration combines (0: plain alternation)
  std::vector<std::string> border_names;    // per common loop, for messages (empty: counted from 1)
};

struct JointRefinementResult {
  std::vector<Eigen::MatrixXd> V;             // per mesh: #V by 3 deformed positions
  std::vector<Eigen::MatrixXd> common_loops;  // per border: K_b by 3 refined common loop, local frame
  std::vector<RigidMotion> motions;           // per binding: refined (R, s), local frame → mesh
  std::vector<double> mesh_energy;            // per mesh: normalized E_def^m (plain ARAP, see arap.hpp)
  double deformation_energy = 0;              // Σ_m w_m E_def^m
  double energy = 0;                          // what is minimized: Σ_m w_m (E_def^m + the pose term)
  std::vector<double> energy_history;         // after each outer iteration; [0]: after the first step (a),
                                              // the loops still at the initial common loops
  std::vector<double> max_displacement;       // per mesh: max ‖V' − V‖ / rest bbox diagonal
  std::vector<double> mean_displacement;      // per mesh: mean ‖V' − V‖ / rest bbox diagonal
  std::vector<double> max_loop_mismatch;      // per border: max over its bindings of loop_mismatch / rest diagonal
  int iterations = 0;
  bool converged = false;
};

namespace joint_detail {

inline Status validate(const std::vector<JointMesh>& meshes, const std::vector<Eigen::MatrixXd>& common_loops,
                       const std::vector<LoopBinding>& bindings, const std::vector<std::string>& border_names) {
  auto border_name = [&](int b) {
    return b >= 0 && b < static_cast<int>(border_names.size()) ? "border " + border_names[b] : "border " + std::to_string(b + 1) +
                                                                                                  " of " + std::to_string(common_loops.size());
  };
  for (size_t m = 0; m < meshes.size(); ++m) {
    const std::string who = display_name(meshes[m], static_cast<int>(m));
    if (!(meshes[m].weight >= 0 && meshes[m].weight <= 1))
      return make_error(ErrorCode::InvalidArgument, who + ": mesh weight must be in [0, 1]");
    if (meshes[m].V.cols() != 3 || meshes[m].V.rows() == 0)
      return make_error(ErrorCode::InvalidArgument, who + ": V must be #V by 3");
  }
  for (size_t b = 0; b < common_loops.size(); ++b)
    if (common_loops[b].rows() < 3 || common_loops[b].cols() != 3)
      return make_error(ErrorCode::InvalidArgument, border_name(static_cast<int>(b)) + ": the common loop must be K by 3, K >= 3");
  std::vector<std::vector<char>> used(meshes.size()), bound(meshes.size());
  for (size_t m = 0; m < meshes.size(); ++m) {
    used[m].assign(meshes[m].V.rows(), 0);
    bound[m].assign(common_loops.size(), 0);
  }
  for (const LoopBinding& binding : bindings) {
    const bool known = binding.mesh >= 0 && binding.mesh < static_cast<int>(meshes.size());
    const std::string who = (known ? display_name(meshes[binding.mesh], binding.mesh) : "mesh " + std::to_string(binding.mesh)) +
                            ", " + border_name(binding.border);
    if (binding.mesh < 0 || binding.mesh >= static_cast<int>(meshes.size()) || binding.border < 0 ||
        binding.border >= static_cast<int>(common_loops.size()))
      return make_error(ErrorCode::InvalidArgument, who + ": no such mesh or border").about_mesh(binding.mesh);
    const int K = static_cast<int>(common_loops[binding.border].rows());
    // Only this mesh's loop on this border is wrong: said so, so that the build can leave the
    // mesh out of just that border's slots.
    const std::string border_named =
        binding.border < static_cast<int>(border_names.size()) ? border_names[static_cast<size_t>(binding.border)] : std::string();
    auto fail = [&](const std::string& what) {
      return make_error(ErrorCode::InvalidArgument, who + ": " + what).about_mesh(binding.mesh).about_border(border_named);
    };
    if (bound[binding.mesh][binding.border]) return fail("the mesh has a second loop on this border");
    bound[binding.mesh][binding.border] = 1;
    if (binding.segment.size() != binding.vertices.size() || binding.alpha.size() != binding.vertices.size())
      return fail("one segment and one alpha per loop vertex are needed");
    for (size_t i = 0; i < binding.vertices.size(); ++i) {
      const int v = binding.vertices[i];
      if (v < 0 || v >= static_cast<int>(used[binding.mesh].size()))
        return fail("loop vertex " + std::to_string(v) + " is not in the mesh");
      if (used[binding.mesh][v]) return fail("vertex " + std::to_string(v) + " is on two loops (two borders meet at it)");
      used[binding.mesh][v] = 1;
      if (binding.segment[i] < 0 || binding.segment[i] >= K || !(binding.alpha[i] >= 0 && binding.alpha[i] <= 1))
        return fail("loop vertex " + std::to_string(v) + " needs segment in [0, K) and alpha in [0, 1]");
    }
  }
  return {};
}

}  // namespace joint_detail

// meshes: rest shapes; common_loops: per border the K_b by 3 initial common loop (§5.1) in the
// border's local frame; bindings: one per (mesh, border) the mesh has, with its initial (R, s).
inline Expected<JointRefinementResult> joint_refinement(const std::vector<JointMesh>& meshes,
                                                        const std::vector<Eigen::MatrixXd>& common_loops,
                                                        const std::vector<LoopBinding>& bindings,
                                                        const JointRefinementOptions& options = {},
                                                        const Progress& progress = {}) {
  ICOMP_TRY(joint_detail::validate(meshes, common_loops, bindings, options.border_names));
  const int num_meshes = static_cast<int>(meshes.size());
  const int num_borders = static_cast<int>(common_loops.size());
  const int num_bindings = static_cast<int>(bindings.size());

  std::vector<int> offset(num_borders + 1, 0);  // border b's v_k is stacked unknown offset[b] + k
  for (int b = 0; b < num_borders; ++b) offset[b + 1] = offset[b] + static_cast<int>(common_loops[b].rows());
  std::vector<Eigen::MatrixXd> loops = common_loops;
  std::vector<RigidMotion> motion(num_bindings);
  for (int q = 0; q < num_bindings; ++q) motion[q] = bindings[q].motion;
  // Per mesh: which binding (and position in it) owns each loop vertex, -1 for interior vertices.
  std::vector<std::vector<int>> owner(num_meshes), owner_position(num_meshes);
  std::vector<std::vector<int>> mesh_bindings(num_meshes);
  for (int m = 0; m < num_meshes; ++m) {
    owner[m].assign(meshes[m].V.rows(), -1);
    owner_position[m].assign(meshes[m].V.rows(), -1);
  }
  for (int q = 0; q < num_bindings; ++q) {
    mesh_bindings[bindings[q].mesh].push_back(q);
    for (size_t i = 0; i < bindings[q].vertices.size(); ++i) {
      owner[bindings[q].mesh][bindings[q].vertices[i]] = q;
      owner_position[bindings[q].mesh][bindings[q].vertices[i]] = static_cast<int>(i);
    }
  }
  auto local_point = [&](int q, int i) -> Eigen::Vector3d {
    const LoopBinding& binding = bindings[q];
    const Eigen::MatrixXd& loop = loops[binding.border];
    const int k = binding.segment[i], k1 = (k + 1) % static_cast<int>(loop.rows());
    return (binding.alpha[i] * loop.row(k) + (1 - binding.alpha[i]) * loop.row(k1)).transpose();
  };

  auto mesh_name = [&](int m) { return display_name(meshes[m], m); };
  std::vector<std::optional<Expected<ArapSolver>>> factored(num_meshes);
  parallel_for(num_meshes, options.threads, [&](int m) {
    ArapConstraints constraints;
    for (int q : mesh_bindings[m]) constraints.hard.insert(constraints.hard.end(), bindings[q].vertices.begin(), bindings[q].vertices.end());
    factored[m].emplace(ArapSolver::precompute(meshes[m].V, meshes[m].F, constraints, meshes[m].vertex_weights, options.arap));
    if (*factored[m] && meshes[m].pose_weights.size())
      if (Status set = (*factored[m])->set_pose_weights(meshes[m].pose_weights); !set) factored[m].emplace(set.error());
  });
  std::vector<ArapSolver> solvers;
  std::vector<Eigen::MatrixXd> U(num_meshes);
  std::vector<std::vector<Eigen::Matrix3d>> rotations(num_meshes);
  std::vector<double> mesh_energy(num_meshes, 0.0);
  for (int m = 0; m < num_meshes; ++m) {
    if (!*factored[m]) return factored[m]->error().with_context(mesh_name(m));
    solvers.push_back(std::move(**factored[m]));
    U[m] = meshes[m].V;
  }
  auto place_loop = [&](int q) {
    for (size_t i = 0; i < bindings[q].vertices.size(); ++i)
      U[bindings[q].mesh].row(bindings[q].vertices[i]) = motion[q].apply(local_point(q, static_cast<int>(i))).transpose();
  };

  // (a) every mesh's ARAP with its loop vertices as hard constraints; returns Σ_m w_m E_def^m.
  auto deform_meshes = [&](const ArapStopping& stopping) -> Expected<double> {
    std::vector<Status> status(num_meshes);
    parallel_for(num_meshes, options.threads, [&](int m) {
      for (int q : mesh_bindings[m]) place_loop(q);
      const std::vector<int>& hard = solvers[m].constraints().hard;
      Eigen::MatrixXd hard_positions(static_cast<Eigen::Index>(hard.size()), 3);
      for (size_t c = 0; c < hard.size(); ++c) hard_positions.row(static_cast<Eigen::Index>(c)) = U[m].row(hard[c]);
      auto result = solvers[m].solve(hard_positions, U[m], Eigen::MatrixXd(), stopping, {}, rotations[m]);
      if (!result) {
        status[m] = result.error().with_context(mesh_name(m));
        return;
      }
      U[m] = std::move(result->V);
      rotations[m] = std::move(result->rotations);
      mesh_energy[m] = result->energy;
    });
    double total = 0;  // summed in mesh order: the same with any thread count
    for (int m = 0; m < num_meshes; ++m) {
      ICOMP_TRY(status[m]);
      total += meshes[m].weight * mesh_energy[m];
    }
    return total;
  };

  // Calls f(u, j, kappa, r) once per edge (u, j) touching a loop vertex u of binding q: the two
  // directed ARAP terms of the edge sum to kappa ‖x_u − x_j − r‖² + const for fixed cell rotations
  // (kappa includes 1/N but not w_m, which does not change the per-binding minimizer).
  auto for_loop_edges = [&](int q, auto&& f) {
    const int m = bindings[q].mesh;
    const ArapSolver& solver = solvers[m];
    const auto& start = solver.spoke_start();
    const auto& neighbor = solver.spoke_neighbor();
    const auto& weight = solver.spoke_weight();
    const Eigen::VectorXd& W = solver.vertex_weights();
    const double scale = 1.0 / solver.normalization();
    for (int u : bindings[q].vertices)
      for (int k = start[u]; k < start[u + 1]; ++k) {
        const int j = neighbor[k];
        if (owner[m][j] == q && j < u) continue;  // an edge along the loop, seen from j
        const double c_uj = W(u) * weight[k], c_ju = W(j) * weight[k];
        const Eigen::Vector3d e = solver.rest_edge(k);
        const Eigen::Vector3d r = (c_uj * (rotations[m][u] * e) + c_ju * (rotations[m][j] * e)) / (c_uj + c_ju);
        f(u, j, scale * (c_uj + c_ju), r);
      }
  };

  // Per mesh, the Schur complement S = A_ll − A_lf A_ff⁻¹ A_fl of its global ARAP matrix onto the
  // loop vertices (rows in the solver's hard order): the stiffness a loop feels when the interior
  // follows it optimally. It depends only on the constrained set, so it is computed once.
  std::vector<Eigen::MatrixXd> schur(num_meshes);
  std::vector<std::vector<int>> loop_row(num_meshes);
  parallel_for(num_meshes, options.threads, [&](int m) {
    const ArapSolver& solver = solvers[m];
    const std::vector<int>& hard = solver.constraints().hard;
    const int h = static_cast<int>(hard.size());
    const auto& start = solver.spoke_start();
    const auto& neighbor = solver.spoke_neighbor();
    loop_row[m].assign(meshes[m].V.rows(), -1);
    for (int c = 0; c < h; ++c) loop_row[m][hard[c]] = c;
    Eigen::MatrixXd& S = schur[m];
    S = Eigen::MatrixXd::Zero(h, h);
    for (int c = 0; c < h; ++c)
      for (int k = start[hard[c]]; k < start[hard[c] + 1]; ++k) {
        S(c, c) += solver.spoke_stiffness(hard[c], k);
        if (loop_row[m][neighbor[k]] >= 0) S(c, loop_row[m][neighbor[k]]) -= solver.spoke_stiffness(hard[c], k);
      }
    const int batch = 32;  // columns of A_fl solved at once: bounded memory on large meshes
    for (int c0 = 0; c0 < h; c0 += batch) {
      const int cols = std::min(batch, h - c0);
      Eigen::MatrixXd B = Eigen::MatrixXd::Zero(solver.num_free(), cols);
      for (int c = c0; c < c0 + cols; ++c)
        for (int k = start[hard[c]]; k < start[hard[c] + 1]; ++k)
          if (solver.free_row(neighbor[k]) >= 0) B(solver.free_row(neighbor[k]), c - c0) -= solver.spoke_stiffness(hard[c], k);
      const Eigen::MatrixXd Y = solver.solve_free(B);
      for (int r = 0; r < h; ++r)
        for (int k = start[hard[r]]; k < start[hard[r] + 1]; ++k)
          if (solver.free_row(neighbor[k]) >= 0)
            S.block(r, c0, 1, cols) += solver.spoke_stiffness(hard[r], k) * Y.row(solver.free_row(neighbor[k]));
    }
  });

  // (b) with the cell rotations and the loop rotations R fixed, the energy is quadratic jointly in
  // all common loop vertices, all translations s and all interiors. Eliminating the interiors
  // (x_f = A_ff⁻¹(b_f − A_fl x_l)) leaves Σ_m κ_m (x_lᵀ S_m x_l − 2 b̃_mᵀ x_l), b̃ = b_l − A_lf A_ff⁻¹ b_f,
  // with x_u = R (α v_k + (1 − α) v_{k+1}) + s. A tiny proximal term μ‖· − current‖² on every
  // unknown fixes the translation gauge (V_c + t, s − R t) and a mesh's own translation.
  //
  // The translations enter unrotated, so per mesh they are eliminated in closed form, once: with
  // 1_B (h by n_m) marking which binding each loop row belongs to, G = S 1_B and A = κ 1_Bᵀ S 1_B + μ I
  // (one scalar matrix for all three coordinates), the optimal translations are
  // Σ = A⁻¹(κ 1_Bᵀ b̃ + μ s_current − κ Gᵀ Y) for the rotated loop points Y = R C v, and what is left for
  // the common loops is the quadratic form of S̃ = κ S − κ² G A⁻¹ Gᵀ with b̂ = κ b̃ − κ G A⁻¹ r,
  // r = κ 1_Bᵀ b̃ + μ s_current. The same minimizer as the joint solve over (V_c, s); the dense
  // factorization, cubic in its size, only spans the common loop vertices.
  const int num_common = offset[num_borders];
  const int dimension = 3 * num_common;
  // Per mesh, the run of hard rows (c) each of its bindings' loop vertices takes: the hard
  // constraints were listed binding by binding (the factorization above).
  std::vector<std::vector<int>> first(num_meshes);
  for (int m = 0; m < num_meshes; ++m) {
    first[m].assign(mesh_bindings[m].size() + 1, 0);
    for (size_t i = 0; i < mesh_bindings[m].size(); ++i)
      first[m][i + 1] = first[m][i] + static_cast<int>(bindings[mesh_bindings[m][i]].vertices.size());
  }
  auto kappa_of = [&](int m) { return meshes[m].weight / solvers[m].normalization(); };
  auto contributes = [&](int m) { return meshes[m].weight != 0 && !solvers[m].constraints().hard.empty(); };
  // μ is 1e-9 of the largest diagonal entry of the joint (V_c, s) matrix; with one binding per
  // (mesh, border) that diagonal does not depend on the rotations (RᵀR = I), so it is found once.
  double mu = 0;
  {
    Eigen::VectorXd diagonal = Eigen::VectorXd::Zero(num_common);
    double largest = 0;
    for (int m = 0; m < num_meshes; ++m) {
      if (!contributes(m)) continue;
      const double kappa = kappa_of(m);
      for (size_t i = 0; i < mesh_bindings[m].size(); ++i) {
        const LoopBinding& binding = bindings[mesh_bindings[m][i]];
        const int K = static_cast<int>(loops[binding.border].rows());
        double translation = 0;
        for (int c = first[m][i]; c < first[m][i + 1]; ++c)
          for (int c2 = first[m][i]; c2 < first[m][i + 1]; ++c2) {
            const double entry = kappa * schur[m](c, c2);
            translation += entry;
            const int p = c - first[m][i], p2 = c2 - first[m][i];
            const int k[2] = {binding.segment[p], (binding.segment[p] + 1) % K};
            const int k2[2] = {binding.segment[p2], (binding.segment[p2] + 1) % K};
            const double a[2] = {binding.alpha[p], 1 - binding.alpha[p]};
            const double a2[2] = {binding.alpha[p2], 1 - binding.alpha[p2]};
            for (int x = 0; x < 2; ++x)
              for (int y = 0; y < 2; ++y)
                if (k[x] == k2[y]) diagonal(offset[binding.border] + k[x]) += a[x] * a2[y] * entry;
          }
        largest = std::max(largest, std::abs(translation));
      }
    }
    if (num_common > 0) largest = std::max(largest, diagonal.cwiseAbs().maxCoeff());
    mu = 1e-9 * std::max(largest, std::numeric_limits<double>::min());
  }
  std::vector<Eigen::MatrixXd> reduced(num_meshes), spread(num_meshes);  // S̃ (h by h), G (h by n_m)
  std::vector<Eigen::LLT<Eigen::MatrixXd>> translation_llt(num_meshes);   // of A (n_m by n_m)
  parallel_for(num_meshes, options.threads, [&](int m) {
    if (!contributes(m)) return;
    const double kappa = kappa_of(m);
    const int n = static_cast<int>(mesh_bindings[m].size()), h = static_cast<int>(schur[m].rows());
    Eigen::MatrixXd& G = spread[m];
    G = Eigen::MatrixXd::Zero(h, n);
    for (int i = 0; i < n; ++i)
      for (int c2 = first[m][i]; c2 < first[m][i + 1]; ++c2) G.col(i) += schur[m].col(c2);
    Eigen::MatrixXd A = Eigen::MatrixXd::Identity(n, n) * mu;
    for (int i = 0; i < n; ++i)
      for (int c = first[m][i]; c < first[m][i + 1]; ++c) A.row(i) += kappa * G.row(c);
    translation_llt[m].compute(A);
    reduced[m] = kappa * schur[m] - kappa * kappa * G * translation_llt[m].solve(G.transpose());
    schur[m] = Eigen::MatrixXd();  // S̃ replaces it from here on
  });
  for (int m = 0; m < num_meshes; ++m)
    if (contributes(m) && translation_llt[m].info() != Eigen::Success)
      return make_error(ErrorCode::Numerical, mesh_name(m) + ": joint refinement: the translation elimination failed");
  // Per mesh: 1_Bᵀ X, summing each binding's run of rows.
  auto sum_runs = [&](int m, const Eigen::MatrixXd& X) {
    Eigen::MatrixXd out = Eigen::MatrixXd::Zero(static_cast<Eigen::Index>(mesh_bindings[m].size()), X.cols());
    for (size_t i = 0; i < mesh_bindings[m].size(); ++i)
      for (int c = first[m][i]; c < first[m][i + 1]; ++c) out.row(static_cast<Eigen::Index>(i)) += X.row(c);
    return out;
  };
  // Kept across iterations: a fresh dense H (and its factor) each time costs page faults.
  Eigen::MatrixXd H(dimension, dimension);
  Eigen::VectorXd g(dimension);
  Eigen::LLT<Eigen::MatrixXd> llt(dimension);
  auto solve_common_loops = [&]() -> Status {
    H.setZero();
    g.setZero();
    std::vector<Eigen::MatrixXd> b_free(num_meshes), b_hat(num_meshes), r(num_meshes);
    // Per mesh (independent, the costly part): b_i = Σ_j w_ij (W_i R_i + W_j R_j)(p_i − p_j), the
    // ARAP right-hand side of every vertex, then b̃ on its loop vertices and from it b̂ and r.
    parallel_for(num_meshes, options.threads, [&](int m) {
      const ArapSolver& solver = solvers[m];
      const auto& start = solver.spoke_start();
      const auto& neighbor = solver.spoke_neighbor();
      const auto& weight = solver.spoke_weight();
      const Eigen::VectorXd& W = solver.vertex_weights();
      const std::vector<int>& hard = solver.constraints().hard;
      const int n = static_cast<int>(meshes[m].V.rows()), h = static_cast<int>(hard.size());
      Eigen::MatrixXd b = Eigen::MatrixXd::Zero(n, 3);
      for (int i = 0; i < n; ++i)
        for (int k = start[i]; k < start[i + 1]; ++k) {
          const Eigen::Vector3d e = solver.rest_edge(k);
          b.row(i) += (weight[k] * (W(i) * (rotations[m][i] * e) + W(neighbor[k]) * (rotations[m][neighbor[k]] * e))).transpose();
        }
      b_free[m].resize(solver.num_free(), 3);
      for (int i = 0; i < n; ++i)
        if (solver.free_row(i) >= 0) b_free[m].row(solver.free_row(i)) = b.row(i);
      if (!contributes(m)) return;
      const Eigen::MatrixXd y = solver.solve_free(b_free[m]);
      Eigen::MatrixXd b_tilde(h, 3);
      for (int c = 0; c < h; ++c) {
        b_tilde.row(c) = b.row(hard[c]);
        for (int k = start[hard[c]]; k < start[hard[c] + 1]; ++k)
          if (solver.free_row(neighbor[k]) >= 0) b_tilde.row(c) += solver.spoke_stiffness(hard[c], k) * y.row(solver.free_row(neighbor[k]));
      }
      const double kappa = kappa_of(m);
      r[m] = kappa * sum_runs(m, b_tilde);
      for (size_t i = 0; i < mesh_bindings[m].size(); ++i)
        r[m].row(static_cast<Eigen::Index>(i)) += mu * motion[mesh_bindings[m][i]].s.transpose();
      b_hat[m] = kappa * b_tilde - kappa * spread[m] * translation_llt[m].solve(r[m]);
    });
    // Loop vertex c of binding q is R_q (C_q z_q) (+ s_q, eliminated), where C_q (h_q by K_b) holds
    // α and 1 − α on the columns of its two common loop vertices. The quadratic part then splits
    // into blocks per pair of bindings (q, q') of one mesh: the scalar matrix P = C_qᵀ S̃_qq' C_q'
    // times R_qᵀ R_q', so the cost is quadratic in loop vertices with scalars, not with 3 by 3
    // matrix products.
    for (int m = 0; m < num_meshes; ++m) {
      if (!contributes(m)) continue;
      const std::vector<int>& run = first[m];
      for (size_t i = 0; i < mesh_bindings[m].size(); ++i) {
        const int q = mesh_bindings[m][i];
        const int K = static_cast<int>(loops[bindings[q].border].rows());
        for (int c = run[i]; c < run[i + 1]; ++c) {
          const int position = c - run[i];
          const Eigen::Vector3d rotated = motion[q].R.transpose() * b_hat[m].row(c).transpose();
          const int k = bindings[q].segment[position];
          g.segment<3>(3 * (offset[bindings[q].border] + k)) += bindings[q].alpha[position] * rotated;
          g.segment<3>(3 * (offset[bindings[q].border] + (k + 1) % K)) += (1 - bindings[q].alpha[position]) * rotated;
        }
      }
      for (size_t i = 0; i < mesh_bindings[m].size(); ++i) {
        const int q = mesh_bindings[m][i];
        const LoopBinding& bq = bindings[q];
        const int K = static_cast<int>(loops[bq.border].rows());
        for (size_t i2 = 0; i2 < mesh_bindings[m].size(); ++i2) {
          const int q2 = mesh_bindings[m][i2];
          const LoopBinding& bq2 = bindings[q2];
          const int K2 = static_cast<int>(loops[bq2.border].rows());
          // T = S̃_qq' C_q', then P = C_qᵀ T.
          Eigen::MatrixXd T = Eigen::MatrixXd::Zero(run[i + 1] - run[i], K2);
          for (int c2 = run[i2]; c2 < run[i2 + 1]; ++c2) {
            const int position = c2 - run[i2];
            const int k = bq2.segment[position], k1 = (k + 1) % K2;
            const double alpha = bq2.alpha[position];
            for (int c = run[i]; c < run[i + 1]; ++c) {
              const double entry = reduced[m](c, c2);
              T(c - run[i], k) += alpha * entry;
              T(c - run[i], k1) += (1 - alpha) * entry;
            }
          }
          Eigen::MatrixXd P = Eigen::MatrixXd::Zero(K, K2);
          for (int c = run[i]; c < run[i + 1]; ++c) {
            const int position = c - run[i];
            const int k = bq.segment[position], k1 = (k + 1) % K;
            P.row(k) += bq.alpha[position] * T.row(c - run[i]);
            P.row(k1) += (1 - bq.alpha[position]) * T.row(c - run[i]);
          }
          const Eigen::Matrix3d RR = motion[q].R.transpose() * motion[q2].R;
          for (int j = 0; j < K; ++j)
            for (int j2 = 0; j2 < K2; ++j2)
              if (P(j, j2) != 0)
                H.block<3, 3>(3 * (offset[bq.border] + j), 3 * (offset[bq2.border] + j2)) += P(j, j2) * RR;
        }
      }
    }
    Eigen::VectorXd current(dimension);
    for (int b = 0; b < num_borders; ++b)
      for (Eigen::Index k = 0; k < loops[b].rows(); ++k) current.segment<3>(3 * (offset[b] + k)) = loops[b].row(k).transpose();
    H.diagonal().array() += mu;
    g += mu * current;
    // H is positive definite with the proximal term; the blocked Cholesky is several times faster
    // than the pivoting LDLT, which stays as the fallback for a numerically indefinite H.
    llt.compute(H);
    Eigen::VectorXd z;
    if (llt.info() == Eigen::Success) z = llt.solve(g);
    if (llt.info() != Eigen::Success || !z.allFinite()) {
      const Eigen::LDLT<Eigen::MatrixXd> ldlt(H);
      z = ldlt.solve(g);
      if (ldlt.info() != Eigen::Success) z.setConstant(std::numeric_limits<double>::quiet_NaN());
    }
    if (!z.allFinite())
      return make_error(ErrorCode::Numerical, "joint refinement: the common loop least-squares solve failed");
    for (int b = 0; b < num_borders; ++b)
      for (Eigen::Index k = 0; k < loops[b].rows(); ++k) loops[b].row(k) = z.segment<3>(3 * (offset[b] + k)).transpose();
    // The translations for the new loops: Σ = A⁻¹(r − κ Gᵀ Y).
    for (int m = 0; m < num_meshes; ++m) {
      if (!contributes(m)) continue;
      Eigen::MatrixXd Y(reduced[m].rows(), 3);
      for (size_t i = 0; i < mesh_bindings[m].size(); ++i) {
        const int q = mesh_bindings[m][i];
        for (int c = first[m][i]; c < first[m][i + 1]; ++c) Y.row(c) = (motion[q].R * local_point(q, c - first[m][i])).transpose();
      }
      const Eigen::MatrixXd translations = translation_llt[m].solve(r[m] - kappa_of(m) * spread[m].transpose() * Y);
      if (!translations.allFinite())
        return make_error(ErrorCode::Numerical, mesh_name(m) + ": joint refinement: the loop translation solve failed");
      for (size_t i = 0; i < mesh_bindings[m].size(); ++i)
        motion[mesh_bindings[m][i]].s = translations.row(static_cast<Eigen::Index>(i)).transpose();
    }
    for (int q = 0; q < num_bindings; ++q) place_loop(q);
    // The interiors' optimum for the new loops: the ARAP global step.
    std::vector<char> finite(num_meshes, 1);
    parallel_for(num_meshes, options.threads, [&](int m) {
      const ArapSolver& solver = solvers[m];
      const auto& start = solver.spoke_start();
      const auto& neighbor = solver.spoke_neighbor();
      Eigen::MatrixXd rhs = b_free[m];
      for (int i = 0; i < static_cast<int>(meshes[m].V.rows()); ++i) {
        const int row = solver.free_row(i);
        if (row < 0) continue;
        for (int k = start[i]; k < start[i + 1]; ++k)
          if (loop_row[m][neighbor[k]] >= 0) rhs.row(row) += solver.spoke_stiffness(i, k) * U[m].row(neighbor[k]);
      }
      const Eigen::MatrixXd x = solver.solve_free(rhs);
      finite[m] = x.allFinite();
      for (int i = 0; i < static_cast<int>(meshes[m].V.rows()); ++i)
        if (solver.free_row(i) >= 0) U[m].row(i) = x.row(solver.free_row(i));
    });
    for (int m = 0; m < num_meshes; ++m)
      if (!finite[m]) return make_error(ErrorCode::Numerical, mesh_name(m) + ": joint refinement: the interior solve failed");
    return {};
  };

  // (b2) per (mesh, border) the exact minimizer over (R, s) for fixed V_c, interiors and cell
  // rotations: Σ κ ‖R p + σ s − y‖² with σ = 1 for edges to the outside of the loop (p = the loop
  // point, y = x_j + r) and σ = 0 for edges along the loop (p = difference of loop points, y = r).
  auto fit_loop_motions = [&]() {
    for (int q = 0; q < num_bindings; ++q) {
      const int m = bindings[q].mesh;
      struct Term { Eigen::Vector3d p, y; double kappa; bool translated; };
      std::vector<Term> terms;
      for_loop_edges(q, [&](int u, int j, double kappa, const Eigen::Vector3d& r) {
        const Eigen::Vector3d pu = local_point(q, owner_position[m][u]);
        if (owner[m][j] == q) terms.push_back({pu - local_point(q, owner_position[m][j]), r, kappa, false});
        else terms.push_back({pu, U[m].row(j).transpose() + r, kappa, true});
      });
      double total = 0;
      Eigen::Vector3d p_mean = Eigen::Vector3d::Zero(), y_mean = Eigen::Vector3d::Zero();
      for (const Term& t : terms)
        if (t.translated) {
          total += t.kappa;
          p_mean += t.kappa * t.p;
          y_mean += t.kappa * t.y;
        }
      if (!(total > 0)) continue;
      p_mean /= total;
      y_mean /= total;
      Eigen::Matrix3d M = Eigen::Matrix3d::Zero();
      for (const Term& t : terms)
        M += t.translated ? Eigen::Matrix3d(t.kappa * (t.y - y_mean) * (t.p - p_mean).transpose())
                          : Eigen::Matrix3d(t.kappa * t.y * t.p.transpose());
      motion[q].R = closest_rotation_svd(M);
      motion[q].s = y_mean - motion[q].R * p_mean;
      place_loop(q);
    }
  };

  // Gauge: V_c → Q V_c + t with R → R Qᵀ, s → s − R Qᵀ t leaves every loop vertex in place; choose
  // (Q, t) so each common loop keeps the pose (centroid and orientation) of its initial version.
  auto fix_gauge = [&]() {
    for (int b = 0; b < num_borders; ++b) {
      const RigidMotion back = fit_rigid_motion(loops[b], common_loops[b]);
      loops[b] = ((loops[b] * back.R.transpose()).rowwise() + back.s.transpose()).eval();
      for (int q = 0; q < num_bindings; ++q)
        if (bindings[q].border == b) {
          motion[q].R = motion[q].R * back.R.transpose();
          motion[q].s -= motion[q].R * back.s;
        }
    }
  };

  // Nothing here pins where a mesh sits: moving a mesh together with its loop placements rigidly
  // changes no energy, so each mesh drifts along those six directions by whatever the iterations
  // leave there, and that drift is where rounding differences grew (a 1e-14 change of the input moved
  // deformed vertices by 5e-6 of the diagonal, all of it rigid). Every step (a) is followed by
  // fitting each mesh rigidly back onto its rest pose, its loop motions and cell rotations with it.
  // The pose term pins the rotations, and turning them back would change it: then only the
  // translation (the centroid) is put back.
  auto remove_rigid_drift = [&]() {
    for (int m = 0; m < num_meshes; ++m) {
      RigidMotion back;
      if (solvers[m].has_pose()) back.s = (meshes[m].V.colwise().mean() - U[m].colwise().mean()).transpose();
      else back = fit_rigid_motion(U[m], meshes[m].V);
      U[m] = ((U[m] * back.R.transpose()).rowwise() + back.s.transpose()).eval();
      for (int q : mesh_bindings[m]) {
        motion[q].R = back.R * motion[q].R;
        motion[q].s = back.R * motion[q].s + back.s;
      }
      for (Eigen::Matrix3d& r : rotations[m]) r = back.R * r;
    }
  };

  // Anderson acceleration of the outer fixed-point map x → G(x) (one (b)+(a) alternation), on the
  // state x = (every mesh's positions, the common loops, the loop motions), as in AA-ARAP (Peng et
  // al. 2018): the next state is the combination of recent G(x) whose residuals G(x) − x cancel
  // best. It is kept only when its energy is below that of the plain step G(x_k), so the energy
  // still never rises; otherwise the plain step is taken and the history restarts.
  const ArapStopping evaluate_only{0, 0.0, options.arap.stopping.absolute_energy_tolerance};
  double rotation_scale = 0;  // R's entries are weighed like positions a loop's size away
  for (const JointMesh& mesh : meshes) rotation_scale += bounding_box_diagonal(mesh.V) / num_meshes;
  auto pack = [&]() {
    Eigen::Index size = 12 * static_cast<Eigen::Index>(num_bindings) + 3 * num_common;
    for (const Eigen::MatrixXd& u : U) size += u.size();
    Eigen::VectorXd x(size);
    Eigen::Index at = 0;
    for (const Eigen::MatrixXd& u : U) { x.segment(at, u.size()) = u.reshaped(); at += u.size(); }
    for (const Eigen::MatrixXd& loop : loops) { x.segment(at, loop.size()) = loop.reshaped(); at += loop.size(); }
    for (const RigidMotion& mq : motion) {
      x.segment<9>(at) = rotation_scale * mq.R.reshaped();
      x.segment<3>(at + 9) = mq.s;
      at += 12;
    }
    return x;
  };
  auto unpack = [&](const Eigen::VectorXd& x) {
    Eigen::Index at = 0;
    for (Eigen::MatrixXd& u : U) { u.reshaped() = x.segment(at, u.size()); at += u.size(); }
    for (Eigen::MatrixXd& loop : loops) { loop.reshaped() = x.segment(at, loop.size()); at += loop.size(); }
    for (RigidMotion& mq : motion) {
      mq.R = closest_rotation_svd(Eigen::Matrix3d(x.segment<9>(at).reshaped(3, 3) / rotation_scale));
      mq.s = x.segment<3>(at + 9);
      at += 12;
    }
  };
  AndersonMixer anderson(options.anderson_window);

  JointRefinementResult result;
  ICOMP_TRY_ASSIGN(double energy, deform_meshes(options.arap.stopping));
  remove_rigid_drift();
  result.energy_history.push_back(energy);
  while (result.iterations < options.max_iterations) {
    ICOMP_TRY(progress.report("joint refinement", static_cast<double>(result.iterations) / options.max_iterations));
    const bool accelerate = options.anderson_window > 0 && options.refine_common_loops;
    Eigen::VectorXd x;
    if (accelerate) x = pack();
    if (options.refine_common_loops) {
      ICOMP_TRY(solve_common_loops());
      fit_loop_motions();
      fix_gauge();
    }
    const double previous = energy;
    ICOMP_TRY_ASSIGN(energy, deform_meshes(options.arap.stopping));
    remove_rigid_drift();
    ++result.iterations;
    if (previous - energy <= options.relative_energy_tolerance * previous) {
      result.energy_history.push_back(energy);
      result.converged = true;
      break;
    }
    if (accelerate) {
      const Eigen::VectorXd g = pack();
      const std::optional<Eigen::VectorXd> mixed = anderson.mix(x, g);
      if (mixed) {
        const std::vector<Eigen::MatrixXd> plain_U = U, plain_loops = loops;
        const std::vector<RigidMotion> plain_motion = motion;
        const std::vector<std::vector<Eigen::Matrix3d>> plain_rotations = rotations;
        const std::vector<double> plain_energy = mesh_energy;
        unpack(*mixed);
        ICOMP_TRY_ASSIGN(const double mixed_energy, deform_meshes(evaluate_only));
        if (mixed_energy < energy) {
          energy = mixed_energy;
        } else {
          U = plain_U;
          loops = plain_loops;
          motion = plain_motion;
          rotations = plain_rotations;
          mesh_energy = plain_energy;
          anderson.restart();
        }
      }
    }
    result.energy_history.push_back(energy);
  }

  result.energy = energy;
  result.mesh_energy = mesh_energy;
  for (int m = 0; m < num_meshes; ++m) {
    if (solvers[m].has_pose()) result.mesh_energy[m] = solvers[m].deformation_energy(U[m]);
    result.deformation_energy += meshes[m].weight * result.mesh_energy[m];
  }
  result.common_loops = loops;
  result.motions = motion;
  result.max_loop_mismatch.assign(num_borders, 0.0);
  for (int m = 0; m < num_meshes; ++m) {
    const double diagonal = bounding_box_diagonal(meshes[m].V);
    const Eigen::VectorXd displacement = (U[m] - meshes[m].V).rowwise().norm() / diagonal;
    result.max_displacement.push_back(displacement.maxCoeff());
    result.mean_displacement.push_back(displacement.mean());
  }
  for (int q = 0; q < num_bindings; ++q) {
    const int m = bindings[q].mesh, b = bindings[q].border;
    result.max_loop_mismatch[b] = std::max(result.max_loop_mismatch[b],
                                           loop_mismatch(bindings[q], loops[b], U[m], bounding_box_diagonal(meshes[m].V)));
  }
  result.V = std::move(U);
  return result;
}

}  // namespace icomp
