// Interior-point solver against IPOPT (C++ TNLP interface) on the Hock–Schittkowski problems and
// on §5.1 common-loop instances: synthetic perturbed loops, and every border of the lpsb FourLeg
// collection (its semantic borders, in their local frames as the pipeline builds them; skipped
// without ../shared/data). Per problem the iterations, objective and median wall time of both, and
// their ratio (target: same optimum, ours no slower). Also a scalable sparse problem (the soap film of
// tests/optim_problems/minimal_surface.hpp, up to 10,000 variables). Rows named "lbfgs ..." solve the HS and soap
// film NLPs without second derivatives: our limited-memory BFGS against IPOPT's
// hessian_approximation limited-memory (both keep 6 pairs). The §5.1 NLP as stated is only piecewise
// smooth (its loops are polylines), where secant pairs that straddle a vertex mislead any
// quasi-Newton method: on the M=2 instances neither solver's limited-memory mode converged in 3000
// iterations, so those rows are left out.
// usage: bench_optim_ipopt [FourLeg folder] [--only TEXT]   (--only: just the rows whose name holds TEXT)
#define ICOMP_GLTF_IMPLEMENTATION
#include "icomp/io/gltf.hpp"

#include <IpIpoptApplication.hpp>
#include <IpSolveStatistics.hpp>
#include <IpTNLP.hpp>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <map>
#include <random>
#include <string>
#include <utility>
#include <vector>

#include "bench_support.hpp"
#include "icomp/collection/load_collection.hpp"
#include "icomp/loops/common_loop.hpp"
#include "icomp/pipeline.hpp"
#include "optim_problems/hock_schittkowski.hpp"
#include "optim_problems/minimal_surface.hpp"
#include "icomp/optim/interior_point.hpp"

using namespace icomp;

namespace {

// Any NlpProblem as an IPOPT TNLP. Sparsity patterns are read from the callbacks at x0 (they are
// constant for every problem here); values at other points are scattered into that pattern.
class NlpAdapter : public Ipopt::TNLP {
 public:
  NlpAdapter(const NlpProblem& p, const Eigen::VectorXd& x0) : p_(p), x0_(x0) {
    const int n = p.num_variables, m = p.num_constraints();
    if (m > 0) {
      Eigen::SparseMatrix<double> J(m, n);
      p.jacobian(x0, J);
      for (int k = 0; k < J.outerSize(); ++k)
        for (Eigen::SparseMatrix<double>::InnerIterator it(J, k); it; ++it) add(jac_, it.row(), it.col());
    }
    Eigen::SparseMatrix<double> H(n, n);
    p.hessian(x0, 1.0, Eigen::VectorXd::Ones(m), H);
    for (int k = 0; k < H.outerSize(); ++k)
      for (Eigen::SparseMatrix<double>::InnerIterator it(H, k); it; ++it)
        if (it.row() >= it.col()) add(hess_, it.row(), it.col());
  }

  double objective = NAN;
  Eigen::VectorXd x;

