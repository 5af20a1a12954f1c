// SPDX-License-Identifier: Apache-2.0
#include "scene.h"

#include <algorithm>
#include <cmath>
#include <cstdlib>
#include <filesystem>
#include <nlohmann/json.hpp>

#include "errors.h"
#include "json_fields.h"
#include "file_io.h"
#include "output_guard.h"

namespace bt {

const char* mode_name(RenderMode m) {
  switch (m) {
    case RenderMode::Mip: return "mip";
    case RenderMode::Iso: return "iso";
    default: return "dvr";
  }
}

bool parse_mode(const std::string& name, RenderMode& m) {
  if (name == "dvr") m = RenderMode::Dvr;
  else if (name == "mip") m = RenderMode::Mip;
  else if (name == "iso") m = RenderMode::Iso;
  else return false;
  return true;
}

const char* gradient_name(Gradient g) {
  switch (g) {
    case Gradient::Forward: return "forward";
    case Gradient::Analytic: return "analytic";
    default: return "central";
  }
}

bool parse_gradient(const std::string& name, Gradient& g) {
  if (name == "central") g = Gradient::Central;
  else if (name == "forward") g = Gradient::Forward;
  else if (name == "analytic") g = Gradient::Analytic;
  else return false;
  return true;
}

namespace {
using json = nlohmann::ordered_json;

glm::vec3 vec3_of(const json& j, const char* key, glm::vec3 def, const std::string& path) {
  if (!j.contains(key)) return def;
  const auto& a = j[key];
  if (!a.is_array() || a.size() != 3) fail(path, std::string("'") + key + "' must be 3 numbers");
  return {a[0].get<float>(), a[1].get<float>(), a[2].get<float>()};
}
json vec3_json(glm::vec3 v) { return json::array({v.x, v.y, v.z}); }

TransferFunction tf_from_json(const json& j, const std::string& path) {
  TransferFunction tf;
  if (!j.is_object()) fail(path, "transfer function must be a JSON object");
  if (j.contains("window") && j["window"].is_string()) {
    const std::string w = j["window"].get<std::string>();
    if (w == "data") tf.window = TransferFunction::Window::Data;
    else if (w == "percentiles") tf.window = TransferFunction::Window::Percentiles;
    else fail(path, "'window' must be [lo, hi], \"data\" or \"percentiles\"");
  } else if (j.contains("window")) {
    auto w = j["window"].get<std::array<float, 2>>();
    tf.lo = w[0], tf.hi = w[1];
  }
  if (!(tf.hi > tf.lo) || !std::isfinite(tf.lo) || !std::isfinite(tf.hi))
    fail(path, "transfer function window must have hi > lo");
  // A transfer function is its table: an object without one (e.g. {}) is a mistake, not a default.
  if (!j.contains("rgba")) fail(path, "transfer function needs 'rgba': 2 to 4096 [r, g, b, a] entries");
  if (!j["rgba"].is_array()) fail(path, "'rgba' must be an array of [r, g, b, a] entries");
  {
    tf.table.clear();
    for (const auto& e : j["rgba"]) {
      if (!e.is_array() || e.size() != 4) fail(path, "each 'rgba' entry must be 4 numbers");
      glm::vec4 v(e[0].get<float>(), e[1].get<float>(), e[2].get<float>(), e[3].get<float>());
      for (int c = 0; c < 4; ++c)
        if (!(v[c] >= 0 && v[c] <= 1)) fail(path, "'rgba' values must lie in [0, 1]");
      tf.table.push_back(v);
    }
    if (tf.table.size() < 2 || tf.table.size() > 4096) fail(path, "'rgba' needs 2 to 4096 entries");
  }
  return tf;
}

json tf_json(const TransferFunction& tf) {
  json t = json::array();
  for (auto v : tf.table) t.push_back({v.r, v.g, v.b, v.a});
  if (tf.window == TransferFunction::Window::Given) return {{"window", {tf.lo, tf.hi}}, {"rgba", t}};
  return {{"window", tf.window == TransferFunction::Window::Data ? "data" : "percentiles"}, {"rgba", t}};
}

json parse_json(const std::string& text, const std::string& path) {
  try {
    return json::parse(text);
  } catch (const json::exception& e) {  // parse errors, and numbers beyond a double (1e9999)
    fail(path, std::string("not valid JSON (") + e.what() + ")");
  }
}
}  // namespace

VolumeFrame frame_of(const ForestMeta& m) {
  VolumeFrame f;
  f.dims = m.dims;
  f.spacing = {float(m.spacing[0]), float(m.spacing[1]), float(m.spacing[2])};
  f.origin = {float(m.origin[0]), float(m.origin[1]), float(m.origin[2])};
  return f;
}

Camera default_camera(const VolumeFrame& f, int width, int height) {
  Camera c;
  c.width = width;
  c.height = height;
  const glm::vec3 lo = f.to_world({0, 0, 0});
  const glm::vec3 hi = f.to_world(glm::vec3(float(f.dims[0] - 1), float(f.dims[1] - 1), float(f.dims[2] - 1)));
  c.center = 0.5f * (lo + hi);
  const float radius = std::max(0.5f * glm::length(hi - lo), 1e-3f);
  const glm::vec3 dir = glm::normalize(glm::vec3(0.55f, -0.45f, 0.7f));
  // The bounding sphere spans 3/4 of the smaller image side.
  const float half = glm::radians(c.fov_y) * 0.5f;
  const float aspect_fit = std::min(1.0f, float(width) / float(height));
  const float dist = radius / (std::tan(half) * 0.75f * aspect_fit);
  c.eye = c.center + dir * dist;
  c.up = {0, 0, 1};
  c.ortho_height = 2 * radius / 0.75f;
  return c;
}

double histogram_quantile(const Histogram& h, double q) {
  uint64_t total = 0;
  for (uint64_t c : h.counts) total += c;
  if (total == 0 || h.counts.empty()) return h.lo;
  const double w = (h.hi - h.lo) / double(h.counts.size());
  const double target = q * double(total);
  uint64_t acc = 0;
  for (size_t i = 0; i < h.counts.size(); ++i) {
    acc += h.counts[i];
    if (double(acc) >= target) return h.lo + w * double(i + 1);
  }
  return h.hi;
}

TransferFunction default_transfer_function(const ForestMeta& m) {
  TransferFunction tf;
  double lo = histogram_quantile(m.histogram, 0.02), hi = histogram_quantile(m.histogram, 0.998);
  if (!(hi > lo)) lo = m.value_min, hi = m.value_max;
  if (!(hi > lo)) hi = lo + 1;
  tf.lo = float(lo);
  tf.hi = float(hi);
  // Colours sampled from a perceptually ordered dark-blue -> teal -> yellow ramp.
  tf.table = {{0.27f, 0.00f, 0.33f, 0.00f},
              {0.23f, 0.32f, 0.55f, 0.00f},
              {0.13f, 0.57f, 0.55f, 0.01f},
              {0.37f, 0.79f, 0.38f, 0.05f},
              {0.99f, 0.91f, 0.14f, 0.25f}};
  return tf;
}

namespace {
// Piecewise-linear value of (x, v...) control points with `stride` numbers per point, component c.
float piecewise(const std::vector<float>& pts, size_t stride, size_t c, float x) {
  const size_t n = pts.size() / stride;
  if (x <= pts[0]) return pts[c];
  for (size_t i = 1; i < n; ++i) {
    const float x0 = pts[(i - 1) * stride], x1 = pts[i * stride];
    if (x <= x1) {
      const float f = x1 > x0 ? (x - x0) / (x1 - x0) : 1.0f;
      return pts[(i - 1) * stride + c] * (1.0f - f) + pts[i * stride + c] * f;
    }
  }
  return pts[(n - 1) * stride + c];
}

std::vector<float> numbers(const json& j, const char* key, size_t stride, const std::string& path) {
  const auto& a = j[key];
  if (!a.is_array() || a.size() < 2 * stride || a.size() % stride != 0)
    fail(path, std::string("'") + key + "' must hold at least two points of " + std::to_string(stride) + " numbers");
  std::vector<float> v;
  for (const auto& e : a) {
    if (!e.is_number()) fail(path, std::string("'") + key + "' must hold numbers");
    v.push_back(e.get<float>());
  }
  for (size_t i = stride; i < v.size(); i += stride)
    if (!(v[i] >= v[i - stride])) fail(path, std::string("'") + key + "' positions must not decrease");
  return v;
}
}  // namespace

// A ParaView colour-map preset (File > Save as preset, or its bundled presets): "RGBPoints" as
// x, r, g, b quadruples and optional "Points" as x, opacity, midpoint, sharpness. The window is
// the RGBPoints' x range; colours are interpolated linearly in RGB (ParaView's Lab or diverging
// spaces are approximated), opacity linearly between Points (midpoint and sharpness ignored),
// or a ramp from 0 to 1 over the window when there are none. 256 table entries.
TransferFunction tf_from_paraview(const json& all, const std::string& path) {
  if (all.is_array() && all.empty()) fail(path, "empty ParaView preset list");
  const json& j = all.is_array() ? all[0] : all;
  if (!j.is_object() || !j.contains("RGBPoints")) fail(path, "a ParaView preset needs 'RGBPoints'");
  const std::vector<float> rgb = numbers(j, "RGBPoints", 4, path);
  for (size_t i = 0; i < rgb.size(); ++i)
    if (i % 4 != 0 && !(rgb[i] >= 0 && rgb[i] <= 1)) fail(path, "'RGBPoints' colours must lie in [0, 1]");
  std::vector<float> alpha;
  if (j.contains("Points")) {
    alpha = numbers(j, "Points", 4, path);
    for (size_t i = 1; i < alpha.size(); i += 4)
      if (!(alpha[i] >= 0 && alpha[i] <= 1)) fail(path, "'Points' opacities must lie in [0, 1]");
  }
  TransferFunction tf;
  tf.lo = rgb.front();
  tf.hi = rgb[rgb.size() - 4];
  if (!(tf.hi > tf.lo) || !std::isfinite(tf.lo) || !std::isfinite(tf.hi)) fail(path, "'RGBPoints' must span a range of values");
  const int n = 256;
  tf.table.resize(n);
  for (int i = 0; i < n; ++i) {
    const float x = tf.lo + (tf.hi - tf.lo) * float(i) / float(n - 1);
    const float a = alpha.empty() ? float(i) / float(n - 1) : piecewise(alpha, 4, 1, x);
    tf.table[size_t(i)] = glm::vec4(piecewise(rgb, 4, 1, x), piecewise(rgb, 4, 2, x), piecewise(rgb, 4, 3, x), a);
  }
  return tf;
}

#ifndef BT_PRESET_DIR
#define BT_PRESET_DIR "assets/tf/presets"
#endif

std::string preset_dir() {
  const char* env = std::getenv("BT_PRESET_DIR");
  return env && *env ? env : BT_PRESET_DIR;
}

std::vector<std::string> preset_names() {
  std::vector<std::string> names;
  std::error_code ec;
  for (const auto& e : std::filesystem::directory_iterator(preset_dir(), ec))
    if (e.path().extension() == ".json") names.push_back(e.path().stem().string());
  std::sort(names.begin(), names.end());
  return names;
}

void resolve_window(TransferFunction& tf, const ForestMeta& m) {
  if (tf.window == TransferFunction::Window::Given) return;
  double lo = m.value_min, hi = m.value_max;
  if (tf.window == TransferFunction::Window::Percentiles && !m.histogram.counts.empty()) {
    lo = histogram_quantile(m.histogram, 0.02);
    hi = histogram_quantile(m.histogram, 0.998);
    if (!(hi > lo)) lo = m.value_min, hi = m.value_max;
  }
  if (!(hi > lo)) hi = lo + 1;
  tf.lo = float(lo);
  tf.hi = float(hi);
  tf.window = TransferFunction::Window::Given;
}

TransferFunction load_transfer_function(const std::string& path_or_preset) {
  std::string path = path_or_preset;
  // A bare name (no folder, no extension) that is not a file: a bundled preset.
  if (path.find('/') == std::string::npos && std::filesystem::path(path).extension().empty() && !std::filesystem::exists(path)) {
    path = preset_dir() + "/" + path_or_preset + ".json";
    if (!std::filesystem::exists(path)) {
      std::string list;
      for (const auto& n : preset_names()) list += (list.empty() ? "" : ", ") + n;
      fail(path_or_preset,
           "no such transfer function file or preset (presets: " + (list.empty() ? "none found in " + preset_dir() : list) + ")");
    }
  }
  const json j = parse_json(read_text_file(path), path);
  if (j.is_array() || (j.is_object() && j.contains("RGBPoints"))) return tf_from_paraview(j, path);
  return tf_from_json(j, path);
}

Scene scene_from_json(const std::string& text, const std::string& path) {
  json j = parse_json(text, path);
  if (!j.is_object()) fail(path, "scene must be a JSON object");
  Scene s;
  try {
    if (j.contains("camera")) {
      const auto& c = j["camera"];
      s.camera.eye = vec3_of(c, "eye", s.camera.eye, path);
      s.camera.center = vec3_of(c, "center", s.camera.center, path);
      s.camera.up = vec3_of(c, "up", s.camera.up, path);
      s.camera.fov_y = c.value("fov_y", s.camera.fov_y);
      const std::string proj = c.value("projection", std::string("perspective"));
      if (proj != "perspective" && proj != "orthographic")
        fail(path, "camera.projection '" + proj.substr(0, 40) + "' is not perspective or orthographic");
      s.camera.orthographic = proj == "orthographic";
      s.camera.ortho_height = c.value("ortho_height", s.camera.ortho_height);
      for (const char* k : {"width", "height"})
        if (c.contains(k) && !JsonShape<int>::ok(c[k])) fail(path, std::string("camera.") + k + " must be a whole number");
      s.camera.width = c.value("width", s.camera.width);
      s.camera.height = c.value("height", s.camera.height);
    }
    if (j.contains("transfer_function")) s.tf = tf_from_json(j["transfer_function"], path);
    if (j.contains("source")) {
      s.source.path = j["source"].value("path", std::string());
      s.source.threshold = j["source"].value("threshold", 0.0);
    }
    if (j.contains("params")) {
      const auto& p = j["params"];
      if (p.contains("mode") && !parse_mode(p["mode"].get<std::string>(), s.params.mode))
        fail(path, "params.mode '" + p["mode"].get<std::string>() + "' is not dvr, mip or iso");
      s.params.iso_value = p.value("iso_value", s.params.iso_value);
      if (p.contains("crop")) {
        const auto& c = p["crop"];
        s.params.crop.enabled = true;
        s.params.crop.lo = vec3_of(c, "lo", {0, 0, 0}, path);
        s.params.crop.hi = vec3_of(c, "hi", {0, 0, 0}, path);
        s.params.crop.invert = c.value("invert", false);
      }
      s.params.step = p.value("step", s.params.step);
      s.params.background = vec3_of(p, "background", s.params.background, path);
      s.params.lod_pixels = p.value("lod_pixels", s.params.lod_pixels);
      s.params.culling = p.value("culling", s.params.culling);
      s.params.neighbour_reuse = p.value("neighbour_reuse", s.params.neighbour_reuse);
      s.params.level_step = p.value("level_step", s.params.level_step);
      s.params.adaptive = p.value("adaptive", s.params.adaptive);
      if (!(s.params.adaptive >= 0.0f && s.params.adaptive < 1.0f))
        fail(path, "params.adaptive must be a tolerance in [0, 1), not " + std::to_string(s.params.adaptive));
      s.params.termination = p.value("termination", s.params.termination);
      if (p.contains("shading")) {
        const auto& h = p["shading"];
        auto& sh = s.params.shading;
        sh.enabled = h.value("enabled", sh.enabled);
        sh.ambient = h.value("ambient", sh.ambient);
        sh.diffuse = h.value("diffuse", sh.diffuse);
        sh.specular = h.value("specular", sh.specular);
        sh.shininess = h.value("shininess", sh.shininess);
        sh.gradient_scale = h.value("gradient_scale", sh.gradient_scale);
        if (h.contains("gradient") && !parse_gradient(h["gradient"].get<std::string>(), sh.gradient))
          fail(path, "params.shading.gradient '" + h["gradient"].get<std::string>() + "' is not central, forward or analytic");
      }
    }
  } catch (const json::exception& e) {
    fail(path, std::string("bad scene field (") + e.what() + ")");
  }
  check_scene(s, path);
  return s;
}

void check_scene(const Scene& s, const std::string& path) {
  const auto finite3 = [](const glm::vec3& v) { return std::isfinite(v.x) && std::isfinite(v.y) && std::isfinite(v.z); };
  if (s.camera.width < 1 || s.camera.height < 1 || s.camera.width > 16384 || s.camera.height > 16384)
    fail(path, "image size must be 1..16384 pixels per side");
  if (!finite3(s.camera.eye) || !finite3(s.camera.center) || !finite3(s.camera.up))
    fail(path, "camera eye, center and up must be finite");
  if (!(s.camera.fov_y > 0 && s.camera.fov_y < 180)) fail(path, "fov_y must lie in (0, 180) degrees");
  if (s.camera.orthographic && !(s.camera.ortho_height > 0 && std::isfinite(s.camera.ortho_height)))
    fail(path, "ortho_height must be a finite number > 0");
  // Below a thousandth of a voxel a ray's sample count leaves every counter's range and no image
  // changes any more; above a thousand voxels a ray misses whole volumes.
  if (!(s.params.step >= 1e-3 && s.params.step <= 1e3)) fail(path, "step must lie in [0.001, 1000] voxels");
  if (!std::isfinite(s.params.iso_value)) fail(path, "iso_value must be finite");
  if (!finite3(s.params.background)) fail(path, "background must be finite");
  if (s.params.crop.enabled && !(finite3(s.params.crop.lo) && finite3(s.params.crop.hi))) fail(path, "crop box must be finite");
  if (s.params.crop.enabled && !(s.params.crop.lo.x <= s.params.crop.hi.x && s.params.crop.lo.y <= s.params.crop.hi.y &&
                                 s.params.crop.lo.z <= s.params.crop.hi.z))
    fail(path, "crop box: lo must not exceed hi on any axis");
  if (!(s.params.lod_pixels >= 0) || !std::isfinite(s.params.lod_pixels)) fail(path, "lod_pixels must be a finite number >= 0");
  const auto& h = s.params.shading;
  for (float v : {h.ambient, h.diffuse, h.specular, h.shininess, h.gradient_scale})
    if (!std::isfinite(v) || v < 0) fail(path, "shading terms must be finite numbers >= 0");
  if (!(glm::length(s.camera.eye - s.camera.center) > 0)) fail(path, "camera eye and center coincide");
}

std::string scene_to_json(const Scene& s) {
  const auto& c = s.camera;
  const auto& p = s.params;
  json j;
  j["camera"] = {{"eye", vec3_json(c.eye)},
                 {"center", vec3_json(c.center)},
                 {"up", vec3_json(c.up)},
                 {"fov_y", c.fov_y},
                 {"projection", c.orthographic ? "orthographic" : "perspective"},
                 {"ortho_height", c.ortho_height},
                 {"width", c.width},
                 {"height", c.height}};
  j["transfer_function"] = tf_json(s.tf);
  j["source"] = {{"path", s.source.path}, {"threshold", s.source.threshold}};
  j["params"] = {{"mode", mode_name(p.mode)},
                 {"iso_value", p.iso_value},
                 {"step", p.step},
                 {"background", vec3_json(p.background)},
                 {"lod_pixels", p.lod_pixels},
                 {"culling", p.culling},
                 {"neighbour_reuse", p.neighbour_reuse},
                 {"level_step", p.level_step},
                 {"adaptive", p.adaptive},
                 {"termination", p.termination},
                 {"shading",
                  {{"enabled", p.shading.enabled},
                   {"ambient", p.shading.ambient},
                   {"diffuse", p.shading.diffuse},
                   {"specular", p.shading.specular},
                   {"shininess", p.shading.shininess},
                   {"gradient_scale", p.shading.gradient_scale},
                   {"gradient", gradient_name(p.shading.gradient)}}}};
  if (p.crop.enabled)
    j["params"]["crop"] = {{"lo", vec3_json(p.crop.lo)}, {"hi", vec3_json(p.crop.hi)}, {"invert", p.crop.invert}};
  return j.dump(1) + "\n";
}

Scene load_scene(const std::string& path) { return scene_from_json(read_text_file(path), path); }
void save_scene(const std::string& path, const Scene& s) {
  write_text_output(path, scene_to_json(s), {OutputKind::Scene, false, {}});
}

}  // namespace bt
