// SPDX-License-Identifier: Apache-2.0
#include "mapped_copy.h"

#include <csetjmp>
#include <csignal>
#include <cstdint>
#include <cstring>
#include <mutex>

namespace bt {
namespace {

struct Guard {
  sigjmp_buf jump;
  const char* lo;
  const char* hi;
};

thread_local Guard* t_guard = nullptr;
struct sigaction g_previous;

void on_sigbus(int sig, siginfo_t* si, void* uc) {
  Guard* const g = t_guard;
  const char* at = static_cast<const char*>(si->si_addr);
  // si_code > 0: raised by an access, not sent by kill(); only those are ours.
  if (g && si->si_code > 0 && at >= g->lo && at < g->hi) siglongjmp(g->jump, 1);
  if (g_previous.sa_flags & SA_SIGINFO) {
    if (g_previous.sa_sigaction) return g_previous.sa_sigaction(sig, si, uc);
  } else if (g_previous.sa_handler != SIG_DFL && g_previous.sa_handler != SIG_IGN) {
    return g_previous.sa_handler(sig);
  }
  // The default action: with the previous disposition back, a faulting access faults again on
  // return and a signal that was sent is sent once more.
  sigaction(SIGBUS, &g_previous, nullptr);
  if (si->si_code <= 0) raise(SIGBUS);
}

void install_once() {
  static std::once_flag once;
  std::call_once(once, [] {
    struct sigaction sa {};
    sa.sa_sigaction = on_sigbus;
    sa.sa_flags = SA_SIGINFO;
    sigemptyset(&sa.sa_mask);
    sigaction(SIGBUS, &sa, &g_previous);
  });
}

}  // namespace

bool copy_guarded(const void* lo, const void* hi, void (*fn)(void*), void* ctx) {
  install_once();
  Guard g;
  g.lo = static_cast<const char*>(lo);
  g.hi = static_cast<const char*>(hi);
  Guard* const outer = t_guard;
  // The mask is saved (1): the handler runs with SIGBUS blocked, and the jump must unblock it.
  if (sigsetjmp(g.jump, 1)) {
    t_guard = outer;
    return false;
  }
  t_guard = &g;
  try {
    fn(ctx);
  } catch (...) {
    t_guard = outer;
    throw;
  }
  t_guard = outer;
  return true;
}

}  // namespace bt
