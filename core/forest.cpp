// SPDX-License-Identifier: Apache-2.0
#include "forest.h"

#include <algorithm>
#include <cmath>

#include <cstring>
#include <filesystem>

#include "checksum.h"
#include "errors.h"
#include "file_io.h"
#include "metadata.h"

namespace bt {

std::string tree_file_stem(int id) {
  char b[32];
  std::snprintf(b, sizeof b, "tree_%06d", id);
  return b;
}

namespace {

bool same_entry(const format::LevelEntry& a, const format::LevelEntry& b) {
  return a.offset == b.offset && a.bytes == b.bytes && a.first_value_brick == b.first_value_brick &&
         a.num_value_bricks == b.num_value_bricks && a.first_index_brick == b.first_index_brick &&
         a.num_index_bricks == b.num_index_bricks && a.checksum == b.checksum;
}

// Checks one tree's JSON against the forest and its binary header; throws on the first problem.
void check_tree(const ForestMeta& m, int id, TreeInfo& t) {
  const std::string& mp = t.meta_path;
  if (t.id != id) fail(mp, "id " + std::to_string(t.id) + " does not match its file name");
  const Dims coord{id % m.tree_grid[0], (id / m.tree_grid[0]) % m.tree_grid[1], id / (m.tree_grid[0] * m.tree_grid[1])};
  for (int a = 0; a < 3; ++a) {
    if (t.coord[a] != coord[a]) fail(mp, "coord does not match the tree id");
    if (t.origin[a] != coord[a] * m.tree_size) fail(mp, "origin does not match coord * tree_size");
    int64_t ext = std::min<int64_t>(m.tree_size, m.dims[a] - t.origin[a]);
    if (t.extent[a] != ext) fail(mp, "extent does not match the forest dims");
  }
  if (t.levels.empty() || t.levels.size() > m.depth) fail(mp, "level count out of range");
  if (!(std::isfinite(t.value_min) && std::isfinite(t.value_max) && t.value_min <= t.value_max))
    fail(mp, "value_range must be two finite numbers, the first not above the second");

  File f = File::open_read(t.bin_path);
  const std::string& bp = t.bin_path;
  const uint64_t size = f.size();
  if (size != t.file_bytes)
    fail(bp, (size < t.file_bytes ? "truncated: " : "wrong size: ") + std::to_string(size) + " bytes, metadata says " +
                 std::to_string(t.file_bytes));
  if (size < sizeof(format::TreeFileHeader)) fail(bp, "too short for a tree header");
  format::TreeFileHeader h{};
  f.pread_exact(&h, sizeof h, 0);
  if (std::memcmp(h.magic, format::kTreeMagic, sizeof h.magic) != 0) fail(bp, "not a Bricktree tree file (bad magic)");
  if (h.version != format::kVersion) fail(bp, "unsupported tree file version " + std::to_string(h.version));
  if (h.dtype != uint32_t(m.dtype) || h.brick_size != m.brick_size || h.depth != m.depth)
    fail(bp, "type, brick size or depth does not match forest.json");
  if (h.num_levels != t.levels.size()) fail(bp, "level count does not match " + mp);
  if (h.header_bytes != sizeof h + h.num_levels * sizeof(format::LevelEntry)) fail(bp, "bad header size");
  if (h.file_bytes != size) fail(bp, "header file size does not match the file");
  std::vector<format::LevelEntry> table(h.num_levels);
  f.pread_exact(table.data(), table.size() * sizeof(format::LevelEntry), sizeof h);
  if (tree_header_checksum(h, table.data(), table.size()) != h.table_checksum)
    fail(bp, "header checksum mismatch (corrupt header)");

  uint64_t offset = h.header_bytes, vb = 0, ib = 0;
  for (size_t l = 0; l < table.size(); ++l) {
    const auto& e = table[l];
    if (!same_entry(e, t.levels[l])) fail(bp, "level " + std::to_string(l) + " entry does not match " + mp);
    if (e.offset != offset || e.first_value_brick != vb || e.first_index_brick != ib)
      fail(bp, "level " + std::to_string(l) + " block is not contiguous");
    auto lay = format::level_layout(e.num_value_bricks, e.num_index_bricks, m.brick_size, dtype_size(m.dtype));
    if (lay.total != e.bytes) fail(bp, "level " + std::to_string(l) + " block size does not match its brick counts");
    offset += e.bytes;
    vb += e.num_value_bricks;
    ib += e.num_index_bricks;
  }
  if (offset != size) fail(bp, "level blocks do not end at the end of the file");
  if (vb != h.num_value_bricks || ib != h.num_index_bricks || vb != t.num_value_bricks || ib != t.num_index_bricks)
    fail(bp, "brick counts do not add up");
  if (table[0].num_value_bricks != 1) fail(bp, "level 0 must hold exactly the root brick");
}

}  // namespace

void check_spacing_origin(const std::array<double, 3>& spacing, const std::array<double, 3>& origin, const std::string& where) {
  for (int a = 0; a < 3; ++a) {
    const double v = spacing[size_t(a)];
    if (!(std::isfinite(v) && v >= 1e-20 && v <= 1e20))
      fail(where, "spacing " + std::to_string(v) + " must be a finite number in [1e-20, 1e20]");
    if (!std::isfinite(origin[size_t(a)])) fail(where, "origin must be finite");
  }
  const double lo = std::min({spacing[0], spacing[1], spacing[2]}), hi = std::max({spacing[0], spacing[1], spacing[2]});
  if (hi > 1e6 * lo) fail(where, "spacing: one axis is more than 10^6 times another");
}

bool is_forest_folder(const std::string& path) {
  namespace fs = std::filesystem;
  std::error_code ec;
  if (!fs::is_directory(path, ec)) return false;
  if (fs::exists(fs::path(path) / "forest.json", ec)) return true;
  for (const auto& e : fs::directory_iterator(path, ec)) {
    std::string ext = e.path().extension().string();
    for (char& c : ext) c = char(std::tolower(static_cast<unsigned char>(c)));
    if (ext == ".tif" || ext == ".tiff") return false;
  }
  return true;
}

Forest Forest::open(const std::string& dir) {
  Forest f;
  f.dir_ = dir;
  const std::string fp = dir + "/" + kForestFile;
  f.meta_ = forest_meta_from_json(read_text_file(fp), fp);
  const int nt = f.meta_.num_trees();
  f.trees_.resize(size_t(nt));
  uint64_t vb = 0, ib = 0, bytes = 0;
  for (int id = 0; id < nt; ++id) {
    const std::string mp = dir + "/" + tree_file_stem(id) + ".json";
    TreeInfo t = tree_info_from_json(read_text_file(mp), mp);
    t.meta_path = mp;
    if (t.bin_path.find('/') != std::string::npos) fail(mp, "data file must be a plain file name");
    t.bin_path = dir + "/" + t.bin_path;
    check_tree(f.meta_, id, t);
    // Not in check_tree: a live build's trees arrive before the forest's range is known.
    if (t.value_min < f.meta_.value_min || t.value_max > f.meta_.value_max) fail(mp, "value_range lies outside the forest's");
    vb += t.num_value_bricks;
    ib += t.num_index_bricks;
    bytes += t.file_bytes;
    f.trees_[size_t(id)] = std::move(t);
  }
  if (vb != f.meta_.num_value_bricks || ib != f.meta_.num_index_bricks || bytes != f.meta_.tree_bytes)
    fail(fp, "brick counts or bytes do not match the sum over its trees");
  return f;
}

Forest Forest::live(const ForestMeta& layout, const std::string& dir, std::vector<StandIn> roots) {
  Forest f;
  f.dir_ = dir;
  f.meta_ = layout;
  const int nt = layout.num_trees();
  if (roots.size() != size_t(nt))
    fail(dir, "live forest: " + std::to_string(roots.size()) + " stand-ins for " + std::to_string(nt) + " trees");
  const uint64_t cells = uint64_t(layout.brick_size) * layout.brick_size * layout.brick_size;
  const size_t vbytes = size_t(cells) * dtype_size(layout.dtype);
  // Full trees' counts: what the pool is sized by until the real ones are known.
  uint64_t full_v = 0, full_i = 0, level = 1;
  for (uint32_t l = 0; l < layout.depth; ++l, level *= cells) {
    full_v += level;
    if (l + 1 < layout.depth) full_i += level;
  }
  f.meta_.num_value_bricks = full_v * uint64_t(nt);
  f.meta_.num_index_bricks = full_i * uint64_t(nt);
  f.trees_.resize(size_t(nt));
  f.stand_ins_ = nt;
  for (int id = 0; id < nt; ++id) {
    if (roots[size_t(id)].values.size() != vbytes)
      fail(dir, "live forest: stand-in " + std::to_string(id) + " has the wrong size");
    TreeInfo& t = f.trees_[size_t(id)];
    t.id = id;
    t.coord = {id % layout.tree_grid[0], (id / layout.tree_grid[0]) % layout.tree_grid[1],
               id / (layout.tree_grid[0] * layout.tree_grid[1])};
    for (int a = 0; a < 3; ++a) {
      t.origin[a] = t.coord[a] * layout.tree_size;
      t.extent[a] = std::min<int64_t>(layout.tree_size, layout.dims[a] - t.origin[a]);
    }
    t.value_min = roots[size_t(id)].range[0];
    t.value_max = roots[size_t(id)].range[1];
    t.standin = std::make_shared<const StandIn>(std::move(roots[size_t(id)]));
  }
  return f;
}

void Forest::set_tree(const TreeInfo& info) {
  if (info.id < 0 || info.id >= num_trees())
    fail(info.meta_path, "tree id " + std::to_string(info.id) + " is not in this forest");
  TreeInfo t = info;
  t.standin.reset();
  check_tree(meta_, t.id, t);
  if (trees_[size_t(t.id)].standin) --stand_ins_;
  trees_[size_t(t.id)] = std::move(t);
}

int Forest::tree_of_voxel(int64_t x, int64_t y, int64_t z) const {
  const auto& m = meta_;
  const int64_t s = m.tree_size;
  return int(x / s + m.tree_grid[0] * (y / s + m.tree_grid[1] * (z / s)));
}

LevelBlock Forest::read_level(int tree_id, int level) const {
  const TreeInfo& t = tree(tree_id);
  if (level < 0 || size_t(level) >= t.levels.size())
    fail(t.bin_path, "level " + std::to_string(level) + " does not exist in this tree");
  LevelBlock b;
  b.level = level;
  b.entry = t.levels[size_t(level)];
  b.layout = format::level_layout(b.entry.num_value_bricks, b.entry.num_index_bricks, meta_.brick_size, dtype_size(meta_.dtype));
  b.bytes.resize(b.entry.bytes);
  File::open_read(t.bin_path).pread_exact(b.bytes.data(), b.bytes.size(), b.entry.offset);
  if (checksum64(b.bytes.data(), b.bytes.size()) != b.entry.checksum)
    throw Error("corrupt forest: " + t.bin_path + ": level " + std::to_string(level) + " block: checksum mismatch");
  return b;
}

namespace {
// The level whose id range holds brick `id`, for value (index=false) or index bricks.
size_t level_of(const TreeInfo& t, uint32_t id, bool index) {
  for (size_t l = 0; l < t.levels.size(); ++l) {
    const auto& e = t.levels[l];
    uint32_t first = index ? e.first_index_brick : e.first_value_brick;
    uint32_t n = index ? e.num_index_bricks : e.num_value_bricks;
    if (id >= first && id - first < n) return l;
  }
  fail(t.bin_path, std::string(index ? "index" : "value") + " brick " + std::to_string(id) + " does not exist");
}
}  // namespace

std::vector<std::byte> Forest::read_value_brick(int tree_id, uint32_t brick) const {
  const TreeInfo& t = tree(tree_id);
  const auto& e = t.levels[level_of(t, brick, false)];
  auto lay = format::level_layout(e.num_value_bricks, e.num_index_bricks, meta_.brick_size, dtype_size(meta_.dtype));
  std::vector<std::byte> out(lay.value_brick_bytes);
  File::open_read(t.bin_path)
      .pread_exact(out.data(), out.size(), e.offset + lay.values + uint64_t(brick - e.first_value_brick) * lay.value_brick_bytes);
  return out;
}

std::vector<int32_t> Forest::read_index_brick(int tree_id, uint32_t index_brick) const {
  const TreeInfo& t = tree(tree_id);
  const auto& e = t.levels[level_of(t, index_brick, true)];
  auto lay = format::level_layout(e.num_value_bricks, e.num_index_bricks, meta_.brick_size, dtype_size(meta_.dtype));
  std::vector<int32_t> out(lay.index_brick_bytes / sizeof(int32_t));
  File::open_read(t.bin_path)
      .pread_exact(out.data(), lay.index_brick_bytes,
                   e.offset + lay.index + uint64_t(index_brick - e.first_index_brick) * lay.index_brick_bytes);
  return out;
}

TreeData Forest::load_tree(int tree_id) const {
  const TreeInfo& t = tree(tree_id);
  TreeData d;
  d.n = meta_.brick_size;
  d.depth = meta_.depth;
  d.dtype = meta_.dtype;
  d.origin = t.origin;
  d.extent = t.extent;
  const size_t cells = size_t(d.n) * d.n * d.n;
  const size_t vsize = dtype_size(d.dtype);
  d.values.resize(t.num_value_bricks * cells * vsize);
  d.index_brick_of.resize(t.num_value_bricks);
  d.ranges.resize(t.num_value_bricks * 2);
  d.levels.resize(t.num_value_bricks);
  d.index_bricks.resize(t.num_index_bricks * cells);
  for (size_t l = 0; l < t.levels.size(); ++l) {
    LevelBlock b = read_level(tree_id, int(l));
    const auto& e = b.entry;
    std::memcpy(d.values.data() + size_t(e.first_value_brick) * cells * vsize, b.values(), e.num_value_bricks * cells * vsize);
    std::memcpy(d.index_brick_of.data() + e.first_value_brick, b.index_ids(), e.num_value_bricks * sizeof(int32_t));
    std::memcpy(d.ranges.data() + 2 * size_t(e.first_value_brick), b.ranges(), e.num_value_bricks * 2 * sizeof(float));
    std::memcpy(d.levels.data() + e.first_value_brick, b.levels(), e.num_value_bricks);
    if (e.num_index_bricks)
      std::memcpy(d.index_bricks.data() + size_t(e.first_index_brick) * cells, b.index(),
                  e.num_index_bricks * cells * sizeof(int32_t));
  }
  return d;
}

double TreeData::cell_value(uint32_t brick, uint32_t cell) const {
  const size_t i = size_t(brick) * n * n * n + cell;
  return dispatch_storable(dtype, [&](auto tag) -> double {
    using T = decltype(tag);
    T v;
    std::memcpy(&v, values.data() + i * sizeof(T), sizeof(T));
    return double(v);
  });
}

double TreeData::fetch(int64_t x, int64_t y, int64_t z, int max_level) const {
  int64_t cs = 1;
  for (uint32_t l = 1; l < depth; ++l) cs *= n;  // cell size at level 0
  uint32_t brick = 0;
  for (int level = 0;; ++level) {
    const uint32_t cell = uint32_t((x / cs) % n + n * ((y / cs) % n + n * ((z / cs) % n)));
    const int32_t ib = index_brick_of[brick];
    if (level == max_level || ib < 0) return cell_value(brick, cell);
    const int32_t child = index_bricks[size_t(ib) * n * n * n + cell];
    if (child < 0) return cell_value(brick, cell);
    brick = uint32_t(child);
    cs /= n;
  }
}

ForestSizes forest_sizes(const Forest& f) {
  const auto& m = f.meta();
  const uint64_t cells = uint64_t(m.brick_size) * m.brick_size * m.brick_size;
  const uint64_t vs = dtype_size(m.dtype);
  ForestSizes s;
  s.raw = uint64_t(m.dims[0]) * m.dims[1] * m.dims[2] * vs;
  s.tree = m.tree_bytes;
  for (int t = 0; t < f.num_trees(); ++t) {
    const auto& lv = f.tree(t).levels;
    for (size_t l = 0; l < lv.size(); ++l) {
      const uint64_t v = lv[l].num_value_bricks * cells * vs;
      (l + 1 == m.depth ? s.leaf_values : s.inner_values) += v;
      s.index += lv[l].num_index_bricks * cells * 4;
    }
  }
  return s;
}

}  // namespace bt
