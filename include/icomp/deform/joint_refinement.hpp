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
  // §7.2 cyclic connectivity: per cycle of the slot graph, the borders along it (indices into the
  // common loops). Cycles sharing a border are closed together (cycle_groups): in every mesh the
  // group's loops move as one rigid body, so the relative transforms between them are common to all
  // meshes and any pick closes the cycle.
  std::vector<std::vector<int>> cycles;
};

// One group of cycles closed (§7.2): the borders whose loops share one motion in every mesh.
struct CycleClosure {
  std::vector<int> borders;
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
  std::vector<CycleClosure> cycles;           // per group of cycles closed, in the order closed
  int iterations = 0;
  bool converged = false;
};

// The groups of borders that must move rigidly together: the union of the cycles' borders, cycles
// that share a border joined (a union-find over borders). Each group sorted, groups by first border.
inline std::vector<std::vector<int>> cycle_groups(const std::vector<std::vector<int>>& cycles, int num_borders) {
  std::vector<int> parent(num_borders);
  for (int b = 0; b < num_borders; ++b) parent[b] = b;
  auto root = [&](int b) {
    while (parent[b] != b) b = parent[b] = parent[parent[b]];
    return b;
  };
  std::vector<char> on_cycle(num_borders, 0);
  for (const std::vector<int>& cycle : cycles)
    for (int b : cycle)
      if (b >= 0 && b < num_borders) {
        on_cycle[b] = 1;
        const int a = root(cycle.front()), c = root(b);
        if (a != c) parent[std::max(a, c)] = std::min(a, c);
      }
  std::vector<std::vector<int>> groups;
  std::vector<int> group_of(num_borders, -1);
  for (int b = 0; b < num_borders; ++b) {
    if (!on_cycle[b]) continue;
    const int r = root(b);
    if (group_of[r] < 0) {
      group_of[r] = static_cast<int>(groups.size());
      groups.emplace_back();
    }
    groups[group_of[r]].push_back(b);
  }
  return groups;
}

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

// The joint refinement as a solver object, as ArapSolver is: precompute() validates the input and
// does the once-only work (each mesh's ARAP factorization, its Schur complement onto the loop
// vertices, the closed-form elimination of the loop translations). The iterate (positions, common
// loops, loop motions, cell rotations) is its state, each step of the alternation is one method,
// and solve() runs them from the current state. joint_refinement below is precompute + solve.
class JointRefinementSolver {
 public:
  // meshes: rest shapes; common_loops: per border the K_b by 3 initial common loop (§5.1) in the
  // border's local frame; bindings: one per (mesh, border) the mesh has, with its initial (R, s).
  static Expected<JointRefinementSolver> precompute(const std::vector<JointMesh>& meshes,
                                                    const std::vector<Eigen::MatrixXd>& common_loops,
                                                    const std::vector<LoopBinding>& bindings,
                                                    const JointRefinementOptions& options = {}) {
    ICOMP_TRY(joint_detail::validate(meshes, common_loops, bindings, options.border_names));
    for (const std::vector<int>& cycle : options.cycles)
      for (int b : cycle)
        if (b < 0 || b >= static_cast<int>(common_loops.size()))
          return make_error(ErrorCode::InvalidArgument, "joint refinement: a cycle names border " + std::to_string(b) + " of " +
                                                            std::to_string(common_loops.size()));
    JointRefinementSolver solver(meshes, common_loops, bindings, options);
    ICOMP_TRY(solver.factor_meshes());
    std::vector<Eigen::MatrixXd> schur = solver.loop_schur_complements();
    // Closing a cycle changes which loops share a translation, so the elimination is redone then.
    if (!options.cycles.empty()) solver.schur_ = schur;
    ICOMP_TRY(solver.eliminate_translations(std::move(schur)));
    return solver;
  }

  // §5.2 with §7.2: every group of cycles (cycle_groups of options.cycles) closed (close_cycle),
  // then the alternation from there (solve). Closing first, from the §5.1 loops, is the paper's
  // order; it also ended lower and sooner than closing after a tree-shaped solve (Chair, both
  // stopped at 100 outer steps: ARAP energy 0.02325 against 0.02364, in half the time). Starting
  // from a generalized-Procrustes layout of the loops instead of one mesh's did not help (0.02411).
  Expected<JointRefinementResult> refine(const Progress& progress = {}) {
    std::vector<CycleClosure> closed;
    if (options_.refine_common_loops)
      for (const std::vector<int>& group : cycle_groups(options_.cycles, num_borders_)) {
        CycleClosure closure;
        ICOMP_TRY_ASSIGN(closure.borders, close_cycle(group));
        if (closure.borders.size() >= 2) closed.push_back(std::move(closure));  // else nothing joins its loops
      }
    ICOMP_TRY_ASSIGN(JointRefinementResult out, solve(progress));
    out.cycles = std::move(closed);
    return out;
  }

