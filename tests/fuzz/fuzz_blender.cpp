// libFuzzer target: the Blender transforms_*.json loader. The input is transforms_train.json of a
// dataset folder that holds one 4x4 RGBA image, train/a.png (so frames naming it load).
// Expected: a BlenderSplit, or std::runtime_error (vc3d::InputError) / std::invalid_argument.
#include <stdexcept>

#include <torch/types.h>

#include "fuzz_common.h"
#include "vc3d/rendering/image_io.h"
#include "vc3d/rendering/nerf/blender_dataset.h"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  namespace fs = std::filesystem;
  static const fs::path root = [] {
    const fs::path r = vc3d::fuzz::scratch() / "blender";
    fs::create_directories(r / "train");
    vc3d::rendering::write_png(r / "train" / "a.png", torch::full({4, 4, 4}, 0.5f));
    return r;
  }();
  vc3d::fuzz::write_bytes(root / "transforms_train.json", data, size);
  vc3d::rendering::nerf::BlenderOptions options;
  options.width = options.height = 2;
  try {
    const auto split = vc3d::rendering::nerf::load_blender_split(root, "train", options);
    (void)split.images.sum().item<float>();
  } catch (const std::runtime_error&) {
  } catch (const std::invalid_argument&) {
  }
  return 0;
}
