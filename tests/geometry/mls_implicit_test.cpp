// MLS implicit function: brute-force per-vertex reference, narrow band against dense grid,
// analytic sphere zero sets for degrees 0/1/2, and the hard cases.
#include <algorithm>
#include <cmath>
#include <random>
#include <vector>

#include <boost/test/unit_test.hpp>

#include <Eigen/LU>

#include "compare_eigen.h"
#include "test_util.h"
#include "vc3d/geometry/marching_cubes.h"
#include "vc3d/geometry/mls_implicit.h"

using namespace vc3d::geometry;
using vc3d::testing::all_close;

namespace {

// The slow, obvious reference: every constraint, dense normal equations, basis in (p - x) / h.
double reference_mls(const OffsetConstraints& c, const Eigen::Vector3d& x, const MlsOptions& o,
                     double h) {
  const int m = mls_basis_size(o);
  const int min_nb = o.min_neighbours > 0 ? o.min_neighbours : 2 * mls_basis_size(o.degree);
  Eigen::MatrixXd A = Eigen::MatrixXd::Zero(m, m);
  Eigen::VectorXd rhs = Eigen::VectorXd::Zero(m);
  double wsum = 0, wf = 0;
  int used = 0;
  for (Eigen::Index i = 0; i < c.points.rows(); ++i) {
    const Eigen::Vector3d d = (c.points.row(i).transpose() - x) / h;
    const double r = d.norm();
    if (r >= 1) continue;
    const double w = o.weight == MlsWeight::wendland ? std::pow(1 - r, 4) * (4 * r + 1)
                                                     : std::exp(-4 * r * r);
    if (!(w > 0)) continue;
    Eigen::VectorXd b(m);
    b(0) = 1;
    if (m >= 4) b.segment(1, 3) = d;
    if (m == 5) b(4) = d.squaredNorm();
    if (m >= 10) b.tail(6) << d.x() * d.x(), d.y() * d.y(), d.z() * d.z(), d.x() * d.y(),
        d.x() * d.z(), d.y() * d.z();
    A += w * b * b.transpose();
    rhs += w * c.values(i) * b;
    wsum += w;
    wf += w * c.values(i);
    ++used;
  }
  if (used < min_nb) {
    // Outside value: sign of sum_j (x - p_j) . n_j over the 8 nearest zero constraints.
    const Eigen::Index n = c.points.rows() / 3;
    std::vector<std::pair<double, Eigen::Index>> order;
    for (Eigen::Index j = 0; j < n; ++j)
      order.push_back({(c.points.row(j).transpose() - x).squaredNorm(), j});
    std::sort(order.begin(), order.end());
    double side = 0;
    for (std::size_t t = 0; t < std::min<std::size_t>(8, order.size()); ++t) {
      const Eigen::Index j = order[t].second;
      const Eigen::Vector3d nrm = (c.points.row(n + j) - c.points.row(j)).transpose().normalized();
      side += (x - c.points.row(j).transpose()).dot(nrm);
    }
    return side >= 0 ? h : -h;
  }
  if (m == 1) return wf / wsum;
  for (int t = 1; t < m; ++t) A(t, t) += o.regularisation * wsum;
  return A.fullPivLu().solve(rhs)(0);
}

struct SphereFit {
  double worst = 0;  // max | |v| - r | over mesh vertices
  double voxel = 0;
  TriangleMesh mesh;
};

SphereFit fit_sphere(const PointCloud& cloud, int degree, int resolution, const MlsOptions& base) {
  const OffsetConstraints c = make_offset_constraints(cloud);
  const Grid3 grid = make_grid(cloud.points, resolution, 0.1);
  MlsOptions o = base;
  o.degree = degree;
  const SparseGrid field = mls_implicit_grid(c, grid, o);
  SphereFit fit;
  fit.voxel = grid.voxel_size;
  fit.mesh = marching_cubes(field);
  for (Eigen::Index v = 0; v < fit.mesh.vertices.rows(); ++v)
    fit.worst = std::max(fit.worst, std::abs(fit.mesh.vertices.row(v).norm() - 1.0));
  return fit;
}

// Distance from x to the surface of the box [lo, hi].
double box_distance(const Eigen::Vector3d& x, const Eigen::Vector3d& lo, const Eigen::Vector3d& hi) {
  const Eigen::Vector3d c = 0.5 * (lo + hi), e = 0.5 * (hi - lo);
  const Eigen::Vector3d q = (x - c).cwiseAbs() - e;
  const double outside = q.cwiseMax(0.0).norm();
  const double inside = std::min(q.maxCoeff(), 0.0);
  return std::abs(outside + inside);
}

}  // namespace