  // §7.2 for one group of borders: from here on, each mesh's loops on these borders share one rigid
  // motion. The group's common loops are first placed as they sit in one mesh (the one with the most
  // of the group's borders; a border it lacks as it sits in a mesh with a border already placed,
  // through that mesh's fit), the shared motion of every mesh is the rigid fit of its loops' current
  // positions, and result() hands each loop back in its own frame (cycle_frame_). Returns the
  // borders closed: those of the group some mesh links to the others.
  Expected<std::vector<int>> close_cycle(const std::vector<int>& group) {
    std::vector<char> in_group(num_borders_, 0);
    for (int b : group) in_group[b] = 1;
    // The loops' positions in mesh m's coordinates and on the (placed) common loops, stacked.
    auto fit_mesh = [&](int m, const std::vector<char>& placed) {
      Eigen::MatrixXd from(0, 3), to(0, 3);
      for (int q : mesh_bindings_[m]) {
        if (!in_group[bindings_[q].border] || !placed[bindings_[q].border]) continue;
        const Eigen::Index n = static_cast<Eigen::Index>(bindings_[q].vertices.size()), at = from.rows();
        from.conservativeResize(at + n, 3);
        to.conservativeResize(at + n, 3);
        for (Eigen::Index i = 0; i < n; ++i) {
          from.row(at + i) = local_point(q, static_cast<int>(i)).transpose();
          to.row(at + i) = U_[m].row(bindings_[q].vertices[static_cast<size_t>(i)]);
        }
      }
      return fit_rigid_motion(from, to);
    };
    int reference = -1, most = 0;
    for (int m = 0; m < num_meshes_; ++m) {
      int count = 0;
      for (int q : mesh_bindings_[m]) count += in_group[bindings_[q].border];
      if (count > most) most = count, reference = m;
    }
    if (reference < 0) return std::vector<int>{};
    std::vector<char> placed(num_borders_, 0);
    auto place = [&](int b, const RigidMotion& frame) {  // loops_[b] → frame(loops_[b]), motions keep the loop vertices
      loops_[b] = ((loops_[b] * frame.R.transpose()).rowwise() + frame.s.transpose()).eval();
      initial_loops_[b] = loops_[b];
      cycle_frame_[b] = RigidMotion{frame.R * cycle_frame_[b].R, frame.R * cycle_frame_[b].s + frame.s};
      placed[b] = 1;
    };
    for (int q : mesh_bindings_[reference])
      if (in_group[bindings_[q].border]) place(bindings_[q].border, motion_[q]);
    for (bool grew = true; grew;) {
      grew = false;
      for (int m = 0; m < num_meshes_; ++m) {
        std::vector<int> missing;
        bool anchored = false;
        for (int q : mesh_bindings_[m]) {
          if (!in_group[bindings_[q].border]) continue;
          if (placed[bindings_[q].border]) anchored = true;
          else missing.push_back(q);
        }
        if (!anchored || missing.empty()) continue;
        const RigidMotion mesh_fit = fit_mesh(m, placed);
        const Eigen::Matrix3d back = mesh_fit.R.transpose();
        for (int q : missing)  // frame = mesh_fit⁻¹ ∘ motion_q
          place(bindings_[q].border, RigidMotion{back * motion_[q].R, back * (motion_[q].s - mesh_fit.s)});
        grew = true;
      }
    }
    // A border no mesh links to the others' loops constrains nothing against them: it stays free.
    for (int b : group) in_group[b] = placed[b];
    for (int m = 0; m < num_meshes_; ++m) {
      int slot = -1;
      for (size_t i = 0; i < mesh_bindings_[m].size(); ++i) {
        const int q = mesh_bindings_[m][i];
        if (!in_group[bindings_[q].border]) continue;
        if (slot < 0) slot = slot_of_[m][i];
        else slot_of_[m][i] = slot;
      }
      if (slot < 0) continue;
      renumber_slots(m);
      const RigidMotion shared = fit_mesh(m, placed);
      for (int q : mesh_bindings_[m])
        if (in_group[bindings_[q].border]) {
          motion_[q] = shared;
          place_loop(q);
        }
    }
    std::vector<int> closed;
    for (int b : group)
      if (in_group[b]) closed.push_back(b);
    for (int b : closed) group_of_border_[b] = closed.front();
    ICOMP_TRY(eliminate_translations(schur_));
    return closed;
  }

  // The alternation from the current state (for a fresh solver: the rest shapes, the initial loops
  // and motions): one step (a), then up to options.max_iterations outer steps (b) + (a).
  Expected<JointRefinementResult> solve(const Progress& progress = {}) {
    const bool accelerate = options_.anderson_window > 0 && options_.refine_common_loops;
    AndersonMixer anderson(options_.anderson_window);
    std::vector<double> history;
    int iterations = 0;
    bool converged = false;
    ICOMP_TRY_ASSIGN(double energy, deform_meshes(options_.arap.stopping));
    remove_rigid_drift();
    history.push_back(energy);
    while (iterations < options_.max_iterations) {
      ICOMP_TRY(progress.report("joint refinement", static_cast<double>(iterations) / options_.max_iterations));
      Eigen::VectorXd x;
      if (accelerate) x = pack();
      if (options_.refine_common_loops) {
        ICOMP_TRY(solve_common_loops());
        fit_loop_motions();
        fix_gauge();
      }
      const double previous = energy;
      ICOMP_TRY_ASSIGN(energy, deform_meshes(options_.arap.stopping));
      remove_rigid_drift();
      ++iterations;
      if (previous - energy <= options_.relative_energy_tolerance * previous) {
        history.push_back(energy);
        converged = true;
        break;
      }
      if (accelerate) {
        ICOMP_TRY_ASSIGN(energy, anderson_step(anderson, x, energy));
      }
      history.push_back(energy);
    }
    JointRefinementResult out = result();
    out.energy_history = std::move(history);
    out.iterations = iterations;
    out.converged = converged;
    return out;
  }

  // (a) every mesh's ARAP with its loop vertices as hard constraints; returns Σ_m w_m E_def^m.
  Expected<double> deform_meshes(const ArapStopping& stopping) {
    std::vector<Status> status(num_meshes_);
    parallel_for(num_meshes_, options_.threads, [&](int m) {
      for (int q : mesh_bindings_[m]) place_loop(q);
      const std::vector<int>& hard = solvers_[m].constraints().hard;
      Eigen::MatrixXd hard_positions(static_cast<Eigen::Index>(hard.size()), 3);
      for (size_t c = 0; c < hard.size(); ++c) hard_positions.row(static_cast<Eigen::Index>(c)) = U_[m].row(hard[c]);
      auto result = solvers_[m].solve(hard_positions, U_[m], Eigen::MatrixXd(), stopping, {}, rotations_[m]);
      if (!result) {
        status[m] = result.error().with_context(mesh_name(m)).about_mesh(m);
        return;
      }
      U_[m] = std::move(result->V);
      rotations_[m] = std::move(result->rotations);
      mesh_energy_[m] = result->energy;
    });
    std::optional<Error> failed;
    for (int m = 0; m < num_meshes_; ++m) {
      if (status[m]) continue;
      if (failed) failed->more.push_back(status[m].error());
      else failed = status[m].error();
    }
    if (failed) return *failed;
    return energy();
  }

  // (b1) the common loops, their translations and the interiors that minimize the energy for the
  // current cell rotations and loop rotations R (the elimination in eliminate_translations).
  Status solve_common_loops() {
    H_.setZero();
    g_.setZero();
    std::vector<Eigen::MatrixXd> b_free(num_meshes_), b_hat(num_meshes_), r(num_meshes_);
    parallel_for(num_meshes_, options_.threads, [&](int m) { reduced_right_hand_side(m, b_free[m], b_hat[m], r[m]); });
    for (int m = 0; m < num_meshes_; ++m) {
      if (!contributes(m)) continue;
      add_linear_terms(m, b_hat[m]);
      add_quadratic_terms(m);
    }
    ICOMP_TRY(solve_loop_system());
    ICOMP_TRY(solve_translations(r));
    for (int q = 0; q < num_bindings_; ++q) place_loop(q);
    return solve_interiors(b_free);
  }

