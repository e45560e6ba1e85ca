#include "vc3d/common/interrupt.h"

#include <algorithm>
#include <atomic>
#include <csignal>
#include <cstring>

#include <unistd.h>

namespace vc3d {
namespace {

volatile std::sig_atomic_t g_signal = 0;
std::atomic<int> g_scopes{0};
char g_cleanup_path[4096] = {0};

extern "C" void on_signal(int sig) {
  if (g_signal != 0 || g_scopes.load() == 0) {
    if (g_cleanup_path[0]) ::unlink(g_cleanup_path);
    static const char msg[] = "\ninterrupted: exiting now\n";
    if (g_signal != 0) (void)!::write(STDERR_FILENO, msg, sizeof msg - 1);
    ::_exit(128 + sig);
  }
  g_signal = sig;
  static const char msg[] =
      "\ninterrupted: finishing the current step and saving (signal again to exit at once)\n";
  (void)!::write(STDERR_FILENO, msg, sizeof msg - 1);
}

}  // namespace

void install_interrupt_handlers() {
  static_assert(std::atomic<int>::is_always_lock_free, "the handler reads an atomic int");
  struct sigaction action {};
  action.sa_handler = on_signal;
  sigemptyset(&action.sa_mask);
  action.sa_flags = SA_RESTART;
  sigaction(SIGINT, &action, nullptr);
  sigaction(SIGTERM, &action, nullptr);
}

bool interrupt_requested() { return g_signal != 0; }

int interrupt_signal() { return g_signal; }

void request_interrupt(int signal) { g_signal = signal; }

void clear_interrupt() { g_signal = 0; }

void set_exit_cleanup_path(const std::string& path) {
  // Written from normal code only; the handler reads it. Clear first so a torn write is empty.
  g_cleanup_path[0] = 0;
  const std::size_t n = std::min(path.size(), sizeof g_cleanup_path - 1);
  std::memcpy(g_cleanup_path + 1, path.data() + (n ? 1 : 0), n ? n - 1 : 0);
  g_cleanup_path[n] = 0;
  if (n) g_cleanup_path[0] = path[0];
}

InterruptibleScope::InterruptibleScope() { ++g_scopes; }

InterruptibleScope::~InterruptibleScope() { --g_scopes; }

}  // namespace vc3d
