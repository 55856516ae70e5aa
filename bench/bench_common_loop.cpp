// §5.1 (initial_common_loop) as the collection grows: M generated loops of one border, K common
// vertices, the Hessian's mean coupling as sparse entries against the low-rank (Woodbury) term,
// and what Auto picks (loops: tests/optim_problems/blob_loops.hpp). Both must reach the same energy. Single thread, one run per row (a solve
// takes seconds; the ratio is what is read).
#include <Eigen/Core>
#include <cmath>
#include <string>
#include <vector>

#include "bench_support.hpp"
#include "icomp/loops/common_loop.hpp"
#include "optim_problems/blob_loops.hpp"

int main() {
  using namespace icomp;
  using icomp_problems::blob;
  using Coupling = CommonLoopOptions::MeanCoupling;
  icomp_bench::Report report;
  const int K = 40;
  for (const int M : {13, 40, 70, 100}) {
    std::vector<Eigen::MatrixXd> loops;
    for (int i = 0; i < M; ++i)
      loops.push_back(blob(40 + (7 * i) % 30, 0.05 * (i % 5), 0.04 * (i % 4), 0.1 * (i % 3), 0.3 - 0.005 * i));
    double seconds[2] = {0, 0}, energy[2] = {0, 0};
    int iterations[2] = {0, 0};
    for (const int low_rank : {0, 1}) {
      CommonLoopOptions o;
      o.K = K;
      o.mean_coupling = low_rank ? Coupling::LowRank : Coupling::Sparse;
      Expected<CommonLoop> c = make_error(ErrorCode::Cancelled, "not run");
      seconds[low_rank] = icomp_bench::median_seconds([&] { c = initial_common_loop(loops, o); }, 1, false);
      if (!c) {
        std::fprintf(stderr, "M = %d: %s\n", M, c.error().message.c_str());
        return 1;
      }
      energy[low_rank] = c->energy;
      iterations[low_rank] = c->iterations;
    }
    const bool auto_low_rank = static_cast<double>(M) * M >= common_loop_detail::kLowRankMeshesSquaredPerVertex * K;
    report.add("common_loop_mean_coupling", "M=" + std::to_string(M) + " K=" + std::to_string(K), seconds[1], 1,
               {{"sparse_seconds", seconds[0]},
                {"low_rank_seconds", seconds[1]},
                {"sparse_over_low_rank", seconds[0] / seconds[1]},
                {"auto_takes", auto_low_rank ? "low rank" : "sparse"},
                {"energy_sparse", energy[0]},
                {"energy_low_rank", energy[1]},
                {"energy_relative_difference", std::abs(energy[1] - energy[0]) / std::max(1e-300, std::abs(energy[0]))},
                {"iterations_sparse", iterations[0]},
                {"iterations_low_rank", iterations[1]}});
  }
  report.print();
}
