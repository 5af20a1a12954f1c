// SPDX-License-Identifier: Apache-2.0
#pragma once
// Phase timestamps on stderr when BT_TRACE is set (BT_TRACE=1): where a first frame's time goes,
// measured inside the process, without a profiler's distortion. Off, it costs one getenv.
namespace bt {
void trace(const char* phase);  // "bt-trace <ms since process start> <phase>"
}  // namespace bt
