#pragma once
// The noise level of points sampled from a surface, estimated from the data, so that a
// reconstruction can average noise it measured instead of a knob the user tunes.

#include <cstdint>
#include <vector>

#include "vc3d/geometry/types.h"

namespace vc3d::geometry {

/// Options of estimate_noise.
struct NoiseOptions {
  int k = 32;                      // neighbours of each point's plane fit (8..256)
  std::int64_t max_points = 65536; // points whose neighbourhood is fitted: every s-th, s = ceil(N / max)
};

/// Noise of `points` (N x 3) as the standard deviation of their distances from the surface:
/// each sampled point's k nearest neighbours (among all N) get a local height field over their
/// least-squares plane (a quadric, w = a u^2 + b u v + c v^2 + d u + e v + f), whose residual
/// RMS, corrected for its six fitted parameters (sqrt(RSS / (k - 6))), is that neighbourhood's
/// noise; the median over the sampled points is returned, so outliers, edges and thin parts do
/// not move it. The quadric absorbs the surface's curvature, so clean samples of a smooth
/// surface give nearly 0 (the third-order remainder). Noise comparable to the neighbourhood's
/// radius (a point set far denser in space than on the surface) is underestimated: the
/// neighbourhood then lies inside the noisy shell.
/// Deterministic: the same points give the same value whatever the thread count. Units of the
/// points. Returns 0 for fewer than k + 1 points. Throws std::invalid_argument for non-finite
/// points or options out of range.
double estimate_noise(const Points& points, const NoiseOptions& options = {});

/// Moves each point of `cloud` (N x 3 points, with or without unit normals) onto a weighted
/// least-squares plane of the points within `radius`: one step of a point-set-surface projection
/// (Alexa et al. 2003), which averages noise across the neighbourhood. Planes are fitted at
/// every `fit_stride`-th point, in a window centred on it and then on the window's weighted
/// mean, from the neighbours whose normals face the site's way when the cloud has normals (the
/// far side of a thin part faces the other way), with Wendland weights (1 - r/h)^4 (4 r/h + 1) times `weights`, e.g.
/// the input points each representative stands for; empty: 1 each) and every point takes the
/// plane of the nearest of them (its own when fit_stride is 1), with that plane's normal
/// oriented as its own. A window centred off the surface by z has its mean off by about
/// z sigma^2 / (s_w^2 + sigma^2) (s_w the weights' spread, about 0.3 radius), so two centrings
/// with `radius` six noise deviations leave a few per cent of the noise; the plane shrinks a surface of curvature
/// k by about k E_w[s^2] / 2, so it should not be far larger. A site whose neighbourhood is
/// degenerate (fewer than three points, or collinear) moves nothing. The points are read from
/// `cloud` only (a Jacobi step): the result does not depend on the thread count.
/// Throws std::invalid_argument for a radius that is not positive and finite, weights of
/// another length or fit_stride outside [1, 64].
/// `offsets` (optional): each point's distance from its plane (how far it moved), NaN for a
/// point whose nearest site had no plane.
PointCloud project_to_local_planes(const PointCloud& cloud, double radius,
                                   const std::vector<std::int32_t>& weights = {}, int fit_stride = 1,
                                   std::vector<double>* offsets = nullptr);

}  // namespace vc3d::geometry
