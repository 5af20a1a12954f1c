// SPDX-License-Identifier: Apache-2.0
// bt-extract: reconstruct a region of a forest to raw (plus sidecar), at full resolution or at a
// coarser level. Tests and outside tools compare this output with the input byte for byte.
#include <cstdio>
#include <cstring>
#include <filesystem>

#include "file_io.h"
#include "forest.h"
#include "interrupt.h"
#include "output_guard.h"
#include "raw_volume.h"
#include "tool_main.h"

int main(int argc, char** argv) {
  CLI::App app{
      "Reconstruct a forest region to a headerless raw file plus JSON sidecar.\n"
      "At --level L each output voxel is one level-L cell (cell size N^(D-1-L) voxels)."};
  std::string dir, out;
  int level = -1;
  std::vector<int64_t> region;
  bool force = false;
  app.add_option("forest", dir, "forest folder")->required();
  app.add_option("-o,--out", out, "output raw file")->required();
  app.add_option("--level", level, "tree level to stop at (default: full resolution)");
  app.add_option("--region", region, "x0 y0 z0 x1 y1 z1, half-open, in voxels")->expected(6);
  app.add_flag("--force", force, "replace an existing raw file (and its sidecar)");
  return bt::tool::run("bt-extract", app, argc, argv, [&]() -> int {
    // The raw file and its sidecar: two outputs, neither an input nor each other.
    const std::string sidecar = bt::sidecar_path_for(out);
    bt::OutputPlan plan;
    plan.read(dir);
    plan.write(out, {bt::OutputKind::Raw, force, {}});
    plan.write(sidecar, {bt::OutputKind::Sidecar, force, {}});
    plan.check();
    bt::Forest f = bt::Forest::open(dir);
    const auto& m = f.meta();
    if (level >= int(m.depth))
      throw bt::Error("--level " + std::to_string(level) + ": the forest has levels 0.." + std::to_string(m.depth - 1));
    bt::Dims lo{0, 0, 0}, hi = m.dims;
    if (!region.empty()) {
      for (int a = 0; a < 3; ++a) {
        lo[a] = region[size_t(a)], hi[a] = region[size_t(a) + 3];
        if (lo[a] < 0 || hi[a] > m.dims[a] || lo[a] >= hi[a]) throw bt::Error("--region is empty or outside the volume");
      }
    }
    const int lv = level < 0 ? int(m.depth) - 1 : level;
    int64_t cs = 1;
    for (int l = lv + 1; l < int(m.depth); ++l) cs *= m.brick_size;
    bt::Dims od;
    for (int a = 0; a < 3; ++a) od[a] = (hi[a] - lo[a] + cs - 1) / cs;
    const size_t vs = bt::dtype_size(m.dtype);
    bt::TempOutput tmp(out, {bt::OutputKind::Raw, force, {}});
    bt::File file = bt::File::create(tmp.temp());
    {
      // One layer of trees at a time: each tree is loaded once, the output written in z order.
      const int64_t s = m.tree_size;
      for (int64_t tz = lo[2] / s; tz * s < hi[2]; ++tz) {
        bt::throw_if_interrupted();
        const int64_t k0 = std::max<int64_t>(0, (tz * s - lo[2] + cs - 1) / cs);
        const int64_t k1 = std::min<int64_t>(od[2], ((tz + 1) * s - lo[2] + cs - 1) / cs);
        if (k1 <= k0) continue;
        std::vector<std::byte> buf(size_t((k1 - k0) * od[1] * od[0]) * vs);
        for (int64_t ty = lo[1] / s; ty * s < hi[1]; ++ty)
          for (int64_t tx = lo[0] / s; tx * s < hi[0]; ++tx) {
            const int id = int(tx + m.tree_grid[0] * (ty + m.tree_grid[1] * tz));
            bt::TreeData t = f.load_tree(id);
            for (int64_t k = k0; k < k1; ++k)
              for (int64_t j = 0; j < od[1]; ++j) {
                const int64_t y = lo[1] + j * cs;
                if (y / s != ty) continue;
                for (int64_t i = 0; i < od[0]; ++i) {
                  const int64_t x = lo[0] + i * cs, z = lo[2] + k * cs;
                  if (x / s != tx) continue;
                  const double v = t.fetch(x - t.origin[0], y - t.origin[1], z - t.origin[2], lv);
                  std::byte* dst = buf.data() + size_t(((k - k0) * od[1] + j) * od[0] + i) * vs;
                  bt::dispatch_storable(m.dtype, [&](auto tag) {
                    using T = decltype(tag);
                    const T tv = T(v);
                    std::memcpy(dst, &tv, sizeof(T));
                  });
                }
              }
          }
        file.write_all(buf.data(), buf.size());
      }
      file.sync();
      file.close();
    }
    tmp.publish();
    bt::RawDesc d;
    d.path = out;
    d.dims = od;
    d.dtype = m.dtype;
    for (int a = 0; a < 3; ++a) {
      d.spacing[size_t(a)] = m.spacing[size_t(a)] * double(cs);
      d.origin[size_t(a)] = m.origin[size_t(a)] + double(lo[a]) * m.spacing[size_t(a)];
    }
    bt::write_sidecar(sidecar, d, force);
    std::printf("bt-extract: wrote %s (%lld x %lld x %lld %s, level %d)\n", out.c_str(), (long long)od[0], (long long)od[1],
                (long long)od[2], std::string(bt::dtype_name(m.dtype)).c_str(), lv);
    return 0;
  });
}
