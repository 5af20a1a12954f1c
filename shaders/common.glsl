// SPDX-License-Identifier: Apache-2.0
// Shared by the render shaders: the formulas of core/render_math.h, line for line, so that the
// shader and the CPU reference differ only by fused multiply-adds and transcendental
// approximations (SEMANTICS.md "Progress and equality").
#include "gpu_layout.h"

layout(local_size_x = BT_LOCAL_SIZE, local_size_y = BT_LOCAL_SIZE) in;

// Specialisation constants, not runtime flags, for the two features with the most code: lavapipe
// evaluated the LOD projection for every lane even when LOD was off (30% of a frame).
layout(constant_id = BT_SPEC_LOD) const bool kLod = false;
layout(constant_id = BT_SPEC_SHADING) const bool kShading = true;
// The gradient (bt::Gradient). Analytic takes no taps beyond the sample's corners, so a shaded
// sample then fetches, walks and asks for what an unshaded one does (kTaps false).
layout(constant_id = BT_SPEC_GRADIENT) const int kGradient = BT_GRADIENT_CENTRAL;
const bool kTaps = kGradient != BT_GRADIENT_ANALYTIC;
// The render mode (bt::RenderMode), one SPIR-V module per mode (gpu_layout.h, BT_VARIANT_MODE).
// MIP's skip tables hold bounds that are compared with the ray's maximum so far, kept here for
// the shaders' skip_box().
#ifndef BT_VARIANT_MODE
#error "BT_VARIANT_MODE: the build compiles one module per render mode"
#endif
const int kMode = BT_VARIANT_MODE;
float g_ray_max = -uintBitsToFloat(0x7F800000u);

// The frame's parameters, copied into registers at the start of main() (load_frame): on lavapipe
// (Mesa 22.3) a storage-buffer load is a loop over the SIMD lanes, and the parameters are read
// in every fetch. Not a uniform buffer: lavapipe compiles a new shader variant for every new set
// of uniform values its branches depend on, which cost a compile per frame (host/compute_pipeline.cpp).
layout(std430, binding = BT_BINDING_FRAME) restrict readonly buffer FrameBuf { FrameParams P_in; };
FrameParams P;
void load_frame() { P = P_in; }
layout(binding = BT_BINDING_TF) uniform samplerBuffer tf_table;  // RGBA entries
// The render target (host/vk_image.h); between passes it also keeps each ray's state.
layout(binding = BT_BINDING_IMAGE, rgba32f) uniform restrict image2D target;

#define BT_INF uintBitsToFloat(0x7F800000u)

float lerp1(float a, float b, float f) { return a * (1.0 - f) + b * f; }

// v[i], i = x + 2y + 4z, the corners floor(p) + {0,1}^3.
float trilinear(float v[8], vec3 f) {
  // As rm::trilinear: eight equal corners give that value exactly.
  if (v[0] == v[1] && v[0] == v[2] && v[0] == v[3] && v[0] == v[4] && v[0] == v[5] && v[0] == v[6] && v[0] == v[7]) return v[0];
  float c00 = lerp1(v[0], v[1], f.x), c10 = lerp1(v[2], v[3], f.x);
  float c01 = lerp1(v[4], v[5], f.x), c11 = lerp1(v[6], v[7], f.x);
  return lerp1(lerp1(c00, c10, f.y), lerp1(c01, c11, f.y), f.z);
}

float tf_position(float v) {
  float u = clamp((v - P.shading2.z) / (P.shading2.w - P.shading2.z), 0.0, 1.0);
  return u * float(P.image.z - 1);
}

vec4 tf_lookup(float v) {
  float x = tf_position(v);
  int last = P.image.z - 1;
  int i = min(int(floor(x)), last);
  int j = min(i + 1, last);
  float f = x - float(i);
  vec4 a = texelFetch(tf_table, i), b = texelFetch(tf_table, j);
  return vec4(lerp1(a.r, b.r, f), lerp1(a.g, b.g, f), lerp1(a.b, b.b, f), lerp1(a.a, b.a, f));
}

float correct_opacity(float a, float h) { return 1.0 - pow(1.0 - a, h); }

uint mix32(uint x) {
  x ^= x >> 16;
  x *= 0x7feb352du;
  x ^= x >> 15;
  x *= 0x846ca68bu;
  x ^= x >> 16;
  return x;
}

// As rm::jitter: the sample offset of a pixel in accumulation frame `frame`, 0 for frame 0.
float jitter(int px, int py, uint frame) {
  if (frame == 0u) return 0.0;
  uint h = mix32(uint(px) ^ mix32(uint(py) ^ mix32(frame)));
  return float(h >> 8) * (1.0 / 16777216.0);
}

