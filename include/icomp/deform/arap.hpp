// As-rigid-as-possible surface deformation (Sorkine & Alexa 2007), the E_def of §5.2, with painted
// per-vertex preservation weights (§7.3) and hard and soft position constraints. Factor once, solve
// many: ArapSolver::precompute builds and factors the global system; solve() alternates the local
// rotation fit and the global linear solve until the energy stalls or an iteration cap is reached.
#pragma once

#include <Eigen/Core>
#include <Eigen/OrderingMethods>
#include <Eigen/SparseCholesky>
#include <Eigen/SparseCore>
#include <algorithm>
#include <cmath>
#include <memory>
#include <numeric>
#include <string>
#include <vector>

#include "icomp/core/error.hpp"
#include "icomp/deform/cotangent_weights.hpp"
#include "icomp/deform/rotation_fit.hpp"
#include "icomp/optim/anderson.hpp"

namespace icomp {

// Energy (spokes cells; p rest, x deformed, w_ij clamped cotangent weights, W_i vertex weights):
//   E(x, R) = (1/N) [ Σ_i W_i Σ_{j∈N(i)} w_ij ‖(x_i − x_j) − R_i (p_i − p_j)‖²  +  Σ_soft β_k ‖x_k − t_k‖² ]
//   N = Σ_i Σ_{j∈N(i)} w_ij ‖p_i − p_j‖²   (the rest-shape total, without W: E is a dimensionless
//   mean squared strain, so meshes of any size and resolution weigh alike, while W_i stays an
//   absolute multiplier of cell i: painting a region ×10 makes it ten times stiffer in Σ_m w_m E_m)
//   β_k = soft_weight_k · (vertex k's diagonal of the global matrix), so a soft weight is relative to
//   the vertex's own stiffness whatever the mesh scale and resolution.
struct ArapStopping {
  int max_iterations = 100;                  // cap on global solves; ArapResult::converged tells which stop fired
  double relative_energy_tolerance = 1e-6;   // stop when E_prev − E ≤ tol · E_prev
  double absolute_energy_tolerance = 1e-20;  // stop when E ≤ this (constraints agree with a rigid motion)
  int anderson_window = 5;                   // local/global steps Anderson acceleration combines (0: plain)
};

struct ArapOptions {
  ArapStopping stopping;
  CotangentOptions cotangent;
  // λ ≥ 0 adds the pose term (λ/N) Σ_i W_i c_i ‖R_i − I‖²_F, c_i = Σ_{j∈N(i)} w_ij ‖p_i − p_j‖², to E:
  // cells prefer their rest orientation. ARAP alone cannot see where a part points: a leg whose
  // rim is pinned to another shape turns freely about it (FourLeg's legs turned up to 38° in §5.2,
  // into each other). A cell turned by θ costs λ c_i · 4(1 − cos θ), as much as straining it by
  // about θ√(2λ). 0: the plain ARAP energy.
  double pose_weight = 0;
};

struct ArapConstraints {
  std::vector<int> hard;        // vertex ids placed exactly at the given positions
  std::vector<int> soft;        // vertex ids pulled toward targets (disjoint from hard)
  Eigen::VectorXd soft_weight;  // #soft, > 0, relative to the vertex stiffness; empty = all 1