  // (b2) per (mesh, border) the exact minimizer over (R, s) for fixed V_c, interiors and cell
  // rotations: Σ κ ‖R p + σ s − y‖² with σ = 1 for edges to the outside of the loop (p = the loop
  // point, y = x_j + r) and σ = 0 for edges along the loop (p = difference of loop points, y = r).
  void fit_loop_motions() {
    struct Term { Eigen::Vector3d p, y; double kappa; bool translated; };
    std::vector<Term> terms;
    for (int m = 0; m < num_meshes_; ++m)
      for (int slot = 0; slot < slot_count_[m]; ++slot) {
        // The loops sharing this motion: one, or a closed cycle's (§7.2), whose edges between
        // each other are differences as edges along one loop are, each counted once.
        terms.clear();
        int first = -1;
        for (size_t i = 0; i < mesh_bindings_[m].size(); ++i) {
          if (slot_of_[m][i] != slot) continue;
          const int q = mesh_bindings_[m][i];
          if (first < 0) first = q;
          for_loop_edges(q, [&](int u, int j, double kappa, const Eigen::Vector3d& r) {
            const int other = owner_[m][j];
            const bool shared = other >= 0 && other != q && slot_of_[m][binding_index_[other]] == slot;
            if (shared && j < u) return;
            const Eigen::Vector3d pu = local_point(q, owner_position_[m][u]);
            if (other == q || shared) terms.push_back({pu - local_point(other, owner_position_[m][j]), r, kappa, false});
            else terms.push_back({pu, U_[m].row(j).transpose() + r, kappa, true});
          });
        }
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
        RigidMotion fitted;
        fitted.R = closest_rotation_svd(M);
        fitted.s = y_mean - fitted.R * p_mean;
        for (size_t i = 0; i < mesh_bindings_[m].size(); ++i)
          if (slot_of_[m][i] == slot) {
            motion_[mesh_bindings_[m][i]] = fitted;
            place_loop(mesh_bindings_[m][i]);
          }
      }
  }

  // Gauge: V_c → Q V_c + t with R → R Qᵀ, s → s − R Qᵀ t leaves every loop vertex in place; choose
  // (Q, t) so each common loop keeps the pose (centroid and orientation) of its initial version.
  // The loops of a closed cycle share their motions, so they take one (Q, t), fitted on all of them.
  void fix_gauge() {
    for (int b = 0; b < num_borders_; ++b) {
      if (group_of_border_[b] >= 0 && group_of_border_[b] != b) continue;  // done with its group's first border
      std::vector<int> moved{b};
      if (group_of_border_[b] == b)
        for (int b2 = b + 1; b2 < num_borders_; ++b2)
          if (group_of_border_[b2] == b) moved.push_back(b2);
      RigidMotion back;
      if (moved.size() == 1) {
        back = fit_rigid_motion(loops_[b], initial_loops_[b]);
      } else {
        Eigen::Index rows = 0;
        for (int b2 : moved) rows += loops_[b2].rows();
        Eigen::MatrixXd now(rows, 3), initial(rows, 3);
        rows = 0;
        for (int b2 : moved) {
          now.middleRows(rows, loops_[b2].rows()) = loops_[b2];
          initial.middleRows(rows, loops_[b2].rows()) = initial_loops_[b2];
          rows += loops_[b2].rows();
        }
        back = fit_rigid_motion(now, initial);
      }
      for (int b2 : moved) {
        loops_[b2] = ((loops_[b2] * back.R.transpose()).rowwise() + back.s.transpose()).eval();
        for (int q = 0; q < num_bindings_; ++q)
          if (bindings_[q].border == b2) {
            motion_[q].R = motion_[q].R * back.R.transpose();
            motion_[q].s -= motion_[q].R * back.s;
          }
      }
    }
  }

  // Nothing here pins where a mesh sits: moving a mesh together with its loop placements rigidly
  // changes no energy, so each mesh drifts along those six directions by whatever the iterations
  // leave there, and that drift is where rounding differences grew (a 1e-14 change of the input moved
  // deformed vertices by 5e-6 of the diagonal, all of it rigid). Every step (a) is followed by
  // fitting each mesh rigidly back onto its rest pose, its loop motions and cell rotations with it.
  // The pose term pins the rotations, and turning them back would change it: then only the
  // translation (the centroid) is put back.
  void remove_rigid_drift() {
    for (int m = 0; m < num_meshes_; ++m) {
      RigidMotion back;
      if (solvers_[m].has_pose()) back.s = (meshes_[m].V.colwise().mean() - U_[m].colwise().mean()).transpose();
      else back = fit_rigid_motion(U_[m], meshes_[m].V);
      U_[m] = ((U_[m] * back.R.transpose()).rowwise() + back.s.transpose()).eval();
      for (int q : mesh_bindings_[m]) {
        motion_[q].R = back.R * motion_[q].R;
        motion_[q].s = back.R * motion_[q].s + back.s;
      }
      for (Eigen::Matrix3d& r : rotations_[m]) r = back.R * r;
    }
  }

  // The current state as a result; energy_history, iterations and converged are left to solve().
  JointRefinementResult result() const {
    JointRefinementResult out;
    out.energy = energy();
    out.mesh_energy = mesh_energy_;
    for (int m = 0; m < num_meshes_; ++m) {
      if (solvers_[m].has_pose()) out.mesh_energy[m] = solvers_[m].deformation_energy(U_[m]);
      out.deformation_energy += meshes_[m].weight * out.mesh_energy[m];
    }
    // A closed cycle's loops were solved in a frame of the cycle's (close_cycle): each is handed back
    // in its own frame, its motions composed with the frame change, so every loop vertex stays put.
    out.common_loops = loops_;
    out.motions = motion_;
    for (int b = 0; b < num_borders_; ++b) {
      if (group_of_border_[b] < 0) continue;
      const RigidMotion& frame = cycle_frame_[b];
      out.common_loops[b] = ((loops_[b].rowwise() - frame.s.transpose()) * frame.R).eval();
    }
    for (int q = 0; q < num_bindings_; ++q) {
      const int b = bindings_[q].border;
      if (group_of_border_[b] < 0) continue;
      out.motions[q].s = motion_[q].R * cycle_frame_[b].s + motion_[q].s;
      out.motions[q].R = motion_[q].R * cycle_frame_[b].R;
    }
    out.max_loop_mismatch.assign(num_borders_, 0.0);
    for (int m = 0; m < num_meshes_; ++m) {
      const double diagonal = bounding_box_diagonal(meshes_[m].V);
      const Eigen::VectorXd displacement = (U_[m] - meshes_[m].V).rowwise().norm() / diagonal;
      out.max_displacement.push_back(displacement.maxCoeff());
      out.mean_displacement.push_back(displacement.mean());
    }
    for (int q = 0; q < num_bindings_; ++q) {
      const int m = bindings_[q].mesh, b = bindings_[q].border;
      out.max_loop_mismatch[b] = std::max(out.max_loop_mismatch[b],
                                          loop_mismatch(bindings_[q], loops_[b], U_[m], bounding_box_diagonal(meshes_[m].V)));
    }
    out.V = U_;
    return out;
  }

