// SPDX-License-Identifier: Apache-2.0
#version 450
#extension GL_GOOGLE_include_directive : require
#extension GL_KHR_shader_subgroup_vote : require
// Bricktree renderer: per-corner traversal of the tree (paper, Algorithms 2 and 4) with
// neighbour reuse, level of detail by projected brick size, and transfer-function culling.
// Bricks not in the pool are replaced by their parent's cell and requested (host/brick_pool.h).
#include "common.glsl"

// Read-only tables are uniform texel buffers (host/compute_pipeline.h: a texel fetch is a plain
// gather on lavapipe, a storage-buffer load a loop over the lanes). trees: TreeRecord.base.
layout(binding = BT_BINDING_TREES) uniform usamplerBuffer trees;
// The pool holds values in the forest's own type, packed into 32-bit words, four to a texel, in
// segments no larger than one texel-buffer view may be (2 GiB on lavapipe); or, where it fits
// one view of 8-byte texels (1 GiB), two to a texel in one segment, or of 4-byte texels (512
// MiB), one. A lane's segment
// index is not dynamically uniform and this lavapipe has no descriptor indexing: each segment is
// read through its own constant index, and on lavapipe every such read runs for every lane, so
// the pick costs a fetch per segment in use - the constant bound leaves only those.
layout(binding = BT_BINDING_VALUES) uniform usamplerBuffer pool[BT_POOL_SEGMENTS];
layout(constant_id = BT_SPEC_DTYPE) const int kDtype = 3;
layout(constant_id = BT_SPEC_SEGMENTS) const int kSegments = 1;
// A pool that fits one view of 4-byte (8-byte) texels is read one (two) words to a texel
// (host/brick_pool.h).
layout(constant_id = BT_SPEC_TEXEL_WORDS) const int kTexelWords = 4;

uint pool_word(int i) {
  if (kTexelWords == 1) return texelFetch(pool[0], i).x;  // one segment
  if (kTexelWords == 2) {  // one segment
    uvec2 t2 = texelFetch(pool[0], i >> 1).xy;
    return (i & 1) == 0 ? t2.x : t2.y;
  }
  uvec4 t;
  int at = i;
  if (kSegments == 1) {
    t = texelFetch(pool[0], at >> 2);
  } else {
    int seg = i >> P.forest.w;
    at = i & ((1 << P.forest.w) - 1);
    t = texelFetch(pool[0], at >> 2);
    if (kSegments > 1 && seg == 1) t = texelFetch(pool[1], at >> 2);
    if (kSegments > 2 && seg == 2) t = texelFetch(pool[2], at >> 2);
    if (kSegments > 3 && seg == 3) t = texelFetch(pool[3], at >> 2);
    if (kSegments > 4 && seg == 4) t = texelFetch(pool[4], at >> 2);
    if (kSegments > 5 && seg == 5) t = texelFetch(pool[5], at >> 2);
    if (kSegments > 6 && seg == 6) t = texelFetch(pool[6], at >> 2);
    if (kSegments > 7 && seg == 7) t = texelFetch(pool[7], at >> 2);
  }
  int c = at & 3;
  return c == 0 ? t.x : c == 1 ? t.y : c == 2 ? t.z : t.w;
}

float pool_value(int i) {
  if (kDtype == 0) return float((pool_word(i >> 2) >> (8 * (i & 3))) & 0xffu);
  if (kDtype == 1) return float((pool_word(i >> 1) >> (16 * (i & 1))) & 0xffffu);
  if (kDtype == 2) return float(bitfieldExtract(int(pool_word(i >> 1)), 16 * (i & 1), 16));
  return uintBitsToFloat(pool_word(i));
}
// Per index-slot cell: (child value slot or BT_CHILD_MISSING / BT_CHILD_COLLAPSED, the child's
// index slot or -1), one load for both: on lavapipe every memory access site costs a loop over
// the lanes, taken or not, so the walk is written with as few sites as it can have.
layout(binding = BT_BINDING_CHILDREN) uniform isamplerBuffer children[BT_CHILD_SEGMENTS];
layout(constant_id = BT_SPEC_CHILD_SEGMENTS) const int kChildSegments = 1;

// As pool_word(): two entries to a texel, constant indices into the descriptor array, a fetch
// per segment in use.
ivec2 child_entry(int i) {
  ivec4 t;
  int at = i;
  if (kChildSegments == 1) {
    t = texelFetch(children[0], at >> 1);
  } else {
    int seg = i >> P.stream.z;
    at = i & ((1 << P.stream.z) - 1);
    t = texelFetch(children[0], at >> 1);
    if (kChildSegments > 1 && seg == 1) t = texelFetch(children[1], at >> 1);
    if (kChildSegments > 2 && seg == 2) t = texelFetch(children[2], at >> 1);
    if (kChildSegments > 3 && seg == 3) t = texelFetch(children[3], at >> 1);
    if (kChildSegments > 4 && seg == 4) t = texelFetch(children[4], at >> 1);
    if (kChildSegments > 5 && seg == 5) t = texelFetch(children[5], at >> 1);
    if (kChildSegments > 6 && seg == 6) t = texelFetch(children[6], at >> 1);
    if (kChildSegments > 7 && seg == 7) t = texelFetch(children[7], at >> 1);
  }
  return (at & 1) == 0 ? t.xy : t.zw;
}
layout(std430, binding = BT_BINDING_USED) restrict writeonly buffer Used { uint used[]; };
layout(std430, binding = BT_BINDING_REQUESTS) restrict buffer Requests { uint requests[]; };
layout(constant_id = BT_SPEC_MARK_USED) const bool kMarkUsed = false;
layout(constant_id = BT_SPEC_REQUESTS) const bool kRequests = true;
// Which bricks a ray may skip: the host evaluates its test (core/tf_culling.h, SkipTest, which
// tests/skip_rule_test.cpp checks against the reference's) per brick, at one load here: a bit per
// slot, or for MIP the bound per slot that the ray's maximum must reach. DVR and isosurfaces
// also have a second bit per slot, "sealed": no brick at or below it can be skipped
// (BrickPool::set_cull_bit), so a skip walk stops there.
layout(binding = BT_BINDING_CULL) uniform usamplerBuffer skip_table;
// Bit 0: skip the brick; bit 1: sealed (never for MIP).
uint skip_bits(int brick) {
  if (kMode == BT_MODE_MIP) return uintBitsToFloat(texelFetch(skip_table, brick).x) <= g_ray_max ? 1u : 0u;
  return (texelFetch(skip_table, brick >> 4).x >> (2 * (brick & 15))) & 3u;
}

// A position in a tree: id = (tree or -1, the brick's value slot, log2 of the cell size, unused),
// org = (global voxel of the brick's first cell, its index slot or -1). The walk reads pool
// slots only (host/brick_pool.h): a step costs one load of the child table. Plain vectors, not a struct: lavapipe (Mesa
// 22.3) computed wrong traversals when a struct holding an ivec3 was copied through loops.