  bool get_nlp_info(Ipopt::Index& n, Ipopt::Index& m, Ipopt::Index& nnz_jac, Ipopt::Index& nnz_h,
                    IndexStyleEnum& style) override {
    n = p_.num_variables;
    m = p_.num_constraints();
    nnz_jac = static_cast<Ipopt::Index>(jac_.rows.size());
    nnz_h = static_cast<Ipopt::Index>(hess_.rows.size());
    style = C_STYLE;
    return true;
  }
  bool get_bounds_info(Ipopt::Index n, Ipopt::Number* xl, Ipopt::Number* xu, Ipopt::Index m, Ipopt::Number* gl,
                       Ipopt::Number* gu) override {
    auto clip = [](double v) { return std::isfinite(v) ? v : (v > 0 ? 1e19 : -1e19); };
    for (int i = 0; i < n; ++i) {
      xl[i] = clip(p_.x_lower.size() ? p_.x_lower[i] : -INFINITY);
      xu[i] = clip(p_.x_upper.size() ? p_.x_upper[i] : INFINITY);
    }
    for (int i = 0; i < m; ++i) {
      gl[i] = clip(p_.g_lower[i]);
      gu[i] = clip(p_.g_upper[i]);
    }
    return true;
  }
  bool get_starting_point(Ipopt::Index n, bool, Ipopt::Number* x, bool, Ipopt::Number*, Ipopt::Number*,
                          Ipopt::Index, bool, Ipopt::Number*) override {
    for (int i = 0; i < n; ++i) x[i] = x0_[i];
    return true;
  }
  bool eval_f(Ipopt::Index n, const Ipopt::Number* x, bool, Ipopt::Number& f) override {
    return p_.objective(map(x, n), f);
  }
  bool eval_grad_f(Ipopt::Index n, const Ipopt::Number* x, bool, Ipopt::Number* g) override {
    Eigen::VectorXd v(n);
    if (!p_.gradient(map(x, n), v)) return false;
    for (int i = 0; i < n; ++i) g[i] = v[i];
    return true;
  }
  bool eval_g(Ipopt::Index n, const Ipopt::Number* x, bool, Ipopt::Index m, Ipopt::Number* g) override {
    Eigen::VectorXd v(m);
    if (!p_.constraints(map(x, n), v)) return false;
    for (int i = 0; i < m; ++i) g[i] = v[i];
    return true;
  }
  bool eval_jac_g(Ipopt::Index n, const Ipopt::Number* x, bool, Ipopt::Index m, Ipopt::Index, Ipopt::Index* rows,
                  Ipopt::Index* cols, Ipopt::Number* values) override {
    if (!values) return structure(jac_, rows, cols);
    Eigen::SparseMatrix<double> J(m, n);
    if (!p_.jacobian(map(x, n), J)) return false;
    return scatter(jac_, J, values, false);
  }
  bool eval_h(Ipopt::Index n, const Ipopt::Number* x, bool, Ipopt::Number obj_factor, Ipopt::Index m,
              const Ipopt::Number* lambda, bool, Ipopt::Index, Ipopt::Index* rows, Ipopt::Index* cols,
              Ipopt::Number* values) override {
    if (!values) return structure(hess_, rows, cols);
    Eigen::SparseMatrix<double> H(n, n);
    if (!p_.hessian(map(x, n), obj_factor, map(lambda, m), H)) return false;
    return scatter(hess_, H, values, true);
  }
  void finalize_solution(Ipopt::SolverReturn, Ipopt::Index n, const Ipopt::Number* x, const Ipopt::Number*,
                         const Ipopt::Number*, Ipopt::Index, const Ipopt::Number*, const Ipopt::Number*,
                         Ipopt::Number obj, const Ipopt::IpoptData*, Ipopt::IpoptCalculatedQuantities*) override {
    objective = obj;
    this->x = map(x, n);
  }

 private:
  struct Pattern {
    std::vector<Ipopt::Index> rows, cols;
    std::map<std::pair<int, int>, int> slot;
  };
  static void add(Pattern& p, Eigen::Index r, Eigen::Index c) {
    const auto key = std::make_pair(static_cast<int>(r), static_cast<int>(c));
    if (p.slot.count(key)) return;
    p.slot[key] = static_cast<int>(p.rows.size());
    p.rows.push_back(key.first);
    p.cols.push_back(key.second);
  }
  static bool structure(const Pattern& p, Ipopt::Index* rows, Ipopt::Index* cols) {
    for (size_t k = 0; k < p.rows.size(); ++k) {
      rows[k] = p.rows[k];
      cols[k] = p.cols[k];
    }
    return true;
  }
  static bool scatter(const Pattern& p, const Eigen::SparseMatrix<double>& A, Ipopt::Number* values, bool lower) {
    std::fill(values, values + p.rows.size(), 0.0);
    for (int k = 0; k < A.outerSize(); ++k)
      for (Eigen::SparseMatrix<double>::InnerIterator it(A, k); it; ++it) {
        if (lower && it.row() < it.col()) continue;
        const auto s = p.slot.find({static_cast<int>(it.row()), static_cast<int>(it.col())});
        if (s == p.slot.end()) return false;  // pattern changed: not supported by this adapter
        values[s->second] += it.value();
      }
    return true;
  }
  static Eigen::VectorXd map(const Ipopt::Number* x, int n) { return Eigen::Map<const Eigen::VectorXd>(x, n); }

