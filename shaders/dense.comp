// SPDX-License-Identifier: Apache-2.0
#version 450
#extension GL_GOOGLE_include_directive : require
#extension GL_KHR_shader_subgroup_vote : require
// Dense baseline: the whole volume in texel buffers (segments of at most one view each, as the
// brick pool), plain trilinear sampling, and a macrocell grid for empty-space skipping
// (the host marks the macrocells whose voxel range the TF maps to zero opacity), as OSPRay's
// structured volume has, so that the bricktree is compared with a fair baseline.
#include "common.glsl"

// Uniform texel buffers, as the bricktree shader's pool (host/compute_pipeline.h).
layout(constant_id = BT_SPEC_SEGMENTS) const int kSegments = 1;
#if BT_VARIANT_PACKED
// Integer voxels as stored (bt::DType 0 uint8, 1 uint16, 2 int16), packed into 16-byte texels,
// in segments of 2^P.forest.w whole z-slices (VulkanRenderer::load_dense_raw): a structured
// volume renderer keeps the input's type, and an 8 GiB uint8 volume would be 32 GiB as float.
// Slices per segment rather than voxels, so that no index exceeds 32 bits.
layout(binding = BT_BINDING_DENSE) uniform usamplerBuffer voxels[BT_POOL_SEGMENTS];
layout(constant_id = BT_SPEC_DTYPE) const int kDtype = 0;
// 1: the volume fits one view of 4-byte texels (one segment, VulkanRenderer::load_dense), a
// word to a texel, as the brick pool's values; else four.
layout(constant_id = BT_SPEC_TEXEL_WORDS) const int kTexelWords = 4;

float voxel(int x, int y, int z) {
  int seg = z >> P.forest.w;
  uint i = (uint((z & ((1 << P.forest.w) - 1)) * P.dims.y + y)) * uint(P.dims.x) + uint(x);
  uint w = kDtype == 0 ? i >> 2 : i >> 1;  // the 32-bit word
  if (kTexelWords == 1) {
    uint one = texelFetch(voxels[0], int(w)).x;
    if (kDtype == 0) return float((one >> (8u * (i & 3u))) & 0xffu);
    if (kDtype == 1) return float((one >> (16u * (i & 1u))) & 0xffffu);
    return float(bitfieldExtract(int(one), int(16u * (i & 1u)), 16));
  }
  int at = int(w >> 2);
  uvec4 t = texelFetch(voxels[0], at);
  if (kSegments > 1 && seg == 1) t = texelFetch(voxels[1], at);
  if (kSegments > 2 && seg == 2) t = texelFetch(voxels[2], at);
  if (kSegments > 3 && seg == 3) t = texelFetch(voxels[3], at);
  if (kSegments > 4 && seg == 4) t = texelFetch(voxels[4], at);
  if (kSegments > 5 && seg == 5) t = texelFetch(voxels[5], at);
  if (kSegments > 6 && seg == 6) t = texelFetch(voxels[6], at);
  if (kSegments > 7 && seg == 7) t = texelFetch(voxels[7], at);
  uint c = w & 3u;
  uint word = c == 0u ? t.x : c == 1u ? t.y : c == 2u ? t.z : t.w;
  if (kDtype == 0) return float((word >> (8u * (i & 3u))) & 0xffu);
  if (kDtype == 1) return float((word >> (16u * (i & 1u))) & 0xffffu);
  return float(bitfieldExtract(int(word), int(16u * (i & 1u)), 16));
}
#else
layout(binding = BT_BINDING_DENSE) uniform samplerBuffer voxels[BT_POOL_SEGMENTS];

// One float to a texel (four to a texel made the baseline slower: 353 -> 695 ms at 1024x768 on
// the sample), a fetch per segment in use (see pool_word() in bricktree.comp).
float voxel(int x, int y, int z) {
  int i = (z * P.dims.y + y) * P.dims.x + x;
  if (kSegments == 1) return texelFetch(voxels[0], i).x;
  int seg = i >> P.forest.w;
  int at = i & ((1 << P.forest.w) - 1);
  float v = texelFetch(voxels[0], at).x;
  if (kSegments > 1 && seg == 1) v = texelFetch(voxels[1], at).x;
  if (kSegments > 2 && seg == 2) v = texelFetch(voxels[2], at).x;
  if (kSegments > 3 && seg == 3) v = texelFetch(voxels[3], at).x;
  if (kSegments > 4 && seg == 4) v = texelFetch(voxels[4], at).x;
  if (kSegments > 5 && seg == 5) v = texelFetch(voxels[5], at).x;
  if (kSegments > 6 && seg == 6) v = texelFetch(voxels[6], at).x;
  if (kSegments > 7 && seg == 7) v = texelFetch(voxels[7], at).x;
  return v;
}
#endif

float voxel_at(ivec3 v) { return voxel(v.x, v.y, v.z); }
void gradient_taps(vec3 p) {}
void sample_done(bool gradient, bool taken) {}

float sample_at(vec3 p, out float v[8]) {
  ivec3 i0, i1;
  corners(p, i0, i1);
  for (int i = 0; i < 8; ++i)
    v[i] = voxel((i & 1) != 0 ? i1.x : i0.x, (i & 2) != 0 ? i1.y : i0.y, (i & 4) != 0 ? i1.z : i0.z);
  return trilinear(v, p - floor(p));
}

// A bit per macrocell, or for MIP its bound (as bricktree.comp's skip table).
layout(binding = BT_BINDING_MACROCELLS) uniform usamplerBuffer skip_table;

// Macrocell m covers the samples whose corners lie in voxels [8m, 8m + 8]; P.tree_grid.xyz is
// the macrocell grid here.
bool skip_box(vec3 p, out ivec3 lo, out ivec3 hi) {
  ivec3 i0, i1;
  corners(p, i0, i1);
  ivec3 mc = i0 >> BT_MACROCELL_LOG;
  lo = mc << BT_MACROCELL_LOG;
  hi = min(lo + (1 << BT_MACROCELL_LOG) + 1, P.dims.xyz);
  if (!all(lessThan(i1, hi))) return false;
  int id = mc.x + P.tree_grid.x * (mc.y + P.tree_grid.y * mc.z);
  if (kMode == BT_MODE_MIP) return uintBitsToFloat(texelFetch(skip_table, id).x) <= g_ray_max;
  return (texelFetch(skip_table, id >> 5).x & (1u << (id & 31))) != 0u;
}

#include "march.glsl"