  bool operator==(const ArapConstraints& o) const {
    return hard == o.hard && soft == o.soft && soft_weight.size() == o.soft_weight.size() &&
           soft_weight == o.soft_weight;
  }
};

struct PrescribedRotations {
  std::vector<int> vertices;               // cells whose rotation is fixed
  std::vector<Eigen::Matrix3d> rotations;  // one per vertex
};

struct ArapResult {
  Eigen::MatrixXd V;                       // #V by 3 deformed positions
  std::vector<Eigen::Matrix3d> rotations;  // #V cell rotations R_i, fit to V (the last local step)
  std::vector<double> energy_history;      // normalized E after each iteration; [0] is the initial guess
  double energy = 0;                       // the last entry of energy_history
  double pose_energy = 0;                  // the pose term's share of energy (0 when pose_weight is 0)
  int iterations = 0;                      // global solves performed
  bool converged = false;                  // stopped on a tolerance, not on the cap
};

class ArapSolver {
 public:
  // V: #V by 3 rest positions, F: #F by 3, vertex_weights: #V painted weights W_i > 0 (§7.3; empty = 1).
  // Every connected component needs a hard or soft constraint. Vertices in no face are left out of
  // the system and keep their initial-guess position.
  static Expected<ArapSolver> precompute(const Eigen::MatrixXd& V, const Eigen::MatrixXi& F,
                                         const ArapConstraints& constraints,
                                         const Eigen::VectorXd& vertex_weights = Eigen::VectorXd(),
                                         const ArapOptions& options = {}) {
    if (V.cols() != 3 || V.rows() == 0)
      return make_error(ErrorCode::InvalidArgument, "arap: V must be #V by 3 with #V > 0");
    ICOMP_TRY_ASSIGN(EdgeWeights weights, cotangent_weights(V, F, options.cotangent));
    const int n = static_cast<int>(V.rows());
    ArapSolver solver;
    solver.options_ = options;
    solver.vertex_weight_ = vertex_weights.size() == 0 ? Eigen::VectorXd::Ones(n) : vertex_weights;
    if (solver.vertex_weight_.size() != n)
      return make_error(ErrorCode::InvalidArgument, "arap: " + std::to_string(vertex_weights.size()) +
                                                        " vertex weights for " + std::to_string(n) + " vertices");
    for (int i = 0; i < n; ++i)
      if (!(solver.vertex_weight_(i) > 0) || !std::isfinite(solver.vertex_weight_(i)))
        return make_error(ErrorCode::InvalidArgument,
                          "arap: vertex weight " + std::to_string(i) + " must be positive and finite");
    if (!(options.pose_weight >= 0) || !std::isfinite(options.pose_weight))
      return make_error(ErrorCode::InvalidArgument, "arap: the pose weight must be finite and >= 0");
    solver.build_cells(V, weights);
    solver.pose_weight_.assign(static_cast<size_t>(n), options.pose_weight);
    solver.has_pose_ = options.pose_weight > 0;
    ICOMP_TRY(solver.set_constraints(constraints));
    return solver;
  }

  // Per-vertex pose weights λ_i (#V, each finite and ≥ 0) in place of the uniform options.pose_weight:
  // the pose term becomes (1/N) Σ_i λ_i W_i c_i ‖R_i − I‖²_F. Only the local step sees λ, so the
  // factorization stays. Empty: back to the uniform weight.
  Status set_pose_weights(const Eigen::VectorXd& lambda) {
    const int n = num_vertices();
    if (lambda.size() == 0) {
      pose_weight_.assign(static_cast<size_t>(n), options_.pose_weight);
      has_pose_ = options_.pose_weight > 0;
      return {};
    }
    if (lambda.size() != n)
      return make_error(ErrorCode::InvalidArgument, "arap: " + std::to_string(lambda.size()) + " pose weights for " +
                                                        std::to_string(n) + " vertices");
    for (int i = 0; i < n; ++i)
      if (!(lambda(i) >= 0) || !std::isfinite(lambda(i)))
        return make_error(ErrorCode::InvalidArgument, "arap: pose weight " + std::to_string(i) + " must be finite and >= 0");
    pose_weight_.assign(lambda.data(), lambda.data() + n);
    has_pose_ = lambda.maxCoeff() > 0;
    return {};
  }
  // Some cell has a pose weight > 0 (the term pins the mesh's orientation).
  bool has_pose() const { return has_pose_; }

  // Replaces the constrained set and refactors; a no-op when the set is unchanged.
  Status set_constraints(const ArapConstraints& constraints) {
    if (factor_ && constraints == constraints_) return {};
    ICOMP_TRY(check_constraints(constraints));
    constraints_ = constraints;
    return factor();
  }

  // hard_positions: #hard by 3 (rows in constraints.hard order); initial_guess: #V by 3;
  // soft_targets: #soft by 3 (may be empty when there are no soft constraints).
  Expected<ArapResult> solve(const Eigen::MatrixXd& hard_positions, const Eigen::MatrixXd& initial_guess,
                             const Eigen::MatrixXd& soft_targets = Eigen::MatrixXd()) const {
    return solve(hard_positions, initial_guess, soft_targets, options_.stopping);
  }

