// SPDX-License-Identifier: Apache-2.0
#pragma once
// What bt-render writes besides the image: its outputs checked before any work, the per-frame
// log of a stream (--stats, its CSV, --save-frames), and the summary it prints.
#include <chrono>
#include <string>

#include "image.h"
#include "mpi_group.h"
#include "reference_renderer.h"
#include "render_cli.h"
#include "scene.h"
#include "sort_last.h"
#include "streamer.h"

namespace bt::tool {

using Clock = std::chrono::steady_clock;

// OUTPUT, or with --orbit OUTPUT_0001.png ... for view v.
std::string view_output(const RenderCli& c, int v);
// Everything the run writes, checked against what it reads (bt::OutputPlan).
void check_render_outputs(const RenderCli& c);

class StreamLog {
 public:
  explicit StreamLog(const RenderCli& c);
  // A streamed frame: its --stats line and CSV row, and with --save-frames its image and row.
  void frame(int view_no, int frame_no, double secs, const vk::FrameStats& fs, const Image& img);
  void write() const;  // the CSVs, once the run is done
  int frames_done = 0;
  double first_frame_ms = 0;
  bool converged = false, limited = false;

 private:
  const RenderCli& c_;
  std::string frames_csv_, stats_rows_;
};

// Streams one view from the pool's state until it converges or settles (and has averaged
// --accumulate frames), or --frames / --time-budget say stop; `t_load` is when the input was
// opened, from which frame times count; the first view's time budget counts from it too.
Image stream_view(vk::Streamer& s, const Scene& view, int view_no, const RenderCli& c, Clock::time_point t_load, StreamLog& log);

// What sort-last rendering under mpirun supports: a forest, DVR, on the Vulkan renderer, one view.
void check_sort_last(const RenderCli& c, bool is_forest, const Scene& scene);
// Sort-last: every rank's partial image of `view` to rank 0, which blends them into `img` over
// `background` and returns true; the other ranks return false.
bool gather_slabs(MpiGroup& world, Image& img, const SlabSplit& split, const Scene& view, const VolumeFrame& frame,
                  glm::vec3 background);

struct RunTimes {
  double load_ms = 0, render_ms = 0, write_ms = 0;
};
void print_summary(const RenderCli& c, const Image& img, const std::string& backend, bool bricktree, const RunTimes& t,
                   const ref::RenderStats& st, std::vector<double> repeat_ms, const StreamLog& log, int sort_last_ranks);

}  // namespace bt::tool
