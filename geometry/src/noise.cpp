// Noise estimation from local quadric fits. Written here: PCL's normal estimation returns the
// curvature ratio lambda_min / sum(lambda), not the residual, and works in float; this is one
// kd-tree query, one 3 x 3 eigen-solve and one 6 x 6 solve per sampled point.
#include "vc3d/geometry/noise.h"

#include <algorithm>
#include <cmath>
#include <limits>
#include <memory>
#include <stdexcept>
#include <string>
#include <vector>

#include <Eigen/Eigenvalues>

#include "kd_tree.h"

namespace vc3d::geometry {

double estimate_noise(const Points& points, const NoiseOptions& options) {
  if (options.k < 8 || options.k > 256)
    throw std::invalid_argument("estimate_noise: options.k = " + std::to_string(options.k) + "; expected [8, 256]");
  if (options.max_points < 1)
    throw std::invalid_argument("estimate_noise: options.max_points = " + std::to_string(options.max_points) +
                                "; expected >= 1");
  if (!points.allFinite()) throw std::invalid_argument("estimate_noise: points has non-finite values");
  const Eigen::Index n = points.rows();
  if (n <= options.k) return 0.0;
  const Eigen::Index step = (n + options.max_points - 1) / options.max_points;
  const Eigen::Index sampled = (n + step - 1) / step;
  const detail::KdTree tree(points);
  std::vector<double> local(static_cast<std::size_t>(sampled));
#pragma omp parallel
  {
    std::vector<std::size_t> idx;
    std::vector<double> d2;
#pragma omp for schedule(static)
    for (Eigen::Index s = 0; s < sampled; ++s) {
      const Eigen::Index i = s * step;
      const double q[3] = {points(i, 0), points(i, 1), points(i, 2)};
      tree.knn(q, std::size_t(options.k), idx, d2);
      Eigen::Vector3d mean = Eigen::Vector3d::Zero();
      for (const std::size_t j : idx) mean += points.row(Eigen::Index(j)).transpose();
      mean /= double(idx.size());
      Eigen::Matrix3d cov = Eigen::Matrix3d::Zero();
      for (const std::size_t j : idx) {
        const Eigen::Vector3d d = points.row(Eigen::Index(j)).transpose() - mean;
        cov.noalias() += d * d.transpose();
      }
      const Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d> pca(cov);
      // A height field over the PCA plane, w = a u^2 + b u v + c v^2 + d u + e v + f, takes the
      // curvature out of the residual: what is left is the noise.
      const Eigen::Vector3d eu = pca.eigenvectors().col(2), ev = pca.eigenvectors().col(1),
                            ew = pca.eigenvectors().col(0);
      Eigen::Matrix<double, 6, 6> A = Eigen::Matrix<double, 6, 6>::Zero();
      Eigen::Matrix<double, 6, 1> rhs = Eigen::Matrix<double, 6, 1>::Zero(), b;
      double ww = 0;
      const double scale = std::sqrt(std::max(pca.eigenvalues()(2), 1e-300));  // conditions A
      for (const std::size_t j : idx) {
        const Eigen::Vector3d d = points.row(Eigen::Index(j)).transpose() - mean;
        const double u = d.dot(eu) / scale, v = d.dot(ev) / scale, w = d.dot(ew);
        b << u * u, u * v, v * v, u, v, 1.0;
        A.noalias() += b * b.transpose();
        rhs.noalias() += w * b;
        ww += w * w;
      }
      const double k = double(idx.size());
      // Residual sum of squares ww - rhs^T a of the least-squares fit; LDLT with a tiny ridge
      // keeps coincident or collinear neighbourhoods finite.
      for (int t = 0; t < 6; ++t) A(t, t) += 1e-12 * (A(t, t) + 1.0);
      const Eigen::Matrix<double, 6, 1> a = A.ldlt().solve(rhs);
      const double residual = std::max(0.0, ww - rhs.dot(a));
      local[std::size_t(s)] = std::isfinite(residual) ? std::sqrt(residual / (k - 6.0)) : 0.0;
    }
  }
  const auto middle = local.begin() + std::ptrdiff_t(local.size() / 2);
  std::nth_element(local.begin(), middle, local.end());
  return *middle;
}

}  // namespace vc3d::geometry

