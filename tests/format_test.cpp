// SPDX-License-Identifier: Apache-2.0
#include <gtest/gtest.h>

#include <cstring>

#include "brick_reader.h"
#include "format.h"
#include "raw_volume.h"
#include "test_util.h"

using namespace bt;

TEST(Format, LevelLayoutSubArraysAreAlignedAndSized) {
  for (uint32_t n : {2u, 4u, 8u, 16u})
    for (size_t vs : {1u, 2u, 4u})
      for (uint64_t nv : {1u, 3u, 7u, 1000u}) {
        const uint64_t ni = nv / 2;
        auto l = format::level_layout(nv, ni, n, vs);
        EXPECT_EQ(l.index_ids % 8, 0u);
        EXPECT_EQ(l.ranges % 8, 0u);
        EXPECT_EQ(l.levels % 8, 0u);
        EXPECT_EQ(l.index % 8, 0u);
        EXPECT_GE(l.index_ids, nv * n * n * n * vs);
        EXPECT_GE(l.levels - l.ranges, nv * 8);
        EXPECT_EQ(l.total, l.index + ni * n * n * n * 4);
      }
}

TEST(Format, TreeFileStartsWithMagicAndTableMatchesMetadata) {
  test::TempDir dir;
  auto v = test::synth_volume(dir, SynthKind::Turbulence, {20, 9, 13}, DType::UInt16);
  build_forest(v.desc, dir / "f.btf", test::quiet_options(4, 2));
  Forest f = Forest::open(dir / "f.btf");
  ASSERT_EQ(f.num_trees(), 2 * 1 * 1);
  auto bytes = test::read_all(f.tree(1).bin_path);
  ASSERT_GE(bytes.size(), sizeof(format::TreeFileHeader));
  EXPECT_EQ(std::memcmp(bytes.data(), format::kTreeMagic, 8), 0);
  format::TreeFileHeader h;
  std::memcpy(&h, bytes.data(), sizeof h);
  EXPECT_EQ(h.file_bytes, bytes.size());
  EXPECT_EQ(h.brick_size, 4u);
  EXPECT_EQ(h.num_levels, f.tree(1).levels.size());
  format::LevelEntry e0;
  std::memcpy(&e0, bytes.data() + sizeof h, sizeof e0);
  EXPECT_EQ(e0.offset, h.header_bytes);
  EXPECT_EQ(e0.num_value_bricks, 1u);
  EXPECT_EQ(tree_file_stem(42), "tree_000042");
}

TEST(Format, SingleBrickReadsMatchTheLevelBlock) {
  test::TempDir dir;
  auto v = test::synth_volume(dir, SynthKind::Sparse, {40, 33, 35}, DType::Float32);
  build_forest(v.desc, dir / "f.btf", test::quiet_options(4));
  Forest f = Forest::open(dir / "f.btf");
  TreeData t = f.load_tree(0);
  const size_t bb = 64 * sizeof(float);
  for (uint32_t b = 0; b < t.num_value_bricks(); b += 7) {
    auto one = f.read_value_brick(0, b);
    ASSERT_EQ(one.size(), bb);
    EXPECT_EQ(std::memcmp(one.data(), t.values.data() + b * bb, bb), 0) << "brick " << b;
  }
  for (uint32_t i = 0; i < t.index_bricks.size() / 64; ++i) {
    auto one = f.read_index_brick(0, i);
    EXPECT_EQ(std::memcmp(one.data(), t.index_bricks.data() + i * 64, 64 * 4), 0) << "index brick " << i;
  }
}

