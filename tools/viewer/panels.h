// SPDX-License-Identifier: Apache-2.0
#pragma once
// bt-view's on-screen controls (Dear ImGui from Debian's libimgui-dev, its GLFW and Vulkan
// backends): the render settings, the streaming strategy, the crop box, a HUD, and a
// transfer-function editor. Drawn by the presenter as an overlay after the frame is copied in,
// so screenshots (taken before the overlay) stay the renderer's image.
#include <vulkan/vulkan.h>

#include <string>
#include <vector>

#include "presenter.h"
#include "scene.h"
#include "streamer.h"

struct GLFWwindow;

namespace bt::view {

// What the panels edit and show; the viewer owns it and reads it back every frame.
struct PanelState {
  Scene* scene = nullptr;
  TransferFunction* base_tf = nullptr;  // the TF before the opacity scale
  float* opacity = nullptr;
  vk::Strategy* strategy = nullptr;
  std::vector<std::string> tf_choices;                // preset names and --tf-dir files
  ForestMeta meta;                                    // windows of presets, the crop box's range
  std::string hud;                                    // frame time, resolution, bricks, MB/s
  std::vector<std::string> errors;                    // unreadable or corrupt bricks (their parents' values shown)
  float build_progress = -1;                          // 0..1 while a background build runs
  bool tf_changed = false, strategy_changed = false;  // set by build()
};

class Panels {
 public:
  Panels(GLFWwindow* window, Presenter& presenter);
  ~Panels();
  Panels(const Panels&) = delete;
  Panels& operator=(const Panels&) = delete;

  // One ImGui frame: reads input, lays the panels out, applies edits to the state.
  void build(PanelState& s);
  // Records the last built frame's draw commands (the presenter's overlay).
  void draw(VkCommandBuffer cb);
  bool wants_mouse() const;
  bool wants_keyboard() const;
  bool visible = true;

 private:
  void tf_editor(PanelState& s);
  Presenter& presenter_;
  // The editor's control points (position in the window 0..1, RGBA), rebuilt when the TF is
  // replaced from outside (a preset, P).
  std::vector<std::pair<float, glm::vec4>> points_;
  std::vector<glm::vec4> points_from_;  // the table the points were sampled from
  int tf_pick_ = -1;
};

}  // namespace bt::view
