// SPDX-License-Identifier: Apache-2.0
// bt-build: raw volume -> Bricktree forest.
#include <malloc.h>

#include <csignal>
#include <cstdlib>
#include <memory>
#include <cstdio>
#include <filesystem>

#include "builder.h"
#include "mpi_group.h"
#include "open_volume.h"
#include "raw_volume.h"
#include "tool_main.h"

int main(int argc, char** argv) {
  // Under mpirun the ranks share the build (tools/mpi_group.h); alone, this is nullptr.
  const std::unique_ptr<bt::tool::MpiGroup> world = bt::tool::mpi_world(&argc, &argv);
  CLI::App app{
      "Build a Bricktree forest from a volume: NRRD (.nrrd/.nhdr), MetaImage (.mhd/.mha), NIfTI-1\n"
      "(.nii/.nii.gz), TIFF (multi-page .tif or a folder of pages), HDF5 (FILE.h5:/dataset), or headerless\n"
      "raw (x fastest, then y, then z) described by --dims/--type, a JSON sidecar (INPUT.json by default)\n"
      "or a NAME_XxYxZ_TYPE.raw file name."};
  std::string input, output, sidecar, type, out_type, memory;
  std::vector<int64_t> dims;
  std::vector<double> spacing, origin;
  bt::BuildOptions o;
  double nan_value = 0;
  bool big_endian = false, no_fsync = false, quiet = false;
  app.add_option("input", input, "input volume (file, TIFF folder, or FILE.h5:/dataset)")->required();
  app.add_option("-o,--output", output, "output forest folder")->required();
  app.add_option("--dims", dims, "X Y Z voxels")->expected(3);
  app.add_option("--type", type, "input type: uint8 uint16 int16 float32 float64");
  app.add_option("--sidecar", sidecar, "JSON sidecar with dims, dtype, spacing, byte_order");
  app.add_flag("--big-endian", big_endian, "input is big-endian");
  app.add_option("--spacing", spacing, "voxel spacing X Y Z (overrides the file's)")->expected(3);
  app.add_option("--origin", origin, "world position of voxel (0,0,0) (overrides the file's)")->expected(3);
  app.add_option("-N,--brick-size", o.brick_size, "brick size N: 2, 4, 8 or 16 (4 for sparse data, 16 for dense)");
  app.add_option("-D,--depth", o.depth, "tree depth (default: largest with N^D <= 256, no deeper than the volume needs)");
  app.add_option("-t,--threshold", o.threshold, "collapse threshold (0 = lossless; > 0: error <= t)");
  app.add_option("--out-type", out_type, "stored type (default: input type; float64 -> float32)");
  app.add_option("-j,--workers", o.workers, "worker threads (default: all cores)");
  app.add_option("--memory", memory, "peak memory bound, e.g. 2G (default: a quarter of RAM)");
  auto* nan_opt = app.add_option("--nan-value", nan_value, "replace NaN/Inf input by this value (default: reject)");
  app.add_flag("--force", o.force, "replace an existing output forest");
  app.add_flag("--no-fsync", no_fsync, "do not fsync output files (faster, unsafe on power loss)");
  app.add_flag("-q,--quiet", quiet, "no progress and no summary");
  app.footer(bt::tool::have_mpi()
                 ? "MPI: yes. Under `mpirun -n K` the K ranks share the trees of one build into the same output on a shared\n"
                   "filesystem (each reads only its slabs of the input); the forest equals a one-process build byte for byte."
                 : "MPI: no (built without it: install libopenmpi-dev and rebuild for `mpirun -n K bt-build`).");

  return bt::tool::run("bt-build", app, argc, argv, [&]() -> int {
    std::signal(SIGXFSZ, SIG_IGN);  // a file size limit becomes a write error, not a kill
    // Rank 0 speaks for the build (its progress is its own share); the others stay quiet.
    if (world && world->rank() != 0) quiet = true;
    // Tree images and statistics are tens of MiB, allocated and freed per tree on several threads.
    // A fixed mmap threshold returns them to the system at once instead of letting glibc's
    // per-thread arenas keep them, which kept peak RSS ~60% above the builder's memory bound.
    mallopt(M_MMAP_THRESHOLD, 1 << 20);
    const bool have_cli = !dims.empty() || !type.empty() || big_endian;
    std::unique_ptr<bt::VolumeReader> reader;
    bt::tool::ProgressBar inflate_bar("inflating");
    if (have_cli || !sidecar.empty()) {
      // A headerless raw file described on the command line or by a named sidecar.
      if (!std::filesystem::exists(input)) throw bt::Error(input + ": no such file");
      bt::RawDesc d;
      d.path = input;
      if (!sidecar.empty()) bt::read_sidecar(sidecar, d);
      else if (dims.empty() || type.empty())
        throw bt::Error(input + ": dims and type unknown: give both --dims X Y Z and --type T");
      if (!dims.empty()) d.dims = {dims[0], dims[1], dims[2]};
      if (!type.empty()) {
        auto t = bt::parse_dtype(type);
        if (!t) throw bt::Error("--type: unknown type '" + type + "' (uint8, uint16, int16, float32, float64)");
        d.dtype = *t;
      }
      if (big_endian) d.big_endian = true;
      reader = bt::open_raw(d);
    } else {
      bt::ReaderHints hints;
      if (!quiet) hints.progress = [&](uint64_t a, uint64_t b) { inflate_bar.update(a, b); };
      reader = bt::open_volume(input, hints);
      if (!quiet) {
        const auto& d = reader->desc();
        std::printf("bt-build: %s: %lld x %lld x %lld %s, %s; spacing %g %g %g, origin %g %g %g\n", input.c_str(),
                    (long long)d.dims[0], (long long)d.dims[1], (long long)d.dims[2],
                    std::string(bt::dtype_name(d.dtype)).c_str(), reader->format().c_str(), d.spacing[0], d.spacing[1],
                    d.spacing[2], d.origin[0], d.origin[1], d.origin[2]);
      }
    }
    if (!spacing.empty()) reader->set_spacing({spacing[0], spacing[1], spacing[2]});
    if (!origin.empty()) reader->set_origin({origin[0], origin[1], origin[2]});
    if (!out_type.empty()) {
      auto t = bt::parse_dtype(out_type);
      if (!t) throw bt::Error("--out-type: unknown type '" + out_type + "'");
      o.out_type = *t;
    }
    if (!memory.empty()) o.memory_limit = bt::tool::parse_size("--memory", memory);
    o.group = world.get();
    // What this build reads, besides the volume the reader names: never to be replaced or
    // written into (the output is checked against them before the build starts).
    o.inputs.push_back(input.substr(0, input.find(".h5:") != std::string::npos ? input.find(".h5:") + 3 : input.size()));
    o.inputs.push_back(sidecar.empty() ? bt::sidecar_path_for(input) : sidecar);
    // Fault injection for the tests: this rank dies as if killed once it has written a tree.
    if (const char* k = std::getenv("BT_TEST_KILL_RANK"); k && world && std::atoi(k) == world->rank())
      o.tree_done = [](const bt::TreeInfo&) { std::raise(SIGKILL); };
    if (nan_opt->count()) o.nan_value = nan_value;
    o.fsync = !no_fsync;
    bt::tool::ProgressBar bar("building");
    if (!quiet) {
      o.progress = [&](uint64_t a, uint64_t b) { bar.update(a, b); };
      o.log = [](const std::string& s) { std::fprintf(stderr, "bt-build: %s\n", s.c_str()); };
    }
    bt::BuildReport r = bt::build_forest(*reader, output, o);
    if (!quiet) {
      const auto& m = r.meta;
      std::printf("bt-build: %s -> %s\n", input.c_str(), output.c_str());
      std::printf("  dims %lld x %lld x %lld %s -> %s, N=%u D=%u, %d trees, %llu value bricks, %llu index bricks\n",
                  (long long)m.dims[0], (long long)m.dims[1], (long long)m.dims[2],
                  std::string(bt::dtype_name(m.source_dtype)).c_str(), std::string(bt::dtype_name(m.dtype)).c_str(), m.brick_size,
                  m.depth, m.num_trees(), (unsigned long long)m.num_value_bricks, (unsigned long long)m.num_index_bricks);
      std::printf("  %.3f s, %.1f MB/s of input, tree/raw size %.4f, %d workers, peak-memory bound %.0f MiB%s\n", r.seconds,
                  double(r.input_bytes) / 1e6 / r.seconds, double(m.tree_bytes) / double(r.input_bytes), r.workers,
                  double(r.memory_estimate) / 1048576.0,
                  world ? (", each of " + std::to_string(world->size()) + " MPI ranks").c_str() : "");
      if (r.clamped)
        std::printf("  warning: %llu voxels clamped to the range of %s\n", (unsigned long long)r.clamped,
                    std::string(bt::dtype_name(m.dtype)).c_str());
      if (r.uniform_trees)
        std::printf("  %llu of %d trees lay in holes of the sparse input: made without reading them\n",
                    (unsigned long long)r.uniform_trees, m.num_trees());
      if (r.replaced) std::printf("  %llu NaN/Inf voxels replaced by %g\n", (unsigned long long)r.replaced, nan_value);
    }
    return 0;
  });
}