TEST(RawName, DimsAndTypeFromTheScivisNamingConvention) {
  RawDesc d;
  ASSERT_TRUE(raw_desc_from_name("/data/bonsai_256x256x256_uint8.raw", d));
  EXPECT_EQ(d.dims, (Dims{256, 256, 256}));
  EXPECT_EQ(d.dtype, DType::UInt8);
  ASSERT_TRUE(raw_desc_from_name("richtmyer_meshkov_2048x2048x1920_UINT16.RAW", d));
  EXPECT_EQ(d.dims, (Dims{2048, 2048, 1920}));
  EXPECT_EQ(d.dtype, DType::UInt16);
  ASSERT_TRUE(raw_desc_from_name("miranda_1024x1024x1024_float32.raw", d));
  EXPECT_EQ(d.dtype, DType::Float32);
  ASSERT_TRUE(raw_desc_from_name("x_3x4x5_float64.raw", d));
  EXPECT_EQ(d.dims, (Dims{3, 4, 5}));
  RawDesc none;
  EXPECT_FALSE(raw_desc_from_name("bonsai.raw", none));
  EXPECT_FALSE(raw_desc_from_name("bonsai_256x256_uint8.raw", none));
  EXPECT_FALSE(raw_desc_from_name("bonsai_256x256x256_int7.raw", none));
  EXPECT_FALSE(raw_desc_from_name("bonsai_0x256x256_uint8.raw", none));
  EXPECT_FALSE(raw_desc_from_name("bonsai_256x256x256_uint8.raw.gz", none));
  EXPECT_FALSE(raw_desc_from_name("bonsai_99999999999x2x2_uint8.raw", none));
  EXPECT_EQ(none.dims, (Dims{0, 0, 0}));
}

// Streaming reads a level's bricks in runs into pool slots, from the mapped file or (without a
// mapping) by preads, straight into slots that follow one another, through a buffer into
// scattered ones, skipping gaps. Every slot must get its brick, either way.
class RunReads : public ::testing::TestWithParam<bool> {};
INSTANTIATE_TEST_SUITE_P(Format, RunReads, ::testing::Values(true, false),
                         [](const auto& i) { return i.param ? "Mapped" : "Preads"; });

TEST_P(RunReads, PutEachBrickInItsOwnSlot) {
  test::TempDir dir;
  auto v = test::synth_volume(dir, SynthKind::Turbulence, {64, 64, 64}, DType::Float32);
  build_forest(v.desc, dir / "f.btf", test::quiet_options(4));
  Forest f = Forest::open(dir / "f.btf");
  const TreeData t = f.load_tree(0);
  const auto& e = f.tree(0).levels.back();
  ASSERT_GE(e.num_value_bricks, 200u);
  BrickReader r(f, BrickReader::Options{GetParam()});
  const size_t bb = r.value_brick_bytes();
  ASSERT_EQ(bb, 64 * sizeof(float));
  const uint32_t count = 150, first = e.first_value_brick + 7;
  // Slots: 40 consecutive (one direct read), a gap of 5, 10 scattered backwards elsewhere, 3
  // consecutive (too short to read directly), a gap of 1, then the rest consecutive.
  std::vector<std::byte> pool(size_t(count) * 2 * bb, std::byte{0x5a});
  std::vector<std::byte*> dst(count, nullptr);
  size_t next = 0;
  for (uint32_t k = 0; k < count; ++k) {
    if ((k >= 40 && k < 45) || k == 58) continue;
    if (k >= 45 && k < 55) dst[k] = pool.data() + (size_t(count) + 100 - k) * bb;
    else dst[k] = pool.data() + (next++) * bb;
  }
  const auto nodes = r.read_run(0, first, count, dst.data());
  ASSERT_EQ(nodes.size(), count);
  for (uint32_t k = 0; k < count; ++k) {
    if (!dst[k]) continue;
    EXPECT_EQ(std::memcmp(dst[k], t.values.data() + size_t(first + k) * bb, bb), 0) << "brick " << first + k;
    EXPECT_EQ(nodes[k].range[0], t.ranges[2 * (first + k)]);
    EXPECT_EQ(nodes[k].index_brick, t.index_brick_of[first + k]);
    EXPECT_EQ(nodes[k].range[1], t.ranges[2 * (first + k) + 1]);
  }
  // Nothing outside the slots was written.
  for (size_t b = next; b < size_t(count) + 100 - 54; ++b)
    for (size_t i = 0; i < bb; ++i) ASSERT_EQ(pool[b * bb + i], std::byte{0x5a}) << "slot " << b;
}
