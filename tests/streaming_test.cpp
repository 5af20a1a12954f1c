// SPDX-License-Identifier: Apache-2.0
// Streaming into a fixed pool (host/streamer.h): the converged image equals the preloaded one,
// a small budget settles, only bricks the rays reach are loaded, read errors are survived.
#include <gtest/gtest.h>

#include <filesystem>
#include <map>
#include <set>

#include "accumulator.h"
#include "brick_pool.h"
#include "dense_volume.h"
#include "errors.h"
#include "image_compare.h"
#include "reference_renderer.h"
#include "streamer.h"
#include "test_util.h"
#include "vulkan_renderer.h"

using namespace bt;

namespace {

vk::RendererOptions options() { return test::vulkan_options(); }

// Several trees (tree size 16) of depth 2, so that levels of different trees interleave.
Forest small_forest(test::TempDir& dir, uint32_t n = 4, uint32_t depth = 2) {
  return test::synth_forest(dir, SynthKind::Turbulence, {40, 36, 30}, DType::Float32, 21, test::quiet_options(n, depth));
}

// Frames until nothing is requested or pending; waits for the loads after each frame so that
// the sequence does not depend on timing.
Image converge(vk::Streamer& st, const Scene& s, int max_frames, int* frames = nullptr) {
  Image img;
  vk::FrameStats fs;
  for (int i = 0; i < max_frames; ++i) {
    img = st.frame(s, &fs);
    st.wait_for_loads();
    if (fs.converged) {
      if (frames) *frames = i + 1;
      return img;
    }
  }
  ADD_FAILURE() << "did not converge in " << max_frames << " frames";
  return img;
}

}  // namespace

TEST(Streaming, OpeningReadsRootsOnlyAndTheFirstFrameRenders) {
  test::TempDir dir;
  const Forest f = small_forest(dir);
  vk::VulkanRenderer r(options());
  r.open_forest(f, 0);
  EXPECT_EQ(r.pool().num_resident(), size_t(f.num_trees()));
  const Scene s = test::test_scene(f.meta(), 32, 32);
  const Image first = r.render(s);
  // The first frame is the roots' averages, exactly what the reference draws from roots alone.
  const ref::ForestData fd = ref::ForestData::load(f);
  ref::Residency roots(fd, false);
  EXPECT_EQ(compare_images(first, ref::render_forest(fd, s, &roots), 2e-3f).over_tolerance, 0u);
  EXPECT_FALSE(r.requested().empty());
  EXPECT_EQ(r.context().validation_messages(), 0);
}

TEST(Streaming, ConvergedImageEqualsThePreloadedOneForEveryStrategy) {
  for (auto [n, depth] : {std::pair{4u, 2u}, std::pair{2u, 4u}}) {
    test::TempDir dir;
    const Forest f = small_forest(dir, n, depth);
    Scene s = test::test_scene(f.meta(), 48, 40);
    vk::VulkanRenderer pre(options());
    pre.load_forest(f);
    for (float lod : {0.0f, 3.0f}) {
      s.params.lod_pixels = lod;
      const Image want = pre.render(s);
      for (auto strategy : {vk::Strategy::Tree, vk::Strategy::Brick, vk::Strategy::Level}) {
        vk::VulkanRenderer r(options());
        r.open_forest(f, 0);
        vk::StreamOptions so;
        so.strategy = strategy;
        vk::Streamer st(r, so);
        int frames = 0;
        converge(st, s, 40, &frames);
        const std::string what =
            std::string(vk::strategy_name(strategy)) + " N " + std::to_string(n) + " lod " + std::to_string(lod);
        EXPECT_TRUE(test::identical(r.render(s), want)) << what;
        // Each frame can reach one level deeper than the last: depth frames, and one to see
        // that nothing more is asked for.
        EXPECT_EQ(frames, int(depth)) << what;
        EXPECT_TRUE(st.errors().empty());
        EXPECT_EQ(r.context().validation_messages(), 0);
      }
    }
  }
}

