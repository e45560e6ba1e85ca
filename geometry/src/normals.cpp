// Normal estimation (PCL) and orientation (CGAL), both kept libraries.
#include "vc3d/geometry/normals.h"

#include <cmath>
#include <stdexcept>
#include <string>
#include <utility>
#include <vector>

#include <CGAL/Exact_predicates_inexact_constructions_kernel.h>
#include <CGAL/mst_orient_normals.h>
#include <CGAL/property_map.h>
#include <pcl/features/normal_3d_omp.h>
#include <pcl/point_types.h>

namespace vc3d::geometry {

Points estimate_normals(const Points& points, const NormalEstimationOptions& options) {
  const Eigen::Index n = points.rows();
  if (n < 3) throw std::invalid_argument("estimate_normals: " + std::to_string(n) + " points; expected >= 3");
  if (!points.allFinite()) throw std::invalid_argument("estimate_normals: points has non-finite values");
  if (options.k < 3 || options.k > 200)
    throw std::invalid_argument("estimate_normals: options.k = " + std::to_string(options.k) + "; expected [3, 200]");
  if (options.orientation_k < 3 || options.orientation_k > 200)
    throw std::invalid_argument("estimate_normals: options.orientation_k = " +
                                std::to_string(options.orientation_k) + "; expected [3, 200]");
  pcl::PointCloud<pcl::PointXYZ>::Ptr cloud(new pcl::PointCloud<pcl::PointXYZ>);
  cloud->resize(n);
  for (Eigen::Index i = 0; i < n; ++i)
    (*cloud)[i] = pcl::PointXYZ(float(points(i, 0)), float(points(i, 1)), float(points(i, 2)));
  pcl::NormalEstimationOMP<pcl::PointXYZ, pcl::Normal> estimator;
  estimator.setInputCloud(cloud);
  estimator.setKSearch(options.k);
  pcl::PointCloud<pcl::Normal> pca;
  estimator.compute(pca);

  using K = CGAL::Exact_predicates_inexact_constructions_kernel;
  using Pwn = std::pair<K::Point_3, K::Vector_3>;
  std::vector<Pwn> pwn(n);
  const Eigen::RowVector3d centroid = points.colwise().mean();
  for (Eigen::Index i = 0; i < n; ++i) {
    Eigen::RowVector3d nrm(pca[i].normal_x, pca[i].normal_y, pca[i].normal_z);
    if (!nrm.allFinite() || nrm.norm() == 0) nrm = points.row(i) - centroid;  // degenerate fit
    if (nrm.norm() == 0) nrm << 0, 0, 1;
    nrm.normalize();
    if ((points.row(i) - centroid).dot(nrm) < 0) nrm = -nrm;
    pwn[i] = {K::Point_3(points(i, 0), points(i, 1), points(i, 2)), K::Vector_3(nrm.x(), nrm.y(), nrm.z())};
  }
  std::vector<std::size_t> order(n);
  // mst_orient_normals reorders its range: keep the original index beside each point.
  using Item = std::tuple<K::Point_3, K::Vector_3, std::size_t>;
  std::vector<Item> items(n);
  for (Eigen::Index i = 0; i < n; ++i) items[i] = Item(pwn[i].first, pwn[i].second, std::size_t(i));
  CGAL::mst_orient_normals(items, options.orientation_k,
                           CGAL::parameters::point_map(CGAL::Nth_of_tuple_property_map<0, Item>())
                               .normal_map(CGAL::Nth_of_tuple_property_map<1, Item>()));
  Points out(n, 3);
  for (const Item& item : items) {
    const auto& v = std::get<1>(item);
    Eigen::RowVector3d nrm(v.x(), v.y(), v.z());
    const double len = nrm.norm();
    out.row(std::get<2>(item)) = len > 0 ? Eigen::RowVector3d(nrm / len) : Eigen::RowVector3d(0, 0, 1);
  }
  return out;
}

}  // namespace vc3d::geometry