  // prescribed: cells whose rotation is given instead of fitted (the local step skips them); §7.1
  // uses it to turn the surface frames at the loop vertices toward a target normal.
  // rotation_guess: #V cell rotations near the ones to fit (a previous solve's), empty = identity;
  // only the speed of the rotation fit depends on it.
  Expected<ArapResult> solve(const Eigen::MatrixXd& hard_positions, const Eigen::MatrixXd& initial_guess,
                             const Eigen::MatrixXd& soft_targets, const ArapStopping& stopping,
                             const PrescribedRotations& prescribed = {},
                             const std::vector<Eigen::Matrix3d>& rotation_guess = {}) const {
    const int n = num_vertices();
    if (!rotation_guess.empty() && static_cast<int>(rotation_guess.size()) != n)
      return make_error(ErrorCode::InvalidArgument, "arap solve: the rotation guess needs one rotation per vertex");
    if (prescribed.vertices.size() != prescribed.rotations.size())
      return make_error(ErrorCode::InvalidArgument, "arap solve: one rotation per prescribed vertex is needed");
    for (int v : prescribed.vertices)
      if (v < 0 || v >= n)
        return make_error(ErrorCode::InvalidArgument, "arap solve: prescribed rotation on missing vertex " + std::to_string(v));
    const int num_hard = static_cast<int>(constraints_.hard.size());
    const int num_soft = static_cast<int>(constraints_.soft.size());
    if (initial_guess.rows() != n || initial_guess.cols() != 3)
      return make_error(ErrorCode::InvalidArgument, "arap solve: the initial guess must be #V by 3");
    if (hard_positions.rows() != num_hard || (num_hard > 0 && hard_positions.cols() != 3))
      return make_error(ErrorCode::InvalidArgument, "arap solve: hard positions must be " +
                                                        std::to_string(num_hard) + " by 3");
    if (soft_targets.rows() != num_soft || (num_soft > 0 && soft_targets.cols() != 3))
      return make_error(ErrorCode::InvalidArgument, "arap solve: soft targets must be " +
                                                        std::to_string(num_soft) + " by 3");
    if (stopping.max_iterations < 0)
      return make_error(ErrorCode::InvalidArgument, "arap solve: max_iterations must be >= 0");
    RowMatrix X = initial_guess;
    for (int c = 0; c < num_hard; ++c) X.row(constraints_.hard[c]) = hard_positions.row(c);
    RowMatrix soft_rows = RowMatrix::Zero(n, 3);  // soft target per vertex (rows of soft vertices)
    for (int c = 0; c < num_soft; ++c) soft_rows.row(constraints_.soft[c]) = soft_targets.row(c);
    // The hard vertices' part of the global system and the soft pull are the same every iteration.
    RowMatrix rhs_fixed = RowMatrix::Zero(num_free_, 3);
    for (int i = 0; i < n; ++i) {
      const int row = free_index_[i];
      if (row < 0) continue;
      for (int k = start_[i]; k < start_[i + 1]; ++k) {
        const int j = neighbor_[k];
        if (is_hard_[j]) rhs_fixed.row(row) += spoke_stiffness(i, k) * X.row(j);
      }
      if (soft_beta_[i] > 0) rhs_fixed.row(row) += soft_beta_[i] * soft_rows.row(i);
    }
    ArapResult result;
    if (rotation_guess.empty()) result.rotations.assign(n, Eigen::Matrix3d::Identity());
    else result.rotations = rotation_guess;
    std::vector<char> fixed_rotation(n, 0);
    for (size_t c = 0; c < prescribed.vertices.size(); ++c) {
      fixed_rotation[prescribed.vertices[c]] = 1;
      result.rotations[prescribed.vertices[c]] = prescribed.rotations[c];
    }
    RowMatrix rhs(num_free_, 3);
    // A cell whose vertex and neighbours are all hard keeps its shape during the solve and feeds no
    // free vertex's right-hand side: its rotation and energy are fitted once (C1 continuity frees
    // only a band around the seams).
    const std::vector<int>* cells = frozen_cells_.empty() ? nullptr : &active_cells_;
    const double frozen_energy =
        cells ? local_step(X, soft_rows, result.rotations, nullptr, true, &fixed_rotation, &frozen_cells_) : 0.0;
    double energy = frozen_energy + local_step(X, soft_rows, result.rotations, &rhs, true, &fixed_rotation, cells);
    result.energy_history.push_back(energy);
    // With every vertex hard there is nothing to solve for.
    result.converged = energy <= stopping.absolute_energy_tolerance || num_free_ == 0;
    // Anderson acceleration of the local/global map (AA-ARAP, see optim/anderson.hpp): a combination
    // of recent steps is kept only when its energy is below the plain step's.
    // With one iteration (§5.2's inner step) there is nothing to combine.
    const bool accelerate = stopping.anderson_window > 0 && stopping.max_iterations > 1;
    AndersonMixer anderson(stopping.anderson_window);
    RowMatrix mixed_rhs(accelerate ? num_free_ : 0, 3);
    std::vector<Eigen::Matrix3d> mixed_rotations;
    Eigen::VectorXd before;
    while (!result.converged && result.iterations < stopping.max_iterations) {
      if (accelerate) before = Eigen::Map<const Eigen::VectorXd>(X.data(), X.size());
      rhs += rhs_fixed;
      const RowMatrix x_free = solve_three(rhs);
      if (!x_free.allFinite()) return make_error(ErrorCode::Numerical, "arap solve: the global solve failed");
      for (int i = 0; i < n; ++i)
        if (free_index_[i] >= 0) X.row(i) = x_free.row(free_index_[i]);
      ++result.iterations;
      const double previous = energy;
      energy = frozen_energy + local_step(X, soft_rows, result.rotations, &rhs, true, &fixed_rotation, cells);
      if (accelerate && result.iterations < stopping.max_iterations &&
          !(previous - energy <= stopping.relative_energy_tolerance * previous)) {
        const std::optional<Eigen::VectorXd> mixed =
            anderson.mix(before, Eigen::Map<const Eigen::VectorXd>(X.data(), X.size()));
        if (mixed) {
          RowMatrix Y = Eigen::Map<const RowMatrix>(mixed->data(), n, 3);
          mixed_rotations = result.rotations;
          const double mixed_energy =
              frozen_energy + local_step(Y, soft_rows, mixed_rotations, &mixed_rhs, true, &fixed_rotation, cells);
          if (mixed_energy < energy) {
            X = std::move(Y);
            result.rotations.swap(mixed_rotations);
            rhs.swap(mixed_rhs);
            energy = mixed_energy;
          } else {
            anderson.restart();
          }
        }
      }
      result.energy_history.push_back(energy);
      result.converged = energy <= stopping.absolute_energy_tolerance ||
                         previous - energy <= stopping.relative_energy_tolerance * previous;
    }
    result.energy = energy;
    result.pose_energy = pose_energy(result.rotations);
    result.V = X;
    return result;
  }

