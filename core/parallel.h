// SPDX-License-Identifier: Apache-2.0
#pragma once
// The one place where Bricktree's data-parallel loops meet oneTBB. Debian's oneTBB is not built
// with ThreadSanitizer, so TSan cannot see its task hand-over and reports every result a task
// leaves for its caller as a race. The TSan flavour (BT_TSAN) runs the same loops on std::threads,
// whose start and join TSan does see; every other build uses oneTBB unchanged.
#include <algorithm>
#include <atomic>
#include <cstddef>
#include <cstdint>
#include <exception>
#include <list>
#include <mutex>
#include <thread>
#include <type_traits>
#include <utility>
#include <vector>

#ifndef BT_STD_THREADS
#include <tbb/blocked_range2d.h>
#include <tbb/enumerable_thread_specific.h>
#include <tbb/global_control.h>
#include <tbb/info.h>
#include <tbb/parallel_for.h>
#include <tbb/task_arena.h>
#endif

namespace bt {

#ifndef BT_STD_THREADS

inline int default_workers() { return std::max(1, tbb::info::default_concurrency()); }

template <class I, class F>
void parallel_for(I begin, I end, F&& body) {
  tbb::parallel_for(begin, end, std::forward<F>(body));
}

// body(y0, y1, x0, x1) over tiles of about grain x grain.
template <class F>
void parallel_for_2d(int rows, int cols, int grain, F&& body) {
  tbb::parallel_for(tbb::blocked_range2d<int>(0, rows, grain, 0, cols, grain), [&](const tbb::blocked_range2d<int>& r) {
    body(r.rows().begin(), r.rows().end(), r.cols().begin(), r.cols().end());
  });
}

// Runs f with at most `workers` threads in the loops it starts.
class WorkerLimit {
 public:
  explicit WorkerLimit(int workers) : arena_(workers) {}
  template <class F>
  void execute(F&& f) {
    arena_.execute(std::forward<F>(f));
  }

 private:
  tbb::task_arena arena_;
};

// Caps the whole process's parallelism while it lives (benchmarks' thread-count rows).
class ParallelismCap {
 public:
  explicit ParallelismCap(size_t threads) : gc_(tbb::global_control::max_allowed_parallelism, threads) {}

 private:
  tbb::global_control gc_;
};

template <class T>
class PerThread {
 public:
  T& local() { return ets_.local(); }
  template <class F>
  void each(F&& f) const {
    for (const T& t : ets_) f(t);
  }

 private:
  tbb::enumerable_thread_specific<T> ets_;
};

#else

namespace detail {
inline thread_local int worker_limit = 0;
inline std::atomic<int> process_cap{0};
inline int limit_now() {
  int n = int(std::max(1u, std::thread::hardware_concurrency()));
  if (worker_limit > 0) n = std::min(n, worker_limit);
  if (process_cap.load() > 0) n = std::min(n, process_cap.load());
  return n;
}
}  // namespace detail

inline int default_workers() { return int(std::max(1u, std::thread::hardware_concurrency())); }

template <class I, class F>
void parallel_for(I begin, I end, F&& body) {
  if (!(begin < end)) return;
  const int64_t count = int64_t(end - begin);
  const int threads = int(std::min<int64_t>(detail::limit_now(), count));
  const int limit = detail::worker_limit;
  std::atomic<int64_t> next{0};
  std::exception_ptr failure;
  std::mutex failure_mu;
  const auto run = [&] {
    detail::worker_limit = limit;  // nested loops keep the caller's limit
    for (int64_t i; (i = next.fetch_add(1)) < count;) {
      try {
        body(I(begin + I(i)));
      } catch (...) {
        std::lock_guard lk(failure_mu);
        if (!failure) failure = std::current_exception();
        next.store(count);
      }
    }
  };
  std::vector<std::thread> pool;
  for (int t = 1; t < threads; ++t) pool.emplace_back(run);
  run();
  for (std::thread& t : pool) t.join();
  if (failure) std::rethrow_exception(failure);
}

template <class F>
void parallel_for_2d(int rows, int cols, int grain, F&& body) {
  const int ty = (rows + grain - 1) / grain, tx = (cols + grain - 1) / grain;
  parallel_for(0, ty * tx, [&](int t) {
    const int y0 = (t / tx) * grain, x0 = (t % tx) * grain;
    body(y0, std::min(rows, y0 + grain), x0, std::min(cols, x0 + grain));
  });
}

class WorkerLimit {
 public:
  explicit WorkerLimit(int workers) : workers_(workers) {}
  template <class F>
  void execute(F&& f) {
    const int saved = detail::worker_limit;
    detail::worker_limit = workers_;
    try {
      f();
    } catch (...) {
      detail::worker_limit = saved;
      throw;
    }
    detail::worker_limit = saved;
  }

 private:
  int workers_;
};

class ParallelismCap {
 public:
  explicit ParallelismCap(size_t threads) : saved_(detail::process_cap.exchange(int(threads))) {}
  ~ParallelismCap() { detail::process_cap.store(saved_); }
  ParallelismCap(const ParallelismCap&) = delete;
  ParallelismCap& operator=(const ParallelismCap&) = delete;

 private:
  int saved_;
};

template <class T>
class PerThread {
 public:
  T& local() {
    std::lock_guard lk(mu_);
    for (auto& [id, v] : items_)
      if (id == std::this_thread::get_id()) return v;
    return items_.emplace_back(std::this_thread::get_id(), T{}).second;
  }
  template <class F>
  void each(F&& f) const {
    std::lock_guard lk(mu_);
    for (const auto& [id, v] : items_) f(v);
  }

 private:
  mutable std::mutex mu_;
  std::list<std::pair<std::thread::id, T> > items_;
};

#endif

}  // namespace bt
