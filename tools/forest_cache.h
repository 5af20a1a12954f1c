// SPDX-License-Identifier: Apache-2.0
#pragma once
// A forest for any input the readers take: the input itself when it is a forest folder, else a
// lossless forest built once into a cache folder and reused while the input is unchanged (same
// absolute path, size and modification time). bt-view opens raw, NRRD, NIfTI, ... this way, and
// builds in the background while it shows the forest growing (viewer/live_build.h).
#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <string>

#include "builder.h"
#include "errors.h"
#include "forest.h"
#include "output_guard.h"
#include "open_volume.h"
#include "tool_main.h"

namespace bt::tool {

inline std::string default_cache_dir() {
  if (const char* d = std::getenv("BT_CACHE_DIR"); d && *d) return d;
  if (const char* x = std::getenv("XDG_CACHE_HOME"); x && *x) return std::string(x) + "/bricktree";
  if (const char* h = std::getenv("HOME"); h && *h) return std::string(h) + "/.cache/bricktree";
  return "/tmp/bricktree-cache";
}

// FNV-1a of what identifies the input's content cheaply.
inline std::string input_key(const std::string& input) {
  namespace fs = std::filesystem;
  std::error_code ec;
  const fs::path abs = fs::absolute(input, ec);
  uint64_t size = 0;
  if (fs::is_regular_file(input, ec)) size = fs::file_size(input, ec);
  else
    for (const auto& e : fs::directory_iterator(input, ec)) size += e.is_regular_file(ec) ? e.file_size(ec) : 0;
  const auto mtime = fs::last_write_time(input, ec).time_since_epoch().count();
  const std::string id = abs.string() + "|" + std::to_string(size) + "|" + std::to_string(mtime);
  uint64_t h = 1469598103934665603ull;
  for (unsigned char c : id) h = (h ^ c) * 1099511628211ull;
  char hex[17];
  std::snprintf(hex, sizeof hex, "%016llx", static_cast<unsigned long long>(h));
  return hex;
}

// Where the forest of a non-forest `input` is cached, and whether a valid one is there already
// (a damaged one is removed). `spec` may name a dataset inside a file (FILE.h5:/dataset).
struct CacheEntry {
  std::string spec, out;
  bool ready = false;
};

inline CacheEntry cache_entry(const std::string& input, const std::string& cache_dir) {
  namespace fs = std::filesystem;
  CacheEntry e;
  e.spec = input;
  std::string file = input;
  for (const char* ext : {".h5:", ".hdf5:", ".he5:"})
    if (const size_t at = input.find(ext); at != std::string::npos && !fs::exists(input)) {
      file = input.substr(0, at + std::string(ext).size() - 1);
      break;
    }
  if (!fs::exists(file)) fail(file, "no such file or folder");
  const std::string stem = fs::path(file).filename().string();
  e.out =
      (fs::path(cache_dir) / (stem + "-" + input_key(file) + (input != file ? "-" + input_key(input) : "") + ".btf")).string();
  std::error_code ec;
  if (fs::exists(fs::path(e.out) / "forest.json", ec)) {
    try {
      Forest::open(e.out);
      e.ready = true;
    } catch (const Error&) {
      // Damaged: built again, after removing only the forest's own files (anything else put
      // there stays, and the build then says the folder is not a forest).
      remove_forest_files(e.out, "a forest");
    }
  }
  if (!e.ready) {
    fs::create_directories(cache_dir, ec);
    if (ec) fail(cache_dir, "cannot create the cache folder (" + ec.message() + ")");
  }
  return e;
}

// The input's reader, its inflating (gzip) shown with a progress bar.
inline std::unique_ptr<VolumeReader> open_for_cache(const CacheEntry& e) {
  ProgressBar inflate("inflating");
  ReaderHints hints;
  hints.progress = [&](uint64_t a, uint64_t b) { inflate.update(a, b); };
  return open_volume(e.spec, hints);
}

inline std::string describe_input(const CacheEntry& e, const VolumeReader& r) {
  const auto& d = r.desc();
  return e.spec + " (" + std::to_string(d.dims[0]) + " x " + std::to_string(d.dims[1]) + " x " + std::to_string(d.dims[2]) + " " +
         std::string(dtype_name(d.dtype)) + ", " + r.format() + ")";
}

// The forest folder to open for `input`; builds it into `cache_dir` first when needed. `say`
// gets one line about what happened.
template <class Say>
std::string forest_for(const std::string& input, const std::string& cache_dir, uint32_t brick_size, Say&& say) {
  if (is_forest_folder(input)) return input;
  const CacheEntry e = cache_entry(input, cache_dir);
  if (e.ready) {
    say("using the forest built earlier: " + e.out);
    return e.out;
  }
  const auto reader = open_for_cache(e);
  say("building a lossless forest of " + describe_input(e, *reader) + " into " + e.out);
  ProgressBar bar("building");
  BuildOptions o;
  o.brick_size = brick_size;
  o.progress = [&](uint64_t a, uint64_t b) { bar.update(a, b); };
  const BuildReport r = build_forest(*reader, e.out, o);
  say("built in " + std::to_string(r.seconds) + " s");
  return e.out;
}

}  // namespace bt::tool
