// SPDX-License-Identifier: Apache-2.0
// Huge and sparse inputs: the builder makes the trees of a sparse file's holes without reading
// them, byte for byte as it would from the data; and a forest with the paper's DNS dimensions
// (10240 x 7680 x 1536, 120 GB of uint8 as a raw file, here a sparse file holding one feature at
// the far corner) opens, renders and samples as the dense volume does, with no precision
// cracks at tree borders far from the origin.
#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>
#include <random>

#include "builder.h"
#include "file_io.h"
#include "image_compare.h"
#include "forest_sampler.h"
#include "reference_renderer.h"
#include "render_math.h"
#include "test_util.h"
#include "tolerance.h"
#include "vulkan_renderer.h"

using namespace bt;

namespace {

// A sparse raw file of the given dims (uint8) with the box [lo, hi) set to `value(x, y, z)`.
template <class F>
RawDesc sparse_raw(const std::string& path, Dims dims, Dims lo, Dims hi, F&& value, bool dense_copy = false) {
  const uint64_t bytes = uint64_t(dims[0]) * uint64_t(dims[1]) * uint64_t(dims[2]);
  { std::ofstream f(path, std::ios::binary); }
  std::filesystem::resize_file(path, bytes);
  std::fstream f(path, std::ios::binary | std::ios::in | std::ios::out);
  std::vector<char> row(size_t(hi[0] - lo[0]));
  for (int64_t z = lo[2]; z < hi[2]; ++z)
    for (int64_t y = lo[1]; y < hi[1]; ++y) {
      for (int64_t x = lo[0]; x < hi[0]; ++x) row[size_t(x - lo[0])] = char(value(x, y, z));
      f.seekp(std::streamoff((uint64_t(z) * uint64_t(dims[1]) + uint64_t(y)) * uint64_t(dims[0]) + uint64_t(lo[0])));
      f.write(row.data(), std::streamsize(row.size()));
    }
  f.close();
  if (dense_copy) {  // the same bytes with no holes
    const std::string data = path + ".dense";
    std::ifstream in(path, std::ios::binary);
    std::ofstream out(data, std::ios::binary);
    out << in.rdbuf();
  }
  RawDesc d;
  d.path = path;
  d.dims = dims;
  d.dtype = DType::UInt8;
  return d;
}

}  // namespace

TEST(SparseInput, HolesBuildTheSameForestWithoutBeingRead) {
  test::TempDir dir;
  RawDesc d = sparse_raw(
      dir / "v.raw", {512, 64, 64}, {300, 30, 40}, {320, 40, 48},
      [](int64_t x, int64_t y, int64_t z) { return uint8_t(1 + (x + 3 * y + 7 * z) % 250); }, true);
  auto o = test::quiet_options(4, 2);
  const BuildReport sparse = build_forest(d, dir / "sparse.btf", o);
  d.path = dir / "v.raw.dense";
  const BuildReport dense = build_forest(d, dir / "dense.btf", o);
  if (sparse.uniform_trees == 0) GTEST_SKIP() << "this file system reports no holes (SEEK_DATA)";
  EXPECT_EQ(dense.uniform_trees, 0u) << "a file without holes is read";
  EXPECT_GT(sparse.uniform_trees, 300u);
  for (const auto& e : std::filesystem::directory_iterator(dir / "dense.btf")) {
    const std::string name = e.path().filename().string();
    EXPECT_EQ(test::read_all(e.path().string()), test::read_all(dir / ("sparse.btf/" + name))) << name;
  }
}