BOOST_AUTO_TEST_SUITE(mls_implicit)

BOOST_AUTO_TEST_CASE(openmp_grid_equals_per_vertex_reference) {
  const PointCloud cloud = test::sample_sphere(300, 1.0, Eigen::Vector3d(0.1, -0.2, 0.3), 21);
  const OffsetConstraints c = make_offset_constraints(cloud);
  const Grid3 grid = make_grid(cloud.points, 10, 0.2);
  for (int degree : {0, 1, 2, -1}) {  // -1: degree 1 with the sphere term
    for (MlsWeight w : {MlsWeight::wendland, MlsWeight::gaussian}) {
      MlsOptions o;
      o.degree = degree < 0 ? 1 : degree;
      o.basis = degree < 0 ? MlsBasis::sphere : MlsBasis::polynomial;
      o.weight = w;
      o.narrow_band = false;
      o.radius = 0.5;
      const SparseGrid field = mls_implicit_grid(c, grid, o);
      const Eigen::Vector3i nv = grid.vertices();
      Eigen::VectorXd got(grid.vertex_count()), want(grid.vertex_count());
      Eigen::Index t = 0;
      for (int k = 0; k < nv.z(); ++k)
        for (int j = 0; j < nv.y(); ++j)
          for (int i = 0; i < nv.x(); ++i, ++t) {
            got(t) = field.at(i, j, k);
            want(t) = reference_mls(c, grid.position(i, j, k), o, 0.5);
          }
      BOOST_TEST(got.allFinite());
      BOOST_TEST(all_close(got, want, 1e-9, 1e-7), "degree " << degree);
    }
  }
}

BOOST_AUTO_TEST_CASE(knn_mode_matches_reference_support) {
  const PointCloud cloud = test::sample_sphere(200, 1.0, Eigen::Vector3d::Zero(), 22);
  const OffsetConstraints c = make_offset_constraints(cloud);
  Points q(3, 3);
  q << 0.9, 0.1, 0.0, 0.0, 1.2, 0.1, -0.3, 0.2, -0.8;
  MlsOptions o;
  o.neighbours = MlsNeighbours::knn;
  o.k = 25;
  const Eigen::VectorXd got = mls_evaluate(c, q, o, 0.1);
  for (int r = 0; r < 3; ++r) {
    // h = 1.01 x the distance to the 25th nearest constraint (brute force).
    std::vector<double> d;
    for (Eigen::Index i = 0; i < c.points.rows(); ++i) d.push_back((c.points.row(i) - q.row(r)).norm());
    std::nth_element(d.begin(), d.begin() + 24, d.end());
    const double want = reference_mls(c, q.row(r).transpose(), o, 1.01 * d[24]);
    BOOST_TEST(std::abs(got(r) - want) < 1e-9);
  }
}