// As rm::eye_world, once per ray.
vec3 eye_world(vec3 to_eye) {
  vec3 ew = to_eye * P.spacing.xyz;
  return ew / sqrt(ew.x * ew.x + ew.y * ew.y + ew.z * ew.z);
}

// As rm::facing: |cos| between the world-space normal and the world direction to the eye.
float facing(vec3 g, vec3 eye) {
  vec3 gw = g / P.spacing.xyz;
  float gl = sqrt(gw.x * gw.x + gw.y * gw.y + gw.z * gw.z);
  if (!(gl > 0.0)) return 1.0;
  vec3 n = gw / gl;
  return abs(n.x * eye.x + n.y * eye.y + n.z * eye.z);
}

vec3 shade(vec3 rgb, vec3 g, vec3 eye) {
  float gm = sqrt(g.x * g.x + g.y * g.y + g.z * g.z);
  if (!kShading || !(gm > 0.0)) return rgb;
  float w = min(1.0, gm / (P.shading2.x * P.shading2.y));
  float ndl = facing(g, eye);
  float lit = P.shading.x + P.shading.y * ndl;
  float spec = P.shading.z * pow(ndl, P.shading.w);
  float keep = 1.0 - w;
  return vec3(rgb.r * (keep + w * lit) + w * spec, rgb.g * (keep + w * lit) + w * spec,
              rgb.b * (keep + w * lit) + w * spec);
}

// As rm::shade_surface: full weight wherever the gradient is not zero.
vec3 shade_surface(vec3 rgb, vec3 g, vec3 eye) {
  float gm = sqrt(g.x * g.x + g.y * g.y + g.z * g.z);
  if (!kShading || !(gm > 0.0)) return rgb;
  float ndl = facing(g, eye);
  float lit = P.shading.x + P.shading.y * ndl;
  float spec = P.shading.z * pow(ndl, P.shading.w);
  return vec3(rgb.r * lit + spec, rgb.g * lit + spec, rgb.b * lit + spec);
}

void camera_ray(int px, int py, out vec3 o, out vec3 d) {
  vec3 fwd = P.forward.xyz, right = P.right.xyz, up = P.up.xyz;
  float sx = (2.0 * (float(px) + 0.5) / float(P.image.x) - 1.0) * P.forward.w;
  float sy = 1.0 - 2.0 * (float(py) + 0.5) / float(P.image.y);
  vec3 ow, dw;
  if (P.dims.w != 0) {
    float half_h = 0.5 * P.march.w;
    ow = P.eye.xyz + right * (sx * half_h) + up * (sy * half_h);
    dw = fwd;
  } else {
    float t = P.eye.w;
    ow = P.eye.xyz;
    dw = fwd + right * (sx * t) + up * (sy * t);
  }
  o = (ow - P.origin.xyz) / P.spacing.xyz;
  vec3 dv = dw / P.spacing.xyz;
  d = dv / sqrt(dv.x * dv.x + dv.y * dv.y + dv.z * dv.z);
}

bool clip_box(vec3 o, vec3 d, vec3 lo, vec3 hi, out float t0, out float t1) {
  t0 = 0.0;
  t1 = BT_INF;
  for (int a = 0; a < 3; ++a) {
    if (d[a] == 0.0) {
      if (o[a] < lo[a] || o[a] > hi[a]) return false;
      continue;
    }
    float inv = 1.0 / d[a];
    float ta = (lo[a] - o[a]) * inv, tb = (hi[a] - o[a]) * inv;
    if (ta > tb) { float s = ta; ta = tb; tb = s; }
    t0 = max(t0, ta);
    t1 = min(t1, tb);
  }
  return t0 <= t1;
}

// Clamped corner indices of p on every axis.
void corners(vec3 p, out ivec3 i0, out ivec3 i1) {
  ivec3 f = ivec3(floor(p));
  i0 = clamp(f, ivec3(0), P.dims.xyz - 1);
  i1 = clamp(f + 1, ivec3(0), P.dims.xyz - 1);
}

// The box of a gradient's taps at p (march.glsl gradient_at), its corners' included: central
// differences reach floor(p) - 1 ... floor(p) + 2, forward ones floor(p) ... floor(p) + 2.
ivec3 taps_lo(vec3 p) { return clamp(ivec3(floor(p)) - (kGradient == BT_GRADIENT_CENTRAL ? 1 : 0), ivec3(0), P.dims.xyz - 1); }
ivec3 taps_hi(vec3 p) { return clamp(ivec3(floor(p)) + 2, ivec3(0), P.dims.xyz - 1); }
