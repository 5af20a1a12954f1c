// SPDX-License-Identifier: Apache-2.0
// Builder behaviour: determinism across worker counts, memory bound, bad input, interruption,
// and that a failed build leaves nothing that looks like a forest.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstring>
#include <filesystem>
#include <limits>

#include <sys/wait.h>
#include <unistd.h>

#include "errors.h"
#include "interrupt.h"
#include "test_util.h"

using namespace bt;
namespace fs = std::filesystem;

namespace {

std::string build_error(const RawDesc& d, const std::string& out, const BuildOptions& o) {
  try {
    build_forest(d, out, o);
  } catch (const Error& e) {
    return e.what();
  }
  return "";
}

// No output and no leftover temporary folder beside it.
void expect_nothing_left(const std::string& dir, const std::string& out) {
  EXPECT_FALSE(fs::exists(out));
  for (const auto& e : fs::directory_iterator(dir))
    EXPECT_EQ(e.path().filename().string().find(fs::path(out).filename().string() + ".partial"), std::string::npos)
        << "left behind: " << e.path();
}

std::map<std::string, std::vector<std::byte>> all_files(const std::string& dir) {
  std::map<std::string, std::vector<std::byte>> m;
  for (const auto& e : fs::directory_iterator(dir)) m[e.path().filename().string()] = test::read_all(e.path().string());
  return m;
}

TEST(Builder, SameBytesForOneAndTwoWorkers) {
  test::TempDir dir;
  auto v = test::synth_volume(dir, SynthKind::Turbulence, {70, 45, 38}, DType::Float32);
  for (uint32_t n : {2u, 4u, 16u}) {
    auto o = test::quiet_options(n, n == 16 ? 1 : 0, 0.01);
    o.force = true;
    o.workers = 1;
    build_forest(v.desc, dir / "a.btf", o);
    o.workers = 2;
    build_forest(v.desc, dir / "b.btf", o);
    o.depth = n == 2 ? 4 : n == 4 ? 2 : 1;  // many trees, built concurrently
    o.workers = 1;
    build_forest(v.desc, dir / "c.btf", o);
    o.workers = 2;
    build_forest(v.desc, dir / "d.btf", o);
    const auto a = all_files(dir / "a.btf"), c = all_files(dir / "c.btf");
    EXPECT_EQ(a, all_files(dir / "b.btf")) << "N=" << n;
    EXPECT_EQ(c, all_files(dir / "d.btf")) << "N=" << n;
    EXPECT_GT(c.size(), 4u);
  }
}

TEST(Builder, DefaultDepthFollowsTheDocumentedRule) {
  EXPECT_EQ(default_depth(4, {512, 512, 512}), 4u);   // 256^3 trees
  EXPECT_EQ(default_depth(16, {512, 512, 512}), 2u);  // 256^3 trees
  EXPECT_EQ(default_depth(8, {512, 512, 512}), 2u);   // 64^3 trees (512^3 would be too big)
  EXPECT_EQ(default_depth(2, {2048, 2048, 2048}), 8u);
  EXPECT_EQ(default_depth(4, {41, 41, 41}), 3u);  // one 64^3 tree covers it
  EXPECT_EQ(default_depth(16, {10, 3, 2}), 1u);
}

TEST(Builder, MemoryBoundIsRespectedOrRefused) {
  test::TempDir dir;
  auto v = test::synth_volume(dir, SynthKind::Sparse, {64, 64, 64}, DType::UInt8);
  auto o = test::quiet_options(4, 2);
  o.workers = 2;
  o.memory_limit = 64ull << 20;
  auto r = build_forest(v.desc, dir / "f.btf", o);
  EXPECT_LE(r.memory_estimate, o.memory_limit);
  EXPECT_EQ(r.concurrent_trees, 2);
  o.force = true;
  o.memory_limit = r.memory_estimate - 1;  // room for one tree in flight only
  r = build_forest(v.desc, dir / "f.btf", o);
  EXPECT_EQ(r.concurrent_trees, 1);
  EXPECT_LE(r.memory_estimate, o.memory_limit);
  o.memory_limit = 1 << 20;
  const std::string e = build_error(v.desc, dir / "g.btf", o);
  EXPECT_NE(e.find("memory bound 1 MiB is too small"), std::string::npos) << e;
  expect_nothing_left(dir.path(), dir / "g.btf");
}

TEST(Builder, NaNIsRejectedWithItsVoxelOrReplaced) {
  test::TempDir dir;
  auto v = test::synth_volume(dir, SynthKind::Turbulence, {12, 11, 10}, DType::Float32);
  const float nan = std::numeric_limits<float>::quiet_NaN(), inf = std::numeric_limits<float>::infinity();
  std::memcpy(v.bytes.data() + ((5 * 11 + 4) * 12 + 3) * 4, &nan, 4);
  std::memcpy(v.bytes.data() + ((9 * 11 + 0) * 12 + 1) * 4, &inf, 4);
  test::write_all(v.desc.path, v.bytes);
  const std::string e = build_error(v.desc, dir / "f.btf", test::quiet_options(4));
  EXPECT_NE(e.find(v.desc.path + ": NaN at voxel (3, 4, 5)"), std::string::npos) << e;
  expect_nothing_left(dir.path(), dir / "f.btf");
  auto o = test::quiet_options(4);
  o.nan_value = -1;
  auto r = build_forest(v.desc, dir / "f.btf", o);
  EXPECT_EQ(r.replaced, 2u);
  TreeData t = Forest::open(dir / "f.btf").load_tree(0);
  EXPECT_EQ(t.fetch(3, 4, 5), -1.0);
  EXPECT_EQ(t.fetch(1, 0, 9), -1.0);
}

TEST(Builder, BadInputGivesAClearError) {
  test::TempDir dir;
  auto v = test::synth_volume(dir, SynthKind::Turbulence, {12, 11, 10}, DType::UInt16);
  RawDesc d = v.desc;
  d.dims = {12, 11, 11};
  std::string e = build_error(d, dir / "f.btf", test::quiet_options(4));
  EXPECT_NE(e.find("does not match dims 12x11x11 uint16"), std::string::npos) << e;
  e = build_error(v.desc, dir / "f.btf", test::quiet_options(3));
  EXPECT_NE(e.find("brick size 3 is not one of 2, 4, 8, 16"), std::string::npos) << e;
  auto o = test::quiet_options(4);
  o.threshold = -1;
  e = build_error(v.desc, dir / "f.btf", o);
  EXPECT_NE(e.find("threshold"), std::string::npos) << e;
  e = build_error(v.desc, dir / "no/such/dir/f.btf", test::quiet_options(4));
  EXPECT_NE(e.find("cannot create output folder"), std::string::npos) << e;
  d = v.desc;
  d.path = dir / "missing.raw";
  e = build_error(d, dir / "f.btf", test::quiet_options(4));
  EXPECT_NE(e.find("missing.raw: cannot open"), std::string::npos) << e;
  expect_nothing_left(dir.path(), dir / "f.btf");
}

TEST(Builder, ExistingOutputNeedsForce) {
  test::TempDir dir;
  auto v = test::synth_volume(dir, SynthKind::Turbulence, {12, 11, 10}, DType::UInt8);
  build_forest(v.desc, dir / "f.btf", test::quiet_options(4));
  EXPECT_NE(build_error(v.desc, dir / "f.btf", test::quiet_options(4)).find("already exists"), std::string::npos);
  auto o = test::quiet_options(2);
  o.force = true;
  build_forest(v.desc, dir / "f.btf", o);
  EXPECT_EQ(Forest::open(dir / "f.btf").meta().brick_size, 2u);
  EXPECT_EQ(std::distance(fs::directory_iterator(dir.path()), fs::directory_iterator()), 2);  // raw + forest
}

TEST(Builder, InterruptedBuildLeavesNothing) {
  test::TempDir dir;
  auto v = test::synth_volume(dir, SynthKind::Turbulence, {40, 40, 40}, DType::UInt8);
  auto o = test::quiet_options(4, 1);
  int calls = 0;
  o.progress = [&](uint64_t, uint64_t) {
    if (++calls == 3) request_interrupt();
  };
  EXPECT_THROW(build_forest(v.desc, dir / "f.btf", o), Interrupted);
  clear_interrupt();
  expect_nothing_left(dir.path(), dir / "f.btf");
}

TEST(Builder, NarrowingConversionRoundsAndCountsClamps) {
  test::TempDir dir;
  auto v = test::synth_volume(dir, SynthKind::Turbulence, {16, 9, 7}, DType::UInt16);
  auto o = test::quiet_options(4);
  o.out_type = DType::UInt8;
  auto r = build_forest(v.desc, dir / "f.btf", o);
  uint64_t over = 0;
  for (int64_t z = 0; z < 7; ++z)
    for (int64_t y = 0; y < 9; ++y)
      for (int64_t x = 0; x < 16; ++x) over += v.at(x, y, z) > 255;
  EXPECT_EQ(r.clamped, over);
  EXPECT_GT(over, 0u);
  TreeData t = Forest::open(dir / "f.btf").load_tree(0);
  EXPECT_EQ(t.fetch(2, 3, 4), std::min(255.0, v.at(2, 3, 4)));
}

}  // namespace

