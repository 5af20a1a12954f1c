#version 450
#extension GL_GOOGLE_include_directive : require
// Dense baseline: the whole volume in storage buffers (segments of at most one binding each,
// as the brick pool), plain trilinear sampling.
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

bool skip_box(vec3 p, out ivec3 lo, out ivec3 hi) {
  lo = ivec3(0);
  hi = ivec3(0);
  return false;
}

#include "march.glsl"
