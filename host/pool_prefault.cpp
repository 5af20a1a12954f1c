// SPDX-License-Identifier: Apache-2.0
#include "pool_prefault.h"

#include <pthread.h>
#include <sched.h>
#include <sys/mman.h>

#include <algorithm>
#include <cerrno>
#include <cstdint>

#include "page_populate.h"

namespace bt::vk {

namespace {
constexpr size_t kPage = 4096, kChunk = size_t(2) << 20;  // a chunk: short enough to stop quickly
}  // namespace

bool PoolPrefault::supported() {
  static const bool ok = [] {
    // A probe on a page of our own: kernels before 5.14 answer EINVAL.
    void* m = ::mmap(nullptr, kPage, PROT_READ | PROT_WRITE, MAP_PRIVATE | MAP_ANONYMOUS, -1, 0);
    if (m == MAP_FAILED) return false;
    const bool r = populate_pages(static_cast<std::byte*>(m), kPage);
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
  // Runs for every slot reserved: the thread is told a chunk at a time, and nothing is locked
  // in between.
  const size_t want = std::min(total_, used_bytes + lookahead_);
  if (want < asked_ + kChunk && !(want == total_ && want > asked_)) return;
  asked_ = want;
  {
    std::lock_guard<std::mutex> lock(mu_);
    target_ = want;
  }
  cv_.notify_one();
}

size_t PoolPrefault::populated() const {
  std::lock_guard<std::mutex> lock(mu_);
  return done_;
}

void PoolPrefault::run() {
  // Idle priority: it must never take a core from rendering or loading, only fill gaps.
  sched_param sp{};
  (void)pthread_setschedparam(pthread_self(), SCHED_IDLE, &sp);
  (void)pthread_setname_np(pthread_self(), "bt-prefault");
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
      (void)populate_pages(p + in_region, n);
      in_region += n;
      left -= n;
      if (in_region == bytes) ++region, in_region = 0;
    }
    std::lock_guard<std::mutex> lock(mu_);
    done_ = to;
  }
}

}  // namespace bt::vk
