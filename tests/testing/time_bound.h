#pragma once
// Wall-time bounds in tests describe optimised builds. Under AddressSanitizer (`make
// test-sanitize`) the same code runs several times slower, so a test states its bound as
// `seconds < kTimeBoundScale * bound`: the bound itself under Release, ten times it there.

namespace vc3d::testing {

#if defined(__SANITIZE_ADDRESS__)
inline constexpr double kTimeBoundScale = 10;
#else
inline constexpr double kTimeBoundScale = 1;
#endif

}  // namespace vc3d::testing
