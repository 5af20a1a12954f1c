// SPDX-License-Identifier: Apache-2.0
#pragma once
// What bt-view says about its frames: the window title (also the --stats line and the panels'
// HUD), the --bench CSV, and screenshots with the scene they show.
#include <cstdio>
#include <string>
#include <vector>

#include "render_loop.h"
#include "scene.h"

namespace bt::view {

// `building`: the live build's "building 40% (3 of 8 trees)", or empty.
std::string frame_title(const Scene& scene, const Frame& f, double scale, bool converged, const std::string& building);

// One row per frame, written to PATH.partial and renamed to PATH by close(), so that a viewer
// stopped early leaves no CSV that looks complete.
class BenchCsv {
 public:
  explicit BenchCsv(const std::string& path);  // empty: no CSV
  ~BenchCsv();
  BenchCsv(const BenchCsv&) = delete;
  BenchCsv& operator=(const BenchCsv&) = delete;
  void row(double seconds, const Frame& f, double scale, int trees_built);
  void close();

 private:
  std::string path_;
  std::FILE* f_ = nullptr;
};

// Writes the image as PNG (to `path`, or bt-view-NNN.png counting `shots`) and its scene beside
// it as .json, at the image's size.
void save_screenshot(const std::string& path, int& shots, const std::vector<unsigned char>& px, int w, int h,
                     const Scene& rendered);

}  // namespace bt::view
