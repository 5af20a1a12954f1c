// SPDX-License-Identifier: Apache-2.0
#pragma once
// Mouse-driven camera around a centre: orbit (yaw about the camera's up axis, pitch about its
// right axis), pan in the view plane, zoom along the view direction. It edits a bt::Camera in
// place, so what the viewer shows is always a scene bt-render can re-render.
#include <algorithm>
#include <cmath>
#include <glm/glm.hpp>

#include "scene.h"

namespace bt::view {

inline glm::vec3 rotate(glm::vec3 v, glm::vec3 axis, float radians) {
  // Rodrigues' formula; axis has unit length.
  const float c = std::cos(radians), s = std::sin(radians);
  return v * c + glm::cross(axis, v) * s + axis * glm::dot(axis, v) * (1.0f - c);
}

// Degrees: positive yaw turns the eye to the right around the centre, positive pitch raises it.
inline void orbit(Camera& cam, float yaw_deg, float pitch_deg) {
  const glm::vec3 up = glm::normalize(cam.up);
  glm::vec3 off = cam.eye - cam.center;
  off = rotate(off, up, glm::radians(-yaw_deg));
  const glm::vec3 fwd = glm::normalize(-off);
  const glm::vec3 right = glm::normalize(glm::cross(fwd, up));
  // Stop short of the poles, where the up vector would become the view direction.
  const float angle = std::acos(std::clamp(glm::dot(glm::normalize(off), up), -1.0f, 1.0f));
  const float wanted = std::clamp(angle - glm::radians(pitch_deg), glm::radians(2.0f), glm::radians(178.0f));
  off = rotate(off, right, angle - wanted);
  cam.eye = cam.center + off;
}

// dx, dy in view heights: the scene follows the mouse.
inline void pan(Camera& cam, float dx, float dy) {
  const glm::vec3 fwd = glm::normalize(cam.center - cam.eye);
  const glm::vec3 right = glm::normalize(glm::cross(fwd, cam.up));
  const glm::vec3 up = glm::cross(right, fwd);
  const float dist = glm::length(cam.center - cam.eye);
  const float h = cam.orthographic ? cam.ortho_height : 2.0f * dist * std::tan(0.5f * glm::radians(cam.fov_y));
  const glm::vec3 move = (-dx * right + dy * up) * h;
  cam.eye += move;
  cam.center += move;
}

// factor < 1 moves closer; the orthographic height shrinks with it.
inline void zoom(Camera& cam, float factor) {
  factor = std::clamp(factor, 0.05f, 20.0f);
  cam.eye = cam.center + (cam.eye - cam.center) * factor;
  if (cam.orthographic) cam.ortho_height *= factor;
}

}  // namespace bt::view
