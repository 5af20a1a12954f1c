#version 450
#extension GL_GOOGLE_include_directive : require
// Dense baseline: the whole volume in one storage buffer, plain trilinear sampling.
#include "common.glsl"

layout(std430, binding = BT_BINDING_DENSE) restrict readonly buffer Dense { float voxels[]; };

float voxel(int x, int y, int z) { return voxels[(z * P.dims.y + y) * P.dims.x + x]; }

float sample_at(vec3 p) {
  ivec3 i0, i1;
  corners(p, i0, i1);
  float v[8];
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
