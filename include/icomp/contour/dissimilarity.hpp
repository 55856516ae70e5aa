// Dissimilarity of two closed contours (§4): D(c_p, c_q) = mean over uniform arclength samples v_p(t)
// of ‖v_p(t) − v_q(v_p(t))‖² − λ·n_p(t)·n_q(v_p(t)), each contour in its own local frame, closest
// points from an AABB tree over c_q's segments; with the analytic gradient the §4 flow descends.
// Public because §7.4 (subset selection) reuses D.
#pragma once

#include <Eigen/Core>
#include <algorithm>
#include <cmath>
#include <utility>
#include <vector>

#include "icomp/contour/local_frame.hpp"
#include "icomp/spatial/aabb_tree.hpp"

namespace icomp {

// Uniform arclength samples of a closed polyline: sample k sits at arclength (k + ½)/N · length,
// on segment[k] = (P_j, P_{j+1 mod n}) at fraction u[k].
struct ContourSamples {
  Eigen::MatrixXd points;   // N by 3
  Eigen::MatrixXd normals;  // N by 3, unit (interpolated vertex normals)
  std::vector<int> segment;
  std::vector<double> u;
  Eigen::VectorXd segment_length;  // #P
  double length = 0;
};

namespace contour_detail {

inline Eigen::Vector3d normalized_or_zero(const Eigen::Vector3d& w) {
  const double n = w.norm();
  return n > 0 ? Eigen::Vector3d(w / n) : Eigen::Vector3d::Zero();
}

// Gradient through m = w/|w|: (I − m mᵀ) g / |w|.
inline Eigen::Vector3d normalize_backward(const Eigen::Vector3d& w, const Eigen::Vector3d& g) {
  const double n = w.norm();
  if (n == 0) return Eigen::Vector3d::Zero();
  const Eigen::Vector3d m = w / n;
  return (g - m * m.dot(g)) / n;
}

}  // namespace contour_detail

// P, N: #P by 3 vertex positions and unit normals of a closed polyline; count ≥ 1 samples.
inline ContourSamples sample_closed_polyline(const Eigen::MatrixXd& P, const Eigen::MatrixXd& N, int count) {
  ContourSamples s;
  const int n = static_cast<int>(P.rows());
  s.points.resize(count, 3);
  s.normals.resize(count, 3);
  s.segment.assign(count, 0);
  s.u.assign(count, 0.0);
  s.segment_length.resize(n);
  if (n == 0) {  // no polyline: every sample at the origin
    s.points.setZero();
    s.normals.setZero();
    return s;
  }
  for (int i = 0; i < n; ++i) {
    s.segment_length(i) = (P.row((i + 1) % n) - P.row(i)).norm();
    s.length += s.segment_length(i);
  }
  int j = 0;
  double start = 0;  // arclength at the start of segment j
  for (int k = 0; k < count; ++k) {
    const double sigma = (k + 0.5) / count * s.length;
    while (j < n - 1 && start + s.segment_length(j) <= sigma) start += s.segment_length(j++);
    const double len = s.segment_length(j);
    const double u = len > 0 ? std::min(1.0, std::max(0.0, (sigma - start) / len)) : 0.0;
    const int j1 = (j + 1) % n;
    s.segment[k] = j;
    s.u[k] = u;
    s.points.row(k) = (1 - u) * P.row(j) + u * P.row(j1);
    s.normals.row(k) = contour_detail::normalized_or_zero((1 - u) * N.row(j).transpose() + u * N.row(j1).transpose()).transpose();
  }
  return s;
}

// Back-propagates gradients on the samples (gS: points, gM: unit normals, N by 3, world) to the
// polyline's vertices, through the arclength resampling (gP, gN: #P by 3, accumulated).
inline void sample_backward(const ContourSamples& s, const Eigen::MatrixXd& P, const Eigen::MatrixXd& N,
                            const Eigen::MatrixXd& gS, const Eigen::MatrixXd& gM, Eigen::MatrixXd& gP,
                            Eigen::MatrixXd& gN) {
  const int n = static_cast<int>(P.rows()), count = static_cast<int>(s.segment.size());
  std::vector<double> g_len(n, 0.0), g_start(n, 0.0);  // dE/dℓ_j (direct), dE/dS_j
  double g_total = 0;                                  // dE/dL
  for (int k = 0; k < count; ++k) {
    const int j = s.segment[k], j1 = (j + 1) % n;
    const double u = s.u[k];
    const Eigen::Vector3d gs = gS.row(k).transpose();
    const Eigen::Vector3d w = (1 - u) * N.row(j).transpose() + u * N.row(j1).transpose();
    const Eigen::Vector3d gw = contour_detail::normalize_backward(w, gM.row(k).transpose());
    gP.row(j) += (1 - u) * gs.transpose();
    gP.row(j1) += u * gs.transpose();
    gN.row(j) += (1 - u) * gw.transpose();
    gN.row(j1) += u * gw.transpose();
    const double len = s.segment_length(j);
    if (len <= 0 || u <= 0.0 || u >= 1.0) continue;  // u clamped: locally constant
    const double g_u = gs.dot(P.row(j1) - P.row(j)) + gw.dot(N.row(j1) - N.row(j));
    const double tau = (k + 0.5) / count;
    g_total += g_u * tau / len;
    g_start[j] -= g_u / len;
    g_len[j] -= g_u * u / len;
  }
  double suffix = 0;  // Σ_{j > i} dE/dS_j, since S_j = Σ_{i < j} ℓ_i
  for (int i = n - 1; i >= 0; --i) {
    const double g = g_len[i] + g_total + suffix;
    suffix += g_start[i];
    const double len = s.segment_length(i);
    if (len <= 0) continue;
    const Eigen::Vector3d d = (P.row((i + 1) % n) - P.row(i)).transpose() / len;
    gP.row((i + 1) % n) += g * d.transpose();
    gP.row(i) -= g * d.transpose();
  }
}

// A contour ready for comparison: its samples, its local frame, and everything in that frame.
struct FramedContour {
  Eigen::MatrixXd points, normals;  // #C by 3 world vertices and unit normals
  ContourSamples samples;           // world
  LocalFrame frame;
  bool frame_fitted = false;        // the frame is fit_local_frame of the samples (gradients then include it)
  LocalFrameFit fit;
  Eigen::MatrixXd local_points, local_normals;                // #C by 3
  Eigen::MatrixXd local_sample_points, local_sample_normals;  // N by 3
  SegmentTree tree;                                           // over local_points (closed)
};

// Samples (sample_count uniform samples) and puts everything in the given frame.
inline FramedContour frame_contour(const Eigen::MatrixXd& points, const Eigen::MatrixXd& normals, int sample_count,
                                   const LocalFrame& frame) {
  FramedContour c;
  c.points = points;
  c.normals = normals;
  c.samples = sample_closed_polyline(points, normals, sample_count);
  c.frame = frame;
  c.local_points = c.frame.points_to_local(points);
  c.local_normals = c.frame.directions_to_local(normals);
  c.local_sample_points = c.frame.points_to_local(c.samples.points);
  c.local_sample_normals = c.frame.directions_to_local(c.samples.normals);
  c.tree = SegmentTree(c.local_points, true);
  return c;
}

// The frame fitted to the contour's samples (normal from side 0 to side 1 of a loop with side 0 on
// its left; `up` from frame_up_axis), then as above.
inline FramedContour frame_contour(const Eigen::MatrixXd& points, const Eigen::MatrixXd& normals, int sample_count,
                                   const Eigen::Vector3d& up, const LocalFrameOptions& frame_options = {}) {
  const ContourSamples samples = sample_closed_polyline(points, normals, sample_count);
  const LocalFrameFit fit = fit_local_frame_with_basis(samples.points, side0_to_side1_direction(samples.points), up, frame_options);
  FramedContour c = frame_contour(points, normals, sample_count, fit.frame);
  c.frame_fitted = true;
  c.fit = fit;
  return c;
}

// Gradient of an energy with respect to a contour's world vertex positions and unit normals
// (`points`, `normals`, complete after finish_gradient), collected from its vertices, its samples
// and its frame while the pairs are visited.
struct ContourGradient {
  Eigen::MatrixXd points, normals;                  // #C by 3
  Eigen::MatrixXd sample_points, sample_normals;    // N by 3 (world)
  Eigen::Matrix3d rotation = Eigen::Matrix3d::Zero();  // dE/d(frame rotation)
  Eigen::Vector3d origin = Eigen::Vector3d::Zero();    // dE/d(frame origin)
  void reset(const FramedContour& c) {
    points = Eigen::MatrixXd::Zero(c.points.rows(), 3);
    normals = Eigen::MatrixXd::Zero(c.points.rows(), 3);
    sample_points = Eigen::MatrixXd::Zero(c.samples.points.rows(), 3);
    sample_normals = Eigen::MatrixXd::Zero(c.samples.points.rows(), 3);
    rotation.setZero();
    origin.setZero();
  }
};

// Adds the frame's and the samples' shares to the vertex gradient (once, after every pair).
inline void finish_gradient(const FramedContour& c, ContourGradient& g) {
  if (c.frame_fitted) g.sample_points += local_frame_backward(c.fit, c.samples.points, g.rotation, g.origin);
  sample_backward(c.samples, c.points, c.normals, g.sample_points, g.sample_normals, g.points, g.normals);
}

// D(c_p, c_q) (§4). With gp / gq non-null (reset for p and q), adds its gradient, to be completed by
// finish_gradient: through the resampling and the local frames (when fitted) of both contours; for
// the closest point on c_q the distance term uses the envelope theorem (closest parameter fixed)
// and the normal term differentiates the closest parameter's dependence on both contours.
inline double directed_dissimilarity(const FramedContour& p, const FramedContour& q, double lambda,
                                     ContourGradient* gp = nullptr, ContourGradient* gq = nullptr) {
  const int count = static_cast<int>(p.local_sample_points.rows());
  const int nq = static_cast<int>(q.local_points.rows());
  if (count == 0 || nq == 0) return 0.0;
  const bool grad = gp != nullptr && gq != nullptr;
  Eigen::MatrixXd gS, gM, gZ, gNu;  // gradients in local frames: p samples, p sample normals, q vertices, q normals
  if (grad) {
    gS = Eigen::MatrixXd::Zero(count, 3);
    gM = Eigen::MatrixXd::Zero(count, 3);
    gZ = Eigen::MatrixXd::Zero(nq, 3);
    gNu = Eigen::MatrixXd::Zero(nq, 3);
  }
  const double weight = 1.0 / count;
  double sum = 0;
  for (int k = 0; k < count; ++k) {
    const Eigen::Vector3d y = p.local_sample_points.row(k).transpose();
    const Eigen::Vector3d m = p.local_sample_normals.row(k).transpose();
    const ClosestPoint cp = q.tree.closest_point(y);
    const int a = cp.primitive, b = (cp.primitive + 1) % nq;
    const double s = cp.barycentric(1);
    const Eigen::Vector3d r = y - cp.point;
    const Eigen::Vector3d w = (1 - s) * q.local_normals.row(a).transpose() + s * q.local_normals.row(b).transpose();
    const Eigen::Vector3d nu = contour_detail::normalized_or_zero(w);
    sum += r.squaredNorm() - lambda * m.dot(nu);
    if (!grad) continue;
    gS.row(k) += weight * 2 * r.transpose();
    gM.row(k) += -weight * lambda * nu.transpose();
    gZ.row(a) += -weight * 2 * (1 - s) * r.transpose();
    gZ.row(b) += -weight * 2 * s * r.transpose();
    const Eigen::Vector3d g_w = contour_detail::normalize_backward(w, -weight * lambda * m);
    gNu.row(a) += (1 - s) * g_w.transpose();
    gNu.row(b) += s * g_w.transpose();
    const Eigen::Vector3d za = q.local_points.row(a).transpose(), zb = q.local_points.row(b).transpose();
    const Eigen::Vector3d d = zb - za;
    const double dd = d.squaredNorm();
    if (s > 0.0 && s < 1.0 && dd > 0) {
      // s = (y − z_a)·d / d·d at an interior closest point; only the normal term feels it.
      const double g_s = g_w.dot(q.local_normals.row(b).transpose() - q.local_normals.row(a).transpose());
      const Eigen::Vector3d wy = y - za;
      gS.row(k) += g_s * (d / dd).transpose();
      gZ.row(b) += g_s * ((wy - 2 * s * d) / dd).transpose();
      gZ.row(a) += g_s * ((-d - wy + 2 * s * d) / dd).transpose();
    }
  }
  if (grad) {
    // local = R (world − o): world gradients are Rᵀ · local ones; dE/dR = Σ g_local (world − o)ᵀ
    // (directions: Σ g_local worldᵀ); dE/do = −Rᵀ Σ g_local.
    const Eigen::Matrix3d& Rp = p.frame.rotation;
    const Eigen::Matrix3d& Rq = q.frame.rotation;
    gp->sample_points += gS * Rp;
    gp->sample_normals += gM * Rp;
    gp->rotation += gS.transpose() * (p.samples.points.rowwise() - p.frame.origin.transpose()) + gM.transpose() * p.samples.normals;
    gp->origin -= (gS.colwise().sum() * Rp).transpose();
    gq->points += gZ * Rq;
    gq->normals += gNu * Rq;
    gq->rotation += gZ.transpose() * (q.points.rowwise() - q.frame.origin.transpose()) + gNu.transpose() * q.normals;
    gq->origin -= (gZ.colwise().sum() * Rq).transpose();
  }
  return sum * weight;
}

// Which contours E_dis compares: every pair (null), or these pairs (p < q each), as the k-nearest
// objective of large collections uses (contour_flow.hpp, ContourOptions::neighbours).
using ContourPairs = std::vector<std::pair<int, int>>;

// E_dis(C) = Σ_{p<q} D(c_p, c_q) + D(c_q, c_p) (§4), over `pairs` when given. gradients: null, or
// filled with one complete gradient per contour.
inline double dissimilarity_energy(const std::vector<FramedContour>& contours, double lambda,
                                   std::vector<ContourGradient>* gradients = nullptr, const ContourPairs* pairs = nullptr) {
  double e = 0;
  const size_t n = contours.size();
  if (gradients) {
    gradients->resize(n);
    for (size_t p = 0; p < n; ++p) (*gradients)[p].reset(contours[p]);
  }
  auto directed = [&](size_t p, size_t q) {
    e += gradients ? directed_dissimilarity(contours[p], contours[q], lambda, &(*gradients)[p], &(*gradients)[q])
                   : directed_dissimilarity(contours[p], contours[q], lambda);
  };
  if (pairs) {
    for (const auto& [p, q] : *pairs) {
      directed(p, q);
      directed(q, p);
    }
  } else {
    for (size_t p = 0; p < n; ++p)
      for (size_t q = 0; q < n; ++q)
        if (p != q) directed(p, q);
  }
  if (gradients)
    for (size_t p = 0; p < n; ++p) finish_gradient(contours[p], (*gradients)[p]);
  return e;
}

// Convenience for callers with plain polylines (§7.4): D(c_p, c_q) + D(c_q, c_p) of two loops
// (#P by 3 points and unit normals each, side 0 on the left), each in its own local frame.
inline double symmetric_dissimilarity(const Eigen::MatrixXd& points_p, const Eigen::MatrixXd& normals_p,
                                      const Eigen::MatrixXd& points_q, const Eigen::MatrixXd& normals_q, double lambda,
                                      int sample_count, const Eigen::Vector3d& up,
                                      const LocalFrameOptions& frame_options = {}) {
  const FramedContour p = frame_contour(points_p, normals_p, sample_count, up, frame_options);
  const FramedContour q = frame_contour(points_q, normals_q, sample_count, up, frame_options);
  return directed_dissimilarity(p, q, lambda) + directed_dissimilarity(q, p, lambda);
}

}  // namespace icomp
