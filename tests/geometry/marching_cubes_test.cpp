// Marching cubes on analytic fields: a closed sphere of the right area, orientation, a plane.
#include <cmath>

#include <boost/test/unit_test.hpp>

#include "vc3d/geometry/marching_cubes.h"

using namespace vc3d::geometry;

namespace {

// A dense SparseGrid (one block per vertex group, all active) filled from an analytic function.
template <typename F>
SparseGrid analytic_field(const Grid3& grid, F f) {
  SparseGrid s;
  s.grid = grid;
  s.block_size = 4;
  const Eigen::Vector3i nv = grid.vertices();
  for (int a = 0; a < 3; ++a) s.blocks[a] = (nv[a] + 3) / 4;
  const std::int64_t nb = std::int64_t(s.blocks.x()) * s.blocks.y() * s.blocks.z();
  s.block_slot.resize(nb);
  s.tile_value.assign(nb, 0.0);
  s.values.assign(nb * 64, 1.0);
  for (std::int64_t b = 0; b < nb; ++b) s.block_slot[b] = static_cast<std::int32_t>(b);
  for (int k = 0; k < nv.z(); ++k)
    for (int j = 0; j < nv.y(); ++j)
      for (int i = 0; i < nv.x(); ++i) {
        const std::int64_t b = (std::int64_t(k / 4) * s.blocks.y() + j / 4) * s.blocks.x() + i / 4;
        s.values[b * 64 + ((k % 4) * 4 + (j % 4)) * 4 + (i % 4)] = f(grid.position(i, j, k));
      }
  return s;
}

}  // namespace

BOOST_AUTO_TEST_SUITE(marching_cubes_suite)

BOOST_AUTO_TEST_CASE(sphere_closed_with_right_area_and_volume) {
  Grid3 grid;
  grid.origin = Eigen::Vector3d::Constant(-1.3);
  grid.cells = Eigen::Vector3i::Constant(52);
  grid.voxel_size = 2.6 / 52;
  const double r = 1.0;
  const SparseGrid field = analytic_field(grid, [&](const Eigen::Vector3d& x) { return x.norm() - r; });
  const TriangleMesh mesh = marching_cubes(field);
  BOOST_TEST(mesh.faces.rows() > 5000);
  BOOST_TEST(count_boundary_edges(mesh) == 0);
  // Chords cut corners: the inscribed mesh's area and volume are slightly below the sphere's.
  const double area = mesh_area(mesh), volume = mesh_signed_volume(mesh);
  BOOST_TEST(std::abs(area / (4 * M_PI * r * r) - 1) < 0.01, "area " << area);
  BOOST_TEST(std::abs(volume / (4.0 / 3.0 * M_PI) - 1) < 0.01, "volume " << volume);
  BOOST_TEST(volume > 0);  // outward orientation
  for (Eigen::Index v = 0; v < mesh.vertices.rows(); ++v)
    BOOST_TEST(std::abs(mesh.vertices.row(v).norm() - r) < 0.1 * grid.voxel_size);
}

BOOST_AUTO_TEST_CASE(inverted_field_flips_orientation) {
  Grid3 grid;
  grid.origin = Eigen::Vector3d::Constant(-1.3);
  grid.cells = Eigen::Vector3i::Constant(26);
  grid.voxel_size = 0.1;
  const SparseGrid field = analytic_field(grid, [](const Eigen::Vector3d& x) { return 1.0 - x.norm(); });
  BOOST_TEST(mesh_signed_volume(marching_cubes(field)) < 0);
}

BOOST_AUTO_TEST_CASE(plane_lies_on_the_level_set_and_iso_value) {
  Grid3 grid;
  grid.cells = Eigen::Vector3i(8, 9, 10);
  grid.voxel_size = 0.25;
  const SparseGrid field = analytic_field(grid, [](const Eigen::Vector3d& x) { return x.z() - 1.1; });
  MarchingCubesOptions o;
  o.iso_value = 0.2;
  const TriangleMesh mesh = marching_cubes(field, o);
  BOOST_TEST(mesh.faces.rows() == 2 * 8 * 9);
  BOOST_TEST((mesh.vertices.col(2).array() - 1.3).abs().maxCoeff() < 1e-6);
  BOOST_TEST(std::abs(mesh_area(mesh) - 2.0 * 2.25) < 1e-9);
}

BOOST_AUTO_TEST_CASE(empty_level_set_and_bad_input) {
  Grid3 grid;
  grid.cells = Eigen::Vector3i(4, 4, 4);
  grid.voxel_size = 1;
  const SparseGrid field = analytic_field(grid, [](const Eigen::Vector3d&) { return 1.0; });
  BOOST_TEST(marching_cubes(field).faces.rows() == 0);
  MarchingCubesOptions o;
  o.iso_value = std::nan("");
  BOOST_CHECK_THROW(marching_cubes(field, o), std::invalid_argument);
  SparseGrid none = field;
  none.grid.cells = Eigen::Vector3i(0, 4, 4);
  BOOST_CHECK_THROW(marching_cubes(none), std::invalid_argument);
}

BOOST_AUTO_TEST_SUITE_END()
