// The memory budget: the available memory and its VC3D_MEMORY_LIMIT_BYTES override, the byte
// counts of the messages, and require_memory's one-line refusal against a fake limit.
#include "vc3d/common/memory_budget.h"

#include <cstdlib>
#include <limits>
#include <string>

#include <boost/test/unit_test.hpp>

#include "vc3d/common/input_error.h"
#include "test_files.h"

namespace vm = vc3d::common;

namespace {

using LimitGuard = vc3d::testing::MemoryLimit;  // VC3D_MEMORY_LIMIT_BYTES for a scope

std::string refusal(const std::string& what, std::int64_t bytes, const std::string& detail) {
  try {
    vm::require_memory(what, bytes, detail);
  } catch (const vc3d::InputError& e) {
    return e.what();
  }
  return "";
}

}  // namespace

BOOST_AUTO_TEST_SUITE(memory_budget)

BOOST_AUTO_TEST_CASE(byte_counts_read_plainly) {
  // 1024-based units; two decimals below 10, one below 100, thousands separated above.
  BOOST_TEST(vm::format_bytes(0) == "0 bytes");
  BOOST_TEST(vm::format_bytes(1001) == "1,001 bytes");
  BOOST_TEST(vm::format_bytes(1536) == "1.50 KiB");
  BOOST_TEST(vm::format_bytes(15.0 * (1 << 20)) == "15.0 MiB");
  BOOST_TEST(vm::format_bytes(21.3 * (1 << 30)) == "21.3 GiB");
  BOOST_TEST(vm::format_bytes(7450.0 * (1 << 30)) == "7,450 GiB");  // GiB is the largest unit
  BOOST_TEST(vm::saturate_bytes(1e30) == std::numeric_limits<std::int64_t>::max());
  BOOST_TEST(vm::saturate_bytes(-5) == 0);
  BOOST_TEST(vm::saturate_bytes(1234.4) == 1234);
  // Counts: rounded, thousands separated (the estimates' messages).
  BOOST_TEST(vm::format_count(12) == "12");
  BOOST_TEST(vm::format_count(999.6) == "1,000");
  BOOST_TEST(vm::format_count(1234567) == "1,234,567");
  BOOST_TEST(vm::format_count(-1234) == "-1,234");
}

BOOST_AUTO_TEST_CASE(the_variable_replaces_the_measured_memory) {
  {
    LimitGuard none(nullptr);
    // The machine's own figure: positive, and no more than its physical memory (sysconf).
    const std::int64_t available = vm::available_memory_bytes();
    BOOST_TEST(available > 0);
  }
  {
    LimitGuard limit("123456789");
    BOOST_TEST(vm::available_memory_bytes() == 123456789);
  }
  for (const char* bad : {"lots", "12GB", "-5", "0", "1.5e9"}) {
    LimitGuard limit(bad);
    BOOST_CHECK_THROW(vm::available_memory_bytes(), vc3d::InputError);
  }
}

BOOST_AUTO_TEST_CASE(require_memory_refuses_above_the_limit_in_one_line) {
  LimitGuard limit("1000000");  // 1,000,000 bytes = 977 KiB
  BOOST_CHECK_NO_THROW(vm::require_memory("a.size = 10", 1000000));  // exactly the limit fits
  const std::string line = refusal("training.batch_size = 1000000000", std::int64_t(3) << 30,
                                   "10^9 rays x 3 bytes");
  BOOST_TEST(line == "training.batch_size = 1000000000 needs about 3.00 GiB (10^9 rays x 3 bytes); "
                     "VC3D_MEMORY_LIMIT_BYTES allows 977 KiB");
  BOOST_TEST(line.find('\n') == std::string::npos);
  // Without a detail there are no empty parentheses; the MemoryEstimate overload says the same.
  BOOST_TEST(refusal("x = 1", 2000000, "") == "x = 1 needs about 1.91 MiB; VC3D_MEMORY_LIMIT_BYTES allows 977 KiB");
  BOOST_CHECK_THROW(vm::require_memory(vm::MemoryEstimate{1000001, "x = 2", ""}), vc3d::InputError);
}

BOOST_AUTO_TEST_CASE(without_the_variable_the_message_says_how_to_override) {
  LimitGuard none(nullptr);
  const std::string line = refusal("x = 1", std::numeric_limits<std::int64_t>::max(), "");
  BOOST_TEST(line.find("x = 1 needs about ") == 0, line);
  BOOST_TEST(line.find(" GiB; this machine has ") != std::string::npos, line);
  BOOST_TEST(line.find("available (set VC3D_MEMORY_LIMIT_BYTES to override)") != std::string::npos, line);
}

BOOST_AUTO_TEST_SUITE_END()