// Rows of trees go to the ranks of a distributed build by longest processing time first: the
// costliest rows spread first, each to the least loaded rank, ties to the lower rank, so every
// rank computes the same assignment without talking to the others.
TEST(BuildGroup, RowsGoToTheLeastLoadedRankCostliestFirst) {
  const std::vector<uint64_t> cost = {10, 1, 1, 1, 7, 3};
  EXPECT_EQ(bt::assign_rows(cost, 2), (std::vector<int>{0, 0, 1, 0, 1, 1}));
  EXPECT_EQ(bt::assign_rows(cost, 1), std::vector<int>(6, 0));
  // Three ranks and many uneven rows: every rank gets work, loads within one row of each other.
  std::vector<uint64_t> many;
  for (int i = 0; i < 40; ++i) many.push_back(uint64_t((i * 7919) % 97 + 1));
  const std::vector<int> owner = bt::assign_rows(many, 3);
  uint64_t load[3] = {0, 0, 0};
  for (size_t i = 0; i < many.size(); ++i) {
    ASSERT_GE(owner[i], 0);
    ASSERT_LT(owner[i], 3);
    load[owner[i]] += many[i];
  }
  const uint64_t hi = std::max({load[0], load[1], load[2]}), lo = std::min({load[0], load[1], load[2]});
  EXPECT_LE(hi - lo, *std::max_element(many.begin(), many.end()));
  EXPECT_EQ(bt::assign_rows(many, 3), owner);
}