// A brick above the finest level may have no Indexbrick (a coarse leaf: every child collapsed),
// which the streamer learns only once it is read. With the whole forest's index slots and no
// more, a leaf scheduled after the inner bricks of its level took them all must still load:
// it did not, and the stream stopped short of convergence, "limited by the budget".
TEST(Streaming, CoarseLeavesLoadWhenTheInnerBricksHoldEveryIndexSlot) {
  test::TempDir dir;
  const Forest f = test::synth_forest(dir, SynthKind::Sparse, {24, 24, 24}, DType::Float32, 7, test::quiet_options(4));
  const ForestMeta& m = f.meta();
  ASSERT_EQ(m.depth, 3u);
  ASSERT_LT(m.num_index_bricks, m.num_value_bricks - f.tree(0).levels.back().num_value_bricks)
      << "no coarse leaf above the finest level: the case is not made";
  const Scene s = test::test_scene(m, 32, 32);
  vk::VulkanRenderer pre(options());
  pre.load_forest(f);
  for (auto strategy : {vk::Strategy::Level, vk::Strategy::Brick}) {
    vk::VulkanRenderer r(options());
    r.open_forest(f, 0);  // every brick's slots, no more
    vk::StreamOptions so;
    so.strategy = strategy;
    vk::Streamer st(r, so);
    converge(st, s, 12);
    EXPECT_TRUE(test::identical(r.render(s), pre.render(s))) << vk::strategy_name(strategy);
    EXPECT_TRUE(st.errors().empty());
  }
}

TEST(Streaming, LoadsExactlyTheBricksTheRaysReach) {
  test::TempDir dir;
  const Forest f = small_forest(dir);
  Scene s = test::test_scene(f.meta(), 40, 40);
  // Close to one corner, looking at it: most of the volume is outside the view.
  s.camera.center = {4, 4, 4};
  s.camera.eye = {-10, -8, -12};
  s.camera.fov_y = 20;
  // The reference, made resident brick by brick as it asks, gives the set the rays reach.
  const ref::ForestData fd = ref::ForestData::load(f);
  ref::Residency res(fd, false);
  for (int i = 0; i < 20; ++i) {
    res.clear_requests();
    ref::render_forest(fd, s, &res);
    if (res.num_requested() == 0) break;
    for (size_t t = 0; t < fd.trees.size(); ++t)
      for (uint32_t b = 0; b < fd.trees[t].num_value_bricks(); ++b)
        if (res.requested(int(t), b)) res.set_resident(int(t), b, true);
  }
  std::set<uint64_t> want;
  size_t all = 0;
  for (size_t t = 0; t < fd.trees.size(); ++t)
    for (uint32_t b = 0; b < fd.trees[t].num_value_bricks(); ++b, ++all)
      if (res.resident(int(t), b)) want.insert(vk::NodeKey{int(t), b}.packed());
  for (auto strategy : {vk::Strategy::Brick, vk::Strategy::Level}) {
    vk::VulkanRenderer r(options());
    r.open_forest(f, 0);
    vk::StreamOptions so;
    so.strategy = strategy;
    vk::Streamer st(r, so);
    converge(st, s, 40);
    std::set<uint64_t> got;
    for (size_t t = 0; t < fd.trees.size(); ++t)
      for (uint32_t b = 0; b < fd.trees[t].num_value_bricks(); ++b)
        if (r.pool().resident(vk::NodeKey{int(t), b})) got.insert(vk::NodeKey{int(t), b}.packed());
    EXPECT_EQ(got, want) << vk::strategy_name(strategy);
    EXPECT_LT(got.size() * 2, all) << "a corner view must need well under half the bricks";
  }
}

