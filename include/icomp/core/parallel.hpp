// Work split over threads for stages whose items are independent (borders in §4, meshes in §5.2).
#pragma once

#include <algorithm>
#include <atomic>
#include <thread>
#include <vector>

namespace icomp {

// Runs f(i) for every i in [0, count) on up to `threads` threads; with 1, in order on the caller's
// thread (the only choice in a WebAssembly build without pthreads). Each f(i) must write only its
// own outputs, so results do not depend on the thread count.
template <class Function>
void parallel_for(int count, int threads, Function&& f) {
#if defined(__EMSCRIPTEN__) && !defined(__EMSCRIPTEN_PTHREADS__)
  threads = 1;  // no threads to start: std::thread's constructor would throw
#endif
  threads = std::max(1, std::min(threads, count));
  if (threads == 1) {
    for (int i = 0; i < count; ++i) f(i);
    return;
  }
  std::atomic<int> next{0};
  std::vector<std::thread> pool;
  for (int t = 0; t < threads; ++t)
    pool.emplace_back([&] {
      for (int i = next++; i < count; i = next++) f(i);
    });
  for (std::thread& t : pool) t.join();
}

}  // namespace icomp
