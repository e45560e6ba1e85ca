#pragma once
// Internal: the one argument check of vc3d::learning's option validation.
#include <sstream>
#include <stdexcept>
#include <string>

namespace vc3d::learning::detail {

/// Throws std::invalid_argument "<field> is <value>; expected <expected>" unless `ok`.
template <class Value>
void require(bool ok, const std::string& field, const Value& value, const std::string& expected) {
  if (ok) return;
  std::ostringstream s;
  s << field << " is " << value << "; expected " << expected;
  throw std::invalid_argument(s.str());
}

}  // namespace vc3d::learning::detail