  // Σ_m w_m E_m (with the pose term) of the energies the last step (a) left.
  double energy() const {
    double total = 0;  // summed in mesh order: the same with any thread count
    for (int m = 0; m < num_meshes_; ++m) total += meshes_[m].weight * mesh_energy_[m];
    return total;
  }
  // The state: per mesh #V by 3 positions and #V cell rotations (empty before the first step (a)),
  // per border the K_b by 3 common loop in its local frame, per binding (R, s); a closed cycle's
  // loops and motions in the cycle's frame (result() hands them back in their own).
  const std::vector<Eigen::MatrixXd>& V() const { return U_; }
  const std::vector<std::vector<Eigen::Matrix3d>>& rotations() const { return rotations_; }
  const std::vector<Eigen::MatrixXd>& common_loops() const { return loops_; }
  const std::vector<RigidMotion>& motions() const { return motion_; }

 private:
  JointRefinementSolver(const std::vector<JointMesh>& meshes, const std::vector<Eigen::MatrixXd>& common_loops,
                        const std::vector<LoopBinding>& bindings, const JointRefinementOptions& options)
      : options_(options), meshes_(meshes), bindings_(bindings), initial_loops_(common_loops), loops_(common_loops) {
    num_meshes_ = static_cast<int>(meshes.size());
    num_borders_ = static_cast<int>(common_loops.size());
    num_bindings_ = static_cast<int>(bindings.size());
    offset_.assign(num_borders_ + 1, 0);
    for (int b = 0; b < num_borders_; ++b) offset_[b + 1] = offset_[b] + static_cast<int>(common_loops[b].rows());
    num_common_ = offset_[num_borders_];
    motion_.resize(num_bindings_);
    for (int q = 0; q < num_bindings_; ++q) motion_[q] = bindings[q].motion;
    owner_.resize(num_meshes_);
    owner_position_.resize(num_meshes_);
    mesh_bindings_.resize(num_meshes_);
    for (int m = 0; m < num_meshes_; ++m) {
      owner_[m].assign(meshes[m].V.rows(), -1);
      owner_position_[m].assign(meshes[m].V.rows(), -1);
    }
    for (int q = 0; q < num_bindings_; ++q) {
      mesh_bindings_[bindings[q].mesh].push_back(q);
      for (size_t i = 0; i < bindings[q].vertices.size(); ++i) {
        owner_[bindings[q].mesh][bindings[q].vertices[i]] = q;
        owner_position_[bindings[q].mesh][bindings[q].vertices[i]] = static_cast<int>(i);
      }
    }
    first_.resize(num_meshes_);
    slot_of_.resize(num_meshes_);
    slot_count_.assign(num_meshes_, 0);
    binding_index_.assign(num_bindings_, -1);
    group_of_border_.assign(num_borders_, -1);
    cycle_frame_.assign(num_borders_, RigidMotion{});
    for (int m = 0; m < num_meshes_; ++m) {
      slot_count_[m] = static_cast<int>(mesh_bindings_[m].size());
      for (int i = 0; i < slot_count_[m]; ++i) {
        slot_of_[m].push_back(i);
        binding_index_[mesh_bindings_[m][i]] = i;
      }
    }
    for (int m = 0; m < num_meshes_; ++m) {
      first_[m].assign(mesh_bindings_[m].size() + 1, 0);
      for (size_t i = 0; i < mesh_bindings_[m].size(); ++i)
        first_[m][i + 1] = first_[m][i] + static_cast<int>(bindings[mesh_bindings_[m][i]].vertices.size());
    }
    U_.resize(num_meshes_);
    for (int m = 0; m < num_meshes_; ++m) U_[m] = meshes[m].V;
    rotations_.resize(num_meshes_);
    mesh_energy_.assign(num_meshes_, 0.0);
    for (const JointMesh& mesh : meshes) rotation_scale_ += bounding_box_diagonal(mesh.V) / num_meshes_;
    const int dimension = 3 * num_common_;
    H_.resize(dimension, dimension);
    g_.resize(dimension);
    llt_ = Eigen::LLT<Eigen::MatrixXd>(dimension);
  }

  // Each mesh's ARAP solver, its loop vertices hard constraints listed binding by binding.
  Status factor_meshes() {
    std::vector<std::optional<Expected<ArapSolver>>> factored(num_meshes_);
    parallel_for(num_meshes_, options_.threads, [&](int m) {
      ArapConstraints constraints;
      for (int q : mesh_bindings_[m])
        constraints.hard.insert(constraints.hard.end(), bindings_[q].vertices.begin(), bindings_[q].vertices.end());
      factored[m].emplace(ArapSolver::precompute(meshes_[m].V, meshes_[m].F, constraints, meshes_[m].vertex_weights, options_.arap));
      if (*factored[m] && meshes_[m].pose_weights.size())
        if (Status set = (*factored[m])->set_pose_weights(meshes_[m].pose_weights); !set) factored[m].emplace(set.error());
    });
    std::optional<Error> failed;
    for (int m = 0; m < num_meshes_; ++m) {
      if (*factored[m]) continue;
      const Error e = factored[m]->error().with_context(mesh_name(m)).about_mesh(m);
      if (failed) failed->more.push_back(e);
      else failed = e;
    }
    if (failed) return *failed;
    for (int m = 0; m < num_meshes_; ++m) solvers_.push_back(std::move(**factored[m]));
    return {};
  }

