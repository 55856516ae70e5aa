// LDLᵀ factorization of a symmetric (indefinite) KKT matrix that also reports its inertia, read off
// the signs of D (Sylvester's law of inertia) — what interior-point inertia correction needs.
// Dense LDLT (diagonal pivoting) for small systems, SimplicialLDLT (AMD ordering) for large ones.
// A low-rank term U·C·Uᵀ (a limited-memory quasi-Newton Hessian) is added without forming it: the
// sparse part alone is factored and solves go through the Sherman–Morrison–Woodbury identity.
#pragma once

#include <Eigen/Cholesky>
#include <Eigen/Core>
#include <Eigen/Eigenvalues>
#include <Eigen/LU>
#include <Eigen/SparseCholesky>
#include <Eigen/SparseCore>

#include <algorithm>
#include <cmath>
#include <vector>

namespace icomp {

struct Inertia {
  int positive = 0, negative = 0, zero = 0;
};

class KktFactorization {
 public:
  // use_dense: dense LDLT instead of the sparse simplicial factorization.
  explicit KktFactorization(bool use_dense = false) : use_dense_(use_dense) {}

  // Factors the symmetric matrix whose lower triangle (row >= column) is `lower`. Returns false when
  // a pivot is exactly zero or not finite; the caller then regularizes and retries.
  bool factor(const Eigen::SparseMatrix<double>& lower) {
    U_.resize(0, 0);
    lower_ = lower;
    Eigen::VectorXd d;
    if (use_dense_) {
      dense_.compute(Eigen::MatrixXd(lower_));
      if (dense_.info() != Eigen::Success) return false;
      d = dense_.vectorD();
    } else {
      if (!same_pattern(lower_)) {
        sparse_.analyzePattern(lower_);
        pattern_outer_.assign(lower_.outerIndexPtr(), lower_.outerIndexPtr() + lower_.outerSize() + 1);
        pattern_inner_.assign(lower_.innerIndexPtr(), lower_.innerIndexPtr() + lower_.nonZeros());
      }
      sparse_.factorize(lower_);
      if (sparse_.info() != Eigen::Success) return false;
      d = sparse_.vectorD();
    }
    if (!d.allFinite()) return false;
    // A pivot this small relative to the largest is a numerically singular direction. (Regularized
    // pivots, e.g. −1e-10 against 1e10 from a barrier term, must still count as nonzero.)
    const double zero_level = 1e-25 * std::max(1.0, d.cwiseAbs().maxCoeff());
    inertia_ = {};
    for (Eigen::Index i = 0; i < d.size(); ++i) {
      if (std::abs(d[i]) <= zero_level) ++inertia_.zero;
      else if (d[i] > 0) ++inertia_.positive;
      else ++inertia_.negative;
    }
    return true;
  }

  // Factors A = lower + U·C·Uᵀ, with C (symmetric, as small as U is thin) given as its inverse, for
  // solves with the capacitance T = C⁻¹ + Uᵀ·lower⁻¹·U. The inertia comes from Haynsworth's
  // additivity on the bordered matrix [lower U; Uᵀ −C⁻¹], whose Schur complements are −T and A:
  // In(A) = In(lower) + In(−T) − In(−C⁻¹). Returns false as factor(lower) does, or when C⁻¹ is
  // singular; a singular T is reported as zero inertia.
  bool factor(const Eigen::SparseMatrix<double>& lower, const Eigen::MatrixXd& U, const Eigen::MatrixXd& C_inverse) {
    if (!factor(lower)) return false;
    if (U.cols() == 0 || inertia_.zero > 0) return true;
    const Inertia of_core = small_inertia(-C_inverse);
    if (of_core.zero > 0) return false;
    C_lu_.compute(C_inverse);
    // U is mostly zero rows (a term on the variables alone, or a mean's few entries per column):
    // kept sparse for the products with it. Z = lower⁻¹U for all columns at once, refined as solve() is.
    U_ = U.sparseView();
    Z_ = base_solve(U);
    const double u_norm = std::max(1e-300, U.lpNorm<Eigen::Infinity>());
    for (int k = 0; k < 3; ++k) {
      const Eigen::MatrixXd R = U - lower_.selfadjointView<Eigen::Lower>() * Z_;
      if (!(R.lpNorm<Eigen::Infinity>() > 1e-15 * u_norm)) break;
      Z_ += base_solve(R);
    }
    const Eigen::MatrixXd T = C_inverse + U_.transpose() * Z_;
    if (!T.allFinite()) return false;
    const Inertia of_capacitance = small_inertia(-T);
    inertia_.positive += of_capacitance.positive - of_core.positive;
    inertia_.negative += of_capacitance.negative - of_core.negative;
    inertia_.zero += of_capacitance.zero;
    T_lu_.compute(T);
    return true;
  }

