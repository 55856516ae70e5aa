// §5.1 initial common edge loop: K common vertices V_c and per-mesh arclength parameters t[m,k] on
// each individual loop minimizing λ·E_def + (1 − λ)·E_reg under the cyclic order t[m,k] < t[m,k+1],
// solved with optim/interior_point.hpp (the paper uses IPOPT).
#pragma once

#include <Eigen/Core>
#include <Eigen/SparseCholesky>
#include <Eigen/SparseCore>

#include <algorithm>
#include <cmath>
#include <memory>
#include <string>
#include <vector>

#include "icomp/core/cyclic_tridiagonal.hpp"
#include "icomp/core/error.hpp"
#include "icomp/optim/interior_point.hpp"

namespace icomp {

struct CommonLoopOptions {
  int K = 0;                  // common loop vertices; 0 = median individual loop vertex count, clamped below
  int auto_K_min = 8, auto_K_max = 128;
  double lambda = 0.9;        // §5.1 weight of E_def against E_reg
  // The strict order t[m,k] < t[m,k+1] is imposed as increments >= min_increment_fraction / K.
  double min_increment_fraction = 0.01;
  int max_rounds = 50;        // segment-switching rounds (see initial_common_loop)
  int free_phase_iterations = 30;  // first solve, with segments following t (0 = skip)
  // Segment-switch moves after the rounds (see segment_switch_moves): parameters within this
  // fraction of a segment end are tried on the neighbouring segment (0 = none). They lower the
  // energy by 0.4–1.7 % on FourLeg's borders, to or below IPOPT's optimum (bench_optim_ipopt).
  double switch_band = 0.25;
  int max_switch_passes = 20;
  // A move is kept only when it lowers the energy by more than this fraction: any kept move costs
  // a second sweep of rounds (as long as the first on bench_optim_ipopt's M=8 K=128), and gains
  // below it change the loops imperceptibly (there, 2 moves of 4e-6 each; FourLeg's are ~1e-4).
  double switch_min_gain = 1e-5;
  // How the Hessian's mean coupling, which links every pair of meshes at every common vertex, joins
  // the KKT solves: as sparse entries (a factorization grows about as K·M³), or as a low-rank term
  // of 3K columns by the Woodbury identity (about as M·K²). Auto takes the low-rank term from
  // M² ≥ kLowRankMeshesSquaredPerVertex·K on, where it is measured no slower (docs/benchmarks.md).
  enum class MeanCoupling { Auto, Sparse, LowRank } mean_coupling = MeanCoupling::Auto;
  // A tight KKT tolerance drives mu low enough that every active segment end is seen as one.
  InteriorPointOptions solver = tight_solver_options();

  static InteriorPointOptions tight_solver_options() {
    InteriorPointOptions o;
    o.tolerance = 1e-10;
    return o;
  }
};

struct CommonLoop {
  Eigen::MatrixXd V_c;                // K by 3, centroid = mean centroid of the x[m]
  std::vector<Eigen::VectorXd> t;     // per mesh K parameters in [0, 1), cyclically increasing from k = 0
  std::vector<Eigen::MatrixXd> x;     // per mesh K by 3, x[m].row(k) = L_m(t[m][k])
  double E_def = 0, E_reg = 0, energy = 0;  // energy = λ·E_def + (1 − λ)·E_reg
  int iterations = 0;                 // interior-point iterations over all rounds
  int rounds = 0;
  int switch_moves = 0;               // segment-switch moves kept (see CommonLoopOptions::switch_band)
  SolverStatus status = SolverStatus::NumericalTrouble;
};

namespace common_loop_detail {

// A closed polyline parameterized by normalized arclength t (period 1); segment q ∈ ℤ is segment
// q mod n of the loop on the period floor(q / n).
struct ArclengthLoop {
  Eigen::MatrixXd V;        // n by 3, no zero-length edges
  std::vector<double> s;    // n + 1 cumulative normalized arclengths, s[0] = 0, s[n] = 1
  std::vector<Eigen::Vector3d> tangents;  // per edge: its direction scaled by the loop length
  double length = 0;
  double input_start = 0;   // parameter of the input's vertex 0 (where the caller's t = 0 is)

