// SPDX-License-Identifier: Apache-2.0
#pragma once
// Mouse and keys from the window (GLFW callbacks), gathered for the window thread to apply once
// per loop, and what the keys change in the view.
#define GLFW_INCLUDE_NONE
#include <GLFW/glfw3.h>

#include <string>
#include <vector>

#include "forest.h"
#include "scene.h"
#include "streamer.h"

namespace bt::view {

class Panels;

struct Input {
  bool orbiting = false, panning = false;
  double x = 0, y = 0;
  float yaw = 0, pitch = 0, pan_x = 0, pan_y = 0, zoom = 1;
  std::vector<int> keys;
  int events = 0;              // input since the last look: the panels may need redrawing
  const Panels* ui = nullptr;  // mouse and keys over the panels are theirs
  bool ui_mouse() const;
  bool any() const { return yaw != 0 || pitch != 0 || pan_x != 0 || pan_y != 0 || zoom != 1; }
  void clear_motion() { yaw = pitch = pan_x = pan_y = 0, zoom = 1; }
};

// Points the window's callbacks at `in` (the window's user pointer).
void install_callbacks(GLFWwindow* w, Input& in);

// The scene as the keys and panels change it: the chosen TF and the opacity scale shown on it.
struct Look {
  Scene scene;
  TransferFunction base_tf;
  float opacity = 1.0f;
  bool iso_set = false;  // the iso-value was set (else the first switch to isosurfaces centres it)
  Camera home;
  size_t next_tf = 0;  // the next of --tf-dir's files P loads
  void apply_tf();     // scene.tf = base_tf with the opacity scale applied
};

// What a key asks of the window rather than of the scene.
enum class KeyAction { None, Quit, Screenshot, StrategyChanged, TogglePanels };
KeyAction apply_key(int key, Look& look, vk::Strategy& strategy, const std::vector<std::string>& tf_files,
                    const ForestMeta& meta);

}  // namespace bt::view