// Bounding-sphere diameter on screen, as Lod::projected_pixels.
float projected_pixels(ivec3 org, int span) {
  float s = float(span);
  vec3 cv = vec3(float(org.x) + 0.5 * (s - 1.0), float(org.y) + 0.5 * (s - 1.0), float(org.z) + 0.5 * (s - 1.0));
  vec3 c = P.origin.xyz + cv * P.spacing.xyz;
  vec3 ext = P.spacing.xyz * s;
  float radius = 0.5 * sqrt(ext.x * ext.x + ext.y * ext.y + ext.z * ext.z);
  if (P.dims.w != 0) return 2.0 * radius / P.march.w * float(P.image.y);
  vec3 dd = c - P.eye.xyz;
  float dist = sqrt(dd.x * dd.x + dd.y * dd.y + dd.z * dd.z);
  if (dist <= radius) return BT_INF;
  return radius * float(P.image.y) / (dist * P.eye.w);
}

void root_cursor(ivec3 v, out ivec4 id, out ivec4 org) {
  // The tree size N^D is a power of two: shifts instead of integer division.
  int tree_shift = P.tree_grid.w + P.forest.y;
  ivec3 t = v >> tree_shift;
  int tree = t.x + P.tree_grid.x * (t.y + P.tree_grid.y * t.z);
  uvec4 rec = texelFetch(trees, tree);  // roots are always resident
  id = ivec4(tree, int(rec.x), P.tree_grid.w, 0);
  org = ivec4(t << tree_shift, int(rec.y));
}

bool contains(ivec4 id, ivec4 org, ivec3 v) {
  if (id.x < 0) return false;
  int span = (1 << id.z) * P.forest.x;
  return all(greaterThanEqual(v, org.xyz)) && all(lessThan(v, org.xyz + span));
}

// One step towards voxel v: true and the child if the walk may go on, else the cell's value.
// Brick ids here are global (the host adds each tree's base on upload). On lavapipe every load
// by a per-lane address is a loop over the lanes, and loads, not arithmetic, set the price of a
// fetch: each load sits in an `if` so that only the lanes that need it pay for it (a `?:` would
// become a select with both sides loaded).
// One step towards voxel v from a brick with an index slot: the child if the walk may go on
// (resident, and not stopped by LOD); otherwise false, and `missing` is the child-table entry of
// a child that is not resident (else -1).
bool descend(ivec4 id, ivec4 org, ivec3 v, out ivec4 cid, out ivec4 corg, out int missing) {
  int nlog = P.forest.y;
  int shift = id.z;
  ivec3 cc = (v - org.xyz) >> shift;
  int entry = (org.w << (3 * nlog)) | (cc.z << (2 * nlog)) | (cc.y << nlog) | cc.x;
  ivec2 ch = child_entry(entry);
  bool go = ch.x >= 0;
  missing = ch.x == BT_CHILD_MISSING ? entry : -1;
  ivec3 child_org = org.xyz + (cc << shift);
  if (kLod && go) go = !(projected_pixels(child_org, 1 << shift) < P.march.z);
  cid = ivec4(id.x, ch.x, shift - nlog, 0);
  corg = ivec4(child_org, ch.y);
  return go;
}

// The brick where this ray's last walk ended, and its parent. Neighbour reuse keeps them across
// the corners of a sample and across consecutive samples (half a voxel apart, they mostly share
// a brick): every decision on the path to a brick depends on that brick alone, so a walk that
// starts at a brick holding the voxel ends where a walk from the root would. A corner that leaves
// the brick usually stays in the parent: one step instead of a walk from the root, which matters
// here because a SIMD group's loop runs as long as its longest walk.
ivec4 g_id = ivec4(-1, 0, 0, 0), g_org = ivec4(0);
ivec4 g_pid = ivec4(-1, 0, 0, 0), g_porg = ivec4(0);
int g_requested = -1;  // the child entry this invocation requested last
int g_missing = -1;    // the child entry the last walk found missing, or -1
bool g_walk_stand = false;  // the last walk ended in a cell that stands in for a child (missing or cut by LOD)

// Not in the pool: the parent's cell stands in, and the brick is asked for. Atomics are slow
// on lavapipe (one lane at a time) and every sample near a missing brick asks again: skip the
// entries this invocation just asked for, and the bits already set.
void request_entry(int missing) {
  if (kRequests && missing >= 0 && missing != g_requested) {
    g_requested = missing;
    uint bit = 1u << (missing & 31);
    if ((requests[missing >> 5] & bit) == 0u) atomicOr(requests[missing >> 5], bit);
  }
}

// Moves the cursor (g_id, g_org) to the brick where voxel v's walk ends, and leaves in g_missing
// the child entry of the brick the walk found missing (or -1), for the caller to ask for.
void walk_to(ivec3 v) {
  ivec4 cid, corg;
  if (!contains(g_id, g_org, v)) {
    if (contains(g_pid, g_porg, v)) {
      g_id = g_pid;
      g_org = g_porg;
    } else {
      root_cursor(v, g_id, g_org);
      g_pid = g_id;
      g_porg = g_org;
    }
  }
  int start = g_id.y;
  int missing = -1;
  bool stand = false;
  // At most depth steps, counted: written as `while (descend(...))` the walk gave wrong values
  // on lavapipe (Mesa 22.3) once it went past one level; this form matches the reference.
  for (int l = 0; l < P.forest.z; ++l) {
    if (g_org.w < 0) break;  // no Indexbrick: every cell is final
    bool go = descend(g_id, g_org, v, cid, corg, missing);
    if (!go) {
      stand = missing >= 0 || (kLod && cid.y >= 0);
      break;
    }
    g_pid = g_id;
    g_porg = g_org;
    g_id = cid;
    g_org = corg;
  }
  g_missing = missing;
  g_walk_stand = stand;
  // Only the brick a walk ends in is stamped: a brick is evictable only when none of its
  // children is resident, and then every walk through it ends in it. The host turns stamping on
  // only when it needs to evict.
  if (kMarkUsed && g_id.y != start) used[g_id.y] = uint(P.stream.x);
}

// Without block records: the child entries that the walks of the last sample's corners 1-7
// found missing, held until sample_done() knows whether the sample was taken.
bool g_holding = false, g_held = false;
ivec4 g_hold_a = ivec4(-1), g_hold_b = ivec4(-1);

float fetch(ivec3 v) {
  walk_to(v);
  if (!g_holding) request_entry(g_missing);
  int nlog = P.forest.y;
  ivec3 cc = (v - g_org.xyz) >> g_id.z;
  return pool_value((g_id.y << (3 * nlog)) | (cc.z << (2 * nlog)) | (cc.y << nlog) | cc.x);
}

