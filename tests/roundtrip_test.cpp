// SPDX-License-Identifier: Apache-2.0
// Lossless round trip (SEMANTICS.md): with t = 0 every voxel reconstructs bit for bit.
#include <gtest/gtest.h>

#include <cstring>
#include <tuple>

#include "test_util.h"

using namespace bt;

namespace {

// Compares every reconstructed voxel with the input, bit for bit in the stored type.
void expect_lossless(const Forest& f, const test::Volume& in) {
  const auto& m = f.meta();
  ASSERT_EQ(m.dims, in.desc.dims);
  uint64_t mismatches = 0;
  for (int id = 0; id < f.num_trees(); ++id) {
    const TreeData t = f.load_tree(id);
    for (int64_t z = 0; z < t.extent[2]; ++z)
      for (int64_t y = 0; y < t.extent[1]; ++y)
        for (int64_t x = 0; x < t.extent[0]; ++x) {
          const double got = t.fetch(x, y, z);
          const double want = in.at(t.origin[0] + x, t.origin[1] + y, t.origin[2] + z);
          dispatch_storable(m.dtype, [&](auto tag) {
            using T = decltype(tag);
            const T a = T(got), b = T(want);
            if (std::memcmp(&a, &b, sizeof(T)) != 0 && mismatches++ < 5)
              ADD_FAILURE() << "voxel (" << t.origin[0] + x << "," << t.origin[1] + y << "," << t.origin[2] + z << ") got " << got
                            << " want " << want;
          });
        }
  }
  EXPECT_EQ(mismatches, 0u);
}

using Param = std::tuple<uint32_t, DType, bool>;  // N, type, many small trees

class Roundtrip : public ::testing::TestWithParam<Param> {};

TEST_P(Roundtrip, EveryVoxelBitExactOnNonMultipleDims) {
  const auto [n, type, small_trees] = GetParam();
  test::TempDir dir;
  // 37 x 61 x 100: no axis is a multiple of any N^D, so every tree border is clipped somewhere.
  for (SynthKind k : {SynthKind::Turbulence, SynthKind::Sparse}) {
    auto v = test::synth_volume(dir, k, {37, 61, 100}, type, 3);
    const uint32_t depth = small_trees ? (n == 2 ? 4 : n == 4 ? 2 : 1) : 0;
    const std::string out = dir / "f.btf";
    auto opt = test::quiet_options(n, depth);
    opt.force = true;
    auto rep = build_forest(v.desc, out, opt);
    Forest f = Forest::open(out);
    if (small_trees) {
      EXPECT_GT(f.num_trees(), 8);
    }
    expect_lossless(f, v);
    EXPECT_TRUE(f.validate().empty());
    EXPECT_EQ(rep.meta.dtype, type);
  }
}

INSTANTIATE_TEST_SUITE_P(AllSizesAndTypes, Roundtrip,
                         ::testing::Combine(::testing::Values(2u, 4u, 8u, 16u),
                                            ::testing::Values(DType::UInt8, DType::UInt16, DType::Int16, DType::Float32),
                                            ::testing::Bool()),
                         [](const auto& info) {
                           std::string name = "N";
                           name += std::to_string(std::get<0>(info.param));
                           name += '_';
                           name += dtype_name(std::get<1>(info.param));
                           name += std::get<2>(info.param) ? "_manytrees" : "_defaultdepth";
                           return name;
                         });

TEST(RoundtripReal, BundledSampleAllBrickSizes) {
  const auto v = test::load_raw(std::string(BT_ASSETS_DIR) + "/volumes/md_water_density_nachr.raw");
  test::TempDir dir;
  for (uint32_t n : {2u, 4u, 8u, 16u}) {
    auto opt = test::quiet_options(n);
    opt.force = true;
    build_forest(v.desc, dir / "f.btf", opt);
    expect_lossless(Forest::open(dir / "f.btf"), v);
  }
}

TEST(RoundtripReal, SharedCtHeadAndWalnut) {
  for (const char* name : {"ct_head_invesalius", "walnut_ct_voreen"}) {
    const std::string p = test::shared_data(name);
    if (p.empty()) GTEST_SKIP() << "../shared/data/" << name << " is absent";
    const auto v = test::load_raw(p);
    test::TempDir dir;
    for (uint32_t n : {4u, 16u}) {
      auto opt = test::quiet_options(n);
      opt.force = true;
      build_forest(v.desc, dir / "f.btf", opt);
      expect_lossless(Forest::open(dir / "f.btf"), v);
    }
  }
}

TEST(RoundtripConversion, Float64InputIsStoredAsFloat32) {
  test::TempDir dir;
  auto v = test::synth_volume(dir, SynthKind::Turbulence, {19, 23, 17}, DType::Float64);
  build_forest(v.desc, dir / "f.btf", test::quiet_options(4));
  Forest f = Forest::open(dir / "f.btf");
  EXPECT_EQ(f.meta().dtype, DType::Float32);
  EXPECT_EQ(f.meta().source_dtype, DType::Float64);
  TreeData t = f.load_tree(0);
  for (int64_t z = 0; z < 17; ++z)
    for (int64_t y = 0; y < 23; ++y)
      for (int64_t x = 0; x < 19; ++x) ASSERT_EQ(float(t.fetch(x, y, z)), float(v.at(x, y, z)));
}

TEST(RoundtripConversion, BigEndianInputEqualsLittleEndian) {
  test::TempDir dir;
  auto v = test::synth_volume(dir, SynthKind::Turbulence, {21, 14, 9}, DType::Int16);
  auto swapped = v.bytes;
  for (size_t i = 0; i < swapped.size(); i += 2) std::swap(swapped[i], swapped[i + 1]);
  RawDesc be = v.desc;
  be.path = dir / "be.raw";
  be.big_endian = true;
  test::write_all(be.path, swapped);
  build_forest(v.desc, dir / "le.btf", test::quiet_options(4));
  build_forest(be, dir / "be.btf", test::quiet_options(4));
  EXPECT_EQ(test::read_all(dir / "le.btf/tree_000000.bin"), test::read_all(dir / "be.btf/tree_000000.bin"));
}

}  // namespace
