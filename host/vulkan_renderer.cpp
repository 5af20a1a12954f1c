#include "vulkan_renderer.h"

#include <cfloat>
#include <cmath>
#include <cstdint>
#include <cstdlib>
#include <cstring>
#include <map>
#include <optional>

#include "compute_pipeline.h"
#include "errors.h"
#include "gpu_layout.h"
#include "shaders/bricktree.spv.h"
#include "shaders/dense.spv.h"
#include "tf_culling.h"
#include "vk_buffer.h"

namespace bt::vk {

namespace {
int log2i(int64_t v) {
  int l = 0;
  while ((int64_t(1) << l) < v) ++l;
  return l;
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
  Buffer trees, index_of, index, cull, voxels, pages, requests;
  std::vector<float> ranges;            // per global brick id: apron min, max
  std::optional<TransferFunction> cull_tf;  // the TF the cull bits were made for
  std::vector<Buffer> segments;  // the pool
  int segment_shift = 0;         // log2 of 32-bit words per segment
  size_t segment_bytes_opt = 0;
  std::vector<uint32_t> tree_base;  // first global brick id of each tree
  explicit Impl(const RendererOptions& o)
      : ctx(o.context), cache(cache_dir(o.pipeline_cache_dir)), segment_bytes_opt(o.pool_segment_bytes) {}
  ComputePipeline& pipeline(bool forest, bool lod, bool shading, DType type, uint32_t nseg) {
    const uint32_t spec = (lod ? 1u : 0u) | (shading ? 2u : 0u) | (uint32_t(type) << 2) | (nseg << 4);
    auto& p = pipelines[{forest, spec}];
    if (!p) {
      const std::string name = std::string(forest ? "bricktree" : "dense") + "-" + std::to_string(spec);
      const std::vector<uint32_t> values = {lod ? 1u : 0u, shading ? 1u : 0u, uint32_t(type), nseg};
      if (forest) p = std::make_unique<ComputePipeline>(ctx, bt_spv_bricktree, sizeof(bt_spv_bricktree), 10, cache_file(name), values,
                                             std::vector<uint32_t>{1, 1, 1, 1, BT_POOL_SEGMENTS});
      else p = std::make_unique<ComputePipeline>(ctx, bt_spv_dense, sizeof(bt_spv_dense), 4, cache_file(name), values);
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

void VulkanRenderer::load_forest(const Forest& f) {
  Impl& m = *impl_;
  m.meta = f.meta();
  m.frame = frame_of(m.meta);
  const uint32_t cells = m.meta.brick_size * m.meta.brick_size * m.meta.brick_size;
  std::vector<gpu::TreeRecord> recs;
  std::vector<std::byte> vals;  // the trees' value arrays in their stored type, concatenated
  std::vector<int32_t> idx_of, idx;
  std::vector<float> rng;
  vals.reserve(m.meta.num_value_bricks * cells * dtype_size(m.meta.dtype));
  for (int t = 0; t < f.num_trees(); ++t) {
    const TreeData d = f.load_tree(t);
    recs.push_back({glm::uvec4(uint32_t(idx_of.size()), uint32_t(idx.size() / cells), uint32_t(d.num_value_bricks()), 0)});
    vals.insert(vals.end(), d.values.begin(), d.values.end());
    // Ids become global: the shader then needs no per-tree base on its hot path.
    const int32_t vbase = int32_t(recs.back().base.x), ibase = int32_t(recs.back().base.y);
    for (int32_t ib : d.index_brick_of) idx_of.push_back(ib < 0 ? ib : ib + ibase);
    for (int32_t ch : d.index_bricks) idx.push_back(ch < 0 ? ch : ch + vbase);
    rng.insert(rng.end(), d.ranges.begin(), d.ranges.end());
  }
  auto make = [&](Buffer& b, const void* p, size_t n) {
    b = Buffer(m.ctx, n);
    b.upload(p, n);
  };
  make(m.trees, recs.data(), recs.size() * sizeof(gpu::TreeRecord));
  // The pool in segments of 2^k 32-bit words, each within one binding's range.
  const size_t limit = m.segment_bytes_opt ? m.segment_bytes_opt : size_t(m.ctx.properties().limits.maxStorageBufferRange);
  m.segment_shift = 0;
  while ((size_t(4) << (m.segment_shift + 1)) <= limit) ++m.segment_shift;
  const size_t seg_bytes = size_t(4) << m.segment_shift;
  const size_t nseg = std::max<size_t>(1, (vals.size() + seg_bytes - 1) / seg_bytes);
  if (nseg > BT_POOL_SEGMENTS)
    throw Error("Vulkan renderer: the forest's " + std::to_string((vals.size() + 1023) >> 10) + " KiB of values need " +
                std::to_string(nseg) + " pool segments of " + std::to_string(seg_bytes >> 10) + " KiB; at most " +
                std::to_string(BT_POOL_SEGMENTS) + " are supported");
  m.segments.clear();
  for (size_t i = 0; i < nseg; ++i) {
    const size_t at = i * seg_bytes, n = std::min(seg_bytes, vals.size() - at);
    m.segments.emplace_back(m.ctx, n);
    m.segments.back().upload(vals.data() + at, n);
  }
  make(m.index_of, idx_of.data(), idx_of.size() * sizeof(int32_t));
  make(m.index, idx.data(), idx.size() * sizeof(int32_t));
  m.ranges = std::move(rng);
  m.cull = Buffer(m.ctx, (m.ranges.size() / 2 + 31) / 32 * sizeof(uint32_t));
  m.cull_tf.reset();
  // Every brick resident, each in the pool slot of its own id (the pool is the value array).
  std::vector<int32_t> pages(idx_of.size());
  for (size_t i = 0; i < pages.size(); ++i) pages[i] = int32_t(i);
  make(m.pages, pages.data(), pages.size() * sizeof(int32_t));
  m.requests = Buffer(m.ctx, (pages.size() + 31) / 32 * sizeof(uint32_t));
  std::memset(m.requests.data(), 0, m.requests.size());
  m.tree_base.clear();
  for (const auto& r : recs) m.tree_base.push_back(r.base.x);
  m.is_forest = true;
  m.loaded = true;
}

void VulkanRenderer::load_dense(const Dims& dims, const std::vector<float>& voxels, const VolumeFrame& frame) {
  Impl& m = *impl_;
  m.meta = ForestMeta{};
  m.meta.dims = dims;
  m.frame = frame;
  m.frame.dims = dims;
  m.voxels = Buffer(m.ctx, voxels.size() * sizeof(float));
  m.voxels.upload(voxels.data(), voxels.size() * sizeof(float));
  m.is_forest = false;
  m.loaded = true;
}

Image VulkanRenderer::render(const Scene& s) {
  Impl& m = *impl_;
  if (!m.loaded) throw Error("Vulkan renderer: nothing loaded");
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
  int flags = (p.shading.enabled ? BT_FLAG_SHADING : 0) | (p.culling && m.is_forest ? BT_FLAG_CULLING : 0) |
              (p.neighbour_reuse ? BT_FLAG_REUSE : 0);
  fp.image = glm::ivec4(c.width, c.height, int(s.tf.table.size()), flags);
  fp.march = glm::vec4(p.step, p.termination, m.is_forest ? p.lod_pixels : 0.0f, c.ortho_height);
  fp.shading = glm::vec4(p.shading.ambient, p.shading.diffuse, p.shading.specular, p.shading.shininess);
  fp.shading2 = glm::vec4(p.shading.gradient_scale, s.tf.hi - s.tf.lo, s.tf.lo, s.tf.hi);
  fp.background = glm::vec4(p.background, 0);
  if (m.is_forest) {
    const int nlog = log2i(m.meta.brick_size);
    fp.forest = glm::ivec4(int(m.meta.brick_size), nlog, int(m.meta.depth), m.segment_shift);
    fp.tree_grid = glm::ivec4(int(m.meta.tree_grid[0]), int(m.meta.tree_grid[1]), int(m.meta.tree_grid[2]),
                              (int(m.meta.depth) - 1) * nlog);
  }

  Buffer frame(m.ctx, sizeof fp), tf(m.ctx, s.tf.table.size() * sizeof(glm::vec4)),
      image(m.ctx, size_t(c.width) * size_t(c.height) * sizeof(glm::vec4));
  frame.upload(&fp, sizeof fp);
  tf.upload(s.tf.table.data(), s.tf.table.size() * sizeof(glm::vec4));
  ComputePipeline& pl = m.pipeline(m.is_forest, m.is_forest && p.lod_pixels > 0, p.shading.enabled,
                                   m.is_forest ? m.meta.dtype : DType::Float32,
                                   m.is_forest ? uint32_t(m.segments.size()) : 1u);
  pl.bind(BT_BINDING_FRAME, frame);
  pl.bind(BT_BINDING_TF, tf);
  pl.bind(BT_BINDING_IMAGE, image);
  if (m.is_forest) {
    pl.bind(BT_BINDING_TREES, m.trees);
    for (uint32_t i = 0; i < BT_POOL_SEGMENTS; ++i)  // unused elements repeat segment 0: never read
      pl.bind(BT_BINDING_VALUES, m.segments[i < m.segments.size() ? i : 0], i);
    pl.bind(BT_BINDING_INDEX_OF, m.index_of);
    pl.bind(BT_BINDING_INDEX, m.index);
    if (p.culling && !(m.cull_tf && m.cull_tf->table == s.tf.table && m.cull_tf->lo == s.tf.lo && m.cull_tf->hi == s.tf.hi)) {
      const TfCulling test(s.tf);
      uint32_t* bits = static_cast<uint32_t*>(m.cull.data());
      std::memset(bits, 0, m.cull.size());
      for (size_t id = 0; id < m.ranges.size() / 2; ++id)
        if (test.transparent(m.ranges[2 * id], m.ranges[2 * id + 1])) bits[id >> 5] |= 1u << (id & 31);
      m.cull_tf = s.tf;
    }
    pl.bind(BT_BINDING_CULL, m.cull);
    pl.bind(BT_BINDING_PAGES, m.pages);
    std::memset(m.requests.data(), 0, m.requests.size());
    pl.bind(BT_BINDING_REQUESTS, m.requests);
  } else {
    pl.bind(BT_BINDING_DENSE, m.voxels);
  }
  pl.dispatch(uint32_t((c.width + BT_LOCAL_SIZE - 1) / BT_LOCAL_SIZE), uint32_t((c.height + BT_LOCAL_SIZE - 1) / BT_LOCAL_SIZE));
  Image out(c.width, c.height);
  std::memcpy(out.rgba.data(), image.data(), out.rgba.size() * sizeof(float));
  return out;
}

void VulkanRenderer::set_resident(int tree, uint32_t brick, bool resident) {
  Impl& m = *impl_;
  if (!m.is_forest || tree < 0 || size_t(tree) >= m.tree_base.size()) throw Error("Vulkan renderer: no such tree");
  if (brick == 0) return;  // roots stay resident
  const uint32_t id = m.tree_base[size_t(tree)] + brick;
  int32_t* pages = static_cast<int32_t*>(m.pages.data());
  pages[id] = resident ? int32_t(id) : -1;
}

void VulkanRenderer::write_brick(int tree, uint32_t brick, const std::byte* values) {
  Impl& m = *impl_;
  if (!m.is_forest || tree < 0 || size_t(tree) >= m.tree_base.size()) throw Error("Vulkan renderer: no such tree");
  const int32_t slot = static_cast<const int32_t*>(m.pages.data())[m.tree_base[size_t(tree)] + brick];
  if (slot < 0) throw Error("Vulkan renderer: brick " + std::to_string(brick) + " has no pool slot");
  const size_t n = size_t(m.meta.brick_size) * m.meta.brick_size * m.meta.brick_size * dtype_size(m.meta.dtype);
  const size_t seg_bytes = size_t(4) << m.segment_shift;
  size_t at = size_t(slot) * n;  // bricks never straddle segments: a segment is 2^k words, a brick 2^j bytes
  m.segments.at(at / seg_bytes).upload(values, n, at % seg_bytes);
}

std::vector<std::pair<int, uint32_t>> VulkanRenderer::requested() const {
  const Impl& m = *impl_;
  std::vector<std::pair<int, uint32_t>> out;
  if (!m.is_forest) return out;
  const uint32_t* bits = static_cast<const uint32_t*>(m.requests.data());
  const size_t n = m.pages.size() / sizeof(int32_t);
  size_t tree = 0;
  for (uint32_t id = 0; id < n; ++id) {
    if (!(bits[id >> 5] & (1u << (id & 31)))) continue;
    while (tree + 1 < m.tree_base.size() && m.tree_base[tree + 1] <= id) ++tree;
    out.emplace_back(int(tree), id - m.tree_base[tree]);
  }
  return out;
}

}  // namespace bt::vk