// Block records (RENDERING.md "Block records"). Every final box of a walk - a brick without an
// Indexbrick, or one cell of a brick with one - is at least N voxels wide and aligned to N, so
// each N-aligned block of voxels lies in one final box. A sample's taps (its corners, and shaded
// also its gradient's: taps_lo ... taps_hi, at most four voxels) fall in at most two blocks per
// axis when N >= 4 (N 2: central differences reach three): one walk per block instead of one
// per tap, and none while the next samples' taps stay in the same blocks. In a block the value
// is base + lin * (x + N y + N^2 z): lin 1 in a brick of voxel-sized cells, 0 (one cell's value)
// otherwise. The host turns this on for N >= 4, or any N without central differences' taps
// (unshaded and not an isosurface, or forward or analytic gradients: at most three voxels per
// axis); off, the literal per-tap walk. One SPIR-V module each (gpu_layout.h, BT_VARIANT_BLOCKS).
#ifndef BT_VARIANT_BLOCKS
#error "BT_VARIANT_BLOCKS: the build compiles the bricktree shader with and without block records"
#endif
const bool kBlocks = BT_VARIANT_BLOCKS != 0;
// Block records from a table (the block table, 3, or the coarse table, 4) instead of walks.
#define BT_TABLE (BT_VARIANT_BLOCKS == 3 || BT_VARIANT_BLOCKS == 4)
// DVR walks a shaded sample's gradient blocks with its corners' (one copy of the walk in the
// march loop instead of two: lavapipe runs every copy for every lane) and asks for what a block's
// walk found missing only once a tap uses the block (sample_done), so that the requests are
// still exactly those of the taps' own walks.
const bool kDefer = BT_VARIANT_MODE == BT_MODE_DVR;
// Per block b: its base, final cell and missing child, each in eight variables read through a
// tree of selects on b's bits: a private array indexed per lane costs a load per lane on
// lavapipe, and every tap reads a base. g_NAME0..7, set_NAME(b, v), block_NAME(b).
// A step of the blocks by one on an axis (d = 1: the upper block becomes the lower; -1: the
// reverse): the block both keys share keeps its record.
#define BT_SHIFT_PAIR(T, NAME, L, H, D)                                                             \
  {                                                                                                 \
    T l = g_##NAME##L, h = g_##NAME##H;                                                             \
    g_##NAME##L = D == 1 ? h : l;                                                                   \
    g_##NAME##H = D == -1 ? l : h;                                                                  \
  }
#define BT_BLOCK_FIELD(T, NAME, INIT)                                                               \
  T g_##NAME##0 = INIT, g_##NAME##1 = INIT, g_##NAME##2 = INIT, g_##NAME##3 = INIT, g_##NAME##4 = INIT, \
    g_##NAME##5 = INIT, g_##NAME##6 = INIT, g_##NAME##7 = INIT;                                     \
  void set_##NAME(int b, T v) {                                                                     \
    if (b == 0) g_##NAME##0 = v;                                                                    \
    if (b == 1) g_##NAME##1 = v;                                                                    \
    if (b == 2) g_##NAME##2 = v;                                                                    \
    if (b == 3) g_##NAME##3 = v;                                                                    \
    if (b == 4) g_##NAME##4 = v;                                                                    \
    if (b == 5) g_##NAME##5 = v;                                                                    \
    if (b == 6) g_##NAME##6 = v;                                                                    \
    if (b == 7) g_##NAME##7 = v;                                                                    \
  }                                                                                                 \
  T block_##NAME(int b) {                                                                           \
    bool x = (b & 1) != 0, y = (b & 2) != 0;                                                        \
    T lo = y ? (x ? g_##NAME##3 : g_##NAME##2) : (x ? g_##NAME##1 : g_##NAME##0);                   \
    T hi = y ? (x ? g_##NAME##7 : g_##NAME##6) : (x ? g_##NAME##5 : g_##NAME##4);                   \
    return (b & 4) != 0 ? hi : lo;                                                                  \
  }
#define BT_BLOCK_SHIFT(T, NAME)                                                                     \
  void shift_##NAME(ivec3 d) {                                                                      \
    BT_SHIFT_PAIR(T, NAME, 0, 1, d.x) BT_SHIFT_PAIR(T, NAME, 2, 3, d.x)                             \
    BT_SHIFT_PAIR(T, NAME, 4, 5, d.x) BT_SHIFT_PAIR(T, NAME, 6, 7, d.x)                             \
    BT_SHIFT_PAIR(T, NAME, 0, 2, d.y) BT_SHIFT_PAIR(T, NAME, 1, 3, d.y)                             \
    BT_SHIFT_PAIR(T, NAME, 4, 6, d.y) BT_SHIFT_PAIR(T, NAME, 5, 7, d.y)                             \
    BT_SHIFT_PAIR(T, NAME, 0, 4, d.z) BT_SHIFT_PAIR(T, NAME, 1, 5, d.z)                             \
    BT_SHIFT_PAIR(T, NAME, 2, 6, d.z) BT_SHIFT_PAIR(T, NAME, 3, 7, d.z)                             \
  }
BT_BLOCK_FIELD(int, base, 0)
BT_BLOCK_FIELD(int, miss, -1)
BT_BLOCK_FIELD(ivec4, cell, ivec4(0))  // the final cell of the block's walk: (first voxel, log2 of its size)
#if BT_VARIANT_BLOCKS == 1
BT_BLOCK_SHIFT(int, base)
BT_BLOCK_SHIFT(int, miss)
BT_BLOCK_SHIFT(ivec4, cell)
#endif
// Where no resident brick has voxel-sized cells (BrickPool::has_voxel_cells: the roots-only
// first frame, and the frames until the finest level arrives), every block is one cell's value:
// read once by the block's walk, not by each of the taps (32 for a shaded sample). Its own
// module (BT_VARIANT_BLOCKS 2), so that the others do not carry its code.
#if BT_VARIANT_BLOCKS == 2
BT_BLOCK_FIELD(float, value, 0.0)
#endif
int g_blk_lin = 0;  // bit b: block b's cells are voxels (lin 1); a mask, not an array: one
                    // fewer per-lane index into a private array per tap
int g_stand_mask = 0;  // bit b: block b's cell stands in for a child (the level step's test)
int g_miss_mask = 0;          // bit b: block b's walk found a brick missing, not yet asked for
int g_cneed = 0, g_gneed = 0;  // the blocks the last sample's corners / gradient taps touch
int g_c0 = 0;                  // ... and the one its first corner lies in (a bit)
ivec3 g_split = ivec3(0);  // per axis, the first voxel of the upper block
ivec3 g_key_lo = ivec3(-1), g_key_hi = ivec3(-1);  // the blocks the records hold
int g_walked = 0;  // bit b: block b's record is set up

