// SPDX-License-Identifier: Apache-2.0
#pragma once
// The Vulkan compute renderer: a forest in a brick pool (host/brick_pool.h; streamed by
// host/streamer.h, or preloaded) or a dense volume in storage buffers, and the GLSL ray marcher
// of shaders/. On lavapipe here, on a GPU unchanged. Implements SEMANTICS.md as the CPU
// reference does.
#include <array>
#include <atomic>
#include <exception>
#include <memory>
#include <string>

#include "forest.h"
#include "image.h"
#include "scene.h"
#include "vk_context.h"
#include "volume_reader.h"

namespace bt {
class BrickReader;
}

namespace bt::vk {

class BrickPool;

struct RendererOptions {
  ContextOptions context;
  std::string pipeline_cache_dir;  // "": $XDG_CACHE_HOME/bricktree or ~/.cache/bricktree; "-": none
  size_t pool_segment_bytes = 0;   // 0: the device's maxStorageBufferRange; rounded down to 2^k words
  size_t child_segment_bytes = 0;  // the same for the child table's segments
  // Upload bricks through a staging ring and copies; automatic when the device has no memory
  // that is both device-local and host-visible (lavapipe has), forced by this for tests.
  bool staging = false;
  // Runs of samples inside one final cell are composited without fetching (march.glsl); off
  // only to test that they change nothing.
  bool runs = true;
  // One walk per N-aligned block of a sample's taps (bricktree.comp "Block records"), where it
  // applies (N >= 4, or unshaded); off: a walk per tap. The same image either way (tests).
  bool blocks = true;
  // Block records read from the block table (BrickPool::update_block_table) instead of walked,
  // where the pool is complete, LOD is off and the table fits; off only to test that this
  // changes nothing.
  bool block_table = true;
  // The block table read four records to a texel (BrickPool::block_quads) where they fit; off
  // only to test that this changes nothing.
  bool block_quads = true;
  // Tests: the coarse table (BrickPool::coarse_table) even where the block table fits.
  bool force_coarse_table = false;
  // Tests: the tables' floor (BrickPool::set_table_floor; 0: kBlockTableFloor), so that small
  // forests test the coarse table and the quads' fit.
  size_t table_floor = 0;
  // LOD decided per brick before the frame (BrickPool::set_lod): a frame where no walk stops is
  // rendered without LOD, one whose stops are all sure reads the tables written with the cut;
  // off only to test that this changes nothing (every LOD frame walks).
  bool lod_check = true;
  // Skips read from the skip blocks (BrickPool::update_skip_blocks) instead of walked, in DVR
  // and isosurfaces without LOD, where the table fits; off only to test that this changes nothing.
  bool skip_table = true;
  // A pool where no walk can meet a missing brick renders without the request code, and one
  // where every walk also ends in a voxel without the run code (specialisation constants); off
  // only to test that this changes nothing.
  bool specialise = true;
  // Tests only: mark every dense macrocell transparent, whatever the TF, to show that the dense
  // shader skips by those marks (its image must then be the background).
  bool debug_cull_everything = false;
  // Tests only: march in passes of this many iterations, with DVR runs cut after this many
  // steps (0: what keeps lavapipe under its loop limit), on any device: the same image.
  int debug_pass_iterations = 0;
  int debug_run_steps = 0;
  // Tests only: added to the guess where a skip or a run ends (march.glsl, last_in_box), to show
  // that a wrong guess changes nothing; -2^20 turns the guess off.
  int debug_search_guess = 0;
  // Tests only: words of values per texel of the pool's views (1, 2 or 4; 0: by the pool's size).
  uint32_t debug_texel_words = 0;
};

// A frame's LOD: off (lod_pixels 0), walked (the shader decides per sample), a cut (the pool
// decided per brick: BrickPool::set_lod) or none stopping (rendered without LOD).
enum class LodState { Off, Walked, Cut, NoStop };

// Thrown by render() when its cancel flag is set between two passes of a frame.
struct FrameCancelled : std::exception {
  const char* what() const noexcept override { return "frame cancelled"; }
};

class VulkanRenderer {
 public:
  explicit VulkanRenderer(const RendererOptions& o);
  ~VulkanRenderer();
  // Opens a forest with its metadata and root bricks only, in a pool of budget_bytes (0: the
  // whole forest); streaming (host/streamer.h) or set_resident() brings in the rest.
  void open_forest(const Forest& f, size_t budget_bytes);
  size_t default_budget(const Forest& f) const;  // BrickPool::default_budget on this device
  // Opens a forest with every brick resident.
  void load_forest(const Forest& f);
  // The dense baseline: a volume as float (any type, converted by the caller), or an integer
  // volume (uint8, uint16, int16) read from its file as stored, 1-2 bytes a voxel, in segments
  // of whole z-slices: what a structured-volume renderer holds (an 8 GiB uint8 volume fits).
  void load_dense(const Dims& dims, const std::vector<float>& voxels, const VolumeFrame& frame);
  void load_dense(const VolumeReader& raw, const VolumeFrame& frame);
  std::array<float, 2> dense_range() const;  // the loaded dense volume's min and max
  Image render(const Scene& scene);
  // A flag that, once set, ends a frame at its next pass boundary with FrameCancelled (frames
  // march in passes on CPU devices; a one-pass frame runs to its end). nullptr: none.
  void set_cancel_flag(const std::atomic<bool>* flag);
  // Sort-last rendering (mpirun bt-render): DVR frames composite only the samples whose voxel
  // lies in a tree marked true, into a partial image (colour premultiplied by its own opacity
  // when the background is black) that blends with the other trees' by "over" in their order
  // along each ray; corners and gradient taps still read across tree borders. Empty: every tree.
  // Between frames; MIP and isosurfaces do not compose this way and ignore it.
  void set_owned_trees(const std::vector<bool>& owned);
  Context& context();

