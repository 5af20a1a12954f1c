// SPDX-License-Identifier: Apache-2.0
#pragma once
// bt-view's command line: its options, and the checks and lists made from them before a window
// opens.
#include <string>
#include <vector>

#include <CLI/CLI.hpp>

namespace bt::view {

struct ViewCli {
  std::string input, scene_path, tf_path, tf_dir, budget_s, strategy_s = "level", device, script_path, shot_path, bench_csv;
  std::string cache_dir, ui_shot_path;
  uint32_t cache_n = 4;
  int width = 1024, height = 768, accumulate = 16, shot_after = 0;
  double motion_ms = 80, exit_after = 0;
  float motion_step = 4.0f, motion_lod = 2.0f;
  bool validation = false, quit = false, stats = false, build_first = false, no_ui = false;
};

void add_view_options(CLI::App& app, ViewCli& c);
// Throws bt::Error for options that contradict each other; the sorted transfer functions of
// --tf-dir (none without it).
std::vector<std::string> check_view_options(const ViewCli& c);

}  // namespace bt::view
