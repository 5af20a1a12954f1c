// SPDX-License-Identifier: Apache-2.0
#pragma once
// The viewer's render thread: it renders the latest requested scene through a Streamer, frame
// after frame while there is anything to gain (the view changed, bricks are pending, or
// accumulation is not done), and hands each finished frame to the window thread, which keeps
// handling input and the window meanwhile. Scenes requested while a frame renders replace each
// other: a moving camera never queues frames. Only this thread touches the renderer, and it
// makes no GLFW call (the window thread polls every 20 ms rather than being woken): an X
// connection error was seen while it called glfwPostEmptyEvent, cause not proven.
#include <atomic>
#include <chrono>
#include <condition_variable>
#include <exception>
#include <functional>
#include <memory>
#include <mutex>
#include <optional>
#include <thread>

#include "scene.h"
#include "streamer.h"
#include "vulkan_renderer.h"

namespace bt::view {

struct Frame {
  Image image;
  vk::FrameStats stats;
  Scene scene;                      // what was rendered
  double ms = 0;                    // the frame's wall time
  bool moving = false;              // requested as a motion frame
  uint64_t version = 0;             // of the request it answers
  std::vector<std::string> errors;  // bricks that could not be read (corrupt, truncated): they stay coarse
};

class RenderLoop {
 public:
  // between: called on this thread before each frame and every 50 ms while idle (a live build
  // putting trees in); true when it changed what a frame would show.
  using Between = std::function<bool(vk::Streamer&)>;
  RenderLoop(vk::VulkanRenderer& r, const vk::StreamOptions& o, int accumulate, Between between = {})
      : r_(r), opts_(o), accumulate_(accumulate), between_(std::move(between)), streamer_(std::make_unique<vk::Streamer>(r, o)) {
    r_.set_cancel_flag(&cancel_);
    thread_ = std::thread([this] { run(); });
  }
  ~RenderLoop() {
    {
      std::lock_guard<std::mutex> l(mu_);
      quit_ = true;
      cancel_ = true;  // the frame in flight ends at its next pass
    }
    cv_.notify_all();
    thread_.join();  // after the frame in flight, if any
    r_.set_cancel_flag(nullptr);
  }
  RenderLoop(const RenderLoop&) = delete;
  RenderLoop& operator=(const RenderLoop&) = delete;

  // Returns the request's version.
  uint64_t request(const Scene& s, bool moving) {
    std::lock_guard<std::mutex> l(mu_);
    want_ = s;
    moving_ = moving;
    ++version_;
    // A still frame in flight is stale now: end it at its next pass. Motion frames finish, or
    // continuous motion would never show one.
    if (busy_ && !busy_moving_) cancel_ = true;
    cv_.notify_all();
    return version_;
  }
  void set_strategy(vk::Strategy s) {
    std::lock_guard<std::mutex> l(mu_);
    new_strategy_ = s;
    cv_.notify_all();
  }
  // The newest finished frame, if one arrived since the last call; rethrows the thread's error.
  std::optional<Frame> take() {
    std::lock_guard<std::mutex> l(mu_);
    if (error_) std::rethrow_exception(error_);
    std::optional<Frame> f;
    f.swap(ready_);
    return f;
  }
  // Nothing left to render for the latest request: the image cannot improve.
  bool idle() const {
    std::lock_guard<std::mutex> l(mu_);
    return idle_ && rendered_ == version_;
  }

 private:
  void run() {
    uint64_t have = 0;
    bool more = false;
    for (;;) {
      Scene s;
      bool moving;
      uint64_t v;
      if (between_) {
        try {
          if (between_(*streamer_)) more = true;
        } catch (...) {
          std::lock_guard<std::mutex> l(mu_);
          error_ = std::current_exception();
          idle_ = true;
          return;
        }
      }
      {
        std::unique_lock<std::mutex> l(mu_);
        const auto ready = [&] { return quit_ || version_ != have || more || new_strategy_; };
        if (!between_) {
          cv_.wait(l, ready);
        } else if (!cv_.wait_for(l, std::chrono::milliseconds(50), ready)) {
          continue;
        }
        if (quit_) return;
        if (new_strategy_) {
          opts_.strategy = *new_strategy_;
          new_strategy_.reset();
          streamer_.reset();  // joins its loaders; the pool keeps what they brought
          streamer_ = std::make_unique<vk::Streamer>(r_, opts_);
        }
        s = want_;
        moving = moving_;
        v = version_;
        idle_ = false;
        busy_ = true;
        busy_moving_ = moving;
        cancel_ = false;
      }
      try {
        const auto t0 = std::chrono::steady_clock::now();
        Frame f;
        f.image = streamer_->frame(s, &f.stats);
        f.errors = streamer_->errors();
        f.ms = std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t0).count();
        f.scene = s;
        f.moving = moving;
        f.version = v;
        more = !(f.stats.settled && f.stats.accumulated >= accumulate_);
        std::lock_guard<std::mutex> l(mu_);
        ready_ = std::move(f);
        rendered_ = v;
        idle_ = !more;
        busy_ = false;
        have = v;
      } catch (const vk::FrameCancelled&) {
        std::lock_guard<std::mutex> l(mu_);
        busy_ = false;
        have = v;  // superseded: the newer request is waiting
        more = false;
      } catch (...) {
        std::lock_guard<std::mutex> l(mu_);
        error_ = std::current_exception();
        idle_ = true;
        busy_ = false;
        have = v;
        more = false;
      }
    }
  }

  vk::VulkanRenderer& r_;
  vk::StreamOptions opts_;
  int accumulate_;
  Between between_;
  std::unique_ptr<vk::Streamer> streamer_;
  mutable std::mutex mu_;
  std::condition_variable cv_;
  Scene want_;
  bool moving_ = false;
  uint64_t version_ = 0, rendered_ = 0;
  bool idle_ = false, quit_ = false;
  bool busy_ = false, busy_moving_ = false;  // a frame in flight, and whether it is a motion frame
  std::atomic<bool> cancel_{false};
  std::optional<vk::Strategy> new_strategy_;
  std::optional<Frame> ready_;
  std::exception_ptr error_;
  std::thread thread_;
};

}  // namespace bt::view
