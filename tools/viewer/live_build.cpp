// SPDX-License-Identifier: Apache-2.0
#include "live_build.h"

#include "errors.h"
#include "standin.h"
#include "trace.h"

namespace bt::view {

namespace {
Forest live_forest(const VolumeReader& in, const std::string& out, const BuildOptions& o) {
  ForestMeta layout = build_layout(in.desc(), o);
  StandIns si = standin_roots(in, layout, o);
  layout.value_min = si.value_min;
  layout.value_max = si.value_max;
  layout.histogram = std::move(si.histogram);
  return Forest::live(layout, out, std::move(si.roots));
}
}  // namespace

LiveBuild::LiveBuild(std::unique_ptr<VolumeReader> input, const std::string& out, BuildOptions o)
    : input_(std::move(input)), out_(out), live_(live_forest(*input_, out, o)) {
  bt::trace("stand-ins read");
  o.cancel = &cancel_;
  o.progress = [this](uint64_t done, uint64_t total) {
    done_ = done;
    total_ = std::max<uint64_t>(total, 1);
  };
  o.tree_done = [this](const TreeInfo& t) {
    std::lock_guard l(mu_);
    landed_.push_back(t);
    ++trees_built_;
  };
  o.before_publish = [this] {
    std::lock_guard a(apply_mu_);
    std::lock_guard l(mu_);
    publishing_ = true;
  };
  opts_ = std::move(o);
}

void LiveBuild::start() {
  if (thread_.joinable()) return;
  thread_ = std::thread([this, o = opts_] {
    try {
      build_forest(*input_, out_, o);
      Forest f = Forest::open(out_);
      std::lock_guard l(mu_);
      finished_.emplace(std::move(f));
    } catch (...) {
      std::lock_guard l(mu_);
      error_ = std::current_exception();
    }
  });
}

LiveBuild::~LiveBuild() {
  cancel_ = true;
  if (thread_.joinable()) thread_.join();
}

double LiveBuild::progress() const { return double(done_.load()) / double(total_.load()); }

bool LiveBuild::apply(vk::Streamer& st) {
  if (adopted_) return false;
  std::lock_guard a(apply_mu_);
  std::deque<TreeInfo> trees;
  std::optional<Forest> done;
  {
    std::lock_guard l(mu_);
    if (error_) std::rethrow_exception(error_);
    if (finished_) {
      done = std::move(finished_);  // it names every tree at its final place
      landed_.clear();
    } else if (!publishing_) {
      trees.swap(landed_);
    }
  }
  for (const TreeInfo& t : trees) st.replace_tree(t);
  if (done) {
    st.adopt_forest(*done);
    adopted_ = true;
  }
  return !trees.empty() || done;
}

}  // namespace bt::view
