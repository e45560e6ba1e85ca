#pragma once
// Helpers shared by the capture tests (capture_dataset_test.cpp, llff_test.cpp).
#include <string>
#include <vector>

#include <boost/test/unit_test.hpp>

#include "vc3d/common/input_error.h"
#include "vc3d/rendering/nerf/capture_dataset.h"

namespace vc3d::testing {

/// Capture options for square `size` x `size` views and normalisation `mode`.
inline rendering::nerf::CaptureOptions capture_options(
    int size, rendering::nerf::PoseNormalization mode = rendering::nerf::PoseNormalization::none) {
  rendering::nerf::CaptureOptions o;
  o.image.width = o.image.height = size;
  o.normalization.mode = mode;
  return o;
}

/// Asserts that `f` throws vc3d::InputError whose message contains every one of `parts`.
template <typename F>
void check_input_error(F&& f, const std::vector<std::string>& parts) {
  try {
    f();
    BOOST_ERROR("no exception; expected one naming " << parts.front());
  } catch (const vc3d::InputError& e) {
    const std::string what = e.what();
    for (const auto& p : parts) BOOST_TEST(what.find(p) != std::string::npos, "'" << what << "' names '" << p << "'");
  }
}

}  // namespace vc3d::testing
