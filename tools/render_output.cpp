// SPDX-License-Identifier: Apache-2.0
// What bt-render writes besides the image (render_output.h).
#include "render_output.h"

#include <algorithm>
#include <cstdio>
#include <filesystem>

#include "errors.h"
#include "file_io.h"
#include "interrupt.h"
#include "output_guard.h"
#include "trace.h"

namespace bt::tool {

namespace {
const std::string kFramesHeader = "frame,seconds,resident,pending,image\n";
const std::string kStatsHeader =
    "view,frame,seconds,render_ms,resident,resident_MiB,pool_MiB,requested,pending,loaded,evicted,failed,load_MBps,"
    "accumulated,budget_limited,converged,pipeline_ms\n";
}  // namespace

std::string view_output(const RenderCli& c, int v) {
  if (c.orbit == 0) return c.output;
  const std::filesystem::path p(c.output);
  char num[16];
  std::snprintf(num, sizeof num, "_%04d", v + 1);
  return (p.parent_path() / (p.stem().string() + num + p.extension().string())).string();
}

void check_render_outputs(const RenderCli& c) {
  OutputPlan plan;
  plan.read(c.input);
  plan.read(c.scene_path);
  if (std::filesystem::exists(c.tf_path)) plan.read(c.tf_path);  // else a preset's name
  for (int v = 0; v < std::max(c.orbit, 1); ++v) plan.write(view_output(c, v), {OutputKind::Image, false, {}});
  plan.write(c.save_scene, {OutputKind::Scene, false, {}});
  plan.write(c.stats_csv, {OutputKind::Csv, false, kStatsHeader});
  plan.write(c.save_frames, {OutputKind::Folder, false, {}});
  plan.check();
}

StreamLog::StreamLog(const RenderCli& c) : c_(c), frames_csv_(kFramesHeader), stats_rows_(kStatsHeader) {
  if (!c.save_frames.empty()) std::filesystem::create_directories(c.save_frames);
}

void StreamLog::frame(int view_no, int frame_no, double secs, const vk::FrameStats& fs, const Image& img) {
  if (frames_done == 0) first_frame_ms = secs * 1e3;
  ++frames_done;
  if (!c_.save_frames.empty()) {
    char name[48];
    if (c_.orbit > 0) std::snprintf(name, sizeof name, "view_%04d_frame_%05d.exr", view_no + 1, frame_no + 1);
    else std::snprintf(name, sizeof name, "frame_%05d.exr", frame_no + 1);
    write_image(c_.save_frames + "/" + name, img);
    frames_csv_ += std::to_string(frames_done) + "," + std::to_string(secs) + "," + std::to_string(fs.resident) + "," +
                   std::to_string(fs.pending) + "," + name + "\n";
  }
  if (c_.stats)
    std::printf(
        "frame %u  %.1f ms  resident %zu (%.1f MiB of a %.1f MiB pool)  requested %zu  pending %zu  "
        "loaded %zu  evicted %zu  failed %zu  %.1f MB/s  accumulated %d%s%s\n",
        fs.frame, fs.render_ms, fs.resident, double(fs.resident_bytes) / 1048576.0, double(fs.pool_bytes) / 1048576.0,
        fs.requested, fs.pending, fs.committed, fs.evicted, fs.failed, fs.load_mb_s, fs.accumulated,
        fs.budget_limited ? "  budget-limited" : "", fs.converged ? "  converged" : "");
  if (!c_.stats_csv.empty()) {
    char row[320];
    std::snprintf(row, sizeof row, "%d,%u,%.4f,%.2f,%zu,%.3f,%.3f,%zu,%zu,%zu,%zu,%zu,%.2f,%d,%d,%d,%.2f\n", view_no + 1,
                  fs.frame, secs, fs.render_ms, fs.resident, double(fs.resident_bytes) / 1048576.0,
                  double(fs.pool_bytes) / 1048576.0, fs.requested, fs.pending, fs.committed, fs.evicted, fs.failed, fs.load_mb_s,
                  fs.accumulated, fs.budget_limited ? 1 : 0, fs.converged ? 1 : 0, fs.pipeline_ms);
    stats_rows_ += row;
  }
}

void StreamLog::write() const {
  if (!c_.save_frames.empty())
    write_text_output(c_.save_frames + "/frames.csv", frames_csv_, {OutputKind::Csv, false, kFramesHeader});
  if (!c_.stats_csv.empty()) write_text_output(c_.stats_csv, stats_rows_, {OutputKind::Csv, false, kStatsHeader});
}

Image stream_view(vk::Streamer& s, const Scene& view, int view_no, const RenderCli& c, Clock::time_point t_load, StreamLog& log) {
  Image img;
  vk::FrameStats fs;
  const int max_frames = c.frames > 0 ? c.frames : 100000;
  const auto t_view = view_no == 0 ? t_load : Clock::now();  // the first view counts from opening
  for (int f = 0; f < max_frames; ++f) {
    throw_if_interrupted();
    // No loads after the last frame allowed: nothing would show them (a one-frame render would
    // read level 1 of every tree, 15 ms at 8 GiB, and wait for it before writing).
    img = s.frame(view, &fs, f + 1 < max_frames);
    trace("frame");
    log.frame(view_no, f, std::chrono::duration<double>(Clock::now() - t_load).count(), fs, img);
    const bool done = (fs.converged || fs.settled) && fs.accumulated >= c.accumulate;
    const double view_secs = std::chrono::duration<double>(Clock::now() - t_view).count();
    if (done || (c.time_budget > 0 && view_secs >= c.time_budget)) break;
    // The next frame should see what this one asked for: a converging render (not an
    // interactive one) waits for the loads.
    if (f + 1 < max_frames) s.wait_for_loads();
  }
  log.converged = fs.converged;
  log.limited = log.limited || fs.budget_limited;
  return img;
}

void check_sort_last(const RenderCli& c, bool is_forest, const Scene& scene) {
  if (!is_forest || c.cpu || c.gold)
    throw Error("under mpirun, bt-render renders a forest with the Vulkan renderer (not a raw volume, --cpu or --gold)");
  if (scene.params.mode != RenderMode::Dvr)
    throw Error("under mpirun, only --mode dvr: maximum intensity and isosurfaces do not blend slab by slab");
  if (c.orbit > 0 || c.accumulate > 0 || !c.save_frames.empty())
    throw Error("under mpirun, --orbit, --accumulate and --save-frames are not supported");
}

bool gather_slabs(MpiGroup& world, Image& img, const SlabSplit& split, const Scene& view, const VolumeFrame& frame,
                  glm::vec3 background) {
  const bool root = world.rank() == 0;
  const size_t n = img.rgba.size();
  std::vector<float> all(root ? n * size_t(world.size()) : 0);
  world.gather(img.rgba.data(), n, root ? all.data() : nullptr);
  if (!root) return false;
  std::vector<Image> partials(size_t(world.size()), Image(img.width, img.height));
  for (int r = 0; r < world.size(); ++r)
    std::copy(all.begin() + ptrdiff_t(size_t(r) * n), all.begin() + ptrdiff_t(size_t(r + 1) * n),
              partials[size_t(r)].rgba.begin());
  img = composite_slabs(partials, split, view.camera, frame, background, view.params.termination);
  return true;
}

void print_summary(const RenderCli& c, const Image& img, const std::string& backend, bool bricktree, const RunTimes& t,
                   const ref::RenderStats& st, std::vector<double> repeat_ms, const StreamLog& log, int sort_last_ranks) {
  std::printf("bt-render: %s -> %s (%dx%d, %s, %s)\n", c.input.c_str(),
              c.orbit ? (view_output(c, 0) + " ...").c_str() : c.output.c_str(), img.width, img.height, backend.c_str(),
              bricktree ? "bricktree" : "dense");
  std::printf("  load %.1f ms, render %.1f ms, write %.1f ms", t.load_ms, t.render_ms, t.write_ms);
  if (c.cpu || c.gold)
    std::printf("; %llu samples, %llu skipped by culling", (unsigned long long)st.samples, (unsigned long long)st.skipped);
  std::printf("\n");
  if (!repeat_ms.empty()) {
    std::sort(repeat_ms.begin(), repeat_ms.end());
    double sum = 0;
    for (double x : repeat_ms) sum += x;
    std::printf("  repeated %zu frames: median %.1f ms, mean %.1f ms, min %.1f ms\n", repeat_ms.size(),
                repeat_ms[repeat_ms.size() / 2], sum / double(repeat_ms.size()), repeat_ms.front());
  }
  if (log.frames_done > 0)
    std::printf("  streamed %d frames (%s), first frame %.1f ms after opening; %s%s%s\n", log.frames_done, c.strategy_s.c_str(),
                log.first_frame_ms, log.converged ? "converged" : "not converged",
                log.limited ? ", quality limited by the pool budget" : "",
                sort_last_ranks > 1 ? (" (rank 0 of " + std::to_string(sort_last_ranks) + ", sort-last)").c_str() : "");
}

}  // namespace bt::tool
