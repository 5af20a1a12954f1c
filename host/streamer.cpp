// SPDX-License-Identifier: Apache-2.0
#include "streamer.h"

#include <pthread.h>

#include <algorithm>
#include <chrono>
#include <cmath>

#include "errors.h"
#include "trace.h"

namespace bt::vk {

Strategy parse_strategy(const std::string& s) {
  if (s == "tree") return Strategy::Tree;
  if (s == "brick") return Strategy::Brick;
  if (s == "level") return Strategy::Level;
  throw Error("unknown streaming strategy '" + s + "' (tree, brick or level)");
}

const char* strategy_name(Strategy s) {
  switch (s) {
    case Strategy::Tree: return "tree";
    case Strategy::Brick: return "brick";
    default: return "level";
  }
}

Streamer::Streamer(VulkanRenderer& r, const StreamOptions& o) : r_(r), pool_(r.pool()), o_(o) {
  const int n = std::max(1, o.loader_threads);
  for (int i = 0; i < n; ++i) threads_.emplace_back([this] { worker(); });
}

Streamer::~Streamer() {
  {
    std::lock_guard<std::mutex> lock(mu_);
    stop_ = true;
    queue_.clear();
  }
  work_cv_.notify_all();
  for (auto& t : threads_) t.join();
}

void Streamer::worker() {
  (void)pthread_setname_np(pthread_self(), "bt-loader");  // for top -H and perf
  for (;;) {
    Job j;
    {
      std::unique_lock<std::mutex> lock(mu_);
      work_cv_.wait(lock, [&] { return stop_ || !queue_.empty(); });
      if (stop_) return;
      j = std::move(queue_.front());
      queue_.pop_front();
    }
    try {
      // The slots are reserved and unlinked: no frame reads them until the commit. Bricks in
      // the gaps between the job's items are read past.
      // Each item's record is filled in place, not made in a vector of the span and moved.
      const uint32_t first = j.items.front().key.brick, span = j.items.back().key.brick - first + 1;
      thread_local std::vector<std::byte*> dst;
      thread_local std::vector<NodeData*> out;
      dst.assign(span, nullptr);
      out.assign(span, nullptr);
      // The records were made on the render thread megabytes ago: fetched ahead, so that the
      // misses overlap (this loop and read_run's were a quarter of the loaders' samples).
      const size_t n = j.items.size();
      for (size_t q = 0; q < n; ++q) {
        if (q + 8 < n) {
          const char* ahead = reinterpret_cast<const char*>(&j.items[q + 8]);
          __builtin_prefetch(ahead, 1);
          __builtin_prefetch(ahead + sizeof(Item) - 1, 1);
        }
        Item& it = j.items[q];
        dst[it.key.brick - first] = it.dst;
        out[it.key.brick - first] = &it.data;
      }
      r_.reader().read_run(j.items[0].key.tree, first, span, dst.data(), out.data());
    } catch (const std::exception& e) {
      j.error = e.what();
    }
    bool idle;
    {
      std::lock_guard<std::mutex> lock(mu_);
      in_flight_ -= j.items.size();
      idle = in_flight_ == 0;
      if (idle) busy_seconds_ += std::chrono::duration<double>(std::chrono::steady_clock::now() - busy_since_).count();
      done_.push_back(std::move(j));
    }
    // Only wait_for_loads waits, for no load in flight: waking it after every job cost a
    // context switch per job on two cores.
    if (idle) done_cv_.notify_all();
  }
}

void Streamer::wait_for_loads() {
  std::unique_lock<std::mutex> lock(mu_);
  done_cv_.wait(lock, [&] { return in_flight_ == 0; });
}

void Streamer::replace_tree(const TreeInfo& built) {
  r_.replace_tree(built);
  ++trees_replaced_;
}

void Streamer::adopt_forest(const Forest& f) {
  wait_for_loads();  // loaders name tree files by their paths: none may open one meanwhile
  r_.adopt_forest(f);
  ++trees_replaced_;
}

std::vector<std::string> Streamer::errors() const { return errors_; }

double Streamer::load_seconds() const {
  std::lock_guard<std::mutex> lock(mu_);
  double s = busy_seconds_;
  if (in_flight_ > 0) s += std::chrono::duration<double>(std::chrono::steady_clock::now() - busy_since_).count();
  return s;
}

void Streamer::commit_finished(FrameStats& st) {
  std::vector<Job> jobs;
  {
    std::lock_guard<std::mutex> lock(mu_);
    jobs.swap(done_);
  }
  std::vector<std::pair<Item, const std::string*>> done;
  for (Job& j : jobs)
    for (Item& it : j.items) done.emplace_back(std::move(it), &j.error);
  // Breadth-first ids: parents before children, so each commit links at once.
  std::sort(done.begin(), done.end(), [](const auto& a, const auto& b) { return a.first.key.packed() < b.first.key.packed(); });
  for (auto& [it, error] : done) {
    pending_.erase(it.key.packed());
    if (auto p = pending_parents_.find(it.parent.packed()); p != pending_parents_.end() && --p->second == 0)
      pending_parents_.erase(p);
    if (!error->empty()) {
      pool_.release(it.value_slot, it.index_slot);
      failed_.insert(it.key.packed());
      // One report per file: the message names it first, after "corrupt forest: " if it is one.
      static const std::string kCorrupt = "corrupt forest: ";
      const size_t from = error->rfind(kCorrupt, 0) == 0 ? kCorrupt.size() : 0;
      const std::string file = error->substr(from, error->find(':', from) - from);
      if (error_files_.insert(file).second) errors_.push_back(*error);
      continue;
    }
    if (it.index_slot >= 0 && it.data.children.empty()) {  // reserved in case; not an inner node
      pool_.release(-1, it.index_slot);
      it.index_slot = -1;
    }
    if (it.index_slot < 0 && !it.data.children.empty() && !pool_.reserve_index(it.index_slot)) {
      pool_.release(it.value_slot, -1);  // loaded without an index slot, none free now: asked for again as inner
      needs_index_.insert(it.key.packed());
      continue;
    }
    const BrickPool::Link link{it.parent, it.cell};
    pool_.commit(it.key, it.data, it.value_slot, it.index_slot, &link);
    if (o_.count_loads) ++load_counts_[it.key.packed()];
    ++bricks_loaded_;
    bytes_loaded_ += pool_.value_brick_bytes() + it.data.children.size() * sizeof(int32_t);
    ++st.committed;
  }
}

Image Streamer::frame(const Scene& s, FrameStats* out, bool load) {
  using clock = std::chrono::steady_clock;
  FrameStats st;
  const uint64_t bytes_before = bytes_loaded_;
  commit_finished(st);
  st.committed += trees_replaced_;  // a new root is new data: the view is not settled
  trees_replaced_ = 0;
  Scene fs = s;
  if (o_.accumulate) {
    const std::string view = scene_to_json(s);
    if (view != acc_view_ || st.committed > 0) {
      acc_.reset();
      acc_view_ = view;
    }
    fs.params.jitter_frame = uint32_t(acc_.count() + 1);
  }
  const auto t0 = clock::now();
  st.stand_ins = r_.stand_ins();
  Image img = r_.render(fs);
  st.render_ms = std::chrono::duration<double, std::milli>(clock::now() - t0).count();
  st.pipeline_ms = r_.last_pipeline_ms();
  if (o_.accumulate) {
    acc_.add(img);
    img = acc_.mean();
    st.accumulated = acc_.count();
  }
  st.frame = pool_.frame();
  bt::trace("frame: rendered");
  schedule(fs, st, load);
  bt::trace("frame: scheduled");
  const double dt = std::chrono::duration<double>(clock::now() - last_frame_).count();
  last_frame_ = clock::now();
  st.load_mb_s = dt > 0 ? double(bytes_loaded_ - bytes_before) / dt / 1e6 : 0;
  st.resident = pool_.num_resident();
  st.resident_bytes = st.resident * pool_.value_brick_bytes();
  st.pool_bytes = pool_.bytes();
  {
    std::lock_guard<std::mutex> lock(mu_);
    st.pending = pending_.size();
  }
  st.failed = failed_.size();
  st.converged = st.requested == 0 && st.pending == 0;
  st.settled = st.pending == 0 && st.scheduled == 0 && st.committed == 0 && !st.waiting_for_stamps;
  if (out) *out = st;
  return img;
}

void Streamer::schedule(const Scene& s, FrameStats& st, bool load) {
  std::vector<BrickPool::Request> want;
  const int last_level = int(pool_.meta().depth) - 1;
  for (const auto& q : pool_.requests())
    if (!pending_.count(q.key.packed()) && !failed_.count(q.key.packed())) want.push_back(q);
  if (o_.strategy == Strategy::Tree) {
    // Whole trees: every tree that asked for anything gets all its missing bricks, level by
    // level as their parents arrive.
    std::set<int> trees;
    for (const auto& q : want) trees.insert(q.key.tree);
    want.clear();
    for (int t : trees)
      for (const auto& q : pool_.missing_children(t))
        if (!pending_.count(q.key.packed()) && !failed_.count(q.key.packed())) want.push_back(q);
  } else if (o_.strategy == Strategy::Level && load) {
    // Coarse to fine across all trees; within a level, nearest the screen centre first, then
    // nearest the eye - judged by the region of 64 voxels or more a brick lies in (its
    // ancestor's), so that siblings and cousins, which lie together in the file, go out
    // together: when the requests exceed max_loads_per_frame, picking brick by brick scattered a
    // frame's loads over the file in short runs (512^3 N 4: 0.28 s of loads against 0.17 s).
    const VolumeFrame vf = frame_of(pool_.meta());
    const int64_t n = int64_t(pool_.meta().brick_size);
    const glm::vec3 eye = s.camera.eye, fwd = glm::normalize(s.camera.center - s.camera.eye);
    struct Key {
      int level;
      float off_axis, dist;
    };
    std::vector<std::pair<Key, BrickPool::Request>> keyed;
    for (const auto& q : want) {
      Dims org{};
      int64_t span = 1;
      pool_.region(q, org, span);
      while (span < 64 && span < int64_t(pool_.meta().tree_size)) span *= n;
      for (int a = 0; a < 3; ++a) org[a] -= org[a] % span;
      const glm::vec3 c = vf.to_world(glm::vec3(float(org[0]), float(org[1]), float(org[2])) + 0.5f * float(span));
      const glm::vec3 d = c - eye;
      const float len = std::sqrt(glm::dot(d, d));
      keyed.push_back({Key{pool_.level(q), len > 0 ? 1.0f - glm::dot(d, fwd) / len : 0.0f, len}, q});
    }
    std::stable_sort(keyed.begin(), keyed.end(), [](const auto& a, const auto& b) {
      if (a.first.level != b.first.level) return a.first.level < b.first.level;
      if (a.first.off_axis != b.first.off_axis) return a.first.off_axis < b.first.off_axis;
      return a.first.dist < b.first.dist;
    });
    want.clear();
    for (auto& k : keyed) want.push_back(k.second);
  }
  // Strategy::Brick keeps the order the requests were read in.
  st.requested = want.size();
  if (!load) return;
  // By default about 64 MiB of values, 65536 to 262144 bricks: at N = 4 a cap of 65536 split a
  // level's loads over four times as many frames, each selection sparser in the files and so
  // read through more gaps (512^3 float32, level order: 0.134 -> 0.118 s of loads, alternated).
  const size_t cap = o_.max_loads_per_frame != StreamOptions::kAutoLoads
                         ? o_.max_loads_per_frame
                         : std::clamp<size_t>((size_t(64) << 20) / pool_.value_brick_bytes(), 65536, 262144);
  if (cap) {
    size_t in_flight;
    {
      std::lock_guard<std::mutex> lock(mu_);
      in_flight = in_flight_;
    }
    const size_t room = cap > in_flight ? cap - in_flight : 0;
    want.resize(std::min(want.size(), room));
  }
  std::vector<NodeKey> victims;
  size_t next_victim = 0;
  bool victims_listed = false;
  std::vector<Item> items;
  for (const auto& q : want) {
    if (!pool_.can_stage()) break;  // the staging ring is busy: the rest waits a frame
    // Above the finest level a brick may have an Indexbrick or not (a coarse leaf), which its
    // file says only once it is read: an index slot is reserved in case, released at commit
    // if unused. Where every index slot is taken, one without goes on with a value slot only
    // (else a coarse leaf asked for after the inner bricks took every index slot would never
    // load: a stream of a sparse forest stopped short of converging, "limited by the budget"
    // with the whole forest fitting), and one that comes back inner gets a slot at commit, or
    // is asked for again as inner (needs_index_), which evicts for one.
    const bool may_be_inner = pool_.level(q)<last_level, inner = needs_index_.count(q.key.packed())> 0;
    int32_t vs, is;
    const auto reserve = [&] {
      return pool_.reserve(may_be_inner, vs, is) || (may_be_inner && !inner && pool_.reserve(false, vs, is));
    };
    bool ok = reserve();
    while (!ok) {
      if (pool_.last_marked_frame() != pool_.frame()) {
        // No stamps from the frame just rendered: stamp the next one, and evict after it.
        pool_.set_marking(true);
        st.waiting_for_stamps = true;
        break;
      }
      if (!victims_listed) {
        // Bricks the last frame used are never evicted: under a still camera the set of bricks
        // in use only grows, so a budget too small settles instead of cycling.
        victims = pool_.eviction_candidates(pool_.frame(), want.size() * 2 + 16, false);
        victims_listed = true;
      }
      while (next_victim < victims.size() &&
             (pending_parents_.count(victims[next_victim].packed()) || pool_.has_resident_children(victims[next_victim])))
        ++next_victim;
      if (next_victim >= victims.size()) break;
      pool_.evict(victims[next_victim++]);
      ++st.evicted;
      ok = reserve();
    }
    if (!ok) {
      st.budget_limited = !st.waiting_for_stamps;
      break;
    }
    pending_.insert(q.key.packed());
    ++pending_parents_[q.parent.packed()];
    items.push_back(Item{q.key, q.parent, q.cell, pool_.level(q), vs, is, nullptr, {}});
  }
  st.scheduled = items.size();
  if (items.empty()) return;
  // Ids are breadth first, so the bricks a frame asks for of one level of one tree lie close
  // together in its file: one job reads a whole stretch of them (four arrays), gaps of up to
  // kGapBytes of values included, rather than a job per run of siblings. Jobs go out in the
  // strategy's order of their most urgent brick, by chunks (below).
  constexpr size_t kGapBytes = 8192, kMaxSpan = 4096;
  const uint32_t gap = uint32_t(kGapBytes / pool_.value_brick_bytes());
  std::vector<size_t> by_id(items.size());
  for (size_t i = 0; i < by_id.size(); ++i) by_id[i] = i;
  std::sort(by_id.begin(), by_id.end(), [&](size_t a, size_t b) { return items[a].key.packed() < items[b].key.packed(); });
  {
    // The slots were reserved in the strategy's order; handed out again in id order, a job
    // writes ascending slots (consecutive ones in a fresh pool) rather than a scatter over the
    // frame's share of the pool (level order on 512^3: 0.76 -> 0.62 s of loads, one run each).
    std::vector<int32_t> vs, is;
    for (const Item& it : items) {
      vs.push_back(it.value_slot);
      if (it.index_slot >= 0) is.push_back(it.index_slot);
    }
    std::sort(vs.begin(), vs.end());
    std::sort(is.begin(), is.end());
    size_t nv = 0, ni = 0;
    for (size_t i : by_id) {
      Item& it = items[i];
      it.value_slot = vs[nv++];
      if (it.index_slot >= 0) it.index_slot = is[ni++];
      // Where the loader writes, found here: the staging ring's map changes on this thread.
      it.dst = pool_.value_ptr(it.value_slot);
    }
  }
  std::vector<std::pair<size_t, Job>> ranked;  // (rank of its first-scheduled item, job)
  for (size_t i : by_id) {
    Item& it = items[i];
    if (ranked.empty()) {
      ranked.emplace_back(i, Job{});
    } else {
      const Item& last = ranked.back().second.items.back();
      const Item& head = ranked.back().second.items.front();
      if (last.key.tree != it.key.tree || last.level != it.level || it.key.brick - last.key.brick - 1 > gap ||
          it.key.brick - head.key.brick >= kMaxSpan)
        ranked.emplace_back(i, Job{});
    }
    ranked.back().first = std::min(ranked.back().first, i);
    ranked.back().second.items.push_back(std::move(it));
  }
  // In the strategy's order a chunk of about 32 MiB of values at a time (half the default cap),
  // and in file order within a chunk: loaders hopping between the far ends of the files in level
  // order's centre-first order took 12% longer than the same jobs in file order (512^3 float32
  // N 4, alternated; chunks of 8 and 16 MiB won back less of it). A frame's loads
  // are mostly seen by the next frame together; the chunks keep the order where loads take
  // longer than a frame.
  std::vector<size_t> at_file(ranked.size());  // ranked is in file order here
  for (size_t k = 0; k < ranked.size(); ++k) at_file[k] = k;
  std::stable_sort(at_file.begin(), at_file.end(), [&](size_t a, size_t b) { return ranked[a].first < ranked[b].first; });
  const size_t chunk = std::max<size_t>(1, (size_t(32) << 20) / pool_.value_brick_bytes());
  for (size_t k = 0; k < at_file.size();) {
    size_t end = k, bricks = 0;
    while (end < at_file.size() && bricks < chunk) bricks += ranked[at_file[end++]].second.items.size();
    std::sort(at_file.begin() + ptrdiff_t(k), at_file.begin() + ptrdiff_t(end));
    k = end;
  }
  {
    std::lock_guard<std::mutex> lock(mu_);
    if (in_flight_ == 0) busy_since_ = std::chrono::steady_clock::now();
    in_flight_ += st.scheduled;
    for (size_t k : at_file) queue_.push_back(std::move(ranked[k].second));
  }
  work_cv_.notify_all();
}

}  // namespace bt::vk
