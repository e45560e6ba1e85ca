#pragma once
// Camera paths for rendering a capture (docs/nerf.md, "Renders"): poses are camera-to-world
// matrices (N, 4, 4), OpenGL camera axes (+X right, +Y up, looking down -Z), float64, in the
// field's frame; turn them into cameras with camera_from_pixels (capture_dataset.h).
// - interpolate_poses: a smooth path through the training cameras in their order (a phone
//   video's frames), as nerfstudio's `interpolate` path;
// - spiral_poses: NeRF's spiral for forward-facing captures (its LLFF videos), around the mean
//   pose, looking at a focus depth between the near and far bounds;
// - orbit_poses: a circle around an up axis estimated from the cameras (estimate_up), for object
//   captures whose frame is not the lego's +Z up.

#include <array>
#include <string>

#include <torch/types.h>

namespace vc3d::rendering::nerf {

/// The paths below.
enum class CameraPath { orbit, interpolate, spiral };
/// "orbit", "interpolate", "spiral".
std::string to_string(CameraPath path);
/// Throws std::invalid_argument listing the valid names.
CameraPath parse_camera_path(const std::string& name);

/// The capture's up direction: the normalised sum of the cameras' +Y axes, (x, y, z).
/// camera_to_world (V, 4, 4) or (V, 3, 4), any floating dtype. Throws std::invalid_argument for
/// V = 0, bad shapes, or up axes that cancel out (|sum| < 1e-6 V).
std::array<double, 3> estimate_up(const torch::Tensor& camera_to_world);

/// n_frames poses (n_frames, 4, 4) through the V >= 2 cameras in order: frame k at the path
/// parameter u = k (V - 1) / (n_frames - 1), camera i at u = i exactly (the first and last
/// frames are the first and last cameras). Centres on a Catmull-Rom spline through the camera
/// centres (C1; the end segments use mirrored neighbours), rotations by slerp between
/// consecutive cameras (the shorter arc). Throws std::invalid_argument for V < 2, n_frames < 2,
/// bad shapes or non-finite poses.
torch::Tensor interpolate_poses(const torch::Tensor& camera_to_world, int n_frames);

/// NeRF's spiral (Mildenhall et al. 2020, the LLFF render path): the mean pose (mean centre,
/// mean backward and up axes), radii the 90th percentile of the camera centres' offsets from
/// it along its axes, looking at the point `focus` in front of it along its viewing axis, the
/// eye at centre + R (r_x cos theta, -r_y sin theta, -r_z sin(theta / 2)) for theta over
/// `rotations` turns, n_frames poses (n_frames, 4, 4), up the mean up axis. focus <= 0 chooses
/// NeRF's: 1 / (0.25 / (0.9 near) + 0.75 / (5 far)) when near > 0 and far > near, else the
/// distance along the viewing axis to the point nearest the field's origin (at least the
/// cameras' spread). Throws std::invalid_argument for V < 1, n_frames < 1 or bad shapes.
torch::Tensor spiral_poses(const torch::Tensor& camera_to_world, int n_frames, double near = 0,
                           double far = 0, double rotations = 2, double focus = 0);

/// n_frames poses on a circle of `radius` around the axis `up` through the origin, `height`
/// above the origin along it, looking at the origin: the course's lego orbit (orbit_cameras,
/// up +Z) rotated so that +Z becomes `up`. Throws std::invalid_argument for n_frames < 1,
/// radius <= 0 or |up| = 0.
torch::Tensor orbit_poses(const std::array<double, 3>& up, double radius, double height, int n_frames);

}  // namespace vc3d::rendering::nerf
