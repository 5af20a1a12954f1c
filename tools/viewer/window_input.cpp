// SPDX-License-Identifier: Apache-2.0
#include "window_input.h"

#include <algorithm>
#include <cmath>
#include <iterator>

#include "panels.h"

namespace bt::view {

namespace {
Input& input_of(GLFWwindow* w) { return *static_cast<Input*>(glfwGetWindowUserPointer(w)); }
const float kLodSteps[] = {0.0f, 1.0f, 2.0f, 4.0f, 8.0f};
}  // namespace

bool Input::ui_mouse() const { return ui && ui->wants_mouse(); }

void install_callbacks(GLFWwindow* w, Input& in) {
  glfwSetWindowUserPointer(w, &in);
  glfwSetMouseButtonCallback(w, [](GLFWwindow* win, int button, int action, int) {
    Input& in = input_of(win);
    in.events++;
    if (action == GLFW_PRESS && in.ui_mouse()) return;
    if (button == GLFW_MOUSE_BUTTON_LEFT) in.orbiting = action == GLFW_PRESS;
    if (button == GLFW_MOUSE_BUTTON_RIGHT || button == GLFW_MOUSE_BUTTON_MIDDLE) in.panning = action == GLFW_PRESS;
    glfwGetCursorPos(win, &in.x, &in.y);
  });
  glfwSetCursorPosCallback(w, [](GLFWwindow* win, double x, double y) {
    Input& in = input_of(win);
    in.events++;
    int ww = 1, wh = 1;
    glfwGetWindowSize(win, &ww, &wh);
    const float dx = float(x - in.x), dy = float(y - in.y);
    if (in.orbiting) {
      in.yaw += dx * 0.4f;
      in.pitch += dy * 0.4f;
    } else if (in.panning) {
      in.pan_x += dx / float(std::max(wh, 1));
      in.pan_y += dy / float(std::max(wh, 1));
    }
    in.x = x, in.y = y;
  });
  glfwSetScrollCallback(w, [](GLFWwindow* win, double, double dy) {
    Input& in = input_of(win);
    in.events++;
    if (!in.ui_mouse()) in.zoom *= std::pow(0.9f, float(dy));
  });
  glfwSetKeyCallback(w, [](GLFWwindow* win, int key, int, int action, int) {
    Input& in = input_of(win);
    in.events++;
    if ((action == GLFW_PRESS || action == GLFW_REPEAT) && !(in.ui && in.ui->wants_keyboard())) in.keys.push_back(key);
  });
  glfwSetCharCallback(w, [](GLFWwindow* win, unsigned int) { input_of(win).events++; });
}

void Look::apply_tf() {
  scene.tf = base_tf;
  for (auto& e : scene.tf.table) e.a = std::min(1.0f, e.a * opacity);
}

KeyAction apply_key(int key, Look& look, vk::Strategy& strategy, const std::vector<std::string>& tf_files,
                    const ForestMeta& meta) {
  RenderParams& p = look.scene.params;
  switch (key) {
    case GLFW_KEY_ESCAPE:
    case GLFW_KEY_Q: return KeyAction::Quit;
    case GLFW_KEY_S: return KeyAction::Screenshot;
    case GLFW_KEY_H: p.shading.enabled = !p.shading.enabled; break;
    case GLFW_KEY_C: p.culling = !p.culling; break;
    case GLFW_KEY_L: {
      size_t i = 0;
      while (i < std::size(kLodSteps) && kLodSteps[i] <= p.lod_pixels) ++i;
      p.lod_pixels = kLodSteps[i % std::size(kLodSteps)];
      break;
    }
    case GLFW_KEY_LEFT_BRACKET: p.step = std::max(0.125f, p.step * 0.5f); break;
    case GLFW_KEY_RIGHT_BRACKET: p.step = std::min(4.0f, p.step * 2.0f); break;
    case GLFW_KEY_MINUS:
    case GLFW_KEY_EQUAL:
      look.opacity = std::clamp(look.opacity * (key == GLFW_KEY_MINUS ? 0.8f : 1.25f), 0.01f, 100.0f);
      look.apply_tf();
      break;
    case GLFW_KEY_T:
      strategy = strategy == vk::Strategy::Level   ? vk::Strategy::Brick
                 : strategy == vk::Strategy::Brick ? vk::Strategy::Tree
                                                   : vk::Strategy::Level;
      return KeyAction::StrategyChanged;
    case GLFW_KEY_P:
      if (!tf_files.empty()) {
        look.base_tf = load_transfer_function(tf_files[look.next_tf++ % tf_files.size()]);
        resolve_window(look.base_tf, meta);
        look.apply_tf();
      }
      break;
    case GLFW_KEY_R: look.scene.camera = look.home; break;
    case GLFW_KEY_F1: return KeyAction::TogglePanels;
    case GLFW_KEY_M: {  // DVR -> MIP -> isosurface (at the TF window's middle the first time)
      p.mode = RenderMode((int(p.mode) + 1) % 3);
      if (p.mode == RenderMode::Iso && !look.iso_set) {
        p.iso_value = 0.5f * (look.scene.tf.lo + look.scene.tf.hi);
        look.iso_set = true;
      }
      break;
    }
    case GLFW_KEY_COMMA:
    case GLFW_KEY_PERIOD:  // the iso-value by 2% of the TF window
      p.iso_value += (key == GLFW_KEY_COMMA ? -0.02f : 0.02f) * (look.scene.tf.hi - look.scene.tf.lo);
      look.iso_set = true;
      break;
    default: break;
  }
  return KeyAction::None;
}

}  // namespace bt::view
