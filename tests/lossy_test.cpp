// SPDX-License-Identifier: Apache-2.0
// Lossy collapse (SEMANTICS.md): with t > 0 every voxel reconstructs within t of its input, and
// the forest is smaller than the lossless one.
#include <gtest/gtest.h>

#include <cmath>

#include "test_util.h"

using namespace bt;

namespace {

double max_error(const Forest& f, const test::Volume& in) {
  double worst = 0;
  for (int id = 0; id < f.num_trees(); ++id) {
    const TreeData t = f.load_tree(id);
    for (int64_t z = 0; z < t.extent[2]; ++z)
      for (int64_t y = 0; y < t.extent[1]; ++y)
        for (int64_t x = 0; x < t.extent[0]; ++x)
          worst = std::max(worst, std::fabs(t.fetch(x, y, z) - in.at(t.origin[0] + x, t.origin[1] + y, t.origin[2] + z)));
  }
  return worst;
}

void sweep(const test::Volume& v, const std::vector<double>& thresholds, uint32_t n) {
  test::TempDir dir;
  auto opt = test::quiet_options(n);
  opt.force = true;
  build_forest(v.desc, dir / "f.btf", opt);
  uint64_t prev = Forest::open(dir / "f.btf").meta().tree_bytes;
  const uint64_t lossless = prev;
  for (double t : thresholds) {
    opt.threshold = t;
    build_forest(v.desc, dir / "f.btf", opt);
    Forest f = Forest::open(dir / "f.btf");
    const double err = max_error(f, v);
    EXPECT_LE(err, t) << "threshold " << t << " N " << n;
    EXPECT_LE(f.meta().tree_bytes, prev) << "size must not grow with the threshold";
    prev = f.meta().tree_bytes;
  }
  EXPECT_LT(prev, lossless) << "the largest threshold must shrink the tree, N " << n << " " << v.desc.path;
}

TEST(Lossy, SyntheticUint8AndUint16) {
  test::TempDir dir;
  for (uint32_t n : {2u, 4u, 16u}) {
    sweep(test::synth_volume(dir, SynthKind::Turbulence, {37, 61, 50}, DType::UInt8), {1, 4, 16, 64}, n);
    sweep(test::synth_volume(dir, SynthKind::Sparse, {37, 61, 50}, DType::UInt16), {1000, 10000, 40000}, n);
  }
}

TEST(Lossy, RealFloatSample) {
  const auto v = test::load_raw(std::string(BT_ASSETS_DIR) + "/volumes/md_water_density_nachr.raw");
  for (uint32_t n : {4u, 8u}) sweep(v, {0.01, 0.1, 0.5, 2.0}, n);
}

TEST(Lossy, RealCtHead) {
  const std::string p = test::shared_data("ct_head_invesalius");
  if (p.empty()) GTEST_SKIP() << "../shared/data/ct_head_invesalius is absent";
  sweep(test::load_raw(p), {1, 10, 50}, 4);
}

}  // namespace