void forget_cursors() {  // neighbour reuse off, and the probe between its fetches
  g_id.x = -1;
  g_pid.x = -1;
  g_key_lo = ivec3(-1);
  g_walked = 0;
}

#if BT_VARIANT_BLOCKS == 1
// The bits of a block mask after a step of the blocks (shift_NAME): a block that leaves has none.
int shift_mask(int m, ivec3 d) {
  m = d.x == 1 ? (m >> 1) & 0x55 : d.x == -1 ? (m << 1) & 0xAA : m;
  m = d.y == 1 ? (m >> 2) & 0x33 : d.y == -1 ? (m << 2) & 0xCC : m;
  return d.z == 1 ? (m >> 4) & 0x0F : d.z == -1 ? (m << 4) & 0xF0 : m;
}
#endif

void block_record(int b, ivec3 r) {
  walk_to(r);
  if (kDefer) {
    set_miss(b, g_missing);
    if (g_missing >= 0 && g_missing != g_requested) g_miss_mask |= 1 << b;  // else asked for already
  } else {
    request_entry(g_missing);
  }
  int nlog = P.forest.y, base;
  if (g_org.w < 0 && g_id.z == 0) {
    base = (g_id.y << (3 * nlog)) - (g_org.x + (g_org.y << nlog) + (g_org.z << (2 * nlog)));
    g_blk_lin |= 1 << b;
    set_cell(b, ivec4(r, 0));
  } else {
    ivec3 cc = (r - g_org.xyz) >> g_id.z;
    base = (g_id.y << (3 * nlog)) | (cc.z << (2 * nlog)) | (cc.y << nlog) | cc.x;
    g_blk_lin &= ~(1 << b);
    set_cell(b, ivec4(g_org.xyz + (cc << g_id.z), g_id.z));
  }
  set_base(b, base);
  g_stand_mask = g_walk_stand ? g_stand_mask | (1 << b) : g_stand_mask & ~(1 << b);
#if BT_VARIANT_BLOCKS == 2
  set_value(b, pool_value(base));  // one cell: the block's value
#endif
}

// Sides of the split (bit 0 lower, bit 1 upper) that coordinates a and b reach on one axis.
int sides(int a, int b, int split) { return (a >= split ? 2 : 1) | (b >= split ? 2 : 1); }
// Per axis, the blocks (bit b, b = x + 2y + 4z) on the sides s of that axis.
ivec3 block_bits(ivec3 s) {
  return ivec3(((s.x & 1) != 0 ? 0x55 : 0) | ((s.x & 2) != 0 ? 0xAA : 0), ((s.y & 1) != 0 ? 0x33 : 0) | ((s.y & 2) != 0 ? 0xCC : 0),
               ((s.z & 1) != 0 ? 0x0F : 0) | ((s.z & 2) != 0 ? 0xF0 : 0));
}

// The records for a sample's corners (i0/i1 on every axis) and, with `gradient`, its gradient
// taps (lo/hi on one axis, i0/i1 on the others), at most four voxels per axis; [lo, hi] is the
// whole neighbourhood either way, so that the records for the corners serve the gradient too.
// Only blocks that hold a tap are walked, and the gradient's only when the gradient is taken: a
// walk asks for what it finds missing, and must not ask for what the taps' own walks would not.
void blocks_for(ivec3 i0, ivec3 i1, ivec3 lo, ivec3 hi, bool gradient) {
  int nlog = P.stream.w;  // the block width, log2: N's, or the finest resident cells' (variant 2)
  ivec3 blo = lo >> nlog, bhi = hi >> nlog;
  if ((P.image.w & BT_FLAG_REUSE) == 0 || blo != g_key_lo || bhi != g_key_hi) {
    // A record holds its block's walk whatever the key: a block both keys hold keeps it (a step
    // by one block on an axis keeps half the records; every walk runs for all eight lanes).
    // Not for a pool without voxel cells (BT_VARIANT_BLOCKS 2), whose walks are short: there the
    // shift cost more than the walks it saved (roots-only first frame 1-6% slower, alternated).
#if BT_VARIANT_BLOCKS == 1
    ivec3 d = blo - g_key_lo;
    if ((P.image.w & BT_FLAG_REUSE) == 0 || any(greaterThan(abs(d), ivec3(1)))) {
      g_walked = 0;
      g_miss_mask = 0;
    } else {
      shift_base(d);
      shift_miss(d);
      shift_cell(d);
      g_walked = shift_mask(g_walked, d);
      g_blk_lin = shift_mask(g_blk_lin, d);
      g_stand_mask = shift_mask(g_stand_mask, d);
      g_miss_mask = shift_mask(g_miss_mask, d);
    }
#else
    g_walked = 0;
    g_miss_mask = 0;
#endif
    g_key_lo = blo;
    g_key_hi = bhi;
    g_split = (blo + 1) << nlog;  // one block on an axis: no tap reaches the next
  }
  ivec3 c = ivec3(sides(i0.x, i1.x, g_split.x), sides(i0.y, i1.y, g_split.y), sides(i0.z, i1.z, g_split.z));
  ivec3 g = gradient ? ivec3(sides(lo.x, hi.x, g_split.x), sides(lo.y, hi.y, g_split.y), sides(lo.z, hi.z, g_split.z)) : ivec3(0);
  // Blocks are products of sides: the corners need C.x & C.y & C.z; a gradient tap leaves the
  // corners' sides on one axis only.
  ivec3 C = block_bits(c), G = block_bits(g);
  int cneed = C.x & C.y & C.z;
  int gneed = (G.x & C.y & C.z) | (C.x & G.y & C.z) | (C.x & C.y & G.z);
  g_cneed = cneed;
  g_gneed = gneed;
  int todo = (cneed | gneed) & ~g_walked;
  g_walked |= todo;
  // One walk per block still to do, in a loop rather than unrolled: a single copy of the walk
  // (lavapipe runs every copy for every lane), and no lane enters it while its taps stay in the
  // blocks it has. At most 8 iterations (host: the per-pass loop budget counts them).
  while (todo != 0) {
    int b = findLSB(todo);
    todo &= todo - 1;
    bvec3 up = bvec3((b & 1) != 0, (b & 2) != 0, (b & 4) != 0);
    block_record(b, ivec3(up.x ? g_split.x : lo.x, up.y ? g_split.y : lo.y, up.z ? g_split.z : lo.z));
  }
}

