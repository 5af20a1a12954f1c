// SPDX-License-Identifier: Apache-2.0
#pragma once
#include <array>
#include <string>
#include <vector>

#include "builder.h"
#include "forest_sampler.h"
#include "forest.h"
#include "image.h"
#include "scene.h"
#include "synth.h"
#include "vulkan_renderer.h"

namespace bt::test {

// A fresh folder under the system temp dir, removed with everything in it at scope exit.
class TempDir {
 public:
  TempDir();
  ~TempDir();
  const std::string& path() const { return path_; }
  std::string operator/(const std::string& name) const { return path_ + "/" + name; }

 private:
  std::string path_;
};

struct Volume {
  RawDesc desc;
  std::vector<std::byte> bytes;                      // raw, as on disk
  double at(int64_t x, int64_t y, int64_t z) const;  // value as double
};

Volume synth_volume(TempDir& dir, SynthKind k, const Dims& dims, DType t, uint64_t seed = 7);
// A synthetic volume built into dir/f.btf (replacing it) and opened.
Forest synth_forest(TempDir& dir, SynthKind k, const Dims& dims, DType t, uint64_t seed, BuildOptions o);
// Reads a raw volume from disk with its sidecar (the ../shared/data layout).
Volume load_raw(const std::string& raw_path);
std::string shared_data(const std::string& name);  // path of ../shared/data/<name>/<name>.raw or ""

BuildOptions quiet_options(uint32_t n, uint32_t depth = 0, double threshold = 0);
std::vector<std::byte> read_all(const std::string& path);
// Default camera, a transfer function with a transparent lower half (so culling has work to do).
Scene test_scene(const ForestMeta& m, int width, int height);
void write_all(const std::string& path, const std::vector<std::byte>& bytes);
// Vulkan renderer options for tests: validation layer on (and required silent), no disk cache.
vk::RendererOptions vulkan_options();
// Opens f in r with roots only, then makes a random half of its other bricks resident (the
// same half for the same seed).
void open_half_resident(vk::VulkanRenderer& r, const Forest& f, uint32_t seed);
// Roots only (pattern 0) or a random part of the other bricks (pattern 1: half, 2: two thirds),
// the same in the reference's residency and the renderer's pool.
void set_random_residency(const ref::ForestData& fd, ref::Residency& res, vk::VulkanRenderer& r, int pattern, uint32_t seed);
// The bricks the reference asked for since res.clear_requests(), in VulkanRenderer::requested()'s order.
std::vector<std::pair<int, uint32_t>> reference_requests(const ref::ForestData& fd, const ref::Residency& res);
// One forest in three renderers that fetch it differently: `table` as the renderer chooses (the
// block table where it applies), `walks` without the block table, `coarse` with the coarse
// table forced. Their frames must be the same bit for bit, with the same requests.
struct FetchPaths {
  FetchPaths();
  vk::VulkanRenderer table, walks, coarse;
  std::array<vk::VulkanRenderer*, 3> all() { return {&table, &walks, &coarse}; }
};
// Same size and the same bits in every channel of every pixel.
bool identical(const Image& a, const Image& b);

}  // namespace bt::test
