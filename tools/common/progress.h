#pragma once
// Progress on stderr for long work: done/total, elapsed time, rate (per second) and ETA; a
// rewritten line on a terminal; otherwise (a file or a pipe) a line at every tenth of the work and
// at least every 10 s.

#include <chrono>
#include <cstddef>
#include <string>

namespace vc3d::tools {

class Progress {
 public:
  /// `label` prefixes every line; `total` is the number of steps (0: unknown); `start` the steps
  /// done before this run (a resumed training), left out of the rate and the ETA.
  Progress(std::string label, std::size_t total, std::size_t start = 0);
  /// Reports `done` steps finished, with an optional message (e.g. "loss 0.012").
  void update(std::size_t done, const std::string& message = "");
  /// Ends the line.
  void finish(const std::string& message = "");

 private:
  std::string label_;
  std::size_t total_, start_steps_;
  bool tty_;
  std::chrono::steady_clock::time_point start_, last_;
  int last_decile_ = -1;
};

}  // namespace vc3d::tools
