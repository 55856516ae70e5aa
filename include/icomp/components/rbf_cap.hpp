// RBF cap (§6, Carr et al. 2001): one height field per border over the common loop's planar domain,
// h(x,y) = Σ_j w_j φ(‖(x,y) − c_j‖) + a + b·x + c·y with polyharmonic φ, centres on a grid inside
// the loop plus loop vertices. Weights fit the loop (least squares, small ‖w‖) subject to ray-cast
// bounds z⁻ + margin ≤ h(s) ≤ z⁺ − margin at interior samples (z⁻ from slot_a's meshes below the
// cap, z⁺ from slot_b's above), so the cap penetrates no mesh:
// a convex QP solved with the interior-point solver when the unconstrained fit violates a bound.
#pragma once

#include <Eigen/Cholesky>
#include <Eigen/Core>
#include <Eigen/Geometry>  // cross products in spatial/aabb_tree.hpp
#include <Eigen/SparseCore>
#include <algorithm>
#include <cmath>
#include <limits>
#include <string>
#include <vector>

#include "icomp/components/triangulate.hpp"
#include "icomp/core/error.hpp"
#include "icomp/optim/interior_point.hpp"
#include "icomp/spatial/aabb_tree.hpp"

namespace icomp {

enum class RbfKernel { Cubic, ThinPlate };

struct CapOptions {
  RbfKernel kernel = RbfKernel::Cubic;  // φ(r) = r³; ThinPlate: r² log r (§6, Carr et al. 2001)
  double centre_spacing = 0.125;        // RBF centre grid step, fraction of the loop's xy diameter
  int max_loop_centres = 48;            // loop vertices used as centres (evenly subsampled)
  double sample_spacing = 1.0 / 18;     // interior cap point / bound sample step, fraction of diameter
  double smoothness = 1e-3;             // μ of μ‖w‖² against the loop fit (normalised units) (§6)
  double margin = 0.2;                  // gap kept between cap and every mesh, in model units (mm)
  int crossing_rounds = 4;              // refits adding samples where a component's cap crosses its surface (seal.hpp)
  InteriorPointOptions solver = tight_solver();  // for the constrained fit

  // The cap's interior is only weakly pinned by μ‖w‖², so the QP needs a tighter KKT tolerance than
  // the solver's default to land on its optimum rather than anywhere feasible.
  static InteriorPointOptions tight_solver() {
    InteriorPointOptions o;
    o.tolerance = 1e-10;
    o.kkt_solver = KktSolver::Dense;
    return o;
  }
};

struct RbfCap {
  RbfKernel kernel = RbfKernel::Cubic;
  double scale = 1;             // lengths are divided by this inside φ, for conditioning
  Eigen::MatrixXd centres;      // #C by 2, common frame, divided by scale
  Eigen::VectorXd weights;      // #C
  Eigen::Vector3d affine = Eigen::Vector3d::Zero();  // a, b, c (normalised)
  int bound_samples = 0;        // samples with at least one finite ray-cast bound
  int active_bounds = 0;        // bounds met with equality (within 1e-5 of the scale)
  bool constrained = false;     // the interior-point solve was needed
  double margin = 0;            // the gap to the meshes that was kept (options.margin, or less where none fit)

