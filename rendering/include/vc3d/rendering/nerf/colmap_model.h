#pragma once
// A COLMAP sparse model (cameras, images, points3D) read from its text (.txt) or binary (.bin)
// files, as COLMAP's `model_converter` writes them (https://colmap.github.io/format.html).
// Conventions kept as COLMAP defines them: an image's pose is world-to-camera, X_cam = R(q) X + t,
// with the quaternion q = (qw, qx, qy, qz) and OpenCV camera axes (+X right, +Y down, looking
// down +Z); pixel coordinates put the top-left corner of the image at (0, 0), so the centre of
// the top-left pixel is (0.5, 0.5).

#include <array>
#include <cstdint>
#include <filesystem>
#include <map>
#include <string>
#include <vector>

#include <torch/types.h>

namespace vc3d::rendering::nerf {

/// The camera models read. Parameters per model, in COLMAP's order:
/// SIMPLE_PINHOLE f cx cy; PINHOLE fx fy cx cy; SIMPLE_RADIAL f cx cy k; RADIAL f cx cy k1 k2;
/// OPENCV fx fy cx cy k1 k2 p1 p2. Other models (fisheye, FULL_OPENCV, FOV, ...) are refused.
enum class ColmapCameraModel { simple_pinhole = 0, pinhole = 1, simple_radial = 2, radial = 3, opencv = 4 };

/// A camera's model as COLMAP names it ("PINHOLE", ...).
std::string to_string(ColmapCameraModel model);

/// A pinhole camera with OpenCV's radial-tangential distortion (Brown-Conrady) in pixels:
/// for normalised coordinates (x, y) = (X / Z, Y / Z), r^2 = x^2 + y^2,
///   x_d = x (1 + k1 r^2 + k2 r^4 + k3 r^6) + 2 p1 x y + p2 (r^2 + 2 x^2),
///   y_d = y (1 + k1 r^2 + k2 r^4 + k3 r^6) + p1 (r^2 + 2 y^2) + 2 p2 x y,
///   u = fx x_d + cx,  v = fy y_d + cy   (COLMAP's pixel frame, top-left corner at (0, 0)).
struct PixelCamera {
  int width = 0, height = 0;  // pixels, > 0
  double fx = 0, fy = 0;      // focal lengths, pixels, > 0
  double cx = 0, cy = 0;      // principal point, pixels
  double k1 = 0, k2 = 0, k3 = 0, p1 = 0, p2 = 0;  // distortion; all zero: a pinhole

  bool distorted() const { return k1 != 0 || k2 != 0 || k3 != 0 || p1 != 0 || p2 != 0; }
};

/// One camera of cameras.txt / cameras.bin.
struct ColmapCamera {
  ColmapCameraModel model = ColmapCameraModel::pinhole;
  PixelCamera intrinsics;  // the model's parameters in the general form
};

/// One registered image of images.txt / images.bin (its 2D points are skipped).
struct ColmapImage {
  std::array<double, 4> q_world_to_camera{1, 0, 0, 0};  // (qw, qx, qy, qz), unit after reading
  std::array<double, 3> t_world_to_camera{0, 0, 0};     // X_cam = R(q) X_world + t
  std::uint32_t camera_id = 0;
  std::string name;  // image file name relative to the images folder
};

/// A sparse model: cameras by id, images in the model's order, the 3D points' positions.
struct ColmapModel {
  std::map<std::uint32_t, ColmapCamera> cameras;
  std::vector<ColmapImage> images;
  torch::Tensor points;  // (N, 3) float64, world frame (N may be 0)
};

/// Reads `dir`/{cameras,images,points3D}.bin when all three exist, else the .txt forms (a
/// missing points3D gives no points). Throws vc3d::InputError naming the file for a missing
/// file, a truncated or malformed record, an unsupported camera model (listing the supported
/// ones), a non-finite or zero quaternion, translation or point, a non-positive size or focal
/// length, an image whose camera id is not in the cameras file, and counts that exceed the file.
ColmapModel read_colmap_model(const std::filesystem::path& dir);

/// Rotation matrix (3, 3) float64 of a unit quaternion (qw, qx, qy, qz), Hamilton convention as
/// COLMAP's (q and -q give the same matrix).
torch::Tensor quaternion_to_rotation(const std::array<double, 4>& q);

/// Camera-to-world (4, 4) float64 in OpenGL camera axes (+X right, +Y up, looking down -Z, the
/// Blender / nerfstudio convention) of a COLMAP image: R_c2w = R(q)^T diag(1, -1, -1),
/// centre -R(q)^T t.
torch::Tensor camera_to_world_opengl(const ColmapImage& image);

}  // namespace vc3d::rendering::nerf
