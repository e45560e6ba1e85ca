// Mesh quality metrics against analytic answers: a square at a known offset, concentric spheres.
#include <cmath>

#include <boost/test/unit_test.hpp>

#include "compare_eigen.h"
#include "vc3d/geometry/marching_cubes.h"
#include "vc3d/geometry/mesh_quality.h"

using namespace vc3d::geometry;

namespace {

TriangleMesh square(double z, double half) {
  TriangleMesh m;
  m.vertices.resize(4, 3);
  m.vertices << -half, -half, z, half, -half, z, half, half, z, -half, half, z;
  m.faces.resize(2, 3);
  m.faces << 0, 1, 2, 0, 2, 3;
  return m;
}

// An icosphere-like sphere from marching cubes on an exact distance field.
TriangleMesh sphere(double r, int cells) {
  SparseGrid s;
  s.grid.origin = Eigen::Vector3d::Constant(-1.5 * r);
  s.grid.cells = Eigen::Vector3i::Constant(cells);
  s.grid.voxel_size = 3.0 * r / cells;
  s.block_size = 2;
  const Eigen::Vector3i nv = s.grid.vertices();
  for (int a = 0; a < 3; ++a) s.blocks[a] = (nv[a] + 1) / 2;
  const std::int64_t nb = std::int64_t(s.blocks.x()) * s.blocks.y() * s.blocks.z();
  s.block_slot.resize(nb);
  s.tile_value.assign(nb, 0);
  s.values.assign(nb * 8, 1.0);
  for (std::int64_t b = 0; b < nb; ++b) s.block_slot[b] = std::int32_t(b);
  for (int k = 0; k < nv.z(); ++k)
    for (int j = 0; j < nv.y(); ++j)
      for (int i = 0; i < nv.x(); ++i) {
        const std::int64_t b = (std::int64_t(k / 2) * s.blocks.y() + j / 2) * s.blocks.x() + i / 2;
        s.values[b * 8 + ((k % 2) * 2 + (j % 2)) * 2 + (i % 2)] = s.grid.position(i, j, k).norm() - r;
      }
  return marching_cubes(s);
}

}  // namespace

BOOST_AUTO_TEST_SUITE(mesh_quality_suite)

BOOST_AUTO_TEST_CASE(point_to_mesh_distance_is_exact_on_a_square) {
  const TriangleMesh m = square(0.0, 1.0);
  Points q(5, 3);
  q << 0.2, 0.3, 0.5,   // above the inside: |z|
      -0.7, 0.1, -0.25,  // below the inside
      2.0, 0.0, 0.0,     // beside an edge: 1
      2.0, 2.0, 1.0,     // beyond a corner: sqrt(1 + 1 + 1)
      0.0, 0.0, 0.0;     // on it
  Points normals;
  Eigen::VectorXd sd;
  const Eigen::VectorXd d = point_to_mesh_distance(q, m, &normals, &sd);
  Eigen::VectorXd want(5);
  want << 0.5, 0.25, 1.0, std::sqrt(3.0), 0.0;
  BOOST_TEST(vc3d::testing::all_close(d, want, 1e-12));
  BOOST_TEST(std::abs(std::abs(normals(0, 2)) - 1.0) < 1e-12);
  // The square's faces point to +z: points below are negative.
  BOOST_TEST(sd(0) == 0.5);
  BOOST_TEST(sd(1) == -0.25);
}

BOOST_AUTO_TEST_CASE(offset_squares_give_the_offset) {
  // Two parallel unit squares 0.01 apart: every sample is 0.01 from the other (inside), except
  // none: both have the same footprint. Chamfer = Hausdorff = 0.01, F-score 1 at tau 0.01 x
  // diagonal 2 sqrt(2) = 0.028 > 0.01, normal consistency 1.
  const TriangleMesh a = square(0.0, 1.0), b = square(0.01, 1.0);
  MeshQualityOptions o;
  o.samples = 2000;
  const MeshQuality q = mesh_quality(a, b, o);
  BOOST_TEST(std::abs(q.chamfer - 0.01) < 1e-12);
  BOOST_TEST(std::abs(q.hausdorff - 0.01) < 1e-12);
  BOOST_TEST(q.fscore == 1.0);
  BOOST_TEST(std::abs(q.normal_consistency - 1.0) < 1e-12);
  BOOST_TEST(std::abs(q.diagonal - std::sqrt(8.0)) < 1e-12);
  // A threshold below the offset: nothing matches.
  o.fscore_fraction = 0.001;
  const MeshQuality strict = mesh_quality(a, b, o);
  BOOST_TEST(strict.fscore == 0.0);
  BOOST_TEST(strict.precision == 0.0);
}

BOOST_AUTO_TEST_CASE(concentric_spheres) {
  // Radii 1 and 1.05: distances are 0.05 up to the chord error of the meshes (< 0.5% of r).
  const TriangleMesh a = sphere(1.0, 40), b = sphere(1.05, 40);
  MeshQualityOptions o;
  o.samples = 5000;
  const MeshQuality q = mesh_quality(a, b, o);
  BOOST_TEST(std::abs(q.chamfer - 0.05) < 0.005);
  BOOST_TEST(std::abs(q.hausdorff - 0.05) < 0.01);
  BOOST_TEST(q.normal_consistency > 0.99);
  BOOST_TEST(std::abs(q.chamfer_rel - q.chamfer / q.diagonal) < 1e-15);
  // a (r = 1) lies inside b (r = 1.05), whose faces point outwards: offset about -0.05.
  BOOST_TEST(std::abs(q.signed_offset + 0.05) < 0.005);
  BOOST_TEST(std::abs(mesh_quality(b, a, o).signed_offset - 0.05) < 0.005);
  // Identical meshes: zero.
  const MeshQuality same = mesh_quality(a, a, o);
  BOOST_TEST(same.chamfer < 1e-9);
  BOOST_TEST(same.fscore == 1.0);
}

BOOST_AUTO_TEST_CASE(sampling_is_area_uniform_and_seeded) {
  // Two triangles of areas 1 and 3 (a 1x2 rectangle split unevenly is awkward: use two squares).
  TriangleMesh m;
  m.vertices.resize(6, 3);
  m.vertices << 0, 0, 0, 1, 0, 0, 0, 1, 0, 10, 0, 0, 13, 0, 0, 10, 2, 0;
  m.faces.resize(2, 3);
  m.faces << 0, 1, 2, 3, 4, 5;  // areas 0.5 and 3
  Points p, n, p2, n2;
  sample_mesh(m, 70000, 7, p, n);
  sample_mesh(m, 70000, 7, p2, n2);
  BOOST_TEST((p.array() == p2.array()).all());
  const double share = (p.col(0).array() > 5).cast<double>().mean();
  BOOST_TEST(std::abs(share - 3.0 / 3.5) < 0.01);
}

BOOST_AUTO_TEST_CASE(bad_input) {
  TriangleMesh empty;
  const TriangleMesh a = square(0, 1);
  BOOST_CHECK_THROW(mesh_quality(empty, a), std::invalid_argument);
  BOOST_CHECK_THROW(mesh_quality(a, empty), std::invalid_argument);
  MeshQualityOptions o;
  o.samples = 0;
  BOOST_CHECK_THROW(mesh_quality(a, a, o), std::invalid_argument);
  TriangleMesh broken = a;
  broken.faces(0, 0) = 9;
  BOOST_CHECK_THROW(mesh_quality(broken, a), std::invalid_argument);
}

BOOST_AUTO_TEST_SUITE_END()