// After a DVR sample (march.glsl): the requests of the blocks its taps used, the gradient's
// when it was taken. One site for the atomics of the march loop.
#if BT_TABLE
void table_requests(int need);
#endif
// A sample the level or adaptive step does not take (one the march lands on after a skip or a
// crop: the jumps step over the others) asks only for its first corner's brick, which its walk
// needed to find that out (SEMANTICS.md "Progress and equality"): so whichever skip boxes a path
// has, the requests are the same.
void sample_done(bool gradient, bool taken) {
  int need = taken ? g_cneed | (gradient ? g_gneed : 0) : g_c0;
#if BT_TABLE
  if (kDefer && kRequests) table_requests(need);
  return;
#endif
#if !BT_VARIANT_BLOCKS
  if (g_held) {  // sample_at() held the requests of corners 1-7
    g_held = false;
    if (taken) {
      for (int i = 0; i < 4; ++i) request_entry(g_hold_a[i]);  // constant bounds: unrolled
      for (int i = 0; i < 3; ++i) request_entry(g_hold_b[i]);
    }
  }
#endif
  if (!kBlocks || !kDefer || !kRequests) return;
  int req = need & g_miss_mask;
  g_miss_mask &= ~req;
  // One iteration per distinct missing child, not per block: the blocks of one coarse cell all
  // find the same child missing (a roots-only frame is made of such cells), and a SIMD group
  // runs the loop for its lane with the most.
  while (req != 0) {  // at most 8 iterations (host: counted with the walks)
    int e = block_miss(findLSB(req));
    request_entry(e);
    int same = (g_miss0 == e ? 1 : 0) | (g_miss1 == e ? 2 : 0) | (g_miss2 == e ? 4 : 0) | (g_miss3 == e ? 8 : 0) |
               (g_miss4 == e ? 16 : 0) | (g_miss5 == e ? 32 : 0) | (g_miss6 == e ? 64 : 0) | (g_miss7 == e ? 128 : 0);
    req &= ~same;
    g_miss_mask &= ~same;
  }
}

#if BT_TABLE
// The block table (RENDERING.md "Block table"): in a complete pool without LOD every walk's end
// is known before the frame, so the host writes, per N-aligned block of the volume, what
// block_record() would find there, and a sample reads its eight blocks' records instead of
// walking: straight-line code, which lavapipe runs once per SIMD group, where the walks were
// loops and their bookkeeping ran for every lane whether taken or not.
layout(binding = BT_BINDING_BLOCKS) uniform isamplerBuffer block_table;
// Four records to a texel (BrickPool::block_quads): the block's, +x's, +y's and +x+y's, so that
// the eight are two fetches. Each fetch is a call into lavapipe's sampling code, around which
// the march's live vectors are spilled and reloaded.
layout(constant_id = BT_SPEC_TABLE_QUADS) const bool kTableQuads = false;
int g_tab_at0 = 0;               // table_blocks(): block 0's table index, and the steps to the
ivec3 g_tab_step = ivec3(0);     // upper blocks per axis
int g_req_at0 = -1, g_req_done = 0;  // the blocks (of block 0 at g_req_at0) asked for already

// Where a pool can miss bricks, what the walks into blocks `need` (bits as block_bits) would ask
// for: per block, the child entry its walks find missing, or -1 (BrickPool::update_block_table).
// A block's entry depends on the block alone, so one already asked for under the same blocks is
// not fetched again.
void table_requests(int need) {
  if (!kRequests) return;
  if (g_tab_at0 != g_req_at0) {
    g_req_at0 = g_tab_at0;
    g_req_done = 0;
  }
  need &= ~g_req_done;
  g_req_done |= need;
  need &= ~g_blk_lin;  // a brick of voxel cells has no children: its walks miss nothing
#if BT_VARIANT_BLOCKS == 3
  int nlog = P.forest.y;
  ivec3 grid = (P.dims.xyz + (1 << nlog) - 1) >> nlog;
  int blocks = grid.x * grid.y * grid.z;
  int misses = kTableQuads ? blocks + ((blocks + 15) >> 4) : blocks + ((blocks + 3) >> 2);  // after the records and cell sizes
#endif
  while (need != 0) {  // at most 8 iterations (host: counted with the table's)
    int b = findLSB(need);
    need &= need - 1;
#if BT_VARIANT_BLOCKS == 3
    int at = g_tab_at0 + ((b & 1) != 0 ? g_tab_step.x : 0) + ((b & 2) != 0 ? g_tab_step.y : 0) + ((b & 4) != 0 ? g_tab_step.z : 0);
    int e = kTableQuads ? texelFetch(block_table, misses + (at >> 2))[at & 3] : texelFetch(block_table, misses + at).x;
#else
    int e = block_miss(b);  // table_blocks() found it
#endif
    request_entry(e);
  }
}

// The blocks that corners i0/i1 touch, and with `gradient` the gradient's taps lo..hi beyond
// them (as blocks_for), around the split table_blocks() set.
void table_needs(ivec3 i0, ivec3 i1, ivec3 lo, ivec3 hi, bool gradient) {
  ivec3 C = block_bits(ivec3(sides(i0.x, i1.x, g_split.x), sides(i0.y, i1.y, g_split.y), sides(i0.z, i1.z, g_split.z)));
  ivec3 G = gradient ? block_bits(ivec3(sides(lo.x, hi.x, g_split.x), sides(lo.y, hi.y, g_split.y), sides(lo.z, hi.z, g_split.z))) : ivec3(0);
  g_cneed = C.x & C.y & C.z;
  g_gneed = (G.x & C.y & C.z) | (C.x & G.y & C.z) | (C.x & C.y & G.z);
}

