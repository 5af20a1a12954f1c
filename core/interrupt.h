// SPDX-License-Identifier: Apache-2.0
#pragma once
// Cooperative cancellation for long work: tools install the SIGINT handler, library loops poll.
namespace bt {
// SIGINT/SIGTERM set the flag; the process ends a second later if it has not exited by then, and
// at once on a second signal (both remove unpublished temporary outputs first).
void install_interrupt_handler();
bool interrupt_requested();
void throw_if_interrupted();  // throws bt::Interrupted
void request_interrupt();     // for tests
void clear_interrupt();
}  // namespace bt