  int n() const { return static_cast<int>(V.rows()); }
  int segment_of(double t) const {
    const double w = std::floor(t), frac = t - w;
    int i = static_cast<int>(std::upper_bound(s.begin(), s.end(), frac) - s.begin()) - 1;
    i = std::min(std::max(i, 0), n() - 1);
    return static_cast<int>(w) * n() + i;
  }
  double segment_start(int q) const { return floor_div(q) + s[mod(q)]; }
  double segment_end(int q) const { return floor_div(q) + s[mod(q) + 1]; }
  // dx/dt on segment q: the edge direction scaled by the loop length.
  const Eigen::Vector3d& tangent(int q) const { return tangents[mod(q)]; }
  // The point at t, extended linearly beyond segment q's ends.
  Eigen::Vector3d point(double t, int q) const {
    return V.row(mod(q)).transpose() + (t - segment_start(q)) * tangent(q);
  }
  int mod(int q) const { return ((q % n()) + n()) % n(); }
  int floor_div(int q) const { return (q - mod(q)) / n(); }
};

// Drops repeated consecutive vertices; fails for fewer than 3 distinct vertices or zero length.
inline Expected<ArclengthLoop> make_arclength_loop(const Eigen::MatrixXd& L, int index) {
  const std::string name = "common loop: loop " + std::to_string(index);
  if (L.cols() != 3) return make_error(ErrorCode::InvalidArgument, name + " must have 3 columns");
  if (L.rows() < 3) return make_error(ErrorCode::InvalidArgument, name + " has fewer than 3 vertices");
  if (!L.allFinite()) return make_error(ErrorCode::InvalidArgument, name + " has non-finite coordinates");
  double extent = 0;
  for (Eigen::Index i = 0; i < L.rows(); ++i) extent = std::max(extent, (L.row(i) - L.row(0)).norm());
  std::vector<Eigen::Index> keep;
  for (Eigen::Index i = 0; i < L.rows(); ++i) {
    const Eigen::Index prev = keep.empty() ? -1 : keep.back();
    if (prev < 0 || (L.row(i) - L.row(prev)).norm() > 1e-12 * extent) keep.push_back(i);
  }
  while (keep.size() > 1 && (L.row(keep.back()) - L.row(keep.front())).norm() <= 1e-12 * extent) keep.pop_back();
  if (!(extent > 0)) return make_error(ErrorCode::InvalidArgument, name + " is degenerate (zero length)");
  if (keep.size() < 3) return make_error(ErrorCode::InvalidArgument, name + " has fewer than 3 distinct vertices");
  // Start at the lexicographically largest vertex, so the parameterization (and everything after
  // it) does not depend on where the input's vertex order starts.
  const int n = static_cast<int>(keep.size());
  int first = 0;
  for (int i = 1; i < n; ++i) {
    const Eigen::Vector3d p = L.row(keep[i]), b = L.row(keep[first]);
    if (std::lexicographical_compare(b.data(), b.data() + 3, p.data(), p.data() + 3)) first = i;
  }
  ArclengthLoop a;
  a.V.resize(n, 3);
  for (int i = 0; i < n; ++i) a.V.row(i) = L.row(keep[(first + i) % n]);
  a.s.assign(n + 1, 0.0);
  for (int i = 0; i < n; ++i) a.s[i + 1] = a.s[i] + (a.V.row((i + 1) % n) - a.V.row(i)).norm();
  a.length = a.s[n];
  for (double& v : a.s) v /= a.length;
  a.s[n] = 1.0;
  for (int i = 0; i < n; ++i) {
    const Eigen::Vector3d e = a.V.row((i + 1) % n) - a.V.row(i);
    a.tangents.push_back(e * (a.length / e.norm()));
  }
  a.input_start = a.s[(n - first) % n];
  return a;
}

// The §5.1 energies for a fixed segment choice per parameter; V_c is eliminated (for fixed T its
// optimum is v_k = mean_m x[m,k], which also fixes the translation gauge).
class Energy {
 public:
  Energy(std::vector<ArclengthLoop> loops, int K, double lambda)
      : loops_(std::move(loops)), M_(static_cast<int>(loops_.size())), K_(K), lambda_(lambda) {
    double longest = 0;
    for (const auto& l : loops_) longest = std::max(longest, l.length);
    P_ = longest * longest;
  }

  int M() const { return M_; }
  int K() const { return K_; }
  int var(int m, int k) const { return m * K_ + ((k % K_) + K_) % K_; }
  const ArclengthLoop& loop(int m) const { return loops_[m]; }
  std::vector<int> segment;  // per variable, the segment q its point lies on
  void assign_segments(const Eigen::VectorXd& t) {
    segment.resize(t.size());
    for (Eigen::Index i = 0; i < t.size(); ++i) segment[i] = loops_[i / K_].segment_of(t[i]);
  }

  Eigen::MatrixXd points(const Eigen::VectorXd& t, int m) const {
    Eigen::MatrixXd X(K_, 3);
    for (int k = 0; k < K_; ++k) X.row(k) = loops_[m].point(t[var(m, k)], segment[var(m, k)]).transpose();
    return X;
  }
  Eigen::MatrixXd common_vertices(const Eigen::VectorXd& t) const {
    Eigen::MatrixXd V = Eigen::MatrixXd::Zero(K_, 3);
    for (int m = 0; m < M_; ++m) V += points(t, m);
    return V / M_;
  }
  // Increment δ[m,k] = t[m,k+1] − t[m,k], with the closing one through the period.
  double increment(const Eigen::VectorXd& t, int m, int k) const { return cyclic_increment(t.data() + var(m, 0), K_, k); }
  // The same on one loop's K parameters t_m.
  static double cyclic_increment(const double* t_m, int K, int k) {
    return k + 1 < K ? t_m[k + 1] - t_m[k] : t_m[0] + 1 - t_m[K - 1];
  }

  // Residuals r[m](k) = ((x[m,k+1] − v_{k+1}) − (x[m,k] − v_k)) / √P, each K by 3.
  std::vector<Eigen::MatrixXd> residuals(const Eigen::VectorXd& t) const {
    const Eigen::MatrixXd V = common_vertices(t);
    std::vector<Eigen::MatrixXd> r(M_);
    for (int m = 0; m < M_; ++m) {
      const Eigen::MatrixXd Y = points(t, m) - V;
      r[m].resize(K_, 3);
      for (int k = 0; k < K_; ++k) r[m].row(k) = (Y.row((k + 1) % K_) - Y.row(k)) / std::sqrt(P_);
    }
    return r;
  }
  double E_def(const Eigen::VectorXd& t) const {
    double e = 0;
    for (const auto& r : residuals(t)) e += r.squaredNorm();
    return e;
  }
  double E_reg(const Eigen::VectorXd& t) const {
    double e = 0;
    for (int m = 0; m < M_; ++m)
      for (int k = 0; k < K_; ++k) e += std::pow(increment(t, m, k) - 1.0 / K_, 2);
    return e;
  }
  double value(const Eigen::VectorXd& t) const { return lambda_ * E_def(t) + (1 - lambda_) * E_reg(t); }
  double lambda() const { return lambda_; }
  double P() const { return P_; }  // squared length of the longest loop (E_def's normalization)

