// SPDX-License-Identifier: Apache-2.0
#pragma once
// Faults in the brick pool's memory ahead of the slots handed out, on a thread that runs only
// when a core is idle (SCHED_IDLE). On lavapipe the pool is host memory that the kernel zeroes
// page by page as loaders first write it: about a quarter of a fresh pool's streaming time at
// N = 4 (STREAMING.md "Fresh pool pages"). Done here it overlaps the single-threaded parts of a
// frame instead. Only page tables change (MADV_POPULATE_WRITE): the memory's contents are never
// written, so it cannot race with a loader.
#include <condition_variable>
#include <cstddef>
#include <mutex>
#include <thread>
#include <utility>
#include <vector>

namespace bt::vk {

class PoolPrefault {
 public:
  // regions: the pool's value memory in slot order; lookahead: bytes populated beyond the
  // highest slot handed out, so that memory the pool may never use is not made resident.
  PoolPrefault(std::vector<std::pair<std::byte*, size_t>> regions, size_t lookahead);
  ~PoolPrefault();
  PoolPrefault(const PoolPrefault&) = delete;
  PoolPrefault& operator=(const PoolPrefault&) = delete;
  // The slots below `used_bytes` (in slot order) are handed out. From one thread only.
  void advance(size_t used_bytes);
  // Bytes populated so far (tests, statistics).
  size_t populated() const;
  // Whether this system can populate without writing (Linux 5.14+); without it nothing is done.
  static bool supported();

 private:
  void run();
  std::vector<std::pair<std::byte*, size_t>> regions_;
  size_t total_ = 0, lookahead_ = 0;
  size_t asked_ = 0;  // the last target given, known to advance's thread alone
  mutable std::mutex mu_;
  std::condition_variable cv_;
  size_t target_ = 0, done_ = 0;
  bool stop_ = false;
  std::thread thread_;
};

}  // namespace bt::vk
