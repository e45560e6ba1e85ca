#pragma once
// The error type for inputs: a file or folder given to vc3d that is missing, unreadable or
// malformed. Tools report it as bad input (exit code 2) wherever it is thrown, unlike other
// std::runtime_error failures (exit code 1 once a run has started).

#include <stdexcept>

namespace vc3d {

/// A missing, unreadable or malformed input file; the message names the file and what is wrong.
struct InputError : std::runtime_error {
  using std::runtime_error::runtime_error;
};

}  // namespace vc3d
