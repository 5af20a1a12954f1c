// SPDX-License-Identifier: Apache-2.0
#include "module.h"

#include <dlfcn.h>
#include <unistd.h>

#include <cstdlib>
#include <filesystem>
#include <mutex>
#include <vector>

#include "errors.h"

namespace bt {
namespace {
constexpr const char* kModule = "libbt_formats.so";

// Where to look: $BT_MODULE_DIR alone when set; else beside the executable, ../lib/bricktree
// from it (an installed layout), and the build's own output folder.
std::vector<std::filesystem::path> candidates() {
  std::vector<std::filesystem::path> dirs;
  if (const char* d = std::getenv("BT_MODULE_DIR"); d && *d) return {std::filesystem::path(d)};
  std::error_code ec;
  const std::filesystem::path exe = std::filesystem::read_symlink("/proc/self/exe", ec);
  if (!ec) {
    dirs.push_back(exe.parent_path());
    dirs.push_back(exe.parent_path().parent_path() / "lib" / "bricktree");
  }
#ifdef BT_MODULE_BUILD_DIR
  dirs.emplace_back(BT_MODULE_BUILD_DIR);
#endif
  return dirs;
}

void* load(const std::string& what) {
  static std::mutex m;
  static void* handle = nullptr;
  static std::string failure;
  std::lock_guard<std::mutex> lock(m);
  if (handle) return handle;
  if (failure.empty()) {
    std::string tried;
    for (const auto& dir : candidates()) {
      const std::filesystem::path p = dir / kModule;
      std::error_code ec;
      if (!std::filesystem::exists(p, ec)) continue;
      if ((handle = dlopen(p.c_str(), RTLD_NOW | RTLD_LOCAL))) return handle;
      failure = p.string() + ": " + dlerror();
      break;
    }
    if (failure.empty()) {
      for (const auto& dir : candidates()) tried += (tried.empty() ? "" : ", ") + dir.string();
      failure = std::string(kModule) + " not found (looked in " + tried + "; BT_MODULE_DIR names another folder)";
    }
  }
  fail(what, "needs the formats module (OpenImageIO, HDF5): " + failure);
}
}  // namespace

void* module_symbol(const char* name, const std::string& what) {
  void* h = load(what);
  void* f = dlsym(h, name);
  if (!f) fail(what, std::string("the formats module has no ") + name + " (a module from another build?)");
  return f;
}

}  // namespace bt