// By level, with fewer loads allowed per frame than a level asks for, the first loads go to the
// bricks nearest the screen centre: judged, as the streamer does, by the region of at least 64
// voxels (or the tree) each lies in, so that bricks that lie together in the file load together.
TEST(Streaming, LevelOrderLoadsTheRegionsNearestTheScreenCentreFirst) {
  test::TempDir dir;
  // Trees of 256 voxels (N 4, depth 4): the finest bricks' regions are 4 voxels, grouped by 64.
  const Forest f = test::synth_forest(dir, SynthKind::Turbulence, {140, 70, 70}, DType::Float32, 5, test::quiet_options(4, 4));
  Scene s = test::test_scene(f.meta(), 48, 48);
  vk::VulkanRenderer r(options());
  r.open_forest(f, 0);
  vk::StreamOptions so;
  so.strategy = vk::Strategy::Level;
  so.count_loads = true;
  so.max_loads_per_frame = 40;
  vk::Streamer st(r, so);
  const glm::vec3 fwd = glm::normalize(s.camera.center - s.camera.eye);
  const VolumeFrame vf = frame_of(f.meta());
  const auto off_axis = [&](const vk::BrickPool::Request& q) {
    Dims org{};
    int64_t span = 1;
    EXPECT_TRUE(r.pool().region(q, org, span));
    while (span < 64 && span < f.meta().tree_size) span *= 4;
    for (int a = 0; a < 3; ++a) org[a] -= org[a] % span;
    const glm::vec3 d = vf.to_world(glm::vec3(float(org[0]), float(org[1]), float(org[2])) + 0.5f * float(span)) - s.camera.eye;
    return 1.0f - glm::dot(d, fwd) / std::sqrt(glm::dot(d, d));
  };
  // Frame k commits what frame k - 1 scheduled and schedules from its own requests: its loads
  // are what the commits of frame k + 1 add.
  std::vector<std::vector<vk::BrickPool::Request>> asked;
  std::vector<std::map<uint64_t, int>> counts;
  for (int frame = 0; frame < 12; ++frame) {
    st.frame(s);
    counts.push_back(st.load_counts());
    asked.push_back(r.pool().requests());
    st.wait_for_loads();
  }
  int checked = 0;
  for (size_t k = 0; k + 1 < asked.size(); ++k) {
    const auto loaded_now = [&](const vk::BrickPool::Request& q) {
      return counts[k + 1].count(q.key.packed()) && !counts[k].count(q.key.packed());
    };
    int level = -1;  // the level loaded from: the coarsest asked for
    for (const auto& q : asked[k])
      if (loaded_now(q)) level = level < 0 ? r.pool().level(q) : std::min(level, r.pool().level(q));
    if (level < 0) continue;
    float worst_loaded = -1, best_left = 2;
    size_t loaded = 0, left = 0;
    for (const auto& q : asked[k]) {
      if (r.pool().level(q) != level) continue;
      if (loaded_now(q)) {
        worst_loaded = std::max(worst_loaded, off_axis(q));
        ++loaded;
      } else {
        best_left = std::min(best_left, off_axis(q));
        ++left;
      }
    }
    if (left == 0) continue;
    ++checked;
    EXPECT_LE(loaded, so.max_loads_per_frame);
    EXPECT_LE(worst_loaded, best_left + 1e-6f)
        << "frame " << k << ", level " << level << ": " << loaded << " loaded, " << left << " left";
  }
  EXPECT_GE(checked, 2) << "the view must ask for more than a frame may load, more than once";
  EXPECT_TRUE(st.errors().empty());
}

TEST(Streaming, TooSmallABudgetSettlesWithoutCyclingOrOverspending) {
  test::TempDir dir;
  const Forest f = small_forest(dir, 2, 4);
  const Scene s = test::test_scene(f.meta(), 48, 40);
  vk::VulkanRenderer full(options());
  full.open_forest(f, 0);
  const size_t budget = full.pool().bytes() / 3;
  vk::VulkanRenderer r(options());
  r.open_forest(f, budget);
  EXPECT_LE(r.pool().bytes(), budget);
  EXPECT_LT(r.pool().value_slots(), f.meta().num_value_bricks);
  vk::StreamOptions so;
  so.count_loads = true;
  vk::Streamer st(r, so);
  Image prev;
  int same = 0, frames = 0;
  bool limited = false;
  for (; frames < 60 && same < 5; ++frames) {
    vk::FrameStats fs;
    Image img = st.frame(s, &fs);
    st.wait_for_loads();
    limited = limited || fs.budget_limited;
    EXPECT_LE(fs.resident, r.pool().value_slots());
    same = (frames > 0 && test::identical(img, prev)) ? same + 1 : 0;
    prev = std::move(img);
  }
  EXPECT_EQ(same, 5) << "the image must stop changing";
  EXPECT_TRUE(limited) << "the budget must be reported as limiting quality";
  EXPECT_FALSE(st.load_counts().empty());
  for (const auto& [key, count] : st.load_counts()) EXPECT_LE(count, 2) << "brick " << uint32_t(key) << " reloaded";
  EXPECT_EQ(r.context().validation_messages(), 0);
}

TEST(Streaming, ImpossibleBudgetIsAClearError) {
  test::TempDir dir;
  const Forest f = small_forest(dir);
  vk::VulkanRenderer r(options());
  try {
    r.open_forest(f, 100);
    FAIL() << "expected an error";
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find("cannot hold the"), std::string::npos) << e.what();
  }
}

TEST(Streaming, ATreeFileTruncatedAfterOpeningIsReportedAndRenderingGoesOn) {
  test::TempDir dir;
  const Forest f = small_forest(dir);
  const Scene s = test::test_scene(f.meta(), 40, 40);
  vk::VulkanRenderer r(options());
  r.open_forest(f, 0);
  const std::string victim = f.tree(0).bin_path;
  std::filesystem::resize_file(victim, 200);  // header and level table survive, the bricks do not
  vk::Streamer st(r, vk::StreamOptions{});
  converge(st, s, 40);
  ASSERT_EQ(st.errors().size(), 1u) << "one report per file";
  EXPECT_NE(st.errors()[0].find(victim), std::string::npos) << st.errors()[0];
  vk::FrameStats fs;
  st.frame(s, &fs);
  EXPECT_GT(fs.failed, 0u);
  EXPECT_GT(fs.resident, size_t(f.num_trees())) << "the other trees still stream";
  EXPECT_EQ(r.context().validation_messages(), 0);
}