TEST(LargeCoordinates, PaperDnsDimensionsOpenRenderAndSampleAsTheDenseVolume) {
#if defined(__SANITIZE_ADDRESS__)
  GTEST_SKIP() << "one row of 40 trees of 256^3 voxels is built for real: minutes under AddressSanitizer";
#endif
  test::TempDir dir;
  const Dims dims{10240, 7680, 1536};
  // A block straddling the tree border x = 9984 (39 x 256), at the volume's far y and z faces.
  const Dims lo{9964, 7670, 1530}, hi{10004, 7680, 1536};
  const auto value = [](int64_t x, int64_t y, int64_t z) { return uint8_t(120 + (x * 5 + y * 3 + z) % 100); };
  const RawDesc d = sparse_raw(dir / "dns.raw", dims, lo, hi, value);
  auto o = test::quiet_options(4);
  const BuildReport rep = build_forest(d, dir / "dns.btf", o);
  const Forest f = Forest::open(dir / "dns.btf");
  ASSERT_EQ(f.num_trees(), 40 * 30 * 6);
  EXPECT_EQ(f.meta().value_max, 219.0);

  // Samples against trilinear interpolation of the raw file's voxels, near the block (and across
  // its tree border) and anywhere in the volume: equal, lossless.
  const ref::ForestData fd = ref::ForestData::load(f);
  ref::Lod lod;
  const ref::ForestSampler sampler(fd, nullptr, lod, true);
  const File raw = File::open_read(d.path);
  const auto voxel = [&](int64_t x, int64_t y, int64_t z) {
    unsigned char b;
    raw.pread_exact(&b, 1, (uint64_t(z) * uint64_t(dims[1]) + uint64_t(y)) * uint64_t(dims[0]) + uint64_t(x));
    return float(b);
  };
  std::mt19937 rng(1);
  for (int i = 0; i < 600; ++i) {
    glm::vec3 p;
    if (i < 400) {
      std::uniform_real_distribution<float> ux(9960.0f, 10008.0f), uy(7666.0f, 7679.0f), uz(1526.0f, 1535.0f);
      p = {ux(rng), uy(rng), uz(rng)};
    } else {
      std::uniform_real_distribution<float> ux(0.0f, 10239.0f), uy(0.0f, 7679.0f), uz(0.0f, 1535.0f);
      p = {ux(rng), uy(rng), uz(rng)};
    }
    const rm::Corners k = rm::corners_of(p, dims);
    float c[8];
    for (int j = 0; j < 8; ++j) c[j] = voxel(k.x(j), k.y(j), k.z(j));
    ASSERT_EQ(sampler.sample(p), rm::trilinear(c, p - k.floor_p)) << "at " << p.x << "," << p.y << "," << p.z;
  }

  // A close orthographic view down z onto the block: the shader equals the reference on every
  // pixel, and every ray through the block's inside is opaque, also at the tree border.
  Scene s;
  s.camera.center = {9984.0f, 7675.0f, 1533.0f};
  s.camera.eye = s.camera.center + glm::vec3(0, 0, 40);
  s.camera.up = {0, 1, 0};
  s.camera.orthographic = true;
  s.camera.ortho_height = 60.0f;
  s.camera.width = s.camera.height = 64;
  s.tf.lo = 0, s.tf.hi = 255;
  s.tf.table = {{0, 0, 0, 0}, {0.2f, 0.5f, 1.0f, 0.9f}, {1, 0.8f, 0.3f, 1}};
  vk::VulkanRenderer r(test::vulkan_options());
  r.load_forest(f);
  const Image gpu = r.render(s), cpu = ref::render_forest(fd, s);
  const ImageDiff diff = compare_images(gpu, cpu, test::kShaderTolerance);
  EXPECT_EQ(diff.over_tolerance, 0u) << "max abs alpha " << diff.max_abs[3] << " at " << diff.worst_x << "," << diff.worst_y;
  int inside = 0;
  for (int py = 0; py < 64; ++py)
    for (int px = 0; px < 64; ++px) {
      const float x = 9984.0f + (float(px) + 0.5f - 32.0f) * (60.0f / 64.0f);
      const float y = 7675.0f - (float(py) + 0.5f - 32.0f) * (60.0f / 64.0f);
      if (x > float(lo[0]) + 1 && x < float(hi[0]) - 2 && y > float(lo[1]) + 1 && y < float(hi[1]) - 1) {
        ++inside;
        EXPECT_GT(gpu.at(px, py).a, 0.9f) << "pixel " << px << "," << py << " (x " << x << ") should see the block";
      }
    }
  EXPECT_GT(inside, 200);
  EXPECT_GT(rep.uniform_trees, 7000u) << "the holes must not be read";
  EXPECT_EQ(r.context().validation_messages(), 0);
}
