// SPDX-License-Identifier: Apache-2.0
// bt-render: headless rendering of a forest (bricktree shader) or a raw volume (dense baseline
// shader) to PNG or EXR, through Vulkan (lavapipe here) or, with --cpu, the CPU reference.
// A forest streams into a brick pool from its roots, frame after frame, until it converges
// (or --frames / --time-budget say stop); the last frame is written.
#include <unistd.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <future>
#include <memory>
#include <optional>

#include "open_volume.h"
#include "dense_volume.h"
#include "file_io.h"
#include "forest.h"
#include "image.h"
#include "orbit.h"
#include "reference_renderer.h"
#include "mpi_group.h"
#include "scene.h"
#include "sort_last.h"
#include "streamer.h"
#include "output_guard.h"
#include "tool_main.h"
#include "trace.h"
#include "volume_scan.h"
#include "vulkan_renderer.h"

int main(int argc, char** argv) {
  // Under mpirun the ranks render slabs of trees, sort-last (docs/MPI.md); alone, nullptr.
  const std::unique_ptr<bt::tool::MpiGroup> world = bt::tool::mpi_world(&argc, &argv);
  CLI::App app{"Render a Bricktree forest (or a raw volume with its sidecar, dense) to PNG or EXR."};
  std::string input, output, scene_path, tf_path, save_scene;
  int width = 512, height = 512;
  float step = 0, lod = -1;
  bool cpu = false, no_shading = false, no_culling = false, gold = false, ortho = false;
  app.add_option("input", input, "forest folder, or raw volume (.raw with .json sidecar)")->required();
  app.add_option("-o,--output", output, "image to write (.png or .exr)")->required();
  app.add_option("--scene", scene_path, "scene JSON (camera, transfer function, params)");
  app.add_option("--tf", tf_path,
                 "transfer function: a JSON file (ours or a ParaView preset) or a bundled preset's name (overrides the scene's)");
  app.add_option("--size", width,
                 "image width (with --scene: overrides the scene's, keeping its aspect unless --height is given)")
      ->check(CLI::Range(1, 16384));
  app.add_option("--height", height, "image height (default: width; with --scene: overrides the scene's)")
      ->check(CLI::Range(1, 16384));
  app.add_option("--step", step, "step in voxels (default 0.5)")->check([](const std::string& v) {
    try {
      const double x = std::stod(v);
      if (std::isfinite(x) && x > 0) return std::string();
    } catch (const std::exception&) {}
    return "--step must be a positive number, not '" + v + "'";
  });
  app.add_option("--lod-pixels", lod, "level of detail: stop at bricks smaller than this on screen (0: off)")
      ->check([](const std::string& v) {
        try {
          const double x = std::stod(v);
          if (std::isfinite(x) && x >= 0) return std::string();
        } catch (const std::exception&) {}
        return "--lod-pixels must be a number >= 0, not '" + v + "'";
      });
  bool level_step = false, fixed_step = false;
  app.add_flag("--level-step", level_step,
               "where a sample reads a coarse stand-in (a brick not yet streamed, a LOD cut), step at that level's cell size "
               "(the default; overrides a scene's \"level_step\": false)");
  app.add_flag("--fixed-step", fixed_step, "the fixed step everywhere, also in stand-ins (no level step)")
      ->excludes("--level-step");
  float adaptive = -1;
  app.add_option("--adaptive", adaptive,
                 "adaptive step tolerance in [0, 1): in bricks whose values the TF keeps faint, take every 2nd to 8th "
                 "sample, as long as the samples left out could not add more opacity than this (DVR; 0: off)")
      ->check([](const std::string& v) {
        try {
          const double x = std::stod(v);
          if (std::isfinite(x) && x >= 0 && x < 1) return std::string();
        } catch (const std::exception&) {}
        return "--adaptive must be a tolerance in [0, 1), not '" + v + "'";
      });
  app.add_flag("--orthographic", ortho, "orthographic default camera");
  std::vector<float> eye, center, up, background;
  float fov = 0;
  app.add_option("--eye", eye, "camera position X Y Z in world coordinates (overrides the scene's)")->expected(3);
  app.add_option("--center", center, "point the camera looks at, X Y Z in world coordinates")->expected(3);
  app.add_option("--up", up, "camera up direction X Y Z")->expected(3);
  app.add_option("--fov", fov, "vertical field of view in degrees (perspective)")->check(CLI::Range(1.0, 179.0));
  app.add_option("--background", background, "background colour R G B, linear, 0 to 1 (default black)")->expected(3);
  app.add_flag("--no-shading", no_shading, "no gradient shading");
  std::string gradient;
  app.add_option("--gradient", gradient,
                 "shading's gradient: central (differences, 24 more fetches a sample; the default), forward (12) or analytic "
                 "(the trilinear cell's own, no more fetches)")
      ->check(CLI::IsMember({"central", "forward", "analytic"}));
  app.add_flag("--no-culling", no_culling, "no empty-space skipping");
  std::string mode;
  double iso = std::nan("");
  app.add_option("--mode", mode, "dvr (direct volume rendering), mip (maximum intensity) or iso (isosurface)")
      ->check(CLI::IsMember({"dvr", "mip", "iso"}));
  double nan_value = 0;
  auto* nan_opt = app.add_option("--nan-value", nan_value,
                                 "raw input: replace NaN/Inf voxels by this value (default: refuse them, as bt-build does)");
  app.add_option("--iso", iso, "isosurface value (default: the middle of the data's range)");
  std::vector<double> crop, crop_world;
  bool crop_invert = false;
  app.add_option("--crop", crop, "render only the box X0 Y0 Z0 X1 Y1 Z1, in voxels (inclusive)")->expected(6);
  app.add_option("--crop-world", crop_world, "the crop box in world coordinates")->expected(6)->excludes("--crop");
  app.add_flag("--crop-invert", crop_invert, "render everything but the crop box");
  app.add_flag("--gold", gold, "gold reference: dense volume, no LOD, no level step, central differences, step / 4");
  app.add_flag("--cpu", cpu, "use the CPU reference renderer instead of Vulkan");
  std::string device;
  bool validation = false;
  app.add_option("--device", device, "Vulkan device: index or name substring (default: a CPU device, lavapipe)");
  app.add_flag("--validation", validation, "enable the Khronos validation layer");
  bool staging = false;
  app.add_flag("--staging", staging, "upload bricks through a staging ring (automatic where device memory is not host-visible)");
  app.add_option("--save-scene", save_scene, "write the scene used to this JSON file");
  std::string budget_s, strategy_s = "level";
  int frames = 0;
  double time_budget = 0;
  bool stats = false, preload = false;
  app.add_option("--budget", budget_s,
                 "brick pool budget, e.g. 512M (default: a quarter of RAM, at most one texel view of values (1 GiB on lavapipe) "
                 "and the forest)");
  app.add_option("--strategy", strategy_s, "streaming order: level (coarse to fine), brick (request order), tree")
      ->check(CLI::IsMember({"level", "brick", "tree"}));
  auto* frames_opt =
      app.add_option("--frames", frames, "stop after this many frames (default: when converged)")->check(CLI::Range(1, 1000000));
  bool until_converged = false;
  app.add_flag("--until-converged", until_converged, "stream until nothing is pending (the default; says so in scripts)")
      ->excludes(frames_opt);
  app.add_option("--time-budget", time_budget, "stop streaming after this many seconds")->check(CLI::PositiveNumber);
  std::string stats_csv;
  app.add_option("--stats", stats_csv,
                 "print one line of streaming statistics per frame; with a FILE.csv, also write them there, one row per frame")
      ->expected(0, 1);
  app.add_flag("--preload", preload, "load every brick before the first frame instead of streaming");
  std::string save_frames;
  app.add_option("--save-frames", save_frames,
                 "also write every streamed frame to this folder, with frames.csv (frame, seconds)");
  int accumulate = 0;
  int orbit = 0;
  int repeat = 0;
  app.add_option("--repeat", repeat,
                 "benchmarks: render the finished frame this many times more (not streamed: --preload, a raw input or --cpu) and "
                 "print their frame times, which leave out what only the first frame pays (shader compilation)")
      ->check(CLI::Range(1, 100000));
  app.add_option("--orbit", orbit,
                 "turntable: K views in equal steps around the volume, written as OUTPUT_0001.png ... (streaming carries on "
                 "between views)")
      ->check(CLI::Range(1, 100000));
  app.add_option("--accumulate", accumulate, "average this many jittered frames once streaming has settled")
      ->check(CLI::Range(1, 100000));
  app.footer(bt::tool::have_mpi()
                 ? "MPI: yes. Under `mpirun -n K` each rank streams and renders one slab of the forest's trees and rank 0\n"
                   "composites the partial images front to back and writes the image (DVR only)."
                 : "MPI: no (built without it).");
  const std::function<int()> body = [&]() -> int {
    using clock = std::chrono::steady_clock;
    const auto t0 = clock::now();
    bt::trace("main");
    if (!app.get_option("--height")->count()) height = width;
    stats = app.get_option("--stats")->count() > 0;
    if (!stats_csv.empty() && std::filesystem::path(stats_csv).extension() != ".csv")
      throw bt::Error(stats_csv + ": --stats writes a .csv file");
    // Turntable views: the camera turned about its up axis through the centre, K equal steps.
    const auto view_output = [&](int v) {
      if (orbit == 0) return output;
      const std::filesystem::path p(output);
      char num[16];
      std::snprintf(num, sizeof num, "_%04d", v + 1);
      return (p.parent_path() / (p.stem().string() + num + p.extension().string())).string();
    };
    // Everything this run writes, checked against what it reads before any work is done.
    const std::string kFramesHeader = "frame,seconds,resident,pending,image\n";
    const std::string kStatsHeader =
        "view,frame,seconds,render_ms,resident,resident_MiB,pool_MiB,requested,pending,loaded,evicted,failed,load_MBps,"
        "accumulated,"
        "budget_limited,converged,pipeline_ms\n";
    {
      bt::OutputPlan plan;
      plan.read(input);
      plan.read(scene_path);
      if (std::filesystem::exists(tf_path)) plan.read(tf_path);  // else a preset's name
      for (int v = 0; v < std::max(orbit, 1); ++v) plan.write(view_output(v), {bt::OutputKind::Image, false, {}});
      plan.write(save_scene, {bt::OutputKind::Scene, false, {}});
      plan.write(stats_csv, {bt::OutputKind::Csv, false, kStatsHeader});
      plan.write(save_frames, {bt::OutputKind::Folder, false, {}});
      plan.check();
    }
    const bool is_forest = bt::is_forest_folder(input);
    bt::VolumeFrame frame;
    std::optional<bt::Forest> forest;  // opened once: metadata only until a renderer loads it
    bt::ref::ForestData fd;
    bt::ref::DenseVolume dense;
    bt::VolumeScan raw_scan;  // a raw input's range and histogram
    bool dense_packed = false;
    float vmin = 0, vmax = 1;
    // The Vulkan side lives across the views of a turntable: the pool keeps what earlier views
    // loaded, and each view streams only what it adds.
    std::optional<bt::vk::VulkanRenderer> vr;
    const auto make_vulkan = [&] {
      if (vr) return;
      bt::vk::RendererOptions ro;
      ro.context.device = device;
      ro.context.validation = validation;
      ro.staging = staging;
      vr.emplace(ro);
      bt::trace("vulkan context");
    };
    // The Vulkan context (35 ms on lavapipe) is made while the forest's metadata is read.
    std::future<void> vulkan_made;
    if (is_forest && !cpu && !gold) vulkan_made = std::async(std::launch::async, make_vulkan);
    if (is_forest) {
      forest = bt::Forest::open(input);
      frame = bt::frame_of(forest->meta());
      vmin = float(forest->meta().value_min), vmax = float(forest->meta().value_max);
      if (gold) dense = bt::ref::dense_from_forest(*forest);
      else if (cpu) fd = bt::ref::ForestData::load(*forest);
    } else {
      const auto reader = bt::open_volume(input);
      const bt::RawDesc& d = reader->desc();
      bt::check_spacing_origin(d.spacing, d.origin, input);
      // The builder's rules and statistics: NaN/Inf refused (or replaced), and the histogram
      // that a lossless forest of this volume would carry, for the same default scene.
      raw_scan = bt::scan_volume(*reader, nan_opt->count() ? std::optional<double>(nan_value) : std::nullopt);
      frame.dims = d.dims;
      frame.spacing = {float(d.spacing[0]), float(d.spacing[1]), float(d.spacing[2])};
      frame.origin = {float(d.origin[0]), float(d.origin[1]), float(d.origin[2])};
      // The Vulkan dense baseline holds integer voxels as stored, read straight into its
      // buffers; floats (and the CPU reference) as float.
      dense_packed =
          !cpu && !gold && (d.dtype == bt::DType::UInt8 || d.dtype == bt::DType::UInt16 || d.dtype == bt::DType::Int16);
      if (dense_packed) {
        make_vulkan();
        vr->load_dense(*reader, frame);
        const std::array<float, 2> r = vr->dense_range();
        vmin = r[0], vmax = r[1];
      } else {
        dense = bt::ref::load_dense(*reader);
        if (raw_scan.replaced)
          for (float& v : dense.v)
            if (!std::isfinite(v)) v = float(nan_value);
        vmin = float(raw_scan.value_min), vmax = float(raw_scan.value_max);
      }
    }
    const auto t_load = clock::now();
    bt::trace("input opened");
    if (vulkan_made.valid()) vulkan_made.get();
    bt::Scene scene;
    if (!scene_path.empty()) {
      scene = bt::load_scene(scene_path);
    } else {
      scene.camera = bt::default_camera(frame, width, height);
      scene.camera.orthographic = ortho;
      bt::ForestMeta m;
      m.value_min = vmin, m.value_max = vmax;
      m.histogram = raw_scan.histogram;
      if (is_forest) m = forest->meta();
      scene.tf = bt::default_transfer_function(m);
    }
    if (!tf_path.empty()) scene.tf = bt::load_transfer_function(tf_path);
    {
      bt::ForestMeta data;
      data.value_min = vmin, data.value_max = vmax;
      data.histogram = raw_scan.histogram;
      if (is_forest) data = forest->meta();
      bt::resolve_window(scene.tf, data);  // presets' data-relative windows
    }
    const auto vec3_of = [](const char* what, const std::vector<float>& v) {
      for (float x : v)
        if (!std::isfinite(x)) throw bt::Error(std::string(what) + ": coordinates must be finite numbers");
      return glm::vec3(v[0], v[1], v[2]);
    };
    if (!eye.empty()) scene.camera.eye = vec3_of("--eye", eye);
    if (!center.empty()) scene.camera.center = vec3_of("--center", center);
    if (!up.empty()) scene.camera.up = vec3_of("--up", up);
    if (fov > 0) scene.camera.fov_y = fov;
    {
      const glm::vec3 d = scene.camera.center - scene.camera.eye;
      if (!(glm::dot(d, d) > 0)) throw bt::Error("--eye and --center must differ");
      const glm::vec3 side = glm::cross(d, scene.camera.up);
      if (!(glm::dot(side, side) > 0)) throw bt::Error("--up must not be parallel to the view direction");
    }
    if (!background.empty()) {
      const glm::vec3 b = vec3_of("--background", background);
      if (glm::any(glm::lessThan(b, glm::vec3(0))) || glm::any(glm::greaterThan(b, glm::vec3(1))))
        throw bt::Error("--background: components must lie in [0, 1]");
      scene.params.background = b;
    }
    if (step > 0) scene.params.step = step;
    if (lod >= 0) scene.params.lod_pixels = lod;
    if (level_step || fixed_step) scene.params.level_step = level_step;
    if (adaptive >= 0) scene.params.adaptive = adaptive;
    if (no_shading) scene.params.shading.enabled = false;
    if (!gradient.empty()) bt::parse_gradient(gradient, scene.params.shading.gradient);
    if (no_culling) scene.params.culling = false;
    if (!mode.empty()) bt::parse_mode(mode, scene.params.mode);
    if (!crop.empty() || !crop_world.empty()) {
      auto& c = scene.params.crop;
      const bool world = crop.empty();
      const auto& b = world ? crop_world : crop;
      for (double x : b)
        if (!std::isfinite(x)) throw bt::Error("--crop: corners must be finite numbers");
      glm::vec3 lo{float(b[0]), float(b[1]), float(b[2])}, hi{float(b[3]), float(b[4]), float(b[5])};
      if (world) lo = frame.to_voxel(lo), hi = frame.to_voxel(hi);
      c.enabled = true;
      c.lo = glm::min(lo, hi);
      c.hi = glm::max(lo, hi);
    }
    if (crop_invert) {
      if (!scene.params.crop.enabled) throw bt::Error("--crop-invert needs --crop or --crop-world (or a scene with a crop box)");
      scene.params.crop.invert = true;
    }
    if (!std::isnan(iso)) {
      if (!std::isfinite(iso)) throw bt::Error("--iso must be a finite number");
      scene.params.iso_value = float(iso);
    } else if (!mode.empty() && scene.params.mode == bt::RenderMode::Iso && scene_path.empty()) {
      scene.params.iso_value = 0.5f * (vmin + vmax);
    }
    // --size / --height override a scene's image size; --size alone keeps the scene's aspect.
    if (!scene_path.empty() && app.get_option("--size")->count()) {
      const int w0 = scene.camera.width, h0 = scene.camera.height;
      scene.camera.width = width;
      scene.camera.height = app.get_option("--height")->count()
                                ? height
                                : std::clamp(int(std::lround(double(width) * double(h0) / double(w0))), 1, 16384);
    } else if (!scene_path.empty() && app.get_option("--height")->count()) {
      scene.camera.height = height;
    }
    bt::check_scene(scene, scene_path.empty() ? "the scene" : scene_path);
    if (gold) scene = bt::ref::gold_scene(scene);
    const double threshold = is_forest ? forest->meta().threshold : 0.0;
    if (!scene_path.empty() && !scene.source.path.empty() && scene.source.threshold != threshold)
      std::fprintf(stderr, "bt-render: warning: %s was saved for collapse threshold %g, this input has %g\n", scene_path.c_str(),
                   scene.source.threshold, threshold);
    scene.source.path = input;
    scene.source.threshold = threshold;
    if (!save_scene.empty() && (!world || world->rank() == 0)) bt::save_scene(save_scene, scene);
    // Sort-last under mpirun: this rank's slab of trees into a partial image over black; rank 0
    // blends the partials over the real background and writes the image.
    const bool sort_last = world && world->size() > 1;
    const bool speaks = !world || world->rank() == 0;
    std::optional<bt::SlabSplit> split;
    const glm::vec3 final_background = scene.params.background;
    if (sort_last) {
      if (!is_forest || cpu || gold)
        throw bt::Error("under mpirun, bt-render renders a forest with the Vulkan renderer (not a raw volume, --cpu or --gold)");
      if (scene.params.mode != bt::RenderMode::Dvr)
        throw bt::Error("under mpirun, only --mode dvr: maximum intensity and isosurfaces do not blend slab by slab");
      if (orbit > 0 || accumulate > 0 || !save_frames.empty())
        throw bt::Error("under mpirun, --orbit, --accumulate and --save-frames are not supported");
      split = bt::split_slabs(forest->meta(), world->size());
      scene.params.background = glm::vec3(0.0f);
    }
    if (!speaks) stats = false, stats_csv.clear();
    bt::ref::RenderStats st;
    int frames_done = 0;
    double first_frame_ms = 0;
    bool converged = false, limited = false;
    std::string backend = (cpu || gold) ? "cpu reference" : "";
    std::unique_ptr<bt::vk::Streamer> streamer;
    if (!cpu && !gold) {
      make_vulkan();
      backend = "vulkan: " + vr->context().device_name();
      if (is_forest && preload) {
        vr->load_forest(*forest);
        if (split) vr->set_owned_trees(split->owned(forest->meta(), world->rank()));
      } else if (is_forest) {
        size_t budget = budget_s.empty() ? vr->default_budget(*forest) : size_t(bt::tool::parse_size("--budget", budget_s));
        vr->open_forest(*forest, budget);
        if (split) vr->set_owned_trees(split->owned(forest->meta(), world->rank()));
        bt::trace("pool allocated, roots resident");
        bt::vk::StreamOptions so;
        so.strategy = bt::vk::parse_strategy(strategy_s);
        so.accumulate = accumulate > 0;
        streamer = std::make_unique<bt::vk::Streamer>(*vr, so);
      } else {
        if (!dense_packed) vr->load_dense(dense.dims, dense.v, frame);
      }
    }
    if (!stats_csv.empty() && !streamer)
      throw bt::Error(stats_csv + ": --stats FILE needs a streamed forest (not --cpu, --gold, --preload or a raw input)");
    std::string frames_csv = kFramesHeader;
    std::string stats_rows = kStatsHeader;
    if (!save_frames.empty()) std::filesystem::create_directories(save_frames);
    const auto render_view = [&](const bt::Scene& view, int view_no) -> bt::Image {
      if (!vr)
        return (is_forest && !gold) ? bt::ref::render_forest(fd, view, nullptr, &st)
                                    : bt::ref::render_dense(dense, frame, view, &st);
      if (!streamer) return vr->render(view);
      bt::Image img;
      bt::vk::FrameStats fs;
      const int max_frames = frames > 0 ? frames : 100000;
      const auto t_view = view_no == 0 ? t_load : clock::now();  // the first view counts from opening
      for (int f = 0; f < max_frames; ++f) {
        bt::throw_if_interrupted();
        // No loads after the last frame allowed: nothing would show them (a one-frame render
        // would read level 1 of every tree, 15 ms at 8 GiB, and wait for it before writing).
        img = streamer->frame(view, &fs, f + 1 < max_frames);
        bt::trace("frame");
        const double secs = std::chrono::duration<double>(clock::now() - t_load).count();
        if (frames_done == 0) first_frame_ms = secs * 1e3;
        ++frames_done;
        if (!save_frames.empty()) {
          char name[48];
          if (orbit > 0) std::snprintf(name, sizeof name, "view_%04d_frame_%05d.exr", view_no + 1, f + 1);
          else std::snprintf(name, sizeof name, "frame_%05d.exr", f + 1);
          bt::write_image(save_frames + "/" + name, img);
          frames_csv += std::to_string(frames_done) + "," + std::to_string(secs) + "," + std::to_string(fs.resident) + "," +
                        std::to_string(fs.pending) + "," + name + "\n";
        }
        if (stats)
          std::printf(
              "frame %u  %.1f ms  resident %zu (%.1f MiB of a %.1f MiB pool)  requested %zu  pending %zu  "
              "loaded %zu  evicted %zu  failed %zu  %.1f MB/s  accumulated %d%s%s\n",
              fs.frame, fs.render_ms, fs.resident, double(fs.resident_bytes) / 1048576.0, double(fs.pool_bytes) / 1048576.0,
              fs.requested, fs.pending, fs.committed, fs.evicted, fs.failed, fs.load_mb_s, fs.accumulated,
              fs.budget_limited ? "  budget-limited" : "", fs.converged ? "  converged" : "");
        if (!stats_csv.empty()) {
          char row[320];
          std::snprintf(row, sizeof row, "%d,%u,%.4f,%.2f,%zu,%.3f,%.3f,%zu,%zu,%zu,%zu,%zu,%.2f,%d,%d,%d,%.2f\n", view_no + 1,
                        fs.frame, secs, fs.render_ms, fs.resident, double(fs.resident_bytes) / 1048576.0,
                        double(fs.pool_bytes) / 1048576.0, fs.requested, fs.pending, fs.committed, fs.evicted, fs.failed,
                        fs.load_mb_s, fs.accumulated, fs.budget_limited ? 1 : 0, fs.converged ? 1 : 0, fs.pipeline_ms);
          stats_rows += row;
        }
        const bool done = (fs.converged || fs.settled) && fs.accumulated >= accumulate;
        const double view_secs = std::chrono::duration<double>(clock::now() - t_view).count();
        if (done || (time_budget > 0 && view_secs >= time_budget)) break;
        // The next frame should see what this one asked for: a converging render (not an
        // interactive one) waits for the loads.
        if (f + 1 < max_frames) streamer->wait_for_loads();
      }
      converged = fs.converged;
      limited = limited || fs.budget_limited;
      return img;
    };
    if (repeat > 0 && streamer) throw bt::Error("--repeat renders a finished frame again: use --preload (or a raw input)");
    if (repeat > 0 && orbit > 0) throw bt::Error("--repeat and --orbit: one view at a time");
    std::vector<double> repeat_ms;
    double write_ms = 0;
    bt::Image img;
    for (int v = 0; v < std::max(orbit, 1); ++v) {
      bt::Scene view = scene;
      if (orbit > 0) bt::view::orbit(view.camera, 360.0f * float(v) / float(orbit), 0.0f);
      img = render_view(view, v);
      // A brick that could not be read (corrupt, truncated, unreadable) stays coarse in the
      // viewer; here it would be an image that differs from the forest's with exit 0.
      if (streamer && !streamer->errors().empty()) throw bt::Error(streamer->errors().front());
      for (int r = 0; r < repeat; ++r) {
        bt::throw_if_interrupted();
        const auto t_r = clock::now();
        render_view(view, v);
        repeat_ms.push_back(std::chrono::duration<double, std::milli>(clock::now() - t_r).count());
      }
      if (split) {
        const size_t n = img.rgba.size();
        std::vector<float> all(speaks ? n * size_t(world->size()) : 0);
        world->gather(img.rgba.data(), n, speaks ? all.data() : nullptr);
        if (!speaks) continue;
        std::vector<bt::Image> partials(size_t(world->size()), bt::Image(img.width, img.height));
        for (int r = 0; r < world->size(); ++r)
          std::copy(all.begin() + ptrdiff_t(size_t(r) * n), all.begin() + ptrdiff_t(size_t(r + 1) * n),
                    partials[size_t(r)].rgba.begin());
        img = bt::composite_slabs(partials, *split, view.camera, frame, final_background, view.params.termination);
      }
      const auto t_w = clock::now();
      bt::write_image(view_output(v), img);
      bt::trace("image written");
      write_ms += std::chrono::duration<double, std::milli>(clock::now() - t_w).count();
      if (orbit > 0 && stats) std::printf("view %d of %d -> %s\n", v + 1, orbit, view_output(v).c_str());
    }
    if (!save_frames.empty())
      bt::write_text_output(save_frames + "/frames.csv", frames_csv, {bt::OutputKind::Csv, false, kFramesHeader});
    if (!stats_csv.empty()) bt::write_text_output(stats_csv, stats_rows, {bt::OutputKind::Csv, false, kStatsHeader});
    if (streamer)
      for (const auto& e : streamer->errors())
        std::fprintf(stderr, "bt-render: warning: %s (those bricks stay coarse)\n", e.c_str());
    streamer.reset();
    if (vr && vr->context().validation_messages() > 0)
      throw bt::Error(std::to_string(vr->context().validation_messages()) + " Vulkan validation messages");
    const auto t_end = clock::now();
    if (!speaks) return 0;
    auto ms = [](auto a, auto b) { return std::chrono::duration<double, std::milli>(b - a).count(); };
    std::printf("bt-render: %s -> %s (%dx%d, %s, %s)\n", input.c_str(),
                orbit ? (view_output(0) + " ...").c_str() : output.c_str(), img.width, img.height, backend.c_str(),
                (is_forest && !gold) ? "bricktree" : "dense");
    std::printf("  load %.1f ms, render %.1f ms, write %.1f ms", ms(t0, t_load), ms(t_load, t_end) - write_ms, write_ms);
    if (cpu || gold)
      std::printf("; %llu samples, %llu skipped by culling", (unsigned long long)st.samples, (unsigned long long)st.skipped);
    std::printf("\n");
    if (!repeat_ms.empty()) {
      std::vector<double> sorted = repeat_ms;
      std::sort(sorted.begin(), sorted.end());
      double sum = 0;
      for (double x : sorted) sum += x;
      std::printf("  repeated %zu frames: median %.1f ms, mean %.1f ms, min %.1f ms\n", sorted.size(), sorted[sorted.size() / 2],
                  sum / double(sorted.size()), sorted.front());
    }
    if (frames_done > 0)
      std::printf("  streamed %d frames (%s), first frame %.1f ms after opening; %s%s%s\n", frames_done, strategy_s.c_str(),
                  first_frame_ms, converged ? "converged" : "not converged",
                  limited ? ", quality limited by the pool budget" : "",
                  sort_last ? (" (rank 0 of " + std::to_string(world->size()) + ", sort-last)").c_str() : "");
    return 0;
  };
  return bt::tool::run("bt-render", app, argc, argv, [&]() -> int {
    try {
      return body();
    } catch (const bt::Interrupted&) {
      throw;
    } catch (const std::exception& e) {
      // The other ranks may wait for this one in a collective: end the job.
      if (world && world->size() > 1) {
        std::fprintf(stderr, "bt-render: %s\n", e.what());
        std::fflush(stderr);
        world->abort(1);
      }
      throw;
    }
  });
}
