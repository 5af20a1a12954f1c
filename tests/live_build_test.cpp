// SPDX-License-Identifier: Apache-2.0
// A forest shown while it is built (bt-view's background build): stand-in roots from one plane
// per root-cell layer, trees replacing them as the builder finishes each, and the finished
// forest taking over at its final place.
#include <gtest/gtest.h>

#include <condition_variable>
#include <cstring>
#include <deque>
#include <mutex>
#include <thread>

#include "brick_pool.h"
#include "builder.h"
#include "standin.h"
#include "streamer.h"
#include "test_util.h"
#include "vulkan_renderer.h"

using namespace bt;

namespace {

// uint16 voxels that change with x and y everywhere but with z only from one root-cell layer
// (4 planes at N 4, depth 2) to the next: a plane per layer then sees each root cell's mean.
// The dims leave partial trees and cells on every axis.
RawDesc layered_volume(test::TempDir& dir, const Dims& dims, int64_t layer) {
  RawDesc d;
  d.path = dir / "layered.raw";
  d.dims = dims;
  d.dtype = DType::UInt16;
  std::vector<std::byte> bytes(d.bytes());
  uint16_t* v = reinterpret_cast<uint16_t*>(bytes.data());
  for (int64_t z = 0; z < dims[2]; ++z)
    for (int64_t y = 0; y < dims[1]; ++y)
      for (int64_t x = 0; x < dims[0]; ++x)
        v[(z * dims[1] + y) * dims[0] + x] = uint16_t((x * 37 + y * y * 11 + (z / layer) * 501 + (x * y) % 97) % 4000);
  test::write_all(d.path, bytes);
  return d;
}

Image converge(vk::Streamer& st, const Scene& s) {
  Image img;
  vk::FrameStats fs;
  for (int i = 0; i < 64; ++i) {
    img = st.frame(s, &fs);
    st.wait_for_loads();
    if (fs.converged) return img;
  }
  ADD_FAILURE() << "did not converge";
  return img;
}

}  // namespace

TEST(LiveBuild, StandInsAreTheBuiltRootsWhenEachCellLayerIsConstantInZ) {
  test::TempDir dir;
  const RawDesc d = layered_volume(dir, {40, 37, 30}, 4);
  const BuildOptions o = test::quiet_options(4, 2);
  const auto reader = open_raw(d);
  const ForestMeta layout = build_layout(d, o);
  const StandIns si = standin_roots(*reader, layout, o);
  build_forest(d, dir / "f.btf", o);
  const Forest f = Forest::open(dir / "f.btf");
  ASSERT_EQ(si.roots.size(), size_t(f.num_trees()));
  EXPECT_EQ(f.meta().tree_grid, layout.tree_grid);
  for (int t = 0; t < f.num_trees(); ++t) {
    const std::vector<std::byte> root = f.read_value_brick(t, 0);
    ASSERT_EQ(root.size(), si.roots[size_t(t)].values.size());
    EXPECT_EQ(std::memcmp(root.data(), si.roots[size_t(t)].values.data(), root.size()), 0) << "tree " << t;
    // The culling range holds the tree's own values and its neighbours' roots.
    EXPECT_LE(si.roots[size_t(t)].range[0], f.tree(t).value_max);
    const uint16_t* v = reinterpret_cast<const uint16_t*>(root.data());
    const TreeInfo& ti = f.tree(t);
    for (int c = 0; c < 64; ++c) {
      const int64_t cx = c % 4, cy = c / 4 % 4, cz = c / 16;
      if (cx * 4 >= ti.extent[0] || cy * 4 >= ti.extent[1] || cz * 4 >= ti.extent[2]) continue;  // outside: never sampled
      EXPECT_GE(float(v[c]), si.roots[size_t(t)].range[0]);
      EXPECT_LE(float(v[c]), si.roots[size_t(t)].range[1]);
    }
  }
  // The value range of the planes read lies within the volume's.
  EXPECT_GE(si.value_min, f.meta().value_min);
  EXPECT_LE(si.value_max, f.meta().value_max);
  EXPECT_GT(si.value_max, si.value_min);
}

TEST(LiveBuild, FirstFrameOfStandInsIsTheBuiltForestsRootsFrame) {
  test::TempDir dir;
  const RawDesc d = layered_volume(dir, {40, 37, 30}, 4);
  const BuildOptions o = test::quiet_options(4, 2);
  const auto reader = open_raw(d);
  ForestMeta layout = build_layout(d, o);
  StandIns si = standin_roots(*reader, layout, o);
  build_forest(d, dir / "f.btf", o);
  const Forest built = Forest::open(dir / "f.btf");
  layout.value_min = si.value_min, layout.value_max = si.value_max, layout.histogram = si.histogram;
  const Forest live = Forest::live(layout, dir / "live.btf", std::move(si.roots));
  Scene s = test::test_scene(built.meta(), 40, 36);
  // The built roots' cells stand in for children, which the level step samples at the cells'
  // spacing; a stand-in tree has no children, so its cells are final. At the fixed step both
  // are the same samples of the same values.
  s.params.level_step = false;
  vk::VulkanRenderer a(test::vulkan_options()), b(test::vulkan_options());
  a.open_forest(live, 0);
  b.open_forest(built, 0);
  const Image ia = a.render(s), ib = b.render(s);
  EXPECT_TRUE(test::identical(ia, ib));
  // Stand-ins have no children to ask for; the built roots do.
  EXPECT_TRUE(a.requested().empty());
  EXPECT_FALSE(b.requested().empty());
  EXPECT_EQ(a.context().validation_messages(), 0);
}

