// SPDX-License-Identifier: Apache-2.0
#pragma once
// bt-render's command line apart from the rendering: its options (add_render_options) and the
// scene they describe (scene_from_cli): from --scene or the data's defaults, with the options'
// overrides applied and checked.
#include <CLI/CLI.hpp>
#include <cmath>
#include <string>
#include <vector>

#include "forest.h"
#include "scene.h"

namespace bt::tool {

struct RenderCli {
  std::string input, output, scene_path, tf_path, save_scene;
  int width = 512, height = 512;
  float step = 0, lod = -1;
  bool cpu = false, no_shading = false, no_culling = false, gold = false, ortho = false;
  bool level_step = false, fixed_step = false;
  float adaptive = -1;
  std::vector<float> eye, center, up, background;
  float fov = 0;
  std::string gradient, mode;
  double iso = std::nan("");
  double nan_value = 0;
  CLI::Option* nan_opt = nullptr;  // given: replace NaN/Inf voxels of a raw input by nan_value
  std::vector<double> crop, crop_world;
  bool crop_invert = false;
  std::string device;
  bool validation = false, staging = false;
  std::string budget_s, strategy_s = "level";
  int frames = 0;
  double time_budget = 0;
  bool stats = false, preload = false, until_converged = false;
  std::string stats_csv, save_frames;
  int accumulate = 0, orbit = 0, repeat = 0;
};

void add_render_options(CLI::App& app, RenderCli& c);

// `data`: the forest's metadata, or a raw input's range and histogram (the default TF, presets'
// windows, the default isosurface value).
Scene scene_from_cli(const RenderCli& c, const CLI::App& app, const VolumeFrame& frame, const ForestMeta& data);

}  // namespace bt::tool
