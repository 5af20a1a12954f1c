// SPDX-License-Identifier: Apache-2.0
#include "reference_renderer.h"
#include "parallel.h"

#include <atomic>
#include <cmath>
#include <limits>

#include "render_math.h"
#include "step_class.h"

namespace bt::ref {
namespace {

class DenseSampler {
 public:
  explicit DenseSampler(const DenseVolume& v) : v_(v) {}
  const Dims& dims() const { return v_.dims; }
  float sample(glm::vec3 p, float c[8]) const {
    const rm::Corners k = rm::corners_of(p, v_.dims);
    for (int i = 0; i < 8; ++i) c[i] = v_.at(k.x(i), k.y(i), k.z(i));
    return rm::trilinear(c, p - k.floor_p);
  }
  glm::vec3 gradient(glm::vec3 p, const float c[8], float v, Gradient kind) const {
    const rm::Corners k = rm::corners_of(p, v_.dims);
    return rm::gradient_of(kind, k, c, v, p - k.floor_p, v_.dims,
                           [&](int64_t x, int64_t y, int64_t z) { return v_.at(x, y, z); });
  }
  bool skip_box(glm::vec3, const SkipRule&, SkipBox&) const { return false; }
  int64_t level_cells(glm::vec3) const { return 1; }                    // no stand-ins
  ForestSampler::Spacing spacing(glm::vec3, bool) const { return {}; }  // nor bricks

