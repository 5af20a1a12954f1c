// SPDX-License-Identifier: Apache-2.0
#pragma once
// The scene every renderer and tool shares: camera, transfer function, render parameters.
// One JSON file holds a whole scene, so a view saved anywhere re-renders anywhere.
#include <array>
#include <glm/glm.hpp>
#include <string>
#include <vector>

#include "forest.h"

namespace bt {

struct Camera {
  glm::vec3 eye{0, 0, 1}, center{0, 0, 0}, up{0, 1, 0};  // world space
  float fov_y = 40.0f;                                   // degrees, perspective
  bool orthographic = false;
  float ortho_height = 1.0f;  // world units covered by the image height, orthographic
  int width = 512, height = 512;
};

// RGBA table over the value window [lo, hi], linearly interpolated and clamped (SEMANTICS.md).
// rgb is straight (not premultiplied) colour; a is opacity per voxel of path length.
struct TransferFunction {
  float lo = 0, hi = 1;
  std::vector<glm::vec4> table{{0, 0, 0, 0}, {1, 1, 1, 1}};
  // Where [lo, hi] comes from: given, or (presets) the data's value range or its 2nd..99.8th
  // percentiles, filled in by resolve_window() once the data is known.
  enum class Window { Given, Data, Percentiles } window = Window::Given;
};

// How a shaded sample's gradient is estimated (SEMANTICS.md "Ray marching"): central
// differences of the trilinear field (24 more voxel fetches a sample), forward differences (12),
// or the trilinear cell's own derivative from the 8 corners the sample fetched (none; constant
// per axis across a cell face, so it steps where cells meet).
enum class Gradient : int { Central = 0, Forward = 1, Analytic = 2 };
const char* gradient_name(Gradient g);
bool parse_gradient(const std::string& name, Gradient& g);

struct Shading {
  bool enabled = true;
  Gradient gradient = Gradient::Central;
  float ambient = 0.35f, diffuse = 0.65f, specular = 0.25f, shininess = 24.0f;
  // Full shading weight at a gradient of gradient_scale * (tf.hi - tf.lo) per voxel; weaker
  // gradients blend towards the unshaded colour, so homogeneous regions stay unshaded.
  float gradient_scale = 0.05f;
};

// What a ray computes (RENDERING.md "Render modes"): emission-absorption (direct volume
// rendering), the maximum sample (MIP), or the first crossing of iso_value (isosurface).
enum class RenderMode : int { Dvr = 0, Mip = 1, Iso = 2 };
const char* mode_name(RenderMode m);
bool parse_mode(const std::string& name, RenderMode& m);

// A crop box in voxel space (inclusive): samples outside it (inside it, inverted) are left out,
// and bricks only they would touch are never fetched or requested (RENDERING.md "Cropping").
struct Crop {
  bool enabled = false, invert = false;
  glm::vec3 lo{0, 0, 0}, hi{0, 0, 0};
  bool keeps(glm::vec3 p) const {
    if (!enabled) return true;
    const bool in = p.x >= lo.x && p.y >= lo.y && p.z >= lo.z && p.x <= hi.x && p.y <= hi.y && p.z <= hi.z;
    return in != invert;
  }
};

struct RenderParams {
  RenderMode mode = RenderMode::Dvr;
  Crop crop;
  float iso_value = 0;  // Iso: the surface's value
  float step = 0.5f;    // voxels
  glm::vec3 background{0.0f, 0.0f, 0.0f};
  Shading shading;
  float lod_pixels = 0;         // 0: no level of detail
  bool culling = true;          // skip regions the TF maps to zero opacity (exact)
  bool neighbour_reuse = true;  // reuse a corner's traversal for the others (exact)
  // Level step (RENDERING.md "Level step"): where a sample's first corner reads a stand-in (a
  // parent's cell for a brick not resident, or a LOD cut's cell) of 2^l voxels, only every 2^l-th
  // sample index is taken, its opacity corrected for 2^l steps. DVR and MIP. On by default:
  // it changes only stand-in samples (a complete pool without LOD is the fixed-step image bit
  // for bit), and on every volume of the benchmark matrix a stream reaches each image sooner.
  bool level_step = true;
  // Adaptive step (SEMANTICS.md): where the TF's opacity over the range of the brick a sample's
  // first corner comes from is low, only every 2^m-th sample is taken (m <= 3, from
  // step_class()), standing for 2^m steps whose joint opacity cannot exceed this tolerance.
  // DVR on a forest; 0 (the default): off, the fixed step.
  float adaptive = 0;
  float termination = 0.99f;  // early ray termination at this accumulated alpha
  // Progressive accumulation: frame k >= 1 jitters each pixel's samples by rm::jitter(x, y, k)
  // steps; 0 = no jitter. Per frame, not part of a saved scene.
  uint32_t jitter_frame = 0;
};

// What the scene was made for: the data and the collapse threshold of the forest in use, so that
// a saved view re-renders the same data at the same accuracy (or says that it does not).
struct SceneSource {
  std::string path;
  double threshold = 0;
};

struct Scene {
  Camera camera;
  TransferFunction tf;
  RenderParams params;
  SceneSource source;
};

// Where the volume sits in the world: voxel (i,j,k) is at origin + (i,j,k) * spacing.
struct VolumeFrame {
  Dims dims{1, 1, 1};
  glm::vec3 spacing{1, 1, 1}, origin{0, 0, 0};
  glm::vec3 to_voxel(glm::vec3 w) const { return (w - origin) / spacing; }
  glm::vec3 to_world(glm::vec3 v) const { return origin + v * spacing; }
};
VolumeFrame frame_of(const ForestMeta& m);

// A perspective view from the front-right-top that makes the volume fill about 3/4 of the frame.
Camera default_camera(const VolumeFrame& f, int width, int height);

// A JSON file (ours, or a ParaView colour-map preset), or the name of a bundled preset
// (preset_names(); assets/tf/presets/NAME.json).
TransferFunction load_transfer_function(const std::string& path_or_preset);
std::vector<std::string> preset_names();
// Fills a data-relative window from the forest's (or volume's) value range and histogram.
void resolve_window(TransferFunction& tf, const ForestMeta& m);
// Value at quantile q in [0, 1] of a forest's histogram (bin-resolution).
double histogram_quantile(const Histogram& h, double q);
// A semi-transparent perceptual ramp over the 2nd..99.8th percentile, transparent at the bottom:
// the default when the user gives no transfer function.
TransferFunction default_transfer_function(const ForestMeta& m);
Scene load_scene(const std::string& path);  // camera, tf and params; missing parts default
void save_scene(const std::string& path, const Scene& s);
std::string scene_to_json(const Scene& s);
Scene scene_from_json(const std::string& text, const std::string& path);
// The one set of rules for a scene, wherever it came from (file, defaults, command line).
void check_scene(const Scene& s, const std::string& where);

}  // namespace bt
