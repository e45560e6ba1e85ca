// Noise estimation: planes and spheres with Gaussian noise of known deviation, clean curved
// samples, outliers, coincident points and bad options.
#include <cmath>
#include <random>
#include <stdexcept>

#include <boost/test/unit_test.hpp>

#include "test_util.h"
#include "vc3d/geometry/noise.h"

using namespace vc3d::geometry;

namespace {

// n points uniform on the square [0, side]^2 at z = 0 with Gaussian noise of deviation sigma
// along z.
Points noisy_plane(int n, double sigma, unsigned seed, double side = 1.0) {
  std::mt19937 rng(seed);
  std::uniform_real_distribution<double> u(0.0, 1.0);
  std::normal_distribution<double> g(0.0, 1.0);
  Points p(n, 3);
  for (int i = 0; i < n; ++i) p.row(i) << side * u(rng), side * u(rng), sigma * g(rng);
  return p;
}

}  // namespace

BOOST_AUTO_TEST_SUITE(noise_estimation)

BOOST_AUTO_TEST_CASE(gaussian_noise_on_a_plane_within_ten_percent) {
  // 40,000 points on the unit square: spacing 0.005, a 32-neighbourhood's radius about 0.016.
  for (const double sigma : {0.0005, 0.001, 0.002, 0.004}) {
    const double got = estimate_noise(noisy_plane(40000, sigma, 41));
    BOOST_TEST(std::abs(got / sigma - 1.0) < 0.1, "sigma " << sigma << ": estimated " << got);
  }
  BOOST_TEST(estimate_noise(noisy_plane(40000, 0.0, 42)) < 1e-12);  // exactly planar
}

BOOST_AUTO_TEST_CASE(clean_curved_samples_give_the_curvature_share_only) {
  // The unit sphere, 200,000 points (spacing 0.008, r_32 about 0.025): kappa r^2 / 6 ~ 1e-4.
  const PointCloud clean = test::sample_sphere(200000, 1.0, Eigen::Vector3d::Zero(), 43);
  const double got = estimate_noise(clean.points);
  BOOST_TEST(got < 2e-4, got);
  // The same sphere with noise of 0.002 along every axis: found within 10%.
  PointCloud noisy = clean;
  std::mt19937 rng(44);
  std::normal_distribution<double> g(0.0, 0.002);
  for (Eigen::Index i = 0; i < noisy.points.rows(); ++i) noisy.points.row(i) += Eigen::RowVector3d(g(rng), g(rng), g(rng));
  const double found = estimate_noise(noisy.points);
  BOOST_TEST(std::abs(found / 0.002 - 1.0) < 0.1, found);
}

BOOST_AUTO_TEST_CASE(outliers_do_not_move_the_median) {
  Points p = noisy_plane(40000, 0.001, 45);
  std::mt19937 rng(46);
  std::uniform_real_distribution<double> u(-1.0, 2.0);
  for (int i = 0; i < 2000; ++i) p.row(i * 20) << u(rng), u(rng), u(rng);  // 5% uniform outliers
  const double got = estimate_noise(p);
  BOOST_TEST(std::abs(got / 0.001 - 1.0) < 0.15, got);
}

BOOST_AUTO_TEST_CASE(sampling_and_threads_do_not_change_it) {
  const Points p = noisy_plane(30000, 0.001, 47);
  NoiseOptions every;
  every.max_points = 30000;
  NoiseOptions some;
  some.max_points = 3000;  // every 10th point fitted
  const double a = estimate_noise(p, every), b = estimate_noise(p, some);
  BOOST_TEST(std::abs(a / b - 1.0) < 0.05, a << " " << b);
  BOOST_TEST(estimate_noise(p, some) == b);  // deterministic
}

BOOST_AUTO_TEST_CASE(coincident_and_few_points) {
  BOOST_TEST(estimate_noise(Points::Zero(100, 3)) == 0.0);  // all coincident: no NaN
  BOOST_TEST(estimate_noise(noisy_plane(20, 0.1, 48)) == 0.0);  // fewer than k + 1
  NoiseOptions bad;
  bad.k = 4;
  BOOST_CHECK_THROW(estimate_noise(noisy_plane(100, 0.1, 49), bad), std::invalid_argument);
  Points nan = noisy_plane(100, 0.1, 50);
  nan(3, 1) = std::nan("");
  BOOST_CHECK_THROW(estimate_noise(nan), std::invalid_argument);
}

