// SPDX-License-Identifier: Apache-2.0
// Streaming copies bricks out of tree files mapped read-only. A file that shrinks under the
// mapping must become a reported error, never a SIGBUS that kills the viewer, and the pages
// copied from must not pile up in the process's RSS.
#include <gtest/gtest.h>
#include <sys/mman.h>
#include <unistd.h>

#include <csignal>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <stdexcept>
#include <string>
#include <vector>

#include "brick_reader.h"
#include "errors.h"
#include "file_io.h"
#include "mapped_copy.h"
#include "test_util.h"

using namespace bt;

namespace {

constexpr size_t kPage = 4096;

// A file of `pages` pages of 0x5a, mapped read-only.
struct MappedTemp {
  MappedTemp(test::TempDir& dir, size_t pages) : path(dir / "m.bin"), bytes(pages * kPage) {
    std::ofstream(path, std::ios::binary) << std::string(bytes, '\x5a');
    fh = File::open_read(path);
    void* m = ::mmap(nullptr, bytes, PROT_READ, MAP_SHARED, fh.fd(), 0);
    p = m == MAP_FAILED ? nullptr : static_cast<const std::byte*>(m);
  }
  ~MappedTemp() {
    if (p) ::munmap(const_cast<std::byte*>(p), bytes);
  }
  std::string path;
  size_t bytes;
  File fh;
  const std::byte* p = nullptr;
};

// Bytes of file-backed memory mapped into this process (RssFile, /proc/self/status).
size_t rss_file_bytes() {
  std::ifstream in("/proc/self/status");
  for (std::string line; std::getline(in, line);)
    if (line.rfind("RssFile:", 0) == 0) return size_t(std::stoull(line.substr(8))) * 1024;
  return 0;
}

}  // namespace

TEST(MappedCopy, ASigbusInsideTheGuardIsAFalseReturnEveryTime) {
  test::TempDir dir;
  MappedTemp m(dir, 4);
  ASSERT_NE(m.p, nullptr);
  std::vector<std::byte> out(kPage);
  ASSERT_TRUE(copy_guarded(m.p, m.p + m.bytes, [&] { std::memcpy(out.data(), m.p + kPage, kPage); }));
  EXPECT_EQ(out[0], std::byte{0x5a});
  std::filesystem::resize_file(m.path, kPage);  // pages 1-3 are gone: touching them raises SIGBUS
  // Twice: the first jump out of the handler must leave SIGBUS unblocked for the second.
  for (int k = 0; k < 2; ++k)
    EXPECT_FALSE(copy_guarded(m.p, m.p + m.bytes, [&] { std::memcpy(out.data(), m.p + 2 * kPage, kPage); })) << k;
  EXPECT_TRUE(copy_guarded(m.p, m.p + m.bytes, [&] { std::memcpy(out.data(), m.p, kPage); })) << "page 0 is still there";
}

TEST(MappedCopy, AnExceptionPassesThroughAndLeavesNoGuardBehind) {
  GTEST_FLAG_SET(death_test_style, "threadsafe");  // the test binary has threads (TBB)
  test::TempDir dir;
  MappedTemp m(dir, 2);
  ASSERT_NE(m.p, nullptr);
  EXPECT_THROW(copy_guarded(m.p, m.p + m.bytes, [] { throw std::runtime_error("x"); }), std::runtime_error);
  std::filesystem::resize_file(m.path, 0);
  // No guard is active now: the fault must go to the default action, as without copy_guarded.
  EXPECT_DEATH(
      {
        volatile std::byte b = m.p[kPage];
        (void)b;
      },
      "");
}

TEST(MappedCopy, ASigbusOutsideTheGuardedRangeStillKills) {
  GTEST_FLAG_SET(death_test_style, "threadsafe");
  test::TempDir dir;
  MappedTemp m(dir, 4);
  ASSERT_NE(m.p, nullptr);
  std::filesystem::resize_file(m.path, kPage);
  std::vector<std::byte> out(kPage);
  // A guard for page 0 only; the access to page 2 is someone else's fault.
  EXPECT_DEATH(copy_guarded(m.p, m.p + kPage, [&] { std::memcpy(out.data(), m.p + 2 * kPage, kPage); }), "");
  EXPECT_DEATH(::raise(SIGBUS), "") << "a sent SIGBUS is not swallowed either";
}

TEST(MappedCopy, StreamedCopiesEqualMemcpyAtAnyAlignmentAndSize) {
  std::vector<unsigned char> src(4096 + 64), a(4096 + 64), b(4096 + 64);
  for (size_t i = 0; i < src.size(); ++i) src[i] = static_cast<unsigned char>(i * 131 + 7);
  for (size_t off : {0u, 16u, 3u})
    for (size_t n : {64u, 256u, 4096u, 100u, 8u}) {
      std::fill(a.begin(), a.end(), 0);
      std::fill(b.begin(), b.end(), 0);
      copy_streamed(a.data() + off, src.data() + 1, n);
      end_streamed_copies();
      std::memcpy(b.data() + off, src.data() + 1, n);
      EXPECT_EQ(a, b) << "offset " << off << ", " << n << " bytes";
    }
}

