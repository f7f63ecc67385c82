#pragma once

#include <algorithm>
#include <atomic>
#include <cstddef>
#include <functional>
#include <thread>
#include <vector>

namespace semmap {

/// Number of worker threads to use when an option says 0 ("all cores").
inline int resolveThreadCount(int requested) {
  if (requested > 0) return requested;
  return std::max(1u, std::thread::hardware_concurrency());
}

/// Runs fn(i, thread_index) for every i in [begin, end) on `num_threads`
/// threads (the calling thread is one of them), handing out indices in
/// chunks of `grain` from a shared counter so uneven work balances. Blocks
/// until all calls return. fn must not throw (the engine does not throw).
template <typename Fn>
void parallelFor(std::size_t begin, std::size_t end, int num_threads, Fn&& fn,
                 std::size_t grain = 1) {
  if (end <= begin) return;
  num_threads = std::max(1, num_threads);
  grain = std::max<std::size_t>(1, grain);
  const std::size_t chunks = (end - begin + grain - 1) / grain;
  const int workers = static_cast<int>(std::min<std::size_t>(num_threads, chunks));
  std::atomic<std::size_t> next{begin};
  auto work = [&](int thread_index) {
    for (;;) {
      const std::size_t start = next.fetch_add(grain);
      if (start >= end) return;
      const std::size_t stop = std::min(end, start + grain);
      for (std::size_t i = start; i < stop; ++i) fn(i, thread_index);
    }
  };
  std::vector<std::thread> threads;
  threads.reserve(workers > 0 ? workers - 1 : 0);
  for (int t = 1; t < workers; ++t) threads.emplace_back(work, t);
  work(0);
  for (auto& t : threads) t.join();
}

}  // namespace semmap
