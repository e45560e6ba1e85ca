#pragma once
// Eigen comparison for tests of geometry code.

#include <Eigen/Core>

#include "compare.h"

namespace vc3d::testing {

/// Element-wise comparison of two Eigen arrays of equal size (compared in double).
template <typename A, typename B>
boost::test_tools::assertion_result all_close(const Eigen::DenseBase<A>& actual,
                                              const Eigen::DenseBase<B>& expected, double atol,
                                              double rtol = 0.0) {
  if (actual.rows() != expected.rows() || actual.cols() != expected.cols()) {
    boost::test_tools::assertion_result result(false);
    result.message() << "shape mismatch: actual " << actual.rows() << "x" << actual.cols()
                     << ", expected " << expected.rows() << "x" << expected.cols();
    return result;
  }
  const auto cols = actual.cols();
  std::ostringstream what;
  what << actual.rows() << "x" << cols << " array (flat index = row * " << cols << " + col)";
  return all_close_n(
      actual.size(), [&](std::int64_t i) { return double(actual.derived()(i / cols, i % cols)); },
      [&](std::int64_t i) { return double(expected.derived()(i / cols, i % cols)); }, atol, rtol,
      what.str());
}

}  // namespace vc3d::testing
