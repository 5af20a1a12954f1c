// SPDX-License-Identifier: Apache-2.0
#include "builder.h"
#include "parallel.h"

#include <signal.h>
#include <unistd.h>

#include <algorithm>
#include <bit>
#include <chrono>
#include <cerrno>
#include <cmath>
#include <cstring>
#include <exception>
#include <filesystem>
#include <fstream>
#include <limits>
#include <mutex>
#include <thread>

#include "errors.h"
#include "file_io.h"
#include "interrupt.h"
#include "metadata.h"
#include "output_guard.h"
#include "raw_volume.h"
#include "tree_builder.h"
#include "value_keys.h"

namespace bt {
namespace fs = std::filesystem;

uint32_t default_depth(uint32_t n, const Dims& dims) {
  const int64_t maxdim = std::max({dims[0], dims[1], dims[2]});
  uint32_t d = 1;
  int64_t s = n;
  while (s * n <= 256 && s < maxdim) s *= n, ++d;
  return d;
}

uint64_t default_memory_limit() {
  const long pages = sysconf(_SC_PHYS_PAGES), page = sysconf(_SC_PAGE_SIZE);
  if (pages <= 0 || page <= 0) return uint64_t(2) << 30;
  return uint64_t(pages) * uint64_t(page) / 4;
}

namespace {
// A build's temporary folder is named for its host and process, so that one left behind by a
// build that was killed (SIGKILL, a lost node, a rank killed under mpirun: nothing runs its
// clean-up) can be told from one still being written, on a filesystem shared by several hosts.
std::string partial_prefix(const fs::path& out) {
  char host[256] = {};
  if (::gethostname(host, sizeof host - 1) != 0 || !host[0]) std::strcpy(host, "host");
  return out.string() + ".partial-" + host + "-";
}

// No such process, or only its zombie (a killed MPI rank whose parent has not reaped it yet).
bool process_gone(long pid) {
  if (::kill(pid_t(pid), 0) != 0) return errno == ESRCH;
  std::ifstream stat("/proc/" + std::to_string(pid) + "/stat");
  std::string line;
  if (!std::getline(stat, line)) return false;
  const size_t close = line.rfind(')');
  return close != std::string::npos && close + 2 < line.size() && (line[close + 2] == 'Z' || line[close + 2] == 'X');
}

// Removes this host's temporary folders for `out` whose process is gone. Another host's, or
// one whose process id now belongs to a running process, are left alone.
void remove_stale_partials(const fs::path& out, const BuildOptions& o) {
  const std::string prefix = fs::path(partial_prefix(out)).filename().string();
  const fs::path dir = out.parent_path().empty() ? fs::path(".") : out.parent_path();
  std::error_code ec;
  for (fs::directory_iterator it(dir, ec), end; !ec && it != end; it.increment(ec)) {
    const std::string name = it->path().filename().string();
    if (name.size() <= prefix.size() || name.compare(0, prefix.size(), prefix) != 0) continue;
    const std::string pid = name.substr(prefix.size());
    if (pid.size() > 9 || !std::all_of(pid.begin(), pid.end(), [](char c) { return c >= '0' && c <= '9'; })) continue;
    const long p = std::stol(pid);
    if (p <= 0 || !process_gone(p)) continue;
    // Only the forest's own files: anything else someone put there stays, and so does the folder.
    const std::string kept = remove_forest_files(it->path().string(), "a build");
    if (o.log)
      o.log(kept.empty() ? "removed " + it->path().string() + ", left by a build that was killed (process " + pid + " is gone)"
                         : kept);
  }
}

struct BadVoxel {
  uint64_t index = std::numeric_limits<uint64_t>::max();
  double value = 0;
};

// Converts one run of input values to the stored type T; NaN/Inf are reported or replaced.
template <class Src, class T>
void convert_run(const Src* in, T* out, size_t n, uint64_t first_index, const BuildOptions& o, BadVoxel& bad, uint64_t& clamped,
                 uint64_t& replaced) {
  if constexpr (std::is_same_v<Src, T>) {
    if (in != out) std::copy(in, in + n, out);
    if constexpr (std::is_floating_point_v<T>) {
      bool all_finite = true;  // a branch-free scan first: NaN/Inf are rare
      for (size_t i = 0; i < n; ++i) all_finite &= (std::bit_cast<uint32_t>(in[i]) & 0x7f800000u) != 0x7f800000u;
      if (all_finite) return;
    } else {
      return;
    }
  }
  for (size_t i = 0; i < n; ++i) {
    double v = double(in[i]);
    if constexpr (std::is_floating_point_v<Src>) {
      if (!std::isfinite(v)) {
        if (!o.nan_value) {
          if (first_index + i < bad.index) bad = {first_index + i, v};
          out[i] = T(0);
          continue;
        }
        v = *o.nan_value;
        ++replaced;
      }
    }
    if constexpr (std::is_floating_point_v<T>) {
      const double hi = std::numeric_limits<float>::max();
      if (v > hi || v < -hi) ++clamped, v = std::clamp(v, -hi, hi);
      out[i] = T(v);
    } else {
      double r = std::nearbyint(v);
      const double lo = std::numeric_limits<T>::lowest(), hi = std::numeric_limits<T>::max();
      if (r < lo || r > hi) ++clamped, r = std::clamp(r, lo, hi);
      out[i] = T(r);
    }
  }
}

template <class F>
decltype(auto) dispatch_any(DType t, F&& f) {
  if (t == DType::Float64) return f(double{});
  return dispatch_storable(t, std::forward<F>(f));
}

struct TempDir {
  std::string path;
  bool keep = false;
  ~TempDir() {
    if (!keep && !path.empty()) remove_forest_files(path, "a build");
  }
};

std::string mib(uint64_t b) { return std::to_string((b + (1u << 19)) >> 20) + " MiB"; }

template <class T>
BuildReport build_typed(const VolumeReader& raw, const std::string& out_dir, const BuildOptions& o) {
  const auto t0 = std::chrono::steady_clock::now();
  const RawDesc& in = raw.desc();
  const Dims dims = in.dims;
  const ForestMeta layout = build_layout(in, o);
  const uint32_t n = layout.brick_size;
  const uint32_t depth = layout.depth;
  const int64_t s = layout.tree_size;
  const Dims grid = layout.tree_grid;
  const auto stopping = [&] { return interrupt_requested() || (o.cancel && o.cancel->load()); };
  const auto check_stop = [&] {
    if (stopping()) throw Interrupted();
  };
  // Default: the cores this process may run on (its affinity mask: one each under mpirun's
  // default binding of a rank to a core), not every core of the machine.
  const int workers = o.workers > 0 ? o.workers : default_workers();
  const size_t src_size = dtype_size(in.dtype);

  // Memory: one slab of z-planes for a row of trees, raw read buffers, and k trees in flight.
  const int64_t slab_y = std::min<int64_t>(s + 2, dims[1]), slab_z = std::min<int64_t>(s + 2, dims[2]);
  const uint64_t slab_bytes = uint64_t(dims[0]) * slab_y * slab_z * sizeof(T);
  const uint64_t read_bytes = src_size == sizeof(T) ? 0 : uint64_t(workers) * dims[0] * slab_y * src_size;
  const uint64_t per_tree = tree_working_set_bytes(n, depth, sizeof(T));
  const uint64_t limit = o.memory_limit ? o.memory_limit : default_memory_limit();
  const uint64_t fixed = slab_bytes + read_bytes;
  if (fixed + per_tree > limit)
    fail("", "memory bound " + mib(limit) + " is too small: one row of trees needs " + mib(fixed + per_tree) +
                 " (raise --memory or lower --depth)");
  const int k = int(std::clamp<uint64_t>((limit - fixed) / per_tree, 1, uint64_t(std::min<int64_t>(workers, grid[0]))));
  BuildReport rep;
  rep.memory_limit = limit;
  rep.memory_estimate = fixed + uint64_t(k) * per_tree;
  rep.workers = workers;
  rep.concurrent_trees = k;
  if (o.log)
    o.log("memory bound " + mib(limit) + ": slab " + mib(slab_bytes) + " + read buffers " + mib(read_bytes) + " + " +
          std::to_string(k) + " tree(s) in flight x " + mib(per_tree) + " = " + mib(rep.memory_estimate));

  // Output goes to a temporary folder beside the target and is renamed into place at the end.
  fs::path out = fs::path(out_dir);
  if (out.filename().empty()) out = out.parent_path();
  std::error_code ec;
  BuildGroup* const g = o.group;
  const int rank = g ? g->rank() : 0, ranks = g ? g->size() : 1;
  // Rank 0 makes the folder and owns it (removes it if the build fails); the others write into
  // the folder it names.
  TempDir tmp;
  std::string setup_error;
  if (rank == 0) {
    try {
      OutputPlan plan;
      plan.read(in.path);
      for (const std::string& p : o.inputs) plan.read(p);
      plan.write(out.string(), {OutputKind::Forest, o.force, {}});
      plan.check();
      remove_stale_partials(out, o);
      tmp.path = partial_prefix(out) + std::to_string(::getpid());
      remove_forest_files(tmp.path, "a build");
      if (!fs::create_directory(tmp.path, ec)) fail(tmp.path, "cannot create output folder (" + ec.message() + ")");
    } catch (const Error& e) {
      if (!g) throw;
      tmp.path.clear();
      setup_error = e.what();
    }
  }
  if (g) {
    const std::string named = g->broadcast(setup_error.empty() ? "ok:" + tmp.path : "error:" + setup_error);
    if (named.rfind("error:", 0) == 0) {
      if (rank == 0) throw Error(setup_error);
      throw GroupFailed();
    }
    if (rank != 0) {
      tmp.path = named.substr(3);
      tmp.keep = true;  // rank 0's to remove
    }
  }

  std::vector<TreeInfo> infos(static_cast<size_t>(grid[0] * grid[1] * grid[2]));
  std::vector<uint64_t> hist(65536, 0);
  std::mutex hist_mu;
  std::vector<T> slab;
  slab.reserve(size_t(slab_bytes / sizeof(T)));  // rows differ in height: never grow (and copy) it
  uint64_t done = 0, clamped = 0, replaced = 0;
  const uint64_t total = in.bytes();
  std::mutex count_mu;

  // Rows of trees (one slab of z-planes each) and which rank builds each; cost: voxels read,
  // or one per tree for a row in a hole of a sparse input (made without reading).
  std::vector<int> owner(size_t(grid[1] * grid[2]), 0);
  uint64_t my_total = total;
  if (ranks > 1) {
    std::vector<uint64_t> cost(owner.size());
    for (int64_t tz = 0; tz < grid[2]; ++tz)
      for (int64_t ty = 0; ty < grid[1]; ++ty) {
        const int64_t y0 = std::max<int64_t>(ty * s - 1, 0), y1 = std::min<int64_t>(ty * s + s + 1, dims[1]);
        const int64_t z0 = std::max<int64_t>(tz * s - 1, 0), z1 = std::min<int64_t>(tz * s + s + 1, dims[2]);
        cost[size_t(ty + grid[1] * tz)] =
            raw.uniform_region(z0, z1, y0, y1) ? uint64_t(grid[0]) : uint64_t(dims[0]) * uint64_t(y1 - y0) * uint64_t(z1 - z0);
      }
    owner = assign_rows(cost, ranks);
    my_total = 0;
    for (int64_t tz = 0; tz < grid[2]; ++tz)
      for (int64_t ty = 0; ty < grid[1]; ++ty)
        if (owner[size_t(ty + grid[1] * tz)] == rank)
          my_total += uint64_t(dims[0]) * uint64_t(std::min<int64_t>(ty * s + s, dims[1]) - ty * s) *
                      uint64_t(std::min<int64_t>(tz * s + s, dims[2]) - tz * s) * src_size;
  }
  std::vector<int> my_trees;  // ids of the trees this process built
  std::exception_ptr my_failure;

  WorkerLimit arena(workers);
  const auto build_rows = [&] {
    for (int64_t tz = 0; tz < grid[2]; ++tz)
      for (int64_t ty = 0; ty < grid[1]; ++ty) {
        if (owner[size_t(ty + grid[1] * tz)] != rank) continue;
        check_stop();
        const int64_t gy0 = std::max<int64_t>(ty * s - 1, 0), gy1 = std::min<int64_t>(ty * s + s + 1, dims[1]);
        const int64_t gz0 = std::max<int64_t>(tz * s - 1, 0), gz1 = std::min<int64_t>(tz * s + s + 1, dims[2]);
        const int64_t oy0 = ty * s, oy1 = std::min<int64_t>(oy0 + s, dims[1]);
        const int64_t oz0 = tz * s, oz1 = std::min<int64_t>(oz0 + s, dims[2]);
        const int64_t ny = gy1 - gy0, plane = dims[0] * ny;
        const auto params_for = [&](int64_t tx) {
          TreeBuildParams p;
          p.id = int(tx + grid[0] * (ty + grid[1] * tz));
          p.coord = {tx, ty, tz};
          p.origin = {tx * s, oy0, oz0};
          p.extent = {std::min<int64_t>(s, dims[0] - tx * s), oy1 - oy0, oz1 - oz0};
          p.n = n;
          p.depth = depth;
          p.tree_size = s;
          p.threshold = o.threshold;
          return p;
        };
        // Writes one tree's files and records it.
        const auto emit = [&](const TreeBuildParams& p, TreeBuildResult r) {
          const std::string stem = tmp.path + "/" + tree_file_stem(p.id);
          r.info.bin_path = stem + ".bin";
          {
            File f = File::create(r.info.bin_path);
            f.write_all(r.file.get(), r.file_bytes);
            if (o.fsync) f.start_writeback();
            f.close();
          }
          {
            const std::string js = tree_info_to_json(r.info, [&] {
              ForestMeta m;
              m.brick_size = n;
              m.depth = depth;
              m.dtype = dtype_of<T>();
              return m;
            }());
            File f = File::create(stem + ".json");
            f.write_all(js.data(), js.size());
            f.close();
          }
          r.info.meta_path = stem + ".json";
          if (o.tree_done) o.tree_done(r.info);
          infos[size_t(p.id)] = std::move(r.info);
          const uint64_t in_bytes = uint64_t(p.extent[0]) * p.extent[1] * p.extent[2] * src_size;
          std::lock_guard lk(count_mu);
          my_trees.push_back(p.id);
          done += in_bytes;
          if (o.progress) o.progress(done, my_total);
        };
        // A row whose voxels, aprons included, all have one known value (the holes of a sparse
        // file): its trees are uniform, made without reading or building them voxel by voxel.
        if (const std::optional<double> u = raw.uniform_region(gz0, gz1, gy0, gy1)) {
          T value{};
          BadVoxel b;
          uint64_t cl = 0, rp = 0;
          const double uv = *u;
          convert_run<double, T>(&uv, &value, 1, 0, o, b, cl, rp);
          if (cl) clamped += uint64_t(dims[0]) * uint64_t(gy1 - gy0) * uint64_t(gz1 - gz0);
          hist[hist_key(value)] += uint64_t(dims[0]) * uint64_t(oy1 - oy0) * uint64_t(oz1 - oz0);
          bt::parallel_for(int64_t(0), grid[0], [&](int64_t tx) {
            if (stopping()) return;
            const TreeBuildParams p = params_for(tx);
            emit(p, build_uniform_tree<T>(p, value));
          });
          rep.uniform_trees += uint64_t(grid[0]);
          check_stop();
          continue;
        }
        slab.resize(size_t(plane * (gz1 - gz0)));
        BadVoxel bad;
        std::mutex bad_mu;
        bt::parallel_for(gz0, gz1, [&](int64_t z) {
          if (stopping()) return;
          dispatch_any(in.dtype, [&](auto stag) {
            using Src = decltype(stag);
            T* dst = slab.data() + (z - gz0) * plane;
            BadVoxel b;
            uint64_t cl = 0, rp = 0;
            const uint64_t first = (uint64_t(z) * dims[1] + gy0) * dims[0];
            if constexpr (std::is_same_v<Src, T>) {
              // Same type: read straight into the slab and check (or fix) it in place.
              raw.read_rows(z, gy0, gy1, dst);
              convert_run<Src, T>(dst, dst, size_t(plane), first, o, b, cl, rp);
            } else {
              std::vector<Src> buf(static_cast<size_t>(plane));
              raw.read_rows(z, gy0, gy1, buf.data());
              convert_run<Src, T>(buf.data(), dst, size_t(plane), first, o, b, cl, rp);
            }
            if (b.index != std::numeric_limits<uint64_t>::max() || cl || rp) {
              std::lock_guard lk(bad_mu);
              if (b.index < bad.index) bad = b;
              clamped += cl;
              replaced += rp;
            }
            if (z >= oz0 && z < oz1) {
              std::vector<uint32_t> h(65536, 0);
              for (int64_t y = oy0; y < oy1; ++y) {
                const T* r = dst + (y - gy0) * dims[0];
                for (int64_t x = 0; x < dims[0]; ++x) h[hist_key(r[x])]++;
              }
              std::lock_guard lk(hist_mu);
              for (size_t i = 0; i < h.size(); ++i) hist[i] += h[i];
            }
          });
        });
        check_stop();
        if (bad.index != std::numeric_limits<uint64_t>::max()) {
          const uint64_t x = bad.index % dims[0], y = (bad.index / dims[0]) % dims[1], z = bad.index / (dims[0] * dims[1]);
          fail(in.path, std::string(std::isnan(bad.value) ? "NaN" : "infinite value") + " at voxel (" + std::to_string(x) + ", " +
                            std::to_string(y) + ", " + std::to_string(z) + "); use --nan-value V to replace NaN/Inf");
        }
        for (int64_t tx0 = 0; tx0 < grid[0]; tx0 += k) {
          const int64_t tx1 = std::min<int64_t>(tx0 + k, grid[0]);
          bt::parallel_for(tx0, tx1, [&](int64_t tx) {
            if (stopping()) return;
            const TreeBuildParams p = params_for(tx);
            VoxelView<T> v;
            v.lo = {std::max<int64_t>(tx * s - 1, 0), gy0, gz0};
            v.hi = {std::min<int64_t>(tx * s + s + 1, dims[0]), gy1, gz1};
            v.data = slab.data() + v.lo[0];
            v.sy = dims[0];
            v.sz = plane;
            emit(p, build_tree<T>(v, p));
          });
          check_stop();
        }
      }
  };
  if (!g) {
    arena.execute(build_rows);
  } else {
    // A rank that fails keeps its place in the collectives below, so that every rank learns of
    // it and none publishes; its own trees are made durable first, as a single build's are.
    try {
      arena.execute(build_rows);
      if (o.fsync)
        for (int id : my_trees) {
          fsync_path(infos[size_t(id)].bin_path);
          fsync_path(infos[size_t(id)].meta_path);
        }
    } catch (...) {
      my_failure = std::current_exception();
    }
    const bool failed = g->any(my_failure != nullptr);
    if (my_failure) std::rethrow_exception(my_failure);
    if (failed) throw GroupFailed();
    uint64_t counts[4] = {clamped, replaced, rep.uniform_trees, 0};
    g->sum(counts, 4);
    clamped = counts[0];
    replaced = counts[1];
    rep.uniform_trees = counts[2];
    g->sum(hist.data(), hist.size());
    if (rank != 0) {
      rep.meta = layout;
      rep.seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
      rep.input_bytes = my_total;
      return rep;
    }
    // Rank 0 reads the other ranks' trees from what they wrote.
    for (size_t id = 0; id < infos.size(); ++id)
      if (owner[id / size_t(grid[0])] != 0) {
        const std::string mp = tmp.path + "/" + tree_file_stem(int(id)) + ".json";
        TreeInfo t = tree_info_from_json(read_text_file(mp), mp);
        t.meta_path = mp;
        t.bin_path = tmp.path + "/" + t.bin_path;
        infos[id] = std::move(t);
      }
  }

  ForestMeta& m = rep.meta;
  m = layout;
  m.value_min = std::numeric_limits<double>::infinity();
  m.value_max = -std::numeric_limits<double>::infinity();
  for (const TreeInfo& t : infos) {
    m.value_min = std::min(m.value_min, t.value_min);
    m.value_max = std::max(m.value_max, t.value_max);
    m.num_value_bricks += t.num_value_bricks;
    m.num_index_bricks += t.num_index_bricks;
    m.tree_bytes += t.file_bytes;
  }
  m.histogram = histogram_of_keys<T>(hist, m.value_min, m.value_max);

  if (o.fsync && !g) {
    // Durable before it becomes visible: every tree file, then the folder, then the rename.
    for (const TreeInfo& t : infos) {
      check_stop();
      fsync_path(t.bin_path);
      fsync_path(t.bin_path.substr(0, t.bin_path.size() - 4) + ".json");
    }
  }
  check_stop();
  if (o.before_publish) o.before_publish();
  write_text_file_atomic(tmp.path + "/" + kForestFile, forest_meta_to_json(m));
  if (o.fsync) fsync_dir(tmp.path);
  // Checked again here, atomically: a forest published meanwhile by another build is not replaced
  // without --force, and nothing but a forest or an empty folder ever is.
  const std::string kept = publish_folder(tmp.path, out.string(), o.force);
  if (!kept.empty() && o.log) o.log(kept);
  tmp.keep = true;
  if (o.fsync) fsync_dir(out.has_parent_path() ? out.parent_path().string() : ".");

  rep.seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  rep.input_bytes = in.bytes();
  rep.clamped = clamped;
  rep.replaced = replaced;
  return rep;
}

}  // namespace

std::vector<int> assign_rows(const std::vector<uint64_t>& cost, int ranks) {
  std::vector<size_t> order(cost.size());
  for (size_t i = 0; i < order.size(); ++i) order[i] = i;
  // Costliest first, ties by row number: every rank computes the same assignment.
  std::stable_sort(order.begin(), order.end(), [&](size_t a, size_t b) { return cost[a] > cost[b]; });
  std::vector<uint64_t> load(size_t(std::max(ranks, 1)), 0);
  std::vector<int> owner(cost.size(), 0);
  for (size_t i : order) {
    const size_t r = size_t(std::min_element(load.begin(), load.end()) - load.begin());
    owner[i] = int(r);
    load[r] += cost[i];
  }
  return owner;
}

BuildReport build_forest(const RawDesc& in, const std::string& out_dir, const BuildOptions& o) {
  return build_forest(*open_raw(in), out_dir, o);
}

ForestMeta build_layout(const RawDesc& in, const BuildOptions& o) {
  check_spacing_origin(in.spacing, in.origin, in.path);
  checked_volume_bytes(in.dims, dtype_size(in.dtype), in.path);  // every reader's dims, one rule
  if (o.brick_size != 2 && o.brick_size != 4 && o.brick_size != 8 && o.brick_size != 16)
    fail("", "brick size " + std::to_string(o.brick_size) + " is not one of 2, 4, 8, 16");
  if (!(o.threshold >= 0) || !std::isfinite(o.threshold)) fail("", "threshold must be a finite number >= 0");
  if (o.depth > format::kMaxDepth) fail("", "depth " + std::to_string(o.depth) + " is too large");
  if (o.nan_value && !std::isfinite(*o.nan_value)) fail("", "--nan-value must be finite");
  DType t = o.out_type.value_or(in.dtype == DType::Float64 ? DType::Float32 : in.dtype);
  if (!dtype_storable(t)) fail("", "output type float64 is not storable; use float32");
  ForestMeta m;
  m.dims = in.dims;
  m.dtype = t;
  m.source_dtype = in.dtype;
  m.brick_size = o.brick_size;
  m.depth = o.depth ? o.depth : default_depth(o.brick_size, in.dims);
  int64_t s = 1;
  for (uint32_t i = 0; i < m.depth; ++i) s *= o.brick_size;
  if (s > 1024)
    fail("", "tree size " + std::to_string(s) + " = " + std::to_string(o.brick_size) + "^" + std::to_string(m.depth) +
                 " voxels per axis is too large (at most 1024); choose a smaller --depth");
  m.tree_size = s;
  m.tree_grid = {(in.dims[0] + s - 1) / s, (in.dims[1] + s - 1) / s, (in.dims[2] + s - 1) / s};
  m.spacing = in.spacing;
  m.origin = in.origin;
  m.threshold = o.threshold;
  return m;
}

BuildReport build_forest(const VolumeReader& input, const std::string& out_dir, const BuildOptions& o) {
  const DType t = build_layout(input.desc(), o).dtype;
  return dispatch_storable(t, [&](auto tag) { return build_typed<decltype(tag)>(input, out_dir, o); });
}

}  // namespace bt
