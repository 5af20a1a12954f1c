// SPDX-License-Identifier: Apache-2.0
// The structs the compute shaders read, defined once for C++ (host/) and GLSL (shaders/).
// std430 layout; every member is a 16-byte vector so that both sides agree without padding
// rules, and the C++ side checks sizes and offsets with static_asserts.
// GLSL reads this file too, and its tables keep their columns: not formatted.
// clang-format off
#ifndef BT_GPU_LAYOUT_H
#define BT_GPU_LAYOUT_H

#ifdef __cplusplus
#include <cstddef>
#include <cstdint>
#include <glm/glm.hpp>
namespace bt::gpu {
using vec4 = glm::vec4;
using ivec4 = glm::ivec4;
using uvec4 = glm::uvec4;
#endif

// Local workgroup size of the render shaders (8 x 8 pixels: a tile that keeps neighbouring rays,
// and so their bricks, together on one lavapipe thread).
#define BT_LOCAL_SIZE 8

// Descriptor bindings, shared by both sides.
#define BT_BINDING_FRAME 0
#define BT_BINDING_TF 1
#define BT_BINDING_IMAGE 2     // the render target: an RGBA32F storage image (host/vk_image.h)
#define BT_BINDING_TREES 3
#define BT_BINDING_VALUES 4    // an array of BT_POOL_SEGMENTS buffers: the brick pool
#define BT_POOL_SEGMENTS 8     // at most 8 texel-buffer views of 16-byte texels (2 GiB each on lavapipe)
#define BT_CHILD_SEGMENTS 8      // the child table in at most 8 bindings
#define BT_BINDING_CHILDREN 5    // array of BT_CHILD_SEGMENTS: per index slot cell ivec2(child value slot, BT_CHILD_MISSING or
                                 // BT_CHILD_COLLAPSED; the child's index slot or -1)
#define BT_BINDING_CULL 6        // one bit per value slot: its apron range is transparent under the TF
#define BT_BINDING_USED 7        // per value slot: the last stamping frame whose walks ended in it
#define BT_BINDING_REQUESTS 8    // one bit per index slot cell, set by the shader for missing children
#define BT_CHILD_COLLAPSED -1
#define BT_CHILD_MISSING -2
#define BT_BINDING_RAYS 9        // per pixel: the next step of a ray marched in passes, -1 when finished
#define BT_BINDING_BLOCKS 10     // per N-aligned block of the volume, where every walk into it ends (BrickPool::update_block_table):
                                 // >= 0 the value slot of a brick of voxel cells, else -1 - the value index of one cell
#define BT_BINDING_SKIP_BLOCKS 11  // per block of 2^blocks.x voxels, a byte (four to a word): 1 + the level of the coarsest brick on the block's
                                   // path that DVR or an isosurface may skip, 0 none (BrickPool::update_skip_blocks);
                                   // with BT_SKIP_APRON its box also takes the corners one voxel past its far faces
#define BT_SKIP_APRON 128
#define BT_BINDING_STEPS 12      // per value slot, a byte (four to a word): its adaptive step class (BrickPool::update_steps)
#define BT_BINDING_COUNT 13      // bindings of the bricktree shader
#define BT_BINDING_DENSE 3       // dense shader: an array of BT_POOL_SEGMENTS buffers of float
#define BT_BINDING_MACROCELLS 4  // dense shader: one bit per macrocell, its voxels are transparent under the TF
#define BT_DENSE_BINDING_COUNT 5
#define BT_MACROCELL_LOG 3       // dense macrocells of 8^3 cells (their range: 9^3 voxels, the apron included)

// Specialisation constant ids (booleans).
#define BT_SPEC_LOD 0
#define BT_SPEC_SHADING 1
#define BT_SPEC_DTYPE 2  // the pool's value type: bt::DType (0 uint8, 1 uint16, 2 int16, 3 float32)
#define BT_SPEC_SEGMENTS 3  // pool segments in use, 1..BT_POOL_SEGMENTS
#define BT_SPEC_MARK_USED 4 // stamp the bricks walks end in (BT_BINDING_USED): only when evicting
#define BT_SPEC_PROBE 5     // tests: instead of rays, invocation (x, y + Y * z) writes voxel (x, y, z)'s
                            // fetch and the sample at that voxel + 0.25 (VulkanRenderer::probe)
#define BT_SPEC_CHILD_SEGMENTS 6  // child-table segments in use, 1..BT_CHILD_SEGMENTS
#define BT_SPEC_RUNS 7      // composite runs of samples inside one final cell without fetching (exact)
#define BT_SPEC_OWNED 8     // sort-last (mpirun bt-render): march only samples in trees whose record has z = 1
#define BT_SPEC_REQUESTS 9  // walks can meet a missing brick: set its request bit (off when none can)
#define BT_SPEC_TEXEL_WORDS 10  // words of values per texel of the pool's views: 1, 2 or 4 (BrickPool::texel_words)
#define BT_SPEC_SKIP_TABLE 11   // DVR and isosurfaces without LOD: skip_box reads the skip blocks instead of walking
#define BT_SPEC_TABLE_QUADS 12  // the block table four records to a texel (BrickPool::block_quads)
#define BT_SPEC_GRADIENT 13     // bt::Gradient: BT_GRADIENT_CENTRAL, _FORWARD or _ANALYTIC
#define BT_SPEC_LEVEL_STEP 14   // some sample may step longer: a cell stands in (level step) or the adaptive step is on
// Not specialisation constants but separate SPIR-V modules, built per value (host/CMakeLists.txt):
// BT_VARIANT_MODE, bt::RenderMode (BT_MODE_DVR, BT_MODE_MIP, BT_MODE_ISO); and for the bricktree
// shader BT_VARIANT_BLOCKS, one walk per N-aligned block of a sample's taps (N >= 4 or unshaded):
// 0 none, 1 block records, 2 block records for a pool without voxel cells (each block one value),
// 3 block records read from the block table (BT_BINDING_BLOCKS) instead of walked: a complete
// pool without LOD, where every walk's end is known before the frame.
// Lavapipe (Mesa 22.3) inlines every call before it removes the branches a constant rules out:
// one module with every mode and both fetch paths cost 450-650 ms of pipeline creation at each
// start, pipeline cache or not; one module per variant 110-140 ms.
#define BT_MODE_DVR 0
#define BT_MODE_MIP 1
#define BT_MODE_ISO 2
#define BT_ISO_BISECTIONS 8  // rm::kIsoBisections
#define BT_GRADIENT_CENTRAL 0
#define BT_GRADIENT_FORWARD 1
#define BT_GRADIENT_ANALYTIC 2

struct FrameParams {       // size 304
  vec4 eye;                // (0)   xyz world eye; w = tan(fov_y / 2)
  vec4 forward;            // (16)  xyz; w = aspect (width / height)
  vec4 right;              // (32)
  vec4 up;                 // (48)
  vec4 spacing;            // (64)  xyz world units per voxel
  vec4 origin;             // (80)  xyz world position of voxel 0
  ivec4 dims;              // (96)  xyz voxels; w = 1 for an orthographic camera
  ivec4 image;             // (112) width, height, tf entries, flags (BT_FLAG_*)
  vec4 march;              // (128) step, termination, lod_pixels, ortho_height
  vec4 shading;            // (144) ambient, diffuse, specular, shininess
  vec4 shading2;           // (160) gradient_scale, window (hi - lo), tf lo, tf hi
  vec4 background;         // (176) rgb; w = iso-value (BT_MODE_ISO)
  ivec4 forest;            // (192) N, log2 N, depth, log2 of the 32-bit words per pool (or dense) segment
  ivec4 tree_grid;         // (208) xyz trees; w = log2 of the root cell size
  ivec4 stream;            // (224) x = frame number (stamped into BT_BINDING_USED), y = jitter frame,
                           //       z = log2 of the entries per child-table segment, w = log2 of the
                           //       width of a block record (N, or wider without voxel cells)
  ivec4 passes;            // (240) x = 1 on a frame's first pass; y = march iterations per pass (0: no
                           //       limit); z = steps of a DVR run per iteration while y > 0;
                           //       w = added to last_in_box's guess (tests only, else 0)
  vec4 crop_lo;            // (256) xyz voxel-space corner of the crop box; w = 1 when cropping
  vec4 crop_hi;            // (272) xyz the other corner (inclusive); w = 1 to keep the outside instead
  ivec4 blocks;            // (288) x = log2 of the skip blocks' width in voxels (BrickPool::skip_shift); yzw 0
};

#define BT_FLAG_SHADING 1
#define BT_FLAG_CULLING 2
#define BT_FLAG_REUSE 4
#define BT_FLAG_APRON_SKIP 8  // block table: every skip box takes the corners in its brick's apron too (bricktree.comp skip_box)
#define BT_FLAG_ADAPTIVE 32  // RenderParams::adaptive > 0 (bricktree.comp step_log)
#define BT_FLAG_LEVEL_STEP 16  // RenderParams::level_step (bricktree.comp level_log; walks and block records only)

// One tree: where its root sits in the pool.
struct TreeRecord {        // size 16
  uvec4 base;              // x = value slot of the root brick, y = its index slot (or -1); z = 1 when this
                           // process renders the tree's samples (BT_SPEC_OWNED); w unused
};

#ifdef __cplusplus
static_assert(sizeof(FrameParams) == 304);
static_assert(offsetof(FrameParams, blocks) == 288);
static_assert(offsetof(FrameParams, crop_lo) == 256);
static_assert(offsetof(FrameParams, dims) == 96);
static_assert(offsetof(FrameParams, march) == 128);
static_assert(offsetof(FrameParams, forest) == 192);
static_assert(offsetof(FrameParams, stream) == 224);
static_assert(offsetof(FrameParams, passes) == 240);
static_assert(sizeof(TreeRecord) == 16);
}  // namespace bt::gpu
#endif

#endif
// clang-format on