// The records of the blocks of the taps from voxel lo on (four voxels per axis at most, two
// blocks of N >= 4; or of two voxels, N 2 unshaded): the block of lo and the next one per axis.
#if BT_VARIANT_BLOCKS == 4
// The coarse table (BrickPool::update_coarse_table): per N^2-aligned block, the one cell every
// walk into it ends in, or the brick one level above the voxel bricks that they all reach, whose
// child entry for the N-block's cell says the rest - a brick of voxel cells (its slot), or that
// cell itself (collapsed, or its child missing: asked for as the walk would). With a LOD cut, a
// brick whose children the cut stops has a mask of those cells after the records (w: 1 + its
// first texel there), and a cell that stands in for a child the cut stops has missing entry -2.
void table_blocks(ivec3 lo) {
  int nlog = P.forest.y, n = 1 << nlog;
  ivec3 grid = (P.dims.xyz + n - 1) >> nlog;
  ivec3 cgrid = (grid + n - 1) >> nlog;
  ivec3 b0 = lo >> nlog;
  ivec3 b1 = min(b0 + 1, grid - 1);  // beyond the volume: no tap reads it
  g_split = (b0 + 1) << nlog;
  g_blk_lin = 0;
  g_tab_at0 = b0.x + grid.x * (b0.y + grid.y * b0.z);  // table_requests' key
  for (int b = 0; b < 8; ++b) {  // constant bound: unrolled
    ivec3 bb = ivec3((b & 1) != 0 ? b1.x : b0.x, (b & 2) != 0 ? b1.y : b0.y, (b & 4) != 0 ? b1.z : b0.z);
    ivec3 cb = bb >> nlog, c = bb & (n - 1);
    ivec4 t = texelFetch(block_table, cb.x + cgrid.x * (cb.y + cgrid.y * cb.z));
    int cell = c.x | (c.y << nlog) | (c.z << (2 * nlog));
    int base = (t.x << (3 * nlog)) | cell, size_log = nlog, miss = -1;
    bool lin = false;
    if (t.x < 0) {  // one cell for the whole N^2 block
      base = -1 - t.x;
      size_log = t.y;
      miss = t.z;
    } else if (t.y >= 0) {
      ivec2 ch = child_entry((t.y << (3 * nlog)) | cell);
      if (ch.x >= 0 && t.w > 0) {  // stopped by the cut: the brick's own cell stands in
        ivec4 m = texelFetch(block_table, cgrid.x * cgrid.y * cgrid.z + t.w - 1 + (cell >> 7));
        if (((m[(cell >> 5) & 3] >> (cell & 31)) & 1) != 0) {
          ch.x = BT_CHILD_COLLAPSED;
          miss = -2;
        }
      }
      if (ch.x >= 0) {  // a brick of voxel cells: its first value, less the block origin's offset
        base = (ch.x << (3 * nlog)) - ((bb.x << nlog) + (bb.y << (2 * nlog)) + (bb.z << (3 * nlog)));
        lin = true;
        size_log = 0;
      } else if (ch.x == BT_CHILD_MISSING) {
        miss = (t.y << (3 * nlog)) | cell;
      }
    }
    set_base(b, base);
    g_blk_lin |= lin ? 1 << b : 0;
    set_miss(b, miss);
    set_cell(b, ivec4(0, 0, 0, size_log));
  }
}
#else
void table_blocks(ivec3 lo) {
  int nlog = P.forest.y;
  ivec3 grid = (P.dims.xyz + (1 << nlog) - 1) >> nlog;
  ivec3 b0 = lo >> nlog;
  ivec3 b1 = min(b0 + 1, grid - 1);  // beyond the volume: no tap reads it
  g_split = (b0 + 1) << nlog;
  g_blk_lin = 0;
  // The upper blocks' table indices and origins as steps from the lower one's (no multiplies
  // per block: an integer multiply is two micro-ops and ten cycles on x86).
  ivec3 d = b1 - b0;
  int at0 = b0.x + grid.x * (b0.y + grid.y * b0.z);
  ivec3 at_step = ivec3(d.x, d.y * grid.x, d.z * grid.x * grid.y);
  int org0 = (b0.x << nlog) + (b0.y << (2 * nlog)) + (b0.z << (3 * nlog));
  ivec3 org_step = ivec3(d.x << nlog, d.y << (2 * nlog), d.z << (3 * nlog));
  g_tab_at0 = at0;
  g_tab_step = at_step;
  ivec4 q0 = ivec4(0), q1 = ivec4(0);
  if (kTableQuads) {
    q0 = texelFetch(block_table, at0);
    q1 = texelFetch(block_table, at0 + at_step.z);
  }
  for (int b = 0; b < 8; ++b) {  // constant bound: unrolled
    int at = at0 + ((b & 1) != 0 ? at_step.x : 0) + ((b & 2) != 0 ? at_step.y : 0) + ((b & 4) != 0 ? at_step.z : 0);
    int e = kTableQuads ? ((b & 4) != 0 ? q1 : q0)[b & 3] : texelFetch(block_table, at).x;
    // A brick of voxel cells: the slot's first value, less the block origin's linear offset
    // (as block_record); a coarser cell: its value.
    int lin_org = org0 + ((b & 1) != 0 ? org_step.x : 0) + ((b & 2) != 0 ? org_step.y : 0) + ((b & 4) != 0 ? org_step.z : 0);
    set_base(b, e >= 0 ? (e << (3 * nlog)) - lin_org : -1 - e);
    g_blk_lin |= e >= 0 ? 1 << b : 0;
  }
}
#endif
#endif

#if BT_VARIANT_BLOCKS == 3
// The final cell of voxel v's block, a byte per block after the records
// (BrickPool::update_block_table): the log2 of its size (0: voxel cells), and in bit 7 whether
// it stands in for a child. What a run and the level step need of the walk, and only they.
int table_cell_byte(ivec3 v) {
  int nlog = P.forest.y;
  ivec3 grid = (P.dims.xyz + (1 << nlog) - 1) >> nlog;
  ivec3 bc = v >> nlog;
  int at = bc.x + grid.x * (bc.y + grid.y * bc.z), blocks = grid.x * grid.y * grid.z;
  int word = kTableQuads ? texelFetch(block_table, blocks + (at >> 4))[(at >> 2) & 3] : texelFetch(block_table, blocks + (at >> 2)).x;
  return (word >> (8 * (at & 3))) & 0xff;
}
#endif

float block_voxel(ivec3 v) {
#if BT_VARIANT_BLOCKS == 2
  // The select tree on the sides themselves, not on a block number built from them and taken
  // apart again: taps that share a side on an axis then share its selects (32 taps a shaded
  // sample, four coordinates per axis).
  bool x = v.x >= g_split.x, y = v.y >= g_split.y;
  float lo = y ? (x ? g_value3 : g_value2) : (x ? g_value1 : g_value0);
  float hi = y ? (x ? g_value7 : g_value6) : (x ? g_value5 : g_value4);
  return v.z >= g_split.z ? hi : lo;
#else
  int b = (v.x >= g_split.x ? 1 : 0) | (v.y >= g_split.y ? 2 : 0) | (v.z >= g_split.z ? 4 : 0);
  int nlog = P.forest.y;
  // lin as a mask, not a factor: an integer multiply per tap is two micro-ops and ten cycles on x86.
  return pool_value(block_base(b) + ((v.x + (v.y << nlog) + (v.z << (2 * nlog))) & -((g_blk_lin >> b) & 1)));
#endif
}

// Before gradient_at(p)'s taps (march.glsl): their blocks, after sample_at(p) set up the corners'
// (DVR: sample_at walked them already).
void gradient_taps(vec3 p) {
  if (!kTaps) return;
#if BT_TABLE
  // An isosurface's gradient with shading off: sample_at() read the corners' blocks only.
  ivec3 lo = taps_lo(p);
  if (!kShading) table_blocks(lo);
  if (kRequests && !kDefer) {  // the taps' blocks, as gradient_taps' walks would ask
    ivec3 i0, i1;
    corners(p, i0, i1);
    table_needs(i0, i1, lo, taps_hi(p), true);
    table_requests(g_cneed | g_gneed);
  }
  return;
#endif
  if (!kBlocks || (kDefer && kShading)) return;
  ivec3 i0, i1;
  corners(p, i0, i1);
  blocks_for(i0, i1, taps_lo(p), taps_hi(p), true);
}

float voxel_at(ivec3 v) {
#if BT_VARIANT_BLOCKS
  return block_voxel(v);  // sample_at() set the records up for this sample's taps
#else
  if ((P.image.w & BT_FLAG_REUSE) == 0) forget_cursors();
  return fetch(v);
#endif
}