  // The pose term of rotations R (#V): (1/N) Σ_i λ_i W_i c_i ‖R_i − I‖²_F, already part of solve()'s energy.
  double pose_energy(const std::vector<Eigen::Matrix3d>& R) const {
    if (!has_pose_) return 0.0;
    double sum = 0;
    for (int i = 0; i < num_vertices(); ++i)
      sum += pose_weight_[i] * vertex_weight_(i) * cell_rest_[i] * (R[i] - Eigen::Matrix3d::Identity()).squaredNorm();
    return sum / normalization_;
  }

  // Normalized ARAP energy of positions U (#V by 3) with the best rotations, soft and pose terms excluded.
  double deformation_energy(const Eigen::MatrixXd& U) const {
    std::vector<Eigen::Matrix3d> rotations(num_vertices(), Eigen::Matrix3d::Identity());  // the rotation fit starts from these
    const RowMatrix X = U;
    return local_step(X, X, rotations, nullptr, false);
  }

  // Flat per-cell data, read by the joint refinement (§5.2): the spokes of vertex i are the entries
  // k in [spoke_start()[i], spoke_start()[i+1]) with neighbour j = spoke_neighbor()[k], cotangent
  // weight w_ij = spoke_weight()[k] and rest vector p_i − p_j = rest_edge(k).
  int num_vertices() const { return static_cast<int>(vertex_weight_.size()); }
  const std::vector<int>& spoke_start() const { return start_; }
  const std::vector<int>& spoke_neighbor() const { return neighbor_; }
  const std::vector<double>& spoke_weight() const { return weight_; }
  Eigen::Vector3d rest_edge(int k) const { return Eigen::Vector3d(rest_[3 * k], rest_[3 * k + 1], rest_[3 * k + 2]); }
  const Eigen::VectorXd& vertex_weights() const { return vertex_weight_; }
  double normalization() const { return normalization_; }  // N above
  const ArapConstraints& constraints() const { return constraints_; }
  // Both directed terms of edge ij involve x_i − x_j, so the global matrix has A_ij = −w_ij (W_i + W_j)
  // for spoke k = (i, j); this returns w_ij (W_i + W_j).
  double spoke_stiffness(int i, int k) const {
    return weight_[k] * (vertex_weight_(i) + vertex_weight_(neighbor_[k]));
  }
  // Row of vertex v in the free block A_ff (-1 for hard vertices and vertices in no face).
  int free_row(int v) const { return free_index_[v]; }
  int num_free() const { return num_free_; }
  // A_ff⁻¹ B with the stored factorization; B: #free by any number of columns.
  Eigen::MatrixXd solve_free(const Eigen::MatrixXd& B) const {
    if (num_free_ == 0) return Eigen::MatrixXd::Zero(0, B.cols());
    if (B.cols() == 3) return solve_three(B);  // positions: the one-traversal solve
    return factor_->solve(B);
  }

