#include "vc3d/common/memory_budget.h"

#include <cmath>
#include <cstdlib>
#include <fstream>
#include <iomanip>
#include <limits>
#include <sstream>

#include <unistd.h>

#include "vc3d/common/input_error.h"

namespace vc3d::common {
namespace {

// MemAvailable of /proc/meminfo in bytes, or -1 when the file or the line is missing.
std::int64_t meminfo_available() {
  std::ifstream in("/proc/meminfo");
  std::string key;
  std::int64_t kib = 0;
  std::string unit;
  while (in >> key >> kib) {
    std::getline(in, unit);
    if (key == "MemAvailable:") return kib * 1024;
  }
  return -1;
}

// A number read from a one-line file (cgroup v2 memory.max, memory.current), or -1 ("max",
// missing, unreadable).
std::int64_t read_number(const char* path) {
  std::ifstream in(path);
  std::int64_t value = -1;
  if (!(in >> value)) return -1;
  return value;
}

}  // namespace

std::int64_t available_memory_bytes() {
  if (const char* env = std::getenv(kMemoryLimitVariable); env && *env) {
    const std::string text = env;
    std::size_t used = 0;
    long long value = 0;
    try {
      value = std::stoll(text, &used);
    } catch (const std::exception&) {
      used = 0;
    }
    if (used == 0 || used != text.size() || value <= 0)
      throw InputError(std::string(kMemoryLimitVariable) + " = '" + text +
                       "'; expected a positive whole number of bytes");
    return value;
  }
  std::int64_t available = meminfo_available();
  if (available < 0) {
    const long pages = ::sysconf(_SC_PHYS_PAGES), page = ::sysconf(_SC_PAGE_SIZE);
    available = pages > 0 && page > 0 ? std::int64_t(pages) * page : std::numeric_limits<std::int64_t>::max();
  }
  // A container's cgroup limit is the one the kernel enforces first.
  const std::int64_t limit = read_number("/sys/fs/cgroup/memory.max");
  const std::int64_t current = read_number("/sys/fs/cgroup/memory.current");
  if (limit > 0 && current >= 0) available = std::min(available, std::max<std::int64_t>(0, limit - current));
  return available;
}

std::string format_bytes(double bytes) {
  if (!(bytes >= 0)) bytes = 0;
  if (bytes < 1024) return format_count(bytes) + " bytes";
  const char* units[] = {"KiB", "MiB", "GiB"};
  double value = bytes / 1024;
  int unit = 0;
  while (unit < 2 && value >= 1024) {
    value /= 1024;
    ++unit;
  }
  std::ostringstream s;
  if (value >= 100) return format_count(value) + " " + units[unit];
  s << std::fixed << std::setprecision(value >= 10 ? 1 : 2) << value << " " << units[unit];
  return s.str();
}

std::int64_t saturate_bytes(double bytes) {
  constexpr double top = 9.2e18;  // just below INT64_MAX, exactly representable
  if (!(bytes > 0)) return 0;
  if (bytes >= top) return std::numeric_limits<std::int64_t>::max();
  return static_cast<std::int64_t>(std::llround(bytes));
}

void require_memory(const std::string& what, std::int64_t bytes, const std::string& detail) {
  const std::int64_t available = available_memory_bytes();
  if (bytes <= available) return;
  const char* env = std::getenv(kMemoryLimitVariable);
  const bool limited = env && *env;
  std::string line = what + " needs about " + format_bytes(double(bytes));
  if (!detail.empty()) line += " (" + detail + ")";
  line += limited ? "; " + std::string(kMemoryLimitVariable) + " allows " + format_bytes(double(available))
                  : "; this machine has " + format_bytes(double(available)) + " available (set " +
                        kMemoryLimitVariable + " to override)";
  throw InputError(line);
}

void require_memory(const MemoryEstimate& estimate) {
  require_memory(estimate.what, estimate.bytes, estimate.detail);
}

std::string format_count(double value) {
  std::string digits = std::to_string(static_cast<long long>(std::llround(value)));
  const int first = digits[0] == '-' ? 1 : 0;
  for (int at = static_cast<int>(digits.size()) - 3; at > first; at -= 3) digits.insert(std::size_t(at), ",");
  return digits;
}

}  // namespace vc3d::common
