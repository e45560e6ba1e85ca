#pragma once
// Memory limits stated and enforced: a request whose estimated working memory exceeds what the
// machine has available (a dense grid at resolution 4096, a batch of 10^9 rays) fails up front
// with one line giving the estimate, instead of being killed by the kernel half way through.
// The estimates themselves live beside what they estimate (NeRF training, vc3d-points training,
// reconstruction); this header holds what they share: how much memory there is, and the refusal.
//
//   vc3d::common::require_memory("training.batch_size = 1000000000", bytes,
//                                "1,000,000,000 rays x up to 176 samples per ray x 1.43 KiB ...");
//   -> vc3d::InputError "training.batch_size = 1000000000 needs about 240,371 GiB (1,000,000,000
//      rays x ...); this machine has 21.3 GiB available (set VC3D_MEMORY_LIMIT_BYTES to override)"
//
// Tools report vc3d::InputError as bad input: one line, exit code 2, nothing written.

#include <cstdint>
#include <string>

namespace vc3d::common {

/// The environment variable that replaces the measured available memory: a whole number of
/// bytes (e.g. 100000000 in a test, or a larger figure to run past a refusal at one's own risk).
inline constexpr const char* kMemoryLimitVariable = "VC3D_MEMORY_LIMIT_BYTES";

/// Bytes this process may still allocate: $VC3D_MEMORY_LIMIT_BYTES when set; else MemAvailable
/// of /proc/meminfo (physical pages x page size from sysconf where that file cannot be read),
/// lowered to the cgroup's memory.max minus memory.current when a cgroup v2 limit is set.
/// Read afresh on every call (it changes as other processes run).
/// Throws vc3d::InputError when the variable is set but is not a positive whole number.
std::int64_t available_memory_bytes();

/// A byte count for people, in binary units: two decimals below 10, one below 100, whole
/// numbers with thousands separators above: "512 bytes", "15.0 MiB", "21.3 GiB", "7,450 GiB"
/// (GiB is the largest unit).
std::string format_bytes(double bytes);

/// A count for people: rounded to a whole number, thousands separated by commas ("1,234,567").
std::string format_count(double value);

/// `bytes` rounded to an integer, saturated at INT64_MAX (estimates are products of option
/// values, computed in double so that 10^9 rays x 10^4 bytes cannot overflow).
std::int64_t saturate_bytes(double bytes);

/// Throws vc3d::InputError, one line:
///   "<what> needs about <bytes> (<detail>); this machine has <available> available (set
///   VC3D_MEMORY_LIMIT_BYTES to override)"
/// when `bytes` exceeds available_memory_bytes() (with the variable set, the tail names the
/// limit it sets instead). `what` names the option and its value ("training.batch_size =
/// 4096"), `detail` (may be empty) the estimate's terms. Returns otherwise.
void require_memory(const std::string& what, std::int64_t bytes, const std::string& detail = "");

/// An estimate of the peak working memory of a request, as the estimating functions of the
/// subsystems return it (rendering/nerf/memory_estimate.h, learning/points_memory.h,
/// geometry/reconstruct_memory.h).
struct MemoryEstimate {
  std::int64_t bytes = 0;  // estimated peak bytes the request still has to allocate
  std::string what;        // the option that drives it, with its value ("training.batch_size = 4096")
  std::string detail;      // its terms, for the message ("4096 rays x up to 175 samples x 1.43 KiB")
};

/// require_memory(estimate.what, estimate.bytes, estimate.detail).
void require_memory(const MemoryEstimate& estimate);

}  // namespace vc3d::common