  // ∂/∂t[m,k] of the energy, using tangent(m, k) as dx[m,k]/dt (the assigned segment's by default),
  // from loop m's residuals r_m alone: since Σ_m (δ_mm' − 1/M) r[m,k] = r[m',k],
  // ∂E_def/∂t[m,k] = 2 τ[m,k]·(r[m,k−1] − r[m,k]) / √P.
  double partial(const Eigen::MatrixXd& r_m, const Eigen::VectorXd& t, int m, int k,
                 const Eigen::Vector3d& tangent) const {
    const double def = 2 * tangent.dot((r_m.row((k + K_ - 1) % K_) - r_m.row(k)).transpose()) / std::sqrt(P_);
    const double reg = 2 * (increment(t, m, (k + K_ - 1) % K_) - 1.0 / K_) - 2 * (increment(t, m, k) - 1.0 / K_);
    return lambda_ * def + (1 - lambda_) * reg;
  }
  Eigen::VectorXd gradient(const Eigen::VectorXd& t) const {
    const auto r = residuals(t);
    Eigen::VectorXd g(M_ * K_);
    for (int m = 0; m < M_; ++m)
      for (int k = 0; k < K_; ++k) g[var(m, k)] = partial(r[m], t, m, k, loops_[m].tangent(segment[var(m, k)]));
    return g;
  }
  // The K×K block of hessian() for loop m's parameters, without forming the rest: x[m,k] moves v_k
  // by 1/M of its step, so Σ_m' (δ_mm' − 1/M)² = (M − 1)/M scales loop m's own cyclic second
  // differences τ_j·τ_l; E_reg adds its cyclic Laplacian. Both couple only cyclic neighbours.
  SymmetricCyclicTridiagonal loop_hessian(int m) const {
    const double w = 2 * lambda_ / P_ * (M_ - 1.0) / M_;
    SymmetricCyclicTridiagonal H(K_);
    for (int k = 0; k < K_; ++k) {
      const Eigen::Vector3d& a = loops_[m].tangent(segment[var(m, k)]);
      const Eigen::Vector3d& b = loops_[m].tangent(segment[var(m, (k + 1) % K_)]);
      H.diagonal[k] = 2 * w * a.squaredNorm() + 4 * (1 - lambda_);
      H.off[k] = -w * a.dot(b) - 2 * (1 - lambda_);
    }
    return H;
  }

  // Exact for a fixed segment choice (x is then affine in t): λ·2JᵀJ + (1 − λ)·2·(cyclic Laplacian),
  // assembled entry by entry. Residual k of loop m changes by Σ_m' (δ_mm' − 1/M)(τ[m',k+1] dt[m',k+1] −
  // τ[m',k] dt[m',k]) / √P, and Σ_m (δ_mm' − 1/M)(δ_mm'' − 1/M) = δ_m'm'' − 1/M, so JᵀJ couples
  // (m',j) with (m'',j) by 2 c τ[m',j]·τ[m'',j] and with (m'',j+1) by −c τ[m',j]·τ[m'',j+1],
  // c = (δ_m'm'' − 1/M) / P.
  // Without mean_coupling, the (a == b) blocks alone (−1/M left out of c): the rest is
  // mean_coupling_low_rank's term.
  Eigen::SparseMatrix<double> hessian(bool mean_coupling = true) const {
    const int n = M_ * K_;
    std::vector<Eigen::Triplet<double>> entries;
    entries.reserve(static_cast<size_t>(3) * (mean_coupling ? M_ : 1) * M_ * K_ + 3 * n);
    for (int a = 0; a < M_; ++a)
      for (int b = mean_coupling ? 0 : a; b < (mean_coupling ? M_ : a + 1); ++b) {
        const double c = 2 * lambda_ * ((a == b) - (mean_coupling ? 1.0 / M_ : 0.0)) / P_;
        for (int j = 0; j < K_; ++j) {
          const Eigen::Vector3d& ta = loops_[a].tangent(segment[var(a, j)]);
          const double same = 2 * c * ta.dot(loops_[b].tangent(segment[var(b, j)]));
          const double next = -c * ta.dot(loops_[b].tangent(segment[var(b, j + 1)]));
          entries.emplace_back(var(a, j), var(b, j), same);
          entries.emplace_back(var(a, j), var(b, j + 1), next);
          entries.emplace_back(var(b, j + 1), var(a, j), next);
        }
      }
    for (int m = 0; m < M_; ++m)
      for (int k = 0; k < K_; ++k) {
        entries.emplace_back(var(m, k), var(m, k), 4 * (1 - lambda_));
        entries.emplace_back(var(m, k), var(m, k + 1), -2 * (1 - lambda_));
        entries.emplace_back(var(m, k + 1), var(m, k), -2 * (1 - lambda_));
      }
    Eigen::SparseMatrix<double> H(n, n);
    H.setFromTriplets(entries.begin(), entries.end());
    return H;
  }

  // The −1/M part of hessian() as U·C·Uᵀ, C = c'·I with c' = −2λ/(P·M): with g_j = Σ_m τ[m,j] dt[m,j]
  // (3 numbers per j), that part's quadratic form is c'·Σ_j ‖g_{j+1} − g_j‖², so column (j, d) of U
  // is the row of g_{j+1,d} − g_{j,d}: 3K columns, however many meshes. Returns C⁻¹ for sigma.
  Eigen::MatrixXd mean_coupling_low_rank(double sigma, Eigen::MatrixXd& U) const {
    U.setZero(static_cast<Eigen::Index>(M_) * K_, 3 * K_);
    for (int m = 0; m < M_; ++m)
      for (int j = 0; j < K_; ++j) {
        const Eigen::Vector3d& here = loops_[m].tangent(segment[var(m, j)]);
        const Eigen::Vector3d& next = loops_[m].tangent(segment[var(m, j + 1)]);
        for (int d = 0; d < 3; ++d) {
          U(var(m, j + 1), 3 * j + d) += next[d];
          U(var(m, j), 3 * j + d) -= here[d];
        }
      }
    const double c = -2 * lambda_ / (P_ * M_);
    return Eigen::MatrixXd::Identity(3 * K_, 3 * K_) / (sigma * c);
  }

