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
#include <memory>
#include <optional>
#include <string>
#include <vector>

#include "forest.h"
#include "forest_cache.h"
#include "frame_log.h"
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
#include "view_cli.h"
#include "vulkan_renderer.h"
#include "window_input.h"

namespace {
std::string glfw_error;
}  // namespace

int main(int argc, char** argv) {
  CLI::App app{
      "Look at a Bricktree forest in a window, streaming bricks as the view asks for them. Other inputs\n"
      "(raw, NRRD, MetaImage, NIfTI, TIFF, HDF5) are built into a lossless forest in --cache first.\n"
      "Mouse: left drag orbits, right or middle drag pans, the wheel zooms.\n"
      "Keys: S screenshot (+ scene for bt-render), H shading, C culling, L level of detail (0/1/2/4/8 px),\n"
      "[ ] step size, - = opacity, T streaming strategy, P next transfer function (--tf-dir), M render mode\n"
      "(DVR, MIP, isosurface), , . iso-value, R reset view, F1 panels on/off, Q or Esc quit."};
  bt::view::ViewCli c;
  bt::view::add_view_options(app, c);
  return bt::tool::run("bt-view", app, argc, argv, [&]() -> int {
    using clock = std::chrono::steady_clock;
    const auto t_open = clock::now();
    const std::vector<bt::view::ScriptStep> script =
        c.script_path.empty() ? std::vector<bt::view::ScriptStep>{} : bt::view::load_script(c.script_path);
    const std::vector<std::string> tf_files = bt::view::check_view_options(c);
    // A non-forest input is built into the cache while the window shows it growing: stand-ins
    // at once, each tree as it lands (viewer/live_build.h); --build-first builds it beforehand.
    std::unique_ptr<bt::view::LiveBuild> live;
    const auto say = [](const std::string& line) { std::printf("bt-view: %s\n", line.c_str()); };
    if (c.build_first || bt::is_forest_folder(c.input)) {
      c.input = bt::tool::forest_for(c.input, c.cache_dir, c.cache_n, say);
    } else {
      const bt::tool::CacheEntry e = bt::tool::cache_entry(c.input, c.cache_dir);
      if (e.ready) {
        say("using the forest built earlier: " + e.out);
      } else {
        auto reader = bt::tool::open_for_cache(e);
        say("building a lossless forest of " + bt::tool::describe_input(e, *reader) + " into " + e.out +
            ", showing it meanwhile");
        bt::BuildOptions bo;
        bo.brick_size = c.cache_n;
        live = std::make_unique<bt::view::LiveBuild>(std::move(reader), e.out, bo);
      }
      c.input = e.out;
    }
    bt::Forest forest = live ? live->forest() : bt::Forest::open(c.input);
    const bt::VolumeFrame frame = bt::frame_of(forest.meta());
    bt::view::Look look;
    bt::Scene& scene = look.scene;
    if (!c.scene_path.empty()) {
      scene = bt::load_scene(c.scene_path);
    } else {
      scene.camera = bt::default_camera(frame, c.width, c.height);
      scene.tf = bt::default_transfer_function(forest.meta());
    }
    if (!c.tf_path.empty()) scene.tf = bt::load_transfer_function(c.tf_path);
    bt::resolve_window(scene.tf, forest.meta());
    scene.source.path = c.input;
    scene.source.threshold = forest.meta().threshold;
    look.home = scene.camera;
    look.base_tf = scene.tf;

    glfwSetErrorCallback([](int, const char* msg) { glfw_error = msg; });
    if (!glfwInit())
      throw bt::Error("cannot open a window (" + glfw_error + "); is DISPLAY set? Headless: use bt-render, or run under Xvfb");
    struct GlfwGuard {
      ~GlfwGuard() { glfwTerminate(); }
    } glfw_guard;
    glfwWindowHint(GLFW_CLIENT_API, GLFW_NO_API);
    GLFWwindow* window = glfwCreateWindow(c.width, c.height, "bt-view", nullptr, nullptr);
    if (!window) throw bt::Error("cannot create a window (" + glfw_error + ")");
    bt::view::Input in;
    bt::view::install_callbacks(window, in);

    bt::view::Presenter presenter(window, c.device, c.validation);
    bt::view::Panels panels(window, presenter);
    panels.visible = !c.no_ui;
    in.ui = &panels;
    bt::vk::RendererOptions ro;
    ro.context.device = c.device;
    ro.context.validation = c.validation;
    bt::vk::VulkanRenderer vr(ro);
    const size_t budget = c.budget_s.empty() ? vr.default_budget(forest) : size_t(bt::tool::parse_size("--budget", c.budget_s));
    vr.open_forest(forest, budget);
    bt::vk::StreamOptions so;
    so.strategy = bt::vk::parse_strategy(c.strategy_s);
    so.accumulate = c.accumulate > 0;
    std::printf("bt-view: %s (%s, renderer %s, window %s)\n", c.input.c_str(), bt::vk::strategy_name(so.strategy),
                vr.context().device_name().c_str(), presenter.device_name().c_str());

    bt::view::BenchCsv bench(c.bench_csv);
    size_t step_at = 0;
    int still_left = 0;
    float scale = 0.5f;
    auto last_input = clock::now() - std::chrono::hours(1);
    int settled_frames = 0, shots = 0;
    bool want_shot = false, done = false, shown_first = false;
    bool script_waits = false;   // a script command was applied: the next one waits for a frame
    bool script_moving = false;  // a scripted move whose frame has not arrived yet
    const auto save_shot = [&](const std::vector<unsigned char>& px, int w, int h, const bt::Scene& rendered) {
      bt::view::save_screenshot(c.shot_path, shots, px, w, h, rendered);
    };

    // The render thread; the window thread below handles input, presents and never waits for a
    // frame. Declared last among the things it uses, so it is stopped (joined) first.
    bt::view::RenderLoop loop(vr, so, c.accumulate,
                              live ? bt::view::RenderLoop::Between([&](bt::vk::Streamer& st) { return live->apply(st); })
                                   : bt::view::RenderLoop::Between{});
    bool said_built = !live;
    uint64_t want_version = 0;
    bt::Scene requested;
    bool requested_moving = false;
    bool have_request = false;
    std::optional<bt::view::Frame> last;  // the frame on screen
    std::vector<unsigned char> last_px;   // its bytes, for redrawing the panels over it
    bt::view::PanelState ps;
    ps.scene = &scene;
    ps.base_tf = &look.base_tf;
    ps.opacity = &look.opacity;
    ps.strategy = &so.strategy;
    ps.meta = forest.meta();
    ps.tf_choices = bt::preset_names();
    ps.tf_choices.insert(ps.tf_choices.end(), tf_files.begin(), tf_files.end());
    // Lays the panels out (applying their edits) and presents `px` under them.
    const auto show = [&](const std::vector<unsigned char>& px, int w, int h, bool capture, bool capture_ui) {
      ps.tf_changed = ps.strategy_changed = false;
      panels.build(ps);
      if (ps.tf_changed) look.apply_tf();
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
      if (c.exit_after > 0 && std::chrono::duration<double>(clock::now() - t_open).count() >= c.exit_after) break;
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
        switch (bt::view::apply_key(key, look, so.strategy, tf_files, forest.meta())) {
          case bt::view::KeyAction::Quit: glfwSetWindowShouldClose(window, GLFW_TRUE); break;
          case bt::view::KeyAction::Screenshot: want_shot = true; break;
          case bt::view::KeyAction::StrategyChanged: loop.set_strategy(so.strategy); break;
          case bt::view::KeyAction::TogglePanels: panels.visible = !panels.visible; break;
          case bt::view::KeyAction::None: break;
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
      if (moving) want.params.step = std::min(8.0f, scene.params.step * c.motion_step);
      // ... and coarser bricks: what is smaller than a pixel of the reduced image cannot show,
      // and its walk, fetches and loads would cost the motion frame and the streaming behind it.
      if (moving && c.motion_lod > 0) want.params.lod_pixels = std::max(scene.params.lod_pixels, c.motion_lod);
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
        forest = bt::Forest::open(c.input);  // the real value range and histogram, for presets' windows
        ps.meta = forest.meta();
        std::printf("bt-view: built %d trees in %.1f s: %s\n", forest.num_trees(),
                    std::chrono::duration<double>(clock::now() - t_open).count(), c.input.c_str());
      }
      ps.build_progress = built ? -1.0f : float(live->progress());
      if (!f) {
        // Nothing new. A pending screenshot of a settled view that can no longer change is taken
        // from the frame on screen.
        if (last && c.shot_after && script_done && !script_waits && last->version == want_version && loop.idle() &&
            last->stats.settled && last->stats.stand_ins == 0 && last->image.width == fw && last->image.height == fh &&
            settled_frames < c.shot_after) {
          settled_frames = c.shot_after;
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
              float(f->scene.camera.width) / float(std::max(fw, 1)) * float(std::sqrt(c.motion_ms / std::max(f->ms, 1.0))),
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
      const bool auto_shot = c.shot_after && settled_frames >= c.shot_after && full && f->version == want_version;
      const bool capture = (want_shot && full) || auto_shot;
      std::vector<unsigned char> px = bt::to_srgb8(f->image);
      in.events = 0;
      const bool shown = show(px, f->image.width, f->image.height, capture, capture && auto_shot && !c.ui_shot_path.empty());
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
        if (auto_shot && !c.ui_shot_path.empty()) {
          const auto& ui_cap = presenter.last_overlay_capture(cw, ch);
          if (ui_cap.empty())
            throw bt::Error(c.ui_shot_path +
                            ": the window with its panels could not be read back (--no-ui, or a swapchain without copies)");
          bt::write_png8(c.ui_shot_path, cw, ch, ui_cap);
          std::printf("bt-view: screenshot with panels %s (%dx%d)\n", c.ui_shot_path.c_str(), cw, ch);
        }
        want_shot = false;
        if (auto_shot && c.quit) done = true;
      }
      const double sc = double(f->image.width) / double(std::max(fw, 1));
      char building[64] = "";
      if (!built)
        std::snprintf(building, sizeof building, "building %.0f%% (%d of %d trees)", 100.0 * live->progress(),
                      live->trees_built(), forest.num_trees());
      const std::string title = bt::view::frame_title(scene, *f, sc, fs.converged && built, building);
      glfwSetWindowTitle(window, title.c_str());
      ps.hud = title.substr(9);  // without "bt-view  "
      const double secs = std::chrono::duration<double>(clock::now() - t_open).count();
      if (c.stats) std::printf("%s\n", ps.hud.c_str());
      bench.row(secs, *f, sc, built ? forest.num_trees() : live->trees_built());
      if (c.exit_after > 0 && secs >= c.exit_after) done = true;
      last = std::move(f);
      last_px = std::move(px);
    }
    bench.close();
    const int msgs = vr.context().validation_messages() + presenter.validation_messages();
    if (msgs > 0) throw bt::Error(std::to_string(msgs) + " Vulkan c.validation messages");
    return 0;
  });
}