// A build killed outright leaves its temporary folder; the next build of the same output removes
// this host's folders whose process is gone, and only those.
TEST(Builder, TemporaryFoldersOfKilledBuildsAreRemovedByTheNext) {
  test::TempDir dir;
  auto v = test::synth_volume(dir, SynthKind::Turbulence, {20, 9, 13}, DType::UInt8);
  const pid_t child = ::fork();
  ASSERT_GE(child, 0);
  if (child == 0) ::_exit(0);
  ASSERT_EQ(::waitpid(child, nullptr, 0), child);  // reaped: its id names no process now
  const pid_t zombie = ::fork();                   // exits and is not reaped until the end: a zombie
  ASSERT_GE(zombie, 0);
  if (zombie == 0) ::_exit(0);
  siginfo_t info{};
  ASSERT_EQ(::waitid(P_PID, id_t(zombie), &info, WEXITED | WNOWAIT), 0);  // exited, still unreaped
  char host[256] = {};
  ASSERT_EQ(::gethostname(host, sizeof host - 1), 0);
  const std::string out = dir / "f.btf";
  const std::string dead = out + ".partial-" + host + "-" + std::to_string(child);
  const std::string alive = out + ".partial-" + host + "-" + std::to_string(::getppid());  // a running process
  const std::string elsewhere = out + ".partial-another-host-" + std::to_string(child);
  const std::string undead = out + ".partial-" + host + "-" + std::to_string(zombie);
  for (const auto& d : {dead, alive, elsewhere, undead}) {
    fs::create_directory(d);
    test::write_all(d + "/tree_000000.bin", std::vector<std::byte>(16, std::byte{1}));
  }
  std::vector<std::string> log;
  BuildOptions o = test::quiet_options(4);
  o.log = [&](const std::string& m) { log.push_back(m); };
  build_forest(v.desc, out, o);
  EXPECT_TRUE(fs::exists(out + "/forest.json"));
  EXPECT_FALSE(fs::exists(dead));
  EXPECT_TRUE(fs::exists(alive));
  EXPECT_TRUE(fs::exists(elsewhere));
  EXPECT_FALSE(fs::exists(undead));
  ::waitpid(zombie, nullptr, 0);
  EXPECT_EQ(std::count_if(log.begin(), log.end(), [&](const std::string& m) { return m.find(dead) != std::string::npos; }), 1);
}
