// SPDX-License-Identifier: Apache-2.0
#pragma once
// bt-view's background build: a raw (or NRRD, NIfTI, ...) input is built into its cache folder
// on a thread of its own while the viewer renders the live forest (Forest::live): stand-in roots
// first (core/standin.h), each tree as soon as its files are written, and the finished forest,
// at its final place, once the build has moved it there.
#include <atomic>
#include <deque>
#include <exception>
#include <memory>
#include <mutex>
#include <optional>
#include <string>
#include <thread>

#include "builder.h"
#include "forest.h"
#include "streamer.h"
#include "volume_reader.h"

namespace bt::view {

class LiveBuild {
 public:
  // Reads the stand-ins now (one plane per root-cell layer); start() builds into `out`.
  LiveBuild(std::unique_ptr<VolumeReader> input, const std::string& out, BuildOptions o);
  // bt-view starts the build once its first image is on screen: on a machine of a few cores the
  // builder would otherwise delay that image by as long again.
  void start();
  bool started() const { return thread_.joinable(); }
  // Cancels a build still running and waits for it; its temporary folder is removed.
  ~LiveBuild();
  LiveBuild(const LiveBuild&) = delete;
  LiveBuild& operator=(const LiveBuild&) = delete;

  const Forest& forest() const { return live_; }  // the live forest to open
  // The render thread, between frames: puts the trees that landed in place of their stand-ins,
  // and the finished forest once there is one. True when anything changed. Rethrows the
  // build's error.
  bool apply(vk::Streamer& st);
  double progress() const;  // bytes of the input built, 0..1
  int trees_built() const { return trees_built_.load(); }
  bool finished() const { return adopted_.load(); }  // the finished forest was applied

 private:
  std::unique_ptr<VolumeReader> input_;
  std::string out_;
  Forest live_;
  std::atomic<bool> cancel_{false}, adopted_{false};
  std::atomic<uint64_t> done_{0}, total_{1};
  std::atomic<int> trees_built_{0};
  // Held while trees are put in from the temporary folder; the build takes it before the
  // folder is renamed, after which the trees still queued come from the finished forest.
  std::mutex apply_mu_;
  std::mutex mu_;  // the queue, the result
  std::deque<TreeInfo> landed_;
  bool publishing_ = false;
  std::optional<Forest> finished_;
  std::exception_ptr error_;
  BuildOptions opts_;
  std::thread thread_;
};

}  // namespace bt::view
