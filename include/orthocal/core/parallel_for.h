#pragma once
// Work spread over the machine's cores (two at most: the machines orthocal targets have two, and
// more do not pay for the problems it splits), with results that do not depend on the threads.

#include <algorithm>
#include <cstddef>
#include <exception>
#include <thread>
#include <vector>

namespace orthocal {

// Runs work(i) for every i in [0, count), i = t, t + threads, ... on thread t. Each call must
// write only what belongs to its i, so that the result is the same on any number of threads. An
// exception thrown by any call is rethrown here, after every thread has finished (the first
// thread's first).
template <class Work>
void ParallelFor(int count, const Work& work) {
  const int threads =
      std::max(1, std::min<int>(2, static_cast<int>(std::thread::hardware_concurrency())));
  std::vector<std::exception_ptr> failed(static_cast<size_t>(threads));
  auto part = [&](int first) {
    try {
      for (int i = first; i < count; i += threads) work(i);
    } catch (...) {
      failed[static_cast<size_t>(first)] = std::current_exception();
    }
  };
  std::vector<std::thread> pool;
  for (int t = 1; t < threads && t < count; ++t) pool.emplace_back(part, t);
  part(0);
  for (std::thread& t : pool) t.join();
  for (const std::exception_ptr& e : failed) {
    if (e) std::rethrow_exception(e);
  }
}

// Runs body(begin, end) over [0, n) in one piece below `min_split` items and in two halves (one
// per core) from there: for loops over many cheap items.
template <class Body>
void ParallelForRange(size_t n, size_t min_split, const Body& body) {
  if (n < min_split) {
    body(size_t{0}, n);
    return;
  }
  const size_t half = n / 2;
  ParallelFor(2, [&](int part) { part == 0 ? body(size_t{0}, half) : body(half, n); });
}

}  // namespace orthocal
