// SPDX-License-Identifier: Apache-2.0
// Brute-force checks of SEMANTICS.md "Bricktree forest" over the dense input: every brick's
// apron value range, every inner cell's value, the collapse rule, the value range, the histogram.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstring>
#include <limits>

#include "forest_walk.h"
#include "test_util.h"

using namespace bt;

namespace {

struct BoxStats {
  double mn = std::numeric_limits<double>::infinity(), mx = -std::numeric_limits<double>::infinity(), sum = 0;
  uint64_t count = 0;
};

BoxStats box_stats(const test::Volume& v, Dims lo, Dims hi) {
  BoxStats s;
  for (int a = 0; a < 3; ++a) lo[a] = std::max<int64_t>(lo[a], 0), hi[a] = std::min(hi[a], v.desc.dims[a]);
  for (int64_t z = lo[2]; z < hi[2]; ++z)
    for (int64_t y = lo[1]; y < hi[1]; ++y)
      for (int64_t x = lo[0]; x < hi[0]; ++x) {
        const double d = v.at(x, y, z);
        s.mn = std::min(s.mn, d), s.mx = std::max(s.mx, d), s.sum += d, s.count++;
      }
  return s;
}

double expected_cell_value(const BoxStats& s, DType t) {
  if (s.mn == s.mx) return s.mn;
  const double m = s.sum / double(s.count);
  if (t == DType::Float32) return double(float(m));
  return std::nearbyint(m);
}

// Checks the whole forest; returns the number of bricks checked.
size_t check_forest(const Forest& f, const test::Volume& v) {
  const auto& m = f.meta();
  const uint32_t n = m.brick_size;
  size_t bricks = 0;
  double vmin = std::numeric_limits<double>::infinity(), vmax = -vmin;
  for (int id = 0; id < f.num_trees(); ++id) {
    const TreeInfo& info = f.tree(id);
    const TreeData t = f.load_tree(id);
    test::walk_bricks(t, [&](const test::BrickVisit& b) {
      ++bricks;
      const int64_t span = b.cell_size * n;
      Dims lo, hi;
      for (int a = 0; a < 3; ++a) {
        lo[a] = t.origin[a] + b.origin[a];
        hi[a] = std::min(lo[a] + span, t.origin[a] + t.extent[a]);
      }
      // Apron: the brick region (clipped to the tree's voxels) grown by one voxel, across trees.
      const BoxStats apron = box_stats(v, {lo[0] - 1, lo[1] - 1, lo[2] - 1}, {hi[0] + 1, hi[1] + 1, hi[2] + 1});
      EXPECT_EQ(double(t.ranges[2 * b.brick]), apron.mn) << "tree " << id << " brick " << b.brick;
      EXPECT_EQ(double(t.ranges[2 * b.brick + 1]), apron.mx) << "tree " << id << " brick " << b.brick;
      EXPECT_EQ(t.levels[b.brick], b.level);
      const int32_t ib = t.index_brick_of[b.brick];
      for (uint32_t cz = 0; cz < n; ++cz)
        for (uint32_t cy = 0; cy < n; ++cy)
          for (uint32_t cx = 0; cx < n; ++cx) {
            const uint32_t c = (cz * n + cy) * n + cx;
            const Dims clo{lo[0] + cx * b.cell_size, lo[1] + cy * b.cell_size, lo[2] + cz * b.cell_size};
            const Dims chi{std::min(clo[0] + b.cell_size, hi[0]), std::min(clo[1] + b.cell_size, hi[1]),
                           std::min(clo[2] + b.cell_size, hi[2])};
            if (clo[0] >= hi[0] || clo[1] >= hi[1] || clo[2] >= hi[2]) {
              EXPECT_TRUE(ib < 0 || t.index_bricks[size_t(ib) * n * n * n + c] < 0) << "child outside the volume";
              continue;
            }
            const BoxStats cs = box_stats(v, clo, chi);
            const double got = t.cell_value(b.brick, c);
            const double want = expected_cell_value(cs, m.dtype);
            if (m.dtype == DType::Float32 && cs.mn != cs.mx) {
              // The builder sums in another order: allow the float rounding of the mean to differ by 1 ulp.
              EXPECT_LE(std::fabs(got - want), std::fabs(want) * 1.2e-7 + 1e-30) << "cell value, brick " << b.brick;
            } else {
              EXPECT_EQ(got, want) << "cell value, tree " << id << " brick " << b.brick << " cell " << c;
            }
            const bool has_child = ib >= 0 && t.index_bricks[size_t(ib) * n * n * n + c] >= 0;
            const bool leaf_level = b.cell_size == 1;
            EXPECT_EQ(has_child, !leaf_level && cs.mx - cs.mn > m.threshold)
                << "collapse rule, tree " << id << " brick " << b.brick << " cell " << c;
          }
    });
    const BoxStats own = box_stats(
        v, info.origin, {info.origin[0] + info.extent[0], info.origin[1] + info.extent[1], info.origin[2] + info.extent[2]});
    EXPECT_EQ(info.value_min, own.mn);
    EXPECT_EQ(info.value_max, own.mx);
    vmin = std::min(vmin, own.mn), vmax = std::max(vmax, own.mx);
  }
  EXPECT_EQ(m.value_min, vmin);
  EXPECT_EQ(m.value_max, vmax);
  EXPECT_EQ(bricks, m.num_value_bricks);
  return bricks;
}

class Semantics : public ::testing::TestWithParam<std::tuple<uint32_t, double>> {};

TEST_P(Semantics, RangesCellValuesAndCollapseMatchBruteForce) {
  const auto [n, t] = GetParam();
  test::TempDir dir;
  // Several trees, so that aprons cross tree borders, and (for N >= 8) also a deeper single tree.
  std::vector<uint32_t> depths = n == 2   ? std::vector<uint32_t>{3}
                                 : n == 4 ? std::vector<uint32_t>{2}
                                          : std::vector<uint32_t>{1, 2};
  for (uint32_t depth : depths)
    for (DType type : {DType::UInt8, DType::Float32})
      for (SynthKind k : {SynthKind::Turbulence, SynthKind::Sparse}) {
        auto v = test::synth_volume(dir, k, {29, 21, 18}, type, 11);
        auto opt = test::quiet_options(n, depth, type == DType::Float32 ? t / 255.0 : t);
        opt.force = true;
        build_forest(v.desc, dir / "f.btf", opt);
        Forest f = Forest::open(dir / "f.btf");
        const size_t bricks = check_forest(f, v);
        if (depth == 1) EXPECT_GT(f.num_trees(), 1);
        else EXPECT_GT(bricks, size_t(f.num_trees()));
      }
}

INSTANTIATE_TEST_SUITE_P(SizesAndThresholds, Semantics,
                         ::testing::Combine(::testing::Values(2u, 4u, 8u, 16u), ::testing::Values(0.0, 20.0)));

TEST(Semantics, RealVolumeDefaultDepth) {
  const auto v = test::load_raw(std::string(BT_ASSETS_DIR) + "/volumes/md_water_density_nachr.raw");
  test::TempDir dir;
  build_forest(v.desc, dir / "f.btf", test::quiet_options(8, 2));
  check_forest(Forest::open(dir / "f.btf"), v);
}

TEST(Semantics, HistogramCountsEveryVoxelInItsBin) {
  test::TempDir dir;
  auto v = test::synth_volume(dir, SynthKind::Sparse, {33, 17, 25}, DType::UInt8);
  build_forest(v.desc, dir / "f.btf", test::quiet_options(4, 2));
  const Forest f = Forest::open(dir / "f.btf");
  const auto& h = f.meta().histogram;
  ASSERT_EQ(h.counts.size(), 256u);
  std::vector<uint64_t> want(256, 0);
  const double w = (h.hi - h.lo) / 256.0;
  for (int64_t z = 0; z < 25; ++z)
    for (int64_t y = 0; y < 17; ++y)
      for (int64_t x = 0; x < 33; ++x) want[size_t(std::clamp(int(std::floor((v.at(x, y, z) - h.lo) / w)), 0, 255))]++;
  EXPECT_EQ(h.counts, want);
}

TEST(Semantics, UniformVolumeIsOneRootBrickHoldingTheValue) {
  test::TempDir dir;
  test::Volume v;
  v.desc.path = dir / "c.raw";
  v.desc.dims = {50, 40, 30};
  v.desc.dtype = DType::Float32;
  std::vector<float> vals(50 * 40 * 30, 0.1f);
  v.bytes.resize(vals.size() * 4);
  std::memcpy(v.bytes.data(), vals.data(), v.bytes.size());
  test::write_all(v.desc.path, v.bytes);
  build_forest(v.desc, dir / "f.btf", test::quiet_options(4));
  Forest f = Forest::open(dir / "f.btf");
  EXPECT_EQ(f.meta().num_value_bricks, 1u);
  EXPECT_EQ(f.meta().num_index_bricks, 0u);
  EXPECT_EQ(float(f.load_tree(0).fetch(49, 39, 29)), 0.1f);  // the value itself, not a recomputed mean
}

}  // namespace
