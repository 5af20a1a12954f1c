#pragma once
// Cooperative cancellation for long work: tools install the SIGINT handler, library loops poll.
namespace bt {
void install_interrupt_handler();  // SIGINT/SIGTERM set the flag; a second SIGINT kills at once
bool interrupt_requested();
void throw_if_interrupted();       // throws bt::Interrupted
void request_interrupt();          // for tests
void clear_interrupt();
}  // namespace bt
