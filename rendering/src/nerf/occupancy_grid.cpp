#include "vc3d/rendering/nerf/occupancy_grid.h"

#include <algorithm>
#include <stdexcept>

#include <torch/utils.h>

#include "vc3d/common/check.h"

namespace vc3d::rendering::nerf {

void validate(const OccupancyGridOptions& o) {
  for (int a = 0; a < 3; ++a)
    common::require(o.aabb[a + 3] > o.aabb[a], "OccupancyGridOptions.aabb extent on axis " + std::to_string(a),
            o.aabb[a + 3] - o.aabb[a], "> 0");
  common::require(o.resolution >= 1 && o.resolution <= 512, "OccupancyGridOptions.resolution", o.resolution, "1..512");
  common::require(o.decay >= 0 && o.decay <= 1, "OccupancyGridOptions.decay", o.decay, "in [0, 1]");
  common::require(o.threshold >= 0, "OccupancyGridOptions.threshold", o.threshold, ">= 0");
  common::require(o.step_size > 0, "OccupancyGridOptions.step_size", o.step_size, "> 0");
  common::require(o.cell_fraction > 0 && o.cell_fraction <= 1, "OccupancyGridOptions.cell_fraction", o.cell_fraction,
          "in (0, 1]");
}

OccupancyGrid::OccupancyGrid(const OccupancyGridOptions& options) : options_(options) {
  validate(options_);
  const std::int64_t g = options_.resolution;
  // Negative estimates mean "never evaluated" and count as occupied: the first updates carve the
  // empty space away.
  estimates_ = torch::full({g, g, g}, -1.0f, torch::kFloat);
  rebuild();
}

torch::Tensor OccupancyGrid::cell_centers() const {
  const std::int64_t g = options_.resolution;
  const auto idx = (torch::arange(g, torch::kFloat) + 0.5f) / float(g);
  auto grids = torch::meshgrid({idx, idx, idx}, "ij");
  auto unit = torch::stack({grids[0], grids[1], grids[2]}, -1).view({-1, 3});
  const auto lo = torch::tensor({options_.aabb[0], options_.aabb[1], options_.aabb[2]}, torch::kFloat);
  const auto hi = torch::tensor({options_.aabb[3], options_.aabb[4], options_.aabb[5]}, torch::kFloat);
  return lo + unit * (hi - lo);
}

void OccupancyGrid::update(const std::function<torch::Tensor(const torch::Tensor&)>& density,
                           at::Generator generator, bool all_cells, const GridUpdateShare& share) {
  common::require(share.parts >= 1, "GridUpdateShare.parts", share.parts, ">= 1");
  common::require(share.part >= 0 && share.part < share.parts, "GridUpdateShare.part", share.part,
                  "in [0, parts = " + std::to_string(share.parts) + ")");
  if (share.parts > 1 && !share.sum)
    throw std::invalid_argument("GridUpdateShare: `sum` is needed when parts > 1");
  torch::NoGradGuard no_grad;
  const std::int64_t g = options_.resolution;
  const std::int64_t cells = g * g * g;
  torch::Tensor index;
  if (all_cells || options_.cell_fraction >= 1.0) {
    index = torch::arange(cells, torch::kLong);
  } else {
    const std::int64_t k = std::max<std::int64_t>(1, std::int64_t(options_.cell_fraction * cells));
    index = torch::randint(cells, {k}, generator, torch::kLong);
  }
  const auto x = index.div(g * g, "floor"), y = index.div(g, "floor").remainder(g),
             z = index.remainder(g);
  const auto cell = torch::stack({x, y, z}, -1).to(torch::kFloat);
  const auto unit = (cell + torch::rand({index.size(0), 3}, generator, torch::kFloat)) / float(g);
  const auto lo = torch::tensor({options_.aabb[0], options_.aabb[1], options_.aabb[2]}, torch::kFloat);
  const auto hi = torch::tensor({options_.aabb[3], options_.aabb[4], options_.aabb[5]}, torch::kFloat);
  const auto points = lo + unit * (hi - lo);
  const std::int64_t k = points.size(0);
  const std::int64_t begin = k * share.part / share.parts, end = k * (share.part + 1) / share.parts;
  const std::int64_t chunk = 1 << 16;
  std::vector<torch::Tensor> parts;
  for (std::int64_t s = begin; s < end; s += chunk)
    parts.push_back(density(points.narrow(0, s, std::min(chunk, end - s))).to(torch::kFloat).view({-1}));
  torch::Tensor sigma = parts.empty() ? torch::zeros({0}, torch::kFloat) : torch::cat(parts);
  if (share.parts > 1) {
    torch::Tensor all = torch::zeros({k}, torch::kFloat);
    all.narrow(0, begin, end - begin).copy_(sigma);
    share.sum(all);
    TORCH_CHECK(all.sizes() == torch::IntArrayRef{k}, "GridUpdateShare.sum changed the shape");
    sigma = all;
  }
  auto flat = estimates_.view({-1});
  // Decay every known estimate, then keep the larger of decayed and fresh values at the
  // evaluated cells (a never-evaluated cell takes the fresh value).
  flat.copy_(torch::where(flat >= 0, flat * float(options_.decay), flat));
  const auto old = flat.index({index});
  flat.index_put_({index}, torch::where(old < 0, sigma, torch::maximum(old, sigma)));
  rebuild();
}

void OccupancyGrid::rebuild() {
  const auto known = estimates_ >= 0;
  const auto n_known = known.sum().item<std::int64_t>();
  const double mean =
      n_known > 0 ? (estimates_ * known.to(torch::kFloat)).sum().item<double>() / double(n_known) : 0.0;
  const double cut = std::min(options_.threshold / options_.step_size, mean);
  occupied_ = (estimates_ < 0) | (estimates_ > float(cut));
}

double OccupancyGrid::occupancy() const { return occupied_.to(torch::kFloat).mean().item<double>(); }

void OccupancyGrid::set_estimates(const torch::Tensor& estimates) {
  const std::int64_t g = options_.resolution;
  TORCH_CHECK(estimates.dim() == 3 && estimates.size(0) == g && estimates.size(1) == g &&
                  estimates.size(2) == g,
              "OccupancyGrid::set_estimates: expected (", g, ", ", g, ", ", g, "), got ",
              estimates.sizes());
  estimates_ = estimates.to(torch::kFloat).contiguous().clone();
  rebuild();
}

}  // namespace vc3d::rendering::nerf
