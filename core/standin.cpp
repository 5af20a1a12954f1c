// SPDX-License-Identifier: Apache-2.0
#include "standin.h"
#include "parallel.h"

#include <algorithm>
#include <cmath>
#include <limits>
#include <mutex>

#include "errors.h"
#include "interrupt.h"
#include "value_keys.h"

namespace bt {
namespace {

// A voxel as the build will store it (the builder's conversion: round, clamp).
template <class T>
T stored_value(double v) {
  if constexpr (std::is_floating_point_v<T>) {
    const double hi = std::numeric_limits<float>::max();
    return T(std::clamp(v, -hi, hi));
  } else {
    return T(std::clamp(std::nearbyint(v), double(std::numeric_limits<T>::lowest()), double(std::numeric_limits<T>::max())));
  }
}

template <class F>
decltype(auto) dispatch_source(DType t, F&& f) {
  if (t == DType::Float64) return f(double{});
  return dispatch_storable(t, std::forward<F>(f));
}

template <class T>
StandIns standins_typed(const VolumeReader& in, const ForestMeta& l, const BuildOptions& o) {
  const auto stopping = [&] { return interrupt_requested() || (o.cancel && o.cancel->load()); };
  const Dims& d = l.dims;
  const int64_t n = l.brick_size, cs = l.tree_size / n;
  // Root cells of the whole grid per axis; one layer of them per sampled plane.
  const int64_t g0 = l.tree_grid[0] * n, g1 = l.tree_grid[1] * n, layers = l.tree_grid[2] * n;
  std::vector<double> sum(size_t(layers * g0 * g1), 0.0);
  std::vector<uint64_t> count(sum.size(), 0);
  std::vector<uint64_t> keys(65536, 0);
  double vmin = std::numeric_limits<double>::infinity(), vmax = -vmin;
  std::mutex mu;
  const size_t src_size = dtype_size(in.desc().dtype);
  const int64_t rows = std::clamp<int64_t>(int64_t((16u << 20) / (uint64_t(d[0]) * src_size)), 1, d[1]);
  bt::parallel_for(int64_t(0), layers, [&](int64_t layer) {
    const int64_t z0 = layer * cs;
    if (z0 >= d[2] || stopping()) return;
    const int64_t z = (z0 + std::min(z0 + cs, d[2])) / 2;
    std::vector<uint32_t> k(65536, 0);
    double lo = std::numeric_limits<double>::infinity(), hi = -lo;
    double* s = sum.data() + layer * g0 * g1;
    uint64_t* c = count.data() + layer * g0 * g1;
    dispatch_source(in.desc().dtype, [&](auto tag) {
      using Src = decltype(tag);
      std::vector<Src> buf(size_t(rows * d[0]));
      for (int64_t y0 = 0; y0 < d[1] && !stopping(); y0 += rows) {
        const int64_t y1 = std::min(y0 + rows, d[1]);
        in.read_rows(z, y0, y1, buf.data());
        for (int64_t y = y0; y < y1; ++y) {
          const Src* r = buf.data() + (y - y0) * d[0];
          double* srow = s + (y / cs) * g0;
          uint64_t* crow = c + (y / cs) * g0;
          for (int64_t x = 0; x < d[0]; ++x) {
            double v = double(r[x]);
            if (!std::isfinite(v)) {
              if (!o.nan_value) continue;
              v = *o.nan_value;
            }
            const T t = stored_value<T>(v);
            const double tv = double(t);
            srow[x / cs] += tv;
            crow[x / cs] += 1;
            k[hist_key(t)]++;
            lo = std::min(lo, tv);
            hi = std::max(hi, tv);
          }
        }
      }
    });
    std::lock_guard lk(mu);
    for (size_t i = 0; i < k.size(); ++i) keys[i] += k[i];
    vmin = std::min(vmin, lo);
    vmax = std::max(vmax, hi);
  });
  throw_if_interrupted();
  if (o.cancel && o.cancel->load()) throw Interrupted();

  StandIns out;
  const int nt = l.num_trees();
  out.roots.resize(size_t(nt));
  std::vector<double> own_lo(size_t(nt), std::numeric_limits<double>::infinity()),
      own_hi(size_t(nt), -std::numeric_limits<double>::infinity());
  const Dims& g = l.tree_grid;
  for (int id = 0; id < nt; ++id) {
    const int64_t tx = id % g[0], ty = id / g[0] % g[1], tz = id / (g[0] * g[1]);
    StandIn& st = out.roots[size_t(id)];
    st.values.resize(size_t(n * n * n) * sizeof(T));
    T* v = reinterpret_cast<T*>(st.values.data());
    for (int64_t cz = 0; cz < n; ++cz)
      for (int64_t cy = 0; cy < n; ++cy)
        for (int64_t cx = 0; cx < n; ++cx) {
          const size_t at = size_t(((tz * n + cz) * g1 + ty * n + cy) * g0 + tx * n + cx);
          T& cell = v[(cz * n + cy) * n + cx];
          if (!count[at]) {
            cell = T(0);  // outside the volume (as the builder writes it), or nothing finite read
            continue;
          }
          cell = stored_value<T>(sum[at] / double(count[at]));
          own_lo[size_t(id)] = std::min(own_lo[size_t(id)], double(cell));
          own_hi[size_t(id)] = std::max(own_hi[size_t(id)], double(cell));
        }
  }
  // A sample near a tree's border interpolates with its neighbours' cells: the range that
  // culling tests must hold theirs too.
  for (int id = 0; id < nt; ++id) {
    const int64_t tx = id % g[0], ty = id / g[0] % g[1], tz = id / (g[0] * g[1]);
    double lo = std::numeric_limits<double>::infinity(), hi = -lo;
    for (int64_t z = std::max<int64_t>(tz - 1, 0); z <= std::min(tz + 1, g[2] - 1); ++z)
      for (int64_t y = std::max<int64_t>(ty - 1, 0); y <= std::min(ty + 1, g[1] - 1); ++y)
        for (int64_t x = std::max<int64_t>(tx - 1, 0); x <= std::min(tx + 1, g[0] - 1); ++x) {
          const size_t j = size_t(x + g[0] * (y + g[1] * z));
          lo = std::min(lo, own_lo[j]);
          hi = std::max(hi, own_hi[j]);
        }
    if (!(lo <= hi)) lo = hi = 0;
    out.roots[size_t(id)].range[0] = float(lo);
    out.roots[size_t(id)].range[1] = float(hi);
  }
  if (!(vmin <= vmax)) vmin = vmax = 0;
  out.value_min = vmin;
  out.value_max = vmax;
  out.histogram = histogram_of_keys<T>(keys, vmin, vmax);
  return out;
}

}  // namespace

StandIns standin_roots(const VolumeReader& in, const ForestMeta& layout, const BuildOptions& o) {
  return dispatch_storable(layout.dtype, [&](auto tag) { return standins_typed<decltype(tag)>(in, layout, o); });
}

}  // namespace bt
