// SPDX-License-Identifier: Apache-2.0
#pragma once
// Ray-guided streaming (paper, Sec. 5): after each frame the host reads the shader's requests,
// loader threads read those bricks from the tree files straight into free or evicted pool slots,
// and the next frame sees them. The render thread only renders, commits finished loads and
// schedules new ones; nothing a frame in flight reads is ever written.
#include <chrono>
#include <condition_variable>
#include <cstdint>
#include <deque>
#include <map>
#include <mutex>
#include <set>
#include <string>
#include <thread>
#include <vector>

#include "accumulator.h"
#include "brick_pool.h"
#include "vulkan_renderer.h"

namespace bt::vk {

enum class Strategy { Tree, Brick, Level };
Strategy parse_strategy(const std::string& s);  // "tree", "brick", "level"
const char* strategy_name(Strategy s);

struct StreamOptions {
  Strategy strategy = Strategy::Level;
  int loader_threads = 4;  // reads are I/O bound: more threads than cores is fine
  // Loads in flight at most (0: no limit; kAutoLoads: about 64 MiB of values, Streamer::schedule):
  // bounds the memory of pending loads, which a view of a huge volume can ask for by the million
  // in one frame, and how long a new view's requests wait behind an old one's.
  static constexpr size_t kAutoLoads = ~size_t(0);
  size_t max_loads_per_frame = kAutoLoads;
  // Progressive accumulation, a switch apart from streaming: while the view stays the same and
  // no brick arrives, frames are jittered (rm::jitter) and averaged; anything else restarts it.
  bool accumulate = false;
  // Tests: count the loads of every brick (load_counts()); a map entry per brick ever loaded,
  // so off by default.
  bool count_loads = false;
};

struct FrameStats {
  uint32_t frame = 0;
  size_t resident = 0, resident_bytes = 0, pool_bytes = 0;
  size_t requested = 0;  // new requests the frame made (not already pending or failed)
  size_t pending = 0;    // loads scheduled and not yet visible to a frame
  size_t committed = 0;  // loads the frame saw for the first time
  size_t evicted = 0;
  size_t failed = 0;  // bricks given up on after a read error
  double render_ms = 0, load_mb_s = 0;
  double pipeline_ms = 0;           // of render_ms, creating pipelines (VulkanRenderer::last_pipeline_ms)
  bool budget_limited = false;      // requests left unserved because every slot is in use
  bool waiting_for_stamps = false;  // the pool is full: the next frame records use, then evicts
  size_t scheduled = 0;             // loads started after this frame
  bool converged = false;           // nothing requested, nothing pending
  // Nothing pending and nothing more can be loaded: converged, or held by the budget. Further
  // frames of this view are identical.
  bool settled = false;
  int accumulated = 0;  // frames in the returned average (0: accumulation off)
  int stand_ins = 0;    // trees of a live forest that were stand-ins in this frame (not final)
};

class Streamer {
 public:
  Streamer(VulkanRenderer& r, const StreamOptions& o);
  ~Streamer();
  Streamer(const Streamer&) = delete;
  Streamer& operator=(const Streamer&) = delete;

  // Commits the loads that have finished, renders, and schedules loads for what it asked for;
  // with `load` false (no frame follows: the last of a render), only counts the requests.
  Image frame(const Scene& s, FrameStats* stats = nullptr, bool load = true);
  void wait_for_loads();  // blocks until every scheduled load has finished (not committed)
  // A live forest's build (VulkanRenderer::replace_tree, adopt_forest), between frames; the
  // accumulation restarts.
  void replace_tree(const TreeInfo& built);
  void adopt_forest(const Forest& f);
  // Read errors, once per tree file: "path: problem".
  std::vector<std::string> errors() const;
  // Wall-clock seconds during which at least one load was in flight, and bricks committed.
  double load_seconds() const;
  uint64_t bricks_loaded() const { return bricks_loaded_; }
  uint64_t bytes_loaded() const { return bytes_loaded_; }  // their values and Indexbricks
  // How many times each brick was loaded, with StreamOptions::count_loads (tests bound reloads).
  const std::map<uint64_t, int>& load_counts() const { return load_counts_; }

 private:
  struct Item {
    NodeKey key;
    NodeKey parent;
    int cell = 0;
    int level = 0;
    int32_t value_slot = -1, index_slot = -1;
    std::byte* dst = nullptr;  // the slot's values, or its staging ring slot
    NodeData data;
  };
  // Bricks of one level of one tree, in id order, near each other in its file: one read per
  // array over their span (BrickReader::read_run).
  struct Job {
    std::vector<Item> items;
    std::string error;
  };
  void commit_finished(FrameStats& st);
  void schedule(const Scene& s, FrameStats& st, bool load);
  void worker();

  VulkanRenderer& r_;
  BrickPool& pool_;
  StreamOptions o_;
  std::set<uint64_t> pending_, failed_;
  // Bricks above the finest level that came back with an Indexbrick while no index slot was
  // free (loaded with a value slot only): from then on scheduled as inner, which evicts for one.
  std::set<uint64_t> needs_index_;
  std::map<uint64_t, int> pending_parents_;  // parent -> children in flight: not evictable
  std::map<uint64_t, int> load_counts_;
  std::set<std::string> error_files_;
  std::vector<std::string> errors_;
  uint64_t bytes_loaded_ = 0, bricks_loaded_ = 0;
  size_t trees_replaced_ = 0;  // since the last frame
  double busy_seconds_ = 0;    // under mu_
  std::chrono::steady_clock::time_point busy_since_;
  std::chrono::steady_clock::time_point last_frame_ = std::chrono::steady_clock::now();

  mutable std::mutex mu_;
  std::condition_variable work_cv_, done_cv_;
  std::deque<Job> queue_;
  std::vector<Job> done_;
  size_t in_flight_ = 0;
  bool stop_ = false;
  std::vector<std::thread> threads_;

  Accumulator acc_;
  std::string acc_view_;  // the scene the accumulation is for (JSON)
};

}  // namespace bt::vk