// Every level of every tree, read whole through the mapping, equals the tree as loaded: the
// values, the ranges and the children of the inner nodes.
TEST(MappedRead, EveryLevelEqualsTheLoadedTree) {
  test::TempDir dir;
  const Forest f = test::synth_forest(dir, SynthKind::Turbulence, {40, 36, 30}, DType::UInt16, 3, test::quiet_options(4));
  BrickReader r(f);
  const size_t bb = r.value_brick_bytes(), cells = 64;
  for (int t = 0; t < f.num_trees(); ++t) {
    const TreeData d = f.load_tree(t);
    for (const auto& e : f.tree(t).levels) {
      std::vector<std::byte> got(size_t(e.num_value_bricks) * bb);
      std::vector<std::byte*> dst(e.num_value_bricks);
      for (uint32_t k = 0; k < e.num_value_bricks; ++k) dst[k] = got.data() + size_t(k) * bb;
      const auto nodes = r.read_run(t, e.first_value_brick, e.num_value_bricks, dst.data());
      ASSERT_EQ(std::memcmp(got.data(), d.values.data() + size_t(e.first_value_brick) * bb, got.size()), 0) << "tree " << t;
      for (uint32_t k = 0; k < e.num_value_bricks; ++k) {
        const uint32_t id = e.first_value_brick + k;
        ASSERT_EQ(nodes[k].index_brick, d.index_brick_of[id]);
        EXPECT_EQ(nodes[k].range[0], d.ranges[2 * id]);
        if (nodes[k].index_brick < 0) continue;
        const int32_t* want = d.index_bricks.data() + size_t(nodes[k].index_brick) * cells;
        ASSERT_EQ(nodes[k].children, std::vector<int32_t>(want, want + cells)) << "tree " << t << " brick " << id;
      }
    }
  }
}

// Truncated after it was mapped (the reader opened it for the root): an Error naming the file,
// for the values and for the small arrays alike.
TEST(MappedRead, AFileTruncatedAfterMappingIsAnErrorNamingIt) {
  test::TempDir dir;
  const Forest f = test::synth_forest(dir, SynthKind::Turbulence, {64, 64, 64}, DType::Float32, 3, test::quiet_options(4));
  BrickReader r(f);
  std::vector<std::byte> v(r.value_brick_bytes());
  (void)r.read(0, 0, v.data());
  const std::string victim = f.tree(0).bin_path;
  std::filesystem::resize_file(victim, 200);
  const auto& last = f.tree(0).levels.back();
  for (uint32_t brick : {last.first_value_brick, last.first_value_brick + last.num_value_bricks - 1}) {
    try {
      (void)r.read(0, brick, v.data());
      ADD_FAILURE() << "a read past the end of " << victim << " succeeded";
    } catch (const Error& e) {
      EXPECT_NE(std::string(e.what()).find(victim), std::string::npos) << e.what();
    }
  }
}

// The 2 MiB regions copied from are let go once they add up to release_every: RssFile grows by
// about that much at most, not by the file, also where the kernel maps a 2 MiB folio whole on
// one access (the mapping is aligned for that, and one tree's file holds several such regions).
// With releases put off, the same reads keep the file in the RSS (so the measure sees the mapping).
TEST(MappedRead, PagesCopiedFromLeaveTheRssEveryReleaseEveryBytes) {
  test::TempDir dir;
  const Forest f = test::synth_forest(dir, SynthKind::Turbulence, {160, 160, 160}, DType::Float32, 3, test::quiet_options(4, 4));
  ASSERT_EQ(f.num_trees(), 1);
  uint64_t file_bytes = 0;
  for (int t = 0; t < f.num_trees(); ++t) file_bytes += std::filesystem::file_size(f.tree(t).bin_path);
  ASSERT_GE(file_bytes, uint64_t(16) << 20);
  const auto grown = [&](uint64_t release_every) {
    BrickReader r(f, BrickReader::Options{true, release_every});
    const size_t bb = r.value_brick_bytes();
    const size_t before = rss_file_bytes();
    std::vector<std::byte> slots;
    for (int t = 0; t < f.num_trees(); ++t)
      for (const auto& e : f.tree(t).levels)
        for (uint32_t first = e.first_value_brick; first < e.first_value_brick + e.num_value_bricks; first += 4096) {
          const uint32_t n = std::min<uint32_t>(4096, e.first_value_brick + e.num_value_bricks - first);
          slots.resize(size_t(n) * bb);
          std::vector<std::byte*> dst(n);
          for (uint32_t k = 0; k < n; ++k) dst[k] = slots.data() + size_t(k) * bb;
          (void)r.read_run(t, first, n, dst.data());
        }
    // Then single bricks far apart: little copied, every region touched (where the kernel maps
    // a folio whole, all of the file mapped again by a few kilobytes copied).
    for (int t = 0; t < f.num_trees(); ++t)
      for (const auto& e : f.tree(t).levels)
        for (uint32_t b = e.first_value_brick; b < e.first_value_brick + e.num_value_bricks; b += 2048)
          (void)r.read(t, b, slots.data());
    const size_t after = rss_file_bytes();
    return after > before ? after - before : 0;
  };
  const uint64_t every = uint64_t(4) << 20;
  EXPECT_LT(grown(every), every + (uint64_t(1) << 20)) << "file " << file_bytes << " bytes";
  EXPECT_GT(grown(~uint64_t(0)), file_bytes / 2) << "without releases the pages stay mapped";
}