// Progressive accumulation: jittered frames averaged while the view is still, restarted when it
// changes; each jittered frame matches the reference with the same jitter.
TEST(Accumulation, JitteredFramesMatchTheReferenceAndAverageUntilTheViewChanges) {
  test::TempDir dir;
  const Forest f = small_forest(dir);
  const ref::ForestData fd = ref::ForestData::load(f);
  Scene s = test::test_scene(f.meta(), 40, 32);
  vk::VulkanRenderer r(options());
  r.load_forest(f);
  vk::StreamOptions so;
  so.accumulate = true;
  vk::Streamer st(r, so);
  Accumulator want;
  Image plain_ref = ref::render_forest(fd, s);
  for (uint32_t k = 1; k <= 3; ++k) {
    vk::FrameStats fs;
    const Image got = st.frame(s, &fs);
    EXPECT_EQ(fs.accumulated, int(k));
    Scene j = s;
    j.params.jitter_frame = k;
    const Image one = ref::render_forest(fd, j);
    EXPECT_FALSE(test::identical(one, plain_ref)) << "jitter must move the samples";
    want.add(one);
    EXPECT_EQ(compare_images(got, want.mean(), 2e-3f).over_tolerance, 0u) << "frame " << k;
  }
  s.camera.eye.x += 1.0f;  // the view moves: the average starts again
  vk::FrameStats fs;
  st.frame(s, &fs);
  EXPECT_EQ(fs.accumulated, 1);
  EXPECT_EQ(r.context().validation_messages(), 0);
}

TEST(Accumulation, AveragingJitteredFramesMovesTowardsGold) {
  test::TempDir dir;
  const Forest f = test::synth_forest(dir, SynthKind::Turbulence, {40, 36, 30}, DType::Float32, 5, test::quiet_options(4));
  const ref::ForestData fd = ref::ForestData::load(f);
  Scene s = test::test_scene(f.meta(), 48, 48);
  s.params.step = 2.0f;  // coarse steps: the error accumulation averages away
  const Image gold = ref::render_dense(ref::dense_from_forest(f), frame_of(f.meta()), ref::gold_scene(s));
  const double single = compare_images(ref::render_forest(fd, s), gold, 0).rmse;
  Accumulator acc;
  for (uint32_t k = 1; k <= 16; ++k) {
    Scene j = s;
    j.params.jitter_frame = k;
    acc.add(ref::render_forest(fd, j));
  }
  const double averaged = compare_images(acc.mean(), gold, 0).rmse;
  EXPECT_LT(averaged, 0.7 * single) << "single " << single << " averaged " << averaged;
}

// The upload path for devices without host-visible device memory, forced on lavapipe: value
// segments the host never maps, filled by copies from a staging ring. Same images, bit for bit.
TEST(Streaming, StagingPathGivesTheSameImages) {
  test::TempDir dir;
  const Forest f = small_forest(dir, 2, 4);
  const Scene s = test::test_scene(f.meta(), 40, 36);
  vk::VulkanRenderer direct(options());
  direct.load_forest(f);
  const Image want = direct.render(s);
  vk::RendererOptions o = options();
  o.staging = true;
  vk::VulkanRenderer pre(o);
  pre.load_forest(f);
  ASSERT_TRUE(pre.pool().staging());
  EXPECT_EQ(pre.pool().segments()[0].data(), nullptr) << "staged segments are not mapped";
  EXPECT_TRUE(test::identical(pre.render(s), want)) << "preloaded through the ring";
  vk::VulkanRenderer streamed(o);
  streamed.open_forest(f, 0);
  vk::Streamer st(streamed, vk::StreamOptions{});
  converge(st, s, 40);
  EXPECT_TRUE(test::identical(streamed.render(s), want)) << "streamed through the ring";
  // A brick written after commit (the mutation path) reaches the device too.
  std::vector<std::byte> zeros(pre.pool().value_brick_bytes());
  for (uint32_t b = 1; b < f.tree(0).num_value_bricks; ++b) pre.write_brick(0, b, zeros.data());
  EXPECT_FALSE(test::identical(pre.render(s), want));
  EXPECT_EQ(pre.context().validation_messages(), 0);
  EXPECT_EQ(streamed.context().validation_messages(), 0);
}
