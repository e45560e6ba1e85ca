#pragma once
// Wall time of a piece of work, in seconds, on the monotonic clock.

#include <chrono>

namespace vc3d::common {

using Clock = std::chrono::steady_clock;

/// Seconds from `start` to now.
inline double seconds_since(Clock::time_point start) {
  return std::chrono::duration<double>(Clock::now() - start).count();
}

}  // namespace vc3d::common