BOOST_AUTO_TEST_CASE(projection_averages_noise_and_keeps_the_plane) {
  // Noise 0.002 on a square of side 0.2 (spacing 0.001, as a dense scan's), planes within 6
  // deviations (about 450 points each): about 15% of the noise is left.
  const double sigma = 0.002;
  PointCloud cloud;
  cloud.points = noisy_plane(40000, sigma, 51, 0.2);
  cloud.normals = Points::Zero(40000, 3);
  cloud.normals.col(2).setOnes();
  for (const int stride : {1, 4}) {
    const PointCloud out = project_to_local_planes(cloud, 6 * sigma, {}, stride);
    double before = 0, after = 0, tilt = 0, slide = 0;
    int inner = 0;
    for (Eigen::Index i = 0; i < out.points.rows(); ++i) {
      if (cloud.points.row(i).head<2>().minCoeff() < 0.02 || cloud.points.row(i).head<2>().maxCoeff() > 0.18) continue;
      before += cloud.points(i, 2) * cloud.points(i, 2);
      after += out.points(i, 2) * out.points(i, 2);
      tilt += 1.0 - out.normals(i, 2);  // oriented as the input's (+z): 0 when exact
      slide += (out.points.row(i).head<2>() - cloud.points.row(i).head<2>()).norm();
      ++inner;
    }
    // Measured: a few per cent of the noise left; mean 1 - cos(tilt) 0.002 (about 4 degrees).
    BOOST_TEST(std::sqrt(after / before) < 0.2, "stride " << stride << ": " << std::sqrt(after / before));
    BOOST_TEST(tilt / inner < 5e-3, "stride " << stride << ": " << tilt / inner);
    // Points move along the plane's normal, nearly along z: little sideways.
    BOOST_TEST(slide / inner < 0.1 * sigma, "stride " << stride << ": " << slide / inner);
  }
  // A clean sphere of radius 1 with planes of radius 0.06: shrinks by about k E_w[s^2] / 2.
  const PointCloud sphere = test::sample_sphere(100000, 1.0, Eigen::Vector3d::Zero(), 52);
  const PointCloud moved = project_to_local_planes(sphere, 0.06);
  double shrink = 0;
  for (Eigen::Index i = 0; i < moved.points.rows(); ++i) shrink += 1.0 - moved.points.row(i).norm();
  shrink /= double(moved.points.rows());
  BOOST_TEST(shrink > 0);
  BOOST_TEST(shrink < 5e-4, shrink);
  // Weights: a heavy point pulls its neighbours' plane; degenerate neighbourhoods keep points.
  PointCloud two;
  two.points = (Points(2, 3) << 0, 0, 0, 1, 0, 0).finished();
  BOOST_TEST((project_to_local_planes(two, 0.5).points == two.points));
  BOOST_CHECK_THROW(project_to_local_planes(two, 0.0), std::invalid_argument);
  BOOST_CHECK_THROW(project_to_local_planes(two, 0.5, {1}), std::invalid_argument);
  BOOST_CHECK_THROW(project_to_local_planes(two, 0.5, {}, 0), std::invalid_argument);
}

BOOST_AUTO_TEST_CASE(projection_keeps_the_two_sides_of_a_thin_part_apart) {
  // Two noisy sheets 0.004 apart facing away from each other (the two sides of an ear), noise
  // 0.001, windows of 0.006 that reach across: with normals each side keeps its own plane.
  const double sigma = 0.001, gap = 0.004;
  PointCloud cloud;
  cloud.points.resize(40000, 3);
  cloud.normals = Points::Zero(40000, 3);
  cloud.points.topRows(20000) = noisy_plane(20000, sigma, 53, 0.2);
  cloud.points.bottomRows(20000) = noisy_plane(20000, sigma, 54, 0.2);
  cloud.points.bottomRows(20000).col(2).array() += gap;
  cloud.normals.topRows(20000).col(2).setConstant(-1.0);
  cloud.normals.bottomRows(20000).col(2).setConstant(1.0);
  std::vector<double> offsets;
  const PointCloud out = project_to_local_planes(cloud, 6 * sigma, {}, 1, &offsets);
  double lower = 0, upper = 0;
  for (int i = 0; i < 20000; ++i) {
    lower += std::abs(out.points(i, 2)) / 20000;
    upper += std::abs(out.points(20000 + i, 2) - gap) / 20000;
  }
  BOOST_TEST(lower < 0.3 * sigma, lower);
  BOOST_TEST(upper < 0.3 * sigma, upper);
  // The offsets are the distances moved.
  BOOST_TEST(std::abs(offsets[7] - (out.points.row(7) - cloud.points.row(7)).norm()) < 1e-12);
  // Without normals the windows mix the sides: the planes fall between them.
  PointCloud bare;
  bare.points = cloud.points;
  const PointCloud mixed = project_to_local_planes(bare, 6 * sigma);
  double between = 0;
  for (int i = 0; i < 20000; ++i) between += std::abs(mixed.points(i, 2)) / 20000;
  BOOST_TEST(between > 1.5 * lower, between << " against " << lower);  // measured 2x
}

BOOST_AUTO_TEST_SUITE_END()
