// libFuzzer target: the .npy reader behind LLFF's poses_bounds.npy
// (vc3d::rendering::nerf::detail::parse_npy_matrix, private to vc3d::rendering).
// Expected: a 2-D float64 tensor whose element count matches the data, or vc3d::InputError.
#include <cstdlib>
#include <string>

#include "fuzz_common.h"
#include "vc3d/common/input_error.h"
#include "../../rendering/src/nerf/npy_matrix.h"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  const std::string bytes(reinterpret_cast<const char*>(data), size);
  try {
    const auto m = vc3d::rendering::nerf::detail::parse_npy_matrix(bytes, "fuzz.npy");
    if (m.dim() != 2 || m.scalar_type() != torch::kDouble || std::size_t(m.numel()) * 4 > size) std::abort();
  } catch (const vc3d::InputError&) {
  }
  return 0;
}