  double height(double x, double y) const {
    const double px = x / scale, py = y / scale;
    double h = affine(0) + affine(1) * px + affine(2) * py;
    for (Eigen::Index j = 0; j < centres.rows(); ++j) h += weights(j) * phi(std::hypot(px - centres(j, 0), py - centres(j, 1)));
    return h * scale;
  }
  double phi(double r) const {
    if (kernel == RbfKernel::Cubic) return r * r * r;
    return r > 0 ? r * r * std::log(r) : 0.0;
  }
};

// The same surface in a frame turned half a turn about x, (x, y, z) → (x, −y, −z): the height
// field h'(x, y) = −h(x, −y). Bounds, margin and counts carry over (the sides exchange below/above).
inline RbfCap half_turned_about_x(const RbfCap& cap) {
  RbfCap out = cap;
  out.centres.col(1) *= -1;
  out.weights *= -1;
  out.affine(0) *= -1;
  out.affine(1) *= -1;
  return out;
}

// Regular grid points (#S by 2, step `spacing`) strictly inside the polygon loop2d (#L by 2) and at
// least `clearance` from its boundary, row by row (deterministic order).
inline Eigen::MatrixXd grid_inside(const Eigen::MatrixXd& loop2d, double spacing, double clearance) {
  std::vector<int> idx(loop2d.rows());
  for (int i = 0; i < static_cast<int>(idx.size()); ++i) idx[i] = i;
  const Eigen::Vector2d lo = loop2d.colwise().minCoeff().transpose(), hi = loop2d.colwise().maxCoeff().transpose();
  const Eigen::Vector2d centre = 0.5 * (lo + hi);
  const int nx = static_cast<int>(std::ceil(0.5 * (hi.x() - lo.x()) / spacing)),
            ny = static_cast<int>(std::ceil(0.5 * (hi.y() - lo.y()) / spacing));
  std::vector<Eigen::Vector2d> pts;
  for (int j = -ny; j <= ny; ++j)
    for (int i = -nx; i <= nx; ++i) {
      const Eigen::Vector2d p = centre + spacing * Eigen::Vector2d(i, j);
      if (planar::inside_polygon(p, loop2d, idx) && planar::distance_to_polygon(p, loop2d, idx) >= clearance)
        pts.push_back(p);
    }
  Eigen::MatrixXd out(static_cast<Eigen::Index>(pts.size()), 2);
  for (size_t i = 0; i < pts.size(); ++i) out.row(i) = pts[i].transpose();
  return out;
}

// The step of the cap's sample grid: options.sample_spacing of the common loop's xy diameter.
inline double cap_sample_step(const Eigen::MatrixXd& common_loop, const CapOptions& options) {
  const Eigen::MatrixXd loop2d = common_loop.leftCols(2);
  return options.sample_spacing * (loop2d.colwise().maxCoeff() - loop2d.colwise().minCoeff()).norm();
}

// The cap's interior points and bound samples for a common loop: one grid for the whole border.
inline Eigen::MatrixXd cap_interior_points(const Eigen::MatrixXd& common_loop, const CapOptions& options) {
  const double step = cap_sample_step(common_loop, options);
  return grid_inside(common_loop.leftCols(2), step, 0.6 * step);
}

namespace rbf_detail {

// The RBF centres, divided by cap.scale: a grid inside the loop, then loop vertices (evenly
// subsampled).
inline Eigen::MatrixXd cap_centres(const Eigen::MatrixXd& loop2d, double diameter, double scale, const CapOptions& options) {
  const int L = static_cast<int>(loop2d.rows());
  const Eigen::MatrixXd grid = grid_inside(loop2d, options.centre_spacing * diameter, 0.25 * options.centre_spacing * diameter);
  const int loop_centres = std::min(L, options.max_loop_centres);
  Eigen::MatrixXd centres(grid.rows() + loop_centres, 2);
  centres.topRows(grid.rows()) = grid / scale;
  for (int k = 0; k < loop_centres; ++k)
    centres.row(grid.rows() + k) = loop2d.row(static_cast<int>((static_cast<long>(k) * L) / loop_centres)) / scale;
  return centres;
}

// The row of (x, y) in the design matrix: φ to every centre, then 1, x, y (normalised).
inline Eigen::RowVectorXd design_row(const RbfCap& cap, double x, double y) {
  const int C = static_cast<int>(cap.centres.rows()), n = C + 3;
  Eigen::RowVectorXd row(n);
  const double px = x / cap.scale, py = y / cap.scale;
  for (int j = 0; j < C; ++j) row(j) = cap.phi(std::hypot(px - cap.centres(j, 0), py - cap.centres(j, 1)));
  row(C) = 1;
  row(C + 1) = px;
  row(C + 2) = py;
  return row;
}

// Per sample: its design row (G), the ray-cast bounds on the cap (model units, ±∞ where none)
// and how many samples have at least one.
struct SampleBounds {
  Eigen::MatrixXd G;
  Eigen::VectorXd top, bottom;
  int bound_samples = 0;
};

// Bounds from rays cast along ±z from the frame's plane (s, 0), against every mesh (§6). The
// cap must pass above slot_a's surfaces and below slot_b's: walking up from the plane, slot_a
// surfaces met before the first slot_b one push the cap up (a rim that is not planar can put
// them above the plane), and the first slot_b surface caps it; walking down, the same with the
// sides exchanged. Taking the nearest surface either way as the bound, whatever its side, put the
// cap on the wrong side of such a surface.
inline SampleBounds ray_cast_bounds(const RbfCap& cap, const Eigen::MatrixXd& samples, const std::vector<const TriangleTree*>& below,
                                    const std::vector<const TriangleTree*>& above) {
  const int S = static_cast<int>(samples.rows()), n = static_cast<int>(cap.centres.rows()) + 3;
  SampleBounds b;
  b.G.resize(S, n);
  b.top = Eigen::VectorXd::Constant(S, INFINITY);
  b.bottom = Eigen::VectorXd::Constant(S, -INFINITY);
  std::vector<std::pair<double, bool>> hits;  // (distance from the plane, on slot_a's side)
  for (int s = 0; s < S; ++s) {
    b.G.row(s) = design_row(cap, samples(s, 0), samples(s, 1));
    const Eigen::Vector3d origin(samples(s, 0), samples(s, 1), 0.0);
    for (const double dir : {1.0, -1.0}) {
      hits.clear();
      for (const bool side_a : {true, false})
        for (const TriangleTree* tree : side_a ? below : above)
          for (const RayHit& h : tree->all_hits(origin, Eigen::Vector3d(0, 0, dir))) hits.push_back({h.t, side_a});
      std::sort(hits.begin(), hits.end());
      for (const auto& [t, side_a] : hits) {
        const double z = dir * t;
        if (side_a) b.bottom(s) = std::max(b.bottom(s), z);
        else b.top(s) = std::min(b.top(s), z);
        if (side_a != (dir > 0)) break;  // the other side's surface ends the walk
      }
    }
    if (std::isfinite(b.top(s)) || std::isfinite(b.bottom(s))) ++b.bound_samples;
  }
  return b;
}

// The QP's bounds on G x (normalised) keeping the margin `wanted` to the meshes.
inline void bounds_with_margin(const SampleBounds& b, double wanted, double scale, Eigen::VectorXd& lower, Eigen::VectorXd& upper) {
  for (int s = 0; s < static_cast<int>(b.top.size()); ++s) {
    // Where the meshes leave less than two margins of room, keep the cap midway between them;
    // where they leave none (they cross each other there), the sample bounds nothing.
    const double room = b.top(s) - b.bottom(s);
    if (!(room > 0)) {
      upper(s) = INFINITY;
      lower(s) = -INFINITY;
      continue;
    }
    const double margin = std::min(wanted, 0.25 * room);
    upper(s) = std::isfinite(b.top(s)) ? (b.top(s) - margin) / scale : INFINITY;
    lower(s) = std::isfinite(b.bottom(s)) ? (b.bottom(s) + margin) / scale : -INFINITY;
  }
}

// The constrained fit from x: its solution, whether any bound was needed, and why the solver
// failed ("" when it did not).
struct BoundedFit {
  Eigen::VectorXd x;
  bool constrained = false;
  std::string failure;
};

// min ½ xᵀHx + gᵀx subject to lower ≤ G x ≤ upper, from x (Hs: H's lower triangle, sparse).
inline Expected<BoundedFit> fit_within_bounds(const Eigen::MatrixXd& H, const Eigen::SparseMatrix<double>& Hs, const Eigen::VectorXd& g,
                                              const Eigen::MatrixXd& G, const Eigen::VectorXd& lower, const Eigen::VectorXd& upper,
                                              const Eigen::VectorXd& x, const InteriorPointOptions& solver) {
  const int S = static_cast<int>(G.rows()), n = static_cast<int>(G.cols());
  BoundedFit fit;
  fit.x = x;
  const double tol = 1e-9;
  auto violated = [&](const Eigen::VectorXd& v, std::vector<char>& in_set) {
    bool any = false;
    const Eigen::VectorXd gx = G * v;
    for (int s = 0; s < S; ++s)
      if (!in_set[s] && (gx(s) < lower(s) - tol || gx(s) > upper(s) + tol)) in_set[s] = 1, any = true;
    return any;
  };
  // Constraint generation: solve with the bounds violated so far until none is violated.
  std::vector<char> working(S, 0);
  while (fit.failure.empty() && violated(fit.x, working)) {
    fit.constrained = true;
    std::vector<int> rows;
    for (int s = 0; s < S; ++s)
      if (working[s]) rows.push_back(s);
    const int m = static_cast<int>(rows.size());
    Eigen::MatrixXd Gw(m, n);
    NlpProblem qp;
    qp.num_variables = n;
    qp.g_lower.resize(m);
    qp.g_upper.resize(m);
    for (int r = 0; r < m; ++r) {
      Gw.row(r) = G.row(rows[r]);
      qp.g_lower(r) = lower(rows[r]);
      qp.g_upper(r) = upper(rows[r]);
    }
    const Eigen::SparseMatrix<double> Gs = Gw.sparseView(0.0, 0.0);
    qp.objective = [&](const Eigen::VectorXd& v, double& f) { f = 0.5 * v.dot(H * v) + g.dot(v); return true; };
    qp.gradient = [&](const Eigen::VectorXd& v, Eigen::VectorXd& grad) { grad = H * v + g; return true; };
    qp.constraints = [&](const Eigen::VectorXd& v, Eigen::VectorXd& c) { c = Gw * v; return true; };
    qp.jacobian = [&](const Eigen::VectorXd&, Eigen::SparseMatrix<double>& J) { J = Gs; return true; };
    qp.hessian = [&](const Eigen::VectorXd&, double sigma, const Eigen::VectorXd&, Eigen::SparseMatrix<double>& Hl) {
      Hl = sigma * Hs;
      return true;
    };
    ICOMP_TRY_ASSIGN(const NlpResult result, solve_interior_point(qp, fit.x, solver));
    if (result.status != SolverStatus::Optimal && !(result.constraint_violation < 1e-7))
      fit.failure = std::string(to_string(result.status)) + ": " + result.message;
    else
      fit.x = result.x;
  }
  return fit;
}

}  // namespace rbf_detail

// common_loop: #L by 3, the border's common loop in its frame (roughly in the xy-plane). below,
// above: every mesh of slot_a's side (−z) and of slot_b's side (+z), in the same frame. samples:
// #S by 2 interior points where the bounds apply (cap_interior_points). `border` names the border
// in errors.
inline Expected<RbfCap> fit_cap(const Eigen::MatrixXd& common_loop, const std::vector<const TriangleTree*>& below,
                                const std::vector<const TriangleTree*>& above, const Eigen::MatrixXd& samples,
                                const CapOptions& options, const std::string& border) {
  using namespace rbf_detail;
  const std::string who = "border '" + border + "'";
  const int L = static_cast<int>(common_loop.rows());
  if (L < 3 || common_loop.cols() != 3)
    return make_error(ErrorCode::InvalidArgument, who + ": the common loop needs at least 3 points (#L by 3)");
  if (!(options.centre_spacing > 0) || !(options.sample_spacing > 0) || !(options.smoothness > 0) ||
      !(options.margin >= 0) || options.max_loop_centres < 3)
    return make_error(ErrorCode::InvalidArgument, who + ": cap options must be positive (spacings, smoothness, margin)");
  const Eigen::MatrixXd loop2d = common_loop.leftCols(2);
  std::vector<int> idx(L);
  for (int i = 0; i < L; ++i) idx[i] = i;
  if (const auto crossing = planar::self_crossing(loop2d, idx))
    return make_error(ErrorCode::Topology, who + ": the common loop does not project to a simple polygon in its "
                                                 "frame's plane (edges " + std::to_string(crossing->first) + " and " +
                                                 std::to_string(crossing->second) + " cross); the loop is too far from planar for a height-field cap");

  RbfCap cap;
  cap.kernel = options.kernel;
  const double diameter = (loop2d.colwise().maxCoeff() - loop2d.colwise().minCoeff()).norm();
  cap.scale = 0.5 * diameter;
  cap.centres = cap_centres(loop2d, diameter, cap.scale, options);
  const int C = static_cast<int>(cap.centres.rows()), n = C + 3;

  Eigen::MatrixXd A(L, n);
  Eigen::VectorXd z(L);
  for (int i = 0; i < L; ++i) {
    A.row(i) = design_row(cap, common_loop(i, 0), common_loop(i, 1));
    z(i) = common_loop(i, 2) / cap.scale;
  }
  // f(x) = (‖Ax − z‖² + μ‖w‖²) / μ = ½ xᵀHx + gᵀx + const; dividing by μ gives the weakly
  // determined directions unit curvature, which is what the solver's tolerances are relative to.
  Eigen::MatrixXd H = (2 / options.smoothness) * A.transpose() * A;
  H.diagonal().head(C).array() += 2;
  const Eigen::VectorXd g = (-2 / options.smoothness) * A.transpose() * z;
  Eigen::LDLT<Eigen::MatrixXd> ldlt(H);
  Eigen::VectorXd x = ldlt.solve(-g);
  if (ldlt.info() != Eigen::Success || !x.allFinite())
    return make_error(ErrorCode::Numerical, who + ": the cap's least-squares fit is singular (degenerate loop?)");

  const int S = static_cast<int>(samples.rows());
  const SampleBounds bounds = ray_cast_bounds(cap, samples, below, above);
  cap.bound_samples = bounds.bound_samples;
  const Eigen::VectorXd unconstrained = x;
  Eigen::VectorXd lower(S), upper(S);
  // The QP's Hessian never changes: built once for every constraint-generation round.
  const Eigen::SparseMatrix<double> Hs = Eigen::MatrixXd(H.triangularView<Eigen::Lower>()).sparseView(0.0, 0.0);
  // Many meshes can leave a cap no room to keep the full margin everywhere at once; the margin
  // then shrinks (to a quarter, then none) before the fit is given up.
  std::vector<double> margins{options.margin};
  if (options.margin > 0) margins.insert(margins.end(), {0.25 * options.margin, 0.0});
  for (const double wanted : margins) {
    cap.margin = wanted;
    bounds_with_margin(bounds, wanted, cap.scale, lower, upper);
    ICOMP_TRY_ASSIGN(const BoundedFit fit, fit_within_bounds(H, Hs, g, bounds.G, lower, upper, unconstrained, options.solver));
    cap.constrained = cap.constrained || fit.constrained;
    x = fit.x;
    if (fit.failure.empty()) break;
    if (wanted == margins.back())
      return make_error(ErrorCode::Numerical, who + ": the cap's constrained fit failed (" + fit.failure +
                                                  "); the meshes leave no room for a cap between them");
  }
  const Eigen::VectorXd gx = bounds.G * x;
  for (int s = 0; s < S; ++s)
    if (std::abs(gx(s) - lower(s)) < 1e-5 || std::abs(gx(s) - upper(s)) < 1e-5) ++cap.active_bounds;
  cap.weights = x.head(C);
  cap.affine = x.tail(3);
  return cap;
}

}  // namespace icomp
