#pragma once
// Normalised device coordinates for forward-facing captures (Mildenhall et al. 2020, appendix C;
// NeRF's ndc_rays for LLFF): a camera frustum from its near plane to infinity becomes the cube
// [-1, 1]^3, linear in the image plane and in disparity along the view axis, so a field over the
// cube resolves near content finely and the far background coarsely, and nothing lies outside.
// The reference frame is the average camera: origin at the mean camera centre, axes the mean
// camera's (OpenGL: +x right, +y up, looking down -z). A world ray (o, d) is moved into that
// frame, shifted to the near plane z = -near, and mapped to
//   o' = (-fx o_x / o_z, -fy o_y / o_z, 1 + 2 near / o_z)
//   d' = (-fx (d_x / d_z - o_x / o_z), -fy (d_y / d_z - o_y / o_z), -2 near / o_z)
// with fx = 2 f / W, fy = 2 f / H (the reference camera's NDC focal lengths). Sampling t in
// [0, 1) along (o', d') covers the ray from the near plane to infinity (z' from -1 to 1).
#include <array>
#include <string>
#include <vector>

#include <torch/types.h>

namespace vc3d::rendering::nerf {

/// The NDC space of a forward-facing capture. Frames and units: the field's frame.
struct NdcSpace {
  bool enabled = false;                    // false: rays are rendered as they are
  std::array<double, 9> rotation{1, 0, 0, 0, 1, 0, 0, 0, 1};  // reference camera-to-world, row-major 3x3
  std::array<double, 3> origin{0, 0, 0};   // reference camera centre
  double focal_x = 2.0;                    // 2 f / W of the reference camera (NDC units), > 0
  double focal_y = 2.0;                    // 2 f / H, > 0
  double near = 1.0;                       // near plane distance along the view axis, > 0
};

/// Throws std::invalid_argument naming the first bad field (when enabled).
void validate(const NdcSpace& ndc);

/// The NDC space of the cameras camera_to_world (V, 4, 4) or (V, 3, 4) (OpenGL axes, field
/// frame) with horizontal and vertical focal lengths focal_x = 2 fx / W and focal_y = 2 fy / H
/// (NDC units, the first camera's) and near plane `near` (field units): the rotation is the
/// average camera's (mean back axis, mean up axis made orthogonal to it), the origin the mean
/// camera centre. Throws std::invalid_argument for bad shapes or non-positive values.
NdcSpace fit_ndc_space(const torch::Tensor& camera_to_world, double focal_x, double focal_y, double near);

/// Rays origins, directions (R, 3) (world, float32 or float64) in `ndc` (which must be
/// enabled): {origins', directions'} in the input dtype, as the formula at the top. Rays that
/// point away from the view axis (d_z >= 0 in the reference frame) cannot reach the far plane;
/// they are turned to d_z = -1e-6 first. TORCH_CHECKs shapes.
std::vector<torch::Tensor> ndc_rays(const torch::Tensor& origins, const torch::Tensor& directions,
                                    const NdcSpace& ndc);

/// World points (N, 3) of NDC points (N, 3) of `ndc` (enabled), z' in [-1, 1): the inverse of
/// the point map behind ndc_rays, p' = (-fx x / z, -fy y / z, 1 + 2 near / z) in the reference
/// frame, so z = 2 near / (z' - 1), x = -x' z / fx, y = -y' z / fy, then to the world. z' -> 1 is
/// infinitely far: callers clip. Input dtype kept. Throws std::invalid_argument when not
/// enabled; TORCH_CHECKs shapes and z' < 1.
torch::Tensor ndc_to_world(const torch::Tensor& points, const NdcSpace& ndc);

/// Whether cameras camera_to_world (V, 4, 4) look one way: every view axis within
/// `max_angle_deg` of the mean view axis (forward-facing captures such as LLFF's), as opposed to
/// cameras around an object (360 degrees).
bool is_forward_facing(const torch::Tensor& camera_to_world, double max_angle_deg = 30.0);

}  // namespace vc3d::rendering::nerf
