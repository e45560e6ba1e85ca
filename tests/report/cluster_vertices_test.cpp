#include "cluster_vertices.h"

#include <algorithm>
#include <array>
#include <cmath>
#include <set>

#include <boost/test/unit_test.hpp>

#include "test_meshes.h"

using vc3d::geometry::TriangleMesh;

using vc3d::report::testing::uv_sphere;

BOOST_AUTO_TEST_SUITE(cluster_vertices_suite)

BOOST_AUTO_TEST_CASE(small_meshes_are_returned_unchanged) {
  const TriangleMesh m = uv_sphere(6);
  const TriangleMesh out = vc3d::report::cluster_vertices(m, m.faces.rows());
  BOOST_TEST(out.faces.rows() == m.faces.rows());
  BOOST_TEST(out.vertices.isApprox(m.vertices));
  BOOST_CHECK_THROW(vc3d::report::cluster_vertices(m, 0), std::invalid_argument);
}

BOOST_AUTO_TEST_CASE(a_fine_sphere_comes_close_to_the_limit_and_keeps_its_shape) {
  const TriangleMesh m = uv_sphere(200);  // 79600 triangles
  for (const std::int64_t limit : {20000, 5000, 800}) {
    BOOST_TEST_CONTEXT("limit " << limit) {
      const TriangleMesh out = vc3d::report::cluster_vertices(m, limit);
      BOOST_TEST(out.faces.rows() <= limit);
      BOOST_TEST(out.faces.rows() >= limit / 3);  // a few trials land within a factor of the target
      // Cluster means of points on the unit sphere lie inside it, within a cell of its surface:
      // a cell has about 2 / sqrt(limit / 2) of the diameter 2 per side.
      const double cell = 2.0 / std::sqrt(limit / 2.0) * 2.0;
      const Eigen::VectorXd r = out.vertices.rowwise().norm();
      BOOST_TEST(r.maxCoeff() <= 1.0 + 1e-12);
      BOOST_TEST(r.minCoeff() >= 1.0 - cell);
      // Valid indices, no degenerate or repeated triangle.
      std::set<std::array<int, 3>> seen;
      for (Eigen::Index f = 0; f < out.faces.rows(); ++f) {
        std::array<int, 3> t = {out.faces(f, 0), out.faces(f, 1), out.faces(f, 2)};
        for (int k : t) BOOST_TEST_REQUIRE((k >= 0 && k < out.vertices.rows()));
        BOOST_TEST_REQUIRE((t[0] != t[1] && t[1] != t[2] && t[0] != t[2]));
        std::sort(t.begin(), t.end());
        BOOST_TEST_REQUIRE(seen.insert(t).second);
      }
    }
  }
}

BOOST_AUTO_TEST_SUITE_END()
