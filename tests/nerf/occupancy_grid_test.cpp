// OccupancyGrid against per-cell loops: cell centres, where updates evaluate the density, the
// bitfield of a density that is constant on each cell (exact answer), decay, partial updates,
// an update shared over processes against one process's.
#include <cmath>
#include <vector>

#include <ATen/CPUGeneratorImpl.h>
#include <boost/test/unit_test.hpp>
#include <torch/types.h>

#include "compare_tensor.h"
#include "vc3d/rendering/nerf/occupancy_grid.h"

namespace rn = vc3d::rendering::nerf;
using vc3d::testing::all_close;

namespace {

rn::OccupancyGridOptions box_options(int resolution) {
  rn::OccupancyGridOptions o;
  o.aabb = {-1, -2, 0, 1, 2, 4};
  o.resolution = resolution;
  return o;
}

}  // namespace

BOOST_AUTO_TEST_SUITE(occupancy_grid)

BOOST_AUTO_TEST_CASE(cell_centers_match_a_loop_in_bitfield_order) {
  const int G = 4;
  const rn::OccupancyGrid grid(box_options(G));
  const auto centers = grid.cell_centers();
  auto expected = torch::empty({G * G * G, 3}, torch::kDouble);
  const double lo[3] = {-1, -2, 0}, size[3] = {2, 4, 4};
  for (int x = 0; x < G; ++x)
    for (int y = 0; y < G; ++y)
      for (int z = 0; z < G; ++z) {
        const int c[3] = {x, y, z};
        for (int a = 0; a < 3; ++a) expected[(x * G + y) * G + z][a] = lo[a] + (c[a] + 0.5) / G * size[a];
      }
  BOOST_TEST(all_close(centers, expected, 1e-6));
}

BOOST_AUTO_TEST_CASE(a_full_update_marks_exactly_the_dense_cells_then_decays) {
  const int G = 8;
  rn::OccupancyGrid grid(box_options(G));
  BOOST_TEST(grid.occupancy() == 1.0);  // never evaluated: occupied
  auto gen = at::detail::createCPUGenerator(3);
  // Density 1000 where x > 0, else 0: constant on every cell (the cell faces lie on x = 0), so
  // cells x >= G / 2 hold 1000 and the rest 0; the cut is min(threshold / step, mean) = 1.
  torch::Tensor seen;
  grid.update([&](const torch::Tensor& p) {
    seen = p;
    return (p.select(1, 0) > 0).to(torch::kFloat) * 1000;
  }, gen, /*all_cells=*/true);
  // Every cell was evaluated once, at a point inside it.
  const auto lo = torch::tensor({-1.0, -2.0, 0.0}), size = torch::tensor({2.0, 4.0, 4.0});
  const auto cell = ((seen.to(torch::kDouble) - lo) / size * G).floor().to(torch::kLong);
  const auto index = (cell.select(1, 0) * G + cell.select(1, 1)) * G + cell.select(1, 2);
  BOOST_TEST(torch::equal(index, torch::arange(G * G * G, torch::kLong)));
  for (int x = 0; x < G; ++x)
    for (int y = 0; y < G; ++y)
      for (int z = 0; z < G; ++z)
        BOOST_TEST(grid.occupied()[x][y][z].item<bool>() == (x >= G / 2));
  BOOST_TEST(grid.occupancy() == 0.5);
  // Zero density everywhere: estimates decay by `decay` (the maximum of decayed and fresh).
  grid.update([](const torch::Tensor& p) { return torch::zeros({p.size(0)}); }, gen, true);
  const auto expected = (torch::arange(G).view({G, 1, 1}) >= G / 2).to(torch::kFloat).expand({G, G, G}) *
                        (1000.0f * 0.95f);
  BOOST_TEST(all_close(grid.estimates(), expected, 1e-3));
}

