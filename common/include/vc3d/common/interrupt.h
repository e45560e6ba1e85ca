#pragma once
// SIGINT / SIGTERM handling shared by the tools and the long loops of the libraries.
//
// install_interrupt_handlers() (called by every tool) catches both signals. While some code has
// declared with an InterruptibleScope that it polls interrupt_requested(), the first signal only
// sets the flag: the loop finishes its step, writes a checkpoint and throws Interrupted. A second
// signal, or any signal while no scope is open, exits at once with 128 + the signal number
// (130 for SIGINT, 143 for SIGTERM); files written with write_atomically() are then either
// complete or absent.

#include <stdexcept>
#include <string>

namespace vc3d {

/// Thrown by a loop that stopped because of a signal, after saving its state. Tools exit with
/// 128 + signal().
class Interrupted : public std::runtime_error {
 public:
  Interrupted(int signal, const std::string& what) : std::runtime_error(what), signal_(signal) {}
  /// The signal that stopped the run (SIGINT or SIGTERM).
  int signal() const { return signal_; }
  /// The exit code for it: 128 + signal().
  int exit_code() const { return 128 + signal_; }

 private:
  int signal_;
};

/// Installs the SIGINT and SIGTERM handlers (idempotent).
void install_interrupt_handlers();

/// True once SIGINT or SIGTERM arrived (or request_interrupt() was called). Async-signal-safe.
bool interrupt_requested();

/// The signal that set the flag, 0 when none.
int interrupt_signal();

/// Sets the flag as `signal` would (tests, and tools that stop for their own reasons).
void request_interrupt(int signal);

/// Clears the flag (tests).
void clear_interrupt();

/// Names a file that a signal's immediate exit removes (the run folder's lock); empty: none.
/// At most 4095 bytes are kept.
void set_exit_cleanup_path(const std::string& path);

/// While at least one scope is alive, the first signal sets the flag instead of exiting: declare
/// one around a loop that polls interrupt_requested() after every step.
class InterruptibleScope {
 public:
  InterruptibleScope();
  ~InterruptibleScope();
  InterruptibleScope(const InterruptibleScope&) = delete;
  InterruptibleScope& operator=(const InterruptibleScope&) = delete;
};

}  // namespace vc3d