BOOST_AUTO_TEST_CASE(narrow_band_equals_dense_grid) {
  const PointCloud cloud = test::sample_sphere(800, 1.0, Eigen::Vector3d::Zero(), 23);
  const OffsetConstraints c = make_offset_constraints(cloud);
  const Grid3 grid = make_grid(cloud.points, 40, 0.1);
  MlsOptions o;
  o.block_size = 4;
  const SparseGrid band = mls_implicit_grid(c, grid, o);
  o.narrow_band = false;
  const SparseGrid dense = mls_implicit_grid(c, grid, o);
  BOOST_TEST(band.active_blocks() < dense.active_blocks());
  std::int64_t compared = 0, mismatched = 0, sign_mismatch = 0;
  const Eigen::Vector3i nv = grid.vertices();
  for (int k = 0; k < nv.z(); ++k)
    for (int j = 0; j < nv.y(); ++j)
      for (int i = 0; i < nv.x(); ++i) {
        const int b = band.block_size;
        const std::int64_t block = (std::int64_t(k / b) * band.blocks.y() + j / b) * band.blocks.x() + i / b;
        if (band.block_slot[block] >= 0) {
          ++compared;
          mismatched += band.at(i, j, k) != dense.at(i, j, k);
        } else {
          // Tiles carry the outside value of their centre; the dense grid has the same sign.
          sign_mismatch += (band.at(i, j, k) > 0) != (dense.at(i, j, k) > 0);
        }
      }
  BOOST_TEST(compared > 0);
  BOOST_TEST(mismatched == 0);
  BOOST_TEST(sign_mismatch == 0);
}

BOOST_AUTO_TEST_CASE(sphere_zero_set_within_half_a_voxel) {
  const PointCloud cloud = test::sample_sphere(4000, 1.0, Eigen::Vector3d::Zero(), 24);
  for (int degree : {0, 1, 2}) {
    const SphereFit fit = fit_sphere(cloud, degree, 40, MlsOptions{});
    BOOST_TEST(fit.mesh.faces.rows() > 1000);
    BOOST_TEST(fit.worst < 0.5 * fit.voxel, "degree " << degree << ": worst " << fit.worst
                                                       << ", voxel " << fit.voxel);
    BOOST_TEST(count_boundary_edges(fit.mesh) == 0);
  }
}

// The fit's bias on a curved surface. A plane fitted by weighted least squares to the constraints
// of a curved patch around x is offset from x by the mean of (1/2) s^T S s over the constraints
// (s their tangential offset from x, S the shape operator): for isotropic sampling
// (k1 + k2) E_w[|s|^2] / 4, an O(h^2 k) shrinkage of convex surfaces. Here f is evaluated at
// points of the true surface, where it equals (|grad f| ~ 1) the distance of the zero set from
// the surface; E_w[|s|^2] is computed from the constraints and weights the fit uses.
struct SurfaceBias {
  double mean_value = 0;  // mean f over the queries (positive: the zero set lies inside)
  double predicted = 0;   // mean (k1 + k2) E_w[|s|^2] / 4 over the queries (the linear fit's bias)
};

SurfaceBias bias_on_surface(const OffsetConstraints& c, const Points& queries, const Points& normals,
                            const Eigen::VectorXd& mean_curvature_sum, const MlsOptions& o) {
  const Eigen::VectorXd f = mls_evaluate(c, queries, o, 1.0);
  SurfaceBias out;
  for (Eigen::Index q = 0; q < queries.rows(); ++q) {
    const Eigen::Vector3d x = queries.row(q).transpose(), n = normals.row(q).transpose();
    double w_sum = 0, ws2 = 0;
    for (Eigen::Index i = 0; i < c.points.rows(); ++i) {
      const Eigen::Vector3d d = c.points.row(i).transpose() - x;
      const double r = d.norm() / o.radius;
      if (r >= 1) continue;
      const double w = std::pow(1 - r, 4) * (4 * r + 1);
      w_sum += w;
      ws2 += w * (d - d.dot(n) * n).squaredNorm();
    }
    out.mean_value += f(q) / double(queries.rows());
    out.predicted += mean_curvature_sum(q) * ws2 / w_sum / 4.0 / double(queries.rows());
  }
  return out;
}