  // Per mesh, the Schur complement S = A_ll − A_lf A_ff⁻¹ A_fl of its global ARAP matrix onto the
  // loop vertices (rows in the solver's hard order): the stiffness a loop feels when the interior
  // follows it optimally. It depends only on the constrained set, so it is computed once.
  std::vector<Eigen::MatrixXd> loop_schur_complements() {
    std::vector<Eigen::MatrixXd> schur(num_meshes_);
    loop_row_.resize(num_meshes_);
    parallel_for(num_meshes_, options_.threads, [&](int m) {
      const ArapSolver& solver = solvers_[m];
      const std::vector<int>& hard = solver.constraints().hard;
      const int h = static_cast<int>(hard.size());
      const auto& start = solver.spoke_start();
      const auto& neighbor = solver.spoke_neighbor();
      loop_row_[m].assign(meshes_[m].V.rows(), -1);
      for (int c = 0; c < h; ++c) loop_row_[m][hard[c]] = c;
      Eigen::MatrixXd& S = schur[m];
      S = Eigen::MatrixXd::Zero(h, h);
      for (int c = 0; c < h; ++c)
        for (int k = start[hard[c]]; k < start[hard[c] + 1]; ++k) {
          S(c, c) += solver.spoke_stiffness(hard[c], k);
          if (loop_row_[m][neighbor[k]] >= 0) S(c, loop_row_[m][neighbor[k]]) -= solver.spoke_stiffness(hard[c], k);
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
    return schur;
  }

  // (b) with the cell rotations and the loop rotations R fixed, the energy is quadratic jointly in
  // all common loop vertices, all translations s and all interiors. Eliminating the interiors
  // (x_f = A_ff⁻¹(b_f − A_fl x_l)) leaves Σ_m κ_m (x_lᵀ S_m x_l − 2 b̃_mᵀ x_l), b̃ = b_l − A_lf A_ff⁻¹ b_f,
  // with x_u = R (α v_k + (1 − α) v_{k+1}) + s. A tiny proximal term μ‖· − current‖² on every
  // unknown fixes the translation gauge (V_c + t, s − R t) and a mesh's own translation.
  //
  // The translations enter unrotated, so per mesh they are eliminated in closed form, once (again
  // when a cycle is closed): with 1_B (h by n_m) marking which motion (a binding's, or a closed
  // cycle's shared one) each loop row belongs to, G = S 1_B and A = κ 1_Bᵀ S 1_B + μ I
  // (one scalar matrix for all three coordinates), the optimal translations are
  // Σ = A⁻¹(κ 1_Bᵀ b̃ + μ s_current − κ Gᵀ Y) for the rotated loop points Y = R C v, and what is left for
  // the common loops is the quadratic form of S̃ = κ S − κ² G A⁻¹ Gᵀ with b̂ = κ b̃ − κ G A⁻¹ r,
  // r = κ 1_Bᵀ b̃ + μ s_current. The same minimizer as the joint solve over (V_c, s); the dense
  // factorization, cubic in its size, only spans the common loop vertices.
  Status eliminate_translations(std::vector<Eigen::MatrixXd> schur) {
    mu_ = proximal_weight(schur);
    reduced_.resize(num_meshes_);
    spread_.resize(num_meshes_);
    translation_llt_.resize(num_meshes_);
    parallel_for(num_meshes_, options_.threads, [&](int m) {
      if (!contributes(m)) return;
      const double kappa = kappa_of(m);
      const int n = slot_count_[m], h = static_cast<int>(schur[m].rows());
      const int loops = static_cast<int>(mesh_bindings_[m].size());
      Eigen::MatrixXd& G = spread_[m];
      G = Eigen::MatrixXd::Zero(h, n);
      for (int i = 0; i < loops; ++i)
        for (int c2 = first_[m][i]; c2 < first_[m][i + 1]; ++c2) G.col(slot_of_[m][i]) += schur[m].col(c2);
      Eigen::MatrixXd A = Eigen::MatrixXd::Identity(n, n) * mu_;
      for (int i = 0; i < loops; ++i)
        for (int c = first_[m][i]; c < first_[m][i + 1]; ++c) A.row(slot_of_[m][i]) += kappa * G.row(c);
      translation_llt_[m].compute(A);
      reduced_[m] = kappa * schur[m] - kappa * kappa * G * translation_llt_[m].solve(G.transpose());
      schur[m] = Eigen::MatrixXd();  // S̃ replaces it from here on
    });
    for (int m = 0; m < num_meshes_; ++m)
      if (contributes(m) && translation_llt_[m].info() != Eigen::Success)
        return make_error(ErrorCode::Numerical, mesh_name(m) + ": joint refinement: the translation elimination failed");
    return {};
  }

  // μ is 1e-9 of the largest diagonal entry of the joint (V_c, s) matrix; with one binding per
  // (mesh, border) that diagonal does not depend on the rotations (RᵀR = I), so it is found once.
  double proximal_weight(const std::vector<Eigen::MatrixXd>& schur) const {
    Eigen::VectorXd diagonal = Eigen::VectorXd::Zero(num_common_);
    double largest = 0;
    for (int m = 0; m < num_meshes_; ++m) {
      if (!contributes(m)) continue;
      const double kappa = kappa_of(m);
      for (size_t i = 0; i < mesh_bindings_[m].size(); ++i) {
        const LoopBinding& binding = bindings_[mesh_bindings_[m][i]];
        const int K = static_cast<int>(loops_[binding.border].rows());
        double translation = 0;
        for (int c = first_[m][i]; c < first_[m][i + 1]; ++c)
          for (int c2 = first_[m][i]; c2 < first_[m][i + 1]; ++c2) {
            const double entry = kappa * schur[m](c, c2);
            translation += entry;
            const int p = c - first_[m][i], p2 = c2 - first_[m][i];
            const int k[2] = {binding.segment[p], (binding.segment[p] + 1) % K};
            const int k2[2] = {binding.segment[p2], (binding.segment[p2] + 1) % K};
            const double a[2] = {binding.alpha[p], 1 - binding.alpha[p]};
            const double a2[2] = {binding.alpha[p2], 1 - binding.alpha[p2]};
            for (int x = 0; x < 2; ++x)
              for (int y = 0; y < 2; ++y)
                if (k[x] == k2[y]) diagonal(offset_[binding.border] + k[x]) += a[x] * a2[y] * entry;
          }
        if (slot_size(m, slot_of_[m][i]) == 1) largest = std::max(largest, std::abs(translation));
      }
      for (int slot = 0; slot < slot_count_[m]; ++slot) {  // a translation shared by a closed cycle's loops
        if (slot_size(m, slot) == 1) continue;
        double translation = 0;
        for (size_t i = 0; i < mesh_bindings_[m].size(); ++i)
          for (size_t i2 = 0; i2 < mesh_bindings_[m].size(); ++i2)
            if (slot_of_[m][i] == slot && slot_of_[m][i2] == slot)
              translation += kappa * schur[m].block(first_[m][i], first_[m][i2], first_[m][i + 1] - first_[m][i],
                                                    first_[m][i2 + 1] - first_[m][i2]).sum();
        largest = std::max(largest, std::abs(translation));
      }
    }
    if (num_common_ > 0) largest = std::max(largest, diagonal.cwiseAbs().maxCoeff());
    return 1e-9 * std::max(largest, std::numeric_limits<double>::min());
  }

  // Per mesh (independent, the costly part of step (b1)): b_i = Σ_j w_ij (W_i R_i + W_j R_j)(p_i − p_j),
  // the ARAP right-hand side of every vertex, then b̃ on its loop vertices and from it b̂ and r.
  void reduced_right_hand_side(int m, Eigen::MatrixXd& b_free, Eigen::MatrixXd& b_hat, Eigen::MatrixXd& r) const {
    const ArapSolver& solver = solvers_[m];
    const auto& start = solver.spoke_start();
    const auto& neighbor = solver.spoke_neighbor();
    const auto& weight = solver.spoke_weight();
    const Eigen::VectorXd& W = solver.vertex_weights();
    const std::vector<int>& hard = solver.constraints().hard;
    const int n = static_cast<int>(meshes_[m].V.rows()), h = static_cast<int>(hard.size());
    Eigen::MatrixXd b = Eigen::MatrixXd::Zero(n, 3);
    for (int i = 0; i < n; ++i)
      for (int k = start[i]; k < start[i + 1]; ++k) {
        const Eigen::Vector3d e = solver.rest_edge(k);
        b.row(i) += (weight[k] * (W(i) * (rotations_[m][i] * e) + W(neighbor[k]) * (rotations_[m][neighbor[k]] * e))).transpose();
      }
    b_free.resize(solver.num_free(), 3);
    for (int i = 0; i < n; ++i)
      if (solver.free_row(i) >= 0) b_free.row(solver.free_row(i)) = b.row(i);
    if (!contributes(m)) return;
    const Eigen::MatrixXd y = solver.solve_free(b_free);
    Eigen::MatrixXd b_tilde(h, 3);
    for (int c = 0; c < h; ++c) {
      b_tilde.row(c) = b.row(hard[c]);
      for (int k = start[hard[c]]; k < start[hard[c] + 1]; ++k)
        if (solver.free_row(neighbor[k]) >= 0) b_tilde.row(c) += solver.spoke_stiffness(hard[c], k) * y.row(solver.free_row(neighbor[k]));
    }
    const double kappa = kappa_of(m);
    r = kappa * sum_runs(m, b_tilde);
    for (size_t i = 0; i < mesh_bindings_[m].size(); ++i)
      if (slot_leader(m, static_cast<int>(i))) r.row(slot_of_[m][i]) += mu_ * motion_[mesh_bindings_[m][i]].s.transpose();
    b_hat = kappa * b_tilde - kappa * spread_[m] * translation_llt_[m].solve(r);
  }

  // Loop vertex c of binding q is R_q (C_q z_q) (+ s_q, eliminated), where C_q (h_q by K_b) holds
  // α and 1 − α on the columns of its two common loop vertices. Mesh m's linear part: C_qᵀ R_qᵀ b̂ into g.
  void add_linear_terms(int m, const Eigen::MatrixXd& b_hat) {
    const std::vector<int>& run = first_[m];
    for (size_t i = 0; i < mesh_bindings_[m].size(); ++i) {
      const int q = mesh_bindings_[m][i];
      const int K = static_cast<int>(loops_[bindings_[q].border].rows());
      for (int c = run[i]; c < run[i + 1]; ++c) {
        const int position = c - run[i];
        const Eigen::Vector3d rotated = motion_[q].R.transpose() * b_hat.row(c).transpose();
        const int k = bindings_[q].segment[position];
        g_.segment<3>(3 * (offset_[bindings_[q].border] + k)) += bindings_[q].alpha[position] * rotated;
        g_.segment<3>(3 * (offset_[bindings_[q].border] + (k + 1) % K)) += (1 - bindings_[q].alpha[position]) * rotated;
      }
    }
  }

  // With C_q as above, the quadratic part splits into blocks per pair of bindings (q, q') of one
  // mesh: the scalar matrix P = C_qᵀ S̃_qq' C_q' times R_qᵀ R_q', so the cost is quadratic in loop
  // vertices with scalars, not with 3 by 3 matrix products.
  void add_quadratic_terms(int m) {
    const std::vector<int>& run = first_[m];
    for (size_t i = 0; i < mesh_bindings_[m].size(); ++i) {
      const int q = mesh_bindings_[m][i];
      const LoopBinding& bq = bindings_[q];
      const int K = static_cast<int>(loops_[bq.border].rows());
      for (size_t i2 = 0; i2 < mesh_bindings_[m].size(); ++i2) {
        const int q2 = mesh_bindings_[m][i2];
        const LoopBinding& bq2 = bindings_[q2];
        const int K2 = static_cast<int>(loops_[bq2.border].rows());
        // T = S̃_qq' C_q', then P = C_qᵀ T.
        Eigen::MatrixXd T = Eigen::MatrixXd::Zero(run[i + 1] - run[i], K2);
        for (int c2 = run[i2]; c2 < run[i2 + 1]; ++c2) {
          const int position = c2 - run[i2];
          const int k = bq2.segment[position], k1 = (k + 1) % K2;
          const double alpha = bq2.alpha[position];
          for (int c = run[i]; c < run[i + 1]; ++c) {
            const double entry = reduced_[m](c, c2);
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
        const Eigen::Matrix3d RR = motion_[q].R.transpose() * motion_[q2].R;
        for (int j = 0; j < K; ++j)
          for (int j2 = 0; j2 < K2; ++j2)
            if (P(j, j2) != 0)
              H_.block<3, 3>(3 * (offset_[bq.border] + j), 3 * (offset_[bq2.border] + j2)) += P(j, j2) * RR;
      }
    }
  }

  // The common loops from H z = g, with the proximal term around the current ones.
  Status solve_loop_system() {
    Eigen::VectorXd current(3 * num_common_);
    for (int b = 0; b < num_borders_; ++b)
      for (Eigen::Index k = 0; k < loops_[b].rows(); ++k) current.segment<3>(3 * (offset_[b] + k)) = loops_[b].row(k).transpose();
    H_.diagonal().array() += mu_;
    g_ += mu_ * current;
    // H is positive definite with the proximal term; the blocked Cholesky is several times faster
    // than the pivoting LDLT, which stays as the fallback for a numerically indefinite H.
    llt_.compute(H_);
    Eigen::VectorXd z;
    if (llt_.info() == Eigen::Success) z = llt_.solve(g_);
    if (llt_.info() != Eigen::Success || !z.allFinite()) {
      const Eigen::LDLT<Eigen::MatrixXd> ldlt(H_);
      z = ldlt.solve(g_);
      if (ldlt.info() != Eigen::Success) z.setConstant(std::numeric_limits<double>::quiet_NaN());
    }
    if (!z.allFinite())
      return make_error(ErrorCode::Numerical, "joint refinement: the common loop least-squares solve failed");
    for (int b = 0; b < num_borders_; ++b)
      for (Eigen::Index k = 0; k < loops_[b].rows(); ++k) loops_[b].row(k) = z.segment<3>(3 * (offset_[b] + k)).transpose();
    return {};
  }

  // The translations for the new loops: Σ = A⁻¹(r − κ Gᵀ Y).
  Status solve_translations(const std::vector<Eigen::MatrixXd>& r) {
    for (int m = 0; m < num_meshes_; ++m) {
      if (!contributes(m)) continue;
      Eigen::MatrixXd Y(reduced_[m].rows(), 3);
      for (size_t i = 0; i < mesh_bindings_[m].size(); ++i) {
        const int q = mesh_bindings_[m][i];
        for (int c = first_[m][i]; c < first_[m][i + 1]; ++c) Y.row(c) = (motion_[q].R * local_point(q, c - first_[m][i])).transpose();
      }
      const Eigen::MatrixXd translations = translation_llt_[m].solve(r[m] - kappa_of(m) * spread_[m].transpose() * Y);
      if (!translations.allFinite())
        return make_error(ErrorCode::Numerical, mesh_name(m) + ": joint refinement: the loop translation solve failed");
      for (size_t i = 0; i < mesh_bindings_[m].size(); ++i)
        motion_[mesh_bindings_[m][i]].s = translations.row(slot_of_[m][i]).transpose();
    }
    return {};
  }

  // The interiors' optimum for the new loops: the ARAP global step.
  Status solve_interiors(const std::vector<Eigen::MatrixXd>& b_free) {
    std::vector<char> finite(num_meshes_, 1);
    parallel_for(num_meshes_, options_.threads, [&](int m) {
      const ArapSolver& solver = solvers_[m];
      const auto& start = solver.spoke_start();
      const auto& neighbor = solver.spoke_neighbor();
      Eigen::MatrixXd rhs = b_free[m];
      for (int i = 0; i < static_cast<int>(meshes_[m].V.rows()); ++i) {
        const int row = solver.free_row(i);
        if (row < 0) continue;
        for (int k = start[i]; k < start[i + 1]; ++k)
          if (loop_row_[m][neighbor[k]] >= 0) rhs.row(row) += solver.spoke_stiffness(i, k) * U_[m].row(neighbor[k]);
      }
      const Eigen::MatrixXd x = solver.solve_free(rhs);
      finite[m] = x.allFinite();
      for (int i = 0; i < static_cast<int>(meshes_[m].V.rows()); ++i)
        if (solver.free_row(i) >= 0) U_[m].row(i) = x.row(solver.free_row(i));
    });
    for (int m = 0; m < num_meshes_; ++m)
      if (!finite[m]) return make_error(ErrorCode::Numerical, mesh_name(m) + ": joint refinement: the interior solve failed");
    return {};
  }

  // Anderson acceleration of the outer fixed-point map x → G(x) (one (b)+(a) alternation), on the
  // state x = (every mesh's positions, the common loops, the loop motions), as in AA-ARAP (Peng et
  // al. 2018): the next state is the combination of recent G(x) whose residuals G(x) − x cancel
  // best. It is kept only when its energy is below that of the plain step G(x_k), so the energy
  // still never rises; otherwise the plain step is taken and the history restarts. x: the state
  // packed before the step, energy: the plain step's; returns the energy of the state kept.
  Expected<double> anderson_step(AndersonMixer& anderson, const Eigen::VectorXd& x, double energy) {
    const Eigen::VectorXd g = pack();
    const std::optional<Eigen::VectorXd> mixed = anderson.mix(x, g);
    if (!mixed) return energy;
    const std::vector<Eigen::MatrixXd> plain_U = U_, plain_loops = loops_;
    const std::vector<RigidMotion> plain_motion = motion_;
    const std::vector<std::vector<Eigen::Matrix3d>> plain_rotations = rotations_;
    const std::vector<double> plain_energy = mesh_energy_;
    unpack(*mixed);
    const ArapStopping evaluate_only{0, 0.0, options_.arap.stopping.absolute_energy_tolerance};
    ICOMP_TRY_ASSIGN(const double mixed_energy, deform_meshes(evaluate_only));
    if (mixed_energy < energy) return mixed_energy;
    U_ = plain_U;
    loops_ = plain_loops;
    motion_ = plain_motion;
    rotations_ = plain_rotations;
    mesh_energy_ = plain_energy;
    anderson.restart();
    return energy;
  }

  Eigen::VectorXd pack() const {
    Eigen::Index size = 12 * static_cast<Eigen::Index>(num_bindings_) + 3 * num_common_;
    for (const Eigen::MatrixXd& u : U_) size += u.size();
    Eigen::VectorXd x(size);
    Eigen::Index at = 0;
    for (const Eigen::MatrixXd& u : U_) { x.segment(at, u.size()) = u.reshaped(); at += u.size(); }
    for (const Eigen::MatrixXd& loop : loops_) { x.segment(at, loop.size()) = loop.reshaped(); at += loop.size(); }
    for (const RigidMotion& mq : motion_) {
      x.segment<9>(at) = rotation_scale_ * mq.R.reshaped();
      x.segment<3>(at + 9) = mq.s;
      at += 12;
    }
    return x;
  }

  void unpack(const Eigen::VectorXd& x) {
    Eigen::Index at = 0;
    for (Eigen::MatrixXd& u : U_) { u.reshaped() = x.segment(at, u.size()); at += u.size(); }
    for (Eigen::MatrixXd& loop : loops_) { loop.reshaped() = x.segment(at, loop.size()); at += loop.size(); }
    for (RigidMotion& mq : motion_) {
      mq.R = closest_rotation_svd(Eigen::Matrix3d(x.segment<9>(at).reshaped(3, 3) / rotation_scale_));
      mq.s = x.segment<3>(at + 9);
      at += 12;
    }
  }

  // Calls f(u, j, kappa, r) once per edge (u, j) touching a loop vertex u of binding q: the two
  // directed ARAP terms of the edge sum to kappa ‖x_u − x_j − r‖² + const for fixed cell rotations
  // (kappa includes 1/N but not w_m, which does not change the per-binding minimizer).
  template <class Function>
  void for_loop_edges(int q, Function&& f) const {
    const int m = bindings_[q].mesh;
    const ArapSolver& solver = solvers_[m];
    const auto& start = solver.spoke_start();
    const auto& neighbor = solver.spoke_neighbor();
    const auto& weight = solver.spoke_weight();
    const Eigen::VectorXd& W = solver.vertex_weights();
    const double scale = 1.0 / solver.normalization();
    for (int u : bindings_[q].vertices)
      for (int k = start[u]; k < start[u + 1]; ++k) {
        const int j = neighbor[k];
        if (owner_[m][j] == q && j < u) continue;  // an edge along the loop, seen from j
        const double c_uj = W(u) * weight[k], c_ju = W(j) * weight[k];
        const Eigen::Vector3d e = solver.rest_edge(k);
        const Eigen::Vector3d r = (c_uj * (rotations_[m][u] * e) + c_ju * (rotations_[m][j] * e)) / (c_uj + c_ju);
        f(u, j, scale * (c_uj + c_ju), r);
      }
  }

  // Loop vertex i of binding q in the border's local frame: α v_k + (1 − α) v_{k+1} on the current loop.
  Eigen::Vector3d local_point(int q, int i) const {
    const LoopBinding& binding = bindings_[q];
    const Eigen::MatrixXd& loop = loops_[binding.border];
    const int k = binding.segment[i], k1 = (k + 1) % static_cast<int>(loop.rows());
    return (binding.alpha[i] * loop.row(k) + (1 - binding.alpha[i]) * loop.row(k1)).transpose();
  }

  // Binding q's loop vertices placed at R (α v_k + (1 − α) v_{k+1}) + s in their mesh.
  void place_loop(int q) {
    for (size_t i = 0; i < bindings_[q].vertices.size(); ++i)
      U_[bindings_[q].mesh].row(bindings_[q].vertices[i]) = motion_[q].apply(local_point(q, static_cast<int>(i))).transpose();
  }

  // Per mesh: 1_Bᵀ X, summing the rows of each motion's loops (a binding's run, or a closed cycle's runs).
  Eigen::MatrixXd sum_runs(int m, const Eigen::MatrixXd& X) const {
    Eigen::MatrixXd out = Eigen::MatrixXd::Zero(slot_count_[m], X.cols());
    for (size_t i = 0; i < mesh_bindings_[m].size(); ++i)
      for (int c = first_[m][i]; c < first_[m][i + 1]; ++c) out.row(slot_of_[m][i]) += X.row(c);
    return out;
  }

  // Mesh m's loops sharing motion `slot` (a binding alone, or a closed cycle's loops, §7.2).
  int slot_size(int m, int slot) const {
    return static_cast<int>(std::count(slot_of_[m].begin(), slot_of_[m].end(), slot));
  }
  // Whether binding i of mesh m is the first of its motion's loops.
  bool slot_leader(int m, int i) const {
    for (int i2 = 0; i2 < i; ++i2)
      if (slot_of_[m][i2] == slot_of_[m][i]) return false;
    return true;
  }
  // After loops were joined into one motion: motions numbered 0.. in the order of their first loop.
  void renumber_slots(int m) {
    std::vector<int> number(mesh_bindings_[m].size(), -1);
    int next = 0;
    for (int& slot : slot_of_[m]) {
      if (number[slot] < 0) number[slot] = next++;
      slot = number[slot];
    }
    slot_count_[m] = next;
  }

  std::string mesh_name(int m) const { return display_name(meshes_[m], m); }
  double kappa_of(int m) const { return meshes_[m].weight / solvers_[m].normalization(); }
  bool contributes(int m) const { return meshes_[m].weight != 0 && !solvers_[m].constraints().hard.empty(); }

  JointRefinementOptions options_;
  std::vector<JointMesh> meshes_;
  std::vector<LoopBinding> bindings_;
  std::vector<Eigen::MatrixXd> initial_loops_;  // the gauge keeps each common loop's pose
  int num_meshes_ = 0, num_borders_ = 0, num_bindings_ = 0;
  int num_common_ = 0;                      // Σ_b K_b
  std::vector<int> offset_;                 // border b's v_k is stacked unknown offset_[b] + k
  // Per mesh: which binding (and position in it) owns each loop vertex, -1 for interior vertices.
  std::vector<std::vector<int>> owner_, owner_position_;
  std::vector<std::vector<int>> mesh_bindings_;
  // Per mesh, the run of hard rows (c) each of its bindings' loop vertices takes: the hard
  // constraints were listed binding by binding (factor_meshes).
  std::vector<std::vector<int>> first_;
  // Per mesh and binding (in mesh_bindings_ order): the motion (R, s) it takes, numbered per mesh.
  // One each, until a cycle is closed (§7.2): then the cycle's loops of a mesh share one.
  std::vector<std::vector<int>> slot_of_;
  std::vector<int> slot_count_;
  std::vector<int> binding_index_;          // per binding: its index in its mesh's mesh_bindings_
  std::vector<int> group_of_border_;        // per border: the first border of its closed cycle group, or -1
  std::vector<RigidMotion> cycle_frame_;    // per border: its frame → the frame it is solved in (identity off cycles)
  std::vector<Eigen::MatrixXd> schur_;      // per mesh S, kept when cycles are to be closed
  std::vector<ArapSolver> solvers_;
  std::vector<std::vector<int>> loop_row_;  // per mesh and vertex: its hard row, -1 off the loops
  double mu_ = 0;                           // the proximal weight (proximal_weight)
  std::vector<Eigen::MatrixXd> reduced_, spread_;          // S̃ (h by h), G (h by n_m)
  std::vector<Eigen::LLT<Eigen::MatrixXd>> translation_llt_;  // of A (n_m by n_m)
  // Kept across iterations: a fresh dense H (and its factor) each time costs page faults.
  Eigen::MatrixXd H_;
  Eigen::VectorXd g_;
  Eigen::LLT<Eigen::MatrixXd> llt_;
  double rotation_scale_ = 0;  // R's entries are weighed like positions a loop's size away (pack)
  // The state.
  std::vector<Eigen::MatrixXd> U_;
  std::vector<Eigen::MatrixXd> loops_;
  std::vector<RigidMotion> motion_;
  std::vector<std::vector<Eigen::Matrix3d>> rotations_;
  std::vector<double> mesh_energy_;
};

// One call: precompute and refine from the rest shapes, closing options.cycles (JointRefinementSolver above).
inline Expected<JointRefinementResult> joint_refinement(const std::vector<JointMesh>& meshes,
                                                        const std::vector<Eigen::MatrixXd>& common_loops,
                                                        const std::vector<LoopBinding>& bindings,
                                                        const JointRefinementOptions& options = {},
                                                        const Progress& progress = {}) {
  ICOMP_TRY_ASSIGN(JointRefinementSolver solver, JointRefinementSolver::precompute(meshes, common_loops, bindings, options));
  return solver.refine(progress);
}

}  // namespace icomp