layout(constant_id = BT_SPEC_RUNS) const bool kRuns = true;
// The final cell that corner 0 of the last sample came from: every voxel in it fetches the same
// value (the walk to any of them takes the same path and stops at the same decision).
ivec3 g_cell_lo = ivec3(0);
int g_cell_log = 0;
bool g_stand = false;  // that cell stands in for a child brick

// Whether any sample may take a longer step: a cell stands in for a child under the level step,
// or the adaptive step is on. Off, the level step's code goes from the module (lavapipe runs an
// `if`'s body for every lane whether taken or not): a frame of a complete pool has no stand-in,
// and its march took 30% longer with that code in it (turbulence 256^3 unshaded, session 29).
layout(constant_id = BT_SPEC_LEVEL_STEP) const bool kLevelStep = true;

// The level step (RENDERING.md "Level step", as ForestSampler::level_cells): log2 of the voxels
// per axis of the last sample's first-corner cell where it stands in for a child, else 0.
int level_log() { return kLevelStep && (P.image.w & BT_FLAG_LEVEL_STEP) != 0 && g_stand ? g_cell_log : 0; }

// The adaptive step (SEMANTICS.md): per value slot, the class of its brick under this frame's TF,
// tolerance and step (BrickPool::update_steps), a byte each; g_slot0 is the slot that the last
// sample's first corner came from.
layout(binding = BT_BINDING_STEPS) uniform usamplerBuffer step_classes;
int g_slot0 = 0;
ivec3 g_step_lo = ivec3(0);
int g_step_box = 0;
// The last DVR sample's spacing, log2: the larger of the level step's and the adaptive step's.
// In g_step_lo/g_step_box (log2 of its edge) the aligned box of first corners that share it, for
// level_next(): its cell, or for a brick of voxel cells, the brick's N-block (every voxel of a
// cell, or of such a brick, ends its walk in the same brick).
int step_log() {
  if (!kLevelStep) return 0;
  int l = level_log();
  g_step_lo = g_cell_lo;
  g_step_box = g_cell_log;
  if ((P.image.w & BT_FLAG_ADAPTIVE) != 0) {
    int a = int((texelFetch(step_classes, g_slot0 >> 2).x >> (8 * (g_slot0 & 3))) & 0xffu);
    if (a > l) {
      l = a;
      if (g_cell_log == 0) {
        int nlog = P.forest.y;
        g_step_lo = (g_cell_lo >> nlog) << nlog;
        g_step_box = nlog;
      }
    }
  }
  return l;
}

#if BT_VARIANT_BLOCKS
// The value slot of corner i0's value, from its block's record: the brick the adaptive step asks.
int corner_slot(ivec3 i0) {
  int b = (i0.x >= g_split.x ? 1 : 0) | (i0.y >= g_split.y ? 2 : 0) | (i0.z >= g_split.z ? 4 : 0);
  int nlog = P.forest.y;
  return (block_base(b) + ((i0.x + (i0.y << nlog) + (i0.z << (2 * nlog))) & -((g_blk_lin >> b) & 1))) >> (3 * nlog);
}
#endif

float sample_at(vec3 p, out float v[8]) {
  ivec3 i0, i1;
  corners(p, i0, i1);
#if BT_TABLE
  ivec3 lo = taps_lo(p);
  table_blocks(kShading && kTaps ? lo : i0);
  if (kRequests) {  // DVR asks in sample_done(), once it knows whether it took the gradient
    table_needs(i0, i1, lo, taps_hi(p), kShading && kTaps && kDefer);
    g_c0 = 1 << ((i0.x >= g_split.x ? 1 : 0) | (i0.y >= g_split.y ? 2 : 0) | (i0.z >= g_split.z ? 4 : 0));
    if (!kDefer) table_requests(g_cneed);
  }
  g_cell_log = 0;
  g_stand = false;
  if (kRuns || (kLevelStep && (P.image.w & (BT_FLAG_LEVEL_STEP | BT_FLAG_ADAPTIVE)) != 0)) {
#if BT_VARIANT_BLOCKS == 3
    int cb = table_cell_byte(i0);
    g_cell_log = cb & 0x7f;
    g_stand = (cb & 0x80) != 0;
#else
    // A cell stands in where its walks find the child missing (entry >= 0) or the cut stops them (-2).
    int b0 = (i0.x >= g_split.x ? 1 : 0) | (i0.y >= g_split.y ? 2 : 0) | (i0.z >= g_split.z ? 4 : 0);
    g_cell_log = block_cell(b0).w;
    g_stand = block_miss(b0) != -1;
#endif
  }
  g_cell_lo = (i0 >> g_cell_log) << g_cell_log;  // cells are aligned to their size in the volume
  if (kLevelStep && (P.image.w & BT_FLAG_ADAPTIVE) != 0) g_slot0 = corner_slot(i0);
  for (int i = 0; i < 8; ++i)  // constant bound: unrolled
    v[i] = block_voxel(ivec3((i & 1) != 0 ? i1.x : i0.x, (i & 2) != 0 ? i1.y : i0.y, (i & 4) != 0 ? i1.z : i0.z));
  return trilinear(v, p - floor(p));
#elif BT_VARIANT_BLOCKS
  if (kShading && kTaps) blocks_for(i0, i1, taps_lo(p), taps_hi(p), kDefer);
  else blocks_for(i0, i1, i0, i1, false);
  int b = (i0.x >= g_split.x ? 1 : 0) | (i0.y >= g_split.y ? 2 : 0) | (i0.z >= g_split.z ? 4 : 0);
  g_c0 = 1 << b;
  ivec4 cell = block_cell(b);
  g_cell_lo = cell.xyz;
  g_cell_log = cell.w;
  g_stand = ((g_stand_mask >> b) & 1) != 0;
  if (kLevelStep && (P.image.w & BT_FLAG_ADAPTIVE) != 0) g_slot0 = corner_slot(i0);
  for (int i = 0; i < 8; ++i)  // constant bound: unrolled
    v[i] = block_voxel(ivec3((i & 1) != 0 ? i1.x : i0.x, (i & 2) != 0 ? i1.y : i0.y, (i & 4) != 0 ? i1.z : i0.z));
  return trilinear(v, p - floor(p));
#else
  v[0] = voxel_at(i0);
  g_slot0 = g_id.y;
  g_stand = g_walk_stand;
  g_cell_log = g_id.z;
  g_cell_lo = g_org.xyz + (((i0 - g_org.xyz) >> g_id.z) << g_id.z);
  // Whether the level or adaptive step takes the sample is known after it (sample_done): until
  // then the other corners' requests are held.
  g_holding = kDefer && kRequests && kLevelStep && (P.image.w & (BT_FLAG_LEVEL_STEP | BT_FLAG_ADAPTIVE)) != 0;
  g_held = g_holding;
  // A constant bound: unrolled, so that it adds nothing to lavapipe's loop-iteration budget.
  for (int i = 1; i < 8; ++i) {
    v[i] = voxel_at(ivec3((i & 1) != 0 ? i1.x : i0.x, (i & 2) != 0 ? i1.y : i0.y, (i & 4) != 0 ? i1.z : i0.z));
    if (i < 5) g_hold_a[i - 1] = g_missing;
    else g_hold_b[i - 5] = g_missing;
  }
  g_holding = false;
  return trilinear(v, p - floor(p));
#endif
}