BOOST_AUTO_TEST_CASE(linear_fit_shrinks_curved_surfaces_as_h2_k_and_the_sphere_term_removes_it) {
  // Spheres of three radii at two supports (the sampling scaled so each support holds the same
  // number of points): the plane's bias is the predicted (k1 + k2) E_w[|s|^2] / 4 (5% here),
  // grows as h^2, and the algebraic sphere leaves about a tenth of it (the offsets' values are
  // distances, which an algebraic sphere matches only to O(eps^2 k): that remainder has the
  // other sign and also goes as h^2 with eps = h / 4).
  for (const double R : {0.5, 1.0, 2.0}) {
    double linear_at[2] = {0, 0};
    int t = 0;
    for (const double h_over_r : {0.1, 0.2}) {
      const int n = int(std::lround(20000 * 0.01 / (h_over_r * h_over_r)));
      const PointCloud cloud = test::sample_sphere(n, R, Eigen::Vector3d::Zero(), 31);
      OffsetConstraintOptions co;
      co.initial_epsilon = 0.25 * h_over_r * R;
      const OffsetConstraints c = make_offset_constraints(cloud, co);
      const PointCloud probe = test::sample_sphere(200, R, Eigen::Vector3d::Zero(), 32);
      const Eigen::VectorXd k_sum = Eigen::VectorXd::Constant(200, 2.0 / R);
      MlsOptions o;
      o.radius = h_over_r * R;
      o.basis = MlsBasis::polynomial;
      const SurfaceBias linear = bias_on_surface(c, probe.points, probe.normals, k_sum, o);
      o.basis = MlsBasis::sphere;
      const SurfaceBias sphere = bias_on_surface(c, probe.points, probe.normals, k_sum, o);
      BOOST_TEST(linear.mean_value > 0.85 * linear.predicted, "R " << R << " h/R " << h_over_r << ": " << linear.mean_value << " against " << linear.predicted);
      BOOST_TEST(linear.mean_value < 1.15 * linear.predicted, "R " << R << " h/R " << h_over_r << ": " << linear.mean_value << " against " << linear.predicted);
      BOOST_TEST(std::abs(sphere.mean_value) < 0.2 * linear.mean_value, "R " << R << " h/R " << h_over_r << ": sphere " << sphere.mean_value << ", plane " << linear.mean_value);
      linear_at[t++] = linear.mean_value;
    }
    BOOST_TEST(linear_at[1] / linear_at[0] > 3.5);  // h doubled: the bias x 4
    BOOST_TEST(linear_at[1] / linear_at[0] < 4.5);
  }
  // A torus (tube radius 0.3 about a circle of radius 1): convex outside, saddles inside, where
  // k1 + k2 = 1/0.3 + cos(b) / (1 + 0.3 cos(b)) varies from 2.6 to 4.1.
  const PointCloud torus = test::sample_torus(80000, 1.0, 0.3, 33);
  const PointCloud probe = test::sample_torus(300, 1.0, 0.3, 34);
  Eigen::VectorXd k_sum(300);
  for (int q = 0; q < 300; ++q) {
    const double rho = std::hypot(probe.points(q, 0), probe.points(q, 1));  // 1 + 0.3 cos(b)
    k_sum(q) = 1.0 / 0.3 + (rho - 1.0) / 0.3 / rho;
  }
  for (const double h : {0.05, 0.08}) {
    OffsetConstraintOptions co;
    co.initial_epsilon = 0.25 * h;
    const OffsetConstraints c = make_offset_constraints(torus, co);
    MlsOptions o;
    o.radius = h;
    o.basis = MlsBasis::polynomial;
    const SurfaceBias linear = bias_on_surface(c, probe.points, probe.normals, k_sum, o);
    o.basis = MlsBasis::sphere;
    const SurfaceBias sphere = bias_on_surface(c, probe.points, probe.normals, k_sum, o);
    BOOST_TEST(linear.mean_value > 0.8 * linear.predicted, "h " << h << ": " << linear.mean_value << " against " << linear.predicted);
    BOOST_TEST(linear.mean_value < 1.2 * linear.predicted, "h " << h << ": " << linear.mean_value << " against " << linear.predicted);
    BOOST_TEST(std::abs(sphere.mean_value) < 0.25 * linear.mean_value, "h " << h << ": sphere " << sphere.mean_value << ", plane " << linear.mean_value);
  }
}

