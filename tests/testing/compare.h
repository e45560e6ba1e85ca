#pragma once
// The one comparison helper for vc3d's tests: checks two arrays element-wise and, on failure,
// reports the worst error, where it is, and both values. Use with BOOST_TEST(...).

#include <cmath>
#include <cstdint>
#include <sstream>
#include <string>

#include <boost/test/tools/assertion_result.hpp>

namespace vc3d::testing {

/// Named tolerances per scalar type (absolute, on values of order one).
constexpr double kFloatTol = 1e-5;
constexpr double kDoubleTol = 1e-10;
/// Finite-difference gradients in double: central differences with step kFdStep are accurate to
/// O(step^2) plus rounding O(eps/step), about 1e-7 relative.
constexpr double kFdStep = 1e-6;
constexpr double kFdTol = 1e-6;

/// Compares n values read through two accessors: |a - e| <= atol + rtol * |e| everywhere, and
/// NaN only where both are NaN. `shape` describes the index for the message.
template <typename ActualAt, typename ExpectedAt>
boost::test_tools::assertion_result all_close_n(std::int64_t n, ActualAt actual, ExpectedAt expected,
                                                double atol, double rtol, const std::string& what) {
  double worst = -1.0;
  std::int64_t where = -1;
  double worst_a = 0, worst_e = 0;
  for (std::int64_t i = 0; i < n; ++i) {
    const double a = actual(i), e = expected(i);
    double excess;
    if (std::isnan(a) || std::isnan(e)) {
      excess = (std::isnan(a) && std::isnan(e)) ? 0.0 : INFINITY;
    } else if (std::isinf(a) || std::isinf(e)) {
      excess = (a == e) ? 0.0 : INFINITY;
    } else {
      excess = std::abs(a - e) - (atol + rtol * std::abs(e));
    }
    if (excess > 0 && (where < 0 || excess > worst)) {
      worst = excess;
      where = i;
      worst_a = a;
      worst_e = e;
    }
  }
  if (where < 0) return true;
  boost::test_tools::assertion_result result(false);
  result.message() << what << ": worst mismatch at flat index " << where << ": actual "
                   << worst_a << ", expected " << worst_e << ", |diff| " << std::abs(worst_a - worst_e)
                   << " > atol " << atol << " + rtol " << rtol << " * |expected|";
  return result;
}

}  // namespace vc3d::testing
