#pragma once
// Reading the photographs of a NeRF dataset (private to vc3d_rendering): shared by the Blender
// loader and the capture loader so that both decode, composite and resize alike.

#include <array>
#include <filesystem>
#include <string>

#include <opencv2/core.hpp>
#include <torch/types.h>

namespace vc3d::rendering::nerf::detail {

/// The image at `file` as float32 RGB (CV_32FC3, RGB order) at its own size: 8- or 16-bit grey,
/// RGB or RGBA, RGBA composited as rgb * a + background * (1 - a). Throws vc3d::InputError
/// naming the file ("missing or unreadable image (<named_by>)", a channel count or bit depth
/// it does not read).
cv::Mat read_photo(const std::filesystem::path& file, const std::array<float, 3>& background,
                   const std::string& named_by);

/// `written`, a path a pose file (`source`) gives relative to `base`, checked on its text: not
/// empty, not absolute, not climbing out of `base` with ".." (folders linked into the dataset
/// are followed like any other); ".png" appended to a name without extension when
/// `png_if_bare`. Returns it relative to `base`. Throws vc3d::InputError naming `source` and
/// `where` ("frames[3]", "line 7").
std::filesystem::path path_inside(const std::filesystem::path& base, const std::string& written,
                                  const std::filesystem::path& source, const std::string& where,
                                  bool png_if_bare);

/// `rgb` (CV_32FC3) area-resized (INTER_AREA) to width x height when its size differs, as a
/// (height, width, 3) float32 tensor clamped to [0, 1].
torch::Tensor photo_tensor(const cv::Mat& rgb, int width, int height);

}  // namespace vc3d::rendering::nerf::detail
