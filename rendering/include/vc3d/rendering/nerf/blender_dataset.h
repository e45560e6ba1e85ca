#pragma once
// The Blender (NeRF-synthetic) dataset format: transforms_{train,val,test}.json beside RGBA PNGs.
// JSON: {"camera_angle_x": fov_x in radians, "frames": [{"file_path": "./train/r_0",
// "transform_matrix": 4x4 camera-to-world, OpenGL camera axes (+X right, +Y up, looking -Z)}]}.
// file_path is relative to the dataset folder; ".png" is appended when it has no extension.

#include <array>
#include <filesystem>
#include <string>
#include <vector>

#include <torch/types.h>

#include "vc3d/rendering/camera.h"

namespace vc3d::rendering::nerf {

/// Options of load_blender_split().
struct BlenderOptions {
  int width = 128;                             // output width in pixels (INTER_AREA resize), > 0
  int height = 128;                            // output height in pixels, > 0
  std::array<float, 3> background = {0, 0, 0};  // RGB the RGBA images are composited on, [0, 1]
  int max_views = 0;                           // keep the first max_views frames (0: all)
};

/// Throws std::invalid_argument naming the first bad field.
void validate(const BlenderOptions& options);

/// One split of a Blender dataset, resized and composited.
struct BlenderSplit {
  torch::Tensor images;           // (V, H, W, 3) float32 RGB in [0, 1], composited on background
  torch::Tensor camera_to_world;  // (V, 4, 4) float32, Blender/OpenGL camera axes, world frame
  std::vector<PerspectiveCamera> cameras;  // V cameras in vc3d's convention (camera_from_blender)
  double camera_angle_x = 0;      // horizontal field of view, radians
  double focal_px = 0;            // 0.5 W / tan(0.5 camera_angle_x), pixels at the output size
  int width = 0, height = 0;      // output size
  std::vector<std::filesystem::path> files;  // the image files read
};

/// Reads split `split` ("train", "val", "test") of the dataset in `root`.
/// Throws std::runtime_error naming the file for a missing JSON or image, malformed JSON (or a
/// missing/ill-typed field), an image that is not 3- or 4-channel 8/16-bit, images of different
/// sizes in one split, an aspect ratio that differs from the requested size's, and any
/// file_path that is absolute or leaves `root` (after resolving "..", symlinks included).
/// Throws std::invalid_argument for bad options.
BlenderSplit load_blender_split(const std::filesystem::path& root, const std::string& split,
                                const BlenderOptions& options);

/// All rays of every view of `split`, view-major then row-major over pixels:
/// origins (V*H*W, 3), directions (V*H*W, 3) unit, world frame, float32.
std::pair<torch::Tensor, torch::Tensor> split_rays(const BlenderSplit& split);

}  // namespace vc3d::rendering::nerf
