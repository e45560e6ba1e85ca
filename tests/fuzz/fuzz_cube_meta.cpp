// libFuzzer target: the cube data set's meta.json (vc3d::learning::read_cube_meta).
// Expected: a CubeDatasetMeta within its documented ranges, or std::runtime_error (InputError).
#include <cstdlib>
#include <stdexcept>

#include "fuzz_common.h"
#include "vc3d/learning/cube_dataset.h"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  const auto dir = vc3d::fuzz::scratch() / "cubes";
  std::filesystem::create_directories(dir);
  vc3d::fuzz::write_bytes(dir / "meta.json", data, size);
  try {
    const auto meta = vc3d::learning::read_cube_meta(dir);
    if (!(meta.focal > 0) || meta.num_cubes < 1 || meta.views_per_cube < 1 || meta.image_size < 8) std::abort();
  } catch (const std::runtime_error&) {
  }
  return 0;
}
