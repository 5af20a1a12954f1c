// SPDX-License-Identifier: Apache-2.0
// bt-render: headless rendering of a forest (bricktree shader) or a raw volume (dense baseline
// shader) to PNG or EXR, through Vulkan (lavapipe here) or, with --cpu, the CPU reference.
// A forest streams into a brick pool from its roots, frame after frame, until it converges
// (or --frames / --time-budget say stop); the last frame is written. Its options and scene are
// in render_cli.h, its input in render_input.h, what it writes besides the image in render_output.h.
#include <algorithm>
#include <chrono>
#include <cstdio>
#include <filesystem>
#include <future>
#include <memory>
#include <optional>

#include "forest.h"
#include "image.h"
#include "mpi_group.h"
#include "orbit.h"
#include "reference_renderer.h"
#include "render_cli.h"
#include "render_input.h"
#include "render_output.h"
#include "scene.h"
#include "sort_last.h"
#include "streamer.h"
#include "tool_main.h"
#include "trace.h"
#include "vulkan_renderer.h"

int main(int argc, char** argv) {
  // Under mpirun the ranks render slabs of trees, sort-last (docs/MPI.md); alone, nullptr.
  const std::unique_ptr<bt::tool::MpiGroup> world = bt::tool::mpi_world(&argc, &argv);
  CLI::App app{"Render a Bricktree forest (or a raw volume with its sidecar, dense) to PNG or EXR."};
  bt::tool::RenderCli c;
  bt::tool::add_render_options(app, c);
  const std::function<int()> body = [&]() -> int {
    const auto t0 = bt::tool::Clock::now();
    bt::trace("main");
    if (!app.get_option("--height")->count()) c.height = c.width;
    c.stats = app.get_option("--stats")->count() > 0;
    if (!c.stats_csv.empty() && std::filesystem::path(c.stats_csv).extension() != ".csv")
      throw bt::Error(c.stats_csv + ": --stats writes a .csv file");
    bt::tool::check_render_outputs(c);
    // The Vulkan side lives across the views of a turntable: the pool keeps what earlier views
    // loaded, and each view streams only what it adds.
    std::optional<bt::vk::VulkanRenderer> vr;
    const auto vulkan = [&]() -> bt::vk::VulkanRenderer& {
      if (!vr) {
        bt::vk::RendererOptions ro;
        ro.context.device = c.device;
        ro.context.validation = c.validation;
        ro.staging = c.staging;
        vr.emplace(ro);
        bt::trace("vulkan context");
      }
      return *vr;
    };
    // The Vulkan context (35 ms on lavapipe) is made while the forest's metadata is read.
    std::future<void> vulkan_made;
    if (bt::is_forest_folder(c.input) && !c.cpu && !c.gold) vulkan_made = std::async(std::launch::async, [&] { vulkan(); });
    bt::tool::RenderInput in = bt::tool::open_render_input(c, vulkan);
    const auto t_load = bt::tool::Clock::now();
    bt::trace("input opened");
    if (vulkan_made.valid()) vulkan_made.get();
    bt::Scene scene = bt::tool::scene_from_cli(c, app, in.frame, in.data);
    if (c.gold) scene = bt::ref::gold_scene(scene);
    const double threshold = in.is_forest ? in.forest->meta().threshold : 0.0;
    if (!c.scene_path.empty() && !scene.source.path.empty() && scene.source.threshold != threshold)
      std::fprintf(stderr, "bt-render: warning: %s was saved for collapse threshold %g, this input has %g\n",
                   c.scene_path.c_str(), scene.source.threshold, threshold);
    scene.source.path = c.input;
    scene.source.threshold = threshold;
    if (!c.save_scene.empty() && (!world || world->rank() == 0)) bt::save_scene(c.save_scene, scene);
    // Sort-last under mpirun: this rank's slab of trees into a partial image over black; rank 0
    // blends the partials over the real background and writes the image.
    const bool sort_last = world && world->size() > 1;
    const bool speaks = !world || world->rank() == 0;
    std::optional<bt::SlabSplit> split;
    const glm::vec3 final_background = scene.params.background;
    if (sort_last) {
      bt::tool::check_sort_last(c, in.is_forest, scene);
      split = bt::split_slabs(in.forest->meta(), world->size());
      scene.params.background = glm::vec3(0.0f);
    }
    if (!speaks) c.stats = false, c.stats_csv.clear();
    bt::ref::RenderStats st;
    std::string backend = (c.cpu || c.gold) ? "cpu reference" : "";
    std::unique_ptr<bt::vk::Streamer> streamer;
    if (!c.cpu && !c.gold) {
      backend = "vulkan: " + vulkan().context().device_name();
      const auto own = [&] {
        if (split) vr->set_owned_trees(split->owned(in.forest->meta(), world->rank()));
      };
      if (in.is_forest && c.preload) {
        vr->load_forest(*in.forest);
        own();
      } else if (in.is_forest) {
        const size_t budget =
            c.budget_s.empty() ? vr->default_budget(*in.forest) : size_t(bt::tool::parse_size("--budget", c.budget_s));
        vr->open_forest(*in.forest, budget);
        own();
        bt::trace("pool allocated, roots resident");
        bt::vk::StreamOptions so;
        so.strategy = bt::vk::parse_strategy(c.strategy_s);
        so.accumulate = c.accumulate > 0;
        streamer = std::make_unique<bt::vk::Streamer>(*vr, so);
      } else if (!in.dense_packed) {
        vr->load_dense(in.dense.dims, in.dense.v, in.frame);
      }
    }
    if (!c.stats_csv.empty() && !streamer)
      throw bt::Error(c.stats_csv + ": --stats FILE needs a streamed forest (not --cpu, --gold, --preload or a raw input)");
    bt::tool::StreamLog log(c);
    const auto render_view = [&](const bt::Scene& view, int view_no) -> bt::Image {
      if (!vr)
        return (in.is_forest && !c.gold) ? bt::ref::render_forest(in.fd, view, nullptr, &st)
                                         : bt::ref::render_dense(in.dense, in.frame, view, &st);
      if (!streamer) return vr->render(view);
      return bt::tool::stream_view(*streamer, view, view_no, c, t_load, log);
    };
    if (c.repeat > 0 && streamer) throw bt::Error("--repeat renders a finished frame again: use --preload (or a raw input)");
    if (c.repeat > 0 && c.orbit > 0) throw bt::Error("--repeat and --orbit: one view at a time");
    std::vector<double> repeat_ms;
    double write_ms = 0;
    bt::Image img;
    const auto ms_since = [](auto t) { return std::chrono::duration<double, std::milli>(bt::tool::Clock::now() - t).count(); };
    for (int v = 0; v < std::max(c.orbit, 1); ++v) {
      bt::Scene view = scene;
      if (c.orbit > 0) bt::view::orbit(view.camera, 360.0f * float(v) / float(c.orbit), 0.0f);
      img = render_view(view, v);
      // A brick that could not be read (corrupt, truncated, unreadable) stays coarse in the
      // viewer; here it would be an image that differs from the forest's with exit 0.
      if (streamer && !streamer->errors().empty()) throw bt::Error(streamer->errors().front());
      for (int r = 0; r < c.repeat; ++r) {
        bt::throw_if_interrupted();
        const auto t_r = bt::tool::Clock::now();
        render_view(view, v);
        repeat_ms.push_back(ms_since(t_r));
      }
      if (split && !bt::tool::gather_slabs(*world, img, *split, view, in.frame, final_background)) continue;  // not rank 0
      const auto t_w = bt::tool::Clock::now();
      bt::write_image(bt::tool::view_output(c, v), img);
      bt::trace("image written");
      write_ms += ms_since(t_w);
      if (c.orbit > 0 && c.stats) std::printf("view %d of %d -> %s\n", v + 1, c.orbit, bt::tool::view_output(c, v).c_str());
    }
    log.write();
    if (streamer)
      for (const auto& e : streamer->errors())
        std::fprintf(stderr, "bt-render: warning: %s (those bricks stay coarse)\n", e.c_str());
    streamer.reset();
    if (vr && vr->context().validation_messages() > 0)
      throw bt::Error(std::to_string(vr->context().validation_messages()) + " Vulkan validation messages");
    const auto t_end = bt::tool::Clock::now();
    if (!speaks) return 0;
    const auto ms = [](auto a, auto b) { return std::chrono::duration<double, std::milli>(b - a).count(); };
    bt::tool::print_summary(c, img, backend, in.is_forest && !c.gold, {ms(t0, t_load), ms(t_load, t_end) - write_ms, write_ms},
                            st, repeat_ms, log, sort_last ? world->size() : 1);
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