BOOST_AUTO_TEST_CASE(gaussian_weights_and_knn_also_fit_the_sphere) {
  const PointCloud cloud = test::sample_sphere(4000, 1.0, Eigen::Vector3d::Zero(), 25);
  MlsOptions o;
  o.weight = MlsWeight::gaussian;
  BOOST_TEST(fit_sphere(cloud, 1, 40, o).worst < 0.5 * fit_sphere(cloud, 1, 40, o).voxel);
  o.neighbours = MlsNeighbours::knn;
  const SphereFit knn = fit_sphere(cloud, 1, 40, o);
  BOOST_TEST(knn.worst < 0.5 * knn.voxel);
}

BOOST_AUTO_TEST_CASE(cube_sharp_edges) {
  const Eigen::Vector3d lo(-0.5, -0.5, -0.5), hi(0.5, 0.5, 0.5);
  const PointCloud cloud = test::sample_box(12000, lo, hi, 26);
  const OffsetConstraints c = make_offset_constraints(cloud);
  const Grid3 grid = make_grid(cloud.points, 48, 0.1);
  for (int degree : {1, 2}) {
    MlsOptions o;
    o.degree = degree;
    // Tiles and sign-only values meshed too: they close the corners where the random sampling
    // leaves too few constraints.
    MarchingCubesOptions mc;
    mc.mesh_tiles = true;
    const TriangleMesh mesh = marching_cubes(mls_implicit_grid(c, grid, o), mc);
    double worst = 0, mean = 0;
    for (Eigen::Index v = 0; v < mesh.vertices.rows(); ++v) {
      const double d = box_distance(mesh.vertices.row(v).transpose(), lo, hi);
      worst = std::max(worst, d);
      mean += d;
    }
    mean /= mesh.vertices.rows();
    BOOST_TEST(count_boundary_edges(mesh) == 0);
    // Faces are flat (exact for degree >= 1); edges and corners are rounded by about the support.
    BOOST_TEST(mean < 0.25 * grid.voxel_size, "degree " << degree << " mean " << mean);
    BOOST_TEST(worst < 3.0 * grid.voxel_size, "degree " << degree << " worst " << worst);
    BOOST_TEST(std::abs(mesh_signed_volume(mesh) - 1.0) < 0.03);
  }
}

BOOST_AUTO_TEST_CASE(thin_plate_keeps_both_sides) {
  // A plate 0.06 thick, about 1.5 voxels at this resolution: both faces must survive.
  const Eigen::Vector3d lo(-0.5, -0.5, -0.03), hi(0.5, 0.5, 0.03);
  const PointCloud cloud = test::sample_box(10000, lo, hi, 27);
  const OffsetConstraints c = make_offset_constraints(cloud);
  BOOST_TEST(c.epsilon.maxCoeff() <= 0.03 + 1e-12);  // offsets never cross to the other face
  const Grid3 grid = make_grid(cloud.points, 24, 0.1);
  MlsOptions o;
  o.radius = 0.06;
  o.degree = 1;
  const SparseGrid field = mls_implicit_grid(c, grid, o);
  // Centre of the plate is inside, just above and below it outside.
  Points q(3, 3);
  q << 0.1, 0.1, 0.0, 0.1, 0.1, 0.05, 0.1, 0.1, -0.05;
  BOOST_TEST(field.interpolate(q.row(0).transpose()) < 0);
  BOOST_TEST(field.interpolate(q.row(1).transpose()) > 0);
  BOOST_TEST(field.interpolate(q.row(2).transpose()) > 0);
  const TriangleMesh mesh = marching_cubes(field);
  int top = 0, bottom = 0;
  for (Eigen::Index v = 0; v < mesh.vertices.rows(); ++v) {
    const Eigen::RowVector3d p = mesh.vertices.row(v);
    if (std::abs(p.x()) < 0.3 && std::abs(p.y()) < 0.3) {
      BOOST_TEST(std::abs(std::abs(p.z()) - 0.03) < 0.5 * grid.voxel_size);
      (p.z() > 0 ? top : bottom)++;
    }
  }
  BOOST_TEST(top > 50);
  BOOST_TEST(bottom > 50);
}

