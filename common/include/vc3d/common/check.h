#pragma once
// Argument checks for option structs and function inputs: one helper, one message format,
//   "<what> = <value>, expected <expected>"  (std::invalid_argument),
// e.g. require(o.step_size > 0, "MarchOptions.step_size", o.step_size, "> 0").

#include <sstream>
#include <stdexcept>
#include <string>

namespace vc3d::common {

/// Throws std::invalid_argument("<what> = <value>, expected <expected>") unless `ok`.
/// `value` is anything with operator<< (a number, a string).
template <typename Value>
void require(bool ok, const std::string& what, const Value& value, const std::string& expected) {
  if (ok) return;
  std::ostringstream s;
  s << what << " = " << value << ", expected " << expected;
  throw std::invalid_argument(s.str());
}

}  // namespace vc3d::common
