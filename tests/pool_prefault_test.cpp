// SPDX-License-Identifier: Apache-2.0
// PoolPrefault: faults pool memory in ahead of the slots handed out, never further, and never
// changes what the memory holds.
#include <gtest/gtest.h>
#include <sys/mman.h>
#include <unistd.h>

#include <chrono>
#include <cstring>
#include <thread>

#include "pool_prefault.h"

namespace {

constexpr size_t kMiB = size_t(1) << 20;

struct Mapping {
  explicit Mapping(size_t n) : bytes(n) {
    void* m = ::mmap(nullptr, n, PROT_READ | PROT_WRITE, MAP_PRIVATE | MAP_ANONYMOUS, -1, 0);
    p = m == MAP_FAILED ? nullptr : static_cast<std::byte*>(m);
  }
  ~Mapping() {
    if (p) ::munmap(p, bytes);
  }
  // Resident pages among [from, to) bytes: mincore, which never faults anything in itself.
  size_t resident(size_t from, size_t to) const {
    const size_t page = size_t(::sysconf(_SC_PAGESIZE));
    std::vector<unsigned char> v((to - from + page - 1) / page);
    if (::mincore(p + from, to - from, v.data()) != 0) return ~size_t(0);
    size_t n = 0;
    for (unsigned char c : v) n += c & 1;
    return n * page;
  }
  std::byte* p = nullptr;
  size_t bytes = 0;
};

// The populating thread runs at idle priority: on a busy machine it gets little time, so wait.
bool wait_for(const bt::vk::PoolPrefault& pf, size_t bytes) {
  const auto until = std::chrono::steady_clock::now() + std::chrono::seconds(60);
  while (pf.populated() < bytes) {
    if (std::chrono::steady_clock::now() > until) return false;
    std::this_thread::sleep_for(std::chrono::milliseconds(2));
  }
  return pf.populated() == bytes;
}

TEST(PoolPrefault, FaultsInAheadOfUseAcrossSegmentsAndNoFurther) {
  if (!bt::vk::PoolPrefault::supported()) GTEST_SKIP() << "MADV_POPULATE_WRITE needs Linux 5.14";
  Mapping a(8 * kMiB), b(6 * kMiB);
  ASSERT_TRUE(a.p && b.p);
  // Data already in the first segment (a loaded brick) must survive being populated over.
  for (size_t i = 0; i < kMiB; ++i) a.p[i] = std::byte(i * 7 + 3);
  {
    bt::vk::PoolPrefault pf({{a.p, a.bytes}, {b.p, b.bytes}}, 4 * kMiB);
    pf.advance(0);
    ASSERT_TRUE(wait_for(pf, 4 * kMiB));
    EXPECT_EQ(a.resident(0, 4 * kMiB), 4 * kMiB);
    EXPECT_EQ(a.resident(4 * kMiB, a.bytes), 0u) << "populated beyond the lookahead";
    EXPECT_EQ(b.resident(0, b.bytes), 0u);

    pf.advance(7 * kMiB);  // the lookahead reaches 3 MiB into the second segment
    ASSERT_TRUE(wait_for(pf, 11 * kMiB));
    EXPECT_EQ(a.resident(0, a.bytes), a.bytes);
    EXPECT_EQ(b.resident(0, 3 * kMiB), 3 * kMiB);
    EXPECT_EQ(b.resident(3 * kMiB, b.bytes), 0u);

    pf.advance(7 * kMiB + 100);  // less than a chunk further: not worth waking for
    pf.advance(100 * kMiB);      // past the end: all of it, and no more
    ASSERT_TRUE(wait_for(pf, 14 * kMiB));
    EXPECT_EQ(b.resident(0, b.bytes), b.bytes);
  }
  for (size_t i = 0; i < kMiB; ++i) ASSERT_EQ(a.p[i], std::byte(i * 7 + 3)) << "byte " << i << " changed";
  for (size_t i = kMiB; i < a.bytes; i += 4096) ASSERT_EQ(a.p[i], std::byte(0));
}

TEST(PoolPrefault, StopsWhenDestroyedWithWorkLeft) {
  if (!bt::vk::PoolPrefault::supported()) GTEST_SKIP() << "MADV_POPULATE_WRITE needs Linux 5.14";
  // 8 GiB would take the populating thread over a second: destroyed after 20 ms, it must stop
  // between chunks and leave most of it untouched.
  Mapping big(size_t(8) << 30);
  ASSERT_TRUE(big.p);
  {
    bt::vk::PoolPrefault pf({{big.p, big.bytes}}, big.bytes);
    pf.advance(0);
    std::this_thread::sleep_for(std::chrono::milliseconds(20));
  }
  const size_t resident = big.resident(0, big.bytes);
  EXPECT_LT(resident, big.bytes / 2) << "populating went on after the destructor";
}

}  // namespace
