#pragma once
// The similarity that brings a capture's poses into a NeRF field's box (docs/nerf.md, "Captures").
// A capture's world frame is whatever its tool chose (COLMAP: arbitrary origin, scale and axes);
// the field models a fixed box, so poses are re-centred and scaled once at load:
//   x_field = scale * (x_capture - centre),   x_capture = x_field / scale + centre.
// Directions are unchanged (no rotation), so a unit ray direction stays unit and a ray length t
// in the field's frame is t / scale in the capture's.

#include <array>
#include <string>

#include <torch/types.h>

namespace vc3d::rendering::nerf {

/// x_field = scale * (x_capture - centre). The identity is {0, 0, 0}, 1.
struct SceneTransform {
  std::array<double, 3> centre{0.0, 0.0, 0.0};  // capture frame, capture units
  double scale = 1.0;                           // field units per capture unit, > 0
};

/// How the centre and scale are chosen.
enum class PoseNormalization {
  none,     // the identity: poses as the capture wrote them (the Blender default)
  cameras,  // centre: the point nearest every optical axis (the mean camera centre when the
            // axes are near parallel, as in forward-facing captures); scale: the median camera
            // distance from it becomes NormalizationOptions::camera_radius
  points,   // centre and scale from the capture's 3D points (COLMAP's points3D), robustly:
            // the per-axis [q, 1 - q] quantile box, its centre, and its largest half side
            // becomes NormalizationOptions::points_half_extent
  bounds,   // LLFF's near/far bounds (NeRF's forward-facing convention): centre the mean camera
            // centre, scale such that 0.75 x the nearest near bound becomes 1 (the NDC near plane)
  automatic,  // "auto": bounds for LLFF captures; instant-ngp's frame for a transforms.json
              // that gives aabb_scale, scale or offset (its unit cube [0, 1]^3 becomes the
              // foreground [-1, 1]^3); points when the capture has 3D points, else cameras;
              // none for Blender
};

/// "none", "cameras", "points", "bounds" or "auto". Throws std::invalid_argument listing them.
PoseNormalization parse_pose_normalization(const std::string& name);
/// The name parse_pose_normalization reads.
std::string to_string(PoseNormalization mode);

/// Options of fit_scene_transform().
struct NormalizationOptions {
  PoseNormalization mode = PoseNormalization::automatic;  // see PoseNormalization
  double camera_radius = 4.0;       // cameras: median camera distance after scaling (the lego's
                                    // cameras sit at 4.03 from its centre), > 0
  double points_half_extent = 1.0;  // points: largest half side of the quantile box after
                                    // scaling, > 0
  double points_quantile = 0.02;    // points: q of the quantile box, in [0, 0.5)
};

/// Throws std::invalid_argument naming the first bad field.
void validate(const NormalizationOptions& options);

/// The transform of `options.mode` (automatic is resolved by the caller, see
/// load_capture_split; here it means points when `points` has rows, else cameras).
/// camera_to_world: (V, 4, 4) or (V, 3, 4), OpenGL camera axes (looking down -Z), any floating
/// dtype; points: (N, 3) or undefined / empty. Throws std::invalid_argument for bad shapes, for
/// points mode without points, for non-finite poses, and when the cameras (or the points)
/// coincide so that no scale can be chosen.
SceneTransform fit_scene_transform(const torch::Tensor& camera_to_world, const torch::Tensor& points,
                                   const NormalizationOptions& options);

/// Points (..., 3) of the capture's frame in the field's frame, in the input's dtype.
torch::Tensor to_field_frame(const torch::Tensor& points, const SceneTransform& transform);
/// Points (..., 3) of the field's frame in the capture's frame, in the input's dtype.
torch::Tensor to_capture_frame(const torch::Tensor& points, const SceneTransform& transform);
/// Camera-to-world poses (V, 4, 4) or (4, 4) (any axes convention) moved into the field's frame:
/// rotation kept, translation mapped by to_field_frame.
torch::Tensor poses_to_field_frame(const torch::Tensor& camera_to_world,
                                   const SceneTransform& transform);

}  // namespace vc3d::rendering::nerf
