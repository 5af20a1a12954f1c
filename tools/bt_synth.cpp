// SPDX-License-Identifier: Apache-2.0
// bt-synth: deterministic synthetic volumes (dense turbulence or sparse blobs) for tests and benchmarks.
#include <cstdio>

#include "synth.h"
#include "tool_main.h"

int main(int argc, char** argv) {
  CLI::App app{"Write a deterministic synthetic raw volume plus JSON sidecar."};
  std::string out, kind = "turbulence", type = "uint8";
  std::vector<int64_t> dims;
  uint64_t seed = 1;
  bool force = false;
  app.add_option("-o,--out", out, "output raw file")->required();
  app.add_option("--dims", dims, "X Y Z")->expected(3)->required();
  app.add_option("--kind", kind, "turbulence (dense) or sparse");
  app.add_option("--type", type, "uint8 uint16 int16 float32 float64");
  app.add_option("--seed", seed, "random seed");
  app.add_flag("--force", force, "replace an existing raw file (and its sidecar)");
  return bt::tool::run("bt-synth", app, argc, argv, [&]() -> int {
    auto k = bt::parse_synth_kind(kind);
    if (!k) throw bt::Error("--kind: unknown kind '" + kind + "' (turbulence, sparse)");
    auto t = bt::parse_dtype(type);
    if (!t) throw bt::Error("--type: unknown type '" + type + "'");
    bt::tool::ProgressBar bar("generating");
    bt::write_synth_raw(
        out, *k, {dims[0], dims[1], dims[2]}, *t, seed, [&](uint64_t a, uint64_t b) { bar.update(a, b); }, force);
    std::printf("bt-synth: wrote %s\n", out.c_str());
    return 0;
  });
}
