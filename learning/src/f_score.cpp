// F-score at a threshold from two exact nearest-neighbour searches.
#include "vc3d/learning/f_score.h"

#include <cmath>
#include <stdexcept>
#include <string>

#include <torch/utils.h>

namespace vc3d::learning {

FScore f_score(const torch::Tensor& pred, const torch::Tensor& ref, double threshold,
               const NeighborOptions& options) {
  if (!(std::isfinite(threshold) && threshold > 0))
    throw std::invalid_argument("f_score: threshold is " + std::to_string(threshold) +
                                "; expected a finite value > 0");
  torch::NoGradGuard no_grad;
  const NearestNeighbors pr = nearest_neighbors(pred, ref, options);
  const NearestNeighbors rp = nearest_neighbors(ref, pred, options);
  const double t2 = threshold * threshold;
  FScore out;
  out.precision = (pr.squared_distance.to(torch::kDouble) < t2).to(torch::kDouble).mean(-1);
  out.recall = (rp.squared_distance.to(torch::kDouble) < t2).to(torch::kDouble).mean(-1);
  const torch::Tensor sum = out.precision + out.recall;
  out.fscore = torch::where(sum > 0, 2 * out.precision * out.recall / sum.clamp_min(1e-300),
                            torch::zeros_like(sum));
  return out;
}

}  // namespace vc3d::learning
