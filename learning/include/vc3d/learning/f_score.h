#pragma once
// F-score of a predicted point set against a reference at a distance threshold (Tatarchenko et
// al., "What Do Single-view 3D Reconstruction Networks Learn?", CVPR 2019). Evaluation only.

#include <torch/types.h>

#include "vc3d/learning/nearest_neighbors.h"

namespace vc3d::learning {

/// Precision, recall and F-score at one threshold; each (B,) or a scalar, float64, in [0, 1].
struct FScore {
  torch::Tensor precision;  // fraction of predicted points within `threshold` of the reference
  torch::Tensor recall;     // fraction of reference points within `threshold` of the prediction
  torch::Tensor fscore;     // 2 P R / (P + R), 0 when P + R = 0
};

/// F-score of `pred` (B, N, 3) or (N, 3) against `ref` (B, M, 3) or (M, 3) at `threshold`
/// (scene units, Euclidean, a point counts when its nearest-neighbour distance is < threshold).
/// Throws std::invalid_argument when threshold is not finite and > 0, c10::Error on bad clouds.
FScore f_score(const torch::Tensor& pred, const torch::Tensor& ref, double threshold,
               const NeighborOptions& options = {});

}  // namespace vc3d::learning
