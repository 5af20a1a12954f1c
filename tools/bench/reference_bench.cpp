// SPDX-License-Identifier: Apache-2.0
// bt-bench-reference: frame time of the CPU reference renderer, dense versus bricktree, 1 versus
// 2 threads, at 512x512 and 1024x768, alternated within one run (BENCH.md). Writes CSV.

#include <algorithm>
#include <chrono>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <thread>

#include "builder.h"
#include "dense_volume.h"
#include "parallel.h"
#include "reference_renderer.h"
#include "synth.h"
#include "bench_common.h"
#include "tool_main.h"

namespace fs = std::filesystem;

namespace {
using bt::bench::git_rev;
using bt::bench::median;
using bt::bench::now_s;
}  // namespace

int main(int argc, char** argv) {
  CLI::App app{"Reference renderer frame times: dense vs bricktree, 1 vs 2 threads, two image sizes."};
  std::string sample = "assets/volumes/md_water_density_nachr.raw", tf_path = "assets/tf/water_density.json";
  std::string data = "out/bench-data", csv = "out/bench/reference.csv";
  int reps = 3, big_reps = 1, dim = 512;
  bool skip_big = false;
  app.add_option("--sample", sample, "bundled sample raw volume");
  app.add_option("--tf", tf_path, "transfer function for the sample");
  app.add_option("--data", data, "folder for generated inputs");
  app.add_option("--csv", csv, "CSV output");
  app.add_option("--reps", reps, "repetitions on the sample (median reported)");
  app.add_option("--big-reps", big_reps, "repetitions on the large volume");
  app.add_option("--dim", dim, "edge of the large synthetic sparse volume");
  app.add_flag("--skip-big", skip_big, "only the sample");
  return bt::tool::run("bt-bench-reference", app, argc, argv, [&]() -> int {
    fs::create_directories(data);
    fs::create_directories(fs::path(csv).parent_path().empty() ? "." : fs::path(csv).parent_path());
    struct Vol {
      std::string name, raw;
      int reps;
      bool sample;
    };
    std::vector<Vol> vols = {{"sample", sample, reps, true}};
    if (!skip_big) {
      const std::string raw = data + "/sparse" + std::to_string(dim) + "_float32.raw";
      if (!fs::exists(raw)) bt::write_synth_raw(raw, bt::SynthKind::Sparse, {dim, dim, dim}, bt::DType::Float32, 1);
      vols.push_back({"sparse" + std::to_string(dim), raw, big_reps, false});
    }
    std::ofstream out(csv);
    const std::string rev = git_rev();
    out << "git_rev,machine_cores,volume,dims,step,renderer,width,height,threads,rep,seconds,samples,skipped\n";
    std::printf("%-10s %-10s %9s %3s %10s %10s\n", "volume", "renderer", "size", "j", "median ms", "Msamples/s");
    for (const auto& v : vols) {
      bt::RawDesc d;
      d.path = v.raw;
      bt::read_sidecar(bt::sidecar_path_for(v.raw), d);
      const std::string forest = data + "/reference-bench.btf";
      bt::BuildOptions o;
      o.force = true;
      o.fsync = false;
      bt::build_forest(d, forest, o);
      const bt::Forest f = bt::Forest::open(forest);
      const auto fd = bt::ref::ForestData::load(f);
      const auto dense = bt::ref::load_dense(d);
      bt::Scene base;
      base.tf = v.sample ? bt::load_transfer_function(tf_path) : bt::default_transfer_function(f.meta());
      for (auto [w, h] : {std::pair{512, 512}, std::pair{1024, 768}}) {
        base.camera = bt::default_camera(bt::frame_of(f.meta()), w, h);
        std::map<std::pair<std::string, int>, std::vector<double>> times;
        std::map<std::pair<std::string, int>, bt::ref::RenderStats> stats;
        for (int r = 0; r < v.reps; ++r)
          for (int threads : {1, 2})
            for (const std::string renderer : {"dense", "bricktree"}) {
              bt::throw_if_interrupted();
              bt::ParallelismCap gc{size_t(threads)};
              bt::ref::RenderStats st;
              const double t0 = now_s();
              if (renderer == "dense") bt::ref::render_dense(dense, bt::frame_of(f.meta()), base, &st);
              else bt::ref::render_forest(fd, base, nullptr, &st);
              const double s = now_s() - t0;
              times[{renderer, threads}].push_back(s);
              stats[{renderer, threads}] = st;
              out << rev << "," << std::thread::hardware_concurrency() << "," << v.name << "," << f.meta().dims[0] << "x"
                  << f.meta().dims[1] << "x" << f.meta().dims[2] << "," << base.params.step << "," << renderer << "," << w << ","
                  << h << "," << threads << "," << r << "," << s << "," << st.samples << "," << st.skipped << "\n";
              out.flush();
            }
        for (int threads : {1, 2})
          for (const std::string renderer : {"dense", "bricktree"}) {
            const double m = median(times[{renderer, threads}]);
            std::printf("%-10s %-10s %4dx%-4d %3d %10.1f %10.2f\n", v.name.c_str(), renderer.c_str(), w, h, threads, m * 1e3,
                        double(stats[{renderer, threads}].samples) / 1e6 / m);
          }
        const double dn = median(times[{"dense", 2}]), bk = median(times[{"bricktree", 2}]);
        const double d1 = median(times[{"dense", 1}]), b1 = median(times[{"bricktree", 1}]);
        std::printf("%-10s %4dx%-4d bricktree/dense time %.2fx; 2 threads vs 1: dense %.2fx, bricktree %.2fx\n", v.name.c_str(),
                    w, h, bk / dn, d1 / dn, b1 / bk);
      }
      fs::remove_all(forest);
    }
    std::printf("CSV: %s\n", csv.c_str());
    return 0;
  });
}
