// LDLᵀ factorization of a symmetric (indefinite) KKT matrix that also reports its inertia, read off
// the signs of D (Sylvester's law of inertia) — what interior-point inertia correction needs.
// Dense LDLT (diagonal pivoting) for small systems, SimplicialLDLT (AMD ordering) for large ones.
#pragma once

#include <Eigen/Cholesky>
#include <Eigen/Core>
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

  const Inertia& inertia() const { return inertia_; }

  // Solves with a few steps of iterative refinement against the factored matrix.
  Eigen::VectorXd solve(const Eigen::VectorXd& rhs, int refinement_steps = 3) const {
    Eigen::VectorXd x = raw_solve(rhs);
    const double rhs_norm = std::max(1e-300, rhs.lpNorm<Eigen::Infinity>());
    for (int k = 0; k < refinement_steps; ++k) {
      const Eigen::VectorXd r = rhs - multiply(x);
      if (!(r.lpNorm<Eigen::Infinity>() > 1e-15 * rhs_norm)) break;
      x += raw_solve(r);
    }
    return x;
  }

 private:
  Eigen::VectorXd raw_solve(const Eigen::VectorXd& rhs) const {
    return use_dense_ ? Eigen::VectorXd(dense_.solve(rhs)) : Eigen::VectorXd(sparse_.solve(rhs));
  }
  Eigen::VectorXd multiply(const Eigen::VectorXd& x) const {
    return lower_.selfadjointView<Eigen::Lower>() * x;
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
  Inertia inertia_;
};

}  // namespace icomp
