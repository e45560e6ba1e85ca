#pragma once
// Perspective cameras in PyTorch3D's convention (docs/conventions.md, "rendering").
//
// World-to-view is a row-vector transform X_view = X_world R + T. The view frame has +X pointing
// left, +Y up and +Z into the scene; NDC x spans [-1, 1] across the image width (+1 at the left
// edge), y spans [-1, 1] across the height (+1 at the top), focal lengths are in NDC units:
//   x_ndc = fx * X_view / Z_view + px,   y_ndc = fy * Y_view / Z_view + py.

#include <array>
#include <cstdint>
#include <vector>

#include <torch/types.h>

namespace vc3d::rendering {

/// Image size in pixels. The course's configs write `image_size: [W, H]`.
struct ImageSize {
  std::int64_t width = 256;   // columns, > 0
  std::int64_t height = 256;  // rows, > 0
};

/// A pinhole camera. R and T share one floating dtype (float32 or float64); every ray and
/// projection built from the camera has that dtype.
struct PerspectiveCamera {
  torch::Tensor R;                               // (3, 3) world-to-view rotation, row-vector form
  torch::Tensor T;                               // (3,) world-to-view translation
  std::array<double, 2> focal_length{1.0, 1.0};  // (fx, fy) in NDC units
  std::array<double, 2> principal_point{0.0, 0.0};  // (px, py) in NDC units
  ImageSize image_size{};                        // pixels

  /// The camera centre in world coordinates, -T R^T, shape (3,).
  torch::Tensor center() const;
  /// A copy whose R and T have dtype `dtype` (torch::kFloat or torch::kDouble).
  PerspectiveCamera to(torch::Dtype dtype) const;
};

/// Throws std::invalid_argument naming the field when `camera` is malformed (R not (3, 3), T not
/// (3,), R and T of different or non-floating dtypes, focal length <= 0, image size <= 0).
void check_camera(const PerspectiveCamera& camera);

/// PyTorch3D's look_at_view_transform: a camera at `eye` looking at `at` with `up` roughly up.
/// z = normalize(at - eye), x = normalize(up x z), y = z x x; R = [x y z] (axes as columns),
/// T = -eye R. Float32 R and T. Throws std::invalid_argument when eye == at, when up is parallel
/// to the viewing direction, or when focal <= 0.
PerspectiveCamera look_at(const std::array<double, 3>& eye, const std::array<double, 3>& at,
                          const std::array<double, 3>& up, double focal = 1.0,
                          ImageSize image_size = {});

/// Options of the course's orbit path (framework-facts.md).
struct OrbitOptions {
  int n_views = 20;           // poses at theta = linspace(0, 2 pi, n_views + 1)[:-1], > 0
  double radius = 3.0;        // distance of the eye from the up axis, > 0
  bool z_up = false;          // false: the box orbit (up +Y); true: the lego orbit (up +Z)
  double height = 2.0;        // eye height along +Z for the lego orbit (ignored when !z_up)
  double focal = 1.0;         // NDC focal length (the course uses 1.0 for the box, 2.0 for lego)
  ImageSize image_size{};     // pixels
};

/// The course's GIF orbit, always looking at the origin:
/// up +Y: eye = (r cos(theta + pi/2), 0, -r sin(theta + pi/2));
/// up +Z: eye = (r cos(theta + pi/2), r sin(theta + pi/2), height).
/// Throws std::invalid_argument for n_views <= 0, radius <= 0 or focal <= 0.
std::vector<PerspectiveCamera> orbit_cameras(const OrbitOptions& options = {});

/// A camera from a Blender/NeRF camera-to-world matrix (OpenGL camera axes: +X right, +Y up,
/// looking down -Z) and the horizontal field of view `camera_angle_x` in radians.
/// R = R_c2w diag(-1, 1, -1), T = -t R, fx = 1 / tan(camera_angle_x / 2), fy = fx * W / H (square
/// pixels). `c2w` is (4, 4) or (3, 4), any floating dtype; the camera has c2w's dtype.
/// Throws std::invalid_argument for a bad shape or camera_angle_x outside (0, pi).
PerspectiveCamera camera_from_blender(const torch::Tensor& c2w, double camera_angle_x,
                                      ImageSize image_size);

/// Projects world points (..., 3) to (..., 3) holding (x_ndc, y_ndc, Z_view), Z_view the depth
/// along the optical axis in scene units. Points at Z_view = 0 project to +-inf.
/// TORCH_CHECKs that the last axis is 3.
torch::Tensor world_to_ndc(const torch::Tensor& points_world, const PerspectiveCamera& camera);

/// Continuous pixel coordinates (..., 2) as (column, row) of NDC points (..., 2): pixel centres
/// lie at x = linspace(+1, -1, W) and y = linspace(+1, -1, H), so pixel (0, 0) is (+1, +1).
torch::Tensor ndc_to_pixel(const torch::Tensor& xy_ndc, ImageSize image_size);

}  // namespace vc3d::rendering
