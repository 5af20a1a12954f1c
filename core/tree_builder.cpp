// SPDX-License-Identifier: Apache-2.0
#include "tree_builder.h"
#include "parallel.h"

#include <algorithm>
#include <cmath>
#include <cstring>
#include <limits>

#include "checksum.h"
#include "format.h"

namespace bt {
namespace {

// Statistics of one cell: its own voxels (sum, count, min, max) and its region grown by one
// voxel (dmin, dmax), which becomes the value range of the child brick the cell may have.
struct CellStats {
  double sum = 0;
  uint32_t count = 0;
  float mn = std::numeric_limits<float>::infinity(), mx = -std::numeric_limits<float>::infinity();
  float dmn = std::numeric_limits<float>::infinity(), dmx = -std::numeric_limits<float>::infinity();
};

struct Coord {
  int32_t x, y, z;
};

int64_t ipow(int64_t b, uint32_t e) {
  int64_t r = 1;
  while (e--) r *= b;
  return r;
}

template <class T>
T mean_to_value(double m) {
  if constexpr (std::is_floating_point_v<T>) {
    return T(m);
  } else {
    double r = std::nearbyint(m);  // round half to even; the mean lies within [min, max]
    r = std::clamp(r, double(std::numeric_limits<T>::lowest()), double(std::numeric_limits<T>::max()));
    return T(r);
  }
}

template <class T>
T cell_value(const CellStats& s) {
  if (s.count == 0) return T(0);     // wholly outside the volume: never sampled
  if (s.mn == s.mx) return T(s.mn);  // uniform: the value itself, so lossless is bit-exact
  return mean_to_value<T>(s.sum / double(s.count));
}

// Level D-2: cells of N^3 voxels, computed from row segments so every voxel is read about once.
template <class T>
std::vector<CellStats> finest_inner_level(const VoxelView<T>& v, const TreeBuildParams& p) {
  const int64_t n = p.n;
  const int64_t c = p.tree_size / n;  // cells per axis
  const Dims& o = p.origin;
  const Dims& e = p.extent;
  std::vector<CellStats> cells(static_cast<size_t>(c * c * c));
  const int64_t cx_n = (e[0] + n - 1) / n, cy_n = (e[1] + n - 1) / n, cz_n = (e[2] + n - 1) / n;
  const int64_t ny = v.hi[1] - v.lo[1];

  struct Seg {
    double sum;
    float mn, mx, emn, emx;
  };
  bt::parallel_for(int64_t(0), cz_n, [&](int64_t k) {
    const int64_t zi0 = o[2] + k * n, zi1 = std::min(zi0 + n, o[2] + e[2]);
    const int64_t ze0 = std::max(zi0 - 1, v.lo[2]), ze1 = std::min(zi1 + 1, v.hi[2]);
    std::vector<Seg> seg(static_cast<size_t>((ze1 - ze0) * ny * cx_n));
    for (int64_t z = ze0; z < ze1; ++z)
      for (int64_t y = v.lo[1]; y < v.hi[1]; ++y) {
        const T* r = v.row(y, z);
        Seg* s = &seg[size_t(((z - ze0) * ny + (y - v.lo[1])) * cx_n)];
        for (int64_t i = 0; i < cx_n; ++i) {
          const int64_t x0 = o[0] + i * n, x1 = std::min(x0 + n, o[0] + e[0]);
          double sum = 0;
          float mn = float(r[x0]), mx = mn;
          for (int64_t x = x0; x < x1; ++x) {
            const float f = float(r[x]);
            sum += double(r[x]);
            mn = std::min(mn, f);
            mx = std::max(mx, f);
          }
          float emn = mn, emx = mx;
          if (x0 - 1 >= v.lo[0]) emn = std::min(emn, float(r[x0 - 1])), emx = std::max(emx, float(r[x0 - 1]));
          if (x1 < v.hi[0]) emn = std::min(emn, float(r[x1])), emx = std::max(emx, float(r[x1]));
          s[i] = {sum, mn, mx, emn, emx};
        }
      }
    for (int64_t j = 0; j < cy_n; ++j) {
      const int64_t yi0 = o[1] + j * n, yi1 = std::min(yi0 + n, o[1] + e[1]);
      const int64_t ye0 = std::max(yi0 - 1, v.lo[1]), ye1 = std::min(yi1 + 1, v.hi[1]);
      for (int64_t i = 0; i < cx_n; ++i) {
        const int64_t x0 = o[0] + i * n, x1 = std::min(x0 + n, o[0] + e[0]);
        CellStats cs;
        for (int64_t z = ze0; z < ze1; ++z)
          for (int64_t y = ye0; y < ye1; ++y) {
            const Seg& s = seg[size_t(((z - ze0) * ny + (y - v.lo[1])) * cx_n + i)];
            cs.dmn = std::min(cs.dmn, s.emn);
            cs.dmx = std::max(cs.dmx, s.emx);
            if (z >= zi0 && z < zi1 && y >= yi0 && y < yi1) {
              cs.sum += s.sum;
              cs.count += uint32_t(x1 - x0);
              cs.mn = std::min(cs.mn, s.mn);
              cs.mx = std::max(cs.mx, s.mx);
            }
          }
        cells[size_t((k * c + j) * c + i)] = cs;
      }
    }
  });
  return cells;
}

// Level l from level l+1: each cell is the union of its N^3 children.
std::vector<CellStats> coarsen(const std::vector<CellStats>& fine, int64_t c_fine, int64_t n) {
  const int64_t c = c_fine / n;
  std::vector<CellStats> out(static_cast<size_t>(c * c * c));
  bt::parallel_for(int64_t(0), c, [&](int64_t k) {
    for (int64_t j = 0; j < c; ++j)
      for (int64_t i = 0; i < c; ++i) {
        CellStats cs;
        for (int64_t dz = 0; dz < n; ++dz)
          for (int64_t dy = 0; dy < n; ++dy)
            for (int64_t dx = 0; dx < n; ++dx) {
              const CellStats& f = fine[size_t(((k * n + dz) * c_fine + j * n + dy) * c_fine + i * n + dx)];
              if (f.count == 0) continue;
              cs.sum += f.sum;
              cs.count += f.count;
              cs.mn = std::min(cs.mn, f.mn);
              cs.mx = std::max(cs.mx, f.mx);
              cs.dmn = std::min(cs.dmn, f.dmn);
              cs.dmx = std::max(cs.dmx, f.dmx);
            }
        out[size_t((k * c + j) * c + i)] = cs;
      }
  });
  return out;
}

// A tree of depth 1: its root's cells are voxels; the root range is over the whole grown box.
template <class T>
CellStats whole_box_stats(const VoxelView<T>& v, const TreeBuildParams& p) {
  CellStats cs;
  for (int64_t z = v.lo[2]; z < v.hi[2]; ++z)
    for (int64_t y = v.lo[1]; y < v.hi[1]; ++y) {
      const T* r = v.row(y, z);
      const bool own_row = z >= p.origin[2] && z < p.origin[2] + p.extent[2] && y >= p.origin[1] && y < p.origin[1] + p.extent[1];
      for (int64_t x = v.lo[0]; x < v.hi[0]; ++x) {
        const float f = float(r[x]);
        cs.dmn = std::min(cs.dmn, f);
        cs.dmx = std::max(cs.dmx, f);
        if (own_row && x >= p.origin[0] && x < p.origin[0] + p.extent[0]) {
          cs.mn = std::min(cs.mn, f);
          cs.mx = std::max(cs.mx, f);
          cs.count++;
        }
      }
    }
  return cs;
}

struct LevelBricks {
  std::vector<Coord> coords;  // brick coord = the parent's cell coord (level-l cell units / N)
  std::vector<float> ranges;  // 2 per brick
  std::vector<int32_t> index_ids;
  std::vector<int32_t> index;  // N^3 per index brick
};

}  // namespace

uint64_t tree_working_set_bytes(uint32_t n, uint32_t depth, size_t value_bytes) {
  const double cells = double(n) * n * n;
  const double geo = cells / (cells - 1);  // sum over levels of a geometric series
  const double s3 = std::pow(double(n), 3.0 * depth);
  const double inner = s3 / cells;  // cells of level D-2 = bricks of level D-1
  const double stats = inner * sizeof(CellStats) * geo;
  const double bfs = inner * (sizeof(Coord) + 2 * sizeof(float) + 2 * sizeof(int32_t)) * geo;
  const double out = (s3 * value_bytes + inner * sizeof(int32_t)) * geo;
  return uint64_t(stats + bfs + out) + (8u << 20);
}

namespace {
template <class T>
TreeBuildResult assemble(const VoxelView<T>& v, const TreeBuildParams& p, const std::vector<std::vector<CellStats>>& stats,
                         const CellStats& root);
}  // namespace

template <class T>
TreeBuildResult build_tree(const VoxelView<T>& v, const TreeBuildParams& p) {
  const int64_t n = p.n;
  const uint32_t depth = p.depth;
  // Statistics for levels 0..D-2 (level D-1 cells are the voxels themselves).
  std::vector<std::vector<CellStats>> stats(depth > 1 ? depth - 1 : 0);
  CellStats root;
  if (depth >= 2) {
    stats[depth - 2] = finest_inner_level(v, p);
    for (int l = int(depth) - 3; l >= 0; --l) stats[size_t(l)] = coarsen(stats[size_t(l) + 1], ipow(n, uint32_t(l) + 2), n);
    for (const CellStats& c : stats[0]) {
      if (c.count == 0) continue;
      root.mn = std::min(root.mn, c.mn), root.mx = std::max(root.mx, c.mx);
      root.dmn = std::min(root.dmn, c.dmn), root.dmx = std::max(root.dmx, c.dmx);
    }
  } else {
    root = whole_box_stats(v, p);
  }
  return assemble(v, p, stats, root);
}

template <class T>
TreeBuildResult build_uniform_tree(const TreeBuildParams& p, T value) {
  const int64_t n = p.n;
  const float f = float(value);
  CellStats root;
  root.mn = root.mx = root.dmn = root.dmx = f;
  root.count = 1;
  // Only the root's cells are ever read when nothing is collapsed-into: their counts say which
  // lie inside the volume (those outside hold 0, as build_tree writes them).
  std::vector<std::vector<CellStats>> stats(p.depth > 1 ? p.depth - 1 : 0);
  if (p.depth > 1) {
    const int64_t cs = p.tree_size / n;
    stats[0].resize(size_t(n * n * n));
    for (int64_t cz = 0; cz < n; ++cz)
      for (int64_t cy = 0; cy < n; ++cy)
        for (int64_t cx = 0; cx < n; ++cx) {
          CellStats& c = stats[0][size_t((cz * n + cy) * n + cx)];
          if (cx * cs < p.extent[0] && cy * cs < p.extent[1] && cz * cs < p.extent[2]) {
            c.count = 1;
            c.sum = double(value);
            c.mn = c.mx = c.dmn = c.dmx = f;
          }
        }
  }
  // A depth-1 tree copies its voxels: one row of the value serves every row.
  std::vector<T> row(size_t(p.tree_size + 2), value);
  VoxelView<T> v;
  v.lo = {p.origin[0], p.origin[1], p.origin[2]};
  v.hi = {p.origin[0] + p.extent[0], p.origin[1] + p.extent[1], p.origin[2] + p.extent[2]};
  v.data = row.data();
  v.sy = v.sz = 0;
  return assemble(v, p, stats, root);
}

namespace {

template <class T>
TreeBuildResult assemble(const VoxelView<T>& v, const TreeBuildParams& p, const std::vector<std::vector<CellStats>>& stats,
                         const CellStats& root) {
  const int64_t n = p.n;
  const uint32_t depth = p.depth;
  const size_t ncell = size_t(n * n * n);

  // Breadth-first structure: which cells keep a child brick, ids in order of discovery.
  std::vector<LevelBricks> lv(1);
  lv[0].coords.push_back({0, 0, 0});
  lv[0].ranges = {root.dmn, root.dmx};
  int32_t next_index = 0;
  for (uint32_t l = 0;; ++l) {
    LevelBricks& cur = lv[l];
    cur.index_ids.assign(cur.coords.size(), format::kNoBrick);
    if (l + 1 >= depth) break;
    LevelBricks next;
    const int64_t c = ipow(n, l + 1);
    const auto& st = stats[l];
    std::vector<int32_t> cells(ncell);
    for (size_t b = 0; b < cur.coords.size(); ++b) {
      bool any = false;
      const Coord bc = cur.coords[b];
      for (int64_t cz = 0; cz < n; ++cz)
        for (int64_t cy = 0; cy < n; ++cy)
          for (int64_t cx = 0; cx < n; ++cx) {
            const int64_t gx = bc.x * n + cx, gy = bc.y * n + cy, gz = bc.z * n + cz;
            const CellStats& s = st[size_t((gz * c + gy) * c + gx)];
            int32_t& child = cells[size_t((cz * n + cy) * n + cx)];
            child = format::kNoBrick;
            if (s.count > 0 && double(s.mx) - double(s.mn) > p.threshold) {
              child = int32_t(next.coords.size());
              next.coords.push_back({int32_t(gx), int32_t(gy), int32_t(gz)});
              next.ranges.push_back(s.dmn);
              next.ranges.push_back(s.dmx);
              any = true;
            }
          }
      if (any) {
        cur.index_ids[b] = next_index++;
        cur.index.insert(cur.index.end(), cells.begin(), cells.end());
      }
    }
    if (next.coords.empty()) break;
    lv.push_back(std::move(next));
  }
  // Child ids so far are relative to their level; make them global breadth-first ids.
  {
    int32_t first = 0;
    for (size_t l = 0; l + 1 < lv.size(); ++l) {
      first += int32_t(lv[l].coords.size());
      for (int32_t& id : lv[l].index)
        if (id != format::kNoBrick) id += first;
    }
  }

  // File image: header, level table, level blocks.
  const size_t nl = lv.size();
  std::vector<format::LevelEntry> table(nl);
  std::vector<format::LevelLayout> lays(nl);
  uint64_t offset = sizeof(format::TreeFileHeader) + nl * sizeof(format::LevelEntry);
  uint64_t vb = 0, ib = 0;
  for (size_t l = 0; l < nl; ++l) {
    const uint64_t nv = lv[l].coords.size(), ni = lv[l].index.size() / ncell;
    lays[l] = format::level_layout(nv, ni, p.n, sizeof(T));
    table[l] = {offset, lays[l].total, uint32_t(vb), uint32_t(nv), uint32_t(ib), uint32_t(ni), 0, 0};
    offset += lays[l].total;
    vb += nv;
    ib += ni;
  }
  TreeBuildResult res;
  res.file.reset(new std::byte[offset]);
  res.file_bytes = offset;
  std::byte* img = res.file.get();

  for (size_t l = 0; l < nl; ++l) {
    const LevelBricks& L = lv[l];
    std::byte* blk = img + table[l].offset;
    T* vals = reinterpret_cast<T*>(blk + lays[l].values);
    const bool leaf = l + 1 == depth;
    const int64_t c = ipow(n, uint32_t(l) + 1);
    bt::parallel_for(size_t(0), L.coords.size(), [&](size_t b) {
      T* out = vals + b * ncell;
      const Coord bc = L.coords[b];
      for (int64_t cz = 0; cz < n; ++cz)
        for (int64_t cy = 0; cy < n; ++cy) {
          T* o = out + (cz * n + cy) * n;
          const int64_t gx0 = bc.x * n, gy = bc.y * n + cy, gz = bc.z * n + cz;
          if (leaf) {
            const int64_t inside = (gy < p.extent[1] && gz < p.extent[2]) ? std::clamp<int64_t>(p.extent[0] - gx0, 0, n) : 0;
            if (inside > 0)
              std::memcpy(o, v.row(p.origin[1] + gy, p.origin[2] + gz) + p.origin[0] + gx0, size_t(inside) * sizeof(T));
            for (int64_t cx = inside; cx < n; ++cx) o[cx] = T(0);
          } else {
            const CellStats* st = &stats[l][size_t((gz * c + gy) * c + gx0)];
            for (int64_t cx = 0; cx < n; ++cx) o[cx] = cell_value<T>(st[cx]);
          }
        }
    });
    // Padding between sub-arrays is zero, so that files are identical byte for byte.
    auto zero = [&](uint64_t from, uint64_t to) { std::memset(blk + from, 0, size_t(to - from)); };
    zero(L.coords.size() * lays[l].value_brick_bytes, lays[l].index_ids);
    zero(lays[l].index_ids + L.index_ids.size() * sizeof(int32_t), lays[l].ranges);
    zero(lays[l].ranges + L.ranges.size() * sizeof(float), lays[l].levels);
    zero(lays[l].levels + L.coords.size(), lays[l].index);
    std::memcpy(blk + lays[l].index_ids, L.index_ids.data(), L.index_ids.size() * sizeof(int32_t));
    std::memcpy(blk + lays[l].ranges, L.ranges.data(), L.ranges.size() * sizeof(float));
    std::memset(blk + lays[l].levels, int(l), L.coords.size());
    if (!L.index.empty()) std::memcpy(blk + lays[l].index, L.index.data(), L.index.size() * sizeof(int32_t));
  }
  bt::parallel_for(size_t(0), nl, [&](size_t l) { table[l].checksum = checksum64(img + table[l].offset, table[l].bytes); });

  format::TreeFileHeader h{};
  std::memcpy(h.magic, format::kTreeMagic, sizeof h.magic);
  h.version = format::kVersion;
  h.header_bytes = uint32_t(sizeof h + nl * sizeof(format::LevelEntry));
  h.dtype = uint32_t(dtype_of<T>());
  h.brick_size = p.n;
  h.depth = depth;
  h.num_levels = uint32_t(nl);
  h.num_value_bricks = vb;
  h.num_index_bricks = ib;
  h.file_bytes = offset;
  h.table_checksum = tree_header_checksum(h, table.data(), nl);
  std::memcpy(img, &h, sizeof h);
  std::memcpy(img + sizeof h, table.data(), nl * sizeof(format::LevelEntry));

  TreeInfo& t = res.info;
  t.id = p.id;
  t.coord = p.coord;
  t.origin = p.origin;
  t.extent = p.extent;
  t.value_min = root.mn;
  t.value_max = root.mx;
  t.file_bytes = offset;
  t.num_value_bricks = vb;
  t.num_index_bricks = ib;
  t.levels = std::move(table);
  return res;
}

}  // namespace

template TreeBuildResult build_tree<uint8_t>(const VoxelView<uint8_t>&, const TreeBuildParams&);
template TreeBuildResult build_tree<uint16_t>(const VoxelView<uint16_t>&, const TreeBuildParams&);
template TreeBuildResult build_tree<int16_t>(const VoxelView<int16_t>&, const TreeBuildParams&);
template TreeBuildResult build_tree<float>(const VoxelView<float>&, const TreeBuildParams&);
template TreeBuildResult build_uniform_tree<uint8_t>(const TreeBuildParams&, uint8_t);
template TreeBuildResult build_uniform_tree<uint16_t>(const TreeBuildParams&, uint16_t);
template TreeBuildResult build_uniform_tree<int16_t>(const TreeBuildParams&, int16_t);
template TreeBuildResult build_uniform_tree<float>(const TreeBuildParams&, float);

}  // namespace bt
