// SPDX-License-Identifier: Apache-2.0
#pragma once
// The formulas of SEMANTICS.md "Ray marching", in float32, in one place for every host-side
// renderer. The GLSL shader mirrors them line for line (same operation order), so that the two
// differ only by fused multiply-adds and transcendental approximations.
#include <algorithm>
#include <cstdint>
#include <cmath>
#include <glm/glm.hpp>

#include "scene.h"

namespace bt::rm {

struct Ray {
  glm::vec3 o, d;  // voxel space; |d| = 1 in voxel units, so t counts voxels
};

inline float lerp(float a, float b, float f) { return a * (1.0f - f) + b * f; }

// The corner voxels of p, floor(p) + {0,1} on each axis, clamped to the volume's box.
struct Corners {
  glm::vec3 floor_p;
  int64_t i0[3], i1[3];
  int64_t x(int i) const { return i & 1 ? i1[0] : i0[0]; }
  int64_t y(int i) const { return i & 2 ? i1[1] : i0[1]; }
  int64_t z(int i) const { return i & 4 ? i1[2] : i0[2]; }
};

inline Corners corners_of(glm::vec3 p, const Dims& d) {
  Corners c;
  c.floor_p = glm::vec3(std::floor(p.x), std::floor(p.y), std::floor(p.z));
  for (int a = 0; a < 3; ++a) {
    c.i0[a] = std::clamp<int64_t>(int64_t(c.floor_p[a]), 0, d[a] - 1);
    c.i1[a] = std::clamp<int64_t>(int64_t(c.floor_p[a]) + 1, 0, d[a] - 1);
  }
  return c;
}

// v[i], i = x + 2y + 4z, the corners floor(p) + {0,1}^3; f = p - floor(p).
// Eight equal corners give that value exactly (the lerps would round it): a constant region
// samples to its own value, which lets the bricktree shader composite a run of samples inside
// one final cell without fetching them (RENDERING.md "Runs").
inline float trilinear(const float v[8], glm::vec3 f) {
  if (v[0] == v[1] && v[0] == v[2] && v[0] == v[3] && v[0] == v[4] && v[0] == v[5] && v[0] == v[6] && v[0] == v[7]) return v[0];
  const float c00 = lerp(v[0], v[1], f.x), c10 = lerp(v[2], v[3], f.x);
  const float c01 = lerp(v[4], v[5], f.x), c11 = lerp(v[6], v[7], f.x);
  return lerp(lerp(c00, c10, f.y), lerp(c01, c11, f.y), f.z);
}

// The gradient of SEMANTICS.md, central differences of s at p +- e_a, from the voxels around
// floor(p): s(p +- e_a) interpolates the corners floor(p) +- e_a + {0,1}^3 (clamped) with p's own
// fraction f, so it shares four corners with s(p) (c, as trilinear() orders them) and fetches
// four more per sample: 24 fetches per gradient instead of 48. fetch(x, y, z) returns a voxel.
// The shader has the same code (shaders/common.glsl gradient_at), in the same fetch order.
template <class Fetch>
glm::vec3 gradient(const Corners& k, const float c[8], glm::vec3 f, const Dims& d, Fetch&& fetch) {
  int64_t lo[3], hi[3];
  for (int a = 0; a < 3; ++a) {
    lo[a] = std::clamp<int64_t>(int64_t(k.floor_p[a]) - 1, 0, d[a] - 1);
    hi[a] = std::clamp<int64_t>(int64_t(k.floor_p[a]) + 2, 0, d[a] - 1);
  }
  glm::vec3 g;
  for (int a = 0; a < 3; ++a) {
    const int b = 1 << a;
    float plus[8], minus[8];
    for (int i = 0; i < 8; ++i) {
      int64_t v[3] = {k.x(i), k.y(i), k.z(i)};
      if (i & b) {
        v[a] = hi[a];
        plus[i] = fetch(v[0], v[1], v[2]);
        minus[i] = c[i & ~b];
      } else {
        plus[i] = c[i | b];
      }
    }
    for (int i = 0; i < 8; ++i) {
      if (i & b) continue;
      int64_t v[3] = {k.x(i), k.y(i), k.z(i)};
      v[a] = lo[a];
      minus[i] = fetch(v[0], v[1], v[2]);
    }
    g[a] = 0.5f * (trilinear(plus, f) - trilinear(minus, f));
  }
  return g;
}

// Forward differences (SEMANTICS.md): s(p + e_a) - s(p). s(p + e_a) shares four corners with
// s(p) and fetches the four beyond floor(p) + 1 on axis a (clamped): 12 fetches a gradient.
// v = trilinear(c, f), the sample's value. The shader has the same code (march.glsl).
template <class Fetch>
glm::vec3 gradient_forward(const Corners& k, const float c[8], float v, glm::vec3 f, const Dims& d, Fetch&& fetch) {
  glm::vec3 g;
  for (int a = 0; a < 3; ++a) {
    const int b = 1 << a;
    const int64_t hi = std::clamp<int64_t>(int64_t(k.floor_p[a]) + 2, 0, d[a] - 1);
    float plus[8];
    for (int i = 0; i < 8; ++i) {
      if (i & b) {
        int64_t x[3] = {k.x(i), k.y(i), k.z(i)};
        x[a] = hi;
        plus[i] = fetch(x[0], x[1], x[2]);
      } else {
        plus[i] = c[i | b];
      }
    }
    g[a] = trilinear(plus, f) - v;
  }
  return g;
}

// The trilinear cell's own derivative at f from its corners c (SEMANTICS.md): no fetch. Where
// a corner is clamped at the volume's border its pair is equal, and the derivative there zero.
inline glm::vec3 gradient_analytic(const float c[8], glm::vec3 f) {
  const float gx = lerp(lerp(c[1] - c[0], c[3] - c[2], f.y), lerp(c[5] - c[4], c[7] - c[6], f.y), f.z);
  const float gy = lerp(lerp(c[2] - c[0], c[3] - c[1], f.x), lerp(c[6] - c[4], c[7] - c[5], f.x), f.z);
  const float gz = lerp(lerp(c[4] - c[0], c[5] - c[1], f.x), lerp(c[6] - c[2], c[7] - c[3], f.x), f.y);
  return {gx, gy, gz};
}

// The scene's gradient (Shading::gradient) at p, from its corners c; v = trilinear(c, f).
template <class Fetch>
glm::vec3 gradient_of(Gradient kind, const Corners& k, const float c[8], float v, glm::vec3 f, const Dims& d, Fetch&& fetch) {
  if (kind == Gradient::Analytic) return gradient_analytic(c, f);
  if (kind == Gradient::Forward) return gradient_forward(k, c, v, f, d, fetch);
  return gradient(k, c, f, d, fetch);
}

// Table position of value v: [0, K-1], clamped.
inline float tf_position(const TransferFunction& tf, float v) {
  const float u = std::clamp((v - tf.lo) / (tf.hi - tf.lo), 0.0f, 1.0f);
  return u * float(tf.table.size() - 1);
}

inline glm::vec4 tf_lookup(const TransferFunction& tf, float v) {
  const float x = tf_position(tf, v);
  const int last = int(tf.table.size()) - 1;
  const int i = std::min(int(std::floor(x)), last);
  const int j = std::min(i + 1, last);
  const float f = x - float(i);
  const glm::vec4 a = tf.table[size_t(i)], b = tf.table[size_t(j)];
  return {lerp(a.r, b.r, f), lerp(a.g, b.g, f), lerp(a.b, b.b, f), lerp(a.a, b.a, f)};
}

// Opacity of a step of h voxels for a table opacity a defined per 1 voxel.
inline float correct_opacity(float a, float h) { return 1.0f - std::pow(1.0f - a, h); }

// An integer hash with good avalanche; the shader has the same one (shaders/common.glsl).
inline uint32_t mix32(uint32_t x) {
  x ^= x >> 16;
  x *= 0x7feb352du;
  x ^= x >> 15;
  x *= 0x846ca68bu;
  x ^= x >> 16;
  return x;
}

// Sample offset in [0, 1), in steps, of pixel (px, py) in accumulation frame `frame`; 0 when
// frame is 0 (no jitter). 24 bits: exact in float on both sides.
inline float jitter(int px, int py, uint32_t frame) {
  if (frame == 0) return 0.0f;
  const uint32_t h = mix32(uint32_t(px) ^ mix32(uint32_t(py) ^ mix32(frame)));
  return float(h >> 8) * (1.0f / 16777216.0f);
}

// The direction to the eye in world space, once per ray: the ray runs in voxel space, and with
// anisotropic spacing s the world direction of a voxel-space direction e is e * s (normalised).
inline glm::vec3 eye_world(glm::vec3 to_eye, glm::vec3 spacing) {
  const glm::vec3 ew = to_eye * spacing;
  return ew / std::sqrt(ew.x * ew.x + ew.y * ew.y + ew.z * ew.z);
}

// |cos| of the angle between the surface normal and the direction to the eye, in world space:
// the gradient is per voxel, so the world gradient is g / s; lighting then follows the shape the
// volume has in the world, not its voxel grid. eye: eye_world() of the ray.
inline float facing(glm::vec3 grad, glm::vec3 eye, glm::vec3 spacing) {
  const glm::vec3 gw = grad / spacing;
  const float gl = std::sqrt(gw.x * gw.x + gw.y * gw.y + gw.z * gw.z);
  if (!(gl > 0.0f)) return 1.0f;
  const glm::vec3 n = gw / gl;
  return std::fabs(n.x * eye.x + n.y * eye.y + n.z * eye.z);
}

// Headlight Blinn-Phong weighted by gradient magnitude (light = half vector = towards the eye).
// The weight uses the gradient per voxel, the light the world-space normal.
inline glm::vec3 shade(glm::vec3 rgb, glm::vec3 grad, glm::vec3 eye, const Shading& s, float window, glm::vec3 spacing) {
  const float gm = std::sqrt(grad.x * grad.x + grad.y * grad.y + grad.z * grad.z);
  if (!s.enabled || !(gm > 0.0f)) return rgb;
  const float w = std::min(1.0f, gm / (s.gradient_scale * window));
  const float ndl = facing(grad, eye, spacing);
  const float lit = s.ambient + s.diffuse * ndl;
  const float spec = s.specular * std::pow(ndl, s.shininess);
  const float keep = 1.0f - w;
  return {rgb.r * (keep + w * lit) + w * spec, rgb.g * (keep + w * lit) + w * spec, rgb.b * (keep + w * lit) + w * spec};
}

// An isosurface's shading: the same headlight Blinn-Phong at full weight (a surface has a
// normal wherever the gradient is not zero).
inline glm::vec3 shade_surface(glm::vec3 rgb, glm::vec3 grad, glm::vec3 eye, const Shading& s, glm::vec3 spacing) {
  const float gm = std::sqrt(grad.x * grad.x + grad.y * grad.y + grad.z * grad.z);
  if (!s.enabled || !(gm > 0.0f)) return rgb;
  const float ndl = facing(grad, eye, spacing);
  const float lit = s.ambient + s.diffuse * ndl;
  const float spec = s.specular * std::pow(ndl, s.shininess);
  return {rgb.r * lit + spec, rgb.g * lit + spec, rgb.b * lit + spec};
}

// Bisection steps that refine an isosurface crossing between two samples (h / 2^8).
constexpr int kIsoBisections = 8;

// Ray through the centre of pixel (px, py), row 0 at the top, in voxel space.
inline Ray camera_ray(const Camera& c, const VolumeFrame& f, int px, int py) {
  const glm::vec3 fwd = glm::normalize(c.center - c.eye);
  const glm::vec3 right = glm::normalize(glm::cross(fwd, c.up));
  const glm::vec3 up = glm::cross(right, fwd);
  const float aspect = float(c.width) / float(c.height);
  const float sx = (2.0f * (float(px) + 0.5f) / float(c.width) - 1.0f) * aspect;
  const float sy = 1.0f - 2.0f * (float(py) + 0.5f) / float(c.height);
  glm::vec3 o_w, d_w;
  if (c.orthographic) {
    const float half = 0.5f * c.ortho_height;
    o_w = c.eye + right * (sx * half) + up * (sy * half);
    d_w = fwd;
  } else {
    const float t = std::tan(0.5f * glm::radians(c.fov_y));
    o_w = c.eye;
    d_w = fwd + right * (sx * t) + up * (sy * t);
  }
  Ray r;
  r.o = f.to_voxel(o_w);
  const glm::vec3 dv = d_w / f.spacing;
  r.d = dv / std::sqrt(dv.x * dv.x + dv.y * dv.y + dv.z * dv.z);
  return r;
}

// Clips the ray to the box [lo, hi] (inclusive; a zero-thickness axis is allowed). Returns false
// when it misses; t0 >= 0 (a camera inside starts at its eye).
inline bool clip_box(const Ray& r, glm::vec3 lo, glm::vec3 hi, float& t0, float& t1) {
  t0 = 0.0f;
  t1 = INFINITY;
  for (int a = 0; a < 3; ++a) {
    if (r.d[a] == 0.0f) {
      if (r.o[a] < lo[a] || r.o[a] > hi[a]) return false;
      continue;
    }
    const float inv = 1.0f / r.d[a];
    float ta = (lo[a] - r.o[a]) * inv, tb = (hi[a] - r.o[a]) * inv;
    if (ta > tb) std::swap(ta, tb);
    t0 = std::max(t0, ta);
    t1 = std::min(t1, tb);
  }
  return t0 <= t1;
}

}  // namespace bt::rm