BOOST_AUTO_TEST_CASE(a_partial_update_evaluates_a_fraction_of_the_cells) {
  const int G = 8;
  auto options = box_options(G);
  options.cell_fraction = 0.25;
  rn::OccupancyGrid grid(options);
  auto gen = at::detail::createCPUGenerator(4);
  std::int64_t evaluated = 0;
  grid.update([&](const torch::Tensor& p) {
    evaluated += p.size(0);
    return torch::full({p.size(0)}, 5.0f);
  }, gen);
  BOOST_TEST(evaluated == G * G * G / 4);
  const auto known = (grid.estimates() >= 0).sum().item<std::int64_t>();
  BOOST_TEST(known > 0);
  BOOST_TEST(known <= evaluated);  // random cells, some drawn twice
  // set_estimates round-trips and rebuilds the bitfield.
  rn::OccupancyGrid copy(options);
  copy.set_estimates(grid.estimates());
  BOOST_TEST(torch::equal(copy.occupied(), grid.occupied()));
  BOOST_CHECK_THROW(copy.set_estimates(torch::zeros({G, G, G + 1})), c10::Error);
}

BOOST_AUTO_TEST_CASE(an_update_shared_over_processes_equals_one_process_update) {
  // Three "processes" each evaluate their third of the drawn cells; `sum` adds their vectors
  // (computed first, as an all-reduce would deliver them). Every grid then equals the grid of
  // one process that evaluated all cells, bit for bit.
  const int G = 8, parts = 3;
  auto options = box_options(G);
  options.cell_fraction = 0.3;
  auto density = [](const torch::Tensor& p) { return 100 * torch::exp(-(p * p).sum(1)); };
  const auto seeded = [] { return at::detail::createCPUGenerator(5); };
  rn::OccupancyGrid one(options);
  one.update(density, seeded());
  const std::int64_t k = std::int64_t(0.3 * G * G * G);
  std::vector<torch::Tensor> vectors(parts);
  for (int part = 0; part < parts; ++part) {
    rn::OccupancyGrid probe(options);
    std::int64_t evaluated = 0;
    probe.update([&](const torch::Tensor& p) { evaluated += p.size(0); return density(p); }, seeded(),
                 false, {part, parts, [&](torch::Tensor& d) { vectors[std::size_t(part)] = d.clone(); }});
    const std::int64_t begin = k * part / parts, end = k * (part + 1) / parts;
    BOOST_TEST(evaluated == end - begin);
    const torch::Tensor& v = vectors[std::size_t(part)];
    BOOST_TEST_REQUIRE(v.numel() == k);
    BOOST_TEST(v.narrow(0, 0, begin).abs().sum().item<double>() == 0.0);
    BOOST_TEST(v.narrow(0, end, k - end).abs().sum().item<double>() == 0.0);
    BOOST_TEST(v.narrow(0, begin, end - begin).min().item<double>() > 0.0);
  }
  for (int part = 0; part < parts; ++part) {
    rn::OccupancyGrid grid(options);
    grid.update(density, seeded(), false,
                {part, parts, [&](torch::Tensor& d) { d.copy_(vectors[0] + vectors[1] + vectors[2]); }});
    BOOST_TEST(torch::equal(grid.estimates(), one.estimates()));
    BOOST_TEST(torch::equal(grid.occupied(), one.occupied()));
  }
  rn::OccupancyGrid grid(options);
  BOOST_CHECK_THROW(grid.update(density, seeded(), false, {3, 3, [](torch::Tensor&) {}}), std::invalid_argument);
  BOOST_CHECK_THROW(grid.update(density, seeded(), false, {0, 2, nullptr}), std::invalid_argument);
  BOOST_CHECK_THROW(grid.update(density, seeded(), false, {0, 0, nullptr}), std::invalid_argument);
}

BOOST_AUTO_TEST_CASE(bad_options_are_rejected) {
  auto o = box_options(0);
  BOOST_CHECK_THROW(rn::validate(o), std::invalid_argument);
  o = box_options(4);
  o.decay = 1.5;
  BOOST_CHECK_THROW(rn::validate(o), std::invalid_argument);
  o = box_options(4);
  o.cell_fraction = 0;
  BOOST_CHECK_THROW(rn::OccupancyGrid{o}, std::invalid_argument);
  o = box_options(4);
  o.aabb[3] = -2;
  BOOST_CHECK_THROW(rn::validate(o), std::invalid_argument);
}

BOOST_AUTO_TEST_SUITE_END()
