#pragma once
// Per-image appearance: how one photograph's colours differ from the scene's. Phone captures
// change exposure and white balance from frame to frame; both act on a pixel's colour as an
// affine map c' = A c + b (a gain per channel, a channel mix for white balance, an offset for
// black level), the same for every pixel of the image. vc3d learns one such map per training
// image beside the field (docs/nerf.md, "Appearance"):
// - the field's inputs stay (x, d): nothing per sample, the map is applied to the composited
//   colour of each ray, so it costs 12 parameters an image and no field evaluation;
// - a map cannot carry geometry or view-dependent colour (it is constant over the image), which
//   a latent code fed to the colour MLP (NeRF-W, nerfacto) can absorb;
// - a test image has no learned map: evaluation states its protocol (AppearanceEval) and
//   fit_appearance fits a map in closed form (linear least squares) where one is fitted.
// Shapes: maps (V, 3, 4) float32, row-major [A | b] with A (3, 3) and b (3); colours (R, 3).

#include <cstdint>
#include <string>

#include <torch/types.h>

namespace vc3d::rendering::nerf {

/// off: the rendered colour is the image's (synthetic renders, fixed exposure);
/// affine: one learned map per training image.
enum class AppearanceModel { off, affine };
/// "off", "affine".
std::string to_string(AppearanceModel model);
/// Throws std::invalid_argument listing the valid names.
AppearanceModel parse_appearance_model(const std::string& name);

/// (n_images, 3, 4) identity maps [I | 0], float32. Throws std::invalid_argument for
/// n_images < 1.
torch::Tensor identity_appearance(std::int64_t n_images);

/// A rgb + b: rgb (R, 3) with maps (R, 3, 4), one per ray, or rgb of any shape (..., 3) (an
/// image (H, W, 3)) with one map (3, 4) for all -> the shape of rgb. Differentiable in both; not
/// clamped (the loss pulls it into [0, 1]). Identity maps return rgb unchanged bit for bit.
/// Throws std::invalid_argument for other shapes.
torch::Tensor apply_appearance(const torch::Tensor& rgb, const torch::Tensor& maps);

/// The map (3, 4) minimising sum_i |A rendered_i + b - target_i|^2 over N pixels, rendered and
/// target (N, 3): linear least squares in double precision, with a ridge of `ridge` * N pulling
/// towards the identity so that a degenerate set (one colour, N < 4) returns a finite map close
/// to it. Throws std::invalid_argument for mismatched shapes or N = 0.
torch::Tensor fit_appearance(const torch::Tensor& rendered, const torch::Tensor& target,
                             double ridge = 1e-6);

/// The mean of maps (V, 3, 4): (3, 4), the map used for views without one of their own.
torch::Tensor mean_appearance(const torch::Tensor& maps);

/// A held-out view scored by the protocols of docs/nerf.md, "Appearance".
struct AppearanceScores {
  double psnr = 0, ssim = 0;            // dB, [0, 1]: with `map` (the training maps' mean), or
                                        // the render as it is when there is no map
  double psnr_no_map = 0;               // dB: the render as it is
  double psnr_right_half = 0;           // dB: columns [W/2, W), with `map` when given
  double psnr_right_half_fit_left = 0;  // dB: columns [W/2, W) after a map fitted (fit_appearance)
                                        // on columns [0, W/2) of the render and the photograph
};

/// Scores `render` (H, W, 3), made without any map, against `photo` (H, W, 3); `map` (3, 4) or
/// undefined. Throws std::invalid_argument for other shapes or W < 2.
AppearanceScores score_view(const torch::Tensor& render, const torch::Tensor& photo,
                            const torch::Tensor& map = {});

}  // namespace vc3d::rendering::nerf