 private:
  using RowMatrix = Eigen::Matrix<double, Eigen::Dynamic, 3, Eigen::RowMajor>;
  using Factorization = Eigen::SimplicialLDLT<Eigen::SparseMatrix<double>, Eigen::Lower, Eigen::AMDOrdering<int>>;

  void build_cells(const Eigen::MatrixXd& V, const EdgeWeights& weights) {
    const int n = static_cast<int>(V.rows());
    start_.assign(n + 1, 0);
    for (Eigen::Index e = 0; e < weights.E.rows(); ++e) {
      ++start_[weights.E(e, 0) + 1];
      ++start_[weights.E(e, 1) + 1];
    }
    std::partial_sum(start_.begin(), start_.end(), start_.begin());
    neighbor_.assign(start_[n], 0);
    weight_.assign(start_[n], 0.0);
    rest_.assign(3 * static_cast<size_t>(start_[n]), 0.0);
    std::vector<int> fill(start_.begin(), start_.end() - 1);
    normalization_ = 0;
    cell_rest_.assign(n, 0.0);
    for (Eigen::Index e = 0; e < weights.E.rows(); ++e)
      for (int side = 0; side < 2; ++side) {
        const int i = weights.E(e, side), j = weights.E(e, 1 - side);
        const int k = fill[i]++;
        neighbor_[k] = j;
        weight_[k] = weights.w(e);
        const Eigen::Vector3d d = V.row(i) - V.row(j);
        for (int c = 0; c < 3; ++c) rest_[3 * k + c] = d(c);
        normalization_ += weights.w(e) * d.squaredNorm();
        cell_rest_[i] += weights.w(e) * d.squaredNorm();
      }
  }

  Status check_constraints(const ArapConstraints& c) const {
    const int n = num_vertices();
    std::vector<char> seen(n, 0);
    for (int v : c.hard) {
      if (v < 0 || v >= n)
        return make_error(ErrorCode::InvalidArgument, "arap: hard constraint on missing vertex " + std::to_string(v));
      if (seen[v]) return make_error(ErrorCode::InvalidArgument, "arap: vertex " + std::to_string(v) + " constrained twice");
      seen[v] = 1;
    }
    for (int v : c.soft) {
      if (v < 0 || v >= n)
        return make_error(ErrorCode::InvalidArgument, "arap: soft constraint on missing vertex " + std::to_string(v));
      if (seen[v]) return make_error(ErrorCode::InvalidArgument, "arap: vertex " + std::to_string(v) + " constrained twice");
      if (start_[v] == start_[v + 1])
        return make_error(ErrorCode::InvalidArgument, "arap: soft constraint on vertex " + std::to_string(v) + " which is in no face");
      seen[v] = 1;
    }
    if (c.soft_weight.size() != 0 && c.soft_weight.size() != static_cast<Eigen::Index>(c.soft.size()))
      return make_error(ErrorCode::InvalidArgument, "arap: soft_weight must have one entry per soft constraint");
    for (Eigen::Index k = 0; k < c.soft_weight.size(); ++k)
      if (!(c.soft_weight(k) > 0) || !std::isfinite(c.soft_weight(k)))
        return make_error(ErrorCode::InvalidArgument, "arap: soft weight " + std::to_string(k) + " must be positive and finite");
    // A component without any constraint can translate freely: the global matrix would be singular.
    std::vector<int> parent(n);
    std::iota(parent.begin(), parent.end(), 0);
    auto root = [&](int v) {
      while (parent[v] != v) v = parent[v] = parent[parent[v]];
      return v;
    };
    for (int i = 0; i < n; ++i)
      for (int k = start_[i]; k < start_[i + 1]; ++k) parent[root(i)] = root(neighbor_[k]);
    std::vector<char> anchored(n, 0);
    for (int i = 0; i < n; ++i)
      if (seen[i]) anchored[root(i)] = 1;
    for (int i = 0; i < n; ++i)
      if (start_[i] < start_[i + 1] && !anchored[root(i)])
        return make_error(ErrorCode::InvalidArgument, "arap: the connected component of vertex " +
                                                          std::to_string(i) + " has no constraint");
    return {};
  }

