// SPDX-License-Identifier: Apache-2.0
// bt-info: what a forest holds, and --validate to check every checksum and invariant.
#include <algorithm>
#include <cstdio>

#include "forest.h"
#include "tool_main.h"

int main(int argc, char** argv) {
  CLI::App app{
      "Print a Bricktree forest's metadata, per-level brick counts and bytes, overhead and\n"
      "value histogram. With --validate, check every checksum and structural invariant\n"
      "(exit code 0: valid, 1: problems found)."};
  std::string dir;
  bool validate = false, no_hist = false;
  app.add_option("forest", dir, "forest folder")->required();
  app.add_flag("--validate", validate, "verify every level checksum and structural invariant");
  app.add_flag("--no-histogram", no_hist, "omit the histogram");
  return bt::tool::run("bt-info", app, argc, argv, [&]() -> int {
    bt::Forest f = bt::Forest::open(dir);
    const auto& m = f.meta();
    std::printf("forest     %s\n", dir.c_str());
    std::printf("dims       %lld x %lld x %lld, %s (built from %s)\n", (long long)m.dims[0], (long long)m.dims[1],
                (long long)m.dims[2], std::string(bt::dtype_name(m.dtype)).c_str(),
                std::string(bt::dtype_name(m.source_dtype)).c_str());
    std::printf("bricks     N = %u, depth D = %u, tree size %lld^3, tree grid %lld x %lld x %lld (%d trees)\n", m.brick_size,
                m.depth, (long long)m.tree_size, (long long)m.tree_grid[0], (long long)m.tree_grid[1], (long long)m.tree_grid[2],
                m.num_trees());
    std::printf("spacing    %g %g %g, origin %g %g %g\n", m.spacing[0], m.spacing[1], m.spacing[2], m.origin[0], m.origin[1],
                m.origin[2]);
    std::printf("values     [%g, %g], collapse threshold %g%s\n", m.value_min, m.value_max, m.threshold,
                m.threshold == 0 ? " (lossless)" : " (lossy)");
    std::printf("%-6s %14s %14s %16s\n", "level", "value bricks", "index bricks", "bytes");
    std::vector<uint64_t> nv(m.depth, 0), ni(m.depth, 0), nb(m.depth, 0);
    for (int t = 0; t < f.num_trees(); ++t) {
      const auto& lv = f.tree(t).levels;
      for (size_t l = 0; l < lv.size(); ++l)
        nv[l] += lv[l].num_value_bricks, ni[l] += lv[l].num_index_bricks, nb[l] += lv[l].bytes;
    }
    for (uint32_t l = 0; l < m.depth; ++l)
      std::printf("%-6u %14llu %14llu %16llu\n", l, (unsigned long long)nv[l], (unsigned long long)ni[l],
                  (unsigned long long)nb[l]);
    const bt::ForestSizes sz = bt::forest_sizes(f);
    std::printf(
        "size       %llu bytes of trees for %llu raw bytes: tree/raw %.4f, overhead (inner value + index bricks)/raw %.4f\n",
        (unsigned long long)sz.tree, (unsigned long long)sz.raw, sz.ratio(), sz.overhead());
    if (!no_hist && !m.histogram.counts.empty()) {
      const auto& c = m.histogram.counts;
      const uint64_t mx = *std::max_element(c.begin(), c.end());
      const double w = (m.histogram.hi - m.histogram.lo) / double(c.size());
      std::printf("histogram  %zu bins over [%g, %g], shown in 16 groups (log scale)\n", c.size(), m.histogram.lo,
                  m.histogram.hi);
      const size_t g = c.size() / 16;
      for (size_t i = 0; i < 16; ++i) {
        uint64_t s = 0;
        for (size_t j = 0; j < g; ++j) s += c[i * g + j];
        const int bar = s ? int(1 + 40.0 * std::log1p(double(s)) / std::log1p(double(mx * g))) : 0;
        std::printf("  %12.5g %12llu %.*s\n", m.histogram.lo + double(i * g) * w, (unsigned long long)s, bar,
                    "########################################");
      }
    }
    if (validate) {
      auto problems = f.validate();
      for (const auto& p : problems) std::printf("INVALID: %s\n", p.c_str());
      std::printf("validate   %s\n", problems.empty() ? "OK: every checksum and invariant holds" : "FAILED");
      return problems.empty() ? 0 : 1;
    }
    return 0;
  });
}
