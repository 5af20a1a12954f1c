// SPDX-License-Identifier: Apache-2.0
// bt-bench-build: builder throughput against the raw read bandwidth of the same input, measured
// side by side in one run (BENCH.md). Each build runs as a bt-build child process so that its
// peak memory (wait4 maxrss) and wall time are its own. Writes one CSV row per measurement.
#include <fcntl.h>
#include <sys/resource.h>
#include <sys/wait.h>
#include <unistd.h>

#include <algorithm>
#include <chrono>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <map>
#include <thread>

#include "file_io.h"
#include "forest.h"
#include "synth.h"
#include "bench_common.h"
#include "tool_main.h"

namespace fs = std::filesystem;

namespace {
using bt::bench::git_rev;
using bt::bench::median;
using bt::bench::now_s;

// Sequential read of the whole file in 64 MiB preads: what the page cache (or disk) delivers.
double read_bandwidth(const std::string& path) {
  bt::File f = bt::File::open_read(path);
  const uint64_t n = f.size();
  std::vector<char> buf(64u << 20);
  const double t0 = now_s();
  for (uint64_t off = 0; off < n; off += buf.size()) f.pread_exact(buf.data(), std::min<uint64_t>(buf.size(), n - off), off);
  return double(n) / 1e6 / (now_s() - t0);
}

// Writing the same number of bytes the builder writes, the same way (64 MiB writes, optional
// fsync), into a fresh file: the page cache / disk limit that the builder's output meets.
double write_bandwidth(const std::string& path, uint64_t n, bool fsync) {
  std::vector<char> buf(64u << 20, 1);
  std::error_code ec;
  fs::remove(path, ec);
  const double t0 = now_s();
  {
    bt::File f = bt::File::create(path);
    for (uint64_t off = 0; off < n; off += buf.size()) f.write_all(buf.data(), std::min<uint64_t>(buf.size(), n - off));
    if (fsync) f.sync();
    f.close();
  }
  const double mbps = double(n) / 1e6 / (now_s() - t0);
  fs::remove(path, ec);
  return mbps;
}

struct Run {
  double seconds = 0;
  long maxrss_kib = 0;
};

Run run_child(const std::vector<std::string>& args) {
  std::vector<char*> argv;
  for (const auto& a : args) argv.push_back(const_cast<char*>(a.c_str()));
  argv.push_back(nullptr);
  const double t0 = now_s();
  pid_t pid = fork();
  if (pid < 0) throw bt::Error("fork failed");
  if (pid == 0) {
    execv(argv[0], argv.data());
    _exit(127);
  }
  int status = 0;
  struct rusage ru {};
  if (wait4(pid, &status, 0, &ru) < 0) throw bt::Error("wait4 failed");
  Run r;
  r.seconds = now_s() - t0;
  r.maxrss_kib = ru.ru_maxrss;
  if (!WIFEXITED(status) || WEXITSTATUS(status) != 0)
    throw bt::Error(args[0] + " failed (status " + std::to_string(status) + ")");
  return r;
}

struct Input {
  std::string name, path;
  bt::SynthKind kind;
  bt::Dims dims;
  bt::DType type;
  std::vector<uint32_t> sizes;
  int reps;
};

}  // namespace