  const NlpProblem& p_;
  Eigen::VectorXd x0_;
  Pattern jac_, hess_;
};

struct Outcome {
  double seconds = 0, objective = NAN;
  int iterations = 0;
  bool optimal = false;
};

Outcome run_ours(const NlpProblem& p, const Eigen::VectorXd& x0, int repeats, bool limited_memory) {
  InteriorPointOptions options;
  if (limited_memory) options.hessian = HessianApproximation::LimitedMemoryBfgs;
  Outcome o;
  NlpResult r;
  o.seconds = icomp_bench::median_seconds([&] { r = *solve_interior_point(p, x0, options); }, repeats);
  o.objective = r.objective;
  o.iterations = r.iterations;
  o.optimal = r.status == SolverStatus::Optimal;
  return o;
}

Outcome run_ipopt(const NlpProblem& p, const Eigen::VectorXd& x0, int repeats, bool limited_memory) {
  Ipopt::SmartPtr<Ipopt::IpoptApplication> app = IpoptApplicationFactory();
  app->Options()->SetIntegerValue("print_level", 0);
  app->Options()->SetStringValue("sb", "yes");
  app->Options()->SetNumericValue("tol", 1e-8);
  if (limited_memory) app->Options()->SetStringValue("hessian_approximation", "limited-memory");
  app->Initialize();
  Ipopt::SmartPtr<NlpAdapter> nlp = new NlpAdapter(p, x0);
  Outcome o;
  Ipopt::ApplicationReturnStatus status = Ipopt::Internal_Error;
  o.seconds = icomp_bench::median_seconds([&] { status = app->OptimizeTNLP(nlp); }, repeats);
  o.objective = nlp->objective;
  o.iterations = IsValid(app->Statistics()) ? app->Statistics()->IterationCount() : -1;
  o.optimal = status == Ipopt::Solve_Succeeded;
  return o;
}

// limited_memory: both solvers approximate the Hessian (ours never sees p.hessian; IPOPT only reads
// its sparsity pattern through the adapter and never evaluates it).
void report_pair(icomp_bench::Report& report, const std::string& name, const std::string& size, const NlpProblem& p,
                 const Eigen::VectorXd& x0, int repeats, std::vector<double>& ratios, bool limited_memory = false) {
  NlpProblem without_hessian = p;
  if (limited_memory) without_hessian.hessian = nullptr;
  const Outcome ours = run_ours(without_hessian, x0, repeats, limited_memory),
                ipopt = run_ipopt(p, x0, repeats, limited_memory);
  const double ratio = ours.seconds / ipopt.seconds;
  ratios.push_back(ratio);
  report.add(name, size, ours.seconds, repeats,
             {{"ours_iterations", ours.iterations}, {"ours_objective", ours.objective}, {"ours_optimal", ours.optimal},
              {"ipopt_seconds", ipopt.seconds}, {"ipopt_iterations", ipopt.iterations},
              {"ipopt_objective", ipopt.objective}, {"ipopt_optimal", ipopt.optimal},
              {"objective_gap", std::abs(ours.objective - ipopt.objective) / std::max(1.0, std::abs(ipopt.objective))},
              {"time_ratio_ours_over_ipopt", ratio}});
}

// Synthetic §5.1 inputs: perturbed ellipses with random harmonic bumps, uneven vertex spacing and
// random start vertices (fixed seed), standing in for the FourLeg borders of later stages.
struct LoopInstance {
  std::string name;
  std::vector<Eigen::MatrixXd> loops;
  CommonLoopOptions options;
};

std::vector<LoopInstance> synthetic_common_loop_instances() {
  std::mt19937 rng(20161205);
  std::uniform_real_distribution<double> u(-1.0, 1.0);
  std::vector<LoopInstance> out;
  for (int M : {2, 4, 8})
    for (int K : {32, 64, 128}) {
      LoopInstance inst;
      inst.name = "M=" + std::to_string(M) + " K=" + std::to_string(K);
      inst.options.K = K;
      for (int m = 0; m < M; ++m) {
        const int n = 40 + static_cast<int>(std::abs(u(rng)) * 80);
        const double ax = 1.0 + 0.1 * u(rng), ay = 0.6 + 0.1 * u(rng);
        const double h2 = 0.05 * u(rng), h3 = 0.05 * u(rng), h5 = 0.02 * u(rng), phase = M_PI * u(rng);
        const int start = static_cast<int>(std::abs(u(rng)) * n) % n;
        Eigen::MatrixXd L(n, 3);
        for (int i = 0; i < n; ++i) {
          const double v = 2 * M_PI * ((i + start) % n) / n;
          const double th = v + 0.3 * (2 * M_PI / n) * std::sin(2 * v + phase);
          const double r = 1 + h2 * std::cos(2 * th + phase) + h3 * std::sin(3 * th) + h5 * std::cos(5 * th);
          L.row(i) << ax * r * std::cos(th), ay * r * std::sin(th), 0.05 * std::sin(3 * th + phase);
        }
        inst.loops.push_back(L);
      }
      out.push_back(std::move(inst));
    }
  return out;
}

// Every border of a collection as a §5.1 instance (default options, K from the loops).
std::vector<LoopInstance> collection_common_loop_instances(const std::string& folder, const std::string& tag) {
  std::vector<LoopInstance> out;
  const auto collection = load_collection(folder);
  if (!collection) {
    std::fprintf(stderr, "bench_optim_ipopt: %s (%s instances skipped)\n", collection.error().message.c_str(), tag.c_str());
    return out;
  }
  const BuildOptions options;
  for (const Border& border : collection->borders) {
    if (border.num_loops() < 2) continue;
    LoopInstance inst;
    inst.name = tag + " " + border.name;
    inst.loops = border_local_loops(collection->meshes, border, options).local;
    inst.options = options.common_loop;
    out.push_back(std::move(inst));
  }
  return out;
}

double median(std::vector<double> v) {
  std::sort(v.begin(), v.end());
  return v.empty() ? NAN : v[v.size() / 2];
}

}  // namespace

