// Renders the course's box through the installed API and checks the centre pixel's depth.
#include <cmath>
#include <iostream>
#include <memory>

#include <vc3d/rendering.h>

#include <torch/utils.h>

int main() {
  namespace vr = vc3d::rendering;
  torch::NoGradGuard no_grad;
  auto box = std::make_shared<vr::SdfVolume>(
      std::make_shared<vr::BoxSdf>(std::array<double, 3>{0, 0, 0}, std::array<double, 3>{1.75, 1.75, 1.75}));
  const auto camera = vr::look_at({0, 0, -3}, {0, 0, 0}, {0, 1, 0}, 1.0, {9, 9});
  const auto out = vr::render(*box, vr::StratifiedSampler(64, 0.0, 5.0), camera);
  const double depth = out.depth[4][4].item<double>();
  std::cout << "centre depth " << depth << " (box entry 2.125)\n";
  return std::abs(depth - 2.125) < 5.0 / 63.0 ? 0 : 1;
}