  const Inertia& inertia() const { return inertia_; }

  // Solves with a few steps of iterative refinement against the factored matrix.
  Eigen::VectorXd solve(const Eigen::VectorXd& rhs, int refinement_steps = 3) const {
    return refined([this](const Eigen::VectorXd& r) { return raw_solve(r); },
                   [this](const Eigen::VectorXd& x) { return multiply(x); }, rhs, refinement_steps);
  }

 private:
  template <class Solve, class Multiply>
  static Eigen::VectorXd refined(const Solve& solve_once, const Multiply& times, const Eigen::VectorXd& rhs, int steps) {
    Eigen::VectorXd x = solve_once(rhs);
    const double rhs_norm = std::max(1e-300, rhs.lpNorm<Eigen::Infinity>());
    for (int k = 0; k < steps; ++k) {
      const Eigen::VectorXd r = rhs - times(x);
      if (!(r.lpNorm<Eigen::Infinity>() > 1e-15 * rhs_norm)) break;
      x += solve_once(r);
    }
    return x;
  }

  // Inertia of a small dense symmetric matrix from the eigenvalues of its diagonally equilibrated
  // congruent D·A·D (D = |diag A|^−½; congruence keeps the inertia), so that entries of very
  // different scale, e.g. steps of 1 and 1e-8 in a quasi-Newton core, do not read as singular;
  // |λ| within rounding of the largest then counts as zero.
  static Inertia small_inertia(const Eigen::MatrixXd& A) {
    Inertia in;
    if (A.size() == 0) return in;
    Eigen::VectorXd d(A.rows());
    for (Eigen::Index i = 0; i < A.rows(); ++i) d[i] = std::abs(A(i, i)) > 0 ? 1 / std::sqrt(std::abs(A(i, i))) : 1.0;
    const Eigen::MatrixXd B = d.asDiagonal() * A * d.asDiagonal();
    const Eigen::VectorXd ev = Eigen::SelfAdjointEigenSolver<Eigen::MatrixXd>(B, Eigen::EigenvaluesOnly).eigenvalues();
    const double zero_level = 1e-14 * std::max(1e-300, ev.cwiseAbs().maxCoeff());
    for (Eigen::Index i = 0; i < ev.size(); ++i) {
      if (!(std::abs(ev[i]) > zero_level)) ++in.zero;
      else if (ev[i] > 0) ++in.positive;
      else ++in.negative;
    }
    return in;
  }

  Eigen::MatrixXd base_solve(const Eigen::MatrixXd& rhs) const {
    return use_dense_ ? Eigen::MatrixXd(dense_.solve(rhs)) : Eigen::MatrixXd(sparse_.solve(rhs));
  }
  Eigen::VectorXd base_multiply(const Eigen::VectorXd& x) const { return lower_.selfadjointView<Eigen::Lower>() * x; }
  // Sherman–Morrison–Woodbury: A⁻¹b = lower⁻¹b − Z·T⁻¹·Uᵀ·lower⁻¹b with Z = lower⁻¹U.
  Eigen::VectorXd raw_solve(const Eigen::VectorXd& rhs) const {
    Eigen::VectorXd x = base_solve(rhs);
    if (U_.cols() > 0) x -= Z_ * T_lu_.solve(U_.transpose() * x);
    return x;
  }
  Eigen::VectorXd multiply(const Eigen::VectorXd& x) const {
    Eigen::VectorXd r = base_multiply(x);
    if (U_.cols() > 0) r += U_ * C_lu_.solve(U_.transpose() * x);
    return r;
  }
  bool same_pattern(const Eigen::SparseMatrix<double>& a) const {
    return static_cast<Eigen::Index>(pattern_outer_.size()) == a.outerSize() + 1 &&
           static_cast<Eigen::Index>(pattern_inner_.size()) == a.nonZeros() &&
           std::equal(pattern_outer_.begin(), pattern_outer_.end(), a.outerIndexPtr()) &&
           std::equal(pattern_inner_.begin(), pattern_inner_.end(), a.innerIndexPtr());
  }

  bool use_dense_;
  Eigen::SparseMatrix<double> lower_;
  Eigen::LDLT<Eigen::MatrixXd, Eigen::Lower> dense_;
  Eigen::SimplicialLDLT<Eigen::SparseMatrix<double>, Eigen::Lower> sparse_;
  std::vector<int> pattern_outer_, pattern_inner_;
  Eigen::SparseMatrix<double> U_;                         // low-rank term: U
  Eigen::MatrixXd Z_;                                     // and lower⁻¹U
  Eigen::FullPivLU<Eigen::MatrixXd> C_lu_, T_lu_;        // C⁻¹ and the capacitance T
  Inertia inertia_;
};

}  // namespace icomp
