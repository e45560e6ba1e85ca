// common::require: silent when the condition holds, otherwise one std::invalid_argument in the
// format every option check of the libraries shares.
#include "vc3d/common/check.h"

#include <string>

#include <boost/test/unit_test.hpp>

namespace {

std::string message_of(bool ok, const std::string& what, double value, const std::string& expected) {
  try {
    vc3d::common::require(ok, what, value, expected);
  } catch (const std::invalid_argument& e) {
    return e.what();
  }
  return "";
}

}  // namespace

BOOST_AUTO_TEST_SUITE(check)

BOOST_AUTO_TEST_CASE(holds_silently_fails_in_one_format) {
  BOOST_TEST(message_of(true, "MarchOptions.step_size", 0.01, "> 0").empty());
  BOOST_TEST(message_of(false, "MarchOptions.step_size", -0.5, "> 0") ==
             "MarchOptions.step_size = -0.5, expected > 0");
  // Plain numbers, however large or small.
  BOOST_TEST(message_of(false, "n", 1e300, "<= 10") == "n = 1e+300, expected <= 10");
  try {
    vc3d::common::require(false, "camera: image_size", std::string("0x4"), "positive");
    BOOST_FAIL("expected std::invalid_argument");
  } catch (const std::invalid_argument& e) {
    BOOST_TEST(std::string(e.what()) == "camera: image_size = 0x4, expected positive");
  }
}

BOOST_AUTO_TEST_SUITE_END()