 private:
  const DenseVolume& v_;
};

// Whether both corner indices of p lie in the box on every axis (corners clamped as sampled).
bool in_box(glm::vec3 p, const SkipBox& b, const Dims& d) {
  const rm::Corners k = rm::corners_of(p, d);
  for (int a = 0; a < 3; ++a)
    if (k.i0[a] < b.lo[a] || k.i1[a] >= b.hi[a]) return false;
  return true;
}

glm::vec3 point_at(const rm::Ray& r, float t) { return {r.o.x + t * r.d.x, r.o.y + t * r.d.y, r.o.z + t * r.d.z}; }

// The last sample k' >= k such that samples k+1..k' all satisfy `in` (and lie on the ray's
// span), where those that do form one run after k: doubling, then bisection.
template <class TAt, class In>
int64_t last_of_run(float t1, int64_t k, TAt&& t_at, In&& in) {
  int64_t lo = k, hi = k + 1;
  while (t_at(hi) <= t1 && in(hi)) {
    lo = hi;
    hi = k + 2 * (hi - k);
  }
  while (hi - lo > 1) {  // the last inside sample lies in [lo, hi)
    const int64_t mid = lo + (hi - lo) / 2;
    if (t_at(mid) <= t1 && in(mid)) lo = mid;
    else hi = mid;
  }
  return lo;
}

// The last sample k' >= k whose corners lie in the box, given that those of k do: sample
// positions are monotone along the ray, so the samples inside form one run.
template <class TAt>
int64_t last_in_box(const rm::Ray& r, float t1, int64_t k, const SkipBox& box, const Dims& d, TAt&& t_at) {
  return last_of_run(t1, k, t_at, [&](int64_t m) { return in_box(point_at(r, t_at(m)), box, d); });
}

// The ray's span inside the volume's box (vertex-centred: [0, dims - 1]).
bool in_volume(const rm::Ray& r, const Dims& d, float& t0, float& t1) {
  return rm::clip_box(r, {0, 0, 0}, glm::vec3(float(d[0] - 1), float(d[1] - 1), float(d[2] - 1)), t0, t1);
}

template <class S>
glm::vec4 march_dvr(const S& s, const rm::Ray& r, const Scene& sc, const SkipRule* cull, float jitter, RenderStats& st,
                    glm::vec3 spacing) {
  const Dims& d = s.dims();
  const RenderParams& prm = sc.params;
  const glm::vec3 bg = prm.background;
  float t0, t1;
  if (!in_volume(r, d, t0, t1)) return {bg.r, bg.g, bg.b, 0.0f};
  const float h = prm.step;
  const float window = sc.tf.hi - sc.tf.lo;
  const glm::vec3 eye = rm::eye_world(-r.d, spacing);
  glm::vec3 c(0.0f);
  float alpha_acc = 0.0f;
  // Sample k at t0 + (k + jitter) * h; with jitter 0 that is exactly t0 + k * h.
  const auto t_at = [&](int64_t k) { return t0 + (float(k) + jitter) * h; };
  for (int64_t k = 0;; ++k) {
    const float t = t_at(k);
    if (t > t1) break;
    const glm::vec3 p = point_at(r, t);
    if (!prm.crop.keeps(p)) continue;  // cropped away: contributes nothing
    SkipBox box;
    if (cull && s.skip_box(p, *cull, box)) {
      // Jump to the first sample outside the box; every sample before it has zero opacity.
      const int64_t last = last_in_box(r, t1, k, box, d, t_at);
      st.skipped += uint64_t(last - k + 1);
      k = last;
      continue;
    }
    // Level and adaptive step: at spacing c (a stand-in's voxels per axis, or 2^class of the
    // first corner's brick), a sample is taken at the multiples of c and where its first corner
    // enters the box that shares the spacing, and stands for the steps up to the next taken one.
    int64_t cells = 1;
    if (prm.level_step || prm.adaptive > 0) {
      const auto sp = s.spacing(p, prm.level_step);
      if (sp.cells > 1) {
        if (k % sp.cells != 0 && sp.holds(point_at(r, t_at(k - 1)), d)) continue;
        // Up to the next multiple, the first sample whose first corner leaves the box, or the
        // first past the ray's end, whichever comes first.
        int64_t next = (k / sp.cells + 1) * sp.cells;
        for (int64_t m = k + 1; m < next; ++m)
          if (t_at(m) > t1 || !sp.holds(point_at(r, t_at(m)), d)) next = m;
        cells = next - k;
      }
    }
    ++st.samples;
    float corner[8];
    const float v = s.sample(p, corner);
    const glm::vec4 tf = rm::tf_lookup(sc.tf, v);
    if (!(tf.a > 0.0f)) continue;
    const float a = rm::correct_opacity(tf.a, h * float(cells));
    glm::vec3 rgb(tf.r, tf.g, tf.b);
    if (prm.shading.enabled) {
      const glm::vec3 g = s.gradient(p, corner, v, prm.shading.gradient);
      rgb = rm::shade(rgb, g, eye, prm.shading, window, spacing);
    }
    const float w = (1.0f - alpha_acc) * a;
    c += w * rgb;
    alpha_acc += w;
    if (alpha_acc >= prm.termination) break;
  }
  const float rest = 1.0f - alpha_acc;
  return {c.r + rest * bg.r, c.g + rest * bg.g, c.b + rest * bg.b, alpha_acc};
}

// Maximum intensity projection: the TF's colour of the largest sample, over the background
// with the TF's opacity (not corrected for the step: there is one value per ray).
template <class S>
glm::vec4 march_mip(const S& s, const rm::Ray& r, const Scene& sc, const SkipRule* cull, float jitter, RenderStats& st,
                    glm::vec3 /*spacing: MIP is not shaded*/) {
  const Dims& d = s.dims();
  const glm::vec3 bg = sc.params.background;
  float t0, t1;
  if (!in_volume(r, d, t0, t1)) return {bg.r, bg.g, bg.b, 0.0f};
  const float h = sc.params.step;
  const auto t_at = [&](int64_t k) { return t0 + (float(k) + jitter) * h; };
  SkipRule test(RenderMode::Mip, sc.tf, 0.0f);
  float mx = -std::numeric_limits<float>::infinity();
  for (int64_t k = 0;; ++k) {
    const float t = t_at(k);
    if (t > t1) break;
    const glm::vec3 p = point_at(r, t);
    if (!sc.params.crop.keeps(p)) continue;
    SkipBox box;
    test.set_ray_max(mx);
    if (cull && s.skip_box(p, test, box)) {
      const int64_t last = last_in_box(r, t1, k, box, d, t_at);
      st.skipped += uint64_t(last - k + 1);
      k = last;
      continue;
    }
    if (sc.params.level_step && k % s.level_cells(p) != 0) continue;  // as in DVR
    ++st.samples;
    float corner[8];
    const float v = s.sample(p, corner);
    if (v > mx) mx = v;
  }
  if (!(mx > -std::numeric_limits<float>::infinity())) return {bg.r, bg.g, bg.b, 0.0f};
  const glm::vec4 tf = rm::tf_lookup(sc.tf, mx);
  const float rest = 1.0f - tf.a;
  return {tf.a * tf.r + rest * bg.r, tf.a * tf.g + rest * bg.g, tf.a * tf.b + rest * bg.b, tf.a};
}

// Isosurface: the first pair of consecutive (kept) samples on different sides of the iso-value
// (below: s < iso), the crossing refined by rm::kIsoBisections bisections, shaded with the
// gradient there; opaque. Skipped regions lie on one side: the sample where a skip starts is
// taken (it gives their side), and the last skipped sample is the next pair's first.
template <class S>
glm::vec4 march_iso(const S& s, const rm::Ray& r, const Scene& sc, const SkipRule* cull, float jitter, RenderStats& st,
                    glm::vec3 spacing) {
  const Dims& d = s.dims();
  const RenderParams& prm = sc.params;
  const glm::vec3 bg = prm.background;
  float t0, t1;
  if (!in_volume(r, d, t0, t1)) return {bg.r, bg.g, bg.b, 0.0f};
  const float h = prm.step, iso = prm.iso_value;
  const auto t_at = [&](int64_t k) { return t0 + (float(k) + jitter) * h; };
  const SkipRule test(RenderMode::Iso, sc.tf, iso);
  bool have = false, below_prev = false;
  float t_prev = 0;
  float corner[8];
  for (int64_t k = 0;; ++k) {
    float t = t_at(k);
    if (t > t1) break;
    const glm::vec3 p = point_at(r, t);
    if (!prm.crop.keeps(p)) {  // pairs are of consecutive kept samples only
      have = false;
      continue;
    }
    SkipBox box;
    const bool skip = cull && s.skip_box(p, test, box);
    ++st.samples;
    const bool below = s.sample(p, corner) < iso;
    if (have && below != below_prev) {
      float a = t_prev, b = t;
      for (int i = 0; i < rm::kIsoBisections; ++i) {
        const float m = 0.5f * (a + b);
        if ((s.sample(point_at(r, m), corner) < iso) == below_prev) a = m;
        else b = m;
      }
      const glm::vec3 ph = point_at(r, 0.5f * (a + b));
      const float vh = s.sample(ph, corner);
      const glm::vec4 tf = rm::tf_lookup(sc.tf, iso);
      const glm::vec3 rgb = rm::shade_surface(glm::vec3(tf.r, tf.g, tf.b), s.gradient(ph, corner, vh, prm.shading.gradient),
                                              rm::eye_world(-r.d, spacing), prm.shading, spacing);
      return {rgb.r, rgb.g, rgb.b, 1.0f};
    }
    if (skip) {
      int64_t last = last_in_box(r, t1, k, box, d, t_at);
      // Not past a cropped-away sample: that one must end the pair (the kept ones form a run).
      if (prm.crop.enabled && last > k)
        last = std::min(last, last_of_run(t1, k, t_at, [&](int64_t m) { return prm.crop.keeps(point_at(r, t_at(m))); }));
      st.skipped += uint64_t(last - k);
      k = last;
      t = t_at(k);
    }
    have = true;
    below_prev = below;
    t_prev = t;
  }
  return {bg.r, bg.g, bg.b, 0.0f};
}

template <class S>
glm::vec4 march(const S& s, const rm::Ray& r, const Scene& sc, const SkipRule* cull, float jitter, RenderStats& st,
                glm::vec3 spacing) {
  switch (sc.params.mode) {
    case RenderMode::Mip: return march_mip(s, r, sc, cull, jitter, st, spacing);
    case RenderMode::Iso: return march_iso(s, r, sc, cull, jitter, st, spacing);
    default: return march_dvr(s, r, sc, cull, jitter, st, spacing);
  }
}

template <class S>
Image render(const S& s, const VolumeFrame& frame, const Scene& sc, bool culling, RenderStats* stats) {
  const Camera& cam = sc.camera;
  Image img(cam.width, cam.height);
  const SkipRule cull(sc.params.mode, sc.tf, sc.params.iso_value);
  std::atomic<uint64_t> samples{0}, skipped{0};
  bt::parallel_for_2d(cam.height, cam.width, 16, [&](int y0, int y1, int x0, int x1) {
    RenderStats st;
    for (int y = y0; y < y1; ++y)
      for (int x = x0; x < x1; ++x)
        img.set(x, y,
                march(s, rm::camera_ray(cam, frame, x, y), sc, culling ? &cull : nullptr,
                      rm::jitter(x, y, sc.params.jitter_frame), st, frame.spacing));
    samples += st.samples;
    skipped += st.skipped;
  });
  if (stats) {
    stats->samples = samples;
    stats->skipped = skipped;
    stats->rays = uint64_t(cam.width) * uint64_t(cam.height);
  }
  return img;
}

}  // namespace

Image render_dense(const DenseVolume& v, const VolumeFrame& frame, const Scene& scene, RenderStats* stats) {
  VolumeFrame f = frame;
  f.dims = v.dims;
  return render(DenseSampler(v), f, scene, false, stats);
}

Image render_forest(const ForestData& fd, const Scene& scene, const Residency* residency, RenderStats* stats) {
  const VolumeFrame frame = frame_of(fd.meta);
  Lod lod;
  lod.lod_pixels = scene.params.lod_pixels;
  lod.camera = scene.camera;
  lod.frame = frame;
  ForestSampler s(fd, residency, lod, scene.params.neighbour_reuse);
  std::vector<std::vector<uint8_t>> classes;
  if (scene.params.adaptive > 0 && scene.params.mode == RenderMode::Dvr) {
    const TfOpacityBound bound(scene.tf);
    for (const TreeData& t : fd.trees) {
      classes.emplace_back(t.num_value_bricks());
      for (size_t b = 0; b < classes.back().size(); ++b)
        classes.back()[b] = uint8_t(
            step_class(bound.max_opacity(t.ranges[2 * b], t.ranges[2 * b + 1]), scene.params.step, scene.params.adaptive));
    }
    s.set_step_classes(&classes);
  }
  return render(s, frame, scene, scene.params.culling, stats);
}

Scene gold_scene(Scene s) {
  s.params.step *= 0.25f;
  s.params.lod_pixels = 0;
  s.params.level_step = false;
  s.params.adaptive = 0;
  s.params.shading.gradient = Gradient::Central;  // the accuracy options are what gold is there to measure
  return s;
}

}  // namespace bt::ref