int main(int argc, char** argv) {
  std::string fourleg = std::string(ICOMP_SHARED_DATA_DIR) + "/lpsb/FourLeg", only;
  for (int a = 1; a < argc; ++a) {
    if (std::string(argv[a]) == "--only" && a + 1 < argc) only = argv[++a];
    else fourleg = argv[a];
  }
  const auto wanted = [&](const std::string& name) { return name.find(only) != std::string::npos; };
  icomp_bench::Report report;
  std::vector<double> hs_ratios, loop_ratios, fourleg_ratios, lbfgs_hs_ratios;
  for (const auto& t : hock_schittkowski_problems()) {
    const std::string name = "HS" + std::to_string(t.number), size = std::to_string(t.nlp.num_variables) + " vars";
    if (wanted(name)) report_pair(report, name, size, t.nlp, t.x0, 21, hs_ratios);
    if (wanted("lbfgs " + name)) report_pair(report, "lbfgs " + name, size, t.nlp, t.x0, 21, lbfgs_hs_ratios, true);
  }
  std::vector<double> scalable_ratios, lbfgs_scalable_ratios;
  for (const int N : {20, 45, 100}) {
    const ScalableProblem problem = minimal_surface_problem(N);
    const std::string size = std::to_string(N * N) + " vars, 1 cons", name = "minimal_surface " + size;
    if (wanted(name)) report_pair(report, name, size, problem.nlp, problem.x0, 3, scalable_ratios);
    if (wanted("lbfgs " + name))
      report_pair(report, "lbfgs " + name, size, problem.nlp, problem.x0, 3, lbfgs_scalable_ratios, true);
  }
  std::vector<LoopInstance> instances = synthetic_common_loop_instances();
  const size_t synthetic = instances.size();
  for (LoopInstance& inst : collection_common_loop_instances(fourleg, "FourLeg")) instances.push_back(std::move(inst));
  for (size_t i = 0; i < instances.size(); ++i) {
    const LoopInstance& instance = instances[i];
    const std::string nlp_row = "common_loop_nlp " + instance.name;
    const std::string stage_row = "initial_common_loop " + instance.name, moves_row = "initial_common_loop+moves " + instance.name;
    if (!wanted(nlp_row) && !wanted(stage_row) && !wanted(moves_row)) continue;
    const auto setup = common_loop_nlp(instance.loops, instance.options);
    if (!setup) continue;
    const std::string size =
        std::to_string(setup->nlp.num_variables) + " vars, " + std::to_string(setup->nlp.num_constraints()) + " cons";
    // The §5.1 NLP as stated through both solvers, then our whole §5.1 stage.
    if (wanted(nlp_row))
      report_pair(report, nlp_row, size, setup->nlp, setup->x0, 5, i < synthetic ? loop_ratios : fourleg_ratios);
    // The stage without the segment-switch moves, and as the pipeline runs it (with them).
    for (const double band : {0.0, instance.options.switch_band}) {
      const std::string& row = band > 0 ? moves_row : stage_row;
      if (!wanted(row)) continue;
      CommonLoopOptions options = instance.options;
      options.switch_band = band;
      CommonLoop c;
      const double seconds = icomp_bench::median_seconds([&] { c = *initial_common_loop(instance.loops, options); }, 5);
      report.add(row, size, seconds, 5,
                 {{"rounds", c.rounds}, {"switch_moves", c.switch_moves}, {"iterations", c.iterations},
                  {"energy", c.energy}, {"E_def", c.E_def}, {"E_reg", c.E_reg}, {"status", to_string(c.status)}});
    }
  }
  report.add("summary", "", 0, 0,
             {{"hs_median_time_ratio_ours_over_ipopt", median(hs_ratios)},
              {"common_loop_median_time_ratio_ours_over_ipopt", median(loop_ratios)},
              {"fourleg_common_loop_median_time_ratio_ours_over_ipopt", median(fourleg_ratios)},
              {"lbfgs_hs_median_time_ratio_ours_over_ipopt", median(lbfgs_hs_ratios)},
              {"minimal_surface_median_time_ratio_ours_over_ipopt", median(scalable_ratios)},
              {"lbfgs_minimal_surface_median_time_ratio_ours_over_ipopt", median(lbfgs_scalable_ratios)},
              {"fourleg_borders", static_cast<int>(instances.size() - synthetic)}});
  report.print();
  return 0;
}
