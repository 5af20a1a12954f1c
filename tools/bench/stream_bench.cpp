// SPDX-License-Identifier: Apache-2.0
// bt-bench-stream: streaming cost, seconds per 1000 Valuebricks, per strategy and brick size,
// against the raw read bandwidth of the same tree files in the same run (BENCH.md). A forest is
// streamed from its roots to convergence; only the time the loaders take (from scheduling to
// the last load of a frame finishing: Streamer::load_seconds) counts, not rendering. --cold drops the page cache
// before each run and before the bandwidth read. Writes CSV.
#include <fcntl.h>
#include <unistd.h>

#include <cstdio>
#include <thread>
#include <filesystem>
#include <fstream>

#include "bench_common.h"
#include "builder.h"
#include "file_io.h"
#include "streamer.h"
#include "synth.h"
#include "tool_main.h"

namespace fs = std::filesystem;

namespace {
void drop_caches() {
  ::sync();
  std::ofstream f("/proc/sys/vm/drop_caches");
  if (!f) throw bt::Error("/proc/sys/vm/drop_caches: cannot write (--cold needs root)");
  f << "3\n";
}

// Sequential read of every tree file: what the disk (or page cache) gives to plain reads.
double read_bandwidth(const bt::Forest& f, bool cold) {
  if (cold) drop_caches();
  std::vector<char> buf(16 << 20);
  uint64_t bytes = 0;
  const double t0 = bt::bench::now_s();
  for (int t = 0; t < f.num_trees(); ++t) {
    const bt::File fh = bt::File::open_read(f.tree(t).bin_path);
    const uint64_t n = fh.size();
    for (uint64_t at = 0; at < n; at += buf.size()) {
      const size_t k = size_t(std::min<uint64_t>(buf.size(), n - at));
      fh.pread_exact(buf.data(), k, at);
      bytes += k;
    }
  }
  return double(bytes) / (bt::bench::now_s() - t0);
}
}  // namespace

int main(int argc, char** argv) {
  CLI::App app{"Streaming cost per 1000 Valuebricks, per strategy and N, against raw read bandwidth."};
  std::string raw, data = "out/bench-data", csv = "out/bench/stream.csv";
  int dim = 256, size = 256, reps = 1;
  bool cold = false;
  app.add_option("--raw", raw, "input raw volume with sidecar (default: a synthetic turbulence volume)");
  app.add_option("--dim", dim, "edge of the synthetic volume");
  app.add_option("--size", size, "image width and height");
  app.add_option("--reps", reps, "repetitions (median reported)");
  app.add_option("--data", data, "folder for generated inputs");
  app.add_option("--csv", csv, "CSV output");
  app.add_flag("--cold", cold, "drop the page cache before every run (needs root)");
  std::vector<uint32_t> sizes = {4, 16};
  app.add_option("-N,--brick-sizes", sizes, "brick sizes to measure (default 4 16)")->check(CLI::IsMember({2u, 4u, 8u, 16u}));
  return bt::tool::run("bt-bench-stream", app, argc, argv, [&]() -> int {
    fs::create_directories(data);
    fs::create_directories(fs::path(csv).parent_path().empty() ? "." : fs::path(csv).parent_path());
    if (raw.empty()) {
      raw = data + "/turb" + std::to_string(dim) + "_float32.raw";
      if (!fs::exists(raw)) bt::write_synth_raw(raw, bt::SynthKind::Turbulence, {dim, dim, dim}, bt::DType::Float32, 1);
    }
    bt::RawDesc d;
    d.path = raw;
    bt::read_sidecar(bt::sidecar_path_for(raw), d);
    std::ofstream out(csv);
    const std::string rev = bt::bench::git_rev();
    out << "git_rev,machine_cores,volume,N,strategy,cold,rep,bricks,bytes,load_seconds,s_per_1000_bricks,load_MBps,read_MBps\n";
    std::printf("%-3s %-7s %9s %12s %14s %10s %10s %7s\n", "N", "strategy", "bricks", "load s", "s/1000 bricks", "load MB/s",
                "read MB/s", "ratio");
    for (uint32_t n : sizes) {
      const std::string forest = data + "/" + fs::path(raw).stem().string() + "-N" + std::to_string(n) + ".btf";
      if (!fs::exists(forest)) {
        bt::BuildOptions o;
        o.brick_size = n;
        bt::build_forest(d, forest, o);
      }
      const bt::Forest f = bt::Forest::open(forest);
      bt::Scene s;
      s.camera = bt::default_camera(bt::frame_of(f.meta()), size, size);
      s.tf = bt::default_transfer_function(f.meta());
      // Strategies alternate within each repetition, in an order that rotates between
      // repetitions (BENCH.md): the first run after the build or the bandwidth read is no
      // strategy's in particular.
      const bt::vk::Strategy all[3] = {bt::vk::Strategy::Level, bt::vk::Strategy::Brick, bt::vk::Strategy::Tree};
      std::vector<double> spk[3], load_mbs[3], read_mbs[3];
      size_t loaded[3] = {0, 0, 0};
      double load_last[3] = {0, 0, 0};
      for (int r = 0; r < reps; ++r) {
        for (int i = 0; i < 3; ++i) {
          const int k = (i + r) % 3;
          const bt::vk::Strategy strategy = all[k];
          // Bandwidth and streaming alternate within the run, on the same files.
          const double bw = read_bandwidth(f, cold);
          bt::vk::RendererOptions ro;
          ro.pipeline_cache_dir = "";
          bt::vk::VulkanRenderer vr(ro);
          vr.open_forest(f, 0);
          if (cold) drop_caches();
          bt::vk::StreamOptions so;
          so.strategy = strategy;
          bt::vk::Streamer st(vr, so);
          bt::vk::FrameStats fs;
          for (int frame = 0; frame < 64; ++frame) {
            st.frame(s, &fs);
            st.wait_for_loads();
            if (fs.converged) break;
            bt::throw_if_interrupted();
          }
          // Loader wall time: while any load was in flight (they overlap nothing here, since
          // each frame waits for its loads).
          const double load_s = st.load_seconds();
          const size_t bricks = st.bricks_loaded();
          // What the loads brought: the bricks' values and the Indexbricks of the inner ones.
          const double bytes = double(st.bytes_loaded());
          spk[k].push_back(bricks ? load_s / double(bricks) * 1000.0 : 0);
          load_mbs[k].push_back(load_s > 0 ? bytes / load_s / 1e6 : 0);
          read_mbs[k].push_back(bw / 1e6);
          loaded[k] = bricks;
          load_last[k] = load_s;
          out << rev << "," << std::thread::hardware_concurrency() << "," << raw << "," << n << ","
              << bt::vk::strategy_name(strategy) << "," << cold << "," << r << "," << bricks << "," << bytes << "," << load_s
              << "," << spk[k].back() << "," << load_mbs[k].back() << "," << read_mbs[k].back() << "\n";
        }
      }
      for (int k = 0; k < 3; ++k)
        std::printf("%-3u %-7s %9zu %12.3f %14.4f %10.1f %10.1f %6.2fx\n", n, bt::vk::strategy_name(all[k]), loaded[k],
                    load_last[k], bt::bench::median(spk[k]), bt::bench::median(load_mbs[k]), bt::bench::median(read_mbs[k]),
                    bt::bench::median(read_mbs[k]) / std::max(1e-9, bt::bench::median(load_mbs[k])));
    }
    std::printf("CSV: %s (ratio: read bandwidth / streaming bandwidth; target <= 2)\n", csv.c_str());
    return 0;
  });
}
