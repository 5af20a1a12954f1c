// SPDX-License-Identifier: Apache-2.0
#pragma once
// The one tolerance for shader-versus-reference comparisons (SEMANTICS.md "Progress and equality").
//
// Both renderers evaluate the same float32 formulas in the same order; what differs is that the
// shader compiler may fuse multiply-adds and that GLSL's pow/exp2/sqrt are approximations (a few
// ulps). Those differences are ~1e-6 relative per operation; compounded along a ray of up to a
// few thousand samples they stay far below 1e-3 in any channel. Where a sample position lands
// within an ulp of a voxel boundary the two may pick neighbouring corner sets, which moves that
// sample by at most one voxel's gradient times an ulp. 2e-3 (half an 8-bit sRGB step in the darks)
// bounds both with margin; VulkanVsReferenceMutation.OneWrongBrickIsCaught (and its shader-side
// twin) proves it still catches a single wrong Valuebrick.
namespace bt::test {
inline constexpr float kShaderTolerance = 2e-3f;
}
