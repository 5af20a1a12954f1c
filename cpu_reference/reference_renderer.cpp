#include "reference_renderer.h"

#include <tbb/blocked_range2d.h>
#include <tbb/parallel_for.h>

#include <atomic>
#include <cmath>

#include "render_math.h"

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
  glm::vec3 gradient(glm::vec3 p, const float c[8]) const {
    const rm::Corners k = rm::corners_of(p, v_.dims);
    return rm::gradient(k, c, p - k.floor_p, v_.dims, [&](int64_t x, int64_t y, int64_t z) { return v_.at(x, y, z); });
  }
  bool skip_box(glm::vec3, const TfCulling&, SkipBox&) const { return false; }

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

template <class S>
glm::vec4 march(const S& s, const rm::Ray& r, const Scene& sc, const TfCulling* cull, float jitter, RenderStats& st) {
  const Dims& d = s.dims();
  const RenderParams& prm = sc.params;
  const glm::vec3 bg = prm.background;
  float t0, t1;
  if (!rm::clip_box(r, {0, 0, 0}, glm::vec3(float(d[0] - 1), float(d[1] - 1), float(d[2] - 1)), t0, t1))
    return {bg.r, bg.g, bg.b, 0.0f};
  const float h = prm.step;
  const float window = sc.tf.hi - sc.tf.lo;
  const glm::vec3 to_eye = -r.d;
  glm::vec3 c(0.0f);
  float alpha_acc = 0.0f;
  // Sample k at t0 + (k + jitter) * h; with jitter 0 that is exactly t0 + k * h.
  const auto t_at = [&](int64_t k) { return t0 + (float(k) + jitter) * h; };
  for (int64_t k = 0;; ++k) {
    const float t = t_at(k);
    if (t > t1) break;
    const glm::vec3 p = point_at(r, t);
    SkipBox box;
    if (cull && s.skip_box(p, *cull, box)) {
      // Jump to the first sample outside the box; every sample before it has zero opacity.
      // Sample positions are monotone along the ray, so the samples inside form one run.
      int64_t lo = k, hi = k + 1;
      while (t_at(hi) <= t1 && in_box(point_at(r, t_at(hi)), box, d)) {
        lo = hi;
        hi = k + 2 * (hi - k);
      }
      while (hi - lo > 1) {  // the last inside sample lies in [lo, hi)
        const int64_t mid = lo + (hi - lo) / 2;
        const float tm = t_at(mid);
        if (tm <= t1 && in_box(point_at(r, tm), box, d)) lo = mid;
        else hi = mid;
      }
      st.skipped += uint64_t(lo - k + 1);
      k = lo;
      continue;
    }
    ++st.samples;
    float corner[8];
    const float v = s.sample(p, corner);
    const glm::vec4 tf = rm::tf_lookup(sc.tf, v);
    if (!(tf.a > 0.0f)) continue;
    const float a = rm::correct_opacity(tf.a, h);
    glm::vec3 rgb(tf.r, tf.g, tf.b);
    if (prm.shading.enabled) {
      const glm::vec3 g = s.gradient(p, corner);
      rgb = rm::shade(rgb, g, to_eye, prm.shading, window);
    }
    const float w = (1.0f - alpha_acc) * a;
    c += w * rgb;
    alpha_acc += w;
    if (alpha_acc >= prm.termination) break;
  }
  const float rest = 1.0f - alpha_acc;
  return {c.r + rest * bg.r, c.g + rest * bg.g, c.b + rest * bg.b, alpha_acc};
}

template <class S>
Image render(const S& s, const VolumeFrame& frame, const Scene& sc, bool culling, RenderStats* stats) {
  const Camera& cam = sc.camera;
  Image img(cam.width, cam.height);
  const TfCulling cull(sc.tf);
  std::atomic<uint64_t> samples{0}, skipped{0};
  tbb::parallel_for(tbb::blocked_range2d<int>(0, cam.height, 16, 0, cam.width, 16), [&](const auto& r) {
    RenderStats st;
    for (int y = r.rows().begin(); y < r.rows().end(); ++y)
      for (int x = r.cols().begin(); x < r.cols().end(); ++x)
        img.set(x, y, march(s, rm::camera_ray(cam, frame, x, y), sc, culling ? &cull : nullptr,
                            rm::jitter(x, y, sc.params.jitter_frame), st));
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
  return render(s, frame, scene, scene.params.culling, stats);
}

Scene gold_scene(Scene s) {
  s.params.step *= 0.25f;
  s.params.lod_pixels = 0;
  return s;
}

}  // namespace bt::ref
