// SPDX-License-Identifier: Apache-2.0
// The skip blocks' boxes (BrickPool::update_skip_blocks, RENDERING.md "Block table") against the
// voxels themselves: in a complete lossless pool every box a block's byte names holds only
// values the TF makes transparent, one voxel past its far faces included (what the shader skips
// with BT_FLAG_APRON_SKIP), and every aligned box that holds only such values up to a block past
// its far faces is skipped whole, not block by block (the host bounds a block's far neighbours
// by all their values, not their first layer). The images these boxes give are checked against
// walks in vulkan_test.cpp.
#include <gtest/gtest.h>

#include <algorithm>
#include <bit>
#include <map>
#include <tuple>

#include "block_grid.h"
#include "brick_pool.h"
#include "gpu_layout.h"
#include "test_util.h"
#include "tf_culling.h"

namespace bt {
namespace {

struct Case {
  SynthKind kind;
  Dims dims;
  uint32_t n;
};

// The case's float32 volume and its lossless forest, loaded in a renderer.
struct Loaded {
  explicit Loaded(const Case& c)
      : volume(test::synth_volume(dir, c.kind, c.dims, DType::Float32, 23)), forest(build(c)), renderer(test::vulkan_options()) {
    renderer.load_forest(forest);
  }
  Forest build(const Case& c) {
    auto o = test::quiet_options(c.n, 0);
    o.force = true;
    return test::synth_forest(dir, c.kind, c.dims, DType::Float32, 23, o);
  }
  test::TempDir dir;
  test::Volume volume;
  Forest forest;
  vk::VulkanRenderer renderer;
};

// A half-resident pool of the same forest (rendered, so its skip blocks are current): a box with
// BT_SKIP_APRON skips samples whose corners reach one voxel past its far faces, so every
// such corner must read a voxel's own value (its block's walks end in no stand-in), ask for
// nothing (no child missing there) and be transparent; the others hold the corners inside.
void expect_partial_aprons(vk::VulkanRenderer& r, const Forest& f, const test::Volume& v, const Scene& s,
                           const std::string& what);

void expect_partial_aprons_exact(const Case& c) {
  Loaded l(c);
  const test::Volume& v = l.volume;
  const Forest& f = l.forest;
  vk::VulkanRenderer& r = l.renderer;
  test::open_half_resident(r, f, 5);
  // Also a narrow TF, under which bricks whose children are missing at random are skipped.
  for (const float lo : {-1.0f, 0.55f}) {
    Scene s = test::test_scene(f.meta(), 32, 24);
    s.params.shading.enabled = false;
    if (lo > 0) s.tf.lo = float(f.meta().value_min + lo * (f.meta().value_max - f.meta().value_min));
    r.render(s);
    ASSERT_TRUE(r.pool().can_miss());
    ASSERT_TRUE(r.read_block_table() && r.read_skip_blocks());
    expect_partial_aprons(r, f, v, s, lo > 0 ? "narrow TF" : "default TF");
  }
  EXPECT_EQ(r.context().validation_messages(), 0);
}

void expect_partial_aprons(vk::VulkanRenderer& r, const Forest& f, const test::Volume& v, const Scene& s,
                           const std::string& what) {
  const ForestMeta& m = f.meta();
  const TfCulling tf(s.tf);
  const uint32_t nlog = uint32_t(std::countr_zero(m.brick_size));
  const int64_t g[3] = {vk::blocks_per_axis(m.dims[0], m.brick_size), vk::blocks_per_axis(m.dims[1], m.brick_size),
                        vk::blocks_per_axis(m.dims[2], m.brick_size)};
  const size_t blocks = size_t(g[0] * g[1] * g[2]);
  const auto* skip = static_cast<const uint8_t*>(r.pool().skip_blocks().data());
  // update_block_table's layout: records, a cell byte per block (bit 7: a stand-in), misses.
  const auto* table = static_cast<const int32_t*>(r.pool().block_table().data());
  const auto* cell = reinterpret_cast<const uint8_t*>(table + blocks);
  const auto* miss = table + blocks + (blocks + 3) / 4;
  auto block_of = [&](int64_t x, int64_t y, int64_t z) {
    return size_t(((z >> nlog) * g[1] + (y >> nlog)) * g[0] + (x >> nlog));
  };
  size_t aprons = 0, plain = 0, bad_values = 0, asks = 0, visible = 0;
  for (int64_t bz = 0; bz < g[2]; ++bz)
    for (int64_t by = 0; by < g[1]; ++by)
      for (int64_t bx = 0; bx < g[0]; ++bx) {
        const uint8_t e = skip[(bz * g[1] + by) * g[0] + bx];
        if (e == 0) continue;
        const int64_t span = int64_t(m.tree_size >> (nlog * uint32_t((e & (BT_SKIP_APRON - 1)) - 1)));
        const int64_t lo[3] = {(bx << nlog) / span * span, (by << nlog) / span * span, (bz << nlog) / span * span};
        if (lo[0] != bx << nlog || lo[1] != by << nlog || lo[2] != bz << nlog) continue;  // each box once
        if (e < BT_SKIP_APRON) {
          ++plain;
          continue;
        }
        ++aprons;
        const int64_t hi[3] = {std::min<int64_t>(lo[0] + span, m.dims[0] - 1), std::min<int64_t>(lo[1] + span, m.dims[1] - 1),
                               std::min<int64_t>(lo[2] + span, m.dims[2] - 1)};
        float vlo = std::numeric_limits<float>::infinity(), vhi = -vlo;
        for (int64_t z = lo[2]; z <= hi[2]; ++z)
          for (int64_t y = lo[1]; y <= hi[1]; ++y)
            for (int64_t x = lo[0]; x <= hi[0]; ++x) {
              const float a = float(v.at(x, y, z));
              vlo = std::min(vlo, a);
              vhi = std::max(vhi, a);
              // The corners only a sample across a far face has: within a voxel of that face.
              if (x < lo[0] + span - 1 && y < lo[1] + span - 1 && z < lo[2] + span - 1) continue;
              const size_t b = block_of(x, y, z);
              bad_values += (cell[b] & 0x80) != 0;
              asks += miss[b] >= 0;
            }
        visible += !tf.transparent(vlo, vhi);
      }
  EXPECT_EQ(bad_values, 0u) << what << ": apron corners that read a stand-in";
  EXPECT_EQ(asks, 0u) << what << ": apron corners whose walks ask for a brick";
  EXPECT_EQ(visible, 0u) << what << ": apron boxes with a visible value one voxel past their faces";
  EXPECT_GT(aprons, 0u) << what << ": no box skips past its faces in the partial pool";
  EXPECT_GT(plain, 0u) << what << ": every box skips past its faces in the partial pool (nothing missing near any?)";
}

void expect_boxes_exact(const Case& c) {
  Loaded l(c);
  const test::Volume& v = l.volume;
  const Forest& f = l.forest;
  vk::VulkanRenderer& r = l.renderer;
  Scene s = test::test_scene(f.meta(), 32, 24);
  s.params.shading.enabled = false;
  r.render(s);
  ASSERT_TRUE(r.read_block_table() && !r.read_coarse_table());
  ASSERT_TRUE(r.read_skip_blocks());

  const ForestMeta& m = f.meta();
  const TfCulling tf(s.tf);
  const uint32_t nlog = uint32_t(std::countr_zero(m.brick_size)), one_block = m.depth;
  const int64_t g[3] = {vk::blocks_per_axis(m.dims[0], m.brick_size), vk::blocks_per_axis(m.dims[1], m.brick_size),
                        vk::blocks_per_axis(m.dims[2], m.brick_size)};
  // Whether the box of a brick at `level` holding voxel (x, y, z), with `past` voxels past its
  // far faces, holds only transparent values.
  std::map<std::tuple<uint32_t, int64_t, int64_t, int64_t, int64_t>, bool> memo;
  auto transparent = [&](uint32_t level, int64_t x, int64_t y, int64_t z, int64_t past) {
    const int64_t span = int64_t(m.tree_size >> (nlog * level));
    const int64_t lo[3] = {x / span * span, y / span * span, z / span * span};
    auto [it, fresh] = memo.try_emplace({level, lo[0], lo[1], lo[2], past}, false);
    if (!fresh) return it->second;
    float vlo = std::numeric_limits<float>::infinity(), vhi = -vlo;
    for (int64_t k = lo[2]; k < std::min<int64_t>(lo[2] + span + past, m.dims[2]); ++k)
      for (int64_t j = lo[1]; j < std::min<int64_t>(lo[1] + span + past, m.dims[1]); ++j)
        for (int64_t i = lo[0]; i < std::min<int64_t>(lo[0] + span + past, m.dims[0]); ++i) {
          const float a = float(v.at(i, j, k));
          vlo = std::min(vlo, a);
          vhi = std::max(vhi, a);
        }
    return it->second = tf.transparent(vlo, vhi);
  };
  const auto* skip = static_cast<const uint8_t*>(r.pool().skip_blocks().data());
  size_t wide = 0, unsound = 0, missed = 0;
  for (int64_t z = 0; z < g[2]; ++z)
    for (int64_t y = 0; y < g[1]; ++y)
      for (int64_t x = 0; x < g[0]; ++x) {
        const uint8_t e = skip[(z * g[1] + y) * g[0] + x] & (BT_SKIP_APRON - 1);
        const int64_t at[3] = {x << nlog, y << nlog, z << nlog};
        if (e > 0 && !transparent(e - 1, at[0], at[1], at[2], 1)) ++unsound;
        wide += e > 0 && e < one_block;
        // The block's box is at least the coarsest box that is transparent a block past its faces.
        for (uint32_t level = 0; level < one_block; ++level)
          if (transparent(level, at[0], at[1], at[2], m.brick_size)) {
            missed += e == 0 || uint32_t(e - 1) > level;
            break;
          }
      }
  EXPECT_EQ(unsound, 0u) << "blocks whose box holds a visible value";
  EXPECT_EQ(missed, 0u) << "blocks in a transparent box that skip less of it";
  EXPECT_GT(wide, size_t(g[0] * g[1] * g[2] / 20)) << "blocks skipped in boxes wider than a block";
  EXPECT_EQ(r.context().validation_messages(), 0);
}

// A pool without voxel cells keeps its skip blocks as wide as its finest bricks
// (BrickPool::skip_shift). Roots only, under a TF that culls some roots whose children exist:
// the table's frame must skip those trees as the walks' skip does, or its samples there ask
// for their children (a shader reading the blocks at N's width fails the requests).
TEST(SkipBoxes, RootsOnlyPoolSkipsByTreeWideBlocks) {
  test::TempDir dir;
  const Forest f = test::synth_forest(dir, SynthKind::Turbulence, {130, 70, 66}, DType::Float32, 29, test::quiet_options(4, 3));
  const ref::ForestData fd = ref::ForestData::load(f);
  vk::RendererOptions walked = test::vulkan_options();
  walked.skip_table = false;  // skip_box's own walk
  vk::VulkanRenderer table(test::vulkan_options()), walks(walked);
  for (vk::VulkanRenderer* r : {&table, &walks}) {
    r->load_forest(f);
    ref::Residency res(fd, true);
    test::set_random_residency(fd, res, *r, 0, 1);
  }
  Scene s = test::test_scene(f.meta(), 32, 24);
  s.params.shading.enabled = false;
  s.tf.lo = float(f.meta().value_min + 0.8 * (f.meta().value_max - f.meta().value_min));
  const Image a = table.render(s), b = walks.render(s);
  ASSERT_TRUE(table.read_skip_blocks());
  ASSERT_FALSE(walks.read_skip_blocks());
  const uint32_t nlog = uint32_t(std::countr_zero(f.meta().brick_size));
  EXPECT_EQ(table.pool().skip_shift(), uint32_t(std::countr_zero(uint64_t(f.meta().tree_size))));
  EXPECT_GT(table.pool().skip_shift(), nlog);
  size_t skipped = 0;
  const auto* skip = static_cast<const uint8_t*>(table.pool().skip_blocks().data());
  for (int t = 0; t < f.num_trees(); ++t) skipped += skip[t] != 0;
  EXPECT_GT(skipped, 0u) << "no root culled";
  EXPECT_LT(skipped, size_t(f.num_trees())) << "every root culled";
  EXPECT_TRUE(test::identical(a, b));
  EXPECT_FALSE(walks.requested().empty());
  EXPECT_EQ(table.requested(), walks.requested());
  EXPECT_EQ(table.context().validation_messages(), 0);
}

TEST(SkipBoxes, SparseN4BoxesAreExactAndWhole) { expect_boxes_exact({SynthKind::Sparse, {96, 80, 72}, 4}); }
TEST(SkipBoxes, SparseN2SeveralLevels) { expect_boxes_exact({SynthKind::Sparse, {60, 52, 48}, 2}); }
TEST(SkipBoxes, PartialPoolApronsAskNothingN4) { expect_partial_aprons_exact({SynthKind::Sparse, {96, 80, 72}, 4}); }
TEST(SkipBoxes, PartialPoolApronsAskNothingN2) { expect_partial_aprons_exact({SynthKind::Sparse, {60, 52, 48}, 2}); }

}  // namespace
}  // namespace bt
