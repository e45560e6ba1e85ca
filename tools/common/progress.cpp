#include "progress.h"

#include <cstdio>
#include <iostream>

#include <unistd.h>

namespace vc3d::tools {
namespace {
// Seconds between lines at most when stderr is not a terminal.
constexpr int kSteadySeconds = 10;
}  // namespace

Progress::Progress(std::string label, std::size_t total, std::size_t start)
    : label_(std::move(label)),
      total_(total),
      start_steps_(start),
      tty_(::isatty(STDERR_FILENO) != 0),
      start_(std::chrono::steady_clock::now()),
      last_(start_) {}

void Progress::update(std::size_t done, const std::string& message) {
  const auto now = std::chrono::steady_clock::now();
  const double elapsed = std::chrono::duration<double>(now - start_).count();
  const int decile = total_ ? static_cast<int>(10 * done / total_) : -1;
  if (tty_) {
    if (now - last_ < std::chrono::milliseconds(100) && done != total_) return;
  } else {
    // A file or a pipe: a line at each tenth of the work and at least every kSteadySeconds, so a
    // log shows a steady pace even when the step count is a cap a time budget never reaches.
    const bool new_decile = total_ && decile != last_decile_;
    if (!new_decile && now - last_ < std::chrono::seconds(kSteadySeconds)) return;
  }
  last_ = now;
  last_decile_ = decile;
  char line[256];
  const double here = done > start_steps_ ? double(done - start_steps_) : 0.0;  // steps of this run
  const double rate = elapsed > 0 ? here / elapsed : 0.0;
  if (total_) {
    const double eta = rate > 0 && total_ > done ? double(total_ - done) / rate : 0.0;
    std::snprintf(line, sizeof line, "%s: %zu/%zu (%3.0f%%) %.1fs elapsed, %.3g/s, eta %.1fs", label_.c_str(),
                  done, total_, 100.0 * done / total_, elapsed, rate, eta);
  } else {
    std::snprintf(line, sizeof line, "%s: %zu done, %.1fs elapsed, %.3g/s", label_.c_str(), done, elapsed, rate);
  }
  std::cerr << (tty_ ? "\r\033[K" : "") << line << (message.empty() ? "" : "  ") << message
            << (tty_ ? "" : "\n") << std::flush;
}

void Progress::finish(const std::string& message) {
  const double elapsed =
      std::chrono::duration<double>(std::chrono::steady_clock::now() - start_).count();
  std::cerr << (tty_ ? "\r\033[K" : "") << label_ << ": done in " << elapsed << "s"
            << (message.empty() ? "" : "  ") << message << "\n"
            << std::flush;
}

}  // namespace vc3d::tools
