// SPDX-License-Identifier: Apache-2.0
#include "frame_log.h"

#include <filesystem>

#include "errors.h"
#include "image.h"

namespace bt::view {

std::string frame_title(const Scene& scene, const Frame& f, double scale, bool converged, const std::string& building) {
  const vk::FrameStats& fs = f.stats;
  char title[256];
  std::snprintf(title, sizeof title, "bt-view  %s  %.0f ms  %dx%d (x%.2f)  resident %zu  pending %zu  %.1f MB/s%s%s%s",
                scene.params.mode == RenderMode::Iso ? ("iso " + std::to_string(scene.params.iso_value)).c_str()
                                                     : mode_name(scene.params.mode),
                f.ms, f.image.width, f.image.height, scale, fs.resident, fs.pending, fs.load_mb_s, converged ? "  converged" : "",
                fs.accumulated > 1 ? ("  avg " + std::to_string(fs.accumulated)).c_str() : "",
                building.empty() ? "" : ("  " + building).c_str());
  return title;
}

BenchCsv::BenchCsv(const std::string& path) : path_(path) {
  if (path_.empty()) return;
  f_ = std::fopen((path_ + ".partial").c_str(), "w");
  if (!f_) throw Error(path_ + ": cannot write");
  std::fprintf(f_,
               "seconds,frame,frame_ms,width,height,scale,moving,resident,pending,settled,converged,accumulated,trees_built\n");
}

BenchCsv::~BenchCsv() {
  if (f_) std::fclose(f_);  // left as .partial: the viewer stopped before close()
}

void BenchCsv::row(double seconds, const Frame& f, double scale, int trees_built) {
  if (!f_) return;
  const vk::FrameStats& fs = f.stats;
  std::fprintf(f_, "%.3f,%u,%.2f,%d,%d,%.3f,%d,%zu,%zu,%d,%d,%d,%d\n", seconds, fs.frame, f.ms, f.image.width, f.image.height,
               scale, f.moving ? 1 : 0, fs.resident, fs.pending, fs.settled ? 1 : 0, fs.converged ? 1 : 0, fs.accumulated,
               trees_built);
}

void BenchCsv::close() {
  if (!f_) return;
  const bool ok = std::fclose(f_) == 0;
  f_ = nullptr;
  if (!ok) throw Error(path_ + ".partial: cannot write");
  std::filesystem::rename(path_ + ".partial", path_);
}

void save_screenshot(const std::string& path, int& shots, const std::vector<unsigned char>& px, int w, int h,
                     const Scene& rendered) {
  std::string out = path;
  if (out.empty()) {
    char name[32];
    std::snprintf(name, sizeof name, "bt-view-%03d.png", ++shots);
    out = name;
  }
  write_png8(out, w, h, px);
  Scene saved = rendered;
  saved.camera.width = w;
  saved.camera.height = h;
  saved.params.jitter_frame = 0;
  const std::string scene_out = std::filesystem::path(out).replace_extension(".json").string();
  save_scene(scene_out, saved);
  std::printf("bt-view: screenshot %s (%dx%d), scene %s\n", out.c_str(), w, h, scene_out.c_str());
}

}  // namespace bt::view