 private:
  std::vector<ArclengthLoop> loops_;
  int M_, K_;
  double lambda_, P_ = 1;
};

// Uniform parameters from each loop's start (its lexicographically largest vertex); loops after
// the first are shifted by the best of 4K cyclic offsets against the first (centroids removed),
// which fixes each closed loop's free start before the solve.
inline Eigen::VectorXd initial_parameters(const Energy& e) {
  const int M = e.M(), K = e.K();
  Eigen::VectorXd t(M * K);
  auto sample = [&](int m, double start) {
    Eigen::MatrixXd X(K, 3);
    for (int k = 0; k < K; ++k) {
      const double tk = start + static_cast<double>(k) / K;
      X.row(k) = e.loop(m).point(tk, e.loop(m).segment_of(tk)).transpose();
    }
    return Eigen::MatrixXd(X.rowwise() - X.colwise().mean());
  };
  const Eigen::MatrixXd ref = sample(0, 0.0);
  for (int m = 0; m < M; ++m) {
    double start = 0, best = INFINITY;
    for (int j = 0; m > 0 && j < 4 * K; ++j) {
      const double d = (sample(m, j / (4.0 * K)) - ref).squaredNorm();
      if (d < best) {
        best = d;
        start = j / (4.0 * K);
      }
    }
    for (int k = 0; k < K; ++k) t[m * K + k] = start + static_cast<double>(k) / K;
  }
  return t;
}

// The §5.1 NLP. With fixed_segments, parameters are bounded to their current segments and every
// callback is smooth (one round); otherwise each evaluation re-assigns the segments from t, the
// piecewise-smooth problem as the paper states it, with the segment tangents as derivatives.
// low_rank: the Hessian's mean coupling given as hessian_low_rank (Energy::mean_coupling_low_rank),
// for many meshes: the KKT matrix's sparse part then has no block coupling every pair of meshes.
inline NlpProblem common_loop_problem(const std::shared_ptr<Energy>& e, double epsilon, bool fixed_segments, bool low_rank = false) {
  const int M = e->M(), K = e->K(), n = M * K;
  NlpProblem p;
  p.num_variables = n;
  if (fixed_segments) {
    p.x_lower.resize(n);
    p.x_upper.resize(n);
    for (int i = 0; i < n; ++i) {
      const int m = i / K;
      p.x_lower[i] = e->loop(m).segment_start(e->segment[i]);
      p.x_upper[i] = e->loop(m).segment_end(e->segment[i]);
    }
  }
  p.g_lower = Eigen::VectorXd::Constant(n, epsilon);
  p.g_upper = Eigen::VectorXd::Constant(n, INFINITY);
  for (int m = 0; m < M; ++m) p.g_lower[m * K + K - 1] = epsilon - 1;
  auto follow = [e, fixed_segments](const Eigen::VectorXd& t) {
    if (!fixed_segments) e->assign_segments(t);
  };
  p.objective = [e, follow](const Eigen::VectorXd& t, double& f) {
    follow(t);
    f = e->value(t);
    return std::isfinite(f);
  };
  p.gradient = [e, follow](const Eigen::VectorXd& t, Eigen::VectorXd& g) {
    follow(t);
    g = e->gradient(t);
    return true;
  };
  // Row (m,k): t[m,k+1] − t[m,k] >= ε, and for k = K−1: t[m,0] − t[m,K−1] >= ε − 1.
  p.constraints = [e](const Eigen::VectorXd& t, Eigen::VectorXd& g) {
    const int M = e->M(), K = e->K();
    g.resize(M * K);
    for (int m = 0; m < M; ++m)
      for (int k = 0; k < K; ++k) g[m * K + k] = t[e->var(m, k + 1)] - t[e->var(m, k)];
    return true;
  };
  p.jacobian = [e](const Eigen::VectorXd&, Eigen::SparseMatrix<double>& J) {
    const int M = e->M(), K = e->K();
    std::vector<Eigen::Triplet<double>> tr;
    for (int m = 0; m < M; ++m)
      for (int k = 0; k < K; ++k) {
        tr.emplace_back(m * K + k, e->var(m, k + 1), 1.0);
        tr.emplace_back(m * K + k, e->var(m, k), -1.0);
      }
    J.resize(M * K, M * K);
    J.setFromTriplets(tr.begin(), tr.end());
    return true;
  };
  if (fixed_segments) {
    // Constant while the segments are fixed: built once per round.
    auto hessian = std::make_shared<const Eigen::SparseMatrix<double>>(e->hessian(!low_rank));
    p.hessian = [hessian](const Eigen::VectorXd&, double sigma, const Eigen::VectorXd&, Eigen::SparseMatrix<double>& H) {
      H = sigma * *hessian;
      return true;
    };
    if (low_rank) {
      auto U = std::make_shared<Eigen::MatrixXd>();
      const Eigen::MatrixXd C_inverse = e->mean_coupling_low_rank(1.0, *U);
      p.hessian_low_rank = [U, C_inverse](const Eigen::VectorXd&, double sigma, const Eigen::VectorXd&, Eigen::MatrixXd& u,
                                          Eigen::MatrixXd& c_inverse) {
        u = *U;
        c_inverse = C_inverse / sigma;
        return true;
      };
    }
  } else {
    p.hessian = [e, follow, low_rank](const Eigen::VectorXd& t, double sigma, const Eigen::VectorXd&, Eigen::SparseMatrix<double>& H) {
      follow(t);
      H = sigma * e->hessian(!low_rank);
      return true;
    };
    if (low_rank)
      p.hessian_low_rank = [e, follow](const Eigen::VectorXd& t, double sigma, const Eigen::VectorXd&, Eigen::MatrixXd& U,
                                       Eigen::MatrixXd& C_inverse) {
        follow(t);
        C_inverse = e->mean_coupling_low_rank(sigma, U);
        return true;
      };
  }
  return p;
}

struct Setup {
  std::shared_ptr<Energy> energy;
  Eigen::VectorXd t0;
  double epsilon = 0;
};

inline Expected<Setup> setup(const std::vector<Eigen::MatrixXd>& loops, const CommonLoopOptions& o) {
  if (loops.empty()) return make_error(ErrorCode::InvalidArgument, "common loop: no loops given");
  if (!(o.lambda >= 0 && o.lambda <= 1)) return make_error(ErrorCode::InvalidArgument, "common loop: lambda must be in [0, 1]");
  if (!(o.min_increment_fraction > 0 && o.min_increment_fraction < 1))
    return make_error(ErrorCode::InvalidArgument, "common loop: min_increment_fraction must be in (0, 1)");
  std::vector<ArclengthLoop> a;
  std::vector<int> counts;
  for (size_t m = 0; m < loops.size(); ++m) {
    ICOMP_TRY_ASSIGN(ArclengthLoop l, make_arclength_loop(loops[m], static_cast<int>(m)));
    counts.push_back(l.n());
    a.push_back(std::move(l));
  }
  int K = o.K;
  if (K == 0) {
    std::sort(counts.begin(), counts.end());
    K = std::min(std::max(counts[counts.size() / 2], o.auto_K_min), o.auto_K_max);
  }
  if (K < 3) return make_error(ErrorCode::InvalidArgument, "common loop: K = " + std::to_string(K) + " is too small (need >= 3)");
  Setup s;
  s.energy = std::make_shared<Energy>(std::move(a), K, o.lambda);
  s.epsilon = o.min_increment_fraction / K;
  s.t0 = initial_parameters(*s.energy);
  s.energy->assign_segments(s.t0);
  return s;
}

// Moves parameter i from the end of its segment into the next one in `direction` (±1) and on,
// segment by segment, to the minimum of the energy along t_i alone (a convex quadratic on each
// segment), within its neighbours' order limits; so one round can cross several segments.
inline void slide(Energy& e, Eigen::VectorXd& t, int i, int direction, double epsilon) {
  const int K = e.K(), m = i / K, k = i % K;
  const ArclengthLoop& loop = e.loop(m);
  const double limit = direction > 0 ? (k + 1 < K ? t[e.var(m, k + 1)] : t[e.var(m, 0)] + 1) - epsilon
                                     : (k > 0 ? t[e.var(m, k - 1)] : t[e.var(m, K - 1)] - 1) + epsilon;
  // Energy derivative along +t at t_i = v on segment q, times the direction (< 0: keep going).
  auto slope = [&](double v, int q) {
    const double keep_t = t[i];
    const int keep_q = e.segment[i];
    t[i] = v;
    e.segment[i] = q;
    const double d = direction * e.partial(e.residuals(t)[m], t, m, k, loop.tangent(q));
    t[i] = keep_t;
    e.segment[i] = keep_q;
    return d;
  };
  int q = e.segment[i] + direction;
  double v = direction > 0 ? loop.segment_start(q) : loop.segment_end(q);
  for (int steps = 0; steps < loop.n(); ++steps) {
    const double near = v;
    const double seg_far = direction > 0 ? loop.segment_end(q) : loop.segment_start(q);
    const bool blocked = direction > 0 ? limit <= seg_far : limit >= seg_far;
    const double far = blocked ? limit : seg_far;
    if ((far - near) * direction <= 0) break;  // the neighbour leaves no room in this segment
    const double d_near = slope(near, q);
    if (d_near >= 0) break;
    const double d_far = slope(far, q);
    if (d_far >= 0) {
      v = near + (far - near) * d_near / (d_near - d_far);  // zero of the linear derivative
      break;
    }
    v = far;
    if (blocked) break;
    q += direction;
  }
  t[i] = v;
  e.segment[i] = q;
}

// True when every loop's parameters are finite and increase strictly within one period, the
// order the correspondence needs; a solve that stopped early may hand back a point that is not.
inline bool parameters_ordered(const Energy& e, const Eigen::VectorXd& t) {
  if (!t.allFinite()) return false;
  for (int m = 0; m < e.M(); ++m) {
    for (int k = 0; k + 1 < e.K(); ++k)
      if (!(t[e.var(m, k + 1)] > t[e.var(m, k)])) return false;
    if (!(t[e.var(m, 0)] + 1 > t[e.var(m, e.K() - 1)])) return false;
  }
  return true;
}

// The energy after loop m's parameters change from `before` (its K parameters at t) to those in x
// (same segments), in O(K) from loop m's residuals r_m at t: with c = D(x_m(x) − x_m(t)) / √P (D the
// cyclic difference), every other loop's residual moves by −c/M and loop m's by c(1 − 1/M); since
// Σ_m' r[m'] = 0 the change of E_def is 2⟨r_m, c⟩ + |c|²(M − 1)/M.
inline double energy_after_loop_change(const Energy& e, const Eigen::MatrixXd& r_m, double energy,
                                       const Eigen::VectorXd& before, const Eigen::VectorXd& x, int m) {
  const int K = e.K(), M = e.M();
  Eigen::MatrixXd delta(K, 3);
  for (int k = 0; k < K; ++k) {
    const int i = e.var(m, k), q = e.segment[i];
    delta.row(k) = (e.loop(m).point(x[i], q) - e.loop(m).point(before[k], q)).transpose();
  }
  double def = 0, reg = 0;
  for (int k = 0; k < K; ++k) {
    const Eigen::RowVector3d c = (delta.row((k + 1) % K) - delta.row(k)) / std::sqrt(e.P());
    def += 2 * r_m.row(k).dot(c) + c.squaredNorm() * (M - 1.0) / M;
    reg += std::pow(e.increment(x, m, k) - 1.0 / K, 2) - std::pow(Energy::cyclic_increment(before.data(), K, k) - 1.0 / K, 2);
  }
  return energy + e.lambda() * def + (1 - e.lambda()) * reg;
}

// Loop m's residuals after its point k moves by `shift` (the others fixed): v_k moves by shift/M,
// so rows k − 1 and k of r_m change by ±shift(1 − 1/M)/√P.
inline void shift_loop_residuals(const Energy& e, Eigen::MatrixXd& r_m, int k, const Eigen::Vector3d& shift) {
  const int K = e.K();
  const Eigen::RowVector3d d = shift.transpose() * ((1 - 1.0 / e.M()) / std::sqrt(e.P()));
  r_m.row((k + K - 1) % K) += d;
  r_m.row(k) -= d;
}

// One Newton step on loop m's K parameters alone (the others fixed) under the current segments,
// clamped into those segments and to the order (increments >= epsilon), halved up to 4 times;
// true (and t's loop m, `energy` updated) when the energy drops below `energy`, the energy at t;
// otherwise t is left as it was. r_m: loop m's residuals at t. O(K): the block is cyclic
// tridiagonal, and only loop m's slice of t is read, written and restored.
inline bool loop_newton_step(const Energy& e, const Eigen::MatrixXd& r_m, Eigen::VectorXd& t, int m,
                             double epsilon, double& energy) {
  const int K = e.K();
  Eigen::VectorXd g(K);
  for (int k = 0; k < K; ++k) g[k] = e.partial(r_m, t, m, k, e.loop(m).tangent(e.segment[e.var(m, k)]));
  const Eigen::VectorXd step = -e.loop_hessian(m).solve(g);
  if (!step.allFinite()) return false;
  const Eigen::VectorXd before = t.segment(e.var(m, 0), K);
  for (double a = 1; a >= 1.0 / 16; a /= 2) {
    for (int k = 0; k < K; ++k) {
      const int i = e.var(m, k), q = e.segment[i];
      t[i] = std::min(std::max(before[k] + a * step[k], e.loop(m).segment_start(q)), e.loop(m).segment_end(q));
    }
    bool ordered = true;
    for (int k = 0; k < K && ordered; ++k) ordered = e.increment(t, m, k) >= epsilon;
    if (!ordered) continue;
    const double v = energy_after_loop_change(e, r_m, energy, before, t, m);
    if (v < energy) {
      energy = v;
      return true;
    }
  }
  t.segment(e.var(m, 0), K) = before;
  return false;
}

// Moves the fixed-segment rounds cannot see. Their stopping rule lets one parameter at a segment
// end slide on alone; on coarse loops the energy can still drop when several parameters of one loop
// cross vertices together (FourLeg's earhorn.right|head: IPOPT ended 0.8 % lower by moving four
// parameters of one loop into their next segments). Each parameter within `band` of a segment end
// is put on the neighbouring segment at their shared vertex, then its loop takes one Newton step
// (loop_newton_step); the move is kept when the piecewise energy, evaluated exactly, drops by more
// than the fraction `min_gain`. Each candidate is screened in O(K) (loop m's slice of one scratch
// copy of t, changed and restored in place; the residuals at t); only a move that passes is checked
// on the whole energy, O(MK).
// Passes repeat until one keeps nothing. Returns the number of moves kept; t stays ordered and
// e's segments match it.
inline int segment_switch_moves(Energy& e, Eigen::VectorXd& t, double epsilon, double band, double min_gain,
                                int max_passes) {
  const int K = e.K(), n = e.M() * K;
  e.assign_segments(t);
  double energy = e.value(t);
  std::vector<Eigen::MatrixXd> r = e.residuals(t);
  Eigen::VectorXd x = t;  // equals t outside the candidate's loop
  int kept = 0;
  for (int pass = 0; pass < max_passes; ++pass) {
    int kept_this_pass = 0;
    for (int i = 0; i < n; ++i) {
      const int m = i / K, k = i % K, q = e.segment[i], first = e.var(m, 0);
      const ArclengthLoop& loop = e.loop(m);
      const double a = loop.segment_start(q), b = loop.segment_end(q), f = (t[i] - a) / (b - a);
      for (const int direction : {+1, -1}) {
        if (direction > 0 ? f < 1 - band : f > band) continue;
        x[i] = direction > 0 ? b : a;  // the vertex the two segments share
        const double before = k > 0 ? x[i - 1] : x[e.var(m, K - 1)] - 1;
        const double after = k + 1 < K ? x[i + 1] : x[e.var(m, 0)] + 1;
        if (!(x[i] - before >= epsilon && after - x[i] >= epsilon)) {
          x[i] = t[i];
          continue;
        }
        // The vertex lies on segment q too, so the O(K) update applies before the switch; at the
        // vertex the point is the same on either segment.
        const Eigen::VectorXd t_m = t.segment(first, K);
        double v = energy_after_loop_change(e, r[m], energy, t_m, x, m);
        Eigen::MatrixXd r_m = r[m];
        shift_loop_residuals(e, r_m, k, loop.point(x[i], q) - loop.point(t[i], q));
        e.segment[i] = q + direction;
        if (loop_newton_step(e, r_m, x, m, epsilon, v) && v < energy * (1 - min_gain)) {
          // Kept on the exact energy (the O(K) updates only screen), which also stops drift.
          const std::vector<int> segments = e.segment;
          e.assign_segments(x);
          const double exact = e.value(x);
          if (exact < energy * (1 - min_gain)) {
            t.segment(first, K) = x.segment(first, K);
            energy = exact;
            r = e.residuals(t);
            ++kept_this_pass;
            break;
          }
          e.segment = segments;
        }
        e.segment[i] = q;
        x.segment(first, K) = t_m;
      }
    }
    kept += kept_this_pass;
    if (kept_this_pass == 0) break;
  }
  e.assign_segments(t);
  return kept;
}

// The exact optimum of a round's convex QP, from the interior-point solution r: the barrier stops
// with every bound still pushing by about mu / slack, which leaves t off the optimum by ~1e-6 (and
// where it stops depends on the path, i.e. on rounding). Bounds the solution holds (multiplier above
// the slack) are fixed there and the rest take the Newton step of the equality-constrained QP; a
// free parameter the step carries out of its segment is fixed at that end and the step redone (an
// optimum on a segment end with a vanishing multiplier looks free to the first test). The result
// replaces t only when it is the QP's KKT point: inside the segments, in order, and every fixed
// bound's gradient pushing outward. A round where an order constraint is active keeps r.x.
inline bool polish_round_solution(const Energy& e, const NlpProblem& nlp, const NlpResult& r, double epsilon,
                                  Eigen::VectorXd& t) {
  const int n = nlp.num_variables, K = e.K();
  for (Eigen::Index j = 0; j < r.lambda.size(); ++j) {
    const double slack = e.increment(r.x, static_cast<int>(j) / K, static_cast<int>(j) % K) - epsilon;
    if (std::abs(r.lambda[j]) > slack) return false;
  }
  std::vector<int> fixed(n, 0);  // −1 at the lower bound, +1 at the upper
  for (int i = 0; i < n; ++i) {
    if (r.z_lower[i] > r.x[i] - nlp.x_lower[i]) fixed[i] = -1;
    else if (r.z_upper[i] > nlp.x_upper[i] - r.x[i]) fixed[i] = +1;
  }
  // The round's own Hessian (built once for its fixed segments), not a second assembly.
  Eigen::SparseMatrix<double> H;
  if (!nlp.hessian(r.x, 1.0, r.lambda, H)) return false;
  Eigen::MatrixXd low_rank, low_rank_core_inverse;
  if (nlp.hessian_low_rank && !nlp.hessian_low_rank(r.x, 1.0, r.lambda, low_rank, low_rank_core_inverse)) return false;
  double damping = 0;
  for (int c = 0; c < n; ++c) damping = std::max(damping, 1e-9 * std::abs(H.coeff(c, c)));
  for (int attempt = 0; attempt < 8; ++attempt) {
    Eigen::VectorXd x = r.x;
    std::vector<int> free_index(n, -1);
    int free_count = 0;
    for (int i = 0; i < n; ++i) {
      if (fixed[i] == 0) free_index[i] = free_count++;
      else x[i] = fixed[i] < 0 ? nlp.x_lower[i] : nlp.x_upper[i];
    }
    if (free_count == 0) return false;
    // With the fixed ones on their bounds, the free ones solve H_FF d = −g_F (the energy is quadratic).
    const Eigen::VectorXd g = e.gradient(x);
    std::vector<Eigen::Triplet<double>> entries;
    for (int c = 0; c < n; ++c)
      for (Eigen::SparseMatrix<double>::InnerIterator it(H, c); it; ++it)
        if (free_index[it.row()] >= 0 && free_index[c] >= 0)
          entries.emplace_back(free_index[it.row()], free_index[c], it.value());
    // A hair of proximal damping: loops of one shape leave the energy flat along a common shift of
    // all parameters, and that direction must not take the step anywhere.
    for (int i = 0; i < free_count; ++i) entries.emplace_back(i, i, damping);
    Eigen::SparseMatrix<double> H_free(free_count, free_count);
    H_free.setFromTriplets(entries.begin(), entries.end());
    Eigen::VectorXd g_free(free_count);
    for (int i = 0; i < n; ++i)
      if (free_index[i] >= 0) g_free[free_index[i]] = g[i];
    Eigen::SimplicialLDLT<Eigen::SparseMatrix<double>> ldlt(H_free);
    if (ldlt.info() != Eigen::Success) return false;
    Eigen::VectorXd d = ldlt.solve(-g_free);
    if (low_rank.cols() > 0) {
      // (H_FF + U_F·C·U_Fᵀ)⁻¹ by the Woodbury identity: d − Z (C⁻¹ + U_Fᵀ Z)⁻¹ U_Fᵀ d, Z = H_FF⁻¹ U_F.
      Eigen::MatrixXd U_free(free_count, low_rank.cols());
      for (int i = 0; i < n; ++i)
        if (free_index[i] >= 0) U_free.row(free_index[i]) = low_rank.row(i);
      const Eigen::MatrixXd Z = ldlt.solve(U_free);
      const Eigen::MatrixXd capacitance = low_rank_core_inverse + U_free.transpose() * Z;
      d -= Z * capacitance.partialPivLu().solve(U_free.transpose() * d);
    }
    if (!d.allFinite()) return false;
    bool inside = true;
    for (int i = 0; i < n; ++i) {
      if (free_index[i] < 0) continue;
      x[i] += d[free_index[i]];
      if (x[i] < nlp.x_lower[i]) fixed[i] = -1, inside = false;
      else if (x[i] > nlp.x_upper[i]) fixed[i] = +1, inside = false;
    }
    if (!inside) continue;
    for (int m = 0; m < e.M(); ++m)
      for (int k = 0; k < K; ++k)
        if (!(e.increment(x, m, k) >= epsilon)) return false;
    // At a fixed bound the energy must rise inward: g ≥ 0 at a lower bound, ≤ 0 at an upper one.
    const Eigen::VectorXd g_at = e.gradient(x);
    const double noise = 1e-9 * std::max(1.0, g.cwiseAbs().maxCoeff());
    for (int i = 0; i < n; ++i)
      if (fixed[i] * g_at[i] > noise) return false;
    // A guard, not a test of optimality: the barrier's point may lie ~1e-8 outside its bounds (the
    // solver relaxes them by a hair) and so a hair lower.
    if (!(e.value(x) <= e.value(r.x) * (1 + 1e-6))) return false;
    t = x;
    return true;
  }
  return false;
}

// M² against K where the low-rank mean coupling stops being slower (bench: M = 40 at K = 40 and
// M = 70 at K = 64 ran as fast either way), with a margin.
constexpr double kLowRankMeshesSquaredPerVertex = 80;

inline bool use_low_rank(const Energy& e, const CommonLoopOptions& o) {
  using C = CommonLoopOptions::MeanCoupling;
  if (o.mean_coupling != C::Auto) return o.mean_coupling == C::LowRank;
  return static_cast<double>(e.M()) * e.M() >= kLowRankMeshesSquaredPerVertex * e.K();
}

// Fixed-segment rounds from t (each a convex QP, polished) until no parameter at a segment end
// slides on, max_rounds pass, or a solve falls short; adds its rounds and iterations to `out` and
// sets out.status (on a shortfall t keeps the last ordered point).
inline Status fixed_segment_rounds(const Setup& s, const CommonLoopOptions& options, Eigen::VectorXd& t, CommonLoop& out) {
  Energy& e = *s.energy;
  const int K = e.K(), n = e.M() * K;
  for (int round = 1;; ++round) {
    ++out.rounds;
    const NlpProblem nlp = common_loop_problem(s.energy, s.epsilon, true, use_low_rank(e, options));
    ICOMP_TRY_ASSIGN(NlpResult r, solve_interior_point(nlp, t, options.solver));
    out.iterations += r.iterations;
    out.status = r.status;
    if (r.status != SolverStatus::Optimal) {
      // Keep the last ordered point (this round's start is one) and say the solve fell short.
      if (parameters_ordered(e, r.x)) t = r.x;
      e.assign_segments(t);
      break;
    }
    t = r.x;
    polish_round_solution(e, nlp, r, s.epsilon, t);
    if (round >= options.max_rounds) break;
    const auto res = e.residuals(t);
    Eigen::SparseMatrix<double> J;
    nlp.jacobian(t, J);
    const Eigen::VectorXd constraint_force = J.transpose() * r.lambda;
    int moved = 0;
    for (int i = 0; i < n; ++i) {
      const int m = i / K, k = i % K, q = e.segment[i];
      // On a segment end: the barrier keeps an active bound's slack near mu / z, far below this.
      const double a = nlp.x_lower[i], b = nlp.x_upper[i], tol = 1e-3 * (b - a);
      if (t[i] >= b - tol) {
        if (e.partial(res[m], t, m, k, e.loop(m).tangent(q + 1)) + constraint_force[i] < 0) {
          slide(e, t, i, +1, s.epsilon);
          ++moved;
        }
      } else if (t[i] <= a + tol) {
        if (e.partial(res[m], t, m, k, e.loop(m).tangent(q - 1)) + constraint_force[i] > 0) {
          slide(e, t, i, -1, s.epsilon);
          ++moved;
        }
      }
    }
    if (moved == 0) break;
  }
  return {};
}

}  // namespace common_loop_detail

// The §5.1 NLP as stated (segments following t) and its start (the aligned uniform parameters),
// e.g. to hand to another solver.
struct CommonLoopNlp {
  NlpProblem nlp;
  Eigen::VectorXd x0;
};
inline Expected<CommonLoopNlp> common_loop_nlp(const std::vector<Eigen::MatrixXd>& loops, const CommonLoopOptions& options = {}) {
  ICOMP_TRY_ASSIGN(auto s, common_loop_detail::setup(loops, options));
  return CommonLoopNlp{common_loop_detail::common_loop_problem(s.energy, s.epsilon, false), s.t0};
}

// loops: per mesh a closed polyline (#L_m by 3, in the border's local frame, in loop order).
// L_m(t) is only piecewise linear, so after a short solve of the problem as stated (segments
// following t, derivatives from the segment tangents) each round fixes every parameter's segment
// (bounds), which makes the energy a convex quadratic with exact Hessian. A parameter that ends on
// a segment end, pushing outward, slides into the neighbouring segments when the energy decreases
// there too (its one-sided derivative with that segment's tangent, plus the order constraints'
// multipliers); rounds repeat until none moves: a stationary point of the piecewise-smooth problem.
// Each round's barrier solution is polished to its QP's exact optimum (polish_round_solution).
// With switch_band > 0, segment-switch moves (segment_switch_moves) then look for joint moves
// across vertices, and the rounds run once more after any is kept.
inline Expected<CommonLoop> initial_common_loop(const std::vector<Eigen::MatrixXd>& loops,
                                                const CommonLoopOptions& options = {}) {
  using namespace common_loop_detail;
  ICOMP_TRY_ASSIGN(Setup s, setup(loops, options));
  Energy& e = *s.energy;
  const int M = e.M(), K = e.K(), n = M * K;
  Eigen::VectorXd t = s.t0;
  CommonLoop out;
  {
    InteriorPointOptions free_options = options.solver;
    free_options.max_iterations = options.free_phase_iterations;
    ICOMP_TRY_ASSIGN(NlpResult r,
                     solve_interior_point(common_loop_problem(s.energy, s.epsilon, false, use_low_rank(e, options)), t, free_options));
    out.iterations += r.iterations;
    e.assign_segments(t);
    const double e0 = e.value(t);
    e.assign_segments(r.x);
    if (parameters_ordered(e, r.x) && e.value(r.x) <= e0) t = r.x;
    e.assign_segments(t);
  }
  // Rounds until no parameter slides; then segment-switch moves, and rounds once more after any.
  ICOMP_TRY(fixed_segment_rounds(s, options, t, out));
  if (out.status == SolverStatus::Optimal && options.switch_band > 0) {
    out.switch_moves = segment_switch_moves(e, t, s.epsilon, options.switch_band, options.switch_min_gain,
                                             options.max_switch_passes);
    if (out.switch_moves > 0) ICOMP_TRY(fixed_segment_rounds(s, options, t, out));
  }
  // Clamp into the final segments (the solver's bounds are relaxed by a hair) and report.
  Eigen::VectorXd clamped = t;
  for (int i = 0; i < n; ++i) {
    const int m = i / K;
    clamped[i] = std::min(std::max(t[i], e.loop(m).segment_start(e.segment[i])), e.loop(m).segment_end(e.segment[i]));
  }
  if (parameters_ordered(e, clamped)) t = clamped;
  if (!parameters_ordered(e, t)) {
    // Nothing the solve produced keeps the order: the aligned uniform start always does.
    t = s.t0;
    e.assign_segments(t);
    out.status = SolverStatus::NumericalTrouble;
  }
  out.V_c = e.common_vertices(t);
  out.E_def = e.E_def(t);
  out.E_reg = e.E_reg(t);
  out.energy = e.value(t);
  for (int m = 0; m < M; ++m) {
    out.x.push_back(e.points(t, m));
    Eigen::VectorXd tm = t.segment(m * K, K).array() - e.loop(m).input_start;
    for (int k = 0; k < K; ++k) {
      tm[k] -= std::floor(tm[k]);
      if (tm[k] >= 1.0) tm[k] = 0.0;  // −tiny − floor(−tiny) rounds to 1
    }
    out.t.push_back(tm);
  }
  return out;
}

}  // namespace icomp