BOOST_AUTO_TEST_CASE(non_uniform_density) {
  // 90% of the points on the upper hemisphere: the lower half is 9x sparser.
  std::mt19937 rng(28);
  const PointCloud dense = test::sample_sphere(9000, 1.0, Eigen::Vector3d::Zero(), 29);
  PointCloud cloud;
  std::vector<Eigen::Index> keep;
  std::uniform_real_distribution<double> u(0, 1);
  for (Eigen::Index i = 0; i < dense.points.rows(); ++i)
    if (dense.points(i, 2) > 0 || u(rng) < 1.0 / 9.0) keep.push_back(i);
  cloud.points.resize(keep.size(), 3);
  cloud.normals.resize(keep.size(), 3);
  for (std::size_t t = 0; t < keep.size(); ++t) {
    cloud.points.row(t) = dense.points.row(keep[t]);
    cloud.normals.row(t) = dense.normals.row(keep[t]);
  }
  MlsOptions o;
  o.neighbours = MlsNeighbours::knn;  // adapts the support to the density
  const SphereFit fit = fit_sphere(cloud, 1, 32, o);
  BOOST_TEST(fit.worst < 0.5 * fit.voxel, "worst " << fit.worst << " voxel " << fit.voxel);
  BOOST_TEST(count_boundary_edges(fit.mesh) == 0);
}

BOOST_AUTO_TEST_CASE(noisy_normals) {
  PointCloud cloud = test::sample_sphere(4000, 1.0, Eigen::Vector3d::Zero(), 30);
  std::mt19937 rng(31);
  std::normal_distribution<double> g(0.0, 0.2);  // about 11 degrees per axis
  for (Eigen::Index i = 0; i < cloud.normals.rows(); ++i) {
    cloud.normals.row(i) += Eigen::RowVector3d(g(rng), g(rng), g(rng));
    cloud.normals.row(i).normalize();
  }
  for (int degree : {0, 1, 2}) {
    const SphereFit fit = fit_sphere(cloud, degree, 32, MlsOptions{});
    BOOST_TEST(fit.worst < 0.5 * fit.voxel, "degree " << degree << " worst " << fit.worst);
  }
}

BOOST_AUTO_TEST_CASE(duplicate_points_change_nothing) {
  const PointCloud cloud = test::sample_sphere(600, 1.0, Eigen::Vector3d::Zero(), 32);
  PointCloud thrice;
  thrice.points.resize(1800, 3);
  thrice.normals.resize(1800, 3);
  thrice.points << cloud.points, cloud.points, cloud.points;
  thrice.normals << cloud.normals, cloud.normals, cloud.normals;
  const Grid3 grid = make_grid(cloud.points, 16, 0.1);
  for (int degree : {0, 1, 2}) {
    MlsOptions o;
    o.degree = degree;
    o.radius = 0.4;
    o.narrow_band = false;
    const SparseGrid a = mls_implicit_grid(make_offset_constraints(cloud), grid, o);
    o.min_neighbours = 3 * 2 * mls_basis_size(degree);  // the same neighbourhoods count thrice
    const SparseGrid b = mls_implicit_grid(make_offset_constraints(thrice), grid, o);
    const Eigen::Map<const Eigen::VectorXd> va(a.values.data(), Eigen::Index(a.values.size()));
    const Eigen::Map<const Eigen::VectorXd> vb(b.values.data(), Eigen::Index(b.values.size()));
    BOOST_TEST(vb.allFinite());
    // Tripled rows scale the normal equations and the ridge alike: the same solution.
    BOOST_TEST(all_close(vb, va, 1e-10, 1e-8), "degree " << degree);
  }
}

