// SPDX-License-Identifier: Apache-2.0
#include "view_cli.h"

#include <algorithm>
#include <filesystem>

#include "errors.h"
#include "forest_cache.h"

namespace bt::view {

void add_view_options(CLI::App& app, ViewCli& c) {
  app.add_option("input", c.input, "forest folder, or any volume bt-build reads (built once into --cache, then reused)")
      ->required();
  c.cache_dir = bt::tool::default_cache_dir();
  app.add_option("--cache", c.cache_dir,
                 "where forests built from other inputs are kept (default $BT_CACHE_DIR, else ~/.cache/bricktree)");
  app.add_option("-N,--brick-size", c.cache_n, "brick size of a forest built from another input")
      ->check(CLI::IsMember({2u, 4u, 8u, 16u}));
  app.add_flag(
      "--build-first", c.build_first,
      "build another input's forest before opening the window (default: in the background, showing each tree as it is built)");
  app.add_option("--scene", c.scene_path, "scene JSON to start from (camera, transfer function, params)");
  app.add_option("--tf", c.tf_path, "transfer function JSON (overrides the scene's)");
  app.add_option("--tf-dir", c.tf_dir, "folder of transfer-function JSON files that P cycles through");
  app.add_option("--size", c.width, "window width")->check(CLI::Range(16, 8192));
  app.add_option("--height", c.height, "window height")->check(CLI::Range(16, 8192));
  app.add_option("--budget", c.budget_s,
                 "brick pool budget, e.g. 512M (default: a quarter of RAM, at most one texel view of values (1 GiB on lavapipe) "
                 "and the forest)");
  app.add_option("--strategy", c.strategy_s, "streaming order: level, brick, tree")
      ->check(CLI::IsMember({"level", "brick", "tree"}));
  app.add_option("--device", c.device, "Vulkan device for rendering and presenting: index or name substring (default: lavapipe)");
  app.add_flag("--validation", c.validation, "enable the Khronos validation layer (a message makes the exit status 1)");
  app.add_option("--accumulate", c.accumulate, "jittered frames averaged while the view is still (0: off)")
      ->check(CLI::Range(0, 100000));
  app.add_option("--motion-ms", c.motion_ms,
                 "target render time of a frame while the camera moves (default 80: with presenting, 10 frames/s on screen)")
      ->check(CLI::Range(5.0, 10000.0));
  app.add_option("--motion-step", c.motion_step, "step size multiplier while the camera moves (1: the still step)")
      ->check(CLI::Range(1.0, 64.0));
  app.add_option("--motion-lod", c.motion_lod,
                 "level of detail while the camera moves, in pixels of the reduced image (0: the still view's)")
      ->check(CLI::Range(0.0, 64.0));
  app.add_option("--script", c.script_path, "camera script, one command per frame (tools/viewer/script.h)");
  app.add_option("--screenshot", c.shot_path, "screenshot file (.png); its scene is written beside it as .json");
  app.add_option("--screenshot-after", c.shot_after,
                 "take a screenshot K frames after the script has ended and streaming has settled")
      ->check(CLI::Range(1, 1000000));
  app.add_flag("--quit", c.quit, "quit after the --screenshot-after screenshot");
  app.add_option("--exit-after", c.exit_after, "close after this many seconds (benchmarks, demos)")->check(CLI::PositiveNumber);
  app.add_option("--bench", c.bench_csv, "write one CSV row per frame: time, frame ms, resolution scale, motion, bricks");
  app.add_flag("--stats", c.stats, "print one line per frame");
  app.add_flag("--no-ui", c.no_ui, "start with the panels hidden (F1 shows them)");
  app.add_option("--ui-screenshot", c.ui_shot_path,
                 "with --screenshot-after: also save the window as shown, panels included (.png)");
}

std::vector<std::string> check_view_options(const ViewCli& c) {
  if (c.quit && !c.shot_after) throw bt::Error("--quit needs --screenshot-after");
  if (!c.shot_path.empty() && std::filesystem::path(c.shot_path).extension() != ".png")
    throw bt::Error(c.shot_path + ": screenshots are .png");
  std::vector<std::string> tf_files;
  if (!c.tf_dir.empty()) {
    if (!std::filesystem::is_directory(c.tf_dir)) throw bt::Error(c.tf_dir + ": not a folder");
    for (const auto& e : std::filesystem::directory_iterator(c.tf_dir))
      if (e.path().extension() == ".json") tf_files.push_back(e.path().string());
    std::sort(tf_files.begin(), tf_files.end());
    if (tf_files.empty()) throw bt::Error(c.tf_dir + ": no .json transfer functions");
  }
  return tf_files;
}

}  // namespace bt::view
