// SPDX-License-Identifier: Apache-2.0
#include "vulkan_renderer.h"
#include "parallel.h"

#include <algorithm>
#include <chrono>
#include <cfloat>
#include <cmath>
#include <cstdint>
#include <cstdlib>
#include <cstring>
#include <map>
#include <optional>

#include "compute_pipeline.h"
#include "vk_image.h"
#include "errors.h"
#include "gpu_layout.h"
#include "render_math.h"
#include "shaders/variants.h"
#include "brick_pool.h"
#include "tf_culling.h"
#include "interrupt.h"
#include "trace.h"
#include "vk_buffer.h"

namespace bt::vk {

namespace {
int log2i(int64_t v) {
  int l = 0;
  while ((int64_t(1) << l) < v) ++l;
  return l;
}

struct Spirv {
  const uint32_t* words;
  size_t bytes;
};

// The module built for a shader, render mode and fetch path (host/CMakeLists.txt).
Spirv spirv(bool forest, RenderMode mode, bool blocks, bool voxel_cells, bool table, bool coarse, bool probe, bool packed) {
  // clang-format off
#define BT_SPV(name) Spirv{name, sizeof(name)}
#define BT_SPV_MODE(m) \
  {BT_SPV(bt_spv_bricktree_m##m##_b0), BT_SPV(bt_spv_bricktree_m##m##_b1), BT_SPV(bt_spv_bricktree_m##m##_b2), \
   BT_SPV(bt_spv_bricktree_m##m##_b3), BT_SPV(bt_spv_bricktree_m##m##_b4)}
  // clang-format on
  static const Spirv bricktree[3][5] = {BT_SPV_MODE(0), BT_SPV_MODE(1), BT_SPV_MODE(2)};
#undef BT_SPV_MODE
  static const Spirv probes[3] = {BT_SPV(bt_spv_bricktree_m0_b0_probe), BT_SPV(bt_spv_bricktree_m0_b1_probe),
                                  BT_SPV(bt_spv_bricktree_m0_b2_probe)};
  static const Spirv dense[2][3] = {
      {BT_SPV(bt_spv_dense_m0_b0), BT_SPV(bt_spv_dense_m1_b0), BT_SPV(bt_spv_dense_m2_b0)},
      {BT_SPV(bt_spv_dense_m0_b0_packed), BT_SPV(bt_spv_dense_m1_b0_packed), BT_SPV(bt_spv_dense_m2_b0_packed)}};
#undef BT_SPV
  static_assert(int(RenderMode::Dvr) == BT_MODE_DVR && int(RenderMode::Mip) == BT_MODE_MIP &&
                int(RenderMode::Iso) == BT_MODE_ISO);
  const int m = int(mode);
  if (m < 0 || m > 2) throw Error("Vulkan renderer: no shader for render mode " + std::to_string(m));
  const int b = blocks ? (!voxel_cells ? 2 : table ? (coarse ? 4 : 3) : 1) : 0;
  if (probe && b >= 3) throw Error("Vulkan renderer: the probe has no table module");
  return forest ? (probe ? probes[b] : bricktree[m][b]) : dense[packed ? 1 : 0][m];
}

std::string cache_dir(const std::string& opt) {
  if (!opt.empty()) return opt == "-" ? "" : opt;
  if (const char* x = std::getenv("XDG_CACHE_HOME"); x && *x) return std::string(x) + "/bricktree";
  if (const char* h = std::getenv("HOME"); h && *h) return std::string(h) + "/.cache/bricktree";
  return "";
}
}  // namespace

struct VulkanRenderer::Impl {
  Context ctx;
  std::string cache;
  // One pipeline per shader and specialisation (LOD on/off, shading on/off), made on first use.
  std::map<std::pair<bool, uint32_t>, std::unique_ptr<ComputePipeline>> pipelines;
  bool is_forest = false, loaded = false;
  ForestMeta meta;
  VolumeFrame frame;
  std::vector<Buffer> voxels;  // the dense volume in segments
  // Dense macrocells: per macrocell the min and max of its 9^3 voxels, and the grid's size.
  std::vector<float> macro_range;
  Dims macro_grid{0, 0, 0};
  int dense_shift = 0;             // log2 of floats, or of z-slices when packed, per dense segment
  bool dense_packed = false;       // integer voxels as stored (dense.comp BT_VARIANT_PACKED)
  uint32_t dense_texel_words = 4;  // packed: words per texel of its views (1 where it fits one view of 4-byte texels)
  DType dense_type = DType::Float32;
  std::optional<Forest> forest;
  std::unique_ptr<BrickReader> reader;
  std::unique_ptr<BrickPool> pool;
  size_t segment_bytes_opt = 0, child_segment_bytes_opt = 0;
  bool staging = false;
  bool runs = true, specialise = true;
  uint64_t runs_generation = ~uint64_t(0);  // the pool generation runs_pay was found for
  bool runs_pay = true;
  bool blocks = true, block_table = true, block_quads = true, force_coarse = false, skip_table = true, lod_check = true;
  size_t table_floor = 0;
  bool read_table = false;   // the last frame's blocks came from the block table
  bool read_quads = false;   // ... four records to a texel
  bool read_coarse = false;  // ... from the coarse table
  bool read_skips = false;   // the last frame's skips from the skip blocks
  LodState lod_state = LodState::Off;
  bool had_runs = false;   // ... had the run code
  double pipeline_ms = 0;  // ... spent creating pipelines (a module's first use in this process)
  bool cull_everything = false;
  int pass_iterations = 0, run_steps = 0, search_guess = 0;  // RendererOptions::debug_*
  uint32_t texel_words = 0;
  const std::atomic<bool>* cancel = nullptr;
  bool probe = false;  // the next render() is a probe()
  // The render target, kept while frames keep their size: a new image per frame cost an
  // allocation and a layout-transition submit each (the viewer renders many frames).
  std::unique_ptr<StorageImage> target;
  uint32_t frame_number = 0;
  explicit Impl(const RendererOptions& o)
      : ctx(o.context),
        cache(cache_dir(o.pipeline_cache_dir)),
        segment_bytes_opt(o.pool_segment_bytes),
        child_segment_bytes_opt(o.child_segment_bytes),
        staging(o.staging),
        runs(o.runs),
        specialise(o.specialise),
        blocks(o.blocks),
        block_table(o.block_table),
        block_quads(o.block_quads),
        force_coarse(o.force_coarse_table),
        skip_table(o.skip_table),
        lod_check(o.lod_check),
        table_floor(o.table_floor),
        cull_everything(o.debug_cull_everything),
        pass_iterations(o.debug_pass_iterations),
        run_steps(o.debug_run_steps),
        search_guess(o.debug_search_guess),
        texel_words(o.debug_texel_words) {
    VkPhysicalDeviceMemoryProperties mp;
    vkGetPhysicalDeviceMemoryProperties(ctx.physical(), &mp);
    bool shared = false;
    const VkMemoryPropertyFlags both = VK_MEMORY_PROPERTY_DEVICE_LOCAL_BIT | VK_MEMORY_PROPERTY_HOST_VISIBLE_BIT;
    for (uint32_t i = 0; i < mp.memoryTypeCount; ++i) shared = shared || (mp.memoryTypes[i].propertyFlags & both) == both;
    staging = staging || !shared;
  }
  ComputePipeline& pipeline(bool forest, bool lod, bool shading, DType type, uint32_t nseg, bool mark, bool probe,
                            uint32_t nchild, RenderMode mode, bool block_records, bool runs, bool requests, uint32_t texel_words,
                            bool voxel_cells, bool table, bool quads, bool skip_table, bool coarse, Gradient gradient,
                            bool level_code) {
    block_records = block_records && forest;
    table = table && block_records;
    quads = quads && table;
    coarse = coarse && table;
    const bool owned = forest && pool && !pool->owns_all();
    const uint32_t spec = (lod ? 1u : 0u) | (shading ? 2u : 0u) | (uint32_t(type) << 2) | (nseg << 4) | (mark ? 1u << 8 : 0u) |
                          (probe ? 1u << 9 : 0u) | (nchild << 10) | (runs ? 1u << 14 : 0u) | (uint32_t(mode) << 15) |
                          (block_records ? 1u << 17 : 0u) | (owned ? 1u << 18 : 0u) | (requests ? 1u << 19 : 0u) |
                          (texel_words == 2   ? 1u << 20
                           : texel_words == 1 ? 1u << 24
                                              : 0u) |
                          (voxel_cells ? 0u : 1u << 21) | (!forest && dense_packed ? 1u << 22 : 0u) | (table ? 1u << 23 : 0u) |
                          (skip_table ? 1u << 25 : 0u) | (quads ? 1u << 26 : 0u) | (coarse ? 1u << 27 : 0u) |
                          (uint32_t(gradient) << 28) | (level_code ? 1u << 30 : 0u);
    auto& p = pipelines[{forest, spec}];
    if (!p) {
      const auto t0 = std::chrono::steady_clock::now();
      const std::string name = std::string(forest ? "bricktree" : "dense") + "-" + std::to_string(spec);
      const std::vector<uint32_t> values = {lod ? 1u : 0u,
                                            shading ? 1u : 0u,
                                            uint32_t(type),
                                            nseg,
                                            mark ? 1u : 0u,
                                            probe ? 1u : 0u,
                                            nchild,
                                            runs ? 1u : 0u,
                                            owned ? 1u : 0u,
                                            requests ? 1u : 0u,
                                            texel_words,
                                            skip_table ? 1u : 0u,
                                            quads ? 1u : 0u,
                                            uint32_t(gradient),
                                            level_code ? 1u : 0u};
      const Spirv code = spirv(forest, mode, block_records, voxel_cells, table, coarse, probe, !forest && dense_packed);
      // The read-only tables as uniform texel buffers (compute_pipeline.h), in the shaders' formats.
      constexpr VkFormat none = VK_FORMAT_UNDEFINED, rgba_f = VK_FORMAT_R32G32B32A32_SFLOAT, u32 = VK_FORMAT_R32_UINT;
      if (forest) {
        std::vector<VkFormat> texel(BT_BINDING_COUNT, none);
        texel[BT_BINDING_TF] = rgba_f;
        texel[BT_BINDING_TREES] = VK_FORMAT_R32G32B32A32_UINT;
        texel[BT_BINDING_VALUES] = texel_words == 1   ? VK_FORMAT_R32_UINT
                                   : texel_words == 2 ? VK_FORMAT_R32G32_UINT
                                                      : VK_FORMAT_R32G32B32A32_UINT;
        texel[BT_BINDING_CHILDREN] = VK_FORMAT_R32G32B32A32_SINT;
        texel[BT_BINDING_CULL] = u32;
        texel[BT_BINDING_BLOCKS] = quads || coarse ? VK_FORMAT_R32G32B32A32_SINT : VK_FORMAT_R32_SINT;
        texel[BT_BINDING_SKIP_BLOCKS] = u32;
        texel[BT_BINDING_STEPS] = u32;
        p = std::make_unique<ComputePipeline>(ctx, code.words, code.bytes, BT_BINDING_COUNT, cache_file(name), values,
                                              std::vector<uint32_t>{1, 1, 1, 1, BT_POOL_SEGMENTS, BT_CHILD_SEGMENTS}, texel);
      } else {
        std::vector<VkFormat> texel(BT_DENSE_BINDING_COUNT, none);
        texel[BT_BINDING_TF] = rgba_f;
        texel[BT_BINDING_DENSE] = !dense_packed      ? VK_FORMAT_R32_SFLOAT
                                  : texel_words == 1 ? VK_FORMAT_R32_UINT
                                                     : VK_FORMAT_R32G32B32A32_UINT;
        texel[BT_BINDING_MACROCELLS] = u32;
        p = std::make_unique<ComputePipeline>(ctx, code.words, code.bytes, BT_DENSE_BINDING_COUNT, cache_file(name), values,
                                              std::vector<uint32_t>{1, 1, 1, BT_POOL_SEGMENTS, 1}, texel);
      }
      pipeline_ms += std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t0).count();
    }
    return *p;
  }
  std::string cache_file(const std::string& name) const {
    if (cache.empty()) return "";
    std::string dev = ctx.device_name();
    for (char& c : dev)
      if (!std::isalnum(static_cast<unsigned char>(c))) c = '_';
    return cache + "/" + name + "-" + dev + ".vkcache";
  }
};

VulkanRenderer::VulkanRenderer(const RendererOptions& o) : impl_(std::make_unique<Impl>(o)) {}
VulkanRenderer::~VulkanRenderer() = default;
Context& VulkanRenderer::context() { return impl_->ctx; }
void VulkanRenderer::set_cancel_flag(const std::atomic<bool>* flag) { impl_->cancel = flag; }

void VulkanRenderer::open_forest(const Forest& f, size_t budget_bytes) {
  Impl& m = *impl_;
  m.pool.reset();
  m.forest.emplace(f);
  m.meta = f.meta();
  m.frame = frame_of(m.meta);
  m.reader = std::make_unique<BrickReader>(*m.forest);
  m.pool = std::make_unique<BrickPool>(m.ctx, *m.forest, budget_bytes, m.segment_bytes_opt, m.staging, m.child_segment_bytes_opt,
                                       m.texel_words);
  m.pool->set_table_floor(m.table_floor);
  m.runs_generation = ~uint64_t(0);  // a new pool counts its generations from 0 again
  bt::trace("pool allocated");
  m.is_forest = true;
  m.loaded = true;
  for (int t = 0; t < f.num_trees(); ++t) set_resident(t, 0, true);
}

size_t VulkanRenderer::default_budget(const Forest& f) const { return BrickPool::default_budget(impl_->ctx, f); }

void VulkanRenderer::load_forest(const Forest& f) {
  open_forest(f, 0);
  Impl& m = *impl_;
  BrickPool& pool = *m.pool;
  const size_t vb = pool.value_brick_bytes();
  // Whole level blocks rather than one pread per brick; parents before children (ids are
  // breadth first), so every commit links at once.
  for (int t = 0; t < f.num_trees(); ++t) {
    const TreeData d = f.load_tree(t);
    std::vector<BrickPool::Link> parent(d.num_value_bricks());
    for (uint32_t b = 0; b < d.num_value_bricks(); ++b)
      if (d.index_brick_of[b] >= 0)
        for (uint32_t c = 0; c < pool.cells(); ++c)
          if (const int32_t ch = d.index_bricks[size_t(d.index_brick_of[b]) * pool.cells() + c]; ch > 0)
            parent[size_t(ch)] = BrickPool::Link{NodeKey{t, b}, int(c)};
    for (uint32_t b = 1; b < d.num_value_bricks(); ++b) {
      NodeData nd;
      nd.level = d.levels[b];
      nd.index_brick = d.index_brick_of[b];
      nd.range[0] = d.ranges[2 * b];
      nd.range[1] = d.ranges[2 * b + 1];
      if (nd.index_brick >= 0)
        nd.children.assign(d.index_bricks.begin() + ptrdiff_t(size_t(nd.index_brick) * pool.cells()),
                           d.index_bricks.begin() + ptrdiff_t(size_t(nd.index_brick + 1) * pool.cells()));
      int32_t vs, is;
      if (!pool.can_stage()) pool.flush_uploads();
      if (!pool.reserve(nd.index_brick >= 0, vs, is))
        throw Error("Vulkan renderer: " + f.dir() + " does not fit the device's brick pool (" +
                    std::to_string(pool.value_slots()) + " slots for " + std::to_string(m.meta.num_value_bricks) +
                    " bricks, at most " + std::to_string(BT_POOL_SEGMENTS) + " pool segments of " +
                    std::to_string((size_t(4) << pool.segment_shift()) >> 10) + " KiB); open it with a budget to stream it");
      std::memcpy(pool.value_ptr(vs), d.values.data() + size_t(b) * vb, vb);
      pool.commit(NodeKey{t, b}, nd, vs, is, &parent[b]);
    }
  }
}

namespace {
// Per macrocell of 8^3 cells the min and max of its 9^3 voxels (the apron included); row(z, y)
// points at row y of slice z, of voxels of type T.
template <class T, class Row>
void macrocell_ranges(const Dims& dims, const Dims& grid, std::vector<float>& out, Row row) {
  const int64_t mc = int64_t(1) << BT_MACROCELL_LOG;
  out.assign(size_t(grid[0] * grid[1] * grid[2]) * 2, 0.0f);
  bt::parallel_for(int64_t(0), grid[2], [&](int64_t kz) {
    for (int64_t ky = 0; ky < grid[1]; ++ky)
      for (int64_t kx = 0; kx < grid[0]; ++kx) {
        float lo = FLT_MAX, hi = -FLT_MAX;
        for (int64_t z = kz * mc; z <= std::min(kz * mc + mc, dims[2] - 1); ++z)
          for (int64_t y = ky * mc; y <= std::min(ky * mc + mc, dims[1] - 1); ++y) {
            const T* r = row(z, y);
            for (int64_t x = kx * mc; x <= std::min(kx * mc + mc, dims[0] - 1); ++x) {
              lo = std::min(lo, float(r[x]));
              hi = std::max(hi, float(r[x]));
            }
          }
        const size_t id = size_t((kz * grid[1] + ky) * grid[0] + kx);
        out[2 * id] = lo;
        out[2 * id + 1] = hi;
      }
  });
}
}  // namespace

void VulkanRenderer::load_dense(const Dims& dims, const std::vector<float>& voxels, const VolumeFrame& frame) {
  Impl& m = *impl_;
  m.loaded = false;
  m.meta = ForestMeta{};
  m.meta.dims = dims;
  m.frame = frame;
  m.frame.dims = dims;
  // Segments of 2^k floats, each one texel-buffer view of R32 texels (512 MiB on lavapipe), in
  // buffers never bound as storage buffers.
  const size_t device_seg = m.ctx.max_texel_view_bytes(4);
  const size_t limit = m.segment_bytes_opt ? m.segment_bytes_opt : device_seg;
  m.dense_shift = 0;
  while ((size_t(4) << (m.dense_shift + 1)) <= limit) ++m.dense_shift;
  const size_t seg = size_t(1) << m.dense_shift;
  const size_t nseg = std::max<size_t>(1, (voxels.size() + seg - 1) / seg);
  if (nseg > BT_POOL_SEGMENTS || voxels.size() > size_t(INT32_MAX))
    throw Error("Vulkan renderer: a dense volume of " + std::to_string(voxels.size() * 4 >> 20) + " MiB as float needs " +
                std::to_string(nseg) + " segments of " + std::to_string(seg * 4 >> 20) + " MiB; at most " +
                std::to_string(BT_POOL_SEGMENTS) + " (use a forest)");
  m.voxels.clear();
  for (size_t i = 0; i < nseg; ++i) {
    const size_t at = i * seg, n = std::min(seg, voxels.size() - at);
    m.voxels.emplace_back(m.ctx, n * sizeof(float), Buffer::Memory::Mapped, Buffer::Usage::Texel);
    m.voxels.back().upload(voxels.data() + at, n * sizeof(float));
  }
  // The macrocell ranges, computed once; which of them the TF makes transparent, per frame.
  const int64_t mc = int64_t(1) << BT_MACROCELL_LOG;
  for (int a = 0; a < 3; ++a) m.macro_grid[a] = (dims[a] + mc - 1) / mc;
  macrocell_ranges<float>(dims, m.macro_grid, m.macro_range,
                          [&](int64_t z, int64_t y) { return voxels.data() + size_t((z * dims[1] + y) * dims[0]); });
  m.dense_packed = false;
  m.dense_type = DType::Float32;
  m.is_forest = false;
  m.loaded = true;
}

void VulkanRenderer::load_dense(const VolumeReader& raw, const VolumeFrame& frame) {
  Impl& m = *impl_;
  const RawDesc& d = raw.desc();
  if (d.dtype != DType::UInt8 && d.dtype != DType::UInt16 && d.dtype != DType::Int16)
    throw Error(d.path + ": the dense renderer reads uint8, uint16 or int16 voxels as stored; " +
                std::string(dtype_name(d.dtype)) + " is converted to float first");
  m.loaded = false;
  m.meta = ForestMeta{};
  m.meta.dims = d.dims;
  m.frame = frame;
  m.frame.dims = d.dims;
  // Segments of 2^k whole z-slices, each one view of 16-byte texels (2 GiB on lavapipe).
  const size_t es = dtype_size(d.dtype);
  const size_t slice = size_t(d.dims[0] * d.dims[1]) * es;
  const size_t limit = m.segment_bytes_opt ? m.segment_bytes_opt : m.ctx.max_texel_view_bytes(16);
  if (slice > limit || slice / es > (size_t(1) << 31))
    throw Error(d.path + ": one z-slice of " + std::to_string(slice >> 20) + " MiB exceeds a dense segment of " +
                std::to_string(limit >> 20) + " MiB (use a forest)");
  m.dense_shift = 0;
  while ((slice << (m.dense_shift + 1)) <= limit && (int64_t(1) << m.dense_shift) < d.dims[2] &&
         (slice / es << (m.dense_shift + 1)) <= (size_t(1) << 31))
    ++m.dense_shift;
  const int64_t per = int64_t(1) << m.dense_shift;
  const size_t nseg = size_t((d.dims[2] + per - 1) / per);
  if (nseg > BT_POOL_SEGMENTS)
    throw Error(d.path + ": a dense volume of " + std::to_string((slice * size_t(d.dims[2])) >> 20) + " MiB needs " +
                std::to_string(nseg) + " segments of " + std::to_string((slice << m.dense_shift) >> 20) + " MiB; at most " +
                std::to_string(BT_POOL_SEGMENTS) + " (use a forest)");
  m.voxels.clear();
  for (size_t i = 0; i < nseg; ++i) {
    const size_t slices = size_t(std::min<int64_t>(per, d.dims[2] - int64_t(i) * per));
    m.voxels.emplace_back(m.ctx, (slices * slice + 15) / 16 * 16, Buffer::Memory::Mapped, Buffer::Usage::Texel);
  }
  // Read straight into the mapped segments: the volume is held once, as stored.
  auto at = [&](int64_t z) {
    return static_cast<std::byte*>(m.voxels[size_t(z >> m.dense_shift)].data()) + size_t(z & (per - 1)) * slice;
  };
  bt::parallel_for(int64_t(0), d.dims[2], [&](int64_t z) {
    throw_if_interrupted();
    raw.read_rows(z, 0, d.dims[1], at(z));
  });
  const int64_t mc = int64_t(1) << BT_MACROCELL_LOG;
  for (int a = 0; a < 3; ++a) m.macro_grid[a] = (d.dims[a] + mc - 1) / mc;
  auto ranges = [&](auto zero) {
    using T = decltype(zero);
    macrocell_ranges<T>(d.dims, m.macro_grid, m.macro_range,
                        [&](int64_t z, int64_t y) { return reinterpret_cast<const T*>(at(z) + size_t(y * d.dims[0]) * es); });
  };
  if (d.dtype == DType::UInt8) ranges(uint8_t(0));
  else if (d.dtype == DType::UInt16) ranges(uint16_t(0));
  else ranges(int16_t(0));
  m.dense_packed = true;
  // One word to a texel where the volume fits one view of them, as the brick pool's values
  // (BrickPool::texel_words): a fetch and no pick of the word out of four.
  m.dense_texel_words = nseg == 1 && !m.segment_bytes_opt && slice * size_t(d.dims[2]) <= m.ctx.max_texel_view_bytes(4) ? 1u : 4u;
  m.dense_type = d.dtype;
  m.is_forest = false;
  m.loaded = true;
}

std::array<float, 2> VulkanRenderer::dense_range() const {
  const Impl& m = *impl_;
  if (!m.loaded || m.is_forest) throw Error("Vulkan renderer: no dense volume loaded");
  std::array<float, 2> r{FLT_MAX, -FLT_MAX};
  for (size_t i = 0; i < m.macro_range.size(); i += 2)
    r = {std::min(r[0], m.macro_range[i]), std::max(r[1], m.macro_range[i + 1])};
  return r;
}

static_assert(rm::kIsoBisections == BT_ISO_BISECTIONS);

Image VulkanRenderer::render(const Scene& s) {
  Impl& m = *impl_;
  if (!m.loaded) throw Error("Vulkan renderer: nothing loaded");
  m.pipeline_ms = 0;
  const Camera& c = s.camera;
  const RenderParams& p = s.params;
  gpu::FrameParams fp{};
  // The same camera basis, in the same operations, as rm::camera_ray.
  const glm::vec3 fwd = glm::normalize(c.center - c.eye);
  const glm::vec3 right = glm::normalize(glm::cross(fwd, c.up));
  const glm::vec3 up = glm::cross(right, fwd);
  fp.eye = glm::vec4(c.eye, std::tan(0.5f * glm::radians(c.fov_y)));
  fp.forward = glm::vec4(fwd, float(c.width) / float(c.height));
  fp.right = glm::vec4(right, 0);
  fp.up = glm::vec4(up, 0);
  fp.spacing = glm::vec4(m.frame.spacing, 0);
  fp.origin = glm::vec4(m.frame.origin, 0);
  const Dims& d = m.meta.dims;
  fp.dims = glm::ivec4(int(d[0]), int(d[1]), int(d[2]), c.orthographic ? 1 : 0);
  const bool level_step = m.is_forest && p.level_step && p.mode != RenderMode::Iso;
  const bool adaptive = m.is_forest && p.adaptive > 0 && p.mode == RenderMode::Dvr;
  int flags = (p.shading.enabled ? BT_FLAG_SHADING : 0) | (p.culling ? BT_FLAG_CULLING : 0) |
              (p.neighbour_reuse ? BT_FLAG_REUSE : 0) | (level_step ? BT_FLAG_LEVEL_STEP : 0) | (adaptive ? BT_FLAG_ADAPTIVE : 0);
  fp.image = glm::ivec4(c.width, c.height, int(s.tf.table.size()), flags);
  fp.march = glm::vec4(p.step, p.termination, m.is_forest ? p.lod_pixels : 0.0f, c.ortho_height);
  fp.shading = glm::vec4(p.shading.ambient, p.shading.diffuse, p.shading.specular, p.shading.shininess);
  fp.shading2 = glm::vec4(p.shading.gradient_scale, s.tf.hi - s.tf.lo, s.tf.lo, s.tf.hi);
  fp.background = glm::vec4(p.background, p.iso_value);
  fp.crop_lo = glm::vec4(p.crop.lo, p.crop.enabled ? 1.0f : 0.0f);
  fp.crop_hi = glm::vec4(p.crop.hi, p.crop.invert ? 1.0f : 0.0f);
  if (m.is_forest) {
    const int nlog = log2i(m.meta.brick_size);
    fp.forest = glm::ivec4(int(m.meta.brick_size), nlog, int(m.meta.depth), m.pool->segment_shift());
    m.pool->set_frame(++m.frame_number);
    fp.stream.x = int(m.frame_number);
    fp.stream.z = m.pool->child_shift();
    fp.tree_grid =
        glm::ivec4(int(m.meta.tree_grid[0]), int(m.meta.tree_grid[1]), int(m.meta.tree_grid[2]), (int(m.meta.depth) - 1) * nlog);
  } else {
    fp.forest.w = m.dense_shift;  // floats (or z-slices, packed) per dense segment, log2
    fp.tree_grid = glm::ivec4(int(m.macro_grid[0]), int(m.macro_grid[1]), int(m.macro_grid[2]), BT_MACROCELL_LOG);
  }

  fp.stream.y = int(p.jitter_frame);
  const bool probe = m.probe && m.is_forest;
  const int out_w = probe ? int(d[0]) : c.width, out_h = probe ? int(d[1] * d[2]) : c.height;
  if (!m.target || m.target->width() != uint32_t(out_w) || m.target->height() != uint32_t(out_h)) {
    m.target.reset();
    m.target = std::make_unique<StorageImage>(m.ctx, uint32_t(out_w), uint32_t(out_h));
  }
  StorageImage& target = *m.target;
  Buffer frame(m.ctx, sizeof fp), tf(m.ctx, s.tf.table.size() * sizeof(glm::vec4)),
      image(m.ctx, size_t(out_w) * size_t(out_h) * sizeof(glm::vec4));
  frame.upload(&fp, sizeof fp);
  tf.upload(s.tf.table.data(), s.tf.table.size() * sizeof(glm::vec4));
  // N 2: central differences' taps span three blocks per axis (forward ones two, the analytic
  // gradient's none beyond the corners); isosurfaces take a gradient even unshaded.
  const bool block_records =
      m.is_forest && m.blocks &&
      (m.meta.brick_size >= 4 || p.shading.gradient != Gradient::Central || (!p.shading.enabled && p.mode != RenderMode::Iso));
  // A pool where no walk can meet a missing brick needs no request code: it is specialised away.
  // So is the run code where runs cannot pay for it: no LOD, nothing missing, and coarse cells
  // (collapsed, coarse leaves) that could take under a tenth of the samples. On lavapipe, which
  // runs the code of the march loop for every lane, taken or not, the run code costs 10-14% of a
  // frame of voxel-sized cells, and runs save most of a sample's cost where they apply (water,
  // 7% of its samples in runs by this estimate: 14% faster without; a sparse volume, 83%: 2.3x
  // slower without). Neither changes the image (runs are exact).
  // LOD decides per brick and view, so the pool decides it per frame (BrickPool::set_lod): where
  // no walk stops for LOD the frame is the one without LOD; where every stop is sure and the
  // block table applies, the table and skip blocks are written with the cut and the frame reads
  // them without LOD (with runs: the cut's cells are constants). Else the walks decide.
  // A pool with no brick of voxel-sized cells (the roots-only first frame, and the frames until
  // the finest level arrives): every block a sample's taps touch is one cell's value, read once
  // per block walk instead of once per tap (32 fetches a shaded sample). A module of its own
  // (BT_VARIANT_BLOCKS 2): as a specialisation constant its dead code cost every other frame's
  // pipeline 25-30 ms more to create.
  const bool voxel_cells = !m.is_forest || !block_records || !m.specialise || m.pool->has_voxel_cells();
  // The tables hold a record per N-block, so they serve a pool without voxel cells too, where
  // its finest cells are no wider than a block (measured at 1024x768: with cells of N the
  // table's frame took 0.6-0.7x the time of the coarse blocks' walks; with 4N about the same;
  // with 16N, the 4 GiB forest's roots, 1.8x as long). Such a frame reads the voxel cells'
  // module, so a stream creates no pipeline of its own for its first levels. A LOD cut is
  // written into the block table under the same rule.
  const bool table_cells =
      voxel_cells ||
      (m.is_forest && (m.meta.tree_size >> (log2i(m.meta.brick_size) * (m.pool->finest_level() + 1))) <= m.meta.brick_size);
  // Where the block table does not fit its share of the budget, the coarse table (a record per
  // N^2 block, the rest from the child table) holds the same records, the cut's among them.
  const bool flat = m.is_forest && m.pool->block_table_fits() && !m.force_coarse;
  const bool coarse = m.is_forest && !flat && m.pool->coarse_table_fits();
  bool lod = m.is_forest && p.lod_pixels > 0, cut = false;
  if (m.is_forest) {
    // Skips stay exact only from the skip blocks, which are written with the cut: the shader's
    // skip walk knows no cut (it would skip by the bounds of bricks below it, whose samples read
    // the cut's means), and MIP has no skip blocks.
    const bool cut_skips = !p.culling || (p.mode != RenderMode::Mip && m.skip_table && m.pool->skip_blocks_fit());
    const bool table_usable = block_records && m.block_table && !probe && !m.pool->marking() && table_cells && cut_skips &&
                              (flat || (coarse && m.pool->coarse_table_fits(true)));
    const BrickPool::LodCut lc = lod && m.lod_check && !probe ? m.pool->set_lod(&fp) : m.pool->set_lod(nullptr);
    if (lod && m.lod_check && !probe && (lc == BrickPool::LodCut::None || (lc == BrickPool::LodCut::Cut && table_usable))) {
      cut = lc == BrickPool::LodCut::Cut;
      lod = false;
    } else if (lc == BrickPool::LodCut::Cut) {
      m.pool->set_lod(nullptr);
    }
    if (p.lod_pixels > 0)
      bt::trace(!lod                              ? (cut ? "lod: cut written" : "lod: stops no walk")
                : lc == BrickPool::LodCut::Unsure ? "lod: walks decide (a brick too close to call)"
                                                  : "lod: walks decide");
  }
  m.lod_state = !(m.is_forest && p.lod_pixels > 0) ? LodState::Off
                : lod                              ? LodState::Walked
                : cut                              ? LodState::Cut
                                                   : LodState::NoStop;
  // No stand-in anywhere (nothing missing, no LOD cut nor LOD walks, no stand-in trees): every
  // first corner reads a voxel or a collapsed cell, so the level step takes every sample and
  // is the fixed step (SEMANTICS.md). Without the adaptive step its code goes from the module
  // (BT_SPEC_LEVEL_STEP): lavapipe ran it for every sample, taken or not.
  const bool stand_ins = m.is_forest && (lod || cut || m.pool->can_miss() || m.forest->stand_ins() > 0);
  const bool level_code = m.is_forest && (adaptive || (level_step && stand_ins));
  bool runs = m.runs;
  if (runs && m.specialise && m.is_forest && !lod && !m.pool->can_miss()) {
    if (m.pool->generation() != m.runs_generation) {
      m.runs_generation = m.pool->generation();
      m.runs_pay = m.pool->has_coarse_cells() && m.pool->run_fraction() > 0.1;
    }
    runs = m.runs_pay || cut;
  }
  const bool requests = m.is_forest && (!m.specialise || m.pool->can_miss());
  // Without LOD, which decides per view, where every walk ends is known before the frame in any
  // pool state: the blocks' records come from the block table (no walks in the march loop), a
  // run's cell from the log2 of its size kept per block, and what a walk would ask for from the
  // child entry kept per block that its walks find missing. Not while the pool stamps the bricks
  // walks end in (it is full and evicting): the table has no stamps. The shader's result and
  // its requests are the same.
  const bool table =
      m.is_forest && m.block_table && block_records && table_cells && !lod && !probe && !m.pool->marking() && (flat || coarse);
  if (table) coarse ? m.pool->update_coarse_table() : m.pool->update_block_table();
  m.read_table = table;
  m.read_coarse = table && coarse;
  m.had_runs = runs;
  const bool quads = table && !coarse && m.block_quads && m.pool->block_quads_fit();
  m.read_quads = quads;
  // Skips from the skip blocks wherever no LOD decides the walks (any pool state): a frame that
  // reads the block table always has them in its module, culling or not (masked, they cost a
  // fetch where the walk cost its loop).
  const bool skip_walkless =
      m.is_forest && p.mode != RenderMode::Mip && !lod && !probe && m.skip_table && m.pool->skip_blocks_fit();
  const bool skip_table = skip_walkless && (table || p.culling);
  m.read_skips = skip_table && p.culling;
  // Lossless, complete and built (no stand-ins): every value a walk fetches is the voxel's own,
  // so a brick's apron range bounds the corners on its far faces too (skip_box).
  // Not with a LOD cut, whose cells are means.
  if (table && !cut && !m.pool->can_miss() && m.meta.threshold == 0 && m.forest->stand_ins() == 0)
    fp.image.w |= BT_FLAG_APRON_SKIP;
  ComputePipeline& pl =
      m.pipeline(m.is_forest, lod, p.shading.enabled, m.is_forest ? m.meta.dtype : m.dense_type,
                 uint32_t(m.is_forest ? m.pool->segments().size() : m.voxels.size()), m.is_forest && m.pool->marking(), probe,
                 m.is_forest ? uint32_t(m.pool->children().size()) : 1u, p.mode, block_records, runs, requests,
                 m.is_forest      ? m.pool->texel_words()
                 : m.dense_packed ? m.dense_texel_words
                                  : 4u,
                 voxel_cells || table, table, quads, skip_table, table && coarse,
                 p.shading.enabled || p.mode == RenderMode::Iso ? p.shading.gradient : Gradient::Central, level_code);
  if (m.is_forest && m.pool->marking()) m.pool->note_marked(m.frame_number);
  if (m.is_forest) {
    const std::string path = std::string("path:") +
                             (table ? (coarse  ? " coarse table"
                                       : quads ? " block quads"
                                               : " block table")
                                    : " walks") +
                             (runs ? " runs" : "") + (requests ? " requests" : "") +
                             (voxel_cells || table ? "" : " coarse blocks") + (lod ? " lod" : "") +
                             (level_code && level_step ? " level-step" : "") + (adaptive ? " adaptive" : "") +
                             (skip_table ? " skips" : "") + (m.pool->marking() ? " marking" : "");
    bt::trace(path.c_str());
  }
  // Block records N voxels wide, or without voxel cells as wide as the finest resident level's
  // cells: a roots-only frame's taps then change blocks once per root cell, not every N voxels
  // (each change a walk per block).
  if (m.is_forest) {
    const int nlog = log2i(m.meta.brick_size);
    fp.stream.w = voxel_cells || table ? nlog : log2i(m.meta.tree_size) - nlog * (m.pool->finest_level() + 1);
  }
  pl.bind(BT_BINDING_FRAME, frame);
  pl.bind(BT_BINDING_TF, tf);
  pl.bind_image(BT_BINDING_IMAGE, target.view());
  if (m.is_forest) {
    BrickPool& pool = *m.pool;
    pool.flush_uploads();
    pl.bind(BT_BINDING_TREES, pool.trees());
    for (uint32_t i = 0; i < BT_POOL_SEGMENTS; ++i)  // unused elements repeat segment 0: never read
      pl.bind(BT_BINDING_VALUES, pool.segments()[i < pool.segments().size() ? i : 0], i);
    for (uint32_t i = 0; i < BT_CHILD_SEGMENTS; ++i)  // as the value segments
      pl.bind(BT_BINDING_CHILDREN, pool.children()[i < pool.children().size() ? i : 0], i);
    if (p.culling) pool.update_culling(s.tf, p.mode, p.iso_value);
    if (skip_table && p.culling) pool.update_skip_blocks(m.forest->stand_ins() == 0);
    fp.blocks.x = int(pool.skip_shift());
    pl.bind(BT_BINDING_SKIP_BLOCKS, pool.skip_blocks());
    pl.bind(BT_BINDING_CULL, pool.cull());
    if (adaptive) pool.update_steps(s.tf, p.adaptive, p.step);
    pl.bind(BT_BINDING_STEPS, pool.steps());
    pl.bind(BT_BINDING_USED, pool.used());
    pool.clear_requests();
    pl.bind(BT_BINDING_REQUESTS, pool.requests_buffer());
    pl.bind(BT_BINDING_BLOCKS, m.read_coarse ? pool.coarse_table() : quads ? pool.block_quads() : pool.block_table());
  }
  std::optional<Buffer> macro_bits;
  if (!m.is_forest) {
    for (uint32_t i = 0; i < BT_POOL_SEGMENTS; ++i)  // unused elements repeat segment 0: never read
      pl.bind(BT_BINDING_DENSE, m.voxels[i < m.voxels.size() ? i : 0], i);
    // The host's culling test (core/tf_culling.h) per macrocell, as the pool does per brick.
    const size_t cells = m.macro_range.size() / 2;
    std::vector<uint32_t> bits;
    if (p.mode == RenderMode::Mip) {  // bounds the ray's maximum must reach (SkipTest::skip)
      bits.resize(cells);
      for (size_t i = 0; i < cells; ++i) {
        const float lo = m.macro_range[2 * i], hi = m.macro_range[2 * i + 1];
        const float bound = m.cull_everything ? -FLT_MAX : hi + SkipTest::widen(lo, hi);
        std::memcpy(&bits[i], &bound, 4);
      }
    } else {
      bits.assign((cells + 31) / 32, 0u);
      if (p.culling) {
        const TfCulling tf_test(s.tf);
        SkipTest test;
        test.mode = p.mode;
        test.tf = &tf_test;
        test.iso = p.iso_value;
        for (size_t i = 0; i < cells; ++i)
          if (m.cull_everything || test.skip(m.macro_range[2 * i], m.macro_range[2 * i + 1])) bits[i >> 5] |= 1u << (i & 31);
      }
    }
    macro_bits.emplace(m.ctx, std::max<size_t>(bits.size(), 1) * 4);
    macro_bits->upload(bits.data(), bits.size() * 4);
    pl.bind(BT_BINDING_MACROCELLS, *macro_bits);
  }
  const uint32_t gx = uint32_t((out_w + BT_LOCAL_SIZE - 1) / BT_LOCAL_SIZE),
                 gy = uint32_t((out_h + BT_LOCAL_SIZE - 1) / BT_LOCAL_SIZE);
  if (!m.is_forest) {
    bt::trace("frame: bound");
    pl.dispatch(gx, gy);
    bt::trace("frame: passes done");
  } else {
    // Passes that keep each SIMD group under lavapipe's 65535 loop iterations (march.glsl). A
    // group runs each loop as long as its longest lane, and every loop at least once. One
    // iteration of the march loop costs at most: itself and, for DVR, one of the loop around it
    // (entered again after each skip or run; the lanes of a group leave the sample loop together,
    // so they count its iterations alike), skip_box's walk, a skip's two searches
    // (or a transparent cell's, or an isosurface's cropped pair: three searches of two loops each; and under sort-last the
    // search to the end of another process's tree), the sample's walks - one per block the taps touch (8 at most,
    // for the corners and the gradient together, in two loops; in DVR one loop of walks and one
    // of the requests they found, 8 at most) or, without block records, one per tap (32) - each
    // of at most depth iterations, and a DVR run cut after run_steps steps.
    // Counted with a margin (one more per walk, 50000 of 65535). A pass is counted in
    // iterations, not steps: a run of many steps is one iteration (and its loop's), so coarse
    // frames of long rays need few passes (2048^3 roots only: 34 passes of 210 steps before).
    const double diag = std::sqrt(double(d[0]) * double(d[0]) + double(d[1]) * double(d[1]) + double(d[2]) * double(d[2]));
    const int max_steps = int(std::ceil(diag / double(p.step))) + 2;
    const int run_steps = m.run_steps > 0 ? m.run_steps : 64;
    const int walks = block_records ? 9 : 33;
    int per_iteration = 5 + 8 * (log2i(max_steps) + 1) + walks * (int(m.meta.depth) + 1) + (block_records ? 18 : 0) +
                        (p.mode == RenderMode::Dvr && runs ? run_steps + 1 : 0);
    // Reading the block table, an iteration has no walks but MIP's skip walk and no requests:
    // the march loop and the one around it, one skip's or run's search (two loops), under
    // sort-last the search to a tree's end (two more), each loop counted with a step of margin,
    // a DVR run cut after run_steps steps, and the requests of a sample's blocks (8 at most).
    if (table)
      per_iteration = 5 + (m.pool->owns_all() ? 2 : 4) * (log2i(max_steps) + 2) +
                      (p.mode == RenderMode::Mip ? int(m.meta.depth) + 1 : 0) +
                      (p.mode == RenderMode::Dvr && runs ? run_steps + 1 : 0) + (requests ? 9 : 0) +
                      (coarse && !skip_table ? int(m.meta.depth) + 2 : 0);  // the coarse table's skips walk
    if (probe) per_iteration = 0;
    // An isosurface hit costs, once per ray, its bisections' samples and a gradient.
    const int reserve = p.mode == RenderMode::Iso
                            ? (8 * (BT_ISO_BISECTIONS + 1) + 24) * (int(m.meta.depth) + 1) + 8 * (BT_ISO_BISECTIONS + 2)
                            : 0;
    const int iterations = m.pass_iterations > 0 && !probe ? m.pass_iterations
                           : per_iteration                 ? std::max(1, (50000 - reserve) / per_iteration)
                                                           : 0;
    const bool cpu = m.ctx.properties().deviceType == VK_PHYSICAL_DEVICE_TYPE_CPU || m.pass_iterations > 0;
    // Every iteration takes at least one step: a ray of max_steps needs no more passes than this.
    const int passes = (cpu && iterations && max_steps > iterations) ? (max_steps + iterations - 1) / iterations : 1;
    Buffer rays(m.ctx, size_t(out_w) * size_t(out_h) * sizeof(int32_t));
    pl.bind(BT_BINDING_RAYS, rays);
    bt::trace("frame: bound");
    for (int i = 0; i < passes; ++i) {
      if (i > 0 && m.cancel && m.cancel->load()) throw FrameCancelled();
      fp.passes = glm::ivec4(i == 0 ? 1 : 0, passes > 1 ? iterations : 0, run_steps, m.search_guess);
      frame.upload(&fp, sizeof fp);
      pl.dispatch(gx, gy);
      bt::trace("frame: pass");
      // The count of passes is for the longest ray that takes one step per iteration; most
      // rays finish long before (runs, early termination): stop once none is left.
      if (i + 1 < passes) {
        const int32_t* next = static_cast<const int32_t*>(rays.data());
        if (std::all_of(next, next + size_t(out_w) * size_t(out_h), [](int32_t k) { return k < 0; })) break;
      }
    }
    bt::trace("frame: passes done");
  }
  target.read_back(image);
  Image out(out_w, out_h);
  std::memcpy(out.rgba.data(), image.data(), out.rgba.size() * sizeof(float));
  return out;
}

void VulkanRenderer::set_owned_trees(const std::vector<bool>& owned) {
  Impl& m = *impl_;
  if (!m.is_forest) throw Error("Vulkan renderer: sort-last rendering needs a forest");
  m.pool->set_owned(owned);
}

void VulkanRenderer::set_resident(int tree, uint32_t brick, bool resident) {
  Impl& m = *impl_;
  if (!m.is_forest || tree < 0 || tree >= m.forest->num_trees()) throw Error("Vulkan renderer: no such tree");
  BrickPool& pool = *m.pool;
  const NodeKey k{tree, brick};
  if (!resident) {
    if (brick != 0) pool.evict(k);  // roots stay resident
    return;
  }
  if (pool.resident(k)) return;
  std::vector<std::byte> values(pool.value_brick_bytes());
  const NodeData d = m.reader->read(tree, brick, values.data());
  int32_t vs, is;
  if (!pool.can_stage()) pool.flush_uploads();
  if (!pool.reserve(!d.children.empty(), vs, is)) throw Error("Vulkan renderer: the brick pool is full");
  std::memcpy(pool.value_ptr(vs), values.data(), values.size());
  pool.commit(k, d, vs, is);
}

void VulkanRenderer::replace_tree(const TreeInfo& built) {
  Impl& m = *impl_;
  if (!m.is_forest || built.id < 0 || built.id >= m.forest->num_trees()) throw Error("Vulkan renderer: no such tree");
  if (m.forest->built(built.id)) throw Error("Vulkan renderer: tree " + std::to_string(built.id) + " is built already");
  m.forest->set_tree(built);
  std::vector<std::byte> values(m.pool->value_brick_bytes());
  const NodeData d = m.reader->read(built.id, 0, values.data());
  m.pool->replace_root(m.forest->tree(built.id), d, values.data());
}

void VulkanRenderer::adopt_forest(const Forest& f) {
  Impl& m = *impl_;
  if (!m.is_forest) throw Error("Vulkan renderer: no forest open");
  const ForestMeta &a = m.forest->meta(), &b = f.meta();
  if (a.dims != b.dims || a.dtype != b.dtype || a.brick_size != b.brick_size || a.depth != b.depth || a.tree_grid != b.tree_grid)
    throw Error(f.dir() + ": not the forest that is being built (its layout differs)");
  for (int t = 0; t < f.num_trees(); ++t)
    if (!m.forest->built(t)) replace_tree(f.tree(t));
  *m.forest = f;  // the reader keeps its open files: they were renamed, not replaced
  m.meta = f.meta();
}

int VulkanRenderer::stand_ins() const { return impl_->is_forest ? impl_->forest->stand_ins() : 0; }

void VulkanRenderer::write_brick(int tree, uint32_t brick, const std::byte* values) {
  Impl& m = *impl_;
  if (!m.is_forest || !m.pool->resident(NodeKey{tree, brick}))
    throw Error("Vulkan renderer: brick " + std::to_string(brick) + " has no pool slot");
  m.pool->write_values(m.pool->value_slot(NodeKey{tree, brick}), values);
}

bool VulkanRenderer::read_block_table() const { return impl_->read_table; }
bool VulkanRenderer::read_block_quads() const { return impl_->read_quads; }
bool VulkanRenderer::read_coarse_table() const { return impl_->read_coarse; }
bool VulkanRenderer::read_skip_blocks() const { return impl_->read_skips; }
LodState VulkanRenderer::lod_state() const { return impl_->lod_state; }
bool VulkanRenderer::had_runs() const { return impl_->had_runs; }
double VulkanRenderer::last_pipeline_ms() const { return impl_->pipeline_ms; }

std::vector<std::pair<int, uint32_t>> VulkanRenderer::requested() const {
  const Impl& m = *impl_;
  std::vector<std::pair<int, uint32_t>> out;
  if (!m.is_forest) return out;
  for (const auto& r : m.pool->requests()) out.emplace_back(r.key.tree, r.key.brick);
  return out;
}

std::vector<glm::vec3> VulkanRenderer::probe(const Scene& s) {
  Impl& m = *impl_;
  if (!m.is_forest) throw Error("Vulkan renderer: probe needs a forest");
  m.probe = true;
  Image img;
  try {
    img = render(s);
  } catch (...) {
    m.probe = false;
    throw;
  }
  m.probe = false;
  std::vector<glm::vec3> out(size_t(img.width) * size_t(img.height));
  for (size_t i = 0; i < out.size(); ++i) out[i] = {img.rgba[4 * i], img.rgba[4 * i + 1], img.rgba[4 * i + 2]};
  return out;
}

BrickPool& VulkanRenderer::pool() {
  if (!impl_->pool) throw Error("Vulkan renderer: no forest open");
  return *impl_->pool;
}
const BrickReader& VulkanRenderer::reader() const {
  if (!impl_->reader) throw Error("Vulkan renderer: no forest open");
  return *impl_->reader;
}

}  // namespace bt::vk