// False for voxel-sized cells: no second sample can have all its corners in one voxel.
bool sample_cell(out ivec3 lo, out ivec3 hi) {
  lo = g_cell_lo;
  hi = g_cell_lo + (1 << g_cell_log);
  return kRuns && g_cell_log > 0;
}

// A leaf brick (no index brick) or a sealed one that held both corners of the last sample that
// could not be skipped: every brick on the path to it was opaque, and nothing at or below it can
// be skipped, so any sample whose corners it holds cannot be skipped either, and needs no walk to
// find that out.
ivec3 g_opaque_lo = ivec3(0), g_opaque_hi = ivec3(0);

// The skip blocks (BrickPool::update_skip_blocks): per block, four to a word, 1 + the level of
// the coarsest skippable brick on its walks' path, or 0. The walk below finds that brick for
// floor(p)'s block and skips its box if the box holds every corner of p; with kSkipTable one
// fetch does (lavapipe runs the walk's loop, and its body, for every lane at least once). Valid
// for any pool without LOD (a skip walk asks for nothing and stops where a child is missing, as
// the table's does); not for MIP, whose test changes with the ray's maximum.
layout(binding = BT_BINDING_SKIP_BLOCKS) uniform usamplerBuffer skip_blocks;
layout(constant_id = BT_SPEC_SKIP_TABLE) const bool kSkipTable = false;

// The coarsest brick on floor(p)'s path that is transparent and holds all corners of p. Its
// walk asks for nothing: where it meets a missing brick it cannot skip, and the sample's own
// walk then asks for the same brick.
bool skip_box(vec3 p, out ivec3 lo, out ivec3 hi) {
  ivec3 i0, i1;
  corners(p, i0, i1);
  lo = ivec3(0);
  hi = ivec3(0);
  if (kSkipTable && kMode != BT_MODE_MIP) {
    int nlog = P.forest.y, slog = P.blocks.x;  // skip blocks 2^slog voxels wide (BrickPool::skip_shift)
    ivec3 grid = (P.dims.xyz + (1 << slog) - 1) >> slog;
    ivec3 bc = i0 >> slog;
    int at = bc.x + grid.x * (bc.y + grid.y * bc.z);
    int byte = int((texelFetch(skip_blocks, at >> 2).x >> (8 * (at & 3))) & 0xffu);
    int level = (byte & (BT_SKIP_APRON - 1)) - 1;
    int span_log = P.tree_grid.w + nlog - nlog * max(level, 0);  // the brick's voxels per axis, log2
    // A brick's range covers its apron, the voxels one beyond each face (SEMANTICS.md). Where
    // the values fetched there are the voxels' own and ask for nothing (BT_FLAG_APRON_SKIP:
    // lossless and complete, every box; BT_SKIP_APRON: this box, host/skip_aprons.cpp), so do
    // the corners on its far faces, as in the dense shader's macrocells.
    int ext = (P.image.w & BT_FLAG_APRON_SKIP) != 0 || byte >= BT_SKIP_APRON ? 1 : 0;
    lo = (i0 >> span_log) << span_log;
    hi = min(lo + (1 << span_log) + ext, P.dims.xyz);
    return level >= 0 && all(lessThan(i1, lo + (1 << span_log) + ext));
  }
  // (MIP's test changes as the ray's maximum grows: there the cache only skips less, which is exact.)
  if (all(greaterThanEqual(i0, g_opaque_lo)) && all(lessThan(i1, g_opaque_hi))) return false;
  ivec4 id, org, cid, corg;
  root_cursor(i0, id, org);
  for (int l = 0; l < P.forest.z; ++l) {  // counted, as in fetch()
    if (!contains(id, org, i1)) return false;  // bricks below miss that corner too
    uint bits = skip_bits(id.y);
    if ((bits & 1u) != 0u) {
      lo = org.xyz;
      hi = min(org.xyz + (1 << id.z) * P.forest.x, P.dims.xyz);
      return true;
    }
    // A leaf, or sealed: nothing at or below it can be skipped, for this sample nor for any
    // whose corners it holds.
    if (org.w < 0 || (bits & 2u) != 0u) {
      g_opaque_lo = org.xyz;
      g_opaque_hi = org.xyz + (1 << id.z) * P.forest.x;
      return false;
    }
    int missing;
    if (!descend(id, org, i0, cid, corg, missing)) return false;
    id = cid;
    org = corg;
  }
  return false;
}

// Sort-last rendering (tools/bt_render.cpp under mpirun): this process composites only the
// samples whose voxel floor(p) lies in a tree it owns (tree record z), into a partial image that
// is blended with the other processes' in the order of their boxes along each ray. Ownership
// goes by tree, so every jump (a skip, a run) stays inside one owner's samples.
layout(constant_id = BT_SPEC_OWNED) const bool kOwned = false;
bool owned_at(vec3 p, out ivec3 lo, out ivec3 hi) {
  ivec3 v = clamp(ivec3(floor(p)), ivec3(0), P.dims.xyz - 1);
  int tree_shift = P.tree_grid.w + P.forest.y;
  ivec3 t = v >> tree_shift;
  lo = t << tree_shift;
  hi = min(lo + (1 << tree_shift), P.dims.xyz);
  return texelFetch(trees, t.x + P.tree_grid.x * (t.y + P.tree_grid.y * t.z)).z != 0u;
}
bool in_tree_box(vec3 p, ivec3 lo, ivec3 hi) {
  ivec3 v = clamp(ivec3(floor(p)), ivec3(0), P.dims.xyz - 1);
  return all(greaterThanEqual(v, lo)) && all(lessThan(v, hi));
}

layout(constant_id = BT_SPEC_PROBE) const bool kProbe = false;
// The probe (tests) is a module of its own: its extra fetch and samples, inlined into every
// module, cost 55 ms of each pipeline's creation (a third of it).
#ifndef BT_VARIANT_PROBE
#error "BT_VARIANT_PROBE: the build compiles the bricktree shader with and without the probe"
#endif
#if BT_VARIANT_PROBE
#define BT_PROBE
#endif
#define BT_PASSES
#define BT_OWNED
#define BT_RUNS
#define BT_LEVEL_STEP
#include "march.glsl"