int main(int argc, char** argv) {
  CLI::App app{
      "Build benchmark: MB/s of input per brick size, beside the raw read bandwidth of the same\n"
      "input, tree/raw size, overhead and peak memory. Prints a table and writes CSV."};
  std::string data = "out/bench-data", csv = "out/bench/build.csv", bin_dir;
  int reps = 3, dim = 512;
  bool big = false, fsync = false;
  app.add_option("--data", data, "folder for generated inputs (kept between runs)");
  app.add_option("--csv", csv, "CSV output");
  app.add_option("--reps", reps, "repetitions per configuration (median reported)");
  app.add_option("--dim", dim, "edge of the dense and sparse float32 volumes");
  app.add_flag("--big", big, "also the 2048^3 uint8 volume (8 GiB on disk)");
  app.add_flag("--fsync", fsync, "fsync output files (default off: measures the builder, not the disk)");
  app.add_option("--bin", bin_dir, "folder with bt-build (default: beside this program)");
  return bt::tool::run("bt-bench-build", app, argc, argv, [&]() -> int {
    if (bin_dir.empty()) bin_dir = fs::canonical("/proc/self/exe").parent_path().string();
    const std::string builder = bin_dir + "/bt-build";
    fs::create_directories(data);
    fs::create_directories(fs::path(csv).parent_path().empty() ? "." : fs::path(csv).parent_path());
    const int64_t d = dim;
    std::vector<Input> inputs = {
        {"dense" + std::to_string(d), "", bt::SynthKind::Turbulence, {d, d, d}, bt::DType::Float32, {2, 4, 8, 16}, reps},
        {"sparse" + std::to_string(d), "", bt::SynthKind::Sparse, {d, d, d}, bt::DType::Float32, {2, 4, 8, 16}, reps},
    };
    if (big) inputs.push_back({"dense2048u8", "", bt::SynthKind::Turbulence, {2048, 2048, 2048}, bt::DType::UInt8, {4, 16}, 1});
    for (auto& in : inputs) {
      in.path = data + "/" + in.name + "_" + std::string(bt::dtype_name(in.type)) + ".raw";
      if (!fs::exists(in.path) || !fs::exists(bt::sidecar_path_for(in.path))) {
        std::fprintf(stderr, "generating %s\n", in.path.c_str());
        bt::tool::ProgressBar bar("generating");
        bt::write_synth_raw(in.path, in.kind, in.dims, in.type, 1, [&](uint64_t a, uint64_t b) { bar.update(a, b); });
      }
    }
    char host[256] = {0};
    gethostname(host, sizeof host - 1);
    const std::string machine = std::string(host) + " " + std::to_string(std::thread::hardware_concurrency()) + " cores";
    const std::string rev = git_rev();
    std::ofstream out(csv);
    out << "git_rev,machine,volume,dtype,dims,raw_bytes,brick_size,depth,workers,rep,seconds,input_MBps,"
           "read_MBps,build_over_read,write_MBps,io_bound_MBps,build_over_io,tree_bytes,tree_over_raw,overhead,maxrss_MiB,"
           "fsync\n";
    std::printf("%-12s %3s %2s %7s %10s %9s %9s %8s %9s %9s %9s %8s\n", "volume", "N", "j", "s", "build MB/s", "read MB/s",
                "write MB/s", "io MB/s", "build/io", "tree/raw", "overhead", "rss MiB");
    for (const auto& in : inputs) {
      read_bandwidth(in.path);  // warm the page cache
      const uint64_t raw_bytes = uint64_t(in.dims[0]) * in.dims[1] * in.dims[2] * bt::dtype_size(in.type);
      struct Config {
        uint32_t n;
        int workers;
      };
      std::vector<Config> configs;
      for (uint32_t n : in.sizes) configs.push_back({n, 2});
      configs.push_back({4, 1});  // the 1 vs 2 worker speed-up
      std::map<std::pair<uint32_t, int>, std::vector<double>> secs, reads, writes;
      std::map<std::pair<uint32_t, int>, long> rss;
      std::map<std::pair<uint32_t, int>, bt::ForestSizes> sizes;
      std::map<std::pair<uint32_t, int>, uint32_t> depths;
      const std::string forest = data + "/bench.btf";
      for (int r = 0; r < in.reps; ++r)
        for (const auto& c : configs) {  // alternate configurations within each repetition
          bt::throw_if_interrupted();
          const double rb = read_bandwidth(in.path);
          const auto prev = sizes.find({c.n, c.workers});
          const double wb =
              write_bandwidth(data + "/write-probe.bin", prev != sizes.end() ? prev->second.tree : raw_bytes, fsync);
          std::vector<std::string> args = {
              builder, in.path, "-o", forest, "-N", std::to_string(c.n), "-j", std::to_string(c.workers), "--force", "-q"};
          if (!fsync) args.push_back("--no-fsync");
          const Run run = run_child(args);
          bt::Forest f = bt::Forest::open(forest);
          const auto sz = bt::forest_sizes(f);
          const auto key = std::make_pair(c.n, c.workers);
          secs[key].push_back(run.seconds);
          reads[key].push_back(rb);
          writes[key].push_back(wb);
          rss[key] = std::max(rss[key], run.maxrss_kib);
          sizes[key] = sz;
          depths[key] = f.meta().depth;
          const double mbps = double(raw_bytes) / 1e6 / run.seconds;
          // Input MB/s if the build did nothing but read its input and write its output.
          const double io = double(raw_bytes) / 1e6 / (double(raw_bytes) / 1e6 / rb + double(sz.tree) / 1e6 / wb);
          out << rev << ",\"" << machine << "\"," << in.name << "," << bt::dtype_name(in.type) << "," << in.dims[0] << "x"
              << in.dims[1] << "x" << in.dims[2] << "," << raw_bytes << "," << c.n << "," << f.meta().depth << "," << c.workers
              << "," << r << "," << run.seconds << "," << mbps << "," << rb << "," << mbps / rb << "," << wb << "," << io << ","
              << mbps / io << "," << sz.tree << "," << sz.ratio() << "," << sz.overhead() << "," << run.maxrss_kib / 1024.0 << ","
              << (fsync ? 1 : 0) << "\n";
          out.flush();
        }
      for (const auto& c : configs) {
        const auto key = std::make_pair(c.n, c.workers);
        const double s = median(secs[key]), rb = median(reads[key]), wb = median(writes[key]);
        const double mbps = double(raw_bytes) / 1e6 / s;
        const double io = double(raw_bytes) / 1e6 / (double(raw_bytes) / 1e6 / rb + double(sizes[key].tree) / 1e6 / wb);
        std::printf("%-12s %3u %2d %7.3f %10.1f %9.1f %9.1f %8.1f %9.3f %9.4f %9.4f %8.0f\n", in.name.c_str(), c.n, c.workers, s,
                    mbps, rb, wb, io, mbps / io, sizes[key].ratio(), sizes[key].overhead(), double(rss[key]) / 1024.0);
      }
      const double s1 = median(secs[{4, 1}]), s2 = median(secs[{4, 2}]);
      std::printf("%-14s speed-up N=4, 2 workers vs 1: %.2fx\n", in.name.c_str(), s1 / s2);
      std::error_code ec;
      fs::remove_all(forest, ec);
    }
    std::printf("CSV: %s (git %s, %s)\n", csv.c_str(), rev.c_str(), machine.c_str());
    return 0;
  });
}
