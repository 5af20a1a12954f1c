#include "interrupt.h"

#include <atomic>
#include <csignal>

#include "errors.h"

namespace bt {
namespace {
std::atomic<int> g_interrupts{0};
extern "C" void on_signal(int sig) {
  if (g_interrupts.fetch_add(1) >= 1 && sig == SIGINT) {
    std::signal(SIGINT, SIG_DFL);
    std::raise(SIGINT);
  }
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
