// SPDX-License-Identifier: Apache-2.0
// bt-view: a window on a forest. It opens with metadata and root bricks only, shows a first image
// at once and refines it as bricks stream in (host/streamer.h); while the camera moves it renders
// at reduced resolution (and coarser level of detail), sized so a frame takes about --motion-ms,
// and scales the image up; when
// still it renders at full resolution and accumulates jittered frames. The renderer is the
// library bt-render uses; this file only turns input into scenes and hands images to the window.
#define GLFW_INCLUDE_NONE
#include <GLFW/glfw3.h>
#include <unistd.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <memory>
#include <optional>
#include <string>
#include <vector>

#include "forest.h"
#include "forest_cache.h"
#include "live_build.h"
#include "image.h"
#include "orbit.h"
#include "panels.h"
#include "presenter.h"
#include "render_loop.h"
#include "scene.h"
#include "script.h"
#include "streamer.h"
#include "tool_main.h"
#include "vulkan_renderer.h"

namespace {

struct Input {
  bool orbiting = false, panning = false;
  double x = 0, y = 0;
  float yaw = 0, pitch = 0, pan_x = 0, pan_y = 0, zoom = 1;
  std::vector<int> keys;
  int events = 0;                        // input since the last look: the panels may need redrawing
  const bt::view::Panels* ui = nullptr;  // mouse and keys over the panels are theirs
  bool ui_mouse() const { return ui && ui->wants_mouse(); }
  bool any() const { return yaw != 0 || pitch != 0 || pan_x != 0 || pan_y != 0 || zoom != 1; }
  void clear_motion() { yaw = pitch = pan_x = pan_y = 0, zoom = 1; }
};

std::string glfw_error;

Input& input_of(GLFWwindow* w) { return *static_cast<Input*>(glfwGetWindowUserPointer(w)); }

void install_callbacks(GLFWwindow* w) {
  glfwSetMouseButtonCallback(w, [](GLFWwindow* win, int button, int action, int) {
    Input& in = input_of(win);
    in.events++;
    if (action == GLFW_PRESS && in.ui_mouse()) return;
    if (button == GLFW_MOUSE_BUTTON_LEFT) in.orbiting = action == GLFW_PRESS;
    if (button == GLFW_MOUSE_BUTTON_RIGHT || button == GLFW_MOUSE_BUTTON_MIDDLE) in.panning = action == GLFW_PRESS;
    glfwGetCursorPos(win, &in.x, &in.y);
  });
  glfwSetCursorPosCallback(w, [](GLFWwindow* win, double x, double y) {
    Input& in = input_of(win);
    in.events++;
    int ww = 1, wh = 1;
    glfwGetWindowSize(win, &ww, &wh);
    const float dx = float(x - in.x), dy = float(y - in.y);
    if (in.orbiting) {
      in.yaw += dx * 0.4f;
      in.pitch += dy * 0.4f;
    } else if (in.panning) {
      in.pan_x += dx / float(std::max(wh, 1));
      in.pan_y += dy / float(std::max(wh, 1));
    }
    in.x = x, in.y = y;
  });
  glfwSetScrollCallback(w, [](GLFWwindow* win, double, double dy) {
    Input& in = input_of(win);
    in.events++;
    if (!in.ui_mouse()) in.zoom *= std::pow(0.9f, float(dy));
  });
  glfwSetKeyCallback(w, [](GLFWwindow* win, int key, int, int action, int) {
    Input& in = input_of(win);
    in.events++;
    if ((action == GLFW_PRESS || action == GLFW_REPEAT) && !(in.ui && in.ui->wants_keyboard())) in.keys.push_back(key);
  });
  glfwSetCharCallback(w, [](GLFWwindow* win, unsigned int) { input_of(win).events++; });
}

const float kLodSteps[] = {0.0f, 1.0f, 2.0f, 4.0f, 8.0f};

}  // namespace