  Status factor() {
    const int n = num_vertices();
    is_hard_.assign(n, 0);
    for (int v : constraints_.hard) is_hard_[v] = 1;
    free_index_.assign(n, -1);
    num_free_ = 0;
    for (int i = 0; i < n; ++i)
      if (!is_hard_[i] && start_[i] < start_[i + 1]) free_index_[i] = num_free_++;
    active_cells_.clear();
    frozen_cells_.clear();
    for (int i = 0; i < n; ++i) {
      if (start_[i] == start_[i + 1]) continue;
      bool moves = free_index_[i] >= 0;
      for (int k = start_[i]; k < start_[i + 1] && !moves; ++k) moves = free_index_[neighbor_[k]] >= 0;
      (moves ? active_cells_ : frozen_cells_).push_back(i);
    }
    std::vector<Eigen::Triplet<double>> triplets;
    triplets.reserve(static_cast<size_t>(neighbor_.size()) + num_free_);
    std::vector<double> diagonal(n, 0.0);
    for (int i = 0; i < n; ++i) {
      const int row = free_index_[i];
      for (int k = start_[i]; k < start_[i + 1]; ++k) {
        const double stiffness = spoke_stiffness(i, k);
        diagonal[i] += stiffness;
        const int col = free_index_[neighbor_[k]];
        if (row >= 0 && col >= 0 && col < row) triplets.emplace_back(row, col, -stiffness);
      }
    }
    soft_beta_.assign(n, 0.0);
    for (size_t c = 0; c < constraints_.soft.size(); ++c) {
      const int v = constraints_.soft[c];
      soft_beta_[v] = diagonal[v] * (constraints_.soft_weight.size() ? constraints_.soft_weight(c) : 1.0);
    }
    for (int i = 0; i < n; ++i)
      if (free_index_[i] >= 0) triplets.emplace_back(free_index_[i], free_index_[i], diagonal[i] + soft_beta_[i]);
    Eigen::SparseMatrix<double> A(num_free_, num_free_);
    A.setFromTriplets(triplets.begin(), triplets.end());
    auto factorization = std::make_shared<Factorization>();
    if (num_free_ > 0) {
      factorization->compute(A);
      if (factorization->info() != Eigen::Success)
        return make_error(ErrorCode::Numerical, "arap: factoring the global matrix failed");
    }
    factor_ = factorization;
    return {};
  }

  // x = A⁻¹ b for the three coordinate columns at once: P, L, D, Lᵀ, P⁻¹ of the LDLT, traversing
  // L once instead of once per column (the solve is memory bound, so this is about 2× faster).
  RowMatrix solve_three(const RowMatrix& b) const {
    RowMatrix x = factor_->permutationP() * b;
    const Eigen::SparseMatrix<double>& L = factor_->matrixL().nestedExpression();
    const Eigen::VectorXd& D = factor_->vectorD();
    const int n = static_cast<int>(L.cols());
    for (int j = 0; j < n; ++j) {
      const Eigen::RowVector3d xj = x.row(j);
      for (Eigen::SparseMatrix<double>::InnerIterator it(L, j); it; ++it)
        if (it.row() > j) x.row(it.row()) -= it.value() * xj;
    }
    for (int j = 0; j < n; ++j) x.row(j) /= D(j);
    for (int j = n - 1; j >= 0; --j) {
      Eigen::RowVector3d xj = x.row(j);
      for (Eigen::SparseMatrix<double>::InnerIterator it(L, j); it; ++it)
        if (it.row() > j) xj -= it.value() * x.row(it.row());
      x.row(j) = xj;
    }
    return factor_->permutationPinv() * x;
  }

