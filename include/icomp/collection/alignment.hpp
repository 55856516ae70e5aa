// Aligning meshes from their labelled regions (§3 assumes aligned, alike-scaled input; PSB meshes
// are not): a similarity transform (no reflection) fitted to matching region centroids, made robust
// to few or collinear centroids by candidate rotations scored with the regions' second moments.
#pragma once

#include <Eigen/Core>
#include <Eigen/Eigenvalues>
#include <Eigen/SVD>
#include <algorithm>
#include <cmath>
#include <limits>
#include <map>
#include <string>
#include <vector>

#include "icomp/collection/label_regions.hpp"

namespace icomp {

// x -> scale · rotation · x + translation, rotation proper (det +1).
struct Similarity {
  double scale = 1;
  Eigen::Matrix3d rotation = Eigen::Matrix3d::Identity();
  Eigen::Vector3d translation = Eigen::Vector3d::Zero();

  Eigen::Vector3d apply(const Eigen::Vector3d& x) const { return scale * (rotation * x) + translation; }
  Eigen::Matrix4d matrix() const {
    Eigen::Matrix4d m = Eigen::Matrix4d::Identity();
    m.topLeftCorner<3, 3>() = scale * rotation;
    m.topRightCorner<3, 1>() = translation;
    return m;
  }
  // this ∘ inner
  Similarity after(const Similarity& inner) const {
    return {scale * inner.scale, rotation * inner.rotation, scale * (rotation * inner.translation) + translation};
  }
};

// Weighted least-squares similarity taking the rows of X onto the rows of Y (Umeyama 1991), with
// the determinant fix so the result never reflects. X, Y are #P by 3, w is #P.
inline Similarity umeyama(const Eigen::MatrixXd& X, const Eigen::MatrixXd& Y, const Eigen::VectorXd& w,
                          bool with_scale = true) {
  Similarity s;
  const double wsum = w.sum();
  if (X.rows() == 0 || !(wsum > 0)) return s;
  const Eigen::Vector3d mx = (X.transpose() * w) / wsum, my = (Y.transpose() * w) / wsum;
  Eigen::Matrix3d H = Eigen::Matrix3d::Zero();
  double var_x = 0;
  for (Eigen::Index i = 0; i < X.rows(); ++i) {
    const Eigen::Vector3d x = X.row(i).transpose() - mx, y = Y.row(i).transpose() - my;
    H += w(i) * y * x.transpose();
    var_x += w(i) * x.squaredNorm();
  }
  Eigen::JacobiSVD<Eigen::Matrix3d> svd(H, Eigen::ComputeFullU | Eigen::ComputeFullV);
  Eigen::Vector3d d(1, 1, (svd.matrixU() * svd.matrixV().transpose()).determinant() < 0 ? -1 : 1);
  s.rotation = svd.matrixU() * d.asDiagonal() * svd.matrixV().transpose();
  s.scale = with_scale && var_x > 0 ? svd.singularValues().dot(d) / var_x : 1.0;
  if (!(s.scale > 0)) s.scale = 1.0;
  s.translation = my - s.scale * s.rotation * mx;
  return s;
}

// What alignment compares between two meshes: one entry per named region (a label, or a label
// instance once instances are known).
struct RegionFeature {
  std::string name;
  RegionMoments moments;
};

struct AlignmentOptions {
  double axis_weight = 0.5;       // weight of each region's principal-axis end points vs its centroid
  double covariance_weight = 1.0; // weight of the second-moment mismatch when scoring candidates
  int refinements = 3;            // axis-sign / refit rounds per candidate rotation
};

struct AlignmentFit {
  Similarity transform;
  double residual = 0;  // RMS distance of matched centroids after the fit (target units)
  double score = 0;     // what the candidate search minimised
  int matched = 0;      // regions both meshes have
};

namespace alignment_detail {

inline void principal_axes(const Eigen::Matrix3d& C, Eigen::Matrix3d& axes, Eigen::Vector3d& sigma) {
  Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d> es(C);
  // Largest first, as columns.
  for (int i = 0; i < 3; ++i) {
    axes.col(i) = es.eigenvectors().col(2 - i);
    sigma(i) = std::sqrt(std::max(es.eigenvalues()(2 - i), 0.0));
  }
}

// Sum of squared centroid distances and second-moment mismatch of the mapped source regions.
inline double score(const Similarity& s, const std::vector<const RegionMoments*>& src,
                    const std::vector<const RegionMoments*>& dst, double covariance_weight, double& rms) {
  double d2 = 0, cov = 0;
  for (size_t k = 0; k < src.size(); ++k) {
    d2 += (s.apply(src[k]->centroid) - dst[k]->centroid).squaredNorm();
    const Eigen::Matrix3d mapped = s.scale * s.scale * s.rotation * src[k]->covariance * s.rotation.transpose();
    cov += (mapped - dst[k]->covariance).norm();
  }
  rms = src.empty() ? 0 : std::sqrt(d2 / static_cast<double>(src.size()));
  return d2 + covariance_weight * cov;
}

// Centroids plus principal-axis end points, the source axes' signs chosen to agree with the
// target's under `rotation`, then one weighted Umeyama fit.
inline Similarity refit(const Eigen::Matrix3d& rotation, const std::vector<const RegionMoments*>& src,
                        const std::vector<const RegionMoments*>& dst, double axis_weight) {
  const Eigen::Index n = static_cast<Eigen::Index>(src.size());
  Eigen::MatrixXd X(7 * n, 3), Y(7 * n, 3);
  Eigen::VectorXd w(7 * n);
  for (Eigen::Index k = 0; k < n; ++k) {
    Eigen::Matrix3d ax, ay;
    Eigen::Vector3d sx, sy;
    principal_axes(src[k]->covariance, ax, sx);
    principal_axes(dst[k]->covariance, ay, sy);
    X.row(7 * k) = src[k]->centroid.transpose();
    Y.row(7 * k) = dst[k]->centroid.transpose();
    w(7 * k) = 1.0;
    for (int i = 0; i < 3; ++i) {
      const double sign = (rotation * ax.col(i)).dot(ay.col(i)) < 0 ? -1.0 : 1.0;
      // Axes of nearly equal spread are ill-defined: weight by how distinct this one is.
      const double gap = i == 0 ? sx(0) - sx(1) : i == 1 ? std::min(sx(0) - sx(1), sx(1) - sx(2)) : sx(1) - sx(2);
      const double wi = sx(0) > 0 ? axis_weight * std::clamp(gap / sx(0) * 4.0, 0.0, 1.0) : 0.0;
      for (int e = 0; e < 2; ++e) {
        const double side = e == 0 ? 1.0 : -1.0;
        X.row(7 * k + 1 + 2 * i + e) = (src[k]->centroid + side * sign * sx(i) * ax.col(i)).transpose();
        Y.row(7 * k + 1 + 2 * i + e) = (dst[k]->centroid + side * sy(i) * ay.col(i)).transpose();
        w(7 * k + 1 + 2 * i + e) = wi;
      }
    }
  }
  return umeyama(X, Y, w);
}

}  // namespace alignment_detail

// The similarity taking `source` regions onto the same-named `target` regions. Candidate
// rotations: the centroid-only fit, and the 24 proper rotations taking the source's whole-surface
// principal axes (source_shape) onto the target's (any order and sign); each is refined with
// principal-axis points and the best score wins.
inline AlignmentFit fit_alignment(const std::vector<RegionFeature>& source, const std::vector<RegionFeature>& target,
                                  const RegionMoments& source_shape, const RegionMoments& target_shape,
                                  const AlignmentOptions& options = {}) {
  using namespace alignment_detail;
  std::vector<const RegionMoments*> src, dst;
  for (const auto& s : source)
    for (const auto& t : target)
      if (s.name == t.name && s.moments.area > 0 && t.moments.area > 0) {
        src.push_back(&s.moments);
        dst.push_back(&t.moments);
      }
  if (src.empty()) {  // nothing in common: fall back to the whole shapes
    src.push_back(&source_shape);
    dst.push_back(&target_shape);
  }
  std::vector<Eigen::Matrix3d> candidates;
  {
    Eigen::MatrixXd X(src.size(), 3), Y(src.size(), 3);
    for (size_t k = 0; k < src.size(); ++k) {
      X.row(k) = src[k]->centroid.transpose();
      Y.row(k) = dst[k]->centroid.transpose();
    }
    if (src.size() >= 3) candidates.push_back(umeyama(X, Y, Eigen::VectorXd::Ones(X.rows())).rotation);
  }
  Eigen::Matrix3d ps, pt;
  Eigen::Vector3d ss, st;
  principal_axes(source_shape.covariance, ps, ss);
  principal_axes(target_shape.covariance, pt, st);
  const int perms[6][3] = {{0, 1, 2}, {0, 2, 1}, {1, 0, 2}, {1, 2, 0}, {2, 0, 1}, {2, 1, 0}};
  for (const auto& p : perms)
    for (int signs = 0; signs < 8; ++signs) {
      Eigen::Matrix3d S = Eigen::Matrix3d::Zero();
      for (int i = 0; i < 3; ++i) S(i, p[i]) = (signs >> i) & 1 ? -1.0 : 1.0;
      if (S.determinant() * ps.determinant() * pt.determinant() < 0) continue;
      candidates.push_back(pt * S * ps.transpose());
    }
  AlignmentFit best;
  best.score = std::numeric_limits<double>::infinity();
  best.matched = static_cast<int>(src.size());
  for (const auto& R0 : candidates) {
    Similarity s;
    s.rotation = R0;
    for (int it = 0; it < options.refinements; ++it) s = refit(s.rotation, src, dst, options.axis_weight);
    double rms = 0;
    const double sc = score(s, src, dst, options.covariance_weight, rms);
    if (sc < best.score) {
      best.score = sc;
      best.transform = s;
      best.residual = rms;
    }
  }
  return best;
}

// Features of one mesh: moments of each label (or other region id) that has faces, named by
// `names`; plus the whole surface's moments.
inline std::vector<RegionFeature> region_features(const Eigen::MatrixXd& V, const Eigen::MatrixXi& F,
                                                  const Eigen::VectorXi& region, const std::vector<std::string>& names) {
  const auto moments = region_moments(V, F, region, static_cast<int>(names.size()));
  std::vector<RegionFeature> out;
  for (size_t r = 0; r < names.size(); ++r)
    if (moments[r].area > 0) out.push_back({names[r], moments[r]});
  return out;
}

inline RegionMoments shape_moments(const Eigen::MatrixXd& V, const Eigen::MatrixXi& F) {
  return region_moments(V, F, Eigen::VectorXi::Zero(F.rows()), 1)[0];
}

// Maps moments through a similarity.
inline RegionMoments transformed(const RegionMoments& m, const Similarity& s) {
  RegionMoments out = m;
  out.area = m.area * s.scale * s.scale;
  out.centroid = s.apply(m.centroid);
  out.covariance = s.scale * s.scale * s.rotation * m.covariance * s.rotation.transpose();
  return out;
}

}  // namespace icomp
