// SPDX-License-Identifier: Apache-2.0
// bt-render's options and the scene they describe (render_cli.h).
#include "render_cli.h"

#include <algorithm>
#include <cmath>

#include "errors.h"
#include "mpi_group.h"
#include "tool_main.h"

namespace bt::tool {

void add_render_options(CLI::App& app, RenderCli& c) {
  app.add_option("input", c.input, "forest folder, or raw volume (.raw with .json sidecar)")->required();
  app.add_option("-o,--output", c.output, "image to write (.png or .exr)")->required();
  app.add_option("--scene", c.scene_path, "scene JSON (camera, transfer function, params)");
  app.add_option("--tf", c.tf_path,
                 "transfer function: a JSON file (ours or a ParaView preset) or a bundled preset's name (overrides the scene's)");
  app.add_option("--size", c.width,
                 "image width (with --scene: overrides the scene's, keeping its aspect unless --height is given)")
      ->check(CLI::Range(1, 16384));
  app.add_option("--height", c.height, "image height (default: width; with --scene: overrides the scene's)")
      ->check(CLI::Range(1, 16384));
  app.add_option("--step", c.step, "step in voxels (default 0.5)")->check([](const std::string& v) {
    try {
      const double x = std::stod(v);
      if (std::isfinite(x) && x > 0) return std::string();
    } catch (const std::exception&) {}
    return "--step must be a positive number, not '" + v + "'";
  });
  app.add_option("--lod-pixels", c.lod, "level of detail: stop at bricks smaller than this on screen (0: off)")
      ->check([](const std::string& v) {
        try {
          const double x = std::stod(v);
          if (std::isfinite(x) && x >= 0) return std::string();
        } catch (const std::exception&) {}
        return "--lod-pixels must be a number >= 0, not '" + v + "'";
      });
  app.add_flag("--level-step", c.level_step,
               "where a sample reads a coarse stand-in (a brick not yet streamed, a LOD cut), step at that level's cell size "
               "(the default; overrides a scene's \"level_step\": false)");
  app.add_flag("--fixed-step", c.fixed_step, "the fixed step everywhere, also in stand-ins (no level step)")
      ->excludes("--level-step");
  app.add_option("--adaptive", c.adaptive,
                 "adaptive step tolerance in [0, 1): in bricks whose values the TF keeps faint, take every 2nd to 8th "
                 "sample, as long as the samples left out could not add more opacity than this (DVR; 0: off)")
      ->check([](const std::string& v) {
        try {
          const double x = std::stod(v);
          if (std::isfinite(x) && x >= 0 && x < 1) return std::string();
        } catch (const std::exception&) {}
        return "--adaptive must be a tolerance in [0, 1), not '" + v + "'";
      });
  app.add_flag("--orthographic", c.ortho, "orthographic default camera");
  app.add_option("--eye", c.eye, "camera position X Y Z in world coordinates (overrides the scene's)")->expected(3);
  app.add_option("--center", c.center, "point the camera looks at, X Y Z in world coordinates")->expected(3);
  app.add_option("--up", c.up, "camera up direction X Y Z")->expected(3);
  app.add_option("--fov", c.fov, "vertical field of view in degrees (perspective)")->check(CLI::Range(1.0, 179.0));
  app.add_option("--background", c.background, "background colour R G B, linear, 0 to 1 (default black)")->expected(3);
  app.add_flag("--no-shading", c.no_shading, "no gradient shading");
  app.add_option("--gradient", c.gradient,
                 "shading's gradient: central (differences, 24 more fetches a sample; the default), forward (12) or analytic "
                 "(the trilinear cell's own, no more fetches)")
      ->check(CLI::IsMember({"central", "forward", "analytic"}));
  app.add_flag("--no-culling", c.no_culling, "no empty-space skipping");
  app.add_option("--mode", c.mode, "dvr (direct volume rendering), mip (maximum intensity) or iso (isosurface)")
      ->check(CLI::IsMember({"dvr", "mip", "iso"}));
  c.nan_opt = app.add_option("--nan-value", c.nan_value,
                             "raw input: replace NaN/Inf voxels by this value (default: refuse them, as bt-build does)");
  app.add_option("--iso", c.iso, "isosurface value (default: the middle of the data's range)");
  app.add_option("--crop", c.crop, "render only the box X0 Y0 Z0 X1 Y1 Z1, in voxels (inclusive)")->expected(6);
  app.add_option("--crop-world", c.crop_world, "the crop box in world coordinates")->expected(6)->excludes("--crop");
  app.add_flag("--crop-invert", c.crop_invert, "render everything but the crop box");
  app.add_flag("--gold", c.gold, "gold reference: dense volume, no LOD, no level step, central differences, step / 4");
  app.add_flag("--cpu", c.cpu, "use the CPU reference renderer instead of Vulkan");
  app.add_option("--device", c.device, "Vulkan device: index or name substring (default: a CPU device, lavapipe)");
  app.add_flag("--validation", c.validation, "enable the Khronos validation layer");
  app.add_flag("--staging", c.staging,
               "upload bricks through a staging ring (automatic where device memory is not host-visible)");
  app.add_option("--save-scene", c.save_scene, "write the scene used to this JSON file");
  app.add_option("--budget", c.budget_s,
                 "brick pool budget, e.g. 512M (default: a quarter of RAM, at most one texel view of values (1 GiB on lavapipe) "
                 "and the forest)");
  app.add_option("--strategy", c.strategy_s, "streaming order: level (coarse to fine), brick (request order), tree")
      ->check(CLI::IsMember({"level", "brick", "tree"}));
  auto* frames_opt = app.add_option("--frames", c.frames, "stop after this many frames (default: when converged)")
                         ->check(CLI::Range(1, 1000000));
  app.add_flag("--until-converged", c.until_converged, "stream until nothing is pending (the default; says so in scripts)")
      ->excludes(frames_opt);
  app.add_option("--time-budget", c.time_budget, "stop streaming after this many seconds")->check(CLI::PositiveNumber);
  app.add_option("--stats", c.stats_csv,
                 "print one line of streaming statistics per frame; with a FILE.csv, also write them there, one row per frame")
      ->expected(0, 1);
  app.add_flag("--preload", c.preload, "load every brick before the first frame instead of streaming");
  app.add_option("--save-frames", c.save_frames,
                 "also write every streamed frame to this folder, with frames.csv (frame, seconds)");
  app.add_option("--repeat", c.repeat,
                 "benchmarks: render the finished frame this many times more (not streamed: --preload, a raw input or --cpu) and "
                 "print their frame times, which leave out what only the first frame pays (shader compilation)")
      ->check(CLI::Range(1, 100000));
  app.add_option("--orbit", c.orbit,
                 "turntable: K views in equal steps around the volume, written as OUTPUT_0001.png ... (streaming carries on "
                 "between views)")
      ->check(CLI::Range(1, 100000));
  app.add_option("--accumulate", c.accumulate, "average this many jittered frames once streaming has settled")
      ->check(CLI::Range(1, 100000));
  app.footer(bt::tool::have_mpi()
                 ? "MPI: yes. Under `mpirun -n K` each rank streams and renders one slab of the forest's trees and rank 0\n"
                   "composites the partial images front to back and writes the image (DVR only)."
                 : "MPI: no (built without it).");
}

Scene scene_from_cli(const RenderCli& c, const CLI::App& app, const VolumeFrame& frame, const ForestMeta& data) {
  bt::Scene scene;
  if (!c.scene_path.empty()) {
    scene = bt::load_scene(c.scene_path);
  } else {
    scene.camera = bt::default_camera(frame, c.width, c.height);
    scene.camera.orthographic = c.ortho;
    scene.tf = bt::default_transfer_function(data);
  }
  if (!c.tf_path.empty()) scene.tf = bt::load_transfer_function(c.tf_path);
  bt::resolve_window(scene.tf, data);  // presets' data-relative windows
  const auto vec3_of = [](const char* what, const std::vector<float>& v) {
    for (float x : v)
      if (!std::isfinite(x)) throw bt::Error(std::string(what) + ": coordinates must be finite numbers");
    return glm::vec3(v[0], v[1], v[2]);
  };
  if (!c.eye.empty()) scene.camera.eye = vec3_of("--eye", c.eye);
  if (!c.center.empty()) scene.camera.center = vec3_of("--center", c.center);
  if (!c.up.empty()) scene.camera.up = vec3_of("--up", c.up);
  if (c.fov > 0) scene.camera.fov_y = c.fov;
  {
    const glm::vec3 d = scene.camera.center - scene.camera.eye;
    if (!(glm::dot(d, d) > 0)) throw bt::Error("--eye and --center must differ");
    const glm::vec3 side = glm::cross(d, scene.camera.up);
    if (!(glm::dot(side, side) > 0)) throw bt::Error("--up must not be parallel to the view direction");
  }
  if (!c.background.empty()) {
    const glm::vec3 b = vec3_of("--background", c.background);
    if (glm::any(glm::lessThan(b, glm::vec3(0))) || glm::any(glm::greaterThan(b, glm::vec3(1))))
      throw bt::Error("--background: components must lie in [0, 1]");
    scene.params.background = b;
  }
  if (c.step > 0) scene.params.step = c.step;
  if (c.lod >= 0) scene.params.lod_pixels = c.lod;
  if (c.level_step || c.fixed_step) scene.params.level_step = c.level_step;
  if (c.adaptive >= 0) scene.params.adaptive = c.adaptive;
  if (c.no_shading) scene.params.shading.enabled = false;
  if (!c.gradient.empty()) bt::parse_gradient(c.gradient, scene.params.shading.gradient);
  if (c.no_culling) scene.params.culling = false;
  if (!c.mode.empty()) bt::parse_mode(c.mode, scene.params.mode);
  if (!c.crop.empty() || !c.crop_world.empty()) {
    auto& box = scene.params.crop;
    const bool world = c.crop.empty();
    const auto& b = world ? c.crop_world : c.crop;
    for (double x : b)
      if (!std::isfinite(x)) throw bt::Error("--crop: corners must be finite numbers");
    glm::vec3 lo{float(b[0]), float(b[1]), float(b[2])}, hi{float(b[3]), float(b[4]), float(b[5])};
    if (world) lo = frame.to_voxel(lo), hi = frame.to_voxel(hi);
    box.enabled = true;
    box.lo = glm::min(lo, hi);
    box.hi = glm::max(lo, hi);
  }
  if (c.crop_invert) {
    if (!scene.params.crop.enabled) throw bt::Error("--crop-invert needs --crop or --crop-world (or a scene with a crop box)");
    scene.params.crop.invert = true;
  }
  if (!std::isnan(c.iso)) {
    if (!std::isfinite(c.iso)) throw bt::Error("--iso must be a finite number");
    scene.params.iso_value = float(c.iso);
  } else if (!c.mode.empty() && scene.params.mode == bt::RenderMode::Iso && c.scene_path.empty()) {
    scene.params.iso_value = 0.5f * (float(data.value_min) + float(data.value_max));
  }
  // --size / --height override a scene's image size; --size alone keeps the scene's aspect.
  if (!c.scene_path.empty() && app.get_option("--size")->count()) {
    const int w0 = scene.camera.width, h0 = scene.camera.height;
    scene.camera.width = c.width;
    scene.camera.height = app.get_option("--height")->count()
                              ? c.height
                              : std::clamp(int(std::lround(double(c.width) * double(h0) / double(w0))), 1, 16384);
  } else if (!c.scene_path.empty() && app.get_option("--height")->count()) {
    scene.camera.height = c.height;
  }
  bt::check_scene(scene, c.scene_path.empty() ? "the scene" : c.scene_path);
  return scene;
}

}  // namespace bt::tool
