// SPDX-License-Identifier: Apache-2.0
#include "interrupt.h"

#include <unistd.h>

#include <atomic>
#include <csignal>

#include "errors.h"
#include "output_guard.h"

namespace bt {
namespace {
std::atomic<int> g_interrupts{0};
volatile std::sig_atomic_t g_first_signal = 0;

// Long work polls the flag, but a frame on the device, a blocked read or a library loop may not
// reach a poll for many seconds: one second after the first signal the process ends anyway, as
// that signal would have ended it, leaving no unpublished output behind.
extern "C" void on_watchdog(int) {
  remove_temp_outputs_now();
  const int sig = g_first_signal ? int(g_first_signal) : SIGTERM;
  std::signal(sig, SIG_DFL);
  std::raise(sig);
}

extern "C" void on_signal(int sig) {
  if (g_interrupts.fetch_add(1) == 0) {
    g_first_signal = sig;
    std::signal(SIGALRM, on_watchdog);
    ::alarm(1);
    return;
  }
  if (sig == SIGINT || sig == SIGTERM) on_watchdog(0);  // a second one: at once
}
}  // namespace

void install_interrupt_handler() {
  std::signal(SIGINT, on_signal);
  std::signal(SIGTERM, on_signal);
}
bool interrupt_requested() { return g_interrupts.load(std::memory_order_relaxed) > 0; }
void throw_if_interrupted() {
  if (interrupt_requested()) throw Interrupted();
}
void request_interrupt() { g_interrupts = 1; }
void clear_interrupt() { g_interrupts = 0; }
}  // namespace bt
