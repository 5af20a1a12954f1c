#include "pool_prefault.h"

#include <pthread.h>
#include <sched.h>
#include <sys/mman.h>

#include <algorithm>
#include <cerrno>
#include <cstdint>

namespace bt::vk {

namespace {
constexpr size_t kPage = 4096, kChunk = size_t(2) << 20;  // a chunk: short enough to stop quickly

bool populate_write(std::byte* p, size_t bytes) {
#ifdef MADV_POPULATE_WRITE
  const uintptr_t lo = reinterpret_cast<uintptr_t>(p) & ~uintptr_t(kPage - 1);
  const uintptr_t hi = (reinterpret_cast<uintptr_t>(p) + bytes + kPage - 1) & ~uintptr_t(kPage - 1);
  return ::madvise(reinterpret_cast<void*>(lo), hi - lo, MADV_POPULATE_WRITE) == 0;
#else
  (void)p, (void)bytes;
  return false;
#endif
}
}  // namespace

bool PoolPrefault::supported() {
  static const bool ok = [] {
    // A probe on a page of our own: kernels before 5.14 answer EINVAL.
    void* m = ::mmap(nullptr, kPage, PROT_READ | PROT_WRITE, MAP_PRIVATE | MAP_ANONYMOUS, -1, 0);
    if (m == MAP_FAILED) return false;
    const bool r = populate_write(static_cast<std::byte*>(m), kPage);
    ::munmap(m, kPage);
    return r;
  }();
  return ok;
}

PoolPrefault::PoolPrefault(std::vector<std::pair<std::byte*, size_t>> regions, size_t lookahead)
    : regions_(std::move(regions)), lookahead_(lookahead) {
  for (const auto& r : regions_) total_ += r.second;
  if (total_ > 0 && supported()) thread_ = std::thread([this] { run(); });
}

PoolPrefault::~PoolPrefault() {
  {
    std::lock_guard<std::mutex> lock(mu_);
    stop_ = true;
  }
  cv_.notify_all();
  if (thread_.joinable()) thread_.join();
}

void PoolPrefault::advance(size_t used_bytes) {
  const size_t want = std::min(total_, used_bytes + lookahead_);
  bool wake = false;
  {
    std::lock_guard<std::mutex> lock(mu_);
    // Woken a chunk at a time, not per slot: advance runs for every slot reserved.
    if (want >= target_ + kChunk || (want == total_ && want > target_)) {
      target_ = want;
      wake = true;
    }
  }
  if (wake) cv_.notify_one();
}

size_t PoolPrefault::populated() const {
  std::lock_guard<std::mutex> lock(mu_);
  return done_;
}

void PoolPrefault::run() {
  // Idle priority: it must never take a core from rendering or loading, only fill gaps.
  sched_param sp{};
  (void)pthread_setschedparam(pthread_self(), SCHED_IDLE, &sp);
  size_t region = 0, in_region = 0;
  for (;;) {
    size_t from, to;
    {
      std::unique_lock<std::mutex> lock(mu_);
      cv_.wait(lock, [&] { return stop_ || done_ < target_; });
      if (stop_) return;
      from = done_;
      to = std::min(target_, from + kChunk);
    }
    for (size_t left = to - from; left > 0 && region < regions_.size();) {
      const auto& [p, bytes] = regions_[region];
      const size_t n = std::min(left, bytes - in_region);
      // A hint: a failure (no memory just now) leaves the pages to the loaders' own faults.
      (void)populate_write(p + in_region, n);
      in_region += n;
      left -= n;
      if (in_region == bytes) ++region, in_region = 0;
    }
    std::lock_guard<std::mutex> lock(mu_);
    done_ = to;
  }
}

}  // namespace bt::vk