  // Fits every R_i to X (the local step) and returns the normalized energy E(X, R); objective: with
  // the soft and pose terms (false: the plain ARAP energy, rotations fitted to it alone). When rhs is
  // given it also fills the free rows of the next global step's right-hand side
  //   b_i = Σ_j w_ij (W_i R_i + W_j R_j)(p_i − p_j).
  // With `cells`, only those cells (and their share of E) are visited.
  double local_step(const RowMatrix& X, const RowMatrix& soft_rows, std::vector<Eigen::Matrix3d>& R,
                    RowMatrix* rhs, bool objective = true, const std::vector<char>* fixed_rotation = nullptr,
                    const std::vector<int>* cells = nullptr) const {
    const int count = cells ? static_cast<int>(cells->size()) : num_vertices();
    for (int c = 0; c < count; ++c) {
      const int i = cells ? (*cells)[c] : c;
      if (start_[i] == start_[i + 1] || (fixed_rotation && (*fixed_rotation)[i])) continue;
      Eigen::Matrix3d S = Eigen::Matrix3d::Zero();
      const Eigen::Vector3d xi = X.row(i).transpose();
      for (int k = start_[i]; k < start_[i + 1]; ++k) {
        const Eigen::Vector3d d = xi - X.row(neighbor_[k]).transpose();
        S.noalias() += (weight_[k] * d) * Eigen::Map<const Eigen::RowVector3d>(&rest_[3 * k]);
      }
      // The pose term adds λ c_i I to the covariance: argmax tr(Rᵀ(S + λ c_i I)) minimizes both.
      if (objective && pose_weight_[i] > 0) S.diagonal().array() += pose_weight_[i] * cell_rest_[i];
      R[i] = closest_rotation_near(S, R[i]);  // R holds the previous step's rotations
    }
    double energy = 0;
    for (int c = 0; c < count; ++c) {
      const int i = cells ? (*cells)[c] : c;
      const int row = free_index_[i];
      const Eigen::Vector3d xi = X.row(i).transpose();
      Eigen::Vector3d b = Eigen::Vector3d::Zero();
      double cell = 0;
      for (int k = start_[i]; k < start_[i + 1]; ++k) {
        const int j = neighbor_[k];
        const Eigen::Map<const Eigen::Vector3d> e(&rest_[3 * k]);
        const Eigen::Vector3d Re = R[i] * e;
        cell += weight_[k] * (xi - X.row(j).transpose() - Re).squaredNorm();
        if (row >= 0) b += weight_[k] * (vertex_weight_(i) * Re + vertex_weight_(j) * (R[j] * e));
      }
      if (objective && pose_weight_[i] > 0)
        cell += pose_weight_[i] * cell_rest_[i] * (R[i] - Eigen::Matrix3d::Identity()).squaredNorm();
      energy += vertex_weight_(i) * cell;
      if (objective && soft_beta_[i] > 0) energy += soft_beta_[i] * (X.row(i) - soft_rows.row(i)).squaredNorm();
      if (rhs && row >= 0) rhs->row(row) = b.transpose();
    }
    return energy / normalization_;
  }

  ArapOptions options_;
  Eigen::VectorXd vertex_weight_;
  std::vector<double> pose_weight_;  // λ_i per cell
  bool has_pose_ = false;
  std::vector<int> start_, neighbor_;
  std::vector<double> weight_, rest_;
  double normalization_ = 1;
  std::vector<double> cell_rest_;
  ArapConstraints constraints_;
  std::vector<char> is_hard_;
  std::vector<int> free_index_;
  int num_free_ = 0;
  std::vector<int> active_cells_, frozen_cells_;  // cells with a free vertex among them and their neighbours; the rest
  std::vector<double> soft_beta_;
  std::shared_ptr<const Factorization> factor_;
};

// One call: precompute and solve from the rest pose (with the hard vertices already moved).
// hard: vertex ids, hard_positions: #hard by 3, vertex_weights: #V (empty = 1).
inline Expected<ArapResult> arap_deform(const Eigen::MatrixXd& V, const Eigen::MatrixXi& F,
                                        const std::vector<int>& hard, const Eigen::MatrixXd& hard_positions,
                                        const Eigen::VectorXd& vertex_weights = Eigen::VectorXd(),
                                        const ArapOptions& options = {}) {
  ArapConstraints constraints;
  constraints.hard = hard;
  ICOMP_TRY_ASSIGN(const ArapSolver solver, ArapSolver::precompute(V, F, constraints, vertex_weights, options));
  return solver.solve(hard_positions, V);
}

}  // namespace icomp
