// The collection's shared up/front frame (§4 fixes loop frames "by the meshes' shared up/front
// axes"): +X the object's left, +Y up, +Z front (the glTF convention). Left/right is the normal of
// the bilateral symmetry plane. Up and front are, in this order of precedence: given (a manifest's
// "up" and "front"), from label hints (legs are down, the head is front), from the side the reference
// rests on (resting_side.hpp), or from the shape's own moments. Only the given directions and the
// label hints depend on anything but the geometry, so a turned copy of a collection whose names
// mean nothing to the hints gets the turned frame.
#pragma once

#include <Eigen/Core>
#include <Eigen/Eigenvalues>
#include <algorithm>
#include <cmath>
#include <limits>
#include <optional>
#include <string>
#include <vector>

#include "icomp/collection/alignment.hpp"
#include "icomp/collection/resting_side.hpp"
#include "icomp/core/mesh.hpp"

namespace icomp {

struct CanonicalFrameOptions {
  // Labels whose centroid marks a direction from the shape's centroid. Several labels of one
  // kind are averaged; labels a collection lacks are ignored.
  std::vector<std::string> down_labels = {"leg", "foot", "lowerleg", "upperleg"};
  // Roughly upright, limb-like labels: their surface normals are nearly horizontal, so the
  // direction the normals avoid is up (more exact than centroids, which a raised head tilts).
  std::vector<std::string> upright_labels = {"leg", "lowerleg", "upperleg"};
  double upright_anisotropy = 0.5;  // smallest / middle eigenvalue of the normal tensor below which it counts
  std::vector<std::string> up_labels = {"hair"};
  std::vector<std::string> front_labels = {"head", "nose", "face", "mouth"};
  std::vector<std::string> back_labels = {"tail", "back", "backsupport"};
  int symmetry_samples = 600;  // face centroids per mesh compared under each candidate reflection
  int symmetry_meshes = 4;     // meshes voting for the symmetry plane
  // Directions fixed by the user, in the aligned (= the reference mesh's own) coordinates; front
  // is made perpendicular to up.
  std::optional<Eigen::Vector3d> up, front;
  int reference = 0;  // the mesh whose resting side can decide up
  RestingSideOptions resting;
  // The resting side decides up only when it is clear: it holds the shape at least this well
  // (RestingSide::hold) and this many times better than any standing side more than 30° away.
  double resting_min_hold = 0.05;
  double resting_clear_ratio = 2.0;
};

struct CanonicalFrame {
  Similarity transform;   // aligned (reference) coordinates -> canonical coordinates
  double symmetry_error = 0;  // mean label-aware reflection distance / shape size (0 = mirror-symmetric)
  std::string up_from, front_from;  // what decided each axis, for the report
  // Set when the label hints point up more than 90° away from the side the reference clearly
  // rests on (the geometry decided): the two directions, canonical coordinates.
  bool hints_disagree = false;
  Eigen::Vector3d hinted_up = Eigen::Vector3d::Zero();
};

namespace frame_detail {

struct Sample {
  Eigen::Vector3d p;
  int label;
};

inline std::vector<Sample> face_samples(const Mesh& m, int count) {
  std::vector<Sample> s;
  const int nf = m.num_faces();
  if (nf == 0) return s;
  const int stride = std::max(1, nf / std::max(count, 1));
  for (int f = 0; f < nf; f += stride) {
    const Eigen::Vector3d g = (m.V.row(m.F(f, 0)) + m.V.row(m.F(f, 1)) + m.V.row(m.F(f, 2))).transpose() / 3.0;
    s.push_back({g, m.has_labels() ? m.labels(f) : 0});
  }
  return s;
}

// Mean distance from each reflected sample to the nearest sample of the same label.
inline double reflection_error(const std::vector<Sample>& s, const Eigen::Vector3d& c, const Eigen::Vector3d& n) {
  double total = 0;
  for (const auto& a : s) {
    const Eigen::Vector3d r = a.p - 2.0 * (a.p - c).dot(n) * n;
    double best = std::numeric_limits<double>::infinity();
    for (const auto& b : s)
      if (b.label == a.label) best = std::min(best, (b.p - r).squaredNorm());
    total += std::sqrt(best);
  }
  return s.empty() ? 0 : total / static_cast<double>(s.size());
}

// Mean over hinted labels of (label centroid - c), each label's centroid pooled over all meshes.
// moments[m][l] are the label moments of mesh m.
inline Eigen::Vector3d hint_vector(const std::vector<std::vector<RegionMoments>>& moments,
                                   const std::vector<std::string>& names, const std::vector<std::string>& hints,
                                   const Eigen::Vector3d& c, int& found) {
  Eigen::Vector3d sum = Eigen::Vector3d::Zero();
  found = 0;
  for (const auto& h : hints) {
    const auto it = std::find(names.begin(), names.end(), h);
    if (it == names.end()) continue;
    const size_t label = static_cast<size_t>(it - names.begin());
    Eigen::Vector3d acc = Eigen::Vector3d::Zero();
    double area = 0;
    for (const auto& mom : moments)
      if (label < mom.size() && mom[label].area > 0) {
        acc += mom[label].area * mom[label].centroid;
        area += mom[label].area;
      }
    if (area <= 0) continue;
    sum += acc / area - c;
    ++found;
  }
  return found ? Eigen::Vector3d(sum / found) : Eigen::Vector3d::Zero();
}

// The axis the surface normals of the upright labels avoid (their normal tensor's weakest
// direction), or zero when those labels are absent or not clearly limb-like.
inline Eigen::Vector3d upright_axis(const std::vector<Mesh>& meshes, const std::vector<std::string>& names,
                                    const CanonicalFrameOptions& options) {
  std::vector<char> upright(names.size(), 0);
  bool any = false;
  for (size_t l = 0; l < names.size(); ++l)
    if (std::find(options.upright_labels.begin(), options.upright_labels.end(), names[l]) != options.upright_labels.end())
      upright[l] = 1, any = true;
  if (!any) return Eigen::Vector3d::Zero();
  Eigen::Matrix3d N = Eigen::Matrix3d::Zero();
  for (const auto& m : meshes)
    for (Eigen::Index f = 0; f < m.F.rows(); ++f) {
      if (!m.has_labels() || !upright[m.labels(f)]) continue;
      const Eigen::Vector3d a = m.V.row(m.F(f, 0)), b = m.V.row(m.F(f, 1)), c = m.V.row(m.F(f, 2));
      const Eigen::Vector3d n = (b - a).cross(c - a);  // length 2·area
      const double len = n.norm();
      if (len > 0) N += n * n.transpose() / len;  // area-weighted n nᵀ
    }
  Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d> es(N);
  if (!(es.eigenvalues()(1) > 0) || es.eigenvalues()(0) > options.upright_anisotropy * es.eigenvalues()(1))
    return Eigen::Vector3d::Zero();
  return es.eigenvectors().col(0);
}

// Sign making the shape's third moment along axis a positive (a deterministic tie-break).
inline double skew_sign(const std::vector<Mesh>& meshes, const Eigen::Vector3d& c, const Eigen::Vector3d& a) {
  double m3 = 0;
  for (const auto& m : meshes)
    for (Eigen::Index v = 0; v < m.V.rows(); ++v) m3 += std::pow((m.V.row(v).transpose() - c).dot(a), 3);
  return m3 < 0 ? -1.0 : 1.0;
}

}  // namespace frame_detail

// `meshes` are already aligned to each other, sharing collection-wide `label_names`.
inline CanonicalFrame canonical_frame(const std::vector<Mesh>& meshes, const std::vector<std::string>& label_names,
                                      const CanonicalFrameOptions& options = {}) {
  using namespace frame_detail;
  CanonicalFrame frame;
  RegionMoments all;
  for (const auto& m : meshes) {
    const RegionMoments s = shape_moments(m.V, m.F);
    all.area += s.area;
    all.centroid += s.area * s.centroid;
    all.covariance += s.area * (s.covariance + s.centroid * s.centroid.transpose());
  }
  if (!(all.area > 0)) return frame;
  const Eigen::Vector3d c = all.centroid / all.area;
  const Eigen::Matrix3d cov = all.covariance / all.area - c * c.transpose();
  Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d> es(cov);
  const double size = std::sqrt(std::max(es.eigenvalues().sum(), 1e-300));

  // Symmetry normal: the principal axis whose mirror plane (through the centroid) maps each
  // labelled region best onto itself.
  int best_axis = 0;
  double best_err = std::numeric_limits<double>::infinity();
  for (int a = 0; a < 3; ++a) {
    double err = 0;
    const int nm = std::min<int>(static_cast<int>(meshes.size()), options.symmetry_meshes);
    for (int m = 0; m < nm; ++m)
      err += reflection_error(face_samples(meshes[m], options.symmetry_samples), c, es.eigenvectors().col(a));
    if (err < best_err) { best_err = err; best_axis = a; }
  }
  const Eigen::Vector3d normal = es.eigenvectors().col(best_axis);
  frame.symmetry_error = best_err / std::max<int>(1, std::min<int>(static_cast<int>(meshes.size()), options.symmetry_meshes)) / size;
  auto in_plane = [&](Eigen::Vector3d v) { return Eigen::Vector3d(v - v.dot(normal) * normal); };

  std::vector<std::vector<RegionMoments>> moments;
  for (const auto& m : meshes)
    moments.push_back(region_moments(m.V, m.F, m.labels, static_cast<int>(label_names.size())));
  int n_down = 0, n_up = 0, n_front = 0, n_back = 0;
  const Eigen::Vector3d u = in_plane(hint_vector(moments, label_names, options.up_labels, c, n_up) -
                                     hint_vector(moments, label_names, options.down_labels, c, n_down));
  const Eigen::Vector3d f = in_plane(hint_vector(moments, label_names, options.front_labels, c, n_front) -
                                     hint_vector(moments, label_names, options.back_labels, c, n_back));
  // Sagittal-plane axes in order of spread, the fallback when hints say nothing.
  Eigen::Vector3d sag[2];
  int k = 0;
  for (int a = 2; a >= 0; --a)
    if (a != best_axis) sag[k++] = es.eigenvectors().col(a);
  const double tiny = 0.02 * size;
  Eigen::Vector3d up = Eigen::Vector3d::Zero(), front = Eigen::Vector3d::Zero();
  if (options.up && options.up->norm() > 0) {
    up = options.up->normalized();
    frame.up_from = "manifest";
  } else {
    Eigen::Vector3d hinted = Eigen::Vector3d::Zero();
    std::string hinted_from;
    const Eigen::Vector3d axis = in_plane(upright_axis(meshes, label_names, options));
    if (u.norm() > tiny && axis.norm() > 0.5 && std::abs(axis.normalized().dot(u.normalized())) > 0.5) {
      hinted = axis.normalized();
      if (hinted.dot(u) < 0) hinted = -hinted;
      hinted_from = "upright labels";
    } else if (u.norm() > tiny) {
      hinted = u.normalized();
      hinted_from = "labels";
    }
    // The side the reference rests on, searched from a direction the shape itself fixes.
    RestingSide rest;
    if (options.reference >= 0 && options.reference < static_cast<int>(meshes.size())) {
      const Mesh& ref = meshes[static_cast<size_t>(options.reference)];
      const RegionMoments rm = shape_moments(ref.V, ref.F);
      const double ref_size = std::sqrt(std::max(rm.covariance.trace(), 1e-300));
      const Eigen::Vector3d start = sag[0] * skew_sign(meshes, c, sag[0]);
      rest = resting_side(ref.V, rm.centroid, normal, start, ref_size, options.resting);
    }
    const bool rest_clear = rest.found && rest.hold >= options.resting_min_hold &&
                            rest.hold >= options.resting_clear_ratio * rest.runner_up;
    if (hinted.norm() > 0 && rest_clear && hinted.dot(rest.up) < 0) {
      up = rest.up;
      frame.up_from = "the side the reference rests on (the label hints point the other way)";
      frame.hints_disagree = true;
      frame.hinted_up = hinted;
    } else if (hinted.norm() > 0) {
      up = hinted;
      frame.up_from = hinted_from;
    } else if (rest_clear) {
      up = rest.up;
      frame.up_from = "the side the reference rests on";
    }
  }
  if (options.front && options.front->norm() > 0) {
    const Eigen::Vector3d given = options.front->normalized();
    if (up.norm() > 0) {
      front = (given - given.dot(up) * up).normalized();
    } else {
      front = given;
      Eigen::Vector3d side = normal - normal.dot(front) * front;  // the symmetry normal, made perpendicular to front
      if (side.norm() < 1e-6) side = sag[0] - sag[0].dot(front) * front;
      up = front.cross(side).normalized();
      up *= skew_sign(meshes, c, up);
      frame.up_from = "shape";
    }
    frame.front_from = "manifest";
  } else if (up.norm() > 0) {
    const Eigen::Vector3d fo = f - f.dot(up) * up;
    if (fo.norm() > tiny && fo.norm() > 0.25 * f.norm()) {
      front = fo.normalized();
      frame.front_from = "labels";
    } else {
      Eigen::Vector3d side = normal - normal.dot(up) * up;  // the symmetry normal, made perpendicular to up
      if (side.norm() < 1e-6) side = sag[0] - sag[0].dot(up) * up;
      front = side.cross(up).normalized();
      front *= skew_sign(meshes, c, front);
      frame.front_from = "shape";
    }
  } else if (f.norm() > tiny) {
    front = f.normalized();
    frame.front_from = "labels";
    up = normal.cross(front).normalized();
    up *= skew_sign(meshes, c, up);
    frame.up_from = "shape";
  } else {
    front = sag[0] * skew_sign(meshes, c, sag[0]);
    up = sag[1] - sag[1].dot(front) * front;
    up = up.normalized() * skew_sign(meshes, c, up);
    frame.up_from = frame.front_from = "shape";
  }
  const Eigen::Vector3d left = up.cross(front).normalized();
  Eigen::Matrix3d R;
  R.row(0) = left.transpose();
  R.row(1) = up.transpose();
  R.row(2) = front.transpose();
  frame.transform.rotation = R;
  frame.transform.scale = 1.0;
  frame.transform.translation = -R * c;
  frame.hinted_up = R * frame.hinted_up;
  return frame;
}

}  // namespace icomp