  // Residency of the loaded forest's Valuebricks (roots are always resident); all resident after
  // load_forest. A frame reads only resident bricks and records the missing ones it wanted.
  // Making a brick resident reads it from its tree file now.
  void set_resident(int tree, uint32_t brick, bool resident);
  // A live forest (Forest::live, opened with open_forest): puts a tree whose build has finished
  // (its files complete, TreeInfo naming them) in place of its stand-in; between frames.
  void replace_tree(const TreeInfo& built);
  // The finished forest, at its final place, takes over from the live one: trees not yet
  // replaced are, and the tree files are named by their final paths. No loads may be in flight
  // (Streamer::adopt_forest waits for them).
  void adopt_forest(const Forest& f);
  int stand_ins() const;  // trees of the open forest shown by stand-ins (0 unless live)
  // Writes one Valuebrick's N^3 values (in the forest's type) into its pool slot: how streamed
  // bricks arrive, and how a test perturbs the shader's copy only.
  void write_brick(int tree, uint32_t brick, const std::byte* values);
  // The bricks the last frame asked for, as (tree, brick id within the tree), in id order.
  std::vector<std::pair<int, uint32_t>> requested() const;
  // Tests: per voxel (x fastest) the shader's fetch, its sample at voxel + 0.25 and at voxel +
  // (0.25, -0.75, 1.25) (outside the box at the borders), with the scene's LOD and the pool as
  // it is; no rays.
  std::vector<glm::vec3> probe(const Scene& s);
  BrickPool& pool();
  // Whether the last frame read its blocks' records from the block table (RendererOptions::block_table).
  bool read_block_table() const;
  // And whether four records to a texel (RendererOptions::block_quads).
  bool read_block_quads() const;
  // And whether from the coarse table (BrickPool::coarse_table: where the block table does not fit).
  bool read_coarse_table() const;
  // Whether the last frame skipped from the skip blocks (BrickPool::update_skip_blocks), not walks.
  bool read_skip_blocks() const;
  // How the last frame's LOD was decided (RendererOptions::lod_check).
  LodState lod_state() const;
  // Whether the last frame's module had the run code (RENDERING.md "Runs").
  bool had_runs() const;
  // Milliseconds of the last render() spent creating pipelines: lavapipe compiles a module the
  // first time a frame needs it (the first frame, a pool state's first frame), once a process.
  double last_pipeline_ms() const;
  const BrickReader& reader() const;

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

}  // namespace bt::vk
