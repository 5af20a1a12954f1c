// SPDX-License-Identifier: Apache-2.0
#include <random>
#include "test_util.h"

#include <gtest/gtest.h>
#include <stdlib.h>

#include <cstring>
#include <filesystem>
#include <fstream>

namespace bt::test {

TempDir::TempDir() {
  std::string tmpl = (std::filesystem::temp_directory_path() / "bt-test-XXXXXX").string();
  if (!mkdtemp(tmpl.data())) throw std::runtime_error("mkdtemp failed");
  path_ = tmpl;
}

TempDir::~TempDir() {
  std::error_code ec;
  std::filesystem::remove_all(path_, ec);
}

double Volume::at(int64_t x, int64_t y, int64_t z) const {
  const size_t i = size_t((z * desc.dims[1] + y) * desc.dims[0] + x);
  if (desc.dtype == DType::Float64) {
    double v;
    std::memcpy(&v, bytes.data() + i * 8, 8);
    return v;
  }
  return dispatch_storable(desc.dtype, [&](auto tag) -> double {
    using T = decltype(tag);
    T v;
    std::memcpy(&v, bytes.data() + i * sizeof(T), sizeof(T));
    return double(v);
  });
}

std::vector<std::byte> read_all(const std::string& path) {
  std::ifstream f(path, std::ios::binary | std::ios::ate);
  if (!f) throw std::runtime_error("cannot read " + path);
  std::vector<std::byte> out(size_t(f.tellg()));
  f.seekg(0);
  f.read(reinterpret_cast<char*>(out.data()), std::streamsize(out.size()));
  return out;
}

void write_all(const std::string& path, const std::vector<std::byte>& bytes) {
  std::ofstream f(path, std::ios::binary | std::ios::trunc);
  f.write(reinterpret_cast<const char*>(bytes.data()), std::streamsize(bytes.size()));
}

Volume synth_volume(TempDir& dir, SynthKind k, const Dims& dims, DType t, uint64_t seed) {
  Volume v;
  v.bytes = synth_bytes(k, dims, t, seed);
  v.desc.path = dir / ("synth_" + std::to_string(int(k)) + "_" + std::string(dtype_name(t)) + ".raw");
  v.desc.dims = dims;
  v.desc.dtype = t;
  write_all(v.desc.path, v.bytes);
  return v;
}

Volume load_raw(const std::string& raw_path) {
  Volume v;
  v.desc.path = raw_path;
  read_sidecar(sidecar_path_for(raw_path), v.desc);
  v.bytes = read_all(raw_path);
  return v;
}

std::string shared_data(const std::string& name) {
  const std::string p = std::string(BT_SHARED_DATA_DIR) + "/" + name + "/" + name + ".raw";
  return std::filesystem::exists(p) ? p : "";
}

Scene test_scene(const ForestMeta& m, int width, int height) {
  Scene s;
  s.camera = default_camera(frame_of(m), width, height);
  s.tf.lo = float(m.value_min);
  s.tf.hi = float(m.value_max);
  s.tf.table = {{0, 0, 0, 0}, {0, 0, 0, 0}, {0.2f, 0.4f, 0.9f, 0.05f}, {1.0f, 0.8f, 0.2f, 0.2f}, {1, 0.2f, 0.1f, 0.6f}};
  return s;
}

BuildOptions quiet_options(uint32_t n, uint32_t depth, double threshold) {
  BuildOptions o;
  o.brick_size = n;
  o.depth = depth;
  o.threshold = threshold;
  o.fsync = false;
  return o;
}

void open_half_resident(vk::VulkanRenderer& r, const Forest& f, uint32_t seed) {
  r.open_forest(f, 0);
  std::mt19937 rng(seed);
  for (int t = 0; t < f.num_trees(); ++t)
    for (uint32_t b = 1; b < f.tree(t).num_value_bricks; ++b)
      if (rng() % 2) r.set_resident(t, b, true);
}

void set_random_residency(const ref::ForestData& fd, ref::Residency& res, vk::VulkanRenderer& r, int pattern, uint32_t seed) {
  std::mt19937 rng(seed);
  for (size_t t = 0; t < fd.trees.size(); ++t)
    for (uint32_t b = 1; b < fd.trees[t].num_value_bricks(); ++b) {
      const bool keep = pattern != 0 && rng() % uint32_t(pattern + 1) != 0;
      res.set_resident(int(t), b, keep);
      r.set_resident(int(t), b, keep);
    }
}

std::vector<std::pair<int, uint32_t>> reference_requests(const ref::ForestData& fd, const ref::Residency& res) {
  std::vector<std::pair<int, uint32_t>> out;
  for (size_t t = 0; t < fd.trees.size(); ++t)
    for (uint32_t b = 0; b < fd.trees[t].num_value_bricks(); ++b)
      if (res.requested(int(t), b)) out.emplace_back(int(t), b);
  return out;
}

}  // namespace bt::test

bool bt::test::identical(const Image& a, const Image& b) {
  return a.width == b.width && a.height == b.height &&
         std::memcmp(a.rgba.data(), b.rgba.data(), a.rgba.size() * sizeof(float)) == 0;
}

bt::vk::RendererOptions bt::test::vulkan_options() {
  vk::RendererOptions o;
  o.context.validation = true;
  o.pipeline_cache_dir.assign(1, '-');  // "-": no disk cache (GCC 12 warns, wrongly, on = "-" here)
  return o;
}

namespace {
bt::vk::RendererOptions walks_only() {
  bt::vk::RendererOptions o = bt::test::vulkan_options();
  o.block_table = false;
  return o;
}
bt::vk::RendererOptions coarse_forced() {
  bt::vk::RendererOptions o = bt::test::vulkan_options();
  o.force_coarse_table = true;
  return o;
}
}  // namespace

bt::test::FetchPaths::FetchPaths() : table(vulkan_options()), walks(walks_only()), coarse(coarse_forced()) {}

bt::Forest bt::test::synth_forest(TempDir& dir, SynthKind k, const Dims& dims, DType t, uint64_t seed, BuildOptions o) {
  const Volume v = synth_volume(dir, k, dims, t, seed);
  o.force = true;
  build_forest(v.desc, dir / "f.btf", o);
  return Forest::open(dir / "f.btf");
}