namespace vc3d::geometry {

PointCloud project_to_local_planes(const PointCloud& cloud, double radius, const std::vector<std::int32_t>& weights,
                                   int fit_stride, std::vector<double>* offsets) {
  const Eigen::Index n = cloud.points.rows();
  if (!(radius > 0) || !std::isfinite(radius))
    throw std::invalid_argument("project_to_local_planes: radius = " + std::to_string(radius) + "; expected > 0");
  if (!weights.empty() && Eigen::Index(weights.size()) != n)
    throw std::invalid_argument("project_to_local_planes: " + std::to_string(weights.size()) + " weights for " +
                                std::to_string(n) + " points; expected one each");
  if (fit_stride < 1 || fit_stride > 64)
    throw std::invalid_argument("project_to_local_planes: fit_stride = " + std::to_string(fit_stride) +
                                "; expected [1, 64]");
  PointCloud out = cloud;
  if (offsets) offsets->assign(std::size_t(n), std::numeric_limits<double>::quiet_NaN());
  if (n == 0) return out;
  const detail::KdTree tree(cloud.points);
  // Planes (a point on it and its unit normal; NaN: none) at every fit_stride-th point.
  const Eigen::Index sites = (n + fit_stride - 1) / fit_stride;
  Points site_point = Points::Constant(sites, 3, std::numeric_limits<double>::quiet_NaN()), site_normal(sites, 3);
#pragma omp parallel
  {
    std::vector<std::pair<std::size_t, double>> matches;
#pragma omp for schedule(dynamic, 256)
    for (Eigen::Index site = 0; site < sites; ++site) {
      // The window is centred on the site, then once more on its weighted mean, which lies
      // nearer the surface: a window centred far off the surface holds a lopsided piece of the
      // noisy shell, whose plane tilts.
      Eigen::Vector3d centre = cloud.points.row(site * fit_stride).transpose(), mean = centre;
      // With normals, only neighbours facing the site's way: the other side of a thin part
      // (an ear, a sheet) faces the other way and would pull the plane into its middle.
      const bool facing = cloud.has_normals();
      const Eigen::Vector3d own = facing ? Eigen::Vector3d(cloud.normals.row(site * fit_stride).transpose())
                                         : Eigen::Vector3d::Zero();
      const double* nrm = facing ? cloud.normals.data() : nullptr;
      Eigen::Matrix3d cov = Eigen::Matrix3d::Zero();
      bool fitted = false;
      for (int pass = 0; pass < 2; ++pass) {
        tree.radius(centre.data(), radius, matches);
        if (matches.size() < 3) break;
        // Weighted moments about the centre (the tree's traversal order is fixed by the points,
        // so the sums are too, whatever the thread count).
        const double inv_r = 1.0 / radius;
        double w_sum = 0;
        Eigen::Vector3d first = Eigen::Vector3d::Zero();
        Eigen::Matrix3d second = Eigen::Matrix3d::Zero();
        const double* xyz = cloud.points.data();
        for (const auto& [j, d2] : matches) {
          if (facing && own.x() * nrm[3 * j] + own.y() * nrm[3 * j + 1] + own.z() * nrm[3 * j + 2] <= 0) continue;
          const double r = std::sqrt(d2) * inv_r, s = 1.0 - r;
          const double w = s * s * s * s * (4.0 * r + 1.0) * (weights.empty() ? 1.0 : double(weights[j]));
          const Eigen::Vector3d d(xyz[3 * j] - centre.x(), xyz[3 * j + 1] - centre.y(), xyz[3 * j + 2] - centre.z());
          w_sum += w;
          first.noalias() += w * d;
          second.noalias() += (w * d) * d.transpose();
        }
        if (!(w_sum > 0)) break;
        const Eigen::Vector3d mean_d = first / w_sum;
        mean = centre + mean_d;
        cov = second / w_sum - mean_d * mean_d.transpose();
        centre = mean;
        fitted = true;
      }
      if (!fitted) continue;
      const Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d> pca(cov);
      const Eigen::Vector3d lambda = pca.eigenvalues();
      if (!(lambda(1) > 1e-12 * lambda(2))) continue;  // collinear or a single point
      site_point.row(site) = mean.transpose();
      site_normal.row(site) = pca.eigenvectors().col(0).transpose();
    }
  }
  // Every point onto the plane of its nearest site (itself when fit_stride is 1).
  std::unique_ptr<detail::KdTree> site_tree;
  Points site_xyz;
  if (fit_stride > 1) {
    site_xyz.resize(sites, 3);
    for (Eigen::Index site = 0; site < sites; ++site) site_xyz.row(site) = cloud.points.row(site * fit_stride);
    site_tree = std::make_unique<detail::KdTree>(site_xyz);
  }
#pragma omp parallel for schedule(static)
  for (Eigen::Index i = 0; i < n; ++i) {
    const Eigen::Vector3d p = cloud.points.row(i).transpose();
    const Eigen::Index site = fit_stride == 1 ? i : site_tree->nearest(p.data()).first;
    if (std::isnan(site_point(site, 0))) continue;  // degenerate neighbourhood: kept as it is
    const Eigen::Vector3d mean = site_point.row(site).transpose();
    Eigen::Vector3d nu = site_normal.row(site).transpose();
    const double offset = (p - mean).dot(nu);
    out.points.row(i) = (p - offset * nu).transpose();
    if (offsets) (*offsets)[std::size_t(i)] = std::abs(offset);
    if (cloud.has_normals()) {
      if (nu.dot(cloud.normals.row(i).transpose()) < 0) nu = -nu;
      out.normals.row(i) = nu.transpose();
    }
  }
  return out;
}

}  // namespace vc3d::geometry
