// Offset constraints: the nearest-point rule checked by brute force, maximality of eps, hard cases.
#include <boost/test/unit_test.hpp>

#include "compare_eigen.h"
#include "test_util.h"
#include "vc3d/geometry/offset_constraints.h"

using namespace vc3d::geometry;
using vc3d::testing::all_close;

namespace {

// Brute force: is p_i a nearest input point (ties allowed) of q?
bool nearest_is(const Points& p, Eigen::Index i, const Eigen::RowVector3d& q) {
  const double own = (q - p.row(i)).squaredNorm();
  for (Eigen::Index j = 0; j < p.rows(); ++j)
    if ((q - p.row(j)).squaredNorm() < own * (1 - 1e-12)) return false;
  return true;
}

}  // namespace

BOOST_AUTO_TEST_SUITE(offset_constraints)

BOOST_AUTO_TEST_CASE(nearest_point_rule_holds_and_eps_is_maximal) {
  // A torus-like mix of a sphere and a close parallel plate makes many eps_i shrink.
  PointCloud cloud = test::sample_sphere(400, 1.0, Eigen::Vector3d::Zero(), 11);
  const PointCloud plate = test::sample_box(300, {-1, -1, 1.02}, {1, 1, 1.06}, 12);
  PointCloud both;
  both.points.resize(700, 3);
  both.normals.resize(700, 3);
  both.points << cloud.points, plate.points;
  both.normals << cloud.normals, plate.normals;
  const OffsetConstraints c = make_offset_constraints(both);
  const Eigen::Index n = 700;
  BOOST_TEST(c.points.rows() == 3 * n);
  BOOST_TEST(c.initial_epsilon == 0.01 * bounding_box_diagonal(both.points));
  int shrunk = 0;
  for (Eigen::Index i = 0; i < n; ++i) {
    const double eps = c.epsilon(i);
    BOOST_TEST(eps > 0);
    BOOST_TEST(eps <= c.initial_epsilon);
    BOOST_TEST(c.values(i) == 0.0);
    BOOST_TEST(c.values(n + i) == eps);
    BOOST_TEST(c.values(2 * n + i) == -eps);
    BOOST_TEST(all_close(c.points.row(n + i), both.points.row(i) + eps * both.normals.row(i), 1e-15));
    BOOST_TEST(nearest_is(both.points, i, c.points.row(n + i)));
    BOOST_TEST(nearest_is(both.points, i, c.points.row(2 * n + i)));
    if (eps < c.initial_epsilon) {
      ++shrunk;
      // Halving was needed: twice eps breaks the rule on at least one side.
      const double e2 = 2 * eps;
      const bool ok2 = nearest_is(both.points, i, both.points.row(i) + e2 * both.normals.row(i)) &&
                       nearest_is(both.points, i, both.points.row(i) - e2 * both.normals.row(i));
      BOOST_TEST(!ok2);
    }
  }
  BOOST_TEST(shrunk > 0);  // the plate sits close enough to the sphere's top to force halving
}

BOOST_AUTO_TEST_CASE(duplicates_do_not_shrink_eps) {
  const PointCloud cloud = test::sample_sphere(300, 1.0, Eigen::Vector3d::Zero(), 5);
  PointCloud twice;
  twice.points.resize(600, 3);
  twice.normals.resize(600, 3);
  twice.points << cloud.points, cloud.points;
  twice.normals << cloud.normals, cloud.normals;
  const OffsetConstraints a = make_offset_constraints(cloud);
  const OffsetConstraints b = make_offset_constraints(twice);
  BOOST_TEST(all_close(b.epsilon.head(300), a.epsilon, 0.0));
  BOOST_TEST(all_close(b.epsilon.tail(300), a.epsilon, 0.0));
}

BOOST_AUTO_TEST_CASE(bad_input) {
  PointCloud cloud = test::sample_sphere(50, 1.0, Eigen::Vector3d::Zero(), 1);
  PointCloud no_normals = cloud;
  no_normals.normals.resize(0, 3);
  BOOST_CHECK_THROW(make_offset_constraints(no_normals), std::invalid_argument);
  PointCloud long_normals = cloud;
  long_normals.normals *= 2.0;
  BOOST_CHECK_THROW(make_offset_constraints(long_normals), std::invalid_argument);
  PointCloud nan = cloud;
  nan.points(3, 1) = std::nan("");
  BOOST_CHECK_THROW(make_offset_constraints(nan), std::invalid_argument);
  BOOST_CHECK_THROW(make_offset_constraints(PointCloud{}), std::invalid_argument);
  OffsetConstraintOptions o;
  o.initial_epsilon = -1;
  BOOST_CHECK_THROW(make_offset_constraints(cloud, o), std::invalid_argument);
  // A single point works (eps from the fallback scale).
  PointCloud one;
  one.points = Points::Zero(1, 3);
  one.normals = Points::Zero(1, 3);
  one.normals(0, 2) = 1;
  BOOST_TEST(make_offset_constraints(one).epsilon(0) > 0);
}

BOOST_AUTO_TEST_SUITE_END()