BOOST_AUTO_TEST_CASE(coplanar_neighbourhood_degree_2_is_regularised) {
  // Only the zero constraints of a plane (eps offsets pushed outside the support): the degree-2
  // system is singular without the ridge.
  PointCloud plane;
  const int side = 30;
  plane.points.resize(side * side, 3);
  plane.normals = Points::Zero(side * side, 3);
  for (int i = 0; i < side; ++i)
    for (int j = 0; j < side; ++j) plane.points.row(i * side + j) << i / 29.0, j / 29.0, 0.0;
  plane.normals.col(2).setOnes();
  OffsetConstraints c = make_offset_constraints(plane);
  c.points.middleRows(side * side, 2 * side * side).col(2) *= 100.0;  // move offsets far away
  Points q(4, 3);
  q << 0.5, 0.5, 0.0, 0.3, 0.6, 0.01, 0.4, 0.4, -0.01, 0.51, 0.52, 0.0;
  MlsOptions o;
  o.degree = 2;
  o.radius = 0.12;
  const Eigen::VectorXd v = mls_evaluate(c, q, o, 0.05);
  BOOST_TEST(v.allFinite());
  BOOST_TEST(v.cwiseAbs().maxCoeff() < 1e-6);  // all zero data fitted: f = 0, never NaN
}

BOOST_AUTO_TEST_CASE(outside_value_far_from_data) {
  const PointCloud cloud = test::sample_sphere(500, 1.0, Eigen::Vector3d::Zero(), 33);
  const OffsetConstraints c = make_offset_constraints(cloud);
  Points q(2, 3);
  q << 0, 0, 0, 0, 0, 5;
  MlsOptions o;
  o.radius = 0.3;
  const Eigen::VectorXd v = mls_evaluate(c, q, o, 0.1);
  BOOST_TEST(v(0) == -0.3);  // centre: inside, no constraint within h
  BOOST_TEST(v(1) == 0.3);   // far outside
}

BOOST_AUTO_TEST_CASE(bad_options) {
  const PointCloud cloud = test::sample_sphere(100, 1.0, Eigen::Vector3d::Zero(), 34);
  const OffsetConstraints c = make_offset_constraints(cloud);
  const Grid3 grid = make_grid(cloud.points, 8);
  MlsOptions o;
  o.degree = 3;
  BOOST_CHECK_THROW(mls_implicit_grid(c, grid, o), std::invalid_argument);
  o = MlsOptions{};
  o.k = 0;
  BOOST_CHECK_THROW(mls_implicit_grid(c, grid, o), std::invalid_argument);
  o = MlsOptions{};
  o.radius = -1;
  BOOST_CHECK_THROW(mls_implicit_grid(c, grid, o), std::invalid_argument);
  o = MlsOptions{};
  o.block_size = 1;
  BOOST_CHECK_THROW(mls_implicit_grid(c, grid, o), std::invalid_argument);
  OffsetConstraints broken = c;
  broken.values.conservativeResize(10);
  BOOST_CHECK_THROW(mls_implicit_grid(broken, grid, MlsOptions{}), std::invalid_argument);
  BOOST_CHECK_THROW(make_grid(cloud.points, 1), std::invalid_argument);
  // A constraint whose outer offset sits on its surface point has no direction: an error naming
  // it, never a made-up +z normal.
  OffsetConstraints flat = c;
  flat.points.row(100 + 7) = flat.points.row(7);
  try {
    mls_implicit_grid(flat, grid, MlsOptions{});
    BOOST_TEST(false, "no error for a zero offset direction");
  } catch (const std::invalid_argument& e) {
    BOOST_TEST(std::string(e.what()).find("constraint 7") != std::string::npos, e.what());
  }
  BOOST_TEST((parse_mls_basis(to_string(MlsBasis::sphere)) == MlsBasis::sphere));
  BOOST_TEST((parse_mls_weight(to_string(MlsWeight::gaussian)) == MlsWeight::gaussian));
  BOOST_TEST((parse_mls_neighbours(to_string(MlsNeighbours::knn)) == MlsNeighbours::knn));
  BOOST_CHECK_THROW(parse_mls_basis("plane"), std::invalid_argument);
  BOOST_CHECK_THROW(parse_mls_weight("box"), std::invalid_argument);
  BOOST_CHECK_THROW(parse_mls_neighbours("all"), std::invalid_argument);
  BOOST_TEST(mls_basis_size(MlsOptions{}) == 5);  // the default: degree 1 with the sphere term

}

BOOST_AUTO_TEST_SUITE_END()