int main(int argc, char** argv) {
  CLI::App app{
      "Look at a Bricktree forest in a window, streaming bricks as the view asks for them. Other inputs\n"
      "(raw, NRRD, MetaImage, NIfTI, TIFF, HDF5) are built into a lossless forest in --cache first.\n"
      "Mouse: left drag orbits, right or middle drag pans, the wheel zooms.\n"
      "Keys: S screenshot (+ scene for bt-render), H shading, C culling, L level of detail (0/1/2/4/8 px),\n"
      "[ ] step size, - = opacity, T streaming strategy, P next transfer function (--tf-dir), M render mode\n"
      "(DVR, MIP, isosurface), , . iso-value, R reset view, F1 panels on/off, Q or Esc quit."};
  std::string input, scene_path, tf_path, tf_dir, budget_s, strategy_s = "level", device, script_path, shot_path, bench_csv;
  int width = 1024, height = 768, accumulate = 16, shot_after = 0;
  double motion_ms = 80, exit_after = 0;
  float motion_step = 4.0f, motion_lod = 2.0f;
  bool validation = false, quit = false, stats = false;
  app.add_option("input", input, "forest folder, or any volume bt-build reads (built once into --cache, then reused)")
      ->required();
  std::string cache_dir = bt::tool::default_cache_dir();
  uint32_t cache_n = 4;
  app.add_option("--cache", cache_dir,
                 "where forests built from other inputs are kept (default $BT_CACHE_DIR, else ~/.cache/bricktree)");
  app.add_option("-N,--brick-size", cache_n, "brick size of a forest built from another input")
      ->check(CLI::IsMember({2u, 4u, 8u, 16u}));
  bool build_first = false;
  app.add_flag(
      "--build-first", build_first,
      "build another input's forest before opening the window (default: in the background, showing each tree as it is built)");
  app.add_option("--scene", scene_path, "scene JSON to start from (camera, transfer function, params)");
  app.add_option("--tf", tf_path, "transfer function JSON (overrides the scene's)");
  app.add_option("--tf-dir", tf_dir, "folder of transfer-function JSON files that P cycles through");
  app.add_option("--size", width, "window width")->check(CLI::Range(16, 8192));
  app.add_option("--height", height, "window height")->check(CLI::Range(16, 8192));
  app.add_option("--budget", budget_s,
                 "brick pool budget, e.g. 512M (default: a quarter of RAM, at most one texel view of values (1 GiB on lavapipe) "
                 "and the forest)");
  app.add_option("--strategy", strategy_s, "streaming order: level, brick, tree")
      ->check(CLI::IsMember({"level", "brick", "tree"}));
  app.add_option("--device", device, "Vulkan device for rendering and presenting: index or name substring (default: lavapipe)");
  app.add_flag("--validation", validation, "enable the Khronos validation layer (a message makes the exit status 1)");
  app.add_option("--accumulate", accumulate, "jittered frames averaged while the view is still (0: off)")
      ->check(CLI::Range(0, 100000));
  app.add_option("--motion-ms", motion_ms,
                 "target render time of a frame while the camera moves (default 80: with presenting, 10 frames/s on screen)")
      ->check(CLI::Range(5.0, 10000.0));
  app.add_option("--motion-step", motion_step, "step size multiplier while the camera moves (1: the still step)")
      ->check(CLI::Range(1.0, 64.0));
  app.add_option("--motion-lod", motion_lod,
                 "level of detail while the camera moves, in pixels of the reduced image (0: the still view's)")
      ->check(CLI::Range(0.0, 64.0));
  app.add_option("--script", script_path, "camera script, one command per frame (tools/viewer/script.h)");
  app.add_option("--screenshot", shot_path, "screenshot file (.png); its scene is written beside it as .json");
  app.add_option("--screenshot-after", shot_after,
                 "take a screenshot K frames after the script has ended and streaming has settled")
      ->check(CLI::Range(1, 1000000));
  app.add_flag("--quit", quit, "quit after the --screenshot-after screenshot");
  app.add_option("--exit-after", exit_after, "close after this many seconds (benchmarks, demos)")->check(CLI::PositiveNumber);
  app.add_option("--bench", bench_csv, "write one CSV row per frame: time, frame ms, resolution scale, motion, bricks");
  app.add_flag("--stats", stats, "print one line per frame");
  bool no_ui = false;
  std::string ui_shot_path;
  app.add_flag("--no-ui", no_ui, "start with the panels hidden (F1 shows them)");
  app.add_option("--ui-screenshot", ui_shot_path,
                 "with --screenshot-after: also save the window as shown, panels included (.png)");
  return bt::tool::run("bt-view", app, argc, argv, [&]() -> int {
    using clock = std::chrono::steady_clock;
    const auto t_open = clock::now();
    if (quit && !shot_after) throw bt::Error("--quit needs --screenshot-after");
    if (!shot_path.empty() && std::filesystem::path(shot_path).extension() != ".png")
      throw bt::Error(shot_path + ": screenshots are .png");
    const std::vector<bt::view::ScriptStep> script =
        script_path.empty() ? std::vector<bt::view::ScriptStep>{} : bt::view::load_script(script_path);
    std::vector<std::string> tf_files;
    if (!tf_dir.empty()) {
      if (!std::filesystem::is_directory(tf_dir)) throw bt::Error(tf_dir + ": not a folder");
      for (const auto& e : std::filesystem::directory_iterator(tf_dir))
        if (e.path().extension() == ".json") tf_files.push_back(e.path().string());
      std::sort(tf_files.begin(), tf_files.end());
      if (tf_files.empty()) throw bt::Error(tf_dir + ": no .json transfer functions");
    }
    // A non-forest input is built into the cache while the window shows it growing: stand-ins
    // at once, each tree as it lands (viewer/live_build.h); --build-first builds it beforehand.
    std::unique_ptr<bt::view::LiveBuild> live;
    const auto say = [](const std::string& line) { std::printf("bt-view: %s\n", line.c_str()); };
    if (build_first || bt::is_forest_folder(input)) {
      input = bt::tool::forest_for(input, cache_dir, cache_n, say);
    } else {
      const bt::tool::CacheEntry e = bt::tool::cache_entry(input, cache_dir);
      if (e.ready) {
        say("using the forest built earlier: " + e.out);
      } else {
        auto reader = bt::tool::open_for_cache(e);
        say("building a lossless forest of " + bt::tool::describe_input(e, *reader) + " into " + e.out +
            ", showing it meanwhile");
        bt::BuildOptions bo;
        bo.brick_size = cache_n;
        live = std::make_unique<bt::view::LiveBuild>(std::move(reader), e.out, bo);
      }
      input = e.out;
    }
    bt::Forest forest = live ? live->forest() : bt::Forest::open(input);
    const bt::VolumeFrame frame = bt::frame_of(forest.meta());
    bt::Scene scene;
    if (!scene_path.empty()) {
      scene = bt::load_scene(scene_path);
    } else {
      scene.camera = bt::default_camera(frame, width, height);
      scene.tf = bt::default_transfer_function(forest.meta());
    }
    if (!tf_path.empty()) scene.tf = bt::load_transfer_function(tf_path);
    bt::resolve_window(scene.tf, forest.meta());
    scene.source.path = input;
    scene.source.threshold = forest.meta().threshold;
    const bt::Camera home = scene.camera;
    bt::TransferFunction base_tf = scene.tf;
    float opacity = 1.0f;

    glfwSetErrorCallback([](int, const char* msg) { glfw_error = msg; });
    if (!glfwInit())
      throw bt::Error("cannot open a window (" + glfw_error + "); is DISPLAY set? Headless: use bt-render, or run under Xvfb");
    struct GlfwGuard {
      ~GlfwGuard() { glfwTerminate(); }
    } glfw_guard;
    glfwWindowHint(GLFW_CLIENT_API, GLFW_NO_API);
    GLFWwindow* window = glfwCreateWindow(width, height, "bt-view", nullptr, nullptr);
    if (!window) throw bt::Error("cannot create a window (" + glfw_error + ")");
    Input in;
    glfwSetWindowUserPointer(window, &in);
    install_callbacks(window);

    bt::view::Presenter presenter(window, device, validation);
    bt::view::Panels panels(window, presenter);
    panels.visible = !no_ui;
    in.ui = &panels;
    bt::vk::RendererOptions ro;
    ro.context.device = device;
    ro.context.validation = validation;
    bt::vk::VulkanRenderer vr(ro);
    const size_t budget = budget_s.empty() ? vr.default_budget(forest) : size_t(bt::tool::parse_size("--budget", budget_s));
    vr.open_forest(forest, budget);
    bt::vk::StreamOptions so;
    so.strategy = bt::vk::parse_strategy(strategy_s);
    so.accumulate = accumulate > 0;
    std::printf("bt-view: %s (%s, renderer %s, window %s)\n", input.c_str(), bt::vk::strategy_name(so.strategy),
                vr.context().device_name().c_str(), presenter.device_name().c_str());

    std::FILE* bench = nullptr;
    if (!bench_csv.empty()) {
      bench = std::fopen((bench_csv + ".partial").c_str(), "w");
      if (!bench) throw bt::Error(bench_csv + ": cannot write");
      std::fprintf(
          bench, "seconds,frame,frame_ms,width,height,scale,moving,resident,pending,settled,converged,accumulated,trees_built\n");
    }
    size_t step_at = 0;
    int still_left = 0;
    float scale = 0.5f;
    auto last_input = clock::now() - std::chrono::hours(1);
    int settled_frames = 0, shots = 0;
    bool want_shot = false, done = false, shown_first = false;
    bool script_waits = false;   // a script command was applied: the next one waits for a frame
    bool script_moving = false;  // a scripted move whose frame has not arrived yet
    const auto save_shot = [&](const std::vector<unsigned char>& px, int w, int h, const bt::Scene& rendered) {
      std::string path = shot_path;
      if (path.empty()) {
        char name[32];
        std::snprintf(name, sizeof name, "bt-view-%03d.png", ++shots);
        path = name;
      }
      bt::write_png8(path, w, h, px);
      bt::Scene saved = rendered;
      saved.camera.width = w;
      saved.camera.height = h;
      saved.params.jitter_frame = 0;
      const std::string scene_out = std::filesystem::path(path).replace_extension(".json").string();
      bt::save_scene(scene_out, saved);
      std::printf("bt-view: screenshot %s (%dx%d), scene %s\n", path.c_str(), w, h, scene_out.c_str());
    };

    // The render thread; the window thread below handles input, presents and never waits for a
    // frame. Declared last among the things it uses, so it is stopped (joined) first.
    bt::view::RenderLoop loop(vr, so, accumulate,
                              live ? bt::view::RenderLoop::Between([&](bt::vk::Streamer& st) { return live->apply(st); })
                                   : bt::view::RenderLoop::Between{});
    bool said_built = !live;
    uint64_t want_version = 0;
    bt::Scene requested;
    bool requested_moving = false;
    bool have_request = false;
    std::optional<bt::view::Frame> last;  // the frame on screen
    std::vector<unsigned char> last_px;   // its bytes, for redrawing the panels over it
    bool iso_set = false;
    // The TF shown: the chosen one with the opacity scale applied.
    const auto apply_tf = [&] {
      scene.tf = base_tf;
      for (auto& e : scene.tf.table) e.a = std::min(1.0f, e.a * opacity);
    };
    bt::view::PanelState ps;
    ps.scene = &scene;
    ps.base_tf = &base_tf;
    ps.opacity = &opacity;
    ps.strategy = &so.strategy;
    ps.meta = forest.meta();
    ps.tf_choices = bt::preset_names();
    ps.tf_choices.insert(ps.tf_choices.end(), tf_files.begin(), tf_files.end());
    // Lays the panels out (applying their edits) and presents `px` under them.
    const auto show = [&](const std::vector<unsigned char>& px, int w, int h, bool capture, bool capture_ui) {
      ps.tf_changed = ps.strategy_changed = false;
      panels.build(ps);
      if (ps.tf_changed) apply_tf();
      if (ps.strategy_changed) loop.set_strategy(so.strategy);
      bt::view::Presenter::Overlay overlay;
      if (panels.visible) overlay = [&](VkCommandBuffer cb) { panels.draw(cb); };
      return presenter.present(px.data(), w, h, capture, overlay, capture_ui);
    };

    while (!done && !glfwWindowShouldClose(window)) {
      bt::throw_if_interrupted();
      // Waiting for a frame, the window thread looks for it often: a scripted or dragged motion
      // shows each frame as soon as it is done.
      glfwWaitEventsTimeout(have_request && (!last || last->version != want_version) ? 0.003 : 0.02);
      if (live && !live->started() && (shown_first || clock::now() - t_open > std::chrono::seconds(5))) live->start();
      if (exit_after > 0 && std::chrono::duration<double>(clock::now() - t_open).count() >= exit_after) break;
      bool scripted_motion = false;
      // A settled view renders no more frames: the script goes on without one.
      if (script_waits && last && last->version == want_version && loop.idle()) script_waits = false;
      if (!script_waits) {
        if (still_left > 0) {
          --still_left;
          script_waits = true;
        } else if (step_at < script.size()) {
          const auto& s = script[step_at++];
          if (s.op == "orbit") in.yaw += s.a, in.pitch += s.b, scripted_motion = true;
          else if (s.op == "pan") in.pan_x += s.a, in.pan_y += s.b, scripted_motion = true;
          else if (s.op == "zoom") in.zoom *= s.a, scripted_motion = true;
          else if (s.op == "resize") glfwSetWindowSize(window, int(s.a), int(s.b));
          else if (s.op == "still") still_left = s.n - 1;
          script_waits = true;
        }
      }
      if (in.any()) {
        bt::view::orbit(scene.camera, in.yaw, in.pitch);
        bt::view::pan(scene.camera, in.pan_x, in.pan_y);
        bt::view::zoom(scene.camera, in.zoom);
        in.clear_motion();
        last_input = clock::now();
      }
      for (int key : in.keys) {
        switch (key) {
          case GLFW_KEY_ESCAPE:
          case GLFW_KEY_Q: glfwSetWindowShouldClose(window, GLFW_TRUE); break;
          case GLFW_KEY_S: want_shot = true; break;
          case GLFW_KEY_H: scene.params.shading.enabled = !scene.params.shading.enabled; break;
          case GLFW_KEY_C: scene.params.culling = !scene.params.culling; break;
          case GLFW_KEY_L: {
            size_t i = 0;
            while (i < std::size(kLodSteps) && kLodSteps[i] <= scene.params.lod_pixels) ++i;
            scene.params.lod_pixels = kLodSteps[i % std::size(kLodSteps)];
            break;
          }
          case GLFW_KEY_LEFT_BRACKET: scene.params.step = std::max(0.125f, scene.params.step * 0.5f); break;
          case GLFW_KEY_RIGHT_BRACKET: scene.params.step = std::min(4.0f, scene.params.step * 2.0f); break;
          case GLFW_KEY_MINUS:
          case GLFW_KEY_EQUAL: {
            opacity = std::clamp(opacity * (key == GLFW_KEY_MINUS ? 0.8f : 1.25f), 0.01f, 100.0f);
            apply_tf();
            break;
          }
          case GLFW_KEY_T:
            so.strategy = so.strategy == bt::vk::Strategy::Level   ? bt::vk::Strategy::Brick
                          : so.strategy == bt::vk::Strategy::Brick ? bt::vk::Strategy::Tree
                                                                   : bt::vk::Strategy::Level;
            loop.set_strategy(so.strategy);
            break;
          case GLFW_KEY_P:
            if (!tf_files.empty()) {
              static size_t next = 0;
              base_tf = bt::load_transfer_function(tf_files[next++ % tf_files.size()]);
              bt::resolve_window(base_tf, forest.meta());
              apply_tf();
            }
            break;
          case GLFW_KEY_R: scene.camera = home; break;
          case GLFW_KEY_F1: panels.visible = !panels.visible; break;
          case GLFW_KEY_M: {  // DVR -> MIP -> isosurface (at the TF window's middle the first time)
            const int next = (int(scene.params.mode) + 1) % 3;
            scene.params.mode = bt::RenderMode(next);
            if (scene.params.mode == bt::RenderMode::Iso && !iso_set) {
              scene.params.iso_value = 0.5f * (scene.tf.lo + scene.tf.hi);
              iso_set = true;
            }
            break;
          }
          case GLFW_KEY_COMMA:
          case GLFW_KEY_PERIOD:  // the iso-value by 2% of the TF window
            scene.params.iso_value += (key == GLFW_KEY_COMMA ? -0.02f : 0.02f) * (scene.tf.hi - scene.tf.lo);
            iso_set = true;
            break;
          default: break;
        }
      }
      in.keys.clear();
      int fw = 0, fh = 0;
      glfwGetFramebufferSize(window, &fw, &fh);
      if (fw == 0 || fh == 0) continue;  // minimised: nothing to render for

      // What should be on screen now: at reduced resolution and longer steps while moving.
      // A scripted move stays a move until its frame is on screen (a step per frame, whatever the
      // frame time); a user's input counts for 250 ms.
      if (scripted_motion) script_moving = true;
      // The first frame is a motion frame too: an image at once, the full one next.
      const bool moving = script_moving || clock::now() - last_input < std::chrono::milliseconds(250) || !shown_first;
      bt::Scene want = scene;
      const float s = moving ? scale : 1.0f;
      want.camera.width = std::max(8, int(std::lround(float(fw) * s)));
      want.camera.height = std::max(8, int(std::lround(float(fh) * s)));
      // A ray's cost grows with its steps, not with the pixels: in motion, longer steps too (the
      // opacity correction keeps the look); still frames use the scene's own step.
      if (moving) want.params.step = std::min(8.0f, scene.params.step * motion_step);
      // ... and coarser bricks: what is smaller than a pixel of the reduced image cannot show,
      // and its walk, fetches and loads would cost the motion frame and the streaming behind it.
      if (moving && motion_lod > 0) want.params.lod_pixels = std::max(scene.params.lod_pixels, motion_lod);
      // ... sampled at their own spacing where the frame reads them (RENDERING.md "Level step").
      if (moving) want.params.level_step = true;
      if (!have_request || bt::scene_to_json(want) != bt::scene_to_json(requested) || moving != requested_moving) {
        requested = want;
        requested_moving = moving;
        have_request = true;
        want_version = loop.request(want, moving);
      }

      std::optional<bt::view::Frame> f = loop.take();
      const bool script_done = step_at >= script.size() && still_left == 0;
      // The HUD follows the build; a frame with stand-ins in it (stats.stand_ins) is never final.
      const bool built = !live || live->finished();
      if (built && !said_built) {
        said_built = true;
        forest = bt::Forest::open(input);  // the real value range and histogram, for presets' windows
        ps.meta = forest.meta();
        std::printf("bt-view: built %d trees in %.1f s: %s\n", forest.num_trees(),
                    std::chrono::duration<double>(clock::now() - t_open).count(), input.c_str());
      }
      ps.build_progress = built ? -1.0f : float(live->progress());
      if (!f) {
        // Nothing new. A pending screenshot of a settled view that can no longer change is taken
        // from the frame on screen.
        if (last && shot_after && script_done && !script_waits && last->version == want_version && loop.idle() &&
            last->stats.settled && last->stats.stand_ins == 0 && last->image.width == fw && last->image.height == fh &&
            settled_frames < shot_after) {
          settled_frames = shot_after;
          f = std::move(last);
        } else {
          // Input over the window: the panels answer it over the frame on screen.
          if (in.events > 0 && last && panels.visible) {
            in.events = 0;
            show(last_px, last->image.width, last->image.height, false, false);
          }
          continue;
        }
      } else {
        script_waits = false;
        if (f->version == want_version) script_moving = false;
        if (f->moving)
          scale = std::clamp(
              float(f->scene.camera.width) / float(std::max(fw, 1)) * float(std::sqrt(motion_ms / std::max(f->ms, 1.0))),
              1.0f / 16.0f, 1.0f);
        if (!f->moving && script_done && f->version == want_version && f->stats.settled && f->stats.stand_ins == 0)
          ++settled_frames;
      }
      const bt::vk::FrameStats& fs = f->stats;
      // Corrupt or unreadable bricks: said once each on stderr and kept in the panel, while the
      // image keeps their parents' values.
      for (size_t k = ps.errors.size(); k < f->errors.size(); ++k)
        std::fprintf(stderr, "bt-view: %s (those bricks stay at their parents' values)\n", f->errors[k].c_str());
      if (f->errors.size() > ps.errors.size()) ps.errors = f->errors;
      const bool full = f->image.width == fw && f->image.height == fh && !f->moving;
      const bool auto_shot = shot_after && settled_frames >= shot_after && full && f->version == want_version;
      const bool capture = (want_shot && full) || auto_shot;
      std::vector<unsigned char> px = bt::to_srgb8(f->image);
      in.events = 0;
      const bool shown = show(px, f->image.width, f->image.height, capture, capture && auto_shot && !ui_shot_path.empty());
      if (shown && !shown_first) {
        shown_first = true;
        std::printf("bt-view: first image %.0f ms after opening\n",
                    std::chrono::duration<double, std::milli>(clock::now() - t_open).count());
      }
      if (capture && shown) {
        int cw = 0, ch = 0;
        const auto& cap = presenter.last_capture(cw, ch);
        if (!cap.empty() && cw == fw && ch == fh) save_shot(cap, cw, ch, f->scene);
        else
          save_shot(px, f->image.width, f->image.height, f->scene);  // the swapchain cannot be read back: the bytes it was given
        if (auto_shot && !ui_shot_path.empty()) {
          const auto& ui_cap = presenter.last_overlay_capture(cw, ch);
          if (ui_cap.empty())
            throw bt::Error(ui_shot_path +
                            ": the window with its panels could not be read back (--no-ui, or a swapchain without copies)");
          bt::write_png8(ui_shot_path, cw, ch, ui_cap);
          std::printf("bt-view: screenshot with panels %s (%dx%d)\n", ui_shot_path.c_str(), cw, ch);
        }
        want_shot = false;
        if (auto_shot && quit) done = true;
      }
      const double sc = double(f->image.width) / double(std::max(fw, 1));
      char title[256];
      char building[64] = "";
      if (!built)
        std::snprintf(building, sizeof building, "  building %.0f%% (%d of %d trees)", 100.0 * live->progress(),
                      live->trees_built(), forest.num_trees());
      std::snprintf(title, sizeof title, "bt-view  %s  %.0f ms  %dx%d (x%.2f)  resident %zu  pending %zu  %.1f MB/s%s%s%s",
                    scene.params.mode == bt::RenderMode::Iso ? ("iso " + std::to_string(scene.params.iso_value)).c_str()
                                                             : bt::mode_name(scene.params.mode),
                    f->ms, f->image.width, f->image.height, sc, fs.resident, fs.pending, fs.load_mb_s,
                    fs.converged && built ? "  converged" : "",
                    fs.accumulated > 1 ? ("  avg " + std::to_string(fs.accumulated)).c_str() : "", building);
      glfwSetWindowTitle(window, title);
      ps.hud = title + 9;
      const double secs = std::chrono::duration<double>(clock::now() - t_open).count();
      if (stats) std::printf("%s\n", title + 9);
      if (bench)
        std::fprintf(bench, "%.3f,%u,%.2f,%d,%d,%.3f,%d,%zu,%zu,%d,%d,%d,%d\n", secs, fs.frame, f->ms, f->image.width,
                     f->image.height, sc, f->moving ? 1 : 0, fs.resident, fs.pending, fs.settled ? 1 : 0, fs.converged ? 1 : 0,
                     fs.accumulated, built ? forest.num_trees() : live->trees_built());
      if (exit_after > 0 && secs >= exit_after) done = true;
      last = std::move(f);
      last_px = std::move(px);
    }
    if (bench) {
      std::fclose(bench);
      std::filesystem::rename(bench_csv + ".partial", bench_csv);
    }
    const int msgs = vr.context().validation_messages() + presenter.validation_messages();
    if (msgs > 0) throw bt::Error(std::to_string(msgs) + " Vulkan validation messages");
    return 0;
  });
}
