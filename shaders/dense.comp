#version 450
#extension GL_GOOGLE_include_directive : require
// Dense baseline: the whole volume in storage buffers (segments of at most one binding each,
// as the brick pool), plain trilinear sampling, and a macrocell grid for empty-space skipping
// (the host marks the macrocells whose voxel range the TF maps to zero opacity), as OSPRay's
// structured volume has, so that the bricktree is compared with a fair baseline.
#include "common.glsl"

layout(std430, binding = BT_BINDING_DENSE) restrict readonly buffer Dense { float v[]; } voxels[BT_POOL_SEGMENTS];
layout(constant_id = BT_SPEC_SEGMENTS) const int kSegments = 1;

float voxel(int x, int y, int z) {
  int i = (z * P.dims.y + y) * P.dims.x + x;
  if (kSegments == 1) return voxels[0].v[i];
  int at = i & ((1 << P.forest.w) - 1);
  switch (i >> P.forest.w) {  // constant indices: see pool_word() in bricktree.comp
    case 0: return voxels[0].v[at];
    case 1: return voxels[1].v[at];
    case 2: return voxels[2].v[at];
    case 3: return voxels[3].v[at];
    case 4: return voxels[4].v[at];
    case 5: return voxels[5].v[at];
    case 6: return voxels[6].v[at];
    default: return voxels[7].v[at];
  }
}

float voxel_at(ivec3 v) { return voxel(v.x, v.y, v.z); }

float sample_at(vec3 p, out float v[8]) {
  ivec3 i0, i1;
  corners(p, i0, i1);
  for (int i = 0; i < 8; ++i)
    v[i] = voxel((i & 1) != 0 ? i1.x : i0.x, (i & 2) != 0 ? i1.y : i0.y, (i & 4) != 0 ? i1.z : i0.z);
  return trilinear(v, p - floor(p));
}

// A bit per macrocell, or for MIP its bound (as bricktree.comp's skip table).
layout(std430, binding = BT_BINDING_MACROCELLS) restrict readonly buffer Macrocells { uint skip_table[]; };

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
  if (kMode == BT_MODE_MIP) return uintBitsToFloat(skip_table[id]) <= g_ray_max;
  return (skip_table[id >> 5] & (1u << (id & 31))) != 0u;
}

#include "march.glsl"
