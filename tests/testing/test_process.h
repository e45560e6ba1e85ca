#pragma once
// Helpers for the tests that run a tool as a child process and signal it: start it with its
// output in a log, wait until the log shows some text, and collect its exit code.

#include <signal.h>
#include <spawn.h>
#include <sys/wait.h>
#include <unistd.h>

#include <chrono>
#include <filesystem>
#include <string>
#include <thread>

#include "test_files.h"

extern char** environ;

namespace vc3d::testing {

/// Starts `command` through /bin/sh (exec, so the PID is the tool's), stdout and stderr to
/// `log`; -1 when it cannot be started.
inline pid_t spawn(const std::string& command, const std::filesystem::path& log) {
  const std::string line = "exec " + command + " > " + log.string() + " 2>&1";
  const char* argv[] = {"/bin/sh", "-c", line.c_str(), nullptr};
  pid_t pid = 0;
  if (posix_spawn(&pid, "/bin/sh", nullptr, nullptr, const_cast<char* const*>(argv), environ) != 0) return -1;
  return pid;
}

/// Waits for `pid` to end; its exit code, or -1 when a signal ended it.
inline int wait_exit(pid_t pid) {
  int status = 0;
  ::waitpid(pid, &status, 0);
  return WIFEXITED(status) ? WEXITSTATUS(status) : -1;
}

/// Polls `log` every 10 ms until it contains `text` (true) or `seconds` have passed, or the
/// process `pid` has ended (false).
inline bool wait_for_text(const std::filesystem::path& log, const std::string& text, pid_t pid, double seconds) {
  const auto end = std::chrono::steady_clock::now() + std::chrono::duration<double>(seconds);
  while (std::chrono::steady_clock::now() < end) {
    if (read_text(log).find(text) != std::string::npos) return true;
    siginfo_t info{};
    if (::waitid(P_PID, id_t(pid), &info, WEXITED | WNOHANG | WNOWAIT) != 0 || info.si_pid != 0) {
      // Ended (or not a child), still waitable: a last look at what it wrote.
      return read_text(log).find(text) != std::string::npos;
    }
    std::this_thread::sleep_for(std::chrono::milliseconds(10));
  }
  return false;
}

}  // namespace vc3d::testing