// The builder runs in a thread and waits, after each tree, until the renderer has put it in and
// rendered a frame, so trees are read from the build's temporary folder; then the finished
// forest is adopted at its final place and the view converges to the built forest's image.
TEST(LiveBuild, TreesArriveDuringTheBuildAndTheEndIsTheBuiltForestsImage) {
  for (bool staging : {false, true}) {
    test::TempDir dir;
    const RawDesc d = layered_volume(dir, {40, 37, 30}, 3);  // layers not constant: stand-ins differ
    BuildOptions o = test::quiet_options(4, 2);
    const auto reader = open_raw(d);
    ForestMeta layout = build_layout(d, o);
    StandIns si = standin_roots(*reader, layout, o);
    layout.value_min = si.value_min, layout.value_max = si.value_max, layout.histogram = si.histogram;
    const std::string out = dir / "f.btf";
    std::mutex mu;
    std::condition_variable cv;
    std::deque<TreeInfo> landed;
    size_t taken = 0, seen = 0;
    o.tree_done = [&](const TreeInfo& t) {
      std::unique_lock l(mu);
      landed.push_back(t);
      const size_t mine = ++seen;
      cv.notify_all();
      cv.wait(l, [&] { return taken >= mine; });
    };
    std::exception_ptr build_error;
    bool build_done = false;
    std::thread builder([&] {
      try {
        build_forest(*reader, out, o);
      } catch (...) {
        build_error = std::current_exception();
      }
      std::lock_guard l(mu);
      build_done = true;
      cv.notify_all();
    });

    vk::RendererOptions ro = test::vulkan_options();
    ro.staging = staging;
    vk::VulkanRenderer r(ro);
    r.open_forest(Forest::live(layout, out, std::move(si.roots)), 0);
    vk::Streamer st(r, vk::StreamOptions{});
    Scene s = test::test_scene(layout, 40, 36);
    s.tf.lo = float(layout.value_min), s.tf.hi = float(layout.value_max);
    const Image first = st.frame(s);
    int replaced = 0;
    Image before_last;
    for (;;) {
      std::unique_lock l(mu);
      cv.wait(l, [&] { return !landed.empty() || build_done; });
      if (landed.empty()) break;
      const TreeInfo t = landed.front();
      landed.pop_front();
      l.unlock();
      EXPECT_NE(t.bin_path.find(".partial-"), std::string::npos) << t.bin_path;
      st.replace_tree(t);
      ++replaced;
      before_last = st.frame(s);
      st.wait_for_loads();
      l.lock();
      ++taken;
      cv.notify_all();
    }
    builder.join();
    ASSERT_FALSE(build_error);
    const Forest built = Forest::open(out);
    EXPECT_EQ(replaced, built.num_trees());
    EXPECT_FALSE(test::identical(first, before_last));
    st.adopt_forest(built);
    const Image got = converge(st, s);

    vk::VulkanRenderer want_r(test::vulkan_options());
    want_r.load_forest(built);
    EXPECT_TRUE(test::identical(got, want_r.render(s))) << "staging " << staging;
    EXPECT_TRUE(st.errors().empty());
    EXPECT_EQ(r.context().validation_messages(), 0);
  }
}

TEST(LiveBuild, CancelStopsTheBuildAndLeavesNoForest) {
  test::TempDir dir;
  const RawDesc d = layered_volume(dir, {40, 37, 30}, 4);
  BuildOptions o = test::quiet_options(4, 2);
  std::atomic<bool> cancel{false};
  o.cancel = &cancel;
  int trees = 0;
  o.tree_done = [&](const TreeInfo&) {
    if (++trees == 2) cancel = true;
  };
  o.workers = 1;
  EXPECT_THROW(build_forest(d, dir / "f.btf", o), Interrupted);
  EXPECT_FALSE(std::filesystem::exists(dir / "f.btf"));
  for (const auto& e : std::filesystem::directory_iterator(dir.path()))
    EXPECT_EQ(e.path().filename().string().find("f.btf"), std::string::npos) << e.path();
  // Stand-ins stop too.
  const auto reader = open_raw(d);
  EXPECT_THROW(standin_roots(*reader, build_layout(d, o), o), Interrupted);
}
